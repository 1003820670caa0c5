"""The rack family (``GantryRackRetrieve-v1``, ``GantryRackStore-v1``, their Dense ids): rack, options, success, expert.

The generic suites (checkers, determinism, batched rewards, fuzz, bad input) cover the ids through
``gantry_env.ENV_IDS``; this file holds what is the rack's own. Default suite: the rack's geometry and
collisions, options, the success rule, the dense terms, a seeded handful of scripted episodes per id
with no contact of the robot with the rack or the frame; ``-m slow``: ``SLOW_EPISODES`` seeded episodes
per sparse id (``expert_runs``: the Dense ids run the same episodes).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from expert_runs import FAMILY_SLOW_IDS, SLOW_EPISODES, check_expert_runs

import gantry_env  # noqa: F401
from gantry_env.envs.gantry import GantryEnv
from gantry_env.envs.tasks import rack
from gantry_env.errors import GantryValueError
from gantry_env.kinematics import fk, gantry_ik
from gantry_env.model import constants as C
from gantry_env.policies import make_scripted_policy

H = C.OBJECT_HALF_SIZE
IDS = ("GantryRackRetrieve-v1", "GantryRackStore-v1", "GantryRackRetrieveDense-v1", "GantryRackStoreDense-v1")
POSE = {"rack_pos": np.array([0.55, 0.1, 0.0]), "rack_yaw": 0.3}  # a rack pose the tests set up


def _rack_geoms(m: mujoco.MjModel) -> np.ndarray:
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, rack.BODY_RACK)
    return np.flatnonzero(m.geom_bodyid == body)


def _robot_rack_contacts(env: gym.Env) -> int:
    """Contacts (now) between a robot geom and a geom of a static body other than the world (the rack, the frame)."""
    u = env.unwrapped
    d = u.data
    g = d.contact.geom[: d.ncon]  # (ncon, 2)
    robot, static = u.sim.robot_geom, u.sim.static_geom
    return int((robot[g[:, 0]] & static[g[:, 1]]).sum() + (robot[g[:, 1]] & static[g[:, 0]]).sum())


# --- geometry ------------------------------------------------------------------------------------
def test_rack_has_three_levels_two_bays_and_a_clear_height_a_little_over_the_box() -> None:
    env = gym.make("GantryRackRetrieve-v1")
    m = env.unwrapped.model
    names = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in _rack_geoms(m)}
    assert {f"rack_shelf_{k}" for k in range(3)} <= names and {f"rack_upright_{k}" for k in range(3)} <= names
    assert rack.N_LEVELS >= 3 and rack.N_BAYS >= 2
    # shelf tops one pitch apart; between a shelf and the underside of the next: the clear height
    gap = np.diff(rack.SHELF_TOPS) - rack.SHELF
    np.testing.assert_allclose(gap, rack.CLEAR_HEIGHT)
    assert 2 * H < rack.CLEAR_HEIGHT <= 2 * H + 0.015  # a little more than the 45 mm box
    # the bays are wider than the open gripper (pads 80 mm apart, plates 116 mm outside), the uprights stand between
    assert rack.BAY_WIDTH > 0.116 + 0.02
    # the lowest level stands on legs (the uprights), the roof is under the arm base and the crab
    assert rack.SHELF_TOPS[0] > 0.05
    u = env.unwrapped
    d = u.data
    lowest = np.inf  # [m] lowest point of the crab's and the base column's collision geoms (at home)
    for g in range(m.ngeom):
        body = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[g]))
        if body in (C.BODY_CRAB, "base_column") and m.geom_contype[g] and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            R = d.geom_xmat[g].reshape(3, 3)
            lowest = min(lowest, float(d.geom_xpos[g][2] - np.abs(R[2]) @ m.geom_size[g]))
    assert np.isfinite(lowest) and rack.RACK_HEIGHT < lowest - 0.1, lowest
    # the box-centre heights are inside the tcp's commanded range, a lift of the box included
    assert rack.LEVEL_CENTRES[-1] + rack.SLOT_LIFT < C.TCP_WORKSPACE_HIGH[2]


def test_rack_is_static_and_collides_with_the_arm_gripper_and_box() -> None:
    env = gym.make("GantryRackStore-v1")
    u = env.unwrapped
    m = u.model
    geoms = _rack_geoms(m)
    assert len(geoms) == 3 + 3 + 2  # uprights, shelves, roof and back panel
    assert np.all(m.body_weldid[m.geom_bodyid[geoms]] == 0)  # welded to the world: a fixed obstacle
    assert u.sim.static_geom[geoms].all()  # what the drives' hold rule reads
    box = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, C.GEOM_OBJECT)
    robot = np.flatnonzero(u.sim.robot_geom & (m.geom_contype > 0))
    for g in geoms:
        for other in [box, *robot]:
            pair = (m.geom_contype[g] & m.geom_conaffinity[other]) | (m.geom_contype[other] & m.geom_conaffinity[g])
            assert pair, (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, other), g)


@pytest.mark.parametrize("pose", [POSE, {"rack_pos": np.array([0.2, 0.35, 0.0]), "rack_yaw": 1.4}])
def test_the_collision_geometry_moves_with_the_rack(pose: dict[str, Any]) -> None:
    """A box put into a slot of the rack where it is drawn rests on its shelf (it does not fall through)."""
    env = gym.make("GantryRackRetrieve-v1")
    u = env.unwrapped
    for slot in [(0, 0), (2, 1)]:
        obs, _ = env.reset(seed=0, options={**pose, "slot": slot})
        expect = rack.slot_position(pose["rack_pos"], pose["rack_yaw"], *slot)
        np.testing.assert_allclose(u.obs_layout.get(obs["observation"], "slot_pos"), expect, atol=1e-12)
        np.testing.assert_allclose(u.data.xpos[mujoco.mj_name2id(u.model, 1, rack.BODY_RACK)], pose["rack_pos"])
        hold = np.zeros(env.action_space.shape, dtype=np.float32)
        hold[-1] = 1.0
        for _ in range(10):
            obs, *_ = env.step(hold)
        np.testing.assert_allclose(obs["achieved_goal"], expect, atol=2e-3)  # on the shelf, where the rack is
        assert float(np.linalg.norm(u.obs_layout.get(obs["observation"], "object_linvel"))) < 1e-3


def _contacts_at(env: gym.Env, q: np.ndarray) -> int:
    u = env.unwrapped
    d = u.data
    d.qpos[u.sim.qpos_adr] = q
    mujoco.mj_forward(u.model, d)
    return _robot_rack_contacts(env)


@pytest.mark.parametrize("level", range(rack.N_LEVELS))
def test_levels_are_reachable_from_the_face_only(level: int) -> None:
    """The tcp at a slot's box centre: pointing in through the face (the expert's orientation) the robot
    touches nothing; pointing down (from above, between the shelves) it goes through the shelf above."""
    env = gym.make("GantryRackRetrieve-v1")
    u = env.unwrapped
    env.reset(seed=0, options={**POSE, "slot": (level, 0)})
    u.sim.set_object_pose(np.array([-0.8, -0.45, H]))  # the box out of the way
    slot = rack.slot_position(POSE["rack_pos"], POSE["rack_yaw"], level, 0)
    a, _ = rack.rack_axes(POSE["rack_yaw"])
    tilt = rack.LEVEL_TILT[level]
    for pitch, touches in ((0.5 * math.pi - tilt, False), (0.0, True)):
        T = np.eye(4)
        T[:3, :3] = rack.tool_rotation(a, pitch)
        T[:3, 3] = slot
        res = gantry_ik(T)
        assert res.converged, (level, pitch)
        np.testing.assert_allclose(fk(res.q)[:3, 3], slot, atol=1e-5)
        n = _contacts_at(env, res.q)
        assert (n > 0) == touches, (level, pitch, n)


# --- options ---------------------------------------------------------------------------------------
def test_options_set_the_scene_exactly() -> None:
    env = gym.make("GantryRackRetrieve-v1")
    L = env.unwrapped.obs_layout
    goal = np.array([-0.4, 0.2, H])
    obs, info = env.reset(seed=0, options={**POSE, "slot": (1, 1), "goal": goal})
    o = obs["observation"]
    np.testing.assert_array_equal(obs["desired_goal"], goal)
    np.testing.assert_array_equal(L.get(o, "rack_pos"), POSE["rack_pos"])
    np.testing.assert_allclose(L.get(o, "rack_yaw"), [math.cos(0.3), math.sin(0.3)])
    assert L.get(o, "slot_level")[0] == 1.0
    np.testing.assert_allclose(obs["achieved_goal"], rack.slot_position(POSE["rack_pos"], 0.3, 1, 1), atol=1e-3)
    assert info["is_success"] == 0.0
    env = gym.make("GantryRackStore-v1")
    obj = np.array([-0.3, -0.3, H])
    obs, _ = env.reset(seed=0, options={**POSE, "slot": (0, 1), "object": obj, "object_yaw": 0.5})
    np.testing.assert_array_equal(obs["achieved_goal"], obj)
    np.testing.assert_allclose(obs["desired_goal"], rack.slot_position(POSE["rack_pos"], 0.3, 0, 1))


@pytest.mark.parametrize("env_id", ["GantryRackRetrieve-v1", "GantryRackStore-v1"])
def test_bad_options_raise_and_leave_state(env_id: str) -> None:
    env = gym.make(env_id)
    u = env.unwrapped
    env.reset(seed=0)
    floor = "goal" if "Retrieve" in env_id else "object"
    bad = [
        {"rack_pos": [0.0, 0.0]},
        {"rack_pos": [2.0, 0.0, 0.0]},
        {"rack_pos": [0.5, 0.0, 0.1]},
        {"rack_yaw": 2.0},
        {"rack_yaw": "left"},
        {"rack_yaw": True},
        {"slot": (3, 0)},
        {"slot": (0, 2)},
        {"slot": (0.0, 1)},
        {"slot": 1},
        {floor: [0.0, 0.0, 0.1]},
        {floor: [0.0, np.nan, H]},
        {"rack_pos": [-0.2, 0.0, 0.0], "rack_yaw": 0.0},  # the arm at home inside the rack
        {**POSE, floor: [0.7, 0.2, H]},  # behind the rack's face
        {"unknown": 1},
    ]
    if floor == "goal":
        bad.append({"object_yaw": 0.1})  # retrieve: the box's yaw is the rack's
    else:
        bad.append({"object_yaw": math.pi})
    for options in bad:
        qpos, body_pos, goal = u.data.qpos.copy(), u.model.body_pos.copy(), u.task.goal.copy()
        with pytest.raises(GantryValueError):
            env.reset(seed=1, options=options)
        np.testing.assert_array_equal(u.data.qpos, qpos)
        np.testing.assert_array_equal(u.model.body_pos, body_pos)
        np.testing.assert_array_equal(u.task.goal, goal)


def test_version_0_and_bad_modes_are_refused() -> None:
    with pytest.raises(GantryValueError, match="version"):
        GantryEnv(task="rack_retrieve", version=0, control_type="joints")
    with pytest.raises(GantryValueError, match="mode"):
        rack.Rack(mode="fetch")
    with pytest.raises(GantryValueError, match="control_type"):
        gym.make("GantryRackStore-v1", control_type="ee")  # the gripper must tilt: ee keeps it pointing down


@pytest.mark.parametrize("env_id", ["GantryRackRetrieve-v1", "GantryRackStore-v1"])
def test_random_resets(env_id: str) -> None:
    env = gym.make(env_id)
    u = env.unwrapped
    L = u.obs_layout
    levels, yaws = [], []
    for seed in range(60):
        obs, info = env.reset(seed=seed)
        assert obs in env.observation_space
        o = obs["observation"]
        pos, yaw = L.get(o, "rack_pos"), math.atan2(*L.get(o, "rack_yaw")[::-1])
        assert rack.rack_fits(pos, yaw) is None
        floor = obs["desired_goal"] if "Retrieve" in env_id else obs["achieved_goal"]
        slot = obs["achieved_goal"] if "Retrieve" in env_id else obs["desired_goal"]
        assert floor[2] == H and rack.in_front(floor[None, :2], pos, yaw, rack.FACE_CLEARANCE)
        assert np.linalg.norm(floor[:2] - slot[:2]) >= rack.MIN_SEPARATION
        level = int(L.get(o, "slot_level")[0])
        assert abs(slot[2] - rack.LEVEL_CENTRES[level]) < 1e-3
        levels.append(level)
        yaws.append(yaw)
        assert info["is_success"] == 0.0 and info["grasped"] == 0.0
    counts = np.bincount(levels, minlength=3)
    assert counts[0] >= 0.4 * len(levels) and counts[1] > 0 and counts[2] > 0, counts
    assert min(yaws) < -1.0 and max(yaws) > 1.0  # yaws over the half circle facing the arm


# --- success and rewards -----------------------------------------------------------------------------
def test_success_needs_the_box_in_place_level_at_rest_and_released() -> None:
    env = gym.make("GantryRackStore-v1")
    u = env.unwrapped
    obs, _ = env.reset(seed=0, options={**POSE, "slot": (1, 0)})
    g = obs["desired_goal"]
    info = {"grasped": 0.0, "box_speed": 0.0}
    assert u.compute_reward(g, g, info) == 0.0
    t = u.task.distance_threshold
    assert u.compute_reward(g + [0.95 * t, 0, 0], g, info) == 0.0
    assert u.compute_reward(g + [1.05 * t, 0, 0], g, info) == -1.0
    assert u.compute_reward(g + [0, 0, 0.015], g, info) == -1.0  # above its shelf: not resting on it
    assert u.compute_reward(g, g, dict(info, grasped=1.0)) == -1.0
    assert u.compute_reward(g, g, dict(info, box_speed=2 * rack.REST_SPEED)) == -1.0
    # batched, infos as an object array
    ag = np.stack([g, g + [0.1, 0, 0], g])
    infos = np.array([info, info, dict(info, grasped=1.0)], dtype=object)
    np.testing.assert_array_equal(u.compute_reward(ag, np.broadcast_to(g, ag.shape), infos), [0.0, -1.0, -1.0])


def test_dense_terms() -> None:
    env = gym.make("GantryRackRetrieveDense-v1", released_weight=2.0, reach_weight=3.0)
    u = env.unwrapped
    obs, info = env.reset(seed=0)
    ag, dg = obs["achieved_goal"], obs["desired_goal"]
    terms = u.task.compute_terms(ag, dg, info)
    assert set(terms) == {"reach", "grasp", "extract", "carry", "place", "released"}
    assert float(terms["reach"]) == pytest.approx(-3.0 * info["tcp_distance"])
    assert float(terms["place"]) == pytest.approx(-np.linalg.norm(ag - dg))
    assert float(terms["grasp"]) == float(terms["extract"]) == float(terms["released"]) == 0.0
    held = dict(info, grasped=1.0, extracted=0.5)
    t = u.task.compute_terms(ag, dg, held)
    assert float(t["grasp"]) == 0.25 and float(t["extract"]) == 0.125
    assert float(t["carry"]) == pytest.approx(-np.linalg.norm(ag - dg))
    done = u.task.compute_terms(dg, dg, dict(info, box_speed=0.0))
    assert float(done["released"]) == 2.0 and float(done["reach"]) == 0.0


# --- scripted expert ---------------------------------------------------------------------------
def run_expert(env: gym.Env, seed: int) -> tuple[bool, int | None, int]:
    """One episode of the expert: (success at the end, first successful step, robot-rack/frame contacts).

    ``contacts``: (control step, contact) pairs in which a robot geom touches a static body other than
    the world (the rack, the frame), read at the end of every 40 ms step. The box is the only other
    object and the one the expert grasps.
    """
    policy = make_scripted_policy(env)
    obs, _ = env.reset(seed=seed)
    first, contacts, truncated, step = None, 0, False, 0
    while not truncated:
        a = policy(obs)
        assert env.action_space.contains(a)
        obs, _, _, truncated, info = env.step(a)
        step += 1
        if info["is_success"] and first is None:
            first = step
        contacts += _robot_rack_contacts(env)
    return bool(info["is_success"]), first, contacts


@pytest.mark.parametrize(
    ("env_id", "control_type", "seed"),
    [(i, "ee_pose", s) for i in IDS for s in (3, 4)] + [(i, "joints", 5) for i in IDS],
)
def test_expert_handful(env_id: str, control_type: str, seed: int) -> None:
    env = gym.make(env_id, control_type=control_type)
    success, first, contacts = run_expert(env, seed)
    assert success, f"{env_id} {control_type} seed {seed}: not done at the end"
    assert first is not None and first <= 0.75 * env.spec.max_episode_steps, first
    assert contacts == 0, f"{contacts} contacts of the robot with the rack or the frame"


def test_expert_reaches_the_bottom_level_through_the_face() -> None:
    """A box on the lowest level: taken out along the approach direction, under the shelf above."""
    env = gym.make("GantryRackRetrieve-v1")
    u = env.unwrapped
    L = u.obs_layout
    policy = make_scripted_policy(env)
    obs, _ = env.reset(seed=0, options={**POSE, "slot": (0, 1)})
    a, lat = rack.rack_axes(POSE["rack_yaw"])
    start = obs["achieved_goal"].copy()
    out_of_line = 0.0
    for _ in range(env.spec.max_episode_steps):
        obs, *_ = env.step(policy(obs))
        b = obs["achieved_goal"]
        if (b - start) @ a > -(rack.SLOT_X + rack.RACK_DEPTH / 2 + H):  # under the shelf above: on the line
            out_of_line = max(out_of_line, abs(float((b - start) @ lat)), abs(float(b[2] - start[2])))
    assert out_of_line < rack.CLEAR_HEIGHT - 2 * H - 0.002, out_of_line  # the box never touched the shelf above
    assert L.get(obs["observation"], "slot_level")[0] == 0.0
    np.testing.assert_allclose(obs["achieved_goal"], obs["desired_goal"], atol=0.02)


@pytest.mark.parametrize("stem", ["GantryRackRetrieve", "GantryRackStore"])
def test_dense_ids_step_the_sparse_ids_episodes(stem: str) -> None:
    """The expert's episode on a Dense id is the sparse id's, step for step (only the reward differs)."""
    envs = [gym.make(f"{stem}-v1"), gym.make(f"{stem}Dense-v1")]
    policies = [make_scripted_policy(e) for e in envs]
    obs = [e.reset(seed=7)[0] for e in envs]
    rewards: list[set[float]] = [set(), set()]
    for _ in range(envs[0].spec.max_episode_steps):  # type: ignore[union-attr]
        for k in range(2):
            obs[k], r, *_ = envs[k].step(policies[k](obs[k]))
            rewards[k].add(float(r))
        np.testing.assert_array_equal(obs[0]["observation"], obs[1]["observation"])
    assert rewards[0] == {-1.0, 0.0} and len(rewards[1]) > 10


@pytest.mark.slow
@pytest.mark.parametrize("control_type", ["ee_pose", "joints"])
@pytest.mark.parametrize("env_id", [i for i in IDS if i in FAMILY_SLOW_IDS])
def test_expert_slow_episodes(env_id: str, control_type: str) -> None:
    env = gym.make(env_id, control_type=control_type)
    results = [run_expert(env, seed) for seed in range(SLOW_EPISODES)]
    check_expert_runs(f"{env_id} {control_type}", results, env.spec.max_episode_steps,
                      "robot-rack/frame contact steps", max_contacts=0)  # fmt: skip
