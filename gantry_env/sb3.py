"""The native vector env as a Stable-Baselines3 ``VecEnv`` (needs the ``train`` extra).

SB3 has no adapter for gymnasium's ``VectorEnv``; this one keeps SB3's own semantics, as its
``DummyVecEnv`` gives them: ``step_wait`` returns (obs, rewards, dones, infos) with ``dones =
terminated | truncated``, each ended world already reset, its last observation in
``info["terminal_observation"]`` and ``info["TimeLimit.truncated"] = truncated and not terminated``;
``reset_infos`` holds the reset infos; ``seed`` / ``set_options`` act at the next ``reset``.
``env_method("compute_reward", achieved, desired, infos, indices=[0])`` (how SB3's HER relabels) is
answered by one batched call. Wrap it in SB3's ``VecMonitor`` for episode statistics::

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    from gantry_env.sb3 import GantrySB3VecEnv

    venv = VecMonitor(GantrySB3VecEnv("GantryReachDense-v1", num_envs=16, num_threads=2))
    PPO("MultiInputPolicy", venv).learn(100_000)
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

from gantry_env.envs.vector import GantryVectorEnv
from gantry_env.errors import GantryValueError


class GantrySB3VecEnv(VecEnv):
    """``num_envs`` worlds of a gantry id (``gymnasium.make_vec`` with same-step autoreset) for SB3."""

    def __init__(
        self, env_id: str, num_envs: int = 1, num_threads: int = 1, num_workers: int = 0, **env_kwargs: Any
    ) -> None:
        venv = gymnasium.make_vec(
            env_id,
            num_envs=num_envs,
            vectorization_mode="vector_entry_point",
            num_threads=num_threads,
            num_workers=num_workers,
            autoreset_mode="same_step",
            **env_kwargs,
        )
        if not isinstance(venv, GantryVectorEnv):
            raise GantryValueError(f"{env_id!r} is not a gantry env id (its vector env is {type(venv).__name__})")
        self.venv = venv
        self.env_id = env_id
        self._actions: np.ndarray | None = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)

    # --- SB3's VecEnv API ---------------------------------------------------------------------------
    def reset(self) -> VecEnvObs:
        n = self.num_envs
        seeds = list(self._seeds)
        options = self._options
        if all(o == options[0] for o in options):  # one call for all (the usual case)
            obs, infos = self.venv.reset_worlds(np.ones(n, dtype=bool), seeds, options[0] or None)
        else:  # each world its own options
            infos = [None] * n
            for i in range(n):
                obs, world_infos = self.venv.reset_worlds(np.arange(n) == i, seeds, options[i] or None)
                infos[i] = world_infos[i]
        self.reset_infos = [dict(info or {}) for info in infos]
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise GantryValueError("step_wait() needs step_async(actions) first")
        obs, rewards, terminated, truncated, infos, finals = self.venv.step_worlds(self._actions)
        self._actions = None
        out: list[dict[str, Any]] = []
        for i, info in enumerate(infos):
            final = finals[i]
            if final is None:
                row = dict(info)
            else:  # the world was reset in this step: SB3 wants the last step's info and observation
                row = dict(final[1])
                row["terminal_observation"] = final[0]
                self.reset_infos[i] = dict(info)
            row["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            out.append(row)
        dones = terminated | truncated
        return obs, rewards.astype(np.float32), dones, out

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        idx = list(self._get_indices(indices))
        return self.venv.get_attr_worlds(idx, attr_name)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        idx = list(self._get_indices(indices))
        self.venv.set_attr_worlds(idx, attr_name, [value] * len(idx))

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        idx = list(self._get_indices(indices))
        if method_name == "compute_reward":  # the same function in every world: one batched call (HER)
            return [self.venv.compute_reward(*method_args, **method_kwargs)] * len(idx)
        return self.venv.call_worlds(idx, method_name, method_args, method_kwargs)

    def env_is_wrapped(self, wrapper_class: type[gymnasium.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]  # the worlds are bare envs

    def get_images(self) -> list[np.ndarray | None]:
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs


__all__ = ["GantrySB3VecEnv"]
