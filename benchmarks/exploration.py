"""What uniform random actions find: touch, grasp and lift of the box, and how much HER can learn from them.

    .venv/bin/python -m benchmarks.exploration               # the gantry ids and Fetch, a table; writes
                                                             # benchmarks/results/exploration.json
    .venv/bin/python -m benchmarks.exploration --episodes 20 --no-fetch --out /tmp/x.json   # quick

Per env, ``--episodes`` episodes of uniform random actions (seeded; the registered episode length),
counting the episodes in which, at some step:
- *touch*: a geom of the robot touches the box (MuJoCo's contacts),
- *grasp*: both fingers touch the box in the same step (the same physical test for every env),
- *lift*: the box is 2 cm above where it started,
and, over all steps, the share in which the fingers stand wider apart than the box.

*Informative relabels*: HER's ``future`` strategy relabels a transition at step t with the box's
position at a later step t' of the same episode as its goal. Such a goal teaches something about
moving the box only where the box moved between t and t' by more than the success distance (else the
relabelled goal is already met at t, whatever the actions). The share of such relabels, with 4 future
steps drawn per transition as SB3's ``HerReplayBuffer`` does, over the same random episodes.

FetchPickAndPlace-v4 (gymnasium-robotics) runs in its own venv, ``.venv-fetch``
(``benchmarks/setup_fetch_venv.sh``): this script runs itself there with ``--fetch-only`` (that
mode imports nothing of gantry_env), side by side in the same run. Without the venv, ``--no-fetch``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
FETCH_PYTHON = ROOT / ".venv-fetch" / "bin" / "python"
FETCH_ID = "FetchPickAndPlace-v4"
LIFT = 0.02  # [m] above the box's start
N_SAMPLED_GOAL = 4
SUCCESS_DISTANCE = 0.05  # [m] both tasks' threshold


def informative_share(achieved: np.ndarray, rng: np.random.Generator, threshold: float = SUCCESS_DISTANCE) -> float:
    """Share of ``future`` relabels of one episode whose goal (the box at a later step) is farther than
    ``threshold`` from the box at the transition's step. ``achieved`` (T + 1, 3): the box at every step."""
    n = len(achieved) - 1  # transitions
    t = np.repeat(np.arange(n), N_SAMPLED_GOAL)
    future = rng.integers(t + 1, n + 1)  # a later step's achieved goal (SB3: uniform over the rest)
    d = np.linalg.norm(achieved[future] - achieved[t], axis=-1)
    return float(np.mean(d > threshold))


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The episode rows of one env -> its shares."""
    n = len(rows)
    return {
        "episodes": n,
        "touch": sum(r["touch"] for r in rows) / n,
        "grasp": sum(r["grasp"] for r in rows) / n,
        "lift": sum(r["lift"] for r in rows) / n,
        "fingers_wider_than_box": float(np.mean([r["wide"] for r in rows])),
        "informative_relabels": float(np.mean([r["informative"] for r in rows])),
    }


def run_episodes(env: Any, episodes: int, seed: int, probe: Any) -> list[dict[str, Any]]:
    """Random-action episodes of ``env``; ``probe()`` -> (box position (3,), touching, both fingers
    touching, fingers wider than the box) after each reset and step."""
    rng = np.random.default_rng(seed)
    env.action_space.seed(seed)
    rows = []
    for ep in range(episodes):
        env.reset(seed=seed + ep)
        box, *_ = probe()
        start = box.copy()
        path, touch, grasp, lift, wide = [box], False, False, False, []
        done = False
        while not done:
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            done = terminated or truncated
            box, t, g, w = probe()
            path.append(box)
            touch |= t
            grasp |= g
            lift |= bool(box[2] > start[2] + LIFT)
            wide.append(w)
        rows.append(
            {
                "touch": touch,
                "grasp": grasp,
                "lift": lift,
                "wide": float(np.mean(wide)),
                "informative": informative_share(np.array(path), rng),
            }
        )
    return rows


def contact_probe(model: Any, data: Any, box_geom: int, robot: np.ndarray, left: np.ndarray, right: np.ndarray) -> Any:
    """(touching, both fingers touching) of the box from MuJoCo's contacts; ``robot``/``left``/``right``:
    bool masks over the geoms."""
    n = data.ncon
    g1, g2 = data.contact.geom1[:n], data.contact.geom2[:n]
    other = np.where(g1 == box_geom, g2, np.where(g2 == box_geom, g1, -1))
    other = other[other >= 0]
    return bool(robot[other].any()), bool(left[other].any() and right[other].any())


def subtree_geoms(model: Any, root_body: int) -> np.ndarray:
    """Bool mask over the geoms whose body lies in the subtree of ``root_body``."""
    body = np.arange(model.nbody)
    inside = np.zeros(model.nbody, dtype=bool)
    inside[root_body] = True
    for b in body[1:]:  # bodies come after their parents
        inside[b] |= inside[model.body_parentid[b]]
    return inside[model.geom_bodyid]


def gantry_cases() -> list[tuple[str, str, dict[str, Any]]]:
    """(label, id, env arguments): the registered ids, and v2 at the first stage of the pick-and-place
    curriculum of training (the box within 15 cm of the point under the gripper's home position)."""
    from train.curriculum import PRESETS

    ids = ("GantryPickAndPlace-v0", "GantryPickAndPlace-v1", "GantryPickAndPlace-v2")
    stage0 = PRESETS["pick_and_place"]["stages"][0]
    return [(eid, eid, {}) for eid in ids] + [(f"{ids[-1]}, curriculum stage 0", ids[-1], stage0)]


def measure_gantry(label: str, env_id: str, env_kwargs: dict[str, Any], episodes: int, seed: int) -> dict[str, Any]:
    import gymnasium
    import mujoco

    import gantry_env  # noqa: F401  (registers the ids)
    from gantry_env.envs.tasks.pick_and_place import H
    from gantry_env.model import constants as C

    with warnings.catch_warnings():  # gymnasium: "v0 is out of date" (measured all the same)
        warnings.simplefilter("ignore", DeprecationWarning)
        env = gymnasium.make(env_id, **env_kwargs)
    u = env.unwrapped
    m, d = u.model, u.data
    box_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, C.GEOM_OBJECT)
    robot = subtree_geoms(m, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "girder"))
    left = subtree_geoms(m, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "finger_left_link"))
    right = subtree_geoms(m, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "finger_right_link"))

    def probe() -> tuple[np.ndarray, bool, bool, bool]:
        touch, both = contact_probe(m, d, box_geom, robot, left, right)
        return u.sim.object_qpos[:3].copy(), touch, both, u.robot.gripper_opening() > 2 * H

    rows = run_episodes(env, episodes, seed, probe)
    env.close()
    return {"env": label, "env_id": env_id, "env_kwargs": env_kwargs, **summarise(rows)}


