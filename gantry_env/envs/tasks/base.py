"""What every task declares: scene objects, observation layout, goals and reset options, reward terms, success.

A task is one file: a subclass of :class:`Task` that sets the class attributes below and implements
the abstract methods, plus its scripted policy (a :class:`~gantry_env.policies.scripted.ScriptedPolicy`
subclass named by ``scripted_policy``). Registering it is one row of the table in
:mod:`gantry_env.registration`. See ``docs/adding_a_task.md``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, ClassVar

import mujoco
import numpy as np
from numpy.typing import NDArray

from gantry_env.envs.observation import ObsLayout
from gantry_env.envs.robot import check_control_type, check_version, control_types, robot_obs
from gantry_env.envs.sim import GantrySim
from gantry_env.errors import GantryValueError, unknown_names

if TYPE_CHECKING:
    from gantry_env.policies.scripted import ScriptedPolicy

FloatArray = NDArray[np.float64]
REWARD_TYPES = ("sparse", "dense")
#: the first version whose dense reward is staged (a task's ``staged_weights``; see :func:`closeness`)
STAGED_REWARD_VERSION = 2


def closeness(distance: Any, scale: float) -> FloatArray:
    """1 at distance 0, falling to 0 far away: ``1 - (2/pi) atan(distance / scale)``, in (0, 1].

    The progress within one stage of a staged dense reward. Its slope is 0.64/scale at 0 and still
    0.64 scale / (scale^2 + d^2) far off, so it guides from across the floor and to the millimetre
    (``1 - tanh(d / scale)`` is flat beyond 3 scales).
    """
    return 1.0 - (2.0 / math.pi) * np.arctan(np.asarray(distance, dtype=np.float64) / scale)


def goal_distance(a: FloatArray, b: FloatArray) -> FloatArray:
    """Euclidean distance over the last axis: (..., 3), (..., 3) -> (...)."""
    return np.linalg.norm(np.asarray(a) - np.asarray(b), axis=-1)


def info_column(info: Any, key: str, batch_shape: tuple[int, ...]) -> FloatArray:
    """``info[key]`` as an array of ``batch_shape``: info is one dict, or a sequence/array of dicts (HER).

    A reward that reads the step's info (whether the box is held, at rest) needs the infos of the
    relabelled transitions: SB3's ``HerReplayBuffer`` keeps them only with ``copy_info_dict=True``
    (otherwise it passes empty dicts); a missing key says so.
    """
    if isinstance(info, Mapping):
        dicts: list[Any] = [info]
    elif isinstance(info, np.ndarray | Sequence):
        dicts = list(np.ravel(np.asarray(info, dtype=object)))
    else:
        raise GantryValueError(f"info must be a dict or a sequence of dicts; got {type(info).__name__}")
    missing = sum(1 for d in dicts if not isinstance(d, Mapping) or key not in d)
    if missing:
        raise GantryValueError(
            f"this task's reward reads info[{key!r}] of the step, and {missing} of the {len(dicts)} infos "
            "given lack it: pass the infos that step() returned (SB3's HerReplayBuffer keeps them only "
            "with replay_buffer_kwargs={'copy_info_dict': True})"
        )
    if isinstance(info, Mapping):
        v = np.asarray(info[key], dtype=np.float64)
        return v if v.shape == batch_shape else np.broadcast_to(v, batch_shape)
    col = np.array([d[key] for d in dicts], dtype=np.float64)
    return col.reshape(batch_shape)


def _finite(x: Any, name: str, what: str) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise GantryValueError(f"{name} must be {what}; got {x!r}") from None
    if isinstance(x, bool) or not math.isfinite(v):
        raise GantryValueError(f"{name} must be {what}; got {x!r}")
    return v


class Task(ABC):
    """A task: the objects it adds to the scene, how goals are drawn, what is observed and rewarded."""

    #: the name ``GantryEnv(task=...)`` takes
    name: ClassVar[str]
    #: the registered ``max_episode_steps`` of its ids
    max_episode_steps: ClassVar[int]
    #: the task's own observation fields; the whole vector (``self.obs``) is the robot's fields of the
    #: env's version followed by these
    obs_fields: ClassVar[ObsLayout]
    #: dense reward terms in order, each with its default weight (the env argument ``<term>_weight``)
    reward_weights: ClassVar[Mapping[str, float]]
    #: from :data:`STAGED_REWARD_VERSION` on, the terms of the task's staged dense reward and their
    #: default weights, where it has one (None: ``reward_weights`` at every version)
    staged_weights: ClassVar[Mapping[str, float] | None] = None
    #: keys ``reset(options=...)`` accepts (a task may extend them per version in ``__init__``)
    option_keys: tuple[str, ...] = ("goal",)
    #: numbers in ``achieved_goal`` / ``desired_goal`` (a task with several objects sets it per instance)
    goal_size: int = 3
    #: its scripted Jacobian-IK controller (``make_scripted_policy`` builds it)
    scripted_policy: ClassVar[type[ScriptedPolicy]]
    #: the control types the task can be solved with (None: every one of the robot's version; a task
    #: that needs the gripper turned away from pointing down names a subset, its default first)
    control_types: ClassVar[tuple[str, ...] | None] = None

    def __init__(
        self, reward_type: str = "sparse", distance_threshold: float = 0.05, version: int = 0, **weights: float
    ) -> None:
        if reward_type not in REWARD_TYPES:
            raise GantryValueError(f"reward_type must be one of {REWARD_TYPES}; got {reward_type!r}")
        threshold = _finite(distance_threshold, "distance_threshold", "a positive number [m]")
        if threshold <= 0:
            raise GantryValueError(f"distance_threshold must be a positive number [m]; got {distance_threshold!r}")
        check_version(version)
        unknown = sorted(set(weights) - set(self.weight_arguments(version)))
        if unknown:
            raise unknown_names("argument(s)", unknown, self.arguments(version), f" for task {self.name!r}")
        given = {k: _finite(v, k, "a finite number") for k, v in weights.items()}
        self.version = check_version(version)
        self.obs: ObsLayout = robot_obs(self.version) + self.obs_fields
        self.reward_type = reward_type
        self.distance_threshold = threshold
        self.weights: dict[str, float] = {
            t: given.get(f"{t}_weight", float(w)) for t, w in self.weights_of(self.version).items()
        }
        self.goal = np.zeros(3)

    @classmethod
    def weights_of(cls, version: int) -> Mapping[str, float]:
        """The dense terms of the task at robot ``version`` and their default weights."""
        if cls.staged_weights is not None and version >= STAGED_REWARD_VERSION:
            return cls.staged_weights
        return cls.reward_weights

    @classmethod
    def weight_arguments(cls, version: int = 0) -> tuple[str, ...]:
        """The env arguments that set the dense terms' weights at ``version``: ``<term>_weight`` for each term."""
        return tuple(f"{t}_weight" for t in cls.weights_of(version))

    @classmethod
    def arguments(cls, version: int = 0) -> tuple[str, ...]:
        """Every keyword argument of an env of this task at ``version``: the env's own, the task's
        (its ``__init__``'s, e.g. stack's ``n_boxes``) and the weights of its dense terms."""
        import inspect

        from gantry_env.envs.gantry import GantryEnv  # here, not at the top: the env module imports the tasks

        named = [*inspect.signature(GantryEnv.__init__).parameters, *inspect.signature(cls.__init__).parameters]
        own = [n for n in dict.fromkeys(named) if n not in ("self", "task_kwargs", "weights", "args", "kwargs")]
        return (*own, *cls.weight_arguments(version))

    @property
    def staged(self) -> bool:
        """Whether this instance's dense reward is the staged one."""
        return self.staged_weights is not None and self.version >= STAGED_REWARD_VERSION

    @classmethod
    def control_types_of(cls, version: int) -> tuple[str, ...]:
        """The control types of the task at robot ``version`` (its default first)."""
        every = control_types(version)
        if cls.control_types is None:
            return every
        return tuple(ct for ct in cls.control_types if ct in every)

    @classmethod
    def check_control_type(cls, control_type: str, version: int) -> str:
        """``control_type`` if the task takes it at ``version``, else a GantryValueError listing the valid ones."""
        check_control_type(control_type, version)
        valid = cls.control_types_of(version)
        if control_type not in valid:
            raise GantryValueError(f"control_type must be one of {valid} for task {cls.name!r}; got {control_type!r}")
        return control_type

    @property
    def reward_terms(self) -> tuple[str, ...]:
        return tuple(self.weights)

    # --- scene --------------------------------------------------------------------------------
    def build_scene(self, spec: mujoco.MjSpec) -> None:
        """Add the task's objects to the robot's scene (``scene.xml`` as an ``MjSpec``); default: none."""
        return None

    def bind(self, sim: GantrySim) -> None:
        """Attach to the simulation (called once by the env, after the model is compiled)."""
        self.sim = sim

    # --- episode --------------------------------------------------------------------------------
    @abstractmethod
    def check_options(self, options: Mapping[str, Any]) -> None:
        """Raise GantryValueError if an option's value is invalid (nothing is changed)."""

    @abstractmethod
    def reset(self, np_random: np.random.Generator, options: Mapping[str, Any] | None) -> None:
        """Draw (or take from ``options``) the goal and the scene's objects; the robot is already at home."""

    @abstractmethod
    def observe(self, obs: FloatArray, p_tcp: FloatArray) -> None:
        """Write the task's fields (``obs_fields``) into the observation vector ``obs`` (the robot's are there)."""

    @abstractmethod
    def achieved_goal(self, p_tcp: FloatArray) -> FloatArray:
        """(3,) what is compared with the goal."""

    @abstractmethod
    def step_info(self, obs: FloatArray, achieved: FloatArray) -> dict[str, Any]:
        """Per-step info from the observation vector: goal-independent reward terms, what compute_reward needs."""

    @abstractmethod
    def compute_terms(self, achieved_goal: FloatArray, desired_goal: FloatArray, info: Any) -> dict[str, FloatArray]:
        """Weighted dense reward terms (one per ``reward_weights`` key), vectorised over leading batch dimensions."""

    # --- success and reward (one rule each) -------------------------------------------------------
    def success_from_distance(self, distance: Any) -> Any:
        """1.0 where ``distance`` [m] is below the threshold, else 0.0 (float for a float, array for an array)."""
        return np.less(distance, self.distance_threshold) * 1.0

    def success_of(self, achieved_goal: FloatArray, desired_goal: FloatArray, info: Any) -> FloatArray:
        """The one success rule, 1.0 or 0.0, vectorised over leading batch dimensions (HER relabels goals):
        ``info["is_success"]`` is its value at a step and the sparse reward is it minus 1. Default: the
        distance below the threshold. A task whose success needs more overrides it, reading the step's
        info (``step_info``) for what the goals do not say."""
        return self.success_from_distance(goal_distance(achieved_goal, desired_goal))

    def success(self, achieved_goal: FloatArray, desired_goal: FloatArray, info: Mapping[str, Any]) -> float:
        """``info["is_success"]`` of one step (``info`` holds ``step_info`` and ``distance``): :meth:`success_of`."""
        return float(self.success_of(achieved_goal, desired_goal, info))

    def compute_reward(self, achieved_goal: FloatArray, desired_goal: FloatArray, info: Any) -> FloatArray:
        if self.reward_type == "sparse":  # 0 on success, -1 otherwise
            return self.success_of(achieved_goal, desired_goal, info) - 1.0
        terms = self.compute_terms(achieved_goal, desired_goal, info)
        return np.sum(list(terms.values()), axis=0)

    # --- what the generic tests read (tests/test_envs.py): the task's own examples ---------------
    #: each reset option that takes a point: its documented region (low, high), corners included
    option_regions: ClassVar[Mapping[str, tuple[FloatArray, FloatArray]]] = {}
    #: scripted steps after which a rollout has failed and succeeded (the reward tests' rollouts)
    rollout_steps: ClassVar[int] = 40
    #: whether that scripted rollout grasps a box (a task with boxes: True)
    rollout_grasps: ClassVar[bool] = False

    @classmethod
    @abstractmethod
    def example_options(cls) -> dict[str, Any]:
        """Valid reset options that place the goal and every object (at every version of the task, its
        default arguments); their reset is not already a success."""

    @classmethod
    def goal_of(cls, options: Mapping[str, Any]) -> FloatArray:
        """The ``desired_goal`` that ``reset(options=options)`` gives; default: ``options["goal"]``."""
        return np.asarray(options["goal"], dtype=np.float64)

    @classmethod
    def moved_goal(cls, options: Mapping[str, Any]) -> dict[str, Any]:
        """``options`` with the goal (its marker) elsewhere and every object where it was; default: the
        goal mirrored across the middle of its region in y."""
        low, high = cls.option_regions["goal"]
        g = np.array(options["goal"], dtype=np.float64)
        g[1] = low[1] + high[1] - g[1]
        return dict(options, goal=g)

    @classmethod
    def invalid_options(cls) -> list[tuple[str, Any]]:
        """Named reset options that ``reset`` must refuse (a ValueError, the env's state as it was): an
        unknown key, no dict, and :meth:`invalid_point_options` of each point option of ``option_regions``."""
        bad: list[tuple[str, Any]] = [("unknown-key", {"no_such_option": [0.1, 0.1, 0.1]}),
                                      ("not-a-dict", [("goal", [0.1, 0.1, 0.1])])]  # fmt: skip
        for key, (low, high) in cls.option_regions.items():
            bad += cls.invalid_point_options(key, low, high)
        return bad

    @classmethod
    def invalid_point_options(cls, key: str, low: FloatArray, high: FloatArray) -> list[tuple[str, Any]]:
        """Bad values of the point option ``key`` whose region is ``low`` .. ``high``: a wrong shape, a NaN,
        an infinity, text, a point below and one beyond the region, and the example options with it bad."""
        low, high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
        mid = (low + high) / 2
        return [
            (f"{key}-shape-2", {key: mid[:2]}),
            (f"{key}-shape-4", {key: [*mid, 0.1]}),
            (f"{key}-shape-1x3", {key: [mid]}),
            (f"{key}-nan", {key: [np.nan, mid[1], mid[2]]}),
            (f"{key}-inf", {key: [mid[0], np.inf, mid[2]]}),
            (f"{key}-text", {key: "centre"}),
            (f"{key}-below", {key: low - np.array([0.0, 0.0, 0.05])}),
            (f"{key}-beyond", {key: high + np.array([0.05, 0.0, 0.0])}),
            (f"good-options-bad-{key}", dict(cls.example_options(), **{key: [*mid[:2], -1.0]})),
        ]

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
