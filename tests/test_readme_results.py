"""README's learned-policy rows against what ``train.compare`` measured.

A table row that names one committed run (`` `runs/NAME` ``, not a row of several training seeds) and
prints a held-out success with its 95 % interval, "0.855 (0.80–0.90)", must print what was measured on
the held-out seeds 10000..10199 (200 episodes): by a ``train.compare`` output
(``runs/compare*/comparison.json``) or by the run's own evaluation (``runs/NAME/policy.json``); its
"env steps (teacher's)" cell, the run's counts there. A re-trained run, or a row copied from another,
fails here. The scripted controller's row of such a table must print what the table's own
``train.compare`` command measured for it (a changed expert fails here until the comparison is re-run).
A row of several training seeds (a "per seed" cell, "0.915, 1.000, 0.965") must print a comparison's row
of several seeds: its number of seeds, mean, interval across the seeds and each seed's success, and in
the cells after "per seed" its steps to success (the mean of the seeds' medians, "–" where none
succeeded), env steps and wall per seed (the means over the seeds).
"""

from __future__ import annotations

import json
import re
from typing import Any

import pytest
from readme_tables import README, printed_number, readme_lines, readme_lines_under, table_cells

ROOT = README.parent
RUN = re.compile(r"`runs/([A-Za-z0-9_]+)`")
RATE = r"(?P<rate>[01]\.\d{3})"  # a success rate, "0.855", and its interval, " (0.80–0.90" (closed by the caller)
CI = r"\s*\((?P<lo>[01]\.\d{2})[–-](?P<hi>[01]\.\d{2})"
SUCCESS = re.compile(rf"^\**{RATE}\**{CI}\)$")
STEPS = re.compile(r"^(?P<all>\d{1,3}(?:,\d{3})*) \((?P<teacher>\d{1,3}(?:,\d{3})*)\)$")


def _rows() -> list[tuple[str, str, str | None]]:
    """(run name, success cell, steps cell or None) of every README row that names exactly one run."""
    out = []
    for line in readme_lines():
        if not line.startswith("|") or "`_s" in line:  # a row of several seeds names `_s1`, `_s2`
            continue
        runs = set(RUN.findall(line))
        cells = table_cells(line)
        success = [c for c in cells if SUCCESS.match(c)]
        if len(runs) == 1 and len(success) == 1:
            steps = [c for c in cells if STEPS.match(c)]
            out.append((runs.pop(), success[0], steps[0] if len(steps) == 1 else None))
    return out


COMPARISONS = [  # every entry of every committed train.compare output, with the file it is in
    e | {"file": str(path.relative_to(ROOT))}
    for path in sorted((ROOT / "runs").glob("compare*/comparison.json"))
    for e in json.loads(path.read_text())
]


def _measured(name: str) -> list[dict[str, Any]]:
    """Policy ``name``'s held-out results: its entries in every committed ``train.compare`` output, and the
    run's own held-out evaluation at the end of its training (``policy.json``; the same seeds and
    evaluation, of the policy as it was then)."""
    out = [e for e in COMPARISONS if e["policy"] == name]
    meta_path = ROOT / "runs" / name / "policy.json"
    if meta_path.is_file():
        meta = json.loads(meta_path.read_text())
        ev = meta["evaluation"]
        if "success_rate_ci95_low" in ev:
            out.append({
                "file": str(meta_path.relative_to(ROOT)),
                "seeds": ev.get("seeds"),
                "episodes": ev["n_episodes"],
                "success_rate": ev["success_rate"],
                "ci95": [ev["success_rate_ci95_low"], ev["success_rate_ci95_high"]],
                "train_env_steps": meta["env_steps_used"],
                "teacher_env_steps": meta["teacher_env_steps"],
            })  # fmt: skip
    return out


ROWS = _rows()


def test_readme_has_the_rows() -> None:
    """The rows are found at all (so that the test below cannot pass on none)."""
    names = {r[0] for r in ROWS}
    assert {"rack_sac_dagger_frame", "pnp_sac_dagger_hold", "reach_sac_dagger", "rack_sac_her"} <= names, names


def _prints_rate(m: re.Match[str], entry: dict[str, Any]) -> bool:
    """The cell matched by ``m`` (``RATE`` and ``CI``) prints ``entry``'s success rate and its 95 % interval."""
    return (
        printed_number(m["rate"]).holds(entry["success_rate"])
        and printed_number(m["lo"]).holds(entry["ci95"][0])
        and printed_number(m["hi"]).holds(entry["ci95"][1])
    )


