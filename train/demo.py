"""`make demo`: the report's validations reproduced, the scripted controller evaluated, and the
scripted-vs-learned comparison on the committed policies. Everything lands under ``outputs/``.

``python -m train.demo [--out outputs] [--episodes N] [--quick]``
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")


def _section(title: str) -> None:
    print(f"\n=== {title} " + "=" * max(0, 70 - len(title)), flush=True)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("outputs"), help="output directory (default: outputs)")
    ap.add_argument("--episodes", type=int, default=50, help="episodes per evaluation (default: 50)")
    args = ap.parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    _section("1. Forward kinematics against the report's numbers")
    from gantry_env.evaluation import write_atomic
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
        cmd = ["--env", env_id, "--policy", "scripted", "--episodes", str(args.episodes), "--seed", "10000"]
        cmd += ["--out", str(out / "scripted" / f"{name}.json")]
        if name == "pick_and_place":
            cmd += ["--video", str(out / "scripted" / "pick_and_place.mp4")]
        evaluate.main(cmd)

    _section("6. Scripted vs learned, on the committed policies")
    from train import compare

    compare.main(["--episodes", str(args.episodes), "--out", str(out / "compare")])

    print(f"\nDone in {time.perf_counter() - t0:.0f} s; everything is under {out.resolve()}")


if __name__ == "__main__":
    main()
