"""Seed and hyperparameter sweeps of ``train.train`` with Ray Tune, on this machine or on a Ray cluster.

    python -m train.sweep train/sweeps/reach_sac_seeds.yaml                  # a local Ray instance
    python -m train.sweep CONFIG.yaml --address auto --storage /shared/sweeps  # a running Ray cluster
    python -m train.sweep CONFIG.yaml --resume                                # finish an interrupted sweep

Every trial calls :func:`train.train.train_run`, the function behind ``python -m train.train``, with
the sweep's fixed options, its seed and its hyperparameters (as ``--hp``). Each validation evaluation
is reported with ``ray.tune.report``: the metric is ``success_rate`` (validation seeds 20000..), and
the run's checkpoint folder (model, replay buffer, state.json) goes with it as a
``ray.tune.Checkpoint`` whenever the run has written a new one; a trial that Tune restarts resumes
from it (``--resume`` of train.train). The last report of a trial is the validation success of the
policy it saved (``final_validation`` in its policy.json) and the held-out ``test_success_rate``.

The YAML (see ``train/sweeps/``)::

    name: reach_sac_lr          # folder under --storage (default: the file's name)
    env: GantryReach-v0
    algo: sac
    timesteps: 20000
    seeds: [0, 1, 2]            # every grid point x every seed
    train: {eval_freq: 5000, eval_episodes: 20, test_episodes: 100}   # other train.train options
    hp: {batch_size: 256}       # fixed hyperparameter overrides (--hp)
    grid: {learning_rate: [3.0e-4, 1.0e-3]}                           # every combination
    search: {tau: {loguniform: [0.005, 0.05]}}   # optional: uniform, loguniform, randint [low, high), choice [...]
    num_samples: 1              # draws of `search` (each with the whole grid and every seed)
    resources: {cpu: 1}         # per trial (also its torch threads)
    max_concurrent: 2           # optional cap on trials running at once

Local by default: ``ray.init`` with this machine's cores (``--num-cpus`` fewer), no dashboard.
``--address auto|HOST:PORT`` joins a running cluster instead. Ray ships this checkout's ``train``
package to the trials (``py_modules``); every node needs gantry-env and the ``train``, ``datasets`` and
``sweep`` extras installed, at the same version as the driver's. Results land under
``--storage`` (default ``runs/sweeps``; a multi-node cluster needs a folder every node sees, or a
cloud URI such as ``s3://bucket/sweeps``): ``<storage>/<name>/<trial>/`` holds Ray's result.json
and progress.csv, the run's curve.json, policy.zip, policy.json and tb/, and checkpoint_NNNNNN/ (the
last reported run checkpoint). ``summary.json`` and ``summary.md`` (every trial and its metric, and
the mean over seeds of each hyperparameter setting) are written atomically to ``<storage>/<name>/``
(``--summary DIR`` elsewhere; with a URI storage, default ``runs/sweeps/<name>``).

Bad input (a missing or malformed YAML, an unknown key or option, hyperparameters the algorithm does
not take, more CPUs per trial than the cluster has, an existing sweep without ``--resume``): one line
on stderr, exit code 1, nothing run. Exit code 1 also when a trial failed (its error is in the summary).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import re
import shutil
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from train import cli

PROG = "python -m train.sweep"
ROOT = Path(__file__).resolve().parents[1]
DEFAULT_STORAGE = "runs/sweeps"
METRIC = "success_rate"
TOP_KEYS = ("name", "env", "algo", "timesteps", "seeds", "train", "hp", "grid", "search", "num_samples",
            "resources", "max_concurrent")  # fmt: skip
#: train.train options a sweep sets itself
RESERVED_TRAIN = ("algo", "env", "timesteps", "seed", "out", "resume", "checkpoint_dir", "hp")
#: search-space kinds -> (ray.tune function, how many numbers it takes; None: a list of choices)
SEARCH_KINDS: dict[str, int | None] = {"uniform": 2, "loguniform": 2, "randint": 2, "choice": None}
#: what a trial can ask for: CPUs (train.train trains on the CPU)
RESOURCE_KEYS = ("cpu",)
#: the trials' code travels with the job (Ray uploads the ``train`` package to every node); the nodes need
#: gantry-env and the extras installed (the wheel has no ``train``)
RUNTIME_ENV = {"py_modules": [str(ROOT / "train")], "excludes": ["__pycache__"]}
#: the run's curve.json as it was at a reported checkpoint (inside the checkpoint; train.train never reads it)
CURVE_COPY = "curve_at_checkpoint.json"


class SweepError(Exception):
    """A bad sweep file or command line: reported in one line, before anything runs."""


def build_parser() -> argparse.ArgumentParser:
    p = cli.parser(PROG, __doc__)
    p.add_argument("config", help="the sweep's YAML file")
    p.add_argument("--address", default=None, help="a running Ray cluster: auto or HOST:PORT (default: local)")
    p.add_argument("--storage", default=DEFAULT_STORAGE, help=f"results folder or URI (default {DEFAULT_STORAGE})")
    p.add_argument("--name", default=None, help="experiment name (default: the YAML's name, else its file name)")
    p.add_argument("--num-cpus", type=int, default=None, help="local Ray: CPUs to use (default: all cores)")
    p.add_argument("--summary", default=None, help="folder of summary.json/.md (default: the experiment folder)")
    p.add_argument("--resume", action="store_true", help="continue the sweep stored under --storage/NAME")
    return p


# --- the sweep file -------------------------------------------------------------------------------
def _mapping(cfg: Mapping[str, Any], key: str) -> dict[str, Any]:
    value = cfg.get(key) or {}
    if not isinstance(value, Mapping):
        raise SweepError(f"`{key}` must be a mapping; got {value!r}")
    return {str(k).replace("-", "_") if key == "train" else str(k): v for k, v in value.items()}


def load_config(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The sweep file, checked: every key known, every trial's train.train options accepted."""
    p = Path(path)
    if not p.is_file():
        raise SweepError(f"no sweep file {str(p)!r}")
    try:
        raw = yaml.safe_load(p.read_text())
    except yaml.YAMLError as e:
        raise SweepError(f"{p}: not valid YAML ({' '.join(str(e).split())})") from None
    if not isinstance(raw, Mapping):
        raise SweepError(f"{p}: the sweep must be a YAML mapping with keys {list(TOP_KEYS)}")
    unknown = sorted(set(raw) - set(TOP_KEYS))
    if unknown:
        raise SweepError(f"{p}: unknown key(s) {unknown}; valid: {list(TOP_KEYS)}")
    missing = [k for k in ("env", "algo", "timesteps") if k not in raw]
    if missing:
        raise SweepError(f"{p}: missing key(s) {missing}")
    cfg: dict[str, Any] = {
        "name": str(raw.get("name") or p.stem),
        "env": str(raw["env"]),
        "algo": str(raw["algo"]),
        "timesteps": raw["timesteps"],
        "seeds": raw.get("seeds", [0]),
        "train": _mapping(raw, "train"),
        "hp": _mapping(raw, "hp"),
        "grid": _mapping(raw, "grid"),
        "search": _mapping(raw, "search"),
        "num_samples": raw.get("num_samples", 1),
        "resources": _mapping(raw, "resources") or {"cpu": 1},
        "max_concurrent": raw.get("max_concurrent"),
    }
    if not re.fullmatch(r"[\w.-]+", cfg["name"]):
        raise SweepError(f"`name` must be letters, digits, _ . - only; got {cfg['name']!r}")
    if not (isinstance(cfg["timesteps"], int) and cfg["timesteps"] > 0):
        raise SweepError(f"`timesteps` must be a positive integer; got {cfg['timesteps']!r}")
    seeds = cfg["seeds"]
    if not (
        isinstance(seeds, list) and seeds and all(isinstance(s, int) for s in seeds) and len(set(seeds)) == len(seeds)
    ):
        raise SweepError(f"`seeds` must be a non-empty list of distinct integers; got {seeds!r}")
    if not (isinstance(cfg["num_samples"], int) and cfg["num_samples"] >= 1):
        raise SweepError(f"`num_samples` must be an integer >= 1; got {cfg['num_samples']!r}")
    mc = cfg["max_concurrent"]
    if mc is not None and not (isinstance(mc, int) and mc >= 1):
        raise SweepError(f"`max_concurrent` must be an integer >= 1; got {mc!r}")
    bad_res = sorted(set(cfg["resources"]) - set(RESOURCE_KEYS))
    if bad_res or not all(isinstance(v, int | float) and v >= 0 for v in cfg["resources"].values()):
        raise SweepError(f"`resources` takes {list(RESOURCE_KEYS)} (numbers >= 0); got {cfg['resources']!r}")
    if cfg["resources"].get("cpu", 0) <= 0:
        raise SweepError(f"`resources.cpu` must be > 0; got {cfg['resources'].get('cpu')!r}")
    reserved = sorted(set(cfg["train"]) & set(RESERVED_TRAIN))
    if reserved:
        raise SweepError(f"`train` sets {reserved}: the sweep sets these (env, algo, timesteps, seeds, hp, grid)")
    for key, values in cfg["grid"].items():
        if not (isinstance(values, list) and values):
            raise SweepError(f"grid `{key}` must be a non-empty list of values; got {values!r}")
    for key, spec in cfg["search"].items():
        _check_search(key, spec)
    varied = list(cfg["grid"]) + list(cfg["search"])
    twice = sorted({k for k in varied if varied.count(k) > 1} | (set(varied) & set(cfg["hp"])))
    if twice:
        raise SweepError(f"hyperparameter(s) {twice} given more than once (hp, grid, search)")
    if "seed" in varied or "seed" in cfg["hp"]:
        raise SweepError("`seed` is not a hyperparameter here: list the seeds under `seeds`")
    for key in ("data_dir", "hyperparams"):  # trials run in their own working directories: absolute paths
        if cfg["train"].get(key):
            cfg["train"][key] = str(Path(cfg["train"][key]).resolve())
    check_trials(cfg)
    return cfg


