"""Pick and place: carry a 45 mm box from a random place on the floor to a goal far away.

This file is the whole task: the box it adds to the scene (with the pad-box contact), its observation
fields, goal sampling and reset options, the grasp test, reward terms, success and its scripted policy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from gantry_env.envs.observation import ObsField, ObsLayout
from gantry_env.envs.robot import ROBOT_OBS, WORLD_BOUND, gripper_yaw, tcp_rotation
from gantry_env.envs.tasks.base import FloatArray, Task, closeness, goal_distance, info_column
from gantry_env.errors import GantryValueError
from gantry_env.model import constants as C
from gantry_env.policies.scripted import ScriptedPolicy
from gantry_env.rotations import box_yaw, quat_from_yaw, wrap_angle

H = C.OBJECT_HALF_SIZE
#: Box and goal are drawn in this floor region [m] (x, y); box and goal at least MIN_SEPARATION apart.
FLOOR_LOW = np.array([-0.85, -0.50])
FLOOR_HIGH = np.array([0.85, 0.50])
MIN_SEPARATION = 0.5  # [m] in the floor plane: the gantry must carry the box
AIR_HEIGHT = (H + 0.04, 0.15)  # [m] box-centre heights of goals in the air (inside what the arm reaches)
AIR_GOAL_PROBABILITY = 0.5
OBJECT_LOW = np.array([*FLOOR_LOW, H])
OBJECT_HIGH = np.array([*FLOOR_HIGH, H])
GOAL_LOW = np.array([*FLOOR_LOW, H])
GOAL_HIGH = np.array([*FLOOR_HIGH, AIR_HEIGHT[1]])
LIFT_HEIGHT = 0.05  # [m] lift that earns the full lift term
#: the registered reset distribution (env arguments ``object_region``, ``goal_separation``,
#: ``air_goal_probability``, ``object_yaw_range``, ``held_start_probability`` change it, e.g. for a
#: curriculum; see :meth:`PickAndPlace.set_reset_distribution`)
DEFAULT_DISTRIBUTION: dict[str, Any] = {
    "object_region": (tuple(FLOOR_LOW), tuple(FLOOR_HIGH)),
    "goal_separation": (MIN_SEPARATION, math.inf),
    "air_goal_probability": AIR_GOAL_PROBABILITY,
    "object_yaw_range": (-math.pi, math.pi),  # v1 and later (v0's boxes lie at yaw 0)
    # the fraction of resets whose box starts held: in the closed gripper at the home height, the
    # gantry over the drawn place (the HER paper's start for pick-and-place; no registered id uses it)
    "held_start_probability": 0.0,
}
HELD_SETTLE_STEPS = 2 * C.FRAME_SKIP  # physics steps a held start settles for (the pads' squeeze)
# v2's staged dense reward: the distance scales [m] of the reach and place stages (see closeness)
REACH_SCALE = 0.1
PLACE_SCALE = 0.2

# --- the box in the scene ------------------------------------------------------------------------
# The box's contacts (it has priority over the floor, so these rule box-floor contacts): stiff
# enough that the arm pressing the pads down on it (servo torques of tens of N m) cannot sink it
# into the floor (the default 0.02 s let it sink 12 mm); time constant >= 2 timesteps.
OBJECT_SOLREF = (0.005, 1.0)
OBJECT_SOLIMP = (0.95, 0.99, 0.001)
OBJECT_SOLIMP_V1 = (0.99, 0.999, 0.001)  # v1: as stiff as the joint limits (see add_box)
OBJECT_FRICTION = (1.0, 0.05, 0.001)  # sliding, torsional, rolling: the box on the floor
OBJECT_RGBA = (0.85, 0.15, 0.15, 1.0)
OBJECT_INITIAL_POS = (0.5, 0.0, H)  # [m] where the compiled model puts it (every reset moves it)


def add_box(
    spec: mujoco.MjSpec, stiff: bool = False, suffix: str = "", pos: tuple[float, ...] = OBJECT_INITIAL_POS
) -> None:
    """Add the box (a free body) and the contacts of the pads with it to a scene spec.

    Its body, joint, geom, site and pad pairs are named ``C.BODY_OBJECT + suffix`` (and so on): a task
    with several boxes adds each with its own suffix (``"_1"``, ``"_2"``, ...) at its own ``pos`` [m].

    The pad-box contact is an explicit pair: its friction is the pads' own (the pads' material is what
    holds the box, whatever the box's friction on the floor), its solver parameters the mean of the
    pads' and the box's (what MuJoCo's default mixing of two equal-priority geoms gives; v0) or, with
    ``stiff`` (v1), the box's own. ``stiff`` also gives the box the impedance of the joint limits
    (``OBJECT_SOLIMP_V1``): in v1 the arm can ram the box into the frame and the floor with its full
    torque, and with v0's contacts a pad sank 5-7 mm into the box and a box corner 7.6 mm into the
    floor (random-action fuzz, 100,000 steps); with these the deepest overlap is under 2.5 mm.
    """
    geom_name = C.GEOM_OBJECT + suffix
    body = spec.worldbody.add_body(name=C.BODY_OBJECT + suffix, pos=list(pos))
    body.add_freejoint(name=C.JOINT_OBJECT + suffix)
    body.add_geom(
        name=geom_name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[H, H, H],
        mass=C.OBJECT_MASS,
        rgba=list(OBJECT_RGBA),
        contype=C.OBJECT_CONTYPE,
        conaffinity=C.OBJECT_CONAFFINITY,
        condim=4,
        friction=list(OBJECT_FRICTION),
        priority=1,
        solref=list(OBJECT_SOLREF),
        solimp=[*(OBJECT_SOLIMP_V1 if stiff else OBJECT_SOLIMP), 0.5, 2.0],
    )
    body.add_site(name=C.SITE_OBJECT + suffix, size=[0.004, 0.005, 0.005], group=4)
    box = spec.geom(geom_name)
    for pad_name in C.PAD_GEOMS:
        pad = spec.geom(pad_name)
        slide, spin, roll = (float(v) for v in pad.friction)
        spec.add_pair(
            name=f"{pad_name}_{geom_name}",
            geomname1=pad_name,
            geomname2=geom_name,
            condim=max(int(pad.condim), int(box.condim)),
            friction=[slide, slide, spin, roll, roll],
            solref=list(box.solref if stiff else 0.5 * (np.asarray(pad.solref) + np.asarray(box.solref))),
            solimp=list(box.solimp if stiff else 0.5 * (np.asarray(pad.solimp) + np.asarray(box.solimp))),
        )


# --- observation ---------------------------------------------------------------------------------
_V, _A = 50.0, 500.0  # [m/s], [rad/s]: generous bounds


def box_fields(prefix: str, what: str = "box") -> list[ObsField]:
    """The observation fields of one box (``<prefix>_pos``, ``_quat``, ``_linvel``, ``_angvel``, ``_rel_tcp``),
    described as ``what``: the one layout of a box, written by :func:`observe_box`."""
    return [
        ObsField(f"{prefix}_pos", 3, -WORLD_BOUND, WORLD_BOUND, "m", f"{what} position"),
        ObsField(f"{prefix}_quat", 4, -1.0, 1.0, "", f"{what} orientation, quaternion (w ≥ 0)"),
        ObsField(f"{prefix}_linvel", 3, -_V, _V, "m/s", f"{what} linear velocity"),
        ObsField(f"{prefix}_angvel", 3, -_A, _A, "rad/s", f"{what} angular velocity"),
        ObsField(
            f"{prefix}_rel_tcp", 3, -2 * WORLD_BOUND, 2 * WORLD_BOUND, "m", f"{what} position relative to the tcp"
        ),
    ]


def observe_box(obs: FloatArray, layout: ObsLayout, prefix: str, qpos: FloatArray, qvel: FloatArray,
                p_tcp: FloatArray) -> None:  # fmt: skip
    """Write one box's :func:`box_fields` into ``obs`` from its free joint's ``qpos`` (7,: position,
    quaternion w, x, y, z) and ``qvel`` (6,: linear, angular); the quaternion with w >= 0 (one of the two
    equal ones)."""
    obs[layout[f"{prefix}_pos"]] = qpos[:3]
    obs[layout[f"{prefix}_quat"]] = qpos[3:7] if qpos[3] >= 0 else -qpos[3:7]
    obs[layout[f"{prefix}_linvel"]] = qvel[:3]
    obs[layout[f"{prefix}_angvel"]] = qvel[3:6]
    obs[layout[f"{prefix}_rel_tcp"]] = qpos[:3] - p_tcp


PICK_AND_PLACE_FIELDS = ObsLayout(box_fields("object"))
PICK_AND_PLACE_OBS = ROBOT_OBS + PICK_AND_PLACE_FIELDS  # v0's whole observation


def grasped(rel_tcp: FloatArray, opening: Any) -> np.ndarray:
    """The one grasp test: the box sits between the fingertip pads and they close on it.

    ``rel_tcp`` (..., 3) box centre minus tcp [m] in the tcp frame (the pads close along its y axis),
    ``opening`` (...) distance between the pads [m]; both come from the observation (:func:`grasp_from_obs`),
    so the reward, the info, the scripted policy and the learned policies' features all use this test,
    at any gripper yaw. Returns (...) bool.
    """
    r = np.abs(rel_tcp)
    return (r[..., 0] < 0.015) & (r[..., 1] < 0.015) & (r[..., 2] < 0.02) & (np.asarray(opening) < 2 * H + 0.003)


def is_grasped(rel_tcp: FloatArray, opening: float) -> bool:
    """:func:`grasped` of one box: ``rel_tcp`` (3,), ``opening`` a number."""
    return bool(grasped(rel_tcp, opening))


def grasp_from_obs(layout: ObsLayout, obs: FloatArray) -> bool:
    """:func:`is_grasped` of an observation vector of ``layout``."""
    rel_tcp = tcp_rotation(layout, obs).T @ layout.get(obs, "object_rel_tcp")
    return is_grasped(rel_tcp, float(layout.get(obs, "gripper_opening")[0]))


# --- scripted policy -----------------------------------------------------------------------------
APPROACH_HEIGHT = 0.09  # [m] tcp height above a box before descending onto it (the rack's and the stack's too)
CARRY_HEIGHT = 0.10  # [m] box-centre height while carrying
XY_ALIGN = 0.006  # [m] horizontal alignment before descending / lowering
NEAR_GOAL = 0.03  # [m] horizontal box-to-goal distance under which the box is lined up, not lifted
PLACE_TOLERANCE = 0.008  # [m] box-to-goal distance at which a floor goal is released
DONE_TOLERANCE = 0.02  # [m] a released box this close to a floor goal is left there (the rack's too)
YAW_ALIGN = 0.03  # [rad] gripper-to-box yaw error under which the gripper descends (v1)


class ScriptedPickAndPlace(ScriptedPolicy):
    """Approach, descend, grasp, lift, carry with the gantry, place or hold.

    Stateless: every decision is a function of the current observation, so the policy recovers from
    any state, which is what a teacher needs.
    """

    obs = PICK_AND_PLACE_OBS
    gates = {"xy_align": XY_ALIGN, "yaw_align": YAW_ALIGN, "place_tolerance": PLACE_TOLERANCE}

    def plan(self, obs: dict[str, FloatArray]) -> tuple[FloatArray, float]:
        xy_align = self.gate["xy_align"]
        o = obs["observation"]
        layout = self.obs
        goal = np.asarray(obs["desired_goal"], dtype=np.float64)
        p = layout.get(o, "tcp_pos")
        opening = float(layout.get(o, "gripper_opening")[0])
        b = layout.get(o, "object_pos")
        rel = b - p
        floor_goal = goal[2] < H + 0.01
        to_goal = goal - b
        if grasp_from_obs(layout, o):
            if floor_goal and np.linalg.norm(to_goal) < self.gate["place_tolerance"]:
                return p.copy(), 1.0  # placed: release where it stands
            d_xy = float(np.linalg.norm(to_goal[:2]))
            if d_xy > NEAR_GOAL:  # travel at the carry height (lift first if low)
                if b[2] < CARRY_HEIGHT - 0.03 and goal[2] < CARRY_HEIGHT:
                    target_b = np.array([b[0], b[1], CARRY_HEIGHT])
                else:
                    target_b = np.array([goal[0], goal[1], max(CARRY_HEIGHT, goal[2])])
            elif d_xy > xy_align:  # near: line up over the goal without going lower
                target_b = np.array([goal[0], goal[1], max(b[2], goal[2])])
            else:
                target_b = goal
            return target_b - rel, -1.0
        if floor_goal and np.linalg.norm(to_goal) < DONE_TOLERANCE:
            return np.array([b[0], b[1], b[2] + APPROACH_HEIGHT]), 1.0  # done: retreat upwards, open
        if opening < 2 * H - 0.005:  # closed on nothing: open and go back up
            return np.array([p[0], p[1], b[2] + APPROACH_HEIGHT]), 1.0
        aligned = self.yaw_aligned(obs)
        if np.linalg.norm(rel[:2]) > xy_align or not aligned:
            near = np.linalg.norm(rel[:2]) <= 0.03 and aligned
            z = max(p[2], b[2] + 0.03) if near else b[2] + APPROACH_HEIGHT
            return np.array([b[0], b[1], z]), 1.0
        if rel[2] < -0.004:  # above the box: descend with the fingers open
            return b.copy(), 1.0
        return b.copy(), -1.0  # at the box: close

    def plan_yaw(self, obs: dict[str, FloatArray]) -> float:
        """v1: the box's yaw, the nearest of its four equivalent quarter turns to the gripper's yaw;
        holding it, the gripper keeps its yaw."""
        o = obs["observation"]
        layout = self.obs
        now = gripper_yaw(tcp_rotation(layout, o))
        if grasp_from_obs(layout, o):
            return now
        theta = box_yaw(layout.get(o, "object_quat"))
        quarter = 0.5 * math.pi
        return theta + quarter * round(wrap_angle(now - theta) / quarter)


# --- the task ------------------------------------------------------------------------------------
def _pair(value: Any) -> tuple[float, ...]:
    """``value``'s numbers as floats (a pair when it is one), or () when it is no sequence of numbers."""
    try:
        return tuple(float(v) for v in value)
    except (TypeError, ValueError):
        return ()


def check_distribution(
    object_region: Any = None,
    goal_separation: Any = None,
    air_goal_probability: Any = None,
    object_yaw_range: Any = None,
    held_start_probability: Any = None,
) -> dict[str, Any]:
    """The reset distribution's arguments checked (None: the registered value); a GantryValueError says
    what was wrong and what is valid."""
    out = dict(DEFAULT_DISTRIBUTION)
    if object_region is not None:
        try:
            region = np.asarray(object_region, dtype=np.float64)
        except (TypeError, ValueError):
            region = np.full(1, np.nan)
        if (
            region.shape != (2, 2)
            or not np.isfinite(region).all()
            or np.any(region[0] > region[1])
            or np.any(region[0] < FLOOR_LOW - 1e-9)
            or np.any(region[1] > FLOOR_HIGH + 1e-9)
        ):
            raise GantryValueError(
                "object_region must be ((x_low, y_low), (x_high, y_high)) [m] with low <= high inside the floor "
                f"region {FLOOR_LOW.tolist()} .. {FLOOR_HIGH.tolist()}; got {object_region!r}"
            )
        out["object_region"] = (tuple(region[0].tolist()), tuple(region[1].tolist()))
    if goal_separation is not None:
        sep = _pair(goal_separation)
        if len(sep) != 2 or math.isnan(sep[0]) or math.isnan(sep[1]) or not (0.0 <= sep[0] < sep[1]):
            raise GantryValueError(
                "goal_separation must be (min, max) [m], 0 <= min < max (max may be inf), the box-to-goal "
                f"distance in the floor plane; got {goal_separation!r}"
            )
        out["goal_separation"] = sep
    for key, value in (("air_goal_probability", air_goal_probability),
                       ("held_start_probability", held_start_probability)):  # fmt: skip
        if value is None:
            continue
        try:
            prob = float(value)
        except (TypeError, ValueError):
            prob = math.nan
        if isinstance(value, bool) or not (0.0 <= prob <= 1.0):
            raise GantryValueError(f"{key} must be a number in [0, 1]; got {value!r}")
        out[key] = prob
    if object_yaw_range is not None:
        yaws = _pair(object_yaw_range)
        if len(yaws) != 2 or not (-math.pi <= yaws[0] <= yaws[1] <= math.pi):
            raise GantryValueError(
                "object_yaw_range must be (low, high) [rad], -pi <= low <= high <= pi, the box's yaw drawn "
                f"uniformly between them (yaw 0: lined up with the gripper at home); got {object_yaw_range!r}"
            )
        out["object_yaw_range"] = yaws
    return out


class PickAndPlace(Task):
    """Carry the box to the goal; dense terms (v0, v1) reach, grasp, lift, carry, place, (v2, staged)
    reach, grasp, place, success (see ``compute_terms``)."""

    name = "pick_and_place"
    max_episode_steps = 200  # the scripted controller needs at most ~115
    obs_fields = PICK_AND_PLACE_FIELDS
    reward_weights = {"reach": 1.0, "grasp": 0.25, "lift": 0.25, "carry": 1.0, "place": 1.0}
    staged_weights = {"reach": 0.25, "grasp": 0.25, "place": 0.25, "success": 0.25}
    option_keys: tuple[str, ...] = ("goal", "object")
    option_regions = {"goal": (GOAL_LOW, GOAL_HIGH), "object": (OBJECT_LOW, OBJECT_HIGH)}
    rollout_steps = 120
    rollout_grasps = True
    scripted_policy = ScriptedPickAndPlace

    @classmethod
    def example_options(cls) -> dict[str, Any]:
        return {"goal": np.array([-0.4, 0.2, 0.11]), "object": np.array([0.5, -0.3, H])}

    @classmethod
    def invalid_options(cls) -> list[tuple[str, Any]]:
        return [*super().invalid_options(), ("object-in-air", {"object": [0.0, 0.0, H + 0.1]})]

    def __init__(
        self,
        reward_type: str = "sparse",
        distance_threshold: float = 0.05,
        version: int = 0,
        object_region: Any = None,
        goal_separation: Any = None,
        air_goal_probability: Any = None,
        object_yaw_range: Any = None,
        held_start_probability: Any = None,
        **weights: float,
    ) -> None:
        super().__init__(reward_type, distance_threshold, version, **weights)
        self.distribution = self._checked(
            object_region, goal_separation, air_goal_probability, object_yaw_range, held_start_probability
        )
        if self.version >= 1:  # v1: boxes lie at any yaw
            self.option_keys = ("goal", "object", "object_yaw")

    def set_reset_distribution(
        self,
        object_region: Any = None,
        goal_separation: Any = None,
        air_goal_probability: Any = None,
        object_yaw_range: Any = None,
        held_start_probability: Any = None,
    ) -> dict[str, Any]:
        """Draw the next resets' box and goal from this distribution (None: the registered value of that
        argument); checked first, a bad argument changes nothing. Returns the distribution now in force."""
        self.distribution = self._checked(
            object_region, goal_separation, air_goal_probability, object_yaw_range, held_start_probability
        )
        return dict(self.distribution)

    def _checked(self, *args: Any) -> dict[str, Any]:
        dist = check_distribution(*args)
        if self.version == 0 and dist["object_yaw_range"] != DEFAULT_DISTRIBUTION["object_yaw_range"]:
            raise GantryValueError("object_yaw_range is for v1 and later: v0's boxes lie at yaw 0")
        return dist

    def build_scene(self, spec: mujoco.MjSpec) -> None:
        add_box(spec, stiff=self.version >= 1)

    def check_options(self, options: Mapping[str, Any]) -> None:
        self._option_vector(options, "object", OBJECT_LOW, OBJECT_HIGH)
        self._option_vector(options, "goal", GOAL_LOW, GOAL_HIGH)
        self._option_yaw(options)

    @staticmethod
    def _option_yaw(options: Mapping[str, Any] | None) -> float | None:
        if not options or options.get("object_yaw") is None:
            return None
        v = options["object_yaw"]
        try:
            yaw = float(v)
        except (TypeError, ValueError):
            yaw = math.nan
        if isinstance(v, bool) or not (-math.pi <= yaw < math.pi):
            raise GantryValueError(f"options['object_yaw'] must be a number in [-pi, pi) [rad]; got {v!r}")
        return yaw

    def reset(self, np_random: np.random.Generator, options: Mapping[str, Any] | None) -> None:
        obj = self._option_vector(options, "object", OBJECT_LOW, OBJECT_HIGH)
        goal = self._option_vector(options, "goal", GOAL_LOW, GOAL_HIGH)
        yaw = self._option_yaw(options)
        dist = self.distribution
        if obj is None:
            low, high = dist["object_region"]
            obj = np.array([*np_random.uniform(low, high), H])
        if self.version >= 1 and yaw is None:
            yaw = float(np_random.uniform(*dist["object_yaw_range"]))
        if goal is None:
            xy = self._draw_goal_xy(np_random, obj[:2], *dist["goal_separation"])
            z = np_random.uniform(*AIR_HEIGHT) if np_random.uniform() < dist["air_goal_probability"] else H
            goal = np.array([*xy, z])
        self.goal = goal
        p_held = dist["held_start_probability"]
        if p_held > 0.0 and np_random.uniform() < p_held:  # no draw at 0: the registered ids' streams
            self._start_held(obj[:2])
        elif yaw is None:
            self.sim.set_object_pose(obj)  # v0: at yaw 0
        else:
            self.sim.set_object_pose(obj, quat_from_yaw(yaw))
        self.sim.set_target_marker(goal)

    def _start_held(self, xy: FloatArray) -> None:
        """The gantry over ``xy`` (the arm at home), the box between the closed pads, lined up with them;
        then HELD_SETTLE_STEPS of physics so that the pads squeeze it."""
        sim = self.sim
        q = sim.q.copy()
        T_world_tcp, _ = sim.tcp_pose_and_jacobian(q)
        q[:2] += xy - T_world_tcp[:2, 3]  # the gantry's axes move the tcp in x and y, nothing else
        q[:2] = np.clip(q[:2], C.Q_LOWER[:2], C.Q_UPPER[:2])
        sim.data.qpos[sim.qpos_adr] = q
        sim.set_q_ref(q)
        T_world_tcp, _ = sim.tcp_pose_and_jacobian(q)  # over the place, or as near as the rails allow
        sim.set_object_pose(T_world_tcp[:3, 3], quat_from_yaw(gripper_yaw(T_world_tcp[:3, :3])))
        sim.data.qpos[sim.finger_qpos_adr] = H  # each pad on a face of the box
        sim.set_gripper_ref(C.FINGER_RANGE[0])  # closing: the servo squeezes
        mujoco.mj_step(sim.model, sim.data, nstep=HELD_SETTLE_STEPS)

    @staticmethod
    def _draw_goal_xy(np_random: np.random.Generator, box_xy: FloatArray, low: float, high: float) -> FloatArray:
        """(2,) a goal in the floor region whose distance to the box is in [low, high] [m].

        With no upper bound (the registered distribution): uniform over the floor region, drawn again
        while too near (1000 draws at most). With one: uniform over the ring around the box, drawn
        again while off the floor region (the box's own place, the ring's centre, is always on it).
        """
        if math.isinf(high):
            for _ in range(1000):
                xy = np_random.uniform(FLOOR_LOW, FLOOR_HIGH)
                if np.linalg.norm(xy - box_xy) >= low:
                    break
            return xy
        for _ in range(1000):
            r = math.sqrt(np_random.uniform(low * low, high * high))
            a = np_random.uniform(-math.pi, math.pi)
            xy = box_xy + r * np.array([math.cos(a), math.sin(a)])
            if np.all(xy >= FLOOR_LOW) and np.all(xy <= FLOOR_HIGH):
                return xy
        return np.clip(xy, FLOOR_LOW, FLOOR_HIGH)

    def observe(self, obs: FloatArray, p_tcp: FloatArray) -> None:
        observe_box(obs, self.obs, "object", self.sim.object_qpos, self.sim.object_qvel, p_tcp)

    def achieved_goal(self, p_tcp: FloatArray) -> FloatArray:
        return self.sim.object_qpos[:3].copy()

    def step_info(self, obs: FloatArray, achieved: FloatArray) -> dict[str, Any]:
        layout = self.obs
        rel = layout.get(obs, "object_rel_tcp")
        grasped = grasp_from_obs(layout, obs)
        if self.staged:
            return {"grasped": float(grasped), "tcp_distance": math.sqrt(float(rel @ rel))}
        w = self.weights
        lift = min(max((achieved[2] - H) / LIFT_HEIGHT, 0.0), 1.0) if grasped else 0.0
        return {
            "grasped": float(grasped),
            "reward_reach": -w["reach"] * math.sqrt(float(rel @ rel)),
            "reward_grasp": w["grasp"] * float(grasped),
            "reward_lift": w["lift"] * lift,
        }

    def compute_terms(self, achieved_goal: FloatArray, desired_goal: FloatArray, info: Any) -> dict[str, FloatArray]:
        """reach -w|box - tcp|; grasp +w while held; lift +w * lifted fraction of 5 cm while held;
        carry -w|box - goal| while held; place -w|box - goal|."""
        d = goal_distance(achieved_goal, desired_goal)
        shape = d.shape
        grasped = info_column(info, "grasped", shape)
        if self.staged:
            return self.staged_terms(d, grasped, info_column(info, "tcp_distance", shape))
        return {
            "reach": info_column(info, "reward_reach", shape),
            "grasp": info_column(info, "reward_grasp", shape),
            "lift": info_column(info, "reward_lift", shape),
            "carry": -self.weights["carry"] * grasped * d,
            "place": -self.weights["place"] * d,
        }

    def staged_terms(self, d: FloatArray, grasped: FloatArray, tcp_distance: FloatArray) -> dict[str, FloatArray]:
        """v2's staged reward, each stage bounded in [0, w] and full once a later stage is reached:
        reach w * closeness(|box - tcp|, 0.1 m) (full while held or placed); grasp w while held (or
        placed); place w * closeness(|box - goal|, 0.2 m) while held (full on success); success w on
        success. Defaults 0.25 each: the reward is in [0, 1], below 0.25 before the grasp, at least 0.5
        while held, 1 on success, so every stage of the way scores above the one before it."""
        w = self.weights
        done = self.success_from_distance(d)
        held = np.maximum(grasped, done)
        return {
            "reach": w["reach"] * np.where(held > 0, 1.0, closeness(tcp_distance, REACH_SCALE)),
            "grasp": w["grasp"] * held,
            "place": w["place"] * np.where(done > 0, 1.0, grasped * closeness(d, PLACE_SCALE)),
            "success": w["success"] * done,
        }
