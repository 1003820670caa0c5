"""Speed of the analytic kinematics against MuJoCo, on the same machine, in one run.

    .venv/bin/python -m benchmarks.kinematics_speed [--n 10000] [--repeats 7] [--out PATH]

Measures, per configuration:

- batch: one call ``fk_and_jacobian(Q)`` with Q of shape (N, 8) (tcp pose + (6, 8) world Jacobian);
- MuJoCo: a Python loop over the same N configurations on ``assets/scene.xml``: write qpos (by joint
  name), ``mj_kinematics``, ``mj_comPos`` (mj_jacSite needs cdof/subtree_com), ``mj_jacSite`` of the
  tcp, copy pose and the 8 Jacobian columns into preallocated arrays (the same outputs);
- single: one call ``fk_and_jacobian(q)`` with q of shape (8,), and one MuJoCo loop iteration;
- the 4x4-matrix reference implementation (kinematics._reference_fk_and_jacobian), for comparison.

Each timing is repeated; the table gives the best and the median of the repeats (best-of is the
least noisy estimate of the cost, the median shows the noise). Targets: batch
at least 3x faster per configuration than the MuJoCo loop; a single call at most 20 us. Results go to
``--out`` (default ``outputs/benchmarks/kinematics_speed.json``; the committed
``benchmarks/results/kinematics_speed.json`` when named), atomically.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from benchmarks import default_out
from benchmarks.machine import table_header
from gantry_env.fileio import write_json_atomic
from gantry_env.kinematics import forward as K
from gantry_env.model.assets import assets_dir
from gantry_env.model.constants import JOINTS, Q_LOWER, Q_UPPER, SCENE_XML, SITE_TCP

TARGET_BATCH_SPEEDUP = 3.0  # batch per config at least this many times faster than the MuJoCo loop
TARGET_SINGLE_US = 20.0  # one fk + jacobian call [us]


def _time(fn: Callable[[], object], number: int, repeats: int) -> tuple[float, float]:
    """(best, median) seconds per call of fn over ``repeats`` runs of ``number`` calls."""
    fn()  # warm up
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter() - t0) / number)
    return min(runs), statistics.median(runs)


def _as_slice(adr: np.ndarray) -> slice | np.ndarray:
    """``adr`` as a slice where it is a contiguous increasing range, else unchanged."""
    if len(adr) and np.array_equal(adr, np.arange(adr[0], adr[0] + len(adr))):
        return slice(int(adr[0]), int(adr[0]) + len(adr))
    return adr


class MujocoLoop:
    """fk + world Jacobian of the tcp by MuJoCo, one configuration at a time."""

    def __init__(self) -> None:
        self.model = mujoco.MjModel.from_xml_path(str(assets_dir() / SCENE_XML))
        self.data = mujoco.MjData(self.model)
        self.qadr = np.array([self.model.joint(n).qposadr[0] for n in JOINTS])  # (8,)
        self.dadr = np.array([self.model.joint(n).dofadr[0] for n in JOINTS])  # (8,)
        # Contiguous addresses (they are, for this model) become slices: cheaper than fancy indexing,
        # so the MuJoCo loop is as lean as it can be in Python.
        self.qsel = _as_slice(self.qadr)
        self.dsel = _as_slice(self.dadr)
        self.site = self.model.site(SITE_TCP).id
        self.jacp = np.zeros((3, self.model.nv))
        self.jacr = np.zeros((3, self.model.nv))

    def __call__(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m, d, s, jacp, jacr, qadr, dadr = (
            self.model, self.data, self.site, self.jacp, self.jacr, self.qsel, self.dsel,
        )  # fmt: skip
        n = Q.shape[0]
        T = np.zeros((n, 4, 4))
        T[:, 3, 3] = 1.0
        J = np.empty((n, 6, 8))
        for i in range(n):
            d.qpos[qadr] = Q[i]
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_jacSite(m, d, jacp, jacr, s)
            T[i, :3, :3] = d.site_xmat[s].reshape(3, 3)
            T[i, :3, 3] = d.site_xpos[s]
            J[i, :3] = jacp[:, dadr]
            J[i, 3:] = jacr[:, dadr]
        return T, J


def run(n: int, repeats: int) -> dict:
    rng = np.random.default_rng(0)
    Q = rng.uniform(Q_LOWER, Q_UPPER, size=(n, len(JOINTS)))  # (n, 8)
    q1 = Q[0].copy()  # (8,)
    mj = MujocoLoop()

    # Same outputs?
    T_a, J_a = K.fk_and_jacobian(Q)
    T_m, J_m = mj(Q)
    max_diff = float(max(np.abs(T_a - T_m).max(), np.abs(J_a - J_m).max()))

    n_mj = max(1, min(n, 20000))
    Q_mj = Q[:n_mj]
    rows = {}
    best, med = _time(lambda: K.fk_and_jacobian(Q), 1, repeats)
    rows["batch fk_and_jacobian"] = (best / n, med / n)
    best, med = _time(lambda: K._reference_fk_and_jacobian(Q), 1, repeats)
    rows["batch, 4x4 reference implementation"] = (best / n, med / n)
    best, med = _time(lambda: mj(Q_mj), 1, repeats)
    rows["MuJoCo loop (kinematics + comPos + jacSite)"] = (best / n_mj, med / n_mj)
    rows["single fk_and_jacobian(q)"] = _time(lambda: K.fk_and_jacobian(q1), 2000, repeats)
    rows["single fk(q)"] = _time(lambda: K.fk(q1), 2000, repeats)
    rows["single, 4x4 reference implementation"] = _time(lambda: K._reference_fk_and_jacobian(q1), 2000, repeats)
    Q1 = q1[None]
    rows["single MuJoCo (one loop iteration)"] = _time(lambda: mj(Q1), 2000, repeats)

    mj_best = rows["MuJoCo loop (kinematics + comPos + jacSite)"][0]
    speedup = mj_best / rows["batch fk_and_jacobian"][0]
    speedup_med = rows["MuJoCo loop (kinematics + comPos + jacSite)"][1] / rows["batch fk_and_jacobian"][1]
    single_us = rows["single fk_and_jacobian(q)"][0] * 1e6
    return {
        "n_configs": n,
        "repeats": repeats,
        "max_abs_diff_analytic_vs_mujoco": max_diff,
        "us_per_config": {k: {"best": v[0] * 1e6, "median": v[1] * 1e6} for k, v in rows.items()},
        "batch_speedup_vs_mujoco_best": speedup,
        "batch_speedup_vs_mujoco_median": speedup_med,
        "single_call_us_best": single_us,
        "targets": {
            "batch_speedup_min": TARGET_BATCH_SPEEDUP,
            "single_call_us_max": TARGET_SINGLE_US,
            "batch_met": bool(speedup >= TARGET_BATCH_SPEEDUP),
            "single_met": bool(single_us <= TARGET_SINGLE_US),
        },
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "cpu_count": os.cpu_count(),
            "python": platform.python_version(),
            "numpy": np.__version__,
            "mujoco": mujoco.__version__,
        },
    }


def table(res: dict) -> str:
    lines = ["| what | best (us / config) | median (us / config) |", "| --- | ---: | ---: |"]
    for k, v in res["us_per_config"].items():
        lines.append(f"| {k} | {v['best']:.3f} | {v['median']:.3f} |")
    t = res["targets"]
    lines.append("")
    lines.append(
        f"Batch (N = {res['n_configs']}) vs MuJoCo loop: {res['batch_speedup_vs_mujoco_best']:.1f}x faster "
        f"per configuration (best of {res['repeats']}; "
        f"{res['batch_speedup_vs_mujoco_median']:.1f}x by median), "
        f"target >= {t['batch_speedup_min']:.0f}x: {'met' if t['batch_met'] else 'NOT met'}. "
        f"Single call {res['single_call_us_best']:.1f} us, target <= {t['single_call_us_max']:.0f} us: "
        f"{'met' if t['single_met'] else 'NOT met'}. "
        f"Max |analytic - MuJoCo| over the batch: {res['max_abs_diff_analytic_vs_mujoco']:.1e}."
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=10000, help="configurations in the batch")
    ap.add_argument("--repeats", type=int, default=7, help="repeats of each timing (best and median)")
    ap.add_argument(
        "--out", type=Path, default=default_out("kinematics_speed"), help="JSON result file (default: %(default)s)"
    )
    args = ap.parse_args(argv)
    if args.n < 1 or args.repeats < 1:
        ap.error("--n and --repeats must be >= 1")
    res = run(args.n, args.repeats)
    print(table_header("benchmarks.kinematics_speed", argv))
    print(table(res))
    write_json_atomic(args.out, res)
    print(args.out)
    return res


if __name__ == "__main__":
    main()
