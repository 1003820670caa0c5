"""Stack: put 2 (or 3) 45 mm boxes, lying at random places and yaws, one on top of the other on a target.

This file is the whole task: the boxes it adds to the scene (each with its pad-box contacts), its
observation fields, goal sampling and reset options, reward terms, success and its scripted policy.
Box 0 goes at the bottom, on the target footprint; box k on box k-1. v1 and later (collisions, any yaw).

The dense reward, v1: reach, grasp, lift, carry, place, released, standing (see ``Stack.compute_terms``).
v2 (``staged_weights``): staged, box by box in order, each term bounded in [0, its weight] and full
once a later stage is reached; with s the boxes stacked from the bottom (each within the threshold of
its place and not held) and k = s the box to move now:

- ``reach`` 0.2: (s + closeness(|box k - tcp|, 0.1 m)) / n, box k's part full while it is held;
- ``grasp`` 0.2: (s + [box k held]) / n;
- ``place`` 0.2: (s + [box k held] x closeness(|box k - its place|, 0.2 m)) / n;
- ``stacked`` 0.2: s / n;
- ``released`` 0.2: once every box is stacked (s = n: in place, none held).

``closeness(d, scale) = 1 - (2/pi) atan(d / scale)`` (tasks.base). The reward lies in [0, 1]: with
s boxes stacked it is at least 0.8 s / n, going for box s below (0.8 s + 0.2) / n, holding it at least
(0.8 s + 0.4) / n and below (0.8 s + 0.6) / n, so every stage of the expert's way (reach, grasp, carry
to its place and let go of each box in turn) scores above the one before it; 1 once the last box is let
go in place, so on every success. The last term leaves out the success's rest condition: the boxes come
to rest a few steps later, and as the expert's fingers leave the top box its speed can come back over
0.05 m/s for one step, which under a success term would cost the expert 0.2 for it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import mujoco
import numpy as np

from gantry_env.envs.observation import ObsField, ObsLayout
from gantry_env.envs.robot import ROBOT_OBS_V1, WORLD_BOUND, gripper_yaw, robot_obs, tcp_rotation, tcp_rotations
from gantry_env.envs.tasks.base import FloatArray, Task, closeness, info_column
from gantry_env.envs.tasks.pick_and_place import (
    APPROACH_HEIGHT,
    FLOOR_HIGH,
    FLOOR_LOW,
    OBJECT_INITIAL_POS,
    PLACE_SCALE,
    REACH_SCALE,
    ScriptedPickAndPlace,
    add_box,
    box_fields,
    grasped,
    is_grasped,
    observe_box,
)
from gantry_env.errors import GantryValueError
from gantry_env.model import constants as C
from gantry_env.policies.scripted import ScriptedPolicy
from gantry_env.rotations import box_yaw, quarter_turn, quat_from_yaw

H = C.OBJECT_HALF_SIZE
N_BOXES = (2, 3)  # the valid values of the env argument n_boxes
MIN_BOX_SEPARATION = 0.16  # [m] between box centres on the floor: the open gripper (80 mm) meets one box only
MIN_TARGET_SEPARATION = 0.4  # [m] from the target footprint to every box, in the floor plane
DISTANCE_THRESHOLD = 0.03  # [m] each box's default tolerance around its place in the stack
REST_SPEED = 0.05  # [m/s] a box slower than this is at rest
LIFT_HEIGHT = 0.05  # [m] lift that earns the full lift term
OBJECTS_LOW = np.array([*FLOOR_LOW, H])  # (3,) region of each box's position option [m]
OBJECTS_HIGH = np.array([*FLOOR_HIGH, H])
TARGET_LOW = np.array([*FLOOR_LOW, 0.0])  # (3,) region of the target footprint (its centre on the floor) [m]
TARGET_HIGH = np.array([*FLOOR_HIGH, 0.0])


def box_name(k: int) -> str:
    """Name of box ``k``'s body, geom and observation fields: ``object`` (box 0), ``object_1``, ..."""
    return C.BODY_OBJECT if k == 0 else f"{C.BODY_OBJECT}_{k}"


