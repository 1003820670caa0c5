"""The Gymnasium API of every registered env id, for both control types.

Checkers (gymnasium's and SB3's, no warning), determinism, reset options, rewards (batched as HER
needs them), bad input, rendering, pickling and vectorisation, the scripted policies, an SB3 HER
smoke run. Rendering is headless (``import gantry_env`` selects EGL without a display); no test ever asks for the
"human" render mode: a window aborts the process on a machine without a display.
"""

from __future__ import annotations

import pickle
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import gymnasium
import mujoco
import numpy as np
import pytest

import gantry_env
from gantry_env.envs.gantry import GantryEnv
from gantry_env.envs.tasks import Task, pick_and_place, rack, stack, task_class
from gantry_env.errors import GantryValueError
from gantry_env.model import constants as C
from gantry_env.policies import make_scripted_policy
from gantry_env.registration import control_types_of

CASES = [(env_id, ct) for env_id in gantry_env.ENV_IDS for ct in control_types_of(env_id)]
CASE_IDS = [f"{env_id}-{ct}" for env_id, ct in CASES]
SPARSE_IDS = [i for i in gantry_env.ENV_IDS if gantry_env.registration.ENV_SPECS[i][0]["reward_type"] == "sparse"]
DENSE_IDS = [i for i in gantry_env.ENV_IDS if gantry_env.registration.ENV_SPECS[i][0]["reward_type"] == "dense"]


def task_of(env_id: str) -> str:
    return gantry_env.registration.ENV_SPECS[env_id][0]["task"]


def task_cls(env_id: str) -> type[Task]:
    """The task class of an id: what a generic test needs of a task, the task declares (its examples)."""
    return task_class(task_of(env_id))


def make(env_id: str, control_type: str, **kwargs: Any) -> gymnasium.Env:
    return gymnasium.make(env_id, control_type=control_type, **kwargs)


@contextmanager
def no_warnings() -> Iterator[list[warnings.WarningMessage]]:
    """Fails the test if anything inside issues a warning (of any category, even a repeated one)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield caught
    assert not caught, "warnings issued:\n" + "\n".join(f"{w.category.__name__}: {w.message}" for w in caught)


def random_actions(space: gymnasium.spaces.Box, n: int, seed: int) -> np.ndarray:
    """(n, dim) actions in [-1, 1]; some rows saturated so that the gripper closes and joints travel."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(-1.0, 1.0, size=(n, *space.shape))
    a[::3] = np.sign(a[::3])
    return a.astype(np.float32)


def sim_state(env: gymnasium.Env, wrappers: bool = False) -> dict[str, np.ndarray]:
    """Copies of everything a step or a reset could change (and the wrappers' counters and flags)."""
    u = env.unwrapped
    d = u.data
    return {
        "qpos": d.qpos.copy(),
        "qvel": d.qvel.copy(),
        "ctrl": d.ctrl.copy(),
        "act": d.act.copy(),
        "time": np.array(d.time),
        "qacc_warmstart": d.qacc_warmstart.copy(),
        "goal": u.task.goal.copy(),
        "site_pos": u.model.site_pos.copy(),
        "rng": np.array(repr(u.np_random.bit_generator.state)),
    } | ({"wrappers": np.array(repr(wrapper_state(env)))} if wrappers else {})


def wrapper_state(env: gymnasium.Env) -> list[tuple[str, dict[str, Any]]]:
    """The plain-valued attributes (step counters, flags) of every wrapper of a made env, outermost first."""
    out = []
    while isinstance(env, gymnasium.Wrapper):
        plain = {k: v for k, v in vars(env).items() if isinstance(v, bool | int | float | str | type(None))}
        out.append((type(env).__name__, plain))
        env = env.env
    return out


