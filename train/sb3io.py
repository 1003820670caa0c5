"""Stable-Baselines3 model files: the algorithms this project trains, and loading their zips.

The one table of algorithms (:data:`ALGORITHMS`) is used by training (``train.train``), evaluation
(``train.evaluate``) and the comparison (``train.compare``). A zip's algorithm is read from its
saved ``data`` (the policy class's module), so ``--algo`` is needed only where the file does not
tell. ``train.train`` writes ``<name>.json`` beside ``<name>.zip`` (:func:`read_sidecar`): the env
id, its kwargs and the control type the model was trained with.

Stable-Baselines3 and sb3-contrib are imported only when a class is asked for (:func:`algo_class`).
"""

from __future__ import annotations

import importlib
import json
import os
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from gantry_env.errors import GantryAssetError, GantryValueError

#: algorithm name -> (module, class): the algorithms train.train has hyperparameters for
ALGORITHMS: dict[str, tuple[str, str]] = {
    "ppo": ("stable_baselines3", "PPO"),
    "sac": ("stable_baselines3", "SAC"),
    "tqc": ("sb3_contrib", "TQC"),
}
#: packages whose policy classes live in ``<package>.<algorithm>.policies``
SB3_PACKAGES = ("stable_baselines3", "sb3_contrib")
#: replaced in a model's saved data when it is loaded for evaluation only (no env): a plain replay
#: buffer of one transition (a HerReplayBuffer cannot be built without an env), and constant
#: schedules (pickled lambdas do not load across Python versions)
LOAD_OVERRIDES: dict[str, Any] = {
    "replay_buffer_class": None,
    "replay_buffer_kwargs": {},
    "buffer_size": 1,
    "learning_rate": 0.0,
    "lr_schedule": lambda _: 0.0,
    "clip_range": lambda _: 0.0,
}


#: the packages whose releases a measured result depends on (the simulator's last bits, the networks)
VERSIONED_PACKAGES = ("gantry-env", "mujoco", "numpy", "gymnasium", "torch", "stable-baselines3", "sb3-contrib")


def software_versions() -> dict[str, str | None]:
    """The installed release of each of VERSIONED_PACKAGES (None: not installed) and Python's, as result files
    record them: a MuJoCo release moves learned policies' success rates by a few episodes (docs/results.md)."""
    import platform
    from importlib import metadata

    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in VERSIONED_PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def algo_class(name: str) -> type:
    """The SB3 class of algorithm ``name`` (one of :data:`ALGORITHMS`)."""
    if name not in ALGORITHMS:
        raise GantryValueError(f"unknown algorithm {name!r}; valid: {', '.join(ALGORITHMS)}")
    module, cls_name = ALGORITHMS[name]
    try:
        return getattr(importlib.import_module(module), cls_name)  # type: ignore[no-any-return]
    except (ImportError, AttributeError) as e:
        raise GantryValueError(f"algorithm {name!r} needs {module}.{cls_name}: not available ({e})") from None


def resolve_model_path(path: str | os.PathLike[str]) -> Path:
    """``path`` if it is a file, else ``path`` + ``.zip`` (SB3 style, the suffix left out)."""
    p = Path(path)
    if p.is_file():
        return p
    if p.suffix != ".zip" and p.with_name(p.name + ".zip").is_file():
        return p.with_name(p.name + ".zip")
    raise GantryAssetError(f"model file not found: {str(p)!r}")