def _check_search(key: str, spec: Any) -> None:
    if not (isinstance(spec, Mapping) and len(spec) == 1 and next(iter(spec)) in SEARCH_KINDS):
        raise SweepError(
            f"search `{key}` must be one of {{kind: args}} with kind in {list(SEARCH_KINDS)}; got {spec!r}"
        )
    kind, args = next(iter(spec.items()))
    n = SEARCH_KINDS[kind]
    if n is None:
        if not (isinstance(args, list) and args):
            raise SweepError(f"search `{key}`: choice takes a non-empty list; got {args!r}")
        return
    if not (isinstance(args, list) and len(args) == n and all(isinstance(a, int | float) for a in args)):
        raise SweepError(f"search `{key}`: {kind} takes [low, high]; got {args!r}")
    low, high = args
    if not low < high or (kind == "loguniform" and low <= 0):
        raise SweepError(f"search `{key}`: {kind} needs low < high" + (" and low > 0" if kind == "loguniform" else ""))
    if kind == "randint" and not all(isinstance(a, int) for a in args):
        raise SweepError(f"search `{key}`: randint takes integers; got {args!r}")


def _search_domain(spec: Mapping[str, Any]) -> Any:
    from ray import tune

    kind, args = next(iter(spec.items()))
    return tune.choice(args) if kind == "choice" else getattr(tune, kind)(*args)


