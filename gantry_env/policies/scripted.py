"""Scripted Jacobian-IK policies: the baseline learned policies are judged against, and their teacher.

They act only through ``env.step`` in the env's own action space and read only the observation (by
name, through the task's observation layout) plus the env's public constants (the action scaling,
the box size), so they compare fairly with a learned policy. Every motion goes through the analytic
kinematics: the tcp of the servo targets is ``fk(q_ref)`` (``q_ref`` is observed), the ``"ee"`` action
is the clipped Cartesian displacement to the next waypoint, and the ``"joints"`` action is the same
displacement turned into joint displacements by the whole-gantry differential IK.

This module holds what every scripted policy shares (:class:`ScriptedPolicy`: a desired tcp position
and a gripper command -> an action of the env's control type); each task's file holds its own
policy (its ``plan``) and names it as the task's ``scripted_policy``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from gantry_env.envs.observation import ObsLayout
from gantry_env.envs.robot import (
    ACTION_SIZES,
    DEFAULT_CONTROL_TYPE,
    MAX_ROT_STEP,
    MAX_YAW_STEP,
    Q_REF_LOWER,
    Q_REF_UPPER,
    ROBOT_OBS,
    check_control_type,
    check_version,
    down_at_yaw,
    gripper_yaw,
    tcp_rotation,
)
from gantry_env.errors import GantryValueError, unknown_names
from gantry_env.kinematics.forward import fk_and_jacobian
from gantry_env.kinematics.ik import Q_HOME, R_WORLD_TCP_DOWN, differential_ik_step
from gantry_env.model import constants as C
from gantry_env.rotations import log as so3_log
from gantry_env.rotations import wrap_angle

FloatArray = NDArray[np.float64]


class ScriptedPolicy:
    """Base: turns a desired tcp position, gripper yaw and gripper command into an action of the env's type."""

    #: the observation layout of the task the policy is written for (v0; the env passes its own)
    obs: ClassVar[ObsLayout] = ROBOT_OBS

    #: the policy's gates (name -> default): the tolerances at which it decides to descend, grasp or
    #: release. The defaults are the expert's; a teacher for learning may widen them
    #: (``make_scripted_policy(env, yaw_align=0.15)``), so that a student's small errors do not flip
    #: its decisions. Read as ``self.gate[name]``.
    gates: ClassVar[Mapping[str, float]] = {}

    def __init__(
        self, control_type: str = DEFAULT_CONTROL_TYPE, obs: ObsLayout | None = None, version: int = 0, **gates: float
    ) -> None:
        self.gate: dict[str, float] = check_gates(type(self), gates)
        self.version = check_version(version)
        self.control_type = check_control_type(control_type, self.version)
        if obs is not None:
            self.obs = obs  # type: ignore[misc]  # the env's layout (its version's robot fields)
        self.q_home = Q_HOME
        self.R_down = R_WORLD_TCP_DOWN
        self.dq_max = C.VELOCITY_LIMIT * C.CONTROL_DT

    def reset(self) -> None:
        """Start of an episode (the policies keep no state, this is for the interface)."""

    def action(self, obs: dict[str, FloatArray]) -> np.ndarray:
        p_target, grip = self.plan(obs)
        q_ref = self.obs.get(obs["observation"], "q_ref")
        T_ref, J_ref = fk_and_jacobian(q_ref)  # (4, 4) T_world_tcp and (6, 8) its Jacobian at the servo targets
        step = np.clip(p_target - T_ref[:3, 3], -C.MAX_EE_STEP, C.MAX_EE_STEP)
        a = np.zeros(ACTION_SIZES[self.version][self.control_type], dtype=np.float32)
        yaw = 0.0  # [rad] the gripper's yaw target ("ee", v1)
        if self.version == 0:
            R_des = self.R_down
        elif self.control_type == "ee":  # the gripper points down: only its yaw is commanded
            yaw = self.plan_yaw(obs)
            R_des = down_at_yaw(yaw)
        else:  # (3, 3) the whole tcp orientation target
            R_des = self.plan_rotation(obs)
        if self.control_type == "joints":
            p_des = T_ref[:3, 3] + step
            dq = differential_ik_step(q_ref, T_ref, J_ref, p_des, R_des, self.q_home, Q_REF_LOWER, Q_REF_UPPER)
            a[:8] = dq / (max(1.0, float(np.max(np.abs(dq) / self.dq_max))) * self.dq_max)
        else:
            a[:3] = step / C.MAX_EE_STEP
            if self.version >= 1 and self.control_type == "ee":
                a[3] = wrap_angle(yaw - gripper_yaw(T_ref[:3, :3])) / MAX_YAW_STEP
            elif self.control_type == "ee_pose":  # world-frame rotation vector R_des R^T, direction kept
                w, _ = so3_log(R_des @ T_ref[:3, :3].T)
                a[3:6] = w / max(MAX_ROT_STEP, float(np.max(np.abs(w))))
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

    def plan(self, obs: dict[str, FloatArray]) -> tuple[FloatArray, float]:
        """(3,) desired tcp position [m] (world) and the gripper command in [-1, 1] (+1 open)."""
        raise NotImplementedError

    def plan_yaw(self, obs: dict[str, FloatArray]) -> float:
        """Desired turn [rad] of the downward-pointing gripper about the vertical (v1); default: home's."""
        return 0.0

    def yaw_error(self, obs: dict[str, FloatArray]) -> float:
        """[rad] from the gripper's observed yaw to :meth:`plan_yaw`'s (v1)."""
        now = gripper_yaw(tcp_rotation(self.obs, obs["observation"]))
        return abs(wrap_angle(self.plan_yaw(obs) - now))

    def yaw_aligned(self, obs: dict[str, FloatArray]) -> bool:
        """The gripper within the ``yaw_align`` gate of :meth:`plan_yaw` (v1; v0: always, its boxes lie at
        yaw 0 and the gripper keeps its home yaw). For the policies that have that gate."""
        return self.version == 0 or self.yaw_error(obs) < self.gate["yaw_align"]

    def plan_rotation(self, obs: dict[str, FloatArray]) -> FloatArray:
        """(3, 3) desired R_world_tcp of the ``ee_pose`` and ``joints`` actions (v1); default: pointing
        down, turned by :meth:`plan_yaw`. A task that tilts the gripper (an approach from the side) overrides it."""
        return down_at_yaw(self.plan_yaw(obs))


