"""The suite's own bookkeeping: each known slow failure names a slow test that exists.

``KNOWN_SLOW_FAILURES`` (``tests/expert_runs.py``) marks slow tests as expected to fail on a recorded
finding. A key that no longer names a collected test (a renamed test, a dropped case) would mark
nothing; this collects the slow tests and fails on it.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from expert_runs import KNOWN_SLOW_FAILURES

ROOT = Path(__file__).resolve().parents[1]


def test_every_known_slow_failure_names_a_collected_slow_test() -> None:
    files = sorted({key.split("::")[0] for key in KNOWN_SLOW_FAILURES})
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-m", "slow", "-p", "no:cacheprovider", *files],
        cwd=ROOT, capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    collected = {line.strip() for line in out.stdout.splitlines() if "::" in line}
    missing = sorted(set(KNOWN_SLOW_FAILURES) - collected)
    assert not missing, f"known slow failures that name no slow test: {missing}"
