"""v2: the two-state gripper, the reset-distribution arguments of pick-and-place, and the training curriculum."""

from __future__ import annotations

import json
import math
from pathlib import Path

import gymnasium
import numpy as np
import pytest

import gantry_env  # noqa: F401  (registers the ids)
from gantry_env.envs.tasks import pick_and_place as pnp
from gantry_env.errors import GantryValueError
from gantry_env.model import constants as C
from train import train as T
from train.curriculum import Curriculum, CurriculumError

ROOT = Path(__file__).resolve().parents[1]


# --- the two-state gripper ---------------------------------------------------------------------
def _gripper_ref_after(env_id: str, commands: list[float]) -> list[float]:
    env = gymnasium.make(env_id)
    env.reset(seed=0)
    u = env.unwrapped
    refs = []
    for g in commands:
        a = np.zeros(env.action_space.shape)
        a[-1] = g
        env.step(a)
        refs.append(float(u.sim.gripper_ref))
    return refs


def test_v2_gripper_closes_on_any_non_positive_number_at_10_mm_per_step() -> None:
    lo, hi = C.FINGER_RANGE
    step = C.GRIPPER_VELOCITY_LIMIT_V2 * C.CONTROL_DT
    refs = _gripper_ref_after("GantryPickAndPlace-v2", [-0.01] * 5 + [0.0] + [0.01] * 6)
    start = C.HOME_FINGER
    expected = [max(start - step * (k + 1), lo) for k in range(6)]
    np.testing.assert_allclose(refs[:6], expected, atol=1e-12)  # 0 closes too
    np.testing.assert_allclose(refs[6:], [min(lo + step * (k + 1), hi) for k in range(6)], atol=1e-12)
    assert step == pytest.approx(0.010)


def test_v1_gripper_is_still_proportional() -> None:
    """v1: the number maps to a target between closed and open, followed at 4 mm per step."""
    lo, hi = C.FINGER_RANGE
    refs = _gripper_ref_after("GantryPickAndPlace-v1", [0.0] * 8)
    assert refs[-1] == pytest.approx(lo + 0.5 * (hi - lo))  # the middle, reached
    assert refs[0] == pytest.approx(C.HOME_FINGER - C.GRIPPER_VELOCITY_LIMIT * C.CONTROL_DT)


def test_v2_fingers_follow_their_target_open_and_closed() -> None:
    """The finger servo keeps up with the faster target: fully open and closed within 6 steps."""
    env = gymnasium.make("GantryPickAndPlace-v2")
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape)
    a[-1] = -1.0
    for _ in range(6):
        obs, *_ = env.step(a)
    assert env.unwrapped.robot.gripper_opening() < 0.003
    a[-1] = 1.0
    for _ in range(6):
        obs, *_ = env.step(a)
    assert env.unwrapped.robot.gripper_opening() > 2 * C.FINGER_RANGE[1] - 0.003


def test_v2_hold_action_is_the_nearer_end() -> None:
    env = gymnasium.make("GantryPickAndPlace-v2")
    env.reset(seed=0)
    robot = env.unwrapped.robot
    assert robot.hold_action()[-1] == 1.0  # home: open
    a = np.zeros(env.action_space.shape)
    a[-1] = -1.0
    for _ in range(4):
        env.step(a)
    assert robot.hold_action()[-1] == -1.0
    np.testing.assert_array_equal(robot.hold_action()[:-1], 0.0)


# --- the reset distribution ----------------------------------------------------------------------
def _resets(n: int, **kwargs: object) -> tuple[np.ndarray, np.ndarray]:
    env = gymnasium.make("GantryPickAndPlace-v2", **kwargs)
    boxes, goals = [], []
    for s in range(n):
        obs, _ = env.reset(seed=s)
        boxes.append(obs["achieved_goal"].copy())
        goals.append(obs["desired_goal"].copy())
    return np.array(boxes), np.array(goals)


def test_reset_distribution_arguments_are_followed() -> None:
    region = ((-0.15, -0.1), (0.15, 0.1))
    boxes, goals = _resets(300, object_region=region, goal_separation=(0.08, 0.15), air_goal_probability=0.0)
    assert np.all(boxes[:, :2] >= np.array(region[0]) - 1e-12) and np.all(boxes[:, :2] <= np.array(region[1]) + 1e-12)
    sep = np.linalg.norm(goals[:, :2] - boxes[:, :2], axis=1)
    assert sep.min() >= 0.08 - 1e-12 and sep.max() <= 0.15 + 1e-12
    assert sep.max() > 0.14 and sep.min() < 0.09  # the whole ring, not one radius
    np.testing.assert_allclose(goals[:, 2], pnp.H)  # no air goals
    assert np.all(goals[:, :2] >= pnp.FLOOR_LOW - 1e-12) and np.all(goals[:, :2] <= pnp.FLOOR_HIGH + 1e-12)


