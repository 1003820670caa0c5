"""The v1 model's collisions (``assets/scene_v1.xml``, docs/collisions.md), in raw MuJoCo.

Proves that the v1 scene loads clean and holds ``home`` touching nothing; that every moving body and
every part of the frame carries named collision primitives; that the contact bitmasks pair exactly
the kinds of geoms that can meet; that each kind of pair (arm link and post, finger and beam, arm and
crab, arm and arm, finger and floor) makes contacts when posed into each other; that the excluded
pairs are the ones that touch at their joints; that the 2 kN girder drive pushing the arm into a post
at full speed presses nothing more than 5 mm into anything nor any joint past its range; and that 10 s
of random commands with the box stay clean.

The girder drive is not stopped by the model: the arm's servos (60 .. 80 N m) give way and the arm is
swept aside. Stopping is the command interface's job (docs/collisions.md, "A 2 kN drive against a
post"); :func:`test_hold_rule_stops_the_girder_at_the_post` runs that rule, emulated here.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import mujoco
import numpy as np
import pytest

from gantry_env.envs.robot import MAX_LEAD_STEPS, Q_REF_LOWER, Q_REF_UPPER
from gantry_env.envs.tasks.pick_and_place import add_box
from gantry_env.model import constants as C
from gantry_env.model import mjcf

PENETRATION_MAX = 0.005  # [m] deepest overlap allowed between two geoms
RANGE_SLACK = np.r_[0.005, 0.005, np.full(6, 0.02)]  # (8,) [m, m, rad] allowed excursion past a joint range
FILTERPARENT = int(mujoco.mjtDisableBit.mjDSBL_FILTERPARENT)
GEOM_PRIMITIVES = (int(mujoco.mjtGeom.mjGEOM_BOX), int(mujoco.mjtGeom.mjGEOM_CAPSULE))


# ----------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def v1_spec_path(assets_dir) -> str:  # noqa: ANN001
    return str(assets_dir / C.SCENE_V1_XML)


def v1_model(path: str, box: bool = False, edit: Callable[[mujoco.MjSpec], None] | None = None) -> mujoco.MjModel:
    """scene_v1.xml, with the pick-and-place box (``add_box``) if ``box``, edited by ``edit`` first."""
    spec = mujoco.MjSpec.from_file(path)
    if box:
        add_box(spec)
    if edit is not None:
        edit(spec)
    return spec.compile()


def warnings_of(d: mujoco.MjData) -> dict[str, int]:
    """The MuJoCo warnings raised so far, by name (empty when none)."""
    return {
        mujoco.mjtWarning(i).name: int(d.warning[i].number) for i in range(len(d.warning)) if d.warning[i].number > 0
    }


class Axes:
    """qpos addresses (8,), actuator ids (8,) of the axes and the gripper actuator, by name."""

    def __init__(self, m: mujoco.MjModel) -> None:
        self.qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in C.JOINTS])  # (8,)
        self.act = np.array([m.actuator(n).id for n in C.ACTUATORS])  # (8,)
        self.gripper = m.actuator(C.GRIPPER_ACTUATOR).id


def robot_bodies(m: mujoco.MjModel) -> set[int]:
    """Ids of the moving robot: the girder and everything under it."""
    girder = m.body(C.BODY_GIRDER).id
    return {b for b in range(m.nbody) if m.body_rootid[b] == girder}


def frame_bodies(m: mujoco.MjModel) -> set[int]:
    """Ids of the frame's static bodies (welded to the world, the world itself excluded)."""
    return {b for b in range(1, m.nbody) if m.body_weldid[b] == 0}


def is_collision_geom(m: mujoco.MjModel, g: int) -> bool:
    return bool(m.geom_contype[g] or m.geom_conaffinity[g])


