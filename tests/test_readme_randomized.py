"""README's table of the scripted experts under domain randomisation against the result files behind it.

Each row of the table (``| env | control | episodes | success (95 % CI) |``) must print what
``train.evaluate --randomize`` wrote to ``benchmarks/results/randomized/ENV_CONTROL[_GATE...].json``: the
same env, control type, gates and episode count, the success rate and its 95 % interval as README
rounds them. A re-measured file, or a row copied from another, fails here.
"""

from __future__ import annotations

import json
import re

import pytest
from readme_tables import README, table_cells

ROOT = README.parent
HEADER = "| env | control | episodes | success (95 % CI) |"
SUCCESS = re.compile(r"^\**(?P<rate>[01]\.\d{3})\**\s*\((?P<lo>[01]\.\d{3})[–-](?P<hi>[01]\.\d{3})\)")
GATE = re.compile(r"--gate (\w+)=([\d.]+)")


def _rows() -> list[list[str]]:
    lines = README.read_text(encoding="utf-8").splitlines()
    start = lines.index(HEADER) + 2  # the header, the rule
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        rows.append(table_cells(line))
    return rows


ROWS = _rows()


def test_the_table_is_found() -> None:
    assert len(ROWS) >= 13 and {r[0] for r in ROWS} >= {"GantryStack-v1", "GantryRackStore-v1"}


@pytest.mark.parametrize("row", ROWS, ids=[f"{r[0]}-{r[1]}" for r in ROWS])
def test_row_is_its_result_file(row: list[str]) -> None:
    env_id, control, episodes, success = row
    control_type = control.split(",")[0].strip()
    gates = {k: float(v) for k, v in GATE.findall(control)}
    path = ROOT / "benchmarks/results/randomized" / "_".join([env_id, control_type, *gates])
    result = json.loads(path.with_suffix(".json").read_text())
    assert (result["env_id"], result["control_type"]) == (env_id, control_type)
    assert result["env_kwargs"].get("randomize") is True
    assert result["episodes"] == int(episodes.replace(",", ""))
    for name, value in gates.items():
        assert f"{name}={value:g}" in result["policy"], result["policy"]
    if not gates:
        assert result["policy"] == "scripted"
    m = SUCCESS.match(success)
    assert m is not None, success
    assert f"{result['success_rate']:.3f}" == m["rate"]
    lo, hi = result["success_rate_ci95"]
    assert (f"{lo:.3f}", f"{hi:.3f}") == (m["lo"], m["hi"])
