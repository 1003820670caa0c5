"""gantry-env: Gymnasium/MuJoCo environments for an 8-DOF gantry robot.

``import gantry_env`` registers ``GantryReach-v0``, ``GantryReachDense-v0``,
``GantryPickAndPlace-v0`` and ``GantryPickAndPlaceDense-v0`` (also ``gymnasium.register_envs(gantry_env)``).
"""

from gantry_env.errors import GantryAssetError, GantryError, GantryModelError, GantryValueError
from gantry_env.registration import ENV_IDS, register_envs

__version__ = "0.1.0"

register_envs()

__all__ = ["ENV_IDS", "GantryAssetError", "GantryError", "GantryModelError", "GantryValueError", "register_envs"]
