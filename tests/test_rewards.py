"""Dense rewards mean what docs/environments.md's "Rewards" says, term by term, through the public API only.

docs/environments.md: reach ``distance`` = -distance_weight |tcp - target|; pick-and-place ``reach`` =
-reach_weight |box - tcp|, ``grasp`` = +grasp_weight while the pads hold the box, ``lift`` =
+lift_weight (lifted fraction of 5 cm) while held, ``carry`` = -carry_weight |box - goal| while held,
``place`` = -place_weight |box - goal|; each term in ``info["reward_<term>"]``, the reward their sum,
``compute_reward(achieved_goal, desired_goal, info)`` the same number. The states are read from the
observation (the task's observation layout), never from the env's internals.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
import pytest

import gantry_env  # noqa: F401  (registers the ids)
from gantry_env.envs.robot import ROBOT_OBS
from gantry_env.envs.tasks.pick_and_place import PickAndPlace
from gantry_env.policies import make_scripted_policy

PNP, REACH = "GantryPickAndPlaceDense-v0", "GantryReachDense-v0"
PNP_TERMS = ("reach", "grasp", "lift", "carry", "place")
# Weights unlike the defaults and unlike one another, so a term using another's weight shows.
WEIGHTS = {"reach": 1.3, "grasp": 0.7, "lift": 0.4, "carry": 1.7, "place": 2.2}
BOX_HALF = 0.0225  # [m] a 45 mm box
LIFT_FULL = 0.05  # [m] the lift term counts the lifted fraction of 5 cm
OBJECT = np.array([0.35, -0.25, BOX_HALF])  # [m] on the floor
GOAL = np.array([-0.35, 0.25, BOX_HALF])  # [m] a floor goal 0.86 m away: grasp, lift, carry, lower, release
OPEN = np.array([0.0, 0.0, 0.0, 1.0], dtype=np.float32)  # ee action: stand still, gripper open
PNP_OBS = ROBOT_OBS + PickAndPlace.obs_fields  # the v0 pick-and-place observation's layout
TCP, OPENING, BOX = PNP_OBS["tcp_pos"], PNP_OBS["gripper_opening"], PNP_OBS["object_pos"]


def _make(env_id: str = PNP, **weights: float) -> gym.Env:
    return gym.make(env_id, **{f"{k}_weight": v for k, v in weights.items()})


def _terms(info: dict[str, Any]) -> dict[str, float]:
    return {k[len("reward_") :]: v for k, v in info.items() if k.startswith("reward_")}


def _held(o: np.ndarray) -> bool:
    """Clearly held (from the observation): pads closed on the box, box between them and off the floor."""
    rel = o[BOX] - o[TCP]
    return bool(np.abs(rel).max() < 0.01 and o[OPENING][0] < 2 * BOX_HALF + 0.002 and o[BOX][2] > BOX_HALF + 0.005)


def _free(o: np.ndarray) -> bool:
    """Clearly not held: the pads wider apart than the box, or the box away from the tcp."""
    return bool(o[OPENING][0] > 2 * BOX_HALF + 0.01 or np.linalg.norm(o[BOX] - o[TCP]) > 0.05)


class Rollout(NamedTuple):
    actions: list[np.ndarray]
    obs: list[dict[str, np.ndarray]]  # after each step
    rewards: list[float]
    infos: list[dict[str, Any]]


def _rollout(env: gym.Env, actions: list[np.ndarray] | None = None) -> Rollout:
    """One episode from the fixed OBJECT and GOAL: the scripted policy's, or ``actions`` replayed."""
    obs, _ = env.reset(seed=0, options={"object": OBJECT, "goal": GOAL})
    policy = make_scripted_policy(env)
    out = Rollout([], [], [], [])
    truncated, t = False, 0
    while not truncated and (actions is None or t < len(actions)):
        a = policy(obs) if actions is None else actions[t]
        obs, reward, _, truncated, info = env.step(a)
        out.actions.append(a)
        out.obs.append(obs)
        out.rewards.append(reward)
        out.infos.append(info)
        t += 1
    return out


@pytest.fixture(scope="module")
def rollout() -> Rollout:
    env = _make(**WEIGHTS)
    try:
        return _rollout(env)
    finally:
        env.close()


