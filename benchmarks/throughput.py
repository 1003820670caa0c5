"""Steps/s of every env id and control type, next to the physics limit measured in the same run.

    .venv/bin/python -m benchmarks.throughput                # all ids x {ee, joints}, vec, Fetch
    .venv/bin/python -m benchmarks.throughput --quick        # fewer steps
    .venv/bin/python -m benchmarks.throughput --profile GantryPickAndPlace-v0 --control-type ee

Method, per env id and control type (one process, one core; the harness is ``benchmarks/replay.py``,
shared with ``fetch_throughput.py``):

- env rate: ``gymnasium.make(id, control_type=...)`` (the registered wrappers included), random
  actions drawn once from a fixed seed, ``--warmup`` steps, then ``--steps`` timed steps, resetting at
  truncation (the resets count);
- physics limit: the same states replayed on the env's own model/data: for each timed step, the
  state before it (``mj_setState``, ``mjSTATE_INTEGRATION``) and the ctrl the step set (ramped in
  the same chunks as the env does), then only ``mujoco.mj_step`` (frame_skip substeps in all) is
  timed. Same contacts, same warm starts: the rate the env would reach with zero Python cost;
- Python overhead = 1 - env rate / physics limit;
- env and physics passes are interleaved ``--repeats`` times and the best of each is kept (the
  least disturbed pass).

Then ``gymnasium.make_vec(..., vectorization_mode="async")`` with 1 and 2 workers (total env steps/s),
and, if ``.venv-fetch`` exists (``benchmarks/setup_fetch_venv.sh``), gymnasium-robotics'
FetchPickAndPlace-v4 measured the same way by ``benchmarks/fetch_throughput.py`` in that venv, in the
same run. Prints a Markdown table under a line naming the machine and the command; writes
``--out`` (default ``outputs/benchmarks/throughput.json``; the committed ``benchmarks/results/throughput.json``
when named) atomically.
"""

from __future__ import annotations

import argparse
import cProfile
import datetime as dt
import json
import os
import platform
import pstats
import subprocess
import time
from pathlib import Path
from typing import Any

import gymnasium
import mujoco
import numpy as np

import gantry_env
from benchmarks import default_out
from benchmarks.machine import command_line, machine_label
from benchmarks.replay import draw_actions, measure_replay
from gantry_env.fileio import write_json_atomic
from gantry_env.registration import control_types_of

ROOT = Path(__file__).resolve().parent.parent
FETCH_PYTHON = ROOT / ".venv-fetch" / "bin" / "python"
FETCH_SCRIPT = ROOT / "benchmarks" / "fetch_throughput.py"
OVERHEAD_GOAL = 0.15  # for ee control
FETCH_RATIO_GOAL = 3.0


def measure_env(env_id: str, control_type: str, steps: int, warmup: int, repeats: int, seed: int) -> dict[str, Any]:
    env = gymnasium.make(env_id, control_type=control_type)
    u = env.unwrapped
    frame_skip = int(u.frame_skip)
    # The env ramps the new servo targets in over the control period (``chunks`` equal parts, one
    # mj_step call each): the replay does the same, timing only the mj_step calls.
    chunks = int(getattr(u, "_ramp_chunks", 1))
    sub = frame_skip // chunks

    def record(data: mujoco.MjData) -> np.ndarray:
        return data.ctrl.copy()  # (nu,) the targets the step's action set

    def replay(model: mujoco.MjModel, data: mujoco.MjData, c: np.ndarray) -> float:
        total = 0.0
        u_old = data.ctrl.copy()
        du = (c - u_old) / chunks
        for k in range(1, chunks + 1):
            np.add(u_old, du * k, out=data.ctrl)
            t = time.perf_counter()
            mujoco.mj_step(model, data, nstep=sub)
            total += time.perf_counter() - t
        return total

    actions = draw_actions(env.action_space, warmup + steps, seed)
    r = measure_replay(env, actions, warmup, repeats, seed, record, replay)
    env.close()
    return {
        "env_id": env_id,
        "control_type": control_type,
        "frame_skip": frame_skip,
        "ramp_chunks": chunks,
        **r,
        "us_per_step_python": 1e6 * (1.0 / r["steps_per_s"] - 1.0 / r["physics_limit_steps_per_s"]),
    }