def touching(m: mujoco.MjModel, d: mujoco.MjData) -> dict[frozenset[str], float]:
    """Body pairs in contact now -> their deepest contact distance [m] (negative: overlap)."""
    out: dict[frozenset[str], float] = {}
    for i in range(d.ncon):
        c = d.contact[i]
        pair = frozenset((m.body(m.geom_bodyid[c.geom1]).name, m.body(m.geom_bodyid[c.geom2]).name))
        out[pair] = min(out.get(pair, np.inf), c.dist)
    return out


def deepest(m: mujoco.MjModel, d: mujoco.MjData) -> tuple[float, str]:
    """Deepest overlap of any two geoms now [m] (0 when none) and the pair's names."""
    worst, names = 0.0, ""
    for i in range(d.ncon):
        c = d.contact[i]
        if -c.dist > worst:
            worst, names = -c.dist, f"{m.geom(c.geom1).name} / {m.geom(c.geom2).name}"
    return worst, names


def range_excess(q: np.ndarray) -> np.ndarray:
    """(8,) [m, rad] how far each axis is past its range (0 inside)."""
    return np.maximum(0.0, np.maximum(np.asarray(C.Q_LOWER) - q, q - np.asarray(C.Q_UPPER)))


def pose(m: mujoco.MjModel, d: mujoco.MjData, q: np.ndarray) -> None:
    """Home keyframe (fingers open), then the 8 axes at ``q`` and servo targets on them; mj_forward."""
    ax = Axes(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(C.KEYFRAME_HOME).id)
    d.qpos[ax.qpos] = q
    d.ctrl[ax.act] = q
    mujoco.mj_forward(m, d)


# ----------------------------------------------------------------------------------------------
# the files
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("box", [False, True], ids=["scene", "scene+box"])
def test_v1_scene_loads_and_holds_home_without_warnings(v1_spec_path: str, box: bool) -> None:
    m = v1_model(v1_spec_path, box)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(C.KEYFRAME_HOME).id)
    mujoco.mj_step(m, d, nstep=400)  # 1 s
    assert not warnings_of(d), warnings_of(d)
    robot = robot_bodies(m)
    robot_contacts = [p for p in touching(m, d) if any(m.body(n).id in robot for n in p)]
    assert not robot_contacts, f"the robot touches something at home: {robot_contacts}"
    assert np.isfinite(d.qpos).all()


def test_v1_scene_includes_the_v1_robot(assets_dir) -> None:  # noqa: ANN001
    assert f'<include file="{C.GANTRY_V1_XML}"/>' in (assets_dir / C.SCENE_V1_XML).read_text()
    assert C.GANTRY_V1_XML in mjcf.FILES and C.SCENE_V1_XML in mjcf.FILES  # written and checked with the rest


# ----------------------------------------------------------------------------------------------
# collision geometry
# ----------------------------------------------------------------------------------------------
def test_every_body_has_named_collision_primitives(v1_spec_path: str) -> None:
    """Every moving body but the girder (out of everything's reach, below) and every frame part collide.

    Collision geoms are boxes or capsules in group 3, named ``*_collision`` (the pads: ``*_pad``).
    """
    m = v1_model(v1_spec_path)
    with_collision = {m.geom_bodyid[g] for g in range(m.ngeom) if is_collision_geom(m, g)}
    names = lambda ids: sorted(m.body(b).name for b in ids)  # noqa: E731
    missing = robot_bodies(m) - with_collision - {m.body(C.BODY_GIRDER).id}
    assert not missing, f"robot bodies without a collision geom: {names(missing)}"
    assert m.body(C.BODY_GIRDER).id not in with_collision
    frame_geoms = {m.geom(g).name for g in range(m.ngeom) if m.geom_bodyid[g] in frame_bodies(m)}
    posts = [f"post_{sx}_{sy}" for sx in ("px", "nx") for sy in ("py", "ny")]
    for part in (*posts, "runway_py", "runway_ny", "cross_px", "cross_nx"):
        assert f"{part}_collision" in frame_geoms, part
    for g in range(m.ngeom):
        if not is_collision_geom(m, g) or m.geom_bodyid[g] == 0:  # the floor is the scene's
            continue
        name = m.geom(g).name
        assert name.endswith(("_collision", "_pad")), name
        assert m.geom_group[g] == 3, name
        assert int(m.geom_type[g]) in GEOM_PRIMITIVES, name