def _sample_point(spec: Mapping[str, Any]) -> Any:
    """One value of a search space without Ray (for checking): its low end, or its first choice."""
    return next(iter(spec.values()))[0]


def trial_options(cfg: Mapping[str, Any], params: Mapping[str, Any]) -> dict[str, Any]:
    """The train.train options (by dest) of the trial with ``params`` (its seed and varied hyperparameters)."""
    hp = {**cfg["hp"], **{k: v for k, v in params.items() if k != "seed"}}
    cpu = cfg["resources"].get("cpu", 1)
    opts: dict[str, Any] = {"threads": max(1, int(cpu)), "progress": False, **cfg["train"]}
    opts.update(algo=cfg["algo"], env=cfg["env"], timesteps=cfg["timesteps"], seed=params["seed"], hp=hp)
    return opts


def check_trials(cfg: Mapping[str, Any]) -> int:
    """Build (not run) every grid point's train.train run; returns the number of trials."""
    from gantry_env.errors import GantryError
    from train.train import Run, TrainError, config_to_argv, parse_args

    grid = cfg["grid"]
    points = [dict(zip(grid, combo, strict=True)) for combo in itertools.product(*grid.values())] or [{}]
    sample = {k: _sample_point(v) for k, v in cfg["search"].items()}
    with tempfile.TemporaryDirectory() as tmp:
        for point in points:
            opts = trial_options(cfg, {"seed": cfg["seeds"][0], **point, **sample})
            opts["out"] = str(Path(tmp) / "check")  # never written: Run() only checks
            try:
                argv = config_to_argv(opts)
                Run(parse_args(argv), argv)
            except (TrainError, GantryError) as e:
                raise SweepError(f"{cfg['name']} {point or ''}: {' '.join(str(e).split())}") from None
            except SystemExit:  # argparse: a bad value of an option
                raise SweepError(f"{cfg['name']}: bad train option value in {opts}") from None
    return len(points) * len(cfg["seeds"]) * int(cfg["num_samples"])


