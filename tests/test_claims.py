"""Claims of the docs and the task files that the rest of the suite let through (issue 37's mutation review).

Each test here holds one behaviour that a small, realistic bug broke while the suite passed; the bug
is listed in ``tests/mutations.yaml`` (``make mutate`` applies each alone and checks a test fails):

- the stack's v1 dense terms of holding (grasp, lift, carry) are 0 on every step where no box is held;
- each expert lets go of a box at its place: the box-to-place distance on the observation on which
  the expert's gripper number goes from closed to open while it holds a box (pick-and-place floor
  goals, the stack's boxes, whose places the test computes itself) is under the 8 mm gate;
- every registered id's success threshold is the documented one (a table written here);
- the reset distributions: 1,000 seeded resets per task, against the numbers the docs give;
- ``converged=True`` of the IK solvers is true in position and rotation, recomputed with the FK;
- ``train.compare``'s row of several seeds does not count a seed that never succeeded as 0 steps.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats

import gantry_env
from gantry_env.envs.tasks.pick_and_place import H, box_yaw, grasp_from_obs
from gantry_env.envs.tasks.rack import rack_fits
from gantry_env.envs.tasks.stack import box_name
from gantry_env.kinematics import forward as K
from gantry_env.kinematics import ik
from gantry_env.kinematics.so3 import rotation_error
from gantry_env.model import constants as C
from gantry_env.policies import make_scripted_policy
from train.compare import _group_row

PLACE_GATE = 0.008  # [m] README / pick_and_place.PLACE_TOLERANCE: the box-to-place distance at release
RESETS = 1000  # seeded resets per task
SIGMAS = 4.0  # a drawn fraction p of RESETS lies within p0 +- SIGMAS sqrt(p0 (1 - p0) / RESETS)
YAW_BINS = 12  # the yaw's chi-square test: below the 0.999 quantile (P(a uniform draw fails) = 0.001)


# ----------------------------------------------------------------------------------------------
# expert episodes, step by step
# ----------------------------------------------------------------------------------------------
class Step(NamedTuple):
    obs: np.ndarray  # the observation the action was chosen on
    goal: np.ndarray  # its desired goal
    info: dict[str, Any]  # the info that came with it (reset's for the first)
    action: np.ndarray
    next_info: dict[str, Any]  # the step's info


def episode(env: gym.Env, seed: int, policy: Any = None, stop_on_success: bool = True) -> list[Step]:
    """One seeded episode of ``policy`` (None: uniform random actions, seeded), to its success or its end."""
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    out: list[Step] = []
    for _ in range(env.spec.max_episode_steps):
        a = policy(obs) if policy is not None else rng.uniform(low, high).astype(np.float32)
        nxt, _, _, truncated, next_info = env.step(a)
        out.append(Step(obs["observation"].copy(), obs["desired_goal"].copy(), info, np.asarray(a, float), next_info))
        obs, info = nxt, next_info
        if truncated or (stop_on_success and next_info["is_success"]):
            break
    return out


def releases(steps: list[Step], held: Any) -> list[tuple[int, Step]]:
    """The steps whose action opens the gripper (its number > 0) after one that closed it (< 0), on an
    observation where ``held(step)`` names the box held (None: none): (box, step) for each."""
    out = []
    for prev, s in zip(steps, steps[1:], strict=False):
        k = held(s)
        if prev.action[-1] < 0.0 < s.action[-1] and k is not None:
            out.append((k, s))
    return out


@pytest.fixture(scope="module")
def stack_episodes() -> list[tuple[int, list[Step]]]:
    """The scripted expert on GantryStackDense-v1 (2 boxes: seeds 0-3; 3 boxes: seed 0), to its success."""
    out = []
    for n, seeds in ((2, range(4)), (3, range(1))):
        env = gym.make("GantryStackDense-v1", n_boxes=n)
        policy = make_scripted_policy(env)
        for seed in seeds:
            out.append((n, episode(env, seed, policy)))  # (tests/test_stack.py checks they succeed)
        env.close()
    return out


# ----------------------------------------------------------------------------------------------
# 1. the stack's v1 dense terms of holding
# ----------------------------------------------------------------------------------------------
HOLDING_TERMS = ("grasp", "lift", "carry")


def test_stack_v1_holding_terms_are_zero_unless_a_box_is_held(stack_episodes) -> None:  # noqa: ANN001
    env = gym.make("GantryStackDense-v1")
    random_runs = [(2, episode(env, seed, stop_on_success=False)) for seed in range(2)]
    env.close()
    free_steps = held_steps = 0
    for n, steps in [*stack_episodes, *random_runs]:
        for s in steps:
            info = s.next_info
            if info["grasped"] > 0.5:
                held_steps += 1
                continue
            free_steps += 1
            for term in HOLDING_TERMS:
                assert info[f"reward_{term}"] == 0.0, f"{n} boxes: reward_{term} {info[f'reward_{term}']} held none"
    assert free_steps > 500 and held_steps > 100  # both kinds of step were seen
    # and they do count while a box is held (the expert carries each box to its place)
    expert = [s.next_info for _, steps in stack_episodes for s in steps if s.next_info["grasped"] > 0.5]
    assert all(i["reward_grasp"] > 0 for i in expert) and any(i["reward_carry"] < 0 for i in expert)


# ----------------------------------------------------------------------------------------------
# 2, 3. the experts let go at the place
# ----------------------------------------------------------------------------------------------
def test_stack_expert_releases_each_box_at_its_place(stack_episodes) -> None:  # noqa: ANN001
    """Box k's place, computed here: the target's xy, resting on box k-1 as it stands (box 0: the floor)."""
    for n, steps in stack_episodes:
        env = gym.make("GantryStack-v1", n_boxes=n)
        layout = env.unwrapped.obs_layout
        env.close()

        def held(s: Step) -> int | None:
            return next((k for k in range(n) if s.info[f"grasped_{k}"] > 0.5), None)  # noqa: B023

        let_go = releases(steps, held)
        assert sorted(k for k, _ in let_go) == list(range(n)), f"{n} boxes: released {[k for k, _ in let_go]}"
        for k, s in let_go:
            box = layout.get(s.obs, f"{box_name(k)}_pos")
            target = layout.get(s.obs, "target_pos")
            below = H if k == 0 else layout.get(s.obs, f"{box_name(k - 1)}_pos")[2] + 2 * H
            place = np.array([target[0], target[1], below])
            d = float(np.linalg.norm(box - place))
            assert d < PLACE_GATE, f"{n} boxes: box {k} let go {d * 1e3:.1f} mm from its place ({box - place})"


@pytest.mark.parametrize("env_id", ["GantryPickAndPlace-v0", "GantryPickAndPlace-v1"])
def test_pick_and_place_expert_releases_at_a_floor_goal(env_id: str) -> None:
    env = gym.make(env_id)
    policy = make_scripted_policy(env)
    layout = env.unwrapped.obs_layout
    floor = 0
    for seed in range(12):
        steps = episode(env, seed, policy, stop_on_success=False)  # success comes before the release
        goal = steps[0].goal
        let_go = releases(steps, lambda s: 0 if grasp_from_obs(layout, s.obs) else None)  # noqa: B023
        if goal[2] > H + 1e-9:  # in the air: held there, never let go
            assert not let_go, f"seed {seed}: let go under an air goal"
            continue
        floor += 1
        assert len(let_go) == 1, f"seed {seed}: {len(let_go)} releases"
        d = float(np.linalg.norm(layout.get(let_go[0][1].obs, "object_pos") - goal))
        assert d < PLACE_GATE, f"seed {seed}: let go {d * 1e3:.1f} mm from the floor goal"
    env.close()
    assert floor >= 4  # enough floor goals among the seeds


# ----------------------------------------------------------------------------------------------
# 4. the registered success thresholds
# ----------------------------------------------------------------------------------------------
#: [m] docs/environments.md: reach and pick-and-place 0.05, stack and the rack 0.03, every version
THRESHOLDS = {
    **{
        f"Gantry{s}-v{v}": 0.05 for s in ("Reach", "ReachDense", "PickAndPlace", "PickAndPlaceDense") for v in (0, 1, 2)
    },
    **{
        f"Gantry{s}-v{v}": 0.03
        for s in ("Stack", "StackDense", "RackRetrieve", "RackRetrieveDense", "RackStore", "RackStoreDense")
        for v in (1, 2)
    },
}


def test_every_id_has_its_documented_success_threshold() -> None:
    assert set(THRESHOLDS) == set(gantry_env.ENV_IDS)  # a new id needs its row here
    for env_id, threshold in THRESHOLDS.items():
        env = gym.make(env_id)
        assert env.unwrapped.task.distance_threshold == threshold, env_id
        env.close()


# ----------------------------------------------------------------------------------------------
# 5, 6. the reset distributions
# ----------------------------------------------------------------------------------------------
def seeded_resets(env_id: str, **kwargs: Any) -> list[tuple[np.ndarray, np.ndarray]]:
    """(observation, desired goal) of RESETS resets of ``env_id`` with seeds 0 .. RESETS - 1."""
    env = gym.make(env_id, **kwargs)
    out = []
    for seed in range(RESETS):
        obs, _ = env.reset(seed=seed)
        out.append((obs["observation"].copy(), obs["desired_goal"].copy()))
    env.close()
    return out


def assert_fraction(name: str, hits: Any, p0: float) -> None:
    """The share of ``hits`` (RESETS booleans) within p0 +- SIGMAS binomial standard deviations."""
    p = float(np.mean(hits))
    bound = SIGMAS * math.sqrt(p0 * (1 - p0) / len(hits))
    assert abs(p - p0) <= bound, f"{name}: {p:.3f}, expected {p0} +- {bound:.3f}"


def assert_uniform_yaw(name: str, yaws: Any) -> None:
    """Yaws [rad] uniform on [-pi, pi): chi-square of YAW_BINS bins below its 0.999 quantile."""
    counts, _ = np.histogram(np.asarray(yaws), bins=YAW_BINS, range=(-math.pi, math.pi))
    chi2 = float(stats.chisquare(counts).statistic)
    bound = float(stats.chi2.ppf(0.999, YAW_BINS - 1))
    assert chi2 < bound, f"{name}: chi-square {chi2:.1f} >= {bound:.1f}, bins {counts.tolist()}"


def in_region(points: np.ndarray, low: Any, high: Any) -> bool:
    return bool(np.all(points >= np.asarray(low) - 1e-12) and np.all(points <= np.asarray(high) + 1e-12))


FLOOR = ((-0.85, -0.50), (0.85, 0.50))  # [m] the floor region boxes and floor points are drawn in (docs)


def test_reach_resets() -> None:
    """docs/environments.md: targets uniform in x [-0.9, 0.9], y [-0.55, 0.55], z [0.04, 0.20] m."""
    low, high = np.array([-0.9, -0.55, 0.04]), np.array([0.9, 0.55, 0.20])
    goal = np.array([g for _, g in seeded_resets("GantryReach-v1")])
    assert in_region(goal, low, high)
    for axis in range(3):  # each coordinate reaches both ends of its range, half of them below its middle
        share = (goal[:, axis] - low[axis]) / (high[axis] - low[axis])
        assert share.min() < 0.01 and share.max() > 0.99, f"axis {axis}: {share.min():.3f} .. {share.max():.3f}"
        assert_fraction(f"axis {axis} below the middle", share < 0.5, 0.5)


@pytest.mark.parametrize("version", [0, 1, 2])
def test_pick_and_place_resets(version: int) -> None:
    """Box on the floor region, goal on it or in the air (half the goals: heights in (H + 0.04, 0.15] m),
    at least 0.5 m from the box in the floor plane; v1, v2: box yaw uniform."""
    env_id = f"GantryPickAndPlace-v{version}"
    layout = gym.make(env_id).unwrapped.obs_layout
    resets = seeded_resets(env_id)
    box = np.array([layout.get(o, "object_pos") for o, _ in resets])
    goal = np.array([g for _, g in resets])
    assert in_region(box[:, :2], *FLOOR) and np.all(box[:, 2] == H)
    assert in_region(goal[:, :2], *FLOOR)
    separation = float(np.linalg.norm(goal[:, :2] - box[:, :2], axis=1).min())
    assert separation >= 0.5, f"box and goal {separation:.3f} m apart"
    air = goal[:, 2] > H
    assert np.all(goal[~air, 2] == H)
    low, high = float(goal[air, 2].min()), float(goal[air, 2].max())
    assert low > H + 0.04 and high <= 0.15, f"air goals {low:.4f} .. {high:.4f} m high"
    assert high > 0.148  # the range is used to its top (P(max < 0.148) < 1e-5 for 400 uniform draws)
    assert_fraction("air goals", air, 0.5)
    yaws = [box_yaw(layout.get(o, "object_quat")) for o, _ in resets]
    if version == 0:
        assert np.all(np.abs(yaws) < 1e-12)
    else:
        assert_uniform_yaw(env_id, yaws)


@pytest.mark.parametrize("n", [2, 3])
def test_stack_resets(n: int) -> None:
    """Target footprint on the floor region, boxes on it at least 0.16 m apart and 0.4 m from the
    target in the floor plane, each box's yaw uniform; the goal is the stack on the target."""
    env = gym.make("GantryStack-v1", n_boxes=n)
    layout = env.unwrapped.obs_layout
    env.close()
    resets = seeded_resets("GantryStack-v1", n_boxes=n)
    target = np.array([layout.get(o, "target_pos") for o, _ in resets])  # (R, 3)
    boxes = np.array([[layout.get(o, f"{box_name(k)}_pos") for k in range(n)] for o, _ in resets])  # (R, n, 3)
    assert in_region(target[:, :2], *FLOOR) and np.all(target[:, 2] == 0.0)
    assert in_region(boxes[..., :2], *FLOOR) and np.all(boxes[..., 2] == H)
    pair = float((np.linalg.norm(boxes[:, :, None, :2] - boxes[:, None, :, :2], axis=-1) + np.eye(n) * 1e9).min())
    assert pair >= 0.16, f"boxes {pair:.3f} m apart"
    to_target = float(np.linalg.norm(boxes[..., :2] - target[:, None, :2], axis=-1).min())
    assert to_target >= 0.4, f"a box {to_target:.3f} m from the target"
    goal = np.array([g for _, g in resets]).reshape(-1, n, 3)
    np.testing.assert_allclose(goal[..., :2], np.broadcast_to(target[:, None, :2], goal[..., :2].shape))
    np.testing.assert_allclose(goal[..., 2], np.broadcast_to((2 * np.arange(n) + 1) * H, goal[..., 2].shape))
    for k in range(n):
        assert_uniform_yaw(f"box {k}", [box_yaw(layout.get(o, f"{box_name(k)}_quat")) for o, _ in resets])


