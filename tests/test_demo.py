"""``make demo`` (``train.demo``): each task once, on the id of its best committed policy; the quick run
writes every output, prints no warning and reports its time."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import gantry_env
from gantry_env.registration import ENV_SPECS
from train import demo, report

ROOT = Path(__file__).resolve().parents[1]


def test_the_plan_has_each_task_once_on_its_best_committed_policy() -> None:
    tasks = demo.plan()
    assert [t.task for t in tasks] == list(dict.fromkeys(ENV_SPECS[e][0]["task"] for e in gantry_env.ENV_IDS))
    for t in tasks:
        assert ENV_SPECS[t.env_id][0]["task"] == t.task
        if t.run is None:  # no committed policy on any id of the task
            ids = [e for e in gantry_env.ENV_IDS if ENV_SPECS[e][0]["task"] == t.task]
            assert all(report.best_learned(e) is None or report.best_learned(e)[1]["success_rate"] == 0 for e in ids)
            continue
        assert (ROOT / "runs" / t.run / "policy.zip").is_file()
        assert t.learned_row is not None and t.run == report.runs_of(t.learned_row)[0]
        assert json.loads((ROOT / "runs" / t.run / "policy.json").read_text())["env_id"] == t.env_id
    assert {t.run for t in tasks} >= {"reach_sac_her", "pnp_sac_dagger_hold", "stack_sac_dagger_phase"}


def test_the_policies_table_on_one_episode() -> None:
    tasks = [t for t in demo.plan() if t.task == "reach"]
    text, rows = demo.policies_table(tasks, 1)
    assert rows[0]["scripted"] == 1.0 and rows[0]["learned"] == 1.0 and rows[0]["seeds"] == [10_000, 10_000]
    assert "`runs/reach_sac_her`" in text and "200 ep. × 3 seeds" in text


def test_bad_episodes_is_an_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        demo.main(["--episodes", "0"])
    assert "--episodes must be >= 1" in capsys.readouterr().err


@pytest.mark.slow
def test_quick_demo_writes_everything_and_no_warning(tmp_path: Path) -> None:
    p = subprocess.run([sys.executable, "-m", "train.demo", "--quick", "--out", str(tmp_path)], cwd=ROOT,
                       capture_output=True, text=True, timeout=600)  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert "Warning" not in p.stdout + p.stderr, p.stderr
    for name in ("fk_table.md", "validation/validation.json", "workspace/workspace.json", "pictures/gantry.png",
                 "policies.md", "policies.json", "video/pick_and_place.mp4"):  # fmt: skip
        assert (tmp_path / name).is_file(), name
    assert "Done in" in p.stdout
