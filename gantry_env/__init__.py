"""gantry-env: Gymnasium/MuJoCo environments for an 8-DOF gantry robot.

``import gantry_env`` registers ``GantryReach-v0``, ``GantryReachDense-v0``,
``GantryPickAndPlace-v0`` and ``GantryPickAndPlaceDense-v0`` (also ``gymnasium.register_envs(gantry_env)``).
"""

import os as _os
import sys as _sys

# Headless machines: without a display, render offscreen with EGL unless the user chose a backend
# (MuJoCo reads MUJOCO_GL when it is first imported, which happens after this, in gantry_env.envs).
if (
    _sys.platform.startswith("linux")
    and "MUJOCO_GL" not in _os.environ
    and not _os.environ.get("DISPLAY")
    and not _os.environ.get("WAYLAND_DISPLAY")
    and "mujoco" not in _sys.modules
):
    _os.environ["MUJOCO_GL"] = "egl"
    _os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

from gantry_env.errors import GantryAssetError, GantryError, GantryModelError, GantryValueError
from gantry_env.registration import ENV_IDS, register_envs

__version__ = "0.1.0"

register_envs()

__all__ = ["ENV_IDS", "GantryAssetError", "GantryError", "GantryModelError", "GantryValueError", "register_envs"]
