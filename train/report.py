"""Every results table of the docs, written from the committed data: ``make docs`` (``python -m train.report``).

A page holds a generated table between two markers::

    <!-- generated:NAME -->
    ...
    <!-- /generated:NAME -->

and ``python -m train.report`` rewrites what is between them in README.md and every ``docs/*.md`` with
:data:`TABLES` ``[NAME]`` (a block named ``compare...`` is the table of ``runs/<NAME>/comparison.json``,
one named ``obs-ID`` the observation layout of id ``ID``), leaving the rest of the page as it is. The
tables come from the registry (``gantry_env.registration``: ids, tasks, spaces, episode limits), the
compiled model, and the committed results: ``benchmarks/results/*.json``, ``docs/figures/*.json``,
``runs/compare*/comparison.json`` and ``runs/*/policy.json``. Every documented ``python -m`` command of
those pages must parse with its module's parser. ``--check`` writes nothing and exits with 1 when a
page is not what the generator writes (``tests/test_report.py`` checks the same).

Commands: each run's training command is the one its ``policy.json`` recorded, with the options that
today's defaults would set otherwise spelled out (:func:`reproduce_command`), so that the documented
command makes the committed run.
"""

from __future__ import annotations

import argparse
import json
import re
import shlex
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterable, Sequence
from functools import cache
from pathlib import Path
from typing import Any

from gantry_env.fileio import write_atomic
from train import cli

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"(<!-- generated:(?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- /generated:(?P=name) -->)", re.S)
OPEN = re.compile(r"<!-- generated:([\w-]+) -->")
HELD_OUT = [10_000, 10_199]  # the held-out seeds of every comparison
DASH = "–"


class ReportError(ValueError):
    """A page's markers or the data behind a table are not as the generator needs them."""


# ----------------------------------------------------------------------------------------------
# formatting
# ----------------------------------------------------------------------------------------------
def table(header: Sequence[str], rows: Iterable[Sequence[Any]], align: str | None = None) -> str:
    """A Markdown table; ``align``: one character per column, ``l`` or ``r`` (default: all left)."""
    rule = "|" + "|".join("---:" if a == "r" else "---" for a in (align or "l" * len(header))) + "|"
    lines = ["| " + " | ".join(header) + " |", rule]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def rate_ci(rate: float, ci: Sequence[float] | None, nd: int = 2) -> str:
    """``0.995 (0.97–1.00)``: a success rate and its 95 % interval."""
    return f"{rate:.3f}" if ci is None else f"{rate:.3f} ({ci[0]:.{nd}f}{DASH}{ci[1]:.{nd}f})"


def count(n: float | None) -> str:
    return DASH if n is None else f"{int(round(n)):,}"


def num(x: float | None, nd: int = 0, unit: str = "") -> str:
    return DASH if x is None else f"{x:,.{nd}f}{unit}"


def mm(x_m: float | None) -> str:
    """A distance [m] in millimetres: 2 significant digits under 10 mm, whole millimetres above."""
    if x_m is None:
        return DASH
    v = 1e3 * x_m
    return f"{v:.1f} mm" if v < 10 else f"{v:,.0f} mm"


def minutes(seconds: float | None) -> str:
    return DASH if seconds is None else f"{seconds / 60:.1f} min"


