"""Behaviour cloning from a Minari dataset against BC from fresh demonstrations, over training seeds.

    .venv/bin/python -m benchmarks.bc_dataset    # pick-and-place v0 (seeds 0-4), reach v0 (0-19), 2 runs at a time
    .venv/bin/python -m benchmarks.bc_dataset --envs GantryReach-v0 --seeds 0 1 2 --workers 1

For each env id and training seed S, the same recipe twice, without RL (``--no-finetune``): the
``teacher:`` section of ``train/hyperparams/sac.yml`` (``demo_episodes``, ``hold_steps``,
``bc_updates``, ``final_updates``), SAC's actor as the student.

- fresh: ``train.train --teacher bc``: the scripted teacher runs ``demo_episodes`` episodes (reset seeds
  S + 1,000,000 on, each ended ``hold_steps`` after its first success), then BC on them;
- dataset: ``train.collect`` writes as many scripted episodes, ended the same way, of other reset seeds
  (``DATASET_SEED0`` + 1,000 S on) as a Minari dataset; then ``train.train --teacher dataset:NAME``.

Each policy's held-out success (seeds 10000..10199, 200 episodes) is read from its ``policy.json``.
Per arm: the mean over the seeds with its 95 % interval across them (``train.compare.across_seeds``);
and the difference of the means (dataset − fresh) with a Welch 95 % interval. The runs and datasets go
under ``--work`` (default ``runs/bc_dataset``, git-ignored); a run whose ``policy.json`` exists is not
run again, so an interrupted benchmark continues where it stopped (a run it interrupted starts again).
Prints a Markdown table under a line naming the machine and the command; writes
``--out`` (default ``outputs/benchmarks/bc_dataset.json``; the committed ``benchmarks/results/bc_dataset.json``
when named) atomically with every command it ran.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import math
import os
import shlex
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from benchmarks import default_out
from benchmarks.machine import ROOT, command_line, machine_label, table_header
from gantry_env.fileio import write_json_atomic

ENVS = ("GantryPickAndPlace-v0", "GantryReach-v0")  # longest first: the pool starts them first
#: training seeds 0..N-1 per env id (reach is cheap: about a minute a run; pick-and-place about 3.5)
SEEDS = {"GantryPickAndPlace-v0": 5, "GantryReach-v0": 20}
DEFAULT_SEEDS = 5  # of another env id
ALGO = "sac"
TIMESTEPS = 1_000_000  # far above the demonstrations' steps: the teacher's episode count ends the data
DATASET_SEED0 = 3_000_000  # the datasets' reset seeds: apart from the teacher's (S + 1e6), validation and test
RESULTS = ROOT / "benchmarks" / "results" / "bc_dataset.json"
ARMS = ("fresh", "dataset")


def recipe(env_id: str, teacher_opt: list[str]) -> dict[str, Any]:
    """The teacher options ``train.train`` resolves for ``env_id`` (defaults, YAML, ``--teacher-opt``)."""
    from train.train import load_hyperparams, teacher_options

    return teacher_options(env_id, load_hyperparams(ALGO, env_id).get("teacher"), teacher_opt)


def welch(a: list[float], b: list[float]) -> dict[str, Any]:
    """mean(b) - mean(a) with a Welch 95 % interval (t quantile at the Welch-Satterthwaite degrees of
    freedom rounded down: a little wider than the exact one)."""
    from train.compare import t975

    na, nb = len(a), len(b)
    ma, mb = sum(a) / na, sum(b) / nb
    if na < 2 or nb < 2:
        return {"mean": mb - ma, "ci95": None, "df": None}
    va = sum((x - ma) ** 2 for x in a) / (na - 1) / na
    vb = sum((x - mb) ** 2 for x in b) / (nb - 1) / nb
    se = math.sqrt(va + vb)
    if se == 0.0:
        return {"mean": mb - ma, "ci95": [mb - ma, mb - ma], "df": None}
    df = (va + vb) ** 2 / (va**2 / (na - 1) + vb**2 / (nb - 1))
    t = t975(max(1, math.floor(df + 1e-9)))  # 3.9999999 is 4 degrees of freedom
    return {"mean": mb - ma, "ci95": [mb - ma - t * se, mb - ma + t * se], "df": df}


def _train_cmd(env_id: str, seed: int, out: Path, teacher: str, args: argparse.Namespace) -> list[str]:
    cmd = ["-m", "train.train", "--algo", ALGO, "--env", env_id, "--timesteps", str(TIMESTEPS), "--seed", str(seed)]
    cmd += ["--out", _rel(out), "--teacher", teacher, "--no-finetune", "--no-progress", "--threads", "1"]
    cmd += [
        "--env-threads",
        "1",
        "--eval-episodes",
        str(args.eval_episodes),
        "--test-episodes",
        str(args.test_episodes),
    ]
    for item in args.teacher_opt:
        cmd += ["--teacher-opt", item]
    return cmd


def _rel(path: Path) -> str:
    try:
        return path.resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return str(path)


def _run(cmd: list[str], log: Path) -> None:
    """Run ``python cmd`` in the repository, its output to ``log``."""
    log.parent.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    with open(log, "w") as f:
        rc = subprocess.run([sys.executable, *cmd], cwd=ROOT, stdout=f, stderr=subprocess.STDOUT, env=env).returncode
    if rc != 0:
        raise RuntimeError(f"`python {shlex.join(cmd)}` exited with {rc}; its output: {log}")


def _job(env_id: str, seed: int, arm: str, cfg: dict[str, Any], args: argparse.Namespace) -> dict[str, Any]:
    """One arm of one seed (``cfg``: the env id's :func:`recipe`): (collect the dataset, then) train, and
    the run's held-out result."""
    work = Path(args.work)
    tag = f"{env_id}_s{seed}"
    out = work / f"{tag}_{arm}"
    commands = []
    ran = []  # what this call ran (the rest it found done)
    if arm == "dataset":
        name = f"bc-bench/{env_id.lower()}-s{seed}-v0"
        data_dir = work / "datasets"
        collect = ["-m", "train.collect", "--env", env_id, "--episodes", str(cfg["demo_episodes"])]
        collect += ["--hold-steps", str(cfg["hold_steps"]), "--seed", str(DATASET_SEED0 + 1000 * seed)]
        collect += ["--dataset", name, "--data-dir", _rel(data_dir)]
        commands.append(collect)
        if not (data_dir / name).exists():
            _run(collect, work / "logs" / f"{tag}_collect.log")
            ran.append("collect")
        train = _train_cmd(env_id, seed, out, f"dataset:{name}", args) + ["--data-dir", _rel(data_dir)]
    else:
        train = _train_cmd(env_id, seed, out, "bc", args)
    commands.append(train)
    if not (out / "policy.json").exists():
        if out.exists():  # a run interrupted before it saved its policy: started again, from nothing
            shutil.rmtree(out)
        _run(train, work / "logs" / f"{tag}_{arm}.log")
        ran.append("train")
    meta = json.loads((out / "policy.json").read_text())
    ev = meta["evaluation"]
    return {
        "env": env_id,
        "seed": seed,
        "arm": arm,
        "success_rate": ev["success_rate"],
        "episodes": int(ev["n_episodes"]),
        "test_seeds": ev["seeds"],
        "demo_steps": meta["teacher_env_steps"] if arm == "fresh" else (meta.get("dataset") or {}).get("steps"),
        "train_wall_s": meta["wall_s"],  # the training's own wall time (its policy.json)
        "ran": ran,
        "commands": ["python " + shlex.join(c) for c in commands],
    }


def summarize(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per env id: each arm's seeds (in seed order) with their mean and interval, and the difference."""
    from train.compare import across_seeds

    out: dict[str, Any] = {}
    for env_id in dict.fromkeys(r["env"] for r in rows):
        per = {
            arm: sorted((r for r in rows if r["env"] == env_id and r["arm"] == arm), key=lambda r: r["seed"])
            for arm in ARMS
        }
        rates = {arm: [r["success_rate"] for r in per[arm]] for arm in ARMS}
        out[env_id] = {
            **{
                arm: {**across_seeds(rates[arm]), "seeds": [r["seed"] for r in per[arm]], "runs": per[arm]}
                for arm in ARMS
            },
            "difference": welch(rates["fresh"], rates["dataset"]),
        }
    return out


def _fmt(s: dict[str, Any]) -> str:
    ci = s["ci95"]
    return f"{s['mean']:.3f}" + (f" ({ci[0]:.2f}–{ci[1]:.2f})" if ci else "")


def markdown(summary: dict[str, Any], argv: list[str] | None) -> str:
    lines = [
        table_header("benchmarks.bc_dataset", argv),
        "",
        "| env id | training seeds | `--teacher bc` (fresh demonstrations) | `--teacher dataset:` (Minari) "
        "| dataset − fresh (95 % CI) | per seed, fresh | per seed, dataset |",
        "|---|---:|---|---|---|---|---|",
    ]
    for env_id, s in summary.items():
        d = s["difference"]
        diff = f"{d['mean']:+.3f}" + (f" ({d['ci95'][0]:+.2f} to {d['ci95'][1]:+.2f})" if d["ci95"] else "")
        per = [", ".join(f"{x:.3f}" for x in s[arm]["per_seed"]) for arm in ARMS]
        lines.append(
            f"| {env_id} | {s['fresh']['n_seeds']} | {_fmt(s['fresh'])} | {_fmt(s['dataset'])} | {diff} "
            f"| {per[0]} | {per[1]} |"
        )
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m benchmarks.bc_dataset", description=__doc__.split("\n")[0])
    p.add_argument("--envs", nargs="+", default=list(ENVS), help="env ids (default: %(default)s)")
    p.add_argument("--seeds", nargs="+", type=int, default=None, help="training seeds of every env id (default: SEEDS)")
    p.add_argument("--workers", type=int, default=2, help="runs at a time, one core each (default 2)")
    p.add_argument("--work", default=str(ROOT / "runs" / "bc_dataset"), help="folder of the runs and datasets")
    p.add_argument("--out", default=str(default_out("bc_dataset")), help="result file (default: %(default)s)")
    p.add_argument("--teacher-opt", action="append", default=[], metavar="KEY=VALUE", help="as train.train's")
    p.add_argument("--eval-episodes", type=int, default=50, help="validation episodes (train.train's default)")
    p.add_argument("--test-episodes", type=int, default=200, help="held-out episodes (train.train's default)")
    return p


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    args = p.parse_args(argv)
    from train.sb3io import software_versions
    from train.train import TrainError

    try:  # unknown ids and options fail here, before any run
        recipes = {e: recipe(e, args.teacher_opt) for e in args.envs}
    except TrainError as e:
        p.error(str(e))
    if args.workers < 1:
        p.error(f"--workers must be >= 1; got {args.workers}")
    if args.seeds is not None and (len(set(args.seeds)) != len(args.seeds) or min(args.seeds) < 0):
        p.error(f"--seeds must be distinct non-negative integers; got {args.seeds}")
    seeds = {e: args.seeds or list(range(SEEDS.get(e, DEFAULT_SEEDS))) for e in args.envs}
    jobs = [(e, s, arm) for e in args.envs for s in seeds[e] for arm in ARMS]
    with ThreadPoolExecutor(args.workers) as pool:
        rows = list(pool.map(lambda j: _job(j[0], j[1], j[2], recipes[j[0]], args), jobs))
    summary = summarize(rows)
    result = {
        "benchmark": "bc_dataset",
        "date": dt.date.today().isoformat(),
        "machine": machine_label(),
        "command": command_line("benchmarks.bc_dataset", argv),
        "algo": ALGO,
        "recipes": {
            e: {k: cfg[k] for k in ("demo_episodes", "hold_steps", "bc_updates", "final_updates")}
            for e, cfg in recipes.items()
        },
        "dataset_seed0": DATASET_SEED0,
        "software": software_versions(),
        "results": summary,
    }
    write_json_atomic(args.out, result)
    print(markdown(summary, argv))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