def _matches(entry: dict[str, Any], success: str, steps: str | None) -> bool:
    m = SUCCESS.match(success)
    assert m is not None
    if entry["seeds"] != [10000, 10199] or entry["episodes"] != 200:
        return False
    ok = _prints_rate(m, entry)
    if steps is not None:
        s = STEPS.match(steps)
        assert s is not None
        got = (int(s["all"].replace(",", "")), int(s["teacher"].replace(",", "")))
        ok &= got == (entry["train_env_steps"], entry["teacher_env_steps"])
    return bool(ok)


@pytest.mark.parametrize(("name", "success", "steps"), ROWS, ids=[f"{r[0]}-{i}" for i, r in enumerate(ROWS)])
def test_a_rows_success_and_steps_are_what_train_compare_measured(name: str, success: str, steps: str | None) -> None:
    entries = _measured(name)
    assert entries, f"README names runs/{name}, of which neither train.compare nor its policy.json has a result"
    measured = [
        (
            e["file"],
            round(e["success_rate"], 4),
            [round(c, 3) for c in e["ci95"]],
            e["train_env_steps"],
            e["teacher_env_steps"],
        )
        for e in entries
    ]
    assert any(_matches(e, success, steps) for e in entries), f"README: {success}, {steps}; measured: {measured}"


COMPARE_OUT = re.compile(r"python -m train\.compare .*--out (runs/compare\w*)")


def _scripted_rows() -> list[tuple[str, list[str]]]:
    """(the comparison folder, the row's cells) of every README table row of the scripted controller in a
    learned-policy table: the folder of the ``train.compare ... --out`` command nearest to it (the
    table's own, above or below it)."""
    lines = readme_lines()
    commands = [(i, m.group(1)) for i, line in enumerate(lines) if (m := COMPARE_OUT.search(line))]
    out = []
    for i, line in enumerate(lines):
        if line.startswith("| scripted IK |") and commands:
            folder = min(commands, key=lambda c: abs(c[0] - i))[1]
            out.append((folder, table_cells(line)))
    return out


SCRIPTED_ROWS = _scripted_rows()


def test_readme_has_the_scripted_rows() -> None:
    assert {f for f, _ in SCRIPTED_ROWS} >= {"runs/compare_stack", "runs/compare_rack"}


@pytest.mark.parametrize(("folder", "cells"), SCRIPTED_ROWS, ids=[f for f, _ in SCRIPTED_ROWS])
def test_a_scripted_row_is_what_its_comparison_measured(folder: str, cells: list[str]) -> None:
    """The scripted row's success (95 % CI), median steps to success and mean final distance [mm] are
    the scripted entry of the comparison whose command precedes the table."""
    entries = [e for e in COMPARISONS if e["file"] == f"{folder}/comparison.json" and e["policy"] == "scripted IK"]
    assert len(entries) == 1, f"{folder}: {len(entries)} scripted entries"
    e = entries[0]
    success = next(c for c in cells if SUCCESS.match(c))
    assert _matches(e, success, None), f"README: {success}; {folder}: {e['success_rate']}, {e['ci95']}"
    rest = cells[cells.index(success) + 1 :]
    assert printed_number(rest[0]).holds(e["steps_to_success_median"]), (rest[0], e["steps_to_success_median"])
    assert printed_number(rest[1], 1e-3).holds(e["final_distance_mean"]), (rest[1], e["final_distance_mean"])


SCRIPTED_SUCCESS = re.compile(rf"^{RATE}{CI}(?:, episodes)?\)$")
TABLE_ROWS = [table_cells(line) for line in readme_lines() if line.startswith("|")]  # every README table row
EVERY_SCRIPTED_ROW = [cells for cells in TABLE_ROWS if "scripted IK" in cells]
SCRIPTED_ENTRIES = [e for e in COMPARISONS if e["policy"] == "scripted IK"]


@pytest.mark.parametrize("cells", EVERY_SCRIPTED_ROW, ids=[f"{c[0]}-{i}" for i, c in enumerate(EVERY_SCRIPTED_ROW)])
def test_every_scripted_row_is_a_comparisons_scripted_entry(cells: list[str]) -> None:
    """Any row of the scripted controller (also those in the several-seeds table, whose interval is the
    episodes'): its success, interval and median steps to success are some comparison's scripted entry."""
    success = [c for c in cells if SCRIPTED_SUCCESS.match(c)]
    assert len(success) == 1, cells
    m = SCRIPTED_SUCCESS.match(success[0])
    assert m is not None
    after = cells[cells.index(success[0]) + 1 :]
    steps = next(c for c in after if re.fullmatch(r"\d+", c))
    entries = SCRIPTED_ENTRIES
    measured = [(e["env_id"], e["success_rate"], e["steps_to_success_median"]) for e in entries]
    ok = [_prints_rate(m, e) and printed_number(steps).holds(e["steps_to_success_median"]) for e in entries]
    assert any(ok), (cells, measured)


