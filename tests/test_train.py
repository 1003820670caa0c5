"""train.train with tiny nets and a few hundred steps: train, save, load, resume, evaluate, the
teacher options, and the one-line errors on bad input.

Stable-Baselines3 and sb3-contrib are installed with the ``train`` extra (``make test``): without
them these tests fail, they do not skip.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import sb3_contrib  # noqa: F401  (TQC)
import stable_baselines3  # noqa: F401
from stable_baselines3.common.save_util import load_from_pkl

import gantry_env
from gantry_env.evaluation import evaluate_policy
from train import sb3io
from train import train as T

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--hp", "policy_kwargs={net_arch: [16]}", "--eval-episodes", "1", "--test-episodes", "1", "--no-progress"]
OFF_POLICY_TINY = ["--hp", "learning_starts=210", "--hp", "batch_size=32", "--hp", "buffer_size=2000"]
PPO_TINY = ["--hp", "n_steps=64", "--hp", "batch_size=64", "--hp", "n_epochs=1", "--hp", "n_envs=2"]
PPO_ROLLOUT = 64 * 2  # env steps per PPO rollout (n_steps x n_envs)
TEACHER_TINY = [
    "--teacher-opt", "demo_episodes=2", "--teacher-opt", "bc_updates=20", "--teacher-opt", "dagger_iterations=1",
    "--teacher-opt", "dagger_episodes=1", "--teacher-opt", "dagger_updates=10",
]  # fmt: skip


def _args(algo: str, env: str, steps: int, out: Path, *extra: str) -> list[str]:
    tiny = TINY + (PPO_TINY if algo == "ppo" else OFF_POLICY_TINY)
    return ["--algo", algo, "--env", env, "--timesteps", str(steps), "--out", str(out), "--eval-freq", "10000",
            "--checkpoint-freq", "150", *tiny, *extra]  # fmt: skip


def _count_training_steps(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """counts[0]: env steps taken on the training env (not the evaluation envs) since it was reset to 0."""
    counts = [0]
    make_env = T.Run.make_env

    def counting_make_env(self: T.Run) -> object:
        venv = make_env(self)
        step_wait = venv.step_wait

        def counting_step_wait() -> object:
            counts[0] += venv.num_envs
            return step_wait()

        venv.step_wait = counting_step_wait
        return venv

    monkeypatch.setattr(T.Run, "make_env", counting_make_env)
    return counts


@pytest.mark.parametrize(
    ("algo", "env_id"),
    [
        ("sac", "GantryReach-v0"),
        ("sac", "GantryPickAndPlace-v0"),
        ("tqc", "GantryReach-v0"),
        ("tqc", "GantryPickAndPlace-v0"),
        ("ppo", "GantryReachDense-v0"),
        ("ppo", "GantryPickAndPlaceDense-v0"),
    ],
)
def test_train_save_load_resume(tmp_path: Path, algo: str, env_id: str, monkeypatch: pytest.MonkeyPatch) -> None:
    out, ckpt = tmp_path / "run", tmp_path / "run" / "checkpoints"
    steps = _count_training_steps(monkeypatch)
    assert T.main(_args(algo, env_id, 300, out)) == 0
    meta = json.loads((out / "policy.json").read_text())
    assert meta["env_id"] == env_id and meta["control_type"] == "ee" and meta["algo"] == algo
    state = json.loads((ckpt / "state.json").read_text())
    n1 = state["num_timesteps"]
    assert meta["env_steps_used"] == n1 == steps[0] >= 300  # PPO: whole rollouts of n_steps x n_envs
    off_policy = algo != "ppo"
    if off_policy:
        assert n1 == 300
    assert (ckpt / state["model"]).exists()
    # the saved policy loads and acts alone (no env: HER is not in policy.zip)
    cls = T.algo_class(algo)
    model = cls.load(out / "policy.zip", device="cpu")
    assert type(model) is sb3io.algo_class(algo)
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    a, _ = model.predict(obs, deterministic=True)
    assert a.shape == env.action_space.shape and np.all(np.abs(a) <= 1.0 + 1e-6)
    env.close()
    # policy.json's held-out evaluation is that of policy.zip on seeds 10000.. (here 1 episode)
    again = evaluate_policy(env_id, model, episodes=1, seed=T.TEST_SEED0, control_type="ee")
    assert meta["evaluation"]["seeds"] == [T.TEST_SEED0, T.TEST_SEED0]
    assert meta["evaluation"]["success_rate"] == again.success_rate
    assert meta["evaluation"]["final_distance"] == pytest.approx(again.final_distance["mean"], abs=1e-9)
    rb1 = None
    if off_policy:  # kept aside: the resumed run's checkpoint replaces it
        rb1 = tmp_path / "replay_buffer_first.pkl"
        shutil.copy(ckpt / state["replay_buffer"], rb1)

    # resume: only the missing steps, on the same model and replay buffer
    steps[0] = 0
    assert T.main(_args(algo, env_id, 500, out, "--resume")) == 0
    state2 = json.loads((ckpt / "state.json").read_text())
    n2 = state2["num_timesteps"]
    assert json.loads((out / "policy.json").read_text())["env_steps_used"] == n2
    assert steps[0] == n2 - n1 > 0  # the second process took the missing steps only
    if off_policy:
        assert n2 == 500  # the total asked, exactly
        assert rb1 is not None
        before, after = load_from_pkl(rb1), load_from_pkl(ckpt / state2["replay_buffer"])
        assert before.pos == n1 and after.pos == n2 and not after.full  # (buffer_size, n_envs=1, ...)
        for key in before.observations:  # the first run's transitions, unchanged, then the new ones
            np.testing.assert_array_equal(after.observations[key][:n1], before.observations[key][:n1])
            np.testing.assert_array_equal(after.next_observations[key][:n1], before.next_observations[key][:n1])
        np.testing.assert_array_equal(after.actions[:n1], before.actions[:n1])
        np.testing.assert_array_equal(after.rewards[:n1], before.rewards[:n1])
        assert np.any(after.actions[n1:n2] != 0)
    else:
        assert 500 <= n2 < 500 + PPO_ROLLOUT


def test_a_resumed_dagger_run_keeps_the_best_iterate_from_before_the_interruption(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Interrupted after DAgger iteration 0 (validation 0.9, the best), resumed: iteration 1 (0.5) and the final
    fit (0.4) are worse, so policy.zip holds iteration 0's weights and policy.json names its validation."""
    from train import teacher

    out = tmp_path / "d"
    rates = {"bc": 0.2, "dagger0": 0.9, "dagger1": 0.5, "final_fit": 0.4}
    phases = iter(rates)
    real_evaluate = T.evaluate

    def scripted_evaluate(model: object, env_id: str, env_kwargs: dict, n: int, seed0: int) -> dict:
        res = real_evaluate(model, env_id, env_kwargs, n, seed0)
        if seed0 == T.VALIDATION_SEED0:  # the validation evaluations, in order: the rates above
            res["success_rate"] = rates[next(phases)]
        return res

    monkeypatch.setattr(T, "evaluate", scripted_evaluate)
    real_rollout = teacher.rollout
    calls = [0]

    def interrupted_rollout(*args: object, **kwargs: object) -> object:
        calls[0] += 1
        if calls[0] == 3:  # demonstrations, DAgger iteration 0, then the interruption
            raise KeyboardInterrupt
        return real_rollout(*args, **kwargs)

    monkeypatch.setattr(teacher, "rollout", interrupted_rollout)
    argv = _args("sac", "GantryReach-v0", 900, out, "--teacher", "dagger", "--no-finetune", *TEACHER_TINY)
    argv += ["--teacher-opt", "dagger_iterations=2", "--teacher-opt", "final_updates=10"]
    with pytest.raises(KeyboardInterrupt):
        T.main(argv)
    best0 = tmp_path / "best_after_dagger0.zip"
    shutil.copy(out / "checkpoints" / "best_model.zip", best0)
    assert T.main([*argv, "--resume"]) == 0
    assert next(phases, None) is None  # dagger1 and the final fit were validated after the resume
    meta = json.loads((out / "policy.json").read_text())
    assert meta["final_validation"]["phase"] == "dagger0" and meta["final_validation"]["success_rate"] == 0.9
    kept, _ = sb3io.load_sb3_model(out / "policy.zip", "sac")
    want, _ = sb3io.load_sb3_model(best0, "sac")
    for k, v in want.policy.state_dict().items():
        np.testing.assert_array_equal(kept.policy.state_dict()[k].numpy(), v.numpy(), err_msg=k)


