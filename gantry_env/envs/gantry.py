"""The one env class: a :class:`GantryRobot` and a :class:`Task` joined on gymnasium's ``MujocoEnv``."""

from __future__ import annotations

import inspect
import logging
import math
from collections import deque
from collections.abc import Mapping, Sequence
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv

from gantry_env.envs.cameras import DEFAULT_IMAGE_SIZE, CameraObserver, check_cameras, image_spaces
from gantry_env.envs.randomization import DomainRandomizer, check_randomize
from gantry_env.envs.rendering import fit_to_frame
from gantry_env.envs.robot import (
    ACTION_SIZES,
    DEFAULT_CONTROL_TYPE,
    WORLD_BOUND,
    GantryRobot,
    check_version,
    checked_actions,
)
from gantry_env.envs.scene import scene_spec
from gantry_env.envs.sim import GantrySim
from gantry_env.envs.tasks import Task, task_class
from gantry_env.errors import GantryValueError, unknown_names
from gantry_env.model import constants as C
from gantry_env.model.assets import assets_dir

_LOG = logging.getLogger(__name__)
RENDER_MODES = ["human", "rgb_array", "depth_array"]
#: MuJoCo's warnings after which it resets the data by itself (v1 truncates the episode and says so)
UNSTABLE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
)
_UNSTABLE_INDEX = np.array([int(w) for w in UNSTABLE_WARNINGS])
#: version -> the scene file the task's objects are added to (v1 and v2: collisions like the real machine)
SCENE_FILES = {0: C.SCENE_XML, 1: C.SCENE_V1_XML, 2: C.SCENE_V1_XML}
TARGET_RAMP_CHUNKS = 4  # servo targets move in 4 equal parts per control step (10 ms each)