def measure_vec(env_id: str, control_type: str, num_envs: int, steps: int, warmup: int, seed: int) -> dict[str, Any]:
    venv = gymnasium.make_vec(env_id, num_envs=num_envs, vectorization_mode="async", control_type=control_type)
    try:
        actions = draw_actions(venv.single_action_space, (warmup + steps) * num_envs, seed).reshape(
            warmup + steps, num_envs, -1
        )
        venv.reset(seed=seed)
        for a in actions[:warmup]:
            venv.step(a)
        t0 = time.perf_counter()
        for a in actions[warmup:]:
            venv.step(a)
        elapsed = time.perf_counter() - t0
    finally:
        venv.close()
    return {
        "env_id": env_id,
        "control_type": control_type,
        "num_envs": num_envs,
        "vectorization_mode": "async",
        "env_steps_per_s": steps * num_envs / elapsed,
    }


def measure_fetch(steps: int, warmup: int, repeats: int, seed: int) -> dict[str, Any] | None:
    if not FETCH_PYTHON.exists():
        print(f"(no {FETCH_PYTHON.relative_to(ROOT)}: Fetch not measured; see benchmarks/setup_fetch_venv.sh)")
        return None
    cmd = [str(FETCH_PYTHON), str(FETCH_SCRIPT), "--json", f"--steps={steps}", f"--warmup={warmup}"]
    cmd += [f"--repeats={repeats}", f"--seed={seed}"]
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    out = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env, cwd=str(ROOT), timeout=1800)
    if out.returncode != 0:
        print(f"(Fetch benchmark failed, rc={out.returncode}):\n{out.stderr[-2000:]}")
        return None
    return json.loads(out.stdout.strip().splitlines()[-1])


def profile(env_id: str, control_type: str, steps: int, seed: int, top: int = 30) -> None:
    env = gymnasium.make(env_id, control_type=control_type)
    actions = draw_actions(env.action_space, steps, seed)
    env.reset(seed=seed)
    prof = cProfile.Profile()
    prof.enable()
    for a in actions:
        _, _, te, tr, _ = env.step(a)
        if te or tr:
            env.reset()
    prof.disable()
    stats = pstats.Stats(prof).strip_dirs().sort_stats("tottime")
    print(f"cProfile of {steps} steps of {env_id} ({control_type}), sorted by own time:")
    stats.print_stats(top)