@pytest.mark.parametrize("mode", ["demos", "bc", "dagger"])
def test_teacher_tiny_budget(tmp_path: Path, mode: str) -> None:
    out = tmp_path / mode
    assert T.main(_args("sac", "GantryPickAndPlace-v0", 700, out, "--teacher", mode, *TEACHER_TINY)) == 0
    meta = json.loads((out / "policy.json").read_text())
    assert 0 < meta["teacher_env_steps"] <= meta["env_steps_used"] <= 700  # the teacher's steps count
    curve = json.loads((out / "curve.json").read_text())
    if mode == "dagger":
        assert any(r["phase"].startswith("dagger") for r in curve)


def test_demos_carry_their_infos_into_her_on_a_reward_that_reads_them(tmp_path: Path) -> None:
    """The rack's success reads the step's info: the demonstrations go into the HER buffer with their
    steps' infos (without them SB3 relabels with empty dicts and the reward raises)."""
    out = tmp_path / "rack"
    argv = _args("sac", "GantryRackRetrieve-v1", 700, out, "--teacher", "demos", "--hp", "n_envs=1", *TEACHER_TINY)
    assert T.main(argv) == 0
    meta = json.loads((out / "policy.json").read_text())
    assert 0 < meta["teacher_env_steps"] < meta["env_steps_used"] <= 700  # demonstrations, then SAC+HER


def test_rollout_keeps_the_step_infos_only_when_asked() -> None:
    from train import teacher

    venv = gym.make_vec("GantryRackRetrieve-v1", num_envs=2, vectorization_mode="vector_entry_point")
    kept = teacher.rollout(venv, 2, hold_steps=1, max_steps=60, seed=0, keep_infos=True)
    plain = teacher.rollout(venv, 2, hold_steps=1, max_steps=60, seed=0)
    assert plain.infos is None and kept.infos is not None and len(kept.infos) == kept.n_steps == 60
    assert all({"box_speed", "grasped", "is_success"} <= set(i) for i in kept.infos)
    np.testing.assert_array_equal(kept.actions, plain.actions)
    both = kept.extend(kept)
    assert both.infos is not None and len(both.infos) == 120 and kept.extend(plain).infos is None


