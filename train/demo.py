"""`make demo`: the report's checks reproduced, each task's scripted controller and best learned policy on a
few held-out episodes, the rendered pictures and one video. Everything lands under ``outputs/``.

``python -m train.demo [--out outputs] [--episodes N] [--quick]``: ``--episodes`` per policy and task
(default 10), ``--quick`` 2 of them and a shorter video (``--episodes`` wins when both are given).

Each task runs on the id of its best learned policy (``train.report.best_learned``: the committed
``runs/NAME/policy.zip``), beside the scripted Jacobian-IK controller on the same id and seeds; a task
without a committed policy runs the scripted controller on its newest sparse id with committed results.
The table also gives the committed results (``train.compare``: 200 held-out episodes per policy).
The full comparison of every committed policy is its own command: ``python -m train.compare`` (hours).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

EPISODES = 10  # per policy and task
QUICK_EPISODES = 2
SEED = 10_000  # the first held-out seed (train.compare's)
VIDEO_STEPS = 80  # the video's episode: the learned pick-and-place policy succeeds near step 55, then holds
QUICK_VIDEO_STEPS = 60
VIDEO_SIZE = (480, 360)
VIDEO_TASK = "pick_and_place"
ROOT = Path(__file__).resolve().parents[1]


def _section(title: str) -> None:
    print(f"\n=== {title} " + "=" * max(0, 70 - len(title)), flush=True)


@dataclass(frozen=True)
class DemoTask:
    """A task of the demo: the id it runs on and its best learned policy (None: none committed)."""

    task: str
    env_id: str
    run: str | None  # runs/<run>/policy.zip
    learned_row: dict[str, Any] | None  # its train.compare row (held-out seeds)


def plan(root: Path = ROOT) -> list[DemoTask]:
    """One entry per registered task, in the registration table's order."""
    import gantry_env
    from gantry_env.registration import ENV_SPECS
    from train import report

    tasks: dict[str, list[str]] = {}
    for eid in gantry_env.ENV_IDS:
        tasks.setdefault(ENV_SPECS[eid][0]["task"], []).append(eid)
    out = []
    for task, ids in tasks.items():
        best: tuple[str, str, dict[str, Any]] | None = None
        for eid in ids:
            found = report.best_learned(eid, root)
            if found is None:
                continue
            run = report.runs_of(found[1])[0]
            if (root / "runs" / run / "policy.zip").is_file() and (
                best is None or found[1]["success_rate"] > best[2]["success_rate"]
            ):
                best = (eid, run, found[1])
        if best is not None:
            out.append(DemoTask(task, best[0], best[1], best[2]))
        else:  # the newest sparse id, of those with committed scripted results if any
            sparse = [eid for eid in ids if ENV_SPECS[eid][0]["reward_type"] == "sparse"] or ids
            known = [eid for eid in sparse if committed_scripted(eid, root) is not None] or sparse
            out.append(DemoTask(task, known[-1], None, None))
    return out


def committed_scripted(env_id: str, root: Path = ROOT) -> tuple[float, int] | None:
    """The scripted controller's committed (success, episodes) on an id: its held-out row of ``train.compare``,
    else its result file of ``benchmarks/results/scripted/`` at the id's default control type."""
    from gantry_env.registration import control_types_of
    from train import report

    row = report.scripted_held_out(env_id, root)
    if row is None:
        row = report.scripted_result(env_id, control_types_of(env_id)[0], root)
    return None if row is None else (row["success_rate"], row["episodes"])


def _load(run: str, root: Path) -> tuple[Any, dict[str, Any]]:
    from train.sb3io import load_sb3_model

    meta = json.loads((root / "runs" / run / "policy.json").read_text())
    model, _ = load_sb3_model(root / "runs" / run / "policy.zip", meta.get("algo"))
    return model, meta


def _evaluate(env_id: str, policy: Any, meta: dict[str, Any] | None, episodes: int, **kw: Any) -> Any:
    from gantry_env.evaluation import evaluate_policy
    from gantry_env.registration import older_versions

    env_kwargs = {k: v for k, v in ((meta or {}).get("env_kwargs") or {}).items() if k != "control_type"}
    control_type = None if meta is None else meta.get("control_type")
    with older_versions():  # the committed policies were trained on v0 and v1 ids: those ids on purpose
        return evaluate_policy(env_id, policy, episodes=episodes, seed=SEED, control_type=control_type,
                               env_kwargs=env_kwargs, keep_episodes=False, **kw)  # fmt: skip


def _rate(rate: float | None) -> str:
    return "–" if rate is None else f"{rate:.3f}"


def _committed(c: dict[str, Any] | None) -> str:
    if c is None:
        return "–"
    seeds = c.get("training_seeds")
    return f"{c['success_rate']:.3f} ({c['episodes']} ep." + (f" × {seeds} seeds)" if seeds else ")")


