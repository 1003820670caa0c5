"""`make demo`: the report's validations reproduced, the scripted controller evaluated, and the
scripted-vs-learned comparison on the committed policies. Everything lands under ``outputs/``.

``python -m train.demo [--out outputs] [--episodes N] [--quick]``: ``--episodes`` per evaluation
(default 50), ``--quick`` 5 of them (the same steps, a fraction of the time; ``--episodes`` wins
when both are given).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

EPISODES = 50  # per evaluation (scripted controller, each committed policy)
QUICK_EPISODES = 5


def _section(title: str) -> None:
    print(f"\n=== {title} " + "=" * max(0, 70 - len(title)), flush=True)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("outputs"), help="output directory (default: outputs)")
    ap.add_argument("--episodes", type=int, default=None, help=f"episodes per evaluation (default: {EPISODES})")
    ap.add_argument("--quick", action="store_true", help=f"{QUICK_EPISODES} episodes per evaluation")
    args = ap.parse_args(argv)
    episodes = args.episodes if args.episodes is not None else QUICK_EPISODES if args.quick else EPISODES
    if episodes < 1:
        ap.error(f"--episodes must be >= 1; got {episodes}")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    _section("1. Forward kinematics against the report's numbers")
    from gantry_env.fileio import write_atomic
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

    _section("5. Scripted Jacobian-IK controller on both tasks")
    from train import evaluate

    for env_id, name in (("GantryReach-v0", "reach"), ("GantryPickAndPlace-v0", "pick_and_place")):
        cmd = ["--env", env_id, "--policy", "scripted", "--episodes", str(episodes), "--seed", "10000"]
        cmd += ["--out", str(out / "scripted" / f"{name}.json")]
        if name == "pick_and_place":
            cmd += ["--video", str(out / "scripted" / "pick_and_place.mp4")]
        if evaluate.main(cmd) != 0:
            raise SystemExit(f"demo: python -m train.evaluate {' '.join(cmd)} failed")

    _section("6. Scripted vs learned, on the committed policies")
    from train import compare

    cmp = out / "compare"
    if compare.main(["--episodes", str(episodes), "--out", str(cmp), "--results", str(cmp / "training.json")]) != 0:
        raise SystemExit("demo: python -m train.compare failed")

    print(f"\nDone in {time.perf_counter() - t0:.0f} s; everything is under {out.resolve()}")


if __name__ == "__main__":
    main()
