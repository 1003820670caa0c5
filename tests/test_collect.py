"""train.collect: Minari datasets of scripted (or SB3) episodes, read back, the env recovered from them,
and behaviour cloning from a dataset (``train.train --teacher dataset:NAME``).

Minari is installed with the ``datasets`` extra (``make test``): without it these tests fail, they do not skip.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import minari
import numpy as np
import pytest

from gantry_env.errors import GantryValueError
from gantry_env.policies import make_scripted_policy
from train import collect as C
from train import sb3io
from train import train as T

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "GantryReach-v0"
TINY_TRAIN = ["--hp", "policy_kwargs={net_arch: [16]}", "--eval-episodes", "1", "--test-episodes", "1", "--no-progress",
              "--teacher-opt", "bc_updates=30"]  # fmt: skip


def _wrappers(env: gym.Env) -> list[type]:
    out = []
    while isinstance(env, gym.Wrapper):
        out.append(type(env))
        env = env.env
    return out


@pytest.fixture(scope="module")
def reach_dataset(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """Three full scripted episodes of GantryReach-v0, reset seeds 7, 8, 9."""
    root = tmp_path_factory.mktemp("minari")
    r = C.collect(ENV_ID, "gantry/reach-scripted-v0", 3, seed=7, data_dir=root)
    assert r["episodes"] == 3 and r["success_rate"] == 1.0  # the scripted controller solves reach
    return root, r["id"]


def test_dataset_matches_the_env(reach_dataset: tuple[Path, str], monkeypatch: pytest.MonkeyPatch) -> None:
    root, name = reach_dataset
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    ds = minari.load_dataset(name)
    env = gym.make(ENV_ID)
    limit = env.spec.max_episode_steps  # 100 steps: full episodes (no --hold-steps)
    assert ds.total_episodes == 3 and ds.total_steps == 3 * limit
    assert ds.observation_space == env.observation_space and ds.action_space == env.action_space
    _, info0 = env.reset(seed=0)
    step_info = env.step(env.action_space.sample())[4]
    teacher = make_scripted_policy(env)
    for i, ep in enumerate(ds.iterate_episodes()):
        assert set(ep.observations) == set(env.observation_space.spaces)
        for key, space in env.observation_space.spaces.items():
            assert ep.observations[key].shape == (limit + 1, *space.shape)  # (T + 1, d): reset + every step
        assert ep.actions.shape == (limit, *env.action_space.shape)  # (T, 4)
        assert ep.rewards.shape == ep.terminations.shape == ep.truncations.shape == (limit,)
        assert ep.truncations[-1] and not ep.terminations.any()  # the time limit ends it
        assert set(ep.infos) == set(step_info) | set(info0)
        for key in ep.infos:
            assert ep.infos[key].shape == (limit + 1,)
        assert ep.infos["is_success"][-1] == 1.0
        # episode i starts from reset(seed=7 + i), and its actions are the scripted controller's
        obs0, _ = env.reset(seed=7 + i)
        for key in obs0:
            np.testing.assert_array_equal(ep.observations[key][0], obs0[key])
        for t in (0, limit // 2, limit - 1):
            obs_t = {k: v[t] for k, v in ep.observations.items()}
            np.testing.assert_allclose(ep.actions[t], teacher(obs_t), atol=1e-6)
    env.close()


def test_recovered_env_is_the_registered_one(reach_dataset: tuple[Path, str], monkeypatch: pytest.MonkeyPatch) -> None:
    root, name = reach_dataset
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    ds = minari.load_dataset(name)
    env = ds.recover_environment()
    assert env.spec.id == ENV_ID and env.spec.kwargs["control_type"] == "ee"
    assert _wrappers(env)[0] is gym.wrappers.TimeLimit  # the registered stack, rebuilt from the spec
    assert env.spec.max_episode_steps == gym.spec(ENV_ID).max_episode_steps
    with pytest.raises(GantryValueError, match="unknown reset option"):
        env.reset(options={"no_such_option": 1})
    ep = next(ds.iterate_episodes())
    obs, _ = env.reset(seed=7)  # the first episode again: same start, same first step
    np.testing.assert_array_equal(obs["observation"], ep.observations["observation"][0])
    obs, reward, *_ = env.step(ep.actions[0])
    np.testing.assert_allclose(obs["observation"], ep.observations["observation"][1], atol=1e-9)
    assert reward == ep.rewards[0]
    env.close()


def test_recover_in_a_fresh_interpreter(reach_dataset: tuple[Path, str]) -> None:
    """Only minari imported: the spec's entry points import gantry_env and register it."""
    root, name = reach_dataset
    code = (
        f"import minari; env = minari.load_dataset({name!r}).recover_environment(); "
        "obs, _ = env.reset(seed=0); env.step(env.action_space.sample()); print(env)"
    )
    env = {**os.environ, "MINARI_DATASETS_PATH": str(root)}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().startswith("<TimeLimit<OrderEnforcing<") and ENV_ID in r.stdout