def test_bc_learns_the_teacher_on_reach(tmp_path: Path) -> None:
    """BC must actually fit the teacher: the cloned actor's error on teacher labels drops a lot."""
    from stable_baselines3 import SAC, HerReplayBuffer

    from train import teacher

    env = gym.make("GantryReach-v0")
    venv = gym.make_vec("GantryReach-v0", num_envs=1, vectorization_mode="vector_entry_point")
    data = teacher.rollout(venv, 10, hold_steps=3, seed=0)
    assert data.n_steps == len(data.labels) and np.mean(data.successes) == 1.0
    model = SAC("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer, policy_kwargs={"net_arch": [64, 64]},
                buffer_size=1000, device="cpu", seed=0)  # fmt: skip
    loss0 = teacher.bc_train(model, data, n_updates=1, seed=0)[0]
    loss1 = teacher.bc_train(model, data, n_updates=400, seed=0)[0]
    assert loss1 < 0.3 * loss0


def test_no_finetune_stops_after_teacher(tmp_path: Path) -> None:
    out = tmp_path / "nf"
    args = _args("sac", "GantryReach-v0", 5000, out, "--teacher", "bc", "--no-finetune", *TEACHER_TINY)
    assert T.main(args) == 0
    meta = json.loads((out / "policy.json").read_text())
    assert meta["env_steps_used"] == meta["teacher_env_steps"] < 5000


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--algo", "a2c", "--env", "GantryReach-v0"], "unknown --algo"),
        (["--algo", "sac", "--env", "GantryFoo-v0"], "unknown --env"),
        (["--algo", "sac", "--env", "GantryReach-v0", "--hp", "n_epochs=3"], "takes no argument"),
        (["--algo", "ppo", "--env", "GantryReach-v0", "--hp", "buffer_size=10"], "takes no argument"),
        (["--algo", "sac", "--env", "GantryReach-v0", "--teacher", "oracle"], "unknown --teacher"),
        (["--algo", "ppo", "--env", "GantryReachDense-v0", "--n-envs", "0"], "--n-envs must be a positive"),
        (["--algo", "ppo", "--env", "GantryReachDense-v0", "--env-threads", "0"], "--env-threads must be a positive"),
        (["--algo", "ppo", "--env", "GantryReachDense-v0", "--env-workers", "-1"], "--env-workers must be 0"),
        (["--algo", "sac", "--env", "GantryStack-v1", "--teacher-opt", "gates={yaw: 0.1}"], "unknown gate(s) ['yaw']"),
        (["--algo", "sac", "--env", "GantryStack-v1", "--teacher-opt", "gates=0.1"], "gates must be a mapping"),
        (["--algo", "sac", "--env", "GantryReach-v0", "--teacher-opt", "hold_steps"], "expects KEY=VALUE"),
        (["--algo", "sac", "--env", "GantryReach-v0", "--teacher-opt", "hold=3"], "unknown --teacher-opt"),
        (
            [
                "--algo",
                "sac",
                "--env",
                "GantryReach-v0",
                "--teacher",
                "bc",
                "--teacher-opt",
                "critic_warmup_rollouts=2",
            ],
            "critic_warmup_rollouts is for ppo",
        ),
        (
            ["--algo", "ppo", "--env", "GantryReachDense-v0", "--teacher-opt", "critic_warmup_rollouts=-1"],
            "critic_warmup_rollouts must be a non-negative integer",
        ),
        (
            ["--algo", "ppo", "--env", "GantryReachDense-v0", "--teacher-opt", "critic_warmup_rollouts=1.5"],
            "critic_warmup_rollouts must be a non-negative integer",
        ),
        (["--algo", "ppo", "--env", "GantryReachDense-v0", "--eval-freq", "0"], "--eval-freq must be a positive"),
        (["--algo", "sac", "--env", "GantryReach-v0", "--test-episodes", "-1"], "--test-episodes must be a positive"),
        (["--algo", "sac", "--env", "GantryReach-v0", "--checkpoint-freq", "0"], "--checkpoint-freq must be"),
    ],
)
def test_bad_input_one_line_error(tmp_path: Path, extra: list[str], message: str) -> None:
    out = tmp_path / "bad"
    cmd = [sys.executable, "-m", "train.train", "--timesteps", "100", "--out", str(out), *extra]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode != 0
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and message in lines[0], r.stderr
    assert not (out / "checkpoints").exists()  # nothing trained


def test_bad_yaml_key_in_file(tmp_path: Path) -> None:
    bad = tmp_path / "sac.yml"
    bad.write_text("GantryReach-v0:\n  policy: MultiInputPolicy\n  learning_rat: 0.001\n")
    with pytest.raises(T.TrainError, match="learning_rat"):
        T.load_hyperparams("sac", "GantryReach-v0", path=bad)


@pytest.mark.parametrize("algo", ["sac", "ppo"])
def test_every_id_has_hyperparameters(algo: str) -> None:
    """``train/hyperparams/{sac,ppo}.yml`` hold an entry for every registered id: it loads (its keys are the
    algorithm's arguments) and its ``env_kwargs`` build the env."""
    import gantry_env

    for env_id in gantry_env.ENV_IDS:
        hp = T.load_hyperparams(algo, env_id)
        gym.make(env_id, **hp.get("env_kwargs", {})).close()


