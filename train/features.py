"""Feature extractors of the learned policies: the observation as SB3 flattens it, plus a few features
that a small MLP cannot easily compute from it.

``box_yaw``: a square box looks the same after a quarter turn, so the scripted teacher turns the
gripper to the nearest of the box's four yaws, and to line up a held box with the one below it. Its
yaw command is a sawtooth of the box's yaw with a period of 90° (from the box's quaternion, the
eighth harmonic of its half angle): an MLP fed the quaternion averages it away (the teacher's yaw
action was the one it failed to learn on the stack). :class:`BoxYawFeatures` adds, for every box k,
cos and sin of 4 (yaw_k - gripper yaw) and, from the second box on, of 4 (yaw_k-1 - yaw_k): smooth
functions of the observation, periodic in a quarter turn as the task is; and the tcp, the boxes and
the goals relative to the tcp of the servo targets.

``rack_frame``: the rack stands at a random yaw, and the teacher's rack approach (through the open
face, along the slot's line, the gripper turned to the slot) is the same in the rack's own frame
whatever that yaw: an MLP fed world coordinates has to learn the rotation from the demonstrations.
:class:`RackFrameFeatures` adds the tcp, the box and the goal relative to the slot and to each other,
and the gripper's orientation, all in the rack's frame (axes: into the open face, along the face, up),
and cos and sin of 4 (box yaw - rack yaw), and the slot, the box and the goal relative to the tcp of the
servo targets.

``stack_phase``: the stack teacher's decisions switch on which box is held and which is next, by the
task's own grasp and stacked tests, with millimetres between them; :class:`StackPhaseFeatures` adds
those (from ``gantry_env.envs.tasks.stack.stack_phases``) and, for the box acted on, where the tcp is to
go and the box in the tcp frame.

All take the tcp of the servo targets, ``fk(q_ref)``, from gantry_env's analytic kinematics: the
teacher's ``ee`` action is the step from there to its waypoint, and the measured tcp lags it (in the
experts' stack and rack episodes by 12 mm at the median, 37-71 mm at the 90th percentile), more than
the millimetres between the teacher's decisions.

In the YAML: ``policy_kwargs: {features_extractor_class: box_yaw, ...}``; ``train.train`` fills its
arguments (where the fields it reads are in the observation) from the env's own observation layout
(each class's ``layout_kwargs``). A saved policy refers to the class by its import path
(``train.features.BoxYawFeatures``), so loading it needs this package importable, as any SB3
policy with a custom extractor does.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.torch_layers import CombinedExtractor

from gantry_env.kinematics.forward import fk


class BoxYawFeatures(CombinedExtractor):  # type: ignore[misc]  # SB3's classes are untyped for mypy
    """SB3's ``CombinedExtractor`` (every key flattened and concatenated) plus quarter-turn yaw features.

    ``quat_starts``: index in ``observation`` of each box's quaternion (w, x, y, z), in the task's box
    order; ``tcp_rot_start``: index of the ``tcp_rot`` field (columns x and y of R_world_tcp). With
    ``q_ref_start`` (and ``tcp_pos_start``, ``pos_starts``: the tcp's and each box's position) also the
    tcp, every box and every 3-vector of ``desired_goal`` relative to the tcp of the servo targets
    (``fk(q_ref)``, where an action moves from; the measured tcp lags it by centimetres at speed).
    """

    def __init__(
        self,
        observation_space: gym.spaces.Dict,
        quat_starts: list[int],
        tcp_rot_start: int,
        q_ref_start: int | None = None,
        tcp_pos_start: int | None = None,
        pos_starts: list[int] | None = None,
    ) -> None:
        super().__init__(observation_space)
        self.quat_starts = [int(q) for q in quat_starts]
        self.tcp_rot_start = int(tcp_rot_start)
        n = len(self.quat_starts)
        self._features_dim += 2 * n + 2 * max(0, n - 1)
        self.q_ref_start = None if q_ref_start is None else int(q_ref_start)
        if self.q_ref_start is not None:
            if tcp_pos_start is None or pos_starts is None:
                raise ValueError("box_yaw with q_ref_start needs tcp_pos_start and pos_starts")
            self.tcp_pos_start, self.pos_starts = int(tcp_pos_start), [int(p) for p in pos_starts]
            n_goal = int(np.prod(observation_space["desired_goal"].shape)) // 3
            self._features_dim += 3 * (1 + len(self.pos_starts) + n_goal)

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        o = observations["observation"]  # (B, obs)
        r = self.tcp_rot_start
        gripper = th.atan2(-o[:, r + 1], -o[:, r])  # (B,) as gantry_env.envs.robot.gripper_yaw
        yaws = []
        for q in self.quat_starts:
            yaws.append(_box_yaw(o, q))
        turns = [yaw - gripper for yaw in yaws] + [a - b for a, b in zip(yaws[:-1], yaws[1:], strict=True)]
        extra = [f(4.0 * t) for t in turns for f in (th.cos, th.sin)]
        out = [super().forward(observations), th.stack(extra, dim=1)]
        if self.q_ref_start is not None:
            ref = servo_tcp(o, self.q_ref_start)  # (B, 3)
            goals = observations["desired_goal"].reshape(len(o), -1, 3)  # (B, n_goal, 3)
            points = [o[:, i : i + 3] for i in [self.tcp_pos_start, *self.pos_starts]] + list(goals.unbind(1))
            out += [p - ref for p in points]
        return th.cat(out, dim=1)

    @staticmethod
    def layout_kwargs(obs_layout: Any) -> dict[str, Any]:
        quats = [f for f in obs_layout if f.name.endswith("_quat")]
        if not quats or "tcp_rot" not in obs_layout:
            raise ValueError("box_yaw needs box quaternions (*_quat) and tcp_rot (v1) in the observation")
        return {
            "quat_starts": [obs_layout[f.name].start for f in quats],
            "tcp_rot_start": obs_layout["tcp_rot"].start,
            "q_ref_start": obs_layout["q_ref"].start,
            "tcp_pos_start": obs_layout["tcp_pos"].start,
            "pos_starts": [obs_layout[f.name[: -len("_quat")] + "_pos"].start for f in quats],
        }


def servo_tcp(o: th.Tensor, q_ref_start: int) -> th.Tensor:
    """(B, 3) tcp position [m] of the servo targets ``q_ref`` (8 numbers from ``q_ref_start`` of ``o``):
    gantry_env's analytic ``fk`` (numpy; an observation needs no gradient)."""
    q = o[:, q_ref_start : q_ref_start + 8].detach().cpu().numpy().astype(np.float64)
    return th.as_tensor(fk(q)[:, :3, 3], dtype=o.dtype, device=o.device)


