"""Named accessors over a MuJoCo model/data pair of the gantry scenes.

Every index into ``qpos``/``qvel``/``ctrl``/``site_xpos`` the library uses is looked up here, once,
by the names in :mod:`gantry_env.constants`; nothing else in the library indexes MuJoCo arrays by
number.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from gantry_env.errors import GantryModelError
from gantry_env.model import constants as C

FloatArray = NDArray[np.float64]


def _id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(model, obj, name)
    if i < 0:
        kind = mujoco.mju_type2Str(obj) if hasattr(mujoco, "mju_type2Str") else str(obj)
        raise GantryModelError(f"the MuJoCo model has no {kind} named {name!r}")
    return int(i)


class GantrySim:
    """Index tables and typed views for one model (robot joints, actuators, sites, optional box)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model = model
        self.data = data
        J = mujoco.mjtObj.mjOBJ_JOINT
        A = mujoco.mjtObj.mjOBJ_ACTUATOR
        S = mujoco.mjtObj.mjOBJ_SITE
        jids = [_id(model, J, n) for n in C.JOINTS]
        self.qpos_adr = np.array([model.jnt_qposadr[j] for j in jids])  # (8,)
        self.dof_adr = np.array([model.jnt_dofadr[j] for j in jids])  # (8,)
        fids = [_id(model, J, n) for n in C.FINGER_JOINTS]
        self.finger_qpos_adr = np.array([model.jnt_qposadr[j] for j in fids])  # (2,)
        self.act_ids = np.array([_id(model, A, n) for n in C.ACTUATORS])  # (8,)
        self.gripper_act = _id(model, A, C.GRIPPER_ACTUATOR)
        self.site_target = _id(model, S, C.SITE_TARGET)
        self.site_tcp = _id(model, S, C.SITE_TCP)
        # The 8 axis actuators and the gripper are contiguous in the generated model: use slices
        # (views, no copies) when that holds, index arrays otherwise.
        self._q_slice = _as_slice(self.qpos_adr)
        self._v_slice = _as_slice(self.dof_adr)
        self._u_slice = _as_slice(self.act_ids)
        self.has_object = mujoco.mj_name2id(model, J, C.JOINT_OBJECT) >= 0
        if self.has_object:
            oj = _id(model, J, C.JOINT_OBJECT)
            self.obj_qpos = slice(int(model.jnt_qposadr[oj]), int(model.jnt_qposadr[oj]) + 7)
            self.obj_qvel = slice(int(model.jnt_dofadr[oj]), int(model.jnt_dofadr[oj]) + 6)
        self.key_home = _id(model, mujoco.mjtObj.mjOBJ_KEY, C.KEYFRAME_HOME)
        # Robot geoms (every body under the girder) and geoms of static bodies other than the world
        # body (the frame, a task's fixed obstacles; not the floor): the pairs the drives' hold rule reads.
        girder = _id(model, mujoco.mjtObj.mjOBJ_BODY, C.BODY_GIRDER)
        body_of = model.geom_bodyid  # (ngeom,)
        self.robot_geom = model.body_rootid[body_of] == girder  # (ngeom,) bool
        self.static_geom = (model.body_weldid[body_of] == 0) & (body_of != 0)  # (ngeom,) bool
        # (ngeom, ngeom) bool: a robot geom with a static one, either way round (the hold rule's pairs)
        self._robot_static_pair = np.outer(self.robot_geom, self.static_geom) | np.outer(
            self.static_geom, self.robot_geom
        )
        self._kin_data = mujoco.MjData(model)  # scratch: MuJoCo's kinematics at another configuration
        self._jac = np.zeros((6, model.nv))  # (6, nv) [v; w] rows of mj_jacSite

    # --- robot state -----------------------------------------------------------------------
    @property
    def q(self) -> FloatArray:  # (8,) [m, m, rad x 6]
        return self.data.qpos[self._q_slice]

    @property
    def qd(self) -> FloatArray:  # (8,)
        return self.data.qvel[self._v_slice]

    @property
    def q_ref(self) -> FloatArray:  # (8,) the position servos' targets (ctrl)
        return self.data.ctrl[self._u_slice]

    def set_q_ref(self, q_ref: FloatArray) -> None:
        self.data.ctrl[self._u_slice] = q_ref

    @property
    def finger_q(self) -> FloatArray:  # (2,) [m] each finger's distance from the centre line
        return self.data.qpos[self.finger_qpos_adr]

    @property
    def gripper_ref(self) -> float:
        return float(self.data.ctrl[self.gripper_act])

    def set_gripper_ref(self, value: float) -> None:
        self.data.ctrl[self.gripper_act] = value

    # --- object -------------------------------------------------------------------------------
    @property
    def object_qpos(self) -> FloatArray:  # (7,) position [m] + quaternion (w, x, y, z)
        return self.data.qpos[self.obj_qpos]

    @property
    def object_qvel(self) -> FloatArray:  # (6,) linear [m/s] (world) + angular [rad/s]
        return self.data.qvel[self.obj_qvel]

    def set_object_pose(self, pos: FloatArray, quat: FloatArray = (1.0, 0.0, 0.0, 0.0)) -> None:  # type: ignore[assignment]
        self.data.qpos[self.obj_qpos] = np.concatenate([pos, quat])
        self.data.qvel[self.obj_qvel] = 0.0

    # --- markers --------------------------------------------------------------------------------
    def set_target_marker(self, pos: FloatArray) -> None:
        self.model.site_pos[self.site_target] = pos

    def reset_home(self) -> None:
        """qpos, qvel, ctrl of the ``home`` keyframe (the object stays where the model puts it)."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.key_home)

    # --- kinematics ---------------------------------------------------------------------------
    def tcp_pose_and_jacobian(self, q: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
        """MuJoCo's kinematics of the ``tcp`` site: (T_world_tcp (4, 4), world Jacobian [v; w] (6, 8)).

        At the measured state (``q`` None: the env's own data, whose positions it brings up to date) or
        at the robot configuration ``q`` (8,) (a scratch copy of the data). The model is built from
        the same DH table as :mod:`gantry_env.kinematics`; both agree to ~1e-15 (tests/test_kinematics.py).
        """
        m = self.model
        if q is None:
            d = self.data
        else:
            d = self._kin_data
            d.qpos[self._q_slice] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        jac = self._jac
        mujoco.mj_jacSite(m, d, jac[:3], jac[3:], self.site_tcp)
        T = np.empty((4, 4))
        T[:3, :3] = d.site_xmat[self.site_tcp].reshape(3, 3)
        T[:3, 3] = d.site_xpos[self.site_tcp]
        T[3] = (0.0, 0.0, 0.0, 1.0)
        return T, jac[:, self._v_slice].copy()

    def static_contact_normals(self) -> FloatArray:
        """(n, 3) unit normals, pointing from a static body towards the robot, of the robot's contacts
        with static bodies other than the world body (the frame, fixed obstacles; not the floor)."""
        d = self.data
        n = d.ncon
        if n == 0:
            return np.zeros((0, 3))
        g = d.contact.geom[:n]  # (n, 2)
        keep = self._robot_static_pair[g[:, 0], g[:, 1]]  # (n,) bool
        if not keep.any():
            return np.zeros((0, 3))
        normal = d.contact.frame[:n, :3][keep]  # (k, 3) MuJoCo's normal points from geom1 to geom2
        return np.where(self.robot_geom[g[keep, 0]][:, None], -normal, normal)

    def warnings(self) -> dict[str, int]:
        """MuJoCo's warning counters that are non-zero, by name."""
        out = {}
        for i, w in enumerate(self.data.warning):
            if w.number:
                out[mujoco.mjtWarning(i).name] = int(w.number)
        return out


def _as_slice(idx: NDArray[np.int_]) -> slice | NDArray[np.int_]:
    if len(idx) and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx
