"""Inverse kinematics (gantry_env.kinematics.ik): convergence, honest `converged`, ranges, bad input, the DLS law."""

from __future__ import annotations

import numpy as np
import pytest

from gantry_env import kinematics as K
from gantry_env.errors import GantryValueError
from gantry_env.kinematics import dls, ik
from gantry_env.model import constants as C

TOL = 1e-6  # [m] and [rad]


def _rot_err(R_target: np.ndarray, R: np.ndarray) -> float:
    """Independent rotation angle [rad] (trace formula + skew part, no code from ik)."""
    Re = R_target @ R.T
    s = 0.5 * np.linalg.norm([Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1]])
    c = 0.5 * (np.trace(Re) - 1.0)
    return float(np.arctan2(s, c))


def _assert_truthful_arm(res: ik.IKResult, target: np.ndarray) -> None:
    T = K.arm_fk(res.q)
    if target.shape == (4, 4):
        pos = np.linalg.norm(T[:3, 3] - target[:3, 3])
        rot = _rot_err(target[:3, :3], T[:3, :3])
    else:
        pos, rot = np.linalg.norm(T[:3, 3] - target), 0.0
    assert res.pos_error == pytest.approx(pos, abs=1e-12)
    assert res.rot_error == pytest.approx(rot, abs=1e-9)
    if res.converged:
        assert pos <= TOL and rot <= TOL
        assert np.all(res.q >= C.ARM_LOWER) and np.all(res.q <= C.ARM_UPPER)


def _assert_truthful_gantry(res: ik.IKResult, target: np.ndarray) -> None:
    T = K.fk(res.q)
    if target.shape == (4, 4):
        pos = np.linalg.norm(T[:3, 3] - target[:3, 3])
        rot = _rot_err(target[:3, :3], T[:3, :3])
    else:
        pos, rot = np.linalg.norm(T[:3, 3] - target), 0.0
    assert res.pos_error == pytest.approx(pos, abs=1e-12)
    assert res.rot_error == pytest.approx(rot, abs=1e-9)
    assert np.all(res.q >= C.Q_LOWER) and np.all(res.q <= C.Q_UPPER)  # always, converged or not
    if res.converged:
        assert pos <= TOL and rot <= TOL


@pytest.fixture(scope="module")
def arm_targets() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(12345)
    q = rng.uniform(C.ARM_LOWER, C.ARM_UPPER, size=(150, 6))
    return q, K.arm_fk(q)


@pytest.fixture(scope="module")
def gantry_targets() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(54321)
    q = rng.uniform(C.Q_LOWER, C.Q_UPPER, size=(300, 8))
    return q, K.fk(q)


# ----------------------------------------------------------------------------------------------
# The arm
# ----------------------------------------------------------------------------------------------
def test_home_constants() -> None:
    assert np.array_equal(ik.Q_HOME, np.array(C.HOME_QPOS))
    assert np.abs(K.fk(ik.Q_HOME)[:3, :3] - ik.R_WORLD_TCP_DOWN).max() < 1e-12  # gripper down at home


def test_arm_closed_form_contains_the_configuration(arm_targets) -> None:  # noqa: ANN001
    q, T = arm_targets
    for qi, Ti in zip(q[:60], T[:60], strict=True):
        sols = ik.arm_ik_analytic(Ti, qi)
        assert 1 <= len(sols) <= 8
        assert np.abs(sols[0] - qi).max() < 1e-7  # nearest q_ref first: the configuration itself
        T_all = K.arm_fk(sols)
        assert np.abs(T_all - Ti).max() < 1e-12  # every branch really reaches the pose
        assert np.all(sols >= C.ARM_LOWER) and np.all(sols <= C.ARM_UPPER)


