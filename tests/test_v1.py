"""v1 of the envs: boxes at any yaw, gripper orientation control, the tcp orientation observed, the
grasp test in the tcp frame, and unstable physics reported instead of silently reset."""

from __future__ import annotations

import logging
import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import gantry_env  # noqa: F401
from gantry_env.envs.robot import MAX_ROT_STEP, MAX_YAW_STEP, down_at_yaw, gripper_yaw, tcp_rotation
from gantry_env.envs.tasks.pick_and_place import box_yaw, is_grasped
from gantry_env.kinematics import fk
from gantry_env.model import constants as C
from gantry_env.rotations import exp, rotation_error

OBJECT = [0.3, -0.2, 0.0225]  # [m] on the floor
GOAL = [-0.4, 0.3, 0.1]  # [m]


def test_box_yaw_is_uniform_and_can_be_given() -> None:
    env = gym.make("GantryPickAndPlace-v1")
    L = env.unwrapped.obs_layout
    yaws = []
    for seed in range(300):
        obs, _ = env.reset(seed=seed)
        yaws.append(box_yaw(L.get(obs["observation"], "object_quat")))
    yaws = np.array(yaws)
    assert np.all(yaws >= -math.pi) and np.all(yaws <= math.pi)
    counts, _ = np.histogram(yaws, bins=4, range=(-math.pi, math.pi))
    assert counts.min() > 50, counts  # about 75 per quarter
    obs, _ = env.reset(seed=0, options={"object": OBJECT, "object_yaw": 1.2, "goal": GOAL})
    assert box_yaw(L.get(obs["observation"], "object_quat")) == pytest.approx(1.2, abs=1e-12)
    np.testing.assert_array_equal(L.get(obs["observation"], "object_pos"), OBJECT)


@pytest.mark.parametrize("bad", [math.nan, math.pi, -4.0, "north", True, [0.1]])
def test_bad_object_yaw_raises_and_changes_nothing(bad: object) -> None:
    env = gym.make("GantryPickAndPlace-v1")
    env.reset(seed=0)
    before = env.unwrapped.data.qpos.copy()
    with pytest.raises(ValueError, match="object_yaw"):
        env.reset(seed=1, options={"object_yaw": bad})
    np.testing.assert_array_equal(env.unwrapped.data.qpos, before)


def test_v0_keeps_its_options_and_yaw() -> None:
    env = gym.make("GantryPickAndPlace-v0")
    with pytest.raises(ValueError, match="object_yaw"):  # unknown key, the valid ones listed
        env.reset(options={"object_yaw": 0.5})
    obs, info = env.reset(seed=3)
    np.testing.assert_array_equal(env.unwrapped.obs_layout.get(obs["observation"], "object_quat"), [1, 0, 0, 0])
    assert "physics_unstable" not in info
    assert obs["observation"].shape == (48,)


@pytest.mark.parametrize("env_id", ["GantryReach-v1", "GantryPickAndPlace-v1"])
def test_tcp_orientation_is_observed(env_id: str) -> None:
    env = gym.make(env_id, control_type="ee_pose")
    L = env.unwrapped.obs_layout
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(10):
        obs, *_ = env.step(rng.uniform(-1, 1, 7).astype(np.float32))
        o = obs["observation"]
        R = fk(L.get(o, "q"))[:3, :3]
        np.testing.assert_allclose(L.get(o, "tcp_rot"), np.r_[R[:, 0], R[:, 1]], atol=1e-12)
        np.testing.assert_allclose(tcp_rotation(L, o), R, atol=1e-12)


def test_ee_turns_the_gripper_about_the_vertical() -> None:
    env = gym.make("GantryReach-v1", control_type="ee")
    L = env.unwrapped.obs_layout
    obs, _ = env.reset(seed=0)
    q_ref = L.get(obs["observation"], "q_ref")
    T0 = fk(q_ref)
    for _ in range(5):  # 5 full turn steps, the tcp held still
        obs, *_ = env.step(np.array([0, 0, 0, 1, 1], dtype=np.float32))
    T = fk(L.get(obs["observation"], "q_ref"))
    assert gripper_yaw(T[:3, :3]) - gripper_yaw(T0[:3, :3]) == pytest.approx(5 * MAX_YAW_STEP, rel=0.01)
    assert rotation_error(down_at_yaw(gripper_yaw(T[:3, :3])), T[:3, :3]) < 2e-3  # still pointing down
    np.testing.assert_allclose(T[:3, 3], T0[:3, 3], atol=2e-3)


