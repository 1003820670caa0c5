"""The staged dense rewards (v2) have no trap: every stage of the expert's way scores above the one before.

For each task, behaviours built from its scripted expert, on seeded episodes of its v2 Dense id, each
a step further along the task than the next: their mean discounted returns must be strictly ordered
at gamma 0.95, 0.98 and 1.0. Pick-and-place: the expert > "grasp and hold" (the expert until the box
is held and lifted 2 cm, then holding still, closed) > "hover" (the expert with its gripper never
closing). Stack: the expert > "first box stacked and hold" (the expert until box 0 lies on its place, let
go, then holding still, open) > "grasp and hold" (box 0) > "hover" (over box 0). The rack tasks: the
expert > "extract and hold" (the expert until the held box has left its start by 10 cm: pulled out of
its slot, or lifted off the floor and on its way, then holding still, closed) > "grasp and hold" >
"hover". A reward under which grasping costs more than hovering beside the box (v1's carry term did)
fails here.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from typing import Any

import gymnasium
import numpy as np
import pytest

import gantry_env  # noqa: F401  (registers the ids)
from gantry_env.envs.tasks.pick_and_place import H
from gantry_env.envs.tasks.stack import DONE_TOLERANCE
from gantry_env.policies import make_scripted_policy

GAMMAS = (0.95, 0.98, 1.0)
SEEDS = range(6)
#: fewer seeds for the 600-step stack episodes (the file's run time)
SEEDS_OF = {"GantryStackDense-v2": range(4)}
#: the largest fall of the expert's reward from one step to the next: 1e-3 (the box settles), more on
#: the rack, where the expert itself backs off one step at times (12 mm out of the slot's mouth when its
#: orientation error passes 0.08 rad, or up again when a tilted descent drifts off the box by 6 mm),
#: which the reach and place terms follow (falls up to 0.002 in 40 seeded episodes)
FALL_TOLERANCE = {"GantryRackRetrieveDense-v2": 3e-3, "GantryRackStoreDense-v2": 3e-3}
#: a behaviour: (scripted expert, its action, the last step's info, observation) -> the action to take
Behaviour = Callable[[np.ndarray, dict[str, Any], dict[str, np.ndarray], dict[str, Any]], np.ndarray]


def expert(a: np.ndarray, info: dict[str, Any], obs: dict[str, np.ndarray], memory: dict[str, Any]) -> np.ndarray:
    return a


def hover(a: np.ndarray, info: dict[str, Any], obs: dict[str, np.ndarray], memory: dict[str, Any]) -> np.ndarray:
    a = a.copy()
    a[-1] = 1.0  # the gripper never closes
    return a


def hold_once(a: np.ndarray, memory: dict[str, Any], now: bool, gripper: float) -> np.ndarray:
    """``a`` until ``now`` first holds, from then on still, the gripper number ``gripper`` (+1 open, -1 closed)."""
    memory["holding"] = memory.get("holding", False) or bool(now)
    if memory["holding"]:
        a = np.zeros_like(a)
        a[-1] = gripper
    return a


def grasp_and_hold(
    a: np.ndarray, info: dict[str, Any], obs: dict[str, np.ndarray], memory: dict[str, Any]
) -> np.ndarray:
    """Still and closed once the box (the stack: box 0, the expert's first) is held 2 cm over the floor."""
    return hold_once(a, memory, bool(info.get("grasped")) and obs["achieved_goal"][2] >= H + 0.02, -1.0)


def stack_first_and_hold(
    a: np.ndarray, info: dict[str, Any], obs: dict[str, np.ndarray], memory: dict[str, Any]
) -> np.ndarray:
    """Still and open once box 0 lies on its place (as the expert judges it) and is let go."""
    placed = np.linalg.norm(obs["achieved_goal"][:3] - obs["desired_goal"][:3]) < DONE_TOLERANCE
    return hold_once(a, memory, placed and not info.get("grasped"), 1.0)


def extract_and_hold(
    a: np.ndarray, info: dict[str, Any], obs: dict[str, np.ndarray], memory: dict[str, Any]
) -> np.ndarray:
    """Still and closed once the held box has left its start by 10 cm (the step info's ``extracted``)."""
    return hold_once(a, memory, bool(info.get("grasped")) and info.get("extracted", 0.0) >= 1.0, -1.0)


#: v2 Dense id -> its behaviours, from the furthest along to the least
ORDERED: dict[str, tuple[Behaviour, ...]] = {
    "GantryPickAndPlaceDense-v2": (expert, grasp_and_hold, hover),
    "GantryStackDense-v2": (expert, stack_first_and_hold, grasp_and_hold, hover),
    "GantryRackRetrieveDense-v2": (expert, extract_and_hold, grasp_and_hold, hover),
    "GantryRackStoreDense-v2": (expert, extract_and_hold, grasp_and_hold, hover),
}


@cache  # the expert's episodes serve both tests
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
    runs = [[rewards(env_id, b, s) for s in SEEDS_OF.get(env_id, SEEDS)] for b in ORDERED[env_id]]
    names = [b.__name__ for b in ORDERED[env_id]]
    for gamma in GAMMAS:
        means = [float(np.mean([(r * gamma ** np.arange(len(r))).sum() for r in rs])) for rs in runs]
        assert all(a > b for a, b in zip(means, means[1:], strict=False)), (
            f"{env_id} at gamma {gamma}: mean returns {dict(zip(names, np.round(means, 3), strict=True))} "
            "must fall in that order"
        )


@pytest.mark.parametrize("env_id", sorted(ORDERED))
def test_the_experts_reward_never_falls(env_id: str) -> None:
    """Along the expert's own episodes the staged reward only rises (within FALL_TOLERANCE)."""
    for s in SEEDS_OF.get(env_id, SEEDS):
        r = rewards(env_id, expert, s)
        fall = -np.diff(r).min()
        assert fall < FALL_TOLERANCE.get(env_id, 1e-3), f"{env_id} seed {s}: the reward falls by {fall:.4f}"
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


def test_stack_stages_are_bounded_and_box_ordered() -> None:
    """Any state of the 2-box stack: with s boxes stacked from the bottom, the reward lies in [0.8 s / n,
    0.8 (s + 1) / n); going for the next box below (0.8 s + 0.2) / n, holding it at least (0.8 s + 0.4) / n;
    1 with every box stacked."""
    task = gymnasium.make("GantryStackDense-v2").unwrapped.task
    n, rng, m = task.n, np.random.default_rng(0), 4000
    d = rng.uniform(0.0, 1.0, (m, n)) * rng.integers(0, 2, (m, n))  # about half the boxes on their places
    grasped = (rng.uniform(size=(m, n)) < 0.3) * 1.0
    terms = task.staged_terms(d, grasped, rng.uniform(0.0, 2.0, (m, n)))
    total = sum(terms.values())
    stacked = (d < task.distance_threshold) & (grasped < 0.5)
    s = np.sum(np.cumprod(stacked, axis=1), axis=1)
    k = np.minimum(s, n - 1)
    held = grasped[np.arange(m), k] > 0.5
    for t, w in task.weights.items():
        assert terms[t].min() >= 0.0 and terms[t].max() <= w + 1e-12, t
    todo = s < n
    assert np.all(total[todo] >= 0.8 * s[todo] / n - 1e-12) and np.all(total[todo] < 0.8 * (s[todo] + 1) / n)
    free, grip = todo & ~held, todo & held
    assert np.all(total[free] < (0.8 * s[free] + 0.2) / n) and np.all(total[grip] >= (0.8 * s[grip] + 0.4) / n - 1e-12)
    np.testing.assert_allclose(total[~todo], 1.0)


@pytest.mark.parametrize("env_id", ["GantryRackRetrieveDense-v2", "GantryRackStoreDense-v2"])
def test_rack_stages_are_bounded_and_ordered(env_id: str) -> None:
    """Any state: before the grasp below 0.2, held in [0.4, 0.8), let go in place 0.8, 1 on success."""
    task = gymnasium.make(env_id).unwrapped.task
    rng, m = np.random.default_rng(0), 1000
    d = rng.uniform(0.0, 2.0, m)
    tcp, extracted = rng.uniform(0.0, 2.0, m), rng.uniform(0.0, 1.0, m)
    no, yes = np.zeros(m, dtype=bool), np.ones(m, dtype=bool)
    totals = {}
    for name, held, in_place, success in (
        ("free", no, no, no),
        ("held", yes, no, no),
        ("in place", no, yes, no),
        ("success", no, yes, yes),
    ):
        terms = task.staged_terms(d, held * 1.0, tcp, extracted, in_place, success)
        for t, w in task.weights.items():
            assert terms[t].min() >= 0.0 and terms[t].max() <= w + 1e-12, (name, t)
        totals[name] = sum(terms.values())
    assert totals["free"].max() < 0.2 and totals["free"].min() > 0.0
    assert totals["held"].min() >= 0.4 and totals["held"].max() < 0.8
    np.testing.assert_allclose(totals["in place"], 0.8)
    np.testing.assert_allclose(totals["success"], 1.0)