# Which kinds of geoms can meet: the body each kind's geoms sit on. docs/collisions.md's table.
KINDS = {
    "floor": ("world",),
    "object": (C.BODY_OBJECT,),
    "post": ("frame_posts_px", "frame_posts_nx"),
    "beam": ("frame_beams",),
    "crab": (C.BODY_CRAB,),
    "proximal": ("base_column", "link1", "link2", "link3"),
    "distal": ("link4", "link5", "link6", C.GRIPPER_BODY),
    "hand": ("finger_left_link", "finger_right_link"),
}
MEET = {  # the pairs of kinds that are tested; every other pair never is
    frozenset(p)
    for p in [
        ("floor", "object"),
        ("floor", "hand"),
        *(("object", k) for k in KINDS if k != "floor"),
        ("post", "proximal"),
        ("post", "distal"),
        ("post", "hand"),
        ("beam", "hand"),
        ("crab", "distal"),
        ("crab", "hand"),
        ("proximal", "proximal"),
        ("proximal", "distal"),
        ("proximal", "hand"),
        ("distal", "distal"),
        ("distal", "hand"),
        ("hand", "hand"),
    ]
}


def test_bitmasks_pair_only_what_can_meet(v1_spec_path: str) -> None:
    """MuJoCo's rule (contype_1 & conaffinity_2) | (contype_2 & conaffinity_1) on every pair of kinds.

    The frame never tests the floor or itself, the crab neither the frame nor the floor, the arm
    links (all but the fingers) neither the floor nor the beams, the proximal links not the crab; an
    object (a task's, with contype 1, conaffinity 3) meets everything.
    """
    m = v1_model(v1_spec_path, box=True)
    kind_of: dict[int, str] = {}
    for kind, bodies in KINDS.items():
        for b in bodies:
            for g in range(m.body_geomadr[m.body(b).id], m.body_geomadr[m.body(b).id] + m.body_geomnum[m.body(b).id]):
                if is_collision_geom(m, g):
                    kind_of[g] = kind
    unclassified = [m.geom(g).name for g in range(m.ngeom) if is_collision_geom(m, g) and g not in kind_of]
    assert not unclassified, unclassified
    box = m.geom(C.GEOM_OBJECT).id
    assert (m.geom_contype[box], m.geom_conaffinity[box]) == (C.OBJECT_CONTYPE, C.OBJECT_CONAFFINITY)
    wrong = []
    for g1, g2 in itertools.combinations_with_replacement(sorted(kind_of), 2):
        k = frozenset((kind_of[g1], kind_of[g2]))
        if g1 == g2 and k != frozenset(("object",)):
            continue  # a geom never meets itself; object-object stands for two objects
        meets = bool((m.geom_contype[g1] & m.geom_conaffinity[g2]) or (m.geom_contype[g2] & m.geom_conaffinity[g1]))
        if meets != (k in MEET):
            wrong.append(f"{m.geom(g1).name} / {m.geom(g2).name}: {'tested' if meets else 'not tested'}")
    assert not wrong, wrong


