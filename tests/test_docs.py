"""The repository's Markdown stands on its own: every link and image points at a file in it.

A moved or deleted plot, a renamed doc, a curve that a README table shows but no run wrote, or a link
to a page outside the repository fails here. So does an absolute path of the machine in any tracked text
file (the checkout's folder, the user's home, an interpreter's ``site-packages``): a log copied with its
interpreter's warnings, a result file that records where it was written.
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
#: an absolute path into a Python environment, "/.../site-packages/" (an interpreter's warning copied into a
#: log; POSIX ERE for git grep)
SITE_PACKAGES = r"(^|[^[:alnum:]_.~])/[^[:space:]\"'()]+/site-packages/"


def test_the_docs_are_found() -> None:
    names = {str(p.relative_to(ROOT)) for p in MARKDOWN}
    assert {"README.md", "runs/README.md", "docs/rack.md", "docs/results.md", "CHANGELOG.md"} <= names, names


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


def _machine_paths(repo: Path) -> list[str]:
    """The lines of ``repo``'s tracked text files (this file aside: its examples) that name an absolute
    path of this machine: the checkout's own folder, the user's home, an interpreter's ``site-packages``."""
    home = Path.home()
    mine = [str(repo.resolve()) + os.sep, *([str(home) + os.sep] if home != Path(home.anchor) else [])]
    grep = ["git", "grep", "-n", "-I"]
    spec = ["--", ".", ":!tests/test_docs.py"]
    out = []
    for args in (["-F", *(a for p in mine for a in ("-e", p))], ["-E", "-e", SITE_PACKAGES]):
        found = subprocess.run([*grep, *args, *spec], cwd=repo, capture_output=True, text=True, check=False)
        assert found.returncode in (0, 1), found.stderr  # 1: nothing found
        out += found.stdout.splitlines()
    return out


HAS_GIT = shutil.which("git") is not None


@pytest.mark.skipif(not HAS_GIT, reason="no git")
def test_the_machine_path_check_can_fail(tmp_path: Path) -> None:
    repo = tmp_path / "repo"
    repo.mkdir()
    lines = [f"{Path.home()}/x", f"{repo.resolve()}/runs", "/opt/py/lib/python3.11/site-packages/gymnasium/core.py:1"]
    clean = ["site-packages/gymnasium/core.py", "~/.minari/datasets", "runs/x/train.log"]
    (repo / "a.log").write_text("\n".join(lines + clean) + "\n")
    subprocess.run(["git", "init", "-q"], cwd=repo, check=True)
    subprocess.run(["git", "add", "a.log"], cwd=repo, check=True)
    assert sorted(_machine_paths(repo)) == sorted(f"a.log:{i}:{t}" for i, t in enumerate(lines, 1))


@pytest.mark.skipif(not HAS_GIT or not (ROOT / ".git").exists(), reason="not a git checkout")
def test_no_tracked_file_names_a_machines_path() -> None:
    bad = _machine_paths(ROOT)
    assert not bad, "absolute paths of this machine in tracked files:\n" + "\n".join(bad[:30])