def policies_table(tasks: list[DemoTask], episodes: int, root: Path = ROOT) -> tuple[str, list[dict[str, Any]]]:
    """Each task's scripted controller and best learned policy on ``episodes`` held-out episodes."""
    from train import report

    rows = []
    for t in tasks:
        t0 = time.perf_counter()
        scripted = _evaluate(t.env_id, "scripted", None, episodes)
        learned = None
        if t.run is not None:
            model, meta = _load(t.run, root)
            learned = _evaluate(t.env_id, model, meta, episodes)
        committed = committed_scripted(t.env_id, root)
        row = {
            "task": t.task, "env_id": t.env_id, "episodes": episodes, "seeds": [SEED, SEED + episodes - 1],
            "scripted": scripted.success_rate, "learned_policy": t.run,
            "learned": None if learned is None else learned.success_rate,
            "scripted_committed": None if committed is None else {"success_rate": committed[0],
                                                                   "episodes": committed[1]},
            "learned_committed": None if t.learned_row is None else {
                "success_rate": t.learned_row["success_rate"], "episodes": t.learned_row["episodes"],
                "training_seeds": t.learned_row.get("n_seeds", 1)},
            "wall_s": round(time.perf_counter() - t0, 2),
        }  # fmt: skip
        rows.append(row)
        print(f"{t.env_id}: scripted {_rate(row['scripted'])}, {t.run or 'no learned policy'} "
              f"{_rate(row['learned'])} ({row['wall_s']:.1f} s)", flush=True)  # fmt: skip
    header = ["task", "id", f"scripted ({episodes} ep.)", "scripted, committed", "best learned policy",
              f"learned ({episodes} ep.)", "learned, committed (training seeds: their mean)"]  # fmt: skip
    cells = [[r["task"], f"`{r['env_id']}`", _rate(r["scripted"]), _committed(r["scripted_committed"]),
              "–" if r["learned_policy"] is None else f"`runs/{r['learned_policy']}`", _rate(r["learned"]),
              _committed(r["learned_committed"])] for r in rows]  # fmt: skip
    text = (
        f"Held-out seeds {SEED}..{SEED + episodes - 1}; success = `is_success` on the episode's last step. "
        "Committed: `train.compare` on the held-out seeds 10000..10199, else the scripted controller's "
        "result file (`benchmarks/results/scripted/`, seeds 0..999).\n\n" + report.table(header, cells)
    )
    return text, rows


def video(tasks: list[DemoTask], path: Path, steps: int, root: Path = ROOT) -> str:
    """The first held-out episode of the pick-and-place task's best learned policy (else the scripted one),
    ``steps`` steps long, from the camera on the crab."""
    t = next(t for t in tasks if t.task == VIDEO_TASK)
    policy, meta = _load(t.run, root) if t.run is not None else ("scripted", None)
    r = _evaluate(t.env_id, policy, meta, 1, video=path, video_size=VIDEO_SIZE, max_episode_steps=steps)
    print(f"{t.env_id}, {t.run or 'scripted'}, seed {SEED}, {steps} steps: success {r.success_rate:.0f}")
    return str(r.video)


def main(argv: list[str] | None = None) -> None:
    from train import cli

    ap = cli.parser("python -m train.demo", __doc__)
    ap.add_argument("--out", type=Path, default=Path("outputs"), help="output directory (default: outputs)")
    ap.add_argument("--episodes", type=int, default=None, help=f"episodes per policy and task (default: {EPISODES})")
    ap.add_argument("--quick", action="store_true", help=f"{QUICK_EPISODES} episodes each, a shorter video")
    args = ap.parse_args(argv)
    episodes = args.episodes if args.episodes is not None else QUICK_EPISODES if args.quick else EPISODES
    if episodes < 1:
        ap.error(f"--episodes must be >= 1; got {episodes}")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    from gantry_env.fileio import write_atomic, write_json_atomic

    _section("1. Forward kinematics against the report's numbers")
    from gantry_env.report.checks import fk_check_markdown

    table = fk_check_markdown()
    print(table)
    print(f"-> {write_atomic(out / 'fk_table.md', table + chr(10))}")

    _section("2. The report's circle (IK) and a straight tcp line across the floor")
    from gantry_env.report import validation

    validation.main(["--out", str(out / "validation")])

    _section("3. Workspace: the report's figure 10 and the whole gantry's")
    from gantry_env.report import workspace

    workspace.main(["--out", str(out / "workspace")])

    _section("4. Rendered pictures")
    from train import pictures

    pictures.main(["--out", str(out / "pictures")])

    _section(f"5. Each task: the scripted controller and the best learned policy, {episodes} episodes each")
    tasks = plan()
    text, rows = policies_table(tasks, episodes)
    print("\n" + text)
    print(f"-> {write_atomic(out / 'policies.md', text + chr(10))}")
    print(f"-> {write_json_atomic(out / 'policies.json', rows)}")

    _section("6. A video")
    print(f"-> {video(tasks, out / 'video' / 'pick_and_place.mp4', QUICK_VIDEO_STEPS if args.quick else VIDEO_STEPS)}")

    print(f"\nDone in {time.perf_counter() - t0:.0f} s; everything is under {out.resolve()}")
    print("Every committed policy on 200 held-out episodes: python -m train.compare (writes outputs/compare/)")


if __name__ == "__main__":
    main()