def stack_targets(target: FloatArray, n: int) -> FloatArray:
    """(..., 3 n) centres [m] of the n boxes stacked on the footprint ``target`` (..., 3), box 0 at the bottom."""
    t = np.asarray(target, dtype=np.float64)
    return np.concatenate(
        [np.stack([t[..., 0], t[..., 1], np.full(t.shape[:-1], (2 * k + 1) * H)], axis=-1) for k in range(n)], axis=-1
    )


# --- observation ---------------------------------------------------------------------------------


def stack_fields(n: int) -> ObsLayout:
    """The task's fields for ``n`` boxes: each box's pose, velocity, position relative to the tcp; the target."""
    fields = []
    for k in range(n):
        fields += box_fields(box_name(k), f"box {k}")
    fields.append(ObsField("target_pos", 3, -WORLD_BOUND, WORLD_BOUND, "m", "target footprint centre (on the floor)"))
    return ObsLayout(fields)


def n_boxes_of(layout: ObsLayout) -> int:
    """How many boxes an observation layout of this task has."""
    n = 0
    while f"{box_name(n)}_pos" in layout:
        n += 1
    return n


def grasped_box(layout: ObsLayout, obs: FloatArray, k: int) -> bool:
    """:func:`is_grasped` of box ``k`` of an observation vector of ``layout``."""
    rel_tcp = tcp_rotation(layout, obs).T @ layout.get(obs, f"{box_name(k)}_rel_tcp")
    return is_grasped(rel_tcp, float(layout.get(obs, "gripper_opening")[0]))


def grasped_boxes(layout: ObsLayout, obs: FloatArray) -> np.ndarray:
    """(B, n) :func:`grasped` of every box of a batch of observation vectors (B, size) of ``layout``."""
    R = tcp_rotations(layout, obs)  # (B, 3, 3)
    opening = layout.get(obs, "gripper_opening")[:, 0]
    rels = [layout.get(obs, f"{box_name(k)}_rel_tcp") for k in range(n_boxes_of(layout))]
    return np.stack([grasped(np.einsum("bji,bj->bi", R, rel), opening) for rel in rels], axis=1)


# --- scripted policy -----------------------------------------------------------------------------
CARRY_HEIGHT = 0.10  # [m] lowest box-centre height while carrying (clears the boxes on the floor)
CARRY_CLEARANCE = 0.05  # [m] carried box centre at least this far above its place in the stack
TRAVEL_CLEARANCE = 0.06  # [m] open gripper's tcp at least this far above the highest box top while travelling
NEAR = 0.03  # [m] horizontal distance under which the gripper lines up without going higher
FUNNEL_YAW = 0.1  # [m/rad] a yaw error counts as this much horizontal misalignment in the funnel (gate)
DONE_TOLERANCE = 0.022  # [m] a released box this close to its place in the stack counts as stacked (its own value)


def release_place(places: FloatArray, boxes: FloatArray, k: int) -> FloatArray:
    """(..., 3) where box ``k`` is released: over the footprint (``places`` (..., n, 3), its stack targets),
    resting on box k-1 as it stands (``boxes`` (..., n, 3), their centres) [m]."""
    p = np.array(places[..., k, :], dtype=np.float64)
    if k > 0:
        p[..., 2] = boxes[..., k - 1, 2] + 2 * H
    return p


def phase_rule(grasps: Sequence[bool], near: Sequence[bool]) -> tuple[int | None, int | None, list[bool]]:
    """The stacking's phase from each box's grasp test and whether it lies within ``DONE_TOLERANCE`` of its
    place: (the box held (the first grasped) or None, the box to go for next (the lowest not yet stacked)
    or None, whether each box is stacked (near its place and not held))."""
    n = len(near)
    held = next((k for k in range(n) if grasps[k]), None)
    stacked = [bool(near[k]) and held != k for k in range(n)]
    nxt = next((k for k in range(n) if not all(stacked[: k + 1])), None)
    return held, nxt, stacked


def stack_phase(layout: ObsLayout, obs: FloatArray) -> tuple[int | None, int | None, list[bool]]:
    """:func:`phase_rule` of an observation vector of ``layout``: the scripted policy's decisions start from it."""
    n = n_boxes_of(layout)
    places = stack_targets(layout.get(obs, "target_pos"), n).reshape(n, 3)
    grasps = [grasped_box(layout, obs, k) for k in range(n)]
    near = [float(np.linalg.norm(layout.get(obs, f"{box_name(k)}_pos") - places[k])) < DONE_TOLERANCE for k in range(n)]
    return phase_rule(grasps, near)


