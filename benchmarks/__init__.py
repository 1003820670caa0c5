"""Speed and accuracy benchmarks, ``python -m benchmarks.NAME`` (``make bench``).

Each writes its result file under :data:`OUTPUTS` (git-ignored) unless ``--out`` names another; the
committed results that the docs' tables are written from (``make docs``) are ``benchmarks/results/*.json``,
rewritten only when named: ``--out benchmarks/results/NAME.json``.
"""

from pathlib import Path

OUTPUTS = Path("outputs") / "benchmarks"


def default_out(name: str) -> Path:
    """The default result file of benchmark ``name``: ``outputs/benchmarks/<name>.json``."""
    return OUTPUTS / f"{name}.json"
