"""``make docs`` (``train.report``): the committed pages are what the generator writes from the data, and
the data behind the tables holds together.

The generator writes every results table (README's id and headline tables, docs' results and
performance pages) from the registry, the compiled model and the committed results; a page that a
new result, a changed default or a new id would change fails here until ``make docs`` is run. What is
checked of the data: each documented training command makes its committed run today, each comparison's
results file holds its rows and names its runs, a row of several training seeds is its seeds' rows,
every result file is of the id, control type and policy its name says, and the runs a table or the
demo uses keep their policy.
"""

from __future__ import annotations

import json
import shlex
from pathlib import Path
from typing import Any

import pytest

from train import report as R

pytest.importorskip("stable_baselines3")

ROOT = R.ROOT
META = {p.parent.name: json.loads(p.read_text()) for p in sorted((ROOT / "runs").glob("*/policy.json"))}


# ----------------------------------------------------------------------------------------------
# the pages
# ----------------------------------------------------------------------------------------------
def test_the_committed_pages_are_what_make_docs_writes() -> None:
    stale = R.stale_pages()
    assert not stale, f"{stale} differ from what the generator writes: run `make docs` (python -m train.report)"


def test_every_table_is_on_a_page() -> None:
    text = "\n".join(p.read_text(encoding="utf-8") for p in R.markdown_pages())
    names = {m["name"] for m in R.BLOCK.finditer(text)}
    assert set(R.TABLES) <= names, f"tables on no page: {sorted(set(R.TABLES) - names)}"
    # every comparison is on a page: its own table, or its rows of several seeds in the seeds table
    for folder, rows in R.comparisons().items():
        learned = [r for r in rows if r["policy"] != "scripted IK"]
        assert folder in names or all(r.get("n_seeds", 1) > 1 for r in learned), f"runs/{folder} is on no page"


def test_the_generated_commands_are_documented_commands_that_parse() -> None:
    pages = R.render()
    found = {module for text in pages.values() for _, module, _ in R.documented_commands(text)}
    assert {"train.train", "train.compare", "train.evaluate", "train.collect", "train.sweep"} <= found
    assert R.command_problems(pages) == []


def _page(tmp_path: Path, text: str) -> Path:
    (tmp_path / "docs").mkdir(exist_ok=True)
    page = tmp_path / "docs" / "p.md"
    page.write_text(text, encoding="utf-8")
    return page


def test_a_block_is_rewritten_and_the_rest_kept(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(R.TABLES, "t", lambda root: f"| a |\n|---|\n| {root.name} |\n")
    page = _page(tmp_path, "intro\n<!-- generated:t -->\nold\n<!-- /generated:t -->\nrest\n")
    assert R.stale_pages(tmp_path, [page]) == ["docs/p.md"]
    new = R.render(tmp_path, [page])[page]
    assert new == f"intro\n<!-- generated:t -->\n| a |\n|---|\n| {tmp_path.name} |\n<!-- /generated:t -->\nrest\n"
    page.write_text(new, encoding="utf-8")
    assert R.stale_pages(tmp_path, [page]) == []


@pytest.mark.parametrize(
    ("text", "error"),
    [
        ("<!-- generated:t -->\nx\n", "not closed"),
        ("<!-- generated:nonesuch -->\n<!-- /generated:nonesuch -->\n", "no generated table"),
        ("<!-- generated:compare_nonesuch -->\n<!-- /generated:compare_nonesuch -->\n", "no runs/compare_nonesuch"),
        ("<!-- generated:obs-GantryNone-v0 -->\n<!-- /generated:obs-GantryNone-v0 -->\n", "no registered id"),
    ],
)
def test_a_bad_block_is_an_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, text: str, error: str) -> None:
    monkeypatch.setitem(R.TABLES, "t", lambda root: "x\n")
    page = _page(tmp_path, text)
    (tmp_path / "runs").mkdir()
    with pytest.raises(R.ReportError, match=error):
        R.render(tmp_path, [page])


