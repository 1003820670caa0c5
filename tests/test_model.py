"""The MJCF model of the gantry: files, names, numbers, zero pose, servos, gripper.

Proves that ``assets/*.xml`` are what :mod:`gantry_env.mjcf` writes from :mod:`gantry_env.constants`,
that the model carries the spec's names, masses and ranges, and that it behaves: it stands still
at ``home``, survives random commands, its position servos follow steps and speed-limited ramps
within their force limits, and the gripper carries the pick-and-place box at full gantry speed.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
import pytest

from gantry_env.envs.tasks.pick_and_place import PickAndPlace
from gantry_env.model import constants as C
from gantry_env.model import mjcf

OBJ = mujoco.mjtObj
AXES = tuple(range(len(C.JOINTS)))  # 0..7, the index of an axis in C.JOINTS / FORCE_LIMIT

# Named element kinds, with the model's count of each.
NAMED_KINDS = {
    OBJ.mjOBJ_BODY: "nbody",
    OBJ.mjOBJ_JOINT: "njnt",
    OBJ.mjOBJ_GEOM: "ngeom",
    OBJ.mjOBJ_SITE: "nsite",
    OBJ.mjOBJ_ACTUATOR: "nu",
    OBJ.mjOBJ_TENDON: "ntendon",
    OBJ.mjOBJ_EQUALITY: "neq",
    OBJ.mjOBJ_CAMERA: "ncam",
    OBJ.mjOBJ_LIGHT: "nlight",
    OBJ.mjOBJ_MATERIAL: "nmat",
    OBJ.mjOBJ_TEXTURE: "ntex",
    OBJ.mjOBJ_KEY: "nkey",
    OBJ.mjOBJ_EXCLUDE: "nexclude",
}


# ----------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------
class Axes:
    """Addresses of the 8 axes, the fingers, the gripper and the box, looked up by name."""

    def __init__(self, m: mujoco.MjModel) -> None:
        jid = [m.joint(n).id for n in C.JOINTS]
        self.qpos = m.jnt_qposadr[jid]  # (8,)
        self.dof = m.jnt_dofadr[jid]  # (8,)
        self.act = np.array([m.actuator(n).id for n in C.ACTUATORS])  # (8,)
        self.finger_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in C.FINGER_JOINTS])  # (2,)
        self.gripper = m.actuator(C.GRIPPER_ACTUATOR).id
        self.tcp = m.site(C.SITE_TCP).id


def warnings_of(d: mujoco.MjData) -> dict[str, int]:
    """The MuJoCo warnings raised so far, by name (empty when none)."""
    return {
        mujoco.mjtWarning(i).name: int(d.warning[i].number) for i in range(len(d.warning)) if d.warning[i].number > 0
    }


def reset_home(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    mujoco.mj_resetDataKeyframe(m, d, m.key(C.KEYFRAME_HOME).id)
    mujoco.mj_forward(m, d)


def step_toward(
    m: mujoco.MjModel,
    d: mujoco.MjData,
    ax: Axes,
    target: np.ndarray,
    seconds: float,
    log: Callable[[], None] | None = None,
    hold: int = 1,
) -> None:
    """Step ``seconds``, moving the 8 axis targets toward ``target`` (8,) at most VELOCITY_LIMIT.

    hold: physics steps between target updates (1: a smooth ramp; FRAME_SKIP: the staircase that
    gantry_env.robot sends, one jump of VELOCITY_LIMIT * CONTROL_DT per control step).
    """
    dt = m.opt.timestep
    for i in range(int(round(seconds / dt))):
        if i % hold == 0:
            c = d.ctrl[ax.act]
            dq = C.VELOCITY_LIMIT * dt * hold  # (8,) [m, rad] largest target change per update
            d.ctrl[ax.act] = c + np.clip(target - c, -dq, dq)
        mujoco.mj_step(m, d)
        if log is not None:
            log()


def step_direction(k: int, q0: float) -> float:
    """+1 or -1: the way from q0 toward the middle of axis k's range (a step that stays in range)."""
    return 1.0 if q0 <= (C.Q_LOWER[k] + C.Q_UPPER[k]) / 2 else -1.0


# ----------------------------------------------------------------------------------------------
# files
# ----------------------------------------------------------------------------------------------
def test_scene_loads(load_model, scene_name: str) -> None:
    m = load_model(scene_name)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert m.nu == len(C.ACTUATORS) + 1
    assert m.opt.timestep == pytest.approx(C.TIMESTEP)
    assert not warnings_of(d)


@pytest.mark.parametrize("name", sorted(mjcf.FILES))
def test_committed_assets_equal_generated(assets_dir, name: str) -> None:
    """One source of truth: ``python -m gantry_env.model.mjcf`` rewrites assets/ to exactly this."""
    committed = (assets_dir / name).read_text()
    assert committed == mjcf.FILES[name](), f"assets/{name} is stale: run `python -m gantry_env.model.mjcf`"


def test_scene_includes_robot(assets_dir) -> None:
    """Menagerie layout: the scenes include the robot file instead of copying it."""
    assert f'<include file="{C.GANTRY_XML}"/>' in (assets_dir / C.SCENE_XML).read_text()
    robot = (assets_dir / C.GANTRY_XML).read_text()
    assert '<compiler angle="radian" autolimits="true"/>' in robot


