"""Compiled kernels of :class:`~momentum_wbc.wbc.WeightedWBC`.

The NumPy path in ``weighted_wbc.py`` is the reference; ``tests/test_jit_wbc.py`` runs both on the same inputs.

:func:`build_qp` fills the QP of eq 39 in place: the desired CoM wrench of eq 25, the stacked least-squares
tasks (CoM wrench eq 27, base orientation, stance no-slip eq 36, swing rows eqs 28/33/34), the cost
``P = R + A^T W A``, ``q = -A^T W b``, the CoM rows of the dynamics (eq 37) and the box bounds of eq 38.
:func:`feedforward_torque` is eq 40. They exploit the tasks' structure: the CoM-wrench rows touch only the force
columns and every other task row only the acceleration columns, so ``A^T W A`` is block diagonal and rows of
zero weight are skipped.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit

# Indices of the scalar parameter vector ``prm`` of build_qp.
P_KP_SWING, P_KD_SWING, P_W_SWING, P_W_STANCE, P_FZ_MIN, P_FZ_MAX, P_K_AM, P_KD_STANCE, N_PRM = range(9)
# Offsets of the gain vector ``gains`` of build_qp: kp_com (6), kd_com (6), w_com (6), kp_orientation (3),
# kd_orientation (3), w_orientation (3: the orientation rows' weights).
G_KP_COM, G_KD_COM, G_W_COM, G_KP_ORI, G_KD_ORI, G_W_ORI, N_GAINS = 0, 6, 12, 18, 21, 24, 27


@njit
def _lu_factor(a, piv):  # pragma: no cover - compiled
    """LU factorization with partial pivoting in place (LAPACK ``dgetrf``'s algorithm); False if singular.

    For the 16 x 16 systems here a loop beats the LAPACK call's overhead.
    """
    n = a.shape[0]
    for k in range(n):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                p = i
        piv[k] = p
        if big == 0.0:
            return False
        if p != k:
            for j in range(n):
                a[k, j], a[p, j] = a[p, j], a[k, j]
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            f = a[i, k] * inv
            a[i, k] = f
            if f != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= f * a[k, j]
    return True


@njit
def _lu_solve(a, piv, x):  # pragma: no cover - compiled
    """Solve ``A x = b`` in place from :func:`_lu_factor`'s output (``x`` holds ``b`` on entry)."""
    n = a.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            x[k], x[p] = x[p], x[k]
    for i in range(n):
        s = x[i]
        for j in range(i):
            s -= a[i, j] * x[j]
        x[i] = s
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, n):
            s -= a[i, j] * x[j]
        x[i] = s / a[i, i]


@njit
def swing_compensation(J_st, J_sw, M_c, tau_sw, out):  # pragma: no cover - compiled
    """Eq 33's ``J_sw M_c^-1 P tau_sw`` with ``P = I - J_st^+ J_st`` and ``M_c = P M + I - P`` into ``out``.

    Mirrors ``WeightedWBC._swing_compensation`` (the same 1e-9 regularisation of ``J_st J_st^T``), with
    ``J_st^+ J_st = J_st^T (J_st J_st^T + 1e-9 I)^-1 J_st``. Returns False if a system is singular (``out`` is
    then untouched).
    """
    nv = M_c.shape[0]
    k = J_st.shape[0]
    P = np.zeros((nv, nv))
    for i in range(nv):
        P[i, i] = 1.0
    if k > 0:
        JJt = np.empty((k, k))
        for i in range(k):
            for j in range(i, k):
                s = 0.0
                for c in range(nv):
                    s += J_st[i, c] * J_st[j, c]
                JJt[i, j] = s
                JJt[j, i] = s
            JJt[i, i] += 1e-9
        piv = np.empty(k, dtype=np.int64)
        if not _lu_factor(JJt, piv):
            return False
        X = np.empty((nv, k))  # row c: (J J^T + reg)^-1 J[:, c]
        for c in range(nv):
            for i in range(k):
                X[c, i] = J_st[i, c]
            _lu_solve(JJt, piv, X[c])
        for r in range(k):  # P -= J^T X^T, rank-1 updates along rows
            for i in range(nv):
                f = J_st[r, i]
                if f != 0.0:
                    for j in range(nv):
                        P[i, j] -= f * X[j, r]
    Mproj = np.empty((nv, nv))
    for i in range(nv):
        for j in range(nv):
            Mproj[i, j] = -P[i, j]
        Mproj[i, i] += 1.0
        for c in range(nv):
            f = P[i, c]
            if f != 0.0:
                for j in range(nv):
                    Mproj[i, j] += f * M_c[c, j]
    x = np.empty(nv)
    for i in range(nv):
        s = 0.0
        for c in range(nv):
            s += P[i, c] * tau_sw[c]
        x[i] = s
    pivm = np.empty(nv, dtype=np.int64)
    if not _lu_factor(Mproj, pivm):
        return False
    _lu_solve(Mproj, pivm, x)
    for r in range(J_sw.shape[0]):
        s = 0.0
        for c in range(nv):
            s += J_sw[r, c] * x[c]
        out[r] = s
    return True