def assert_same_state(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def assert_same_obs(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def assert_same_info(a: dict[str, Any], b: dict[str, Any]) -> None:
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def rollout(env: gymnasium.Env, actions: np.ndarray) -> list[tuple[Any, ...]]:
    out = []
    for a in actions:
        out.append(env.step(a))
    return out


# --------------------------------------------------------------------------------------------------
# Checkers
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("env_id", "control_type"), CASES, ids=CASE_IDS)
def test_gymnasium_check_env_no_warning(env_id: str, control_type: str) -> None:
    from gymnasium.utils.env_checker import check_env

    env = make(env_id, control_type)
    # skip_render_check: gymnasium's checker would make every declared render mode, "human" included
    # (a GLFW window: aborts the process without a display); the render modes are tested below.
    with no_warnings():
        check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize(("env_id", "control_type"), CASES, ids=CASE_IDS)
def test_sb3_check_env_no_warning(env_id: str, control_type: str) -> None:
    from stable_baselines3.common.env_checker import check_env

    # The unwrapped env: gymnasium 1.x wrappers do not forward ``compute_reward`` as an attribute, and
    # SB3's checker calls ``env.compute_reward`` directly (SB3's HER goes through ``env_method``,
    # which does reach it: see test_sb3_her_smoke).
    env = make(env_id, control_type)
    with no_warnings():
        check_env(env.unwrapped, warn=True)
    env.close()


@pytest.mark.parametrize(("env_id", "control_type"), CASES, ids=CASE_IDS)
def test_spaces(env_id: str, control_type: str) -> None:
    env = make(env_id, control_type)
    version = env.spec.kwargs["version"]
    n_act = {(0, "ee"): 4, (0, "joints"): 9, (1, "ee"): 5, (1, "ee_pose"): 7, (1, "joints"): 9}[
        min(version, 1), control_type
    ]  # v2: v1's spaces
    assert env.action_space.shape == (n_act,)
    assert env.action_space.dtype == np.float32
    np.testing.assert_array_equal(env.action_space.low, -1.0)
    np.testing.assert_array_equal(env.action_space.high, 1.0)
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"observation", "achieved_goal", "desired_goal"}
    assert obs in env.observation_space
    for a in random_actions(env.action_space, 20, seed=1):
        obs, *_ = env.step(a)
        assert obs in env.observation_space
    assert env.spec.max_episode_steps == task_cls(env_id).max_episode_steps


# --------------------------------------------------------------------------------------------------
# Determinism
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("env_id", "control_type"), CASES, ids=CASE_IDS)
def test_same_seed_same_actions_same_trajectory(env_id: str, control_type: str) -> None:
    e1, e2 = make(env_id, control_type), make(env_id, control_type)
    o1, i1 = e1.reset(seed=123)
    o2, i2 = e2.reset(seed=123)
    assert_same_obs(o1, o2)
    assert_same_info(i1, i2)
    actions = random_actions(e1.action_space, 40, seed=7)
    for (ob1, r1, te1, tr1, in1), (ob2, r2, te2, tr2, in2) in zip(
        rollout(e1, actions), rollout(e2, actions), strict=True
    ):
        assert_same_obs(ob1, ob2)
        assert r1 == r2 and te1 == te2 and tr1 == tr2
        assert_same_info(in1, in2)
    # a different seed gives a different goal
    o3, _ = e2.reset(seed=124)
    assert not np.array_equal(o3["desired_goal"], o1["desired_goal"])


@pytest.mark.parametrize(("env_id", "control_type"), CASES, ids=CASE_IDS)
def test_reset_does_not_depend_on_history(env_id: str, control_type: str) -> None:
    used, fresh = make(env_id, control_type), make(env_id, control_type)
    used.reset(seed=5)
    rollout(used, random_actions(used.action_space, 60, seed=3))
    o_used, i_used = used.reset(seed=11)
    o_fresh, i_fresh = fresh.reset(seed=11)
    assert_same_obs(o_used, o_fresh)
    assert_same_info(i_used, i_fresh)
    s_used, s_fresh = sim_state(used), sim_state(fresh)
    assert_same_state(s_used, s_fresh)
    # and the episodes that follow are the same (no hidden state: warm starts, rate limiters, ...)
    actions = random_actions(used.action_space, 15, seed=4)
    for (ob1, r1, *_, in1), (ob2, r2, *_, in2) in zip(rollout(used, actions), rollout(fresh, actions), strict=True):
        assert_same_obs(ob1, ob2)
        assert r1 == r2
        assert_same_info(in1, in2)
    # an unseeded reset continues the seeded stream the same way in both
    assert_same_obs(used.reset()[0], fresh.reset()[0])