@pytest.mark.parametrize("mode", ["Retrieve", "Store"])
def test_rack_resets(mode: str) -> None:
    """docs/rack.md: the rack anywhere in its region at a yaw in [-pi/2, pi/2] that serves it; the slot
    on the lowest level half the time, the upper two and both bays alike; the floor point (retrieve:
    the goal, store: the box) on the floor region, 0.15 m or more in front of the open face and 0.3 m
    or more from the slot; retrieve: the box in its slot at the rack's yaw; store: the goal in the
    slot, the box's yaw uniform."""
    env_id = f"GantryRack{mode}-v1"
    layout = gym.make(env_id).unwrapped.obs_layout
    resets = seeded_resets(env_id)
    rack = np.array([layout.get(o, "rack_pos") for o, _ in resets])
    yaw = np.array([math.atan2(*layout.get(o, "rack_yaw")[::-1]) for o, _ in resets])
    slot = np.array([layout.get(o, "slot_pos") for o, _ in resets])
    level = np.array([layout.get(o, "slot_level")[0] for o, _ in resets])
    box = np.array([layout.get(o, "object_pos") for o, _ in resets])
    goal = np.array([g for _, g in resets])
    assert in_region(rack, (-0.6, -0.35, 0.0), (0.8, 0.35, 0.0))
    assert np.all(np.abs(yaw) <= 0.5 * math.pi + 1e-12)
    assert all(rack_fits(p, y) is None for p, y in zip(rack, yaw, strict=True))
    assert_fraction("lowest level", level == 0, 0.5)
    assert_fraction("level 1 among the upper two", level[level > 0] == 1, 0.5)
    approach = np.stack([np.cos(yaw), np.sin(yaw)], axis=1)  # (R, 2) into the rack's open face
    bay_side = np.einsum("ij,ij->i", slot[:, :2] - rack[:, :2], approach[:, ::-1] * [-1.0, 1.0])
    assert_fraction("bay 1", bay_side > 0, 0.5)
    floor, in_slot = (goal, box) if mode == "Retrieve" else (box, goal)
    assert in_region(floor[:, :2], *FLOOR) and np.all(floor[:, 2] == H)
    depth = np.einsum("ij,ij->i", floor[:, :2] - rack[:, :2], approach)  # along the approach, face at -0.0425 m
    assert depth.max() <= -0.0425 - 0.15 + 1e-12, f"a floor point {depth.max() + 0.0425:.3f} m from the face"
    to_slot = float(np.linalg.norm(floor[:, :2] - slot[:, :2], axis=1).min())
    assert to_slot >= 0.3, f"a floor point {to_slot:.3f} m from the slot"
    box_yaws = np.array([box_yaw(layout.get(o, "object_quat")) for o, _ in resets])
    if mode == "Retrieve":
        np.testing.assert_allclose(in_slot, slot + [0.0, 0.0, 0.0005], atol=1e-12)  # resting on its shelf
        np.testing.assert_allclose(box_yaws, yaw, atol=1e-9)
    else:
        np.testing.assert_allclose(in_slot, slot, atol=1e-12)
        assert_uniform_yaw(env_id, box_yaws)


