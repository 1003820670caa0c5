"""One registration loop for every environment id; ``ENV_IDS`` is the list the tests iterate over."""

from __future__ import annotations

from typing import Any

import gymnasium

ENTRY_POINT = "gantry_env.envs:GantryEnv"

#: id -> (kwargs, max_episode_steps). The limits leave the scripted IK controller a wide margin.
ENV_SPECS: dict[str, tuple[dict[str, Any], int]] = {}
for _task, _name, _steps in (("reach", "Reach", 100), ("pick_and_place", "PickAndPlace", 200)):
    for _reward, _suffix in (("sparse", ""), ("dense", "Dense")):
        ENV_SPECS[f"Gantry{_name}{_suffix}-v0"] = ({"task": _task, "reward_type": _reward}, _steps)

ENV_IDS: tuple[str, ...] = tuple(ENV_SPECS)


def register_envs() -> None:
    """Register every id with gymnasium (idempotent)."""
    for env_id, (kwargs, steps) in ENV_SPECS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=ENTRY_POINT, kwargs=kwargs, max_episode_steps=steps)
