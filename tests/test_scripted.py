"""The scripted Jacobian-IK policies solve every env, in both control types.

Default suite: a seeded handful of episodes per id and control type, each a success at the end of
the episode, well inside the episode limit; a Dense id's expert episode is its sparse twin's step for
step. ``-m slow``: ``SLOW_EPISODES`` seeded episodes per sparse id and control type through
:func:`gantry_env.evaluation.evaluate_policy` on the vector env, against the bar of ``expert_runs``.
"""

from __future__ import annotations

from typing import NamedTuple

import gymnasium as gym
import numpy as np
import pytest
from expert_runs import DENSE_TWINS, FAMILY_SLOW_IDS, SLOW_EPISODES, SPARSE_CASES, check_result

import gantry_env
from gantry_env.envs.robot import ROBOT_OBS, control_types, gripper_yaw, tcp_rotation
from gantry_env.envs.tasks.pick_and_place import PickAndPlace, ScriptedPickAndPlace, box_yaw
from gantry_env.envs.tasks.reach import ScriptedReach
from gantry_env.policies import make_scripted_policy
from gantry_env.registration import control_types_of, sparse_twin

CASES = [(env_id, ct) for env_id in gantry_env.ENV_IDS for ct in control_types_of(env_id)]

SEEDS = range(6)  # per id and control type in the default suite


def _run_episode(env: gym.Env, policy, seed: int) -> tuple[bool, int | None, float, int]:
    """(success at the end, first successful step or None, final distance [m], steps)."""
    obs, _ = env.reset(seed=seed)
    first = None
    steps = 0
    while True:
        a = policy(obs)
        assert env.action_space.contains(a), f"action {a} outside {env.action_space}"
        obs, _, terminated, truncated, info = env.step(a)
        steps += 1
        if info["is_success"] and first is None:
            first = steps
        if terminated or truncated:
            return bool(info["is_success"]), first, float(info["distance"]), steps


@pytest.mark.parametrize(("env_id", "control_type"), CASES)
def test_scripted_policy_succeeds(env_id: str, control_type: str) -> None:
    env = gym.make(env_id, control_type=control_type)
    policy = make_scripted_policy(env)
    limit = env.spec.max_episode_steps
    threshold = env.unwrapped.task.distance_threshold
    try:
        for seed in SEEDS:
            success, first, distance, steps = _run_episode(env, policy, seed)
            assert steps == limit
            assert success, f"{env_id} {control_type} seed {seed}: final distance {distance:.4f} m"
            # every box of the goal within the threshold: the whole goal vector within sqrt(boxes) x it
            assert distance < threshold * np.sqrt(env.unwrapped.task.goal_size / 3)
            # a wide margin to the limit: the scripted policy is the baseline the limits were set by
            assert first is not None and first <= 0.75 * limit, f"seed {seed}: first success at step {first}"
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ["GantryReach-v0", "GantryPickAndPlace-v0"])
def test_make_scripted_policy_picks_the_task_and_control_type(env_id: str) -> None:
    for control_type, n in (("ee", 4), ("joints", 9)):
        env = gym.make(env_id, control_type=control_type)
        policy = make_scripted_policy(env)
        expected = ScriptedReach if "Reach" in env_id else ScriptedPickAndPlace
        assert type(policy) is expected
        assert policy.control_type == control_type
        obs, _ = env.reset(seed=0)
        assert policy(obs).shape == (n,)
        env.close()


def test_gates_are_checked_and_set() -> None:
    """``make_scripted_policy(env, **gates)``: the policy's own gates over its defaults; an unknown name
    or a bad value raises naming the valid gates, and a policy without gates takes none."""
    env = gym.make("GantryPickAndPlace-v1")
    default = make_scripted_policy(env)
    assert default.gate == dict(ScriptedPickAndPlace.gates) and set(default.gate) == {
        "xy_align", "yaw_align", "place_tolerance"}  # fmt: skip
    wide = make_scripted_policy(env, yaw_align=0.2)
    assert wide.gate == {**default.gate, "yaw_align": 0.2}
    with pytest.raises(ValueError, match=r"unknown gate\(s\) \['yaw'\].*valid: \['place_tolerance', 'xy_align'"):
        make_scripted_policy(env, yaw=0.2)
    for bad in (-0.1, float("nan"), float("inf"), True, "0.1"):
        with pytest.raises(ValueError, match="must be a non-negative number"):
            make_scripted_policy(env, xy_align=bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="valid: none"):
        make_scripted_policy(gym.make("GantryReach-v1"), yaw_align=0.2)


