"""Write a Minari dataset of a policy's episodes on a gantry env (offline RL, behaviour cloning).

    python -m train.collect --env GantryReach-v0 --policy scripted --episodes 200 \\
        --dataset gantry/reach-scripted-v0 [--seed 0] [--control-type ee] [--data-dir DIR]
    python -m train.collect --env GantryPickAndPlace-v0 --policy runs/pnp_sac_dagger_hold/policy.zip \\
        --episodes 100 --dataset gantry/pnp-sac-v0

Written with Minari's own API: ``minari.DataCollector`` wraps one env made with
``gymnasium.make(ID, control_type=CT)``; episode i starts from ``reset(seed=S + i)`` and runs to the
env's end (time limit) or, with ``--hold-steps K``, K steps after its first success (the episode is
then marked truncated). Observations are the env's Dict space, actions as the policy gave them,
infos recorded (a key that the env's ``reset`` info lacks but its ``step`` info has is recorded as
NaN, or False for a flag, at the reset). The env spec is stored so that
``minari.load_dataset(NAME).recover_environment()`` rebuilds the env. ``NAME`` follows Minari's ids:
``(namespace/)name-vN``. Datasets go under ``--data-dir`` (default ``$MINARI_DATASETS_PATH``, else
``~/.minari/datasets``).

``--policy``: ``scripted`` (the env's scripted controller) or a Stable-Baselines3 zip (its
``policy.json`` beside it gives the control type; deterministic actions). Bad input (unknown env id
or control type, a missing or mismatched model, a malformed or existing dataset name): one line on
stderr, exit code 1 (2 for bad command-line syntax), nothing written.

:func:`load_transitions` reads such a dataset back as :class:`train.teacher.Transitions` for
behaviour cloning (``python -m train.train --teacher dataset:NAME``).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
import warnings
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from train import cli

PROG = "python -m train.collect"
#: what the dataset's ``requirements`` name: recover_environment() warns when it is not installed
REQUIREMENT = "gantry-env>={version}"
#: Minari's warnings about metadata this project leaves unset (author, e-mail, code link)
MINARI_NOTES = r"`(author|author_email|code_permalink|eval_env)` is set to None"


def build_parser() -> argparse.ArgumentParser:
    p = cli.parser(PROG, __doc__)
    p.add_argument("--env", required=True, help="env id (one of gantry_env.ENV_IDS)")
    p.add_argument("--policy", default="scripted", help="'scripted' (default) or the path of an SB3 model .zip")
    p.add_argument("--episodes", type=int, required=True, help="number of episodes")
    p.add_argument("--dataset", required=True, help="Minari dataset id, (namespace/)name-vN, e.g. gantry/reach-v0")
    p.add_argument("--seed", type=int, default=0, help="episode i is reset with seed S + i (default 0)")
    p.add_argument("--control-type", default=None, help="action space (default: the model's sidecar JSON, else ee)")
    p.add_argument("--hold-steps", type=int, default=None, help="end an episode K steps after its first success")
    p.add_argument("--data-dir", default=None, help="Minari datasets folder (default: $MINARI_DATASETS_PATH)")
    p.add_argument("--debug", action="store_true", help="show the traceback of an error")
    return p


# --- where Minari keeps datasets ------------------------------------------------------------------
@contextlib.contextmanager
def minari_root(data_dir: str | os.PathLike[str] | None) -> Iterator[None]:
    """Minari reads and writes under ``data_dir`` inside this block (``MINARI_DATASETS_PATH``); None: as set."""
    if data_dir is None:
        yield
        return
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(Path(data_dir).resolve())
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def dataset_dir(dataset_id: str) -> Path:
    """The folder of ``dataset_id`` as Minari places it (created by nothing here)."""
    root = os.environ.get("MINARI_DATASETS_PATH") or os.path.join(os.path.expanduser("~"), ".minari", "datasets")
    return Path(root) / dataset_id


def check_dataset_id(dataset_id: str) -> None:
    """``dataset_id`` must parse as a Minari id ``(namespace/)name-vN`` (GantryValueError otherwise)."""
    from minari.dataset.minari_dataset import parse_dataset_id

    from gantry_env.errors import GantryValueError

    try:
        parse_dataset_id(dataset_id)
    except (ValueError, TypeError):  # TypeError: no version (Minari's parser needs one)
        raise GantryValueError(
            f"--dataset {dataset_id!r} is not a Minari dataset id: (namespace/)name-vN, e.g. gantry/reach-scripted-v0"
        ) from None


def open_dataset(dataset_id: str, data_dir: str | os.PathLike[str] | None = None) -> Any:
    """``minari.load_dataset(dataset_id)`` under ``data_dir``; GantryAssetError if it is not there."""
    import minari

    from gantry_env.errors import GantryAssetError

    with minari_root(data_dir):
        if not (dataset_dir(dataset_id) / "data").is_dir():
            raise GantryAssetError(f"no Minari dataset {dataset_id!r} in {dataset_dir(dataset_id).parent}")
        return minari.load_dataset(dataset_id)


# --- reading a dataset back -----------------------------------------------------------------------
def _dataset_control_type(ds: Any) -> str:
    spec = ds.env_spec
    return str((spec.kwargs or {}).get("control_type", "ee")) if spec is not None else "?"


def check_dataset(
    dataset_id: str, env_id: str, control_type: str, data_dir: str | os.PathLike[str] | None = None
) -> dict[str, Any]:
    """The dataset must exist and come from ``env_id`` with ``control_type``; returns (id, episodes, steps)."""
    from gantry_env.errors import GantryValueError

    ds = open_dataset(dataset_id, data_dir)
    spec_id = ds.env_spec.id if ds.env_spec is not None else None
    if spec_id != env_id or _dataset_control_type(ds) != control_type:
        raise GantryValueError(
            f"dataset {dataset_id!r} was collected on {spec_id} (control_type={_dataset_control_type(ds)!r}); "
            f"this run is {env_id} (control_type={control_type!r})"
        )
    return {"id": dataset_id, "episodes": int(ds.total_episodes), "steps": int(ds.total_steps)}


def load_transitions(
    dataset_id: str, data_dir: str | os.PathLike[str] | None = None, keep_infos: bool = False
) -> tuple[Any, dict[str, Any]]:
    """Every step of a dataset as :class:`train.teacher.Transitions` (the dataset's actions as the labels).

    Returns (transitions, {"id", "episodes", "steps"}). An episode's last step is its end; its
    success is the last step's ``info["is_success"]`` where infos were recorded. ``keep_infos``: each
    step's info as ``Transitions.infos`` (the info that ``step`` returned with the transition's next
    observation: a reward that reads the info, relabelled by HER, needs it), where the dataset recorded
    infos (``train.collect`` records them all; without them ``infos`` is None).
    """
    from train.teacher import OBS_KEYS, Transitions

    ds = open_dataset(dataset_id, data_dir)
    cols: dict[str, list[Any]] = {k: [] for k in ("obs", "next", "act", "rew", "end")}
    successes: list[float] = []
    step_infos: list[dict[str, Any]] = []
    for ep in ds.iterate_episodes():
        n = len(ep.actions)  # T steps: T + 1 observations
        cols["obs"].append({k: ep.observations[k][:-1] for k in OBS_KEYS})  # (T, d)
        cols["next"].append({k: ep.observations[k][1:] for k in OBS_KEYS})  # (T, d)
        cols["act"].append(np.asarray(ep.actions, dtype=np.float32))  # (T, A)
        cols["rew"].append(np.asarray(ep.rewards, dtype=np.float64))  # (T,)
        end = np.zeros(n)
        end[-1] = 1.0
        cols["end"].append(end)
        infos = ep.infos or {}
        if "is_success" in infos:
            successes.append(float(infos["is_success"][-1]))
        if keep_infos and infos:  # (T + 1,) per key: the reset's info, then each step's; transition t's is t + 1
            step_infos.extend(_info_at(infos, t + 1) for t in range(n))
    cat = np.concatenate
    actions = cat(cols["act"])
    data = Transitions(
        obs={k: cat([o[k] for o in cols["obs"]]).astype(np.float64) for k in OBS_KEYS},
        next_obs={k: cat([o[k] for o in cols["next"]]).astype(np.float64) for k in OBS_KEYS},
        actions=actions,
        labels=actions.copy(),
        rewards=cat(cols["rew"]),
        ends=cat(cols["end"]),
        successes=successes,
        infos=step_infos if keep_infos and len(step_infos) == len(actions) else None,
    )
    return data, {"id": dataset_id, "episodes": int(ds.total_episodes), "steps": int(ds.total_steps)}


# --- collecting -----------------------------------------------------------------------------------
def _info_at(infos: Mapping[str, Any], i: int) -> dict[str, Any]:
    """Entry ``i`` of an episode's recorded infos (arrays over its steps, nested as the env's dicts)."""
    return {k: _info_at(v, i) if isinstance(v, Mapping) else v[i] for k, v in infos.items()}


def _info_defaults(env_id: str, control_type: str, env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """Every info key a step reports, with the value recorded at a reset that lacks it (NaN; False for flags)."""
    from gantry_env.evaluation import make_env

    probe = make_env(env_id, control_type, env_kwargs=env_kwargs)
    try:
        probe.reset(seed=0)
        shape = probe.action_space.shape
        assert shape is not None  # a Box
        zero = np.zeros(shape, dtype=np.float32)
        info = probe.step(zero)[4]
    finally:
        probe.close()
    return {k: (False if isinstance(v, bool | np.bool_) else math.nan) for k, v in info.items()}


def _step_callback(defaults: dict[str, Any]) -> type:
    """A Minari StepDataCallback whose infos always have every key of ``defaults`` (one structure per dataset)."""
    from minari import StepDataCallback

    class SameInfoKeys(StepDataCallback):  # type: ignore[misc]
        def __call__(self, env: Any, **kwargs: Any) -> Any:
            data = super().__call__(env, **kwargs)
            data["info"] = {**defaults, **data["info"]}
            return data

    return SameInfoKeys


def _load_policy(policy: str, env_id: str, control_type: str | None) -> tuple[Any, str, dict[str, Any], str]:
    """(act: obs -> action factory input, control type, env kwargs, algorithm name) of --policy."""
    from gantry_env.errors import GantryValueError
    from gantry_env.registration import control_types_of
    from train import sb3io

    if policy == "scripted":
        return "scripted", control_type or control_types_of(env_id)[0], {}, "scripted"
    path = sb3io.resolve_model_path(policy)  # GantryAssetError if missing
    side = sb3io.read_sidecar(path)
    side_ct = side.get("control_type")
    if side_ct is not None and control_type is not None and side_ct != control_type:
        raise GantryValueError(
            f"--control-type {control_type} contradicts {path.with_suffix('.json')} (control_type={side_ct!r})"
        )
    env_kwargs: dict[str, Any] = {}
    if side.get("env_id") == env_id:  # the env it was trained on: with its env_kwargs
        env_kwargs = {k: v for k, v in (side.get("env_kwargs") or {}).items() if k != "control_type"}
    model, algo = sb3io.load_sb3_model(path, side.get("algo"))
    return model, control_type or side_ct or control_types_of(env_id)[0], env_kwargs, f"{algo.upper()} ({path})"


def collect(
    env_id: str,
    dataset_id: str,
    episodes: int,
    policy: str = "scripted",
    seed: int = 0,
    control_type: str | None = None,
    hold_steps: int | None = None,
    data_dir: str | os.PathLike[str] | None = None,
) -> dict[str, Any]:
    """Run ``episodes`` episodes of ``policy`` on ``env_id`` and write them as the Minari dataset ``dataset_id``.

    Everything is checked before anything is written. Returns a summary (id, path, episodes, steps, success).
    """
    import minari

    import gantry_env
    from gantry_env.errors import GantryValueError
    from gantry_env.evaluation import check_control_type, check_env_id, check_model_spaces, make_env
    from gantry_env.policies import make_scripted_policy

    check_env_id(env_id)
    if episodes < 1:
        raise GantryValueError(f"--episodes must be >= 1; got {episodes}")
    if hold_steps is not None and hold_steps < 0:
        raise GantryValueError(f"--hold-steps must be >= 0; got {hold_steps}")
    check_dataset_id(dataset_id)
    model, ct, env_kwargs, algo_name = _load_policy(policy, env_id, control_type)
    check_control_type(ct, env_id)
    with minari_root(data_dir):
        if dataset_dir(dataset_id).exists():
            raise GantryValueError(
                f"Minari dataset {dataset_id!r} already exists in {dataset_dir(dataset_id).parent}: "
                "choose another name or version"
            )
        env = make_env(env_id, ct, env_kwargs=env_kwargs)
        act = make_scripted_policy(env) if isinstance(model, str) else None
        if act is None:
            check_model_spaces(model, env, str(policy))
        defaults = _info_defaults(env_id, ct, env_kwargs)
        collector = minari.DataCollector(env, step_data_callback=_step_callback(defaults), record_infos=True)
        successes: list[float] = []
        try:
            for i in range(episodes):
                obs, _ = collector.reset(seed=seed + i)
                first, t = None, -1
                while True:  # to the env's own end (TimeLimit), or --hold-steps after the first success
                    t += 1
                    action = act(obs) if act is not None else model.predict(obs, deterministic=True)[0]
                    obs, _, terminated, truncated, info = collector.step(np.asarray(action, dtype=np.float32))
                    if first is None and info.get("is_success", 0.0):
                        first = t
                    held = hold_steps is not None and first is not None and t - first >= hold_steps
                    if terminated or truncated or held:  # a held episode is cut: Minari marks it truncated
                        successes.append(float(info.get("is_success", 0.0)))
                        break
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message=MINARI_NOTES, category=UserWarning)
                ds = collector.create_dataset(
                    dataset_id=dataset_id,
                    algorithm_name=algo_name,
                    description=(
                        f"{episodes} episodes of {algo_name} on {env_id} (control_type={ct}), "
                        f"reset seeds {seed}..{seed + episodes - 1}"
                        + (f", each ended {hold_steps} steps after its first success" if hold_steps is not None else "")
                        + "; info keys missing from reset() are NaN (False for flags) at the reset"
                    ),
                    requirements=[REQUIREMENT.format(version=gantry_env.__version__)],
                )
        finally:
            collector.close()
        path = dataset_dir(dataset_id)
    return {
        "id": dataset_id,
        "path": str(path),
        "episodes": int(ds.total_episodes),
        "steps": int(ds.total_steps),
        "success_rate": float(np.mean(successes)),
    }


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return cli.run(PROG, lambda: _run(args), debug=args.debug)  # every failure one line on stderr


def _run(args: argparse.Namespace) -> int:
    r = collect(
        args.env,
        args.dataset,
        args.episodes,
        policy=args.policy,
        seed=args.seed,
        control_type=args.control_type,
        hold_steps=args.hold_steps,
        data_dir=args.data_dir,
    )
    print(
        f"wrote {r['id']} ({r['path']}): {r['episodes']} episodes, {r['steps']} steps, success {r['success_rate']:.3f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
