r"""Disturbance-compensated weighted whole-body control QP (paper section 3.2, eqs 25-41).

Decision variables (eq 39), in CoM coordinates (eq 3):

.. math::

    \\zeta = [\\ddot r_c, \\ddot q, f_{gr}] \\in R^{n_v + 3 n_p},

with ``r_c = [x_c, phi_c]`` (CoM position and base orientation), one 3-D ground force per contact point (all
points always present so the QP keeps one structure; swing points are bounded to zero force).

Cost: CoM wrench task (eq 27), swing-foot task with projected-dynamics compensation (eqs 28-34), soft stance
no-slip task (eq 36) and regularisation. Constraints: the six CoM rows of the dynamics with the estimated
external force (eq 37) and friction pyramids with normal bounds (eq 38). Output: the feed-forward torque of
eq 40; the controller adds the joint PD of eq 41.

External forces enter as generalized forces in CoM coordinates, ``tau_ext = J_ext^T f_hat`` (what the
momentum observer gives, eq 17), split into the stance part (compensated by the CoM task) and the swing part
(compensated in the swing task through eq 33). The CoM-wrench baseline passes ``[w_hat, 0]`` as the stance part.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from .._validation import as_vector
from ..exceptions import InputError
from ..qp import QPSolver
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
    """

    def __init__(self, robot, config: WBCConfig | None = None):
        self.robot = robot
        self.config = config or WBCConfig()
        cfg = self.config
        self.nv = robot.nv
        self.nj = robot.nj
        self.n_p = robot.n_points
        self.n = self.nv + 3 * self.n_p
        self.i_f = self.nv  # first force column
        n_in = 4 * self.n_p
        self.qp = QPSolver(self.n, n_eq=6, n_in=n_in, bounds=True, solver=cfg.solver)
        # Friction pyramid rows (eq 38): +-fx - mu fz <= 0, +-fy - mu fz <= 0 per point; bounds carry fz limits.
        G = self.qp.G
        G[:] = 0.0
        for k in range(self.n_p):
            c = self.i_f + 3 * k
            for r, (axis, sign) in enumerate(((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))):
                G[4 * k + r, c + axis] = sign
                G[4 * k + r, c + 2] = -cfg.mu
        self.qp.h[:] = 0.0
        # Swing rows: (point index within the foot, axis)
        self.swing_rows = list(cfg.swing_rows)
        self.n_sw = len(self.swing_rows)
        self._reg = np.concatenate([np.full(self.nv, cfg.w_reg_acc), np.full(3 * self.n_p, cfg.w_reg_force)])
        self._prev_solution: np.ndarray | None = None
        self.n_failures = 0

    # ------------------------------------------------------------------ references
    def desired_com_wrench(self, ref: CoMReference) -> np.ndarray:
        """Eq 25: ``w_des = Kp (r_ref - r) + Kd (rdot_ref - rdot) + [m g, 0] + M_com rdd_ref`` (world frame).

        The orientation error is ``log(R_ref R^T)`` in world axes; ``M_com`` is the 6x6 CoM block of ``M_c``.
        """
        robot, cfg = self.robot, self.config
        err = np.empty(6)
        err[:3] = ref.pos - robot.com
        err[3:] = pin.log3(ref.rot @ robot.R_base.T)
        derr = np.empty(6)
        derr[:3] = ref.vel - robot.nu[:3]
        derr[3:] = ref.omega - robot.nu[3:6]
        acc = np.concatenate([ref.acc, ref.domega])
        w = cfg.kp_com * err + cfg.kd_com * derr + robot.M_c[:6, :6] @ acc
        w[:3] -= robot.mass * robot.gravity_vector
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
        robot = self.robot
        J_st, _ = robot.contact_jacobian(stance_mask)
        nv = self.nv
        if J_st.shape[0] == 0:
            P = np.eye(nv)
        else:
            JJt = J_st @ J_st.T + 1e-9 * np.eye(J_st.shape[0])
            P = np.eye(nv) - J_st.T @ np.linalg.solve(JJt, J_st)
        Mproj = P @ robot.M_c + np.eye(nv) - P
        return J_sw @ np.linalg.solve(Mproj, P @ tau_ext_swing)

    # ------------------------------------------------------------------ the QP
    def solve(
        self,
        stance_mask,
        com_ref: CoMReference,
        swing_ref: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
        tau_ext_stance: np.ndarray | None = None,
        tau_ext_swing: np.ndarray | None = None,
        compensate_swing: bool = True,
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

        Returns:
            The :class:`WBCSolution`; never NaN (fallback on QP failure, see :meth:`fallback_torque`).
        """
        robot, cfg, qp = self.robot, self.config, self.qp
        nv, n_p, i_f = self.nv, self.n_p, self.i_f
        stance = np.asarray(stance_mask, dtype=bool)
        if stance.shape != (n_p,):
            raise InputError(f"stance_mask has shape {stance.shape} but the robot has {n_p} contact points")
        zeros = np.zeros(nv)
        t_st = zeros if tau_ext_stance is None else as_vector(tau_ext_stance, "tau_ext_stance", nv)
        t_sw = zeros if tau_ext_swing is None else as_vector(tau_ext_swing, "tau_ext_swing", nv)
        if cfg.swing_compensation not in ("projected", "inverse_dynamics", "both"):
            raise InputError(
                f"config.swing_compensation={cfg.swing_compensation!r} is not one of "
                "'projected', 'inverse_dynamics', 'both'"
            )
        t_ext = t_st.copy() if cfg.stance_estimate_in_dynamics else np.zeros(nv)
        if cfg.swing_compensation != "projected":
            t_ext += t_sw
        compensate_swing = compensate_swing and cfg.swing_compensation != "inverse_dynamics"

        Jc = robot.point_jac_c  # (n_p, 3, nv)
        drift = robot.point_drift_c
        Mc = robot.M_c
        hc = robot.h_c

        P = qp.P
        g = qp.q
        P[:] = 0.0
        P[np.diag_indices(self.n)] = self._reg
        g[:] = 0.0

        # --- CoM wrench task (eq 27): sum_st J_com^T f + J_com^T f_st_hat = w_des.
        w_des = self.desired_com_wrench(com_ref)
        Jf_com = Jc[:, :, :6].transpose(2, 0, 1).reshape(6, 3 * n_p)  # wrench about the CoM per unit force
        b_com = w_des - t_st[:6]
        Wc = cfg.w_com
        P[i_f:, i_f:] += Jf_com.T @ (Wc[:, None] * Jf_com)
        g[i_f:] -= Jf_com.T @ (Wc * b_com)

        # --- Base orientation task (not in the paper; see WBCConfig.angular_task).
        if cfg.angular_task == "momentum" and cfg.w_orientation > 0:
            P[3:6, 3:6] += cfg.w_orientation * np.eye(3)
            g[3:6] -= cfg.w_orientation * self.orientation_acceleration(com_ref)

        # --- Stance no-slip task (eq 36): J_st nu_dot + Jdot_st nu = 0.
        if stance.any():
            J_st = Jc[stance].reshape(-1, nv)
            d_st = drift[stance].reshape(-1)
            P[:nv, :nv] += cfg.w_stance * (J_st.T @ J_st)
            g[:nv] += cfg.w_stance * (J_st.T @ d_st)

        # --- Swing task (eqs 28, 33, 34).
        swing_acc_des = np.zeros(self.n_sw * 2)
        compensation = np.zeros(0)
        swing_feet = [f for f in range(2) if not stance[robot.foot_point_index[f]].any()]
        rows_J, rows_b = [], []
        for foot in swing_feet:
            idx = robot.foot_point_index[foot]
            if swing_ref is None:
                break
            pos_ref, vel_ref, acc_ref = swing_ref
            J_rows = np.array([Jc[idx[p], a] for p, a in self.swing_rows])
            x = np.array([robot.point_pos[idx[p], a] for p, a in self.swing_rows])
            xd = J_rows @ robot.nu
            pr = np.array([pos_ref[idx[p], a] for p, a in self.swing_rows])
            vr = np.array([vel_ref[idx[p], a] for p, a in self.swing_rows])
            ar = np.array([acc_ref[idx[p], a] for p, a in self.swing_rows])
            acc_cmd = ar + cfg.kp_swing * (pr - x) + cfg.kd_swing * (vr - xd)
            if compensate_swing and tau_ext_swing is not None:
                compensation = self.swing_compensation(stance, J_rows, t_sw)
                acc_cmd = acc_cmd - compensation
            d_rows = np.array([drift[idx[p], a] for p, a in self.swing_rows])
            rows_J.append(J_rows)
            rows_b.append(acc_cmd - d_rows)
            swing_acc_des[: len(acc_cmd)] = acc_cmd
        if rows_J:
            J_sw = np.vstack(rows_J)
            b_sw = np.concatenate(rows_b)
            P[:nv, :nv] += cfg.w_swing * (J_sw.T @ J_sw)
            g[:nv] -= cfg.w_swing * (J_sw.T @ b_sw)

        # --- Dynamics, CoM rows (eq 37): M_c[:6] nu_dot - J_com^T f = -h_c[:6] + tau_ext[:6].
        A = qp.A
        A[:, :nv] = Mc[:6]
        if cfg.decoupled_dynamics:
            A[:, 6:nv] = 0.0
        A[:, i_f:] = -Jf_com
        qp.b[:] = t_ext[:6] - hc[:6]

        # --- Friction pyramid bounds (eq 38): stance fz in [fz_min, fz_max], swing forces zero.
        lb, ub = qp.lb, qp.ub
        lb[:nv] = -np.inf
        ub[:nv] = np.inf
        for k in range(n_p):
            c = i_f + 3 * k
            if stance[k]:
                lb[c : c + 2] = -np.inf
                ub[c : c + 2] = np.inf
                lb[c + 2] = cfg.fz_min
                ub[c + 2] = cfg.fz_max
            else:
                lb[c : c + 3] = 0.0
                ub[c : c + 3] = 0.0

        result = qp.solve()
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

    def feedforward_torque(self, nu_dot: np.ndarray, forces: np.ndarray, tau_ext: np.ndarray) -> np.ndarray:
        """Eq 40: ``tau_ff = M_q qdd + (C nu)_q - J_st,j^T f - J_ext,j^T f_ext`` (joint rows).

        The plant's known viscous joint damping is added.
        """
        robot = self.robot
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
        return f"WeightedWBC(n={self.n}, n_eq=6, n_in={4 * self.n_p}, solver={self.config.solver!r})"