# ----------------------------------------------------------------------------------------------
# pick-and-place
# ----------------------------------------------------------------------------------------------
def test_terms_at_the_start() -> None:
    """Box on the floor, gripper open at home: grasp, lift and carry are 0; reach and place are the
    weighted distances box-tcp and box-goal."""
    env = _make(**WEIGHTS)
    env.reset(seed=0, options={"object": OBJECT, "goal": GOAL})
    obs, reward, _, _, info = env.step(OPEN)
    o = obs["observation"]
    terms = _terms(info)
    assert set(terms) == set(PNP_TERMS), f"terms {sorted(terms)}"
    assert _free(o)
    assert terms["grasp"] == 0.0 and terms["lift"] == 0.0 and terms["carry"] == 0.0, terms
    np.testing.assert_allclose(obs["achieved_goal"], OBJECT, atol=1e-4)  # the box rests where it was put
    np.testing.assert_array_equal(obs["desired_goal"], GOAL)
    d_goal = np.linalg.norm(obs["achieved_goal"] - GOAL)
    assert terms["place"] == pytest.approx(-WEIGHTS["place"] * d_goal, rel=1e-12, abs=1e-15)
    assert terms["place"] == pytest.approx(-WEIGHTS["place"] * np.linalg.norm(OBJECT - GOAL), abs=1e-4)
    assert terms["reach"] == pytest.approx(-WEIGHTS["reach"] * np.linalg.norm(o[BOX] - o[TCP]), rel=1e-12)
    assert reward == pytest.approx(sum(terms.values()), rel=1e-12)
    assert env.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) == pytest.approx(
        reward, rel=1e-12
    )
    env.close()


def test_reach_and_place_are_higher_in_a_better_state() -> None:
    """The same goal, the box near the tcp or far from it; the same box, the goal near it or far."""
    env = _make(**WEIGHTS)

    def terms_after_reset(obj: np.ndarray, goal: np.ndarray) -> dict[str, float]:
        env.reset(seed=0, options={"object": obj, "goal": goal})
        return _terms(env.step(OPEN)[4])

    near_tcp = np.array([0.2, 0.0, BOX_HALF])  # under the tcp at home (0.2 m in +x of the crab)
    far = np.array([-0.8, 0.45, BOX_HALF])
    goal = np.array([0.5, -0.4, BOX_HALF])
    a, b = terms_after_reset(near_tcp, goal), terms_after_reset(far, goal)
    assert a["reach"] > b["reach"], (a, b)
    c, d = terms_after_reset(far, np.array([-0.7, 0.4, BOX_HALF])), terms_after_reset(far, goal)
    assert c["place"] > d["place"], (c, d)
    assert c["reach"] == pytest.approx(d["reach"], abs=1e-9)  # the goal does not enter the reach term
    env.close()


def test_the_scripted_rollout_grasps_lifts_carries_and_releases(rollout: Rollout) -> None:
    held = [_held(o["observation"]) for o in rollout.obs]
    free = [_free(o["observation"]) for o in rollout.obs]
    lifted = [o["observation"][BOX][2] - BOX_HALF for o in rollout.obs]  # [m]
    assert free[0] and free[-1], "the box is not held at the start, nor after the release"
    assert any(h and 0.005 < z < 0.9 * LIFT_FULL for h, z in zip(held, lifted, strict=True)), "no partial lift"
    assert sum(h and z > LIFT_FULL for h, z in zip(held, lifted, strict=True)) > 10, "no carry above 5 cm"
    assert rollout.infos[-1]["is_success"] == 1.0


def test_grasp_lift_carry_count_only_while_held(rollout: Rollout) -> None:
    w = WEIGHTS
    for t, (obs, info) in enumerate(zip(rollout.obs, rollout.infos, strict=True)):
        o, terms = obs["observation"], _terms(info)
        d_goal = np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"])
        np.testing.assert_allclose(obs["achieved_goal"], o[BOX], atol=0, err_msg="achieved goal is the box")
        assert terms["reach"] == pytest.approx(-w["reach"] * np.linalg.norm(o[BOX] - o[TCP]), rel=1e-12), t
        assert terms["place"] == pytest.approx(-w["place"] * d_goal, rel=1e-12, abs=1e-15), t
        if _free(o):
            assert (terms["grasp"], terms["lift"], terms["carry"]) == (0.0, 0.0, 0.0), f"step {t}: {terms}"
        if _held(o):
            fraction = min(max((o[BOX][2] - BOX_HALF) / LIFT_FULL, 0.0), 1.0)
            assert terms["grasp"] == pytest.approx(w["grasp"], rel=1e-12), f"step {t}: {terms}"
            assert terms["lift"] == pytest.approx(w["lift"] * fraction, rel=1e-9, abs=1e-12), f"step {t}: {terms}"
            assert terms["carry"] == pytest.approx(-w["carry"] * d_goal, rel=1e-12, abs=1e-15), f"step {t}: {terms}"