# --------------------------------------------------------------------------------------------------
# Reset options
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("env_id", "control_type"), CASES, ids=CASE_IDS)
def test_reset_options_set_exactly(env_id: str, control_type: str) -> None:
    env = make(env_id, control_type)
    u = env.unwrapped
    task = task_cls(env_id)
    opts = task.example_options()
    goal = task.goal_of(opts)
    obs, info = env.reset(seed=0, options=opts)
    assert info["is_success"] == 0.0  # a reset is not already a success
    np.testing.assert_array_equal(obs["desired_goal"], goal)
    marker = goal[-3:]  # the stack's marker: the top box's place
    np.testing.assert_array_equal(u.model.site_pos[u.sim.site_target], marker)
    np.testing.assert_array_equal(u.data.site_xpos[u.sim.site_target], marker)  # marker after mj_forward
    if "object" in opts:
        np.testing.assert_array_equal(obs["achieved_goal"], opts["object"])
        np.testing.assert_array_equal(u.sim.object_qpos[:3], opts["object"])
        np.testing.assert_array_equal(u.sim.object_qvel, 0.0)
        np.testing.assert_array_equal(u.obs_layout.get(obs["observation"], "object_pos"), opts["object"])
    if "objects" in opts:
        np.testing.assert_array_equal(obs["achieved_goal"], opts["objects"].ravel())
        for k, (pos, yaw) in enumerate(zip(opts["objects"], opts["object_yaws"], strict=True)):
            b = stack.box_name(k)
            np.testing.assert_array_equal(u.obs_layout.get(obs["observation"], f"{b}_pos"), pos)
            quat = u.obs_layout.get(obs["observation"], f"{b}_quat")
            assert pick_and_place.box_yaw(quat) == pytest.approx(yaw, abs=1e-12)
        np.testing.assert_array_equal(u.obs_layout.get(obs["observation"], "target_pos"), opts["target"])
    # the goal stays through the episode; the same options with another seed give the same scene
    for a in random_actions(env.action_space, 5, seed=0):
        obs, *_ = env.step(a)
    np.testing.assert_array_equal(obs["desired_goal"], goal)
    obs2, _ = env.reset(seed=99, options=opts)
    np.testing.assert_array_equal(obs2["desired_goal"], goal)
    # options=None and an empty dict draw at random, like no options
    o_none, _ = env.reset(seed=3, options=None)
    o_empty, _ = env.reset(seed=3, options={})
    o_plain, _ = env.reset(seed=3)
    assert_same_obs(o_none, o_plain)
    assert_same_obs(o_empty, o_plain)
    # the corners of the documented regions are accepted (the rack's own regions: tests/test_rack.py)
    for key, (low, high) in task.option_regions.items():
        for corner in (low, high):
            o, _ = env.reset(seed=0, options={key: corner})
            if key == "goal":
                np.testing.assert_array_equal(o["desired_goal"], corner)
            elif key == "object":
                np.testing.assert_array_equal(o["achieved_goal"], corner)
            else:  # e.g. the stack's footprint: the goal stands on it
                np.testing.assert_array_equal(o["desired_goal"], task.goal_of(dict(opts, **{key: corner})))


@pytest.mark.parametrize("env_id", gantry_env.ENV_IDS)
def test_reset_invalid_options_raise_and_leave_state(env_id: str) -> None:
    env = make(env_id, control_types_of(env_id)[0])
    env.reset(seed=0)
    rollout(env, random_actions(env.action_space, 5, seed=0))
    for name, options in task_cls(env_id).invalid_options():
        # the env's own state; gymnasium's TimeLimit zeroes its counter before it calls the env's reset
        # (the vector env's episode limit is the env's own: tests/test_vector.py checks it is kept)
        before = sim_state(env)
        with pytest.raises(ValueError) as err:
            env.reset(seed=1, options=options)
        assert_same_state(before, sim_state(env))
        msg = str(err.value)
        assert msg, name
        if name == "unknown-key":
            for key in env.unwrapped.task.option_keys:
                assert key in msg, (name, msg)
    # still usable after the errors
    env.reset(seed=1)
    env.step(env.action_space.sample())


# --------------------------------------------------------------------------------------------------
# Rewards
# --------------------------------------------------------------------------------------------------
def _collect(env: gymnasium.Env, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, list[dict[str, Any]], list[float]]:
    """n transitions of the scripted policy with some noise (grasps happen in pick-and-place)."""
    policy = make_scripted_policy(env)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    ag, dg, infos, rewards = [], [], [], []
    for t in range(n):
        a = policy(obs)
        if t % 8 == 7:
            a = np.clip(a + rng.normal(0.0, 0.3, a.shape), -1, 1).astype(np.float32)
        obs, r, _, _, info = env.step(a)
        ag.append(obs["achieved_goal"])
        dg.append(obs["desired_goal"])
        infos.append(info)
        rewards.append(r)
    return np.array(ag), np.array(dg), infos, rewards


