"""The analytic kinematics (gantry_env.kinematics) against the report, MuJoCo and finite differences.

Model: mink's tests/test_jacobians.py. MuJoCo is the independent reference: the MJCF is written from
the same constants, but by placing bodies with quaternions (gantry_env.mjcf), not by the DH formula.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gantry_env import rotations as so3
from gantry_env.errors import GantryValueError
from gantry_env.kinematics import forward as K
from gantry_env.model.assets import assets_dir
from gantry_env.model.constants import (
    ARM_BASE_HEIGHT,
    ARM_JOINTS,
    DH_ZERO_LENGTH,
    GANTRY_JOINTS,
    JOINTS,
    Q_LOWER,
    Q_UPPER,
    R_WORLD_ARMBASE,
    SCENE_XML,
    SITE_ARM_BASE,
    SITE_TCP,
    SITE_WRIST,
    TOOL_LENGTH,
)
from gantry_env.report.checks import (
    FIVE_CHECKS,
    IK_START_POSE,
    REPORT_FK_CHECKS,
    SPEC_ROTATIONS,
    fk_check_table,
)

N_RANDOM = 1000  # random in-range configurations compared with MuJoCo
TOL_MJ = 1e-9  # analytic vs MuJoCo [m], [-]
TOL_REPORT_MM = 0.03  # the report's positions are given to 0.01 mm


# ----------------------------------------------------------------------------------------------
# MuJoCo helpers: everything by name
# ----------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(assets_dir() / SCENE_XML))


@pytest.fixture()
def data(model: mujoco.MjModel) -> mujoco.MjData:
    return mujoco.MjData(model)


def _qpos_adr(model: mujoco.MjModel) -> np.ndarray:
    return np.array([model.joint(n).qposadr[0] for n in JOINTS])  # (8,)


def _dof_adr(model: mujoco.MjModel) -> np.ndarray:
    return np.array([model.joint(n).dofadr[0] for n in JOINTS])  # (8,)


def _set_q(model: mujoco.MjModel, data: mujoco.MjData, q: np.ndarray) -> None:
    data.qpos[:] = 0.0
    data.qpos[_qpos_adr(model)] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)  # cdof and subtree_com, which mj_jacSite needs


def _site_pose(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    T = np.eye(4)
    s = data.site(name)
    T[:3, :3] = s.xmat.reshape(3, 3)
    T[:3, 3] = s.xpos
    return T  # (4, 4) world


def _mj_jac_site(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, jacr, model.site(name).id)
    return np.vstack([jacp, jacr])[:, _dof_adr(model)]  # (6, 8) world, columns in JOINTS order


def _random_q(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(Q_LOWER, Q_UPPER, size=(n, len(JOINTS)))  # (n, 8)


def _so3_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector of R (..., 3, 3) -> (..., 3); angles well below pi."""
    cos = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(cos)
    vee = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    sinc = np.where(angle < 1e-8, 1.0, np.sin(angle) / np.where(angle < 1e-8, 1.0, angle))
    return vee / (2.0 * sinc[..., None])


# ----------------------------------------------------------------------------------------------
# The report's checks
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("check", REPORT_FK_CHECKS, ids=lambda c: c.name)
def test_report_positions(check) -> None:  # noqa: ANN001
    p_mm = K.arm_fk(check.q)[:3, 3] * 1000.0
    np.testing.assert_allclose(p_mm, check.position_mm, atol=TOL_REPORT_MM)


@pytest.mark.parametrize("check", [c for c in REPORT_FK_CHECKS if c.rotation is not None], ids=lambda c: c.name)
def test_report_printed_rotations(check) -> None:  # noqa: ANN001
    np.testing.assert_allclose(K.arm_fk(check.q)[:3, :3], check.rotation, atol=1e-12)


