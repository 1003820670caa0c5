"""Train PPO / SAC / TQC on the gantry envs, optionally learning from the scripted teacher.

    python -m train.train --algo sac --env GantryPickAndPlace-v0 --timesteps 200000 --seed 0 \
        --out runs/pnp_sac_dagger --teacher dagger
    python -m train.train ... --resume          # continue an interrupted run (steps and replay buffer)
    python -m train.train --algo sac --env GantryReach-v0 --timesteps 20000 --out runs/reach_bc_data \
        --teacher dataset:gantry/reach-scripted-v0 [--data-dir DIR]   # BC from a Minari dataset first

Hyperparameters: ``train/hyperparams/<algo>.yml`` keyed by env id (RL Zoo style); every key is
checked against the algorithm's constructor before anything runs. Non-constructor keys: ``policy``,
``env_kwargs`` (e.g. ``control_type``), ``n_envs``, ``teacher`` (defaults of the teacher options).
``--hp KEY=YAML`` overrides a key (``--hp 'policy_kwargs={net_arch: [16]}'``). The training env is the
native vector env (``gantry_env.sb3``): ``--n-envs N`` worlds, stepped on ``--env-threads T`` threads
in this process, or by ``--env-workers W`` worker processes each holding its share of the worlds (the
results depend on neither).

The budget ``--timesteps`` counts EVERY env step: the teacher's demonstrations and the DAgger
rollouts included (evaluation episodes are not counted; they use held-out seeds). ``--teacher
dataset:NAME`` clones the (observation, action) pairs of a Minari dataset (``train.collect``) with the
same behaviour cloning as ``--teacher bc``; those steps were taken offline and are not counted.
Outputs under ``--out``: ``tb/`` (TensorBoard), ``checkpoints/`` (atomic: model, replay buffer,
state.json; ``--checkpoint-dir`` puts them elsewhere), ``curve.json`` (success rate vs env steps and
wall time; a last validation point at the end of training), ``policy.zip`` + ``policy.json`` (final).

:func:`train_run` is the whole run for one set of options (a command line, its parsed namespace or
a dict of option names): ``main`` calls it, and so does every trial of ``train.sweep``.
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import shlex
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

import gantry_env  # registers the ids (and picks the headless GL backend before mujoco is imported)
from gantry_env.envs.robot import ROBOT_VERSIONS, control_types
from gantry_env.errors import GantryError, did_you_mean
from gantry_env.fileio import atomic_path, write_json_atomic
from train import cli
from train.hyperparams import announce_rollout_budget, entry_for
from train.sb3io import ALGORITHMS, load_sb3_model, software_versions
from train.sb3io import algo_class as _sb3_class

HP_DIR = Path(__file__).parent / "hyperparams"
TEACHER_MODES = ("none", "demos", "bc", "dagger")
#: ``--teacher dataset:NAME``: behaviour cloning from the Minari dataset NAME
DATASET_PREFIX = "dataset:"
#: the teacher modes whose result is a cloned actor (validation-best iterate kept, exploration reset)
CLONING_MODES = ("bc", "dagger", "dataset")
#: keys of a YAML entry that are not constructor arguments of the algorithm
SPECIAL_KEYS = ("policy", "env_kwargs", "n_envs", "teacher", "curriculum")
TEACHER_DEFAULTS: dict[str, Any] = {
    "demo_episodes": 200,  # scripted episodes first (prefill / BC data)
    "hold_steps": 20,  # an episode of the teacher phase ends this many steps after the first success
    "bc_updates": 3000,  # Adam steps of behaviour cloning after the demonstrations
    "bc_batch_size": 256,
    "bc_learning_rate": 1.0e-3,
    "dagger_iterations": 6,
    "dagger_episodes": 100,  # student rollouts per DAgger iteration, labelled by the teacher
    "dagger_beta0": 0.5,  # probability of executing the teacher's action at iteration 0 ...
    "dagger_beta_decay": 0.5,  # ... times this at every further iteration
    "dagger_updates": 2000,  # BC updates after each iteration, on the aggregated data set
    "final_updates": 0,  # BC updates on the whole aggregated data set at the end (no env steps)
    "final_batch_size": 1024,
    "finetune_log_std": -1.5,  # exploration noise of the cloned actor if RL continues
    "critic_warmup_rollouts": 0,  # PPO after bc/dagger: rollouts fitting only the value function first
    "gates": {},  # the scripted teacher's gates widened for learning (name -> value; default: the expert's)
}
#: evaluation seeds: periodic (validation) evaluation; the final held-out test set is 10_000..10_199
VALIDATION_SEED0 = 20_000
TEST_SEED0 = 10_000


class TrainError(Exception):
    """A bad command line or hyperparameter file: reported in one line, before any training."""


def algo_class(name: str) -> type:
    """The SB3 class of ``--algo name`` (:data:`train.sb3io.ALGORITHMS`)."""
    if name not in ALGORITHMS:
        raise TrainError(f"unknown --algo {name!r}{did_you_mean([name], ALGORITHMS)}; valid: {', '.join(ALGORITHMS)}")
    return _sb3_class(name)


def load_hyperparams(
    algo: str, env_id: str, overrides: list[str] | None = None, path: Path | None = None
) -> dict[str, Any]:
    """The YAML entry for ``env_id`` (with ``--hp`` overrides), checked against the algorithm's signature."""
    if env_id not in gantry_env.ENV_IDS:
        raise TrainError(
            f"unknown --env {env_id!r}{did_you_mean([env_id], gantry_env.ENV_IDS)}; "
            f"valid: {', '.join(gantry_env.ENV_IDS)}"
        )
    cls = algo_class(algo)
    path = path or HP_DIR / f"{algo}.yml"
    if not path.exists():
        raise TrainError(f"no hyperparameter file {path}")
    with open(path) as f:
        table = yaml.safe_load(f) or {}
    key = entry_for(table, env_id)  # its own entry, else its family's default (train/hyperparams.py)
    if key is None:
        raise TrainError(f"{path} has no entry for {env_id!r}; entries: {', '.join(table)}")
    hp = dict(table[key])
    for item in overrides or []:
        if "=" not in item:
            raise TrainError(f"--hp expects KEY=YAML_VALUE; got {item!r}")
        key, value = item.split("=", 1)
        hp[key.strip()] = yaml.safe_load(value)
    init = cls.__init__  # type: ignore[misc]  # the class's own constructor
    valid = [p for p in inspect.signature(init).parameters if p not in ("self", "env", "policy")]
    unknown = sorted(set(hp) - set(valid) - set(SPECIAL_KEYS))
    if unknown:
        raise TrainError(
            f"{path} [{env_id}]: {cls.__name__} takes no argument(s) {unknown}"
            f"{did_you_mean(unknown, [*valid, *SPECIAL_KEYS])}; valid: {valid} (+ {list(SPECIAL_KEYS)})"
        )
    teacher = hp.get("teacher") or {}
    bad = sorted(set(teacher) - set(TEACHER_DEFAULTS))
    if bad:
        raise TrainError(
            f"{path} [{env_id}]: unknown teacher option(s) {bad}{did_you_mean(bad, TEACHER_DEFAULTS)}; "
            f"valid: {sorted(TEACHER_DEFAULTS)}"
        )
    if algo == "ppo" and "replay_buffer_class" in hp:
        raise TrainError("ppo takes no replay buffer")
    return hp


