"""gantry_env.evaluation and ``python -m train.evaluate``: outputs, their consistency, and bad input.

Two end-to-end runs go through a subprocess (a scripted run with JSON, Markdown and video; an
unknown env id); the rest call the library or ``train.evaluate.main`` in-process. The SB3 models
are tiny (a few steps, no gradient update): only their files and spaces matter here.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from gantry_env import evaluation as ev
from gantry_env.envs import OBS_SLICES
from gantry_env.errors import GantryAssetError, GantryValueError
from train import evaluate as cli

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
}


# --------------------------------------------------------------------------------------------------
# fixtures: tiny SB3 models
# --------------------------------------------------------------------------------------------------
def _save_model(algo: str, env_id: str, control_type: str, path: Path, sidecar: bool) -> Path:
    import gymnasium as gym

    import gantry_env  # noqa: F401

    module, cls_name = ev.ALGORITHMS[algo]
    cls = getattr(__import__(module, fromlist=[cls_name]), cls_name)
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
        straight = np.linalg.norm(obs["desired_goal"] - obs["observation"][OBS_SLICES["tcp_pos"]])
        assert straight - e.final_distance - 1e-9 <= e.tcp_path_length < 3 * straight + 0.1
    env.close()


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
    with pytest.raises(GantryAssetError, match="not found"):
        ev.evaluate_policy(REACH, tmp_path / "missing.zip", episodes=1)


def test_write_atomic_leaves_no_temp_files(tmp_path: Path) -> None:
    out = tmp_path / "sub" / "r.json"
    ev.write_atomic(out, "{}")
    ev.write_atomic(out, '{"a": 1}')
    assert json.loads(out.read_text()) == {"a": 1}
    assert sorted(p.name for p in out.parent.iterdir()) == ["r.json"]
    assert (out.stat().st_mode & 0o777) == ev.FILE_MODE


# --------------------------------------------------------------------------------------------------
# SB3 models
# --------------------------------------------------------------------------------------------------
def test_detect_algorithm_from_real_zips(models: dict[str, Path]) -> None:
    assert ev.detect_algorithm(ev.read_sb3_data(models["sac_joints"])) == ("sac",)
    assert ev.detect_algorithm(ev.read_sb3_data(models["ppo_joints"])) == ("ppo",)
    assert ev.detect_algorithm(ev.read_sb3_data(models["tqc_ee"])) == ("tqc",)
    assert ev.detect_algorithm({"policy_class": {"__module__": "somewhere.else"}}) == ()


def test_load_sb3_model(models: dict[str, Path]) -> None:
    model, algo = ev.load_sb3_model(models["tqc_ee"])
    assert algo == "tqc" and type(model).__name__ == "TQC"
    model, algo = ev.load_sb3_model(str(models["sac_joints"])[: -len(".zip")])  # SB3 style: no suffix
    assert algo == "sac"
    with pytest.raises(GantryValueError, match="holds a PPO model, not SAC"):
        ev.load_sb3_model(models["ppo_joints"], algo="sac")
    with pytest.raises(GantryValueError, match="unknown algorithm"):
        ev.load_sb3_model(models["ppo_joints"], algo="dreamer")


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


def test_cli_end_to_end_json_markdown_video(tmp_path: Path) -> None:
    out, video = tmp_path / "res" / "scripted.json", tmp_path / "first.mp4"
    p = _run_cli(
        "--env", PNP, "--policy", "scripted", "--episodes", "3", "--seed", "5", "--control-type", "joints",
        "--max-steps", "6", "--video", str(video), "--video-size", "64x48", "--out", str(out),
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
    rc = cli.main(args)
    err = capsys.readouterr().err
    assert rc == 1
    assert err.count("\n") == 1 and err.startswith("python -m train.evaluate: error: "), err
    assert message in err
    assert not outdir.exists()


def test_cli_usage_error_is_one_line(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["--env", REACH])  # no --policy
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--policy" in err
