"""The robot's claims that the rest of the suite let through (issue 37's mutation review; ``tests/mutations.yaml``).

- v1's hold rule (``GantryRobot._hold_blocked_axes``, docs/collisions.md) stops a full-speed girder or
  crab run into the frame in each of the four horizontal directions, within 2 cm of the first contact
  (the real env, ``joints`` control): without the rule each of these runs sweeps the arm 15 .. 27 cm
  past it.
- The scripted pick-and-place expert's lift holds the box: it moves under 1 mm relative to the tcp
  (docs/kinematics.md) and each pad presses it with the gripper's 15 N (2 x 15 N squeeze, docs/robot.md,
  docs/kinematics.md), measured from the contact forces.
"""

from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from gantry_env.envs.tasks.pick_and_place import grasp_from_obs
from gantry_env.model import constants as C
from gantry_env.policies import make_scripted_policy

HALF_PI = 0.5 * math.pi
#: direction -> (axis 0 girder_x / 1 crab_y, sign, start pose (8,)): the arm stretched out horizontally
#: (joint2 = pi/2) toward a post or the frame, found by a grid search over joint 1 and the start
#: (the runs of the longest sweep without the rule)
RUNS = {
    "+x": (0, 1.0, [-0.5, -0.58, 0.3, HALF_PI, 0.0, 0.0, 0.0, 0.0]),
    "-x": (0, -1.0, [0.5, 0.58, -2.9, HALF_PI, 0.0, 0.0, 0.0, 0.0]),
    "+y": (1, 1.0, [-0.9, -0.1, -1.9, HALF_PI, 0.0, 0.0, 0.0, 0.0]),
    "-y": (1, -1.0, [-0.9, 0.1, 2.1, HALF_PI, 0.0, 0.0, 0.0, 0.0]),
}
STOP_WITHIN = 0.02  # [m] past the first contact (1 cm or less today)
PENETRATION_MAX = 0.005  # [m] as tests/test_collisions.py


def full_speed_run(q0: list[float], axis: int, sign: float, hold: bool = True, steps: int = 40) -> dict[str, float]:
    """GantryReach-v1, ``joints`` control, from the pose ``q0`` (8,): action ``sign`` (full speed) on the
    gantry ``axis`` for ``steps`` steps; hold=False: the model alone (the rule switched off). Returns the
    axis's position at the first contact with the frame and at the end [m], the deepest overlap [m]."""
    env = gym.make("GantryReach-v1", control_type="joints")
    env.reset(seed=0)
    u = env.unwrapped
    if not hold:
        u.robot._hold_blocked_axes = lambda q_new, dq: None
    sim, d, m = u.sim, u.data, u.model
    q = np.asarray(q0, dtype=np.float64)
    d.qpos[sim.qpos_adr] = q
    sim.set_q_ref(q)
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    assert d.ncon == 0, "the run must start touching nothing"
    a = np.zeros(9, dtype=np.float32)
    a[axis], a[8] = sign, 1.0
    out = {"contact": math.nan, "end": math.nan, "penetration": 0.0}
    for _ in range(steps):
        *_, truncated, info = env.step(a)
        assert not truncated and not info["physics_unstable"]
        if len(sim.static_contact_normals()) and math.isnan(out["contact"]):
            out["contact"] = float(sim.q[axis])
        if d.ncon:
            out["penetration"] = max(out["penetration"], -float(d.contact.dist[: d.ncon].min()))
    out["end"] = float(sim.q[axis])
    env.close()
    return out


@pytest.mark.parametrize("direction", sorted(RUNS))
def test_the_hold_rule_stops_a_full_speed_run_into_the_frame(direction: str) -> None:
    axis, sign, q0 = RUNS[direction]
    held = full_speed_run(q0, axis, sign)
    assert not math.isnan(held["contact"]), "the arm never met the frame"
    past = sign * (held["end"] - held["contact"])
    assert past < STOP_WITHIN, f"{direction}: {past * 100:.1f} cm past the first contact"
    assert held["penetration"] <= PENETRATION_MAX, f"{held['penetration'] * 1e3:.2f} mm"
    free = full_speed_run(q0, axis, sign, hold=False)  # a run the rule has to stop: the drive sweeps on
    assert sign * (free["end"] - free["contact"]) > 0.1


# ----------------------------------------------------------------------------------------------
# the grip
# ----------------------------------------------------------------------------------------------
SLIP_MAX = 0.001  # [m] docs/kinematics.md: the held box moves under 1 mm relative to the tcp
PAD_FORCE = 15.0  # [N] docs/robot.md, docs/kinematics.md: 30 N squeeze, 15 N per pad (written here, not read back)
LIFTED = 0.07  # [m] box-centre height: the expert's straight lift is over (it travels from here)


def pad_forces(m: mujoco.MjModel, d: mujoco.MjData, pads: list[int], box: int) -> np.ndarray:
    """(2,) [N] the normal force of each pad on the box now."""
    out, f6 = np.zeros(2), np.zeros(6)
    for i in range(d.ncon):
        pair = {int(d.contact.geom1[i]), int(d.contact.geom2[i])}
        for k, pad in enumerate(pads):
            if pair == {pad, box}:
                mujoco.mj_contactForce(m, d, i, f6)
                out[k] += f6[0]
    return out


@pytest.mark.parametrize("env_id", ["GantryPickAndPlace-v0", "GantryPickAndPlace-v1"])
def test_the_experts_lift_holds_the_box(env_id: str) -> None:
    """From the first step the box is grasped to the step it is 7 cm up: the box centre in the tcp frame
    (MuJoCo's tcp site) moves under 1 mm; at the end each pad presses with 15 N (+- 0.5 N)."""
    env = gym.make(env_id)
    policy = make_scripted_policy(env)
    u = env.unwrapped
    m, d, layout = u.model, u.data, u.obs_layout
    tcp, body = m.site(C.SITE_TCP).id, m.body(C.BODY_OBJECT).id
    pads, box = [m.geom(n).id for n in C.PAD_GEOMS], m.geom(C.GEOM_OBJECT).id
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        rel0, slip, forces = None, 0.0, None
        for _ in range(env.spec.max_episode_steps):
            obs, *_ = env.step(policy(obs))
            if not grasp_from_obs(layout, obs["observation"]):
                assert rel0 is None, f"seed {seed}: the box was let go while lifting"
                continue
            rel = d.site_xmat[tcp].reshape(3, 3).T @ (d.xpos[body] - d.site_xpos[tcp])  # (3,) tcp frame
            rel0 = rel.copy() if rel0 is None else rel0
            slip = max(slip, float(np.linalg.norm(rel - rel0)))
            if d.xpos[body][2] >= LIFTED:
                forces = pad_forces(m, d, pads, box)
                break
        assert forces is not None, f"seed {seed}: the box was never lifted {LIFTED} m"
        assert slip < SLIP_MAX, f"seed {seed}: the box moved {slip * 1e3:.2f} mm relative to the tcp while lifting"
        np.testing.assert_allclose(forces, PAD_FORCE, atol=0.5, err_msg=f"seed {seed}: pad forces [N]")
    env.close()