def test_a_command_its_module_does_not_take_is_a_problem(tmp_path: Path) -> None:
    page = tmp_path / "p.md"
    text = (
        "    python -m train.evaluate --policy scripted --episodes 5\n"
        "    .venv/bin/python -m train.evaluate --policy scripted --epsiodes 5\n"
        "    for s in 1 2; do python -m train.compare --only a_s$s --out x; done\n"
        "    python -m train.train --algo ppo|sac --env ID\n"
        "    python -m train.evaluate --policy runs/nonesuch/policy.zip\n"
    )
    commands = R.documented_commands(text)
    assert [(n, m) for n, m, _ in commands] == [(1, "train.evaluate"), (2, "train.evaluate"), (3, "train.compare"),
                                               (3, "train.compare"), (5, "train.evaluate")]  # fmt: skip
    assert commands[3][2] == ["--only", "a_s2", "--out", "x"]
    problems = R.command_problems({page: text}, tmp_path)
    assert len(problems) == 2 and "p.md:2" in problems[0] and "--epsiodes" in problems[0]
    assert problems[1] == "p.md:5: runs/nonesuch/policy.zip is not committed"


# ----------------------------------------------------------------------------------------------
# the tables hold the data
# ----------------------------------------------------------------------------------------------
def _comparison_root(tmp_path: Path, rows: list[dict[str, Any]], metas: dict[str, dict[str, Any]]) -> Path:
    (tmp_path / "runs" / "compare_x").mkdir(parents=True)
    (tmp_path / "runs" / "compare_x" / "comparison.json").write_text(json.dumps(rows))
    for name, meta in metas.items():
        (tmp_path / "runs" / name).mkdir()
        (tmp_path / "runs" / name / "policy.json").write_text(json.dumps(meta))
    return tmp_path


def _row(policy: str, rate: float, steps: int | None, n_seeds: int = 1, **kw: Any) -> dict[str, Any]:
    return {"policy": policy, "env_id": "GantryReach-v0", "control_type": "ee", "success_rate": rate,
            "ci95": [rate - 0.01, min(1.0, rate + 0.01)], "steps_to_success_median": 14.0,
            "final_distance_mean": 0.0123, "tcp_path_length_mean": 0.61, "episodes": 200, "seeds": [10000, 10199],
            "train_env_steps": steps, "teacher_env_steps": 0 if steps else None,
            "train_wall_s": 600.0 if steps else None, "n_seeds": n_seeds, **kw}  # fmt: skip


def test_a_comparison_table_prints_its_json(tmp_path: Path) -> None:
    meta = {"algo": "sac", "teacher": "none", "hyperparams": {"replay_buffer_class": "HerReplayBuffer"}}
    root = _comparison_root(tmp_path, [_row("scripted IK", 1.0, None), _row("a", 0.8765, 12345)], {"a": meta})
    text = R.comparison_table("compare_x", root)
    lines = text.splitlines()
    assert len(lines) == 4
    assert (
        "| `runs/a` | SAC+HER, no teacher | 1 | 0.876 (0.87–0.89) | 14 | 12 mm | 0.61 m | 12,345 (0) | 10.0 min |"
        in (lines[3])
    )
    assert lines[2].startswith("| `GantryReach-v0` | scripted IK | Jacobian IK | – | 1.000 (0.99–1.00) |")


