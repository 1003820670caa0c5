"""train.sweep: a tiny two-trial Ray Tune sweep of train.train on a local Ray instance, its results
and summary under tmp_path; the one-line errors on a bad sweep file (before Ray starts).

Ray Tune is installed with the ``sweep`` extra (``make test``): without it these tests fail, they do not skip.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import ray  # noqa: F401  (the sweep extra)
import yaml

from train import sb3io
from train import sweep as S

ROOT = Path(__file__).resolve().parents[1]
LEARNING_RATES = [1.0e-3, 3.0e-4]
TINY = {
    "name": "tiny",
    "env": "GantryReach-v0",
    "algo": "sac",
    "timesteps": 300,
    "seeds": [5],
    "train": {"eval_freq": 150, "eval_episodes": 1, "test_episodes": 1, "checkpoint_freq": 150},
    "hp": {"learning_starts": 100, "batch_size": 32, "buffer_size": 2000, "policy_kwargs": {"net_arch": [16]}},
    "grid": {"learning_rate": LEARNING_RATES},
    "resources": {"cpu": 1},
}


def _write(tmp_path: Path, cfg: dict, name: str = "sweep.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(cfg))
    return path


def test_two_trial_sweep(tmp_path: Path) -> None:
    """Two learning rates, one trial each, 1 CPU per trial on a local Ray instance of 2 CPUs."""
    cfg_path, storage = _write(tmp_path, TINY), tmp_path / "store"
    cmd = [sys.executable, "-m", "train.sweep", str(cfg_path), "--storage", str(storage), "--num-cpus", "2"]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)  # Ray starts slowly when busy
    assert r.returncode == 0, r.stderr[-3000:]
    exp = storage / "tiny"
    summary = json.loads((exp / "summary.json").read_text())
    trials = summary["trials"]
    assert sorted(t["params"]["learning_rate"] for t in trials) == sorted(LEARNING_RATES)
    assert [t["status"] for t in trials] == ["TERMINATED"] * 2 and [t["seed"] for t in trials] == [5, 5]
    md = (exp / "summary.md").read_text()
    for t in trials:
        trial_dir = Path(t["path"])
        assert trial_dir.parent == exp  # results land under --storage/NAME/<trial>
        meta = json.loads((trial_dir / "policy.json").read_text())  # the run's own files, synced by Ray
        # the trial ran train.train with its grid value, its seed and the whole budget
        assert meta["hyperparams"]["learning_rate"] == t["params"]["learning_rate"]
        assert meta["seed"] == 5 and meta["env_steps_used"] == 300 == t["env_steps"]
        # the metric is the validation success of the saved policy, the test one its held-out evaluation
        assert t["success_rate"] == meta["final_validation"]["success_rate"]
        assert t["test_success_rate"] == meta["evaluation"]["success_rate"]
        curve = json.loads((trial_dir / "curve.json").read_text())
        results = [json.loads(line) for line in (trial_dir / "result.json").read_text().splitlines()]
        # one Ray report per validation evaluation, then the final one
        assert [x["env_steps"] for x in results] == [row["env_steps"] for row in curve] + [300]
        assert [x["success_rate"] for x in results[:-1]] == [row["success_rate"] for row in curve]
        assert results[-1]["done"] and not any(x["done"] for x in results[:-1])
        # Ray's checkpoint is the run's checkpoint folder: state.json and the files it names
        ckpts = sorted(trial_dir.glob("checkpoint_*"))
        assert len(ckpts) == 1 and t["checkpoint"] == str(ckpts[0])
        state = json.loads((ckpts[0] / "state.json").read_text())
        assert state["num_timesteps"] == 300 and (ckpts[0] / state["model"]).is_file()
        assert (ckpts[0] / state["replay_buffer"]).is_file()
        model, algo = sb3io.load_sb3_model(trial_dir / "policy.zip")
        assert algo == "sac" and model.num_timesteps == 300
        assert f"| {t['trial']} | TERMINATED | 5 | learning_rate={t['params']['learning_rate']} |" in md
        assert t["node_id"] and f"({t['node_id'][:8]}) |" in md  # the Ray node it ran on
    assert {g["params"]["learning_rate"] for g in summary["by_params"]} == set(LEARNING_RATES)
    # the same sweep again is refused (nothing overwritten) unless --resume
    assert S.main([str(cfg_path), "--storage", str(storage)]) == 1


def test_two_trial_sweep_on_a_two_node_cluster(tmp_path: Path) -> None:
    """The same command joins a running cluster by ``--address``: a head and a worker node of 1 CPU each
    (two raylets, started on this machine by Ray's own ``cluster_utils``), so the two 1-CPU trials run
    one per node; each trial's results land under the one ``--storage`` (a folder both nodes see)."""
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
    try:
        worker = cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        nodes = {cluster.head_node.node_id, worker.node_id}
        cfg_path, storage = _write(tmp_path, {**TINY, "name": "tiny2"}), tmp_path / "store"
        cmd = [sys.executable, "-m", "train.sweep", str(cfg_path), "--storage", str(storage),
               "--address", cluster.address]  # fmt: skip
        r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    finally:
        cluster.shutdown()
    assert r.returncode == 0, r.stderr[-3000:]
    summary = json.loads((storage / "tiny2" / "summary.json").read_text())
    trials = summary["trials"]
    assert [t["status"] for t in trials] == ["TERMINATED"] * 2
    assert {t["node_id"] for t in trials} == nodes  # one trial on each node
    for t in trials:
        meta = json.loads((Path(t["path"]) / "policy.json").read_text())
        assert meta["env_steps_used"] == 300 and meta["hyperparams"]["learning_rate"] == t["params"]["learning_rate"]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"grdi": {"learning_rate": [1e-3]}}, "unknown key(s) ['grdi']"),
        ({"grid": {"n_epochs": [3]}}, "takes no argument(s) ['n_epochs']"),  # a PPO argument for SAC
        ({"algo": "a2c"}, "unknown --algo"),
        ({"env": "GantryFoo-v0"}, "unknown --env"),
        ({"seeds": []}, "`seeds` must be a non-empty list"),
        ({"grid": {"learning_rate": []}}, "non-empty list of values"),
        ({"search": {"tau": {"lognormal": [0.1, 1]}}}, "search `tau` must be one of"),
        ({"search": {"tau": {"loguniform": [0, 1]}}}, "low > 0"),
        ({"train": {"seed": 3}}, "the sweep sets these"),
        ({"train": {"eval_frequency": 3}}, "unknown train option(s) ['eval_frequency']"),
        ({"hp": {"learning_rate": 0.1}}, "more than once"),
        ({"resources": {"cpu": 64}}, "a trial asks for 64 CPUs"),
    ],
)
def test_bad_sweep_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], change: dict, message: str
) -> None:
    cfg_path = _write(tmp_path, {**TINY, **change})
    assert S.main([str(cfg_path), "--storage", str(tmp_path / "store"), "--num-cpus", "1"]) == 1
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip() and "INFO" not in ln]
    assert err and err[-1].startswith("python -m train.sweep: error:") and message in err[-1], err
    assert not (tmp_path / "store" / "tiny").exists()


def test_missing_or_unreadable_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert S.main([str(tmp_path / "none.yaml")]) == 1
    (tmp_path / "bad.yaml").write_text("env: [unclosed\n")
    assert S.main([str(tmp_path / "bad.yaml")]) == 1
    err = capsys.readouterr().err.splitlines()
    assert "no sweep file" in err[0] and "not valid YAML" in err[1]


def test_example_configs_are_valid() -> None:
    """The example sweeps in train/sweeps/ check (every grid point builds a train.train run)."""
    files = sorted((ROOT / "train" / "sweeps").glob("*.yaml"))
    assert files
    for f in files:
        cfg = S.load_config(f)
        assert S.check_trials(cfg) >= len(cfg["seeds"])
