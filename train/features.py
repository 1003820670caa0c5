"""Feature extractors of the learned policies: the observation as SB3 flattens it, plus a few features
that a small MLP cannot easily compute from it.

``box_yaw``: a square box looks the same after a quarter turn, so the scripted teacher turns the
gripper to the nearest of the box's four yaws, and to line up a held box with the one below it. Its
yaw command is a sawtooth of the box's yaw with a period of 90° (from the box's quaternion, the
eighth harmonic of its half angle): an MLP fed the quaternion averages it away (the teacher's yaw
action was the one it failed to learn on the stack). :class:`BoxYawFeatures` adds, for every box k,
cos and sin of 4 (yaw_k - gripper yaw) and, from the second box on, of 4 (yaw_k-1 - yaw_k): smooth
functions of the observation, periodic in a quarter turn as the task is.

In the YAML: ``policy_kwargs: {features_extractor_class: box_yaw, ...}``; ``train.train`` fills its
arguments (where the boxes' quaternions and the tcp orientation are in the observation) from the
env's own observation layout. A saved policy refers to the class by its import path
(``train.features.BoxYawFeatures``), so loading it needs this package importable, as any SB3
policy with a custom extractor does.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import torch as th
from stable_baselines3.common.torch_layers import CombinedExtractor


class BoxYawFeatures(CombinedExtractor):  # type: ignore[misc]  # SB3's classes are untyped for mypy
    """SB3's ``CombinedExtractor`` (every key flattened and concatenated) plus quarter-turn yaw features.

    ``quat_starts``: index in ``observation`` of each box's quaternion (w, x, y, z), in the task's box
    order; ``tcp_rot_start``: index of the ``tcp_rot`` field (columns x and y of R_world_tcp).
    """

    def __init__(self, observation_space: gym.spaces.Dict, quat_starts: list[int], tcp_rot_start: int) -> None:
        super().__init__(observation_space)
        self.quat_starts = [int(q) for q in quat_starts]
        self.tcp_rot_start = int(tcp_rot_start)
        n = len(self.quat_starts)
        self._features_dim += 2 * n + 2 * max(0, n - 1)

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        o = observations["observation"]  # (B, obs)
        r = self.tcp_rot_start
        gripper = th.atan2(-o[:, r + 1], -o[:, r])  # (B,) as gantry_env.envs.robot.gripper_yaw
        yaws = []
        for q in self.quat_starts:  # as gantry_env.envs.tasks.pick_and_place.box_yaw
            w, x, y, z = o[:, q], o[:, q + 1], o[:, q + 2], o[:, q + 3]
            yaws.append(th.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))
        turns = [yaw - gripper for yaw in yaws] + [a - b for a, b in zip(yaws[:-1], yaws[1:], strict=True)]
        extra = [f(4.0 * t) for t in turns for f in (th.cos, th.sin)]
        return th.cat([super().forward(observations), th.stack(extra, dim=1)], dim=1)


#: ``features_extractor_class`` names the YAML may use
EXTRACTORS: dict[str, type] = {"box_yaw": BoxYawFeatures}


def extractor_kwargs(name: str, obs_layout: Any) -> dict[str, Any]:
    """The arguments of extractor ``name`` for an env's observation layout (``env.unwrapped.obs_layout``)."""
    if name not in EXTRACTORS:
        raise ValueError(f"unknown features_extractor_class {name!r}; valid: {', '.join(EXTRACTORS)}")
    quats = [f for f in obs_layout if f.name.endswith("_quat")]
    if not quats or "tcp_rot" not in obs_layout:
        raise ValueError(f"{name} needs box quaternions (*_quat) and tcp_rot (v1) in the observation")
    return {"quat_starts": [obs_layout[f.name].start for f in quats], "tcp_rot_start": obs_layout["tcp_rot"].start}