def stack_phases(layout: ObsLayout, obs: FloatArray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`stack_phase` of a batch of observation vectors (B, size), the geometry batched: the box held
    (B,) and the box to go for next (B,) (-1: none), and whether each box is stacked (B, n)."""
    n = n_boxes_of(layout)
    places = stack_targets(layout.get(obs, "target_pos"), n).reshape(len(obs), n, 3)
    boxes = np.stack([layout.get(obs, f"{box_name(k)}_pos") for k in range(n)], axis=1)  # (B, n, 3)
    near = np.linalg.norm(boxes - places, axis=2) < DONE_TOLERANCE  # (B, n)
    phases = [phase_rule(g, r) for g, r in zip(grasped_boxes(layout, obs).tolist(), near.tolist(), strict=True)]
    held = np.array([-1 if h is None else h for h, _, _ in phases], dtype=np.int64)
    nxt = np.array([-1 if j is None else j for _, j, _ in phases], dtype=np.int64)
    return held, nxt, np.array([s for _, _, s in phases], dtype=bool).reshape(len(obs), n)


class ScriptedStack(ScriptedPolicy):
    """Pick box k (the lowest not yet stacked), carry it above the stack, place it on box k-1 at its yaw,
    release, rise, and go for the next; stateless (every decision is a function of the observation)."""

    obs = ROBOT_OBS_V1 + stack_fields(2)
    #: pick-and-place's gates (the same defaults): place_tolerance is the box-to-place distance at which
    #: a carried box is released, yaw_align also the yaw error under which a carried box is lowered; and
    #: ``funnel`` [m] (0: off): instead of switching between holding its height and descending at the
    #: alignment gates, the gripper (or the carried box) descends in proportion as it lines up, all the
    #: way once within the gates, reaching the full approach height at ``funnel`` beyond them (the
    #: decisions to grasp and release stay at the gates). On by default: with the switch, the servos' lag
    #: swinging the tcp across the 6 mm ``xy_align`` gate during a descent made a limit cycle (hold,
    #: re-align, descend) that failed 12 of 1,000 ``joints`` episodes under domain randomisation
    gates = {**ScriptedPickAndPlace.gates, "funnel": 0.02}

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._memo: tuple[bytes, dict[str, Any]] | None = None  # the last observation's _state

    def _state(self, obs: dict[str, FloatArray]) -> dict[str, Any]:
        """What the observation says (the boxes, their places, which is held, which is next); one action
        asks for it several times (plan, plan_yaw, the gates), so the last one is kept."""
        key = np.asarray(obs["observation"]).tobytes()
        if self._memo is not None and self._memo[0] == key:
            return self._memo[1]
        o = np.array(obs["observation"])  # a copy: the caller may reuse its array
        layout = self.obs
        n = n_boxes_of(layout)
        boxes = np.array([layout.get(o, f"{box_name(k)}_pos") for k in range(n)])  # (n, 3)
        yaws = [box_yaw(layout.get(o, f"{box_name(k)}_quat")) for k in range(n)]
        places = stack_targets(layout.get(o, "target_pos"), n).reshape(n, 3)
        held, nxt, _ = stack_phase(layout, o)
        state = {"o": o, "n": n, "boxes": boxes, "yaws": yaws, "places": places, "held": held, "next": nxt}
        self._memo = (key, state)
        return state

    def _place(self, s: dict[str, Any], k: int) -> FloatArray:
        return release_place(s["places"], s["boxes"], k)

    def plan(self, obs: dict[str, FloatArray]) -> tuple[FloatArray, float]:
        s = self._state(obs)
        layout, o = self.obs, s["o"]
        p = layout.get(o, "tcp_pos")
        opening = float(layout.get(o, "gripper_opening")[0])
        boxes = s["boxes"]
        k = s["held"]
        if k is not None:  # carrying box k to its place
            b = boxes[k]
            rel = b - p
            goal = self._place(s, k)
            to_goal = goal - b
            if np.linalg.norm(to_goal) < self.gate["place_tolerance"]:
                return p.copy(), 1.0  # placed: release where it stands
            carry_z = max(CARRY_HEIGHT, goal[2] + CARRY_CLEARANCE)
            d_xy = float(np.linalg.norm(to_goal[:2]))
            if d_xy > NEAR:  # lift straight up first, then travel at the carry height
                if b[2] < carry_z - 0.02:
                    target_b = np.array([b[0], b[1], carry_z])
                else:
                    target_b = np.array([goal[0], goal[1], carry_z])
            elif self.gate["funnel"] > 0.0:  # lower as the box lines up: 2 cm above its place at most
                target_b = np.array([goal[0], goal[1], goal[2] + 0.02 * self._funnel(d_xy, obs)])
            elif d_xy > self.gate["xy_align"] or not self.yaw_aligned(obs):
                target_b = np.array([goal[0], goal[1], max(b[2], goal[2] + 0.02)])
            else:
                target_b = goal
            return target_b - rel, -1.0
        top = float(np.max(boxes[:, 2])) + H  # [m] highest box top
        travel_z = top + TRAVEL_CLEARANCE
        j = s["next"]
        if j is None:  # all stacked: rise straight up, open
            return np.array([p[0], p[1], max(p[2], travel_z)]), 1.0
        b = boxes[j]
        rel = b - p
        if opening < 2 * H - 0.005:  # closed on nothing: open and go back up
            return np.array([p[0], p[1], max(p[2], b[2] + APPROACH_HEIGHT)]), 1.0
        d_xy = float(np.linalg.norm(rel[:2]))
        z = max(travel_z, b[2] + APPROACH_HEIGHT)  # [m] tcp height to approach box j at
        if self.gate["funnel"] > 0.0:
            if d_xy > NEAR + self.gate["funnel"] and p[2] < z - 0.02:  # rise straight up before moving sideways
                return np.array([p[0], p[1], z]), 1.0
            share = self._funnel(d_xy, obs)  # descend as the gripper lines up with the box
            if share > 0.0:
                return np.array([b[0], b[1], b[2] + share * (z - b[2])]), 1.0
        aligned = self.yaw_aligned(obs)
        if d_xy > self.gate["xy_align"] or not aligned:
            if d_xy <= NEAR and aligned:
                return np.array([b[0], b[1], max(p[2], b[2] + 0.03)]), 1.0
            if d_xy > NEAR and p[2] < z - 0.02:  # rise straight up before moving sideways
                return np.array([p[0], p[1], z]), 1.0
            return np.array([b[0], b[1], z]), 1.0
        if rel[2] < -0.004:  # above the box: descend with the fingers open
            return b.copy(), 1.0
        return b.copy(), -1.0  # at the box: close

    def plan_yaw(self, obs: dict[str, FloatArray]) -> float:
        """Holding box k > 0: the turn that lines it up with box k-1 (the shortest of four); going for a
        box: its yaw, the nearest of its four quarter turns to the gripper's; otherwise the gripper's."""
        s = self._state(obs)
        now = gripper_yaw(tcp_rotation(self.obs, s["o"]))
        k = s["held"]
        if k is not None:
            if k == 0:
                return now
            return now + quarter_turn(s["yaws"][k - 1] - s["yaws"][k])
        j = s["next"]
        if j is None:
            return now
        theta = s["yaws"][j]
        return now - quarter_turn(now - theta)

    def _funnel(self, d_xy: float, obs: dict[str, FloatArray]) -> float:
        """With the ``funnel`` gate: the share (0..1) of the approach height to stay up at, growing with the
        misalignment beyond the gates (horizontal [m] plus FUNNEL_YAW x yaw [rad]) over ``funnel`` [m];
        0 once lined up within them (then the expert's descent and grasp)."""
        g = self.gate
        e = max(0.0, d_xy - g["xy_align"]) + FUNNEL_YAW * max(0.0, self.yaw_error(obs) - g["yaw_align"])
        return min(1.0, e / g["funnel"])


# --- the task ------------------------------------------------------------------------------------
class Stack(Task):
    """Stack the boxes on the target in order; dense terms (v1) reach, grasp, lift, carry, place, released,
    standing, (v2, staged) reach, grasp, place, stacked, released (see the module's docstring)."""

    name = "stack"
    max_episode_steps = 600  # the scripted expert needs at most 312 steps (2 boxes), 459 (3 boxes) in 1,000 episodes
    obs_fields = stack_fields(2)
    reward_weights = {
        "reach": 1.0,
        "grasp": 0.25,
        "lift": 0.25,
        "carry": 1.0,
        "place": 1.0,
        "released": 0.25,
        "standing": 0.25,
    }
    staged_weights = {"reach": 0.2, "grasp": 0.2, "place": 0.2, "stacked": 0.2, "released": 0.2}
    option_keys: tuple[str, ...] = ("objects", "object_yaws", "target")
    option_regions = {"target": (TARGET_LOW, TARGET_HIGH)}
    rollout_steps = 300
    rollout_grasps = True
    scripted_policy = ScriptedStack

    @classmethod
    def example_options(cls) -> dict[str, Any]:  # 2 boxes (the default n_boxes)
        return {
            "objects": np.array([[0.5, -0.3, H], [0.3, 0.3, H]]),
            "object_yaws": np.array([0.3, -1.0]),
            "target": np.array([-0.4, 0.2, 0.0]),
        }

    @classmethod
    def goal_of(cls, options: Mapping[str, Any]) -> FloatArray:
        """The box centres stacked on the target's footprint, box 0 at the bottom."""
        t = np.asarray(options["target"], dtype=np.float64)
        return np.concatenate([[t[0], t[1], (2 * k + 1) * H] for k in range(len(options["objects"]))])

    @classmethod
    def moved_goal(cls, options: Mapping[str, Any]) -> dict[str, Any]:
        return dict(options, target=np.array([-0.4, -0.45, 0.0]))

    @classmethod
    def invalid_options(cls) -> list[tuple[str, Any]]:
        good = cls.example_options()
        boxes = good["objects"]
        return [
            *super().invalid_options(),
            ("goal-key", {"goal": [0.1, 0.1, 0.1]}),
            ("objects-one-box", {"objects": boxes[:1]}),
            ("objects-three-boxes", {"objects": np.vstack([boxes, [[-0.6, -0.4, H]]])}),
            ("objects-shape-2x2", {"objects": boxes[:, :2]}),
            ("objects-flat", {"objects": boxes.ravel()}),
            ("objects-nan", {"objects": np.where(np.eye(2, 3, dtype=bool), np.nan, boxes)}),
            ("objects-text", {"objects": "two boxes"}),
            ("objects-in-air", {"objects": boxes + np.array([0.0, 0.0, 0.1])}),
            ("objects-outside", {"objects": boxes + np.array([1.0, 0.0, 0.0])}),
            ("objects-touching", {"objects": np.array([[0.5, -0.3, H], [0.5 + 2 * H, -0.3, H]])}),
            ("yaws-shape", {"object_yaws": [0.1, 0.2, 0.3]}),
            ("yaws-scalar", {"object_yaws": 0.1}),
            ("yaws-pi", {"object_yaws": [0.0, np.pi]}),
            ("yaws-nan", {"object_yaws": [np.nan, 0.0]}),
            ("yaws-text", {"object_yaws": ["a", "b"]}),
            ("target-in-air", {"target": [0.0, 0.0, 0.05]}),
            ("target-near-a-box", dict(good, target=boxes[0] * np.array([1.0, 1.0, 0.0]) + np.array([0.3, 0.0, 0.0]))),
            ("good-target-bad-objects", {"target": good["target"], "objects": boxes - np.array([0.0, 0.0, 1.0])}),
        ]

    def __init__(
        self,
        reward_type: str = "sparse",
        distance_threshold: float = DISTANCE_THRESHOLD,
        version: int = 1,
        n_boxes: int = 2,
        **weights: float,
    ) -> None:
        if isinstance(n_boxes, bool) or not isinstance(n_boxes, int | np.integer) or int(n_boxes) not in N_BOXES:
            raise GantryValueError(f"n_boxes must be one of {N_BOXES}; got {n_boxes!r}")
        if version < 1:
            raise GantryValueError(f"task 'stack' needs version 1 or later (collisions, any yaw); got {version!r}")
        super().__init__(reward_type, distance_threshold, version, **weights)
        self.n = int(n_boxes)
        self.obs = robot_obs(self.version) + stack_fields(self.n)  # the robot's fields, then the n boxes'
        self.goal_size = 3 * self.n
        self.goal = np.zeros(self.goal_size)
        self.target = np.zeros(3)

    # --- scene --------------------------------------------------------------------------------
    def build_scene(self, spec: mujoco.MjSpec) -> None:
        x0, y0, z0 = OBJECT_INITIAL_POS
        for k in range(self.n):
            suffix = "" if k == 0 else f"_{k}"
            add_box(spec, stiff=True, suffix=suffix, pos=(x0, y0 + MIN_BOX_SEPARATION * k, z0))

    def bind(self, sim: Any) -> None:
        super().bind(sim)
        m = sim.model
        self.qpos_adr, self.qvel_adr = [], []
        for k in range(self.n):
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, C.JOINT_OBJECT + ("" if k == 0 else f"_{k}"))
            self.qpos_adr.append(slice(int(m.jnt_qposadr[j]), int(m.jnt_qposadr[j]) + 7))
            self.qvel_adr.append(slice(int(m.jnt_dofadr[j]), int(m.jnt_dofadr[j]) + 6))

    # --- options -----------------------------------------------------------------------------
    def check_options(self, options: Mapping[str, Any]) -> None:
        self._options(options)

    def _options(
        self, options: Mapping[str, Any] | None
    ) -> tuple[FloatArray | None, FloatArray | None, FloatArray | None]:
        n = self.n
        objects = yaws = None
        if options and options.get("objects") is not None:
            v = np.asarray(options["objects"], dtype=np.float64) if _numeric(options["objects"]) else None
            if v is None or v.shape != (n, 3) or not np.isfinite(v).all():
                raise GantryValueError(
                    f"options['objects'] must be {n} finite (x, y, z) box positions [m], shape ({n}, 3); "
                    f"got {options['objects']!r}"
                )
            if np.any(v < OBJECTS_LOW - 1e-9) or np.any(v > OBJECTS_HIGH + 1e-9):
                raise GantryValueError(
                    f"options['objects'] = {v.tolist()}: every box must lie on the floor in "
                    f"{np.round(OBJECTS_LOW, 4).tolist()} .. {np.round(OBJECTS_HIGH, 4).tolist()} [m]"
                )
            d = np.linalg.norm(v[:, None, :2] - v[None, :, :2], axis=-1) + np.eye(n) * 1e9  # (n, n)
            if d.min() < MIN_BOX_SEPARATION:
                raise GantryValueError(
                    f"options['objects']: box centres must be at least {MIN_BOX_SEPARATION} m apart; "
                    f"closest {d.min():.4f} m"
                )
            objects = v
        if options and options.get("object_yaws") is not None:
            v = np.asarray(options["object_yaws"], dtype=np.float64) if _numeric(options["object_yaws"]) else None
            if v is None or v.shape != (n,) or not (np.all(v >= -math.pi) and np.all(v < math.pi)):
                raise GantryValueError(
                    f"options['object_yaws'] must be {n} numbers in [-pi, pi) [rad]; got {options['object_yaws']!r}"
                )
            yaws = v
        target = self._option_vector(options, "target", TARGET_LOW, TARGET_HIGH)
        if target is not None and objects is not None:
            d = float(np.min(np.linalg.norm(objects[:, :2] - target[:2], axis=-1)))
            if d < MIN_TARGET_SEPARATION:
                raise GantryValueError(
                    f"options['target'] must be at least {MIN_TARGET_SEPARATION} m from every box; closest {d:.4f} m"
                )
        if target is None and objects is not None and not len(_target_places(objects)):
            raise GantryValueError(
                f"options['objects']: no place on the floor is {MIN_TARGET_SEPARATION} m from every box for the "
                "target; give the boxes closer together or give options['target']"
            )
        return objects, yaws, target

    def reset(self, np_random: np.random.Generator, options: Mapping[str, Any] | None) -> None:
        objects, yaws, target = self._options(options)
        n = self.n
        for _ in range(100):  # a target first (given or drawn), then boxes around it; redraw if crowded
            t = target if target is not None else np.array([*np_random.uniform(FLOOR_LOW, FLOOR_HIGH), 0.0])
            if objects is not None:
                if target is None and np.min(np.linalg.norm(objects[:, :2] - t[:2], axis=-1)) < MIN_TARGET_SEPARATION:
                    places = _target_places(objects)  # (k, 2) never empty: check_options saw to it
                    t = np.array([*places[np_random.integers(len(places))], 0.0])
                break
            xy: list[FloatArray] = []
            for _ in range(1000):
                c = np_random.uniform(FLOOR_LOW, FLOOR_HIGH)
                if np.linalg.norm(c - t[:2]) < MIN_TARGET_SEPARATION:
                    continue
                if any(np.linalg.norm(c - e) < MIN_BOX_SEPARATION for e in xy):
                    continue
                xy.append(c)
                if len(xy) == n:
                    break
            if len(xy) == n:
                break
        else:
            raise GantryValueError("no room for the boxes around the target")  # pragma: no cover
        boxes = objects if objects is not None else np.array([[x, y, H] for x, y in xy])
        if yaws is None:
            yaws = np_random.uniform(-math.pi, math.pi, size=n)
        self.target = t
        self.goal = stack_targets(t, n)
        d = self.sim.data
        for k in range(n):
            d.qpos[self.qpos_adr[k]] = np.concatenate([boxes[k], quat_from_yaw(float(yaws[k]))])
            d.qvel[self.qvel_adr[k]] = 0.0
        self.sim.set_target_marker(self.goal[-3:])

    # --- observation and info -------------------------------------------------------------------
    def observe(self, obs: FloatArray, p_tcp: FloatArray) -> None:
        layout = self.obs
        d = self.sim.data
        for k in range(self.n):
            observe_box(obs, layout, box_name(k), d.qpos[self.qpos_adr[k]], d.qvel[self.qvel_adr[k]], p_tcp)
        obs[layout["target_pos"]] = self.target

    def achieved_goal(self, p_tcp: FloatArray) -> FloatArray:
        d = self.sim.data
        return np.concatenate([d.qpos[self.qpos_adr[k]][:3] for k in range(self.n)])

    def step_info(self, obs: FloatArray, achieved: FloatArray) -> dict[str, Any]:
        """Goal-independent per-step facts: which box is held, each box's distance to the tcp, the fastest box."""
        layout = self.obs
        info: dict[str, Any] = {}
        held = 0.0
        speed = 0.0
        for k in range(self.n):
            b = box_name(k)
            g = float(grasped_box(layout, obs, k))
            held = max(held, g)
            info[f"grasped_{k}"] = g
            info[f"tcp_distance_{k}"] = float(np.linalg.norm(layout.get(obs, f"{b}_rel_tcp")))
            speed = max(speed, float(np.linalg.norm(layout.get(obs, f"{b}_linvel"))))
        info["grasped"] = held
        info["max_box_speed"] = speed
        return info

    # --- success and reward ---------------------------------------------------------------------
    def _box_distances(self, achieved_goal: FloatArray, desired_goal: FloatArray) -> FloatArray:
        a = np.asarray(achieved_goal, dtype=np.float64)
        g = np.asarray(desired_goal, dtype=np.float64)
        if a.shape[-1] != self.goal_size or g.shape[-1] != self.goal_size:
            raise GantryValueError(
                f"goals must have {self.goal_size} numbers in the last axis; got {a.shape} and {g.shape}"
            )
        diff = (a - g).reshape(*np.broadcast_shapes(a.shape, g.shape)[:-1], self.n, 3)
        return np.linalg.norm(diff, axis=-1)  # (..., n)

    def success_of(self, achieved_goal: FloatArray, desired_goal: FloatArray, info: Any) -> FloatArray:
        """Every box within the threshold of its place, every box at rest, the gripper holding none."""
        return self._success_at(self._box_distances(achieved_goal, desired_goal), info)

    def _success_at(self, d: FloatArray, info: Any) -> FloatArray:
        """:meth:`success_of` from the boxes' distances to their places ``d`` (..., n)."""
        shape = d.shape[:-1]
        placed = np.all(d < self.distance_threshold, axis=-1)
        rest = info_column(info, "max_box_speed", shape) < REST_SPEED
        free = info_column(info, "grasped", shape) < 0.5
        return (placed & rest & free) * 1.0

    def compute_terms(self, achieved_goal: FloatArray, desired_goal: FloatArray, info: Any) -> dict[str, FloatArray]:
        """Staged on the box k to move now (the lowest not within the threshold of its place, or the one
        held): reach -w|box k - tcp|; grasp +w while box k is held; lift +w * lifted fraction of 5 cm of
        box k while held; carry -w|box k - its place| while held; place -w * sum of every box's distance
        to its place; released +w once every box is in place and none held; standing +w on success."""
        d = self._box_distances(achieved_goal, desired_goal)  # (..., n)
        shape = d.shape[:-1]
        n = self.n
        w = self.weights
        grasped = np.stack([info_column(info, f"grasped_{k}", shape) for k in range(n)], axis=-1)  # (..., n)
        tcp_d = np.stack([info_column(info, f"tcp_distance_{k}", shape) for k in range(n)], axis=-1)
        if self.staged:
            return self.staged_terms(d, grasped, tcp_d)
        a = np.broadcast_to(np.asarray(achieved_goal, dtype=np.float64), (*shape, 3 * n)).reshape(*shape, n, 3)
        placed = d < self.distance_threshold
        stage = np.sum(np.cumprod(placed, axis=-1), axis=-1)  # (...) boxes in place from the bottom
        any_held = np.any(grasped > 0.5, axis=-1)
        held_k = np.argmax(grasped > 0.5, axis=-1)
        k = np.where(any_held, held_k, np.minimum(stage, n - 1))  # (...)
        active = any_held | (stage < n)  # something still to move
        pick = np.expand_dims(k, -1)

        def of_k(x: FloatArray) -> FloatArray:
            return np.take_along_axis(x, pick, axis=-1)[..., 0]

        held = of_k(grasped) * active
        lift = np.clip((of_k(a[..., 2]) - H) / LIFT_HEIGHT, 0.0, 1.0) * held
        all_placed = np.all(placed, axis=-1)
        return {
            "reach": -w["reach"] * of_k(tcp_d) * active,
            "grasp": w["grasp"] * held,
            "lift": w["lift"] * lift,
            "carry": -w["carry"] * held * of_k(d),
            "place": -w["place"] * np.sum(d, axis=-1),
            "released": w["released"] * (all_placed & ~any_held),
            "standing": w["standing"] * self._success_at(d, info),
        }

    def staged_terms(self, d: FloatArray, grasped: FloatArray, tcp_distance: FloatArray) -> dict[str, FloatArray]:
        """v2's staged reward (the module's docstring) from each box's distance to its place ``d``, grasp
        test ``grasped`` and distance to the tcp ``tcp_distance`` (..., n)."""
        w = self.weights
        n = self.n
        stacked = (d < self.distance_threshold) & (grasped < 0.5)  # (..., n)
        s = np.sum(np.cumprod(stacked, axis=-1), axis=-1)  # (...) boxes stacked from the bottom
        todo = s < n
        pick = np.expand_dims(np.minimum(s, n - 1), -1)  # box k = s, the one to move now

        def of_k(x: FloatArray) -> FloatArray:
            return np.take_along_axis(x, pick, axis=-1)[..., 0]

        held = (of_k(grasped) > 0.5) & todo
        reach = np.where(held, 1.0, closeness(of_k(tcp_distance), REACH_SCALE)) * todo
        return {
            "reach": w["reach"] * ((s + reach) / n),
            "grasp": w["grasp"] * ((s + held) / n),
            "place": w["place"] * ((s + held * closeness(of_k(d), PLACE_SCALE)) / n),
            "stacked": w["stacked"] * (s / n),
            "released": w["released"] * (s == n),
        }


def _target_places(objects: FloatArray, step: float = 0.02) -> FloatArray:
    """(k, 2) floor points on a ``step`` [m] grid at least MIN_TARGET_SEPARATION from every box of ``objects`` (n, 3).

    Never empty for 3 boxes or fewer: three 0.4 m discs (1.51 m²) cannot cover the 1.7 m x 1.0 m floor."""
    xs = np.arange(FLOOR_LOW[0], FLOOR_HIGH[0] + 1e-9, step)
    ys = np.arange(FLOOR_LOW[1], FLOOR_HIGH[1] + 1e-9, step)
    grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)  # (k, 2)
    d = np.linalg.norm(grid[:, None, :] - objects[None, :, :2], axis=-1).min(axis=1)  # (k,)
    return grid[d >= MIN_TARGET_SEPARATION]


def _numeric(v: Any) -> bool:
    """Whether ``v`` converts to a float array (no text, no None inside)."""
    try:
        a = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        return False
    return a.dtype == np.float64
