"""The stack task (``GantryStack-v1``, ``GantryStackDense-v1``): scene, options, goals, success, reward terms, expert.

The generic suites (checkers, determinism, batched rewards, fuzz, bad input) cover the ids through
``gantry_env.ENV_IDS``; this file holds what is the stack's own. Default suite: a seeded handful of
scripted episodes per control type; ``-m slow``: ``SLOW_EPISODES`` seeded episodes per control type and
number of boxes.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from expert_runs import SLOW_EPISODES, check_expert_runs

import gantry_env  # noqa: F401
from gantry_env.envs.gantry import GantryEnv
from gantry_env.envs.robot import control_types
from gantry_env.envs.tasks import stack
from gantry_env.envs.tasks.pick_and_place import box_yaw
from gantry_env.errors import GantryValueError
from gantry_env.model import constants as C
from gantry_env.policies import make_scripted_policy

H = C.OBJECT_HALF_SIZE


def _boxes(obs: dict[str, np.ndarray], n: int) -> np.ndarray:
    return np.asarray(obs["achieved_goal"]).reshape(n, 3)


# --- scene ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("n", stack.N_BOXES)
def test_scene_has_every_box_with_its_pad_pairs(n: int) -> None:
    env = gym.make("GantryStack-v1", n_boxes=n)
    m = env.unwrapped.model
    for k in range(n):
        name = stack.box_name(k)
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
        assert g >= 0, name
        assert m.geom_contype[g] == C.OBJECT_CONTYPE and m.geom_conaffinity[g] == C.OBJECT_CONAFFINITY
        np.testing.assert_allclose(m.geom_size[g], [H, H, H])
        for pad in C.PAD_GEOMS:
            p = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_PAIR, f"{pad}_{name}")
            assert p >= 0, f"no pad pair {pad}_{name}"
            np.testing.assert_allclose(m.pair_solref[p], m.geom_solref[g])  # v1: the box's stiffness
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, stack.box_name(n)) < 0  # no extra box


@pytest.mark.parametrize("bad", [1, 4, 0, 2.0, "2", True, None])
def test_n_boxes_is_validated(bad: Any) -> None:
    with pytest.raises(GantryValueError, match=r"n_boxes must be one of \(2, 3\)"):
        gym.make("GantryStack-v1", n_boxes=bad)


def test_version_0_is_refused() -> None:
    with pytest.raises(GantryValueError, match="version"):
        GantryEnv(task="stack", version=0)


# --- reset ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("n", stack.N_BOXES)
def test_random_reset_places_boxes_apart_and_the_target_far(n: int) -> None:
    env = gym.make("GantryStack-v1", n_boxes=n)
    L = env.unwrapped.obs_layout
    space = env.observation_space
    assert space["achieved_goal"].shape == space["desired_goal"].shape == (3 * n,)
    assert np.isfinite(space["observation"].low).all() and np.isfinite(space["observation"].high).all()
    yaws = []
    for seed in range(40):
        obs, info = env.reset(seed=seed)
        assert obs in space
        o = obs["observation"]
        boxes = _boxes(obs, n)
        target = L.get(o, "target_pos")
        assert target[2] == 0.0
        np.testing.assert_allclose(boxes[:, 2], H)
        assert (boxes[:, :2] >= stack.FLOOR_LOW).all() and (boxes[:, :2] <= stack.FLOOR_HIGH).all()
        gaps = np.linalg.norm(boxes[:, None, :2] - boxes[None, :, :2], axis=-1)[np.triu_indices(n, 1)]
        assert gaps.min() >= stack.MIN_BOX_SEPARATION
        assert np.linalg.norm(boxes[:, :2] - target[:2], axis=-1).min() >= stack.MIN_TARGET_SEPARATION
        # the goal: the boxes stacked on the footprint, box 0 at the bottom
        goal = obs["desired_goal"].reshape(n, 3)
        np.testing.assert_allclose(goal[:, :2], np.broadcast_to(target[:2], (n, 2)))
        np.testing.assert_allclose(goal[:, 2], H * (2 * np.arange(n) + 1))
        tcp = L.get(o, "tcp_pos")
        for k in range(n):
            b = stack.box_name(k)
            np.testing.assert_array_equal(L.get(o, f"{b}_pos"), boxes[k])
            np.testing.assert_allclose(L.get(o, f"{b}_rel_tcp"), boxes[k] - tcp, atol=1e-12)
            q = L.get(o, f"{b}_quat")
            assert q[0] >= 0 and np.linalg.norm(q) == pytest.approx(1.0)
            np.testing.assert_array_equal(L.get(o, f"{b}_linvel"), 0.0)
            yaws.append(box_yaw(q))
        assert info["is_success"] == 0.0 and info["grasped"] == 0.0
    # yaws uniform in [-pi, pi): every quarter of the circle is met
    assert np.histogram(yaws, bins=4, range=(-math.pi, math.pi))[0].min() > 0.1 * len(yaws)


def test_options_for_three_boxes_and_their_errors() -> None:
    env = gym.make("GantryStack-v1", n_boxes=3)
    objects = np.array([[0.5, -0.3, H], [0.3, 0.3, H], [0.7, 0.1, H]])
    yaws = np.array([0.3, -1.0, 3.0])
    target = np.array([-0.5, 0.0, 0.0])
    obs, _ = env.reset(seed=0, options={"objects": objects, "object_yaws": yaws, "target": target})
    np.testing.assert_array_equal(obs["achieved_goal"], objects.ravel())
    np.testing.assert_array_equal(obs["desired_goal"], stack.stack_targets(target, 3))
    L = env.unwrapped.obs_layout
    got = [box_yaw(L.get(obs["observation"], f"{stack.box_name(k)}_quat")) for k in range(3)]
    np.testing.assert_allclose(got, yaws, atol=1e-12)
    state = env.unwrapped.data.qpos.copy()
    for bad in (
        {"objects": objects[:2]},  # two boxes for three
        {"object_yaws": yaws[:2]},
        {"objects": objects, "target": [0.6, -0.1, 0.0]},  # target by the boxes
        {"objects": np.array([[0.5, -0.3, H], [0.5, -0.2, H], [0.7, 0.1, H]])},  # two boxes 0.1 m apart
    ):
        with pytest.raises(GantryValueError):
            env.reset(seed=1, options=bad)
        np.testing.assert_array_equal(env.unwrapped.data.qpos, state)


def test_given_boxes_get_a_target_far_from_each() -> None:
    """Boxes given, target drawn: at least 0.4 m from every box, even where few places are left."""
    env = gym.make("GantryStack-v1", n_boxes=3)
    L = env.unwrapped.obs_layout
    spread = np.array([[-0.55, 0.0, H], [0.0, 0.0, H], [0.55, 0.0, H]])  # leaves only the floor's edges
    targets = []
    for seed in range(20):
        obs, _ = env.reset(seed=seed, options={"objects": spread})
        np.testing.assert_array_equal(obs["achieved_goal"], spread.ravel())
        t = L.get(obs["observation"], "target_pos")
        assert np.linalg.norm(spread[:, :2] - t[:2], axis=-1).min() >= stack.MIN_TARGET_SEPARATION
        assert (t[:2] >= stack.FLOOR_LOW).all() and (t[:2] <= stack.FLOOR_HIGH).all()
        targets.append(t.copy())
    assert len({tuple(t) for t in targets}) > 10  # drawn, not one fixed place


# --- success and rewards -----------------------------------------------------------------------------
def _stacked_env(n: int, reward_type: str = "sparse", **kwargs: Any) -> tuple[gym.Env, dict[str, Any], Any]:
    """An env whose boxes are put (by qpos) onto their places in the stack, then left to settle."""
    env = gym.make("GantryStack-v1" if reward_type == "sparse" else "GantryStackDense-v1", n_boxes=n, **kwargs)
    u = env.unwrapped
    obs, _ = env.reset(seed=0, options={"target": np.array([-0.5, 0.3, 0.0])})
    goal = obs["desired_goal"].reshape(n, 3)
    for k in range(n):
        u.data.qpos[u.task.qpos_adr[k]] = np.concatenate([goal[k], [1.0, 0.0, 0.0, 0.0]])
    mujoco.mj_forward(u.model, u.data)
    hold = np.zeros(env.action_space.shape, dtype=np.float32)
    hold[-1] = 1.0  # gripper open, the arm stays at home, far from the stack
    for _ in range(5):
        obs, _, _, _, info = env.step(hold)
    return env, obs, info


@pytest.mark.parametrize("n", stack.N_BOXES)
def test_success_needs_every_box_in_place_at_rest_and_released(n: int) -> None:
    env, obs, info = _stacked_env(n)
    u = env.unwrapped
    ag, dg = obs["achieved_goal"], obs["desired_goal"]
    assert info["is_success"] == 1.0 and info["max_box_speed"] < stack.REST_SPEED and info["grasped"] == 0.0
    assert float(u.compute_reward(ag, dg, info)) == 0.0
    assert stack.DISTANCE_THRESHOLD == u.task.distance_threshold == 0.03
    # one box just outside its threshold, each in turn; moving; held
    for k in range(n):
        for axis in range(3):
            for factor, reward in ((0.95, 0.0), (1.05, -1.0)):
                g = dg.copy()
                g[3 * k + axis] = ag[3 * k + axis] + factor * u.task.distance_threshold
                assert float(u.compute_reward(ag, g, info)) == reward, (k, axis, factor)
    assert float(u.compute_reward(ag, dg, dict(info, max_box_speed=2 * stack.REST_SPEED))) == -1.0
    assert float(u.compute_reward(ag, dg, dict(info, grasped=1.0))) == -1.0
    # batched: (2, 3, 3n) goals, infos as an object array of the same batch shape
    goals = np.broadcast_to(dg, (2, 3, 3 * n)).copy()
    goals[0, 1, 0] += 0.1
    infos = np.array([[info] * 3] * 2, dtype=object)
    infos[1, 2] = dict(info, grasped=1.0)
    r = u.compute_reward(np.broadcast_to(ag, goals.shape), goals, infos)
    np.testing.assert_array_equal(r, [[0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])


def test_dense_terms_are_staged_on_the_box_to_move() -> None:
    env = gym.make("GantryStackDense-v1", released_weight=2.0, reach_weight=3.0)
    u = env.unwrapped
    obs, info = env.reset(seed=0)
    ag, dg = obs["achieved_goal"], obs["desired_goal"]
    terms = u.task.compute_terms(ag, dg, info)
    assert set(terms) == {"reach", "grasp", "lift", "carry", "place", "released", "standing"}
    # nothing stacked: reach box 0; the place term counts every box
    assert float(terms["reach"]) == pytest.approx(-3.0 * info["tcp_distance_0"])
    d = np.linalg.norm((ag - dg).reshape(2, 3), axis=1)
    assert float(terms["place"]) == pytest.approx(-d.sum())
    assert float(terms["released"]) == 0.0 and float(terms["standing"]) == 0.0
    # box 0 in place (relabelled): the stage moves on to box 1
    g = dg.copy()
    g[:3] = ag[:3]
    assert float(u.task.compute_terms(ag, g, info)["reach"]) == pytest.approx(-3.0 * info["tcp_distance_1"])
    # both in place, none held, at rest: released (weighted 2) and standing, reach gone
    t = u.task.compute_terms(ag, ag, info)
    assert float(t["reach"]) == 0.0 and float(t["released"]) == 2.0 and float(t["standing"]) == 0.25
    assert float(u.compute_reward(ag, ag, info)) == pytest.approx(2.25)


# --- scripted expert ---------------------------------------------------------------------------
def run_expert(env: gym.Env, seed: int, **gates: float) -> tuple[bool, int | None, int]:
    """One episode of the scripted expert (with its default ``gates`` or those given): (success at the
    end, first successful step, contacts).

    ``contacts``: (control step, contact) pairs in which an arm or gripper geom touches a box other
    than the one the expert holds or goes for (read at the end of every 40 ms step).
    """
    u = env.unwrapped
    m, d, n = u.model, u.data, u.task.n
    policy = make_scripted_policy(env, **gates)
    box_of = np.full(m.ngeom, -1)
    for k in range(n):
        box_of[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, stack.box_name(k))] = k
    robot = u.sim.robot_geom
    obs, _ = env.reset(seed=seed)
    first, contacts, truncated, step = None, 0, False, 0
    while not truncated:
        s = policy._state(obs)
        intended = s["held"] if s["held"] is not None else s["next"]
        a = policy(obs)
        assert env.action_space.contains(a)
        obs, _, _, truncated, info = env.step(a)
        step += 1
        if info["is_success"] and first is None:
            first = step
        g = d.contact.geom[: d.ncon]  # (ncon, 2)
        for a_, b_ in ((g[:, 0], g[:, 1]), (g[:, 1], g[:, 0])):
            hit = robot[a_] & (box_of[b_] >= 0) & (box_of[b_] != (-2 if intended is None else intended))
            contacts += int(hit.sum())
    return bool(info["is_success"]), first, contacts


def test_the_dagger_teachers_wider_gates_still_stack() -> None:
    """``train/hyperparams/sac.yml`` widens the expert's gates for its DAgger teacher (a student's
    small errors must not flip its decisions): that teacher still stacks, touches no other box, and
    its gates do change what it does."""
    from train.train import load_hyperparams

    gates = load_hyperparams("sac", "GantryStack-v1")["teacher"]["gates"]
    env = gym.make("GantryStack-v1")
    expert, teacher = make_scripted_policy(env), make_scripted_policy(env, **gates)
    assert all(teacher.gate[k] > expert.gate[k] for k in ("yaw_align", "xy_align", "place_tolerance"))
    assert teacher.gate["funnel"] == 0.0 < expert.gate["funnel"]  # the switch its committed run was trained with
    for seed in range(2):
        success, first, contacts = run_expert(env, seed, **gates)
        assert success and first is not None and contacts == 0, f"seed {seed}: {success}, {first}, {contacts}"
    obs, _ = env.reset(seed=0)
    differ = 0
    for _ in range(200):  # along the teacher's own episode, the two disagree somewhere
        a = teacher(obs)
        differ += int(not np.array_equal(a, expert(obs)))
        obs, *_ = env.step(a)
    assert differ > 0


def test_the_funnel_gate_makes_the_descent_continuous() -> None:
    """Over box 0, shifted sideways step by step: with the funnel off the height command jumps where the
    shift crosses the alignment gate; with the funnel (the expert's default, and wider) it changes by
    little from one shift to the next."""
    env = gym.make("GantryStack-v1")
    expert, funnel = make_scripted_policy(env, funnel=0.0), make_scripted_policy(env, funnel=0.04)
    assert make_scripted_policy(env).gate["funnel"] > 0.0
    obs, _ = env.reset(seed=0)
    for _ in range(200):  # the expert until it is about to descend onto box 0 (lined up over it)
        s = expert._state(obs)
        if s["held"] is None and expert(obs)[2] < -0.5:
            break
        obs, *_ = env.step(expert(obs))
    else:
        pytest.fail("the expert never descended onto box 0")
    L = env.unwrapped.obs_layout
    z = {"expert": [], "funnel": []}
    for dx in np.linspace(0.0, 0.06, 61):  # [m] box 0 moved along x in the observation
        o = obs["observation"].copy()
        o[L["object_pos"].start] += dx
        o[L["object_rel_tcp"].start] += dx
        shifted = {**obs, "observation": o}
        z["expert"].append(expert(shifted)[2])
        z["funnel"].append(funnel(shifted)[2])
    assert np.abs(np.diff(z["expert"])).max() > 0.5  # a switch
    assert np.abs(np.diff(z["funnel"])).max() < 0.25  # 1 mm of shift moves the command by under 1 cm
    assert z["funnel"][0] < -0.5 and z["funnel"][-1] > -0.1  # down when lined up, holding its height far off


def test_the_experts_memo_follows_an_observation_array_reused_in_place() -> None:
    """The expert keeps what its last observation said (one action reads it several times): a caller that
    writes the next observation into the same arrays gets the actions of a fresh expert."""
    env = gym.make("GantryStack-v1")
    kept = make_scripted_policy(env)
    obs, _ = env.reset(seed=2)
    buf = {k: v.copy() for k, v in obs.items()}
    for _ in range(60):
        for k in buf:
            buf[k][...] = obs[k]  # the same arrays, new contents
        a = kept(buf)
        np.testing.assert_array_equal(a, make_scripted_policy(env)(obs))
        obs, *_ = env.step(a)


@pytest.mark.parametrize("control_type", control_types(1))
def test_expert_stacks_two_boxes(control_type: str) -> None:
    env = gym.make("GantryStack-v1", control_type=control_type)
    limit = env.spec.max_episode_steps
    for seed in range(3):
        success, first, contacts = run_expert(env, seed)
        assert success, f"seed {seed}: not stacked at the end"
        assert first is not None and first <= 0.5 * limit, f"seed {seed}: first success at step {first}"
        assert contacts == 0, f"seed {seed}: {contacts} contacts with a box other than the grasped one"


def test_expert_stacks_three_boxes() -> None:
    env = gym.make("GantryStack-v1", n_boxes=3)
    success, first, contacts = run_expert(env, 0)
    assert success and first is not None and first <= 0.75 * env.spec.max_episode_steps, first
    assert contacts == 0


def test_expert_places_each_box_on_the_one_below_at_its_yaw() -> None:
    env = gym.make("GantryStack-v1", n_boxes=3)
    obs, _ = env.reset(seed=4)
    policy = make_scripted_policy(env)
    for _ in range(env.spec.max_episode_steps):
        obs, *_ = env.step(policy(obs))
    L = env.unwrapped.obs_layout
    yaw = [box_yaw(L.get(obs["observation"], f"{stack.box_name(k)}_quat")) for k in range(3)]
    for k in (1, 2):  # the same yaw as the box below, up to a quarter turn
        turn = yaw[k] - yaw[k - 1]
        assert abs(np.remainder(turn + np.pi / 4, np.pi / 2) - np.pi / 4) < 0.05, (k, yaw)
    boxes = _boxes(obs, 3)
    np.testing.assert_allclose(np.diff(boxes[:, 2]), 2 * H, atol=2e-3)  # resting on each other


@pytest.mark.slow
@pytest.mark.parametrize("n", stack.N_BOXES)
@pytest.mark.parametrize("control_type", control_types(1))
def test_expert_slow_episodes(control_type: str, n: int) -> None:
    env = gym.make("GantryStack-v1", control_type=control_type, n_boxes=n)
    results = [run_expert(env, seed) for seed in range(SLOW_EPISODES)]
    check_expert_runs(f"GantryStack-v1 n_boxes={n} {control_type}", results, env.spec.max_episode_steps,
                      "contacts with other boxes")  # fmt: skip