# --- one trial (in a Ray worker) ------------------------------------------------------------------
def train_trial(params: dict[str, Any], cfg: dict[str, Any]) -> None:
    """A Ray Tune function trainable: ``train.train.train_run`` in the trial's working directory."""
    import ray
    from ray import tune

    from gantry_env.fileio import write_json_atomic
    from train.train import train_run

    work = Path.cwd()  # Ray's trial working directory: its files are synced to the trial's storage folder
    ckpt_dir = work.parent / f"{work.name}.checkpoints"  # not synced: it goes through Ray's checkpoints
    if ckpt_dir.exists():
        shutil.rmtree(ckpt_dir)
    restored = tune.get_checkpoint()
    if restored is not None:  # Tune restarted this trial: continue from its last reported checkpoint
        restored.to_directory(str(ckpt_dir))
        _restore_curve(ckpt_dir, work)
    opts = trial_options(cfg, params)
    opts.update(out=str(work), checkpoint_dir=str(ckpt_dir), resume=restored is not None)
    reported: dict[str, Any] = {"model": None}

    def checkpoint_if_new(run: Any) -> Any:
        model = run.state.get("model")
        if model is None or model == reported["model"] or not (run.ckpt_dir / "state.json").exists():
            return None
        reported["model"] = model
        write_json_atomic(run.ckpt_dir / CURVE_COPY, run.curve)  # the curve so far goes with the checkpoint
        return tune.Checkpoint.from_directory(str(run.ckpt_dir))

    def on_eval(row: dict[str, Any], run: Any) -> None:
        metrics = {METRIC: row["success_rate"], "env_steps": row["env_steps"], "phase": row["phase"]}
        metrics |= {"final_distance": row["final_distance"], "wall_s_run": row["wall_s"], "done": False}
        tune.report(metrics, checkpoint=checkpoint_if_new(run))

    meta = train_run(opts, on_eval=on_eval)
    final = meta.get("final_validation") or {}
    last_model = _read_state_model(ckpt_dir)  # the run's last checkpoint (written after its last evaluation)
    last_ckpt = None
    if last_model is not None and last_model != reported["model"]:
        write_json_atomic(ckpt_dir / CURVE_COPY, json.loads((work / "curve.json").read_text()))
        last_ckpt = tune.Checkpoint.from_directory(str(ckpt_dir))
    tune.report(
        {
            METRIC: float(final.get("success_rate", math.nan)),
            "test_success_rate": float(meta["evaluation"]["success_rate"]),
            "env_steps": int(meta["env_steps_used"]),
            "phase": "final",
            "final_distance": float(final.get("final_distance", math.nan)),
            "wall_s_run": float(meta["wall_s"]),
            "done": True,
            "node_id": ray.get_runtime_context().get_node_id(),  # the Ray node the trial ran on
        },
        checkpoint=last_ckpt,
    )


