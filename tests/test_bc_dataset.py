"""``benchmarks.bc_dataset``: BC from a Minari dataset against BC from fresh demonstrations.

A tiny run (one seed, 2 demonstration episodes, 5 BC updates) goes through both arms' real commands
(``train.collect``, ``train.train``); the result file must hold what each run's ``policy.json``
measured, and a second call must reuse the runs instead of training again.
"""

from __future__ import annotations

import json
import math
import re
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


def _readme_rows() -> list[list[str]]:
    """The rows of README's table of this benchmark (under "Datasets (Minari)"), one per env id."""
    from readme_tables import readme_lines_under, table_cells

    return [table_cells(ln) for ln in readme_lines_under("Datasets (Minari)") if ln.startswith("| Gantry")]


def test_readme_prints_the_committed_result() -> None:
    """README's table is what the full benchmark measured: 200 held-out episodes per run, every number."""
    from readme_tables import printed_numbers

    result = json.loads(RESULT.read_text())
    assert "--test-episodes" not in result["command"] and "--teacher-opt" not in result["command"]
    rows = _readme_rows()
    assert sorted(r[0] for r in rows) == sorted(result["results"]), rows
    for env_id, n, fresh, dataset, diff, per_fresh, per_dataset in rows:
        s = result["results"][env_id]
        assert int(n) == s["fresh"]["n_seeds"] == s["dataset"]["n_seeds"] >= 3
        for cell, per, arm in ((fresh, per_fresh, "fresh"), (dataset, per_dataset, "dataset")):
            assert all(r["episodes"] == 200 and r["test_seeds"] == [10000, 10199] for r in s[arm]["runs"])
            mean, lo, hi = printed_numbers(cell)
            mean.check(s[arm]["mean"], f"{env_id} {arm}: mean")
            lo.check(s[arm]["ci95"][0], f"{env_id} {arm}: interval")
            hi.check(s[arm]["ci95"][1], f"{env_id} {arm}: interval")
            seeds = printed_numbers(per)
            assert len(seeds) == len(s[arm]["per_seed"]), per
            for p, x in zip(seeds, s[arm]["per_seed"], strict=True):
                p.check(x, f"{env_id} {arm}: a seed's success")
        d, lo, hi = printed_numbers(diff)
        d.check(s["difference"]["mean"], f"{env_id}: difference")  # "+0.065" reads 0.065, "−0.030" -0.030
        lo.check(s["difference"]["ci95"][0], f"{env_id}: difference's interval")
        hi.check(s["difference"]["ci95"][1], f"{env_id}: difference's interval")


def test_readme_prints_the_first_ten_reach_seeds_difference() -> None:
    """README's "with reach seeds 0–9 alone the difference was ..." is the Welch interval of the result
    file's first 10 reach seeds."""
    from readme_tables import printed_numbers, readme_lines

    text = " ".join(readme_lines())
    m = re.search(r"with reach seeds 0–9 alone the\s+difference was (\S+ \(\S+ to \S+\))", text)
    assert m, "README no longer quotes the first 10 reach seeds' difference"
    r = json.loads(RESULT.read_text())["results"]["GantryReach-v0"]
    assert r["fresh"]["seeds"][:10] == r["dataset"]["seeds"][:10] == list(range(10))
    d = B.welch(r["fresh"]["per_seed"][:10], r["dataset"]["per_seed"][:10])
    mean, lo, hi = printed_numbers(m.group(1))
    mean.check(d["mean"], "difference")
    lo.check(d["ci95"][0], "interval")
    hi.check(d["ci95"][1], "interval")
