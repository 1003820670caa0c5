"""README's training commands make the committed runs they name.

Every ``python -m train.train ... --out runs/NAME`` command in README (a ``for s in 1 2; do ...; done``
loop gives one command per seed) whose run is committed (``runs/NAME/policy.json``) must, run today,
resolve to what that run recorded: the algorithm, env id, seed and budget, the control type, every
hyperparameter (the YAML entry with the command's ``--hp``) and every teacher option (the YAML's
``teacher:`` with the command's ``--teacher-opt``). A YAML default changed after a run was trained
fails here until README's command spells out what the run used.

Every other ``python -m`` command README shows must parse with its module's parser today, options by
their whole names (a renamed, removed or abbreviated option fails), and a ``train.compare --only ...``
command's result file and output folder must be committed and hold rows of exactly the runs it names.
"""

from __future__ import annotations

import argparse
import json
import re
import shlex
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from readme_tables import README, readme_lines

pytest.importorskip("stable_baselines3")

from benchmarks import bc_dataset  # noqa: E402
from train import collect, compare, evaluate, sweep  # noqa: E402
from train import train as T  # noqa: E402

ROOT = README.parent
LOOP = re.compile(r"^for (\w+) in ([\w ]+); do (.*?);? done$")


def _unbracket(word: str) -> str:
    """``[--seed`` -> ``--seed``, ``0]`` -> ``0`` (an optional part of a README command); other words as they are."""
    if word.startswith("[--"):
        word = word[1:]
    return word[:-1] if word.endswith("]") and "[" not in word else word


def _readme_commands() -> list[tuple[int, str, list[str]]]:
    """(README line, module, argv after ``python -m MODULE``) of every ``python -m`` command README shows
    in a code block (``.venv/bin/python`` as well). A ``for s in 1 2; do ...; done`` loop gives one
    command per value; optional words in brackets, ``[--seed 0]``, are taken as given. A synopsis, a line
    with alternatives (``--algo ppo|sac|tqc``), is not a command."""
    lines = list(readme_lines())
    out = []
    i = 0
    while i < len(lines):
        line, n = lines[i].strip(), i + 1
        while line.endswith("\\") and i + 1 < len(lines):  # a command continued on the next line
            i += 1
            line = line[:-1] + " " + lines[i].strip()
        i += 1
        m = LOOP.match(line)
        bodies = [m.group(3).replace(f"${m.group(1)}", v) for v in m.group(2).split()] if m else [line]
        for body in bodies:
            body = body.removeprefix(".venv/bin/")
            if not body.startswith("python -m "):  # prose, other commands
                continue
            words = [_unbracket(w) for w in shlex.split(body, comments=True)]
            if not any("|" in w and not w.startswith("{") for w in words):  # a synopsis: --algo ppo|sac|tqc
                out.append((n, words[2], words[3:]))
    return out


READMES_COMMANDS = _readme_commands()


def _commands() -> list[tuple[int, list[str]]]:
    """(README line, argv after ``python -m train.train``) of every train.train command in README."""
    return [(n, argv) for n, module, argv in READMES_COMMANDS if module == "train.train"]


def _out(argv: list[str]) -> str:
    return argv[argv.index("--out") + 1]


COMMANDS = [(n, argv) for n, argv in _commands() if (ROOT / _out(argv) / "policy.json").is_file()]


def test_the_commands_are_found() -> None:
    runs = {_out(argv) for _, argv in COMMANDS}
    assert {"runs/pnp_sac_dagger_hold", "runs/rack_sac_dagger_ref_s2", "runs/reach_ppo_v1_s0"} <= runs, runs


def _resolved(argv: list[str], scratch: Path) -> dict[str, Any]:
    """What ``train.train`` would run with ``argv``: its ``Run``'s resolved options, the fields a run's
    ``policy.json`` records. ``--out`` goes to ``scratch``: a local checkpoint of the run stops no one."""
    i = argv.index("--out") + 1
    args = PARSERS["train.train"]().parse_args([*argv[:i], str(scratch / "run"), *argv[i + 1 :]])
    run = T.Run(args, argv)
    return {
        "algo": args.algo,
        "env_id": args.env,
        "seed": args.seed,
        "budget_env_steps": args.timesteps,
        "control_type": run.env_kwargs["control_type"],
        "teacher": args.teacher,
        "teacher_options": run.teacher_cfg if run.mode != "none" else None,
        "hyperparams": run.hp,
    }


def _recorded(meta: dict[str, Any]) -> dict[str, Any]:
    """A run's ``policy.json`` in :func:`_resolved`'s terms. Options a run does not record did not exist
    when it was trained: their defaults are what it ran (``final_updates`` 0 is no final fit)."""
    hp = json.loads(json.dumps(meta["hyperparams"]))
    if isinstance(hp.get("policy_kwargs"), dict) and hp["policy_kwargs"].get("use_sde") is False:
        del hp["policy_kwargs"]["use_sde"]  # SB3 adds its default to what the run was given
    teacher = meta.get("teacher_options")
    if teacher is not None:
        teacher = {k: T.TEACHER_DEFAULTS[k] if teacher.get(k) is None else teacher[k] for k in T.TEACHER_DEFAULTS}
        teacher["gates"] = T.teacher_gates(meta["env_id"], teacher["gates"])
    return {
        "algo": meta["algo"],
        "env_id": meta["env_id"],
        "seed": meta["seed"],
        "budget_env_steps": meta["budget_env_steps"],
        "control_type": meta["control_type"],
        "teacher": meta["teacher"],
        "teacher_options": teacher,
        "hyperparams": hp,
    }


