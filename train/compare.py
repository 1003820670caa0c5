"""Compare the scripted controller and every trained policy on the same held-out seeds.

    python -m train.compare                      # runs/*/policy.zip, 200 episodes, seeds 10000..10199
    python -m train.compare --episodes 50 --out outputs/compare50

For each env id that has trained policies (``runs/NAME/policy.zip`` + ``policy.json``), the scripted
Jacobian-IK controller and each policy run through ``gantry_env.evaluation.evaluate_policy`` on
seeds ``--seed .. --seed + episodes - 1`` (never used in training: training uses the env's own
seeding, validation 20000..). Writes ``comparison.md`` (table), ``comparison.json``, ``success.png``
(bar chart with 95% intervals) and ``curves.png`` (learning curves from each run's curve.json:
success vs env steps, teacher steps included) under ``--out`` (default ``outputs/compare``, git-ignored),
and the results file ``--results`` (default ``training.json`` there). The committed comparisons
(``runs/compare*/``, ``benchmarks/results/training*.json``) are rewritten only when named: the docs
list each one's command (``make docs``).

Several training seeds of one configuration: runs named ``NAME_s0``, ``NAME_s1``, ... (the suffix
``_s<seed>``) form one row ``NAME``: each seed's policy is evaluated on the same held-out seeds, the
row's success is the mean over training seeds with a 95 % interval across them (Student's t; and the
interquartile mean, rliable's IQM, from 5 seeds on), and its learning curve is the mean with a band
(min..max over the seeds). The table says how many seeds each row has.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np

from gantry_env.errors import did_you_mean
from gantry_env.evaluation import evaluate_policy
from gantry_env.fileio import savefig_atomic, write_atomic, write_json_atomic
from train import cli
from train.sb3io import load_sb3_model, software_versions

SEED_SUFFIX = re.compile(r"^(?P<name>.+)_s(?P<seed>\d+)$")  # runs NAME_s0, NAME_s1, ...: one row NAME
#: Student's t quantile 0.975 for 1..30 degrees of freedom (a 95 % interval across seeds)
T975 = (
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
    2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
)  # fmt: skip
Z975 = 1.959964  # the normal quantile


def t975(df: int) -> float:
    """Student's t quantile 0.975 at ``df`` >= 1 degrees of freedom: the table to 30, then the Cornish-Fisher
    expansion in 1/df (2.021 at 40, 2.000 at 60: within 0.001 of the exact quantile there)."""
    if df < 1:
        raise ValueError(f"degrees of freedom must be >= 1; got {df}")
    if df <= len(T975):
        return T975[df - 1]
    z = Z975
    return z + (z**3 + z) / (4 * df) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2)


def group_name(d: Path) -> str:
    """The row a run belongs to: ``NAME`` for ``NAME_s<seed>``, else the run's own name."""
    m = SEED_SUFFIX.match(d.name)
    return m.group("name") if m else d.name


def across_seeds(values: list[float]) -> dict[str, Any]:
    """Mean over training seeds, its 95 % t-interval (None for one seed) and the IQM (5 or more seeds)."""
    x = np.asarray(values, dtype=np.float64)
    n = len(x)
    mean = float(x.mean())
    ci = None
    if n >= 2:
        half = t975(n - 1) * float(x.std(ddof=1)) / math.sqrt(n)
        ci = [max(0.0, mean - half), min(1.0, mean + half)]
    iqm = None
    if n >= 5:  # rliable's interquartile mean: the mean of the middle 50 % (trimmed 25 % each side)
        xs = np.sort(x)
        k = int(math.floor(0.25 * n))
        iqm = float(xs[k : n - k].mean())
    return {"n_seeds": n, "mean": mean, "ci95": ci, "iqm": iqm, "per_seed": x.tolist()}


def find_runs(runs_dir: Path, names: list[str] | None = None) -> list[tuple[Path, dict[str, Any]]]:
    out = []
    for meta_path in sorted(runs_dir.glob("*/policy.json")):
        if names and meta_path.parent.name not in names:
            continue
        if (meta_path.parent / "policy.zip").exists():
            out.append((meta_path.parent, json.loads(meta_path.read_text())))
    return out