def test_object_yaw_range_is_followed_and_is_for_v1_on() -> None:
    env = gymnasium.make("GantryPickAndPlace-v2", object_yaw_range=(-0.2, 0.2))
    quat = env.unwrapped.obs_layout["object_quat"]
    yaws = [pnp.box_yaw(env.reset(seed=s)[0]["observation"][quat]) for s in range(200)]
    assert -0.2 - 1e-9 <= min(yaws) and max(yaws) <= 0.2 + 1e-9 and max(yaws) - min(yaws) > 0.35
    with pytest.raises(GantryValueError, match="v0's boxes lie at yaw 0"):
        gymnasium.make("GantryPickAndPlace-v0", object_yaw_range=(-0.2, 0.2))
    with pytest.raises(GantryValueError, match="object_yaw_range must be"):
        gymnasium.make("GantryPickAndPlace-v2", object_yaw_range=(0.5, 4.0))


def test_default_reset_distribution_is_the_registered_one() -> None:
    """The arguments' defaults draw exactly what the id draws without them."""
    b0, g0 = _resets(20)
    b1, g1 = _resets(20, **{k: v for k, v in pnp.DEFAULT_DISTRIBUTION.items()})
    np.testing.assert_array_equal(b0, b1)
    np.testing.assert_array_equal(g0, g1)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"object_region": ((-2.0, -0.1), (0.1, 0.1))}, "inside the floor region"),
        ({"object_region": ((0.2, 0.0), (0.1, 0.1))}, "low <= high"),
        ({"object_region": "near"}, "object_region must be"),
        ({"goal_separation": (0.3, 0.1)}, "0 <= min < max"),
        ({"goal_separation": (0.1,)}, "goal_separation must be"),
        ({"air_goal_probability": 1.5}, "in [0, 1]"),
        ({"air_goal_probability": True}, "in [0, 1]"),
        ({"held_start_probability": -0.1}, "held_start_probability must be a number in [0, 1]"),
        ({"held_start_probability": "half"}, "held_start_probability must be"),
    ],
)
def test_bad_reset_distribution_raises_and_changes_nothing(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(GantryValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        gymnasium.make("GantryPickAndPlace-v2", **kwargs)
    env = gymnasium.make("GantryPickAndPlace-v2", goal_separation=(0.1, 0.2))
    before = dict(env.unwrapped.task.distribution)
    with pytest.raises(GantryValueError):
        env.unwrapped.set_reset_distribution(**kwargs)
    assert env.unwrapped.task.distribution == before


def test_set_reset_distribution_acts_at_the_next_reset_and_none_restores() -> None:
    env = gymnasium.make("GantryPickAndPlace-v2")
    u = env.unwrapped
    now = u.set_reset_distribution(goal_separation=(0.1, 0.12))
    assert now["goal_separation"] == (0.1, 0.12)
    obs, _ = env.reset(seed=3)
    assert 0.1 <= np.linalg.norm(obs["desired_goal"][:2] - obs["achieved_goal"][:2]) <= 0.12
    assert u.set_reset_distribution() == pnp.DEFAULT_DISTRIBUTION
    reach = gymnasium.make("GantryReach-v2")
    with pytest.raises(GantryValueError, match="no reset distribution"):
        reach.unwrapped.set_reset_distribution(goal_separation=(0.1, 0.2))


def test_held_start_puts_the_box_in_the_closed_gripper_and_the_expert_finishes_from_it() -> None:
    from gantry_env.policies.scripted import make_scripted_policy

    env = gymnasium.make("GantryPickAndPlace-v2", held_start_probability=1.0, goal_separation=(0.2, 0.6))
    u = env.unwrapped
    policy = make_scripted_policy(env)
    places = []
    for seed in range(6):
        obs, info = env.reset(seed=seed)
        assert info["grasped"] == 1.0 and not info["is_success"]
        box = obs["achieved_goal"]
        np.testing.assert_allclose(box, u.sim.data.site_xpos[u.sim.site_tcp], atol=2e-3)  # between the pads
        assert box[2] > pnp.H + 0.05  # lifted, at the arm's home height
        places.append(box[:2])
        for _ in range(5):  # holding still, it stays held
            obs, _, _, _, info = env.step(u.robot.hold_action())
        assert info["grasped"] == 1.0 and abs(obs["achieved_goal"][2] - box[2]) < 1e-3
        for _ in range(120):
            obs, _, _, _, info = env.step(policy.action(obs))
            if info["is_success"]:
                break
        assert info["is_success"], seed
    assert np.ptp(np.array(places), axis=0).min() > 0.2  # over the drawn places, not one spot


def test_held_start_fraction_follows_its_probability() -> None:
    env = gymnasium.make("GantryPickAndPlace-v2", held_start_probability=0.5)
    held = [env.reset(seed=seed)[1]["grasped"] for seed in range(200)]
    assert 0.38 < np.mean(held) < 0.62  # binomial(200, 0.5): 4 standard deviations either side


def test_registered_reset_is_never_already_a_success() -> None:
    boxes, goals = _resets(300)
    assert np.linalg.norm(goals - boxes, axis=1).min() > 0.05
    assert math.isinf(pnp.DEFAULT_DISTRIBUTION["goal_separation"][1])


# --- the curriculum ------------------------------------------------------------------------------
def test_curriculum_advances_on_the_success_rate_of_its_window() -> None:
    cur = Curriculum({"window": 4, "advance_at": 0.5, "stages": [{"goal_separation": [0.1, 0.2]}]})
    assert cur.stages[-1] == {} and cur.stage == 0
    assert not any(cur.record(s) for s in (1.0, 0.0, 0.0))  # window not yet full
    assert not cur.record(0.0)  # 1 of 4
    assert not cur.record(1.0)  # the last 4: 0, 0, 0, 1
    assert cur.record(1.0)  # 0, 0, 1, 1: 0.5
    assert cur.stage == 1 and cur.last
    assert not any(cur.record(1.0) for _ in range(10))  # the registered distribution is the last


@pytest.mark.parametrize("name", ["pick_and_place", "pick_and_place_held"])
def test_named_curriculum_ends_on_the_registered_distribution(name: str) -> None:
    cur = Curriculum(name)
    assert cur.stages[-1] == {} and len(cur.stages) >= 2
    env = gymnasium.make("GantryPickAndPlace-v2")
    for stage in cur.stages:  # every stage is one the env takes
        env.unwrapped.set_reset_distribution(**stage)
    first = pnp.check_distribution(**cur.stages[0])
    assert first["goal_separation"][0] > env.unwrapped.task.distance_threshold  # no episode starts solved


@pytest.mark.parametrize(
    ("config", "message"),
    [
        ("nearest_first", "unknown curriculum"),
        ({"stages": []}, "non-empty list"),
        ({"stages": [{}], "window": 0}, "window"),
        ({"stages": [{}], "advance_at": 0.0}, "advance_at"),
        ({"stages": [{}], "speed": 1}, "unknown curriculum key"),
    ],
)
def test_bad_curriculum_is_reported(config: dict[str, object] | str, message: str) -> None:
    with pytest.raises(CurriculumError, match=message):
        Curriculum(config)


def test_train_with_a_curriculum_moves_stages_and_resumes_at_its_stage(tmp_path: Path) -> None:
    out = tmp_path / "run"
    # goals within 1 cm of the box on the floor: every episode of these stages is a success, so each
    # training episode's end moves the curriculum on (a 1-episode window)
    easy = "{goal_separation: [0.0, 0.01], air_goal_probability: 0.0}"
    cur = f"curriculum={{window: 1, advance_at: 1.0, stages: [{easy}, {easy}]}}"
    base = ["--algo", "ppo", "--env", "GantryPickAndPlaceDense-v2", "--out", str(out), "--eval-freq", "100000",
            "--checkpoint-freq", "200", "--eval-episodes", "1", "--test-episodes", "1", "--no-progress",
            "--hp", "policy_kwargs={net_arch: [16]}", "--hp", "n_steps=200", "--hp", "batch_size=100",
            "--hp", "n_epochs=1", "--hp", "n_envs=1", "--hp", cur]  # fmt: skip
    T.main([*base, "--timesteps", "200"])  # one episode: stage 0 -> 1
    state = json.loads((out / "checkpoints" / "state.json").read_text())
    curve = json.loads((out / "curve.json").read_text())
    assert state["curriculum_stage"] == 1
    assert [row["curriculum_stage"] for row in curve] == [0, 1]  # the first validation, the final one
    T.main([*base, "--timesteps", "600", "--resume"])  # from stage 1: two more episodes, the last stage
    again = json.loads((out / "checkpoints" / "state.json").read_text())
    assert again["curriculum_stage"] == 2
    policy = json.loads((out / "policy.json").read_text())
    assert policy["evaluation"]["success_rate"] == 0.0  # held out on the registered distribution


def test_a_bad_curriculum_stage_stops_training_before_it_starts(tmp_path: Path) -> None:
    args = ["--algo", "ppo", "--env", "GantryPickAndPlaceDense-v2", "--out", str(tmp_path / "r"), "--timesteps",
            "100", "--no-progress", "--hp", "curriculum={stages: [{goal_separation: [0.5, 0.1]}]}"]  # fmt: skip
    with pytest.raises(T.TrainError, match="curriculum stage 0"):
        T.train_run(args)