# ----------------------------------------------------------------------------------------------
# names
# ----------------------------------------------------------------------------------------------
def test_every_element_has_a_unique_name(load_model, scene_name: str) -> None:
    m = load_model(scene_name)
    for kind, count in NAMED_KINDS.items():
        names = [mujoco.mj_id2name(m, kind, i) for i in range(getattr(m, count))]
        assert all(names), f"unnamed {kind.name}: ids {[i for i, n in enumerate(names) if not n]}"
        assert len(set(names)) == len(names), f"duplicate {kind.name} names: {names}"


def test_joint_and_actuator_names(load_model) -> None:
    m = load_model(PickAndPlace.name)
    joints = [m.joint(i).name for i in range(m.njnt)]
    assert joints == [*C.JOINTS, *C.FINGER_JOINTS, C.JOINT_OBJECT]
    actuators = [m.actuator(i).name for i in range(m.nu)]
    assert actuators == [*C.ACTUATORS, C.GRIPPER_ACTUATOR]
    for name in C.ACTUATORS:  # each axis actuator drives the joint of its name
        a = m.actuator(name)
        assert a.trntype[0] == mujoco.mjtTrn.mjTRN_JOINT
        assert m.joint(int(a.trnid[0])).name == name
    g = m.actuator(C.GRIPPER_ACTUATOR)
    assert g.trntype[0] == mujoco.mjtTrn.mjTRN_TENDON
    for site in (C.SITE_ARM_BASE, C.SITE_WRIST, C.SITE_TCP, C.SITE_TARGET):
        assert m.site(site).id >= 0
    for body in (C.BODY_GIRDER, C.BODY_CRAB, C.BODY_OBJECT):
        assert m.body(body).id >= 0
    assert m.camera(C.CAMERA_OVERVIEW).id >= 0


def test_every_actuator_is_a_position_servo(load_model) -> None:
    m = load_model(C.GANTRY_XML)
    for i in range(m.nu):
        kp = m.actuator_gainprm[i, 0]
        assert kp > 0 and m.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_AFFINE
        assert m.actuator_biasprm[i, 1] == -kp and m.actuator_biasprm[i, 2] < 0  # -kp, -kv
        assert m.actuator_ctrllimited[i] and m.actuator_forcelimited[i]


# ----------------------------------------------------------------------------------------------
# numbers
# ----------------------------------------------------------------------------------------------
def test_masses(load_model) -> None:
    m = load_model(C.GANTRY_XML)
    for body, mass in C.ARM_LINK_MASSES.items():
        assert m.body(body).mass[0] == pytest.approx(mass), body
    arm = m.body("base_column").id  # the arm's root: its subtree is the whole arm, gripper included
    assert m.body_subtreemass[arm] == pytest.approx(C.MASS_ARM)
    gantry = sum(m.body(b).mass[0] for b in ("frame", C.BODY_GIRDER, C.BODY_CRAB))
    assert gantry == pytest.approx(C.MASS_GANTRY)
    assert m.body_subtreemass[0] == pytest.approx(C.MASS_ARM + C.MASS_GANTRY)  # nothing else
    m2 = load_model(PickAndPlace.name)
    assert m2.body(C.BODY_OBJECT).mass[0] == pytest.approx(C.OBJECT_MASS)
    assert np.allclose(m2.geom(C.BODY_OBJECT).size, C.OBJECT_HALF_SIZE)


# ----------------------------------------------------------------------------------------------
# the model against the report's own figures (literals, not constants: a wrong constant would
# otherwise move the MJCF and the analytic kinematics together and pass every other test)
# ----------------------------------------------------------------------------------------------
# ENPM662 "Gantry Robot" report (2021), 7:1 scale model, as docs/robot.md and docs/kinematics.md's "The
# model" restate it: frame height 642.86 mm, runway beams 2142.86 mm, girder 1430 mm (the distance
# between the runway beams' centre lines), arm total length 450 mm, arm 5.7 kg, gantry 406 kg.
REPORT_FRAME_HEIGHT = 0.64286  # [m]
REPORT_RUNWAY_LENGTH = 2.14286  # [m]
REPORT_GIRDER_LENGTH = 1.430  # [m]
REPORT_ARM_LENGTH = 0.450  # [m] crab underside -> tcp, arm straight down
REPORT_ARM_MASS = 5.7  # [kg] links, base column, gripper
REPORT_GANTRY_MASS = 406.0  # [kg] frame, girder, crab
# The report's joint ranges [deg], theta1..theta6 (docs/robot.md "Joint ranges").
REPORT_ARM_RANGE_DEG = (180.0, 90.0, 90.0, 180.0, 90.0, 180.0)
# The report's DH table (docs/robot.md "DH parameters of the arm"), frames 0->1 .. 5->6:
# theta offset [deg], d [mm], a [mm], alpha [deg]; T(i-1 -> i) = Rz(theta'_i + offset) Tz(d) Tx(a) Rx(alpha).
REPORT_DH = (
    (0.0, 26.0, 0.0, -90.0),
    (-90.0, 29.0, 102.52, 0.0),
    (90.0, -17.5, 0.0, 90.0),
    (90.0, 142.49, 0.0, 90.0),
    (0.0, 0.0, 0.0, -90.0),
    (0.0, 0.0, 0.0, 0.0),
)
# What docs/kinematics.md's model table and docs/robot.md chose: the 450 mm split as base column
# 83.99 mm + DH chain at the zero pose 271.01 mm + gripper (frame 6 -> tcp) 95 mm; at the zero pose
# the tcp is 15 mm above the floor and the pads 3 mm; DH frame 0 at 0.381 m, the crab's underside at
# 0.465 m; travel +-0.95 m, +-0.60 m; the 406 kg split frame 300, girder 80, crab 26; box 45 mm, 100 g.
CHOSEN_COLUMN, CHOSEN_DH_ZERO, CHOSEN_TOOL = 0.08399, 0.27101, 0.095  # [m]
CHOSEN_TCP_ZERO_HEIGHT, CHOSEN_PAD_ZERO_HEIGHT = 0.015, 0.003  # [m] above the floor
CHOSEN_ARM_BASE_HEIGHT, CHOSEN_CRAB_UNDERSIDE = 0.38101, 0.465  # [m] above the floor
CHOSEN_TRAVEL = {"girder_x": 0.95, "crab_y": 0.60}  # [m] +-
CHOSEN_GANTRY_SPLIT = {"frame": 300.0, C.BODY_GIRDER: 80.0, C.BODY_CRAB: 26.0}  # [kg]
CHOSEN_BOX_SIZE, CHOSEN_BOX_MASS = 0.045, 0.1  # [m] edge, [kg]
GEOMETRY_TOL = 1e-6  # [m] the report prints 0.01 mm