# ----------------------------------------------------------------------------------------------
# pairs that meet
# ----------------------------------------------------------------------------------------------
# Poses (girder_x, crab_y, joint1..joint6) that put a body of each kind into another, found once by
# sampling; the test checks that MuJoCo reports the overlap.
PLACED = {
    "link3_post": ("link3", "frame_posts_nx", [-0.944, -0.576, 1.996, 1.438, -0.179, 0.952, -0.686, 1.507]),
    "link4_post": ("link4", "frame_posts_px", [0.935, -0.561, 1.17, 1.558, -0.233, -2.048, -0.548, -1.972]),
    "link5_post": ("link5", "frame_posts_px", [0.931, 0.546, 1.935, -0.806, -0.637, 0.013, -0.965, 1.365]),
    "gripper_post": (C.GRIPPER_BODY, "frame_posts_px", [0.918, 0.502, 2.377, -0.737, -1.379, 1.732, 0.315, -1.642]),
    "finger_beam": ("finger_left_link", "frame_beams", [0.807, 0.559, -2.553, 1.56, 1.2, -2.404, 0.422, -1.389]),
    "link5_crab": ("link5", C.BODY_CRAB, [-0.294, 0.141, -0.885, 1.488, 1.528, 0.72, -0.044, -0.128]),
    "gripper_crab": (C.GRIPPER_BODY, C.BODY_CRAB, [0.35, -0.425, -2.235, 1.485, 1.449, -2.85, -1.118, -0.374]),
    "gripper_column": (C.GRIPPER_BODY, "base_column", [0.0, 0.0, -1.159, 1.546, 1.532, -1.564, -1.494, -1.236]),
    "finger_column": ("finger_right_link", "base_column", [0.415, -0.243, 0.402, -1.181, -1.558, 1.641, -1.476, 1.839]),
    "finger_floor": ("finger_left_link", "world", [0.202, 0.035, -0.86, -0.006, 0.01, -0.815, 0.464, -1.208]),
}


@pytest.mark.parametrize("case", sorted(PLACED))
def test_pairs_touch_when_placed_in_contact(v1_spec_path: str, case: str) -> None:
    body1, body2, q = PLACED[case]
    m = v1_model(v1_spec_path)
    d = mujoco.MjData(m)
    q_arr = np.array(q)
    assert np.all(q_arr >= C.Q_LOWER) and np.all(q_arr <= C.Q_UPPER)  # a pose the robot can take
    pose(m, d, q_arr)
    dist = touching(m, d).get(frozenset((body1, body2)))
    assert dist is not None and dist < 0, f"{body1} / {body2} posed into each other, contacts: {touching(m, d)}"


def test_nothing_reaches_the_girder(v1_spec_path: str) -> None:
    """The girder has no collision geometry because nothing under it reaches it: over 20,000 random
    arm poses the highest point of the arm's collision geoms stays 20 mm below its underside."""
    m = v1_model(v1_spec_path)
    d = mujoco.MjData(m)
    ax = Axes(m)
    arm = [g for g in range(m.ngeom) if is_collision_geom(m, g) and m.geom_bodyid[g] in robot_bodies(m)]
    arm = [g for g in arm if m.geom_bodyid[g] != m.body(C.BODY_CRAB).id]
    underside = C.FRAME_HEIGHT  # [m] the girder's beam and end trucks sit on the runway beams
    rng = np.random.default_rng(0)
    top = 0.0
    for q in rng.uniform(C.ARM_LOWER, C.ARM_UPPER, size=(20_000, 6)):
        d.qpos[ax.qpos[2:]] = q
        mujoco.mj_kinematics(m, d)
        for g in arm:
            R = d.geom_xmat[g].reshape(3, 3)
            s = m.geom_size[g]
            if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
                half_z = np.abs(R[2]) @ s  # [m] the box's vertical half extent
            else:  # capsule: radius + half length along its axis
                half_z = s[0] + abs(R[2, 2]) * s[1]
            top = max(top, d.geom_xpos[g][2] + half_z)
    assert top < underside - 0.02, f"the arm reaches {top:.3f} m, the girder's underside is at {underside:.3f} m"
    assert top > C.FRAME_HEIGHT - 2 * C.BEAM_SIZE  # and it does reach the beams (0.583 m): they collide