@pytest.mark.parametrize("control_type", control_types(1))
def test_v1_grasps_at_the_box_yaw(control_type: str) -> None:
    """v1: the gripper turns to the box (the nearest of its four quarter turns) before it closes."""
    env = gym.make("GantryPickAndPlace-v1", control_type=control_type)
    policy = make_scripted_policy(env)
    L = env.unwrapped.obs_layout
    for seed, yaw in ((0, 0.7), (1, -2.5), (2, 3.0)):
        obs, _ = env.reset(seed=seed, options={"object_yaw": yaw})
        assert box_yaw(L.get(obs["observation"], "object_quat")) == pytest.approx(yaw, abs=1e-9)
        for _ in range(env.spec.max_episode_steps):
            obs, _, _, _, info = env.step(policy(obs))
            if info["grasped"]:
                break
        assert info["grasped"], f"seed {seed}: never grasped"
        o = obs["observation"]
        turn = gripper_yaw(tcp_rotation(L, o)) - box_yaw(L.get(o, "object_quat"))
        assert abs(np.remainder(turn + np.pi / 4, np.pi / 2) - np.pi / 4) < 0.05, f"seed {seed}: {turn:.3f} rad"
    env.close()


def test_predict_matches_call_single_and_batched() -> None:
    env = gym.make("GantryPickAndPlace-v0")
    policy = make_scripted_policy(env)
    observations = []
    obs, _ = env.reset(seed=3)
    for _ in range(30):
        observations.append(obs)
        obs, *_ = env.step(policy(obs))
    env.close()
    single = np.stack([policy.predict(o, deterministic=True)[0] for o in observations])
    called = np.stack([policy(o) for o in observations])
    batch = {k: np.stack([o[k] for o in observations]) for k in observations[0]}
    batched, state = policy.predict(batch, deterministic=True)
    assert state is None
    np.testing.assert_array_equal(single, called)
    np.testing.assert_array_equal(batched, called)
    assert np.ptp(called, axis=0).max() > 0  # the policy did something over those 30 steps


def test_reach_policy_moves_the_tcp_towards_the_goal() -> None:
    env = gym.make("GantryReach-v0")
    policy = make_scripted_policy(env)
    obs, _ = env.reset(seed=11)
    d0 = np.linalg.norm(ROBOT_OBS.get(obs["observation"], "tcp_pos") - obs["desired_goal"])
    for _ in range(5):
        obs, *_ = env.step(policy(obs))
    d5 = np.linalg.norm(ROBOT_OBS.get(obs["observation"], "tcp_pos") - obs["desired_goal"])
    env.close()
    assert d0 > 0.1
    assert d5 < d0 - 0.05  # 5 steps of up to 40 mm each: most of that spent on closing in


# ----------------------------------------------------------------------------------------------
# Pick-and-place, step by step: what docs/scripted.md says it does
# (carry across, lower onto a floor goal and release, or hold the box at a goal in the air) and
# how precisely (final distance, median 0.9 mm over seeds 0-999).
# ----------------------------------------------------------------------------------------------
PNP_SEEDS = range(30)  # 16 floor goals and 14 in the air
BOX_HALF = 0.0225  # [m] a 45 mm box
FAR_FROM_GOAL = 0.1  # [m] horizontal box-to-goal distance beyond which the box is being carried across
CARRY_MIN_HEIGHT = 0.09  # [m] box centre: it travels at the controller's carry height (0.10 m), not low over the floor
FLOOR_MEDIAN_MAX = 0.0015  # [m] floor goals (released, so the box settles): 1.16 mm measured on these seeds
ALL_MEDIAN_MAX = 0.0012  # [m] all goals: 0.87 mm on these seeds; benchmarks/results/scripted: 0.9 mm over seeds 0-999