def _read_state_model(ckpt_dir: Path) -> str | None:
    state = ckpt_dir / "state.json"
    return json.loads(state.read_text()).get("model") if state.exists() else None


def _restore_curve(ckpt_dir: Path, work: Path) -> None:
    """The curve up to the checkpoint's step count, back where train.train --resume reads it."""
    from gantry_env.fileio import write_json_atomic

    copy, state = ckpt_dir / CURVE_COPY, ckpt_dir / "state.json"
    if copy.exists() and state.exists():
        steps = int(json.loads(state.read_text()).get("num_timesteps", 0))
        rows = [r for r in json.loads(copy.read_text()) if r["env_steps"] <= steps]
        write_json_atomic(work / "curve.json", rows)


# --- running it -----------------------------------------------------------------------------------
def _is_uri(storage: str) -> bool:
    return "://" in storage


def _trial_dirname(trial: Any) -> str:
    """``<trial id>_seed=0_learning_rate=0.001``: short, and only characters every filesystem takes."""
    parts = [f"{k}={v}" for k, v in sorted(trial.config.items(), key=lambda kv: (kv[0] != "seed", kv[0]))]
    name = re.sub(r"[^\w.=+-]+", "-", "_".join([trial.trial_id, *parts]))
    return name[:120]


def param_space(cfg: Mapping[str, Any]) -> dict[str, Any]:
    from ray import tune

    space: dict[str, Any] = {"seed": tune.grid_search(list(cfg["seeds"]))}
    space |= {k: tune.grid_search(list(v)) for k, v in cfg["grid"].items()}
    space |= {k: _search_domain(v) for k, v in cfg["search"].items()}
    return space


def init_ray(address: str | None, num_cpus: int | None, per_trial_cpu: float) -> dict[str, float]:
    """A local Ray instance (``num_cpus`` of this machine's cores, no dashboard) or the cluster at ``address``."""
    import ray

    if address is None:
        cores = os.cpu_count() or 1
        n = cores if num_cpus is None else num_cpus
        if not 1 <= n <= cores:
            raise SweepError(f"--num-cpus must be within 1..{cores} (this machine's cores); got {n}")
        if per_trial_cpu > n:
            raise SweepError(f"a trial asks for {per_trial_cpu:g} CPUs; the local Ray instance has {n}")
        ray.init(num_cpus=n, include_dashboard=False, runtime_env=RUNTIME_ENV)
    else:
        if num_cpus is not None:
            raise SweepError("--num-cpus is for a local Ray instance; a cluster's nodes set theirs (ray start)")
        ray.init(address=address, runtime_env=RUNTIME_ENV)
    total = {k: float(v) for k, v in ray.cluster_resources().items()}
    if per_trial_cpu > total.get("CPU", 0.0):
        ray.shutdown()
        raise SweepError(f"a trial asks for {per_trial_cpu:g} CPUs; the Ray cluster has {total.get('CPU', 0.0):g}")
    return total


