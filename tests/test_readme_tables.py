"""README's "Environments", "Action space" and "Observation space" tables against the made envs.

The tables are read from README.md (``readme_tables``), so a test fails when README and the code
disagree: an id's episode limit, its reward type, the action shapes and scales, the observation's
size and what each slice holds.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from readme_tables import index_range, obs_index, printed_number, printed_numbers, readme_lines_under, readme_table

import gantry_env
from gantry_env.envs.robot import ROBOT_VERSIONS, control_types
from gantry_env.kinematics import fk, jacobian
from gantry_env.registration import ENV_SPECS, control_types_of

# docs/robot.md, "What the report left open": home = gantry centred, theta = (0, 0.9, 0.1, pi/2, -1.0, 0) rad.
HOME_Q = np.array([0.0, 0.0, 0.0, 0.9, 0.1, np.pi / 2, -1.0, 0.0])  # (8,) [m, m, rad x 6]
OBJECT = np.array([0.3, -0.2, 0.0225])  # [m] a box resting on the floor
GOAL = np.array([-0.4, 0.3, 0.1])  # [m]
# README "Rewards": the dense terms of each task, each in info["reward_<term>"].
DENSE_TERMS = {
    "GantryReach": {"reward_distance"},
    "GantryPickAndPlace": {f"reward_{t}" for t in ("reach", "grasp", "lift", "carry", "place")},
    "GantryStack": {f"reward_{t}" for t in ("reach", "grasp", "lift", "carry", "place", "released", "standing")},
    "GantryRackRetrieve": {f"reward_{t}" for t in ("reach", "grasp", "extract", "carry", "place", "released")},
    "GantryRackStore": {f"reward_{t}" for t in ("reach", "grasp", "extract", "carry", "place", "released")},
}


def _env_rows() -> dict[str, dict[str, str]]:
    return {r["id"]: r for r in readme_table("Environments")}


#: README's action table of each version (v1's lists the rows that differ from v0)
ACTION_TABLES = {0: "Action space", 1: "v1 action space"}


def _action_rows(version: int = 0) -> list[dict[str, str]]:
    return list(readme_table(ACTION_TABLES[version]))


def _ids(version: int) -> list[str]:
    return [i for i in gantry_env.ENV_IDS if ENV_SPECS[i][0]["version"] == version]


def _servo_velocity_limits() -> np.ndarray:
    """(8,) README's Actuators table, "velocity limit" of girder_x, crab_y, joint1..joint6 [m/s, rad/s]."""
    rows = {r["axis"].split()[0]: r for r in readme_table("Actuators: force and velocity limits, gains")}
    names = ("girder_x", "crab_y", "joint1", "joint2", "joint3", "joint4", "joint5", "joint6")
    return np.array([printed_number(rows[n]["velocity limit"]).value for n in names])


# ----------------------------------------------------------------------------------------------
# Environments
# ----------------------------------------------------------------------------------------------
def test_every_registered_id_is_in_the_table_and_back() -> None:
    assert set(_env_rows()) == set(gantry_env.ENV_IDS)
    for env_id in gantry_env.ENV_IDS:
        assert env_id in gym.registry, env_id


@pytest.mark.parametrize("env_id", gantry_env.ENV_IDS)
def test_episode_limit_and_reward_type(env_id: str) -> None:
    row = _env_rows()[env_id]
    limit = int(row["max_episode_steps"])
    assert gym.spec(env_id).max_episode_steps == limit
    env = gym.make(env_id)
    assert env.spec is not None and env.spec.max_episode_steps == limit
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    for t in range(1, limit + 1):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
        assert not terminated
        assert truncated == (t == limit), f"step {t}: truncated {truncated}, README's limit {limit}"
        terms = {k: v for k, v in info.items() if k.startswith("reward_")}
        if row["reward"] == "sparse":
            assert reward in (0.0, -1.0) and reward == info["is_success"] - 1.0  # README: 0 on success, else -1
        else:
            assert row["reward"] == "dense", row
            assert set(terms) == DENSE_TERMS[env_id.split("Dense")[0]], sorted(terms)
            assert reward == pytest.approx(sum(terms.values()), rel=1e-12)
    env.close()


