"""gantry_env.evaluation, train.sb3io and ``python -m train.evaluate``: values, outputs, bad input.

The numbers are checked against independent sources: the env stepped by hand, closed forms of the
Wilson interval, a policy that never moves. Two end-to-end runs go through a subprocess (a
scripted run with JSON, Markdown and video; an unknown env id); the rest call the library or
``train.evaluate.main`` in-process. The SB3 models are tiny (a few steps, no gradient update): only
their files and spaces matter here.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from gantry_env import evaluation as ev
from gantry_env.envs.robot import ROBOT_OBS
from gantry_env.errors import GantryValueError
from gantry_env.fileio import FILE_MODE, write_atomic
from gantry_env.model.constants import CAMERA_FOLLOW, CAMERA_OVERVIEW
from gantry_env.policies import make_scripted_policy
from train import evaluate as cli
from train import sb3io

REPO = Path(__file__).resolve().parents[1]
REACH = "GantryReach-v0"
PNP = "GantryPickAndPlace-v0"

RESULT_KEYS = {
    "env_id",
    "control_type",
    "policy",
    "episodes",
    "seed",
    "max_episode_steps",
    "success_rate",
    "success_rate_ci95",
    "success_any_rate",
    "success_any_rate_ci95",
    "steps_to_success",
    "steps_to_success_distribution",
    "final_distance",
    "tcp_path_length",
    "action_abs_mean",
    "action_smoothness",
    "return_mean",
    "wall_time_s",
    "steps_per_s",
    "video",
    "env_kwargs",
    "episode_results",
    "grasps",
}


# --------------------------------------------------------------------------------------------------
# fixtures: tiny SB3 models
# --------------------------------------------------------------------------------------------------
def _save_model(algo: str, env_id: str, control_type: str, path: Path, sidecar: bool) -> Path:
    cls = sb3io.algo_class(algo)
    env = gym.make(env_id, control_type=control_type)
    if algo == "ppo":
        kw = {"n_steps": 8, "batch_size": 8, "n_epochs": 1}
    else:
        kw = {"learning_starts": 1000, "buffer_size": 100}  # no gradient step in 8 steps
    if algo == "sac":  # as training saves its checkpoints: HER, which SB3 cannot load without an env
        from stable_baselines3 import HerReplayBuffer

        kw["replay_buffer_class"] = HerReplayBuffer
    model = cls("MultiInputPolicy", env, seed=0, device="cpu", policy_kwargs={"net_arch": [8]}, **kw)
    model.learn(8)
    model.save(path)
    env.close()
    if sidecar:
        side = {"algo": algo, "env_id": env_id, "control_type": control_type}
        side["env_kwargs"] = {"control_type": control_type, "distance_threshold": 0.5}
        path.with_suffix(".json").write_text(json.dumps(side))
    return path


@pytest.fixture(scope="module")
def models(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("models")
    return {
        # SAC + HER on reach with joint control, sidecar beside it
        "sac_joints": _save_model("sac", REACH, "joints", d / "sac_joints.zip", sidecar=True),
        # PPO on reach with joint control, no sidecar: evaluated as ee by default -> spaces mismatch
        "ppo_joints": _save_model("ppo", REACH, "joints", d / "ppo_joints.zip", sidecar=False),
        # TQC on reach, ee: the other family (sb3_contrib)
        "tqc_ee": _save_model("tqc", REACH, "ee", d / "tqc_ee.zip", sidecar=False),
    }


# --------------------------------------------------------------------------------------------------
# statistics
# --------------------------------------------------------------------------------------------------
def test_wilson_interval_known_values_and_bounds() -> None:
    # 5/10: the textbook Wilson interval 0.2366..0.7634
    lo, hi = ev.wilson_interval(5, 10)
    assert lo == pytest.approx(0.23659, abs=1e-4) and hi == pytest.approx(0.76341, abs=1e-4)
    # 995/1000 (the scripted policies' bar): 0.9884..0.9979
    lo, hi = ev.wilson_interval(995, 1000)
    assert lo == pytest.approx(0.98838, abs=1e-4) and hi == pytest.approx(0.99786, abs=1e-4)
    assert ev.wilson_interval(0, 20)[0] == 0.0 and ev.wilson_interval(20, 20)[1] == 1.0
    assert ev.wilson_interval(20, 20)[0] < 1.0  # never a zero-width interval at the edge
    for k in range(11):
        lo, hi = ev.wilson_interval(k, 10)
        assert 0.0 <= lo <= k / 10 <= hi <= 1.0
    with pytest.raises(GantryValueError):
        ev.wilson_interval(3, 2)


@pytest.mark.parametrize("n", [1, 4, 10, 200])
def test_wilson_interval_closed_forms_at_the_edges(n: int) -> None:
    # k = 0: (0, z^2 / (n + z^2)); k = n: (n / (n + z^2), 1); k = n / 2: symmetric about 1/2
    z2 = ev.Z95**2
    assert ev.wilson_interval(0, n) == (0.0, pytest.approx(z2 / (n + z2), abs=1e-12))
    assert ev.wilson_interval(n, n) == (pytest.approx(n / (n + z2), abs=1e-12), 1.0)
    if n % 2 == 0:
        lo, hi = ev.wilson_interval(n // 2, n)
        assert lo + hi == pytest.approx(1.0, abs=1e-12)
        # half width z * sqrt(n / 4 + z^2 / 4) / (n + z^2), the Wilson formula at p = 1/2
        assert (hi - lo) / 2 == pytest.approx(ev.Z95 * np.sqrt(n / 4 + z2 / 4) / (n + z2), abs=1e-12)
    assert ev.wilson_interval(0, 10)[1] == pytest.approx(0.27753, abs=1e-5)  # the tabulated 0/10 upper bound


def test_steps_distribution() -> None:
    d = ev.steps_distribution([10, 20, 30, 95], limit=100, n_episodes=5)
    assert d["limit"] == 100
    assert sum(d["histogram"]["counts"]) == 4
    assert d["histogram"]["edges"][0] == 0 and d["histogram"]["edges"][-1] == 100
    assert d["histogram"]["counts"][1] == 1 and d["histogram"]["counts"][9] == 1  # 10 -> [10, 20), 95 -> last
    assert d["percentiles"]["p100"] == 95 and d["percentiles"]["p50"] == 25
    assert d["percentiles_fraction_of_limit"]["p100"] == pytest.approx(0.95)
    assert d["within_fraction_of_limit"] == {"25%": 0.4, "50%": 0.6, "75%": 0.6, "100%": 0.8}
    empty = ev.steps_distribution([], limit=100, n_episodes=3)
    assert empty["percentiles"]["p50"] is None and sum(empty["histogram"]["counts"]) == 0


# --------------------------------------------------------------------------------------------------
# the library
# --------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def scripted_reach() -> ev.EvalResult:
    return ev.evaluate_policy(REACH, "scripted", episodes=4, seed=7)


def test_result_is_consistent(scripted_reach: ev.EvalResult) -> None:
    r = scripted_reach
    d = r.to_dict()
    assert set(d) == RESULT_KEYS
    json.dumps(d, allow_nan=False)  # strict JSON
    eps = r.episode_results
    assert [e.seed for e in eps] == [7, 8, 9, 10]
    assert all(e.steps == r.max_episode_steps == 100 for e in eps)
    assert r.success_rate == np.mean([e.success_end for e in eps]) == 1.0
    lo, hi = r.success_rate_ci95
    assert lo <= r.success_rate <= hi
    assert (lo, hi) == ev.wilson_interval(4, 4)
    steps = [e.steps_to_success for e in eps]
    assert r.steps_to_success["mean"] == pytest.approx(np.mean(steps))
    assert r.steps_to_success["median"] == pytest.approx(np.median(steps))
    assert r.steps_to_success["max"] == max(steps) <= r.steps_to_success_distribution["percentiles"]["p100"]
    assert sum(r.steps_to_success_distribution["histogram"]["counts"]) == 4
    assert r.final_distance["max"] < 0.05
    assert r.action_abs_mean == pytest.approx(np.mean([e.action_abs_mean for e in eps]))
    assert 0 < r.action_smoothness < 2 and 0 < r.action_abs_mean <= 1
    assert r.return_mean == pytest.approx(np.mean([e.episode_return for e in eps]))
    assert r.return_mean == pytest.approx(-np.mean(steps) + 1)  # sparse: -1 per step before success
    assert r.wall_time_s > 0 and r.video is None


def test_path_length_is_at_least_the_straight_line(scripted_reach: ev.EvalResult) -> None:
    import gymnasium as gym

    env = gym.make(REACH)
    for e in scripted_reach.episode_results:
        obs, _ = env.reset(seed=e.seed)
        straight = np.linalg.norm(obs["desired_goal"] - ROBOT_OBS.get(obs["observation"], "tcp_pos"))
        assert straight - e.final_distance - 1e-9 <= e.tcp_path_length < 3 * straight + 0.1
    env.close()


class LeaveAfterSuccess:
    """Reach: the scripted policy until the tcp is 2 cm from the goal, then full speed along x away
    from it, in the episodes (counted by ``reset``) that ``leave`` picks: success at some step, not
    at the end."""

    def __init__(self, env_id: str, leave: Callable[[int], bool] = lambda episode: True) -> None:
        env = gym.make(env_id)
        self.scripted = make_scripted_policy(env)
        env.close()
        self.leave, self.episode, self.leaving = leave, -1, False

    def reset(self) -> None:
        self.episode, self.leaving = self.episode + 1, False

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        goal = obs["desired_goal"]
        if self.leave(self.episode) and np.linalg.norm(obs["achieved_goal"] - goal) < 0.02:  # [m]
            self.leaving = True
        if not self.leaving:
            return np.asarray(self.scripted(obs))
        return np.array([-1.0 if goal[0] > 0 else 1.0, 0.0, 0.0, 0.0])  # (4,) ee: dx, dy, dz, grip


def _by_hand(env_id: str, seed: int, policy: Any, limit: int) -> dict[str, float | int | None]:
    """One episode stepped here, without the evaluation code: what evaluate_policy must report."""
    env = gym.make(env_id, max_episode_steps=limit)
    if hasattr(policy, "reset"):
        policy.reset()
    obs, _ = env.reset(seed=seed)
    first, ret, info = None, 0.0, {}
    for t in range(1, limit + 1):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        ret += float(reward)
        if info["is_success"] and first is None:
            first = t
        if terminated or truncated:
            break
    env.close()
    return {"steps": t, "first": first, "end": bool(info["is_success"]), "distance": info["distance"], "return": ret}


@pytest.mark.parametrize(("env_id", "seed0"), [(REACH, 7), (PNP, 3)])
def test_scripted_matches_the_env_stepped_by_hand(env_id: str, seed0: int, scripted_reach: ev.EvalResult) -> None:
    env = gym.make(env_id)
    policy = make_scripted_policy(env)
    limit = int(env.spec.max_episode_steps)  # type: ignore[union-attr]
    env.close()
    r = scripted_reach if env_id == REACH else ev.evaluate_policy(env_id, "scripted", episodes=2, seed=seed0)
    assert r.success_rate == 1.0 and r.success_any_rate == 1.0
    for e in r.episode_results:
        hand = _by_hand(env_id, e.seed, policy, limit)
        assert hand["end"] and hand["first"] is not None
        assert (e.steps, e.steps_to_success, e.success_end) == (hand["steps"], hand["first"], True)
        assert e.final_distance == hand["distance"] and e.episode_return == pytest.approx(hand["return"], abs=1e-9)
    firsts = [_by_hand(env_id, e.seed, policy, limit)["first"] for e in r.episode_results]
    assert r.steps_to_success["median"] == np.median(firsts) and r.steps_to_success["max"] == max(firsts)  # type: ignore[type-var]


def test_success_at_the_end_is_the_last_step() -> None:
    r = ev.evaluate_policy(REACH, LeaveAfterSuccess(REACH), episodes=2, seed=0)
    assert r.success_rate == 0.0 and r.success_any_rate == 1.0  # reached, then left
    assert r.success_rate_ci95 == ev.wilson_interval(0, 2) and r.success_any_rate_ci95 == ev.wilson_interval(2, 2)
    for e in r.episode_results:
        hand = _by_hand(REACH, e.seed, LeaveAfterSuccess(REACH), r.max_episode_steps)
        assert (e.success_end, e.success_any, e.steps_to_success) == (False, True, hand["first"])
        assert not hand["end"] and e.final_distance == hand["distance"] > 0.05  # [m] beyond the threshold


def test_a_policy_that_never_moves_never_places_the_box() -> None:
    env = gym.make(PNP)
    start = []
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        start.append(np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"]))  # [m] box to goal at reset
    limit = int(env.spec.max_episode_steps)  # type: ignore[union-attr]
    n_act = env.action_space.shape[0]  # type: ignore[index]
    env.close()
    r = ev.evaluate_policy(PNP, lambda obs: np.zeros(n_act), episodes=2, seed=0)
    assert r.success_rate == 0.0 and r.success_any_rate == 0.0 and r.steps_to_success["n"] == 0
    assert r.success_rate_ci95 == ev.wilson_interval(0, 2)
    assert r.return_mean == -limit  # sparse: -1 on every step
    # the box stays where it was put: the final distance is the distance at reset
    for e, d0 in zip(r.episode_results, start, strict=True):
        assert e.steps == limit and e.final_distance == pytest.approx(d0, abs=2e-3)


def test_grasps_are_counted() -> None:
    """Grasps per episode: the pick-and-place expert grasps once, a policy that never moves never; reach
    reports no grasp."""
    scripted = ev.evaluate_policy(PNP, "scripted", episodes=2, seed=0)
    assert [e.grasps for e in scripted.episode_results] == [1, 1]
    assert scripted.grasps == {
        "mean": 1.0,
        "never": 0.0,
        "histogram": {"0": 0, "1": 2, "2": 0, "3": 0, "4": 0, "5+": 0},
    }
    n_act = gym.make(PNP).action_space.shape[0]  # type: ignore[index]
    still = ev.evaluate_policy(PNP, lambda obs: np.zeros(n_act), episodes=1, seed=0, max_episode_steps=5)
    assert still.episode_results[0].grasps == 0 and still.grasps is not None and still.grasps["never"] == 1.0
    assert "| grasps per episode: mean / share with none | 0.00 / 1.000 |" in still.to_markdown()
    reach = ev.evaluate_policy(REACH, "scripted", episodes=1, seed=0, max_episode_steps=5)
    assert reach.episode_results[0].grasps is None and reach.grasps is None and "grasps" not in reach.to_markdown()


def _markdown_numbers(md: str) -> dict[str, list[float]]:
    """``| metric | value |`` rows of the Markdown: metric -> the numbers in its value cell."""
    rows = {}
    for line in md.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        if len(cells) == 2 and not line.startswith("|---"):
            value = cells[1].split("(of")[0].replace("95% CI", "")  # no limit, no "95"
            value = re.sub(r"(?<=\d)-(?=\d)", " ", value)  # "0.300-0.900": two numbers, not a negative one
            rows[cells[0]] = [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?", value)]
    return rows


def test_json_and_markdown_carry_the_same_numbers(tmp_path: Path) -> None:
    # 20 steps on reach, leaving the goal in every other episode: success at the end 1/6 .. 3/6,
    # at some step more; every number differs from the others
    policy = LeaveAfterSuccess(REACH, leave=lambda episode: episode % 2 == 1)
    r = ev.evaluate_policy(REACH, policy, episodes=6, seed=0, max_episode_steps=20)
    assert 0 < r.success_rate < r.success_any_rate < 1
    json_path, md_path = ev.write_results(r, tmp_path / "r.json")
    d = json.loads(json_path.read_text())
    md = md_path.read_text() if md_path else ""
    rows = _markdown_numbers(md)
    assert rows["success at the end"] == pytest.approx([d["success_rate"], *d["success_rate_ci95"]], abs=5e-4)
    assert rows["success at any step"] == pytest.approx([d["success_any_rate"], *d["success_any_rate_ci95"]], abs=5e-4)
    s = d["steps_to_success"]
    assert rows["steps to success: mean / median / p95"] == pytest.approx([s["mean"], s["median"], s["p95"]], abs=0.05)
    f = d["final_distance"]
    assert rows["final distance [m]: mean / median / p95"] == pytest.approx(
        [f["mean"], f["median"], f["p95"]], abs=5e-5
    )
    t = d["tcp_path_length"]
    assert rows["tcp path length [m]: mean / median"] == pytest.approx([t["mean"], t["median"]], abs=5e-4)
    assert rows["mean \\|action\\|"] == pytest.approx([d["action_abs_mean"]], abs=5e-4)
    assert rows["mean return"] == pytest.approx([d["return_mean"]], abs=5e-3)
    pct = d["steps_to_success_distribution"]["percentiles"]
    assert f"| steps | {' | '.join(f'{v:.0f}' for v in pct.values())} |" in md
    assert rows["action smoothness (mean \\|a_t - a_t-1\\|)"] == pytest.approx([d["action_smoothness"]], abs=5e-4)
    hist = d["steps_to_success_distribution"]["histogram"]["counts"]
    assert f"| episodes | {' | '.join(str(c) for c in hist)} |" in md
    # and both agree with the episodes themselves
    eps = d["episode_results"]
    assert d["success_rate"] == np.mean([e["success_end"] for e in eps])
    assert s["mean"] == pytest.approx(np.mean([e["steps_to_success"] for e in eps if e["steps_to_success"]]))


def test_markdown(scripted_reach: ev.EvalResult) -> None:
    md = scripted_reach.to_markdown()
    assert md.startswith(f"### {REACH} (ee)")
    assert "| success at the end | 1.000 (95% CI" in md
    assert "| episodes | " in md and "| fraction of the limit |" in md


def test_callables_and_predict_objects_and_seeds() -> None:
    import gymnasium as gym

    from gantry_env.policies import make_scripted_policy

    env = gym.make(PNP)
    scripted = make_scripted_policy(env)
    env.close()
    by_predict = ev.evaluate_policy(PNP, scripted, episodes=2, seed=3, max_episode_steps=40)
    by_call = ev.evaluate_policy(PNP, lambda obs: scripted(obs), episodes=2, seed=3, max_episode_steps=40)
    assert by_predict.max_episode_steps == 40
    a, b = by_predict.to_dict()["episode_results"], by_call.to_dict()["episode_results"]
    assert a == b
    # episode i is reset(seed=S + i): starting one seed later gives the second episode again
    shifted = ev.evaluate_policy(PNP, scripted, episodes=1, seed=4, max_episode_steps=40)
    assert shifted.to_dict()["episode_results"][0] == a[1]


def test_constant_actions_give_exact_action_statistics() -> None:
    zero = ev.evaluate_policy(REACH, lambda obs: np.zeros(4), episodes=2, seed=0, max_episode_steps=20)
    assert zero.action_abs_mean == 0.0 and zero.action_smoothness == 0.0
    assert zero.success_rate == 0.0 and zero.steps_to_success["n"] == 0 and zero.steps_to_success["mean"] is None
    assert zero.to_dict()["steps_to_success"]["median"] is None
    assert zero.tcp_path_length["max"] < 0.01  # holding still: the servo targets do not move
    const = ev.evaluate_policy(
        REACH, lambda obs: np.array([1.0, 0.0, 0.0, 1.0]), episodes=1, seed=0, max_episode_steps=10
    )
    assert const.action_abs_mean == pytest.approx(0.5) and const.action_smoothness == 0.0
    assert const.tcp_path_length["mean"] > 0.2  # ~40 mm per step in x
    # actions beyond the box are clipped before the statistics, as the env clips them
    big = ev.evaluate_policy(REACH, lambda obs: np.full(4, 5.0), episodes=1, seed=0, max_episode_steps=3)
    assert big.action_abs_mean == pytest.approx(1.0)


def test_library_rejects_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(GantryValueError, match="unknown env id"):
        ev.evaluate_policy("CartPole-v1", "scripted", episodes=1)
    with pytest.raises(GantryValueError, match="control_type"):
        ev.evaluate_policy(REACH, "scripted", episodes=1, control_type="torque")
    with pytest.raises(GantryValueError, match="episodes"):
        ev.evaluate_policy(REACH, "scripted", episodes=0)
    with pytest.raises(GantryValueError, match="policy must be"):
        ev.evaluate_policy(REACH, 42, episodes=1)
    with pytest.raises(GantryValueError, match="contradicts"):
        ev.evaluate_policy(REACH, "scripted", episodes=1, control_type="ee", env_kwargs={"control_type": "joints"})
    # model files are train.sb3io's business: the library says so instead of loading them
    for path in (tmp_path / "policy.zip", str(tmp_path / "policy.zip")):
        with pytest.raises(GantryValueError, match="load_sb3_model"):
            ev.evaluate_policy(REACH, path, episodes=1)
    with pytest.raises(GantryValueError, match="unknown camera 'top'; the model's cameras: "):
        ev.evaluate_policy(REACH, "scripted", episodes=1, video=tmp_path / "v.gif", video_camera="top")
    assert not list(tmp_path.iterdir())


def test_write_results_leaves_no_temp_files(tmp_path: Path) -> None:
    out = tmp_path / "sub" / "r.json"
    write_atomic(out, "{}")
    write_atomic(out, '{"a": 1}')
    assert json.loads(out.read_text()) == {"a": 1}
    assert sorted(p.name for p in out.parent.iterdir()) == ["r.json"]
    assert (out.stat().st_mode & 0o777) == FILE_MODE


# --------------------------------------------------------------------------------------------------
# video cameras
# --------------------------------------------------------------------------------------------------
VIDEO_SIZE, VIDEO_SEED = (64, 48), 5  # [px] (width, height); the first episode's seed


@pytest.fixture(scope="module")
def reset_frames() -> dict[str, np.ndarray]:
    """PNP after reset(seed=VIDEO_SEED) seen from each camera, rendered with MuJoCo's own renderer (on the
    model of an env of the video's frame size: its shadows and reflections are sized to the frame)."""
    import mujoco

    env = gym.make(PNP, width=VIDEO_SIZE[0], height=VIDEO_SIZE[1])
    env.reset(seed=VIDEO_SEED)
    u = env.unwrapped
    frames = {}
    with mujoco.Renderer(u.model, VIDEO_SIZE[1], VIDEO_SIZE[0]) as renderer:  # type: ignore[attr-defined]
        for camera in (CAMERA_FOLLOW, CAMERA_OVERVIEW):
            renderer.update_scene(u.data, camera=camera)  # type: ignore[attr-defined]
            frames[camera] = np.asarray(renderer.render(), dtype=np.float64)  # (H, W, 3)
    env.close()
    assert np.abs(frames[CAMERA_FOLLOW] - frames[CAMERA_OVERVIEW]).mean() > 20  # two different pictures
    return frames