# ----------------------------------------------------------------------------------------------
# excluded pairs
# ----------------------------------------------------------------------------------------------
def test_excludes_are_the_pairs_that_always_touch(v1_spec_path: str) -> None:
    """Each excluded pair's collision geoms touch or overlap at home (the fingers: closed); with
    MuJoCo's parent filter off the list alone leaves the arm free of self-contacts, and without it
    the arm touches itself."""
    m = v1_model(v1_spec_path)
    d = mujoco.MjData(m)
    excluded = {frozenset((m.body(int(s) >> 16).name, m.body(int(s) & 0xFFFF).name)) for s in m.exclude_signature}
    expected = {frozenset(p) for p in mjcf.V1_EXCLUDES} | {frozenset(("finger_left_link", "finger_right_link"))}
    assert excluded == expected
    pose(m, d, np.array(C.HOME_QPOS))
    d.qpos[[m.jnt_qposadr[m.joint(n).id] for n in C.FINGER_JOINTS]] = C.FINGER_RANGE[0]  # closed
    mujoco.mj_forward(m, d)
    for pair in expected:
        b1, b2 = (m.body(n).id for n in pair)
        g1s = [g for g in range(m.ngeom) if m.geom_bodyid[g] == b1 and is_collision_geom(m, g)]
        g2s = [g for g in range(m.ngeom) if m.geom_bodyid[g] == b2 and is_collision_geom(m, g)]
        gap = min(mujoco.mj_geomDistance(m, d, g1, g2, 0.1, None) for g1 in g1s for g2 in g2s)
        assert gap <= 1e-6, f"{sorted(pair)} are {gap * 1e3:.1f} mm apart at home: no need to exclude them"

    robot = robot_bodies(m)

    def self_contacts(model: mujoco.MjModel) -> set[frozenset[str]]:
        model.opt.disableflags |= FILTERPARENT
        data = mujoco.MjData(model)
        pose(model, data, np.array(C.HOME_QPOS))
        return {p for p in touching(model, data) if all(model.body(n).id in robot for n in p)}

    assert not self_contacts(v1_model(v1_spec_path))

    def drop_excludes(spec: mujoco.MjSpec) -> None:
        for e in list(spec.excludes):
            spec.delete(e)

    unexcluded = self_contacts(v1_model(v1_spec_path, edit=drop_excludes))
    assert unexcluded and unexcluded <= expected, unexcluded


def test_excluded_pairs_never_touch(v1_spec_path: str) -> None:
    """2,000 random poses of the whole robot: contacts, never between an excluded pair."""
    m = v1_model(v1_spec_path)
    d = mujoco.MjData(m)
    ax = Axes(m)
    excluded = {frozenset(p) for p in mjcf.V1_EXCLUDES}
    rng = np.random.default_rng(1)
    seen = 0
    for q in rng.uniform(C.Q_LOWER, C.Q_UPPER, size=(2_000, 8)):
        d.qpos[ax.qpos] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        pairs = set(touching(m, d))
        seen += len(pairs)
        assert not pairs & excluded, pairs & excluded
    assert seen > 0  # the poses do make contacts


# ----------------------------------------------------------------------------------------------
# a 2 kN drive against a post
# ----------------------------------------------------------------------------------------------
# Arm poses (joint1..joint6) and crab_y that a girder run from x = 0.5 m to its +0.95 m end drives
# into a post, found once by sampling (the worst penetration and the worst wrist-limit blow of 300).
PUSHES = {
    "pads_first": ([0.728, 1.095, -0.498, -0.857, 0.241, 1.575], -0.544),
    "forearm_first": ([-1.11, 1.169, 0.254, -0.171, 0.816, -2.803], 0.574),
    "wrist_first": ([2.303, -1.024, -0.701, 0.772, -1.216, -2.138], 0.595),
    "wrist_to_limit": ([2.474, -1.28, 0.501, 0.361, -0.457, -2.85], 0.517),
}


