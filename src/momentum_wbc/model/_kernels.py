r"""Compiled kernels of :class:`~momentum_wbc.model.PinocchioRobot`.

The NumPy path in ``pinocchio_model.py`` is the reference; ``tests/test_jit_model.py`` runs both on the same
states.

Pinocchio's ``computeAllTerms`` stays a Python call; :func:`model_update` then does, in one compiled call, what
``PinocchioRobot.update`` does with NumPy after it: the copies of Pinocchio's results (with the symmetrization
of ``M``), the CoM coordinates of eqs 3-4 (``T``, ``T^-1``, ``dT/dt``, ``nu``, ``M_c``, ``h_c``) and the contact
kinematics (feet and points, their Jacobians and drifts, in Pinocchio and CoM coordinates). The feet are read
from Pinocchio's joint quantities (``data.oMi``, the world-frame joint Jacobians ``data.J``, the joint
accelerations ``data.a`` at zero generalized acceleration) instead of ``updateFramePlacement`` /
``getFrameJacobian`` / ``getFrameAcceleration``, with the same formulas as those functions
(``LOCAL_WORLD_ALIGNED``); ``data.oMf`` is therefore not updated on this path.

The robot's arrays the kernel reads or writes are row blocks of two buffers, one ``nv`` wide
(:data:`WIDE_FIELDS`) and one 3 wide (:data:`NARROW_FIELDS`): each array argument costs a compiled call about
0.1 us to unpack and a ``reshape`` inside a kernel about as much, while row slices are free.

The products with ``T^-1`` and ``dT/dt`` use their structure (exact zeros skipped, not approximated):

.. math::

    T^{-1} = \begin{bmatrix} R^T & -R^T X R^T & -R^T B \\ 0 & R^T & 0 \\ 0 & 0 & I \end{bmatrix}, \qquad
    \dot T = \begin{bmatrix} \dot J_{com} \\ [0 \; R [\omega]_\times \; 0] \\ 0 \end{bmatrix}.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit

#: Arrays of the robot that are row blocks of its ``nv``-wide kernel buffer, in this order.
WIDE_FIELDS = (
    "v", "nle", "gravity", "nu", "h_c", "_w",
    "_support", "M", "T", "T_inv", "Tdot", "M_c", "_MTiTd", "_MTi", "foot_jac", "point_jac", "point_jac_c",
)  # fmt: skip
#: Arrays of the robot that are row blocks of its 3-wide kernel buffer, in this order.
NARROW_FIELDS = (
    "com", "vcom", "hg", "R_base", "_foot_pl", "_point_offsets", "foot_pos", "foot_rot", "point_pos",
    "point_drift", "point_drift_c",
)  # fmt: skip


def field_shapes(nv: int, n_p: int) -> dict[str, tuple[int, ...]]:
    """The robot's shapes of the :data:`WIDE_FIELDS` and :data:`NARROW_FIELDS`.

    ``_support`` (2 x nv) is 1.0 on the velocity columns of each foot's supporting joints, ``_foot_pl``
    (2 x 4 x 3) the feet's placements in their parent joints (rotation rows, then the translation), the other
    underscored fields are scratch or constants of the same names in ``PinocchioRobot``.
    """
    mat = (nv, nv)
    shapes = dict.fromkeys(("v", "nle", "gravity", "nu", "h_c", "_w"), (nv,))
    shapes.update(dict.fromkeys(("M", "T", "T_inv", "Tdot", "M_c", "_MTiTd", "_MTi"), mat))
    shapes.update(_support=(2, nv), foot_jac=(2, 6, nv), point_jac=(n_p, 3, nv), point_jac_c=(n_p, 3, nv))
    shapes.update(com=(3,), vcom=(3,), hg=(6,), R_base=(3, 3), _foot_pl=(2, 4, 3), _point_offsets=(n_p, 3))
    shapes.update(foot_pos=(2, 3), foot_rot=(2, 3, 3), point_pos=(n_p, 3), point_drift=(n_p, 3))
    shapes.update(point_drift_c=(n_p, 3))
    return shapes


def buffer_layout(nv: int, n_p: int) -> tuple[int, int, np.ndarray]:
    """Rows of the wide and narrow buffers and the ``[start, stop)`` rows of each field (wide, then narrow)."""
    shapes = field_shapes(nv, n_p)
    rows = []
    sizes = []
    for fields, width in ((WIDE_FIELDS, nv), (NARROW_FIELDS, 3)):
        start = 0
        for name in fields:
            stop = start + math.prod(shapes[name]) // width
            rows.append((start, stop))
            start = stop
        sizes.append(start)
    return sizes[0], sizes[1], np.array(rows, dtype=np.int64)


@njit
def state_norm(q, v):  # pragma: no cover - compiled
    """Norm of the quaternion ``q[3:7]``, or -1 if ``q`` or ``v`` has a non-finite entry.

    Mirrors the fast checks of ``PinocchioRobot.check_state`` (entry by entry, so finite inputs whose sum would
    overflow pass here too).
    """
    for i in range(q.shape[0]):
        if not math.isfinite(q[i]):
            return -1.0
    for i in range(v.shape[0]):
        if not math.isfinite(v[i]):
            return -1.0
    return math.sqrt(q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6])


@njit
def load_state(q_in, v_in, q, v, tol):  # pragma: no cover - compiled
    """Check ``(q_in, v_in)`` as ``PinocchioRobot.check_state`` does and copy them into ``q``, ``v``.

    The quaternion ``q[3:7]`` is divided by its norm when that is not 1. Nothing is written when an entry is
    not finite or the norm is off by more than ``tol``.

    Returns:
        True when the state was loaded; False otherwise (the caller raises through the checked path).
    """
    norm = state_norm(q_in, v_in)
    if norm < 0.0 or abs(norm - 1.0) > tol:
        return False
    for i in range(q_in.shape[0]):
        q[i] = q_in[i]
    if norm != 1.0:
        for i in range(3, 7):
            q[i] = q_in[i] / norm
    for i in range(v_in.shape[0]):
        v[i] = v_in[i]
    return True


@njit
def _right_mul_tinv(X, Ti, out):  # pragma: no cover - compiled
    """``out = X @ T^-1`` (``X`` is r x nv) from the nonzero blocks of ``T^-1`` (see the module docstring)."""
    nv = Ti.shape[0]
    for i in range(X.shape[0]):
        x0, x1, x2 = X[i, 0], X[i, 1], X[i, 2]
        for c in range(nv):
            out[i, c] = x0 * Ti[0, c] + x1 * Ti[1, c] + x2 * Ti[2, c]
        x3, x4, x5 = X[i, 3], X[i, 4], X[i, 5]
        for c in range(3, 6):
            out[i, c] += x3 * Ti[3, c] + x4 * Ti[4, c] + x5 * Ti[5, c]
        for c in range(6, nv):
            out[i, c] += X[i, c]


@njit
def _left_mul_tinv_t(Ti, Y, out):  # pragma: no cover - compiled
    """``out = T^-T @ Y`` (``Y`` is nv x c) from the nonzero blocks of ``T^-1`` (see the module docstring)."""
    nv = Ti.shape[0]
    n = Y.shape[1]
    for r in range(nv):
        t0, t1, t2 = Ti[0, r], Ti[1, r], Ti[2, r]
        for j in range(n):
            out[r, j] = t0 * Y[0, j] + t1 * Y[1, j] + t2 * Y[2, j]
        if r >= 6:
            for j in range(n):
                out[r, j] += Y[r, j]
        elif r >= 3:
            t3, t4, t5 = Ti[3, r], Ti[4, r], Ti[5, r]
            for j in range(n):
                out[r, j] += t3 * Y[3, j] + t4 * Y[4, j] + t5 * Y[5, j]


@njit
def model_update(
    d_M,
    d_nle,
    d_g,
    d_com,
    d_vcom,
    d_hg,
    d_R,
    d_Ag,
    d_dAg,
    d_J,
    d_Rj0,
    d_pj0,
    d_aj0,
    d_Rj1,
    d_pj1,
    d_aj1,
    mass,
    point_foot,
    W,
    N,
    L,
):  # pragma: no cover - compiled
    """Everything ``PinocchioRobot.update`` computes after ``computeAllTerms``, into the robot's buffers.

    ``d_M`` ... ``d_aj1`` are views of Pinocchio's data (see :func:`_model_update`), ``mass`` the total mass,
    ``point_foot`` the foot of each contact point, ``W`` and ``N`` the robot's wide and narrow buffers and ``L``
    their layout from :func:`buffer_layout`.
    """
    _model_update(
        d_M, d_nle, d_g, d_com, d_vcom, d_hg, d_R, d_Ag, d_dAg, d_J, d_Rj0, d_pj0, d_aj0, d_Rj1, d_pj1, d_aj1,
        mass, point_foot,
        # WIDE_FIELDS: v, nle, gravity, nu, h_c, _w (rows), then the blocks _support ... point_jac_c
        W[L[0, 0]], W[L[1, 0]], W[L[2, 0]], W[L[3, 0]], W[L[4, 0]], W[L[5, 0]],
        W[L[6, 0] : L[6, 1]], W[L[7, 0] : L[7, 1]], W[L[8, 0] : L[8, 1]], W[L[9, 0] : L[9, 1]],
        W[L[10, 0] : L[10, 1]], W[L[11, 0] : L[11, 1]], W[L[12, 0] : L[12, 1]], W[L[13, 0] : L[13, 1]],
        W[L[14, 0] : L[14, 1]], W[L[15, 0] : L[15, 1]], W[L[16, 0] : L[16, 1]],
        # NARROW_FIELDS: com, vcom (rows), then the blocks hg ... point_drift_c
        N[L[17, 0]], N[L[18, 0]], N[L[19, 0] : L[19, 1]], N[L[20, 0] : L[20, 1]], N[L[21, 0] : L[21, 1]],
        N[L[22, 0] : L[22, 1]], N[L[23, 0] : L[23, 1]], N[L[24, 0] : L[24, 1]], N[L[25, 0] : L[25, 1]],
        N[L[26, 0] : L[26, 1]], N[L[27, 0] : L[27, 1]],
    )  # fmt: skip


@njit
def _model_update(
    d_M,
    d_nle,
    d_g,
    d_com,
    d_vcom,
    d_hg,
    d_R,
    d_Ag,
    d_dAg,
    d_J,
    d_Rj0,
    d_pj0,
    d_aj0,
    d_Rj1,
    d_pj1,
    d_aj1,
    mass,
    point_foot,
    v,
    nle,
    gravity,
    nu,
    h_c,
    w,
    support,
    M,
    T,
    T_inv,
    Tdot,
    M_c,
    MTiTd,
    MTi,
    foot_jac,
    point_jac,
    point_jac_c,
    com,
    vcom,
    hg,
    R_base,
    foot_pl,
    offsets,
    foot_pos,
    foot_rot,
    point_pos,
    point_drift,
    point_drift_c,
):  # pragma: no cover - compiled
    """Everything ``PinocchioRobot.update`` computes after ``computeAllTerms``, in place.

    Mirrors the NumPy path: the copies in ``update`` (``M`` from its upper triangle), ``_update_com_coordinates``
    (eqs 3-4: ``T = [[J_com], [0 R 0], [0 0 I]]``, its block inverse, ``dT/dt`` from ``dAg`` and ``R [w]x``,
    ``nu = T v``, ``M_c = T^-T M T^-1``, ``M T^-1 dT/dt``, ``h_c = T^-T (nle - M T^-1 dT/dt v)``) and
    ``_point_kinematics`` (foot placements, ``LOCAL_WORLD_ALIGNED`` Jacobians and spatial accelerations, then per
    point ``p = p_f + r``, ``J = J_f,lin - [r]x J_f,ang``, drift ``a_f,lin + alpha_f x r + omega_f x (J v)``, and in
    CoM coordinates ``J T^-1`` and ``drift - J T^-1 dT/dt v``).

    Arguments, in order:
        d_M ... d_J: views of Pinocchio's ``data.M`` (upper triangle), ``nle``, ``g``, ``com[0]``, ``vcom[0]``,
            ``hg.vector``, ``oMi[1].rotation``, ``Ag``, ``dAg``, ``J`` (world-frame joint Jacobians).
        d_Rj0, d_pj0, d_aj0 (and ...1): rotation, translation of ``oMi`` and ``a[...].vector`` (zero generalized
            acceleration, joint frame) of the right (left) foot's parent joint.
        mass: total mass. point_foot: foot of each point.
        v ... point_drift_c: the robot's fields of :func:`field_shapes`, the 3-d ones (and ``hg``) as 2-d row
            blocks: ``foot_jac`` (12 x nv), ``point_jac(_c)`` (3 n_p x nv), ``hg`` (2 x 3), ``foot_pl`` (8 x 3),
            ``foot_rot`` (6 x 3). ``v`` and the constants are read, the others written; ``w``, ``MTi`` scratch.
    """
    nv = v.shape[0]
    n_p = offsets.shape[0]
    # ---- Pinocchio's results
    for i in range(nv):
        for j in range(i, nv):
            x = d_M[i, j]
            M[i, j] = x
            M[j, i] = x
        nle[i] = d_nle[i]
        gravity[i] = d_g[i]
    for i in range(3):
        com[i] = d_com[i]
        vcom[i] = d_vcom[i]
        hg[0, i] = d_hg[i]
        hg[1, i] = d_hg[3 + i]
        for j in range(3):
            R_base[i, j] = d_R[i, j]
    # ---- eq 3: T, dT/dt, T^-1, nu
    inv_m = 1.0 / mass
    for i in range(3):
        for j in range(nv):
            T[i, j] = d_Ag[i, j] * inv_m
            Tdot[i, j] = d_dAg[i, j] * inv_m
    wx, wy, wz = v[3], v[4], v[5]
    for i in range(3):
        r0, r1, r2 = R_base[i, 0], R_base[i, 1], R_base[i, 2]
        T[3 + i, 3] = r0
        T[3 + i, 4] = r1
        T[3 + i, 5] = r2
        # R [w]x, [w]x = [[0, -wz, wy], [wz, 0, -wx], [-wy, wx, 0]]
        Tdot[3 + i, 3] = r1 * wz - r2 * wy
        Tdot[3 + i, 4] = r2 * wx - r0 * wz
        Tdot[3 + i, 5] = r0 * wy - r1 * wx
    # T = [[A, B], [0, I]], A = [[R, X], [0, R]]: A^-1 = [[R^T, -R^T X R^T], [0, R^T]], -A^-1 B = [-R^T B; 0]
    for i in range(3):
        for j in range(3):
            T_inv[i, j] = R_base[j, i]
            T_inv[3 + i, 3 + j] = R_base[j, i]
    for i in range(3):  # -R^T B, and R^T X in MTi[:3, :3] (scratch)
        for j in range(3, nv):
            s = R_base[0, i] * T[0, j] + R_base[1, i] * T[1, j] + R_base[2, i] * T[2, j]
            if j >= 6:
                T_inv[i, j] = -s
            else:
                MTi[i, j - 3] = s
    for i in range(3):
        for j in range(3):
            T_inv[i, 3 + j] = -(MTi[i, 0] * R_base[j, 0] + MTi[i, 1] * R_base[j, 1] + MTi[i, 2] * R_base[j, 2])
    for i in range(3):
        s = 0.0
        for k in range(nv):
            s += T[i, k] * v[k]
        nu[i] = s
        nu[3 + i] = R_base[i, 0] * v[3] + R_base[i, 1] * v[4] + R_base[i, 2] * v[5]
    for i in range(6, nv):
        nu[i] = v[i]
    # ---- eq 4: M_c, M T^-1 dT/dt, h_c
    _right_mul_tinv(M, T_inv, MTi)
    _left_mul_tinv_t(T_inv, MTi, M_c)
    for i in range(nv):  # MTi @ Tdot: rows 0-2 of Tdot are dense, rows 3-5 nonzero in columns 3-5 only
        m0, m1, m2 = MTi[i, 0], MTi[i, 1], MTi[i, 2]
        for c in range(nv):
            MTiTd[i, c] = m0 * Tdot[0, c] + m1 * Tdot[1, c] + m2 * Tdot[2, c]
        m3, m4, m5 = MTi[i, 3], MTi[i, 4], MTi[i, 5]
        for c in range(3, 6):
            MTiTd[i, c] += m3 * Tdot[3, c] + m4 * Tdot[4, c] + m5 * Tdot[5, c]
    for i in range(nv):  # w = nle - (M T^-1 dT/dt) v (scratch)
        s = 0.0
        for k in range(nv):
            s += MTiTd[i, k] * v[k]
        w[i] = d_nle[i] - s
    for r in range(nv):
        s = T_inv[0, r] * w[0] + T_inv[1, r] * w[1] + T_inv[2, r] * w[2]
        if r >= 6:
            s += w[r]
        elif r >= 3:
            s += T_inv[3, r] * w[3] + T_inv[4, r] * w[4] + T_inv[5, r] * w[5]
        h_c[r] = s
    # ---- feet (LOCAL_WORLD_ALIGNED), as updateFramePlacement / getFrameJacobian / getFrameAcceleration
    acc = np.empty((2, 6))  # spatial acceleration at the foot origin (v_dot = 0), world axes
    vel = np.empty((2, 6))  # spatial velocity at the foot origin, world axes
    for f in range(2):
        if f == 0:
            Rj, pj, aj = d_Rj0, d_pj0, d_aj0
        else:
            Rj, pj, aj = d_Rj1, d_pj1, d_aj1
        tx, ty, tz = foot_pl[4 * f + 3, 0], foot_pl[4 * f + 3, 1], foot_pl[4 * f + 3, 2]
        for i in range(3):
            foot_pos[f, i] = pj[i] + (Rj[i, 0] * tx + Rj[i, 1] * ty + Rj[i, 2] * tz)
            for j in range(3):
                foot_rot[3 * f + i, j] = (
                    Rj[i, 0] * foot_pl[4 * f, j] + Rj[i, 1] * foot_pl[4 * f + 1, j] + Rj[i, 2] * foot_pl[4 * f + 2, j]
                )
        px, py, pz = foot_pos[f, 0], foot_pos[f, 1], foot_pos[f, 2]
        for c in range(nv):
            if support[f, c] != 0.0:
                lx, ly, lz = d_J[0, c], d_J[1, c], d_J[2, c]
                ax, ay, az = d_J[3, c], d_J[4, c], d_J[5, c]
                # linear velocity at the foot origin: v_o + w x p
                foot_jac[6 * f, c] = lx + (ay * pz - az * py)
                foot_jac[6 * f + 1, c] = ly + (az * px - ax * pz)
                foot_jac[6 * f + 2, c] = lz + (ax * py - ay * px)
                foot_jac[6 * f + 3, c] = ax
                foot_jac[6 * f + 4, c] = ay
                foot_jac[6 * f + 5, c] = az
            else:
                for i in range(6):
                    foot_jac[6 * f + i, c] = 0.0
        # a = R_j (a_lin + alpha x t), R_j alpha: the joint-frame acceleration moved to the foot origin t
        bx, by, bz = aj[3], aj[4], aj[5]
        l0 = aj[0] + (by * tz - bz * ty)
        l1 = aj[1] + (bz * tx - bx * tz)
        l2 = aj[2] + (bx * ty - by * tx)
        for i in range(3):
            acc[f, i] = Rj[i, 0] * l0 + Rj[i, 1] * l1 + Rj[i, 2] * l2
            acc[f, 3 + i] = Rj[i, 0] * bx + Rj[i, 1] * by + Rj[i, 2] * bz
        for i in range(6):
            s = 0.0
            for c in range(nv):
                s += foot_jac[6 * f + i, c] * v[c]
            vel[f, i] = s
    # ---- contact points
    tdv = np.empty(6)  # dT/dt v (its rows from 6 on are zero)
    for i in range(3):
        s = 0.0
        for k in range(nv):
            s += Tdot[i, k] * v[k]
        tdv[i] = s
        tdv[3 + i] = Tdot[3 + i, 3] * v[3] + Tdot[3 + i, 4] * v[4] + Tdot[3 + i, 5] * v[5]
    for r in range(nv):  # w = T^-1 dT/dt v (scratch)
        s = 0.0
        for k in range(6):
            s += T_inv[r, k] * tdv[k]
        w[r] = s
    for p in range(n_p):
        f = point_foot[p]
        o0, o1, o2 = offsets[p, 0], offsets[p, 1], offsets[p, 2]
        rx = foot_rot[3 * f, 0] * o0 + foot_rot[3 * f, 1] * o1 + foot_rot[3 * f, 2] * o2
        ry = foot_rot[3 * f + 1, 0] * o0 + foot_rot[3 * f + 1, 1] * o1 + foot_rot[3 * f + 1, 2] * o2
        rz = foot_rot[3 * f + 2, 0] * o0 + foot_rot[3 * f + 2, 1] * o1 + foot_rot[3 * f + 2, 2] * o2
        point_pos[p, 0] = foot_pos[f, 0] + rx
        point_pos[p, 1] = foot_pos[f, 1] + ry
        point_pos[p, 2] = foot_pos[f, 2] + rz
        for c in range(nv):
            ax, ay, az = foot_jac[6 * f + 3, c], foot_jac[6 * f + 4, c], foot_jac[6 * f + 5, c]
            # J_lin - [r]x J_ang = J_lin + J_ang x r
            point_jac[3 * p, c] = foot_jac[6 * f, c] + (ay * rz - az * ry)
            point_jac[3 * p + 1, c] = foot_jac[6 * f + 1, c] + (az * rx - ax * rz)
            point_jac[3 * p + 2, c] = foot_jac[6 * f + 2, c] + (ax * ry - ay * rx)
        bx, by, bz = acc[f, 3], acc[f, 4], acc[f, 5]
        wx, wy, wz = vel[f, 3], vel[f, 4], vel[f, 5]
        # point velocity v_f + omega x r, then drift a_f + alpha x r + omega x v_p
        vx = vel[f, 0] + (wy * rz - wz * ry)
        vy = vel[f, 1] + (wz * rx - wx * rz)
        vz = vel[f, 2] + (wx * ry - wy * rx)
        point_drift[p, 0] = (wy * vz - wz * vy) + (acc[f, 0] + (by * rz - bz * ry))
        point_drift[p, 1] = (wz * vx - wx * vz) + (acc[f, 1] + (bz * rx - bx * rz))
        point_drift[p, 2] = (wx * vy - wy * vx) + (acc[f, 2] + (bx * ry - by * rx))
    _right_mul_tinv(point_jac, T_inv, point_jac_c)
    for p in range(n_p):
        for i in range(3):
            s = 0.0
            for c in range(nv):
                s += point_jac[3 * p + i, c] * w[c]
            point_drift_c[p, i] = point_drift[p, i] - s


@njit
def coriolis_c(C, MTiTd, T_inv, C_c, scratch):  # pragma: no cover - compiled
    """Eq 4's ``C_c = T^-T (C - M T^-1 dT/dt) T^-1`` into ``C_c``; mirrors ``PinocchioRobot._update_coriolis_c``.

    ``C_c`` first holds ``C - M T^-1 dT/dt``; ``scratch`` (nv x nv) receives its product with ``T^-1``.
    """
    nv = C.shape[0]
    for i in range(nv):
        for j in range(nv):
            C_c[i, j] = C[i, j] - MTiTd[i, j]
    _right_mul_tinv(C_c, T_inv, scratch)
    _left_mul_tinv_t(T_inv, scratch, C_c)