# ----------------------------------------------------------------------------------------------
# Action space
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("version", ROBOT_VERSIONS)
def test_action_table_lists_every_control_type(version: int) -> None:
    assert {r["control_type"] for r in _action_rows(version)} == set(control_types(version))


@pytest.mark.parametrize(("version", "control_type"), [(v, ct) for v in ROBOT_VERSIONS for ct in control_types(v)])
def test_action_shape(version: int, control_type: str) -> None:
    rows = [r for r in _action_rows(version) if r["control_type"] == control_type]
    assert rows, f"README's action table has no {control_type!r} rows"
    shape = tuple(int(x) for x in rows[0]["shape"].strip("()").split(",") if x.strip())
    indices = sorted(i for r in rows for i in index_range(r["index"]))
    assert indices == list(range(shape[0])), f"README's index column for {control_type}: {indices}"
    for env_id in _ids(version):
        if control_type not in control_types_of(env_id):  # a task may name fewer (the rack: no "ee")
            continue
        env = gym.make(env_id, control_type=control_type)
        space = env.action_space
        assert isinstance(space, gym.spaces.Box)
        assert space.shape == shape and space.dtype == np.float32, env_id
        assert np.all(space.low == -1.0) and np.all(space.high == 1.0)  # README: all in [-1, 1]
        env.close()


def test_ee_action_scale() -> None:
    """ee: x, y, z of the servo targets' tcp, x 40 mm per step; gantry speed 1 m/s."""
    cell = next(r["scale"] for r in _action_rows() if r["control_type"] == "ee" and r["index"] == "0–2")
    step, speed = printed_number(cell, 1e-3).value, printed_numbers(cell)[1].value  # [m], [m/s]
    env = gym.make("GantryReach-v0", control_type="ee")
    q_ref = obs_index("servo targets of the 8 axes")
    for axis, sign in ((0, 1.0), (1, -1.0)):  # horizontal: the gantry carries the whole step
        obs, _ = env.reset(seed=0)
        p0 = fk(obs["observation"][q_ref])[:3, 3]
        a = np.array([0.0, 0.0, 0.0, 1.0], dtype=np.float32)
        a[axis] = sign
        obs, *_ = env.step(a)
        move = fk(obs["observation"][q_ref])[:3, 3] - p0  # (3,) [m]
        expected = np.zeros(3)
        expected[axis] = sign * step
        np.testing.assert_allclose(move, expected, atol=1e-4, err_msg=f"axis {axis}")
        assert step / 0.04 == pytest.approx(speed)  # 40 mm per 40 ms control step = 1 m/s
    # Up: joint2 is what lifts, and its target moves no faster than its velocity limit.
    obs, _ = env.reset(seed=0)
    q0 = obs["observation"][q_ref].copy()
    obs, *_ = env.step(np.array([0.0, 0.0, 1.0, 1.0], dtype=np.float32))
    dq = np.abs(obs["observation"][q_ref] - q0)  # (8,)
    assert np.all(dq <= _servo_velocity_limits() * 0.04 * (1 + 1e-9)), dq
    env.close()


def test_joints_action_scale() -> None:
    """joints: target displacement = action x velocity limit (README's Actuators table) x 40 ms."""
    cell = next(r["scale"] for r in _action_rows() if r["control_type"] == "joints" and r["index"] == "0–7")
    period = printed_number(cell, 1e-3).value  # [s] 40 ms
    env = gym.make("GantryReach-v0", control_type="joints")
    q_ref = obs_index("servo targets of the 8 axes")
    for a in (1.0, -0.5):
        obs, _ = env.reset(seed=0)
        q0 = obs["observation"][q_ref].copy()
        obs, *_ = env.step(np.r_[np.full(8, a), 1.0].astype(np.float32))
        np.testing.assert_allclose(obs["observation"][q_ref] - q0, a * _servo_velocity_limits() * period, atol=1e-12)
    env.close()


