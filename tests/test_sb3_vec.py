"""The SB3 adapter of the native vector env: SB3's DummyVecEnv semantics, and PPO / SAC+HER learn on it."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from stable_baselines3 import PPO, SAC, HerReplayBuffer
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

import gantry_env  # noqa: F401
from gantry_env.errors import GantryValueError
from gantry_env.sb3 import GantrySB3VecEnv

LIMIT = 7


def _pair(env_id: str, n: int, num_workers: int = 0, **kwargs: object) -> tuple[GantrySB3VecEnv, DummyVecEnv]:
    ours = GantrySB3VecEnv(
        env_id, num_envs=n, num_threads=2, num_workers=num_workers, max_episode_steps=LIMIT, **kwargs
    )
    ref = DummyVecEnv(
        [lambda: gymnasium.make(env_id, max_episode_steps=LIMIT, **kwargs) for _ in range(n)]  # type: ignore[arg-type]
    )
    return ours, ref


@pytest.mark.parametrize(
    ("env_id", "num_workers"),
    [("GantryPickAndPlaceDense-v1", 0), ("GantryReach-v0", 0), ("GantryPickAndPlaceDense-v2", 2)],
)
def test_same_as_dummy_vec_env(env_id: str, num_workers: int) -> None:
    """Same seeds and actions as SB3's DummyVecEnv over gymnasium.make: obs, rewards, dones, the infos
    (terminal_observation, TimeLimit.truncated) and reset_infos, through two episode ends; the worlds
    in this process or in worker processes."""
    ours, ref = _pair(env_id, 3, num_workers=num_workers)
    for v in (ours, ref):
        v.seed(11)
    o1, o2 = ours.reset(), ref.reset()
    for k in o2:
        np.testing.assert_array_equal(o1[k], o2[k])
    assert ours.reset_infos == ref.reset_infos
    rng = np.random.default_rng(0)
    dones_seen = 0
    for _ in range(2 * LIMIT + 1):
        a = rng.uniform(-1, 1, (3, *ours.action_space.shape)).astype(np.float32)
        (ob1, r1, d1, i1), (ob2, r2, d2, i2) = ours.step(a), ref.step(a)
        for k in ob2:
            np.testing.assert_array_equal(ob1[k], ob2[k])
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        assert r1.dtype == r2.dtype
        for x, y in zip(i1, i2, strict=True):
            assert x.keys() == y.keys()
            for k in y:
                if k == "terminal_observation":
                    for kk in y[k]:
                        np.testing.assert_array_equal(x[k][kk], y[k][kk])
                else:
                    assert x[k] == y[k], k
        assert ours.reset_infos == ref.reset_infos
        dones_seen += int(d2.sum())
    assert dones_seen == 6  # two ends per world, each with its terminal observation compared
    ours.close()
    ref.close()


@pytest.mark.parametrize("num_workers", [0, 2])
def test_compute_reward_is_one_batched_call(num_workers: int) -> None:
    ours = GantrySB3VecEnv("GantryPickAndPlace-v1", num_envs=2, num_workers=num_workers)
    ours.reset()
    _, _, _, infos = ours.step(np.zeros((2, 5), dtype=np.float32))
    ag = np.random.default_rng(0).uniform(-0.5, 0.5, (64, 3))
    dg = ag + 0.02
    dg[::2] += 0.5
    (r,) = ours.env_method("compute_reward", ag, dg, np.array([infos[0]] * 64), indices=[0])
    assert r.shape == (64,)
    np.testing.assert_array_equal(r, [-1.0 if i % 2 == 0 else 0.0 for i in range(64)])
    assert ours.get_attr("control_type") == ["ee", "ee"]
    ours.set_attr("tag", "b", indices=[1])
    assert ours.get_attr("tag", indices=[1]) == ["b"]
    (dist,) = ours.env_method("set_reset_distribution", held_start_probability=1.0, indices=[1])
    assert dist["held_start_probability"] == 1.0
    box_z = ours.reset()["achieved_goal"][:, 2]  # world 1 starts with the box held, world 0 on the floor
    assert box_z[0] < 0.05 < 0.1 < box_z[1], box_z
    with pytest.raises(GantryValueError, match="step_async"):
        ours.step_wait()
    ours.close()


def test_ppo_learns_on_it_briefly() -> None:
    venv = VecMonitor(GantrySB3VecEnv("GantryReachDense-v1", num_envs=4, num_threads=2, max_episode_steps=20))
    model = PPO("MultiInputPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(256)
    assert model.num_timesteps == 256
    assert len(model.ep_info_buffer) >= 4 * (256 // 4 // 20)  # VecMonitor saw the episodes end
    venv.close()


def test_sac_her_learns_on_it_briefly() -> None:
    venv = GantrySB3VecEnv("GantryPickAndPlace-v1", num_envs=2, max_episode_steps=25)
    model = SAC(
        "MultiInputPolicy",
        venv,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        learning_starts=100,
        batch_size=32,
        policy_kwargs={"net_arch": [32, 32]},
        seed=0,
        device="cpu",
    )
    model.learn(200)
    assert model.num_timesteps == 200 and model.replay_buffer.size() == 100  # 2 worlds x 100 steps
    venv.close()


def test_monitor_over_dummy_still_matches_the_episode_lengths() -> None:
    """VecMonitor over the adapter reports the same episode lengths and returns as Monitor per env."""
    ours = VecMonitor(GantrySB3VecEnv("GantryReachDense-v0", num_envs=2, max_episode_steps=LIMIT))
    ref = DummyVecEnv(
        [lambda: Monitor(gymnasium.make("GantryReachDense-v0", max_episode_steps=LIMIT)) for _ in range(2)]
    )
    ours.seed(3)
    ref.seed(3)
    ours.reset()
    ref.reset()
    for _ in range(LIMIT):
        a = np.zeros((2, 4), dtype=np.float32)
        *_, i1 = ours.step(a)
        *_, i2 = ref.step(a)
    for x, y in zip(i1, i2, strict=True):
        assert x["episode"]["l"] == y["episode"]["l"] == LIMIT
        assert x["episode"]["r"] == pytest.approx(y["episode"]["r"], abs=1e-5)
