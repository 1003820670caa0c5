"""PPO's env steps per second in ``train.train`` with its worlds on threads or in worker processes.

``.venv/bin/python -m benchmarks.ppo_throughput`` (part of ``make bench``): the same short PPO run
(``--env``, default ``GantryPickAndPlaceDense-v2``, ``--n-envs`` worlds, default 32, the id's recipe
otherwise, ``--iterations`` rollouts of ``n_steps`` per world), once per way of stepping the worlds:

- ``--env-threads 2``: the worlds in the training process, their physics on 2 threads;
- ``--env-workers 2``: the worlds in 2 worker processes;
- ``--env-workers 2 --threads 2``: and torch on 2 threads (the workers wait while PPO trains).

Read from each run's ``progress.csv`` (SB3's ``time/fps``, steps over wall time since ``learn``
began): the rollout rate (first iteration, before any gradient step) and the training rate (last
iteration: rollouts and PPO's updates). Validation and held-out evaluation are cut to one episode
and are not in either rate. The modes run one after another in one process's run, ``--repeats``
times interleaved, the best kept.

Results: ``--out`` (default ``outputs/benchmarks/ppo_throughput.json``; the committed
``benchmarks/results/ppo_throughput.json`` when named; its table: ``python -m train.report``).
"""

from __future__ import annotations

import argparse
import csv
import datetime as dt
import os
import platform
import shutil
import tempfile
from pathlib import Path

import mujoco

from benchmarks import default_out
from benchmarks.machine import command_line, machine_label, table_header
from gantry_env.fileio import write_json_atomic

MODES = {
    "2 threads": ["--env-threads", "2"],
    "2 worker processes": ["--env-workers", "2"],
    "2 worker processes, torch on 2 threads": ["--env-workers", "2", "--threads", "2"],
}
BASELINE = "2 threads"  # what train.train did before the worker processes
GOAL_VS_BASELINE = 1.5


def run_once(env_id: str, n_envs: int, iterations: int, args: list[str], seed: int) -> dict[str, float]:
    """One short ``train.train`` PPO run: its rollout and training rates [env steps/s]."""
    from train.train import load_hyperparams
    from train.train import main as train_main

    n_steps = int(load_hyperparams("ppo", env_id).get("n_steps", 2048))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        argv = ["--algo", "ppo", "--env", env_id, "--timesteps", str(iterations * n_steps * n_envs),
                "--seed", str(seed), "--n-envs", str(n_envs), "--out", str(out), "--eval-freq", "100000000",
                "--eval-episodes", "1", "--test-episodes", "1", "--no-progress", *args]  # fmt: skip
        if train_main(argv) != 0:
            raise RuntimeError(f"train.train {' '.join(argv)} failed")
        with open(out / "tb" / "progress.csv", newline="") as f:
            fps = [float(r["time/fps"]) for r in csv.DictReader(f) if r.get("time/fps")]
        shutil.rmtree(out, ignore_errors=True)
    return {"rollout_steps_per_s": fps[0], "training_steps_per_s": fps[-1]}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="PPO env steps/s in train.train: worlds on threads or in processes")
    p.add_argument("--env", default="GantryPickAndPlaceDense-v2")
    p.add_argument("--n-envs", type=int, default=32)
    p.add_argument("--iterations", type=int, default=3, help="PPO rollouts (and updates) per run")
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=default_out("ppo_throughput"), help="JSON result file")
    p.add_argument("--no-write", action="store_true", help="do not write the JSON file")
    args = p.parse_args(argv)
    best: dict[str, dict[str, float]] = {}
    for _ in range(args.repeats):
        for name, extra in MODES.items():
            r = run_once(args.env, args.n_envs, args.iterations, extra, args.seed)
            print(f"{name}: rollout {r['rollout_steps_per_s']:,.0f}, with updates {r['training_steps_per_s']:,.0f}")
            if name not in best or r["training_steps_per_s"] > best[name]["training_steps_per_s"]:
                best[name] = r
    result = {
        "command": command_line("benchmarks.ppo_throughput", argv),
        "date": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        "machine": {"label": machine_label(), "cpu_count": os.cpu_count(), "platform": platform.platform()},
        "versions": {"python": platform.python_version(), "mujoco": mujoco.__version__},
        "env_id": args.env,
        "n_envs": args.n_envs,
        "iterations": args.iterations,
        "goal": {"vs": BASELINE, "min": GOAL_VS_BASELINE},
        "modes": {name: {"args": MODES[name], **best[name]} for name in MODES},
    }
    for name, r in result["modes"].items():
        print(f"best {name}: {r['training_steps_per_s'] / best[BASELINE]['training_steps_per_s']:.2f}x {BASELINE}")
    print(table_header("benchmarks.ppo_throughput", argv))
    if not args.no_write:
        print(f"wrote {write_json_atomic(args.out, result)} (its table: python -m train.report)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
