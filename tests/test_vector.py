"""The native vector env (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``).

World i of the vector env must give what ``gymnasium.make(id)`` gives for the same seeds and actions,
through episode ends and autoresets, for every id and control type; threads must not change a bit.
"""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import gantry_env
from gantry_env.envs.vector import GantryVectorEnv
from gantry_env.registration import control_types_of

CASES = [(env_id, ct) for env_id in gantry_env.ENV_IDS for ct in control_types_of(env_id)]
N_WORLDS = 3
LIMIT = 9  # short episodes: every world ends (and autoresets) several times in STEPS steps
STEPS = 25
SEED = 40


def make_vec(env_id: str, control_type: str, **kwargs: Any) -> GantryVectorEnv:
    env = gymnasium.make_vec(
        env_id,
        num_envs=kwargs.pop("num_envs", N_WORLDS),
        vectorization_mode="vector_entry_point",
        control_type=control_type,
        **kwargs,
    )
    assert isinstance(env, GantryVectorEnv)
    return env


def _actions(env: gymnasium.vector.VectorEnv, steps: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, (steps, *env.action_space.shape)).astype(np.float32)


def _single_rollout(env_id: str, control_type: str, world: int, actions: np.ndarray, **kwargs: Any) -> list[tuple]:
    """World ``world`` replayed in a single made env under gymnasium's next-step autoreset protocol."""
    env = gymnasium.make(env_id, control_type=control_type, max_episode_steps=LIMIT, **kwargs)
    obs, info = env.reset(seed=SEED + world)
    out = [(obs, 0.0, False, False, info)]
    ended = False
    for a in actions[:, world]:
        if ended:
            obs, info = env.reset()
            row = (obs, 0.0, False, False, info)
        else:
            row = env.step(a)
        out.append(row)
        ended = bool(row[2] or row[3])
    env.close()
    return out


def _assert_same(vec_row: tuple, single_row: tuple, world: int, where: str) -> None:
    obs, reward, terminated, truncated, info = vec_row
    s_obs, s_reward, s_terminated, s_truncated, s_info = single_row
    for k in s_obs:
        np.testing.assert_allclose(obs[k][world], s_obs[k], rtol=0, atol=1e-9, err_msg=f"{where} obs[{k}]")
    assert reward[world] == pytest.approx(s_reward, abs=1e-9), where
    assert bool(terminated[world]) == bool(s_terminated) and bool(truncated[world]) == bool(s_truncated), where
    keys = {k for k in info if not k.startswith("_") and info["_" + k][world]}
    assert keys == set(s_info), (where, sorted(keys ^ set(s_info)))
    for k, v in s_info.items():
        assert float(info[k][world]) == pytest.approx(float(v), abs=1e-9), (where, k)


@pytest.mark.parametrize(
    ("env_id", "control_type", "kwargs"),
    [pytest.param(i, ct, {}, id=f"{i}-{ct}") for i, ct in CASES]
    + [
        pytest.param(
            "GantryPickAndPlaceDense-v1", "ee", {"randomize": True}, id="GantryPickAndPlaceDense-v1-ee-randomize"
        )
    ],
)
def test_world_i_is_the_single_env(env_id: str, control_type: str, kwargs: dict[str, Any]) -> None:
    """Same seeds and actions: observations, rewards, terminations, truncations and infos to 1e-9,
    through episode ends and next-step autoresets (LIMIT-step episodes); with domain randomisation too."""
    env = make_vec(env_id, control_type, max_episode_steps=LIMIT, num_threads=2, **kwargs)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    actions = _actions(env, STEPS, seed=1)
    rows = [env.reset(seed=SEED)]
    rows[0] = (rows[0][0], np.zeros(N_WORLDS), np.zeros(N_WORLDS, bool), np.zeros(N_WORLDS, bool), rows[0][1])
    rows += [env.step(a) for a in actions]
    env.close()
    n_ends = 0
    for w in range(N_WORLDS):
        single = _single_rollout(env_id, control_type, w, actions, **kwargs)
        for t, (vrow, srow) in enumerate(zip(rows, single, strict=True)):
            _assert_same(vrow, srow, w, f"{env_id} {control_type} world {w} step {t}")
            n_ends += bool(srow[3])
    assert n_ends >= N_WORLDS * 2  # the comparison went through episode ends and autoresets


def test_threads_change_nothing() -> None:
    """1, 2 and 3 threads give bit-identical batches (each world is stepped by exactly one thread)."""
    results = []
    for threads in (1, 2, 3):
        env = make_vec("GantryPickAndPlace-v1", "ee", num_envs=5, num_threads=threads, max_episode_steps=LIMIT)
        actions = _actions(env, 20, seed=3)
        obs, _ = env.reset(seed=0)
        trace = [obs["observation"]]
        for a in actions:
            obs, r, *_ = env.step(a)
            trace += [obs["observation"], r]
        env.close()
        results.append(np.concatenate([np.ravel(x) for x in trace]))
    np.testing.assert_array_equal(results[0], results[1])
    np.testing.assert_array_equal(results[0], results[2])