def teacher_gates(env_id: str, gates: Any) -> dict[str, float]:
    """The teacher's ``gates`` option checked against the scripted policy of ``env_id`` (a TrainError
    names the valid gates)."""
    from gantry_env.envs.tasks import task_class
    from gantry_env.policies.scripted import check_gates
    from gantry_env.registration import ENV_SPECS

    if not isinstance(gates, Mapping):
        raise TrainError(f"teacher option gates must be a mapping of gate name to value; got {gates!r}")
    policy = task_class(ENV_SPECS[env_id][0]["task"]).scripted_policy
    try:
        return check_gates(policy, gates)
    except GantryError as e:
        raise TrainError(f"teacher option gates: {e}") from None


def teacher_options(
    env_id: str, yaml_teacher: Mapping[str, Any] | None, teacher_opt: list[str] | None
) -> dict[str, Any]:
    """The teacher's options of a run: ``TEACHER_DEFAULTS``, then the YAML entry's ``teacher:``, then each
    ``--teacher-opt KEY=VALUE`` (a YAML value); the gates checked (:func:`teacher_gates`)."""
    cfg = {**TEACHER_DEFAULTS, **(yaml_teacher or {})}
    for item in teacher_opt or []:
        if "=" not in item:
            raise TrainError(f"--teacher-opt expects KEY=VALUE; got {item!r}")
        key, value = item.split("=", 1)
        if key not in TEACHER_DEFAULTS:
            raise TrainError(
                f"unknown --teacher-opt {key!r}{did_you_mean([key], TEACHER_DEFAULTS)}; "
                f"valid: {sorted(TEACHER_DEFAULTS)}"
            )
        cfg[key] = yaml.safe_load(value)
    cfg["gates"] = teacher_gates(env_id, cfg["gates"])
    return cfg


# --- evaluation ---------------------------------------------------------------------------------
def evaluate(model: Any, env_id: str, env_kwargs: dict[str, Any], n_episodes: int, seed0: int) -> dict[str, float]:
    """Success rate etc. of a policy (``predict``) on seeds seed0..seed0+n-1 (deterministic actions)."""
    from gantry_env.evaluation import evaluate_policy

    kw = dict(env_kwargs)
    ct = kw.pop("control_type", "ee")
    r = evaluate_policy(
        env_id, model, episodes=n_episodes, seed=seed0, control_type=ct, env_kwargs=kw, keep_episodes=False
    )
    return flat_result(r)


def flat_result(r: Any) -> dict[str, float]:
    """The headline numbers of an ``EvalResult`` as a flat dict (NaN where undefined)."""

    def num(x: Any) -> float:
        return float("nan") if x is None else float(x)

    return {
        "success_rate": float(r.success_rate),
        "success_rate_ci95_low": float(r.success_rate_ci95[0]),
        "success_rate_ci95_high": float(r.success_rate_ci95[1]),
        "success_any_rate": float(r.success_any_rate),
        "steps_to_success": num(r.steps_to_success.get("median")),
        "final_distance": num(r.final_distance.get("mean")),
        "path_length": num(r.tcp_path_length.get("mean")),
        "action_change": float(r.action_smoothness),
        "n_episodes": float(r.episodes),
    }