def test_load_transitions(reach_dataset: tuple[Path, str]) -> None:
    root, name = reach_dataset
    data, info = C.load_transitions(name, data_dir=root)
    assert info == {"id": name, "episodes": 3, "steps": 300}
    assert data.n_steps == 300 and data.labels.shape == (300, 4) and data.ends.sum() == 3
    assert data.successes == [1.0, 1.0, 1.0]
    inner = data.ends[:-1] == 0  # within an episode, a step's next observation is the next step's observation
    np.testing.assert_array_equal(data.next_obs["observation"][:-1][inner], data.obs["observation"][1:][inner])
    np.testing.assert_array_equal(data.labels, data.actions)


def test_a_datasets_episode_is_the_teachers_episode_of_its_seed(reach_dataset: tuple[Path, str]) -> None:
    """BC from a dataset and BC from fresh demonstrations learn from the same kind of data: episode i of a
    dataset (reset seed S + i) is, step for step, what ``train.teacher.rollout`` (``--teacher bc``'s
    demonstrations, on the native vector env) records from that reset seed."""
    from train import teacher

    root, name = reach_dataset
    data, _ = C.load_transitions(name, data_dir=root)
    venv = gym.make_vec(ENV_ID, num_envs=1, vectorization_mode="vector_entry_point", control_type="ee")
    starts = np.r_[0, np.flatnonzero(data.ends)[:-1] + 1]
    for i, (a, b) in enumerate(zip(starts, [*starts[1:], data.n_steps], strict=True)):
        fresh = teacher.rollout(venv, 1, hold_steps=1000, seed=7 + i)  # no hold: the whole 100-step episode
        assert fresh.n_steps == b - a
        for k in data.obs:
            np.testing.assert_array_equal(fresh.obs[k], data.obs[k][a:b], err_msg=f"episode {i}, {k}")
        np.testing.assert_array_equal(fresh.labels, data.labels[a:b], err_msg=f"episode {i}, labels")
    venv.close()


def test_hold_steps_and_v1_info_keys(tmp_path: Path) -> None:
    """v1 steps report info keys that reset does not (physics_unstable, the dense reward terms): recorded
    with a placeholder at the reset; --hold-steps cuts each episode K steps after its first success."""
    r = C.collect("GantryReachDense-v1", "gantry/reach-dense-v1-v0", 2, control_type="ee_pose", hold_steps=3,
                  data_dir=tmp_path)  # fmt: skip
    data, _ = C.load_transitions(r["id"], data_dir=tmp_path)
    ds = C.open_dataset(r["id"], data_dir=tmp_path)
    for ep in ds.iterate_episodes():
        first = int(np.argmax(ep.infos["is_success"][1:] > 0))  # step index of the first success
        assert len(ep.actions) == first + 4 < 100 and ep.truncations[-1]
        assert np.isnan(ep.infos["reward_distance"][0]) and not np.isnan(ep.infos["reward_distance"][1:]).any()
        assert ep.infos["physics_unstable"].dtype == bool
    assert ds.recover_environment().unwrapped.control_type == "ee_pose"
    assert data.actions.shape[1] == 7  # ee_pose: (7,)
    assert data.infos is None  # kept only when asked
    kept, _ = C.load_transitions(r["id"], data_dir=tmp_path, keep_infos=True)
    assert kept.infos is not None and len(kept.infos) == kept.n_steps == data.n_steps
    # transition t's info is the one step() returned with its next observation
    d = np.linalg.norm(kept.next_obs["achieved_goal"] - kept.next_obs["desired_goal"], axis=-1)
    np.testing.assert_allclose([i["distance"] for i in kept.infos], d, atol=1e-12)
    assert [bool(i["physics_unstable"]) for i in kept.infos] == [False] * kept.n_steps


def test_rl_after_bc_from_a_dataset_relabels_with_its_infos(tmp_path: Path) -> None:
    """The rack's reward reads the step's info: after BC from a dataset, its transitions enter the HER
    buffer with their recorded infos (with empty ones the relabelled reward raises) and SAC+HER trains."""
    r = C.collect("GantryRackRetrieve-v1", "gantry/rack-v0", 1, hold_steps=1, data_dir=tmp_path)
    out = tmp_path / "run"
    argv = ["--algo", "sac", "--env", "GantryRackRetrieve-v1", "--timesteps", "300", "--out", str(out), "--teacher",
            f"dataset:{r['id']}", "--data-dir", str(tmp_path), "--hp", "n_envs=1", "--hp", "learning_starts=100",
            "--hp", "batch_size=32", "--hp", "buffer_size=2000", *TINY_TRAIN]  # fmt: skip
    assert T.main(argv) == 0
    meta = json.loads((out / "policy.json").read_text())
    assert meta["env_steps_used"] == 300 and meta["dataset"]["steps"] == r["steps"]


