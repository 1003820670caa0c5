"""The registration table: one row (id stem, task, reward type) per environment id; ``ENV_IDS`` lists them.

Every id is ``Gantry<stem>-v<version>`` with the task's own ``max_episode_steps``, served by
:class:`gantry_env.envs.gantry.GantryEnv`, and wrapped (outermost) by
:class:`~gantry_env.envs.wrappers.CheckResetOptions` so that a bad ``reset(options=...)`` raises before
any wrapper (``TimeLimit``'s step counter, ``OrderEnforcing``) changes its state.
"""

from __future__ import annotations

from typing import Any

import gymnasium
from gymnasium.envs.registration import WrapperSpec

from gantry_env.envs.tasks import REWARD_TYPES, Task, add_task
from gantry_env.envs.tasks.pick_and_place import PickAndPlace
from gantry_env.envs.tasks.reach import Reach
from gantry_env.errors import GantryValueError

ENTRY_POINT = "gantry_env.envs.gantry:GantryEnv"
VERSION = 0
CHECK_OPTIONS_WRAPPER = WrapperSpec(
    name="CheckResetOptions", entry_point="gantry_env.envs.wrappers:CheckResetOptions", kwargs={}
)

#: (id stem, task, reward type): adding a task is its file plus rows here
ENV_TABLE: tuple[tuple[str, type[Task], str], ...] = (
    ("Reach", Reach, "sparse"),
    ("ReachDense", Reach, "dense"),
    ("PickAndPlace", PickAndPlace, "sparse"),
    ("PickAndPlaceDense", PickAndPlace, "dense"),
)

#: id -> (kwargs, max_episode_steps) of every id registered through :func:`register_task`
ENV_SPECS: dict[str, tuple[dict[str, Any], int]] = {}


def env_id(stem: str, version: int = VERSION) -> str:
    return f"Gantry{stem}-v{version}"


def register_task(stem: str, task: type[Task], reward_type: str, version: int = VERSION) -> str:
    """Register ``Gantry<stem>-v<version>`` for ``task`` with ``reward_type`` (idempotent); returns the id."""
    if reward_type not in REWARD_TYPES:
        raise GantryValueError(f"reward_type must be one of {REWARD_TYPES}; got {reward_type!r}")
    add_task(task)
    eid = env_id(stem, version)
    kwargs = {"task": task.name, "reward_type": reward_type}
    ENV_SPECS[eid] = (kwargs, task.max_episode_steps)
    if eid not in gymnasium.registry:
        gymnasium.register(
            id=eid,
            entry_point=ENTRY_POINT,
            kwargs=kwargs,
            max_episode_steps=task.max_episode_steps,
            additional_wrappers=(CHECK_OPTIONS_WRAPPER,),
        )
    return eid


def register_envs() -> None:
    """Register every row of :data:`ENV_TABLE` with gymnasium (idempotent)."""
    for stem, task, reward_type in ENV_TABLE:
        register_task(stem, task, reward_type)


ENV_IDS: tuple[str, ...] = tuple(env_id(stem) for stem, _, _ in ENV_TABLE)
