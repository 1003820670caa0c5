"""Every id's episode limit, reward type, action spaces and observation layout, against the made envs.

The ids, their limits and spaces are read from the registry and the tasks (``make docs`` prints them
in the docs' id table); here the envs are stepped to show that they do what those say: truncation at
the task's limit, the sparse reward is success − 1 and the dense reward the sum of the task's terms,
the action spaces have the robot's sizes and scales, and the observation layout's fields hold the
kinematics, the servo targets and the box.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import gantry_env
from gantry_env.envs.robot import ACTION_SIZES, ROBOT_VERSIONS, control_types
from gantry_env.envs.tasks import task_class
from gantry_env.kinematics import fk, jacobian
from gantry_env.model import constants as C
from gantry_env.registration import ENV_SPECS, control_types_of

# docs/robot.md, "What the report left open": home = gantry centred, theta = (0, 0.9, 0.1, pi/2, -1.0, 0) rad.
HOME_Q = np.array([0.0, 0.0, 0.0, 0.9, 0.1, np.pi / 2, -1.0, 0.0])  # (8,) [m, m, rad x 6]
OBJECT = np.array([0.3, -0.2, 0.0225])  # [m] a box resting on the floor
GOAL = np.array([-0.4, 0.3, 0.1])  # [m]
PERIOD = 0.04  # [s] the control period: 16 physics steps of 2.5 ms
EE_STEP = 0.04  # [m] the ee action's tcp step per unit (1 m/s)
FINGER_OPEN = 0.04  # [m] the finger target of a fully open gripper (0-80 mm between the pads)
FINGER_STEP = 0.004  # [m] the finger target's largest move per step (0.1 m/s)


def _version(env_id: str) -> int:
    return int(ENV_SPECS[env_id][0]["version"])


def _task(env_id: str) -> type:
    return task_class(ENV_SPECS[env_id][0]["task"])


def test_every_id_is_registered_with_its_tasks_limit() -> None:
    assert len(gantry_env.ENV_IDS) == len(set(gantry_env.ENV_IDS)) >= 14
    for env_id in gantry_env.ENV_IDS:
        assert gym.spec(env_id).max_episode_steps == _task(env_id).max_episode_steps == ENV_SPECS[env_id][1]


@pytest.mark.parametrize("env_id", gantry_env.ENV_IDS)
def test_episode_limit_and_reward_type(env_id: str) -> None:
    limit = _task(env_id).max_episode_steps
    env = gym.make(env_id)
    assert env.spec is not None and env.spec.max_episode_steps == limit
    dense = ENV_SPECS[env_id][0]["reward_type"] == "dense"
    env.reset(seed=0)
    terms_of_task = {f"reward_{t}" for t in env.unwrapped.task.weights}  # type: ignore[attr-defined]
    rng = np.random.default_rng(0)
    for t in range(1, limit + 1):
        _, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
        assert not terminated
        assert truncated == (t == limit), f"step {t}: truncated {truncated}, the task's limit {limit}"
        terms = {k: v for k, v in info.items() if k.startswith("reward_")}
        if dense:
            assert set(terms) == terms_of_task, sorted(terms)
            assert reward == pytest.approx(sum(terms.values()), rel=1e-12)
        else:
            assert reward in (0.0, -1.0) and reward == info["is_success"] - 1.0  # 0 on success, else -1
    env.close()


@pytest.mark.parametrize(("version", "control_type"), [(v, ct) for v in ROBOT_VERSIONS for ct in control_types(v)])
def test_action_space(version: int, control_type: str) -> None:
    for env_id in (i for i in gantry_env.ENV_IDS if _version(i) == version):
        if control_type not in control_types_of(env_id):  # a task may name fewer (the rack: no "ee")
            continue
        env = gym.make(env_id, control_type=control_type)
        space = env.action_space
        assert isinstance(space, gym.spaces.Box)
        assert space.shape == (ACTION_SIZES[version][control_type],) and space.dtype == np.float32, env_id
        assert np.all(space.low == -1.0) and np.all(space.high == 1.0)
        env.close()


def _layout(env: gym.Env) -> object:
    return env.unwrapped.obs_layout  # type: ignore[attr-defined]


def test_ee_action_scale() -> None:
    """ee: x, y, z of the servo targets' tcp, 40 mm per step (1 m/s); no target faster than its axis."""
    env = gym.make("GantryReach-v0", control_type="ee")
    q_ref = _layout(env)["q_ref"]  # type: ignore[index]
    for axis, sign in ((0, 1.0), (1, -1.0)):  # horizontal: the gantry carries the whole step
        obs, _ = env.reset(seed=0)
        p0 = fk(obs["observation"][q_ref])[:3, 3]
        a = np.array([0.0, 0.0, 0.0, 1.0], dtype=np.float32)
        a[axis] = sign
        obs, *_ = env.step(a)
        expected = np.zeros(3)
        expected[axis] = sign * EE_STEP
        np.testing.assert_allclose(fk(obs["observation"][q_ref])[:3, 3] - p0, expected, atol=1e-4, err_msg=str(axis))
    obs, _ = env.reset(seed=0)  # up: joint2 lifts, its target no faster than its velocity limit
    q0 = obs["observation"][q_ref].copy()
    obs, *_ = env.step(np.array([0.0, 0.0, 1.0, 1.0], dtype=np.float32))
    dq = np.abs(obs["observation"][q_ref] - q0)  # (8,)
    assert np.all(dq <= C.VELOCITY_LIMIT * PERIOD * (1 + 1e-9)), dq
    env.close()