def measure_fetch(episodes: int, seed: int) -> dict[str, Any]:
    import gymnasium
    import gymnasium_robotics
    import mujoco

    gymnasium.register_envs(gymnasium_robotics)
    env = gymnasium.make(FETCH_ID)
    u = env.unwrapped
    m, d = u.model, u.data
    box_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "object0")
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or "" for b in range(m.nbody)]
    robot_bodies = np.array([n.startswith("robot0:") for n in names])
    robot = robot_bodies[m.geom_bodyid]
    left = np.array([n == "robot0:l_gripper_finger_link" for n in names])[m.geom_bodyid]
    right = np.array([n == "robot0:r_gripper_finger_link" for n in names])[m.geom_bodyid]
    width = 2 * float(m.geom_size[box_geom][1])  # the box's width across the fingers

    def probe() -> tuple[np.ndarray, bool, bool, bool]:
        touch, both = contact_probe(m, d, box_geom, robot, left, right)
        fingers = d.joint("robot0:l_gripper_finger_joint").qpos[0] + d.joint("robot0:r_gripper_finger_joint").qpos[0]
        return d.body("object0").xpos.copy(), touch, both, bool(fingers > width)

    rows = run_episodes(env, episodes, seed, probe)
    env.close()
    return {"env": FETCH_ID, "env_id": FETCH_ID, "env_kwargs": {}, **summarise(rows), "mujoco": mujoco.__version__}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.exploration", description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-fetch", action="store_true", help="skip FetchPickAndPlace (no .venv-fetch)")
    p.add_argument("--fetch-only", action="store_true", help=argparse.SUPPRESS)  # what runs in .venv-fetch
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "exploration.json"))
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error(f"--episodes must be a positive integer; got {args.episodes}")
    if args.fetch_only:
        print(json.dumps(measure_fetch(args.episodes, args.seed)))
        return 0
    from benchmarks.machine import command_line, machine_label
    from gantry_env.fileio import write_json_atomic

    rows = [measure_gantry(*case, args.episodes, args.seed) for case in gantry_cases()]
    if not args.no_fetch:
        if not FETCH_PYTHON.exists():
            p.error(f"no {FETCH_PYTHON.relative_to(ROOT)}: run benchmarks/setup_fetch_venv.sh, or pass --no-fetch")
        cmd = [str(FETCH_PYTHON), str(Path(__file__)), "--fetch-only", "--episodes", str(args.episodes),
               "--seed", str(args.seed)]  # fmt: skip
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        rows.append(json.loads(out.strip().splitlines()[-1]))
    result = {
        "machine": machine_label(),
        "command": command_line("benchmarks.exploration", argv),
        "lift_m": LIFT,
        "n_sampled_goal": N_SAMPLED_GOAL,
        "success_distance": SUCCESS_DISTANCE,
        "seed": args.seed,
        "envs": rows,
    }
    write_json_atomic(args.out, result)
    print(f"{'env':42s} touch  grasp  lift   wide   informative relabels")
    for r in rows:
        print(
            f"{r['env']:42s} {r['touch']:.3f}  {r['grasp']:.3f}  {r['lift']:.3f}  "
            f"{r['fingers_wider_than_box']:.3f}  {r['informative_relabels']:.4f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