def girder_run(
    m: mujoco.MjModel, q_arm: list[float], crab_y: float, seconds: float, hold: bool = False
) -> dict[str, float]:
    """The girder's target ramps at full speed from x = 0.5 m to its range end, kept within
    MAX_LEAD_STEPS full-speed steps of the measured girder (as gantry_env.envs.robot does), the other
    axes hold. hold: the command-side rule of docs/collisions.md, emulated: from the first control
    step that sees a robot-frame contact opposing +x, the girder's target is held where it is."""
    d = mujoco.MjData(m)
    ax = Axes(m)
    pose(m, d, np.r_[0.5, crab_y, q_arm])
    assert not touching(m, d), "the run must start clear of the frame"
    frame, robot = frame_bodies(m), robot_bodies(m)
    dq = C.VELOCITY_LIMIT[0] * C.CONTROL_DT  # [m] full-speed step
    ref, held = 0.5, False
    out = {"penetration": 0.0, "excess": 0.0, "force_in_contact": 0.0, "x_contact": np.nan}
    for _ in range(int(round(seconds / C.CONTROL_DT))):
        x = d.qpos[ax.qpos[0]]
        if hold and not held:
            for i in range(d.ncon):
                c = d.contact[i]
                b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
                normal = c.frame[:3] if b1 in frame else -c.frame[:3]  # frame -> robot
                if {b1, b2} & frame and {b1, b2} & robot and normal[0] < 0:
                    held, ref = True, x
        if not held:
            ref = min(ref + dq, C.Q_UPPER[0])
            ref = float(np.clip(ref, x - MAX_LEAD_STEPS * dq, x + MAX_LEAD_STEPS * dq))
        d.ctrl[ax.act[0]] = ref
        for _ in range(C.FRAME_SKIP):
            mujoco.mj_step(m, d)
            in_contact = any(
                {m.geom_bodyid[d.contact[i].geom1], m.geom_bodyid[d.contact[i].geom2]} & frame for i in range(d.ncon)
            )
            if in_contact:
                if np.isnan(out["x_contact"]):
                    out["x_contact"] = float(d.qpos[ax.qpos[0]])
                out["force_in_contact"] = max(out["force_in_contact"], abs(float(d.actuator_force[ax.act[0]])))
            out["penetration"] = max(out["penetration"], deepest(m, d)[0])
            out["excess"] = max(out["excess"], float(np.max(range_excess(d.qpos[ax.qpos]) / RANGE_SLACK)))
    assert not warnings_of(d), warnings_of(d)
    assert np.isfinite(d.qpos).all()
    out["x_end"] = float(d.qpos[ax.qpos[0]])
    return out


@pytest.mark.parametrize("case", sorted(PUSHES))
def test_full_speed_girder_push_into_a_post(v1_spec_path: str, case: str) -> None:
    """At full speed, the drive free to push with up to 2 kN (its target up to MAX_LEAD_STEPS ahead,
    kp x lead > 2 kN): nothing sinks more than 5 mm into anything, no joint goes past its range by
    more than 5 mm / 0.02 rad. The arm gives way (its servos are back-driven) at 0.7 .. 2 kN."""
    m = v1_model(v1_spec_path)
    kp = m.actuator_gainprm[m.actuator("girder_x").id, 0]  # [N/m]
    assert kp * MAX_LEAD_STEPS * C.VELOCITY_LIMIT[0] * C.CONTROL_DT > C.FORCE_LIMIT[0]
    r = girder_run(m, *PUSHES[case], seconds=1.5)
    assert not np.isnan(r["x_contact"]), "the arm never met the post"
    assert r["force_in_contact"] >= 0.25 * C.FORCE_LIMIT[0], f"a brush, not a push: {r['force_in_contact']:.0f} N"
    assert r["penetration"] <= PENETRATION_MAX, f"{r['penetration'] * 1e3:.2f} mm"
    assert r["excess"] <= 1.0, f"a joint went {r['excess']:.2f} x its allowance past its range"


