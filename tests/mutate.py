"""Apply each mutation of ``tests/mutations.yaml`` alone to a copy of the repository and run its tests.

    python -m tests.mutate                 # every mutation; exit 1 if one survives (or cannot be applied)
    python -m tests.mutate ID [ID ...]     # only these
    python -m tests.mutate --list          # the ids and what each breaks

The copy (a temporary folder, removed at the end) holds the working tree's files as they are: the
tracked ones and the untracked ones git does not ignore; the working tree itself is never touched.
First the listed tests run on the unmutated copy (they must pass, else nothing is learned); then, for
each mutation, its file gets the replacement in place of the original text (which must occur exactly
once), its tests run with ``pytest -x`` in the copy (``gantry_env`` imported from the copy), and the
file is restored. A mutation is killed when a test fails, survives when they all pass.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]
MUTATIONS = ROOT / "tests" / "mutations.yaml"
KEYS = ("id", "file", "original", "replacement", "tests", "description")


def load(path: Path = MUTATIONS) -> list[dict[str, Any]]:
    """The mutations, each checked for its keys (a ValueError names what is wrong)."""
    entries = yaml.safe_load(path.read_text())
    if not isinstance(entries, list):
        raise ValueError(f"{path}: a list of mutations expected")
    seen = set()
    for i, e in enumerate(entries):
        missing = [k for k in KEYS if not isinstance(e, dict) or k not in e]
        if missing:
            raise ValueError(f"{path}: entry {i} lacks {missing}")
        if e["id"] in seen:
            raise ValueError(f"{path}: id {e['id']!r} twice")
        if not isinstance(e["tests"], list) or not e["tests"]:
            raise ValueError(f"{path}: {e['id']}: tests must be a non-empty list")
        seen.add(e["id"])
    return entries


def copy_tree(dest: Path) -> None:
    """The working tree's tracked and untracked-but-not-ignored files, copied under ``dest``."""
    files = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT, check=True, capture_output=True,
    ).stdout.decode().split("\0")  # fmt: skip
    for name in filter(None, files):
        src = ROOT / name
        if src.is_file():  # a tracked file deleted in the working tree is left out
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)


def run_tests(copy: Path, tests: list[str]) -> tuple[int, str]:
    """pytest -x on ``tests`` in the copy, its gantry_env first on the path: (exit code, output tail)."""
    cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *tests]
    p = subprocess.run(cmd, cwd=copy, env=copy_env(copy), capture_output=True, text=True)
    return p.returncode, (p.stdout + p.stderr).strip()


def copy_env(copy: Path) -> dict[str, str]:
    """The environment of a run in the copy: its gantry_env (and train, tests) first on the path."""
    return {**os.environ, "PYTHONPATH": str(copy), "PYTHONDONTWRITEBYTECODE": "1"}


def imports_the_copy(copy: Path) -> bool:
    """Whether a run in the copy imports the copy's gantry_env and loads the copy's MJCF files."""
    code = "import gantry_env, gantry_env.model.assets as a; print(gantry_env.__file__); print(a.assets_dir())"
    p = subprocess.run([sys.executable, "-c", code], cwd=copy, env=copy_env(copy), capture_output=True, text=True)
    paths = p.stdout.split()
    return (
        p.returncode == 0 and len(paths) == 2 and all(Path(x).resolve().is_relative_to(copy.resolve()) for x in paths)
    )


def first_failure(output: str) -> str:
    """The first ``FAILED ...`` / ``ERROR ...`` line of pytest's summary (or the last line)."""
    lines = output.splitlines()
    hit = next((ln for ln in lines if ln.startswith(("FAILED", "ERROR"))), lines[-1] if lines else "")
    return hit[:160]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.mutate", description=__doc__.split("\n\n")[0])
    ap.add_argument("ids", nargs="*", help="mutation ids (default: all)")
    ap.add_argument("--list", action="store_true", help="print the ids and descriptions, run nothing")
    ap.add_argument("--show", action="store_true", help="print each mutated run's failure messages too")
    ap.add_argument("--mutations", type=Path, default=MUTATIONS, help="the list (default: tests/mutations.yaml)")
    args = ap.parse_args(argv)
    try:
        mutations = load(args.mutations)
    except (OSError, ValueError, yaml.YAMLError) as exc:
        print(f"{args.mutations}: {exc}", file=sys.stderr)
        return 2
    unknown = sorted(set(args.ids) - {m["id"] for m in mutations})
    if unknown:
        print(f"unknown mutation ids {unknown}; known: {[m['id'] for m in mutations]}", file=sys.stderr)
        return 2
    chosen = [m for m in mutations if not args.ids or m["id"] in args.ids]
    if args.list:
        for m in chosen:
            print(f"{m['id']}: {m['description']} ({m['file']})")
        return 0
    width = max(len(m["id"]) for m in chosen)
    with tempfile.TemporaryDirectory(prefix="gantry-mutate-") as tmp:
        copy = Path(tmp)
        copy_tree(copy)
        if not imports_the_copy(copy):
            print("a run in the copy would not import the copy's gantry_env and MJCF files", file=sys.stderr)
            return 2
        tests = sorted({t for m in chosen for t in m["tests"]})
        t0 = time.perf_counter()
        rc, out = run_tests(copy, tests)
        if rc != 0:
            print(f"the tests fail without any mutation (exit {rc}): {first_failure(out)}\n{out[-3000:]}")
            return 2
        print(f"unmutated: {len(tests)} test ids pass ({time.perf_counter() - t0:.0f} s)")
        survived, broken = [], []
        for m in chosen:
            path = copy / m["file"]
            text = path.read_text() if path.is_file() else ""
            n = text.count(m["original"])
            if n != 1:
                broken.append(m["id"])
                print(f"{m['id']:<{width}}  NOT APPLIED  its original text occurs {n} times in {m['file']}")
                continue
            t0 = time.perf_counter()
            path.write_text(text.replace(m["original"], m["replacement"]))
            try:
                rc, out = run_tests(copy, m["tests"])
            finally:
                path.write_text(text)
            seconds = time.perf_counter() - t0
            if rc == 1:
                verdict = f"killed    {seconds:4.0f} s  {first_failure(out)}"
            elif rc == 0:
                survived.append(m["id"])
                verdict = f"SURVIVED  {seconds:4.0f} s  {m['description']}"
            else:
                broken.append(m["id"])
                verdict = f"ERROR     {seconds:4.0f} s  pytest exit {rc}: {first_failure(out)}"
            print(f"{m['id']:<{width}}  {verdict}", flush=True)
            if args.show:
                print("    " + "\n    ".join(ln for ln in out.splitlines() if ln.startswith("E ")), flush=True)
    killed = len(chosen) - len(survived) - len(broken)
    print(f"{killed} of {len(chosen)} mutations killed; survived: {survived or 'none'}; not run: {broken or 'none'}")
    return 1 if survived or broken else 0


if __name__ == "__main__":
    sys.exit(main())
