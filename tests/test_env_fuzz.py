"""Random-action fuzz of every env id and control type: the simulation stays sane.

Per step: finite observation and reward; joints (and fingers) inside their ranges up to a small
tolerance (MuJoCo's joint limits are soft constraints); in v1 (the arm collides with the frame,
itself, the floor and the box) no two geoms penetrate deeper than 5 mm: nothing is pushed through
anything; the box stays in the world and above the floor; v1 never reports unstable physics.
Per episode: MuJoCo issued no warning (``sim.warnings()`` is empty: no instability, no
contact-buffer overflow, no bad qacc).

The actions mix uniform noise with bursts of one saturated action held for many steps, so the gantry
reaches the ends of its travel and the arm its joint limits; episodes are reset at random lengths
and some start with the box under the gripper (so it gets squeezed, dropped and pushed).

Default suite: 300 steps per case. ``pytest -m slow tests/test_env_fuzz.py``: 100,000 steps per case of a
sparse id, 10,000 of a Dense id (the same physics as its sparse twin under the same actions: what
it adds is the dense reward, finite at every step).
"""

from __future__ import annotations

from typing import Any

import gymnasium
import mujoco
import numpy as np
import pytest
from expert_runs import DENSE_TWINS

import gantry_env
from gantry_env.envs.robot import ROBOT_OBS
from gantry_env.envs.tasks import pick_and_place, stack
from gantry_env.model import constants as C
from gantry_env.registration import control_types_of

CASES = [(env_id, ct) for env_id in gantry_env.ENV_IDS for ct in control_types_of(env_id)]
CASE_IDS = [f"{env_id}-{ct}" for env_id, ct in CASES]

JOINT_TOL = np.array([0.002, 0.002] + [0.01] * 6)  # (8,) [m, m, rad x 6] past a joint's range (v0)
# [m] ramming the box sideways at full gantry speed with the fingers closed presses a pad 2.2 mm past
# the closed stop (seen at step 66,880 of the slow ee run; limits are soft constraints)
FINGER_TOL = 0.003
# v1 (the arm collides with everything, fingers ram the floor and the frame): the bounds
JOINT_TOL_V1 = np.array([0.005, 0.005] + [0.02] * 6)  # (8,) [m, m, rad x 6]
FINGER_TOL_V1 = 0.005  # [m]
WORLD_HALF_WIDTH = 3.0  # [m] |x|, |y| of the box
FLOOR_TOL = 0.005  # [m] the box centre may sink this far below its resting height (soft contact)
PENETRATION_TOL = 0.005  # [m] v1: deepest allowed overlap of any two geoms (contact dist >= -this)


def _actions(rng: np.random.Generator, dim: int) -> Any:
    """Endless stream of actions: noise, saturated bursts, zeros, values far out of range."""
    while True:
        kind = rng.integers(4)
        n = int(rng.integers(5, 60))
        if kind == 0:
            yield from rng.uniform(-1.0, 1.0, size=(n, dim))
        elif kind == 1:
            a = rng.choice([-1.0, 1.0], size=dim)
            yield from np.repeat(a[None], n, axis=0)
        elif kind == 2:
            a = rng.uniform(-1.0, 1.0, size=dim) * rng.uniform(0.0, 1.0, size=dim) ** 3
            yield from np.repeat(a[None], n, axis=0)
        else:
            yield from rng.uniform(-20.0, 20.0, size=(min(n, 10), dim))  # clipped by the env


def _reset(env: gymnasium.Env, rng: np.random.Generator) -> None:
    u = env.unwrapped
    options = None
    if u.sim.has_object and not u.task.name.startswith("rack") and rng.uniform() < 0.5:  # the rack: its own scenes
        # the box right under the home tcp, or anywhere: grasps, squeezes and drops happen
        home_tcp = ROBOT_OBS.get(env.reset(seed=0)[0]["observation"], "tcp_pos")
        xy = home_tcp[:2] if rng.uniform() < 0.5 else rng.uniform(pick_and_place.FLOOR_LOW, pick_and_place.FLOOR_HIGH)
        xy = np.clip(xy, pick_and_place.FLOOR_LOW, pick_and_place.FLOOR_HIGH)
        options = {"object": np.array([*xy, C.OBJECT_HALF_SIZE])}
        if u.task.name == "stack":  # box 0 there, the others in a row beside it
            row = np.array([0.0, stack.MIN_BOX_SEPARATION + 0.01])  # [m] from one box to the next
            n = u.task.n
            xy = np.clip(xy, pick_and_place.FLOOR_LOW, pick_and_place.FLOOR_HIGH - (n - 1) * row)
            options = {"objects": np.array([[*(xy + k * row), C.OBJECT_HALF_SIZE] for k in range(n)])}
    env.reset(seed=int(rng.integers(2**31)), options=options)


