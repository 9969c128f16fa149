r"""Pinocchio implementation of :class:`~momentum_wbc.model.base.RobotModel`.

One :meth:`PinocchioRobot.update` per control tick computes every rigid-body quantity the observer, the planner
and the WBC need, each once:

* ``computeAllTerms``: mass matrix (armature included), nonlinear effects, gravity, joint Jacobians, CoM and
  its Jacobian, centroidal map and its time variation ``dAg/dt`` (whose linear rows give ``dJ_com/dt`` for
  ``dT/dt``), and the joint accelerations at zero generalized acceleration (the ``Jdot v`` terms);
* ``computeCoriolisMatrix``: the Coriolis matrix ``C`` with ``dM/dt = C + C^T`` (the property of eq 7), on first
  access to :attr:`PinocchioRobot.C` or :attr:`PinocchioRobot.C_c` after an update (the WBC does not need it).

Pinocchio versions whose ``computeAllTerms`` leaves ``dAg`` or the accelerations out (checked once per robot)
get ``computeCentroidalMapTimeVariation`` and ``forwardKinematics(q, v, 0)`` as well. The contact points are
rigid on their feet, so their positions, Jacobians and drifts follow from the two feet's in a few array
operations (no per-point Pinocchio calls).

With Numba (see :mod:`momentum_wbc._jit`), everything after the Pinocchio calls runs as one compiled kernel
(:func:`momentum_wbc.model._kernels.model_update`), which also reads the feet from Pinocchio's joint quantities
instead of calling the frame functions; the NumPy methods here are the reference it is tested against.

CoM coordinates (paper eq 3): ``nu = T v = [xdot_c, omega_c, qdot]`` with

.. math::

    T = \\begin{bmatrix} J_{com,b} & J_{com,j} \\\\ [0 \\; R] & 0 \\\\ 0 & I \\end{bmatrix},

where ``J_com`` is the CoM Jacobian (world frame) and ``R`` the base rotation, so that ``omega_c`` is the base
angular velocity in world axes. Eq 4 follows as ``M_c = T^-T M T^-1``,
``C_c = T^-T (C - M T^-1 dT/dt) T^-1`` and ``G_c = T^-T g = [m g_vec, 0, 0]`` (gravity acts on the CoM rows only).
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pinocchio as pin

from .._jit import use_jit
from .._validation import as_vector
from ..exceptions import FrameNotFound, InputError, JointNotFound
from ._kernels import (
    NARROW_FIELDS,
    WIDE_FIELDS,
    buffer_layout,
    coriolis_c,
    field_shapes,
    load_state,
    model_update,
    state_norm,
)
from .base import FEET, RobotConfig

LOGGER = logging.getLogger(__name__)

#: Relative tolerance on the quaternion norm of ``q[3:7]`` (larger errors raise, smaller are normalized).
QUATERNION_NORM_TOLERANCE = 1e-3


CONTACT_SUFFIX = "_contact"


def contact_frame_name(model: pin.Model, point_name: str) -> str:
    """Name of the frame :func:`build_pinocchio_model` added for a contact point (suffixed if taken)."""
    suffixed = f"{point_name}{CONTACT_SUFFIX}"
    return suffixed if model.existFrame(suffixed) else point_name


def build_pinocchio_model(config: RobotConfig) -> pin.Model:
    """Build the floating-base leg model of a robot from its URDF.

    Joints not in ``config.leg_joints`` are locked at ``config.locked_joints`` (default 0) with
    ``pinocchio.buildReducedModel``, so their masses stay in the model as rigid parts of their parent. Contact
    point frames are added to the foot frames. Armature is set from the config.

    Raises:
        JointNotFound: a leg or locked joint is not in the URDF.
        FrameNotFound: a foot frame is not in the URDF.
    """
    full = pin.buildModelFromUrdf(config.urdf_path, pin.JointModelFreeFlyer())
    names = list(full.names)
    for jn in list(config.leg_joints) + list(config.locked_joints):
        if jn not in names:
            raise JointNotFound(jn, names[2:])
    lock_ids = []
    q_ref = pin.neutral(full)
    for jid in range(2, full.njoints):
        name = full.names[jid]
        if name in config.leg_joints:
            continue
        lock_ids.append(jid)
        if full.joints[jid].nq == 1:
            q_ref[full.joints[jid].idx_q] = config.locked_joints.get(name, 0.0)
    model = pin.buildReducedModel(full, lock_ids, q_ref) if lock_ids else full
    # Joint order in the reduced model follows the URDF tree; the config order is mapped by name elsewhere.
    for foot in FEET:
        fname = config.foot_frames[foot]
        if not model.existFrame(fname):
            raise FrameNotFound(fname, [f.name for f in model.frames])
    for cp in config.contact_points:
        foot_id = model.getFrameId(config.foot_frames[cp.foot])
        foot_frame = model.frames[foot_id]
        placement = foot_frame.placement * pin.SE3(np.eye(3), np.asarray(cp.offset, dtype=float))
        name = cp.name if not model.existFrame(cp.name) else f"{cp.name}{CONTACT_SUFFIX}"
        model.addFrame(pin.Frame(name, foot_frame.parentJoint, foot_id, placement, pin.FrameType.OP_FRAME))
    arm = np.broadcast_to(np.asarray(config.armature, dtype=float), (len(config.leg_joints),))
    armature = np.zeros(model.nv)
    for k, jn in enumerate(config.leg_joints):
        armature[model.joints[model.getJointId(jn)].idx_v] = arm[k]
    model.armature = armature
    if model.nv - 6 != len(config.leg_joints):
        raise InputError(f"config.leg_joints has {len(config.leg_joints)} joints but the model has {model.nv - 6}")
    return model


class PinocchioRobot:
    """Floating-base biped on Pinocchio: the library's default :class:`RobotModel`.

    The velocity ordering is Pinocchio's: ``v = [v_base, omega_base, qdot]`` with base quantities in the base
    frame and ``qdot`` in the model's (URDF tree) joint order, listed in :attr:`joint_names`; per-joint config
    arrays given in ``config.leg_joints`` order are permuted to it once, here.

    Every array attribute is preallocated and updated in place by :meth:`update` (the compiled path holds
    references to them: assign into them, do not rebind them).

    Args:
        config: the robot's :class:`RobotConfig`.
        jit: compiled kernels for :meth:`update` and :attr:`C_c` (None: when Numba is available, see
            :func:`momentum_wbc._jit.use_jit`); False keeps the NumPy reference path.

    Attributes:
        model, data: the Pinocchio model and data.
        point_names: contact point names in the order of ``point_*`` arrays.
        point_foot: foot index (0 right, 1 left) of each point.
        joint_names: leg joints in the order of ``qdot``.
    """

    def __init__(self, config: RobotConfig, jit: bool | None = None):
        self.config = config
        self._jit = use_jit(jit)
        self.model = build_pinocchio_model(config)
        self.data = self.model.createData()
        self.nq, self.nv = self.model.nq, self.model.nv
        self.nj = self.nv - 6
        #: Leg joint names in the model's (tree) order, which is the order of qdot, tau and every joint array here.
        self.joint_names = [self.model.names[i] for i in range(2, self.model.njoints)]
        if sorted(self.joint_names) != sorted(config.leg_joints):
            raise InputError(f"model joints {self.joint_names} differ from config.leg_joints {config.leg_joints}")
        #: ``perm[k]`` is the position in ``config.leg_joints`` of model joint ``k``.
        self.config_to_model = np.array([list(config.leg_joints).index(j) for j in self.joint_names], dtype=int)
        self.mass = float(sum(inertia.mass for inertia in self.model.inertias))
        self.gravity_vector = np.array(self.model.gravity.linear)
        self.point_names = [cp.name for cp in config.contact_points]
        self.point_frame_ids = [
            self.model.getFrameId(contact_frame_name(self.model, cp.name)) for cp in config.contact_points
        ]
        self.point_foot = [FEET.index(cp.foot) for cp in config.contact_points]
        self.point_foot = np.array(self.point_foot, dtype=int)
        self.n_points = len(self.point_names)
        self.foot_frame_ids = [self.model.getFrameId(config.foot_frames[f]) for f in FEET]
        self.foot_point_index = [np.flatnonzero(self.point_foot == k) for k in range(2)]
        if config.torque_limits is None:
            self.torque_limits = np.array(self.model.effortLimit[6:])
        else:
            self.torque_limits = self.to_model_order(config.torque_limits, "config.torque_limits")
        self.damping = self.to_model_order(config.damping, "config.damping")
        self.stand_posture = (
            None if config.stand_posture is None else self.to_model_order(config.stand_posture, "config.stand_posture")
        )
        self.coupled_torque_limits = None
        if config.coupled_torque_limits is not None:
            G, h = config.coupled_torque_limits
            G = np.asarray(G, dtype=float)
            self.coupled_torque_limits = (G[:, self.config_to_model], np.asarray(h, dtype=float))
        self.q_lower = np.array(self.model.lowerPositionLimit[7:])
        self.q_upper = np.array(self.model.upperPositionLimit[7:])
        self._alloc()

    # ------------------------------------------------------------------ allocation
    def _alloc(self) -> None:
        nv, n_p = self.nv, self.n_points
        self.q = pin.neutral(self.model)
        # v, M, nle, gravity, com, vcom, hg, R_base, T, T_inv, Tdot, nu, M_c, h_c, the foot and point arrays and
        # some scratch are row blocks of two zeroed buffers (nv and 3 wide), the compiled kernel's arguments.
        n_wide, n_narrow, self._klayout = buffer_layout(nv, n_p)
        self._kwide = np.zeros((n_wide, nv))
        self._knarrow = np.zeros((n_narrow, 3))
        self._bind_buffer_views()
        self.R_base[:] = np.eye(3)
        self.T[:] = np.eye(nv)
        self.T_inv[:] = np.eye(nv)
        self._C = np.zeros((nv, nv))
        self._C_c = np.zeros((nv, nv))
        self._zero_a = np.zeros(nv)
        self._lower = np.tril(np.ones((nv, nv), dtype=bool), -1)
        self._coriolis_stale = False
        self._coriolis_c_stale = False
        # CoM-coordinate scratch: the skew matrix of the base angular velocity, M T^-1 dT/dt, R^T [X B].
        self._skew = np.zeros((3, 3))
        self._RtXB = np.zeros((3, nv - 3))
        # Point kinematics from the feet (the points are rigid on their foot frames; see _point_kinematics):
        # p_k = p_f + r_k, r_k = R_f o_k; [J_k; drift_k] from S = blocks [I, -[r_k]x] on the stacked feet.
        pf = self.point_foot
        self._offsets = np.array([cp.offset for cp in self.config.contact_points], dtype=float).reshape(n_p, 3, 1)
        self._r = np.zeros((n_p, 3, 1))
        self._S = np.zeros((3 * n_p, 12))
        sk_dst, sk_src, sk_sign, w_dst, w_src = [], [], [], [], []
        # -[r]x = [[0, r2, -r1], [-r2, 0, r0], [r1, -r0, 0]] as (row, col, component, sign)
        skew_entries = (
            (0, 1, 2, 1.0), (0, 2, 1, -1.0), (1, 0, 2, -1.0), (1, 2, 0, 1.0), (2, 0, 1, 1.0), (2, 1, 0, -1.0)
        )  # fmt: skip
        for k in range(n_p):
            f = int(pf[k])
            for i in range(3):
                self._S[3 * k + i, 6 * f + i] = 1.0
            for row, col, comp, sign in skew_entries:
                sk_dst.append((3 * k + row) * 12 + 6 * f + 3 + col)
                sk_src.append(3 * k + comp)
                sk_sign.append(sign)
                # [omega_f]x = -(-[omega_f]x): the same pattern on the foot's angular velocity, opposite sign
                w_dst.append((3 * k + row) * 3 * n_p + 3 * k + col)
                w_src.append(6 * f + 3 + comp)
        self._sk_dst, self._sk_src = np.array(sk_dst), np.array(sk_src)
        self._sk_sign = np.array(sk_sign)
        self._w_dst, self._w_src = np.array(w_dst), np.array(w_src)
        self._sk_buf = np.zeros(len(sk_dst))
        self._w_buf = np.zeros(len(w_dst))
        self._Wx = np.zeros((3 * n_p, 3 * n_p))  # block-diagonal [omega_f(k)]x
        self._av = np.zeros((2, 12))  # rows: stacked foot spatial accelerations (v_dot = 0), foot velocities
        self._avp = np.zeros((2, 3 * n_p))  # the same at the points (linear parts, LOCAL_WORLD_ALIGNED)
        self._drift_tmp = np.zeros(3 * n_p)
        # Compiled path (_kernels.model_update): the feet's placements in their parent joints (rotation rows,
        # then the translation), the velocity columns of each foot's supporting joints, scratch.
        model = self.model
        self._q_shape, self._v_shape = (self.nq,), (nv,)
        self._foot_parent = [model.frames[fid].parentJoint for fid in self.foot_frame_ids]
        for k, fid in enumerate(self.foot_frame_ids):
            placement = model.frames[fid].placement
            self._foot_pl[k, :3] = placement.rotation
            self._foot_pl[k, 3] = placement.translation
            for jid in list(model.supports[self._foot_parent[k]])[1:]:
                joint = model.joints[jid]
                self._support[k, joint.idx_v : joint.idx_v + joint.nv] = 1.0
        self._point_offsets[:] = self._offsets.reshape(n_p, 3)
        self._point_foot64 = self.point_foot.astype(np.int64)
        self._all_terms_complete = self._check_all_terms()
        self._bind_data_views()

    def _bind_buffer_views(self) -> None:
        """Set the attributes in ``_kernels.WIDE_FIELDS`` and ``NARROW_FIELDS`` to their views of the buffers."""
        shapes = field_shapes(self.nv, self.n_points)
        n_wide = len(WIDE_FIELDS)
        for k, name in enumerate(WIDE_FIELDS + NARROW_FIELDS):
            buf = self._kwide if k < n_wide else self._knarrow
            start, stop = self._klayout[k]
            setattr(self, name, buf[start:stop].reshape(shapes[name]))  # a view: the blocks are contiguous

    _DATA_VIEWS = (
        "_d_M", "_d_nle", "_d_g", "_d_com", "_d_vcom", "_d_hg", "_d_R", "_d_Ag3", "_d_dAg3", "_d_C", "_kargs"
    )  # fmt: skip

    def _bind_data_views(self) -> None:
        """Views of Pinocchio's result buffers in ``self.data`` (Pinocchio never reallocates them).

        Also the argument tuple of the compiled :func:`~momentum_wbc.model._kernels.model_update`, which holds
        these views and the robot's output arrays.
        """
        data = self.data
        self._d_M, self._d_nle, self._d_g = data.M, data.nle, data.g
        self._d_com, self._d_vcom, self._d_hg = data.com[0], data.vcom[0], data.hg.vector
        self._d_R = data.oMi[1].rotation
        self._d_Ag3, self._d_dAg3 = data.Ag[:3], data.dAg[:3]
        self._d_C = data.C
        feet = []
        for jid in self._foot_parent:
            feet += [data.oMi[jid].rotation, data.oMi[jid].translation, data.a[jid].vector]
        self._kargs = (
            self._d_M, self._d_nle, self._d_g, self._d_com, self._d_vcom, self._d_hg, self._d_R, data.Ag, data.dAg,
            data.J, *feet, self.mass, self._point_foot64, self._kwide, self._knarrow,
            self._klayout,
        )  # fmt: skip

    def __getstate__(self) -> dict:
        """Pickle and deepcopy state without the views into ``self.data`` and the buffer (copies would detach them)."""
        state = self.__dict__.copy()
        for key in self._DATA_VIEWS + WIDE_FIELDS + NARROW_FIELDS:
            state.pop(key, None)
        return state

    def __setstate__(self, state: dict) -> None:
        """Restore the state and bind the views to the restored ``self.data`` and buffer."""
        self.__dict__.update(state)
        self._bind_buffer_views()
        self._bind_data_views()

    def _check_all_terms(self) -> bool:
        """Whether ``computeAllTerms`` alone gives ``dAg`` and the zero-acceleration joint accelerations.

        Checked once at a seeded random state against ``computeCentroidalMapTimeVariation`` and
        ``forwardKinematics(q, v, 0)``; Pinocchio 3.x and 4.x give both, bit for bit.
        """
        model = self.model
        rng = np.random.default_rng(0)
        q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        v = rng.uniform(-1.0, 1.0, model.nv)
        d1, d2 = model.createData(), model.createData()
        pin.computeAllTerms(model, d1, q, v)
        pin.computeAllTerms(model, d2, q, v)
        pin.computeCentroidalMapTimeVariation(model, d2, q, v)
        pin.forwardKinematics(model, d2, q, v, np.zeros(model.nv))
        same = np.array_equal(d1.dAg, d2.dAg) and np.array_equal(d1.Ag, d2.Ag)
        same = same and all(np.array_equal(d1.a[i].vector, d2.a[i].vector) for i in range(model.njoints))
        if not same:
            LOGGER.info("computeAllTerms lacks dAg or the zero-acceleration terms: computing them separately")
        return bool(same)

    # ------------------------------------------------------------------ input checks
    def check_state(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """Validate ``q`` (nq) and ``v`` (nv); normalize a near-unit quaternion.

        Raises:
            InputError: wrong size, non-finite entries, or a quaternion norm off by more than
                :data:`QUATERNION_NORM_TOLERANCE`.
        """
        # Fast path for float64 vectors of the right size whose entries are finite (compiled: checked one by
        # one; NumPy: through their sums, so finite entries whose sum overflows go through the full checks).
        norm = -1.0
        if (
            type(q) is np.ndarray
            and type(v) is np.ndarray
            and q.dtype == np.float64
            and v.dtype == np.float64
            and q.shape == self._q_shape
            and v.shape == self._v_shape
        ):
            if self._jit:
                norm = state_norm(q, v)
            elif math.isfinite(q.sum() + v.sum()):
                quat = q[3:7]
                norm = math.sqrt(float(quat @ quat))
        if norm < 0.0:
            q = as_vector(q, "q", self.nq)
            v = as_vector(v, "v", self.nv)
            quat = q[3:7]
            norm = math.sqrt(float(quat @ quat))
        if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
            raise InputError(f"q[3:7] is the base quaternion (x, y, z, w) and must be unit; its norm is {norm}")
        if norm != 1.0:
            q = q.copy()
            q[3:7] /= norm
        return q, v

    # ------------------------------------------------------------------ the tick
    def update(self, q, v) -> None:
        """Recompute all quantities at ``(q, v)`` (see the module docstring for the list).

        The compiled path (``jit``) does not update Pinocchio's frame placements ``data.oMf`` (nothing here
        reads them); the NumPy path updates the feet's.

        Args:
            q: configuration (nq), Pinocchio order, xyzw quaternion.
            v: velocity (nv), base twist in the base frame.
        """
        if self._jit:
            self._update_jit(q, v)
            return
        q, v = self.check_state(q, v)
        model, data = self.model, self.data
        self.q[:] = q
        self.v[:] = v
        pin.computeAllTerms(model, data, q, v)
        if not self._all_terms_complete:
            pin.computeCentroidalMapTimeVariation(model, data, q, v)
            pin.forwardKinematics(model, data, q, v, self._zero_a)
        self._coriolis_stale = True
        self._coriolis_c_stale = True
        M = self.M
        np.copyto(M, self._d_M)  # upper triangle filled by crba
        np.copyto(M, M.T, where=self._lower)
        np.copyto(self.nle, self._d_nle)
        np.copyto(self.gravity, self._d_g)
        np.copyto(self.com, self._d_com)
        np.copyto(self.vcom, self._d_vcom)
        np.copyto(self.hg, self._d_hg)  # [linear; angular]
        np.copyto(self.R_base, self._d_R)
        self._update_com_coordinates(v)
        self._point_kinematics(v)

    def _update_jit(self, q, v) -> None:
        """:meth:`update` with the compiled kernels: load and check the state, Pinocchio, then one kernel."""
        if not (
            type(q) is np.ndarray
            and type(v) is np.ndarray
            and q.dtype == np.float64
            and v.dtype == np.float64
            and q.shape == self._q_shape
            and v.shape == self._v_shape
            and load_state(q, v, self.q, self.v, QUATERNION_NORM_TOLERANCE)
        ):
            q, v = self.check_state(q, v)  # raises on invalid input; converts other valid input
            self.q[:] = q
            self.v[:] = v
        model, data = self.model, self.data
        pin.computeAllTerms(model, data, self.q, self.v)
        if not self._all_terms_complete:
            pin.computeCentroidalMapTimeVariation(model, data, self.q, self.v)
            pin.forwardKinematics(model, data, self.q, self.v, self._zero_a)
        self._coriolis_stale = True
        self._coriolis_c_stale = True
        model_update(*self._kargs)

    def _update_com_coordinates(self, v: np.ndarray) -> None:
        """Eq 3-4: T, T^-1, dT/dt, nu, M_c and h_c from the quantities already computed (C_c: lazily)."""
        R = self.R_base
        inv_m = 1.0 / self.mass
        T, Td, Ti = self.T, self.Tdot, self.T_inv
        np.multiply(self._d_Ag3, inv_m, out=T[:3])  # linear centroidal momentum = m v_com: J_com = Ag[:3] / m
        T[3:6, 3:6] = R
        np.multiply(self._d_dAg3, inv_m, out=Td[:3])
        sk = self._skew
        wx, wy, wz = float(v[3]), float(v[4]), float(v[5])
        sk[0, 1], sk[0, 2], sk[1, 0], sk[1, 2], sk[2, 0], sk[2, 1] = -wz, wy, wz, -wx, -wy, wx
        np.matmul(R, sk, out=Td[3:6, 3:6])
        # Block inverse: T = [[A, B], [0, I]], A = [[R, X], [0, R]], A^-1 = [[R^T, -R^T X R^T], [0, R^T]].
        Rt = R.T
        Ti[:3, :3] = Rt
        Ti[3:6, 3:6] = Rt
        RtXB = self._RtXB
        np.matmul(Rt, T[:3, 3:], out=RtXB)  # [R^T X, R^T B]
        np.matmul(RtXB[:, :3], Rt, out=Ti[:3, 3:6])
        np.negative(Ti[:3, 3:6], out=Ti[:3, 3:6])
        np.negative(RtXB[:, 3:], out=Ti[:3, 6:])
        # rows 3:6 of -A^-1 B are zero since B has zero angular rows; T_inv[6:, 6:] = I is set once.
        np.matmul(T, v, out=self.nu)
        MTi = self.M @ Ti
        TiT = Ti.T
        np.matmul(TiT, MTi, out=self.M_c)
        np.matmul(MTi, Td, out=self._MTiTd)
        np.matmul(TiT, self.nle - self._MTiTd @ v, out=self.h_c)

    def _point_kinematics(self, v: np.ndarray) -> None:
        """Foot frames from Pinocchio, then every contact point from its foot (LOCAL_WORLD_ALIGNED).

        With ``r_k = R_f o_k`` the world offset of point k from its foot's origin: ``p_k = p_f + r_k``,
        ``J_k = J_f,lin - [r_k]x J_f,ang`` and, at ``v_dot = 0``, the classical acceleration
        ``a_k = (a_f,lin + alpha_f x r_k) + omega_f x v_k`` with ``v_k = J_k v``. In CoM coordinates
        ``J_c = J T^-1`` and the drift at ``nu_dot = 0`` is ``Jdot v - J T^-1 Tdot v``.
        """
        model, data = self.model, self.data
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        av = self._av
        for k, fid in enumerate(self.foot_frame_ids):
            placement = pin.updateFramePlacement(model, data, fid)
            self.foot_pos[k] = placement.translation
            self.foot_rot[k] = placement.rotation
            self.foot_jac[k] = pin.getFrameJacobian(model, data, fid, lwa)
            av[0, 6 * k : 6 * k + 6] = pin.getFrameAcceleration(model, data, fid, lwa).vector
        nv = self.nv
        jac_feet = self.foot_jac.reshape(12, nv)
        np.matmul(jac_feet, v, out=av[1])
        pf = self.point_foot
        r = self._r
        np.matmul(self.foot_rot[pf], self._offsets, out=r)
        r_flat = r.reshape(-1)
        np.add(self.foot_pos[pf], r.reshape(-1, 3), out=self.point_pos)
        np.multiply(r_flat.take(self._sk_src), self._sk_sign, out=self._sk_buf)
        S = self._S
        S.flat[self._sk_dst] = self._sk_buf
        jac_flat = self.point_jac.reshape(-1, nv)
        np.matmul(S, jac_feet, out=jac_flat)
        avp = self._avp
        np.matmul(av, S.T, out=avp)  # [spatial accelerations; velocities] of the points
        np.multiply(av[1].take(self._w_src), self._sk_sign, out=self._w_buf)
        np.negative(self._w_buf, out=self._w_buf)
        Wx = self._Wx
        Wx.flat[self._w_dst] = self._w_buf
        drift = self.point_drift.reshape(-1)
        np.matmul(Wx, avp[1], out=drift)
        drift += avp[0]
        # CoM coordinates
        np.matmul(jac_flat, self.T_inv, out=self.point_jac_c.reshape(-1, nv))
        w = self._w
        np.matmul(self.T_inv, self.Tdot @ v, out=w)
        np.matmul(jac_flat, w, out=self._drift_tmp)
        np.subtract(drift, self._drift_tmp, out=self.point_drift_c.reshape(-1))

    def _update_coriolis(self) -> None:
        """``computeCoriolisMatrix`` at the state of the last update (``C``; ``C_c`` follows on its access)."""
        self._coriolis_stale = False
        pin.computeCoriolisMatrix(self.model, self.data, self.q, self.v)
        np.copyto(self._C, self._d_C)

    def _update_coriolis_c(self) -> None:
        """``C_c = T^-T (C - M T^-1 dT/dt) T^-1`` from :attr:`C` at the state of the last update."""
        if self._coriolis_stale:
            self._update_coriolis()
        self._coriolis_c_stale = False
        Ti = self.T_inv
        if self._jit:
            coriolis_c(self._C, self._MTiTd, Ti, self._C_c, self._MTi)
            return
        np.matmul(Ti.T, (self._C - self._MTiTd) @ Ti, out=self._C_c)

    @property
    def C(self) -> np.ndarray:  # noqa: N802 (the paper's name)
        """Coriolis matrix ``C(q, v)`` with ``dM/dt = C + C^T`` (nv x nv), Pinocchio coordinates.

        Computed on first access after an update (the WBC does not need it; the leg observer does).
        """
        if self._coriolis_stale:
            self._update_coriolis()
        return self._C

    @property
    def C_c(self) -> np.ndarray:  # noqa: N802
        """Coriolis matrix in CoM coordinates (eq 4), ``T^-T (C - M T^-1 dT/dt) T^-1``.

        Computed on first access after an update (with :attr:`C` if that is stale too).
        """
        if self._coriolis_c_stale:
            self._update_coriolis_c()
        return self._C_c

    # ------------------------------------------------------------------ helpers
    def contact_jacobian(self, mask, com_coordinates: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Stack the point Jacobians and drifts of the points selected by ``mask``.

        Args:
            mask: boolean array (n_points) of the selected points.
            com_coordinates: CoM coordinates (``J T^-1``) if True, else Pinocchio coordinates.

        Returns:
            ``(J, drift)`` of shapes ``(3 k, nv)`` and ``(3 k,)``.
        """
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (self.n_points,):
            raise InputError(f"mask has shape {mask.shape} but the robot has {self.n_points} contact points")
        J = self.point_jac_c if com_coordinates else self.point_jac
        d = self.point_drift_c if com_coordinates else self.point_drift
        return J[mask].reshape(-1, self.nv), d[mask].reshape(-1)

    def integrate(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """``q (+) dv`` on the configuration manifold (``pinocchio.integrate``).

        The base moves along the twist ``dv[:6]`` (its own frame), the joints by ``dv[6:]``.
        """
        return pin.integrate(self.model, q, dv)

    def neutral(self) -> np.ndarray:
        """Configuration at the nominal stand: base at the origin, legs at ``config.stand_posture``."""
        q = pin.neutral(self.model)
        if self.stand_posture is not None:
            q[7:] = self.stand_posture
        return q

    def joint_index(self, name: str) -> int:
        """Index of a leg joint in ``qdot`` (and in the torque vector)."""
        if name not in self.joint_names:
            raise JointNotFound(name, self.joint_names)
        return self.joint_names.index(name)

    def to_model_order(self, values, name: str = "values") -> np.ndarray:
        """Map a scalar or an array in ``config.leg_joints`` order to the model's joint order."""
        arr = np.asarray(values, dtype=float)
        if arr.ndim == 0:
            return np.full(self.nj, float(arr))
        arr = as_vector(arr, name, self.nj)
        return arr[self.config_to_model]

    def stand_configuration(self) -> np.ndarray:
        """Stand posture with the base raised so that the lowest contact point is at z = 0."""
        q = self.neutral()
        pin.framesForwardKinematics(self.model, self.data, q)
        zmin = min(self.data.oMf[f].translation[2] for f in self.point_frame_ids)
        q[2] -= zmin
        return q

    def __repr__(self) -> str:
        return (
            f"PinocchioRobot(name={self.config.name!r}, nq={self.nq}, nv={self.nv}, mass={self.mass:.4f}, "
            f"n_points={self.n_points})"
        )
