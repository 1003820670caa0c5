"""Steps/s of gymnasium-robotics' FetchPickAndPlace-v4, next to its own physics limit.

Runs in its own venv (gymnasium-robotics 1.4 breaks on mujoco 4 and on mujoco 3.17: its
``set_joint_qpos`` asserts on the joint type); create it with ``benchmarks/setup_fetch_venv.sh``::

    .venv-fetch/bin/python benchmarks/fetch_throughput.py            # a line of text
    .venv-fetch/bin/python benchmarks/fetch_throughput.py --json     # one JSON object (throughput.py)

Imports nothing of gantry_env. The method is the one of ``benchmarks/throughput.py``: random actions
(drawn once, fixed seed) through ``gymnasium.make`` (wrappers included, resets at truncation), then
the physics limit: the same recorded states replayed with ``mujoco.mj_step(model, data, n_substeps)``
only, timed per call (so the limit sees the same contacts as the env did).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from typing import Any

import numpy as np

ENV_ID = "FetchPickAndPlace-v4"


def measure(
    env_id: str = ENV_ID, steps: int = 1500, warmup: int = 300, repeats: int = 5, seed: int = 0
) -> dict[str, Any]:
    import gymnasium
    import gymnasium_robotics
    import mujoco

    gymnasium.register_envs(gymnasium_robotics)
    env = gymnasium.make(env_id)
    u = env.unwrapped
    model, data = u.model, u.data
    n_substeps = int(u.n_substeps)
    rng = np.random.default_rng(seed)
    space = env.action_space
    actions = rng.uniform(space.low, space.high, size=(warmup + steps, *space.shape)).astype(space.dtype)
    kind = mujoco.mjtState.mjSTATE_INTEGRATION
    state_size = mujoco.mj_stateSize(model, kind)

    def run_env(record: bool) -> tuple[float, list[np.ndarray], list[np.ndarray]]:
        env.reset(seed=seed)
        pre, ctrl = [], []
        prev = np.empty(state_size)
        for a in actions[:warmup]:
            _, _, te, tr, _ = env.step(a)
            if te or tr:
                env.reset()
        mujoco.mj_getState(model, data, prev, kind)
        t0 = time.perf_counter()
        for a in actions[warmup:]:
            _, _, te, tr, _ = env.step(a)
            if record:
                pre.append(prev.copy())
                ctrl.append((data.ctrl.copy(), data.mocap_pos.copy(), data.mocap_quat.copy()))
            if te or tr:
                env.reset()
            if record:
                mujoco.mj_getState(model, data, prev, kind)
        return time.perf_counter() - t0, pre, ctrl

    _, pre_states, ctrls = run_env(record=True)

    def run_physics() -> float:
        total = 0.0
        for s, (c, mp, mq) in zip(pre_states, ctrls, strict=True):
            mujoco.mj_setState(model, data, s, kind)
            data.ctrl[:] = c  # what the env's step set before its mj_step
            data.mocap_pos[:] = mp
            data.mocap_quat[:] = mq
            t = time.perf_counter()
            mujoco.mj_step(model, data, nstep=n_substeps)
            total += time.perf_counter() - t
        return total

    env_times, phys_times = [], []
    for _ in range(repeats):  # interleaved, best of: the machine is shared
        env_times.append(run_env(record=False)[0])
        phys_times.append(run_physics())
    env_rate = steps / min(env_times)
    phys_rate = steps / min(phys_times)
    env.close()
    return {
        "env_id": env_id,
        "steps": steps,
        "warmup": warmup,
        "repeats": repeats,
        "seed": seed,
        "n_substeps": n_substeps,
        "timestep": float(model.opt.timestep),
        "steps_per_s": env_rate,
        "steps_per_s_all": [steps / t for t in env_times],
        "physics_limit_steps_per_s": phys_rate,
        "physics_limit_all": [steps / t for t in phys_times],
        "python_overhead": 1.0 - env_rate / phys_rate,
        "python_overhead_paired_median": float(
            np.median([1.0 - p / e for e, p in zip(env_times, phys_times, strict=True)])
        ),
        "versions": {
            "python": platform.python_version(),
            "mujoco": mujoco.__version__,
            "gymnasium": gymnasium.__version__,
            "gymnasium_robotics": getattr(gymnasium_robotics, "__version__", "?"),
        },
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=1500)
    p.add_argument("--warmup", type=int, default=300)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--env-id", default=ENV_ID)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    args = p.parse_args()
    r = measure(args.env_id, args.steps, args.warmup, args.repeats, args.seed)
    if args.json:
        print(json.dumps(r))
    else:
        print(
            f"{r['env_id']}: {r['steps_per_s']:,.0f} steps/s; physics limit {r['physics_limit_steps_per_s']:,.0f} "
            f"steps/s (mj_step x {r['n_substeps']}); Python overhead {100 * r['python_overhead']:.0f} % "
            f"(mujoco {r['versions']['mujoco']}, gymnasium-robotics {r['versions']['gymnasium_robotics']})"
        )


if __name__ == "__main__":
    main()
