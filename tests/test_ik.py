"""Inverse kinematics (gantry_env.ik): convergence, honesty of `converged`, ranges, bad input, the step."""

from __future__ import annotations

import time

import numpy as np
import pytest

from gantry_env import kinematics as K
from gantry_env.errors import GantryValueError
from gantry_env.kinematics import ik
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
# The control step
# ----------------------------------------------------------------------------------------------
def test_step_moves_tcp_towards_target_and_stays_in_range() -> None:
    q = ik.Q_HOME.copy()
    p_des = K.fk(q)[:3, 3] + np.array([0.6, -0.4, -0.05])
    d_prev = np.linalg.norm(K.fk(q)[:3, 3] - p_des)
    for _ in range(30):
        q = ik.gantry_ik_step(q, p_des, ik.R_WORLD_TCP_DOWN)
        assert q.shape == (8,)
        assert np.all(q >= C.Q_LOWER) and np.all(q <= C.Q_UPPER)
        d = np.linalg.norm(K.fk(q)[:3, 3] - p_des)
        assert d < d_prev or d < 1e-6
        d_prev = d
    T = K.fk(q)
    assert d_prev < 1e-4
    assert _rot_err(ik.R_WORLD_TCP_DOWN, T[:3, :3]) < 1e-3  # gripper still pointing down
    assert np.abs(q[2:] - ik.Q_HOME[2:]).max() < 0.3  # the gantry carried the move, not the arm


def test_step_unreachable_target_keeps_range() -> None:
    q = ik.Q_HOME.copy()
    out = np.empty(8)
    for _ in range(40):
        r = ik.gantry_ik_step(q, [3.0, -2.0, 0.5], out=out, iterations=2)
        assert r is out
        q = out.copy()
        assert np.all(q >= C.Q_LOWER) and np.all(q <= C.Q_UPPER)
    assert q[0] == pytest.approx(C.Q_UPPER[0]) and q[1] == pytest.approx(C.Q_LOWER[1])


def test_step_is_fast() -> None:
    q = ik.Q_HOME.copy()
    p = K.fk(q)[:3, 3] + 0.05
    ts = []
    for _ in range(200):
        t0 = time.perf_counter()
        ik.gantry_ik_step(q, p, ik.R_WORLD_TCP_DOWN)
        ts.append(time.perf_counter() - t0)
    assert np.median(ts) < 1e-3  # [s] (about 0.1 ms on an idle core; loose for a shared machine)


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


def test_step_bad_input_raises() -> None:
    q, p = ik.Q_HOME.copy(), np.zeros(3)
    for args in ((np.zeros(6), p), (q, np.zeros(2)), (q * np.nan, p), (q, [np.inf, 0, 0])):
        with pytest.raises(GantryValueError):
            ik.gantry_ik_step(*args)
    for R in (np.eye(4), np.full((3, 3), np.nan), 2.0 * np.eye(3)):
        with pytest.raises(GantryValueError):
            ik.gantry_ik_step(q, p, R)
    with pytest.raises(GantryValueError):
        ik.gantry_ik_step(q, p, iterations=0)