def test_reward_is_the_sum_of_the_terms_and_compute_reward(rollout: Rollout) -> None:
    env = _make(**WEIGHTS)
    rewards = np.array(rollout.rewards)  # (T,)
    np.testing.assert_allclose(rewards, [sum(_terms(i).values()) for i in rollout.infos], rtol=1e-12, atol=1e-15)
    achieved = np.stack([o["achieved_goal"] for o in rollout.obs])  # (T, 3)
    desired = np.stack([o["desired_goal"] for o in rollout.obs])  # (T, 3)
    batched = env.unwrapped.compute_reward(achieved, desired, rollout.infos)  # (T,)
    np.testing.assert_allclose(batched, rewards, rtol=1e-12, atol=1e-15)
    one = [env.unwrapped.compute_reward(a, d, i) for a, d, i in zip(achieved, desired, rollout.infos, strict=True)]
    np.testing.assert_allclose(one, rewards, rtol=1e-12, atol=1e-15)
    # Another goal (as HER relabels): carry and place follow the new goal, reach/grasp/lift don't.
    other = desired + np.array([0.3, -0.2, 0.0])
    held = np.array([i["reward_grasp"] != 0.0 for i in rollout.infos])  # (T,)
    d_other = np.linalg.norm(achieved - other, axis=-1)  # (T,)
    relabelled = env.unwrapped.compute_reward(achieved, other, rollout.infos)
    goal_free = np.array([i["reward_reach"] + i["reward_grasp"] + i["reward_lift"] for i in rollout.infos])
    expected = goal_free - WEIGHTS["carry"] * held * d_other - WEIGHTS["place"] * d_other
    np.testing.assert_allclose(relabelled, expected, rtol=1e-12, atol=1e-12)
    env.close()


@pytest.mark.parametrize("term", PNP_TERMS)
def test_a_weight_scales_its_own_term_only(rollout: Rollout, term: str) -> None:
    """The same actions with one weight tripled: that term triples, the others and the motion don't change."""
    env = _make(**{**WEIGHTS, term: 3 * WEIGHTS[term]})
    replay = _rollout(env, rollout.actions)
    env.close()
    assert len(replay.infos) == len(rollout.infos)
    scaled = 0
    for t, (a, b) in enumerate(zip(rollout.infos, replay.infos, strict=True)):
        np.testing.assert_array_equal(rollout.obs[t]["observation"], replay.obs[t]["observation"])
        ta, tb = _terms(a), _terms(b)
        for k in PNP_TERMS:
            factor = 3.0 if k == term else 1.0
            assert tb[k] == pytest.approx(factor * ta[k], rel=1e-12, abs=1e-15), f"step {t}, {k}"
        scaled += ta[term] != 0.0
        assert replay.rewards[t] == pytest.approx(sum(tb.values()), rel=1e-12, abs=1e-15)
    assert scaled > 10, f"{term} was non-zero in only {scaled} steps"


def test_default_weights_are_positive_and_make_the_sum() -> None:
    """Without weight arguments the terms keep their meaning (signs) and still sum to the reward."""
    env = _make()
    env.reset(seed=0, options={"object": OBJECT, "goal": GOAL})
    obs, reward, _, _, info = env.step(OPEN)
    terms = _terms(info)
    o = obs["observation"]
    reach_w = -terms["reach"] / np.linalg.norm(o[BOX] - o[TCP])
    place_w = -terms["place"] / np.linalg.norm(obs["achieved_goal"] - GOAL)
    assert reach_w > 0 and place_w > 0
    assert reward == pytest.approx(sum(terms.values()), rel=1e-12)
    env.close()


# ----------------------------------------------------------------------------------------------
# reach
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("weight", [1.0, 2.5])
def test_reach_distance_term(weight: float) -> None:
    env = _make(REACH, distance=weight)
    goal = np.array([0.6, -0.3, 0.1])
    policy = make_scripted_policy(env)
    obs, _ = env.reset(seed=0, options={"goal": goal})
    rewards = []
    for _ in range(15):
        obs, reward, _, _, info = env.step(policy(obs))
        terms = _terms(info)
        assert set(terms) == {"distance"}
        tcp = obs["observation"][TCP]
        np.testing.assert_array_equal(obs["achieved_goal"], tcp)
        assert terms["distance"] == pytest.approx(-weight * np.linalg.norm(tcp - goal), rel=1e-12, abs=1e-15)
        assert reward == pytest.approx(terms["distance"], rel=1e-12, abs=1e-15)
        assert env.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) == pytest.approx(
            reward, rel=1e-12, abs=1e-15
        )
        rewards.append(reward)
    env.close()
    assert rewards[-1] > rewards[0] + 0.3 * weight  # closer to the target: a higher reward
