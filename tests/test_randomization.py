"""Domain randomisation (``GantryEnv(randomize=...)``): ranges applied to the world's own model the way
MuJoCo requires, nominal values restored before each draw, reproducible per seed, nothing unstable,
and the scripted experts keep their success under the default ranges."""

from __future__ import annotations

import gymnasium
import mujoco
import numpy as np
import pytest
from expert_runs import SLOW_EPISODES, SPARSE_CASES, check_result

from gantry_env.envs.randomization import OBS_NOISE_STD, RANGE_NAMES, RANGES
from gantry_env.evaluation import evaluate_policy
from gantry_env.model import constants as C

DEFAULTS = {r.name: (r.low, r.high) for r in RANGES}


def _box(model: mujoco.MjModel) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, C.BODY_OBJECT)


def test_ranges_are_applied_to_the_nominal_values_and_mj_set_const_follows() -> None:
    env = gymnasium.make("GantryStack-v1", randomize=True)
    u = env.unwrapped
    m = u.model
    nominal = {
        "mass": m.body_mass.copy(),
        "inertia": m.body_inertia.copy(),
        "friction": m.geom_friction.copy(),
        "pair": m.pair_friction.copy(),
        "kp": m.actuator_gainprm[:, 0].copy(),
        "kv": m.actuator_biasprm[:, 2].copy(),
        "force": m.jnt_actfrcrange.copy(),
    }
    boxes = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in (C.BODY_OBJECT, C.BODY_OBJECT + "_1")]
    seen_mass = []
    for seed in range(3):
        env.reset(seed=seed)
        v = u.randomization
        assert set(v) == set(RANGE_NAMES)
        for name, (lo, hi) in DEFAULTS.items():
            vals = np.atleast_1d(v[name])
            assert np.all(vals >= lo) and np.all(vals <= hi), name
        f = v["object_mass"]
        seen_mass.append(f)
        for b in boxes:  # both boxes, scaled from the nominal (not from the previous draw)
            assert m.body_mass[b] == pytest.approx(nominal["mass"][b] * f, rel=1e-12)
            np.testing.assert_allclose(m.body_inertia[b], nominal["inertia"][b] * f, rtol=1e-12)
        others = np.setdiff1d(np.arange(m.nbody), boxes)
        np.testing.assert_array_equal(m.body_mass[others], nominal["mass"][others])
        # mj_setConst ran: the derived subtree mass of the world body is the new total
        assert m.body_subtreemass[0] == pytest.approx(m.body_mass.sum(), rel=1e-12)
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, C.GEOM_OBJECT)
        assert m.geom_friction[g, 0] == pytest.approx(nominal["friction"][g, 0] * v["object_friction"], rel=1e-12)
        assert m.geom_friction[g, 1] == nominal["friction"][g, 1]  # torsional untouched
        p = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_PAIR, f"{C.PAD_GEOMS[0]}_{C.GEOM_OBJECT}")
        np.testing.assert_allclose(m.pair_friction[p, :2], nominal["pair"][p, :2] * v["pad_friction"], rtol=1e-12)
        np.testing.assert_allclose(m.actuator_gainprm[:, 0], nominal["kp"] * v["servo_kp"], rtol=1e-12)
        np.testing.assert_allclose(m.actuator_biasprm[:, 1], -m.actuator_gainprm[:, 0], rtol=1e-12)  # still a servo
        np.testing.assert_allclose(m.actuator_biasprm[:, 2], nominal["kv"] * v["servo_kv"], rtol=1e-12)
        limited = np.flatnonzero(m.jnt_actfrclimited)
        np.testing.assert_allclose(
            m.jnt_actfrcrange[limited], nominal["force"][limited] * np.array(v["force_limit"])[:, None], rtol=1e-12
        )
    assert len(set(seen_mass)) == 3
    env.close()
    off = gymnasium.make("GantryStack-v1")
    off.reset(seed=0)
    np.testing.assert_array_equal(off.unwrapped.model.body_mass, nominal["mass"])  # off: the model as built
    assert off.unwrapped.randomization == {}


def test_reproducible_per_seed_and_worlds_draw_their_own() -> None:
    def trace(seed: int) -> tuple[dict, np.ndarray]:
        env = gymnasium.make("GantryPickAndPlace-v1", randomize=True)
        obs, _ = env.reset(seed=seed)
        rows = [obs["observation"]]
        rng = np.random.default_rng(0)
        for _ in range(30):
            obs, *_ = env.step(rng.uniform(-1, 1, 5))
            rows.append(obs["observation"])
        return env.unwrapped.randomization, np.array(rows)

    (v1, t1), (v2, t2), (v3, _) = trace(4), trace(4), trace(5)
    assert v1 == v2 and v1 != v3
    np.testing.assert_array_equal(t1, t2)
    venv = gymnasium.make_vec("GantryPickAndPlace-v1", num_envs=2, randomize=True, num_threads=2)
    venv.reset(seed=4)
    assert venv.envs[0].randomization == v1 and venv.envs[1].randomization == v3  # world i: seed + i
    assert venv.envs[0].model is not venv.envs[1].model
    venv.close()