def _row(label: str, r: Any, meta: dict[str, Any] | None) -> dict[str, Any]:
    s = r.steps_to_success
    return {
        "policy": label,
        "env_id": r.env_id,
        "control_type": r.control_type,
        "success_rate": r.success_rate,
        "ci95": list(r.success_rate_ci95),
        "success_any_rate": r.success_any_rate,
        "steps_to_success_median": s.get("median"),
        "final_distance_mean": r.final_distance.get("mean"),
        "final_distance_median": r.final_distance.get("median"),
        "tcp_path_length_mean": r.tcp_path_length.get("mean"),
        "action_smoothness": r.action_smoothness,
        "episodes": r.episodes,
        "seeds": [r.seed, r.seed + r.episodes - 1],
        "train_env_steps": None if meta is None else meta.get("env_steps_used"),
        "teacher_env_steps": None if meta is None else meta.get("teacher_env_steps"),
        "train_wall_s": None if meta is None else meta.get("wall_s"),
        "command": None if meta is None else meta.get("command"),
    }


def _group_row(name: str, seed_rows: list[dict[str, Any]]) -> dict[str, Any]:
    """One row for the training seeds of a configuration: means, the success across seeds, each seed's row."""
    stats = across_seeds([r["success_rate"] for r in seed_rows])
    row = dict(seed_rows[0])

    def mean_of(key: str) -> float | None:
        v = [r[key] for r in seed_rows if r[key] is not None]
        return float(np.mean(v)) if v else None

    for key in (
        "success_any_rate",
        "steps_to_success_median",
        "final_distance_mean",
        "final_distance_median",
        "tcp_path_length_mean",
        "action_smoothness",
        "train_env_steps",
        "teacher_env_steps",
        "train_wall_s",
    ):
        row[key] = mean_of(key)
    for key in ("train_env_steps", "teacher_env_steps"):
        row[key] = None if row[key] is None else int(round(row[key]))
    row.update(policy=name, success_rate=stats["mean"], ci95=stats["ci95"] or row["ci95"], seeds_stats=stats,
               n_seeds=stats["n_seeds"], ci_across="training seeds" if stats["ci95"] else "episodes",
               runs=[r["policy"] for r in seed_rows], per_seed=seed_rows)  # fmt: skip
    return row


def _fmt(x: Any, nd: int = 3) -> str:
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "-"
    return f"{x:.{nd}f}" if isinstance(x, float) else str(x)