class PnpEpisode(NamedTuple):
    floor_goal: bool
    final_distance: float  # [m] info["distance"] at the end
    final_opening: float  # [m] distance between the pads at the end
    final_box: np.ndarray  # (3,) [m]
    final_box_rel_tcp: np.ndarray  # (3,) [m]
    final_box_speed: float  # [m/s, rad/s] largest component of the box's linear and angular velocity
    goal: np.ndarray  # (3,) [m]
    carry_max_height: float  # [m] highest box centre while between the pads and far from the goal
    first_success: int | None


def _pnp_episode(env: gym.Env, policy, seed: int) -> PnpEpisode:
    obs, _ = env.reset(seed=seed)
    layout = ROBOT_OBS + PickAndPlace.obs_fields  # the v0 pick-and-place observation's
    tcp, opening_i = layout["tcp_pos"], layout["gripper_opening"]
    box_i = layout["object_pos"]
    vel_i = slice(layout["object_linvel"].start, layout["object_angvel"].stop)  # linear and angular
    goal = obs["desired_goal"].copy()
    carry_max, first, step = 0.0, None, 0
    truncated = False
    while not truncated:
        obs, _, _, truncated, info = env.step(policy(obs))
        step += 1
        if info["is_success"] and first is None:
            first = step
        o = obs["observation"]
        box, rel = o[box_i], o[box_i] - o[tcp]
        between_pads = np.abs(rel).max() < 0.01 and o[opening_i][0] < 2 * BOX_HALF + 0.002
        if between_pads and np.linalg.norm(box[:2] - goal[:2]) > FAR_FROM_GOAL:
            carry_max = max(carry_max, float(box[2]))
    o = obs["observation"]
    return PnpEpisode(
        floor_goal=bool(goal[2] < BOX_HALF + 1e-9),
        final_distance=float(info["distance"]),
        final_opening=float(o[opening_i][0]),
        final_box=o[box_i].copy(),
        final_box_rel_tcp=o[box_i] - o[tcp],
        final_box_speed=float(np.abs(o[vel_i]).max()),
        goal=goal,
        carry_max_height=carry_max,
        first_success=first,
    )


@pytest.fixture(scope="module", params=control_types(0))
def pnp_episodes(request: pytest.FixtureRequest) -> list[PnpEpisode]:
    env = gym.make("GantryPickAndPlace-v0", control_type=request.param)
    policy = make_scripted_policy(env)
    try:
        return [_pnp_episode(env, policy, seed) for seed in PNP_SEEDS]
    finally:
        env.close()


def test_pick_and_place_seeds_cover_floor_and_air_goals(pnp_episodes: list[PnpEpisode]) -> None:
    n_floor = sum(e.floor_goal for e in pnp_episodes)
    assert 10 <= n_floor <= len(pnp_episodes) - 10, f"{n_floor} floor goals of {len(pnp_episodes)}"


def test_box_on_a_floor_goal_is_released(pnp_episodes: list[PnpEpisode]) -> None:
    """Floor goal: at the end the gripper is open, the box rests on the floor at the goal, still."""
    for i, e in enumerate(e for e in pnp_episodes if e.floor_goal):
        where = f"floor goal #{i} {np.round(e.goal, 3)}"
        assert e.final_opening > 2 * BOX_HALF + 0.02, f"{where}: pads {e.final_opening * 1e3:.1f} mm apart"
        assert np.linalg.norm(e.final_box_rel_tcp) > 0.03, f"{where}: box still at the tcp"
        assert abs(e.final_box[2] - BOX_HALF) < 5e-4, f"{where}: box centre at {e.final_box[2]:.4f} m"
        assert e.final_box_speed < 1e-3, f"{where}: box still moving ({e.final_box_speed:.2e})"
        assert np.linalg.norm(e.final_box[:2] - e.goal[:2]) < 0.005, f"{where}: box left {e.final_box[:2]}"


def test_box_at_a_goal_in_the_air_is_held_there(pnp_episodes: list[PnpEpisode]) -> None:
    for i, e in enumerate(e for e in pnp_episodes if not e.floor_goal):
        where = f"air goal #{i} {np.round(e.goal, 3)}"
        assert e.final_opening < 2 * BOX_HALF + 0.002, f"{where}: pads {e.final_opening * 1e3:.1f} mm apart"
        assert np.abs(e.final_box_rel_tcp).max() < 0.01, f"{where}: box {e.final_box_rel_tcp} from the tcp"
        assert e.final_box_speed < 1e-3, f"{where}: box moving ({e.final_box_speed:.2e})"
        assert e.final_distance < 0.001, f"{where}: {e.final_distance * 1e3:.2f} mm from the goal"


