"""IK benchmark: success rate and time per solve on random reachable targets.

Run: ``.venv/bin/python -m benchmarks.ik_benchmark [--n 10000] [--seed 0]``.

Targets are ``fk(q)`` of joint vectors drawn uniformly within the joint ranges (seeded), so every
target is reachable. Each is solved from home; a solve counts as a success only if the solver says
``converged`` *and* the errors recomputed here with the forward kinematics are within 1e-6 m and
1e-6 rad with ``q`` inside the ranges. Times are wall-clock per call (``time.perf_counter``), one
core: they are noisy, the numbers are what was measured. The printed table is headed by the machine
and the command; results go to ``--out`` (default
``outputs/benchmarks/ik.json``; the committed ``benchmarks/results/ik.json`` when named), atomically.

Rows:
- ``gantry_ik`` pose / position: the 8-DOF solver (closed-form search + DLS polish + fallbacks).
- ``arm_ik dls`` (closed-form seed + DLS polish), ``arm_ik dls init=q0`` (pure DLS from home) and
  ``arm_ik report`` (the report's plain-inverse method along a straight path) on random arm poses
  T_0_6; the last two are purely local Jacobian methods, run on ``--slow-n`` targets.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from benchmarks import default_out
from benchmarks.machine import table_header
from gantry_env import kinematics as K
from gantry_env.fileio import write_json_atomic as _write_json_atomic
from gantry_env.kinematics import ik
from gantry_env.model import constants as C
from gantry_env.rotations import rotation_error

TOL = 1e-6  # [m] and [rad]
TARGET_SUCCESS = 0.999
TARGET_MEDIAN_MS = 0.5


def _run(
    solve: Callable[[np.ndarray], ik.IKResult],
    targets: np.ndarray,
    fk: Callable[[np.ndarray], np.ndarray],
    lo: np.ndarray,
    hi: np.ndarray,
) -> dict[str, float | int]:
    for t in targets[:20]:  # warm-up (imports, caches)
        solve(t)
    times, iters = np.empty(len(targets)), np.empty(len(targets))
    claimed = verified = 0
    for k, t in enumerate(targets):
        t0 = time.perf_counter()
        res = solve(t)
        times[k] = time.perf_counter() - t0
        iters[k] = res.iterations
        T = fk(np.asarray(res.q))
        if t.shape == (4, 4):
            pos, rot = float(np.linalg.norm(T[:3, 3] - t[:3, 3])), rotation_error(t[:3, :3], T[:3, :3])
        else:
            pos, rot = float(np.linalg.norm(T[:3, 3] - t)), 0.0
        ok = pos <= TOL and rot <= TOL and bool(np.all(res.q >= lo) and np.all(res.q <= hi))
        claimed += res.converged
        verified += res.converged and ok
        if res.converged and not ok:
            print(f"  !! solver claimed convergence it did not reach: pos {pos:.3g} m, rot {rot:.3g} rad")
    ms = 1e3 * times
    return {
        "n": len(targets),
        "success_rate": verified / len(targets),
        "claimed_converged": claimed,
        "false_claims": claimed - verified,
        "median_ms": float(np.median(ms)),
        "p95_ms": float(np.percentile(ms, 95)),
        "mean_ms": float(ms.mean()),
        "max_ms": float(ms.max()),
        "iterations_mean": float(iters.mean()),
        "iterations_p95": float(np.percentile(iters, 95)),
        "iterations_max": int(iters.max()),
        "frac_with_iterations": float((iters > 0).mean()),
    }


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.ik_benchmark", description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=10_000, help="random targets per fast row (default 10000)")
    ap.add_argument(
        "--slow-n",
        type=int,
        default=None,
        help="targets for the pure-Jacobian arm rows (default min(n, 2000))",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=default_out("ik"), help="JSON result file (default: %(default)s)")
    args = ap.parse_args(argv)
    if args.n < 1:
        ap.error("--n must be >= 1")
    slow_n = min(args.n, 2000) if args.slow_n is None else args.slow_n
    rng = np.random.default_rng(args.seed)
    q8 = rng.uniform(C.Q_LOWER, C.Q_UPPER, size=(args.n, 8))  # (n, 8)
    T8 = K.fk(q8)  # (n, 4, 4) T_world_tcp
    q6 = rng.uniform(C.ARM_LOWER, C.ARM_UPPER, size=(args.n, 6))
    T6 = K.arm_fk(q6)  # (n, 4, 4) T_0_6
    q_home_arm = ik.Q_HOME[2:].copy()
    lo8, hi8 = np.asarray(C.Q_LOWER), np.asarray(C.Q_UPPER)
    lo6, hi6 = np.asarray(C.ARM_LOWER), np.asarray(C.ARM_UPPER)

    rows: dict[str, dict[str, float | int]] = {}
    t_start = time.time()
    print(table_header("benchmarks.ik_benchmark", argv))
    print(f"IK benchmark: {args.n} random reachable targets (seed {args.seed}), from home, tol {TOL:g} m/rad")
    rows["gantry_ik pose"] = _run(lambda t: ik.gantry_ik(t), T8, K.fk, lo8, hi8)
    rows["gantry_ik position"] = _run(lambda t: ik.gantry_ik(t), T8[:, :3, 3].copy(), K.fk, lo8, hi8)
    rows["arm_ik dls"] = _run(lambda t: ik.arm_ik(t, q_home_arm), T6, K.arm_fk, lo6, hi6)
    rows["arm_ik dls init=q0"] = _run(lambda t: ik.arm_ik(t, q_home_arm, init="q0"), T6[:slow_n], K.arm_fk, lo6, hi6)
    rows["arm_ik report"] = _run(lambda t: ik.arm_ik(t, q_home_arm, method="report"), T6[:slow_n], K.arm_fk, lo6, hi6)
    wall = time.time() - t_start

    head = (
        f"{'solver':22s} {'n':>6s} {'success':>9s} {'median ms':>10s} {'p95 ms':>8s} {'max ms':>8s} "
        f"{'iters mean':>11s} {'iters max':>10s}"
    )
    print(head)
    print("-" * len(head))
    for name, r in rows.items():
        print(
            f"{name:22s} {r['n']:6d} {100 * r['success_rate']:8.2f}% {r['median_ms']:10.3f} "
            f"{r['p95_ms']:8.3f} {r['max_ms']:8.2f} {r['iterations_mean']:11.2f} {r['iterations_max']:10d}"
        )
    g = rows["gantry_ik pose"]
    ok = g["success_rate"] >= TARGET_SUCCESS and g["median_ms"] <= TARGET_MEDIAN_MS and g["false_claims"] == 0
    print(
        f"gantry_ik pose: success {100 * g['success_rate']:.2f}% (target >= {100 * TARGET_SUCCESS:.1f}%), "
        f"median {g['median_ms']:.3f} ms (target <= {TARGET_MEDIAN_MS} ms): {'PASS' if ok else 'FAIL'}"
    )
    data = {
        "benchmark": "ik",
        "date_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "n": args.n,
        "slow_n": slow_n,
        "seed": args.seed,
        "tolerance_m_rad": TOL,
        "targets": {"success_rate": TARGET_SUCCESS, "median_ms": TARGET_MEDIAN_MS},
        "pass": bool(ok),
        "wall_s": wall,
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "platform": platform.platform(),
            "cpu_count": os.cpu_count(),
            "loadavg": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        },
        "rows": rows,
    }
    _write_json_atomic(args.out, data)
    print(f"wrote {args.out}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
