"""What every task provides: scene, goal sampling, task observation, reward and success."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gantry_env.envs.sim import GantrySim
from gantry_env.errors import GantryValueError

FloatArray = NDArray[np.float64]
REWARD_TYPES = ("sparse", "dense")


def goal_distance(a: FloatArray, b: FloatArray) -> FloatArray:
    """Euclidean distance over the last axis: (..., 3), (..., 3) -> (...)."""
    return np.linalg.norm(np.asarray(a) - np.asarray(b), axis=-1)


def info_column(info: Any, key: str, batch_shape: tuple[int, ...]) -> FloatArray:
    """``info[key]`` as an array of ``batch_shape``: info is one dict, or a sequence/array of dicts (HER)."""
    if isinstance(info, Mapping):
        return np.broadcast_to(np.asarray(info[key], dtype=np.float64), batch_shape)
    if isinstance(info, np.ndarray | Sequence):
        col = np.array([d[key] for d in np.ravel(np.asarray(info, dtype=object))], dtype=np.float64)
        return col.reshape(batch_shape)
    raise GantryValueError(f"info must be a dict or a sequence of dicts; got {type(info).__name__}")


class Task(ABC):
    """A task: which scene it needs, how goals are drawn, what is observed and rewarded."""

    #: MJCF file (in assets/) of the scene this task needs
    scene_file: str
    #: size of the task's part of the observation
    obs_size: int
    #: bounds of the task's part of the observation
    obs_low: FloatArray = np.zeros(0)
    obs_high: FloatArray = np.zeros(0)
    #: names of the dense reward terms, in order; each has a weight argument ``<term>_weight``
    reward_terms: tuple[str, ...]

    def __init__(self, reward_type: str = "sparse", distance_threshold: float = 0.05) -> None:
        if reward_type not in REWARD_TYPES:
            raise GantryValueError(f"reward_type must be one of {REWARD_TYPES}; got {reward_type!r}")
        if not (np.isfinite(distance_threshold) and distance_threshold > 0):
            raise GantryValueError(f"distance_threshold must be a positive number [m]; got {distance_threshold!r}")
        self.reward_type = reward_type
        self.distance_threshold = float(distance_threshold)
        self.goal = np.zeros(3)

    #: keys ``reset(options=...)`` accepts
    option_keys: tuple[str, ...] = ("goal",)

    @abstractmethod
    def check_options(self, options: Mapping[str, Any]) -> None:
        """Raise GantryValueError if an option's value is invalid (nothing is changed)."""

    def bind(self, sim: GantrySim) -> None:
        """Attach to the simulation (called once by the env)."""
        self.sim = sim

    @abstractmethod
    def reset(self, np_random: np.random.Generator, options: Mapping[str, Any] | None) -> None:
        """Draw (or take from ``options``) the goal and the scene's objects; the robot is already at home."""

    @abstractmethod
    def observation(self, p_tcp: FloatArray, v_tcp: FloatArray) -> FloatArray:
        """The task's part of the observation."""

    @abstractmethod
    def achieved_goal(self, p_tcp: FloatArray) -> FloatArray:
        """(3,) what is compared with the goal."""

    @abstractmethod
    def step_info(self, p_tcp: FloatArray, achieved: FloatArray, opening: float) -> dict[str, Any]:
        """Per-step info: goal-independent reward terms and whatever compute_reward needs."""

    @abstractmethod
    def compute_terms(self, achieved_goal: FloatArray, desired_goal: FloatArray, info: Any) -> dict[str, FloatArray]:
        """Weighted dense reward terms, vectorised over leading batch dimensions."""

    def success_from_distance(self, distance: Any) -> Any:
        """1.0 where ``distance`` [m] is below the threshold, else 0.0 (float for a float, array for an array)."""
        return np.less(distance, self.distance_threshold) * 1.0

    def is_success(self, achieved_goal: FloatArray, desired_goal: FloatArray) -> FloatArray:
        return self.success_from_distance(goal_distance(achieved_goal, desired_goal))

    def compute_reward(self, achieved_goal: FloatArray, desired_goal: FloatArray, info: Any) -> FloatArray:
        if self.reward_type == "sparse":  # 0 on success, -1 otherwise
            return self.success_from_distance(goal_distance(achieved_goal, desired_goal)) - 1.0
        terms = self.compute_terms(achieved_goal, desired_goal, info)
        return np.sum(list(terms.values()), axis=0)

    # --- helpers for options ---------------------------------------------------------------
    @staticmethod
    def _option_vector(
        options: Mapping[str, Any] | None, key: str, low: FloatArray, high: FloatArray
    ) -> FloatArray | None:
        if not options or key not in options or options[key] is None:
            return None
        v = np.asarray(options[key], dtype=np.float64)
        if v.shape != (3,) or not np.isfinite(v).all():
            raise GantryValueError(f"options[{key!r}] must be a finite (x, y, z) position [m]; got {options[key]!r}")
        if np.any(v < low - 1e-9) or np.any(v > high + 1e-9):
            raise GantryValueError(
                f"options[{key!r}] = {v.tolist()} is outside the valid region {np.round(low, 4).tolist()} .. "
                f"{np.round(high, 4).tolist()} [m]"
            )
        return v