def test_joints_action_scale() -> None:
    """joints: target displacement = action x velocity limit x 40 ms."""
    env = gym.make("GantryReach-v0", control_type="joints")
    q_ref = _layout(env)["q_ref"]  # type: ignore[index]
    for a in (1.0, -0.5):
        obs, _ = env.reset(seed=0)
        q0 = obs["observation"][q_ref].copy()
        obs, *_ = env.step(np.r_[np.full(8, a), 1.0].astype(np.float32))
        np.testing.assert_allclose(obs["observation"][q_ref] - q0, a * C.VELOCITY_LIMIT * PERIOD, atol=1e-12)
    env.close()


def test_gripper_action() -> None:
    """-1 closed ... +1 open (absolute): finger target 0 ... 40 mm, at most 4 mm per step."""
    env = gym.make("GantryReach-v0", control_type="ee")
    layout = _layout(env)
    ref, opening = layout["gripper_ref"], layout["gripper_opening"]  # type: ignore[index]
    obs, _ = env.reset(seed=0)
    start = obs["observation"][ref][0]
    for g, target in ((-1.0, 0.0), (0.0, FINGER_OPEN / 2), (1.0, FINGER_OPEN)):
        obs, _ = env.reset(seed=0)
        previous = start
        for _ in range(20):
            obs, *_ = env.step(np.array([0.0, 0.0, 0.0, g], dtype=np.float32))
            r = obs["observation"][ref][0]
            assert abs(r - previous) <= FINGER_STEP + 1e-12
            previous = r
        assert previous == pytest.approx(target, abs=1e-12), f"gripper action {g}"
        assert obs["observation"][opening][0] == pytest.approx(2 * target, abs=5e-4), f"gripper action {g}"
    env.close()


@pytest.mark.parametrize("env_id", gantry_env.ENV_IDS)
def test_observation_layout(env_id: str) -> None:
    """The layout's fields are contiguous and make the observation space; the robot's fields come first."""
    env = gym.make(env_id)
    layout = _layout(env)
    space = env.observation_space
    assert isinstance(space, gym.spaces.Dict)
    assert set(space.spaces) == {"observation", "achieved_goal", "desired_goal"}
    starts = [layout[f.name].start for f in layout]  # type: ignore[attr-defined, index]
    stops = [layout[f.name].stop for f in layout]  # type: ignore[attr-defined, index]
    assert starts[0] == 0 and starts[1:] == stops[:-1], "the fields overlap or skip"
    assert space["observation"].shape == (stops[-1],) == (layout.size,)  # type: ignore[attr-defined]
    assert [f.name for f in layout][:7] == ["q", "qd", "tcp_pos", "tcp_vel", "gripper_opening", "q_ref", "gripper_ref"]
    for key in ("observation", "achieved_goal", "desired_goal"):
        assert space[key].dtype == np.float64, (env_id, key)
    obs, _ = env.reset(seed=0)
    assert space.contains(obs)
    env.close()