def test_ee_pose_rotates_the_tcp() -> None:
    env = gym.make("GantryReach-v1", control_type="ee_pose")
    L = env.unwrapped.obs_layout
    obs, _ = env.reset(seed=0)
    R0 = fk(L.get(obs["observation"], "q_ref"))[:3, :3]
    obs, *_ = env.step(np.array([0, 0, 0, 0.5, 0, 0, 1], dtype=np.float32))  # about world x
    R = fk(L.get(obs["observation"], "q_ref"))[:3, :3]
    assert rotation_error(exp(np.array([0.5 * MAX_ROT_STEP, 0.0, 0.0])) @ R0, R) < 2e-3


def test_the_grasp_test_holds_at_any_yaw() -> None:
    """The pads close along the tcp's y axis: the same box offset in the tcp frame reads the same."""
    h = 0.0225
    for yaw in np.linspace(-math.pi, math.pi, 13):
        R = down_at_yaw(float(yaw))
        inside = R @ np.array([0.01, 0.005, 0.0])  # world offset of a box between the pads
        outside = R @ np.array([0.0, 0.02, 0.0])  # beside a pad
        assert is_grasped(R.T @ inside, 2 * h)
        assert not is_grasped(R.T @ outside, 2 * h)
        assert not is_grasped(R.T @ inside, 2 * h + 0.01)  # pads open


def test_unstable_physics_truncates_and_says_so(caplog: pytest.LogCaptureFixture, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the working directory
    env = gym.make("GantryPickAndPlace-v1")
    env.reset(seed=0)
    a = np.zeros(5, dtype=np.float32)
    *_, truncated, info = env.step(a)
    assert info["physics_unstable"] is False and not truncated
    u = env.unwrapped
    u.data.qvel[u.sim.obj_qvel] = 1e12  # what a blow-up looks like to MuJoCo: it resets the data
    with caplog.at_level(logging.WARNING, logger="gantry_env"):
        *_, truncated, info = env.step(a)
    assert truncated and info["physics_unstable"] is True
    assert len([r for r in caplog.records if "unstable" in r.getMessage()]) == 1
    *_, truncated, info = env.step(a)  # the next step is stable again (MuJoCo reset the state)
    assert info["physics_unstable"] is False and not truncated


# ----------------------------------------------------------------------------------------------
# the girder drive against a post: the command interface holds the axis (docs/collisions.md)
# ----------------------------------------------------------------------------------------------
STRETCHED = np.r_[0.5, C.CRAB_Y_RANGE[1], -0.35, np.pi / 2, 0.0, 0.0, 0.0, 0.0]  # (8,) the forearm reaches a post


def _push_into_post(hold: bool, steps: int = 40) -> dict[str, float]:
    """Full-speed girder command (+x, joints control) with the arm stretched towards a +x post."""
    env = gym.make("GantryReach-v1", control_type="joints")
    env.reset(seed=0)
    u = env.unwrapped
    if not hold:
        u.robot._hold_blocked_axes = lambda q_new, dq: None  # the model alone
    sim, d, m = u.sim, u.data, u.model
    d.qpos[sim.qpos_adr] = STRETCHED
    sim.set_q_ref(STRETCHED)
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    assert len(sim.static_contact_normals()) == 0  # starts clear of the frame
    a = np.zeros(9, dtype=np.float32)
    a[0], a[8] = 1.0, 1.0
    out = {"x_contact": math.nan, "penetration": 0.0, "excess": 0.0}
    for _ in range(steps):
        *_, truncated, info = env.step(a)
        assert not truncated and not info["physics_unstable"]
        x = float(sim.q[0])
        if len(sim.static_contact_normals()) and math.isnan(out["x_contact"]):
            out["x_contact"] = x
        if d.ncon:
            out["penetration"] = max(out["penetration"], -float(d.contact.dist[: d.ncon].min()))
        excess = np.maximum(np.asarray(C.Q_LOWER) - sim.q, sim.q - np.asarray(C.Q_UPPER))
        out["excess"] = max(out["excess"], float(np.max(excess / np.r_[0.005, 0.005, [0.02] * 6])))
    out["x_end"] = float(sim.q[0])
    env.close()
    return out


def test_a_full_speed_girder_run_into_a_post_stops() -> None:
    held = _push_into_post(hold=True)
    assert not math.isnan(held["x_contact"]), "the arm never met the post"
    assert held["x_end"] < held["x_contact"] + 0.05  # stopped within 5 cm of the first contact
    assert held["penetration"] <= 0.005  # nothing passes through anything
    assert held["excess"] <= 1.0  # no joint more than 5 mm / 0.02 rad past its range
    free = _push_into_post(hold=False)  # without the rule the 2 kN drive sweeps the arm aside
    assert free["x_end"] > free["x_contact"] + 0.2