PER_SEED = re.compile(r"^[01]\.\d{3}(?:, [01]\.\d{3})+$")
# the cells after "per seed": steps to success "15" or "–", env steps "3,481,604 (mean)", wall "121.4 min (...)"
SEED_ENV_STEPS = re.compile(r"^(?P<n>\d{1,3}(?:,\d{3})*)(?: \(mean\))?$")
SEED_WALL = re.compile(r"^(?P<min>\d+(?:\.\d)?) min\b")
# "0.988 (0.98–1.00)", from 5 seeds on with the IQM: "0.988 (0.98–1.00), IQM 0.992"
SEED_SUCCESS = re.compile(rf"^\**{RATE}\**{CI}\)(?:, IQM (?P<iqm>[01]\.\d{{3}}))?$")
BC_DATASET_ROWS = {tuple(table_cells(ln)) for ln in readme_lines_under("Datasets (Minari)") if ln.startswith("|")}
#: those with a "per seed" cell; not the BC benchmark's table (tests/test_bc_dataset.py holds it to its result)
SEED_ROWS = [c for c in TABLE_ROWS if any(PER_SEED.match(x) for x in c) and tuple(c) not in BC_DATASET_ROWS]
GROUP_ENTRIES = [e for e in COMPARISONS if e.get("n_seeds", 1) > 1]  # the comparisons' rows of several seeds


def test_readme_has_the_seed_rows() -> None:
    assert len(SEED_ROWS) >= 3, SEED_ROWS


@pytest.mark.parametrize("cells", SEED_ROWS, ids=[f"{c[0]}-{i}" for i, c in enumerate(SEED_ROWS)])
def test_a_seed_rows_numbers_are_what_train_compare_measured(cells: list[str]) -> None:
    """A row of several training seeds prints a comparison's row of that name: the number of seeds, the
    mean success with its 95 % interval across the seeds (and the IQM where the comparison has one: 5
    seeds or more), each seed's success in order, the steps to success, env steps and wall per seed."""
    per_seed = next(c for c in cells if PER_SEED.match(c))
    i = cells.index(per_seed)
    success, n_seeds = cells[i - 1], cells[i - 2]
    steps, env_steps, wall = cells[i + 1 : i + 4]
    m = SEED_SUCCESS.match(success)
    assert m is not None, f"{cells}: the cell before 'per seed' is no 'rate (lo–hi)'"
    s, w = SEED_ENV_STEPS.match(env_steps), SEED_WALL.match(wall)
    assert s is not None, f"{cells}: the env-steps cell {env_steps!r} is no '3,481,604' or '3,481,604 (mean)'"
    assert w is not None, f"{cells}: the wall cell {wall!r} does not start with '121.4 min'"
    printed = [printed_number(x) for x in per_seed.split(", ")]
    line = " ".join(cells)

    def matches(e: dict[str, Any]) -> bool:
        got = e["seeds_stats"]["per_seed"]
        return bool(
            f"runs/{e['policy']}" in line
            and int(n_seeds) == e["n_seeds"] == len(got) == len(printed)
            and all(p.holds(g) for p, g in zip(printed, got, strict=True))
            and _prints_rate(m, e)
            and (m["iqm"] is None) == (e["seeds_stats"]["iqm"] is None)
            and (m["iqm"] is None or printed_number(m["iqm"]).holds(e["seeds_stats"]["iqm"]))
            and (
                e["steps_to_success_median"] is None
                if steps == "–"
                else e["steps_to_success_median"] is not None
                and printed_number(steps).holds(e["steps_to_success_median"])
            )
            and e["train_env_steps"] is not None
            and printed_number(s["n"].replace(",", "")).holds(e["train_env_steps"])
            and e["train_wall_s"] is not None
            and printed_number(w["min"]).holds(e["train_wall_s"] / 60.0)
        )

    measured = [
        (
            e["file"],
            e["policy"],
            e["seeds_stats"]["per_seed"],
            e["ci95"],
            e["steps_to_success_median"],
            e["train_env_steps"],
            e["train_wall_s"],
        )
        for e in GROUP_ENTRIES
    ]
    assert any(matches(e) for e in GROUP_ENTRIES), (cells, measured)