def test_gripper_action() -> None:
    """-1 closed ... +1 open (absolute): finger target 0 ... 40 mm, at most 4 mm per step."""
    cell = next(r["scale"] for r in _action_rows() if r["control_type"] == "ee" and r["index"] == "3")
    closed, opened, per_step = (n.value for n in printed_numbers(cell, 1e-3))  # [m] 0, 40, 4 mm
    env = gym.make("GantryReach-v0", control_type="ee")
    ref, opening = obs_index("gripper servo target"), obs_index("gripper opening")
    obs, _ = env.reset(seed=0)
    start = obs["observation"][ref][0]
    for g, target in ((-1.0, closed), (0.0, (closed + opened) / 2), (1.0, opened)):
        obs, _ = env.reset(seed=0)
        previous = start
        for _ in range(20):
            obs, *_ = env.step(np.array([0.0, 0.0, 0.0, g], dtype=np.float32))
            r = obs["observation"][ref][0]
            assert abs(r - previous) <= per_step + 1e-12
            previous = r
        assert previous == pytest.approx(target, abs=1e-12), f"gripper action {g}"
        # the fingers follow: README's "0-80 mm opening" is twice the finger target
        assert obs["observation"][opening][0] == pytest.approx(2 * target, abs=5e-4), f"gripper action {g}"
    env.close()


# ----------------------------------------------------------------------------------------------
# Observation space
# ----------------------------------------------------------------------------------------------
def _obs_rows() -> list[tuple[range, str]]:
    return [(index_range(r["slice"]), r["content"]) for r in readme_table("Observation space")]


def test_observation_table_is_contiguous_and_sizes() -> None:
    rows = _obs_rows()
    assert [i for r, _ in rows for i in r] == list(range(rows[-1][0].stop)), "README's slices overlap or skip"
    pnp_start = next(r.start for r, content in rows if content.startswith("pick-and-place:"))
    sizes = {"GantryReach": pnp_start, "GantryPickAndPlace": rows[-1][0].stop}
    assert sizes == {"GantryReach": 32, "GantryPickAndPlace": 48}  # README: 32 robot + 16 box numbers
    # v1: README's v1 section gives the sizes with the tcp orientation (6 numbers after the robot's 32)
    v1_text = " ".join(readme_lines_under("v1: the world of the real machine"))
    v1_sizes = {"GantryReach": sizes["GantryReach"] + 6, "GantryPickAndPlace": sizes["GantryPickAndPlace"] + 6}
    assert f"a pick-and-place observation has {v1_sizes['GantryPickAndPlace']} numbers" in v1_text
    assert f"a reach one {v1_sizes['GantryReach']}" in v1_text
    for env_id in gantry_env.ENV_IDS:
        version = ENV_SPECS[env_id][0]["version"]
        env = gym.make(env_id)
        space = env.observation_space
        assert isinstance(space, gym.spaces.Dict)
        assert set(space.spaces) == {"observation", "achieved_goal", "desired_goal"}
        if env_id.startswith("GantryStack"):  # v1 only: the robot's, then 2 boxes like pick-and-place's, the target
            box = sizes["GantryPickAndPlace"] - sizes["GantryReach"]
            n, goal_size = v1_sizes["GantryReach"] + 2 * box + 3, 6
        elif env_id.startswith("GantryRack"):  # pick-and-place's, then the rack's pose (3 + 2) and the slot (3 + 1)
            n, goal_size = v1_sizes["GantryPickAndPlace"] + 9, 3
            assert f"Observation ({n} numbers" in " ".join(readme_lines_under("Rack (")), "README's rack size"
        else:
            n = (sizes if version == 0 else v1_sizes)[
                "GantryReach" if env_id.startswith("GantryReach") else "GantryPickAndPlace"
            ]
            goal_size = 3
        assert space["observation"].shape == (n,), env_id
        for key in ("observation", "achieved_goal", "desired_goal"):
            assert space[key].dtype == np.float64, (env_id, key)
        assert space["achieved_goal"].shape == space["desired_goal"].shape == (goal_size,)
        obs, _ = env.reset(seed=0)
        assert obs["observation"].shape == (n,) and space.contains(obs)
        env.close()