@pytest.mark.parametrize(("env_id", "control_type"), CASES, ids=CASE_IDS)
def test_compute_reward_batched_equals_per_sample(env_id: str, control_type: str) -> None:
    env = make(env_id, control_type)
    u = env.unwrapped
    n = task_cls(env_id).rollout_steps
    ag, dg, infos, rewards = _collect(env, n, seed=2)
    # the reward step() returned is compute_reward of what it observed
    for i in range(n):
        assert rewards[i] == pytest.approx(float(u.compute_reward(ag[i], dg[i], infos[i])), abs=1e-12)
    # HER: relabelled goals (achieved goals of other steps, and random ones), infos as an object
    # array (as SB3's HerReplayBuffer passes them) or as a list
    rng = np.random.default_rng(0)
    relabel = np.concatenate(
        [ag[rng.permutation(n)][: n // 2], dg[: n - n // 2] + rng.normal(0, 0.05, (n - n // 2, ag.shape[1]))]
    )
    relabel[::5] = ag[::5]  # some exact hits: success under any threshold
    info_arr = np.array(infos, dtype=object)
    per_sample = np.array([u.compute_reward(ag[i], relabel[i], infos[i]) for i in range(n)], dtype=np.float64)
    for info_batch in (info_arr, infos):
        batch = np.asarray(u.compute_reward(ag, relabel, info_batch))
        assert batch.shape == (n,)
        np.testing.assert_allclose(batch, per_sample, rtol=0, atol=1e-12)
    # the same through the wrappers, as a vector env's env_method reaches it
    batch_w = env.get_wrapper_attr("compute_reward")(ag, relabel, info_arr)
    np.testing.assert_allclose(batch_w, per_sample, rtol=0, atol=1e-12)
    # two leading batch dimensions
    batch_2d = np.asarray(
        u.compute_reward(ag.reshape(2, n // 2, -1), relabel.reshape(2, n // 2, -1), info_arr.reshape(2, n // 2))
    )
    np.testing.assert_allclose(batch_2d.ravel(), per_sample, rtol=0, atol=1e-12)
    if task_cls(env_id).rollout_grasps:
        assert any(i["grasped"] for i in infos), "the scripted rollout never grasped: the test covers too little"


@pytest.mark.parametrize("env_id", SPARSE_IDS)
def test_sparse_reward_and_success(env_id: str) -> None:
    env = make(env_id, control_types_of(env_id)[0])
    u = env.unwrapped
    task = task_of(env_id)
    ag, dg, infos, rewards = _collect(env, task_cls(env_id).rollout_steps, seed=1)
    assert set(rewards) <= {0.0, -1.0}
    assert set(rewards) == {0.0, -1.0}, "the rollout should contain both failures and successes"
    for a, d, info, r in zip(ag, dg, infos, rewards, strict=True):
        dist = float(np.linalg.norm(a - d))
        assert info["distance"] == pytest.approx(dist, abs=1e-12)
        if task == "stack":  # every box in its place, all at rest, none held
            per_box = np.linalg.norm((a - d).reshape(-1, 3), axis=1)
            ok = (per_box < u.task.distance_threshold).all() and info["max_box_speed"] < stack.REST_SPEED
            assert info["is_success"] == float(ok and not info["grasped"])
        elif task in ("rack_retrieve", "rack_store"):  # in place, at its height, at rest, released
            ok = dist < u.task.distance_threshold and abs(a[2] - d[2]) < rack.REST_HEIGHT
            assert info["is_success"] == float(ok and info["box_speed"] < rack.REST_SPEED and not info["grasped"])
        elif type(u.task).success_of is Task.success_of:  # the base class's rule: the distance below the threshold
            assert info["is_success"] == float(dist < u.task.distance_threshold)
        else:  # a task's own rule (its file declares it)
            assert info["is_success"] == u.task.success(a, d, info)
        assert r == info["is_success"] - 1.0


@pytest.mark.parametrize("env_id", SPARSE_IDS)
@pytest.mark.parametrize("threshold", [0.02, 0.1])
def test_success_threshold_boundary(env_id: str, threshold: float) -> None:
    """A goal just inside / just outside distance_threshold of the achieved goal at reset."""
    env = make(env_id, control_types_of(env_id)[0], distance_threshold=threshold)
    u = env.unwrapped
    base = task_cls(env_id).example_options()
    if "goal" not in task_cls(env_id).option_regions:  # the boundary on a relabelled goal
        obs, info = env.reset(seed=0, options=base)
        ag = obs["achieved_goal"]
        assert info["is_success"] == 0.0  # the boxes lie apart
        for k in range(len(ag) // 3):
            for factor, success in ((0.9, 1.0), (1.1, 0.0)):
                goal = ag.copy()
                goal[3 * k] += threshold * factor
                assert float(u.compute_reward(ag, goal, info)) == success - 1.0
        return
    obs, _ = env.reset(seed=0, options=base)
    ag = obs["achieved_goal"].copy()
    direction = np.array([-np.sign(ag[0]) or 1.0, 0.0, 0.0])  # towards the centre: stays in the goal region
    for factor, success in ((0.9, 1.0), (1.1, 0.0)):
        goal = ag + direction * threshold * factor
        d = float(np.linalg.norm(goal - ag))
        assert (d < threshold) == bool(success)
        obs, info = env.reset(seed=0, options={**base, "goal": goal})
        np.testing.assert_allclose(obs["achieved_goal"], ag, atol=1e-12)
        assert info["is_success"] == success
        assert float(u.compute_reward(obs["achieved_goal"], goal, info)) == success - 1.0


@pytest.mark.parametrize(("env_id", "control_type"), [c for c in CASES if c[0] in DENSE_IDS])
def test_dense_reward_is_sum_of_terms(env_id: str, control_type: str) -> None:
    env = make(env_id, control_type)
    u = env.unwrapped
    _, _, infos, rewards = _collect(env, task_cls(env_id).rollout_steps, seed=3)
    expected_keys = {f"reward_{t}" for t in u.task.reward_terms}
    bonuses = ("reward_grasp", "reward_lift", "reward_released", "reward_standing", "reward_extract")  # positive
    for info, r in zip(infos, rewards, strict=True):
        keys = {k for k in info if k.startswith("reward_")}
        assert keys == expected_keys
        assert r == pytest.approx(sum(info[k] for k in keys), abs=1e-12)
        if u.task.staged:  # every stage in [0, its weight]
            for t, w in u.task.weights.items():
                assert -1e-12 <= info[f"reward_{t}"] <= w + 1e-12, (t, info[f"reward_{t}"])
            continue
        assert r <= max(0.0, sum(info.get(k, 0.0) for k in bonuses)) + 1e-12
    assert len(set(rewards)) > 5, "a dense reward should vary along a rollout"


def test_dense_weights_scale_terms() -> None:
    """Each ``<term>_weight`` argument scales exactly its term."""
    base = gymnasium.make("GantryPickAndPlaceDense-v0")
    scaled = gymnasium.make("GantryPickAndPlaceDense-v0", reach_weight=2.0, place_weight=0.5, grasp_weight=0.0)
    _, _, i_base, _ = _collect(base, 90, seed=4)
    _, _, i_scaled, _ = _collect(scaled, 90, seed=4)
    for a, b in zip(i_base, i_scaled, strict=True):
        assert b["reward_reach"] == pytest.approx(2.0 * a["reward_reach"], abs=1e-12)
        assert b["reward_place"] == pytest.approx(0.5 * a["reward_place"], abs=1e-12)
        assert b["reward_grasp"] == 0.0
        assert b["reward_lift"] == pytest.approx(a["reward_lift"], abs=1e-12)
    reach_scaled = gymnasium.make("GantryReachDense-v0", distance_weight=3.0)
    _, _, i_r, r_r = _collect(reach_scaled, 10, seed=0)
    for info, r in zip(i_r, r_r, strict=True):
        assert r == pytest.approx(-3.0 * info["distance"], abs=1e-12)


# --------------------------------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("env_id", "control_type"), CASES, ids=CASE_IDS)
def test_non_finite_and_misshapen_actions_raise_and_leave_state(env_id: str, control_type: str) -> None:
    env = make(env_id, control_type)
    env.reset(seed=0)
    rollout(env, random_actions(env.action_space, 5, seed=0))
    n = env.action_space.shape[0]
    bad = []
    for value in (np.nan, np.inf, -np.inf):
        for i in (0, n - 1):
            a = np.zeros(n)
            a[i] = value
            bad.append(a)
    bad += [
        np.zeros(n - 1),
        np.zeros(n + 1),
        np.zeros((1, n)),
        np.zeros(()),
        np.zeros(13 - n),
        [0.0] * (n + 1),
    ]
    for a in bad:
        before = sim_state(env, wrappers=True)
        with pytest.raises(ValueError, match="action"):
            env.step(a)
        assert_same_state(before, sim_state(env, wrappers=True))
    # still steps normally afterwards
    env.step(np.zeros(n, dtype=np.float32))


@pytest.mark.parametrize(("env_id", "control_type"), CASES, ids=CASE_IDS)
def test_out_of_range_actions_are_clipped(env_id: str, control_type: str) -> None:
    e_big, e_clip = make(env_id, control_type), make(env_id, control_type)
    e_big.reset(seed=8)
    e_clip.reset(seed=8)
    rng = np.random.default_rng(8)
    for _ in range(15):
        big = rng.uniform(-5.0, 5.0, size=e_big.action_space.shape)
        ob1, r1, *_, i1 = e_big.step(big)
        ob2, r2, *_, i2 = e_clip.step(np.clip(big, -1.0, 1.0))
        assert_same_obs(ob1, ob2)
        assert r1 == r2
        assert_same_info(i1, i2)
    # integer and float32 and list actions are all accepted
    e_big.step([0] * e_big.action_space.shape[0])
    e_big.step(np.zeros(e_big.action_space.shape, dtype=np.float32))


@pytest.mark.parametrize(
    ("kwargs", "must_list"),
    [
        ({"control_type": "cartesian"}, ["ee", "joints"]),
        ({"reward_type": "shaped"}, ["sparse", "dense"]),
        ({"task": "juggle"}, ["reach", "pick_and_place", "stack"]),
        ({"task": "stack", "version": 1, "n_boxes": 4}, ["n_boxes", "(2, 3)"]),
        ({"task": "stack", "version": 1, "n_boxes": 2.0}, ["n_boxes", "(2, 3)"]),
        ({"task": "stack", "version": 0}, ["version"]),
        ({"render_mode": "window"}, ["rgb_array", "depth_array"]),
        ({"task": "reach", "grasp_weight": 1.0}, ["distance_weight"]),
        (
            {"task": "pick_and_place", "distance_weight": 1.0},
            ["reach_weight", "grasp_weight", "lift_weight", "carry_weight", "place_weight"],
        ),
        ({"task": "reach", "speed": 2.0}, ["distance_weight"]),
        ({"distance_threshold": -0.05}, []),
        ({"distance_threshold": float("nan")}, []),
        ({"frame_skip": 0}, []),
    ],
    ids=lambda v: str(v) if not isinstance(v, list) else "",
)
def test_invalid_constructor_arguments(kwargs: dict[str, Any], must_list: list[str]) -> None:
    with pytest.raises(ValueError) as err:
        GantryEnv(**kwargs)
    for word in must_list:
        assert word in str(err.value), (word, str(err.value))


def test_invalid_arguments_through_make() -> None:
    with pytest.raises(ValueError, match="joints"):
        gymnasium.make("GantryReach-v0", control_type="torque")
    with pytest.raises(ValueError, match="place_weight"):
        gymnasium.make("GantryPickAndPlace-v0", plase_weight=1.0)


# --------------------------------------------------------------------------------------------------
# Rendering (headless, EGL)
# --------------------------------------------------------------------------------------------------
W, H = 160, 120


def _project(
    model: mujoco.MjModel, data: mujoco.MjData, cam_id: int, p_world: np.ndarray, width: int, height: int
) -> np.ndarray:
    """(N, 3) world points -> (N, 3) pixel (u, v) and depth [m] in camera ``cam_id``."""
    R_world_cam = data.cam_xmat[cam_id].reshape(3, 3)  # MuJoCo cameras look along -z, y up
    p_cam = (p_world - data.cam_xpos[cam_id]) @ R_world_cam  # (N, 3)
    depth = -p_cam[:, 2]
    f = 0.5 * height / np.tan(np.deg2rad(model.cam_fovy[cam_id]) / 2)  # [px]
    u = width / 2 + f * p_cam[:, 0] / depth
    v = height / 2 - f * p_cam[:, 1] / depth
    return np.stack([u, v, depth], axis=1)


@pytest.mark.parametrize("env_id", gantry_env.ENV_IDS)
def test_render_rgb_array(env_id: str) -> None:
    from gymnasium.utils.passive_env_checker import env_render_passive_checker

    # 320 x 240: the goal marker (a 25 mm sphere) covers a few dozen pixels of the overview
    width, height = 320, 240
    env = make(env_id, control_types_of(env_id)[0], render_mode="rgb_array", width=width, height=height)
    opts = task_cls(env_id).example_options()
    env.reset(seed=0, options=opts)
    with no_warnings():
        env_render_passive_checker(env.unwrapped)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.shape == (height, width, 3) and frame.dtype == np.uint8
    assert frame.std() > 10.0 and len(np.unique(frame.reshape(-1, 3), axis=0)) > 50, "blank frame"
    # the goal marker moves: a few pixels change a lot, the rest of the picture stays
    env.reset(seed=0, options=task_cls(env_id).moved_goal(opts))
    frame2 = env.render()
    changed = np.abs(frame.astype(int) - frame2.astype(int)).max(axis=-1) > 40
    assert changed.sum() >= 10, "moving the goal marker did not change the picture"
    assert changed.mean() < 0.05, "moving the goal marker changed the whole picture"
    env.close()
    env.close()  # closing twice is allowed


def test_render_depth_array() -> None:
    env = make("GantryPickAndPlace-v0", "ee", render_mode="depth_array", width=W, height=H)
    env.reset(seed=0)
    z_buffer = env.render()  # gymnasium's MujocoRenderer returns the raw OpenGL depth buffer in [0, 1]
    assert z_buffer.shape == (H, W) and np.issubdtype(z_buffer.dtype, np.floating)
    assert np.isfinite(z_buffer).all() and (z_buffer > 0).all() and (z_buffer <= 1).all()
    assert z_buffer.std() > 1e-4, "a depth image of the scene should not be flat"
    # metric depth [m] along the optical axis; where the world origin (under the arm) projects, the
    # nearest surface is no farther than the origin itself
    u = env.unwrapped
    m, d = u.model, u.data
    near, far = m.vis.map.znear * m.stat.extent, m.vis.map.zfar * m.stat.extent
    depth = near / (1.0 - z_buffer * (1.0 - near / far))  # (H, W) [m]
    cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, C.CAMERA_OVERVIEW)
    ((uo, vo, d_origin),) = _project(m, d, cam, np.zeros((1, 3)), W, H)
    assert 0 <= uo < W and 0 <= vo < H
    at_origin = depth[int(vo), int(uo)]
    assert 0.5 * d_origin < at_origin <= d_origin + 0.02, (at_origin, d_origin)
    assert depth.min() < d_origin < depth.max()
    env.close()


def test_default_camera_shows_whole_gantry() -> None:
    """Every geom of the robot and the frame, and the corners of the runway, project inside the image."""
    env = make("GantryPickAndPlace-v0", "ee", render_mode="rgb_array", width=W, height=H)
    env.reset(seed=0)
    u = env.unwrapped
    m, d = u.model, u.data
    cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, C.CAMERA_OVERVIEW)
    assert cam >= 0
    geoms = [g for g in range(m.ngeom) if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE]
    pts = [d.geom_xpos[geoms]]
    hx, hy = C.RUNWAY_LENGTH / 2, C.GIRDER_LENGTH / 2 + C.BEAM_SIZE / 2
    pts.append(np.array([[sx * hx, sy * hy, z] for sx in (-1, 1) for sy in (-1, 1) for z in (0.0, C.FRAME_HEIGHT)]))
    # and the gantry moved to the corners of its travel
    uvd = _project(m, d, cam, np.concatenate(pts), W, H)
    for gx in C.GIRDER_X_RANGE:
        for cy in C.CRAB_Y_RANGE:
            q = np.array(u.sim.q)
            q[0], q[1] = gx, cy
            d.qpos[u.sim.qpos_adr] = q
            mujoco.mj_forward(m, d)
            uvd = np.concatenate([uvd, _project(m, d, cam, d.geom_xpos[geoms], W, H)])
    assert (uvd[:, 2] > 0).all(), "a point is behind the camera"
    assert (uvd[:, 0] >= 0).all() and (uvd[:, 0] < W).all(), (
        f"u outside 0..{W}: {uvd[:, 0].min():.1f} .. {uvd[:, 0].max():.1f}"
    )
    assert (uvd[:, 1] >= 0).all() and (uvd[:, 1] < H).all(), (
        f"v outside 0..{H}: {uvd[:, 1].min():.1f} .. {uvd[:, 1].max():.1f}"
    )
    env.close()


def test_record_video(tmp_path: Any) -> None:
    from gymnasium.wrappers import RecordVideo  # needs moviepy: in the `train` extra

    env = RecordVideo(
        make("GantryReach-v0", "ee", render_mode="rgb_array", width=W, height=H, max_episode_steps=10),
        video_folder=str(tmp_path / "videos"),
        episode_trigger=lambda ep: ep == 0,
        disable_logger=True,
    )
    env.reset(seed=0)
    done = False
    while not done:
        _, _, te, tr, _ = env.step(env.action_space.sample())
        done = te or tr
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000


# --------------------------------------------------------------------------------------------------
# Pickling and vectorisation
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("env_id", "control_type"), CASES, ids=CASE_IDS)
def test_pickle_round_trip_steps_identically(env_id: str, control_type: str) -> None:
    env = make(env_id, control_type)
    env.reset(seed=4)
    rollout(env, random_actions(env.action_space, 10, seed=1))
    clone = pickle.loads(pickle.dumps(env))
    u = clone.unwrapped
    assert u.sim.data is u.data and u.sim.model is u.model, "the clone's accessors point at another MjData"
    assert_same_state(sim_state(env), sim_state(clone))
    actions = random_actions(env.action_space, 20, seed=2)
    for (ob1, r1, *_, i1), (ob2, r2, *_, i2) in zip(rollout(env, actions), rollout(clone, actions), strict=True):
        assert_same_obs(ob1, ob2)
        assert r1 == r2
        assert_same_info(i1, i2)
    # the clone resets like the original
    assert_same_obs(env.reset(seed=9)[0], clone.reset(seed=9)[0])


@pytest.mark.parametrize(("env_id", "control_type"), CASES, ids=CASE_IDS)
def test_make_vec_async(env_id: str, control_type: str) -> None:
    venv = gymnasium.make_vec(env_id, num_envs=2, vectorization_mode="async", control_type=control_type)
    single = make(env_id, control_type)
    try:
        obs, _ = venv.reset(seed=[10, 11])
        n_obs = single.observation_space["observation"].shape[0]
        assert obs["observation"].shape == (2, n_obs)
        o_single, _ = single.reset(seed=11)
        np.testing.assert_array_equal(obs["observation"][1], o_single["observation"])
        actions = random_actions(single.action_space, 5, seed=0)
        for a in actions:
            obs, rew, term, trunc, _ = venv.step(np.stack([a, a]))
            o_single, r_single, *_ = single.step(a)
            assert rew.shape == (2,) and term.shape == (2,)
        np.testing.assert_array_equal(obs["observation"][1], o_single["observation"])
        assert rew[1] == r_single
    finally:
        venv.close()


@pytest.mark.parametrize("env_id", gantry_env.ENV_IDS)
def test_sb3_subproc_vec_env(env_id: str) -> None:
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env(env_id, n_envs=2, seed=0, vec_env_cls=SubprocVecEnv, vec_env_kwargs={"start_method": "fork"})
    try:
        obs = venv.reset()
        assert obs["observation"].shape[0] == 2
        for _ in range(3):
            obs, rew, done, infos = venv.step(np.stack([venv.action_space.sample() for _ in range(2)]))
        assert rew.shape == (2,) and len(infos) == 2
        # what HER does through a vector env
        r = venv.env_method("compute_reward", obs["achieved_goal"], obs["desired_goal"], np.array(infos), indices=[0])[
            0
        ]
        np.testing.assert_allclose(r, rew, atol=1e-12)
    finally:
        venv.close()


# --------------------------------------------------------------------------------------------------
# Scripted policies and learning
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("env_id", "control_type"), CASES, ids=CASE_IDS)
def test_scripted_policy_solves(env_id: str, control_type: str) -> None:
    env = make(env_id, control_type)
    policy = make_scripted_policy(env)
    for seed in (0, 1, 2):
        obs, _ = env.reset(seed=seed)
        done = False
        steps = 0
        while not done:
            obs, _, term, trunc, info = env.step(policy(obs))
            done = term or trunc
            steps += 1
        assert trunc and steps == env.spec.max_episode_steps
        assert info["is_success"] == 1.0, f"seed {seed}: final distance {info['distance']:.3f} m"


@pytest.mark.parametrize("env_id", ["GantryReach-v0", "GantryPickAndPlace-v0"])
def test_sb3_her_smoke(env_id: str) -> None:
    from stable_baselines3 import SAC, HerReplayBuffer

    env = gymnasium.make(env_id, max_episode_steps=20)
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        learning_starts=40,
        batch_size=32,
        buffer_size=1000,
        policy_kwargs={"net_arch": [16, 16]},
        seed=0,
        device="cpu",
        verbose=0,
    )
    model.learn(64)
    assert model.num_timesteps == 64
    # the relabelled rewards in the buffer are the sparse rewards of the relabelled goals
    batch = model.replay_buffer.sample(64)
    ag = batch.next_observations["achieved_goal"].numpy()
    dg = batch.observations["desired_goal"].numpy()
    expected = -(np.linalg.norm(ag - dg, axis=-1) >= env.unwrapped.task.distance_threshold).astype(np.float64)
    np.testing.assert_allclose(batch.rewards.numpy().ravel(), expected, atol=1e-6)
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert env.action_space.contains(action)