def test_hold_rule_stops_the_girder_at_the_post(v1_spec_path: str) -> None:
    """The arm stretched out toward a post (forearm first): the model alone lets the drive sweep the
    arm aside; with the command-side hold rule the girder stops within 5 cm of the first contact."""
    m = v1_model(v1_spec_path)
    stretched = ([-0.35, np.pi / 2, 0.0, 0.0, 0.0, 0.0], C.CRAB_Y_RANGE[1])
    free = girder_run(m, *stretched, seconds=1.5)
    held = girder_run(m, *stretched, seconds=1.5, hold=True)
    assert free["x_end"] > free["x_contact"] + 0.2  # swept aside: the girder ran on to its range end
    assert held["x_end"] < held["x_contact"] + 0.05
    assert held["penetration"] <= PENETRATION_MAX and held["excess"] <= 1.0


# ----------------------------------------------------------------------------------------------
# random commands
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 3])
def test_random_commands_with_the_box_stay_clean(v1_spec_path: str, seed: int) -> None:
    """10 s of random servo targets as the command interface sends them in joints control (each axis
    target moves by up to its full-speed step, within MAX_LEAD_STEPS of the joint, within the target
    range; a new random action every 5 control steps), the box on the floor."""
    m = v1_model(v1_spec_path, box=True)
    d = mujoco.MjData(m)
    ax = Axes(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(C.KEYFRAME_HOME).id)
    box, box_geom = m.body(C.BODY_OBJECT).id, m.geom(C.GEOM_OBJECT).id
    robot, frame = robot_bodies(m), frame_bodies(m)
    rng = np.random.default_rng(seed)
    dq = np.asarray(C.VELOCITY_LIMIT) * C.CONTROL_DT  # (8,) [m, rad]
    worst, worst_pair, excess, box_low, robot_touched = 0.0, "", 0.0, np.inf, 0
    a = np.zeros(9)
    for k in range(int(round(10.0 / C.CONTROL_DT))):
        if k % 5 == 0:
            a = rng.uniform(-1.0, 1.0, 9)
        q = d.qpos[ax.qpos]
        ref = np.clip(d.ctrl[ax.act] + a[:8] * dq, q - MAX_LEAD_STEPS * dq, q + MAX_LEAD_STEPS * dq)
        d.ctrl[ax.act] = np.clip(ref, Q_REF_LOWER, Q_REF_UPPER)
        d.ctrl[ax.gripper] = np.clip(
            d.ctrl[ax.gripper] + a[8] * C.GRIPPER_VELOCITY_LIMIT * C.CONTROL_DT, *C.FINGER_RANGE
        )
        for _ in range(C.FRAME_SKIP):
            mujoco.mj_step(m, d)
            pen, names = deepest(m, d)
            if pen > worst:
                worst, worst_pair = pen, names
            excess = max(excess, float(np.max(range_excess(d.qpos[ax.qpos]) / RANGE_SLACK)))
            corners = d.geom_xpos[box_geom][2] - np.abs(d.geom_xmat[box_geom].reshape(3, 3)[2]) @ m.geom_size[box_geom]
            box_low = min(box_low, corners)
            for i in range(d.ncon):
                b = {m.geom_bodyid[d.contact[i].geom1], m.geom_bodyid[d.contact[i].geom2]}
                robot_touched += bool(b & robot) and bool(b & (robot | frame | {0, box}))
    assert np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()
    assert not warnings_of(d), warnings_of(d)
    assert worst <= PENETRATION_MAX, f"{worst * 1e3:.2f} mm: {worst_pair}"
    assert excess <= 1.0, f"a joint went {excess:.2f} x its allowance past its range"
    assert box_low >= -PENETRATION_MAX, f"the box's lowest corner went {-box_low * 1e3:.1f} mm into the floor"
    assert robot_touched > 0  # the commands did drive the robot into something