def test_placement_precision(pnp_episodes: list[PnpEpisode]) -> None:
    """benchmarks/results/scripted: final distance, median 0.9 mm (pick-and-place, seeds 0-999)."""
    floor = np.median([e.final_distance for e in pnp_episodes if e.floor_goal])
    every = np.median([e.final_distance for e in pnp_episodes])
    assert floor < FLOOR_MEDIAN_MAX, f"floor goals: median final distance {floor * 1e3:.2f} mm"
    assert every < ALL_MEDIAN_MAX, f"all goals: median final distance {every * 1e3:.2f} mm"
    # benchmarks/results/scripted: steps to success at most 114 over seeds 0-999 (these seeds among them)
    steps = [e.first_success for e in pnp_episodes]
    assert all(n is not None and n <= 114 for n in steps), f"steps to success: {steps}"


def test_box_is_carried_at_the_carry_height(pnp_episodes: list[PnpEpisode]) -> None:
    """Between pick and goal the box travels high (it clears whatever lies on the floor)."""
    for i, e in enumerate(pnp_episodes):
        assert e.carry_max_height >= CARRY_MIN_HEIGHT, (
            f"episode #{i} (goal {np.round(e.goal, 3)}): carried at most {e.carry_max_height:.3f} m high"
        )


DENSE_CASES = [(i, ct) for i in DENSE_TWINS for ct in control_types_of(i)]


def test_every_dense_id_has_a_sparse_twin() -> None:
    """``sparse_twin``: each Dense id's twin is the sparse id of its task and version; a sparse id has none."""
    for i in gantry_env.ENV_IDS:
        twin = sparse_twin(i)
        if "Dense" in i:
            assert twin == i.replace("Dense", ""), i
        else:
            assert twin is None, i


@pytest.mark.parametrize(("env_id", "control_type"), DENSE_CASES)
def test_dense_id_runs_its_sparse_twins_episode(env_id: str, control_type: str) -> None:
    """What lets the slow runs skip the Dense ids: the expert's episode is the same, only the reward differs."""
    envs = [gym.make(i, control_type=control_type) for i in (env_id, DENSE_TWINS[env_id])]
    policy = make_scripted_policy(envs[0])
    obs = [e.reset(seed=7)[0] for e in envs]
    rewards: list[set[float]] = [set(), set()]
    for _ in range(envs[0].spec.max_episode_steps):  # type: ignore[union-attr]
        a = policy(obs[0])
        steps = [e.step(a) for e in envs]
        obs = [s[0] for s in steps]
        for k in obs[0]:
            np.testing.assert_array_equal(obs[0][k], obs[1][k])
        assert steps[0][4]["is_success"] == steps[1][4]["is_success"]
        for k in range(2):
            rewards[k].add(float(steps[k][1]))
    assert steps[0][4]["is_success"], env_id  # the twins' episode is a whole one, to its success
    assert rewards[1] <= {-1.0, 0.0} and len(rewards[0]) > 10  # the sparse twin's reward, and a dense one


@pytest.mark.slow
@pytest.mark.parametrize(("env_id", "control_type"), [c for c in SPARSE_CASES if c[0] not in FAMILY_SLOW_IDS])
def test_scripted_policy_slow_episodes(env_id: str, control_type: str) -> None:
    from gantry_env.evaluation import evaluate_policy

    r = evaluate_policy(env_id, "scripted", episodes=SLOW_EPISODES, seed=0, control_type=control_type,
                        num_envs=8, num_threads=1)  # fmt: skip
    s = r.steps_to_success
    print(
        f"\n{env_id} {control_type}: success {r.success_rate:.4f} "
        f"(95% CI {r.success_rate_ci95[0]:.4f}-{r.success_rate_ci95[1]:.4f}), any {r.success_any_rate:.4f}, "
        f"steps to success median {s['median']} p95 {s['p95']} max {s['max']} of {r.max_episode_steps}, "
        f"{r.wall_time_s:.0f} s"
    )
    check_result(f"{env_id} {control_type}", r)