# ----------------------------------------------------------------------------------------------
# 7. the IK's converged
# ----------------------------------------------------------------------------------------------
def fk_errors(T: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    """(position [m], rotation [rad]) error of the pose T (4, 4) against the target pose (4, 4)."""
    return float(np.linalg.norm(T[:3, 3] - target[:3, 3])), float(rotation_error(target[:3, :3], T[:3, :3]))


def assert_converged_is_true(res: ik.IKResult, T: np.ndarray, target: np.ndarray, tol: float, what: str) -> None:
    """A converged result's pose ``T`` (its FK, computed by the caller) is within ``tol`` of the target."""
    pos, rot = fk_errors(T, target)
    if res.converged:
        assert pos <= tol and rot <= tol, f"{what}: converged with errors {pos:.2e} m, {rot:.2e} rad"


def test_ik_converged_is_within_both_tolerances() -> None:
    """A seed right in position and wrong in wrist roll (joint 6 turns about the axis through the wrist
    centre and the tcp) is no solution; and every converged result of 100 random pose solves per
    solver is one, its errors recomputed here with the FK."""
    tol = 1e-6
    rng = np.random.default_rng(37)
    q = rng.uniform(C.ARM_LOWER, C.ARM_UPPER) * 0.8
    T = K.arm_fk(q)
    rolled = q + np.r_[0.0, 0.0, 0.0, 0.0, 0.0, 0.3]
    assert fk_errors(K.arm_fk(rolled), T)[0] < 1e-12  # right in position
    res = ik.arm_ik(T, rolled, init="q0", max_iters=0, tol_pos=tol, tol_rot=tol)  # the seed as the answer
    assert not res.converged and res.rot_error == pytest.approx(0.3)
    qg = np.r_[0.1, -0.2, q]
    Tg = K.fk(qg)
    rolled_g = qg + np.r_[np.zeros(7), 0.3]
    assert fk_errors(K.fk(rolled_g), Tg)[0] < 1e-12
    res = ik.gantry_ik(Tg, rolled_g, mode="local", max_iters=0, tol_pos=tol, tol_rot=tol)
    assert_converged_is_true(res, K.fk(res.q), Tg, tol, "gantry_ik from the rolled seed")
    converged = {"dls": 0, "report": 0, "gantry": 0}
    for i in range(100):
        q = rng.uniform(C.ARM_LOWER, C.ARM_UPPER)
        target = K.arm_fk(q)
        for method in ("dls", "report"):
            res = ik.arm_ik(target, q + rng.normal(0.0, 0.3, 6), method=method, tol_pos=tol, tol_rot=tol)
            assert_converged_is_true(res, K.arm_fk(res.q), target, tol, f"arm_ik {method} #{i}")
            converged[method] += res.converged
        qg = np.r_[rng.uniform(C.Q_LOWER[:2], C.Q_UPPER[:2]), q]
        target = K.fk(qg)
        res = ik.gantry_ik(target, tol_pos=tol, tol_rot=tol, restarts=1)
        assert_converged_is_true(res, K.fk(res.q), target, tol, f"gantry_ik #{i}")
        converged["gantry"] += res.converged
    assert min(converged.values()) >= 90, converged  # the check saw converged results (94 .. 100 of 100)


# ----------------------------------------------------------------------------------------------
# 8. train.compare's row of several seeds
# ----------------------------------------------------------------------------------------------
def seed_row(policy: str, rate: float, steps_median: float | None) -> dict[str, Any]:
    """A one-seed row as ``train.compare`` writes it (the numbers that matter here: success, steps)."""
    return {
        "policy": policy, "env_id": "GantryReach-v0", "control_type": "ee", "success_rate": rate,
        "ci95": [max(0.0, rate - 0.05), min(1.0, rate + 0.05)], "success_any_rate": rate,
        "steps_to_success_median": steps_median, "final_distance_mean": 0.1, "final_distance_median": 0.1,
        "tcp_path_length_mean": 1.0, "action_smoothness": 0.2, "train_env_steps": 1000, "teacher_env_steps": 0,
        "train_wall_s": 60.0,
    }  # fmt: skip


def test_compare_row_of_seeds_skips_a_seed_that_never_succeeded() -> None:
    rows = [seed_row("a_s0", 0.9, 40.0), seed_row("a_s1", 0.0, None), seed_row("a_s2", 0.7, 60.0)]
    row = _group_row("a", rows)
    assert row["steps_to_success_median"] == pytest.approx(50.0)  # the mean of the seeds that succeeded
    assert row["success_rate"] == pytest.approx(1.6 / 3)  # the one that never did still counts here
    none = _group_row("b", [seed_row("b_s0", 0.0, None), seed_row("b_s1", 0.0, None)])
    assert none["steps_to_success_median"] is None
