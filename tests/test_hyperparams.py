"""``train/hyperparams.py``: an id without an entry falls back to its family's default; PPO's whole
rollouts are announced when they run past the budget."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml

from train import hyperparams as H
from train import train as T


@pytest.mark.parametrize("algo", ["sac", "ppo"])
def test_an_id_without_an_entry_takes_its_familys_default(algo: str) -> None:
    table = yaml.safe_load((T.HP_DIR / f"{algo}.yml").read_text())
    assert H.entry_for(table, "GantryStack-v2") == "GantryStack-v2"  # its own entry first
    without = {k: v for k, v in table.items() if k not in ("GantryStack-v2", "GantryStackDense-v2")}
    assert H.entry_for(without, "GantryStack-v2") == "GantryReach-v2"
    assert H.entry_for(without, "GantryStackDense-v2") == "GantryReachDense-v2"
    assert H.entry_for({}, "GantryStack-v2") is None
    assert H.entry_for(table, "GantryNothing-v0") is None


def test_load_hyperparams_falls_back(tmp_path: Path) -> None:
    path = tmp_path / "sac.yml"
    path.write_text("GantryReach-v1:\n  policy: MultiInputPolicy\n  learning_rate: 0.001\n")
    assert T.load_hyperparams("sac", "GantryStack-v1", path=path)["learning_rate"] == 0.001
    with pytest.raises(T.TrainError, match="no entry for 'GantryStack-v2'"):
        T.load_hyperparams("sac", "GantryStack-v2", path=path)


def test_ppo_rollouts_are_announced(capsys: pytest.CaptureFixture[str]) -> None:
    ppo = SimpleNamespace(n_steps=512, n_envs=4)
    assert H.rollout_budget(ppo, 5000) == 6144 and H.rollout_budget(ppo, 4096) == 4096
    H.announce_rollout_budget(ppo, 5000)
    out = capsys.readouterr().out
    assert "2,048 env steps" in out and "5,000 steps asked, 6,144 will run" in out
    H.announce_rollout_budget(ppo, 4096)
    assert capsys.readouterr().out == ""
    sac = SimpleNamespace(n_envs=1)  # off-policy: no n_steps
    assert H.rollout_budget(sac, 5000) == 5000