def read_sb3_data(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``data`` JSON of an SB3 zip (as saved, nothing unpickled)."""
    p = resolve_model_path(path)
    try:
        with zipfile.ZipFile(p) as z:
            data = json.loads(z.read("data"))
    except zipfile.BadZipFile as e:
        raise GantryAssetError(f"{str(p)!r} is not a valid zip file ({e})") from None
    except KeyError:
        raise GantryAssetError(f"{str(p)!r} is not a Stable-Baselines3 model (no 'data' in the zip)") from None
    except (json.JSONDecodeError, UnicodeDecodeError, OSError) as e:
        raise GantryAssetError(f"{str(p)!r}: unreadable model 'data' ({type(e).__name__}: {e})") from None
    if not isinstance(data, dict):
        raise GantryAssetError(f"{str(p)!r}: the model's 'data' is not a JSON object")
    return data


def detect_algorithm(data: Mapping[str, Any]) -> str | None:
    """The algorithm of an SB3 ``data`` dict (lower case), None if it cannot be told.

    Off-policy algorithms keep their policies in ``<package>.<algorithm>.policies``
    (``stable_baselines3.sac.policies``, ``sb3_contrib.tqc.policies``): the name is read from there,
    whether or not it is one of :data:`ALGORITHMS`. PPO's policy is the shared
    ``stable_baselines3.common.policies.ActorCriticPolicy``: told from A2C and TRPO (same class) by
    the ``clip_range`` only PPO saves.
    """
    pc = data.get("policy_class")
    module = pc.get("__module__", "") if isinstance(pc, Mapping) else ""
    parts = module.split(".")
    if len(parts) >= 3 and parts[0] in SB3_PACKAGES and parts[1] != "common":
        return parts[1]
    if module == "stable_baselines3.common.policies" and "clip_range" in data and "cg_max_steps" not in data:
        return "ppo"
    return None


def load_sb3_model(path: str | os.PathLike[str], algo: str | None = None, env: Any = None) -> tuple[Any, str]:
    """Load an SB3 model zip on the CPU: (model, algorithm name).

    The algorithm is read from the file; ``algo`` gives it where the file does not tell, and must
    agree with the file where it does. Without ``env`` the model is loaded for acting only
    (:data:`LOAD_OVERRIDES`: no replay buffer, constant schedules); with ``env`` it is loaded as
    saved, to continue training on ``env``. Raises GantryAssetError (missing or unreadable file) or
    GantryValueError (unknown or contradicting algorithm).
    """
    p = resolve_model_path(path)
    found = detect_algorithm(read_sb3_data(p))
    if found is not None and found not in ALGORITHMS:
        raise GantryValueError(f"{str(p)!r} holds a {found.upper()} model; supported: {', '.join(ALGORITHMS)}")
    if algo is not None:
        algo = algo.lower()
        if algo not in ALGORITHMS:
            raise GantryValueError(f"unknown algorithm {algo!r}; valid: {', '.join(ALGORITHMS)}")
        if found is not None and algo != found:
            raise GantryValueError(f"{str(p)!r} holds a {found.upper()} model, not {algo.upper()}")
    elif found is not None:
        algo = found
    else:
        raise GantryValueError(
            f"cannot tell the algorithm of {str(p)!r}; give it (--algo, one of {', '.join(ALGORITHMS)})"
        )
    cls: Any = algo_class(algo)
    try:
        if env is None:
            model = cls.load(str(p), device="cpu", custom_objects=LOAD_OVERRIDES)
        else:
            model = cls.load(str(p), env=env, device="cpu")
    except Exception as e:  # corrupt tensors, pickles from another version, ...
        msg = str(e).strip().splitlines()[0] if str(e).strip() else ""
        raise GantryAssetError(f"cannot load {str(p)!r} as {cls.__name__}: {type(e).__name__}: {msg}") from None
    return model, algo


def read_sidecar(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``<name>.json`` that ``train.train`` writes beside ``<name>.zip`` ({} if there is none)."""
    side = resolve_model_path(path).with_suffix(".json")
    if not side.is_file():
        return {}
    try:
        d = json.loads(side.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError, OSError) as e:
        raise GantryAssetError(f"cannot read {str(side)!r}: {e}") from None
    if not isinstance(d, dict):
        raise GantryAssetError(f"{str(side)!r} is not a JSON object")
    return d


__all__ = [
    "ALGORITHMS",
    "LOAD_OVERRIDES",
    "algo_class",
    "detect_algorithm",
    "load_sb3_model",
    "read_sb3_data",
    "read_sidecar",
    "resolve_model_path",
]