def test_spec_names_two_rotations_and_table_agrees() -> None:
    assert len(FIVE_CHECKS) == 5 and IK_START_POSE.name == "IK start pose"
    assert set(SPEC_ROTATIONS) == {"check 1 (zero pose)", "check 4"}
    rows = fk_check_table()
    assert len(rows) == len(REPORT_FK_CHECKS)
    for row in rows:
        assert row.max_abs_difference_mm < TOL_REPORT_MM, row.check.name
        if row.rotation_error is not None:
            assert row.rotation_error < 1e-12
    # The report's printed outputs (a2 = 102.5 mm) are 0.02 mm low along the links a2 spans.
    assert rows[0].computed_mm[2] - rows[0].check.printed_mm[2] == pytest.approx(0.02, abs=1e-9)


# ----------------------------------------------------------------------------------------------
# Analytic vs MuJoCo at random in-range configurations
# ----------------------------------------------------------------------------------------------
def test_fk_matches_mujoco(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    Q = _random_q(np.random.default_rng(0), N_RANDOM)
    T_arm = K.arm_fk(Q[:, 2:])  # (N, 4, 4) wrist in frame 0
    T_tcp = K.fk(Q)  # (N, 4, 4) tcp in world
    T_base = K.T_world_armbase(Q)
    err_arm = err_tcp = err_base = 0.0
    for q, Ta, Tt, Tb in zip(Q, T_arm, T_tcp, T_base, strict=True):
        _set_q(model, data, q)
        T_w_base = _site_pose(model, data, SITE_ARM_BASE)
        T_base_wrist = np.linalg.inv(T_w_base) @ _site_pose(model, data, SITE_WRIST)
        err_arm = max(err_arm, np.abs(T_base_wrist - Ta).max())
        err_tcp = max(err_tcp, np.abs(_site_pose(model, data, SITE_TCP) - Tt).max())
        err_base = max(err_base, np.abs(T_w_base - Tb).max())
    assert err_arm < TOL_MJ and err_tcp < TOL_MJ and err_base < TOL_MJ, (err_arm, err_tcp, err_base)


def test_jacobians_match_mujoco(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    Q = _random_q(np.random.default_rng(1), N_RANDOM)
    J_arm = K.arm_jacobian(Q[:, 2:])  # (N, 6, 6) frame 0, of frame 6's origin
    J_tcp = K.jacobian(Q)  # (N, 6, 8) world
    arm_cols = [JOINTS.index(n) for n in ARM_JOINTS]
    err_arm = err_tcp = 0.0
    for q, Ja, Jt in zip(Q, J_arm, J_tcp, strict=True):
        _set_q(model, data, q)
        err_tcp = max(err_tcp, np.abs(_mj_jac_site(model, data, SITE_TCP) - Jt).max())
        R_w_base = data.site(SITE_ARM_BASE).xmat.reshape(3, 3)
        J_wrist_w = _mj_jac_site(model, data, SITE_WRIST)[:, arm_cols]  # (6, 6) world
        J_wrist_0 = np.vstack([R_w_base.T @ J_wrist_w[:3], R_w_base.T @ J_wrist_w[3:]])
        err_arm = max(err_arm, np.abs(J_wrist_0 - Ja).max())
    assert err_arm < TOL_MJ and err_tcp < TOL_MJ, (err_arm, err_tcp)


def test_env_kinematics_are_the_analytic_ones() -> None:
    """v1 envs take the tcp pose and Jacobian from MuJoCo (``GantrySim.tcp_pose_and_jacobian``): at a
    given configuration (scratch data) and at the measured state (the env's data after a step), they
    equal the analytic ``fk_and_jacobian`` to 1e-12, and a call leaves earlier results untouched."""
    import gymnasium

    import gantry_env  # noqa: F401

    env = gymnasium.make("GantryPickAndPlace-v1")
    env.reset(seed=0)
    sim = env.unwrapped.sim
    Q = _random_q(np.random.default_rng(2), 50)
    T0, J0 = sim.tcp_pose_and_jacobian(Q[0])
    T0_kept, J0_kept = T0.copy(), J0.copy()
    for q in Q:
        T, J = sim.tcp_pose_and_jacobian(q)
        T_a, J_a = K.fk_and_jacobian(q)
        assert np.abs(T - T_a).max() < 1e-12 and np.abs(J - J_a).max() < 1e-12
    np.testing.assert_array_equal(T0, T0_kept)  # fresh arrays, not views of a scratch buffer
    np.testing.assert_array_equal(J0, J0_kept)
    for _ in range(5):
        env.step(env.action_space.sample())
        T, J = sim.tcp_pose_and_jacobian()  # the measured state: the data's positions brought up to date
        T_a, J_a = K.fk_and_jacobian(sim.q)
        assert np.abs(T - T_a).max() < 1e-12 and np.abs(J - J_a).max() < 1e-12
    env.close()


def test_fast_path_equals_reference_chain() -> None:
    Q = _random_q(np.random.default_rng(2), 200)
    T_ref, J_ref = K._reference_fk_and_jacobian(Q)
    T, J = K.fk_and_jacobian(Q)
    np.testing.assert_allclose(T, T_ref, atol=1e-13)
    np.testing.assert_allclose(J, J_ref, atol=1e-13)
    np.testing.assert_allclose(K.arm_fk(Q[:, 2:]), K.arm_fk_all(Q[:, 2:])[:, 5], atol=1e-13)
    T0 = K.arm_fk_all(Q[:, 2:])
    np.testing.assert_allclose(K.arm_jacobian(Q[:, 2:]), K._jacobian_of_point(T0, T0[:, 5, :3, 3]), atol=1e-13)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.floats(-10.0, 10.0, allow_nan=False), min_size=8, max_size=8))
