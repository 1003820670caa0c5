"""Steps/s of the native vector env at N worlds (T threads or T worker processes) beside their physics limit.

``.venv/bin/python -m benchmarks.vector_throughput`` (part of ``make bench``). For each id, N in
``--num-envs`` and T in ``--threads``:

- env rate: ``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point",
  num_threads=T)`` stepped with seeded random actions (autoresets included), world-steps per second;
- physics limit: the same steps recorded once (each world's MuJoCo state before the step and the
  servo targets it set) and replayed on the same worlds and the same T threads, each thread looping
  over its own worlds with only ``mj_setState``, the 4-part target ramp and ``mujoco.mj_step`` (what
  the env cannot do without): the rate with zero Python cost in the command law, observation and reward;
- worker processes: the same worlds, actions and seeds with ``num_workers=T`` (T worker processes,
  each stepping its share of the worlds), against the same threaded physics limit, and the resident
  memory per world of either;
- env, physics and worker passes interleaved ``--repeats`` times, the best of each kept;
- beside them, in the same run: the single env (``gymnasium.make``, ``benchmarks.throughput``'s
  method) and, if its venv exists, gymnasium-robotics' FetchPickAndPlace-v4.

Results: ``--out`` (default ``outputs/benchmarks/vector_throughput.json``; the committed
``benchmarks/results/vector_throughput.json`` when named) and the Markdown table printed.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import gymnasium
import mujoco
import numpy as np

import gantry_env  # noqa: F401
from benchmarks import default_out
from benchmarks.machine import command_line, machine_label, table_header
from benchmarks.replay import STATE_KIND, draw_actions
from benchmarks.throughput import measure_env, measure_fetch
from gantry_env.envs.vector import GantryVectorEnv
from gantry_env.fileio import write_json_atomic

GOAL_OF_LIMIT = 0.80  # pick-and-place v1 ee, N = 32 and 256, 2 threads: env rate / threaded physics limit
GOAL_VS_SINGLE = 2.0  # and / single env rate


def rss_mb(pids: list[int]) -> float:
    """Resident memory [MB] of the processes ``pids`` (Linux ``/proc``; NaN elsewhere)."""
    total = 0.0
    for pid in pids:
        try:
            status = Path(f"/proc/{pid}/status").read_text()
        except OSError:
            return float("nan")
        total += next(int(line.split()[1]) for line in status.splitlines() if line.startswith("VmRSS:")) / 1024
    return total


def measure_vector(
    env_id: str, control_type: str, num_envs: int, threads: int, steps: int, warmup: int, repeats: int, seed: int
) -> list[dict[str, Any]]:
    """The threaded row (N worlds in this process on T threads) and the worker-process row (the same
    worlds in T worker processes), against the same physics limit, their passes interleaved."""
    rss0 = rss_mb([os.getpid()])
    venv = gymnasium.make_vec(
        env_id,
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        num_threads=threads,
        control_type=control_type,
    )
    assert isinstance(venv, GantryVectorEnv)
    mb_per_world = (rss_mb([os.getpid()]) - rss0) / num_envs
    procs = gymnasium.make_vec(
        env_id,
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        num_workers=threads,
        control_type=control_type,
    )
    assert isinstance(procs, GantryVectorEnv) and procs._workers is not None
    procs_mb_per_world = rss_mb([p.pid for p in procs._workers._procs if p.pid]) / num_envs
    worlds = venv.envs
    chunks = venv._chunks  # the worlds of each thread, as the env splits them
    n_ramp = worlds[0]._ramp_chunks
    sub = worlds[0].frame_skip // n_ramp
    parts = np.arange(1.0, n_ramp + 1.0)[:, None]
    actions = draw_actions(venv.single_action_space, (warmup + steps) * num_envs, seed).reshape(
        warmup + steps, num_envs, -1
    )
    size = mujoco.mj_stateSize(worlds[0].model, STATE_KIND)

    def run_procs() -> float:
        procs.reset(seed=seed)
        for a in actions[:warmup]:
            procs.step(a)
        t0 = time.perf_counter()
        for a in actions[warmup:]:
            procs.step(a)
        return time.perf_counter() - t0

    def run_env(record: bool) -> tuple[float, list[tuple[int, int, np.ndarray, np.ndarray]]]:
        venv.reset(seed=seed)
        for a in actions[:warmup]:
            venv.step(a)
        rec: list[tuple[int, int, np.ndarray, np.ndarray]] = []
        pre = np.empty((num_envs, size))
        t0 = time.perf_counter()
        for t, a in enumerate(actions[warmup:]):
            if record:
                for i, w in enumerate(worlds):
                    mujoco.mj_getState(w.model, w.data, pre[i], STATE_KIND)
                resetting = venv._autoreset.copy()
            venv.step(a)
            if record:
                for i, w in enumerate(worlds):
                    if not resetting[i]:  # a reset step has no physics to replay
                        rec.append((t, i, pre[i].copy(), w.data.ctrl.copy()))
        return time.perf_counter() - t0, rec

    _, recorded = run_env(record=True)
    by_step: list[list[tuple[int, np.ndarray, np.ndarray]]] = [[] for _ in range(steps)]
    for t, i, s, c in recorded:
        by_step[t].append((i, s, c))
    pool = ThreadPoolExecutor(threads) if threads > 1 else None
    owner = {i: k for k, c in enumerate(chunks) for i in c}

    def replay_chunk(items: list[tuple[int, np.ndarray, np.ndarray]]) -> None:
        for i, s, c in items:
            w = worlds[i]
            m, d = w.model, w.data
            mujoco.mj_setState(m, d, s, STATE_KIND)
            u_old = d.ctrl.copy()
            for u in u_old + ((c - u_old) / n_ramp) * parts:
                d.ctrl[:] = u
                mujoco.mj_step(m, d, nstep=sub)

    def run_physics() -> float:
        split = [[[x for x in items if owner[x[0]] == k] for k in range(len(chunks))] for items in by_step]
        t0 = time.perf_counter()
        for per_thread in split:
            if pool is None:
                replay_chunk(per_thread[0])
            else:
                for f in [pool.submit(replay_chunk, x) for x in per_thread]:
                    f.result()
        return time.perf_counter() - t0

    env_t, phys_t, procs_t = [], [], []
    for _ in range(repeats):
        env_t.append(run_env(record=False)[0])
        phys_t.append(run_physics())
        procs_t.append(run_procs())
    if pool is not None:
        pool.shutdown()
    venv.close()
    procs.close()
    phys_rate = len(recorded) / min(phys_t)  # world-steps with physics (resets excluded)
    rows = []
    for mode, times, mb in (("threads", env_t, mb_per_world), ("processes", procs_t, procs_mb_per_world)):
        env_rate = steps * num_envs / min(times)
        rows.append({
            "env_id": env_id,
            "control_type": control_type,
            "num_envs": num_envs,
            "mode": mode,
            "threads": threads,  # threads in this process, or worker processes
            "steps": steps,
            "env_steps_per_s": env_rate,
            "physics_limit_steps_per_s": phys_rate,  # the threaded limit of the same worlds, both rows
            "fraction_of_limit": env_rate / phys_rate,
            "memory_mb_per_world": mb,
        })  # fmt: skip
    return rows


def markdown(result: dict[str, Any]) -> str:
    lines = [
        "| env | control | N | on | env steps/s | physics limit [steps/s] | of the limit | vs single env | MB/world |",
        "|---|---|---:|---|---:|---:|---:|---:|---:|",
    ]
    for r in result["vector"]:
        single = result["single"][f"{r['env_id']}|{r['control_type']}"]["steps_per_s"]
        lines.append(
            f"| {r['env_id']} | {r['control_type']} | {r['num_envs']} | {r['threads']} {r['mode']} | "
            f"{r['env_steps_per_s']:,.0f} | {r['physics_limit_steps_per_s']:,.0f} | "
            f"{100 * r['fraction_of_limit']:.0f} % | {r['env_steps_per_s'] / single:.1f}x | "
            f"{r['memory_mb_per_world']:.1f} |"
        )
    for key, s in result["single"].items():
        env_id, ct = key.split("|")
        lines.append(
            f"| {env_id} single (`gymnasium.make`) | {ct} | 1 | 1 | {s['steps_per_s']:,.0f} | "
            f"{s['physics_limit_steps_per_s']:,.0f} | {100 * (1 - s['python_overhead']):.0f} % | 1.0x |"
        )
    fetch = result.get("fetch")
    if fetch:
        lines.append(
            f"| {fetch['env_id']} | mocap | 1 | 1 | {fetch['steps_per_s']:,.0f} | "
            f"{fetch['physics_limit_steps_per_s']:,.0f} | {100 * (1 - fetch['python_overhead']):.0f} % | - |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="native vector env: steps/s vs the threaded physics limit")
    p.add_argument("--ids", nargs="*", default=["GantryPickAndPlace-v0", "GantryPickAndPlace-v1"])
    p.add_argument("--control-type", default="ee")
    p.add_argument("--num-envs", nargs="*", type=int, default=[1, 4, 32, 256])
    p.add_argument("--threads", nargs="*", type=int, default=[1, 2])
    p.add_argument("--world-steps", type=int, default=4000, help="timed world-steps per configuration and pass")
    p.add_argument("--warmup", type=int, default=20)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-fetch", action="store_true")
    p.add_argument(
        "--out", type=Path, default=default_out("vector_throughput"), help="JSON result file (default: %(default)s)"
    )
    p.add_argument("--no-write", action="store_true", help="do not write the JSON file")
    args = p.parse_args(argv)
    rows, single = [], {}
    for env_id in args.ids:
        s = measure_env(env_id, args.control_type, 1500, 100, args.repeats, args.seed)
        single[f"{env_id}|{args.control_type}"] = s
        print(f"{env_id} single: {s['steps_per_s']:,.0f} steps/s", flush=True)
        for n in args.num_envs:
            for t in args.threads:
                if t > n:
                    continue
                steps = max(20, args.world_steps // n)
                for r in measure_vector(env_id, args.control_type, n, t, steps, args.warmup, args.repeats, args.seed):
                    rows.append(r)
                    print(
                        f"{env_id} N={n:3d} {t} {r['mode']:9s}: {r['env_steps_per_s']:8,.0f} steps/s, physics "
                        f"limit {r['physics_limit_steps_per_s']:8,.0f} ({100 * r['fraction_of_limit']:.0f} %)",
                        flush=True,
                    )
    fetch = None if args.no_fetch else measure_fetch(1500, 100, args.repeats, args.seed)
    result = {
        "command": command_line("benchmarks.vector_throughput", argv),
        "date": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        "machine": {"label": machine_label(), "cpu_count": os.cpu_count(), "platform": platform.platform()},
        "versions": {"python": platform.python_version(), "mujoco": mujoco.__version__},
        "goals": {
            "fraction_of_limit_min": GOAL_OF_LIMIT,
            "vs_single_min": GOAL_VS_SINGLE,
            "num_envs": [32, 256],
            "threads": 2,
        },
        "vector": rows,
        "single": single,
        "fetch": fetch,
    }
    print()
    print(table_header("benchmarks.vector_throughput", argv))
    print()
    print(markdown(result))
    if not args.no_write:
        print(f"\nwrote {write_json_atomic(args.out, result)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