def _check_robot_fields(layout: object, o: np.ndarray, at_reset: bool) -> None:
    get = layout.get  # type: ignore[attr-defined]
    q, qd = get(o, "q"), get(o, "qd")
    np.testing.assert_allclose(get(o, "tcp_pos"), fk(q)[:3, 3], atol=1e-12)
    np.testing.assert_allclose(get(o, "tcp_vel"), jacobian(q)[:3] @ qd, atol=1e-12)
    assert 0.0 <= get(o, "gripper_opening")[0] <= 2 * FINGER_OPEN + 5e-4
    if at_reset:
        np.testing.assert_allclose(q, HOME_Q, atol=1e-12)
        np.testing.assert_array_equal(qd, np.zeros(8))
        np.testing.assert_allclose(get(o, "q_ref"), HOME_Q, atol=1e-12)
        tcp = get(o, "tcp_pos")  # the starting state: tcp 0.12 m up, 0.2 m in +x of the crab
        assert tcp[2] == pytest.approx(0.12, abs=5e-3) and tcp[0] == pytest.approx(0.2, abs=5e-2)


def test_reach_observation_fields() -> None:
    env = gym.make("GantryReach-v0", control_type="joints")
    layout = _layout(env)
    obs, _ = env.reset(seed=0, options={"goal": GOAL})
    _check_robot_fields(layout, obs["observation"], at_reset=True)
    np.testing.assert_array_equal(obs["achieved_goal"], layout.get(obs["observation"], "tcp_pos"))  # type: ignore[attr-defined]
    np.testing.assert_array_equal(obs["desired_goal"], GOAL)
    for _ in range(5):
        before = layout.get(obs["observation"], "q_ref").copy()  # type: ignore[attr-defined]
        obs, *_ = env.step(np.r_[np.full(8, 0.5), -1.0].astype(np.float32))
        o = obs["observation"]
        _check_robot_fields(layout, o, at_reset=False)
        np.testing.assert_allclose(layout.get(o, "q_ref") - before, 0.5 * C.VELOCITY_LIMIT * PERIOD, atol=1e-12)  # type: ignore[attr-defined]
        assert np.all(layout.get(o, "qd") > 0)  # type: ignore[attr-defined]  # every axis driven forward
        np.testing.assert_array_equal(obs["achieved_goal"], layout.get(o, "tcp_pos"))  # type: ignore[attr-defined]
    env.close()


def test_pick_and_place_observation_fields() -> None:
    env = gym.make("GantryPickAndPlace-v0")
    layout = _layout(env)
    get = layout.get  # type: ignore[attr-defined]
    obs, _ = env.reset(seed=0, options={"object": OBJECT, "goal": GOAL})
    for step in range(6):
        o = obs["observation"]
        _check_robot_fields(layout, o, at_reset=step == 0)
        box, quat = get(o, "object_pos"), get(o, "object_quat")
        vel = np.r_[get(o, "object_linvel"), get(o, "object_angvel")]
        np.testing.assert_array_equal(obs["achieved_goal"], box)
        np.testing.assert_array_equal(obs["desired_goal"], GOAL)
        np.testing.assert_allclose(box, OBJECT, atol=1e-4)  # the box rests where it was put
        assert quat[0] >= 0 and np.linalg.norm(quat) == pytest.approx(1.0, abs=1e-9)
        np.testing.assert_allclose(quat, [1.0, 0.0, 0.0, 0.0], atol=1e-4)  # v0: yaw 0 at reset
        assert np.abs(vel).max() < 1e-2
        np.testing.assert_allclose(get(o, "object_rel_tcp"), box - get(o, "tcp_pos"), atol=1e-12)
        obs, *_ = env.step(np.array([0.5, -0.5, 0.0, 1.0], dtype=np.float32))
    env.close()