def check_gates(cls: type[ScriptedPolicy], gates: Mapping[str, Any]) -> dict[str, float]:
    """The gates of policy class ``cls``: its defaults with ``gates`` over them, each a non-negative number;
    an unknown name or a bad value raises GantryValueError naming the valid gates."""
    unknown = sorted(set(gates) - set(cls.gates))
    if unknown:
        raise unknown_names("gate(s)", unknown, sorted(cls.gates), f" of {cls.__name__}")
    out = dict(cls.gates)
    for name, value in gates.items():
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
            raise GantryValueError(f"gate {name!r} of {cls.__name__} must be a non-negative number; got {value!r}")
        out[name] = float(value)
    return out


def make_scripted_policy(env: Any, **gates: float) -> ScriptedPolicy:
    """The scripted policy of ``env``'s task (a gantry env, wrapped or not), in its control type, with
    its default gates or those given (see :attr:`ScriptedPolicy.gates`)."""
    u = env.unwrapped
    task = getattr(u, "task", None)
    cls = getattr(type(task), "scripted_policy", None)
    if cls is None:
        raise GantryValueError(f"no scripted policy for task {type(task).__name__!r}")
    return cls(u.control_type, obs=u.obs_layout, version=u.version, **gates)


__all__ = ["ScriptedPolicy", "check_gates", "make_scripted_policy"]
