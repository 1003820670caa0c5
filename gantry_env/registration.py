"""The registration table: one row (id stem, task, reward type, versions); ``ENV_IDS`` lists the ids.

Every id is ``Gantry<stem>-v<version>`` with the task's own ``max_episode_steps``, served by
:class:`gantry_env.envs.gantry.GantryEnv` (``gymnasium.make``) and, N worlds in one process, by
:class:`gantry_env.envs.vector.GantryVectorEnv` (its ``vector_entry_point``: ``gymnasium.make_vec``).
No extra wrappers are registered (gymnasium refuses ``vector_entry_point`` for a spec with
``additional_wrappers``), and gymnasium's passive env checker is off: in gymnasium 1.4 it breaks the
first ``step`` after a first ``reset`` that raised (a bad option), and the test suite runs gymnasium's
full ``check_env`` on every id instead. ``gymnasium.make(id)`` is ``TimeLimit(OrderEnforcing(env))``.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import gymnasium

from gantry_env.envs.robot import ROBOT_VERSIONS, check_version
from gantry_env.envs.tasks import REWARD_TYPES, Task, add_task, task_class
from gantry_env.errors import GantryValueError, did_you_mean

ENTRY_POINT = "gantry_env.envs.gantry:GantryEnv"
VECTOR_ENTRY_POINT = "gantry_env.envs.vector:GantryVectorEnv"

#: (id stem, task ("module:Class"), reward type, versions): adding a task is its file plus rows here. v0: the first
#: release; v1: collisions like the real machine, boxes at any yaw, gripper orientation control,
#: unstable physics reported; v2: the two-state gripper and the staged dense rewards (see the env's
#: version history).
ENV_TABLE: tuple[tuple[str, str, str, tuple[int, ...]], ...] = (
    ("Reach", "gantry_env.envs.tasks.reach:Reach", "sparse", (0, 1, 2)),
    ("ReachDense", "gantry_env.envs.tasks.reach:Reach", "dense", (0, 1, 2)),
    ("PickAndPlace", "gantry_env.envs.tasks.pick_and_place:PickAndPlace", "sparse", (0, 1, 2)),
    ("PickAndPlaceDense", "gantry_env.envs.tasks.pick_and_place:PickAndPlace", "dense", (0, 1, 2)),
    ("Stack", "gantry_env.envs.tasks.stack:Stack", "sparse", (1, 2)),
    ("StackDense", "gantry_env.envs.tasks.stack:Stack", "dense", (1, 2)),
    ("RackRetrieve", "gantry_env.envs.tasks.rack:RackRetrieve", "sparse", (1, 2)),
    ("RackRetrieveDense", "gantry_env.envs.tasks.rack:RackRetrieve", "dense", (1, 2)),
    ("RackStore", "gantry_env.envs.tasks.rack:RackStore", "sparse", (1, 2)),
    ("RackStoreDense", "gantry_env.envs.tasks.rack:RackStore", "dense", (1, 2)),
)

#: id -> (kwargs, max_episode_steps) of every id registered through :func:`register_task`
ENV_SPECS: dict[str, tuple[dict[str, Any], int]] = {}


def env_id(stem: str, version: int = 0) -> str:
    return f"Gantry{stem}-v{version}"


def register_task(stem: str, task: type[Task] | str, reward_type: str, version: int = 0) -> str:
    """Register ``Gantry<stem>-v<version>`` for ``task`` (a Task subclass or ``"module:Class"``) with
    ``reward_type`` (idempotent); returns the id."""
    if reward_type not in REWARD_TYPES:
        raise GantryValueError(f"reward_type must be one of {REWARD_TYPES}; got {reward_type!r}")
    check_version(version)
    task = task_class(task)
    add_task(task)
    eid = env_id(stem, version)
    kwargs: dict[str, Any] = {"task": task.name, "reward_type": reward_type, "version": version}
    if task.control_types is not None:  # the env's default "ee" is not the task's
        kwargs["control_type"] = task.control_types_of(version)[0]
    ENV_SPECS[eid] = (kwargs, task.max_episode_steps)
    if eid not in gymnasium.registry:
        gymnasium.register(
            id=eid,
            entry_point=ENTRY_POINT,
            kwargs=kwargs,
            vector_entry_point=VECTOR_ENTRY_POINT,
            max_episode_steps=task.max_episode_steps,
            disable_env_checker=True,
        )
    return eid


def register_envs() -> None:
    """Register every row of :data:`ENV_TABLE` with gymnasium (idempotent)."""
    for stem, task, reward_type, versions in ENV_TABLE:
        for version in versions:
            register_task(stem, task, reward_type, version)


def check_control_type(control_type: str, eid: str) -> str:
    """``control_type`` if the registered id takes it (its task's check at its version), else a GantryValueError."""
    control_types_of(eid)  # a known id
    kwargs = ENV_SPECS[eid][0]
    return task_class(kwargs["task"]).check_control_type(control_type, kwargs["version"])


def control_types_of(eid: str) -> tuple[str, ...]:
    """The control types a registered id takes (those of its version its task can be solved with; default first)."""
    if eid not in ENV_SPECS:
        hint = did_you_mean([eid], ENV_SPECS)
        raise GantryValueError(f"unknown env id {eid!r}{hint}; registered: {sorted(ENV_SPECS)}")
    kwargs = ENV_SPECS[eid][0]
    return task_class(kwargs["task"]).control_types_of(kwargs["version"])


def sparse_twin(eid: str) -> str | None:
    """The sparse id of a Dense id's task, version and arguments (None for a sparse id). Under a policy
    that reads only the observation the two run the same episodes step for step; only the reward differs."""
    control_types_of(eid)  # a known id
    kwargs = ENV_SPECS[eid][0]
    if kwargs["reward_type"] == "sparse":
        return None
    same = {k: v for k, v in kwargs.items() if k != "reward_type"}
    for other, (kw, _) in ENV_SPECS.items():
        if kw["reward_type"] == "sparse" and {k: v for k, v in kw.items() if k != "reward_type"} == same:
            return other
    return None


#: gymnasium's note on making an id while a newer version of it is registered ("... is out of date")
OUT_OF_DATE = r".*is out of date\. You should consider upgrading to version"


@contextmanager
def older_versions() -> Iterator[None]:
    """Make an older id on purpose: gymnasium's "out of date" DeprecationWarning is silenced inside."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=OUT_OF_DATE, category=DeprecationWarning)
        yield


#: every id, v0 first
ENV_IDS: tuple[str, ...] = tuple(
    env_id(stem, v) for v in ROBOT_VERSIONS for stem, _, _, versions in ENV_TABLE if v in versions
)
