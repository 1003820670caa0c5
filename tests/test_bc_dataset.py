"""``benchmarks.bc_dataset``: BC from a Minari dataset against BC from fresh demonstrations.

A tiny run (one seed, 2 demonstration episodes, 5 BC updates) goes through both arms' real commands
(``train.collect``, ``train.train``); the result file must hold what each run's ``policy.json``
measured, and a second call must reuse the runs instead of training again.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

pytest.importorskip("minari")
pytest.importorskip("stable_baselines3")

from benchmarks import bc_dataset as B  # noqa: E402

TINY = ["--teacher-opt", "demo_episodes=2", "--teacher-opt", "bc_updates=5", "--teacher-opt", "final_updates=0"]
TINY += ["--eval-episodes", "2", "--test-episodes", "3"]


def test_welch_interval_by_hand() -> None:
    # var/n = 0.01/3 in each arm; Welch-Satterthwaite: df = (2v)^2 / (2 v^2 / 2) = 4, t(0.975, 4) = 2.776
    d = B.welch([0.1, 0.2, 0.3], [0.2, 0.3, 0.4])
    half = 2.776 * math.sqrt(2 * 0.01 / 3)
    assert d["mean"] == pytest.approx(0.1)
    assert d["df"] == pytest.approx(4.0)
    assert d["ci95"] == pytest.approx([0.1 - half, 0.1 + half])
    assert B.welch([0.5], [0.7])["ci95"] is None  # one seed: no interval
    assert B.welch([0.5, 0.5], [0.7, 0.7])["ci95"] == pytest.approx([0.2, 0.2])  # no spread


def test_a_tiny_benchmark_runs_both_arms_and_reuses_its_runs(tmp_path: Path) -> None:
    work, out = tmp_path / "work", tmp_path / "bc.json"
    argv = ["--envs", "GantryReach-v0", "--seeds", "3", "--workers", "2", "--work", str(work), "--out", str(out), *TINY]
    interrupted = work / "GantryReach-v0_s3_fresh" / "checkpoints"  # as a killed run leaves it: no policy.json
    interrupted.mkdir(parents=True)
    (interrupted / "state.json").write_text("{}")
    assert B.main(argv) == 0
    result = json.loads(out.read_text())
    assert result["recipes"]["GantryReach-v0"]["demo_episodes"] == 2
    s = result["results"]["GantryReach-v0"]
    for arm in B.ARMS:
        (run,) = s[arm]["runs"]
        meta = json.loads((work / f"GantryReach-v0_s3_{arm}" / "policy.json").read_text())
        assert run["success_rate"] == meta["evaluation"]["success_rate"]
        assert s[arm]["per_seed"] == [meta["evaluation"]["success_rate"]] and s[arm]["seeds"] == [3]
        assert meta["seed"] == 3 and run["episodes"] == 3
        assert any("train.train" in c and f"GantryReach-v0_s3_{arm}" in c for c in run["commands"])
    (ds_run,) = s["dataset"]["runs"]
    assert f"--seed {B.DATASET_SEED0 + 3000}" in ds_run["commands"][0]
    fresh_meta = json.loads((work / "GantryReach-v0_s3_fresh" / "policy.json").read_text())
    ds_meta = json.loads((work / "GantryReach-v0_s3_dataset" / "policy.json").read_text())
    assert fresh_meta["teacher"] == "bc" and ds_meta["dataset"]["episodes"] == 2
    assert s["difference"]["mean"] == pytest.approx(s["dataset"]["mean"] - s["fresh"]["mean"])
    # again: the runs exist, nothing is trained or collected, the same result
    assert B.main(argv) == 0
    again = json.loads(out.read_text())["results"]["GantryReach-v0"]
    assert [r["ran"] for arm in B.ARMS for r in s[arm]["runs"]] == [["train"], ["collect", "train"]]
    assert [r["ran"] for arm in B.ARMS for r in again[arm]["runs"]] == [[], []]
    assert again["difference"] == s["difference"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--envs", "GantryNope-v0"], "unknown --env"),
        (["--teacher-opt", "demo_episode=3"], "unknown --teacher-opt"),
        (["--seeds", "1", "1"], "distinct"),
        (["--seeds", "-1"], "non-negative"),
        (["--workers", "0"], "--workers"),
    ],
)
def test_bad_input_is_an_error_before_any_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    with pytest.raises(SystemExit) as e:
        B.main([*argv, "--work", str(tmp_path / "w"), "--out", str(tmp_path / "r.json")])
    assert e.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "w").exists() and not (tmp_path / "r.json").exists()


RESULT = B.RESULTS  # the committed result of the full benchmark


def test_the_committed_result_is_its_runs() -> None:
    """The committed result (the table of docs/training.md, written by ``make docs``) is what the full
    benchmark measured: 200 held-out episodes per run, at least 3 training seeds per arm, and every mean,
    interval and difference is the summary of its runs."""
    result = json.loads(RESULT.read_text())
    assert "--test-episodes" not in result["command"] and "--teacher-opt" not in result["command"]
    runs = [r for env in result["results"].values() for arm in B.ARMS for r in env[arm]["runs"]]
    assert all(r["episodes"] == 200 and r["test_seeds"] == [10000, 10199] for r in runs)
    for env in result["results"].values():
        assert env["fresh"]["n_seeds"] == env["dataset"]["n_seeds"] >= 3
    assert B.summarize(runs) == result["results"]
