"""The staged dense rewards (v2) have no trap: every stage of the expert's way scores above the one before.

For each task, behaviours built from its scripted expert, on seeded episodes of its v2 Dense id, each
a step further along the task than the next: their mean discounted returns must be strictly ordered
at gamma 0.95, 0.98 and 1.0. Pick-and-place: the expert > "grasp and hold" (the expert until the box
is held and lifted 2 cm, then holding still, closed) > "hover" (the expert with its gripper never
closing). A reward under which grasping costs more than hovering beside the box (v1's carry term did)
fails here.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium
import numpy as np
import pytest

import gantry_env  # noqa: F401  (registers the ids)
from gantry_env.envs.tasks.pick_and_place import H
from gantry_env.policies import make_scripted_policy

GAMMAS = (0.95, 0.98, 1.0)
SEEDS = range(6)
#: a behaviour: (scripted expert, its action, the last step's info, observation) -> the action to take
Behaviour = Callable[[np.ndarray, dict[str, Any], dict[str, np.ndarray], dict[str, Any]], np.ndarray]


def expert(a: np.ndarray, info: dict[str, Any], obs: dict[str, np.ndarray], memory: dict[str, Any]) -> np.ndarray:
    return a


def hover(a: np.ndarray, info: dict[str, Any], obs: dict[str, np.ndarray], memory: dict[str, Any]) -> np.ndarray:
    a = a.copy()
    a[-1] = 1.0  # the gripper never closes
    return a


def grasp_and_hold(
    a: np.ndarray, info: dict[str, Any], obs: dict[str, np.ndarray], memory: dict[str, Any]
) -> np.ndarray:
    if info.get("grasped") and obs["achieved_goal"][2] >= H + 0.02:
        memory["holding"] = True
    if memory.get("holding"):
        a = np.zeros_like(a)
        a[-1] = -1.0  # still, closed
    return a


#: v2 Dense id -> its behaviours, from the furthest along to the least
ORDERED: dict[str, tuple[Behaviour, ...]] = {
    "GantryPickAndPlaceDense-v2": (expert, grasp_and_hold, hover),
}


def rewards(env_id: str, behaviour: Behaviour, seed: int) -> np.ndarray:
    env = gymnasium.make(env_id)
    policy = make_scripted_policy(env.unwrapped)
    obs, info = env.reset(seed=seed)
    memory: dict[str, Any] = {}
    out = []
    truncated = False
    while not truncated:
        a = behaviour(np.asarray(policy(obs), dtype=np.float64), info, obs, memory)
        obs, r, _, truncated, info = env.step(a)
        out.append(r)
    env.close()
    return np.array(out)


@pytest.mark.parametrize("env_id", sorted(ORDERED))
def test_later_stages_return_more_at_every_gamma(env_id: str) -> None:
    runs = [[rewards(env_id, b, s) for s in SEEDS] for b in ORDERED[env_id]]
    names = [b.__name__ for b in ORDERED[env_id]]
    for gamma in GAMMAS:
        means = [float(np.mean([(r * gamma ** np.arange(len(r))).sum() for r in rs])) for rs in runs]
        assert all(a > b for a, b in zip(means, means[1:], strict=False)), (
            f"{env_id} at gamma {gamma}: mean returns {dict(zip(names, np.round(means, 3), strict=True))} "
            "must fall in that order"
        )


@pytest.mark.parametrize("env_id", sorted(ORDERED))
def test_the_experts_reward_never_falls(env_id: str) -> None:
    """Along the expert's own episodes the staged reward only rises (within 1e-3: the box settles)."""
    for s in SEEDS:
        r = rewards(env_id, expert, s)
        assert np.diff(r).min() > -1e-3, f"{env_id} seed {s}: the reward falls by {-np.diff(r).min():.4f}"
        assert r[-1] == pytest.approx(1.0), "the expert ends on success, the reward's maximum"


def test_staged_terms_are_bounded_and_stage_ordered() -> None:
    """Any state: before the grasp below reach's weight, held at least reach + grasp, 1 only on success."""
    env = gymnasium.make("GantryPickAndPlaceDense-v2")
    task = env.unwrapped.task
    rng = np.random.default_rng(0)
    d = rng.uniform(0.0, 2.0, 1000)
    tcp = rng.uniform(0.0, 2.0, 1000)
    w = task.weights
    free = task.staged_terms(np.maximum(d, 0.06), np.zeros(1000), tcp)
    held = task.staged_terms(np.maximum(d, 0.06), np.ones(1000), tcp)
    done = task.staged_terms(np.full(1000, 0.01), rng.integers(0, 2, 1000).astype(float), tcp)
    total = {k: sum(v for v in t.values()) for k, t in (("free", free), ("held", held), ("done", done))}
    assert total["free"].max() <= w["reach"] and total["free"].min() > 0.0
    assert total["held"].min() >= w["reach"] + w["grasp"] and total["held"].max() < w["reach"] + w["grasp"] + w["place"]
    np.testing.assert_allclose(total["done"], sum(w.values()))