def test_same_step_autoreset_gives_the_final_observation() -> None:
    """same_step: the world that ends returns its next episode's first observation; the last one is in
    info["final_obs"], equal to what next_step mode returns at that step."""
    kwargs = {"num_envs": 2, "max_episode_steps": 5}
    nxt = make_vec("GantryReach-v1", "ee", **kwargs)
    same = make_vec("GantryReach-v1", "ee", autoreset_mode="same_step", **kwargs)
    assert same.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    actions = _actions(nxt, 5, seed=0)
    nxt.reset(seed=7)
    same.reset(seed=7)
    for a in actions:
        o_n, r_n, _, tr_n, i_n = nxt.step(a)
        o_s, r_s, _, tr_s, i_s = same.step(a)
    assert tr_n.all() and tr_s.all() and i_s["_final_obs"].all()
    np.testing.assert_array_equal(r_n, r_s)
    for w in range(2):
        np.testing.assert_array_equal(i_s["final_obs"][w]["observation"], o_n["observation"][w])
        assert i_s["final_info"][w]["distance"] == i_n["distance"][w]
    o_n, *_ = nxt.step(actions[0])  # next_step: now the reset
    np.testing.assert_array_equal(o_n["observation"], o_s["observation"])
    for a in actions[1:3]:  # and from there both go on stepping the new episodes alike (no second reset)
        o_n, r_n, *_ = nxt.step(a)
        o_s, r_s, *_ = same.step(a)
        np.testing.assert_array_equal(o_n["observation"], o_s["observation"])
    nxt.close()
    same.close()


def test_reset_mask_seeds_and_options() -> None:
    env = make_vec("GantryReach-v0", "ee", num_envs=3)
    obs, _ = env.reset(seed=[5, 6, 7])
    single = gymnasium.make("GantryReach-v0")
    np.testing.assert_array_equal(obs["desired_goal"][1], single.reset(seed=6)[0]["desired_goal"])
    goal = [0.2, -0.1, 0.1]
    obs2, info = env.reset(options={"goal": goal, "reset_mask": np.array([False, True, False])})
    np.testing.assert_array_equal(obs2["desired_goal"][1], goal)
    np.testing.assert_array_equal(obs2["desired_goal"][[0, 2]], obs["desired_goal"][[0, 2]])  # not reset
    assert info["_distance"].tolist() == [False, True, False]
    env.close()


def test_bad_input_raises_and_changes_nothing() -> None:
    env = make_vec("GantryPickAndPlace-v1", "ee", num_envs=2, max_episode_steps=LIMIT)
    with pytest.raises(ValueError, match="reset"):
        env.step(np.zeros(env.action_space.shape))
    obs, _ = env.reset(seed=0)
    for _ in range(4):
        obs, *_ = env.step(np.full(env.action_space.shape, 0.3, dtype=np.float32))
    state = [(e.data.qpos.copy(), e.data.ctrl.copy()) for e in env.envs]
    elapsed = env._elapsed.copy()
    bad_actions = [np.zeros((3, 5)), np.zeros((2, 4)), np.where(np.eye(2, 5) > 0, np.nan, 0.0)]
    for bad in bad_actions:
        with pytest.raises(ValueError, match="actions must"):
            env.step(bad)
    with pytest.raises(ValueError, match="goal"):
        env.reset(options={"goal": [9.0, 0.0, 0.1]})
    with pytest.raises(ValueError, match="reset_mask"):
        env.reset(options={"reset_mask": [True, False]})
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=[1, 2, 3])
    for e, (qpos, ctrl) in zip(env.envs, state, strict=True):
        np.testing.assert_array_equal(e.data.qpos, qpos)
        np.testing.assert_array_equal(e.data.ctrl, ctrl)
    np.testing.assert_array_equal(env._elapsed, elapsed)  # the episode limit still counts from the real reset
    truncated_at = None
    for t in range(5, LIMIT + 3):
        *_, truncated, _ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        if truncated.all():
            truncated_at = t
            break
    assert truncated_at == LIMIT
    for kwargs, match in [
        ({"num_envs": 0}, "num_envs"),
        ({"num_threads": 0}, "num_threads"),
        ({"autoreset_mode": "sometimes"}, "autoreset_mode"),
        ({"render_mode": "human"}, "render_mode"),
        ({"control_type": "wheels"}, "control_type"),
    ]:
        with pytest.raises(ValueError, match=match):
            GantryVectorEnv(task="reach", **kwargs)
    env.close()


def test_make_vec_defaults_to_the_native_env_and_passes_the_limit() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "missing AutoresetMode metadata" or other warnings
        env = gymnasium.make_vec("GantryPickAndPlaceDense-v2", num_envs=2)  # the newest: no "out of date" warning
    assert isinstance(env, GantryVectorEnv)
    assert env.max_episode_steps == gymnasium.spec("GantryPickAndPlaceDense-v2").max_episode_steps
    assert env.single_observation_space == gymnasium.make("GantryPickAndPlaceDense-v2").observation_space
    env.close()