# ----------------------------------------------------------------------------------------------
# data
# ----------------------------------------------------------------------------------------------
def load(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as e:
        raise ReportError(f"{path}: {e}") from e


@cache
def comparisons(root: Path = ROOT) -> dict[str, list[dict[str, Any]]]:
    """``runs/<folder>/comparison.json`` of every committed ``train.compare`` output, by folder name."""
    return {p.parent.name: load(p) for p in sorted((root / "runs").glob("compare*/comparison.json"))}


@cache
def run_meta(name: str, root: Path = ROOT) -> dict[str, Any]:
    """``runs/<name>/policy.json``."""
    return load(root / "runs" / name / "policy.json")


def learned_rows(root: Path = ROOT) -> list[tuple[str, dict[str, Any]]]:
    """(comparison folder, row) of every learned policy's row (one run, or one row of its training seeds)."""
    return [(f, r) for f, rows in comparisons(root).items() for r in rows if r["policy"] != "scripted IK"]


def runs_of(row: dict[str, Any]) -> list[str]:
    """The runs behind a comparison row: its training seeds' runs, or the one run."""
    return list(row.get("runs") or [row["policy"]])


def policy_cell(row: dict[str, Any]) -> str:
    """The runs of a row: `` `runs/NAME` ``, or for training seeds the first run and the others' suffixes."""
    runs = runs_of(row)
    first = f"`runs/{runs[0]}`"
    return ", ".join([first, *(f"`{r.removeprefix(row['policy'])}`" for r in runs[1:])])


def method(meta: dict[str, Any]) -> str:
    """How a run was trained, in words, from its ``policy.json``."""
    algo, teacher = meta["algo"].upper(), meta["teacher"]
    her = (meta.get("hyperparams") or {}).get("replay_buffer_class") == "HerReplayBuffer"
    if teacher == "dagger":
        text = f"{algo} actor, DAgger from the scripted teacher"
    elif teacher == "bc":
        text = f"BC from the scripted teacher, then {algo}"
    elif teacher == "demos":
        text = f"{algo}{'+HER' if her else ''}, replay buffer pre-filled by the teacher"
    elif teacher.startswith("dataset:"):
        text = f"{algo}, BC from the dataset `{teacher.split(':', 1)[1]}`"
    else:
        text = f"{algo}{'+HER' if her else ''}, no teacher"
    features = ((meta.get("hyperparams") or {}).get("policy_kwargs") or {}).get("features_extractor_class")
    return text + (f", `{features}` features" if features else "")


def best_row(rows: list[tuple[str, dict[str, Any]]]) -> tuple[str, dict[str, Any]] | None:
    """The best of (folder, row)s: among the rows of several training seeds (else the one-run rows) the
    highest success; ties: the fewest env steps. None: no rows."""
    several = [(f, r) for f, r in rows if r.get("n_seeds", 1) > 1]
    pool = several or rows
    if not pool:
        return None
    return max(pool, key=lambda fr: (round(fr[1]["success_rate"], 6), -(fr[1]["train_env_steps"] or 0)))


def best_learned(env_id: str, root: Path = ROOT) -> tuple[str, dict[str, Any]] | None:
    """The headline row of an env id: :func:`best_row` of its learned rows on the held-out seeds."""
    return best_row([(f, r) for f, r in learned_rows(root) if r["env_id"] == env_id and r["seeds"] == HELD_OUT])


def seeds_text(n: int) -> str:
    """``1 seed``, ``3 seeds``."""
    return f"{n} seed{'s' * (n != 1)}"


def kept_policies(root: Path = ROOT) -> list[str]:
    """The runs whose ``policy.zip`` is committed: the first training seed of each headline row and the best
    policy per id of each one-run comparison, where it succeeds at all. Every other run (superseded or
    failed) keeps its ``policy.json``, ``curve.json`` and log, not its model."""
    import gantry_env

    kept = [runs_of(b[1])[0] for eid in gantry_env.ENV_IDS if (b := best_learned(eid, root)) is not None]
    for rows in comparisons(root).values():
        learned = [r for r in rows if r["policy"] != "scripted IK"]
        if not learned or any(r.get("n_seeds", 1) > 1 for r in learned):
            continue
        for env_id in dict.fromkeys(r["env_id"] for r in learned):
            best = max((r for r in learned if r["env_id"] == env_id), key=lambda r: r["success_rate"])
            kept.append(runs_of(best)[0])  # a run's name (a one-seed row NAME is the run NAME_s0)
    rate = {name: r["success_rate"] for _, r in learned_rows(root) for name in [r["policy"], *runs_of(r)]}
    return sorted({name for name in kept if rate.get(name, 0.0) > 0.0})


def kept_policies_block(root: Path = ROOT) -> str:
    """The committed policies, with the env id each was trained on."""
    rows = [[f"`runs/{name}/policy.zip`", f"`{run_meta(name, root)['env_id']}`", method(run_meta(name, root))]
            for name in kept_policies(root)]  # fmt: skip
    return table(["policy", "id", "method"], rows)


def scripted_result(env_id: str, control_type: str, root: Path = ROOT) -> dict[str, Any] | None:
    """The scripted controller's 1,000-episode result file of an id and control type, if committed."""
    path = root / "benchmarks" / "results" / "scripted" / f"{env_id}_{control_type}.json"
    return load(path) if path.is_file() else None


def scripted_held_out(env_id: str, root: Path = ROOT) -> dict[str, Any] | None:
    """The scripted controller's row on the held-out seeds, from the first comparison that has one."""
    for rows in comparisons(root).values():
        for r in rows:
            if r["policy"] == "scripted IK" and r["env_id"] == env_id and r["seeds"] == HELD_OUT:
                return r
    return None


def _task_text(text: str, threshold_mm: str) -> str:
    """A docstring's first sentence for a table cell: ``x`` as `x`, "the threshold" as its value."""
    first = " ".join(text.strip().split("\n\n")[0].split())
    first = re.split(r"(?<=[a-z)])[.;] ", first + " ")[0].rstrip(". ")
    first = first.replace("``distance_threshold``", threshold_mm).replace("the threshold", threshold_mm)
    return first.replace("``", "`")


# ----------------------------------------------------------------------------------------------
# tables: the environments
# ----------------------------------------------------------------------------------------------
def envs_table(root: Path = ROOT) -> str:
    """Every registered id: its task, spaces, episode limit, success rule, scripted and best learned success."""
    import gymnasium as gym

    import gantry_env
    from gantry_env.envs.robot import ACTION_SIZES
    from gantry_env.envs.tasks import Task
    from gantry_env.registration import ENV_SPECS, control_types_of, sparse_twin

    rows = []
    for eid in gantry_env.ENV_IDS:
        kwargs, limit = ENV_SPECS[eid]
        with warnings.catch_warnings():  # gymnasium's "v0 is out of date": every version is documented here
            warnings.simplefilter("ignore", DeprecationWarning)
            env = gym.make(eid)
        task = env.unwrapped.task  # type: ignore[attr-defined]
        n_obs = env.observation_space["observation"].shape[0]  # type: ignore[index]
        env.close()
        threshold = f"{1e3 * task.distance_threshold:g} mm"
        cls = type(task)
        rule = (
            _task_text(cls.success_of.__doc__ or "", threshold)
            if cls.success_of is not Task.success_of
            else f"`achieved_goal` within {threshold} of `desired_goal`"
        )
        cts = control_types_of(eid)
        actions = ", ".join(f"`{ct}` {ACTION_SIZES[kwargs['version']][ct]}" for ct in cts)
        s = scripted_result(eid, cts[0], root)
        if s is None and (twin := sparse_twin(eid)) is not None:  # a Dense id: its sparse twin's episodes
            s = scripted_result(twin, cts[0], root)
        scripted = f"{s['success_rate']:.3f} ({s['episodes']:,})" if s else DASH
        if s is None and (h := scripted_held_out(eid, root)) is not None:
            scripted = f"{h['success_rate']:.3f} ({h['episodes']:,})"
        best = best_learned(eid, root)
        learned = DASH if best is None else f"{best[1]['success_rate']:.3f} ({seeds_text(best[1].get('n_seeds', 1))})"
        reward = kwargs["reward_type"]
        rows.append([f"`{eid}`", _task_text(cls.__doc__ or cls.name, threshold), n_obs, actions, reward, limit,
                     rule, scripted, learned])  # fmt: skip
    header = ["id", "task", "obs", "actions (control type: size)", "reward", "steps", "success",
              "scripted (episodes)", "best learned (held-out)"]  # fmt: skip
    return table(header, rows, "lllllrlll")


#: the columns of :func:`methods_table`: (heading, test of a run's policy.json)
METHOD_COLUMNS: tuple[tuple[str, Callable[[dict[str, Any]], bool]], ...] = (
    ("DAgger (scripted teacher)", lambda m: m["teacher"] == "dagger"),
    ("SAC/TQC+HER, no teacher", lambda m: m["teacher"] == "none" and m["algo"] in ("sac", "tqc")),
    ("PPO, no teacher", lambda m: m["teacher"] == "none" and m["algo"] == "ppo"),
)


def _result_cell(success: float, median: float | None, n_seeds: int | None = None) -> str:
    """``success (median steps, n seeds)``; no median where nothing succeeded (None or NaN)."""
    parts = [] if median is None or median != median else [f"{median:.0f} steps"]
    parts += [] if n_seeds is None else [seeds_text(n_seeds)]
    return f"{success:.3f} ({', '.join(parts)})" if parts else f"{success:.3f}"


def methods_table(root: Path = ROOT) -> str:
    """Per task and version (its sparse and Dense ids together): the scripted controller and the best
    learned row (:func:`best_row`) of each way of learning on the held-out seeds, as success (median steps to
    success, training seeds)."""
    import gantry_env
    from gantry_env.registration import ENV_SPECS

    tasks: dict[tuple[str, int], list[str]] = {}
    for eid in gantry_env.ENV_IDS:
        kwargs, _ = ENV_SPECS[eid]
        tasks.setdefault((kwargs["task"], kwargs["version"]), []).append(eid)
    held_out = [(f, r) for f, r in learned_rows(root) if r["seeds"] == HELD_OUT]
    rows = []
    for (task, version), ids in tasks.items():
        scripted = next((h for eid in ids if (h := scripted_held_out(eid, root)) is not None), None)
        cells = [DASH if scripted is None else _result_cell(scripted["success_rate"],
                                                             scripted["steps_to_success_median"])]  # fmt: skip
        found = False
        for _, wanted in METHOD_COLUMNS:
            chosen = best_row([(f, r) for f, r in held_out
                               if r["env_id"] in ids and wanted(run_meta(runs_of(r)[0], root))])  # fmt: skip
            if chosen is None:
                cells.append(DASH)
                continue
            found = True
            best = chosen[1]
            cells.append(
                f"{_result_cell(best['success_rate'], best['steps_to_success_median'], best.get('n_seeds', 1))}"
                f" `{best['env_id']}`"
            )
        if found:
            rows.append([f"{task} v{version}", *cells])
    return table(["task", "scripted IK", *(h for h, _ in METHOD_COLUMNS)], rows)


def headline_table(root: Path = ROOT) -> str:
    """Per id with a learned policy: the scripted controller and the best learned row on the held-out seeds."""
    import gantry_env

    rows = []
    for eid in gantry_env.ENV_IDS:
        best = best_learned(eid, root)
        if best is None:
            continue
        folder, r = best
        s = scripted_held_out(eid, root)
        meta = run_meta(runs_of(r)[0], root)
        rows.append([
            f"`{eid}`",
            DASH if s is None else rate_ci(s["success_rate"], s["ci95"]),
            f"{method(meta)} ({policy_cell(r)})",
            r.get("n_seeds", 1),
            rate_ci(r["success_rate"], r["ci95"]),
            num(r["steps_to_success_median"]),
            count(r["train_env_steps"]),
        ])  # fmt: skip
    header = ["id", "scripted IK", "best learned policy", "training seeds", "learned success (95 % CI)",
              "steps to success (median)", "env steps"]  # fmt: skip
    return table(header, rows, "lllrlrr")


# ----------------------------------------------------------------------------------------------
# tables: results
# ----------------------------------------------------------------------------------------------
def comparison_table(folder: str, root: Path = ROOT) -> str:
    """``runs/<folder>/comparison.json``: the scripted controller and each policy on the held-out seeds."""
    rows = comparisons(root).get(folder)
    if rows is None:
        raise ReportError(f"no runs/{folder}/comparison.json")
    out = []
    for r in rows:
        learned = r["policy"] != "scripted IK"
        policy = policy_cell(r) if learned else "scripted IK"
        steps = DASH if not learned else f"{count(r['train_env_steps'])} ({count(r['teacher_env_steps'])})"
        out.append([
            f"`{r['env_id']}`",
            policy,
            method(run_meta(runs_of(r)[0], root)) if learned else "Jacobian IK",
            r.get("n_seeds", 1) if learned else DASH,
            rate_ci(r["success_rate"], r["ci95"]),
            num(r["steps_to_success_median"]),
            mm(r["final_distance_mean"]),
            num(r["tcp_path_length_mean"], 2, " m"),
            steps,
            minutes(r["train_wall_s"]) if learned else DASH,
        ])  # fmt: skip
    header = ["id", "policy", "method", "training seeds", "success (95 % CI)", "steps to success (median)",
              "final distance (mean)", "tcp path", "env steps (teacher's)", "training wall"]  # fmt: skip
    return table(header, out, "lllrlrrrrr")


def seeds_table(root: Path = ROOT) -> str:
    """Every row of several training seeds of every comparison: the mean, its interval across seeds, each seed."""
    out = []
    for folder, r in learned_rows(root):
        if r.get("n_seeds", 1) < 2:
            continue
        stats = r["seeds_stats"]
        success = rate_ci(r["success_rate"], r["ci95"])
        if stats.get("iqm") is not None:
            success += f", IQM {stats['iqm']:.3f}"
        out.append([
            f"`{r['env_id']}`",
            policy_cell(r),
            method(run_meta(runs_of(r)[0], root)),
            r["n_seeds"],
            success,
            ", ".join(f"{x:.3f}" for x in stats["per_seed"]),
            num(r["steps_to_success_median"]),
            count(r["train_env_steps"]),
            minutes(r["train_wall_s"]),
            f"`runs/{folder}`",
        ])  # fmt: skip
    header = ["id", "policy", "method", "seeds", "success (95 % CI across seeds)", "per seed",
              "steps to success", "env steps per seed", "wall per seed", "comparison"]  # fmt: skip
    return table(header, out, "lllrllrrrl")


def _id_order(env_id: str) -> int:
    import gantry_env

    return gantry_env.ENV_IDS.index(env_id) if env_id in gantry_env.ENV_IDS else len(gantry_env.ENV_IDS)


def _ct_order(ct: str) -> int:
    return ("ee", "ee_pose", "joints").index(ct) if ct in ("ee", "ee_pose", "joints") else 3


def _results(folder: Path) -> list[dict[str, Any]]:
    rs = [load(p) for p in sorted(folder.glob("*.json"))]
    return sorted(rs, key=lambda r: (_id_order(r["env_id"]), _ct_order(r["control_type"]), r["policy"]))


def scripted_table(root: Path = ROOT) -> str:
    """``benchmarks/results/scripted/``: the scripted controller on 1,000 seeded episodes per id and control type."""
    out = []
    for r in _results(root / "benchmarks" / "results" / "scripted"):
        s = r["steps_to_success"]
        steps = DASH if not s.get("n") else f"{s['median']:.0f} / {s['p95']:.0f} / {s['max']:.0f}"
        out.append([
            f"`{r['env_id']}` ({r['max_episode_steps']})",
            r["control_type"],
            f"{r['episodes']:,}",
            rate_ci(r["success_rate"], r["success_rate_ci95"], 3),
            f"{r['success_any_rate']:.3f}",
            steps,
            mm(r["final_distance"]["median"]),
        ])  # fmt: skip
    header = ["id (episode limit)", "control", "episodes", "success at end (95 % CI)", "success at any step",
              "steps to success p50 / p95 / max", "final distance (median)"]  # fmt: skip
    return table(header, out, "llrllrr")


def randomized_table(root: Path = ROOT) -> str:
    """``benchmarks/results/randomized/``: the scripted controller under the default domain randomisation."""
    out = []
    for r in _results(root / "benchmarks" / "results" / "randomized"):
        if r["env_kwargs"].get("randomize") is not True:
            raise ReportError(f"{r['env_id']} {r['control_type']}: a randomized result without randomize=True")
        out.append([f"`{r['env_id']}`", r["control_type"], f"{r['episodes']:,}",
                    rate_ci(r["success_rate"], r["success_rate_ci95"], 3)])  # fmt: skip
    return table(["id", "control", "episodes", "success (95 % CI)"], out, "llrl")


def bc_dataset_table(root: Path = ROOT) -> str:
    """``benchmarks/results/bc_dataset.json``: BC from fresh demonstrations against BC from a Minari dataset."""
    data = load(root / "benchmarks" / "results" / "bc_dataset.json")
    out = []
    for env_id, r in sorted(data["results"].items(), key=lambda kv: _id_order(kv[0])):
        fresh, ds, diff = r["fresh"], r["dataset"], r["difference"]
        lo, hi = diff["ci95"]
        out.append([
            f"`{env_id}`",
            fresh["n_seeds"],
            rate_ci(fresh["mean"], fresh["ci95"]),
            rate_ci(ds["mean"], ds["ci95"]),
            f"{diff['mean']:+.3f} ({lo:+.2f} to {hi:+.2f})",
            ", ".join(f"{x:.3f}" for x in fresh["per_seed"]),
            ", ".join(f"{x:.3f}" for x in ds["per_seed"]),
        ])  # fmt: skip
    header = ["id", "training seeds", "`--teacher bc` (fresh demonstrations)", "`--teacher dataset:` (Minari)",
              "dataset − fresh (95 % CI)", "per seed, fresh", "per seed, dataset"]  # fmt: skip
    return table(header, out, "lrlllll")


# ----------------------------------------------------------------------------------------------
# tables: performance
# ----------------------------------------------------------------------------------------------
def _bench(root: Path, name: str) -> dict[str, Any]:
    return load(root / "benchmarks" / "results" / f"{name}.json")  # type: ignore[no-any-return]


def kinematics_speed_table(root: Path = ROOT) -> str:
    d = _bench(root, "kinematics_speed")
    rows = [[what, f"{t['best']:.3f}", f"{t['median']:.3f}"] for what, t in d["us_per_config"].items()]
    return table(["what", "best (µs / config)", "median (µs / config)"], rows, "lrr")


def ik_table(root: Path = ROOT) -> str:
    d = _bench(root, "ik")
    rows = [[f"`{name}`", f"{r['n']:,}", f"{100 * r['success_rate']:.2f} %", r["false_claims"],
             f"{r['median_ms']:.3f} ms", f"{r['p95_ms']:.2f} ms"] for name, r in d["rows"].items()]  # fmt: skip
    return table(["solver", "n", "success", "false convergence claims", "median", "p95"], rows, "lrrrrr")


def throughput_table(root: Path = ROOT) -> str:
    d = _bench(root, "throughput")
    rows = [[f"`{e['env_id']}`", e["control_type"], f"{e['steps_per_s']:,.0f}",
             f"{e['physics_limit_steps_per_s']:,.0f}", f"{100 * e['python_overhead']:.0f} %",
             f"{e['ratio_vs_fetch']:.1f}x"] for e in d["envs"]]  # fmt: skip
    f = d["fetch"]
    rows.append([f"`{f['env_id']}` (gymnasium-robotics {f['versions']['gymnasium_robotics']}, "
                 f"mujoco {f['versions']['mujoco']})", "mocap", f"{f['steps_per_s']:,.0f}",
                 f"{f['physics_limit_steps_per_s']:,.0f}", f"{100 * f['python_overhead']:.0f} %", "1.0x"])  # fmt: skip
    return table(["env", "control", "steps/s", "physics limit [steps/s]", "Python overhead", "vs Fetch"], rows,
                 "llrrrr")  # fmt: skip


def throughput_async_table(root: Path = ROOT) -> str:
    d = _bench(root, "throughput")
    rows = [[f"`{v['env_id']}`", v["control_type"], v["num_envs"], f"{v['env_steps_per_s']:,.0f}"] for v in d["vec"]]
    return table(["env", "control", "`make_vec` async workers", "env steps/s"], rows, "llrr")


def _on(n: int, mode: str) -> str:
    """'1 thread', '2 threads', '1 process', '2 processes': what N worlds run on."""
    unit = {"threads": "thread", "processes": "process"}[mode]
    return f"{n} {unit}" if n == 1 else f"{n} {mode}"


def vector_throughput_table(root: Path = ROOT) -> str:
    d = _bench(root, "vector_throughput")
    singles = d["single"]
    rows = []
    for v in d["vector"]:
        single = singles[f"{v['env_id']}|{v['control_type']}"]["steps_per_s"]
        rows.append([f"`{v['env_id']}`", v["control_type"], v["num_envs"], _on(v["threads"], v["mode"]),
                     f"{v['env_steps_per_s']:,.0f}", f"{v['physics_limit_steps_per_s']:,.0f}",
                     f"{100 * v['fraction_of_limit']:.0f} %", f"{v['env_steps_per_s'] / single:.1f}x",
                     f"{v['memory_mb_per_world']:.1f}"])  # fmt: skip
    for s in singles.values():
        rows.append([f"`{s['env_id']}` single (`gymnasium.make`)", s["control_type"], 1, _on(1, "threads"),
                     f"{s['steps_per_s']:,.0f}", f"{s['physics_limit_steps_per_s']:,.0f}",
                     f"{100 * s['steps_per_s'] / s['physics_limit_steps_per_s']:.0f} %", "1.0x", ""])  # fmt: skip
    header = ["env", "control", "N", "on", "env steps/s", "threaded physics limit [steps/s]", "of the limit",
              "vs single env", "memory [MB / world]"]  # fmt: skip
    return table(header, rows, "llrlrrrrr")


def ppo_throughput_table(root: Path = ROOT) -> str:
    """``benchmarks/results/ppo_throughput.json``: PPO's env steps/s in train.train per way of stepping."""
    d = _bench(root, "ppo_throughput")
    base = d["modes"][d["goal"]["vs"]]["training_steps_per_s"]
    rows = [[name, f"`{' '.join(m['args'])}`", f"{m['rollout_steps_per_s']:,.0f}", f"{m['training_steps_per_s']:,.0f}",
             f"{m['training_steps_per_s'] / base:.2f}x"] for name, m in d["modes"].items()]  # fmt: skip
    header = ["worlds", "train.train options", "rollouts [env steps/s]", "with PPO's updates [env steps/s]",
              f"vs {d['goal']['vs']}"]  # fmt: skip
    return table(header, rows, "llrrr")


def collision_cost_table(root: Path = ROOT) -> str:
    d = _bench(root, "collision_cost")
    cells: dict[tuple[str, bool], dict[str, float]] = {}
    for c in d["cases"]:
        cells.setdefault((c["scene"], c["box"]), {})[c["condition"]] = c["us_per_step"]
    rows = [[f"`{scene}`", "yes" if box else "no", f"{t['home']:.2f}", f"{t['random']:.2f}"]
            for (scene, box), t in cells.items()]  # fmt: skip
    return table(["scene", "box", "home [µs / step]", "random commands [µs / step]"], rows, "llrr")


def exploration_table(root: Path = ROOT) -> str:
    """``benchmarks/results/exploration.json``: what uniform random actions do to the box, per env."""
    d = _bench(root, "exploration")
    lift = f"{100 * d['lift_m']:g} cm"

    def pct(x: float) -> str:
        return f"{100 * x:.1f} %"

    rows = [[f"`{e['env']}`" if "," not in e["env"] else e["env"], f"{e['episodes']:,}", pct(e["touch"]),
             pct(e["grasp"]), pct(e["lift"]), pct(e["fingers_wider_than_box"]), pct(e["informative_relabels"])]
            for e in d["envs"]]  # fmt: skip
    header = ["env", "episodes", "touch the box", "grasp", f"lift {lift}", "fingers wider than the box (steps)",
              f"informative HER relabels ({d['n_sampled_goal']} per transition)"]  # fmt: skip
    return table(header, rows, "lrrrrrr")


def render_speed_table(root: Path = ROOT) -> str:
    """``benchmarks/results/render_speed.json``: frame times of ``env.render()`` against the scene's full
    settings, and the step cost of camera observations."""
    d = _bench(root, "render_speed")
    rows = [[f"{r['width']} × {r['height']}", f"`{r['camera']}`", f"{r['env_render_ms']:.1f}",
             f"{r['env_settings']['shadowsize'] or 'none'} / {r['env_settings']['offsamples']}×",
             f"{r['scene_settings_ms']:.1f}", f"{r['scene_settings_ms'] / r['env_render_ms']:.1f}×"]
            for r in d["rows"]]  # fmt: skip
    frames = table(["frame", "camera", "env.render() [ms]", "its shadow map / multisampling",
                    "scene settings [ms]", "faster"], rows, "llrlrr")  # fmt: skip

    def what(kw: dict[str, Any]) -> str:
        if not kw:
            return "no images"
        cams = ", ".join(f"`{c}`" for c in kw["obs_cameras"])
        return f"{cams} 84 × 84" + (" + depth" if kw.get("obs_depth") else "")

    steps = table(["observation", "env.step() [ms]"],
                  [[what(c["env_kwargs"]), f"{c['step_ms']:.2f}"] for c in d["camera_observations"]], "lr")  # fmt: skip
    return f"{frames}\n{steps}"


# ----------------------------------------------------------------------------------------------
# tables: the robot
# ----------------------------------------------------------------------------------------------
def servos_table(root: Path = ROOT) -> str:
    """Every axis's servo from the compiled model: gains, armature, damping, limits, the lag behind a ramp."""
    import mujoco
    import numpy as np

    from gantry_env.model import constants as C
    from gantry_env.model import mjcf
    from gantry_env.model.assets import assets_dir

    m = mujoco.MjModel.from_xml_path(str(assets_dir() / C.GANTRY_XML))
    lag = mjcf.servo_lag_time()  # (8,) [s]
    rows = []
    for k, name in enumerate(C.JOINTS):
        a, dof = m.actuator(name), m.joint(name).dofadr[0]
        linear = k < 2
        unit = ("N/m", "N s/m", "kg", "N s/m", "N", "m/s") if linear else ("N m/rad", "N m s/rad", "kg m²", "N m s/rad",
                                                                            "N m", "rad/s")  # fmt: skip
        lag_at_vmax = C.VELOCITY_LIMIT[k] * lag[k]
        rows.append([name, f"{a.gainprm[0]:,.6g} {unit[0]}", f"{-a.biasprm[2]:,.6g} {unit[1]}",
                     f"{m.dof_armature[dof]:g} {unit[2]}", f"{m.dof_damping[dof]:g} {unit[3]}",
                     f"{a.forcerange[1]:g} {unit[4]}", f"{C.VELOCITY_LIMIT[k]:g} {unit[5]}",
                     f"{1e3 * lag_at_vmax:.0f} mm" if linear else f"{lag_at_vmax:.3f} rad"])  # fmt: skip
    g = m.actuator(C.GRIPPER_ACTUATOR)
    finger = m.joint(C.FINGER_JOINTS[0]).dofadr[0]
    tendon = int(g.trnid[0])
    coef = float(np.abs(m.wrap_prm[m.tendon_adr[tendon]]))
    rows.append([f"{C.GRIPPER_ACTUATOR} (tendon)", f"{g.gainprm[0]:,.0f} N/m", f"{-g.biasprm[2]:,.0f} N s/m",
                 f"{m.dof_armature[finger]:g} kg", f"{m.dof_damping[finger]:g} N s/m",
                 f"{g.forcerange[1]:g} N ({g.forcerange[1] * coef:g} N per pad)",
                 f"{C.GRIPPER_VELOCITY_LIMIT:g} m/s per finger", DASH])  # fmt: skip
    header = ["axis", "kp", "kv", "armature", "damping", "force limit", "velocity limit", "lag behind a ramp at v_max"]
    return table(header, rows)


def fk_checks_table(root: Path = ROOT) -> str:
    from gantry_env.report.checks import fk_check_markdown

    return fk_check_markdown().rstrip("\n") + "\n"


def workspace_table(root: Path = ROOT) -> str:
    """``docs/figures/workspace.json`` (``python -m gantry_env.report.workspace``)."""
    w = load(root / "docs" / "figures" / "workspace.json")
    x, y = w["floor_x_range_at_grasp_height_m"], w["floor_y_range_at_grasp_height_m"]
    rows = [
        ["tcp height with the gripper pointing down",
         f"{w['tcp_height_gripper_down_min_m']:.3f} – {w['tcp_height_gripper_down_max_m']:.3f} m (lift "
         f"{1e3 * w['gripper_down_lift_m']:.0f} mm; straight under the arm base only "
         f"{1e3 * w['gripper_down_lift_under_arm_base_m']:.0f} mm)"],
        [f"tcp height, any orientation ({w['any_orientation_samples']:,} samples)",
         f"{w['tcp_height_any_orientation_sampled_min_m']:.3f} – "
         f"{w['tcp_height_any_orientation_sampled_max_m']:.3f} m"],
        [f"floor reached at grasp height (z = {1e3 * w['grasp_height_m']:.1f} mm, gripper down)",
         f"x {x[0]:+.3f} … {x[1]:+.3f} m, y {y[0]:+.3f} … {y[1]:+.3f} m: {w['floor_area_at_grasp_height_m2']:.2f} m² = "
         f"{100 * w['floor_fraction_at_grasp_height']:.0f} % of the {w['frame_floor_area_m2']:.2f} m² under the frame"],
    ]  # fmt: skip
    return table(["quantity", "value"], rows)


CIRCLE_TRACKS = {  # validation.json's tracks of the report's circle, in words
    "report": "the report's method (q ← q + J⁻¹Δx, with error feedback)",
    "dls": "DLS",
    "report_pose": "the report's own start pose, no joint limits (as the report did)",
    "report_open_loop": "the report's method open loop (no error feedback)",
}


def circle_table(root: Path = ROOT) -> str:
    """``docs/figures/validation.json`` (``python -m gantry_env.report.validation``): the report's circle."""
    tracks = load(root / "docs" / "figures" / "validation.json")["circle"]["tracks"]
    rows = [[CIRCLE_TRACKS.get(name, name), f"{t['points']:,}", f"{t['plane_dev_max_m']:.1e} m",
             f"{t['circle_dev_max_m']:.1e} m", "yes" if t["in_joint_ranges"] else "no"]
            for name, t in tracks.items()]  # fmt: skip
    return table(["method", "points", "deviation from the plane", "deviation from the circle", "joints in range"],
                 rows, "lrrrl")  # fmt: skip


# ----------------------------------------------------------------------------------------------
# commands
# ----------------------------------------------------------------------------------------------
def _flow(x: Any) -> str:
    """``x`` in YAML flow style, as ``--hp`` and ``--teacher-opt`` take it."""
    if isinstance(x, dict):
        return "{" + ", ".join(f"{k}: {_flow(v)}" for k, v in x.items()) + "}"
    if isinstance(x, list | tuple):
        return "[" + ", ".join(_flow(v) for v in x) + "]"
    if x is None:
        return "null"
    if isinstance(x, bool):
        return "true" if x else "false"
    return str(x)


def recorded_options(meta: dict[str, Any]) -> dict[str, Any]:
    """What a run's ``policy.json`` says it ran, in :func:`resolved_options`' terms. Options a run does not
    record did not exist when it was trained: their defaults are what it ran."""
    from train import train as T

    hp = json.loads(json.dumps(meta["hyperparams"]))
    if isinstance(hp.get("policy_kwargs"), dict) and hp["policy_kwargs"].get("use_sde") is False:
        del hp["policy_kwargs"]["use_sde"]  # SB3 adds its default to what the run was given
    teacher = meta.get("teacher_options")
    if teacher is not None:
        teacher = {k: T.TEACHER_DEFAULTS[k] if teacher.get(k) is None else teacher[k] for k in T.TEACHER_DEFAULTS}
        teacher["gates"] = T.teacher_gates(meta["env_id"], teacher["gates"])
    return {
        "algo": meta["algo"],
        "env_id": meta["env_id"],
        "seed": meta["seed"],
        "budget_env_steps": meta["budget_env_steps"],
        "control_type": meta["control_type"],
        "teacher": meta["teacher"],
        "teacher_options": teacher,
        "hyperparams": hp,
    }


def resolved_options(argv: Sequence[str]) -> dict[str, Any]:
    """What ``python -m train.train ARGV`` would run today: its ``Run``'s resolved options (``--out`` to a
    scratch folder, so that a local checkpoint of the run changes nothing)."""
    from train import train as T

    argv = list(argv)
    i = argv.index("--out") + 1
    with tempfile.TemporaryDirectory() as scratch:
        args = strict_parser(T.build_parser)().parse_args([*argv[:i], str(Path(scratch) / "run"), *argv[i + 1 :]])
        run = T.Run(args, argv)
    return {
        "algo": args.algo,
        "env_id": args.env,
        "seed": args.seed,
        "budget_env_steps": args.timesteps,
        "control_type": run.env_kwargs["control_type"],
        "teacher": args.teacher,
        "teacher_options": run.teacher_cfg if run.mode != "none" else None,
        "hyperparams": run.hp,
    }


def option_diff(want: dict[str, Any], got: dict[str, Any]) -> dict[str, Any]:
    """The options that differ, (recorded, today's); within teacher options and hyperparameters key by key."""
    diff: dict[str, Any] = {k: (want[k], got[k]) for k in want if want[k] != got[k]}
    for k in ("teacher_options", "hyperparams"):
        if k in diff and isinstance(want[k], dict) and isinstance(got[k], dict):
            keys = sorted(set(want[k]) | set(got[k]))
            diff[k] = {x: (want[k].get(x), got[k].get(x)) for x in keys if want[k].get(x) != got[k].get(x)}
    return diff


def reproduce_command(meta: dict[str, Any]) -> list[str]:
    """``python -m train.train ...`` that makes the run today: its recorded command (less ``--resume``) with
    each teacher option and hyperparameter whose default changed since spelled out as it ran."""
    argv = [w for w in shlex.split(meta["command"])[3:] if w != "--resume"]
    diff = option_diff(recorded_options(meta), resolved_options(argv))
    for key, (was, _) in diff.get("teacher_options", {}).items():
        argv += ["--teacher-opt", f"{key}={_flow(was)}"]
    for key, (was, _) in diff.get("hyperparams", {}).items():
        if was is not None:
            argv += ["--hp", f"{key}={_flow(was)}"]
    return ["python", "-m", "train.train", *argv]


def results_file(folder: str) -> str:
    """The ``--results`` file of a comparison folder: ``runs/compare_X`` -> ``benchmarks/results/training_X.json``."""
    return "benchmarks/results/" + folder.replace("compare", "training", 1) + ".json"


def compare_command(folder: str, root: Path = ROOT) -> list[str]:
    """The ``train.compare`` command that wrote ``runs/<folder>/`` and its results file."""
    rows = comparisons(root)[folder]
    only = [name for r in rows if r["policy"] != "scripted IK" for name in runs_of(r)]
    episodes = rows[0]["episodes"]
    return ["python", "-m", "train.compare", "--only", *only, "--episodes", str(episodes), "--seed",
            str(rows[0]["seeds"][0]), "--out", f"runs/{folder}", "--results", results_file(folder),
            "--num-envs", "4"]  # fmt: skip


def commands_block(root: Path = ROOT) -> str:
    """For each comparison: the training command of each of its runs (once, where first cited), then the
    comparison's command."""
    out, seen = [], set()
    for folder, rows in comparisons(root).items():
        out.append(f"# runs/{folder}")
        for r in rows:
            for name in runs_of(r) if r["policy"] != "scripted IK" else []:
                if name not in seen:
                    seen.add(name)
                    out.append(shlex.join(reproduce_command(run_meta(name, root))))
        out += [shlex.join(compare_command(folder, root)), ""]
    return "```bash\n" + "\n".join(out).rstrip("\n") + "\n```\n"


def _parsers() -> dict[str, Callable[[], argparse.ArgumentParser]]:
    """The modules whose ``python -m`` commands the docs show, and their parsers (options by whole names)."""
    from benchmarks import bc_dataset
    from train import collect, compare, evaluate, sweep
    from train import train as T

    builds = {"train.train": T.build_parser, "train.compare": compare.build_parser,
              "train.evaluate": evaluate.build_parser, "train.collect": collect.build_parser,
              "train.sweep": sweep.build_parser, "benchmarks.bc_dataset": bc_dataset.build_parser}  # fmt: skip
    return {module: strict_parser(build) for module, build in builds.items()}


LOOP = re.compile(r"^for (\w+) in ([\w ]+); do (.*?);? done$")


def documented_commands(text: str) -> list[tuple[int, str, list[str]]]:
    """(line, module, argv after ``python -m MODULE``) of every ``python -m`` command in a page's code
    (``.venv/bin/python`` too): a ``for s in 1 2; do ...; done`` loop gives one per value, a line ending in
    ``\\`` goes on, optional words in brackets (``[--seed 0]``) are taken as given, and a synopsis with
    alternatives (``--algo ppo|sac``) is not a command."""
    lines = text.splitlines()
    out, i = [], 0
    while i < len(lines):
        line, n = lines[i].strip(), i + 1
        while line.endswith("\\") and i + 1 < len(lines):
            i += 1
            line = line[:-1] + " " + lines[i].strip()
        i += 1
        m = LOOP.match(line)
        for body in [m.group(3).replace(f"${m.group(1)}", v) for v in m.group(2).split()] if m else [line]:
            body = body.removeprefix(".venv/bin/")
            if not body.startswith("python -m "):
                continue
            words = [w[1:] if w.startswith("[--") else w for w in shlex.split(body, comments=True)]
            words = [w[:-1] if w.endswith("]") and "[" not in w else w for w in words]
            if not any("|" in w and not w.startswith("{") for w in words):
                out.append((n, words[2], words[3:]))
    return out


def command_problems(pages: dict[Path, str], root: Path = ROOT) -> list[str]:
    """The documented commands of the pages that their module does not take today (options by whole names),
    or that name a committed policy (``runs/NAME/policy.zip``) that is not there. Commands of other modules
    (``gantry_env.report.*`` and the like) are not parsed."""
    import contextlib
    import io

    parsers = _parsers()
    problems = []
    for path, text in pages.items():
        for line, module, argv in documented_commands(text):
            if module not in parsers:
                continue
            where = path.relative_to(root) if path.is_relative_to(root) else path
            missing = [w for w in argv if re.fullmatch(r"runs/\w+/policy\.zip", w) and not (root / w).is_file()]
            problems += [f"{where}:{line}: {w} is not committed" for w in missing]
            err = io.StringIO()
            try:
                with contextlib.redirect_stderr(err):
                    parsers[module]().parse_args(argv)
            except SystemExit:
                problems.append(f"{where}:{line}: python -m {module} {shlex.join(argv)}: {err.getvalue().strip()}")
    return problems


def strict_parser(build: Callable[[], argparse.ArgumentParser]) -> Callable[[], argparse.ArgumentParser]:
    """``build``'s parser taking options by their whole names only (an abbreviation breaks once another
    option shares its prefix)."""

    def strict() -> argparse.ArgumentParser:
        parser = build()
        parser.allow_abbrev = False
        return parser

    return strict


# ----------------------------------------------------------------------------------------------
# pages
# ----------------------------------------------------------------------------------------------
TABLES: dict[str, Callable[[Path], str]] = {
    "envs": envs_table,
    "headline": headline_table,
    "methods": methods_table,
    "seeds": seeds_table,
    "scripted": scripted_table,
    "randomized": randomized_table,
    "bc_dataset": bc_dataset_table,
    "commands": commands_block,
    "kinematics_speed": kinematics_speed_table,
    "ik": ik_table,
    "throughput": throughput_table,
    "throughput_async": throughput_async_table,
    "vector_throughput": vector_throughput_table,
    "ppo_throughput": ppo_throughput_table,
    "collision_cost": collision_cost_table,
    "exploration": exploration_table,
    "render_speed": render_speed_table,
    "servos": servos_table,
    "fk_checks": fk_checks_table,
    "workspace": workspace_table,
    "circle": circle_table,
    "kept_policies": kept_policies_block,
}


def observation_table(env_id: str) -> str:
    """The observation layout of a registered id (``obs_layout.markdown()``)."""
    import gymnasium as gym

    import gantry_env

    if env_id not in gantry_env.ENV_IDS:
        raise ReportError(f"no registered id {env_id!r} for an observation table")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        env = gym.make(env_id)
    layout = env.unwrapped.obs_layout  # type: ignore[attr-defined]
    env.close()
    return layout.markdown().rstrip("\n") + "\n"  # type: ignore[no-any-return]


def block(name: str, root: Path = ROOT) -> str:
    """The generated text of block ``name``: a table of :data:`TABLES`, ``compare...`` (the comparison
    folder's table) or ``obs-ID`` (the observation layout of id ``ID``)."""
    if name in TABLES:
        return TABLES[name](root)
    if name.startswith("compare"):
        return comparison_table(name, root)
    if name.startswith("obs-"):
        return observation_table(name.removeprefix("obs-"))
    raise ReportError(f"no generated table {name!r}; the tables: {sorted(TABLES)}, compare* (runs/compare*/), obs-ID")


def fill(text: str, where: str, root: Path = ROOT) -> str:
    """``text`` with every generated block rewritten. Unclosed or unknown blocks raise :class:`ReportError`."""
    opened = OPEN.findall(text)
    closed = [m["name"] for m in BLOCK.finditer(text)]
    if opened != closed:
        raise ReportError(f"{where}: a generated block is not closed: opened {opened}, closed {closed}")
    return BLOCK.sub(lambda m: m.group(1) + block(m["name"], root) + m.group(4), text)


def markdown_pages(root: Path = ROOT) -> list[Path]:
    """README and every page under ``docs/``: the pages with generated tables and documented commands."""
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


def render(root: Path = ROOT, pages: Sequence[Path] | None = None) -> dict[Path, str]:
    """Each page (default: :func:`markdown_pages`) as the generator writes it."""
    pages = markdown_pages(root) if pages is None else pages
    return {p: fill(p.read_text(encoding="utf-8"), str(p.relative_to(root)), root) for p in pages}


def stale_pages(root: Path = ROOT, pages: Sequence[Path] | None = None) -> list[str]:
    """The pages whose committed text is not what the generator writes."""
    return [
        str(p.relative_to(root)) for p, text in render(root, pages).items() if p.read_text(encoding="utf-8") != text
    ]


def main(argv: list[str] | None = None) -> int:
    p = cli.parser("python -m train.report", __doc__)
    p.add_argument("--check", action="store_true", help="write nothing; exit 1 if a page is not what it would write")
    args = p.parse_args(argv)
    try:
        pages = render()
    except ReportError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    stale = [path for path, text in pages.items() if path.read_text(encoding="utf-8") != text]
    problems = command_problems(pages)
    for problem in problems:
        print(f"error: {problem}", file=sys.stderr)
    if problems:
        return 1
    if args.check:
        for path in stale:
            print(f"{path.relative_to(ROOT)} is not what the generator writes: run `make docs`", file=sys.stderr)
        return 1 if stale else 0
    for path in stale:
        write_atomic(path, pages[path])
        print(f"wrote {path.relative_to(ROOT)}")
    if not stale:
        print("every page is up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
