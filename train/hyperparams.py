"""What the hyperparameter files give an id, beside ``train.train``'s reading of them.

``train/hyperparams/<algo>.yml`` holds one entry per env id. An id without one (a new task's, before
it has a recipe of its own) trains with its family's default: :func:`entry_for`. And PPO's budget is
spent in whole rollouts: :func:`announce_rollout_budget` says when that runs past ``--timesteps``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


def entry_for(table: Mapping[str, Any], env_id: str) -> str | None:
    """The key of ``env_id``'s hyperparameters in ``table``: its own entry, else its family's default,
    the entry of the first registered id (reach's) of the same reward type and version (sparse ids:
    ``GantryReach-v<N>``, dense ones: ``GantryReachDense-v<N>``). None: neither is there."""
    from gantry_env.registration import ENV_IDS, ENV_SPECS

    if env_id in table:
        return env_id
    if env_id not in ENV_SPECS:
        return None
    family = {k: ENV_SPECS[env_id][0][k] for k in ("reward_type", "version")}
    for eid in ENV_IDS:
        if eid in table and all(ENV_SPECS[eid][0][k] == v for k, v in family.items()):
            return eid
    return None


def rollout_budget(model: Any, steps: int) -> int:
    """The env steps ``model.learn(total_timesteps=steps)`` takes: an on-policy model (PPO) collects
    whole rollouts of ``n_steps`` x ``n_envs`` steps, so ``steps`` rounded up to a multiple of that;
    an off-policy one, ``steps``."""
    n_steps = getattr(model, "n_steps", None)
    if not n_steps:
        return steps
    per = int(n_steps) * int(model.n_envs)
    return -(-steps // per) * per


def announce_rollout_budget(model: Any, steps: int) -> None:
    """Print a line when :func:`rollout_budget` runs past ``steps`` (e.g. PPO's 5,000 is 6,144)."""
    runs = rollout_budget(model, steps)
    if runs != steps:
        per = int(model.n_steps) * int(model.n_envs)
        print(
            f"[budget] {type(model).__name__} collects whole rollouts of {per:,} env steps (n_steps {model.n_steps} "
            f"x n_envs {model.n_envs}): {steps:,} steps asked, {runs:,} will run",
            flush=True,
        )