def _trace(env: GantryVectorEnv, actions: np.ndarray) -> list[tuple]:
    rows: list[tuple] = [env.reset(seed=SEED)]
    rows += [env.step(a) for a in actions]
    return rows


def _assert_same_batches(rows: list[tuple], ref: list[tuple], where: str) -> None:
    """Bit-identical batches and infos (gymnasium's vector format, final_obs / final_info included)."""
    for t, (row, ref_row) in enumerate(zip(rows, ref, strict=True)):
        *parts, info = row
        *ref_parts, ref_info = ref_row
        for k in ref_parts[0]:
            np.testing.assert_array_equal(parts[0][k], ref_parts[0][k], err_msg=f"{where} step {t} obs[{k}]")
        for x, y in zip(parts[1:], ref_parts[1:], strict=True):
            np.testing.assert_array_equal(x, y, err_msg=f"{where} step {t}")
        assert info.keys() == ref_info.keys(), (where, t)
        for k, v in ref_info.items():
            if k in ("final_obs", "final_info"):
                for w, (a, b) in enumerate(zip(info[k], v, strict=True)):
                    assert (a is None) == (b is None), (where, t, k, w)
                    for kk in b or {}:
                        np.testing.assert_array_equal(a[kk], b[kk], err_msg=f"{where} step {t} {k}[{w}][{kk}]")
            else:
                np.testing.assert_array_equal(info[k], v, err_msg=f"{where} step {t} info[{k}]")


@pytest.mark.parametrize(
    ("env_id", "control_type", "kwargs"),
    [
        ("GantryReach-v0", "joints", {"autoreset_mode": "same_step"}),
        ("GantryPickAndPlaceDense-v1", "ee", {"randomize": True}),
        ("GantryStack-v2", "ee_pose", {"autoreset_mode": "same_step"}),
        ("GantryRackRetrieveDense-v2", "joints", {}),
    ],
)
def test_worker_processes_give_what_the_worlds_here_give(env_id: str, control_type: str, kwargs: dict) -> None:
    """num_workers=2 (3 worlds: shares of 2 and 1): the batches, infos and final observations of the
    worlds in this process (each the single env: test_world_i_is_the_single_env), bit for bit, through
    episode ends and autoresets, with domain randomisation too."""
    here = make_vec(env_id, control_type, max_episode_steps=LIMIT, **kwargs)
    there = make_vec(env_id, control_type, max_episode_steps=LIMIT, num_workers=2, **kwargs)
    assert there.num_workers == 2 and there.single_observation_space == here.single_observation_space
    actions = _actions(here, STEPS, seed=2)
    ref = _trace(here, actions)
    _assert_same_batches(_trace(there, actions), ref, f"{env_id} {control_type}")
    assert sum(bool(r[3].any()) for r in ref[1:]) >= 2  # through episode ends
    here.close()
    there.close()


def test_worker_processes_bad_input_changes_nothing_and_their_worlds_are_reachable() -> None:
    here = make_vec("GantryPickAndPlace-v2", "ee", max_episode_steps=LIMIT)
    there = make_vec("GantryPickAndPlace-v2", "ee", max_episode_steps=LIMIT, num_workers=5)
    assert there.num_workers == N_WORLDS  # capped at one world each
    with pytest.raises(ValueError, match="reset"):
        there.step(np.zeros(there.action_space.shape))
    actions = _actions(here, 12, seed=4)
    for env in (here, there):
        env.reset(seed=1)
        for a in actions[:4]:
            env.step(a)
    for bad, match in [(np.zeros((2, 5)), "actions must"), (np.full((3, 5), np.nan), "actions must")]:
        with pytest.raises(ValueError, match=match):
            there.step(bad)
    with pytest.raises(ValueError, match="goal"):
        there.reset(options={"goal": [9.0, 0.0, 0.1]})
    with pytest.raises(ValueError, match="seed"):
        there.reset(seed=[1, 2])
    _assert_same_batches([there.step(a) for a in actions[4:]], [here.step(a) for a in actions[4:]], "after bad input")
    with pytest.raises(ValueError, match="worker processes"):
        _ = there.envs
    assert there.get_attr("version") == (2, 2, 2)
    there.set_attr("tag", ["a", "b", "c"])
    assert there.get_attr_worlds([2, 0], "tag") == ["c", "a"]
    assert there.call("set_reset_distribution", held_start_probability=0.25)[1]["held_start_probability"] == 0.25
    with pytest.raises(ValueError, match="one value per world"):
        there.set_attr("tag", ["a"])
    with pytest.raises(ValueError, match="world indices"):
        there.get_attr_worlds([3], "tag")
    with pytest.raises(AttributeError, match="no_such"):
        there.call("no_such")
    there.close()
    here.close()
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="num_workers"):
            GantryVectorEnv(task="reach", num_workers=bad)
    with pytest.raises(ValueError, match="control_type"):  # raised here, before a worker starts
        GantryVectorEnv(task="reach", control_type="wheels", num_workers=2)