@pytest.mark.parametrize("kind", ["pose", "position"])
def test_arm_ik_dls_converges_from_home(arm_targets, kind: str) -> None:  # noqa: ANN001
    _, T = arm_targets
    q_home = ik.Q_HOME[2:]
    for Ti in T:
        target = Ti if kind == "pose" else Ti[:3, 3]
        res = ik.arm_ik(target, q_home)
        assert res.converged, res
        _assert_truthful_arm(res, target)


def test_arm_ik_pure_jacobian_methods_converge_nearby(arm_targets) -> None:  # noqa: ANN001
    """Without the closed form (init='q0', and the report's method), from a start 0.2 rad away."""
    q, _ = arm_targets
    rng = np.random.default_rng(7)
    n_ok = {"dls": 0, "report": 0}
    n = 40
    for qi in q[:n]:
        q_goal = np.clip(qi, C.ARM_LOWER + 0.3, C.ARM_UPPER - 0.3)
        q_goal[4] = np.sign(q_goal[4] or 1.0) * max(abs(q_goal[4]), 0.3)  # away from the wrist singularity
        target = K.arm_fk(q_goal)
        q_start = q_goal + rng.uniform(-0.2, 0.2, 6)
        for method, kw in (("dls", {"init": "q0"}), ("report", {})):
            res = ik.arm_ik(target, q_start, method=method, **kw)  # type: ignore[arg-type]
            _assert_truthful_arm(res, target)
            n_ok[method] += res.converged
            if method == "dls":
                assert res.iterations > 0  # it really iterated (no closed form)
    assert n_ok["dls"] == n
    assert n_ok["report"] >= n - 2


def test_arm_ik_unreachable_is_not_converged() -> None:
    q_home = ik.Q_HOME[2:]
    for target in ([1.0, 0.0, 0.0], [0.0, 0.0, 0.6], [0.0, 0.0, 0.0]):  # too far; too far; on the base
        for method in ("dls", "report"):
            res = ik.arm_ik(np.array(target), q_home, method=method)  # type: ignore[arg-type]
            assert not res.converged
            _assert_truthful_arm(res, np.array(target))
            assert res.pos_error > 1e-3
    # reachable position, impossible orientation: frame 6 at the zero pose's point (arm stretched, the
    # forearm's direction is fixed) with the tool tilted 120 deg from it: |theta5| would be 120 deg
    T = K.arm_fk(np.zeros(6))
    c, s = np.cos(2.1), np.sin(2.1)
    T[:3, :3] = T[:3, :3] @ np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])
    res = ik.arm_ik(T, q_home)
    assert not res.converged
    _assert_truthful_arm(res, T)


def test_arm_ik_singular_start_report_method_is_honest() -> None:
    """At theta5 = 0 the 6x6 J is singular: the report's plain inverse must not claim success wrongly."""
    q_start = np.array([0.0, np.pi / 2, -np.pi / 4, np.pi / 4, 0.0, 0.0])  # the report's start pose
    target = K.arm_fk(np.array([0.3, 1.0, -0.5, 0.5, 0.4, 0.2]))
    res = ik.arm_ik(target, q_start, method="report")
    _assert_truthful_arm(res, target)
    res = ik.arm_ik(target, q_start, method="dls", init="q0")  # DLS copes with the singular start
    assert res.converged
    _assert_truthful_arm(res, target)


# ----------------------------------------------------------------------------------------------
# The gantry
# ----------------------------------------------------------------------------------------------
def test_gantry_ik_converges_on_random_poses_from_home(gantry_targets) -> None:  # noqa: ANN001
    _, T = gantry_targets
    for Ti in T:
        res = ik.gantry_ik(Ti)
        assert res.converged, res
        _assert_truthful_gantry(res, Ti)


def test_gantry_ik_position_targets(gantry_targets) -> None:  # noqa: ANN001
    _, T = gantry_targets
    for Ti in T[:100]:
        res = ik.gantry_ik(Ti[:3, 3])
        assert res.converged, res
        _assert_truthful_gantry(res, Ti[:3, 3])