# --- callbacks ----------------------------------------------------------------------------------
def make_callbacks(run: Run) -> list[Any]:
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

    class SuccessEval(BaseCallback):
        """Every ``eval_freq`` env steps: success rate on validation seeds, to TensorBoard and curve.json."""

        def __init__(self) -> None:
            super().__init__()
            self.last = run.state.get("last_eval_step", 0)

        def _on_step(self) -> bool:
            if self.num_timesteps - self.last >= run.args.eval_freq:
                self.last = self.num_timesteps
                run.log_eval(self.model, phase="rl")
            return True

    class AtomicCheckpoint(CheckpointCallback):
        """CheckpointCallback writing model + replay buffer under new names, then state.json, then
        deleting the previous pair: an interrupted run always leaves a consistent, loadable checkpoint."""

        def _on_step(self) -> bool:
            if self.n_calls % self.save_freq == 0:
                run.checkpoint(self.model, phase="rl")
            return True

    class WallBudget(BaseCallback):
        """``--max-minutes``: ends the RL phase once the run's wall clock (all sessions of it) passes the budget."""

        def _on_step(self) -> bool:
            if run.wall() >= 60.0 * run.args.max_minutes:
                run.state["stopped_by"] = "max_minutes"
                return False
            return True

    class CurriculumStep(BaseCallback):
        """Feeds each training episode's success to the curriculum and moves the training env to its next stage."""

        def _on_step(self) -> bool:
            cur = run.curriculum
            assert cur is not None
            for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
                if done and cur.record(float(info.get("is_success", 0.0))):
                    cur.apply(self.training_env)
                    print(f"[curriculum] stage {cur.stage} at {self.num_timesteps} env steps", flush=True)
            return True

    every = max(1, run.args.checkpoint_freq // max(1, run.n_envs))
    checkpoint = AtomicCheckpoint(save_freq=every, save_path=str(run.ckpt_dir), save_replay_buffer=True)
    extra = [WallBudget()] if run.args.max_minutes is not None else []
    if run.curriculum is not None:
        extra.append(CurriculumStep())
    return [SuccessEval(), checkpoint, *extra]


# --- the run ------------------------------------------------------------------------------------
#: called after every validation evaluation with (the curve row, the run); ``train.sweep`` reports to Ray Tune
EvalHook = Callable[[dict[str, Any], "Run"], None]


def teacher_mode(teacher: str) -> tuple[str, str | None]:
    """``--teacher`` as (mode, dataset id): ``"dataset:NAME"`` -> ("dataset", NAME), else (teacher, None)."""
    if teacher.startswith(DATASET_PREFIX):
        name = teacher[len(DATASET_PREFIX) :]
        if not name:
            raise TrainError(
                f"--teacher {DATASET_PREFIX}NAME needs a dataset name, e.g. {DATASET_PREFIX}gantry/reach-v0"
            )
        return "dataset", name
    if teacher not in TEACHER_MODES:
        valid = ", ".join((*TEACHER_MODES, DATASET_PREFIX + "NAME"))
        raise TrainError(f"unknown --teacher {teacher!r}{did_you_mean([teacher], TEACHER_MODES)}; valid: {valid}")
    return teacher, None


class Run:
    def __init__(self, args: argparse.Namespace, argv: list[str], on_eval: EvalHook | None = None) -> None:
        self.args = args
        self.argv = argv
        self.on_eval = on_eval
        self.cls = algo_class(args.algo)
        self.hp = load_hyperparams(args.algo, args.env, args.hp, Path(args.hyperparams) if args.hyperparams else None)
        self.mode, self.dataset_id = teacher_mode(args.teacher)
        self.clones = self.mode in CLONING_MODES
        #: the teacher's transitions go into the replay buffer: off-policy RL follows the teacher's phase
        self.fills_replay_buffer = (
            args.algo in ("sac", "tqc") and self.mode != "none" and not (self.clones and args.no_finetune)
        )
        if args.teacher == "demos" and args.algo == "ppo":
            raise TrainError(
                "--teacher demos pre-fills a replay buffer: use sac or tqc (or --teacher bc/dagger with ppo)"
            )
        if args.timesteps <= 0:
            raise TrainError(f"--timesteps must be positive; got {args.timesteps}")
        if args.max_minutes is not None and not args.max_minutes > 0:
            raise TrainError(f"--max-minutes must be a positive number of minutes; got {args.max_minutes}")
        for flag in ("eval_freq", "eval_episodes", "test_episodes", "checkpoint_freq"):
            if getattr(args, flag) <= 0:  # 0 would evaluate (or checkpoint) after every env step
                raise TrainError(f"--{flag.replace('_', '-')} must be a positive integer; got {getattr(args, flag)}")
        self.env_kwargs = dict(self.hp.pop("env_kwargs", None) or {})
        if args.control_type:
            self.env_kwargs["control_type"] = args.control_type
        self.env_kwargs.setdefault("control_type", "ee")
        self.teacher_cfg = teacher_options(args.env, self.hp.pop("teacher", None), args.teacher_opt)
        warmup = self.teacher_cfg["critic_warmup_rollouts"]
        if isinstance(warmup, bool) or not isinstance(warmup, int) or warmup < 0:
            raise TrainError(f"teacher option critic_warmup_rollouts must be a non-negative integer; got {warmup!r}")
        if warmup and args.algo != "ppo":
            raise TrainError(f"teacher option critic_warmup_rollouts is for ppo (its critic); got --algo {args.algo}")
        self.curriculum_cfg = self.hp.pop("curriculum", None)
        self.curriculum = None
        self.policy_name = self.hp.pop("policy", "MultiInputPolicy")
        hp_n_envs = int(self.hp.pop("n_envs", 1))
        self.n_envs = hp_n_envs if args.n_envs is None else args.n_envs
        if self.n_envs < 1:
            raise TrainError(f"--n-envs must be a positive integer; got {self.n_envs}")
        if self.fills_replay_buffer and self.n_envs > 1:
            raise TrainError(
                f"--teacher {args.teacher} with {args.algo} puts the teacher's transitions into the replay buffer "
                f"one env at a time, which needs --n-envs 1 (got {self.n_envs}); with bc/dagger, --no-finetune "
                "keeps no replay buffer"
            )
        if args.env_threads is not None:
            self.env_threads = args.env_threads
        else:  # worker processes already use the cores: one physics thread each
            self.env_threads = 1 if args.env_workers else min(self.n_envs, os.cpu_count() or 1)
        if self.env_threads < 1:
            raise TrainError(f"--env-threads must be a positive integer; got {self.env_threads}")
        self.env_workers = args.env_workers
        if self.env_workers < 0:
            raise TrainError(f"--env-workers must be 0 (the worlds in this process) or more; got {self.env_workers}")
        self.out = Path(args.out)
        self.ckpt_dir = Path(args.checkpoint_dir) if args.checkpoint_dir else self.out / "checkpoints"
        self.state_path = self.ckpt_dir / "state.json"
        if self.state_path.exists() and not args.resume:
            raise TrainError(f"{self.out} already has a checkpoint: use --resume, or another --out")
        if args.resume and not self.state_path.exists():
            raise TrainError(f"--resume: no checkpoint in {self.ckpt_dir}")
        self.state: dict[str, Any] = json.loads(self.state_path.read_text()) if args.resume else {}
        self.curve: list[dict[str, Any]] = []
        if args.resume and (self.out / "curve.json").exists():
            self.curve = json.loads((self.out / "curve.json").read_text())
        self.t0 = time.time() - float(self.state.get("wall_s", 0.0))
        #: (validation success, policy state_dict, env steps) of the best teacher-phase policy so far; a resumed
        #: run starts from the checkpoint's best (its weights, in best_model.zip, are read when needed)
        self.best: tuple[float, Any, int] = (-1.0, None, 0)
        if args.resume and self.state.get("best"):
            self.best = (float(self.state["best"]["success_rate"]), None, int(self.state["best"]["env_steps"]))
        #: the validation row of the weights that end up in policy.zip (see :meth:`finish`)
        self.final_validation: dict[str, Any] | None = None
        #: what --teacher dataset:NAME read (id, episodes, steps)
        self.dataset_info: dict[str, Any] | None = None
        if self.dataset_id is not None:
            from train.collect import check_dataset

            self.dataset_info = check_dataset(
                self.dataset_id, args.env, self.env_kwargs["control_type"], data_dir=args.data_dir
            )

    # environments
    def make_env(self) -> Any:
        """The training env: ``n_envs`` worlds of the native vector env (``gantry_env.sb3``) in SB3's
        ``VecMonitor``, world i seeded ``seed + i`` (what SB3's ``make_vec_env`` gives, in one process)."""
        from stable_baselines3.common.vec_env import VecMonitor

        from gantry_env.sb3 import GantrySB3VecEnv

        venv = VecMonitor(
            GantrySB3VecEnv(
                self.args.env,
                num_envs=self.n_envs,
                num_threads=self.env_threads,
                num_workers=self.env_workers,
                **self.env_kwargs,
            )
        )
        venv.seed(self.args.seed)
        return venv

    def build_model(self, env: Any) -> Any:
        kwargs = dict(self.hp)
        if "replay_buffer_class" in kwargs:
            name = kwargs["replay_buffer_class"]
            if name != "HerReplayBuffer":
                raise TrainError(f"replay_buffer_class must be HerReplayBuffer (or absent); got {name!r}")
            from stable_baselines3 import HerReplayBuffer

            kwargs["replay_buffer_class"] = HerReplayBuffer
        pk = kwargs.get("policy_kwargs") or {}
        if isinstance(pk.get("features_extractor_class"), str):  # a name of train.features.EXTRACTORS
            from train.features import EXTRACTORS, extractor_kwargs

            name = pk["features_extractor_class"]
            try:
                layout = env.get_attr("obs_layout", [0])[0]  # the training env's own worlds (VecMonitor forwards)
                fkw = extractor_kwargs(name, layout) | dict(pk.get("features_extractor_kwargs") or {})
            except ValueError as e:
                raise TrainError(f"{self.args.env}: {e}") from e
            kwargs["policy_kwargs"] = {**pk, "features_extractor_class": EXTRACTORS[name],
                                       "features_extractor_kwargs": fkw}  # fmt: skip
        try:
            return self.cls(self.policy_name, env, seed=self.args.seed, verbose=0, device="cpu", **kwargs)
        except (TypeError, ValueError, AssertionError) as e:
            raise TrainError(f"{self.cls.__name__}({self.args.env}): {e}") from e

    # logging
    def wall(self) -> float:
        return time.time() - self.t0

    def log_eval(
        self, model: Any, phase: str, steps: int | None = None, extra: dict[str, Any] | None = None
    ) -> dict[str, Any]:
        steps = int(model.num_timesteps if steps is None else steps)
        res = evaluate(model, self.args.env, self.env_kwargs, self.args.eval_episodes, VALIDATION_SEED0)
        row = {"env_steps": steps, "wall_s": round(self.wall(), 1), "phase": phase, **res, **(extra or {})}
        if self.curriculum is not None:
            row["curriculum_stage"] = self.curriculum.stage
        self.curve.append(row)
        write_json_atomic(self.out / "curve.json", self.curve)
        self.state["last_eval_step"] = steps
        if phase != "rl" and res["success_rate"] >= self.best[0]:  # teacher phase: keep the best on validation
            import copy

            self.best = (res["success_rate"], copy.deepcopy(model.policy.state_dict()), steps)
            with atomic_path(self.ckpt_dir / "best_model.zip") as tmp:
                model.save(tmp)
            self.state["best"] = {"success_rate": res["success_rate"], "env_steps": steps, "phase": phase}
        model.logger.record("eval/success_rate", res["success_rate"])  # the logger is set in run()
        model.logger.record("eval/final_distance", res["final_distance"])
        model.logger.record("time/env_steps_total", steps)
        model.logger.dump(steps)
        print(
            f"[eval] {phase} steps={steps} wall={row['wall_s']:.0f}s success={res['success_rate']:.2f} "
            f"dist={res['final_distance']:.3f} {extra or ''}",
            flush=True,
        )
        self.final_validation = row
        if self.on_eval is not None:
            self.on_eval(row, self)
        return row

    def checkpoint(self, model: Any, phase: str, data_path: str | None = None, **state: Any) -> None:
        """Atomic: new files under new names, then state.json, then remove the old ones (gantry_env.fileio)."""
        steps = int(model.num_timesteps)
        old = dict(self.state)
        name = f"model_{steps}_{phase}.zip"
        with atomic_path(self.ckpt_dir / name) as tmp:
            model.save(tmp)
        rb_name = None
        if hasattr(model, "replay_buffer") and model.replay_buffer is not None and phase == "rl":
            rb_name = f"replay_buffer_{steps}.pkl"
            with atomic_path(self.ckpt_dir / rb_name) as tmp:
                model.save_replay_buffer(tmp)
        self.state.update(
            {
                "env_id": self.args.env,  # what train.compare plots a run still going under
                "model": name,
                "replay_buffer": rb_name,
                "phase": phase,
                "num_timesteps": steps,
                "wall_s": self.wall(),
                **({"curriculum_stage": self.curriculum.stage} if self.curriculum is not None else {}),
                **state,
            }
        )
        if data_path is not None:
            self.state["teacher_data"] = data_path
        write_json_atomic(self.state_path, self.state)
        for key in ("model", "replay_buffer"):
            if old.get(key) and old[key] != self.state.get(key):
                (self.ckpt_dir / old[key]).unlink(missing_ok=True)

    # phases
    def teacher_phase(self, model: Any, env_id: str) -> Any:
        """Demonstrations, BC and DAgger per --teacher; returns the aggregated Transitions."""
        import gymnasium as gym

        from train import teacher as T

        cfg = self.teacher_cfg
        mode = self.mode
        if mode == "dataset":
            return self.dataset_phase(model)
        budget = self.args.timesteps
        # the steps' infos go into the replay buffer with the transitions if off-policy RL follows
        keep = self.fills_replay_buffer
        # the teacher's rollouts on the native vector env, --n-envs worlds (one world: one env's episodes)
        env = gym.make_vec(env_id, num_envs=self.n_envs, vectorization_mode="vector_entry_point",
                           num_threads=self.env_threads, **self.env_kwargs)  # fmt: skip
        data_file = str(self.ckpt_dir / "teacher_data.npz")
        state = self.state
        it0 = 0
        if state.get("phase") == "teacher" and state.get("teacher_data") and Path(state["teacher_data"]).exists():
            data = T.Transitions.load(state["teacher_data"])
            it0 = int(state.get("dagger_iteration", -1)) + 1
            print(f"[teacher] resumed: {data.n_steps} steps of data, DAgger iteration {it0}", flush=True)
        else:
            data = T.rollout(
                env,
                cfg["demo_episodes"],
                hold_steps=cfg["hold_steps"],
                gates=cfg["gates"],
                max_steps=budget,
                seed=self.args.seed + 1_000_000,
                keep_infos=keep,
            )
            model.num_timesteps = data.n_steps
            print(
                f"[teacher] {len(data.successes)} demonstrations, {data.n_steps} env steps, "
                f"teacher success {np.mean(data.successes):.2f}",
                flush=True,
            )
            if mode in ("bc", "dagger"):
                loss, _ = T.bc_train(
                    model, data, cfg["bc_updates"], cfg["bc_batch_size"], cfg["bc_learning_rate"], self.args.seed
                )
                self.log_eval(model, "bc", extra={"bc_loss": round(loss, 5), "data_steps": data.n_steps})
            if mode == "dagger":
                data.save(data_file)
                self.checkpoint(model, "teacher", data_path=data_file, dagger_iteration=-1)
        if mode == "dagger":
            opt = None
            rng = np.random.default_rng(self.args.seed + 7)
            for it in range(it0, int(cfg["dagger_iterations"])):
                left = budget - int(model.num_timesteps)
                if left <= 0:
                    break
                beta = float(cfg["dagger_beta0"]) * float(cfg["dagger_beta_decay"]) ** it
                new = T.rollout(
                    env,
                    cfg["dagger_episodes"],
                    student=model,
                    beta=beta,
                    hold_steps=cfg["hold_steps"],
                    gates=cfg["gates"],
                    max_steps=left,
                    rng=rng,
                    seed=self.args.seed + 2_000_000 + 10_000 * it,
                    keep_infos=keep,
                )
                data = data.extend(new)
                model.num_timesteps = int(model.num_timesteps) + new.n_steps
                loss, opt = T.bc_train(
                    model,
                    data,
                    cfg["dagger_updates"],
                    cfg["bc_batch_size"],
                    cfg["bc_learning_rate"],
                    self.args.seed + it,
                    opt,
                )
                self.log_eval(
                    model,
                    f"dagger{it}",
                    extra={
                        "beta": beta,
                        "rollout_success": float(np.mean(new.successes)) if new.successes else 0.0,
                        "bc_loss": round(loss, 5),
                        "data_steps": data.n_steps,
                    },
                )
                data.save(data_file)
                self.checkpoint(model, "teacher", data_path=data_file, dagger_iteration=it)
        if mode in ("bc", "dagger"):
            self.final_fit(model, data)
        env.close()
        return data

    def final_fit(self, model: Any, data: Any) -> None:
        """``final_updates`` BC updates on everything gathered (no env steps): fresh Adam, LR decayed to a tenth."""
        from train import teacher as T

        cfg = self.teacher_cfg
        if int(cfg["final_updates"]) <= 0:
            return
        loss, _ = T.bc_train(
            model,
            data,
            int(cfg["final_updates"]),
            int(cfg["final_batch_size"]),
            cfg["bc_learning_rate"],
            self.args.seed + 99,
        )
        self.log_eval(model, "final_fit", extra={"bc_loss": round(loss, 5), "data_steps": data.n_steps})

    def dataset_phase(self, model: Any) -> Any:
        """--teacher dataset:NAME: behaviour cloning on the dataset's (observation, action) pairs (no env steps)."""
        from train import teacher as T
        from train.collect import load_transitions

        assert self.dataset_id is not None
        cfg = self.teacher_cfg
        data, self.dataset_info = load_transitions(
            self.dataset_id, data_dir=self.args.data_dir, keep_infos=self.fills_replay_buffer
        )
        print(
            f"[teacher] dataset {self.dataset_id}: {self.dataset_info['episodes']} episodes, {data.n_steps} steps",
            flush=True,
        )
        loss, _ = T.bc_train(
            model, data, cfg["bc_updates"], cfg["bc_batch_size"], cfg["bc_learning_rate"], self.args.seed
        )
        self.log_eval(model, "bc", extra={"bc_loss": round(loss, 5), "data_steps": data.n_steps})
        self.final_fit(model, data)
        return data

    def restore_best(self, model: Any) -> None:
        """After BC/DAgger: the iterate with the best validation success (DAgger's usual choice).

        The step count stays at what was spent: every rollout counts against the budget."""
        if self.best[1] is None and self.state.get("best") and (self.ckpt_dir / "best_model.zip").exists():
            saved, _ = load_sb3_model(self.ckpt_dir / "best_model.zip", self.args.algo)
            self.best = (self.state["best"]["success_rate"], saved.policy.state_dict(), self.state["best"]["env_steps"])
        if self.best[1] is not None:
            model.policy.load_state_dict(self.best[1])
            best_rows = [r for r in self.curve if r["phase"] != "rl" and r["env_steps"] == self.best[2]]
            best_rows = [r for r in best_rows if r["success_rate"] == self.best[0]]
            self.final_validation = best_rows[-1] if best_rows else {"success_rate": self.best[0], **self.state["best"]}
            print(
                f"[teacher] using the best iterate: validation success {self.best[0]:.2f} at {self.best[2]} env steps",
                flush=True,
            )

    def run(self) -> dict[str, Any]:
        import torch as th
        from stable_baselines3.common.logger import configure

        th.set_num_threads(self.args.threads)
        self.out.mkdir(parents=True, exist_ok=True)
        self.ckpt_dir.mkdir(parents=True, exist_ok=True)
        env = self.make_env()
        if self.curriculum_cfg is not None:
            from train.curriculum import Curriculum, CurriculumError

            try:
                self.curriculum = Curriculum(self.curriculum_cfg, int(self.state.get("curriculum_stage", 0)))
                self.curriculum.check(env)
            except CurriculumError as e:
                raise TrainError(f"{self.args.env}: {e}") from None
        off_policy = self.args.algo in ("sac", "tqc")
        if self.args.resume:
            model, _ = load_sb3_model(self.ckpt_dir / self.state["model"], self.args.algo, env=env)
            if off_policy and self.state.get("replay_buffer"):
                model.load_replay_buffer(self.ckpt_dir / self.state["replay_buffer"])
            print(
                f"[resume] {self.state['model']} at {model.num_timesteps} env steps (phase {self.state['phase']})",
                flush=True,
            )
        else:
            model = self.build_model(env)
        model.set_logger(configure(str(self.out / "tb"), ["csv", "tensorboard"]))
        teacher_data = None
        if self.mode != "none" and self.state.get("phase") != "rl" and not self.state.get("teacher_done"):
            teacher_data = self.teacher_phase(model, self.args.env)
            self.state["teacher_done"] = True
            if self.clones:
                self.restore_best(model)
            self.state["teacher_steps"] = int(model.num_timesteps)
            if self.clones and not self.args.no_finetune:
                from train.teacher import set_exploration_std

                set_exploration_std(model, float(self.teacher_cfg["finetune_log_std"]))
                warmup = self.teacher_cfg["critic_warmup_rollouts"]  # checked at start-up: ppo only
                if warmup > 0:
                    from train.teacher import warm_up_critic

                    losses = warm_up_critic(model, warmup)
                    fits = ", ".join(f"{a:.3g}->{b:.3g}" for a, b in losses)
                    print(f"[teacher] critic warm-up: {len(losses)} rollouts, value loss {fits}", flush=True)
                    self.state["critic_warmup_steps"] = int(model.num_timesteps) - self.state["teacher_steps"]
            if self.fills_replay_buffer and teacher_data is not None:
                from train.teacher import add_to_replay_buffer

                add_to_replay_buffer(model, teacher_data)
            self.checkpoint(model, "rl" if off_policy else "teacher", teacher_done=True)
        remaining = self.args.timesteps - int(model.num_timesteps)
        freq = getattr(model, "train_freq", None)
        if off_policy and freq is not None and getattr(freq.unit, "value", "") == "step" and freq.frequency > 1:
            remaining -= remaining % freq.frequency  # SB3 collects train_freq steps at a time: stay within budget
        if remaining > 0 and not (self.clones and self.args.no_finetune):
            if not self.curve:
                self.log_eval(model, "init")
            self.state.pop("stopped_by", None)  # this session's budgets decide
            announce_rollout_budget(model, remaining)  # PPO: whole rollouts (train/hyperparams.py)
            model.learn(
                total_timesteps=remaining,
                callback=make_callbacks(self),
                reset_num_timesteps=False,
                progress_bar=self.args.progress,
                tb_log_name="rl",
            )
            self.checkpoint(model, "rl")
            if self.curve[-1]["env_steps"] != int(model.num_timesteps):  # the policy that is saved, validated
                self.log_eval(model, "final")
        final = self.finish(model)
        env.close()
        return final

    def finish(self, model: Any) -> dict[str, Any]:
        """policy.zip (no replay buffer) + policy.json with the command and a held-out evaluation."""
        path = self.out / "policy.zip"
        # saved with a plain DictReplayBuffer class so that ALGO.load(path) works without an env
        # (HER needs one at load time); the checkpoints keep HER for --resume
        rb_cls, rb_kw = getattr(model, "replay_buffer_class", None), getattr(model, "replay_buffer_kwargs", None)
        if rb_cls is not None:
            from stable_baselines3.common.buffers import DictReplayBuffer

            model.replay_buffer_class, model.replay_buffer_kwargs = DictReplayBuffer, {}
        try:
            with atomic_path(path) as tmp:
                model.save(tmp)
        finally:
            if rb_cls is not None:
                model.replay_buffer_class, model.replay_buffer_kwargs = rb_cls, rb_kw
        test = evaluate(model, self.args.env, self.env_kwargs, self.args.test_episodes, TEST_SEED0)
        last = self.curve[-1] if self.curve else {}
        meta = {
            "algo": self.args.algo,
            "env_id": self.args.env,
            "control_type": self.env_kwargs["control_type"],
            "env_kwargs": self.env_kwargs,
            "teacher": self.args.teacher,
            "teacher_options": self.teacher_cfg if self.mode != "none" else None,
            "dataset": self.dataset_info,
            "command": "python -m train.train " + " ".join(shlex.quote(a) for a in recorded_argv(self.argv)),
            "seed": self.args.seed,
            "budget_env_steps": self.args.timesteps,
            "env_steps_used": int(model.num_timesteps),
            "max_minutes": self.args.max_minutes,
            "stopped_by": self.state.get("stopped_by", "timesteps"),
            "teacher_env_steps": int(self.state.get("teacher_steps", 0)),
            "wall_s": round(self.wall(), 1),
            "hyperparams": {k: (v if not isinstance(v, type) else v.__name__) for k, v in self.hp.items()},
            "evaluation": {"seeds": [TEST_SEED0, TEST_SEED0 + self.args.test_episodes - 1], **test},
            "last_validation": last,
            "final_validation": self.final_validation or last,
            "versions": software_versions(),
        }
        write_json_atomic(self.out / "policy.json", meta)
        print(
            f"[done] {path}: held-out success {test['success_rate']:.3f} ({self.args.test_episodes} seeds), "
            f"{meta['env_steps_used']} env steps, {meta['wall_s']:.0f} s",
            flush=True,
        )
        return meta


def build_parser() -> argparse.ArgumentParser:
    p = cli.parser("python -m train.train", __doc__)
    p.add_argument("--algo", required=True, help=f"one of {', '.join(ALGORITHMS)}")
    p.add_argument("--env", required=True, help="a gantry env id (gantry_env.ENV_IDS)")
    p.add_argument("--timesteps", type=int, required=True, help="budget: every env step, teacher's included")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--max-minutes",
        type=float,
        default=None,
        help="wall-clock budget: the RL phase stops when the run (resumed sessions included) has taken this long",
    )
    p.add_argument("--out", required=True, help="run directory, e.g. runs/NAME")
    p.add_argument("--resume", action="store_true", help="continue from --out's checkpoint")
    p.add_argument(
        "--teacher", default="none", help=f"one of {TEACHER_MODES}, or {DATASET_PREFIX}NAME (BC from a Minari dataset)"
    )
    p.add_argument(
        "--data-dir", default=None, help="Minari datasets folder for dataset:NAME (default: $MINARI_DATASETS_PATH)"
    )
    p.add_argument(
        "--teacher-opt", action="append", metavar="KEY=VALUE", help=f"teacher options {sorted(TEACHER_DEFAULTS)}"
    )
    p.add_argument("--no-finetune", action="store_true", help="bc/dagger: stop after the teacher phase (no RL)")
    p.add_argument(
        "--control-type", choices=sorted({ct for v in ROBOT_VERSIONS for ct in control_types(v)}), default=None
    )
    p.add_argument("--hp", action="append", metavar="KEY=YAML", help="override a hyperparameter")
    p.add_argument("--hyperparams", default=None, help="another YAML file instead of train/hyperparams/ALGO.yml")
    p.add_argument("--eval-freq", type=int, default=10_000, help="env steps between validation evaluations")
    p.add_argument("--eval-episodes", type=int, default=50, help="validation episodes (seeds 20000..)")
    p.add_argument("--test-episodes", type=int, default=200, help="held-out episodes at the end (seeds 10000..)")
    p.add_argument("--checkpoint-freq", type=int, default=20_000, help="env steps between checkpoints")
    p.add_argument("--checkpoint-dir", default=None, help="where the checkpoints go (default: OUT/checkpoints)")
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.add_argument(
        "--n-envs",
        type=int,
        default=None,
        help="worlds of the native vector env (default: the hyperparameters' n_envs, else 1)",
    )
    p.add_argument(
        "--env-threads",
        type=int,
        default=None,
        help="threads stepping them, in each worker process if any (default: min(n-envs, CPU cores), with "
        "--env-workers 1; results do not depend on it)",
    )
    p.add_argument(
        "--env-workers",
        type=int,
        default=0,
        help="worker processes holding the worlds, each stepping its share (0: all in this process; "
        "results do not depend on it)",
    )
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=True, help="progress bar")
    return p


