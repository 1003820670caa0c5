"""The repository's Markdown stands on its own: every link and image points at a file in it.

A moved or deleted plot, a renamed doc, a curve that a README table shows but no run wrote, or a link
to a page outside the repository fails here. So does an absolute path of a machine (a home or work
directory) in any tracked text file: a log copied with its interpreter's path, a result file that
records where it was written.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SKIP = {"build", "dist", "node_modules"}  # build outputs, not the repository's docs


def _ours(name: str) -> bool:
    """A folder of the repository's own: not hidden (``.venv``, ``.git``), no build output or egg-info."""
    return not (name.startswith(".") or name in SKIP or name.endswith(".egg-info"))


def _markdown_files() -> list[Path]:
    out = []
    for folder, dirs, files in os.walk(ROOT):
        dirs[:] = [d for d in dirs if _ours(d)]  # not into .venv and the like
        out += [Path(folder) / f for f in files if f.endswith(".md")]
    return sorted(out)


MARKDOWN = _markdown_files()
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")  # [text](target) and ![alt](target)
MACHINE_PATH = r"(/home/|/Users/|/work/|/root/|[A-Za-z]:\\Users\\)"


def test_the_docs_are_found() -> None:
    names = {str(p.relative_to(ROOT)) for p in MARKDOWN}
    assert {"README.md", "runs/README.md", "docs/rack.md"} <= names, names


def _links(path: Path) -> list[tuple[int, str]]:
    out = []
    in_code = False
    for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if line.lstrip().startswith("```"):
            in_code = not in_code
        if in_code or line.startswith("    "):  # code blocks hold commands, not links
            continue
        out += [(i, t) for t in LINK.findall(line)]
    return out


@pytest.mark.parametrize("path", MARKDOWN, ids=[str(p.relative_to(ROOT)) for p in MARKDOWN])
def test_every_link_is_a_file_of_the_repository(path: Path) -> None:
    bad = []
    for line, target in _links(path):
        if target.startswith("#"):  # an anchor in the same page
            continue
        if re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target) or target.startswith(("/", "//")):
            bad.append(f"line {line}: {target} (outside the repository: link a file of it instead)")
            continue
        file = (path.parent / target.split("#", 1)[0]).resolve()
        if not file.is_relative_to(ROOT):
            bad.append(f"line {line}: {target} (leaves the repository)")
        elif not file.exists():
            bad.append(f"line {line}: {target} (no such file)")
    assert not bad, f"{path.relative_to(ROOT)}:\n" + "\n".join(bad)


def test_the_link_check_can_fail(tmp_path: Path) -> None:
    """The link pattern finds links and images (so the test above does not pass on none)."""
    page = tmp_path / "page.md"
    page.write_text("see [a](docs/a.md) and ![b](runs/x/curves.png)\n\n    python -m x [c](d)\n")
    assert [t for _, t in _links(page)] == ["docs/a.md", "runs/x/curves.png"]
    assert sum(len(_links(p)) for p in MARKDOWN) > 20


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(), reason="not a git checkout")
def test_no_tracked_file_names_a_machines_path() -> None:
    found = subprocess.run(
        ["git", "grep", "-n", "-I", "-E", MACHINE_PATH, "--", ".", ":!tests/test_docs.py"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert found.returncode in (0, 1), found.stderr
    assert found.returncode == 1, "absolute paths of a machine in tracked files:\n" + found.stdout[:3000]
