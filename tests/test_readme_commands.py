"""README's training commands make the committed runs they name.

Every ``python -m train.train ... --out runs/NAME`` command in README (a ``for s in 1 2; do ...; done``
loop gives one command per seed) whose run is committed (``runs/NAME/policy.json``) must, run today,
resolve to what that run recorded: the algorithm, env id, seed and budget, the control type, every
hyperparameter (the YAML entry with the command's ``--hp``) and every teacher option (the YAML's
``teacher:`` with the command's ``--teacher-opt``). A YAML default changed after a run was trained
fails here until README's command spells out what the run used.
"""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path
from typing import Any

import pytest
from readme_tables import README, readme_lines

pytest.importorskip("stable_baselines3")

from train import train as T  # noqa: E402

ROOT = README.parent
LOOP = re.compile(r"^for (\w+) in ([\w ]+); do (.*?);? done$")


def _commands() -> list[tuple[int, list[str]]]:
    """(README line, argv after ``python -m train.train``) of every train.train command in README."""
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
            if not body.startswith("python -m train.train "):  # prose, other commands
                continue
            words = shlex.split(body, comments=True)
            if words[:3] == ["python", "-m", "train.train"]:
                out.append((n, words[3:]))
    return out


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
    args = T.build_parser().parse_args([*argv[:i], str(scratch / "run"), *argv[i + 1 :]])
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