def markdown(rows: list[dict[str, Any]], episodes: int, seed: int) -> str:
    lines = [
        f"Held-out seeds {seed}..{seed + episodes - 1} ({episodes} episodes per policy; success = "
        "`is_success` on the last step of the episode). A row of several training seeds: the mean over the "
        "seeds and the 95% interval across them (Student's t; IQM from 5 seeds); one seed: the Wilson "
        "interval over the episodes.",
        "",
        "| env | policy | training seeds | success (95% CI) | steps to success (median) | final distance [m] (mean) | "
        "tcp path [m] | smoothness mean\\|a_t-a_t-1\\| | training env steps (teacher) | training wall [min] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lo, hi = r["ci95"]
        steps = "-" if r["train_env_steps"] is None else f"{r['train_env_steps']:,} ({r['teacher_env_steps']:,})"
        wall = "-" if r["train_wall_s"] is None else f"{r['train_wall_s'] / 60:.1f}"
        n = r.get("n_seeds", 1 if r["train_env_steps"] is not None else None)
        seeds = "-" if n is None else str(n)
        success = f"{r['success_rate']:.3f} ({lo:.2f}-{hi:.2f})"
        if r.get("seeds_stats", {}).get("iqm") is not None:
            success += f", IQM {r['seeds_stats']['iqm']:.3f}"
        lines.append(
            f"| {r['env_id']} | {r['policy']} | {seeds} | {success} | "
            f"{_fmt(r['steps_to_success_median'], 0)} | {_fmt(r['final_distance_mean'], 4)} | "
            f"{_fmt(r['tcp_path_length_mean'], 2)} | {_fmt(r['action_smoothness'], 3)} | {steps} | {wall} |"
        )
    return "\n".join(lines) + "\n"


def bar_chart(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    envs = sorted({r["env_id"] for r in rows})
    fig, axes = _panels(plt, len(envs), (5.5, 4.5))
    for ax, env_id in zip(axes, envs, strict=False):
        rs = [r for r in rows if r["env_id"] == env_id]
        x = np.arange(len(rs))
        y = np.array([r["success_rate"] for r in rs])
        err = np.array([[r["success_rate"] - r["ci95"][0], r["ci95"][1] - r["success_rate"]] for r in rs]).T
        colors = ["0.5"] + ["C0"] * (len(rs) - 1)
        ax.bar(x, y, yerr=err, capsize=4, color=colors)
        ax.hlines(y, x - 0.4, x + 0.4, colors=colors, linewidth=2.5)  # a bar of 0.000 is a line, not nothing
        for xi, yi, hi in zip(x, y, err[1], strict=True):
            ax.text(xi, yi + hi + 0.015, f"{yi:.3f}", ha="center", va="bottom", fontsize=8)
        ax.set_xticks(x, [r["policy"] for r in rs], rotation=20, ha="right", fontsize=8)
        ax.set_ylim(-0.02, 1.1)
        ax.set_ylabel("success rate (held-out seeds)")
        ax.set_title(env_id)
    fig.tight_layout()
    _save_fig(fig, path)


def curves(runs: list[tuple[Path, dict[str, Any]]], path: Path, extra_dirs: list[Path] | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    items = [(d, m) for d, m in runs]
    for d in extra_dirs or []:  # runs still going (curve.json, no policy.json yet), where their env is known
        if (d / "curve.json").exists() and all(d != x for x, _ in items) and (env := _guess_env(d)) is not None:
            items.append((d, {"env_id": env}))
    envs = sorted({m.get("env_id", "?") for _, m in items})
    if not envs:
        return
    fig, axes = _panels(plt, len(envs), (6, 4))
    for ax, env_id in zip(axes, envs, strict=False):
        groups: dict[str, list[Path]] = {}
        for d, m in items:
            if m.get("env_id") == env_id and (d / "curve.json").exists():
                groups.setdefault(group_name(d), []).append(d)
        for name, dirs in groups.items():
            cs = [json.loads((d / "curve.json").read_text()) for d in dirs]
            if len(cs) == 1:
                ax.plot([r["env_steps"] for r in cs[0]], [r["success_rate"] for r in cs[0]], marker="o", ms=3,
                        label=dirs[0].name)  # fmt: skip
                continue
            # several seeds: on the steps every seed reached, each seed's curve interpolated there
            grid = np.unique(np.concatenate([[r["env_steps"] for r in c] for c in cs]))
            grid = grid[grid <= min(c[-1]["env_steps"] for c in cs)]
            ys = np.array([np.interp(grid, [r["env_steps"] for r in c], [r["success_rate"] for r in c]) for c in cs])
            (line,) = ax.plot(grid, ys.mean(axis=0), label=f"{name} (mean of {len(cs)} seeds, band min..max)")
            ax.fill_between(grid, ys.min(axis=0), ys.max(axis=0), color=line.get_color(), alpha=0.2)
        ax.set_xlabel("env steps (teacher demonstrations and DAgger rollouts included)")
        ax.set_ylabel("success rate (validation seeds)")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.set_title(env_id)
        ax.legend(fontsize=8)
    fig.tight_layout()
    _save_fig(fig, path)


#: panels per row of the figures (one panel per env id)
PANEL_COLUMNS = 3


def _panels(plt: Any, n: int, size: tuple[float, float]) -> tuple[Any, list[Any]]:
    """A figure of ``n`` panels, at most :data:`PANEL_COLUMNS` a row, each ``size`` inches; unused panels hidden."""
    cols = min(n, PANEL_COLUMNS)
    rows = -(-n // cols)
    fig, grid = plt.subplots(rows, cols, figsize=(size[0] * cols, size[1] * rows), squeeze=False)
    axes = list(grid.ravel())
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, axes[:n]


def _guess_env(d: Path) -> str | None:
    """The env id of a run without policy.json: its ``env_id`` file, else its checkpoint's state (None: unknown)."""
    if (d / "env_id").exists():
        return (d / "env_id").read_text().strip()
    state = d / "checkpoints" / "state.json"
    if state.exists():
        env = json.loads(state.read_text()).get("env_id")
        return env if isinstance(env, str) else None
    return None


def _save_fig(fig: Any, path: Path) -> None:
    savefig_atomic(fig, path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)


def build_parser() -> argparse.ArgumentParser:
    p = cli.parser("python -m train.compare", __doc__)
    p.add_argument("--runs", default="runs", help="folder of run directories (each with policy.zip + policy.json)")
    p.add_argument("--only", nargs="*", default=None, help="run names to include (default: all)")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--seed", type=int, default=10_000, help="first held-out seed")
    p.add_argument("--num-envs", type=int, default=1, help="worlds of the vector env per evaluation (same results)")
    p.add_argument("--out", default="outputs/compare", help="output folder (default: outputs/compare)")
    p.add_argument("--results", default=None, help="results JSON (default: training.json in --out)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.episodes < 1:
        print(f"error: --episodes must be >= 1; got {args.episodes}", file=sys.stderr)
        return 2
    runs_dir = Path(args.runs)
    if args.only:  # a misspelt name would drop its row silently
        unknown = [n for n in args.only if not (runs_dir / n).is_dir()]
        if unknown:
            have = sorted(d.name for d in runs_dir.iterdir() if d.is_dir()) if runs_dir.is_dir() else []
            hint = did_you_mean(unknown, have)
            msg = f"error: --only names no folder under {runs_dir}: {unknown}{hint}; the folders: {have}"
            print(msg, file=sys.stderr)
            return 2
    runs = find_runs(runs_dir, args.only)
    if not runs:
        print(f"error: no runs/*/policy.zip with policy.json under {runs_dir}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    by_env: dict[tuple[str, str], list[tuple[Path, dict[str, Any]]]] = {}
    for d, m in runs:
        by_env.setdefault((m["env_id"], m.get("control_type", "ee")), []).append((d, m))
    for (env_id, ct), items in sorted(by_env.items()):
        r = evaluate_policy(
            env_id, "scripted", episodes=args.episodes, seed=args.seed, control_type=ct, keep_episodes=False
        )
        rows.append(_row("scripted IK", r, None))
        print(f"{env_id} scripted: {r.success_rate:.3f}", flush=True)
        groups: dict[str, list[tuple[Path, dict[str, Any]]]] = {}
        for d, m in items:
            groups.setdefault(group_name(d), []).append((d, m))
        for name, members in groups.items():
            seed_rows = []
            for d, m in members:
                model, _ = load_sb3_model(d / "policy.zip", m.get("algo"))
                kw = {k: v for k, v in (m.get("env_kwargs") or {}).items() if k != "control_type"}
                r = evaluate_policy(env_id, model, episodes=args.episodes, seed=args.seed, control_type=ct,
                                    env_kwargs=kw, keep_episodes=False, num_envs=args.num_envs)  # fmt: skip
                seed_rows.append(_row(d.name, r, m))
                print(f"{env_id} {d.name}: {r.success_rate:.3f}", flush=True)
            rows.append(
                seed_rows[0] if len(seed_rows) == 1 and name == members[0][0].name else _group_row(name, seed_rows)
            )
    md = markdown(rows, args.episodes, args.seed)
    write_atomic(out / "comparison.md", md)
    write_json_atomic(out / "comparison.json", rows)
    bar_chart(rows, out / "success.png")
    extra = [x for x in runs_dir.iterdir() if x.is_dir() and (not args.only or x.name in args.only)]
    curves(runs, out / "curves.png", extra_dirs=extra)
    results = {
        "episodes": args.episodes,
        "seeds": [args.seed, args.seed + args.episodes - 1],
        "versions": software_versions(),
        "rows": rows,
    }
    write_json_atomic(args.results or out / "training.json", results)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