def test_gantry_ik_gantry_carries_the_long_move() -> None:
    """A target 1.2 m away with home's arm posture reachable: the arm stays at home, the gantry moves."""
    T = K.fk(ik.Q_HOME)
    T[:3, 3] += [0.8, -0.5, 0.0]
    res = ik.gantry_ik(T)
    assert res.converged
    assert np.abs(res.q[2:] - ik.Q_HOME[2:]).max() < 1e-9
    assert res.q[:2] == pytest.approx([0.8, -0.5], abs=1e-9)


def test_gantry_ik_local_mode_tracks_continuously() -> None:
    q = ik.Q_HOME.copy()
    T = K.fk(q)
    for k in range(1, 21):
        Tk = T.copy()
        Tk[:3, 3] += [0.01 * k, 0.005 * k, -0.002 * k]
        res = ik.gantry_ik(Tk, q, mode="local")
        assert res.converged
        _assert_truthful_gantry(res, Tk)
        assert np.abs(res.q - q).max() < 0.05  # no jumps between neighbouring points
        q = np.array(res.q)


def test_gantry_ik_unreachable_is_not_converged() -> None:
    R = ik.R_WORLD_TCP_DOWN
    for p in ([0.0, 0.0, 2.0], [5.0, 0.0, 0.1], [0.0, 0.0, -0.1]):  # above the arm, off the floor, below it
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = p
        for target in (T, np.array(p)):
            res = ik.gantry_ik(target, restarts=1, max_iters=40)
            assert not res.converged
            _assert_truthful_gantry(res, target)


def test_gantry_ik_never_lies_when_the_closed_form_is_wrong(monkeypatch, gantry_targets) -> None:  # noqa: ANN001
    """If the closed form returned a wrong q, the fk check must catch it (then polish or report failure)."""
    _, T = gantry_targets
    real = ik._gantry_closed_form

    def wrong(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        q = real(*args, **kwargs)
        return None if q is None else np.clip(q + 0.05, C.Q_LOWER, C.Q_UPPER)

    monkeypatch.setattr(ik, "_gantry_closed_form", wrong)
    for Ti in T[:20]:
        res = ik.gantry_ik(Ti, max_iters=30, restarts=0)
        _assert_truthful_gantry(res, Ti)
        assert res.iterations > 0  # the wrong seed was not accepted as it was


def test_gantry_ik_respects_ranges_when_q0_is_outside() -> None:
    q0 = np.array(C.Q_UPPER) + 0.5
    res = ik.gantry_ik(K.fk(ik.Q_HOME), q0)
    assert res.converged
    assert np.all(res.q <= C.Q_UPPER) and np.all(res.q >= C.Q_LOWER)


# ----------------------------------------------------------------------------------------------
# The DLS law and the per-step differential IK
# ----------------------------------------------------------------------------------------------
def _dls_oracle(J: np.ndarray, e: np.ndarray, w_inv: np.ndarray, lam2: float, dq0: np.ndarray) -> np.ndarray:
    """argmin |J dq - e|^2 + lam2 |dq - dq0|_W^2 by a stacked least-squares problem (no code from dls)."""
    n = J.shape[1]
    free = w_inv > 0.0
    A = np.vstack([J[:, free], np.sqrt(lam2) * np.diag(1.0 / np.sqrt(w_inv[free]))])
    b = np.concatenate([e - J @ dq0, np.zeros(int(free.sum()))])
    d = np.zeros(n)
    d[free] = np.linalg.lstsq(A, b, rcond=None)[0]
    return dq0 + d  # frozen joints (w_inv = 0) move by dq0 alone


def test_dls_step_is_the_weighted_damped_least_squares_solution() -> None:
    rng = np.random.default_rng(3)
    for k in range(50):
        m = 3 if k % 2 else 6
        q = rng.uniform(C.Q_LOWER, C.Q_UPPER)
        J = K.jacobian(q)[:m]
        e = rng.normal(0.0, 0.1, m)
        w_inv = rng.uniform(0.1, 5.0, 8)
        w_inv[rng.random(8) < 0.2] = 0.0  # some joints frozen
        dq0 = rng.normal(0.0, 0.1, 8)
        lam2 = 10.0 ** rng.uniform(-6, -2)
        dq = dls.dls_step(J, e, w_inv, lam2, dq0)
        np.testing.assert_allclose(dq, _dls_oracle(J, e, w_inv, lam2, dq0), atol=1e-9)
        assert np.array_equal(dq[w_inv == 0.0], dq0[w_inv == 0.0])
        np.testing.assert_allclose(dls.dls_step(J, e, w_inv, lam2), _dls_oracle(J, e, w_inv, lam2, 0 * dq0), atol=1e-9)


def test_differential_ik_step_is_the_control_law() -> None:
    """Away from the limits: one DLS step with the controller's parameters on [p error; k_r * rotation error]."""
    rng = np.random.default_rng(4)
    lo, hi = np.asarray(C.Q_LOWER), np.asarray(C.Q_UPPER)
    for _ in range(30):
        q = rng.uniform(lo + 0.1, hi - 0.1)
        T, J = K.fk_and_jacobian(q)
        p_des = T[:3, 3] + rng.normal(0.0, 0.05, 3)
        dq = ik.differential_ik_step(q, T, J, p_des, ik.R_WORLD_TCP_DOWN, ik.Q_HOME)
        Re = ik.R_WORLD_TCP_DOWN @ T[:3, :3].T
        e_rot = 0.5 * np.array([Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1]])  # sin(angle) axis
        k_r = dls.ROT_WEIGHT
        e = np.concatenate([p_des - T[:3, 3], k_r * e_rot])
        Jt = np.vstack([J[:3], k_r * J[3:]])
        dq0 = np.r_[0.0, 0.0, dls.CONTROL_POSTURE_GAIN * (ik.Q_HOME[2:] - q[2:])]  # arm only
        ref = _dls_oracle(Jt, e, dls.CONTROL_JOINT_WEIGHT_INV, dls.CONTROL_DAMPING, dq0)
        np.testing.assert_allclose(dq, ref, atol=1e-9)


