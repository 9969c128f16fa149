r"""Disturbance-compensated weighted whole-body control QP (paper section 3.2, eqs 25-41).

Decision variables (eq 39), in CoM coordinates (eq 3):

.. math::

    \\zeta = [\\ddot r_c, \\ddot q, f_{gr}] \\in R^{n_v + 3 n_p},

with ``r_c = [x_c, phi_c]`` (CoM position and base orientation), one 3-D ground force per contact point (all
points always present so the QP keeps one structure; swing points are bounded to zero force).

Cost: CoM wrench task (eq 27), swing-foot task with projected-dynamics compensation (eqs 28-34), soft stance
no-slip task (eq 36) and regularisation. Constraints: the six CoM rows of the dynamics with the estimated
external force (eq 37) and friction pyramids with normal bounds (eq 38); optionally (not in the paper) the
eq-40 torque within the actuator limits (``WBCConfig.torque_limit_margin``). Output: the feed-forward torque of
eq 40; the controller adds the joint PD of eq 41.

External forces enter as generalized forces in CoM coordinates, ``tau_ext = J_ext^T f_hat`` (what the
momentum observer gives, eq 17), split into the stance part (compensated by the CoM task) and the swing part
(compensated in the swing task through eq 33). The CoM-wrench baseline passes ``[w_hat, 0]`` as the stance part.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from scipy.linalg import cho_factor, cho_solve, lapack

from .._jit import use_jit
from .._validation import as_matrix, as_vector
from ..exceptions import InputError, JointNotFound
from ..qp import QPResult, QPSolver
from . import _kernels as _k
from .config import WBCConfig

LOGGER = logging.getLogger(__name__)


@dataclass
class CoMReference:
    """Reference of the CoM task (eq 25), world frame.

    Attributes:
        pos, vel, acc: CoM position [m], velocity [m/s], acceleration [m/s^2].
        rot: desired base (CoM-frame) orientation, world from base.
        omega, domega: desired angular velocity [rad/s] and acceleration [rad/s^2], world axes.
    """

    pos: np.ndarray
    vel: np.ndarray = field(default_factory=lambda: np.zeros(3))
    acc: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rot: np.ndarray = field(default_factory=lambda: np.eye(3))
    omega: np.ndarray = field(default_factory=lambda: np.zeros(3))
    domega: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass
class WBCSolution:
    """Result of one :meth:`WeightedWBC.solve`.

    Attributes:
        nu_dot: generalized acceleration in CoM coordinates ``[xdd_c, omegadot_c, qdd]``.
        forces: ground reaction force per contact point (n_p x 3) [N], world frame.
        tau_ff: feed-forward joint torque of eq 40 [N m].
        found: the QP returned a valid solution this tick.
        used_fallback: ``tau_ff`` comes from the previous solution or from gravity compensation.
        status: backend status string.
        solve_time_s: backend solve time [s].
        w_des: desired CoM wrench of eq 25.
        swing_acc_des: compensated swing-row accelerations of eq 33.
        swing_compensation: the term ``J_sw M_c^-1 P J_sw^T f_sw`` subtracted in eq 33.
    """

    nu_dot: np.ndarray
    forces: np.ndarray
    tau_ff: np.ndarray
    found: bool
    used_fallback: bool
    status: str
    solve_time_s: float
    w_des: np.ndarray
    swing_acc_des: np.ndarray
    swing_compensation: np.ndarray


class WeightedWBC:
    """The weighted WBC QP of eq 39 for one robot.

    Args:
        robot: a :class:`~momentum_wbc.model.RobotModel` (its ``update`` is called by the user beforehand).
        config: gains and weights; defaults are the paper's simulation values.
        jit: build the QP with the compiled kernels of ``wbc/_kernels.py`` (None: when Numba is available, see
            :mod:`momentum_wbc._jit`); False keeps the NumPy path, the reference the kernels are tested against.
    """

    def __init__(self, robot, config: WBCConfig | None = None, *, jit: bool | None = None):
        self.robot = robot
        self.config = config or WBCConfig()
        self._jit = use_jit(jit)
        cfg = self.config
        self.nv = robot.nv
        self.nj = robot.nj
        self.n_p = robot.n_points
        self.n = self.nv + 3 * self.n_p
        self.i_f = self.nv  # first force column
        n_in = 4 * self.n_p
        self._n_pyramid = n_in
        # Torque-limit rows (config.torque_limit_margin): the box limits' two sides and the coupled rows.
        coupled = robot.coupled_torque_limits
        self._n_torque_rows = 2 * self.nj + (0 if coupled is None else int(np.asarray(coupled[1]).size))
        self.qp = self._full_qp(self._n_torque_rows if cfg.torque_limit_margin is not None else 0)
        G = self.qp.G
        # Swing rows: (point index within the foot, axis)
        self.swing_rows = list(cfg.swing_rows)
        self.n_sw = len(self.swing_rows)
        self._reg = np.concatenate([np.full(self.nv, cfg.w_reg_acc), np.full(3 * self.n_p, cfg.w_reg_force)])
        self._prev_solution: np.ndarray | None = None
        self._ranges_cache: tuple | None = None  # config.joint_ranges resolved: (spec, lower, upper)
        self._bounds_joints_cache: tuple | None = None  # config.joint_limit_bounds resolved: (spec, mask)
        self._joint_ranges()  # an unknown joint or a bad range is refused here, not at the first tick
        self._bound_joints()  # likewise an unknown joint of config.joint_limit_bounds
        self.n_failures = 0
        # Per-tick scratch and index caches (the hot path makes few numpy calls, each costs about 1-3 us).
        self._P0 = np.diag(self._reg)  # the cost matrix before the tasks are added
        self._zeros = np.zeros(self.nv)
        self._zeros.setflags(write=False)
        self._mg = robot.mass * robot.gravity_vector
        self._eye_nv = np.eye(self.nv)
        self._eye_nv.setflags(write=False)
        self._jjt_reg: dict[int, np.ndarray] = {}
        self._ori_diag = np.array([3 * self.n + 3, 4 * self.n + 4, 5 * self.n + 5])
        # Flat (3 n_p) indices of the swing-task rows of each foot: (point index within the foot, axis).
        self._swing_index = [
            np.array([3 * int(robot.foot_point_index[f][p]) + a for p, a in self.swing_rows], dtype=np.intp)
            for f in range(2)
        ]
        self._bounds_cache: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        # The least-squares tasks of eq 39 stacked as rows of one matrix, P = R + A^T W A and q = -A^T W b:
        # [CoM wrench (6, force columns) | base orientation (3, columns 3:6) | stance no-slip, every point
        # (3 n_p) | swing rows of the right foot, of the left foot (n_sw each)]; W per stance pattern.
        n_sw = self.n_sw
        self._r_st = 9
        self._r_sw = 9 + 3 * self.n_p
        m = self._r_sw + 2 * n_sw
        self._A_task = np.zeros((m, self.n))
        self._A_task[6:9, 3:6] = np.eye(3)
        self._b_task = np.zeros(m)
        self._WA = np.zeros((m, self.n))
        self._wb = np.zeros(m)
        self._A_com = self._A_task[:6, self.i_f :].reshape(6, self.n_p, 3)  # a view (rebound in __setstate__)
        self._swing_all = np.concatenate(self._swing_index)
        self._weights_cache: dict[tuple, np.ndarray] = {}
        self._err = np.empty(6)
        self._derr = np.empty(6)
        self._acc = np.empty(6)
        # Compiled path: swing-row indices as one (2, n_sw) array, the points of each foot as a mask.
        self._sw_index2 = np.ascontiguousarray(np.stack(self._swing_index), dtype=np.int64)
        self._foot_mask = np.zeros((2, self.n_p), dtype=np.bool_)
        for f in range(2):
            self._foot_mask[f, robot.foot_point_index[f]] = True
        self._sqrt_w = np.zeros(m)
        self._prm = np.zeros(_k.N_PRM)
        self._no_ref = np.zeros((self.n_p, 3))
        self._gains = np.zeros(_k.N_GAINS)
        # Condensed form (config.qp_form): the QP in the forces alone, same pyramids, and the recovery data.
        nf = 3 * self.n_p
        self.reduced_qp = QPSolver(nf, n_in=n_in, bounds=True, solver=cfg.solver)
        self.reduced_qp.G[:] = G[:n_in, self.i_f :]
        self.reduced_qp.h[:] = 0.0
        self._Lx = np.zeros((self.nv, self.nv))
        self._Ls = np.zeros((6, 6))
        self._Y = np.zeros((self.nv, 6))
        self._x0 = np.zeros(self.nv)
        self._z = np.zeros(6)
        self._Z = np.zeros((6, nf))

    def _full_qp(self, n_torque_rows: int) -> QPSolver:
        """The QP of eq 39 in the full form: the friction pyramids of eq 38 as its first ``4 n_p`` rows.

        ``n_torque_rows`` more rows (zero, disabled by ``h = +inf``) are left for :meth:`torque_limit_rows`.
        """
        cfg = self.config
        qp = QPSolver(self.n, n_eq=6, n_in=self._n_pyramid + n_torque_rows, bounds=True, solver=cfg.solver)
        # Friction pyramid rows (eq 38): +-fx - mu fz <= 0, +-fy - mu fz <= 0 per point; bounds carry fz limits.
        G = qp.G
        G[:] = 0.0
        for k in range(self.n_p):
            c = self.i_f + 3 * k
            for r, (axis, sign) in enumerate(((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))):
                G[4 * k + r, c + axis] = sign
                G[4 * k + r, c + 2] = -cfg.mu
        qp.h[:] = 0.0
        qp.h[self._n_pyramid :] = np.inf
        return qp

    def set_swing_rows(self, rows) -> None:
        """Track other world-frame coordinates of the swing points: ``rows`` of ``(point index in the foot, axis)``.

        The same number of rows as ``config.swing_rows`` (the QP's size is fixed). Both the NumPy and the compiled
        path read the index arrays rebuilt here. The controller uses it to keep the swing foot's yaw observable
        when the gait heading turns towards +-90 deg, where the default rows (toe x, y, z, heel y, z) no longer see
        the foot's yaw: the heel's x replaces its y there (and a 6-DoF leg's corner 2 x its y;
        :func:`momentum_wbc.controller.swing_rows_for_yaw`).

        Raises:
            InputError: a different number of rows, or an axis outside 0-2 or a point index outside the foot.
        """
        rows = [(int(p), int(a)) for p, a in rows]
        if rows == self.swing_rows:
            return
        if len(rows) != self.n_sw:
            raise InputError(f"{len(rows)} swing rows but the QP was built for {self.n_sw}")
        robot = self.robot
        for p, a in rows:
            if not (0 <= a < 3 and all(0 <= p < len(robot.foot_point_index[f]) for f in range(2))):
                raise InputError(f"swing row {(p, a)} is not (point index in the foot, axis 0-2)")
        self.swing_rows = rows
        self._swing_index = [
            np.array([3 * int(robot.foot_point_index[f][p]) + a for p, a in rows], dtype=np.intp) for f in range(2)
        ]
        self._swing_all = np.concatenate(self._swing_index)
        self._sw_index2 = np.ascontiguousarray(np.stack(self._swing_index), dtype=np.int64)

    def __setstate__(self, state: dict) -> None:
        """Restore a pickled or deep-copied WBC: the CoM block is a view of the task matrix."""
        self.__dict__.update(state)
        self._A_com = self._A_task[:6, self.i_f :].reshape(6, self.n_p, 3)

    # ------------------------------------------------------------------ references
    def desired_com_wrench(self, ref: CoMReference) -> np.ndarray:
        """Eq 25: ``w_des = Kp (r_ref - r) + Kd (rdot_ref - rdot) + [m g, 0] + M_com rdd_ref`` (world frame).

        The orientation error is ``log(R_ref R^T)`` in world axes; ``M_com`` is the 6x6 CoM block of ``M_c``.
        """
        return self._com_errors_and_wrench(ref)

    def _com_errors_and_wrench(self, ref: CoMReference) -> np.ndarray:
        """:meth:`desired_com_wrench`, leaving the pose and velocity errors in ``self._err``, ``self._derr``."""
        robot, cfg = self.robot, self.config
        err, derr, acc = self._err, self._derr, self._acc
        np.subtract(ref.pos, robot.com, out=err[:3])
        err[3:] = pin.log3(ref.rot @ robot.R_base.T)
        nu = robot.nu
        np.subtract(ref.vel, nu[:3], out=derr[:3])
        np.subtract(ref.omega, nu[3:6], out=derr[3:])
        acc[:3] = ref.acc
        acc[3:] = ref.domega
        w = cfg.kp_com * err + cfg.kd_com * derr + robot.M_c[:6, :6] @ acc
        w[:3] -= self._mg
        if cfg.angular_task == "momentum":
            w[3:] = -cfg.k_angular_momentum * robot.hg[3:]
        return w

    def orientation_acceleration(self, ref: CoMReference) -> np.ndarray:
        """Desired base angular acceleration, world axes: ``kp log(R_ref R^T) + kd (w_ref - w) + dw_ref``."""
        robot, cfg = self.robot, self.config
        err = pin.log3(ref.rot @ robot.R_base.T)
        return cfg.kp_orientation * err + cfg.kd_orientation * (ref.omega - robot.nu[3:6]) + ref.domega

    def swing_compensation(self, stance_mask: np.ndarray, J_sw: np.ndarray, tau_ext_swing: np.ndarray):
        """Eq 33's correction ``J_sw M_c^-1 P tau_sw`` with ``P = I - J_st^+ J_st`` and ``M_c = P M + I - P``.

        Args:
            stance_mask: stance points.
            J_sw: swing-task rows of the Jacobian (n_sw x nv), CoM coordinates.
            tau_ext_swing: ``J_sw,point^T f_hat_sw`` (nv), CoM coordinates.
        """
        J_st, _ = self.robot.contact_jacobian(stance_mask)
        return self._swing_compensation(J_st, J_sw, tau_ext_swing)

    def _swing_compensation(self, J_st: np.ndarray, J_sw: np.ndarray, tau_ext_swing: np.ndarray) -> np.ndarray:
        """:meth:`swing_compensation` from the stacked stance Jacobian (``J_st``, 3 k x nv)."""
        eye = self._eye_nv
        k = J_st.shape[0]
        if k == 0:
            P = eye
        else:
            reg = self._jjt_reg.get(k)
            if reg is None:
                reg = self._jjt_reg[k] = 1e-9 * np.eye(k)
            P = eye - J_st.T @ _solve(J_st @ J_st.T + reg, J_st)
        Mproj = P @ self.robot.M_c + eye - P
        return J_sw @ _solve(Mproj, P @ tau_ext_swing)

    def _task_weights(self, stance: np.ndarray, swinging: list[bool], orientation: bool) -> np.ndarray:
        """Square roots of the row weights of the stacked tasks.

        W_com (eq 27), the orientation weight, W_st on the stance points' rows (eq 36), W_sw on the rows of the
        swinging feet (eq 34), zero elsewhere.
        """
        cfg = self.config
        key = (
            stance.tobytes(), swinging[0], swinging[1], orientation, np.asarray(cfg.w_com, dtype=float).tobytes(),
            np.asarray(cfg.w_orientation, dtype=float).tobytes(), float(cfg.w_stance), float(cfg.w_swing),
        )  # fmt: skip
        w = self._weights_cache.get(key)
        if w is not None:
            return w
        w = np.zeros(self._b_task.shape[0])
        w[:6] = cfg.w_com
        if orientation:
            try:
                w[6:9] = cfg.w_orientation
            except (ValueError, TypeError) as err:
                raise InputError(f"config.w_orientation must be a scalar or a 3-vector: {err}") from err
        w[self._r_st : self._r_sw] = np.repeat(np.where(stance, float(cfg.w_stance), 0.0), 3)
        for foot in range(2):
            if swinging[foot]:
                w[self._r_sw + foot * self.n_sw : self._r_sw + (foot + 1) * self.n_sw] = cfg.w_swing
        w = np.sqrt(w)
        if len(self._weights_cache) < 256:
            self._weights_cache[key] = w
        return w

    def _bounds(self, stance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Eq 38's box bounds for a stance pattern: stance fz in [fz_min, fz_max], swing forces zero."""
        cfg = self.config
        key = (stance.tobytes(), float(cfg.fz_min), float(cfg.fz_max))
        cached = self._bounds_cache.get(key)
        if cached is not None:
            return cached
        nv, i_f = self.nv, self.i_f
        lb, ub = np.empty(self.n), np.empty(self.n)
        lb[:nv] = -np.inf
        ub[:nv] = np.inf
        for k in range(self.n_p):
            c = i_f + 3 * k
            if stance[k]:
                lb[c : c + 2] = -np.inf
                ub[c : c + 2] = np.inf
                lb[c + 2] = cfg.fz_min
                ub[c + 2] = cfg.fz_max
            else:
                lb[c : c + 3] = 0.0
                ub[c : c + 3] = 0.0
        if len(self._bounds_cache) < 64:
            self._bounds_cache[key] = (lb, ub)
        return lb, ub

    # ------------------------------------------------------------------ the QP
    def solve(
        self,
        stance_mask,
        com_ref: CoMReference,
        swing_ref: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
        tau_ext_stance: np.ndarray | None = None,
        tau_ext_swing: np.ndarray | None = None,
        compensate_swing: bool = True,
        contact_mask=None,
    ) -> WBCSolution:
        """Build and solve eq 39 at the robot's current update.

        Args:
            stance_mask: boolean per contact point: True if the point is in stance.
            com_ref: CoM and base-orientation reference of eq 25.
            swing_ref: ``(pos, vel, acc)`` references of every contact point (n_p x 3 each, world frame); only
                the swing points' rows in ``config.swing_rows`` are used.
            tau_ext_stance: estimated stance-side external generalized force in CoM coordinates (nv), or None.
            tau_ext_swing: estimated swing-side external generalized force in CoM coordinates (nv), or None.
            compensate_swing: apply eq 33 with ``tau_ext_swing``.
            contact_mask: boolean per contact point, the points that touch (foot switches), or None (every
                stance point touches). A stance point that does not touch keeps its stance motion task (eq 36:
                the foot is held, so that a heel-only stance does not pivot about the heel) but gets no force
                (eq 38's bounds set to zero, so its pyramid is empty): the QP's forces are then ones the ground
                can give, and the observer's known force (eqs 6-8) is not off by the force asked of a point
                in the air. When no stance point touches, every stance point keeps its force.

        Returns:
            The :class:`WBCSolution`; never NaN (fallback on QP failure, see :meth:`fallback_torque`).
        """
        cfg, qp = self.config, self.qp
        nv, n_p, i_f = self.nv, self.n_p, self.i_f
        stance = np.asarray(stance_mask, dtype=bool)
        if stance.shape != (n_p,):
            raise InputError(f"stance_mask has shape {stance.shape} but the robot has {n_p} contact points")
        t_st = self._zeros if tau_ext_stance is None else _vector(tau_ext_stance, "tau_ext_stance", nv)
        t_sw = self._zeros if tau_ext_swing is None else _vector(tau_ext_swing, "tau_ext_swing", nv)
        if cfg.swing_compensation not in ("projected", "inverse_dynamics", "both"):
            raise InputError(
                f"config.swing_compensation={cfg.swing_compensation!r} is not one of "
                "'projected', 'inverse_dynamics', 'both'"
            )
        t_ext = t_st.copy() if cfg.stance_estimate_in_dynamics else self._zeros
        if cfg.swing_compensation != "projected":
            t_ext = t_ext + t_sw
        compensate_swing = compensate_swing and cfg.swing_compensation != "inverse_dynamics"

        if cfg.qp_form not in ("condensed", "full"):
            raise InputError(f"config.qp_form={cfg.qp_form!r} is not one of 'condensed', 'full'")
        condensed = cfg.qp_form == "condensed"
        margin = cfg.torque_limit_margin
        if margin is not None:
            condensed = False  # the torque rows constrain the accelerations: eq 39 in the full form
        n_rows = 0 if margin is None else self._n_torque_rows
        if margin is not None and not (0.0 <= float(margin) < 1.0):
            raise InputError(f"config.torque_limit_margin={margin!r} but must be in [0, 1)")
        if qp.n_in != self._n_pyramid + n_rows:  # the option was switched since the QP was built
            self.qp = qp = self._full_qp(n_rows)
        compensate_swing = compensate_swing and tau_ext_swing is not None
        limits = self._joint_limit_rows() if cfg.joint_limit_margin > 0.0 else None
        locked = None
        if compensate_swing and cfg.swing_compensation_locks_stops and limits is not None:
            locked = self._locked_joints(limits)
        if self._jit and locked is None:
            # with joint-limit rows the kernel stops before condensing: the rows are added to P, q first
            w_des, swing_acc_des, compensation, done = self._build_compiled(
                stance, com_ref, swing_ref, t_st, t_sw, t_ext, compensate_swing, condensed and limits is None
            )
        else:
            w_des, swing_acc_des, compensation = self._build_numpy(
                stance, com_ref, swing_ref, t_st, t_sw, t_ext, compensate_swing, locked
            )
            done = False
        if limits is not None:
            idx, w, a = limits
            as_bound = self._bound_joints()[idx - 6]
            if as_bound.any():
                # config.joint_limit_bounds: bounds on the accelerations, which the condensed form cannot carry
                self._joint_limit_bounds(idx[as_bound], w[as_bound], a[as_bound])
                condensed = False
                idx, w, a = idx[~as_bound], w[~as_bound], a[~as_bound]
            self.qp.P[idx, idx] += w
            self.qp.q[idx] -= w * a
        if margin is not None:
            self.torque_limit_rows(t_ext, self.qp.G[self._n_pyramid :], self.qp.h[self._n_pyramid :])
        if contact_mask is not None:
            self._zero_untouched(stance, contact_mask, condensed and done)
        if condensed and done:
            # The compiled common case: solve the condensed QP, then recover [nu_dot, f] and eq 40 in one call.
            res = self.reduced_qp.solve()
            if res.found and res.x is not None:
                robot = self.robot
                zeta, tau_ff = np.empty(self.n), np.empty(self.nj)
                _k.expand_and_feedforward(
                    res.x, self._Y, self._x0, self._z, self._Z, robot.M_c, robot.h_c, robot.point_jac_c, t_ext,
                    robot.damping, robot.v, cfg.decoupled_dynamics, zeta, tau_ff,
                )  # fmt: skip
                self._prev_solution = zeta.copy()
                return WBCSolution(
                    zeta[:nv], zeta[i_f:].reshape(n_p, 3), tau_ff, True, False, res.status, res.solve_time_s, w_des,
                    swing_acc_des, compensation,
                )  # fmt: skip
            result = res
        else:
            result = self._solve_condensed(done) if condensed else qp.solve()
        used_fallback = False
        if result.found and result.x is not None:
            zeta = result.x
            self._prev_solution = zeta.copy()
        else:
            self.n_failures += 1
            used_fallback = True
            zeta = self._prev_solution
            LOGGER.warning("WBC QP failed (%s); falling back", result.status)
        if zeta is None:
            tau_ff = self.fallback_torque()
            nu_dot = np.zeros(nv)
            forces = np.zeros((n_p, 3))
        else:
            nu_dot = zeta[:nv].copy()
            forces = zeta[i_f:].reshape(n_p, 3).copy()
            tau_ff = self.feedforward_torque(nu_dot, forces, t_ext)
        return WBCSolution(
            nu_dot=nu_dot,
            forces=forces,
            tau_ff=tau_ff,
            found=bool(result.found),
            used_fallback=used_fallback,
            status=str(result.status),
            solve_time_s=float(result.solve_time_s),
            w_des=w_des,
            swing_acc_des=swing_acc_des,
            swing_compensation=compensation,
        )

    def _build_numpy(self, stance, com_ref, swing_ref, t_st, t_sw, t_ext, compensate_swing, locked=None):
        """Fill the QP of eq 39 with NumPy (the reference path); returns ``(w_des, swing_acc_des, compensation)``.

        ``locked``: generalized-velocity indices held in eq 33's projection
        (``WBCConfig.swing_compensation_locks_stops``), or None.
        """
        robot, cfg, qp = self.robot, self.config, self.qp
        nv, n_p, i_f = self.nv, self.n_p, self.i_f
        Jc_flat = robot.point_jac_c.reshape(3 * n_p, nv)  # (3 n_p, nv): point k's rows are 3k..3k+2
        drift_flat = robot.point_drift_c.reshape(-1)
        At, bt = self._A_task, self._b_task
        r_st, r_sw, n_sw = self._r_st, self._r_sw, self.n_sw

        # --- CoM wrench task (eq 27): sum_st J_com^T f + J_com^T f_st_hat = w_des.
        w_des = self._com_errors_and_wrench(com_ref)
        np.copyto(self._A_com, robot.point_jac_c[:, :, :6].transpose(2, 0, 1))  # CoM wrench per unit force
        np.subtract(w_des, t_st[:6], out=bt[:6])

        # --- Base orientation task (not in the paper; see WBCConfig.angular_task); the errors of eq 25 reused.
        orientation = cfg.angular_task == "momentum" and bool(np.any(np.asarray(cfg.w_orientation) > 0))
        if orientation:
            bt[6:9] = cfg.kp_orientation * self._err[3:] + cfg.kd_orientation * self._derr[3:] + com_ref.domega
        else:
            bt[6:9] = 0.0  # weight 0: keep the rows finite

        # --- Stance no-slip task (eq 36): J_st nu_dot + Jdot_st nu = 0 (every point's rows; swing points weigh 0).
        At[r_st:r_sw, :nv] = Jc_flat
        np.negative(drift_flat, out=bt[r_st:r_sw])
        if cfg.kd_stance != 0.0:  # WBCConfig.kd_stance: the stance points' velocity damped (as the kernel)
            bt[r_st:r_sw] -= cfg.kd_stance * (Jc_flat @ robot.nu)

        # --- Swing task (eqs 28, 33, 34).
        At[r_sw:, :nv] = Jc_flat[self._swing_all]
        bt[r_sw:] = 0.0
        swing_acc_des = np.zeros(n_sw * 2)
        compensation = np.zeros(0)
        swinging = [False, False]
        if swing_ref is not None:
            pos_ref, vel_ref, acc_ref = (np.asarray(r).reshape(-1) for r in swing_ref)
            pos_flat = robot.point_pos.reshape(-1)
            for foot in range(2):
                if stance[robot.foot_point_index[foot]].any():
                    continue
                swinging[foot] = True
                rows = self._swing_index[foot]
                seg = slice(r_sw + foot * n_sw, r_sw + (foot + 1) * n_sw)
                J_rows = At[seg, :nv]
                xd = J_rows @ robot.nu
                acc_cmd = (
                    acc_ref.take(rows)
                    + cfg.kp_swing * (pos_ref.take(rows) - pos_flat.take(rows))
                    + (cfg.kd_swing * (vel_ref.take(rows) - xd))
                )
                if compensate_swing:
                    J_st = robot.point_jac_c[stance].reshape(-1, nv)
                    if locked is not None:  # a joint at its stop: a constraint of the projected dynamics
                        J_lock = np.zeros((locked.size, nv))
                        J_lock[np.arange(locked.size), locked] = 1.0
                        J_st = np.vstack([J_st, J_lock])
                    compensation = self._swing_compensation(J_st, J_rows, t_sw)
                    acc_cmd = acc_cmd - compensation
                np.subtract(acc_cmd, drift_flat.take(rows), out=bt[seg])
                swing_acc_des[: len(acc_cmd)] = acc_cmd

        # --- P = R + A^T W A, q = -A^T W b, as (W^1/2 A)^T (W^1/2 A) (symmetric to the last bit).
        sqrt_w = self._task_weights(stance, swinging, orientation)
        P = qp.P
        g = qp.q
        WA = self._WA
        np.multiply(At, sqrt_w[:, None], out=WA)
        np.matmul(WA.T, WA, out=P)
        P += self._P0
        np.multiply(sqrt_w, bt, out=self._wb)
        np.matmul(WA.T, self._wb, out=g)
        np.negative(g, out=g)

        # --- Dynamics, CoM rows (eq 37): M_c[:6] nu_dot - J_com^T f = -h_c[:6] + tau_ext[:6].
        A = qp.A
        A[:, :nv] = robot.M_c[:6]
        if cfg.decoupled_dynamics:
            A[:, 6:nv] = 0.0
        np.negative(At[:6, i_f:], out=A[:, i_f:])
        np.subtract(t_ext[:6], robot.h_c[:6], out=qp.b)

        # --- Friction pyramid bounds (eq 38): stance fz in [fz_min, fz_max], swing forces zero.
        lb, ub = self._bounds(stance)
        np.copyto(qp.lb, lb)
        np.copyto(qp.ub, ub)

        return w_des, swing_acc_des, compensation

    def _build_compiled(self, stance, com_ref, swing_ref, t_st, t_sw, t_ext, compensate_swing, condensed=False):
        """:meth:`_build_numpy` through the compiled :func:`~momentum_wbc.wbc._kernels.build_qp`.

        With ``condensed`` the kernel also condenses the problem (:func:`~momentum_wbc.wbc._kernels.condense`)
        into :attr:`reduced_qp`; the fourth value returned says whether that was done.
        """
        robot, cfg, qp, rq = self.robot, self.config, self.qp, self.reduced_qp
        if swing_ref is None:
            pos_ref = vel_ref = acc_ref = self._no_ref
        else:
            shape = self._no_ref.shape
            pos_ref, vel_ref, acc_ref = swing_ref
            if not (
                type(pos_ref) is np.ndarray and type(vel_ref) is np.ndarray and type(acc_ref) is np.ndarray
                and pos_ref.dtype == np.float64 and vel_ref.dtype == np.float64 and acc_ref.dtype == np.float64
                and pos_ref.shape == shape and vel_ref.shape == shape and acc_ref.shape == shape
            ):  # fmt: skip
                pos_ref, vel_ref, acc_ref = (_points3(r, i, self.n_p) for i, r in enumerate(swing_ref))
        gains = self._gains
        try:
            gains[0:6] = cfg.kp_com
            gains[6:12] = cfg.kd_com
            gains[12:18] = cfg.w_com
            gains[18:21] = cfg.kp_orientation
            gains[21:24] = cfg.kd_orientation
            gains[24:27] = cfg.w_orientation
        except (ValueError, TypeError) as err:
            raise InputError(
                "config.kp_com, kd_com, w_com must be scalars or 6-vectors and config.kp_orientation, "
                f"kd_orientation, w_orientation scalars or 3-vectors: {err}"
            ) from err
        prm = self._prm
        prm[:] = (
            cfg.kp_swing, cfg.kd_swing, cfg.w_swing, cfg.w_stance, cfg.fz_min, cfg.fz_max,
            cfg.k_angular_momentum, cfg.kd_stance,
        )  # fmt: skip
        momentum = cfg.angular_task == "momentum"
        w_des = np.empty(6)
        swing_acc_des = np.empty(2 * self.n_sw)
        comp = np.empty(self.n_sw)
        flags = _k.build_qp(
            robot.M_c, robot.h_c, robot.point_jac_c, robot.point_drift_c, robot.point_pos, robot.nu, robot.hg,
            robot.com, robot.R_base, _ref(com_ref.pos, "pos"), _ref(com_ref.vel, "vel"), _ref(com_ref.acc, "acc"),
            _rot(com_ref.rot), _ref(com_ref.omega, "omega"), _ref(com_ref.domega, "domega"), self._err, self._derr,
            stance, swing_ref is not None, pos_ref, vel_ref, acc_ref,
            self._sw_index2, self._foot_mask, t_st, t_sw, t_ext, compensate_swing,
            momentum and bool(np.any(gains[24:27] > 0)), momentum, cfg.decoupled_dynamics, gains, prm, self._mg,
            self._reg, self._A_task, self._b_task, self._sqrt_w,
            qp.P, qp.q, qp.A, qp.b, qp.lb, qp.ub, w_des, swing_acc_des, comp, condensed, rq.P, rq.q, rq.lb, rq.ub,
            self._Lx, self._Y, self._x0, self._Ls, self._z, self._Z,
        )  # fmt: skip
        if flags == -1 or flags == -3:
            # Singular eq-33 systems or an orientation error near pi: the reference path (LAPACK, pinocchio.log3)
            # decides what happens.
            return (*self._build_numpy(stance, com_ref, swing_ref, t_st, t_sw, t_ext, compensate_swing), False)
        if flags == -2:
            return w_des, swing_acc_des, comp, False  # the condensation failed: reported by _solve_condensed
        return w_des, swing_acc_des, (comp if flags & 4 else np.zeros(0)), condensed

    def _zero_untouched(self, stance: np.ndarray, contact_mask, reduced: bool) -> None:
        """Zero the force bounds of stance points that do not touch (``contact_mask`` of :meth:`solve`).

        Applied to the filled bounds of either build path (and to the condensed problem's bounds when the
        compiled build already condensed it), so both paths solve the same problem.
        """
        touch = np.asarray(contact_mask, dtype=bool)
        if touch.shape != stance.shape:
            raise InputError(f"contact_mask has shape {touch.shape} but the robot has {self.n_p} contact points")
        free = stance & ~touch
        if not free.any() or not (stance & touch).any():
            return
        nv, i_f = self.nv, self.i_f
        for k in np.flatnonzero(free):
            c = i_f + 3 * int(k)
            self.qp.lb[c : c + 3] = 0.0
            self.qp.ub[c : c + 3] = 0.0
            if reduced:
                self.reduced_qp.lb[c - nv : c - nv + 3] = 0.0
                self.reduced_qp.ub[c - nv : c - nv + 3] = 0.0

    def _locked_joints(self, limits: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray | None:
        """The joint-limit rows at full weight (``WBCConfig.swing_compensation_locks_stops``), or None.

        Full weight is ``q + joint_limit_lookahead qd`` at or beyond the position limit: the joint is at (or
        about to hit) its stop and the QP holds its acceleration to the limit row's.
        """
        idx, w, _ = limits
        full = w >= self.config.w_joint_limit
        return idx[full] if full.any() else None

    def _config_joint_index(self, name: str, field: str) -> int:
        """The index of joint ``name`` named in ``config.<field>``.

        Raises:
            JointNotFound: the robot has no such joint.
        """
        robot = self.robot
        if name not in robot.joint_names:
            raise JointNotFound(
                name, robot.joint_names,
                hint=f"in config.{field} (BipedController's defaults are BRUCE's: for another robot use "
                "momentum_wbc.tuning.controller_config_for(robot))",
            )  # fmt: skip
        return robot.joint_index(name)

    def _joint_ranges(self) -> tuple[np.ndarray, np.ndarray]:
        """The joint-limit task's position limits: the model's, narrowed by ``config.joint_ranges``.

        Raises:
            JointNotFound: a joint of ``config.joint_ranges`` the robot does not have.
            InputError: an entry that is not ``(name, lower, upper)`` with finite ``lower < upper``.
        """
        spec = tuple(self.config.joint_ranges)  # a list is accepted too; a copy, so an edit in place is seen
        cached = self._ranges_cache
        if cached is not None and cached[0] == spec:
            return cached[1], cached[2]
        robot = self.robot
        lo, hi = robot.q_lower.copy(), robot.q_upper.copy()
        for entry in spec:
            try:
                name, a, b = entry
                a, b = float(a), float(b)
            except (TypeError, ValueError) as err:
                raise InputError(f"config.joint_ranges entry {entry!r} must be (joint name, lower, upper)") from err
            if not (math.isfinite(a) and math.isfinite(b) and a < b):
                raise InputError(f"config.joint_ranges entry {entry!r}: lower and upper must be finite, lower < upper")
            j = self._config_joint_index(name, "joint_ranges")
            lo[j], hi[j] = max(lo[j], a), min(hi[j], b)
        self._ranges_cache = (spec, lo, hi)
        return lo, hi

    def _joint_limit_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The joint-limit task (``config.joint_limit_margin``): ``(variable indices, weights, accelerations)``.

        For each leg joint inside the zone of width ``m`` at either position limit, the cost
        ``w (qdd - a)^2`` with ``a = kp (q_b - q) - kd qd``, ``q_b`` the zone's inner edge and
        ``w = w_joint_limit * min(1, depth / m)``, the depth taken at ``q + joint_limit_lookahead qd``; None when no
        joint is in a zone.
        """
        cfg, robot = self.config, self.robot
        m = float(cfg.joint_limit_margin)
        q, qd = robot.q[7:], robot.v[6:]
        q_lo, q_hi = self._joint_ranges()
        lo, hi = q_lo + m, q_hi - m
        q_ahead = q + cfg.joint_limit_lookahead * qd  # a joint running at its limit is caught before the zone
        depth = np.maximum(q_ahead - hi, lo - q_ahead)  # > 0 inside a zone (or beyond the limit)
        active = depth > 0.0
        if not active.any():
            return None
        j = np.flatnonzero(active)
        edge = np.where(q_ahead[j] > hi[j], hi[j], lo[j])
        w = cfg.w_joint_limit * np.minimum(1.0, depth[j] / m)
        a = cfg.kp_joint_limit * (edge - q[j]) - cfg.kd_joint_limit * qd[j]
        return 6 + j, w, a

    def _bound_joints(self) -> np.ndarray:
        """Boolean per joint: its joint-limit task is a bound (``config.joint_limit_bounds``).

        Raises:
            JointNotFound: a joint of ``config.joint_limit_bounds`` the robot does not have.
        """
        spec = self.config.joint_limit_bounds
        spec = (spec,) if isinstance(spec, str) else tuple(spec)
        cached = self._bounds_joints_cache
        if cached is not None and cached[0] == spec:
            return cached[1]
        mask = np.zeros(self.nj, dtype=bool)
        for name in spec:
            mask[self._config_joint_index(name, "joint_limit_bounds")] = True
        self._bounds_joints_cache = (spec, mask)
        return mask

    def _joint_limit_bounds(self, idx: np.ndarray, w: np.ndarray, a: np.ndarray) -> None:
        """The joint-limit task of the joints ``idx`` as bounds on their accelerations (``config.joint_limit_bounds``).

        In the upper zone ``qdd <= a + (1 - s) kp m``, in the lower one ``qdd >= a - (1 - s) kp m``, with the target
        ``a`` of :meth:`_joint_limit_rows`, the depth fraction ``s = min(1, depth / m)`` and ``m`` the zone's
        width: at full depth the bound is the cost form's target, at the zone's inner edge it is relaxed by
        ``kp m``, so that it switches on continuously. Unlike the cost, a bound only acts towards the limit: a joint
        in its zone moves away from the limit as fast as the other tasks ask (a straight swing knee can bend).
        """
        cfg, qp, robot = self.config, self.qp, self.robot
        m = float(cfg.joint_limit_margin)
        j = idx - 6
        q_lo, q_hi = self._joint_ranges()
        q_ahead = robot.q[7 + j] + cfg.joint_limit_lookahead * robot.v[idx]
        upper = q_ahead > q_hi[j] - m  # as in _joint_limit_rows
        depth = np.where(upper, q_ahead - (q_hi[j] - m), (q_lo[j] + m) - q_ahead)
        relax = (1.0 - np.minimum(1.0, depth / m)) * (cfg.kp_joint_limit * m)  # w / w_joint_limit, w unused
        up, lo = idx[upper], idx[~upper]
        qp.ub[up] = np.minimum(qp.ub[up], a[upper] + relax[upper])
        qp.lb[lo] = np.maximum(qp.lb[lo], a[~upper] - relax[~upper])

    def torque_limit_rows(
        self, tau_ext: np.ndarray, G: np.ndarray | None = None, h: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        r"""Eq 40's feed-forward torque within the actuator limits, as rows ``G zeta <= h`` of eq 39.

        :meth:`feedforward_torque` is affine in ``zeta = [nu_dot, f]``:

        .. math::

            \tau_{ff} = T \zeta + t_0, \quad T = [M_{q}, \; -J_{j}^T], \quad
            t_0 = h_{c,q} - \tau_{ext,j} + D \dot q,

        with ``M_q = M_c[6:]`` (its first six columns zero with ``config.decoupled_dynamics``, as in eq 40),
        ``J_j`` the joint columns of the stacked contact-point Jacobians (CoM coordinates) and ``tau_ext`` the
        external generalized force of eqs 37 and 40. With ``s = 1 - config.torque_limit_margin``, the box
        ``|tau_ff| <= s tau_max`` gives ``T zeta <= s tau_max - t_0`` and ``-T zeta <= s tau_max + t_0``, and the
        coupled limits ``G_c tau <= h_c`` give ``G_c T zeta <= s h_c - G_c t_0``.

        Args:
            tau_ext: the external generalized force that enters eq 40 (nv), CoM coordinates.
            G: the ``(2 n_j + n_c) x n`` array to fill in place (the QP's rows), or None for a new one.
            h: the ``2 n_j + n_c`` array to fill in place, or None for a new one.

        Returns:
            ``(G, h)``: ``(2 n_j + n_c) x n`` and ``2 n_j + n_c``, the box rows (upper, lower) then the coupled
            rows.

        Raises:
            InputError: ``config.torque_limit_margin`` is not in [0, 1).
        """
        robot, nv, nj = self.robot, self.nv, self.nj
        margin = self.config.torque_limit_margin
        if margin is None or not (0.0 <= float(margin) < 1.0):
            raise InputError(f"config.torque_limit_margin={margin!r} but must be in [0, 1)")
        s = 1.0 - float(margin)
        if G is None or h is None:
            G, h = np.empty((self._n_torque_rows, self.n)), np.empty(self._n_torque_rows)
        T, h_up = G[:nj], h[:nj]
        T[:, :nv] = robot.M_c[6:]
        if self.config.decoupled_dynamics:
            T[:, :6] = 0.0
        np.negative(robot.point_jac_c[:, :, 6:].reshape(-1, nj).T, out=T[:, nv:])
        np.negative(T, out=G[nj : 2 * nj])
        t0 = robot.h_c[6:] - tau_ext[6:] + robot.damping * robot.v[6:]
        tau_max = s * np.asarray(robot.torque_limits, dtype=float)
        np.subtract(tau_max, t0, out=h_up)
        np.add(tau_max, t0, out=h[nj : 2 * nj])
        coupled = robot.coupled_torque_limits
        if coupled is not None:
            Gc, hc = coupled
            np.matmul(Gc, T, out=G[2 * nj :])
            h[2 * nj :] = s * hc - Gc @ t0
        return G, h

    def _solve_condensed(self, condensed: bool = False) -> QPResult:
        """Solve the filled QP in its condensed form (``config.qp_form``, :func:`~momentum_wbc.wbc._kernels.condense`).

        Args:
            condensed: :attr:`reduced_qp` already holds the condensed problem (the compiled build did it).

        Returns a :class:`~momentum_wbc.qp.QPResult` of the full problem: ``x = [nu_dot, f]`` when found.
        """
        qp, rq, nv = self.qp, self.reduced_qp, self.nv
        if not condensed:
            if self._jit:
                ok = _k.condense(qp.P, qp.q, qp.A, qp.b, nv, rq.P, rq.q, self._Lx, self._Y, self._x0, self._Ls,
                                 self._z, self._Z)  # fmt: skip
            else:
                ok = self._condense_numpy()
            if not ok:
                return QPResult(None, False, "condense_failed", rq.solver, 0.0, None, True)
            np.copyto(rq.lb, qp.lb[nv:])
            np.copyto(rq.ub, qp.ub[nv:])
        res = rq.solve()
        if not res.found or res.x is None:
            return res
        zeta = np.empty(self.n)
        if self._jit:
            _k.expand(res.x, self._Y, self._x0, self._z, self._Z, zeta)
        else:
            zeta[:nv] = self._x0 + self._Y @ (self._z + self._Z @ res.x)
            zeta[nv:] = res.x
        return QPResult(zeta, True, res.status, res.solver, res.solve_time_s, res.iterations, False, res.max_violation)

    def _condense_numpy(self) -> bool:
        """NumPy/SciPy reference of :func:`~momentum_wbc.wbc._kernels.condense` (same outputs)."""
        qp, rq, nv = self.qp, self.reduced_qp, self.nv
        P, g, M6, b = qp.P, qp.q, qp.A[:, :nv], qp.b
        B = -qp.A[:, nv:]
        try:
            cx = cho_factor(P[:nv, :nv], lower=True)
            self._x0[:] = -cho_solve(cx, g[:nv])
            self._Y[:] = cho_solve(cx, M6.T)
            S = M6 @ self._Y
            cs = cho_factor(0.5 * (S + S.T), lower=True)
        except np.linalg.LinAlgError:
            return False
        self._z[:] = cho_solve(cs, b - M6 @ self._x0)
        self._Z[:] = cho_solve(cs, B)
        H = P[nv:, nv:] + B.T @ self._Z
        rq.P[:] = np.triu(H) + np.triu(H, 1).T
        rq.q[:] = g[nv:] + B.T @ self._z
        return True

    def feedforward_torque(self, nu_dot: np.ndarray, forces: np.ndarray, tau_ext: np.ndarray) -> np.ndarray:
        """Eq 40: ``tau_ff = M_q qdd + (C nu)_q - J_st,j^T f - J_ext,j^T f_ext`` (joint rows).

        The plant's known viscous joint damping is added.
        """
        robot = self.robot
        if self._jit:
            tau = np.empty(self.nj)
            _k.feedforward_torque(
                robot.M_c, robot.h_c, robot.point_jac_c, nu_dot, forces, tau_ext, robot.damping, robot.v,
                self.config.decoupled_dynamics, tau,
            )  # fmt: skip
            return tau
        Mj = robot.M_c[6:]
        if self.config.decoupled_dynamics:
            tau = robot.M_c[6:, 6:] @ nu_dot[6:]
        else:
            tau = Mj @ nu_dot
        Jj = robot.point_jac_c[:, :, 6:].reshape(-1, self.nj)
        tau = tau + robot.h_c[6:] - Jj.T @ forces.reshape(-1) - tau_ext[6:]
        return tau + robot.damping * robot.v[6:]

    def fallback_torque(self) -> np.ndarray:
        """Gravity compensation in Pinocchio coordinates (no contact model).

        Bounded; used only before the first successful QP solve.
        """
        return self.robot.gravity[6:].copy()

    def __repr__(self) -> str:
        return f"WeightedWBC(n={self.n}, n_eq=6, n_in={self.qp.n_in}, solver={self.config.solver!r})"


def _vector(x, name: str, size: int) -> np.ndarray:
    """:func:`as_vector` with a fast path for a float64 vector of the right size with a finite sum."""
    if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (size,) and math.isfinite(x.sum()):
        return x
    return as_vector(x, name, size)


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``numpy.linalg.solve(a, b)`` through LAPACK's ``dgesv`` directly.

    The same factorization (bit-identical results) at a fraction of the call overhead; a singular ``a`` raises
    as ``numpy.linalg.solve`` does.
    """
    _, _, x, info = lapack.dgesv(a, b)
    if info != 0:
        return np.linalg.solve(a, b)
    return x


def _points3(x, i: int, n_p: int) -> np.ndarray:
    """Swing reference ``swing_ref[i]`` as a finite float64 (n_p, 3) array."""
    arr = np.asarray(x, dtype=float)
    if arr.shape != (n_p, 3):
        raise InputError(f"swing_ref[{i}] has shape {arr.shape} but should be ({n_p}, 3) (n_points x 3)")
    return arr


def _ref(x, name: str) -> np.ndarray:
    """A 3-vector of the CoM reference as a float64 array (``com_ref.<name>``)."""
    if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (3,):
        return x
    return as_vector(x, f"com_ref.{name}", 3)


def _rot(x) -> np.ndarray:
    """The CoM reference's rotation matrix as a float64 (3, 3) array."""
    if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (3, 3):
        return x
    return as_matrix(x, "com_ref.rot", (3, 3))