def _box_yaw(o: th.Tensor, q: int) -> th.Tensor:
    """(B,) yaw [rad] of the quaternion (w, x, y, z) at index ``q`` of ``o``, as gantry_env's ``box_yaw``."""
    w, x, y, z = o[:, q], o[:, q + 1], o[:, q + 2], o[:, q + 3]
    return th.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class RackFrameFeatures(CombinedExtractor):  # type: ignore[misc]
    """SB3's ``CombinedExtractor`` plus the rack task's geometry in the rack's frame (23 numbers, 32 with
    ``q_ref_start``).

    The frame's axes: a (into the open face, horizontal; ``rack_yaw`` is its cos, sin), l = z x a, z.
    Features, in that frame: tcp - slot, box - slot, box - tcp, goal - box, goal - tcp (3 each, [m]),
    the tcp's x and y axes (``tcp_rot``, 3 each), and cos, sin of 4 (box yaw - rack yaw); with
    ``q_ref_start`` also the tcp of the servo targets (``fk(q_ref)``, where an action moves from; the
    measured tcp lags it by centimetres at speed) - slot, box - it, goal - it. Arguments: the index in
    ``observation`` of each field read.
    """

    N_EXTRA = 5 * 3 + 6 + 2
    N_REF = 3 * 3

    def __init__(
        self,
        observation_space: gym.spaces.Dict,
        tcp_pos_start: int,
        object_pos_start: int,
        object_quat_start: int,
        slot_pos_start: int,
        rack_yaw_start: int,
        tcp_rot_start: int,
        q_ref_start: int | None = None,
    ) -> None:
        super().__init__(observation_space)
        self.q_ref_start = None if q_ref_start is None else int(q_ref_start)
        self.idx = {
            "tcp": int(tcp_pos_start),
            "box": int(object_pos_start),
            "quat": int(object_quat_start),
            "slot": int(slot_pos_start),
            "yaw": int(rack_yaw_start),
            "rot": int(tcp_rot_start),
        }
        self._features_dim += self.N_EXTRA + (0 if self.q_ref_start is None else self.N_REF)

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        o = observations["observation"]  # (B, obs)
        i = self.idx
        c, s = o[:, i["yaw"] : i["yaw"] + 1], o[:, i["yaw"] + 1 : i["yaw"] + 2]  # (B, 1) each

        def in_rack(v: th.Tensor) -> th.Tensor:  # (B, 3) world -> rack frame (a, l, z)
            return th.cat([c * v[:, :1] + s * v[:, 1:2], -s * v[:, :1] + c * v[:, 1:2], v[:, 2:3]], dim=1)

        tcp, box, slot = (o[:, i[k] : i[k] + 3] for k in ("tcp", "box", "slot"))
        goal = observations["desired_goal"][:, :3]
        rot = o[:, i["rot"] : i["rot"] + 6]
        turn = 4.0 * (_box_yaw(o, i["quat"]) - th.atan2(s[:, 0], c[:, 0]))
        vectors = [tcp - slot, box - slot, box - tcp, goal - box, goal - tcp, rot[:, :3], rot[:, 3:]]
        extra = [in_rack(v) for v in vectors] + [th.stack([th.cos(turn), th.sin(turn)], dim=1)]
        if self.q_ref_start is not None:
            ref = servo_tcp(o, self.q_ref_start)
            extra += [in_rack(v) for v in (ref - slot, box - ref, goal - ref)]
        return th.cat([super().forward(observations), *extra], dim=1)

    @staticmethod
    def layout_kwargs(obs_layout: Any) -> dict[str, Any]:
        fields = ("tcp_pos", "object_pos", "object_quat", "slot_pos", "rack_yaw", "tcp_rot", "q_ref")
        missing = [f for f in fields if f not in obs_layout]
        if missing:
            raise ValueError(f"rack_frame needs {', '.join(missing)} in the observation (the rack tasks')")
        return {f"{f}_start": obs_layout[f].start for f in fields}


