"""gantry-env: Gymnasium/MuJoCo environments for an 8-DOF gantry robot.

``import gantry_env`` registers every id in ``gantry_env.ENV_IDS`` (also ``gymnasium.register_envs(gantry_env)``).

Subpackages: ``model`` (constants, MJCF builder, assets), ``kinematics`` (FK, Jacobians, IK),
``envs`` (the env class, robot, sim accessors, tasks), ``policies`` (scripted controllers),
``report`` (the project report's checks and figures).
"""

from gantry_env.rendering import select_gl_backend as _select_gl_backend

_select_gl_backend()  # before anything imports mujoco

from gantry_env.errors import GantryAssetError, GantryError, GantryModelError, GantryValueError  # noqa: E402
from gantry_env.registration import ENV_IDS, register_envs  # noqa: E402

__version__ = "0.1.0"

register_envs()

__all__ = ["ENV_IDS", "GantryAssetError", "GantryError", "GantryModelError", "GantryValueError", "register_envs"]
