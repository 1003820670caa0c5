"""Steps/s of gymnasium-robotics' FetchPickAndPlace-v4, next to its own physics limit.

Runs in its own venv (gymnasium-robotics 1.4 breaks on mujoco 4 and on mujoco 3.17: its
``set_joint_qpos`` asserts on the joint type); create it with ``benchmarks/setup_fetch_venv.sh``::

    .venv-fetch/bin/python benchmarks/fetch_throughput.py            # a line of text
    .venv-fetch/bin/python benchmarks/fetch_throughput.py --json     # one JSON object (throughput.py)

Imports nothing of gantry_env. The method is ``benchmarks/throughput.py``'s, from the same harness
(``benchmarks/replay.py``): random actions (drawn once, fixed seed) through ``gymnasium.make``
(wrappers included, resets at truncation), then the physics limit: the same recorded states, with the
ctrl and mocap targets each step set, replayed with ``mujoco.mj_step(model, data, n_substeps)`` only,
timed per call (so the limit sees the same contacts as the env did).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from typing import Any

import numpy as np

if __package__:  # python -m benchmarks.fetch_throughput
    from benchmarks import replay as replay_harness
else:  # python benchmarks/fetch_throughput.py: this folder is sys.path[0]
    import replay as replay_harness  # type: ignore[no-redef]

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
    n_substeps = int(u.n_substeps)

    def record(data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return data.ctrl.copy(), data.mocap_pos.copy(), data.mocap_quat.copy()

    def replay(model: mujoco.MjModel, data: mujoco.MjData, r: tuple[np.ndarray, np.ndarray, np.ndarray]) -> float:
        data.ctrl[:] = r[0]  # what the env's step set before its mj_step
        data.mocap_pos[:] = r[1]
        data.mocap_quat[:] = r[2]
        t = time.perf_counter()
        mujoco.mj_step(model, data, nstep=n_substeps)
        return time.perf_counter() - t

    actions = replay_harness.draw_actions(env.action_space, warmup + steps, seed)
    rates = replay_harness.measure_replay(env, actions, warmup, repeats, seed, record, replay)
    timestep = float(u.model.opt.timestep)
    env.close()
    return {
        "env_id": env_id,
        "steps": steps,
        "warmup": warmup,
        "repeats": repeats,
        "seed": seed,
        "n_substeps": n_substeps,
        "timestep": timestep,
        **rates,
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
