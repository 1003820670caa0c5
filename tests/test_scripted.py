"""The scripted Jacobian-IK policies solve every env, in both control types.

Default suite: a seeded handful of episodes per id and control type, each a success at the end of
the episode, well inside the episode limit. ``-m slow``: 1,000 seeded episodes per id and control
type through :func:`gantry_env.evaluation.evaluate_policy`, success at the end >= 99.5 %.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import gantry_env
from gantry_env.envs import OBS_SLICES
from gantry_env.policies import ScriptedPickAndPlace, ScriptedReach, make_scripted_policy

CONTROL_TYPES = ("ee", "joints")
SEEDS = range(6)  # per id and control type in the default suite
SLOW_EPISODES = 1000
SLOW_MIN_SUCCESS = 0.995


def _run_episode(env: gym.Env, policy, seed: int) -> tuple[bool, int | None, float, int]:
    """(success at the end, first successful step or None, final distance [m], steps)."""
    obs, _ = env.reset(seed=seed)
    first = None
    steps = 0
    while True:
        a = policy(obs)
        assert env.action_space.contains(a), f"action {a} outside {env.action_space}"
        obs, _, terminated, truncated, info = env.step(a)
        steps += 1
        if info["is_success"] and first is None:
            first = steps
        if terminated or truncated:
            return bool(info["is_success"]), first, float(info["distance"]), steps


@pytest.mark.parametrize("control_type", CONTROL_TYPES)
@pytest.mark.parametrize("env_id", gantry_env.ENV_IDS)
def test_scripted_policy_succeeds(env_id: str, control_type: str) -> None:
    env = gym.make(env_id, control_type=control_type)
    policy = make_scripted_policy(env)
    limit = env.spec.max_episode_steps
    threshold = env.unwrapped.task.distance_threshold
    try:
        for seed in SEEDS:
            success, first, distance, steps = _run_episode(env, policy, seed)
            assert steps == limit
            assert success, f"{env_id} {control_type} seed {seed}: final distance {distance:.4f} m"
            assert distance < threshold
            # a wide margin to the limit: the scripted policy is the baseline the limits were set by
            assert first is not None and first <= 0.75 * limit, f"seed {seed}: first success at step {first}"
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ["GantryReach-v0", "GantryPickAndPlace-v0"])
def test_make_scripted_policy_picks_the_task_and_control_type(env_id: str) -> None:
    for control_type, n in (("ee", 4), ("joints", 9)):
        env = gym.make(env_id, control_type=control_type)
        policy = make_scripted_policy(env)
        expected = ScriptedReach if "Reach" in env_id else ScriptedPickAndPlace
        assert type(policy) is expected
        assert policy.control_type == control_type
        obs, _ = env.reset(seed=0)
        assert policy(obs).shape == (n,)
        env.close()


def test_predict_matches_call_single_and_batched() -> None:
    env = gym.make("GantryPickAndPlace-v0")
    policy = make_scripted_policy(env)
    observations = []
    obs, _ = env.reset(seed=3)
    for _ in range(30):
        observations.append(obs)
        obs, *_ = env.step(policy(obs))
    env.close()
    single = np.stack([policy.predict(o, deterministic=True)[0] for o in observations])
    called = np.stack([policy(o) for o in observations])
    batch = {k: np.stack([o[k] for o in observations]) for k in observations[0]}
    batched, state = policy.predict(batch, deterministic=True)
    assert state is None
    np.testing.assert_array_equal(single, called)
    np.testing.assert_array_equal(batched, called)
    assert np.ptp(called, axis=0).max() > 0  # the policy did something over those 30 steps


def test_reach_policy_moves_the_tcp_towards_the_goal() -> None:
    env = gym.make("GantryReach-v0")
    policy = make_scripted_policy(env)
    obs, _ = env.reset(seed=11)
    d0 = np.linalg.norm(obs["observation"][OBS_SLICES["tcp_pos"]] - obs["desired_goal"])
    for _ in range(5):
        obs, *_ = env.step(policy(obs))
    d5 = np.linalg.norm(obs["observation"][OBS_SLICES["tcp_pos"]] - obs["desired_goal"])
    env.close()
    assert d0 > 0.1
    assert d5 < d0 - 0.05  # 5 steps of up to 40 mm each: most of that spent on closing in


@pytest.mark.slow
@pytest.mark.parametrize("control_type", CONTROL_TYPES)
@pytest.mark.parametrize("env_id", gantry_env.ENV_IDS)
def test_scripted_policy_1000_episodes(env_id: str, control_type: str) -> None:
    from gantry_env.evaluation import evaluate_policy

    r = evaluate_policy(env_id, "scripted", episodes=SLOW_EPISODES, seed=0, control_type=control_type)
    s = r.steps_to_success
    print(
        f"\n{env_id} {control_type}: success {r.success_rate:.4f} "
        f"(95% CI {r.success_rate_ci95[0]:.4f}-{r.success_rate_ci95[1]:.4f}), any {r.success_any_rate:.4f}, "
        f"steps to success median {s['median']} p95 {s['p95']} max {s['max']} of {r.max_episode_steps}, "
        f"{r.wall_time_s:.0f} s"
    )
    failed = [e.seed for e in r.episode_results if not e.success_end]
    assert r.success_rate >= SLOW_MIN_SUCCESS, f"failed seeds: {failed[:20]}"