def run_sweep(
    cfg: dict[str, Any], storage: str, address: str | None = None, num_cpus: int | None = None, resume: bool = False
) -> tuple[list[dict[str, Any]], str]:
    """Run every trial with Ray Tune; returns (one row per trial, the experiment's path or URI)."""
    import ray
    from ray import tune

    exp_path = f"{storage.rstrip('/')}/{cfg['name']}"
    exists = tune.Tuner.can_restore(exp_path)
    if exists and not resume:
        raise SweepError(f"{exp_path} holds a sweep already: --resume to continue it, or --name / --storage another")
    if resume and not exists:
        raise SweepError(f"--resume: no sweep to continue in {exp_path}")
    resources = {"cpu": cfg["resources"]["cpu"]}
    init_ray(address, num_cpus, float(resources["cpu"]))
    try:
        trainable = tune.with_resources(tune.with_parameters(train_trial, cfg=cfg), resources)
        if resume:
            tuner = tune.Tuner.restore(exp_path, trainable=trainable, resume_errored=True)
        else:
            tuner = tune.Tuner(
                trainable,
                param_space=param_space(cfg),
                tune_config=tune.TuneConfig(
                    metric=METRIC,
                    mode="max",
                    num_samples=int(cfg["num_samples"]),
                    max_concurrent_trials=cfg["max_concurrent"],
                    trial_dirname_creator=_trial_dirname,
                ),
                run_config=tune.RunConfig(
                    name=cfg["name"],
                    storage_path=storage,
                    sync_config=tune.SyncConfig(sync_artifacts=True),
                    checkpoint_config=tune.CheckpointConfig(num_to_keep=1),
                    failure_config=tune.FailureConfig(max_failures=0),
                    verbose=1,
                ),
            )
        grid = tuner.fit()
        rows = [_result_row(grid[i], cfg) for i in range(len(grid))]
    finally:
        ray.shutdown()
    return rows, exp_path


def _result_row(r: Any, cfg: Mapping[str, Any]) -> dict[str, Any]:
    m = r.metrics or {}
    varied = {k: r.config.get(k) for k in [*cfg["grid"], *cfg["search"]]}
    error = None if r.error is None else " ".join(str(r.error).split())[-500:]
    return {
        "trial": m.get("trial_id") or Path(str(r.path)).name.split("_")[0],
        "status": "ERROR" if r.error is not None else ("TERMINATED" if m.get("done") else "INCOMPLETE"),
        "seed": r.config.get("seed"),
        "params": varied,
        METRIC: m.get(METRIC),
        "test_success_rate": m.get("test_success_rate") if m.get("done") else None,
        "env_steps": m.get("env_steps"),
        "wall_s": m.get("time_total_s"),
        "node_id": m.get("node_id"),
        "node_ip": m.get("node_ip"),
        "path": str(r.path),
        "checkpoint": None if r.checkpoint is None else str(r.checkpoint.path),
        "error": error,
    }


# --- the summary ----------------------------------------------------------------------------------
def _num(x: Any) -> float | None:
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else float(x)