def test_the_headline_prefers_several_seeds_then_fewer_steps(tmp_path: Path) -> None:
    meta = {"algo": "sac", "teacher": "dagger", "hyperparams": {}}
    rows = [
        _row("scripted IK", 1.0, None),
        _row("one", 1.0, 100),  # one seed: not the headline while a row of several seeds exists
        _row("many", 0.9, 5000, n_seeds=3, runs=["many", "many_s1", "many_s2"]),
        _row("few", 0.9, 4000, n_seeds=3, runs=["few", "few_s1", "few_s2"]),
    ]
    root = _comparison_root(tmp_path, rows, {n: meta for n in ("one", "many", "few")})
    best = R.best_learned("GantryReach-v0", root)
    assert best is not None and best[1]["policy"] == "few"
    assert R.best_learned("GantryStack-v1", root) is None
    line = next(x for x in R.headline_table(root).splitlines() if "GantryReach-v0" in x)
    assert "(`runs/few`, `_s1`, `_s2`) | 3 | 0.900 (0.89–0.91) | 14 | 4,000 |" in line


def test_the_methods_table_puts_each_run_in_its_column(tmp_path: Path) -> None:
    metas = {
        "dag": {"algo": "sac", "teacher": "dagger", "hyperparams": {}},
        "her": {"algo": "tqc", "teacher": "none", "hyperparams": {}},
        "ppo": {"algo": "ppo", "teacher": "none", "hyperparams": {}},
        "bc": {"algo": "ppo", "teacher": "bc", "hyperparams": {}},  # in no column
    }
    rows = [
        _row("scripted IK", 1.0, None),
        _row("dag", 0.97, 100),
        _row("her", 0.5, 100, n_seeds=3, runs=["her", "her_s1", "her_s2"]),
        _row("ppo", 0.0, 100, steps_to_success_median=float("nan")),
        _row("bc", 1.0, 100),
    ]
    root = _comparison_root(tmp_path, rows, metas)
    lines = R.methods_table(root).splitlines()
    assert len(lines) == 3  # reach v0 only: no other task has a learned row
    assert lines[2] == (
        "| reach v0 | 1.000 (14 steps) | 0.970 (14 steps, 1 seed) `GantryReach-v0` "
        "| 0.500 (14 steps, 3 seeds) `GantryReach-v0` | 0.000 (1 seed) `GantryReach-v0` |"
    )


# ----------------------------------------------------------------------------------------------
# the data
# ----------------------------------------------------------------------------------------------
def test_there_are_runs_and_comparisons() -> None:
    assert len(META) >= 60 and len(R.comparisons()) >= 20


@pytest.mark.parametrize("name", sorted(META))
def test_a_runs_documented_command_makes_it_today(name: str) -> None:
    """The command the docs show for a committed run resolves, today, to what its ``policy.json`` recorded:
    algorithm, env id, seed, budget, control type, every hyperparameter and teacher option (a YAML default
    changed since the run is spelled out in the command)."""
    meta = META[name]
    argv = R.reproduce_command(meta)
    assert argv[:3] == ["python", "-m", "train.train"] and argv[argv.index("--out") + 1] == f"runs/{name}"
    diff = R.option_diff(R.recorded_options(meta), R.resolved_options(argv[3:]))
    assert not diff, f"{shlex.join(argv)} would not make runs/{name} today (recorded, today's): {diff}"


def test_a_changed_default_is_spelled_out() -> None:
    """``runs/pnp_sac_dagger`` was trained before the YAML's pick-and-place teacher held 100 steps."""
    argv = R.reproduce_command(META["pnp_sac_dagger"])
    assert "hold_steps=20" in argv and "hold_steps=20" not in META["pnp_sac_dagger"]["command"]


@pytest.mark.parametrize("folder", sorted(R.comparisons()))
def test_a_comparisons_results_file_holds_its_rows(folder: str) -> None:
    """``runs/compare_X/comparison.json`` and ``benchmarks/results/training_X.json`` (both written by one
    ``train.compare`` run) hold the same rows, on the held-out seeds, of runs that are committed."""
    rows = R.comparisons()[folder]
    results = json.loads((ROOT / R.results_file(folder)).read_text())
    assert results["rows"] == rows
    assert results["episodes"] == 200 and results["seeds"] == R.HELD_OUT
    for r in rows:
        assert r["seeds"] == R.HELD_OUT and r["episodes"] == 200, (folder, r["policy"])
        for name in R.runs_of(r) if r["policy"] != "scripted IK" else []:
            assert name in META, f"runs/{folder} names runs/{name}, which has no policy.json"
            assert META[name]["env_id"] == r["env_id"], (folder, name)
    argv = R.compare_command(folder)
    only = argv[argv.index("--only") + 1 : argv.index("--episodes")]
    learned = {n for r in rows if r["policy"] != "scripted IK" for n in R.runs_of(r)}
    assert set(only) == learned and len(only) == len(learned)