def test_observation_noise_only_on_the_returned_observation() -> None:
    env_id = "GantryPickAndPlaceDense-v1"
    noisy = gymnasium.make(env_id, randomize={"obs_noise": (1.0, 1.0)})
    clean = gymnasium.make(env_id, randomize={"obs_noise": (0.0, 0.0)})  # the same draws, scale 0
    layout = clean.unwrapped.obs_layout
    o_n, _ = noisy.reset(seed=2)
    o_c, _ = clean.reset(seed=2)
    # the same episode (the same reset draws); the noise only in what is returned
    for _ in range(10):
        a = np.full(5, 0.2)
        o_n, r_n, _, _, i_n = noisy.step(a)
        o_c, r_c, _, _, i_c = clean.step(a)
    assert r_n == r_c and i_n == i_c  # reward and info from the true state
    diff = o_n["observation"] - o_c["observation"]
    for field in layout:
        d = layout.get(diff, field.name)
        if field.name in OBS_NOISE_STD:
            assert np.all(d != 0.0) and np.abs(d).max() < 6 * OBS_NOISE_STD[field.name], field.name
        else:
            np.testing.assert_array_equal(d, 0.0, err_msg=field.name)
    np.testing.assert_array_equal(o_n["achieved_goal"], o_c["achieved_goal"])


def test_action_latency_delays_the_actions() -> None:
    late = gymnasium.make("GantryReach-v1", randomize={"action_latency": (2, 2)})
    now = gymnasium.make("GantryReach-v1")
    late.reset(seed=0)
    now.reset(seed=0)
    assert late.unwrapped.randomization["action_latency"] == 2
    home = late.unwrapped.data.ctrl.copy()
    actions = np.random.default_rng(1).uniform(-1, 1, (8, 5))
    late_ctrl = []
    for a in actions:
        late.step(a)
        late_ctrl.append(late.unwrapped.data.ctrl.copy())
    np.testing.assert_allclose(late_ctrl[0], home, atol=1e-8)  # the first two steps hold the home targets
    np.testing.assert_allclose(late_ctrl[1], home, atol=1e-8)
    now_ctrl = []
    for a in actions[:6]:
        now.step(a)
        now_ctrl.append(now.unwrapped.data.ctrl.copy())
    # the targets follow the same law from the same (held) state: the first delayed step equals the
    # undelayed env's first step from home up to the state it started from
    assert np.abs(late_ctrl[2] - home).max() > 0.01  # the first action arrives at the third step
    assert np.abs(late_ctrl[2] - now_ctrl[0]).max() < 0.02


def test_nothing_unstable_at_the_edges() -> None:
    """Random actions with the extreme masses and the weakest drives: no instability, no NaN."""
    edges = {"object_mass": (2.0, 2.0), "servo_kp": (0.95, 0.95), "servo_kv": (0.95, 0.95), "force_limit": (0.85, 0.85)}
    for env_id in ("GantryPickAndPlace-v1", "GantryStack-v1"):
        env = gymnasium.make(env_id, randomize=edges)
        rng = np.random.default_rng(0)
        for seed in range(2):
            env.reset(seed=seed)
            for _ in range(150):
                obs, _, _, truncated, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
                assert not info["physics_unstable"] and np.isfinite(obs["observation"]).all()
        env.close()


@pytest.mark.parametrize(
    ("randomize", "match"),
    [
        ({"mass": (1, 2)}, "unknown randomize range"),
        ({"object_mass": 2.0}, "must be \\(low, high\\)"),
        ({"object_mass": (2.0, 1.0)}, "low <= high"),
        ({"object_mass": (-1.0, 1.0)}, "scale factor"),
        ({"action_latency": (0, 1.5)}, "whole numbers"),
        ({"obs_noise": (0, np.nan)}, "finite"),
        ("yes", "randomize must be None, True or a dict"),
    ],
)
def test_bad_ranges_raise(randomize: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        gymnasium.make("GantryPickAndPlace-v1", randomize=randomize)


EXPERT_CASES = [(i, ct) for i, ct in SPARSE_CASES if i.endswith("-v1")]  # the Dense twins run the same episodes


@pytest.mark.parametrize(("env_id", "control_type"), [("GantryPickAndPlace-v1", "ee"), ("GantryStack-v1", "ee_pose")])
def test_scripted_experts_under_the_default_ranges_handful(env_id: str, control_type: str) -> None:
    r = evaluate_policy(env_id, "scripted", episodes=4, seed=0, control_type=control_type,
                        env_kwargs={"randomize": True}, num_envs=2, num_threads=2)  # fmt: skip
    assert r.success_rate == 1.0


@pytest.mark.slow
@pytest.mark.parametrize(("env_id", "control_type"), EXPERT_CASES)
def test_scripted_experts_under_the_default_ranges_slow(env_id: str, control_type: str) -> None:
    """Every scripted expert over SLOW_EPISODES seeded randomised episodes, against the slow suite's bar."""
    r = evaluate_policy(env_id, "scripted", episodes=SLOW_EPISODES, seed=0, control_type=control_type,
                        env_kwargs={"randomize": True}, num_envs=8, num_threads=1)  # fmt: skip
    print(env_id, control_type, r.success_rate)
    check_result(f"{env_id} {control_type} randomised", r)
