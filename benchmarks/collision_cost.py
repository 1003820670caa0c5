"""What collisions cost: mj_step rate of the v0 scene (``scene.xml``) next to v1's (``scene_v1.xml``).

    .venv/bin/python -m benchmarks.collision_cost            # 8 cases, 5 interleaved repeats
    .venv/bin/python -m benchmarks.collision_cost --quick    # fewer steps and repeats

Cases: {v0, v1} x {the scene alone, with the pick-and-place box (``add_box``)} x {home, random}.

- home: the robot holds the ``home`` keyframe (the box, when there, lies on the floor where the
  compiled model puts it): nothing of the robot touches anything;
- random: random servo targets as the command interface sends them in ``joints`` control (each
  control step every axis target moves by U(-1, 1) x its full-speed step, within
  ``MAX_LEAD_STEPS`` full-speed steps of the measured joint and within the targets' range; the
  gripper target a random walk too), the same action sequence for every case, reset to home every
  ``--episode`` control steps. The ctrl of each control step is recorded in one pass, then replayed
  from the same initial state (deterministic: the same trajectory), timing ``mj_step`` only.

Every case runs ``--steps`` physics steps per pass; the passes of all cases are interleaved
``--repeats`` times and, episode by episode, the fastest of the passes is kept (the least disturbed:
the same work, timed where nothing else ran). Also reported, sampled after each control step: the
mean number of contacts and the share of control steps with a contact between two robot bodies or
the robot and the frame (what v1 adds). The goal: v1's physics cost within 15 % of v0's in every
condition. Prints a Markdown table under a line naming the machine and the command; writes
``--out`` (default ``outputs/benchmarks/collision_cost.json``; the committed
``benchmarks/results/collision_cost.json`` when named) atomically.
"""

from __future__ import annotations

import argparse
import datetime as dt
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

import gantry_env  # noqa: F401  (selects the headless GL backend before anything renders)
from benchmarks import default_out
from benchmarks.machine import command_line, machine_label, table_header
from gantry_env.envs.robot import MAX_LEAD_STEPS, Q_REF_LOWER, Q_REF_UPPER
from gantry_env.envs.tasks.pick_and_place import add_box
from gantry_env.fileio import write_json_atomic
from gantry_env.model import constants as C
from gantry_env.model.assets import assets_dir

MODULE = "benchmarks.collision_cost"
COST_GOAL = 1.15  # v1 time per mj_step / v0's, at most
SCENES = {"v0": C.SCENE_XML, "v1": C.SCENE_V1_XML}
CONDITIONS = ("home", "random")


def load(version: str, box: bool) -> mujoco.MjModel:
    """The scene of ``version`` ("v0" | "v1"), with the pick-and-place box if ``box``."""
    spec = mujoco.MjSpec.from_file(str(assets_dir() / SCENES[version]))
    if box:
        add_box(spec)
    return spec.compile()


class Axes:
    """qpos addresses (8,) and actuator ids (8,) of the axes, the gripper actuator: by name."""

    def __init__(self, m: mujoco.MjModel) -> None:
        self.qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in C.JOINTS])  # (8,)
        self.act = np.array([m.actuator(n).id for n in C.ACTUATORS])  # (8,)
        self.gripper = m.actuator(C.GRIPPER_ACTUATOR).id


def random_actions(n: int, seed: int) -> np.ndarray:
    """(n, 9) actions in [-1, 1]: 8 axes and the gripper, one row per control step."""
    return np.random.default_rng(seed).uniform(-1.0, 1.0, size=(n, len(C.JOINTS) + 1))


def record_controls(m: mujoco.MjModel, actions: np.ndarray | None, n_ctrl: int, episode: int) -> list[np.ndarray]:
    """The ctrl (nu,) of each of ``n_ctrl`` control steps: held at home (actions None) or random."""
    d = mujoco.MjData(m)
    ax = Axes(m)
    home = m.key(C.KEYFRAME_HOME).id
    dq = np.asarray(C.VELOCITY_LIMIT) * C.CONTROL_DT  # (8,) [m, rad] full-speed step
    df = C.GRIPPER_VELOCITY_LIMIT * C.CONTROL_DT  # [m]
    out = []
    for k in range(n_ctrl):
        if k % episode == 0:
            mujoco.mj_resetDataKeyframe(m, d, home)
        if actions is not None:
            a = actions[k]
            q = d.qpos[ax.qpos]
            ref = np.clip(d.ctrl[ax.act] + a[:8] * dq, q - MAX_LEAD_STEPS * dq, q + MAX_LEAD_STEPS * dq)
            d.ctrl[ax.act] = np.clip(ref, Q_REF_LOWER, Q_REF_UPPER)
            d.ctrl[ax.gripper] = np.clip(d.ctrl[ax.gripper] + a[8] * df, *C.FINGER_RANGE)
        out.append(d.ctrl.copy())
        mujoco.mj_step(m, d, nstep=C.FRAME_SKIP)
    return out


def robot_contact(m: mujoco.MjModel, d: mujoco.MjData, robot: np.ndarray, frame: np.ndarray) -> bool:
    """True if a contact joins two robot bodies or a robot body and the frame ((nbody,) bool masks)."""
    for i in range(d.ncon):
        b1, b2 = m.geom_bodyid[d.contact[i].geom1], m.geom_bodyid[d.contact[i].geom2]
        if (robot[b1] and (robot[b2] or frame[b2])) or (robot[b2] and frame[b1]):
            return True
    return False


