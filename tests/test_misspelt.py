"""A misspelt name gets the close valid ones (difflib) beside the whole valid list, and changes nothing."""

from __future__ import annotations

import gymnasium as gym
import pytest

import gantry_env  # noqa: F401
from gantry_env.errors import GantryValueError, did_you_mean, unknown_names
from gantry_env.evaluation import check_env_id
from gantry_env.policies import make_scripted_policy


def test_did_you_mean() -> None:
    assert (
        did_you_mean(["contrl_type"], ["control_type", "reward_type"])
        == " (did you mean 'control_type' for 'contrl_type'?)"
    )
    assert did_you_mean(["zzz"], ["control_type"]) == ""
    e = unknown_names("option(s)", ["gaol"], ["goal", "object"])
    assert str(e) == "unknown option(s) ['gaol'] (did you mean 'goal' for 'gaol'?); valid: ['goal', 'object']"


@pytest.mark.parametrize(
    ("env_id", "kwargs", "hint"),
    [
        ("GantryReach-v2", {"contrl_type": "ee"}, "'control_type' for 'contrl_type'"),
        ("GantryReachDense-v2", {"distance_wieght": 1.0}, "'distance_weight'"),
        ("GantryStack-v2", {"n_box": 2}, "'n_boxes' for 'n_box'"),
        ("GantryPickAndPlace-v2", {"randomise": True}, "'randomize' for 'randomise'"),
    ],
)
def test_a_misspelt_env_argument_names_the_right_one(env_id: str, kwargs: dict[str, object], hint: str) -> None:
    with pytest.raises(GantryValueError) as e:
        gym.make(env_id, **kwargs)
    msg = str(e.value)
    assert f"did you mean {hint}" in msg and "'control_type'" in msg and "'render_mode'" in msg, msg


def test_misspelt_env_id_gate_and_randomize_range() -> None:
    with pytest.raises(GantryValueError, match=r"did you mean 'GantryReach-v2'"):
        check_env_id("GantryRaech-v2")
    env = gym.make("GantryPickAndPlace-v2")
    with pytest.raises(GantryValueError, match=r"did you mean 'xy_align' or 'yaw_align' for 'xy_alig'"):
        make_scripted_policy(env, xy_alig=0.01)
    env.close()
    with pytest.raises(
        GantryValueError, match=r"unknown randomize range\(s\) \['object_frction'\] \(did you mean 'object_friction'"
    ):
        gym.make("GantryPickAndPlace-v2", randomize={"object_frction": (0.5, 1.0)})


def test_a_misspelt_reset_option_changes_nothing() -> None:
    env = gym.make("GantryPickAndPlace-v2")
    obs, _ = env.reset(seed=0)
    with pytest.raises(GantryValueError, match=r"did you mean 'object' or 'object_yaw' for 'obejct'"):
        env.reset(seed=1, options={"obejct": [0.5, 0.0, 0.0225]})
    obs2, _ = env.reset(seed=0)
    assert (obs2["observation"] == obs["observation"]).all()
    env.close()


def test_a_misspelt_reset_distribution_argument_changes_nothing() -> None:
    env = gym.make("GantryPickAndPlace-v2").unwrapped
    before = dict(env.task.distribution)
    with pytest.raises(
        GantryValueError, match=r"did you mean 'object_region' or 'object_yaw_range' for 'object_regoin'"
    ):
        env.set_reset_distribution(object_regoin=((0.0, 0.0), (0.1, 0.1)))
    assert env.task.distribution == before
    env.close()


def test_a_misspelt_command_line_option(capsys: pytest.CaptureFixture[str]) -> None:
    from train import compare

    with pytest.raises(SystemExit) as e:
        compare.main(["--epsiodes", "3"])
    assert e.value.code == 2
    assert "did you mean '--episodes' for '--epsiodes'" in capsys.readouterr().err


def test_train_names_the_close_option_env_id_and_hyperparameter(capsys: pytest.CaptureFixture[str]) -> None:
    from train import train

    argv = ["--algo", "sac", "--env", "GantryReach-v2", "--timesteps", "1", "--out", "unused", "--eval-freqq", "3"]
    with pytest.raises(SystemExit) as e:
        train.main(argv)
    assert e.value.code == 2
    assert "did you mean '--eval-freq' for '--eval-freqq'" in capsys.readouterr().err
    with pytest.raises(train.TrainError, match="did you mean 'GantryReach-v2'"):
        train.load_hyperparams("sac", "GantryReech-v2")
    with pytest.raises(train.TrainError, match="did you mean 'gamma' for 'gama'"):
        train.load_hyperparams("sac", "GantryReach-v2", ["gama=0.9"])
    with pytest.raises(train.TrainError, match="did you mean 'dagger' for 'dagr'"):
        train.teacher_mode("dagr")