def box_extent(m: mujoco.MjModel, d: mujoco.MjData, geom: str) -> tuple[np.ndarray, np.ndarray]:
    """(3,) lowest and (3,) highest world coordinates of a box geom's corners [m]."""
    g = d.geom(geom)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])  # (8, 3)
    world = g.xpos + (corners * m.geom(geom).size) @ g.xmat.reshape(3, 3).T  # (8, 3)
    return world.min(axis=0), world.max(axis=0)


def test_masses_are_the_reports(load_model) -> None:
    m = load_model(C.GANTRY_XML)
    assert m.body_subtreemass[m.body("base_column").id] == pytest.approx(REPORT_ARM_MASS, abs=1e-9)
    for body, mass in CHOSEN_GANTRY_SPLIT.items():
        assert m.body(body).mass[0] == pytest.approx(mass, abs=1e-9), body
    assert sum(m.body(b).mass[0] for b in CHOSEN_GANTRY_SPLIT) == pytest.approx(REPORT_GANTRY_MASS, abs=1e-9)
    assert m.body_subtreemass[0] == pytest.approx(REPORT_ARM_MASS + REPORT_GANTRY_MASS, abs=1e-9)  # nothing else
    m2 = load_model(PickAndPlace.name)
    assert m2.body(C.BODY_OBJECT).mass[0] == pytest.approx(CHOSEN_BOX_MASS, abs=1e-12)
    np.testing.assert_allclose(2 * m2.geom(C.BODY_OBJECT).size, CHOSEN_BOX_SIZE, atol=1e-12)


def test_frame_is_the_reports(load_model) -> None:
    """Runway beams' top at the frame height, their length, the girder's span between their centre lines."""
    m = load_model(C.GANTRY_XML)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    centre_y = []
    for beam in ("runway_py", "runway_ny"):
        lo, hi = box_extent(m, d, beam)
        assert hi[2] == pytest.approx(REPORT_FRAME_HEIGHT, abs=GEOMETRY_TOL), beam
        assert hi[0] - lo[0] == pytest.approx(REPORT_RUNWAY_LENGTH, abs=GEOMETRY_TOL), beam
        centre_y.append((lo[1] + hi[1]) / 2)
    assert abs(centre_y[0] - centre_y[1]) == pytest.approx(REPORT_GIRDER_LENGTH, abs=GEOMETRY_TOL)
    assert max(box_extent(m, d, p)[1][2] for p in ("post_px_py", "post_nx_ny")) <= REPORT_FRAME_HEIGHT + 1e-9


def test_joint_ranges_are_the_reports(load_model) -> None:
    m = load_model(C.GANTRY_XML)
    for name, deg in zip(C.ARM_JOINTS, REPORT_ARM_RANGE_DEG, strict=True):
        np.testing.assert_allclose(m.joint(name).range, np.radians([-deg, deg]), atol=1e-12, err_msg=name)
    for name, travel in CHOSEN_TRAVEL.items():
        np.testing.assert_allclose(m.joint(name).range, [-travel, travel], atol=1e-12, err_msg=name)