#: options that say where files go on this machine, not how the policy is trained: left out of the
#: command a run records (its policy.json), which must make the same run on any machine
LOCATION_OPTIONS = ("--checkpoint-dir", "--data-dir")


def recorded_argv(argv: Sequence[str]) -> list[str]:
    """``argv`` without :data:`LOCATION_OPTIONS` (``--opt VALUE`` or ``--opt=VALUE``)."""
    out: list[str] = []
    skip = False
    for a in argv:
        if skip:
            skip = False
        elif a in LOCATION_OPTIONS:
            skip = True
        elif not a.startswith(tuple(f"{o}=" for o in LOCATION_OPTIONS)):
            out.append(a)
    return out


def parse_args(argv: list[str]) -> argparse.Namespace:
    return build_parser().parse_args(argv)


def config_to_argv(config: Mapping[str, Any]) -> list[str]:
    """The command line of a dict of options keyed by their dest (``{"algo": "sac", "hp": {"gamma": 0.9}}``).

    Values as on the command line: ``hp`` and ``teacher_opt`` a mapping (or a list of KEY=VALUE), flags a bool.
    """
    actions = {a.dest: a for a in build_parser()._actions if a.option_strings and a.dest != "help"}
    unknown = sorted(set(config) - set(actions))
    if unknown:
        raise TrainError(f"unknown train option(s) {unknown}; valid: {sorted(actions)}")
    argv: list[str] = []
    for dest, value in config.items():
        action, flag = actions[dest], actions[dest].option_strings[0]
        if value is None:
            continue
        if isinstance(action, argparse.BooleanOptionalAction):
            argv.append(flag if value else "--no-" + flag[2:])
        elif action.nargs == 0:  # store_true
            if not isinstance(value, bool):
                raise TrainError(f"train option {dest!r} is a flag (true/false); got {value!r}")
            argv += [flag] if value else []
        elif isinstance(action, argparse._AppendAction):
            items = value.items() if isinstance(value, Mapping) else None
            pairs = [f"{k}={_yaml_flow(v)}" for k, v in items] if items is not None else [str(v) for v in value]
            for pair in pairs:
                argv += [flag, pair]
        else:
            argv += [flag, str(value)]
    return argv


def _yaml_flow(value: Any) -> str:
    """``value`` as one line of YAML (what --hp KEY=YAML reads back as the same value)."""
    return str(yaml.safe_dump(value, default_flow_style=True, width=1_000_000)).strip().removesuffix("...").strip()


def train_run(
    config: Mapping[str, Any] | argparse.Namespace | Sequence[str], on_eval: EvalHook | None = None
) -> dict[str, Any]:
    """One training run: the command-line arguments (a list), their namespace, or a dict of options by dest.

    Returns policy.json's contents. ``on_eval(row, run)`` is called after every validation evaluation.
    Bad input raises :class:`TrainError` (or a GantryError) before anything is trained.
    """
    if isinstance(config, argparse.Namespace):
        args = config
        argv = config_to_argv({k: v for k, v in vars(config).items() if v is not None})
    else:
        argv = config_to_argv(config) if isinstance(config, Mapping) else list(config)
        args = parse_args(argv)
    return Run(args, argv, on_eval=on_eval).run()


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        train_run(argv)
    except (TrainError, GantryError) as e:  # bad input, an unreadable checkpoint: one line
        print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