@njit
def log3_relative(Ra, Rb, out):  # pragma: no cover - compiled
    """``out = log(Ra Rb^T)`` (rotation vector, as ``pinocchio.log3``); False within 1e-3 rad of pi.

    ``theta = atan2(|vee(R - R^T)| / 2, (tr R - 1) / 2)`` and ``log R = theta / (2 sin theta) vee(R - R^T)``
    (the factor's Taylor series below 1e-5 rad). Near pi the axis is ill-conditioned in this form: the caller
    then uses ``pinocchio.log3``.
    """
    R = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            R[i, j] = Ra[i, 0] * Rb[j, 0] + Ra[i, 1] * Rb[j, 1] + Ra[i, 2] * Rb[j, 2]
    vx = R[2, 1] - R[1, 2]
    vy = R[0, 2] - R[2, 0]
    vz = R[1, 0] - R[0, 1]
    s = 0.5 * np.sqrt(vx * vx + vy * vy + vz * vz)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    theta = np.arctan2(s, c)
    if theta > np.pi - 1e-3:
        return False
    f = 0.5 * (1.0 + theta * theta / 6.0) if theta < 1e-5 else 0.5 * theta / s
    out[0] = f * vx
    out[1] = f * vy
    out[2] = f * vz
    return True


# fmt: off
@njit
def build_qp(
    M_c, h_c, Jc, dc, ppos, nu, hg, com, R_base, ref_pos, ref_vel, ref_acc, ref_rot, ref_omega, ref_domega, err,
    derr, stance, have_swing_ref, pos_ref, vel_ref, acc_ref, sw_index, foot_mask, t_st, t_sw, t_ext, compensate,
    orientation, momentum_task, decoupled, gains, prm, mg, reg, At, bt, sqrt_w, P,
    g, A, b, lb, ub, w_out, swing_acc, comp, condensed, Hr, gr, lbr, ubr, Lx, Y, x0, Ls, z, Z,
):  # pragma: no cover - compiled
    # fmt: on
    """Fill the QP of eq 39 (``P, g, A, b, lb, ub``) at the robot's current update; mirrors ``WeightedWBC.solve``.

    Args (arrays are written in place where noted):
        M_c, h_c: CoM-coordinate mass matrix and bias (eq 4). Jc, dc: point Jacobians (n_p, 3, nv) and drifts
        (n_p, 3) in CoM coordinates. ppos: point positions (n_p, 3). nu, hg, com, R_base: CoM-coordinate
        velocity, centroidal momentum, CoM position, base orientation. ref_*: the CoM reference of eq 25
        (:class:`~momentum_wbc.wbc.CoMReference`). err, derr: CoM pose error ``[r_ref - r, log(R_ref R^T)]``
        and velocity error (written).
        stance: bool per point. have_swing_ref: swing references given. pos_ref, vel_ref, acc_ref: swing
        references (n_p, 3). sw_index: (2, n_sw) flat indices of the swing rows per foot; foot_mask: (2, n_p)
        points of each foot. t_st, t_sw, t_ext:
        stance, swing and dynamics-row external generalized forces. compensate: apply eq 33. orientation,
        momentum_task, decoupled: the WBCConfig switches. gains: the vector gains indexed by ``G_*``; prm: the
        scalars indexed by ``P_*``; mg: weight vector m g; reg: diagonal of R. At, bt, sqrt_w: task scratch (written).
        w_out: eq 25's wrench (written). swing_acc: eq 33's accelerations (written). comp: eq 33's correction
        (written when computed).

        condensed: also run :func:`condense` into ``Hr, gr`` (with its scratch ``Lx, Y, x0, Ls, z, Z``) and copy
        the force bounds into ``lbr, ubr``.

    Returns:
        ``1 * right swinging + 2 * left swinging + 4 * compensation computed``, or -1 if eq 33's systems are
        singular (the caller then builds with NumPy, whose ``numpy.linalg.solve`` raises as before), -2 if the
        condensation failed (the full problem is filled), -3 if the orientation error is within 1e-3 rad of pi
        (nothing is filled: the caller builds with NumPy and ``pinocchio.log3``).
    """
    nv = M_c.shape[0]
    n_p = Jc.shape[0]
    n = P.shape[0]
    i_f = nv
    n_sw = sw_index.shape[1]
    r_st = 9
    r_sw = 9 + 3 * n_p
    # --- eq 25 and the errors
    if not log3_relative(ref_rot, R_base, err[3:]):
        return -3
    for a in range(3):
        err[a] = ref_pos[a] - com[a]
        derr[a] = ref_vel[a] - nu[a]
        derr[3 + a] = ref_omega[a] - nu[3 + a]
    for r in range(6):
        s = 0.0
        for c in range(3):
            s += M_c[r, c] * ref_acc[c]
        for c in range(3):
            s += M_c[r, 3 + c] * ref_domega[c]
        w_out[r] = gains[G_KP_COM + r] * err[r] + gains[G_KD_COM + r] * derr[r] + s
    for a in range(3):
        w_out[a] -= mg[a]
    if momentum_task:
        for a in range(3):
            w_out[3 + a] = -prm[P_K_AM] * hg[3 + a]
    # --- CoM wrench task (eq 27): force columns only
    for r in range(6):
        for k in range(n_p):
            for a in range(3):
                At[r, i_f + 3 * k + a] = Jc[k, a, r]
        bt[r] = w_out[r] - t_st[r]
    # --- orientation task (columns 3:6, identity, set once by the caller)
    for a in range(3):
        bt[6 + a] = (
            gains[G_KP_ORI + a] * err[3 + a] + gains[G_KD_ORI + a] * derr[3 + a] + ref_domega[a] if orientation else 0.0
        )
    # --- stance no-slip (eq 36, its points' velocity damped by WBCConfig.kd_stance) and swing rows (eq 28)
    kd_st = prm[P_KD_STANCE]
    for k in range(n_p):
        for a in range(3):
            row = r_st + 3 * k + a
            for c in range(nv):
                At[row, c] = Jc[k, a, c]
            bt[row] = -dc[k, a]
            if kd_st != 0.0:  # the point's velocity J nu, only when damped (the default 0 skips it)
                vel = 0.0
                for c in range(nv):
                    vel += Jc[k, a, c] * nu[c]
                bt[row] -= kd_st * vel
    for foot in range(2):
        for j in range(n_sw):
            idx = sw_index[foot, j]
            row = r_sw + foot * n_sw + j
            for c in range(nv):
                At[row, c] = Jc[idx // 3, idx % 3, c]
            bt[row] = 0.0
    for j in range(2 * n_sw):
        swing_acc[j] = 0.0
    flags = 0
    swinging0 = False
    swinging1 = False
    if have_swing_ref:
        n_st = 0
        for k in range(n_p):
            if stance[k]:
                n_st += 1
        for foot in range(2):
            foot_in_stance = False
            for k in range(n_p):
                if foot_mask[foot, k] and stance[k]:
                    foot_in_stance = True
            if foot_in_stance:
                continue
            if foot == 0:
                swinging0 = True
            else:
                swinging1 = True
            flags += 1 << foot
            seg0 = r_sw + foot * n_sw
            J_rows = At[seg0 : seg0 + n_sw, :nv]
            cmd = np.empty(n_sw)
            for j in range(n_sw):
                idx = sw_index[foot, j]
                xd = 0.0
                for c in range(nv):
                    xd += J_rows[j, c] * nu[c]
                cmd[j] = (
                    acc_ref[idx // 3, idx % 3]
                    + prm[P_KP_SWING] * (pos_ref[idx // 3, idx % 3] - ppos[idx // 3, idx % 3])
                    + (prm[P_KD_SWING] * (vel_ref[idx // 3, idx % 3] - xd))
                )
            if compensate:
                J_st = np.empty((3 * n_st, nv))
                i = 0
                for k in range(n_p):
                    if stance[k]:
                        for a in range(3):
                            for c in range(nv):
                                J_st[i, c] = Jc[k, a, c]
                            i += 1
                if not swing_compensation(J_st, J_rows, M_c, t_sw, comp):
                    return -1
                flags |= 4
                for j in range(n_sw):
                    cmd[j] -= comp[j]
            for j in range(n_sw):
                idx = sw_index[foot, j]
                bt[seg0 + j] = cmd[j] - dc[idx // 3, idx % 3]
                swing_acc[j] = cmd[j]
    # --- square-root row weights (eqs 27, 34, 36)
    m = bt.shape[0]
    for r in range(m):
        sqrt_w[r] = 0.0
    for r in range(6):
        sqrt_w[r] = np.sqrt(gains[G_W_COM + r])
    if orientation:
        for a in range(3):
            sqrt_w[6 + a] = np.sqrt(gains[G_W_ORI + a])
    for k in range(n_p):
        if stance[k]:
            for a in range(3):
                sqrt_w[r_st + 3 * k + a] = np.sqrt(prm[P_W_STANCE])
    for foot in range(2):
        if (foot == 0 and swinging0) or (foot == 1 and swinging1):
            for j in range(n_sw):
                sqrt_w[r_sw + foot * n_sw + j] = np.sqrt(prm[P_W_SWING])
    # --- P = R + A^T W A (block diagonal: accelerations | forces), g = -A^T W b
    for i in range(n):
        g[i] = 0.0
        for j in range(n):
            P[i, j] = 0.0
    for r in range(m):
        wr = sqrt_w[r]
        if wr == 0.0:
            continue
        w2 = wr * wr
        wb = w2 * bt[r]
        c0, c1 = (i_f, n) if r < 6 else (0, nv)
        for i in range(c0, c1):
            ai = At[r, i]
            if ai == 0.0:
                continue
            g[i] -= ai * wb
            wai = w2 * ai
            for j in range(i, c1):
                P[i, j] += wai * At[r, j]
    for i in range(n):
        P[i, i] += reg[i]
        for j in range(i + 1, n):
            P[j, i] = P[i, j]
    # --- dynamics, CoM rows (eq 37): M_c[:6] nu_dot - J_com^T f = -h_c[:6] + tau_ext[:6]
    for r in range(6):
        for c in range(nv):
            A[r, c] = M_c[r, c]
        if decoupled:
            for c in range(6, nv):
                A[r, c] = 0.0
        for c in range(i_f, n):
            A[r, c] = -At[r, c]
        b[r] = t_ext[r] - h_c[r]
    # --- bounds (eq 38): stance fz in [fz_min, fz_max], swing forces zero
    for c in range(nv):
        lb[c] = -np.inf
        ub[c] = np.inf
    for k in range(n_p):
        c = i_f + 3 * k
        if stance[k]:
            lb[c] = -np.inf
            ub[c] = np.inf
            lb[c + 1] = -np.inf
            ub[c + 1] = np.inf
            lb[c + 2] = prm[P_FZ_MIN]
            ub[c + 2] = prm[P_FZ_MAX]
        else:
            for a in range(3):
                lb[c + a] = 0.0
                ub[c + a] = 0.0
    if condensed:
        for c in range(n - nv):
            lbr[c] = lb[nv + c]
            ubr[c] = ub[nv + c]
        if not condense(P, g, A, b, nv, Hr, gr, Lx, Y, x0, Ls, z, Z):
            return -2
    return flags


@njit
def feedforward_torque(M_c, h_c, Jc, nu_dot, forces, tau_ext, damping, v, decoupled, out):  # pragma: no cover
    """Eq 40 into ``out``: ``M_q nu_dot + h_q - J_j^T f - tau_ext_j + D qdot``; mirrors the NumPy method."""
    nv = M_c.shape[0]
    n_p = Jc.shape[0]
    c0 = 6 if decoupled else 0
    for j in range(nv - 6):
        s = 0.0
        for c in range(c0, nv):
            s += M_c[6 + j, c] * nu_dot[c]
        f = 0.0
        for k in range(n_p):
            for a in range(3):
                f += Jc[k, a, 6 + j] * forces[k, a]
        out[j] = s + h_c[6 + j] - f - tau_ext[6 + j] + damping[j] * v[6 + j]


@njit
def joint_pd(q, v, nu_dot, tau_ff, dt, kp, kd, q_des, qd_des, tau):  # pragma: no cover - compiled
    """Eq 41 before the limits (``BipedController._joint_command``).

    The QP's joint acceleration integrated once into ``qd_des`` and twice into ``q_des``, and
    ``tau = tau_ff + kp (q_des - q) + kd (qd_des - qd)``.
    """
    nj = tau.shape[0]
    for j in range(nj):
        qd = v[6 + j] + nu_dot[6 + j] * dt
        qp = q[7 + j] + qd * dt
        qd_des[j] = qd
        q_des[j] = qp
        tau[j] = tau_ff[j] + kp * (qp - q[7 + j]) + kd * (qd - v[6 + j])


@njit
def clip_in_polytope(tau, tau_max, G, h_tol, out):  # pragma: no cover - compiled
    """``TorqueLimiter``'s fast path: ``out = clip(tau, -tau_max, tau_max)``; True if ``G out <= h_tol``.

    ``G`` with zero rows means no coupled limits (always True).
    """
    n = tau.shape[0]
    for j in range(n):
        x = tau[j]
        if x < -tau_max[j]:
            x = -tau_max[j]
        if x > tau_max[j]:
            x = tau_max[j]
        out[j] = x
    for r in range(G.shape[0]):
        s = 0.0
        for j in range(n):
            s += G[r, j] * out[j]
        if not s <= h_tol[r]:
            return False
    return True


@njit
def _cholesky(a, L):  # pragma: no cover - compiled
    """Lower Cholesky factor of the leading ``L.shape[0]`` block of ``a`` into ``L``; False if not positive."""
    n = L.shape[0]
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        d = np.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            t = a[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / d
        for i in range(j):
            L[i, j] = 0.0
    return True


@njit
def _cho_solve(L, x):  # pragma: no cover - compiled
    """Solve ``L L^T y = x`` in place."""
    n = L.shape[0]
    for i in range(n):
        s = x[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@njit
def condense(P, g, A, b, nv, Hr, gr, Lx, Y, x0, Ls, z, Z):  # pragma: no cover - compiled
    r"""Eliminate the accelerations from the QP of eq 39: a QP in the contact forces alone.

    The cost is block diagonal (``P = diag(H_x, H_f)``, see :func:`build_qp`) and the accelerations appear in one
    constraint, the CoM rows of the dynamics ``M_6 x = b + B f`` (eq 37, ``B = -A[:, nv:]``). For fixed ``f``
    the optimal ``x`` is ``x = x_0 + Y \lambda`` with ``x_0 = -H_x^{-1} g_x``, ``Y = H_x^{-1} M_6^T``,
    ``\lambda = S^{-1}(b - M_6 x_0 + B f) = z + Z f`` and ``S = M_6 Y``, and the cost left is
    ``1/2 (e + B f)^T S^{-1} (e + B f)``, ``e = b - M_6 x_0``. The reduced QP is therefore
    ``H_r = H_f + B^T S^{-1} B``, ``g_r = g_f + B^T S^{-1} e`` with the friction pyramids and bounds of eq 38
    unchanged: the same optimum as the full QP, 12 variables instead of 28 for BRUCE.

    Writes ``Hr, gr`` and the recovery data ``Y, x0, z, Z`` (for :func:`expand`); ``Lx, Ls`` are scratch.
    Returns False if ``H_x`` or ``S`` is not positive definite.
    """
    n = P.shape[0]
    nf = n - nv
    m = A.shape[0]
    if not _cholesky(P, Lx):
        return False
    for i in range(nv):
        x0[i] = -g[i]
    _cho_solve(Lx, x0)
    col = np.empty(nv)
    for r in range(m):
        for i in range(nv):
            col[i] = A[r, i]
        _cho_solve(Lx, col)
        for i in range(nv):
            Y[i, r] = col[i]
    S = np.empty((m, m))
    for r in range(m):
        for c in range(m):
            s = 0.0
            for i in range(nv):
                s += A[r, i] * Y[i, c]
            S[r, c] = s
    for r in range(m):  # symmetric to the last bit
        for c in range(r + 1, m):
            v = 0.5 * (S[r, c] + S[c, r])
            S[r, c] = v
            S[c, r] = v
    if not _cholesky(S, Ls):
        return False
    for r in range(m):
        s = b[r]
        for i in range(nv):
            s -= A[r, i] * x0[i]
        z[r] = s
    _cho_solve(Ls, z)
    colm = np.empty(m)
    for c in range(nf):
        for r in range(m):
            colm[r] = -A[r, nv + c]
        _cho_solve(Ls, colm)
        for r in range(m):
            Z[r, c] = colm[r]
    for i in range(nf):
        s = g[nv + i]
        for r in range(m):
            s += -A[r, nv + i] * z[r]
        gr[i] = s
        for j in range(i, nf):
            t = P[nv + i, nv + j]
            for r in range(m):
                t += -A[r, nv + i] * Z[r, j]
            Hr[i, j] = t
    for i in range(nf):
        for j in range(i + 1, nf):
            Hr[j, i] = Hr[i, j]
    return True


@njit
def expand(f, Y, x0, z, Z, zeta):  # pragma: no cover - compiled
    """The full solution ``zeta = [x_0 + Y (z + Z f), f]`` of :func:`condense`'s reduced QP."""
    nv = x0.shape[0]
    m = z.shape[0]
    lam = np.empty(m)
    for r in range(m):
        s = z[r]
        for c in range(f.shape[0]):
            s += Z[r, c] * f[c]
        lam[r] = s
    for i in range(nv):
        s = x0[i]
        for r in range(m):
            s += Y[i, r] * lam[r]
        zeta[i] = s
    for c in range(f.shape[0]):
        zeta[nv + c] = f[c]


@njit
def joint_command(q, v, nu_dot, tau_ff, dt, kp, kd, tau_max, G, h_tol, q_des, qd_des, tau_raw, tau):  # pragma: no cover
    """:func:`joint_pd` then :func:`clip_in_polytope` in one call (``tau_raw`` unclipped, ``tau`` clipped).

    Returns True if ``tau`` is final: every entry finite and inside the coupled limits; else the caller projects
    ``tau_raw`` with ``TorqueLimiter``.
    """
    joint_pd(q, v, nu_dot, tau_ff, dt, kp, kd, q_des, qd_des, tau_raw)
    for j in range(tau_raw.shape[0]):
        if not np.isfinite(tau_raw[j]):
            return False
    return clip_in_polytope(tau_raw, tau_max, G, h_tol, tau)


@njit
def expand_and_feedforward(
    f, Y, x0, z, Z, M_c, h_c, Jc, tau_ext, damping, v, decoupled, zeta, tau
):  # pragma: no cover - compiled
    """:func:`expand` (``zeta = [nu_dot, f]``) then :func:`feedforward_torque` (eq 40) into ``tau``, one call."""
    expand(f, Y, x0, z, Z, zeta)
    nv = x0.shape[0]
    n_p = Jc.shape[0]
    forces = zeta[nv:].reshape((n_p, 3))
    feedforward_torque(M_c, h_c, Jc, zeta[:nv], forces, tau_ext, damping, v, decoupled, tau)
