"""Scripted Jacobian-IK policies: the baseline learned policies are judged against, and their teacher.

They act only through ``env.step`` in the env's own action space and read only the observation (plus
the env's public constants: the action scaling, the box size), so they compare fairly with a learned
policy. Every motion goes through the analytic kinematics: the tcp of the servo targets is
``fk(q_ref)`` (``q_ref`` is observed), the ``"ee"`` action is the clipped Cartesian displacement to the
next waypoint, and the ``"joints"`` action is the same displacement turned into joint displacements
by the whole-gantry differential IK.

Pick-and-place (stateless: every decision is a function of the current observation, so the policy
recovers from any state, which is what a teacher needs): approach above the box, descend, close,
lift to the carry height, carry across with the gantry, then either lower onto a floor goal and
release, or hold the box at a goal in the air.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from gantry_env import kinematics
from gantry_env.envs import OBS_SLICES, ROBOT_OBS_SIZE
from gantry_env.envs.robot import Q_REF_LOWER, Q_REF_UPPER
from gantry_env.envs.tasks.pick_and_place import PickAndPlace
from gantry_env.errors import GantryValueError
from gantry_env.kinematics.ik import Q_HOME, R_WORLD_TCP_DOWN, differential_ik_step
from gantry_env.model import constants as C

FloatArray = NDArray[np.float64]
H = C.OBJECT_HALF_SIZE
APPROACH_HEIGHT = 0.09  # [m] tcp height above the box before descending
CARRY_HEIGHT = 0.10  # [m] box-centre height while carrying
XY_ALIGN = 0.006  # [m] horizontal alignment before descending / lowering
NEAR_GOAL = 0.03  # [m] horizontal box-to-goal distance under which the box is lined up, not lifted
PLACE_TOLERANCE = 0.008  # [m] box-to-goal distance at which a floor goal is released
DONE_TOLERANCE = 0.02  # [m] a released box this close to a floor goal is left there


def _slice(name: str) -> slice:
    s = PickAndPlace.OBS_SLICES[name]
    return slice(ROBOT_OBS_SIZE + s.start, ROBOT_OBS_SIZE + s.stop)


class ScriptedPolicy:
    """Base: turns a desired tcp position and gripper command into an action of the env's type."""

    def __init__(self, control_type: str = "ee") -> None:
        if control_type not in ("ee", "joints"):
            raise GantryValueError(f"control_type must be 'ee' or 'joints'; got {control_type!r}")
        self.control_type = control_type
        self.q_home = Q_HOME
        self.R_down = R_WORLD_TCP_DOWN
        self.dq_max = C.VELOCITY_LIMIT * C.CONTROL_DT

    def reset(self) -> None:
        """Start of an episode (the policies keep no state, this is for the interface)."""

    def action(self, obs: dict[str, FloatArray]) -> np.ndarray:
        p_target, grip = self.plan(obs)
        o = obs["observation"]
        q_ref = o[OBS_SLICES["q_ref"]]
        T, J = kinematics.fk_and_jacobian(q_ref)
        step = np.clip(p_target - T[:3, 3], -C.MAX_EE_STEP, C.MAX_EE_STEP)
        a = np.empty(4 if self.control_type == "ee" else 9, dtype=np.float32)
        if self.control_type == "ee":
            a[:3] = step / C.MAX_EE_STEP
        else:
            dq = differential_ik_step(q_ref, T, J, T[:3, 3] + step, self.R_down, self.q_home, Q_REF_LOWER, Q_REF_UPPER)
            a[:8] = dq / (max(1.0, float(np.max(np.abs(dq) / self.dq_max))) * self.dq_max)
        a[-1] = grip
        return np.clip(a, -1.0, 1.0)

    __call__ = action

    def predict(
        self, obs: dict[str, Any], state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[np.ndarray, None]:
        """SB3-style ``predict`` (one observation or a batch of them)."""
        o = obs["observation"]
        if np.ndim(o) == 2:
            acts = [self.action({k: v[i] for k, v in obs.items()}) for i in range(len(o))]
            return np.stack(acts), None
        return self.action(obs), None

    def plan(self, obs: dict[str, FloatArray]) -> tuple[FloatArray, float]:  # pragma: no cover
        raise NotImplementedError


class ScriptedReach(ScriptedPolicy):
    """Straight to the target, gripper open."""

    def plan(self, obs: dict[str, FloatArray]) -> tuple[FloatArray, float]:
        return np.asarray(obs["desired_goal"], dtype=np.float64), 1.0


class ScriptedPickAndPlace(ScriptedPolicy):
    """Approach, descend, grasp, lift, carry with the gantry, place or hold."""

    def plan(self, obs: dict[str, FloatArray]) -> tuple[FloatArray, float]:
        o = obs["observation"]
        goal = np.asarray(obs["desired_goal"], dtype=np.float64)
        p = o[OBS_SLICES["tcp_pos"]]
        opening = float(o[OBS_SLICES["gripper_opening"]][0])
        b = o[_slice("object_pos")]
        rel = b - p
        held = abs(rel[0]) < 0.015 and abs(rel[1]) < 0.015 and abs(rel[2]) < 0.02 and opening < 2 * H + 0.003
        floor_goal = goal[2] < H + 0.01
        to_goal = goal - b
        if held:
            if floor_goal and np.linalg.norm(to_goal) < PLACE_TOLERANCE:
                return p.copy(), 1.0  # placed: release where it stands
            d_xy = float(np.linalg.norm(to_goal[:2]))
            if d_xy > NEAR_GOAL:  # travel at the carry height (lift first if low)
                if b[2] < CARRY_HEIGHT - 0.03 and goal[2] < CARRY_HEIGHT:
                    target_b = np.array([b[0], b[1], CARRY_HEIGHT])
                else:
                    target_b = np.array([goal[0], goal[1], max(CARRY_HEIGHT, goal[2])])
            elif d_xy > XY_ALIGN:  # near: line up over the goal without going lower
                target_b = np.array([goal[0], goal[1], max(b[2], goal[2])])
            else:
                target_b = goal
            return target_b - rel, -1.0
        if floor_goal and np.linalg.norm(to_goal) < DONE_TOLERANCE:
            return np.array([b[0], b[1], b[2] + APPROACH_HEIGHT]), 1.0  # done: retreat upwards, open
        if opening < 2 * H - 0.005:  # closed on nothing: open and go back up
            return np.array([p[0], p[1], b[2] + APPROACH_HEIGHT]), 1.0
        if np.linalg.norm(rel[:2]) > XY_ALIGN:
            z = b[2] + APPROACH_HEIGHT if np.linalg.norm(rel[:2]) > 0.03 else max(p[2], b[2] + 0.03)
            return np.array([b[0], b[1], z]), 1.0
        if rel[2] < -0.004:  # above the box: descend with the fingers open
            return b.copy(), 1.0
        return b.copy(), -1.0  # at the box: close


def make_scripted_policy(env: Any) -> ScriptedPolicy:
    """The scripted policy for ``env`` (a gantry env, wrapped or not)."""
    u = env.unwrapped
    task = type(u.task).__name__
    cls = {"Reach": ScriptedReach, "PickAndPlace": ScriptedPickAndPlace}.get(task)
    if cls is None:
        raise GantryValueError(f"no scripted policy for task {task!r}")
    return cls(u.control_type)


__all__ = ["ScriptedPickAndPlace", "ScriptedPolicy", "ScriptedReach", "make_scripted_policy"]
