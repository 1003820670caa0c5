"""The env-rate / physics-limit harness shared by ``throughput.py`` (gantry) and ``fetch_throughput.py``.

Imports only numpy, mujoco, gymnasium and the standard library: ``fetch_throughput.py`` runs in its
own venv (another mujoco, gymnasium-robotics) where gantry_env cannot be imported.

Method (:func:`measure_replay`):

- env rate: the env is stepped with actions drawn once from a fixed seed (:func:`draw_actions`),
  ``warmup`` steps first, then the timed steps, resetting at termination or truncation (the resets
  count);
- physics limit: the timed steps are recorded once (the MuJoCo state before each step, and what the
  step set: ``record(data)``), then replayed on the env's own model and data: ``mj_setState``
  (``mjSTATE_INTEGRATION``), then ``replay(model, data, recorded)`` sets the controls as the env's
  step did and returns the seconds spent in ``mujoco.mj_step`` only. Same contacts, same warm starts:
  the rate the env would reach with zero Python cost;
- env and physics passes are interleaved ``repeats`` times and the best of each is kept (the least
  disturbed pass); Python overhead = 1 - env rate / physics limit, also as the median over the
  interleaved (env, physics) pairs.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import gymnasium
import mujoco
import numpy as np

STATE_KIND = mujoco.mjtState.mjSTATE_INTEGRATION  # what mj_getState / mj_setState save and restore


def draw_actions(space: gymnasium.spaces.Box, n: int, seed: int) -> np.ndarray:
    """(n, *space.shape) actions uniform in the Box ``space``, from ``seed``, in the space's dtype."""
    rng = np.random.default_rng(seed)
    return rng.uniform(space.low, space.high, size=(n, *space.shape)).astype(space.dtype)


def measure_replay(
    env: gymnasium.Env,
    actions: np.ndarray,  # (warmup + steps, *action shape)
    warmup: int,
    repeats: int,
    seed: int,
    record: Callable[[mujoco.MjData], Any],
    replay: Callable[[mujoco.MjModel, mujoco.MjData, Any], float],
) -> dict[str, Any]:
    """Env rate and physics limit of ``env`` (see the module docstring); the env is not closed.

    Args:
        record: called after each timed env step with the env's ``MjData``; returns what the step set
            (copies: ctrl, mocap targets ...).
        replay: applies one recorded value to ``data`` (its state already restored to the one before
            the step) as the env's step did, runs the step's ``mj_step`` calls and returns the seconds
            spent in them [s].

    Returns:
        ``steps_per_s``, ``physics_limit_steps_per_s`` (best passes) with every pass in ``*_all``,
        ``python_overhead`` (from the best passes) and ``python_overhead_paired_median``.
    """
    u = env.unwrapped
    model, data = u.model, u.data  # type: ignore[attr-defined]
    steps = len(actions) - warmup
    prev = np.empty(mujoco.mj_stateSize(model, STATE_KIND))

    def run_env(rec: bool) -> tuple[float, list[np.ndarray], list[Any]]:
        env.reset(seed=seed)
        pre: list[np.ndarray] = []
        sets: list[Any] = []
        for a in actions[:warmup]:
            _, _, te, tr, _ = env.step(a)
            if te or tr:
                env.reset()
        mujoco.mj_getState(model, data, prev, STATE_KIND)
        t0 = time.perf_counter()
        for a in actions[warmup:]:
            _, _, te, tr, _ = env.step(a)
            if rec:
                pre.append(prev.copy())
                sets.append(record(data))
            if te or tr:
                env.reset()
            if rec:
                mujoco.mj_getState(model, data, prev, STATE_KIND)
        return time.perf_counter() - t0, pre, sets

    _, pre_states, recorded = run_env(rec=True)

    def run_physics() -> float:
        total = 0.0
        for s, r in zip(pre_states, recorded, strict=True):
            mujoco.mj_setState(model, data, s, STATE_KIND)  # includes the ctrl before the step
            total += replay(model, data, r)
        return total

    env_times, phys_times = [], []
    for _ in range(repeats):
        env_times.append(run_env(rec=False)[0])
        phys_times.append(run_physics())
    env_rate, phys_rate = steps / min(env_times), steps / min(phys_times)
    return {
        "steps_per_s": env_rate,
        "steps_per_s_all": [steps / t for t in env_times],
        "physics_limit_steps_per_s": phys_rate,
        "physics_limit_all": [steps / t for t in phys_times],
        "python_overhead": 1.0 - env_rate / phys_rate,
        # the same from each interleaved (env, physics) pair, median: robust to a disturbed pass
        "python_overhead_paired_median": float(
            np.median([1.0 - p / e for e, p in zip(env_times, phys_times, strict=True)])
        ),
    }
