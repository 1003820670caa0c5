"""How a benchmark names its machine and its command in what it prints (standard library only)."""

from __future__ import annotations

import os
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent  # the repository


def machine_label() -> str:
    """The machine as a table header names it, e.g. ``"2-core CPU"``."""
    return f"{os.cpu_count()}-core CPU"


def command_line(module: str, argv: Sequence[str] | None = None) -> str:
    """The command that ran ``python -m module`` with ``argv`` (default: this process's arguments).

    The interpreter is given relative to the repository when it lives there (``.venv/bin/python``),
    else by its name: no machine paths in the printed tables and result files.
    """
    exe = Path(sys.executable)
    try:
        python = exe.relative_to(ROOT).as_posix()
    except ValueError:
        python = exe.name
    args = sys.argv[1:] if argv is None else list(argv)
    return " ".join([python, "-m", module, *(shlex.quote(a) for a in args)])


def table_header(module: str, argv: Sequence[str] | None = None) -> str:
    """One line above a printed table: the machine and the command, e.g. ``2-core CPU, `... -m module` ``."""
    return f"{machine_label()}, `{command_line(module, argv)}`"