def fuzz(env_id: str, control_type: str, n_steps: int, seed: int) -> dict[str, float]:
    env = gymnasium.make(env_id, control_type=control_type).unwrapped  # no TimeLimit: we reset ourselves
    sim = env.sim
    rng = np.random.default_rng(seed)
    actions = _actions(rng, env.action_space.shape[0])
    jtol, ftol = (JOINT_TOL, FINGER_TOL) if env.version == 0 else (JOINT_TOL_V1, FINGER_TOL_V1)
    q_low, q_high = np.asarray(C.Q_LOWER) - jtol, np.asarray(C.Q_UPPER) + jtol
    f_low, f_high = C.FINGER_RANGE[0] - ftol, C.FINGER_RANGE[1] + ftol
    z_min_allowed = C.OBJECT_HALF_SIZE - FLOOR_TOL
    stats = {"box_z_min": np.inf, "q_excess_max": 0.0, "penetration_max": 0.0}
    data, model = env.data, env.model
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]  # every box
    box_qpos = [int(model.jnt_qposadr[j]) for j in free]
    _reset(env, rng)
    episode_left = int(rng.integers(20, 400))
    for step in range(n_steps):
        a = next(actions)
        obs, reward, _, truncated, info = env.step(a)
        where = f"step {step} of {env_id} ({control_type}), action {np.round(a, 3).tolist()}"
        assert not info.get("physics_unstable", False) and not truncated, f"unstable physics at {where}"
        if data.ncon:
            i = int(np.argmin(data.contact.dist[: data.ncon]))
            depth = -float(data.contact.dist[i])
            stats["penetration_max"] = max(stats["penetration_max"], depth)
            g1, g2 = (model.geom(int(g)).name for g in data.contact.geom[i])
            ok = env.version == 0 or depth <= PENETRATION_TOL  # v0 never claimed it (a pad sinks up to 7 mm)
            assert ok, f"{g1} and {g2} overlap by {1e3 * depth:.1f} mm at {where}"
        for key, v in obs.items():
            assert np.isfinite(v).all(), f"non-finite {key} at {where}"
        assert np.isfinite(reward), where
        q = sim.q
        assert ((q >= q_low) & (q <= q_high)).all(), f"joint out of range at {where}: q={q.tolist()}"
        stats["q_excess_max"] = max(
            stats["q_excess_max"], float(np.max(np.maximum(C.Q_LOWER - q, q - np.asarray(C.Q_UPPER))))
        )
        f = sim.finger_q
        assert ((f >= f_low) & (f <= f_high)).all(), f"finger out of range at {where}: {f.tolist()}"
        for adr in box_qpos:
            p = data.qpos[adr : adr + 3]
            assert abs(p[0]) < WORLD_HALF_WIDTH and abs(p[1]) < WORLD_HALF_WIDTH, f"box left the world at {where}: {p}"
            assert p[2] > z_min_allowed, f"box sank into the floor at {where}: z={p[2]:.4f} m"
            assert p[2] < 3.0, f"box flew away at {where}: {p}"
            stats["box_z_min"] = min(stats["box_z_min"], float(p[2]))
        episode_left -= 1
        if episode_left == 0 or step == n_steps - 1:
            assert sim.warnings() == {}, f"MuJoCo warnings before {where}: {sim.warnings()}"
            _reset(env, rng)
            episode_left = int(rng.integers(20, 400))
    env.close()
    return stats


@pytest.mark.parametrize(("env_id", "control_type"), CASES, ids=CASE_IDS)
def test_fuzz_short(env_id: str, control_type: str) -> None:
    fuzz(env_id, control_type, n_steps=300, seed=0)


@pytest.mark.slow
@pytest.mark.parametrize(("env_id", "control_type"), CASES, ids=CASE_IDS)
def test_fuzz_long(env_id: str, control_type: str) -> None:
    stats = fuzz(env_id, control_type, n_steps=10_000 if env_id in DENSE_TWINS else 100_000, seed=1)
    print(f"{env_id} {control_type}: {stats}")