def _report_t06(q: np.ndarray) -> np.ndarray:
    """(4, 4) T06 [m] from the report's DH table (the literals above), joint variables theta'_i [rad]."""
    T = np.eye(4)
    for qi, (offset, d_mm, a_mm, alpha) in zip(q, REPORT_DH, strict=True):
        t, al = qi + np.radians(offset), np.radians(alpha)
        ct, st, ca, sa = np.cos(t), np.sin(t), np.cos(al), np.sin(al)
        T = T @ np.array(
            [
                [ct, -st * ca, st * sa, a_mm * 1e-3 * ct],
                [st, ct * ca, -ct * sa, a_mm * 1e-3 * st],
                [0.0, sa, ca, d_mm * 1e-3],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
    return T


def test_arm_is_the_reports_dh_table(load_model) -> None:
    """MuJoCo's ``wrist`` site in its ``arm_base`` site (DH frames 6 and 0) is the report's T06."""
    m = load_model(C.GANTRY_XML)
    d = mujoco.MjData(m)
    ax = Axes(m)
    rng = np.random.default_rng(7)
    base, wrist = m.site(C.SITE_ARM_BASE).id, m.site(C.SITE_WRIST).id
    for q in [np.zeros(6), *rng.uniform(C.ARM_LOWER, C.ARM_UPPER, size=(20, 6))]:
        d.qpos[ax.qpos[2:]] = q
        mujoco.mj_kinematics(m, d)
        R0 = d.site_xmat[base].reshape(3, 3)
        p06 = R0.T @ (d.site_xpos[wrist] - d.site_xpos[base])  # (3,) [m] in frame 0
        R06 = R0.T @ d.site_xmat[wrist].reshape(3, 3)
        T = _report_t06(q)
        np.testing.assert_allclose(p06, T[:3, 3], atol=1e-9, err_msg=f"q = {q}")
        np.testing.assert_allclose(R06, T[:3, :3], atol=1e-9, err_msg=f"q = {q}")


def test_zero_pose_is_the_reports(load_model) -> None:
    """At the zero pose (every joint 0) the arm hangs straight down: 450 mm from the crab's underside
    to the tcp (83.99 + 271.01 + 95 mm), tcp 15 mm and pads 3 mm above the floor; all measured in
    the compiled model."""
    m = load_model(C.SCENE_XML)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)  # qpos0: every axis at 0, fingers closed
    assert np.all(d.qpos == 0.0)
    crab_underside = box_extent(m, d, "crab_plate")[0][2]  # the crab's lowest face
    column_top = d.body("base_column").xpos[2]  # the arm's root hangs from it
    z_base = d.site(C.SITE_ARM_BASE).xpos[2]
    z_wrist, z_tcp = d.site(C.SITE_WRIST).xpos[2], d.site(C.SITE_TCP).xpos[2]
    pads_lowest = min(box_extent(m, d, pad)[0][2] for pad in ("finger_left_pad", "finger_right_pad"))
    measured_expected = {  # [m]
        "crab underside -> tcp (the report's arm length)": (crab_underside - z_tcp, REPORT_ARM_LENGTH),
        "crab underside -> DH frame 0 (base column)": (crab_underside - z_base, CHOSEN_COLUMN),
        "DH frame 0 -> frame 6 (DH chain)": (z_base - z_wrist, CHOSEN_DH_ZERO),
        "frame 6 -> tcp (gripper)": (z_wrist - z_tcp, CHOSEN_TOOL),
        "crab underside above the floor": (crab_underside, CHOSEN_CRAB_UNDERSIDE),
        "DH frame 0 above the floor": (z_base, CHOSEN_ARM_BASE_HEIGHT),
        "tcp above the floor": (z_tcp, CHOSEN_TCP_ZERO_HEIGHT),
        "pads above the floor": (pads_lowest, CHOSEN_PAD_ZERO_HEIGHT),
        "base column top - crab underside": (column_top - crab_underside, 0.0),
    }
    wrong = [
        f"{what}: {1e3 * got:.3f} mm, the report / the docs: {1e3 * want:.3f} mm"
        for what, (got, want) in measured_expected.items()
        if abs(got - want) > GEOMETRY_TOL
    ]
    assert not wrong, "zero pose:\n" + "\n".join(wrong)
    # Straight down: the tool axis points at the floor, and the wrist and tcp lie under frame 0,
    # d2 + d3 = 29 - 17.5 = 11.5 mm off joint 1's axis along y0 = world -y.
    np.testing.assert_allclose(d.site(C.SITE_TCP).xmat.reshape(3, 3)[:, 2], [0, 0, -1], atol=1e-12)
    p_base, p_crab = d.site(C.SITE_ARM_BASE).xpos, d.body(C.BODY_CRAB).xpos
    np.testing.assert_allclose(p_base[:2], p_crab[:2], atol=1e-12)  # frame 0 under the crab's centre
    for site in (C.SITE_WRIST, C.SITE_TCP):
        np.testing.assert_allclose(d.site(site).xpos[:2], p_base[:2] + [0.0, -0.0115], atol=1e-9, err_msg=site)
    mid = (d.geom("finger_left_pad").xpos + d.geom("finger_right_pad").xpos) / 2
    np.testing.assert_allclose(mid, d.site(C.SITE_TCP).xpos, atol=1e-9)  # the tcp is midway between the pads
    assert d.ncon == 0  # nothing touches the floor


def test_joint_ranges_and_limits(load_model) -> None:
    m = load_model(C.GANTRY_XML)
    for k, name in enumerate(C.JOINTS):
        j, a = m.joint(name), m.actuator(name)
        assert j.limited[0]
        np.testing.assert_allclose(j.range, [C.Q_LOWER[k], C.Q_UPPER[k]], err_msg=name)
        np.testing.assert_allclose(a.ctrlrange, j.range, err_msg=name)
        np.testing.assert_allclose(a.forcerange, [-C.FORCE_LIMIT[k], C.FORCE_LIMIT[k]], err_msg=name)
        np.testing.assert_allclose(m.jnt_actfrcrange[j.id], a.forcerange, err_msg=name)  # gravcomp incl.
    for name in C.FINGER_JOINTS:
        np.testing.assert_allclose(m.joint(name).range, C.FINGER_RANGE)
    g = m.actuator(C.GRIPPER_ACTUATOR)
    np.testing.assert_allclose(g.ctrlrange, C.FINGER_RANGE)
    np.testing.assert_allclose(g.forcerange, [-C.GRIPPER_FORCE_LIMIT, C.GRIPPER_FORCE_LIMIT])
    assert np.all(C.FORCE_LIMIT > 0) and np.all(C.VELOCITY_LIMIT > 0)


def test_servo_numbers_are_the_documented_ones(load_model) -> None:
    """The compiled model carries mjcf.SERVOS: kp, kv on the actuator, armature, damping on the joint."""
    m = load_model(C.GANTRY_XML)
    for name, cls in zip(C.JOINTS, mjcf.AXIS_CLASS, strict=True):
        sv, a, j = mjcf.SERVOS[cls], m.actuator(name), m.joint(name)
        assert a.gainprm[0] == pytest.approx(sv.kp) and a.biasprm[2] == pytest.approx(-sv.kv), name
        assert m.dof_armature[j.dofadr[0]] == pytest.approx(sv.armature), name
        assert m.dof_damping[j.dofadr[0]] == pytest.approx(sv.damping), name


def test_servos_are_critically_damped_at_home(load_model) -> None:
    """docs/kinematics.md: kv = 2 zeta wn I - damping, I the axis inertia at home (armature included), zeta ~ 1."""
    m = load_model(C.SCENE_XML)
    d = mujoco.MjData(m)
    reset_home(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)  # (nv, nv) [kg | kg m^2], armature included
    for name in C.JOINTS:
        a, dof = m.actuator(name), m.joint(name).dofadr[0]
        kp, kv, inertia = a.gainprm[0], -a.biasprm[2], M[dof, dof]
        zeta = (kv + m.dof_damping[dof]) / (2 * np.sqrt(kp * inertia))
        assert 0.9 <= zeta <= 1.2, f"{name}: damping ratio {zeta:.3f} at home"


def test_visual_and_collision_geoms(load_model) -> None:
    """Robot geoms are either visual (group 2, touch nothing) or collision (group 3, touch something)."""
    m = load_model(C.GANTRY_XML)
    n_collision = 0
    for i in range(m.ngeom):
        g = m.geom(i)
        if g.group[0] == 2:
            assert g.contype[0] == 0 and g.conaffinity[0] == 0, g.name
        else:
            assert g.group[0] == 3, f"{g.name}: group {g.group[0]}, expected 2 (visual) or 3 (collision)"
            assert g.contype[0] or g.conaffinity[0], g.name
            n_collision += 1
    assert n_collision >= 5
    for pad in ("finger_left_pad", "finger_right_pad"):
        assert m.geom(pad).group[0] == 3


# ----------------------------------------------------------------------------------------------
# zero pose and home
# ----------------------------------------------------------------------------------------------
def test_home_keyframe_ctrl_matches_qpos(load_model) -> None:
    m = load_model(C.SCENE_XML)
    ax = Axes(m)
    key = m.key(C.KEYFRAME_HOME)
    np.testing.assert_allclose(key.qpos[ax.qpos], C.HOME_QPOS)
    np.testing.assert_allclose(key.ctrl[ax.act], key.qpos[ax.qpos])
    np.testing.assert_allclose(key.qpos[ax.finger_qpos], C.HOME_FINGER)
    assert key.ctrl[ax.gripper] == pytest.approx(C.HOME_FINGER)  # tendon = mean finger travel
    assert np.all(key.qpos[ax.qpos] >= C.Q_LOWER) and np.all(key.qpos[ax.qpos] <= C.Q_UPPER)


@pytest.mark.parametrize("scene", [C.GANTRY_XML, PickAndPlace.name])
def test_home_is_still(load_model, scene: str) -> None:
    m = load_model(scene)
    d = mujoco.MjData(m)
    ax = Axes(m)
    reset_home(m, d)
    q0 = d.qpos.copy()
    for _ in range(int(2.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    robot = np.r_[ax.qpos, ax.finger_qpos]
    drift = np.abs(d.qpos[robot] - q0[robot]).max()
    assert drift < 1e-4, f"home drifts {drift:.2e} over 2 s"
    assert np.abs(d.qvel[: len(robot)]).max() < 1e-3
    assert not warnings_of(d)


# ----------------------------------------------------------------------------------------------
# random commands
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("rate_limited", [False, True], ids=["raw_steps", "rate_limited"])
def test_random_controls_10s(load_model, scene_name: str, rate_limited: bool) -> None:
    """New random targets every 0.2 s for 10 s: no warning, no NaN, joints inside their ranges.

    Raw steps (targets jumping across the whole range) drive the joints far faster than
    VELOCITY_LIMIT (MuJoCo has no velocity limit: up to ~50 rad/s, ~5 m/s), so they hit the soft
    joint limits hard and pass them by a few cm/rad: the model must survive that, while the
    rate-limited targets the command interface sends stay within a few mm/mrad of the ranges.
    """
    m = load_model(scene_name)
    d = mujoco.MjData(m)
    ax = Axes(m)
    reset_home(m, d)
    rng = np.random.default_rng(1234 + 7 * rate_limited)
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    robot_jnt = [m.joint(n).id for n in (*C.JOINTS, *C.FINGER_JOINTS)]
    jlo, jhi = m.jnt_range[robot_jnt, 0], m.jnt_range[robot_jnt, 1]
    qadr = m.jnt_qposadr[robot_jnt]
    dt, worst = m.opt.timestep, 0.0
    target, vmax = d.ctrl.copy(), rate_limits(m, ax)  # (nu,), (nu,)
    for i in range(int(10.0 / dt)):
        if i % int(0.2 / dt) == 0:
            target = rng.uniform(lo, hi)
        if rate_limited:
            d.ctrl[:] = d.ctrl + np.clip(target - d.ctrl, -vmax * dt, vmax * dt)
        else:
            d.ctrl[:] = target
        mujoco.mj_step(m, d)
        q = d.qpos[qadr]
        worst = max(worst, float(np.max(np.r_[jlo - q, q - jhi])))
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
    assert not warnings_of(d), warnings_of(d)
    # Joint limits are soft constraints: a few mrad / mm past them at full force is all we allow.
    tolerance = 0.005 if rate_limited else 0.15
    assert worst < tolerance, f"a joint went {worst:.4f} past its range"


def rate_limits(m: mujoco.MjModel, ax: Axes) -> np.ndarray:
    """(nu,) rate limit of every actuator's target: VELOCITY_LIMIT on the axes, the gripper's own."""
    v = np.full(m.nu, C.GRIPPER_VELOCITY_LIMIT)
    v[ax.act] = C.VELOCITY_LIMIT
    return v


# ----------------------------------------------------------------------------------------------
# servos
# ----------------------------------------------------------------------------------------------
STEP_SIZE = np.array([0.1, 0.1, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3])  # (8,) [m, m, rad ...] as docs/kinematics.md says


def step_response(m: mujoco.MjModel, k: int, seconds: float = 1.0) -> tuple[np.ndarray, np.ndarray, float]:
    """Axis k's response (fraction of the step, (n,)), |actuator force| (n,), and the step [m|rad]."""
    d = mujoco.MjData(m)
    ax = Axes(m)
    reset_home(m, d)
    q0 = d.qpos[ax.qpos[k]]
    step = step_direction(k, q0) * STEP_SIZE[k]
    d.ctrl[ax.act[k]] = q0 + step  # the others hold home
    n = int(round(seconds / m.opt.timestep))
    y, f = np.empty(n), np.empty(n)
    for i in range(n):
        mujoco.mj_step(m, d)
        y[i] = (d.qpos[ax.qpos[k]] - q0) / step
        f[i] = abs(d.actuator_force[ax.act[k]])
    assert not warnings_of(d)
    return y, f, step


def settling_time(y: np.ndarray, dt: float, band: float = 0.02) -> float:
    """[s] time after which y stays within ``band`` of 1."""
    out = np.nonzero(np.abs(y - 1.0) > band)[0]
    return 0.0 if out.size == 0 else (out[-1] + 1) * dt


@pytest.mark.parametrize("k", AXES, ids=C.JOINTS)
def test_step_response(load_model, k: int) -> None:
    m = load_model(C.SCENE_XML)
    y, f, _ = step_response(m, k)
    overshoot = max(0.0, y.max() - 1.0)  # fraction of the step
    ts = settling_time(y, m.opt.timestep)  # [s] (a multiple of the 2.5 ms timestep)
    # docs/kinematics.md: overshoot under 0.5 %, settling to 2 % within 0.25 s
    assert overshoot < 0.005, f"{C.JOINTS[k]}: overshoot {100 * overshoot:.4f} %"
    assert ts <= 0.25, f"{C.JOINTS[k]}: settles in {ts:.4f} s"
    assert abs(y[-1] - 1.0) < 0.002  # no steady-state error (gravcomp carries the arm)
    assert f.max() <= C.FORCE_LIMIT[k] * (1 + 1e-9)  # the step is big enough to hit the limit ...
    assert f.max() > 0.5 * C.FORCE_LIMIT[k]  # ... or nearly, so the limit is what shapes it


def motion_profile(t: float, v: float, distance: float, accel_time: float) -> tuple[float, float]:
    """Target travel [m|rad] and speed at t: up to speed v (ramps of accel_time, 0: a plain ramp)
    and stop after ``distance``."""
    t_end = distance / v + accel_time
    if t >= t_end:
        return distance, 0.0
    if t < accel_time:
        return 0.5 * v * t * t / accel_time, v * t / accel_time
    if t > t_end - accel_time:
        return distance - 0.5 * v * (t_end - t) ** 2 / accel_time, v * (t_end - t) / accel_time
    return v * (t - accel_time / 2), v


def ramp_response(m: mujoco.MjModel, k: int, feedforward: bool, accel_time: float = 0.0) -> dict[str, float]:
    """Axis k follows a target moving at VELOCITY_LIMIT from home, then holding; others hold.

    accel_time 0: the rate-limited position target of the command interface (a velocity step);
    > 0: a trapezoidal speed profile. feedforward: ctrl = q_ref + servo_lag_time * v_ref.
    """
    d = mujoco.MjData(m)
    ax = Axes(m)
    reset_home(m, d)
    dt, v = m.opt.timestep, C.VELOCITY_LIMIT[k]
    q0 = d.qpos[ax.qpos[k]]
    sgn = step_direction(k, q0)
    distance = min(0.5 * (C.Q_UPPER[k] - C.Q_LOWER[k]) / 2, 0.6 * v)  # [m|rad] stays in range
    t_move = distance / v + accel_time
    tau = mjcf.servo_lag_time()[k] if feedforward else 0.0
    lag_ss, peak_force, travel = 0.0, 0.0, []
    for i in range(int(round((t_move + 0.6) / dt))):
        t = (i + 1) * dt
        ref, speed = motion_profile(t, v, distance, accel_time)  # [m|rad], [m/s|rad/s]
        d.ctrl[ax.act[k]] = q0 + sgn * (ref + tau * speed)
        mujoco.mj_step(m, d)
        peak_force = max(peak_force, abs(d.actuator_force[ax.act[k]]))
        travel.append(sgn * (d.qpos[ax.qpos[k]] - q0))
        if speed == v and t > 0.5 * t_move:  # steady tracking at full speed
            lag_ss = max(lag_ss, ref - travel[-1])
    assert not warnings_of(d)
    travel_arr = np.array(travel)
    return {
        "lag": lag_ss,
        "peak_force": peak_force,
        "overshoot": max(0.0, travel_arr.max() - distance) / distance,
        "final_error": abs(travel_arr[-1] - distance),
        "distance": distance,
    }


@pytest.mark.parametrize("k", AXES, ids=C.JOINTS)
def test_ramp_at_velocity_limit(load_model, k: int) -> None:
    """The servos keep up with targets moving at VELOCITY_LIMIT without saturating.

    Plain position targets lag v (kv + damping) / kp behind (mjcf.servo_lag_time()); with the
    documented velocity feed-forward (and a speed profile with 0.1 s acceleration ramps, so the
    feed-forward asks for finite acceleration) the lag all but vanishes.
    """
    m = load_model(C.SCENE_XML)
    v = C.VELOCITY_LIMIT[k]
    r = ramp_response(m, k, feedforward=False)
    expected_lag = v * mjcf.servo_lag_time()[k]  # [m|rad] steady lag behind a continuous ramp
    # ramp_response sets each physics step's target to the ramp's value at the step's end, one
    # timestep ahead, so it measures v * (lag time - dt): 64 mm of girder_x's 67 mm (the docs' v * lag time).
    assert r["lag"] == pytest.approx(v * (mjcf.servo_lag_time()[k] - m.opt.timestep), rel=2e-3), C.JOINTS[k]
    assert r["lag"] / v < 0.075, f"{C.JOINTS[k]}: lags {r['lag'] / v * 1e3:.0f} ms behind its target"
    assert r["peak_force"] < 0.9 * C.FORCE_LIMIT[k], f"{C.JOINTS[k]}: saturates on the ramp"
    assert r["overshoot"] < 0.01 and r["final_error"] < 0.002 * max(1.0, r["distance"])
    ff = ramp_response(m, k, feedforward=True, accel_time=0.1)
    assert ff["lag"] < 0.1 * expected_lag, f"{C.JOINTS[k]}: feed-forward lag {ff['lag']:.4f}"
    assert ff["peak_force"] < 0.9 * C.FORCE_LIMIT[k], f"{C.JOINTS[k]}: saturates with feed-forward"
    # Residual overshoot on braking: no acceleration feed-forward, error M a / kp (~1 cm on girder_x).
    assert ff["overshoot"] < 0.03 and ff["final_error"] < 0.002 * max(1.0, ff["distance"])


@pytest.mark.parametrize("k", AXES, ids=C.JOINTS)
def test_staircase_at_velocity_limit(load_model, k: int) -> None:
    """gantry_env.robot's targets: a jump of VELOCITY_LIMIT * CONTROL_DT every control step.

    The servos settle within a control period, so each jump is a small step met at up to the force
    limit (never past it): the axis still moves at VELOCITY_LIMIT on average and stops on target.
    """
    m = load_model(C.SCENE_XML)
    d = mujoco.MjData(m)
    ax = Axes(m)
    reset_home(m, d)
    v = C.VELOCITY_LIMIT[k]
    q0 = d.qpos[ax.qpos[k]]
    sgn = step_direction(k, q0)
    distance = min(0.5 * (C.Q_UPPER[k] - C.Q_LOWER[k]) / 2, 0.6 * v)
    target = d.ctrl[ax.act].copy()
    target[k] = q0 + sgn * distance
    travel, force = [], []

    def log() -> None:
        travel.append(sgn * (d.qpos[ax.qpos[k]] - q0))
        force.append(abs(d.actuator_force[ax.act[k]]))

    t_move = distance / v
    step_toward(m, d, ax, target, t_move + 0.6, log, hold=C.FRAME_SKIP)
    x = np.array(travel)
    i1, i2 = int(0.25 * t_move / m.opt.timestep), int(0.75 * t_move / m.opt.timestep)
    mean_speed = (x[i2] - x[i1]) / ((i2 - i1) * m.opt.timestep)
    assert mean_speed == pytest.approx(v, rel=0.05), C.JOINTS[k]
    assert max(force) <= C.FORCE_LIMIT[k] * (1 + 1e-9)
    assert max(0.0, x.max() - distance) < 0.01 * distance and abs(x[-1] - distance) < 0.002
    assert not warnings_of(d)


# ----------------------------------------------------------------------------------------------
# gripper
# ----------------------------------------------------------------------------------------------
def ik_tcp_path(m: mujoco.MjModel, q_arm0: np.ndarray, offsets: list[np.ndarray]) -> np.ndarray:
    """Arm targets (n, 6) putting the tcp at its q_arm0 position + each world offset (3,), same
    orientation. Damped least squares on MuJoCo's own kinematics, clipped to the joint ranges."""
    d = mujoco.MjData(m)
    ax = Axes(m)
    arm_q, arm_v = ax.qpos[2:], ax.dof[2:]
    d.qpos[arm_q] = q_arm0
    mujoco.mj_kinematics(m, d)
    p0, R0 = d.site_xpos[ax.tcp].copy(), d.site_xmat[ax.tcp].reshape(3, 3).copy()
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    # The zero pose is stretched out (singular for vertical motion): start from a bent guess.
    q = np.asarray(q_arm0, float) + np.array([0.0, -0.2, 0.4, 0.0, -0.2, 0.0])
    out = []
    for off in offsets:
        for _ in range(30):
            d.qpos[arm_q] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            R = d.site_xmat[ax.tcp].reshape(3, 3)
            e_rot = 0.5 * sum(np.cross(R[:, i], R0[:, i]) for i in range(3))  # (3,) [rad]
            e = np.r_[p0 + off - d.site_xpos[ax.tcp], e_rot]  # (6,)
            mujoco.mj_jacSite(m, d, jp, jr, ax.tcp)
            J = np.r_[jp, jr][:, arm_v]  # (6, 6)
            q = np.clip(q + J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), e), C.ARM_LOWER, C.ARM_UPPER)
        assert np.linalg.norm(e[:3]) < 1e-4, f"IK missed {off}"
        out.append(q.copy())
    return np.array(out)


@pytest.mark.parametrize("hold", [1, C.FRAME_SKIP], ids=["ramp", "staircase"])
def test_gripper_picks_box_and_holds_it_at_full_gantry_speed(load_model, hold: int) -> None:
    m = load_model(PickAndPlace.name)
    d = mujoco.MjData(m)
    ax = Axes(m)
    obj = m.body(C.BODY_OBJECT).id
    obj_q = m.jnt_qposadr[m.joint(C.JOINT_OBJECT).id]
    # Arm straight down (zero pose, wrist turned so the fingers close along x), gripper open, box on
    # the floor between the fingers.
    q_arm = np.array([0.0, 0.0, 0.0, np.pi / 2, 0.0, 0.0])
    d.qpos[ax.qpos[2:]] = d.ctrl[ax.act[2:]] = q_arm
    d.qpos[ax.finger_qpos] = d.ctrl[ax.gripper] = C.HOME_FINGER
    mujoco.mj_forward(m, d)
    d.qpos[obj_q : obj_q + 7] = [*d.site_xpos[ax.tcp][:2], C.OBJECT_HALF_SIZE, 1, 0, 0, 0]
    mujoco.mj_forward(m, d)

    def rel() -> np.ndarray:  # (3,) [m] box centre - tcp, world frame
        return d.xpos[obj] - d.site_xpos[ax.tcp]

    pose0 = np.r_[0.0, 0.0, q_arm]  # (8,)
    step_toward(m, d, ax, pose0, 0.3)
    d.ctrl[ax.gripper] = C.FINGER_RANGE[0]  # close: squeezes with the force limit
    step_toward(m, d, ax, pose0, 0.5)
    grip = d.qpos[ax.finger_qpos]
    np.testing.assert_allclose(grip, C.OBJECT_HALF_SIZE, atol=0.002)  # the fingers stop on the box
    r_grasp = rel().copy()
    # Lift 3 cm straight up, then out and up to 9 cm, through IK waypoints (2 mm / 50 ms).
    offsets = [np.array([0, 0, z]) for z in np.linspace(0.002, 0.03, 15)]
    offsets += [np.array([0.1 * s, 0, 0.03 + 0.06 * s]) for s in np.linspace(0, 1, 40)[1:]]
    for q in ik_tcp_path(m, q_arm, offsets):
        step_toward(m, d, ax, np.r_[0.0, 0.0, q], 0.05)
    step_toward(m, d, ax, np.r_[0.0, 0.0, q], 0.3)
    assert d.xpos[obj][2] > C.OBJECT_HALF_SIZE + 0.08, "the box was not lifted"
    assert np.linalg.norm(rel() - r_grasp) < 0.005, "the box slipped while lifting"
    r_lift = rel().copy()
    # Gantry at full speed: girder_x and crab_y ramp at VELOCITY_LIMIT corner to corner, then stop.
    worst = [0.0]

    def log() -> None:
        worst[0] = max(worst[0], float(np.linalg.norm(rel() - r_lift)))

    for xy in ([0.9, 0.0], [0.9, 0.55], [-0.9, -0.55], [0.0, 0.0]):
        step_toward(m, d, ax, np.r_[xy, q], 2.5, log, hold=hold)
        np.testing.assert_allclose(d.qpos[ax.qpos[:2]], xy, atol=1e-3)
    # docs/kinematics.md: "it moves under 1 mm relative to the tcp" (0.6 mm on the ramp, 0.9 mm on the staircase)
    assert worst[0] < 0.001, f"the box moved {worst[0] * 1e3:.2f} mm relative to the tcp"
    assert np.linalg.norm(rel()) < 0.015  # still between the pads
    assert d.xpos[obj][2] > C.OBJECT_HALF_SIZE + 0.08, "the box fell"
    assert not warnings_of(d), warnings_of(d)
    # And it falls when the gripper opens: the grip, not an artefact, held it.
    d.ctrl[ax.gripper] = C.HOME_FINGER
    step_toward(m, d, ax, np.r_[0.0, 0.0, q], 1.0)
    assert d.xpos[obj][2] < C.OBJECT_HALF_SIZE + 0.005