def _run_controller(q: np.ndarray, p_des: np.ndarray, steps: int) -> np.ndarray:
    lo, hi = np.asarray(C.Q_LOWER), np.asarray(C.Q_UPPER)
    for _ in range(steps):
        T, J = K.fk_and_jacobian(q)
        q = np.clip(q + ik.differential_ik_step(q, T, J, p_des, ik.R_WORLD_TCP_DOWN, ik.Q_HOME, lo, hi), lo, hi)
    return q


def test_differential_ik_converges_and_the_gantry_carries_the_move() -> None:
    q0 = ik.Q_HOME.copy()
    p0 = K.fk(q0)[:3, 3]
    # horizontal move: the gantry takes it all, the posture term brings the arm back to home exactly
    p_des = p0 + np.array([0.6, -0.4, 0.0])
    q = _run_controller(q0, p_des, 100)
    T = K.fk(q)
    assert np.linalg.norm(T[:3, 3] - p_des) < 1e-9
    assert _rot_err(ik.R_WORLD_TCP_DOWN, T[:3, :3]) < 1e-9  # gripper still pointing down
    assert np.abs(q[2:] - ik.Q_HOME[2:]).max() < 1e-5
    assert q[:2] == pytest.approx(ik.Q_HOME[:2] + [0.6, -0.4], abs=1e-5)
    # a move down needs the arm: the damped law balances the task against the posture pull, a
    # steady-state offset well under a millimetre remains
    p_des = p0 + np.array([0.6, -0.4, -0.05])
    q = _run_controller(q0, p_des, 100)
    T = K.fk(q)
    assert np.linalg.norm(T[:3, 3] - p_des) < 1e-3
    assert np.linalg.norm(T[:2, 3] - p_des[:2]) < 1e-6  # horizontally exact (the gantry)
    assert _rot_err(ik.R_WORLD_TCP_DOWN, T[:3, :3]) < 5e-3  # [rad] (0.3 deg)