def timed_pass(m: mujoco.MjModel, controls: list[np.ndarray], episode: int) -> tuple[np.ndarray, float, float]:
    """Replay ``controls``: ((n_episodes,) seconds in mj_step per episode, mean contacts per control
    step, share of control steps with robot contacts)."""
    d = mujoco.MjData(m)
    home = m.key(C.KEYFRAME_HOME).id
    girder = m.body(C.BODY_GIRDER).id
    robot = np.array([m.body_rootid[b] == girder for b in range(m.nbody)])  # (nbody,) girder's subtree
    frame = np.array([b > 0 and m.body_weldid[b] == 0 for b in range(m.nbody)])  # (nbody,) static bodies
    seconds = np.zeros(-(-len(controls) // episode))  # (n_episodes,)
    ncon, touching = 0, 0
    for k, c in enumerate(controls):
        if k % episode == 0:
            mujoco.mj_resetDataKeyframe(m, d, home)
        d.ctrl[:] = c
        t = time.perf_counter()
        mujoco.mj_step(m, d, nstep=C.FRAME_SKIP)
        seconds[k // episode] += time.perf_counter() - t
        ncon += d.ncon
        touching += robot_contact(m, d, robot, frame)
    return seconds, ncon / len(controls), touching / len(controls)


def measure(steps: int, repeats: int, episode: int, seed: int) -> list[dict[str, Any]]:
    n_ctrl = steps // C.FRAME_SKIP
    actions = random_actions(n_ctrl, seed)
    cases: list[tuple[dict[str, Any], mujoco.MjModel, list[np.ndarray]]] = []
    for version in SCENES:
        for box in (False, True):
            m = load(version, box)
            for cond in CONDITIONS:
                controls = record_controls(m, actions if cond == "random" else None, n_ctrl, episode)
                case = {"version": version, "scene": SCENES[version], "box": box, "condition": cond}
                cases.append((case, m, controls))
    best: list[np.ndarray] = [np.full(-(-n_ctrl // episode), np.inf)] * len(cases)  # per episode
    stats: list[tuple[float, float]] = [(0.0, 0.0)] * len(cases)
    for _ in range(repeats):  # interleaved: every case once per repeat
        for i, (_, m, controls) in enumerate(cases):
            per_episode, ncon, touching = timed_pass(m, controls, episode)
            best[i] = np.minimum(best[i], per_episode)
            stats[i] = (ncon, touching)
    out = []
    for (case, _, controls), per_episode_best, (ncon, touching) in zip(cases, best, stats, strict=True):
        seconds = float(per_episode_best.sum())
        n = len(controls) * C.FRAME_SKIP
        out.append(
            {
                **case,
                "mj_steps": n,
                "us_per_step": 1e6 * seconds / n,
                "steps_per_s": n / seconds,
                "contacts_per_step": ncon,
                "robot_contact_share": touching,
            }
        )
    return out


def ratios(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """v1 cost / v0 cost for each (box, condition)."""
    by = {(r["version"], r["box"], r["condition"]): r for r in rows}
    out = []
    for box in (False, True):
        for cond in CONDITIONS:
            r = by[("v1", box, cond)]["us_per_step"] / by[("v0", box, cond)]["us_per_step"]
            out.append({"box": box, "condition": cond, "v1_over_v0": r, "within_goal": r <= COST_GOAL})
    return out


def table(rows: list[dict[str, Any]], rel: list[dict[str, Any]], header: str) -> str:
    r_by = {(x["box"], x["condition"]): x["v1_over_v0"] for x in rel}
    lines = [
        header,
        "",
        "| scene | box | condition | mj_step [µs] | steps/s | contacts | robot in contact | v1 / v0 |",
        "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        ratio = f"{r_by[(r['box'], r['condition'])]:.2f}" if r["version"] == "v1" else ""
        lines.append(
            f"| `{r['scene']}` | {'yes' if r['box'] else 'no'} | {r['condition']} | {r['us_per_step']:.2f} | "
            f"{r['steps_per_s']:,.0f} | {r['contacts_per_step']:.2f} | {100 * r['robot_contact_share']:.1f} % | "
            f"{ratio} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None, write: Callable[..., Path] = write_json_atomic) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=40_000, help="physics steps per case and pass")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--episode", type=int, default=125, help="control steps between resets to home (5 s)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="8,000 steps, 3 repeats")
    ap.add_argument(
        "--out", type=Path, default=default_out("collision_cost"), help="result file (default: %(default)s)"
    )
    args = ap.parse_args(argv)
    if args.quick:
        args.steps, args.repeats = 8_000, 3
    rows = measure(args.steps, args.repeats, args.episode, args.seed)
    rel = ratios(rows)
    result = {
        "machine": machine_label(),
        "command": command_line(MODULE, argv),
        "date": dt.date.today().isoformat(),
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "method": (
            "mj_step only; per episode the fastest of the interleaved passes; home = home keyframe held, "
            "random = joints-control-like random targets replayed from recorded ctrl"
        ),
        "goal_v1_over_v0_at_most": COST_GOAL,
        "steps": args.steps,
        "repeats": args.repeats,
        "cases": rows,
        "v1_over_v0": rel,
    }
    write(args.out, result)
    print(table(rows, rel, table_header(MODULE, argv)))
    worst = max(x["v1_over_v0"] for x in rel)
    print(f"\nworst v1 / v0: {worst:.2f} (goal <= {COST_GOAL})")
    return result


if __name__ == "__main__":
    main()
