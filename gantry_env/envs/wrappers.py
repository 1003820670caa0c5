"""The outermost wrapper of every registered id: reset options are checked before anything changes."""

from __future__ import annotations

from typing import Any

import gymnasium
from gymnasium.utils import RecordConstructorArgs


class CheckResetOptions(gymnasium.Wrapper, RecordConstructorArgs):
    """Validates ``reset(options=...)`` with the env's own check before passing the call on.

    gymnasium's ``TimeLimit`` zeroes its step counter (and ``OrderEnforcing`` marks the env as reset)
    before the inner env's ``reset`` runs; checking first means a bad option raises
    ``GantryValueError`` and leaves the whole made env, wrappers included, as it was.
    """

    def __init__(self, env: gymnasium.Env) -> None:
        RecordConstructorArgs.__init__(self)
        gymnasium.Wrapper.__init__(self, env)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        self.env.unwrapped.check_reset_options(options)  # type: ignore[attr-defined]
        return self.env.reset(seed=seed, options=options)