@pytest.mark.parametrize("argv", [argv for _, argv in COMMANDS], ids=[f"line{n}-{_out(argv)}" for n, argv in COMMANDS])
def test_a_readme_command_makes_its_run(argv: list[str], tmp_path: Path) -> None:
    out = _out(argv)
    meta = json.loads((ROOT / out / "policy.json").read_text())
    want, got = _recorded(meta), _resolved(argv, tmp_path)
    # an extractor option README sets to null that the run does not record was added after the run, null
    # being the behaviour before it (rack_frame's q_ref_start: null, the first rack-frame features)
    kw = got["hyperparams"].get("policy_kwargs", {}).get("features_extractor_kwargs")
    if isinstance(kw, dict):
        rec = want["hyperparams"].get("policy_kwargs", {}).get("features_extractor_kwargs") or {}
        kw = {k: v for k, v in kw.items() if v is not None or k in rec}
        got["hyperparams"]["policy_kwargs"]["features_extractor_kwargs"] = kw
        if not kw and "features_extractor_kwargs" not in want["hyperparams"].get("policy_kwargs", {}):
            del got["hyperparams"]["policy_kwargs"]["features_extractor_kwargs"]
    diff = {k: (want[k], got[k]) for k in want if want[k] != got[k]}
    for k in ("teacher_options", "hyperparams"):
        if k in diff and isinstance(want[k], dict) and isinstance(got[k], dict):
            keys = set(want[k]) | set(got[k])
            diff[k] = {x: (want[k].get(x), got[k].get(x)) for x in keys if want[k].get(x) != got[k].get(x)}
    assert not diff, f"README's command for {out} would not make it today (recorded, README's): {diff}"


def _strict(build: Callable[[], argparse.ArgumentParser]) -> Callable[[], argparse.ArgumentParser]:
    """``build``'s parser taking options by their whole names only: a README command that abbreviates one
    (``--hold 100`` for ``--hold-steps``) works today but breaks once another option shares the prefix."""

    def strict() -> argparse.ArgumentParser:
        parser = build()
        parser.allow_abbrev = False
        return parser

    return strict


#: the parser of each module README shows commands of, options by whole names
PARSERS = {
    "train.train": _strict(T.build_parser),
    "train.compare": _strict(compare.build_parser),
    "train.evaluate": _strict(evaluate.build_parser),
    "train.collect": _strict(collect.build_parser),
    "train.sweep": _strict(sweep.build_parser),
    "benchmarks.bc_dataset": _strict(bc_dataset.build_parser),
}


def test_every_readme_command_is_found() -> None:
    modules = {module for _, module, _ in READMES_COMMANDS}
    assert modules == set(PARSERS), f"README shows commands of {sorted(modules)}; this test parses {sorted(PARSERS)}"


@pytest.mark.parametrize(
    ("module", "argv"),
    [(module, argv) for _, module, argv in READMES_COMMANDS],
    ids=[f"line{n}-{module}" for n, module, _ in READMES_COMMANDS],
)
def test_a_readme_command_parses(module: str, argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    """Every command README shows is one its module takes today: a renamed or removed option fails here."""
    try:
        PARSERS[module]().parse_args(argv)
    except SystemExit:
        pytest.fail(f"README's python -m {module} {shlex.join(argv)}: {capsys.readouterr().err.strip()}")


COMPARES = [(n, argv) for n, module, argv in READMES_COMMANDS if module == "train.compare" and "--only" in argv]


def test_the_compare_commands_are_found() -> None:
    assert len(COMPARES) >= 8, COMPARES


@pytest.mark.parametrize("argv", [argv for _, argv in COMPARES], ids=[f"line{n}" for n, _ in COMPARES])
def test_a_compare_commands_results_are_committed_and_of_its_runs(argv: list[str]) -> None:
    """A README ``train.compare --only ...`` command's result file and output folder are committed and
    hold rows of exactly the runs it names (one row per run, or one row of a run's training seeds)."""
    args = PARSERS["train.compare"]().parse_args(argv)
    only = set(args.only)
    for path in (ROOT / args.results, ROOT / args.out / "comparison.json"):
        assert path.is_file(), f"README's train.compare command writes {path.relative_to(ROOT)}, not committed"
        data = json.loads(path.read_text())
        rows = data["rows"] if isinstance(data, dict) else data
        runs = {r for row in rows if row["policy"] != "scripted IK" for r in row.get("runs") or [row["policy"]]}
        where = path.relative_to(ROOT)
        assert runs == only, f"{where} holds runs {sorted(runs)}; README's command names {sorted(only)}"
        if isinstance(data, dict):
            assert data["episodes"] == args.episodes and data["seeds"][0] == args.seed, path