def markdown(result: dict[str, Any]) -> str:
    fetch = result.get("fetch")
    lines = [
        f"{result['machine']['label']}, `{result['command']}`",
        "",
        "| env | control | steps/s | physics limit [steps/s] | Python overhead (paired median) | vs Fetch |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for r in result["envs"]:
        ratio = f"{r['steps_per_s'] / fetch['steps_per_s']:.1f}x" if fetch else "-"
        lines.append(
            f"| {r['env_id']} | {r['control_type']} | {r['steps_per_s']:,.0f} | "
            f"{r['physics_limit_steps_per_s']:,.0f} | {100 * r['python_overhead']:.0f} % "
            f"({100 * r['python_overhead_paired_median']:.0f} %) | {ratio} |"
        )
    if fetch:
        lines.append(
            f"| {fetch['env_id']} (gymnasium-robotics {fetch['versions']['gymnasium_robotics']}, "
            f"mujoco {fetch['versions']['mujoco']}) | mocap | {fetch['steps_per_s']:,.0f} | "
            f"{fetch['physics_limit_steps_per_s']:,.0f} | {100 * fetch['python_overhead']:.0f} % "
            f"({100 * fetch['python_overhead_paired_median']:.0f} %) | 1.0x |"
        )
    if result["vec"]:
        lines += ["", "| env | control | make_vec async workers | env steps/s |", "|---|---|---:|---:|"]
        for r in result["vec"]:
            lines.append(f"| {r['env_id']} | {r['control_type']} | {r['num_envs']} | {r['env_steps_per_s']:,.0f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="gantry-env throughput vs the physics limit (and Fetch)")
    p.add_argument("--steps", type=int, default=1500, help="timed steps per env and pass")
    p.add_argument("--warmup", type=int, default=300)
    p.add_argument("--repeats", type=int, default=5, help="interleaved env/physics passes; best kept")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--ids", nargs="*", default=list(gantry_env.ENV_IDS))
    p.add_argument("--control-types", nargs="*", default=None, help="default: every control type of each id")
    p.add_argument("--vec-ids", nargs="*", default=["GantryReach-v0", "GantryPickAndPlace-v0"])
    p.add_argument("--vec-steps", type=int, default=1500)
    p.add_argument("--no-fetch", action="store_true")
    p.add_argument("--quick", action="store_true", help="1000 steps, 2 repeats, 500 vec steps")
    p.add_argument(
        "--out", type=Path, default=default_out("throughput"), help="JSON result file (default: %(default)s)"
    )
    p.add_argument("--no-write", action="store_true", help="do not write the JSON file")
    p.add_argument("--profile", metavar="ENV_ID", help="cProfile one env instead (with --control-type)")
    p.add_argument("--control-type", default="ee")
    args = p.parse_args(argv)
    if args.quick:
        args.steps, args.repeats, args.vec_steps = 1000, 2, 500
    if args.profile:
        profile(args.profile, args.control_type, args.steps, args.seed)
        return 0

    started = time.time()
    envs = []
    for env_id in args.ids:
        for ct in args.control_types or control_types_of(env_id):
            if ct not in control_types_of(env_id):
                continue
            r = measure_env(env_id, ct, args.steps, args.warmup, args.repeats, args.seed)
            envs.append(r)
            print(
                f"{env_id:28s} {ct:6s} {r['steps_per_s']:8,.0f} steps/s  physics limit "
                f"{r['physics_limit_steps_per_s']:8,.0f}  overhead {100 * r['python_overhead']:4.0f} %",
                flush=True,
            )
    vec = []
    for env_id in args.vec_ids:
        for n in (1, 2):
            r = measure_vec(env_id, "ee", n, args.vec_steps, min(args.warmup, 100), args.seed)
            vec.append(r)
            print(f"{env_id:28s} ee     make_vec async x{n}: {r['env_steps_per_s']:8,.0f} env steps/s", flush=True)
    fetch = None if args.no_fetch else measure_fetch(args.steps, args.warmup, args.repeats, args.seed)
    if fetch:
        print(
            f"{fetch['env_id']:28s} mocap  {fetch['steps_per_s']:8,.0f} steps/s  physics limit "
            f"{fetch['physics_limit_steps_per_s']:8,.0f}  overhead {100 * fetch['python_overhead']:4.0f} %"
        )
    result: dict[str, Any] = {
        "command": command_line("benchmarks.throughput", argv),
        "date": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        "duration_s": None,
        "machine": {
            "label": machine_label(),
            "platform": platform.platform(),
            "processor": platform.processor(),
            "cpu_count": os.cpu_count(),
            "load_average_at_end": None,
            "note": f"best of {args.repeats} interleaved passes kept",
        },
        "versions": {
            "python": platform.python_version(),
            "mujoco": mujoco.__version__,
            "gymnasium": gymnasium.__version__,
            "gantry_env": gantry_env.__version__,
            "numpy": np.__version__,
        },
        "config": {"steps": args.steps, "warmup": args.warmup, "repeats": args.repeats, "seed": args.seed},
        "goals": {"python_overhead_ee_max": OVERHEAD_GOAL, "ratio_vs_fetch_min": FETCH_RATIO_GOAL},
        "envs": envs,
        "vec": vec,
        "fetch": fetch,
    }
    if fetch:
        for r in envs:
            r["ratio_vs_fetch"] = r["steps_per_s"] / fetch["steps_per_s"]
    result["duration_s"] = round(time.time() - started, 1)
    result["machine"]["load_average_at_end"] = os.getloadavg()
    print()
    print(markdown(result))
    if not args.no_write:
        print(f"\nwrote {write_json_atomic(args.out, result)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