def test_collect_with_a_model_zip(tmp_path: Path) -> None:
    from stable_baselines3 import SAC

    env = gym.make(ENV_ID)
    model = SAC("MultiInputPolicy", env, policy_kwargs={"net_arch": [8]}, buffer_size=10, device="cpu", seed=0)
    model.save(tmp_path / "policy.zip")
    (tmp_path / "policy.json").write_text(json.dumps({"env_id": ENV_ID, "control_type": "ee", "algo": "sac"}))
    r = C.collect(ENV_ID, "gantry/reach-sac-v0", 1, policy=str(tmp_path / "policy.zip"), data_dir=tmp_path / "d")
    ep = next(C.open_dataset(r["id"], data_dir=tmp_path / "d").iterate_episodes())
    loaded, _ = sb3io.load_sb3_model(tmp_path / "policy.zip")
    for t in (0, 50):
        obs_t = {k: v[t] for k, v in ep.observations.items()}
        np.testing.assert_allclose(ep.actions[t], loaded.predict(obs_t, deterministic=True)[0], atol=1e-6)
    env.close()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--env", "GantryFoo-v0"], "unknown env id"),
        (["--env", ENV_ID, "--dataset", "no version"], "not a Minari dataset id"),
        (["--env", ENV_ID, "--dataset", "gantry/reach"], "not a Minari dataset id"),
        (["--env", ENV_ID, "--control-type", "ee_pose"], "control_type must be one of"),
        (["--env", ENV_ID, "--episodes", "0"], "--episodes must be >= 1"),
        (["--env", ENV_ID, "--policy", "missing.zip"], "model file not found"),
        (["--env", "GantryPickAndPlace-v1", "--policy", "MODEL"], "does not match"),
    ],
)
def test_bad_input_one_line_nothing_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    if "MODEL" in args:  # a v0 reach model (4 actions) for a v1 env (5)
        from stable_baselines3 import SAC

        SAC("MultiInputPolicy", gym.make(ENV_ID), policy_kwargs={"net_arch": [8]}, buffer_size=10).save(tmp_path / "m")
        args = [str(tmp_path / "m.zip") if a == "MODEL" else a for a in args]
    base = {"--episodes": "1", "--dataset": "gantry/bad-v0", "--data-dir": str(tmp_path / "data")}
    argv = [*args] + [x for k, v in base.items() if k not in args for x in (k, v)]
    assert C.main(argv) == 1
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and err[0].startswith("python -m train.collect: error:") and message in err[0], err
    assert not (tmp_path / "data").exists()


def test_existing_dataset_is_not_overwritten(
    reach_dataset: tuple[Path, str], capsys: pytest.CaptureFixture[str]
) -> None:
    root, name = reach_dataset
    before = sorted(p.stat().st_mtime_ns for p in root.rglob("*") if p.is_file())
    assert C.main(["--env", ENV_ID, "--episodes", "1", "--dataset", name, "--data-dir", str(root)]) == 1
    assert "already exists" in capsys.readouterr().err
    assert sorted(p.stat().st_mtime_ns for p in root.rglob("*") if p.is_file()) == before


def test_bc_from_dataset(reach_dataset: tuple[Path, str], tmp_path: Path) -> None:
    """--teacher dataset:NAME fits the actor to the dataset's pairs; the saved policy loads and acts."""
    root, name = reach_dataset
    out = tmp_path / "run"
    argv = ["--algo", "sac", "--env", ENV_ID, "--timesteps", "1000", "--out", str(out), "--teacher",
            f"dataset:{name}", "--data-dir", str(root), "--no-finetune", *TINY_TRAIN]  # fmt: skip
    assert T.main(argv) == 0
    meta = json.loads((out / "policy.json").read_text())
    assert meta["dataset"] == {"id": name, "episodes": 3, "steps": 300}
    assert meta["env_steps_used"] == meta["teacher_env_steps"] == 0  # offline data: no env steps of this run
    curve = json.loads((out / "curve.json").read_text())
    assert [r["phase"] for r in curve] == ["bc"] and curve[0]["data_steps"] == 300
    assert meta["final_validation"]["success_rate"] == curve[0]["success_rate"]
    model, algo = sb3io.load_sb3_model(out / "policy.zip")
    env = gym.make(ENV_ID)
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert algo == "sac" and action.shape == (4,) and np.all(np.abs(action) <= 1.0)
    env.close()


def test_bc_from_dataset_on_another_env_is_refused(reach_dataset: tuple[Path, str], tmp_path: Path) -> None:
    root, name = reach_dataset
    argv = ["--algo", "sac", "--env", "GantryReachDense-v0", "--timesteps", "100", "--out", str(tmp_path / "r"),
            "--teacher", f"dataset:{name}", "--data-dir", str(root)]  # fmt: skip
    with pytest.raises(GantryValueError, match="collected on GantryReach-v0"):
        T.train_run(argv)
    with pytest.raises(Exception, match="no Minari dataset"):
        T.train_run([*argv[:-3], "dataset:gantry/none-v0", "--data-dir", str(root)])
    assert not (tmp_path / "r").exists()