class GantryEnv(MujocoEnv):
    """An 8-DOF gantry robot (girder, crab, 6-DOF arm, gripper) on a shop floor; goal-conditioned.

    ## Description
    A girder rides two runway beams (``girder_x``, 1.9 m travel), a crab rides the girder
    (``crab_y``, 1.2 m travel) and a 6-DOF arm with a parallel gripper hangs under the crab (the
    robot of the ENPM662 "Gantry Robot" report, 7:1 scale). ``task="reach"``: bring the gripper's
    centre point (``tcp``) to a target anywhere in the reachable volume over the whole floor.
    ``task="pick_and_place"``: carry a 45 mm box from a random place on the floor to a goal at least
    0.5 m away, on the floor or (half the episodes) in the air. v1 (the ``-v1`` ids): the arm collides
    with the frame, itself, the floor and the box; the box lies at any yaw and the gripper turns to it.

    ## Action Space
    ``Box(-1, 1, (4,), float32)`` for ``control_type="ee"``: tcp displacement (x, y, z) x 40 mm per
    step, whole-gantry differential IK, gripper pointing down; last number the gripper (-1 closed,
    +1 open). ``Box(-1, 1, (9,), float32)`` for ``"joints"``: displacement of each of the 8 joint targets
    (x velocity limit x 40 ms), then the gripper. v1: ``"ee"`` is ``(5,)``, a turn of the gripper about
    the vertical (x 0.1 rad per step) before the gripper number; ``"ee_pose"`` ``(7,)``: tcp displacement,
    rotation-vector change of the tcp orientation (x 0.1 rad per step), gripper. Out-of-range values
    are clipped; NaN/inf or a wrong shape raise ``ValueError`` and leave the state untouched.

    ## Observation Space
    ``Dict(observation, achieved_goal, desired_goal)``. ``observation`` (float64): the 8 joint
    positions [m, rad] and velocities, tcp position [m] and velocity [m/s] (v0: the analytic kinematics;
    v1: MuJoCo's, equal to 1e-15), the
    gripper opening [m], then the servo targets (8 joint targets and the gripper's, which the actions
    move: observing them keeps the observation Markov), 32 numbers; pick-and-place adds the box
    position, quaternion (w >= 0), linear and angular velocity and its position relative to the tcp
    (48 numbers). v1 adds the tcp orientation after the robot's 32 (columns x and y of R_world_tcp: 38
    and 54 numbers). ``env.unwrapped.obs_layout`` (an ``ObsLayout``) names every slice.
    ``achieved_goal``: tcp position (reach) or box position (pick-and-place); ``desired_goal``: the
    target position [m].

    ## Rewards
    ``reward_type="sparse"``: 0 if the achieved goal is within ``distance_threshold`` of the goal, -1
    otherwise. ``"dense"``: reach: ``-distance_weight * distance``; pick-and-place v0/v1:
    ``reach`` (-w * |box - tcp|), ``grasp`` (+w if the pads hold the box), ``lift`` (+w * lifted
    fraction of 5 cm while held), ``carry`` (-w * |box - goal| while held), ``place`` (-w * |box - goal|);
    pick-and-place v2, staged, in [0, 1]: ``reach`` (w * closeness of box and tcp, full once held),
    ``grasp`` (w while held), ``place`` (w * closeness of box and goal while held), ``success`` (w on
    success, every stage full), w = 0.25 each, so that each stage of the way scores above the one before;
    stack and rack v2, staged likewise, in [0, 1] (their terms and scales: the docstrings of
    :mod:`gantry_env.envs.tasks.stack` and :mod:`gantry_env.envs.tasks.rack`); each term is in
    ``info["reward_<term>"]`` and their sum is the reward. ``compute_reward`` is vectorised over a
    leading batch dimension (HER).

    ## Starting State
    The ``home`` keyframe (gantry centred, arm bent, gripper down and open); goal (and box) drawn from
    ``self.np_random`` only, or given with ``reset(options={"goal": xyz, "object": xyz})`` (v1 also
    ``"object_yaw"``). Pick-and-place's distribution takes the arguments ``object_region``,
    ``goal_separation``, ``air_goal_probability``, ``object_yaw_range`` and ``held_start_probability``
    (the share of episodes starting with the box in the closed gripper; defaults: the registered
    distribution), and
    :meth:`set_reset_distribution` changes it between episodes (a curriculum).

    ## Episode End
    Never terminates (``compute_terminated`` is False, as in gymnasium-robotics); truncated by the
    registered ``max_episode_steps`` (100 reach, 200 pick-and-place). v1 also truncates a step where
    MuJoCo met a bad state (and reset the data by itself), with ``info["physics_unstable"] = True``.

    ## Arguments
    ``task``, ``control_type`` (v0 "ee" | "joints"; v1 also "ee_pose"), ``reward_type`` ("sparse" |
    "dense"), ``version`` (set by the id), ``distance_threshold`` [m] (None: the task's default, 0.05;
    stack 0.03), one ``<term>_weight`` per dense term, a task's own arguments (stack: ``n_boxes``), ``render_mode``,
    ``width``, ``height``, ``camera_name`` / ``camera_id``, ``default_camera_config``, ``obs_cameras``,
    ``obs_image_size``, ``obs_depth`` (camera images in the observation: :mod:`gantry_env.envs.cameras`), ``frame_skip``
    (16 x 2.5 ms = 40 ms), ``max_geom``, ``visual_options``, ``randomize`` (domain randomisation: None,
    True or a dict of ranges; :mod:`gantry_env.envs.randomization`). N worlds in one process:
    ``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point", num_threads=T)``
    (:mod:`gantry_env.envs.vector`).

    ## Version History
    - v0: initial release.
    - v1: collisions everywhere (with the drives' hold rule at the frame), boxes at any yaw, gripper
      orientation control (``ee`` with yaw, ``ee_pose``), the tcp orientation observed, the grasp test
      in the tcp frame, unstable physics truncates the episode with ``info["physics_unstable"]``; the
      tcp pose and Jacobian of the command law and the observation from MuJoCo's kinematics, the
      constraints solved as one island.
    - v2: the two-state gripper (a positive number opens, any other closes, 10 mm per step); the staged
      dense rewards, in [0, 1]. Spaces, scene and every other rule as v1.
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 25}

    def __init__(
        self,
        task: str = "reach",
        control_type: str = DEFAULT_CONTROL_TYPE,
        reward_type: str = "sparse",
        distance_threshold: float | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera_id: int | None = None,
        camera_name: str | None = None,
        default_camera_config: dict[str, Any] | None = None,
        frame_skip: int = C.FRAME_SKIP,
        max_geom: int = 1000,
        visual_options: dict[int, bool] | None = None,
        version: int = 0,
        randomize: bool | Mapping[str, Any] | None = None,
        obs_cameras: Sequence[str] = (),
        obs_image_size: Sequence[int] = DEFAULT_IMAGE_SIZE,
        obs_depth: bool = False,
        **task_kwargs: float,
    ) -> None:
        task_cls = task_class(task)
        dr_ranges = check_randomize(randomize)
        self.version = check_version(version)
        task_cls.check_control_type(control_type, self.version)
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise GantryValueError(f"render_mode must be None or one of {RENDER_MODES}; got {render_mode!r}")
        if not (isinstance(frame_skip, int | np.integer) and frame_skip >= 1):
            raise GantryValueError(f"frame_skip must be a positive integer; got {frame_skip!r}")
        if distance_threshold is not None:  # else the task's own default
            task_kwargs["distance_threshold"] = distance_threshold
        self.task: Task = task_cls(reward_type=reward_type, version=self.version, **task_kwargs)
        self.obs_layout = self.task.obs
        if camera_id is None and camera_name is None:
            camera_name = C.CAMERA_OVERVIEW
        self.metadata = {"render_modes": RENDER_MODES, "render_fps": int(round(1.0 / (C.TIMESTEP * frame_skip)))}
        low, high = self.obs_layout.low, self.obs_layout.high
        goal = spaces.Box(-WORLD_BOUND, WORLD_BOUND, shape=(self.task.goal_size,), dtype=np.float64)
        observation_space = spaces.Dict(
            observation=spaces.Box(low, high, dtype=np.float64), achieved_goal=goal, desired_goal=goal
        )  # the camera images join it once the model, with its cameras, is compiled
        MujocoEnv.__init__(
            self,
            str(assets_dir() / SCENE_FILES[self.version]),  # the task adds its objects: _initialize_simulation
            frame_skip,
            observation_space=observation_space,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_id=camera_id,
            camera_name=camera_name,
            default_camera_config=default_camera_config,
            max_geom=max_geom,
            visual_options=visual_options,
        )
        cams, image_size = check_cameras(self.model, obs_cameras, obs_image_size, obs_depth)
        #: renders the camera observations (None: no obs_cameras)
        self.camera_observer: CameraObserver | None = None
        if cams:
            self.observation_space = spaces.Dict(
                {**observation_space.spaces, **image_spaces(cams, image_size, obs_depth)}  # type: ignore[dict-item]
            )
            self.camera_observer = CameraObserver(self.model, cams, image_size, obs_depth)
        self.sim = GantrySim(self.model, self.data)
        self.robot = GantryRobot(self.sim, control_type, self.version)
        self.task.bind(self.sim)
        self.action_space = self.robot.action_space
        self.control_type = control_type
        self.reward_type = reward_type
        self._n_obs = self.obs_layout.size
        self._ramp_chunks = TARGET_RAMP_CHUNKS if frame_skip % TARGET_RAMP_CHUNKS == 0 else 1
        self._ramp_parts = np.arange(1.0, self._ramp_chunks + 1.0)[:, None]  # (n, 1) k = 1..n
        self._ramp: np.ndarray | None = None  # (n, nu) the servo targets of this step's physics chunks
        self._unstable_warnings = 0
        #: domain randomisation (None: off); the draws of the current episode
        self.randomizer = DomainRandomizer(self.model, self.data, dr_ranges, self.obs_layout) if dr_ranges else None
        self.randomization: dict[str, Any] = {}
        self._delayed: deque[np.ndarray] = deque()  # actions waiting out the latency (randomised)
        self.robot.reset()
        self.task.reset(np.random.default_rng(0), None)
        mujoco.mj_forward(self.model, self.data)

    # MujocoEnv calls this from __init__: the robot's scene with the task's objects, built with MjSpec.
    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model = scene_spec(self.task, self.fullpath).compile()
        fit_to_frame(model, self.width, self.height)  # software GL: the buffer and shadows sized to the frame
        return model, mujoco.MjData(model)

    # MujocoEnv calls this from __init__, before the robot exists; the robot sets the real space.
    def _set_action_space(self) -> spaces.Box:
        self.action_space = spaces.Box(-1.0, 1.0, shape=(ACTION_SIZES[0]["ee"],), dtype=np.float32)
        return self.action_space

    # Skips MujocoEnv's mj_rnePostConstraint after every step: nothing here reads cacc/cfrc.
    def _step_mujoco_simulation(self, ctrl: Any, n_frames: int) -> None:
        mujoco.mj_step(self.model, self.data, nstep=n_frames)

    # --- the Gymnasium API -----------------------------------------------------------------------
    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:  # type: ignore[override]
        self.command(action)
        self.advance()
        return self.outcome()

    # One step in three parts (the vector env runs ``advance`` of many worlds on its threads, the other
    # two on its main thread): the same code whether one env steps or many.
    def command(self, action: Any) -> None:
        """Check ``action`` (a bad one raises and changes nothing) and set the servo targets' ramp."""
        a = checked_actions(action, self.action_space.shape, self.control_type)
        a = np.minimum(np.maximum(a, -1.0), 1.0)
        if self._delayed:  # randomised latency: this step applies the action of `latency` steps ago
            self._delayed.append(a)
            a = self._delayed.popleft()
        ctrl = self.data.ctrl
        u_old = ctrl.copy()
        self.robot.apply_action(a)
        # The new targets are ramped in over the control period (TARGET_RAMP_CHUNKS equal parts), so
        # the servos follow a smooth ramp instead of a 40 ms staircase that would hit the force limits.
        n = self._ramp_chunks
        self._ramp = u_old + ((ctrl - u_old) / n) * self._ramp_parts if n > 1 else None  # (n, nu)

    def advance(self) -> None:
        """The physics of one control period (MuJoCo only: it releases the GIL)."""
        ramp = self._ramp
        if ramp is None:
            mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
            return
        ctrl = self.data.ctrl
        sub = self.frame_skip // len(ramp)
        for u in ramp:  # u_old + du * k, k = 1..n
            ctrl[:] = u
            mujoco.mj_step(self.model, self.data, nstep=sub)

    def outcome(self) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Observation, reward, terminated, truncated and info of the step just advanced."""
        truncated = False
        if self.version >= 1:
            truncated = self._physics_went_unstable()
        obs, info = self._observe()
        if self.version >= 1:
            info["physics_unstable"] = truncated
        if self.reward_type == "sparse":  # what compute_reward gives, without recomputing the distance
            reward = info["is_success"] - 1.0
        else:
            reward = 0.0
            for term, v in self.task.compute_terms(obs["achieved_goal"], obs["desired_goal"], info).items():
                info[f"reward_{term}"] = float(v)
                reward += float(v)
        if self.render_mode == "human":
            self.render()
        return obs, reward, False, truncated, info

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        self.check_reset_options(options)
        super(MujocoEnv, self).reset(seed=seed)  # gymnasium.Env.reset: seeds self.np_random
        if self.randomizer is not None:  # first: mj_setConst uses the data as scratch
            self.randomization = self.randomizer.draw(self.np_random)
        mujoco.mj_resetData(self.model, self.data)
        self._unstable_warnings = 0  # the counters start again at mj_resetData
        self.robot.reset()
        self.task.reset(self.np_random, options)
        mujoco.mj_forward(self.model, self.data)
        self._delayed.clear()
        if self.randomizer is not None and self.randomizer.latency:  # the first steps hold the home targets
            self._delayed.extend(self.robot.hold_action() for _ in range(self.randomizer.latency))
        obs, info = self._observe()
        if self.version >= 1:
            info["physics_unstable"] = False  # the same key as every step's
        if self.render_mode == "human":
            self.render()
        return obs, info

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> Any:
        """Reward for (batches of) goals, as HER needs: (..., goal_size), (..., goal_size), info(s) -> (...)."""
        r = self.task.compute_reward(np.asarray(achieved_goal), np.asarray(desired_goal), info)
        return r

    def compute_terminated(self, achieved_goal: Any, desired_goal: Any, info: Any) -> bool:
        return False

    def compute_truncated(self, achieved_goal: Any, desired_goal: Any, info: Any) -> bool:
        return False

    def reset_model(self) -> dict[str, np.ndarray]:  # type: ignore[override]  # MujocoEnv's hook; reset() does the work
        return self._observe()[0]

    def set_reset_distribution(self, **distribution: Any) -> dict[str, Any]:
        """Draw the next resets from another distribution of the task's (e.g. a curriculum's stage; the
        registered one where an argument is None or left out); a bad argument raises and changes nothing.
        Through a vector env: ``env_method("set_reset_distribution", ...)``."""
        setter = getattr(self.task, "set_reset_distribution", None)
        if setter is None:
            raise GantryValueError(f"task {self.task.name!r} has no reset distribution to set")
        valid = list(inspect.signature(setter).parameters)
        unknown = sorted(set(distribution) - set(valid))
        if unknown:
            raise unknown_names("reset distribution argument(s)", unknown, valid, f" of task {self.task.name!r}")
        result: dict[str, Any] = setter(**distribution)
        return result

    def check_reset_options(self, options: Mapping[str, Any] | None) -> None:
        """Raise GantryValueError if ``reset(options=...)`` would fail; changes nothing."""
        if options is None:
            return
        if not isinstance(options, Mapping):
            raise GantryValueError(f"options must be a dict; got {type(options).__name__}")
        valid = self.task.option_keys
        unknown = sorted(set(options) - set(valid))
        if unknown:
            raise unknown_names("reset option(s)", unknown, valid)
        self.task.check_options(options)

    # --- internals -----------------------------------------------------------------------------
    def _physics_went_unstable(self) -> bool:
        """Whether MuJoCo met a bad state in the last step (and, doing so, reset the data by itself).

        MuJoCo's warning counters (``data.warning``) count since the last ``mj_resetData``; a counter
        that grew during the step means the state the episode goes on from is not the one it stepped.
        """
        n = int(self.data.warning.number[_UNSTABLE_INDEX].sum())
        if n <= self._unstable_warnings:
            return False
        self._unstable_warnings = n
        _LOG.warning(
            "physics went unstable (MuJoCo %s): it reset the simulation state by itself; the episode is "
            "truncated with info['physics_unstable'] = True",
            ", ".join(mujoco.mjtWarning(w).name for w in UNSTABLE_WARNINGS if self.data.warning[w].number),
        )
        return True

    def _observe(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        sim = self.sim
        q = sim.q.copy()
        qd = sim.qd
        T_world_tcp, J_tcp = self.robot.measured_kinematics()
        p_tcp = T_world_tcp[:3, 3].copy()
        o = np.empty(self._n_obs)
        self.robot.observe(o, q, qd, T_world_tcp, J_tcp)
        self.task.observe(o, p_tcp)
        achieved = self.task.achieved_goal(p_tcp)
        desired = self.task.goal.copy()
        info = self.task.step_info(o, achieved)
        d = achieved - desired
        info["distance"] = math.sqrt(float(d @ d))
        info["is_success"] = self.task.success(achieved, desired, info)
        if self.randomizer is not None:  # noise on what is returned; the reward and info saw the true state
            noise = self.randomizer.noise(self.np_random)
            if noise is not None:
                o += noise
        obs = {"observation": o, "achieved_goal": achieved, "desired_goal": desired}
        if self.camera_observer is not None:
            obs.update(self.camera_observer.observe(self.data))
        return obs, info

    def close(self) -> None:
        if self.camera_observer is not None:
            self.camera_observer.close()
            self.camera_observer = None
        super().close()
