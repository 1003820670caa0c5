"""The rotation helpers' earlier name: they live in :mod:`gantry_env.rotations`, re-exported here."""

from gantry_env.rotations import *  # noqa: F403
from gantry_env.rotations import __all__  # noqa: F401