def summarize(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per hyperparameter setting: the mean, standard deviation and range of the metric over its seeds."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault(yaml.safe_dump(row["params"], default_flow_style=True).strip(), []).append(row)
    out = []
    for rs in groups.values():
        vals = [v for v in (_num(r[METRIC]) for r in rs if r["status"] == "TERMINATED") if v is not None]
        tests = [v for v in (_num(r["test_success_rate"]) for r in rs if r["status"] == "TERMINATED") if v is not None]
        mean = sum(vals) / len(vals) if vals else None
        std = (
            math.sqrt(sum((v - mean) ** 2 for v in vals) / (len(vals) - 1))
            if mean is not None and len(vals) > 1
            else None
        )
        out.append({
            "params": rs[0]["params"],
            "seeds": sorted(r["seed"] for r in rs),
            "finished": len(vals),
            f"{METRIC}_mean": mean,
            f"{METRIC}_std": std,
            f"{METRIC}_min": min(vals) if vals else None,
            f"{METRIC}_max": max(vals) if vals else None,
            "test_success_rate_mean": sum(tests) / len(tests) if tests else None,
        })  # fmt: skip
    out.sort(key=lambda g: -1.0 if g[f"{METRIC}_mean"] is None else -g[f"{METRIC}_mean"])
    return out


def _f(x: Any, nd: int = 3) -> str:
    return "–" if _num(x) is None else f"{float(x):.{nd}f}"


def summary_markdown(
    cfg: Mapping[str, Any], exp_path: str, rows: list[dict[str, Any]], groups: list[dict[str, Any]]
) -> str:
    def params(p: Mapping[str, Any]) -> str:
        return ", ".join(f"{k}={v}" for k, v in p.items()) or "(defaults)"

    lines = [
        f"# Sweep {cfg['name']}: {cfg['algo']} on {cfg['env']}, {cfg['timesteps']} env steps per trial",
        "",
        f"Results: `{exp_path}`. Metric: validation success rate (seeds 20000..) of each trial's saved policy;"
        " test: held-out seeds 10000...",
        "",
        "| hyperparameters | seeds | finished | success (mean) | std | min | max | test success (mean) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for g in groups:
        lines.append(
            f"| {params(g['params'])} | {', '.join(map(str, g['seeds']))} | {g['finished']} | "
            f"{_f(g[f'{METRIC}_mean'])} | {_f(g[f'{METRIC}_std'])} | {_f(g[f'{METRIC}_min'])} | "
            f"{_f(g[f'{METRIC}_max'])} | {_f(g['test_success_rate_mean'])} |"
        )
    lines += ["", "| trial | status | seed | hyperparameters | success | test success | env steps | wall [s] | node |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for r in rows:
        node = "–" if r.get("node_id") is None else f"{r.get('node_ip') or '?'} ({str(r['node_id'])[:8]})"
        lines.append(
            f"| {r['trial']} | {r['status']} | {r['seed']} | {params(r['params'])} | {_f(r[METRIC])} | "
            f"{_f(r['test_success_rate'])} | {r['env_steps'] if r['env_steps'] is not None else '–'} | "
            f"{_f(r['wall_s'], 1)} | {node} |"
        )
    return "\n".join(lines) + "\n"


def write_summary(cfg: Mapping[str, Any], exp_path: str, rows: list[dict[str, Any]], folder: Path) -> tuple[Path, Path]:
    from gantry_env.fileio import write_atomic, write_json_atomic

    groups = summarize(rows)
    doc = {
        "name": cfg["name"],
        "env": cfg["env"],
        "algo": cfg["algo"],
        "timesteps": cfg["timesteps"],
        "metric": METRIC,
        "experiment": exp_path,
        "by_params": groups,
        "trials": rows,
    }
    folder.mkdir(parents=True, exist_ok=True)
    js = write_json_atomic(folder / "summary.json", doc)
    md = write_atomic(folder / "summary.md", summary_markdown(cfg, exp_path, rows, groups))
    return js, md


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        cfg = load_config(args.config)
        if args.name is not None:
            if not re.fullmatch(r"[\w.-]+", args.name):
                raise SweepError(f"--name must be letters, digits, _ . - only; got {args.name!r}")
            cfg["name"] = args.name
        storage = args.storage if _is_uri(args.storage) else str(Path(args.storage).resolve())
        exp_local = None if _is_uri(storage) else Path(storage) / cfg["name"]
        summary_dir = Path(args.summary) if args.summary else (exp_local or Path(DEFAULT_STORAGE) / cfg["name"])
        rows, exp_path = run_sweep(cfg, storage, address=args.address, num_cpus=args.num_cpus, resume=args.resume)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted (continue with --resume)", file=sys.stderr)
        return 130
    except Exception as e:  # bad input: one line (trial failures are in the summary instead)
        return cli.report_failure(PROG, e, expected=(SweepError,))
    js, md = write_summary(cfg, exp_path, rows, summary_dir)
    print(md.read_text(), end="")
    print(f"wrote {js} and {md}", file=sys.stderr)
    failed = [r["trial"] for r in rows if r["status"] != "TERMINATED"]
    if failed:
        print(
            f"{PROG}: {len(failed)} trial(s) did not finish: {', '.join(failed)} (see {md}; --resume continues)",
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