@pytest.mark.parametrize("env_id", ["GantryStack-v1", "GantryRackRetrieve-v1"])
def test_sb3_her_on_the_tasks_whose_reward_reads_the_info(env_id: str) -> None:
    """Stack and rack success reads the step's info (held, at rest): SB3's HER relabels with the stored
    infos when ``copy_info_dict=True``; without it the reward says what is missing and how to keep it."""
    from stable_baselines3 import SAC, HerReplayBuffer

    def model(copy_info: bool) -> SAC:
        env = gymnasium.make(env_id, max_episode_steps=20)
        kwargs = {"n_sampled_goal": 4, "goal_selection_strategy": "future", "copy_info_dict": copy_info}
        return SAC("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer, replay_buffer_kwargs=kwargs,
                   learning_starts=40, batch_size=32, buffer_size=1000, policy_kwargs={"net_arch": [16, 16]},
                   seed=0, device="cpu", verbose=0)  # fmt: skip

    m = model(True)
    m.learn(64)
    assert m.num_timesteps == 64
    batch = m.replay_buffer.sample(64)
    assert set(np.unique(batch.rewards.numpy())) <= {-1.0, 0.0}
    with pytest.raises(GantryValueError, match=r"reads info\['(max_)?box_speed'\].*copy_info_dict"):
        model(False).learn(64)


def test_a_first_reset_that_raises_leaves_the_made_env_usable() -> None:
    """A bad option on the very first reset, then a good reset and steps (gymnasium 1.4's passive
    checker, off in the registration, broke exactly this)."""
    env = gymnasium.make("GantryPickAndPlace-v1")
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"no_such_option": 1})
    env.reset(seed=0)
    for _ in range(3):
        env.step(env.action_space.sample())
    assert gymnasium.spec("GantryPickAndPlace-v1").disable_env_checker
    env.close()