def test_single_call_equals_reference(q: list[float]) -> None:
    T_ref, J_ref = K._reference_fk_and_jacobian(q)
    T, J = K.fk_and_jacobian(q)
    np.testing.assert_allclose(T, T_ref, atol=1e-12)
    np.testing.assert_allclose(J, J_ref, atol=1e-12)
    np.testing.assert_allclose(K.fk(q), T, atol=0)
    np.testing.assert_allclose(K.jacobian(q), J, atol=0)


# ----------------------------------------------------------------------------------------------
# Jacobians vs central finite differences
# ----------------------------------------------------------------------------------------------
H = 1e-6
TOL_FD = 1e-7


def _fd(fun, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    """Central differences of the pose fun(Q) (n, 4, 4): linear (n, 3, dof) and angular (n, 3, dof)."""
    n, dof = Q.shape
    E = np.eye(dof) * H  # (dof, dof)
    Tp = fun(Q[:, None, :] + E)  # (n, dof, 4, 4)
    Tm = fun(Q[:, None, :] - E)
    Jv = (Tp[..., :3, 3] - Tm[..., :3, 3]) / (2 * H)  # (n, dof, 3)
    Jw = _so3_log(Tp[..., :3, :3] @ np.swapaxes(Tm[..., :3, :3], -1, -2)) / (2 * H)
    return np.swapaxes(Jv, -1, -2), np.swapaxes(Jw, -1, -2)


def test_arm_jacobian_matches_finite_differences() -> None:
    Q = _random_q(np.random.default_rng(3), 100)[:, 2:]
    Jv, Jw = _fd(K.arm_fk, Q)
    J = K.arm_jacobian(Q)
    np.testing.assert_allclose(J[:, :3], Jv, atol=TOL_FD)
    np.testing.assert_allclose(J[:, 3:], Jw, atol=TOL_FD)


def test_world_jacobian_matches_finite_differences() -> None:
    Q = _random_q(np.random.default_rng(4), 100)
    Jv, Jw = _fd(K.fk, Q)
    J = K.jacobian(Q)
    assert J.shape == (100, 6, 8)
    np.testing.assert_allclose(J[:, :3], Jv, atol=TOL_FD)
    np.testing.assert_allclose(J[:, 3:], Jw, atol=TOL_FD)


# ----------------------------------------------------------------------------------------------
# Batching
# ----------------------------------------------------------------------------------------------
def _flat_fk_and_jacobian(q) -> np.ndarray:  # noqa: ANN001
    """fk_and_jacobian's two outputs side by side: (..., 8) -> (..., 16 + 48)."""
    lead = np.shape(q)[:-1]
    T, J = K.fk_and_jacobian(q)
    return np.concatenate([T.reshape(lead + (16,)), J.reshape(lead + (48,))], -1)


@pytest.mark.parametrize(
    "fun, ndof",
    [
        (K.fk, 8),
        (K.jacobian, 8),
        (K.tcp_position, 8),
        (K.T_world_armbase, 8),
        (K.arm_fk, 6),
        (K.arm_fk_all, 6),
        (K.arm_jacobian, 6),
        (lambda q: _flat_fk_and_jacobian(q), 8),
    ],
    ids=[
        "fk",
        "jacobian",
        "tcp_position",
        "T_world_armbase",
        "arm_fk",
        "arm_fk_all",
        "arm_jacobian",
        "fk_and_jac",
    ],
)
def test_batching_equals_loop(fun, ndof: int) -> None:  # noqa: ANN001
    Q = _random_q(np.random.default_rng(5), 6)[:, -ndof:].reshape(2, 3, ndof)
    out = fun(Q)
    assert out.shape[:2] == (2, 3)
    for i in range(2):
        for j in range(3):
            np.testing.assert_allclose(out[i, j], fun(Q[i, j]), atol=1e-15)
            np.testing.assert_allclose(out[i, j], fun(Q[i, j].tolist()), atol=1e-15)
    assert fun(np.zeros((0, ndof))).shape[0] == 0


def test_single_outputs_are_fresh_float_arrays() -> None:
    q = np.linspace(-1, 1, 8)
    T, J = K.fk_and_jacobian(q)
    assert T.shape == (4, 4) and J.shape == (6, 8) and T.dtype == J.dtype == np.float64
    T[0, 0] = 99.0  # writable and not shared with a later call
    assert K.fk(q)[0, 0] != 99.0
    np.testing.assert_array_equal(T[3, 1:], [0, 0, 1])
    np.testing.assert_array_equal(J[:, :2], [[1, 0], [0, 1], [0, 0], [0, 0], [0, 0], [0, 0]])


# ----------------------------------------------------------------------------------------------
# Bad input
# ----------------------------------------------------------------------------------------------
BAD = {  # name: (value for a function of n joints, text the message must contain)
    "trailing n-1": (lambda n: np.zeros(n - 1), "(..., {n})"),
    "trailing n+1 batched": (lambda n: np.zeros((2, n + 1)), "(..., {n})"),
    "0-d": (lambda n: np.float64(0.3), "(..., {n})"),
    "nan": (lambda n: np.r_[np.nan, np.zeros(n - 1)], "finite"),
    "inf batched": (lambda n: np.where(np.arange(2 * n).reshape(2, n) == n + 3, np.inf, 0.0), "finite"),
    "string": (lambda n: "abc", "real numbers"),
    "ragged": (lambda n: [[0.0] * n, [0.0] * (n - 1)], "real numbers"),
    "complex": (lambda n: np.zeros(n, dtype=complex), "real numbers"),
}


@pytest.mark.parametrize("case", list(BAD), ids=list(BAD))
@pytest.mark.parametrize(
    "fun, ndof",
    [
        (K.fk, 8),
        (K.jacobian, 8),
        (K.fk_and_jacobian, 8),
        (K.tcp_position, 8),
        (K.T_world_armbase, 8),
        (K.arm_fk, 6),
        (K.arm_fk_all, 6),
        (K.arm_jacobian, 6),
    ],
    ids=[
        "fk",
        "jacobian",
        "fk_and_jacobian",
        "tcp_position",
        "T_world_armbase",
        "arm_fk",
        "arm_fk_all",
        "arm_jacobian",
    ],
)
def test_bad_input_raises(fun, ndof: int, case: str) -> None:  # noqa: ANN001
    make, expected = BAD[case]
    with pytest.raises(GantryValueError) as info:
        fun(make(ndof))
    assert isinstance(info.value, ValueError)
    assert expected.format(n=ndof) in str(info.value)


def test_nan_message_says_where() -> None:
    q = np.zeros((3, 8))
    q[2, 5] = np.nan
    with pytest.raises(GantryValueError, match=r"index \(2, 5\)"):
        K.fk(q)


# ----------------------------------------------------------------------------------------------
# One source of truth: the MJCF's kinematic constants equal constants.py
# ----------------------------------------------------------------------------------------------
def test_mjcf_kinematic_constants_agree(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    _set_q(model, data, np.zeros(8))
    base = data.site(SITE_ARM_BASE)
    assert base.xpos[2] == pytest.approx(ARM_BASE_HEIGHT, abs=1e-12)
    np.testing.assert_allclose(base.xmat.reshape(3, 3), R_WORLD_ARMBASE, atol=1e-12)
    # Zero pose: the wrist hangs DH_ZERO_LENGTH below frame 0 (11.5 mm off joint 1's axis).
    r = data.site(SITE_WRIST).xpos - base.xpos
    assert -r[2] == pytest.approx(DH_ZERO_LENGTH, abs=1e-12)
    for q in _random_q(np.random.default_rng(6), 20):
        _set_q(model, data, q)
        wrist, tcp = data.site(SITE_WRIST), data.site(SITE_TCP)
        assert np.linalg.norm(tcp.xpos - wrist.xpos) == pytest.approx(TOOL_LENGTH, abs=1e-12)
        np.testing.assert_allclose(tcp.xpos - wrist.xpos, TOOL_LENGTH * wrist.xmat.reshape(3, 3)[:, 2], atol=1e-12)
        np.testing.assert_allclose(data.site(SITE_ARM_BASE).xpos[:2], q[:2], atol=1e-12)
    for i, name in enumerate(JOINTS):
        j = model.joint(name)
        assert model.jnt_limited[j.id], name
        np.testing.assert_allclose(j.range, (Q_LOWER[i], Q_UPPER[i]), atol=1e-12, err_msg=name)
        expected_type = mujoco.mjtJoint.mjJNT_SLIDE if name in GANTRY_JOINTS else mujoco.mjtJoint.mjJNT_HINGE
        assert j.type[0] == expected_type, name
    np.testing.assert_allclose(model.joint(GANTRY_JOINTS[0]).axis, (1, 0, 0))
    np.testing.assert_allclose(model.joint(GANTRY_JOINTS[1]).axis, (0, 1, 0))


# ----------------------------------------------------------------------------------------------
# SO(3) helpers (gantry_env.rotations) against MuJoCo's quaternion routines
# ----------------------------------------------------------------------------------------------
def _mj_rotation(w: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of the rotation vector w (3,) [rad], built by MuJoCo (axis-angle -> quat -> mat)."""
    angle = float(np.linalg.norm(w))
    quat, mat = np.empty(4), np.empty(9)
    axis = w / angle if angle > 0.0 else np.array([1.0, 0.0, 0.0])
    mujoco.mju_axisAngle2Quat(quat, axis, angle)
    mujoco.mju_quat2Mat(mat, quat)
    return mat.reshape(3, 3)


def _random_rotvecs(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 3) rotation vectors: random axes, angles spread over [0, pi) plus the edge cases near 0 and pi."""
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = rng.uniform(0.0, np.pi, n)
    angles[:4] = (1e-12, 1e-6, np.pi - 1e-6, np.pi - 1e-9)
    return axes * angles[:, None]


def test_so3_exp_and_log_agree_with_mujoco() -> None:
    for w in _random_rotvecs(np.random.default_rng(11), 300):
        R_mj = _mj_rotation(w)
        np.testing.assert_allclose(so3.exp(w), R_mj, atol=1e-12)
        v, angle = so3.log(R_mj)
        assert angle == pytest.approx(np.linalg.norm(w), abs=1e-8)
        if angle < np.pi - 1e-4:  # the axis is unique away from pi
            np.testing.assert_allclose(v, w, atol=1e-8)
        np.testing.assert_allclose(so3.exp(v), R_mj, atol=1e-8)  # near pi: either axis, same rotation
    v, angle = so3.log(np.eye(3))
    assert angle == 0.0 and not v.any()
    v, angle = so3.log(np.diag([1.0, -1.0, -1.0]))  # exactly pi about x
    assert angle == pytest.approx(np.pi) and np.abs(np.abs(v) - (np.pi, 0.0, 0.0)).max() < 1e-12


def test_so3_rotation_errors() -> None:
    rng = np.random.default_rng(12)
    for w in _random_rotvecs(rng, 100):
        R = _mj_rotation(rng.normal(size=3))
        R_t = _mj_rotation(w) @ R  # R_t = exp([w]) R: the error rotation is exp([w])
        angle = float(np.linalg.norm(w))
        assert so3.rotation_error(R_t, R) == pytest.approx(angle, abs=1e-7)
        np.testing.assert_allclose(so3.rotation_error_vector(R, R_t), np.sin(angle) * w / angle, atol=1e-12)
    with pytest.raises(GantryValueError):
        so3.rotation_error(np.eye(4), np.eye(3))


def test_so3_elementary_rotations_and_quaternions() -> None:
    for t in np.linspace(-np.pi, np.pi, 13):
        np.testing.assert_allclose(so3.rot_x(t), _mj_rotation(np.array([t, 0.0, 0.0])), atol=1e-12)
        np.testing.assert_allclose(so3.rot_z(t), _mj_rotation(np.array([0.0, 0.0, t])), atol=1e-12)
    for w in _random_rotvecs(np.random.default_rng(13), 100):
        R = _mj_rotation(w)
        quat = so3.quat_from_matrix(R)
        assert quat[0] >= 0.0 and np.linalg.norm(quat) == pytest.approx(1.0, abs=1e-12)
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, quat)
        np.testing.assert_allclose(mat.reshape(3, 3), R, atol=1e-12)
    quat = so3.quat_from_matrix(so3.zero_tiny(so3.rot_x(np.pi / 2)))
    assert quat == pytest.approx([np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0], abs=1e-15) and quat[2] == quat[3] == 0.0
    assert so3.zero_tiny(so3.rot_x(np.pi / 2))[1, 1] == 0.0  # cos(90 deg) = 6e-17 -> exactly 0


def test_so3_wrap_angle_and_as_rotation() -> None:
    for a in (-7.0, -np.pi - 0.1, -1.0, 0.0, 2.0, np.pi + 0.1, 13.0):
        b = so3.wrap_angle(a)
        assert -np.pi <= b <= np.pi and np.cos(b) == pytest.approx(np.cos(a)) and np.sin(b) == pytest.approx(np.sin(a))
    assert so3.wrap_angle(np.pi) == np.pi and so3.wrap_angle(-np.pi) == -np.pi
    R = _mj_rotation(np.array([0.3, -0.2, 0.5]))
    R_fixed = so3.as_rotation(R + 1e-8, "R")  # slightly off: projected back onto SO(3)
    assert np.abs(R_fixed.T @ R_fixed - np.eye(3)).max() < 1e-12 and np.abs(R_fixed - R).max() < 1e-7
    for bad in (2.0 * np.eye(3), np.diag([1.0, 1.0, -1.0])):
        with pytest.raises(GantryValueError, match="rotation matrix"):
            so3.as_rotation(bad, "R")