def _check_robot_slices(o: np.ndarray, at_reset: bool) -> None:
    q, qd = o[obs_index("joint positions")], o[obs_index("joint velocities")]
    np.testing.assert_allclose(o[obs_index("tcp position")], fk(q)[:3, 3], atol=1e-12)
    np.testing.assert_allclose(o[obs_index("tcp velocity")], jacobian(q)[:3] @ qd, atol=1e-12)
    assert 0.0 <= o[obs_index("gripper opening")][0] <= 0.0805  # README: 0-80 mm
    if at_reset:
        np.testing.assert_allclose(q, HOME_Q, atol=1e-12)
        np.testing.assert_array_equal(qd, np.zeros(8))
        np.testing.assert_allclose(o[obs_index("servo targets of the 8 axes")], HOME_Q, atol=1e-12)
        tcp = o[obs_index("tcp position")]  # README's starting state: tcp 0.12 m up, 0.2 m in +x of the crab
        assert printed_number("0.12").holds(tcp[2]) and printed_number("0.2").holds(tcp[0])


def test_reach_observation_slices() -> None:
    env = gym.make("GantryReach-v0", control_type="joints")
    obs, _ = env.reset(seed=0, options={"goal": GOAL})
    _check_robot_slices(obs["observation"], at_reset=True)
    np.testing.assert_array_equal(obs["achieved_goal"], obs["observation"][obs_index("tcp position")])
    np.testing.assert_array_equal(obs["desired_goal"], GOAL)
    q_ref = obs_index("servo targets of the 8 axes")
    for _ in range(5):
        before = obs["observation"][q_ref].copy()
        obs, *_ = env.step(np.r_[np.full(8, 0.5), -1.0].astype(np.float32))
        o = obs["observation"]
        _check_robot_slices(o, at_reset=False)
        np.testing.assert_allclose(o[q_ref] - before, 0.5 * _servo_velocity_limits() * 0.04, atol=1e-12)
        assert np.all(o[obs_index("joint velocities")] > 0)  # every axis driven forward
        np.testing.assert_array_equal(obs["achieved_goal"], o[obs_index("tcp position")])
    env.close()


def test_pick_and_place_observation_slices() -> None:
    env = gym.make("GantryPickAndPlace-v0")
    obs, _ = env.reset(seed=0, options={"object": OBJECT, "goal": GOAL})
    for step in range(6):
        o = obs["observation"]
        _check_robot_slices(o, at_reset=step == 0)
        box = o[obs_index("pick-and-place: box position")]
        quat = o[obs_index("box orientation")]
        vel = o[obs_index("box linear and angular velocity")]
        np.testing.assert_array_equal(obs["achieved_goal"], box)
        np.testing.assert_array_equal(obs["desired_goal"], GOAL)
        np.testing.assert_allclose(box, OBJECT, atol=1e-4)  # the box rests where it was put
        assert quat[0] >= 0 and np.linalg.norm(quat) == pytest.approx(1.0, abs=1e-9)
        np.testing.assert_allclose(quat, [1.0, 0.0, 0.0, 0.0], atol=1e-4)  # README: yaw 0 at reset
        assert vel.shape == (6,) and np.abs(vel).max() < 1e-2
        np.testing.assert_allclose(
            o[obs_index("box position relative to the tcp")], box - o[obs_index("tcp position")], atol=1e-12
        )
        obs, *_ = env.step(np.array([0.5, -0.5, 0.0, 1.0], dtype=np.float32))
    env.close()