GROUPS = [(f, r) for f, r in R.learned_rows() if r.get("n_seeds", 1) > 1]


@pytest.mark.parametrize(("folder", "row"), GROUPS, ids=[f"{f}-{r['policy']}" for f, r in GROUPS])
def test_a_row_of_several_seeds_is_its_seeds_rows(folder: str, row: dict[str, Any]) -> None:
    from train.compare import across_seeds

    seeds = row["per_seed"]
    assert [s["policy"] for s in seeds] == row["runs"] and len(seeds) == row["n_seeds"]
    stats = across_seeds([s["success_rate"] for s in seeds])
    assert stats == row["seeds_stats"] and row["success_rate"] == stats["mean"]
    for s in seeds:  # a seed's row is of its own run: its env steps are what its policy.json counted
        meta = META[s["policy"]]
        assert (s["train_env_steps"], s["teacher_env_steps"]) == (meta["env_steps_used"], meta["teacher_env_steps"])


ONE_RUN = [(f, r) for f, r in R.learned_rows() if r.get("n_seeds", 1) == 1]


@pytest.mark.parametrize(("folder", "row"), ONE_RUN, ids=[f"{f}-{r['policy']}" for f, r in ONE_RUN])
def test_a_one_run_rows_env_steps_are_its_policy_json(folder: str, row: dict[str, Any]) -> None:
    meta = META[R.runs_of(row)[0]]  # the run (a one-seed row NAME is the run NAME_s0)
    assert (row["train_env_steps"], row["teacher_env_steps"]) == (meta["env_steps_used"], meta["teacher_env_steps"])


RESULT_FILES = sorted((ROOT / "benchmarks" / "results").glob("scripted/*.json")) + sorted(
    (ROOT / "benchmarks" / "results").glob("randomized/*.json")
)


@pytest.mark.parametrize("path", RESULT_FILES, ids=[f"{p.parent.name}/{p.stem}" for p in RESULT_FILES])
def test_a_scripted_result_file_is_what_its_name_says(path: Path) -> None:
    """``benchmarks/results/{scripted,randomized}/ID_CT.json``: the scripted controller on id ID with control
    type CT, 1,000 episodes from seed 0, with domain randomisation exactly in ``randomized/``."""
    r = json.loads(path.read_text())
    assert path.stem == f"{r['env_id']}_{r['control_type']}"
    assert (r["policy"], r["episodes"], r["seed"]) == ("scripted", 1000, 0)
    assert (r["env_kwargs"].get("randomize") is True) == (path.parent.name == "randomized")


def test_runs_keeps_the_models_of_the_policies_the_docs_list() -> None:
    """``runs/`` holds ``policy.zip`` for exactly the policies of the docs' list (the headline's and each
    one-run comparison's best, which ``train.demo`` evaluates); every run keeps its ``policy.json`` and
    its learning curve."""
    zips = {p.parent.name for p in (ROOT / "runs").glob("*/policy.zip")}
    kept = set(R.kept_policies())
    assert zips == kept, f"policy.zip without a docs' row: {sorted(zips - kept)}; missing: {sorted(kept - zips)}"
    assert {"reach_sac_her", "pnp_sac_dagger_hold", "stack_sac_dagger_phase", "rack_sac_dagger_ref"} <= kept
    for name in META:
        assert (ROOT / "runs" / name / "curve.json").is_file(), f"runs/{name} has no curve.json"