def test_differential_ik_freezes_an_axis_pushed_past_its_limit() -> None:
    """girder_x at its lower limit, target further in -x: girder_x does not move, the arm reaches."""
    q = ik.Q_HOME.copy()
    q[0] = C.Q_LOWER[0]
    T, J = K.fk_and_jacobian(q)
    p_des = T[:3, 3] + np.array([-0.05, 0.02, 0.0])
    dq = ik.differential_ik_step(q, T, J, p_des, ik.R_WORLD_TCP_DOWN, ik.Q_HOME, np.asarray(C.Q_LOWER), C.Q_UPPER)
    assert dq[0] == 0.0
    assert np.abs(dq[2:]).max() > 1e-3  # the arm takes the move instead
    q_end = _run_controller(q, p_des, 100)
    assert q_end[0] == C.Q_LOWER[0]
    assert np.linalg.norm(K.fk(q_end)[:3, 3] - p_des) < 1e-3  # the arm's steady-state offset, see above
    assert np.linalg.norm(K.fk(q_end)[:3, 3] - p_des) < 0.1 * np.linalg.norm(T[:3, 3] - p_des)


# ----------------------------------------------------------------------------------------------
# Bad input
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "target",
    [
        np.zeros(4),
        np.zeros((3, 3)),
        np.array([0.0, np.nan, 0.1]),
        np.array([np.inf, 0.0, 0.1]),
        "abc",
        np.diag([2.0, 1.0, 1.0, 1.0]),
        np.diag([-1.0, 1.0, 1.0, 1.0]),
        np.vstack([np.eye(4)[:3], [0.0, 0.0, 1.0, 1.0]]),
    ],
)
def test_bad_targets_raise(target) -> None:  # noqa: ANN001
    with pytest.raises(GantryValueError):
        ik.arm_ik(target, np.zeros(6))
    with pytest.raises(GantryValueError):
        ik.gantry_ik(target)


def test_bad_arguments_raise() -> None:
    p = K.arm_fk(np.zeros(6))[:3, 3]
    for q0 in (np.zeros(5), np.zeros(8), [0, 0, np.nan, 0, 0, 0], None):
        with pytest.raises(GantryValueError):
            ik.arm_ik(p, q0)  # type: ignore[arg-type]
    with pytest.raises(GantryValueError):
        ik.arm_ik(p, np.zeros(6), method="newton")  # type: ignore[arg-type]
    with pytest.raises(GantryValueError):
        ik.arm_ik(p, np.zeros(6), init="random")  # type: ignore[arg-type]
    for kw in (
        {"tol_pos": 0.0},
        {"tol_rot": -1.0},
        {"tol_pos": np.nan},
        {"max_iters": -1},
        {"max_iters": 2.5},
    ):
        with pytest.raises(GantryValueError):
            ik.arm_ik(p, np.zeros(6), **kw)  # type: ignore[arg-type]
    T = K.fk(ik.Q_HOME)
    for kw in (
        {"q0": np.zeros(6)},
        {"q0": [np.inf] * 8},
        {"posture_weight": -1.0},
        {"mode": "fast"},
        {"restarts": -2},
        {"q_posture": np.zeros(3)},
    ):
        with pytest.raises(GantryValueError):
            ik.gantry_ik(T, **kw)  # type: ignore[arg-type]
    with pytest.raises(GantryValueError):
        ik.arm_ik_track(np.zeros((5, 2)), np.zeros(6))
    with pytest.raises(GantryValueError):
        ik.arm_ik_analytic(np.zeros(7))