def test_existing_run_needs_resume(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert T.main(_args("sac", "GantryReach-v0", 160, out)) == 0
    assert T.main(_args("sac", "GantryReach-v0", 160, out)) == 2


def test_compare_writes_table_chart_curves(tmp_path: Path) -> None:
    from train import compare

    runs = tmp_path / "runs"
    assert T.main(_args("sac", "GantryReach-v0", 250, runs / "reach_tiny")) == 0
    out = tmp_path / "cmp"
    assert (
        compare.main(["--runs", str(runs), "--episodes", "2", "--out", str(out), "--results", str(out / "t.json")]) == 0
    )
    rows = json.loads((out / "comparison.json").read_text())
    assert [r["policy"] for r in rows] == ["scripted IK", "reach_tiny"]
    assert rows[0]["success_rate"] == 1.0  # the scripted controller solves reach
    assert "| GantryReach-v0 | reach_tiny | 1 |" in (out / "comparison.md").read_text()
    import mujoco

    # the releases the numbers were measured on, in the results and in the policy's own record
    versions = json.loads((out / "t.json").read_text())["versions"]
    assert versions["mujoco"] == mujoco.__version__ and versions["gantry-env"] == gantry_env.__version__
    assert json.loads((runs / "reach_tiny" / "policy.json").read_text())["versions"] == versions
    for png in ("success.png", "curves.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"


def test_n_envs_trains_on_the_native_vector_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """--n-envs 3 --env-threads 2: the training env is the SB3 adapter of the vector env with 3 worlds,
    and the run gives the same policy as with 1 thread or with 2 worker processes (neither changes
    anything)."""
    from gantry_env.sb3 import GantrySB3VecEnv

    seen: list[tuple[int, int, int]] = []
    make_env = T.Run.make_env

    def spy(self: T.Run) -> object:
        venv = make_env(self)
        assert isinstance(venv.venv, GantrySB3VecEnv)
        seen.append((venv.num_envs, venv.venv.venv.num_threads, venv.venv.venv.num_workers))
        return venv

    monkeypatch.setattr(T.Run, "make_env", spy)
    outs = []
    for k, extra in enumerate([["--env-threads", "2"], ["--env-threads", "1"], ["--env-workers", "2"]]):
        out = tmp_path / f"run{k}"
        assert T.main(_args("ppo", "GantryReachDense-v1", 192, out, "--n-envs", "3", *extra)) == 0
        outs.append(out)
    assert seen == [(3, 2, 0), (3, 1, 0), (3, 1, 2)]
    a = T.algo_class("ppo").load(outs[0] / "policy.zip", device="cpu").policy.state_dict()
    for other in outs[1:]:
        b = T.algo_class("ppo").load(other / "policy.zip", device="cpu").policy.state_dict()
        assert a.keys() == b.keys() and all(np.array_equal(a[k].numpy(), b[k].numpy()) for k in a)


def test_across_seeds_statistics() -> None:
    from train.compare import across_seeds, group_name

    s = across_seeds([0.9, 0.95, 1.0])
    assert s["n_seeds"] == 3 and s["mean"] == pytest.approx(0.95)
    half = 4.303 * 0.05 / np.sqrt(3)  # t(0.975, 2) * sd / sqrt(n)
    assert s["ci95"] == pytest.approx([0.95 - half, 1.0])  # clipped at 1
    assert s["iqm"] is None  # from 5 seeds on
    assert across_seeds([0.1, 0.5, 0.6, 0.7, 1.0])["iqm"] == pytest.approx(0.6)  # the middle 50 %
    assert across_seeds([0.8])["ci95"] is None
    assert group_name(Path("runs/reach_ppo_v1_s2")) == "reach_ppo_v1" and group_name(Path("runs/reach")) == "reach"


def test_t_quantile_beyond_the_table() -> None:
    """t(0.975, df): the table's values, then an expansion within 0.001 of the exact quantile (exact values
    from a t table: 31 2.0395, 40 2.0211, 60 2.0003, 120 1.9799), falling to the normal's 1.96."""
    from train.compare import t975

    assert (t975(1), t975(12), t975(30)) == (12.706, 2.179, 2.042)
    for df, exact in ((31, 2.0395), (40, 2.0211), (60, 2.0003), (120, 1.9799)):
        assert t975(df) == pytest.approx(exact, abs=1e-3)
    values = [t975(df) for df in range(1, 500)]
    assert all(a > b for a, b in zip(values, values[1:], strict=False)) and values[-1] > 1.96
    with pytest.raises(ValueError, match=">= 1"):
        t975(0)


def test_compare_groups_training_seeds(tmp_path: Path) -> None:
    """NAME_s0, NAME_s1: one row NAME over 2 training seeds, its success the mean of the seeds' own."""
    from train import compare

    runs = tmp_path / "runs"
    for s in (0, 1):
        assert T.main(_args("sac", "GantryReach-v0", 250, runs / f"reach_tiny_s{s}", "--seed", str(s))) == 0
    out = tmp_path / "cmp"
    argv = ["--runs", str(runs), "--episodes", "3", "--out", str(out), "--results", str(out / "t.json")]
    assert compare.main(argv) == 0
    rows = json.loads((out / "comparison.json").read_text())
    assert [r["policy"] for r in rows] == ["scripted IK", "reach_tiny"]
    row = rows[1]
    assert row["n_seeds"] == 2 and row["runs"] == ["reach_tiny_s0", "reach_tiny_s1"]
    assert row["success_rate"] == pytest.approx(np.mean([r["success_rate"] for r in row["per_seed"]]))
    assert "| GantryReach-v0 | reach_tiny | 2 |" in (out / "comparison.md").read_text()
    assert (out / "curves.png").read_bytes()[:4] == b"\x89PNG"


def test_teacher_rollouts_on_several_worlds() -> None:
    """3 worlds: every transition labelled by the teacher in its state, each world's first episode from
    seed + w, episodes ended by the hold rule, the budget exact."""
    from gantry_env.policies import make_scripted_policy
    from train import teacher

    venv = gym.make_vec("GantryReach-v1", num_envs=3, vectorization_mode="vector_entry_point", num_threads=2)
    data = teacher.rollout(venv, 7, hold_steps=2, seed=10)
    assert len(data.successes) == 7 == int(data.ends.sum()) and np.mean(data.successes) == 1.0
    policy = make_scripted_policy(gym.make("GantryReach-v1"))
    for i in range(0, data.n_steps, 7):
        obs = {k: v[i] for k, v in data.obs.items()}
        np.testing.assert_array_equal(data.labels[i], policy(obs))
    np.testing.assert_array_equal(data.actions, data.labels)  # no student: the teacher acted
    starts = [gym.make("GantryReach-v1").reset(seed=10 + w)[0]["desired_goal"] for w in range(3)]
    np.testing.assert_array_equal(data.obs["desired_goal"][:3], np.stack(starts))  # step 0: worlds 0, 1, 2
    short = teacher.rollout(venv, 7, hold_steps=2, seed=10, max_steps=50)
    assert short.n_steps == 50 and short.ends[-1] == 1.0


@pytest.mark.parametrize(("n", "shape"), [(1, (1, 1)), (3, (1, 3)), (5, (2, 3)), (7, (3, 3))])
def test_compare_figures_wrap_at_three_panels_a_row(n: int, shape: tuple[int, int]) -> None:
    """One panel per env id, at most three a row (five ids would otherwise make a figure 28 inches wide)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from train.compare import _panels

    fig, axes = _panels(plt, n, (5.0, 4.0))
    assert len(axes) == n and all(ax.get_visible() for ax in axes)
    assert len(fig.axes) == shape[0] * shape[1]
    assert tuple(fig.get_size_inches()) == (5.0 * shape[1], 4.0 * shape[0])
    plt.close(fig)


def test_box_yaw_features_are_the_quarter_turns_of_the_observed_yaws() -> None:
    """train.features.BoxYawFeatures: SB3's flattened observation, then cos/sin of 4x the turn of each box
    from the gripper and of each box from the one before, from the same functions the teacher uses, then
    the tcp, the boxes and the goals relative to the tcp of the servo targets."""
    import torch as th

    from gantry_env.envs.robot import gripper_yaw, tcp_rotation
    from gantry_env.envs.tasks.pick_and_place import box_yaw
    from gantry_env.kinematics.forward import fk
    from train.features import BoxYawFeatures, extractor_kwargs

    env = gym.make("GantryStack-v1", n_boxes=3)
    layout = env.unwrapped.obs_layout
    ext = BoxYawFeatures(env.observation_space, **extractor_kwargs("box_yaw", layout))
    obs, _ = env.reset(seed=3)
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample())
    got = ext({k: th.as_tensor(v[None], dtype=th.float64) for k, v in obs.items()})[0].numpy()
    o = obs["observation"]
    g = gripper_yaw(tcp_rotation(layout, o))
    y = [box_yaw(layout.get(o, n)) for n in ("object_quat", "object_1_quat", "object_2_quat")]
    turns = [y[0] - g, y[1] - g, y[2] - g, y[0] - y[1], y[1] - y[2]]
    want = np.array([f(4 * t) for t in turns for f in (np.cos, np.sin)])
    ref = fk(layout.get(o, "q_ref"))[:3, 3]  # the tcp of the servo targets
    points = [layout.get(o, n) for n in ("tcp_pos", "object_pos", "object_1_pos", "object_2_pos")]
    want = np.concatenate([want, *(p - ref for p in points), *(obs["desired_goal"].reshape(3, 3) - ref)])
    flat = np.concatenate([obs[k] for k in env.observation_space.spaces])  # CombinedExtractor: the space's key order
    assert ext.features_dim == flat.size + 10 + 3 * 7 == got.size
    np.testing.assert_allclose(got[flat.size :], want, atol=1e-9)
    np.testing.assert_allclose(got[: flat.size], flat, atol=1e-12)
    # the first form (no q_ref_start), as saved policies of it name it: the yaw features only
    first = BoxYawFeatures(env.observation_space, quat_starts=ext.quat_starts, tcp_rot_start=ext.tcp_rot_start)
    got_first = first({k: th.as_tensor(v[None], dtype=th.float64) for k, v in obs.items()})[0].numpy()
    np.testing.assert_allclose(got_first, got[: flat.size + 10], atol=1e-12)
    with pytest.raises(ValueError, match="unknown features_extractor_class 'nope'; valid: box_yaw"):
        extractor_kwargs("nope", layout)
    with pytest.raises(ValueError, match=r"needs box quaternions"):
        extractor_kwargs("box_yaw", gym.make("GantryReach-v1").unwrapped.obs_layout)


def test_stack_phase_features_are_the_task_rules_view_of_the_stacking() -> None:
    """train.features.StackPhaseFeatures: box_yaw's features, then per box held / next / stacked as the task's
    ``stack_phase`` says for each observation of an expert episode (box 0 held, then box 1, then none next),
    and the box acted on: where the tcp goes, relative to the tcp and to the servo targets' tcp, and the
    box in the tcp frame; zeros once every box is stacked."""
    import torch as th

    from gantry_env.envs.robot import tcp_rotation
    from gantry_env.envs.tasks.stack import release_place, stack_phase, stack_targets
    from gantry_env.kinematics.forward import fk
    from gantry_env.policies import make_scripted_policy
    from train.features import BoxYawFeatures, StackPhaseFeatures, extractor_kwargs

    env = gym.make("GantryStack-v1")
    layout = env.unwrapped.obs_layout
    kwargs = extractor_kwargs("stack_phase", layout)
    assert kwargs["n_boxes"] == 2
    ext = StackPhaseFeatures(env.observation_space, **kwargs)
    base = BoxYawFeatures(env.observation_space, **{k: v for k, v in kwargs.items() if k != "n_boxes"})
    policy = make_scripted_policy(env)
    obs, _ = env.reset(seed=1)
    seen = []
    for _ in range(env.spec.max_episode_steps):
        batch = {k: th.as_tensor(v[None], dtype=th.float64) for k, v in obs.items()}
        got = ext(batch)[0].numpy()
        np.testing.assert_allclose(got[: base.features_dim], base(batch)[0].numpy(), atol=1e-12)
        extra = got[base.features_dim :]
        assert ext.features_dim == base.features_dim + 3 * 2 + 9 == got.size
        o = obs["observation"]
        held, nxt, stacked = stack_phase(layout, o)
        want = [float(held == k) for k in range(2)] + [float(nxt == k) for k in range(2)] + [float(v) for v in stacked]
        np.testing.assert_array_equal(extra[:6], want)
        tcp, ref = layout.get(o, "tcp_pos"), fk(layout.get(o, "q_ref"))[:3, 3]
        act = held if held is not None else nxt
        if act is None:
            np.testing.assert_array_equal(extra[6:], 0.0)
        else:
            boxes = np.stack([layout.get(o, n) for n in ("object_pos", "object_1_pos")])
            rel = layout.get(o, ("object_rel_tcp", "object_1_rel_tcp")[act])
            places = stack_targets(layout.get(o, "target_pos"), 2).reshape(2, 3)
            goes = boxes[act] if held is None else release_place(places, boxes, act) - rel
            want_v = np.concatenate([goes - tcp, goes - ref, tcp_rotation(layout, o).T @ rel])
            np.testing.assert_allclose(extra[6:], want_v, atol=1e-9)
        seen.append((held, nxt))
        obs, _, _, _, info = env.step(policy(obs))
        if info["is_success"]:
            break
    assert info["is_success"]
    phases = [p for i, p in enumerate(seen) if i == 0 or p != seen[i - 1]]  # the phases in order
    assert (0, 0) in phases and (1, 1) in phases and phases[0] == (None, 0)
    assert phases.index((0, 0)) < phases.index((None, 1)) < phases.index((1, 1))
    with pytest.raises(ValueError, match="stack_phase needs the stack task's observation"):
        extractor_kwargs("stack_phase", gym.make("GantryRackRetrieve-v1").unwrapped.obs_layout)


def test_the_batched_grasp_and_stack_rules_are_the_one_row_rules_per_row() -> None:
    """``grasped``, ``tcp_rotations`` and ``stack_phases`` over a batch of observations give, row by row, what
    ``is_grasped``, ``tcp_rotation`` and ``stack_phase`` give for each (the learned policies' features use
    the batched forms)."""
    from gantry_env.envs.robot import tcp_rotation, tcp_rotations
    from gantry_env.envs.tasks.pick_and_place import grasped, is_grasped
    from gantry_env.envs.tasks.stack import stack_phase, stack_phases
    from gantry_env.policies import make_scripted_policy

    env = gym.make("GantryStack-v1", n_boxes=3)
    layout = env.unwrapped.obs_layout
    policy = make_scripted_policy(env)
    obs, _ = env.reset(seed=0)
    rows = []
    for _ in range(450):
        rows.append(obs["observation"])
        obs, *_ = env.step(policy(obs))
    batch = np.array(rows)
    held, nxt, stacked = stack_phases(layout, batch)
    one = [stack_phase(layout, o) for o in batch]
    pairs = [(None if h < 0 else h, None if j < 0 else j) for h, j in zip(held, nxt, strict=True)]
    assert pairs == [(h, j) for h, j, _ in one]
    assert stacked.tolist() == [s for _, _, s in one]
    assert {int(h) for h in held} == {-1, 0, 1, 2}  # every box was held in the episode
    np.testing.assert_array_equal(tcp_rotations(layout, batch), [tcp_rotation(layout, o) for o in batch])
    rel = np.random.default_rng(0).uniform(-0.03, 0.03, (500, 3))
    opening = np.random.default_rng(1).uniform(0.04, 0.06, 500)  # [m] around the 45 mm box
    assert grasped(rel, opening).tolist() == [is_grasped(r, w) for r, w in zip(rel, opening, strict=True)]
    assert 0 < grasped(rel, opening).sum() < 500


@pytest.mark.parametrize("env_id", ["GantryRackRetrieve-v1", "GantryRackStore-v1"])
def test_rack_frame_features_are_the_scene_in_the_racks_frame(env_id: str) -> None:
    """train.features.RackFrameFeatures: SB3's flattened observation, then the tcp, box and goal relative to the
    slot and to each other and the tcp's axes, in the frame of gantry_env's ``rack_axes``, the box's
    quarter-turn yaw from the rack's approach, and the tcp of the servo targets (``fk(q_ref)``) relative to
    the slot, the box and the goal."""
    import torch as th

    from gantry_env.envs.tasks.pick_and_place import box_yaw
    from gantry_env.envs.tasks.rack import rack_axes
    from gantry_env.kinematics.forward import fk
    from train.features import RackFrameFeatures, extractor_kwargs

    env = gym.make(env_id, control_type="ee_pose")
    layout = env.unwrapped.obs_layout
    ext = RackFrameFeatures(env.observation_space, **extractor_kwargs("rack_frame", layout))
    obs, _ = env.reset(seed=5)
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample())
    got = ext({k: th.as_tensor(v[None], dtype=th.float64) for k, v in obs.items()})[0].numpy()
    o = obs["observation"]
    c, s = layout.get(o, "rack_yaw")
    psi = np.arctan2(s, c)
    frame = np.stack(rack_axes(psi) + (np.array([0.0, 0.0, 1.0]),))  # rows a, l, z
    tcp, box, slot = (layout.get(o, f) for f in ("tcp_pos", "object_pos", "slot_pos"))
    goal = obs["desired_goal"]
    rot = layout.get(o, "tcp_rot")
    vectors = [tcp - slot, box - slot, box - tcp, goal - box, goal - tcp, rot[:3], rot[3:]]
    turn = 4 * (box_yaw(layout.get(o, "object_quat")) - psi)
    ref = fk(layout.get(o, "q_ref"))[:3, 3]  # the tcp of the servo targets
    want = np.concatenate(
        [frame @ v for v in vectors]
        + [[np.cos(turn), np.sin(turn)]]
        + [frame @ v for v in (ref - slot, box - ref, goal - ref)]
    )
    flat = np.concatenate([obs[k] for k in env.observation_space.spaces])
    assert ext.features_dim == flat.size + 32 == got.size
    np.testing.assert_allclose(got[-32:], want, atol=1e-9)
    np.testing.assert_allclose(got[:-32], flat, atol=1e-12)
    assert np.linalg.norm(ref - tcp) > 1e-3  # (after random actions the servo targets lead the tcp)
    # without q_ref_start (the extractor's first form, as saved policies of it name it): the first 23 only
    kwargs = extractor_kwargs("rack_frame", layout)
    del kwargs["q_ref_start"]
    first = RackFrameFeatures(env.observation_space, **kwargs)
    got23 = first({k: th.as_tensor(v[None], dtype=th.float64) for k, v in obs.items()})[0].numpy()
    np.testing.assert_allclose(got23, got[:-9], atol=1e-12)
    with pytest.raises(ValueError, match="rack_frame needs object_pos, object_quat, slot_pos, rack_yaw"):
        extractor_kwargs("rack_frame", gym.make("GantryReach-v1").unwrapped.obs_layout)


def test_a_named_features_extractor_trains_saves_and_loads(tmp_path: Path) -> None:
    """``features_extractor_class: box_yaw`` in the hyperparameters (as in GantryStack-v1's entry): the arguments
    come from the env's layout, and the saved policy loads with its extractor."""
    out = tmp_path / "stack"
    pk = "policy_kwargs={net_arch: [16], features_extractor_class: box_yaw}"  # as the YAML's, smaller
    argv = _args("sac", "GantryStack-v1", 700, out, "--teacher", "dagger", "--no-finetune", "--hp", pk, *TEACHER_TINY)
    assert T.main(argv) == 0
    model, _ = sb3io.load_sb3_model(out / "policy.zip")
    assert type(model.policy.actor.features_extractor).__name__ == "BoxYawFeatures"
    meta = json.loads((out / "policy.json").read_text())
    assert meta["hyperparams"]["policy_kwargs"]["features_extractor_class"] == "box_yaw"


def test_teacher_transitions_in_the_replay_buffer_need_one_env(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    argv = _args("sac", "GantryReach-v0", 700, tmp_path / "r", "--teacher", "demos", "--n-envs", "2")
    assert T.main(argv) == 2
    assert "needs --n-envs 1 (got 2)" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_compare_curves_plot_runs_still_going_under_their_env_only(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """A run without policy.json is plotted under the env its checkpoint names; one whose env is unknown
    (no checkpoint, no env_id file) is left out, and ``--only`` leaves out the runs it does not name and
    refuses a name that is no run folder, before evaluating anything."""
    from train import compare

    runs = tmp_path / "runs"
    assert T.main(_args("sac", "GantryReach-v0", 250, runs / "reach_tiny")) == 0
    going = runs / "going"
    (going / "checkpoints").mkdir(parents=True)
    (going / "curve.json").write_text(json.dumps([{"env_steps": 0, "success_rate": 0.0}]))
    (going / "checkpoints" / "state.json").write_text(json.dumps({"env_id": "GantryReach-v0"}))
    lost = runs / "lost"
    lost.mkdir()
    (lost / "curve.json").write_text(json.dumps([{"env_steps": 0, "success_rate": 0.0}]))
    assert compare._guess_env(going) == "GantryReach-v0" and compare._guess_env(lost) is None
    state = json.loads((runs / "reach_tiny" / "checkpoints" / "state.json").read_text())
    assert state["env_id"] == "GantryReach-v0"  # train.train writes it
    seen: list[list[str]] = []
    curves = compare.curves

    def spy(items: list, path: Path, extra_dirs: list | None = None) -> None:
        seen.append(sorted(d.name for d in extra_dirs or []))
        curves(items, path, extra_dirs)

    from unittest import mock

    with mock.patch.object(compare, "curves", spy):
        out = tmp_path / "cmp"
        argv = ["--runs", str(runs), "--episodes", "1", "--out", str(out), "--results", str(out / "t.json")]
        assert compare.main(argv) == 0
        assert compare.main([*argv, "--only", "reach_tiny"]) == 0
    assert seen == [["going", "lost", "reach_tiny"], ["reach_tiny"]]
    written = (out / "comparison.json").read_text()
    with mock.patch.object(compare, "evaluate_policy") as evaluate:
        assert compare.main([*argv, "--only", "reach_tiny", "reach_tny"]) == 2  # a misspelt name: an error
    assert not evaluate.called and (out / "comparison.json").read_text() == written
    assert "reach_tny" in capsys.readouterr().err


def test_max_minutes_ends_the_rl_phase_on_the_wall_clock(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """--max-minutes: the run stops at the first step past its wall-clock budget, saves and evaluates what it
    has, and says in policy.json what stopped it; without it the same run takes its whole step budget."""
    steps = _count_training_steps(monkeypatch)
    monkeypatch.setattr(T.Run, "wall", lambda self: float(steps[0]))  # a training step: one simulated second
    out = tmp_path / "run"
    assert T.main(_args("sac", "GantryReach-v0", 300, out, "--max-minutes", "2")) == 0  # 120 simulated s
    meta = json.loads((out / "policy.json").read_text())
    assert meta["stopped_by"] == "max_minutes" and meta["max_minutes"] == 2.0
    assert meta["env_steps_used"] == steps[0] == 120
    assert (out / "policy.zip").exists()
    steps[0] = 0
    assert T.main(_args("sac", "GantryReach-v0", 300, tmp_path / "whole")) == 0
    whole = json.loads((tmp_path / "whole" / "policy.json").read_text())
    assert whole["stopped_by"] == "timesteps" and whole["env_steps_used"] == steps[0] == 300


@pytest.mark.parametrize("bad", ["0", "-1"])
def test_max_minutes_must_be_positive(tmp_path: Path, bad: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert T.main(_args("sac", "GantryReach-v0", 300, tmp_path / "run", "--max-minutes", bad)) == 2
    assert "--max-minutes must be a positive number" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_critic_warm_up_fits_the_value_function_and_leaves_the_actor(monkeypatch: pytest.MonkeyPatch) -> None:
    """warm_up_critic: its rollouts count as env steps, the value function moves towards each rollout's
    returns (the loss of its last pass below its first's), and the actor's parameters and log std are unchanged."""
    import torch as th
    from stable_baselines3 import PPO

    from gantry_env.sb3 import GantrySB3VecEnv
    from train import teacher

    venv = GantrySB3VecEnv("GantryReachDense-v0", num_envs=2)
    model = PPO("MultiInputPolicy", venv, n_steps=64, batch_size=32, n_epochs=4, seed=0, device="cpu",
                policy_kwargs={"net_arch": [16]})  # fmt: skip
    critic = {id(q) for q in teacher.critic_parameters(model)}
    actor_before = [q.detach().clone() for q in model.policy.parameters() if id(q) not in critic]
    critic_before = [q.detach().clone() for q in teacher.critic_parameters(model)]
    losses = teacher.warm_up_critic(model, rollouts=3)
    assert model.num_timesteps == 3 * 64 * 2 and len(losses) == 3
    assert all(last < first for first, last in losses)  # each rollout's passes fit its returns
    actor_after = [q.detach() for q in model.policy.parameters() if id(q) not in critic]
    assert all(th.equal(a, b) for a, b in zip(actor_before, actor_after, strict=True))
    critic_after = [q.detach() for q in teacher.critic_parameters(model)]
    assert any(not th.equal(a, b) for a, b in zip(critic_before, critic_after, strict=True))
    model.learn(64 * 2, reset_num_timesteps=False)  # PPO goes on from there
    assert model.num_timesteps == 4 * 64 * 2
    with pytest.raises(ValueError, match="on-policy"):
        teacher.warm_up_critic(object(), rollouts=1)
    venv.close()


def test_bc_then_ppo_with_a_critic_warm_up_counts_its_steps(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = _args("ppo", "GantryReachDense-v0", 1200, out, "--teacher", "bc", *TEACHER_TINY,
                 "--teacher-opt", "critic_warmup_rollouts=2")  # fmt: skip
    assert T.main(args) == 0
    meta = json.loads((out / "policy.json").read_text())
    state = json.loads((out / "checkpoints" / "state.json").read_text())
    assert state["critic_warmup_steps"] == 2 * PPO_ROLLOUT
    assert meta["env_steps_used"] >= meta["teacher_env_steps"] + 2 * PPO_ROLLOUT
    assert meta["teacher_options"]["critic_warmup_rollouts"] == 2


def test_the_recorded_command_leaves_out_where_files_go() -> None:
    argv = ["--algo", "sac", "--checkpoint-dir", "/somewhere", "--seed", "1", "--data-dir=/data", "--out", "runs/x"]
    assert T.recorded_argv(argv) == ["--algo", "sac", "--seed", "1", "--out", "runs/x"]
