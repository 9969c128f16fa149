r"""The paper's leg observer (eqs 6-8, 17): joint-space momentum observer mapped to contact-point forces.

From a :class:`~momentum_wbc.model.base.RobotModel` updated at the measured state, the applied joint torque
and the WBC's ground forces, each tick forms, in CoM coordinates (eq 4),

* ``formulation="paper"`` (eqs 5-8): the leg momentum :math:`k = M_q \dot q` (the joint block of
  :math:`M_c`) and the known force :math:`C_q^T \dot q + \tau + J_{st,j}^T f_{gr} - D \dot q`. This drops the
  couplings :math:`M_{21}, M_{12}` and :math:`C_1, C_2` of eq 4 (eq 5's light-leg approximation), which the
  observer then sees as part of the disturbance;
* ``formulation="exact"``: the joint rows of the full generalized momentum :math:`p = M_c \nu`, whose rate is
  exactly :math:`\dot p = C_c^T \nu - G_c + S^T \tau + J^T f`; in CoM coordinates :math:`G_c` is zero on the
  joint rows, so the known force is :math:`(C_c^T \nu)_j + \tau + J_{st,j}^T f_{gr} - D \dot q`.

(:math:`D` is the plant's viscous joint damping when the model knows it.) The :class:`MomentumObserver`
estimate :math:`\hat F \approx J_{ext,j}^T f_{ext}` is then mapped to forces at the points where disturbances
are assumed to act (eq 17) with a damped pseudo-inverse,

.. math::

    \hat f = (J_{ext,j} J_{ext,j}^T + \lambda^2 I)^{-1} J_{ext,j} \hat F,

and split into stance and swing parts by the feet's contact state.

With Numba, :meth:`LegMomentumObserver.update` runs all of this (observer step included) in one compiled kernel,
:func:`~momentum_wbc.observer._kernels.leg_observer_tick`; the NumPy code here is the reference path
(``jit=False`` or ``MOMENTUM_WBC_JIT=0``), which ``tests/test_jit_observer.py`` compares it with.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy.linalg import lapack

from .._jit import use_jit
from .._validation import as_vector, check_positive
from ..exceptions import InputError
from ..model.base import FEET
from . import _kernels as _k
from .momentum_observer import MomentumObserver, ObserverConfig

LOGGER = logging.getLogger(__name__)


@dataclass(frozen=True)
class ExternalPoint:
    """A point where an external force is assumed to act (a row block of ``J_ext``).

    Attributes:
        foot: ``"right"`` or ``"left"`` (a point of that foot), or ``"base"`` (a point fixed on the floating
            base, e.g. the torso: its estimate counts as stance-side, compensated by the CoM task).
        offset: position in the foot frame [m] (base frame for ``"base"``); None is the centroid of the foot's
            contact points (the base origin for ``"base"``).
        name: label (default ``"<foot>_foot"`` or ``"<foot>_point<k>"``).
    """

    foot: str
    offset: tuple[float, float, float] | None = None
    name: str | None = None


#: One point per foot at its contact-point centroid: the swing-foot point and the stance-foot point.
DEFAULT_POINTS = (ExternalPoint("right"), ExternalPoint("left"))


@dataclass
class LegObserverConfig:
    """Configuration of a :class:`LegMomentumObserver`.

    Attributes:
        observer: gains and discretization of the joint-space observer.
        points: the points where disturbances are assumed to act (default: one per foot, the swing-foot and
            the stance-foot point). Each adds 3 unknowns; keep ``3 * len(points) <= nj`` for a unique fit.
        formulation: ``"paper"`` (eqs 5-8, leg momentum ``M_q qdot``) or ``"exact"`` (joint rows of
            ``M_c nu``, no eq-5 approximation).
        pinv_damping: damping ``lambda`` of the pseudo-inverse of eq 17 [m] (Jacobian entries are in m/rad);
            it biases a direction of singular value ``sigma`` by ``lambda^2 / sigma^2``.
        use_joint_damping: include the model's viscous joint damping ``-D qdot`` in the known force.
    """

    observer: ObserverConfig = field(default_factory=ObserverConfig)
    points: tuple[ExternalPoint, ...] = DEFAULT_POINTS
    formulation: Literal["paper", "exact"] = "paper"
    pinv_damping: float = 1e-3
    use_joint_damping: bool = True


@dataclass
class LegEstimate:
    """One tick's output of :class:`LegMomentumObserver` (world frame, CoM coordinates).

    Attributes:
        F_hat: estimated generalized joint disturbance, ``F_hat ~ J_ext,j^T f_ext`` (nj) [N m].
        f_hat: estimated force at each external point (n_ext x 3) [N], eq 17.
        in_contact: whether each point's foot is in contact (n_ext).
        f_hat_st: ``f_hat`` on stance feet, zero elsewhere (n_ext x 3).
        f_hat_sw: ``f_hat`` on swing feet, zero elsewhere (n_ext x 3).
        tau_ext_stance: ``J_ext,st^T f_hat_st`` in CoM coordinates (nv), what the WBC compensates on stance.
        tau_ext_swing: ``J_ext,sw^T f_hat_sw`` in CoM coordinates (nv).
        points: world positions of the external points (n_ext x 3) [m].
        residual: part of ``F_hat`` the point forces do not explain, ``F_hat - J_ext,j^T f_hat`` (nj).
    """

    F_hat: np.ndarray
    f_hat: np.ndarray
    in_contact: np.ndarray
    f_hat_st: np.ndarray
    f_hat_sw: np.ndarray
    tau_ext_stance: np.ndarray
    tau_ext_swing: np.ndarray
    points: np.ndarray
    residual: np.ndarray


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


class LegMomentumObserver:
    """Disturbances on the stance and swing legs from the joint-space momentum (paper section 2.2).

    Call :meth:`update` once per tick after ``robot.update(q, v)`` of the same tick.

    Args:
        robot: a :class:`~momentum_wbc.model.base.RobotModel` (e.g. ``momentum_wbc.load_robot("bruce")``).
        dt: observer period [s].
        config: :class:`LegObserverConfig` (default: order 3, 50 rad/s Butterworth, one point per foot).
        jit: compiled :meth:`update` (:func:`momentum_wbc.observer._kernels.leg_observer_tick`) if True, the
            NumPy reference if False; None follows :func:`momentum_wbc._jit.jit_available`.

    Raises:
        InputError: bad dt, gains, formulation, point feet or offsets.
    """

    def __init__(self, robot, dt: float, config: LegObserverConfig | None = None, *, jit: bool | None = None):
        self.config = config or LegObserverConfig()
        cfg = self.config
        if cfg.formulation not in ("paper", "exact"):
            raise InputError(f"config.formulation={cfg.formulation!r} but must be 'paper' or 'exact'")
        self.robot = robot
        self.nj = int(robot.nj)
        self.nv = int(robot.nv)
        self.dt = check_positive(dt, "dt")
        lambda2 = float(cfg.pinv_damping) ** 2
        if not np.isfinite(lambda2) or cfg.pinv_damping < 0:
            raise InputError(f"config.pinv_damping={cfg.pinv_damping} but must be finite and >= 0")
        self._lambda2_eye = lambda2 * np.eye(3 * len(cfg.points))
        self._jit = use_jit(jit)
        self.observer = MomentumObserver.from_config(cfg.observer, self.dt, self.nj, jit=self._jit)
        if not cfg.points:
            raise InputError("config.points is empty: give at least one ExternalPoint")
        contact_points = list(robot.config.contact_points)
        self._point_foot = np.array([FEET.index(cp.foot) for cp in contact_points], dtype=int)
        n_p = len(contact_points)
        self.point_names: list[str] = []
        self._ext_foot = np.zeros(len(cfg.points), dtype=int)
        weights = np.zeros((len(cfg.points), n_p))
        self._frame_points: list[tuple[int, int, np.ndarray]] = []  # (ext index, foot, offset) via foot_jac
        self._base_points: list[tuple[int, np.ndarray]] = []  # (ext index, offset in the base frame)
        for i, pt in enumerate(cfg.points):
            if pt.foot == "base":
                off = np.zeros(3) if pt.offset is None else as_vector(pt.offset, f"config.points[{i}].offset", 3)
                self._ext_foot[i] = 2  # "base": always counted as stance-side
                self._base_points.append((i, off))
                self.point_names.append(pt.name or f"base_point{i}")
                continue
            if pt.foot not in FEET:
                raise InputError(f"config.points[{i}].foot={pt.foot!r} but must be one of {(*FEET, 'base')}")
            f = FEET.index(pt.foot)
            self._ext_foot[i] = f
            idx = np.flatnonzero(self._point_foot == f)
            default_name = f"{pt.foot}_foot" if pt.offset is None else f"{pt.foot}_point{i}"
            self.point_names.append(pt.name or default_name)
            if pt.offset is None:
                if idx.size == 0:
                    raise InputError(f"config.points[{i}]: foot {pt.foot!r} has no contact points to average")
                weights[i, idx] = 1.0 / idx.size
                continue
            offset = as_vector(pt.offset, f"config.points[{i}].offset", 3)
            if hasattr(robot, "foot_jac"):
                self._frame_points.append((i, f, offset))
                continue
            # Affine combination of the foot's contact points (exact for a rigid foot).
            offs = np.array([contact_points[j].offset for j in idx], dtype=float)
            a = np.vstack([offs.T, np.ones(idx.size)])
            w, *_ = np.linalg.lstsq(a, np.append(offset, 1.0), rcond=None)
            if idx.size == 0 or np.linalg.norm(a @ w - np.append(offset, 1.0)) > 1e-9:
                raise InputError(
                    f"config.points[{i}].offset={offset.tolist()} is not in the affine hull of foot "
                    f"{pt.foot!r}'s contact points and the robot model has no foot_jac"
                )
            weights[i, idx] = w
        self._weights = weights
        self._foot_points = [self._point_foot == k for k in range(2)]
        # per-tick scratch and precomputed masks of the fast path in update()
        self._foot_mask = np.array(self._foot_points, dtype=bool).reshape(2, n_p)
        self._feet3 = np.ones(3, dtype=bool)  # (right, left, base=True), indexed by _ext_foot
        self._centroids_only = not self._frame_points and not self._base_points
        self._exact_fast = cfg.formulation == "exact" and hasattr(robot, "Tdot") and hasattr(robot, "v")
        self._p = np.zeros(self.nv)
        self._y = np.zeros(self.nv)
        self._tmp_nv = np.zeros(self.nv)
        self._known = np.zeros(self.nj)
        self._tmp_nj = np.zeros(self.nj)
        self._damping_vec = np.zeros(self.nj)
        if cfg.use_joint_damping:
            d = getattr(robot, "damping", None)
            if d is None:
                d = np.asarray(robot.config.damping, dtype=float)
                if d.ndim != 0:
                    d = np.zeros(self.nj)
                    LOGGER.warning("per-joint config.damping ignored: the model gives no joint order for it")
            self._damping_vec[:] = np.broadcast_to(np.asarray(d, dtype=float), (self.nj,))
        if self._jit:
            self._init_jit(lambda2)
        LOGGER.debug("LegMomentumObserver: %s formulation, points %s", cfg.formulation, self.point_names)

    def _init_jit(self, lambda2: float) -> None:
        """Constants and scratch of :func:`~momentum_wbc.observer._kernels.leg_observer_tick`."""
        nj, nv, n_p, n_ext = self.nj, self.nv, self._point_foot.shape[0], self.n_ext
        if self._exact_fast:
            form = _k.FORM_EXACT_FAST
        else:
            form = _k.FORM_PAPER if self.config.formulation == "paper" else _k.FORM_EXACT
        od, ow, op, *_, end = _k.leg_offsets(nj, nv, n_p, n_ext)
        lbuf = np.zeros(end)
        lbuf[0] = lambda2
        lbuf[od:ow] = self._damping_vec
        lbuf[ow:op] = self._weights.reshape(-1)
        self._lbuf = lbuf
        self._lib = np.concatenate(
            [[nj, nv, n_p, n_ext, form, int(self._centroids_only)], self._ext_foot, self._point_foot]
        ).astype(np.int64)
        oj, oa = _k.leg_offsets(nj, nv, n_p, n_ext)[5:7]
        self._jac_slice = slice(oj, oa)
        o_res, o_f, o_fst, o_fsw, o_pos, o_tst, o_tsw, o_end = _k.leg_out_offsets(nj, nv, n_ext)
        self._out_size = o_end
        bounds = (0, o_res, o_f, o_fst, o_fsw, o_pos, o_tst, o_tsw, o_end)
        # F_hat, residual, f_hat, f_hat_st, f_hat_sw, points, tau_ext_stance, tau_ext_swing
        self._out_slices = tuple(slice(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True))
        self._ext_shape = (n_ext, 3)
        self._tau_shape = (nj,)
        self._f_shapes = ((n_p, 3), (3 * n_p,))

    @property
    def n_ext(self) -> int:
        """Number of external points."""
        return self._ext_foot.shape[0]

    def reset(self) -> None:
        """Restart: the next :meth:`update` takes its momentum as the start (no start-up transient)."""
        self.observer.reset()

    def _checked_inputs(self, tau, f_gr) -> tuple[np.ndarray, np.ndarray]:
        """``tau`` (nj) and ``f_gr`` (n_points x 3 or 3 n_points) as float arrays, or :class:`InputError`."""
        nj = self.nj
        tau = np.asarray(tau, dtype=float)
        if tau.shape != (nj,) or not math.isfinite(tau.sum()):
            as_vector(tau, "tau", nj)  # raises with the message
        n_p = self._point_foot.shape[0]
        f = np.asarray(f_gr, dtype=float)
        if f.shape not in ((n_p, 3), (3 * n_p,)):
            raise InputError(f"f_gr has shape {f.shape} but should be ({n_p}, 3) or ({3 * n_p},)")
        if not math.isfinite(f.sum()):
            raise InputError("f_gr contains NaN or inf")
        return tau, f

    def momentum_and_known_force(self, tau, f_gr) -> tuple[np.ndarray, np.ndarray]:
        """The observer inputs at the robot's current state: ``(k, known_force)``, both (nj).

        Args:
            tau: applied joint torques (nj) [N m], model joint order.
            f_gr: ground forces at the robot's contact points, world frame (n_points x 3 or 3 n_points) [N].
        """
        robot = self.robot
        tau, f = self._checked_inputs(tau, f_gr)
        n_p = self._point_foot.shape[0]
        if self._exact_fast:
            k, known = self._exact_inputs(tau, f)
            return k.copy(), known.copy()
        nu = robot.nu
        qd = nu[6:]
        ground = f.reshape(-1) @ robot.point_jac_c.reshape(3 * n_p, -1)[:, 6:]  # J_st,j^T f_gr
        if self.config.formulation == "paper":
            m_q = robot.M_c[6:, 6:]
            k = m_q @ qd
            known = robot.C_c[6:, 6:].T @ qd
        else:
            k = robot.M_c[6:] @ nu
            known = robot.C_c[:, 6:].T @ nu
        known = known + tau + ground - self._damping_vec * qd
        return k, known

    def _exact_inputs(self, tau: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(k, known)`` of the exact formulation from checked ``tau`` and ``f_gr`` (views of scratch arrays).

        ``(C_c^T nu)_j`` without forming ``C_c``: with ``C_c = T^-T (C - M T^-1 dT/dt) T^-1`` and
        ``T^-1 nu = v``, ``C_c^T nu = T^-T (C^T v - dT/dt^T p)`` where ``p = T^-T M v = M_c nu``.
        """
        robot = self.robot
        nu = robot.nu
        p = self._p
        np.dot(robot.M_c, nu, out=p)  # generalized momentum M_c nu; its joint rows are k
        y = self._y
        np.dot(robot.v, robot.C, out=y)  # C^T v
        np.dot(p, robot.Tdot, out=self._tmp_nv)  # dT/dt^T p
        y -= self._tmp_nv
        known = self._known
        np.dot(y, robot.T_inv[:, 6:], out=known)  # (C_c^T nu)_j
        known += tau
        n_p = self._point_foot.shape[0]
        known += f.reshape(-1) @ robot.point_jac_c.reshape(3 * n_p, -1)[:, 6:]  # J_st,j^T f_gr
        np.multiply(self._damping_vec, nu[6:], out=self._tmp_nj)
        known -= self._tmp_nj
        return p[6:], known

    def external_jacobian(self) -> tuple[np.ndarray, np.ndarray]:
        """Jacobians (CoM coordinates, n_ext x 3 x nv) and world positions (n_ext x 3) of the points."""
        robot = self.robot
        n_p, _, nv = robot.point_jac_c.shape
        jac = (self._weights @ robot.point_jac_c.reshape(n_p, 3 * nv)).reshape(-1, 3, nv)
        pos = self._weights @ robot.point_pos
        for i, f, offset in self._frame_points:
            r_off = robot.foot_rot[f] @ offset
            jf = robot.foot_jac[f]
            jac[i] = (jf[:3] - _skew(r_off) @ jf[3:]) @ robot.T_inv
            pos[i] = robot.foot_pos[f] + r_off
        for i, offset in self._base_points:
            # world velocity of a base point: R v_b + (R w_b) x (R p) = R v_b - [R p]x R w_b (Pinocchio v)
            R = robot.R_base
            r_off = R @ offset
            jb = np.zeros((3, nv))
            jb[:, :3] = R
            jb[:, 3:6] = -_skew(r_off) @ R
            jac[i] = jb @ robot.T_inv
            pos[i] = robot.q[:3] + r_off
        return jac, pos

    def _feet_in_contact(self, contact) -> np.ndarray:
        c = np.asarray(contact, dtype=bool).reshape(-1)
        n_p = self._point_foot.shape[0]
        if c.shape == (2,):
            return c
        if c.shape == (n_p,):
            return (self._foot_mask & c).any(axis=1)
        raise InputError(f"contact has shape {c.shape} but should be (2,) per foot or ({n_p},) per point")

    def update(self, tau, f_gr, contact) -> LegEstimate:
        """One observer tick at the robot's current state.

        Args:
            tau: joint torques applied since the previous tick (nj) [N m], model joint order.
            f_gr: the WBC's ground forces at the robot's contact points, world frame (n_points x 3) [N]; zero
                rows for points not in contact.
            contact: contact state, per foot ``(right, left)`` or per contact point.

        Returns:
            The :class:`LegEstimate`.

        Raises:
            InputError: wrongly shaped or non-finite inputs.
        """
        if self._jit:
            return self._update_jit(tau, f_gr, contact)
        feet = self._feet_in_contact(contact)
        if self._exact_fast:
            tau, f = self._checked_inputs(tau, f_gr)
            k, known = self._exact_inputs(tau, f)
            if not math.isfinite(k.sum() + known.sum()):
                F_hat = self.observer.update(k, known)  # raises with the message
            F_hat = self.observer._step(k, known)
        else:
            k, known = self.momentum_and_known_force(tau, f_gr)
            F_hat = self.observer.update(k, known)
        robot = self.robot
        if self._centroids_only:
            n_p, _, nv = robot.point_jac_c.shape
            jac_flat = (self._weights @ robot.point_jac_c.reshape(n_p, 3 * nv)).reshape(-1, nv)
            pos = self._weights @ robot.point_pos
        else:
            jac, pos = self.external_jacobian()
            jac_flat = jac.reshape(-1, self.nv)
        feet3 = self._feet3
        feet3[:2] = feet
        in_contact = feet3[self._ext_foot]
        return self._map_to_points(F_hat, jac_flat, pos, in_contact)

    def _map_to_points(self, F_hat, jac_flat, pos, in_contact) -> LegEstimate:
        """Eq 17 and the stance/swing split of :meth:`update` (NumPy), from ``F_hat`` and ``J_ext`` (3 n_ext x nv)."""
        jj = jac_flat[:, 6:]  # J_ext,j (3 n_ext x nj)
        a = jj @ jj.T
        a += self._lambda2_eye
        jf = jj @ F_hat
        _, f_vec, info = lapack.dposv(a, jf)  # eq 17, damped: (J J^T + lambda^2 I) f = J F_hat
        if info != 0:
            f_vec = np.linalg.lstsq(a, jf, rcond=None)[0]
        f_hat = f_vec.reshape(-1, 3)
        f_st = f_hat * in_contact[:, None]
        f_sw = f_hat - f_st
        tau_st = f_st.reshape(-1) @ jac_flat
        tau_sw = f_sw.reshape(-1) @ jac_flat
        residual = F_hat - f_vec @ jj
        return LegEstimate(F_hat, f_hat, in_contact, f_st, f_sw, tau_st, tau_sw, pos, residual)

    def _update_jit(self, tau, f_gr, contact) -> LegEstimate:
        """:meth:`update` by :func:`~momentum_wbc.observer._kernels.leg_observer_tick` (same checks and errors)."""
        c = contact
        if not (type(c) is np.ndarray and c.dtype == np.bool_ and c.ndim == 1):
            c = np.asarray(contact, dtype=bool).reshape(-1)
        n_c = c.shape[0]
        if n_c != 2 and n_c != self._point_foot.shape[0]:
            self._feet_in_contact(c)  # raises with the message
        if not (
            type(tau) is np.ndarray
            and tau.dtype == np.float64
            and tau.shape == self._tau_shape
            and type(f_gr) is np.ndarray
            and f_gr.dtype == np.float64
            and f_gr.shape in self._f_shapes
        ):
            tau, f_gr = self._checked_inputs(tau, f_gr)  # converts, or raises with the message
        f = f_gr.reshape(-1) if f_gr.ndim == 2 else f_gr
        robot = self.robot
        if self._exact_fast:
            v, C, Tdot, T_inv = robot.v, robot.C, robot.Tdot, robot.T_inv
        else:
            v = robot.nu
            C = Tdot = T_inv = robot.C_c
        out = np.empty(self._out_size)
        in_contact = np.empty(self._ext_shape[0], dtype=np.bool_)
        sl = self._out_slices
        if not self._centroids_only:
            jac, pos = self.external_jacobian()
            self._lbuf[self._jac_slice] = jac.reshape(-1)
            out[sl[5]] = pos.reshape(-1)
        obs = self.observer
        status = _k.leg_observer_tick(
            robot.M_c, robot.nu, v, C, Tdot, T_inv, robot.point_jac_c, robot.point_pos, tau, f, c,
            obs._buf, obs._ib, self._lbuf, self._lib, out, in_contact,
        )  # fmt: skip
        shape = self._ext_shape
        if status != _k.ST_OK:
            if status != _k.ST_NOT_PD:
                self._raise_input_error(tau, f_gr)
            jac_flat = self._lbuf[self._jac_slice].reshape(-1, self.nv).copy()
            return self._map_to_points(out[sl[0]], jac_flat, out[sl[5]].reshape(shape), in_contact)
        return LegEstimate(
            out[sl[0]],
            out[sl[2]].reshape(shape),
            in_contact,
            out[sl[3]].reshape(shape),
            out[sl[4]].reshape(shape),
            out[sl[6]],
            out[sl[7]],
            out[sl[5]].reshape(shape),
            out[sl[1]],
        )

    def _raise_input_error(self, tau, f_gr) -> None:
        """The NumPy path's checks of the inputs the kernel found not finite: they raise :class:`InputError`."""
        tau, f = self._checked_inputs(tau, f_gr)
        if self._exact_fast:
            k, known = self._exact_inputs(tau, f)
        else:
            k, known = self.momentum_and_known_force(tau, f)
        self.observer.update(k, known)
        raise InputError("momentum or known force of the observer is not finite")  # pragma: no cover

    def __repr__(self) -> str:
        """Constructor-like representation."""
        return (
            f"LegMomentumObserver(robot={self.robot.config.name!r}, dt={self.dt}, "
            f"formulation={self.config.formulation!r}, points={self.point_names}, "
            f"observer={self.observer!r})"
        )