class StackPhaseFeatures(BoxYawFeatures):  # type: ignore[misc]
    """:class:`BoxYawFeatures` (its second form) plus where the stacking stands, from the task's own rule
    (``gantry_env.envs.tasks.stack.stack_phases``: the grasp test, the stacked test): 4 n + 9 numbers.

    For each box k: held (0/1), the next to go for (0/1), stacked (0/1); and for the box acted on (the
    one held, else the next): where the tcp is to bring it or go to (held: the box's release place
    minus the box's offset from the tcp; else the box) minus the tcp and minus the tcp of the servo
    targets (world, [m]), and the box minus the tcp in the tcp frame (the grasp test's frame); zeros
    where every box is stacked. ``n_boxes``: the task's; the observation layout is the stack task's.
    """

    def __init__(self, observation_space: gym.spaces.Dict, n_boxes: int, **box_yaw: Any) -> None:
        super().__init__(observation_space, **box_yaw)
        from gantry_env.envs.robot import robot_obs
        from gantry_env.envs.tasks.stack import stack_fields

        if self.q_ref_start is None:
            raise ValueError("stack_phase needs q_ref_start (box_yaw's second form)")
        self.n_boxes = int(n_boxes)
        self.layout = robot_obs(1) + stack_fields(self.n_boxes)
        if self.layout.size != int(np.prod(observation_space["observation"].shape)):
            raise ValueError(f"stack_phase: the observation is not the {self.n_boxes}-box stack task's")
        self._features_dim += 3 * self.n_boxes + 9

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        from gantry_env.envs.robot import tcp_rotations
        from gantry_env.envs.tasks.stack import box_name, release_place, stack_phases, stack_targets

        o_t = observations["observation"]
        o = o_t.detach().cpu().numpy().astype(np.float64)  # (B, obs) the task's rule is numpy
        L, n, B = self.layout, self.n_boxes, len(o)
        held, nxt, stacked = stack_phases(L, o)
        rows = np.arange(B)
        boxes = np.stack([L.get(o, f"{box_name(k)}_pos") for k in range(n)], axis=1)  # (B, n, 3)
        rels = np.stack([L.get(o, f"{box_name(k)}_rel_tcp") for k in range(n)], axis=1)  # (B, n, 3) box - tcp
        places = stack_targets(L.get(o, "target_pos"), n).reshape(B, n, 3)
        tcp = L.get(o, "tcp_pos")
        act = np.where(held >= 0, held, nxt)  # (B,) the box acted on, -1: none
        some = act >= 0
        a = np.maximum(act, 0)
        target = boxes[rows, a].copy()  # going for a box: the box
        for k in range(n):  # holding box k: its release place, less its offset from the tcp
            h = held == k
            if h.any():
                target[h] = release_place(places[h], boxes[h], k) - rels[h, k]
        R = tcp_rotations(L, o)  # (B, 3, 3)
        rel_tcp = np.einsum("bji,bj->bi", R, rels[rows, a])
        ref = fk(L.get(o, "q_ref"))[:, :3, 3]
        vectors = np.concatenate([target - tcp, target - ref, rel_tcp], axis=1) * some[:, None]
        onehots = [held[:, None] == np.arange(n), nxt[:, None] == np.arange(n), stacked]
        extra = np.concatenate([*onehots, vectors], axis=1)
        return th.cat([super().forward(observations), th.as_tensor(extra, dtype=o_t.dtype, device=o_t.device)], dim=1)

    @staticmethod
    def layout_kwargs(obs_layout: Any) -> dict[str, Any]:
        from gantry_env.envs.tasks.stack import n_boxes_of

        n = n_boxes_of(obs_layout)
        if n < 2 or "target_pos" not in obs_layout:
            raise ValueError("stack_phase needs the stack task's observation (boxes object, object_1, ...; target_pos)")
        return {**BoxYawFeatures.layout_kwargs(obs_layout), "n_boxes": n}


#: ``features_extractor_class`` names the YAML may use
EXTRACTORS: dict[str, type] = {
    "box_yaw": BoxYawFeatures,
    "rack_frame": RackFrameFeatures,
    "stack_phase": StackPhaseFeatures,
}


def extractor_kwargs(name: str, obs_layout: Any) -> dict[str, Any]:
    """The arguments of extractor ``name`` for an env's observation layout (``env.unwrapped.obs_layout``)."""
    if name not in EXTRACTORS:
        raise ValueError(f"unknown features_extractor_class {name!r}; valid: {', '.join(EXTRACTORS)}")
    kwargs: dict[str, Any] = EXTRACTORS[name].layout_kwargs(obs_layout)  # type: ignore[attr-defined]
    return kwargs