def assert_seen_from(video: str | Path, camera: str, reset_frames: dict[str, np.ndarray]) -> None:
    """The video's first frame is ``camera``'s picture (up to the codec's losses), not another camera's."""
    import imageio.v2 as imageio

    first = np.asarray(imageio.mimread(video)[0][..., :3], dtype=np.float64)
    assert first.shape == reset_frames[camera].shape

    def blocks(img: np.ndarray) -> np.ndarray:  # 4 x 4 pixel means: the codec's losses are finer than that
        h, w = img.shape[0] // 4 * 4, img.shape[1] // 4 * 4
        return img[:h, :w].reshape(h // 4, 4, w // 4, 4, 3).mean(axis=(1, 3))

    err = {c: float(np.abs(blocks(first) - blocks(f)).mean()) for c, f in reset_frames.items()}  # of 255
    assert all(err[camera] < 0.3 * e for c, e in err.items() if c != camera), (camera, err)


def test_video_is_seen_from_the_follow_camera_by_default(tmp_path: Path, reset_frames: dict[str, np.ndarray]) -> None:
    env = gym.make(PNP)
    assert {CAMERA_FOLLOW, CAMERA_OVERVIEW} <= set(ev.camera_names(env))
    env.close()
    r = ev.evaluate_policy(PNP, "scripted", episodes=1, seed=VIDEO_SEED, max_episode_steps=1,
                           video=tmp_path / "v.mp4", video_size=VIDEO_SIZE)  # fmt: skip
    assert r.video is not None
    assert_seen_from(r.video, CAMERA_FOLLOW, reset_frames)
    # --camera overview: test_cli_end_to_end_json_markdown_video


# --------------------------------------------------------------------------------------------------
# SB3 models
# --------------------------------------------------------------------------------------------------
def test_detect_algorithm_from_real_zips(models: dict[str, Path]) -> None:
    assert sb3io.detect_algorithm(sb3io.read_sb3_data(models["sac_joints"])) == "sac"
    assert sb3io.detect_algorithm(sb3io.read_sb3_data(models["ppo_joints"])) == "ppo"
    assert sb3io.detect_algorithm(sb3io.read_sb3_data(models["tqc_ee"])) == "tqc"
    assert sb3io.detect_algorithm({"policy_class": {"__module__": "somewhere.else"}}) is None
    assert sb3io.detect_algorithm({"policy_class": {"__module__": "stable_baselines3.td3.policies"}}) == "td3"
    # A2C shares PPO's policy class and saves no clip_range
    assert sb3io.detect_algorithm({"policy_class": {"__module__": "stable_baselines3.common.policies"}}) is None


def test_load_sb3_model(models: dict[str, Path], tmp_path: Path) -> None:
    model, algo = sb3io.load_sb3_model(models["tqc_ee"])
    assert algo == "tqc" and type(model).__name__ == "TQC"
    model, algo = sb3io.load_sb3_model(str(models["sac_joints"])[: -len(".zip")])  # SB3 style: no suffix
    assert algo == "sac" and type(model) is sb3io.algo_class("sac")
    with pytest.raises(GantryValueError, match="holds a PPO model, not SAC"):
        sb3io.load_sb3_model(models["ppo_joints"], algo="sac")
    with pytest.raises(GantryValueError, match="unknown algorithm 'dreamer'; valid: ppo, sac, tqc"):
        sb3io.load_sb3_model(models["ppo_joints"], algo="dreamer")
    td3 = tmp_path / "td3.zip"
    with zipfile.ZipFile(td3, "w") as z:
        z.writestr("data", json.dumps({"policy_class": {"__module__": "stable_baselines3.td3.policies"}}))
    with pytest.raises(GantryValueError, match="holds a TD3 model; supported: ppo, sac, tqc"):
        sb3io.load_sb3_model(td3, algo="sac")
    unknown = tmp_path / "unknown.zip"
    with zipfile.ZipFile(unknown, "w") as z:
        z.writestr("data", json.dumps({"policy_class": {"__module__": "my.policies"}}))
    with pytest.raises(GantryValueError, match="cannot tell the algorithm"):
        sb3io.load_sb3_model(unknown)
    # a loaded model evaluates as any predict() object
    r = ev.evaluate_policy(REACH, model, episodes=1, seed=0, control_type="joints", max_episode_steps=3)
    assert r.policy == "SAC" and r.episode_results[0].steps == 3


def test_cli_evaluates_a_model_with_its_sidecar(models: dict[str, Path], tmp_path: Path, capsys) -> None:
    out = tmp_path / "sac.json"
    # no --env, no --control-type: both from sac_joints.json
    rc = cli.main(["--policy", str(models["sac_joints"]), "--episodes", "2", "--max-steps", "5", "--out", str(out)])
    assert rc == 0
    d = json.loads(out.read_text())
    assert d["env_id"] == REACH and d["control_type"] == "joints" and d["policy"].endswith("(sac)")
    assert d["episodes"] == 2 and len(d["episode_results"]) == 2
    assert out.with_suffix(".md").read_text() == capsys.readouterr().out
    assert d["env_kwargs"] == {"distance_threshold": 0.5}  # the sidecar's, control_type apart


# --------------------------------------------------------------------------------------------------
# the CLI: end to end and errors
# --------------------------------------------------------------------------------------------------
def _run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    return subprocess.run(
        [sys.executable, "-m", "train.evaluate", *args],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_cli_end_to_end_json_markdown_video(tmp_path: Path, reset_frames: dict[str, np.ndarray]) -> None:
    out, video = tmp_path / "res" / "scripted.json", tmp_path / "first.mp4"
    p = _run_cli(
        "--env", PNP, "--policy", "scripted", "--episodes", "3", "--seed", str(VIDEO_SEED), "--control-type", "joints",
        "--max-steps", "6", "--video", str(video), "--video-size", "x".join(map(str, VIDEO_SIZE)), "--out", str(out),
        "--camera", CAMERA_OVERVIEW,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    d = json.loads(out.read_text())
    assert set(d) == RESULT_KEYS
    assert (d["env_id"], d["control_type"], d["policy"], d["episodes"], d["seed"]) == (
        PNP,
        "joints",
        "scripted",
        3,
        5,
    )
    assert d["max_episode_steps"] == 6 and [e["seed"] for e in d["episode_results"]] == [5, 6, 7]
    assert d["success_rate"] == 0.0  # 6 steps cannot carry a box 0.5 m
    md = out.with_suffix(".md").read_text()
    assert md == p.stdout and "| success at the end | 0.000" in md
    written = Path(d["video"])
    assert written.parent == tmp_path and written.stem == "first" and written.suffix in (".mp4", ".gif")
    assert written.stat().st_size > 1000
    if written.suffix == ".gif":  # no ffmpeg: the GIF holds the reset frame and every step
        import imageio.v2 as imageio

        frames = imageio.mimread(written)
        assert len(frames) == 7 and frames[0].shape[:2] == (48, 64)
    assert_seen_from(written, CAMERA_OVERVIEW, reset_frames)
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == sorted(
        ["scripted.json", "scripted.md", written.name]
    )


def test_cli_unknown_env_id_subprocess(tmp_path: Path) -> None:
    out = tmp_path / "x.json"
    p = _run_cli("--env", "GantryFly-v0", "--policy", "scripted", "--episodes", "1", "--out", str(out))
    assert p.returncode != 0
    assert p.stderr.strip().count("\n") == 0 and "unknown env id 'GantryFly-v0'" in p.stderr
    assert not out.exists() and not list(tmp_path.iterdir())


def _corrupt_zips(d: Path) -> dict[str, Path]:
    garbage = d / "garbage.zip"
    garbage.write_bytes(b"this is not a zip file\n" * 10)
    no_data = d / "no_data.zip"
    with zipfile.ZipFile(no_data, "w") as z:
        z.writestr("policy.pth", b"\0" * 16)
    bad_json = d / "bad_json.zip"
    with zipfile.ZipFile(bad_json, "w") as z:
        z.writestr("data", "{not json")
    return {"garbage": garbage, "no_data": no_data, "bad_json": bad_json}


@pytest.mark.parametrize(
    ("case", "message"),
    [
        ("missing", "model file not found"),
        ("garbage", "not a valid zip file"),
        ("no_data", "not a Stable-Baselines3 model"),
        ("bad_json", "unreadable model 'data'"),
        ("truncated", "not a valid zip file"),
        ("bad_weights", "cannot load"),
        ("mismatch", "action_space Box(9,) does not match the env's Box(4,)"),
        ("sidecar_conflict", "contradicts"),
        ("algo_conflict", "holds a PPO model, not TQC"),
        ("bad_video_size", "--video-size"),
        ("bad_camera", "unknown camera 'ceiling'; the model's cameras: "),
        ("unknown_gate", "unknown gate(s) ['wobble'] of ScriptedReach"),
        ("bad_gate", "--gate must be NAME=VALUE with a number"),
        ("negative_gate", "must be a non-negative number"),
        ("gate_of_a_model", "--gate is for --policy scripted"),
    ],
)
def test_cli_errors(case: str, message: str, models: dict[str, Path], tmp_path: Path, capsys) -> None:
    inputs = tmp_path / "in"
    inputs.mkdir()
    outdir = tmp_path / "out"
    out = outdir / "r.json"
    args = ["--env", REACH, "--episodes", "1", "--out", str(out), "--video", str(outdir / "v.mp4")]
    if case in _corrupt_zips(inputs):
        args += ["--policy", str(inputs / f"{case}.zip")]
    elif case == "missing":
        args += ["--policy", str(inputs / "nothing_here.zip")]
    elif case == "truncated":
        data = models["tqc_ee"].read_bytes()
        # cut inside the first entry: a cut further on can leave the directory of one of torch's own
        # zips inside it (policy.pth) for zipfile to find
        (inputs / "half.zip").write_bytes(data[:300])
        args += ["--policy", str(inputs / "half.zip")]
    elif case == "bad_weights":  # a readable 'data', garbage in place of the network's weights
        with zipfile.ZipFile(models["tqc_ee"]) as src, zipfile.ZipFile(inputs / "w.zip", "w") as dst:
            for name in src.namelist():
                dst.writestr(name, b"garbage" if name == "policy.pth" else src.read(name))
        args += ["--policy", str(inputs / "w.zip")]
    elif case == "mismatch":  # trained with joints (9 actions), no sidecar: evaluated as ee (4)
        args += ["--policy", str(models["ppo_joints"])]
    elif case == "sidecar_conflict":
        args += ["--policy", str(models["sac_joints"]), "--control-type", "ee"]
    elif case == "algo_conflict":
        args += ["--policy", str(models["ppo_joints"]), "--control-type", "joints", "--algo", "tqc"]
    elif case == "bad_video_size":
        args += ["--policy", "scripted", "--video-size", "big"]
    elif case == "bad_camera":
        args += ["--policy", "scripted", "--camera", "ceiling"]
    elif case == "unknown_gate":
        args += ["--policy", "scripted", "--gate", "wobble=1"]
    elif case == "bad_gate":
        args += ["--policy", "scripted", "--gate", "xy_align"]
    elif case == "negative_gate":
        args += ["--policy", "scripted", "--env", "GantryPickAndPlace-v0", "--gate", "xy_align=-0.1"]
    elif case == "gate_of_a_model":
        args += ["--policy", str(models["sac_joints"]), "--gate", "xy_align=0.02"]
    rc = cli.main(args)
    err = capsys.readouterr().err
    assert rc == 1
    assert err.count("\n") == 1 and err.startswith("python -m train.evaluate: error: "), err
    assert message in err
    if case == "bad_camera":  # the message lists the model's cameras
        env = gym.make(REACH)
        assert err.strip().endswith(", ".join(ev.camera_names(env))) and CAMERA_FOLLOW in err
        env.close()
    assert not outdir.exists()


def test_cli_usage_error_is_one_line(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["--env", REACH])  # no --policy
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--policy" in err


# --------------------------------------------------------------------------------------------------
# on the native vector env
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("env_id", "control_type", "episodes"),
    [("GantryPickAndPlace-v1", "ee", 7), ("GantryReach-v0", "joints", 5), ("GantryStack-v1", "ee_pose", 3)],
)
def test_vector_evaluation_gives_the_same_episodes(env_id: str, control_type: str, episodes: int) -> None:
    """num_envs > 1 (worlds taking the next episode as theirs end, 2 threads): every episode's numbers
    equal one env's, in episode order (scripted: one policy per world)."""
    one = ev.evaluate_policy(env_id, "scripted", episodes=episodes, seed=3, control_type=control_type)
    many = ev.evaluate_policy(
        env_id, "scripted", episodes=episodes, seed=3, control_type=control_type, num_envs=3, num_threads=2
    )
    assert many.episode_results == one.episode_results
    assert many.to_dict()["success_rate"] == one.to_dict()["success_rate"]


def test_vector_evaluation_of_a_model_and_its_video(models: dict[str, Path], tmp_path: Path,
                                                    reset_frames: dict[str, np.ndarray]) -> None:  # fmt: skip
    """An SB3 model: exactly the episodes of one env (it is called on each world's observation, as one
    env calls it: a batched float32 forward pass differs from the one-observation pass in the last
    bits, 4e-7 on a policy of the rack, which changed 3 of 200 held-out rack episodes); world 0
    records the first episode."""
    model, _ = sb3io.load_sb3_model(models["tqc_ee"], None)
    one = ev.evaluate_policy(REACH, model, episodes=4, seed=1, max_episode_steps=15)
    many = ev.evaluate_policy(REACH, model, episodes=4, seed=1, max_episode_steps=15, num_envs=4)
    assert [r.seed for r in many.episode_results] == [1, 2, 3, 4]
    assert many.episode_results == one.episode_results
    r = ev.evaluate_policy(PNP, "scripted", episodes=2, seed=VIDEO_SEED, max_episode_steps=1, num_envs=2,
                           video=tmp_path / "v.mp4", video_size=VIDEO_SIZE)  # fmt: skip
    assert r.video is not None
    assert_seen_from(r.video, CAMERA_FOLLOW, reset_frames)
    with pytest.raises(GantryValueError, match="num_envs"):
        ev.evaluate_policy(REACH, "scripted", episodes=1, num_envs=0)


@pytest.mark.parametrize("num_envs", [1, 2])
def test_gates_reach_the_scripted_policy(num_envs: int, tmp_path: Path) -> None:
    """gates= (and --gate) build the scripted policy with them, on one env and on the vector env: the
    episodes are those of make_scripted_policy(env, **gates) stepped by hand, and differ from the defaults'."""
    env_id, gates, seed = "GantryPickAndPlace-v0", {"xy_align": 0.02, "place_tolerance": 0.03}, 5
    wide = ev.evaluate_policy(env_id, "scripted", episodes=2, seed=seed, gates=gates, num_envs=num_envs)
    default = ev.evaluate_policy(env_id, "scripted", episodes=2, seed=seed, num_envs=num_envs)
    env = gym.make(env_id)
    policy = make_scripted_policy(env, **gates)
    lengths = []
    for i in range(2):
        obs, _ = env.reset(seed=seed + i)
        steps, success = 0, False
        while not success:
            obs, _, _, _, info = env.step(policy(obs))
            steps, success = steps + 1, bool(info["is_success"])
        lengths.append(steps)
    env.close()
    assert [e.steps_to_success for e in wide.episode_results] == lengths
    assert [e.steps_to_success for e in default.episode_results] != lengths
    assert wide.policy == "scripted (xy_align=0.02, place_tolerance=0.03)"
    out = tmp_path / "r.json"
    assert cli.main(["--env", env_id, "--policy", "scripted", "--episodes", "2", "--seed", str(seed), "--quiet",
                     "--gate", "xy_align=0.02", "--gate", "place_tolerance=0.03", "--out", str(out)]) == 0  # fmt: skip
    saved = json.loads(out.read_text())
    assert [e["steps_to_success"] for e in saved["episode_results"]] == lengths
    assert saved["policy"] == "scripted (xy_align=0.02, place_tolerance=0.03)"
    with pytest.raises(GantryValueError, match="gates are the scripted policy's"):
        ev.evaluate_policy(env_id, lambda obs: np.zeros(4), episodes=1, gates=gates)
