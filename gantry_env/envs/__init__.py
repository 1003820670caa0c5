"""The environments: the one env class, the robot command interface, MuJoCo accessors, the tasks."""

from __future__ import annotations

from typing import Any

__all__ = ["GantryEnv"]


def __getattr__(name: str) -> Any:  # lazy: the tasks' files import the robot module of this package
    if name == "GantryEnv":
        from gantry_env.envs.gantry import GantryEnv

        return GantryEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
