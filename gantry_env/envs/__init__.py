"""The environments: the one env class, the robot command interface, MuJoCo accessors, the tasks."""

from gantry_env.envs.gantry import OBS_SLICES, ROBOT_OBS_SIZE, GantryEnv

__all__ = ["OBS_SLICES", "ROBOT_OBS_SIZE", "GantryEnv"]
