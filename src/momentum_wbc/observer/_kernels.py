r"""Compiled kernels of the observers' per-tick updates (Numba; plain Python without it).

The NumPy methods are the reference; ``tests/test_jit_observer.py`` runs both paths on the same inputs.

* :func:`momentum_step` mirrors ``MomentumObserver._step``: the interval-mean disturbance
  :math:`\bar F_n = (k_n - k_{n-1}) / \Delta t - \bar w` and the exact-ZOH step
  :math:`x_n = \Phi x_{n-1} + \Gamma \bar F_n` of eqs 9-16 (module docstring of ``momentum_observer.py``).
* :func:`leg_observer_tick` mirrors ``LegMomentumObserver.update``: the momentum and known force of eqs 6-8 (or
  the exact joint rows of :math:`M_c \nu`), the observer step, the damped pseudo-inverse of eq 17 by a Cholesky
  solve, and the stance/swing split.
* :func:`com_wrench_tick` mirrors ``CoMWrenchObserver.update``: the known centroidal wrench
  :math:`[\sum f + m g; \sum (p - c) \times f]` and the observer step.

State and constants live in flat preallocated arrays (Numba's call cost grows with the number of arguments):

* observer: ``obuf`` (float) laid out by :func:`observer_offsets`, ``oib`` (int64)
  ``[size, order, quadrature (0 trapezoidal, 1 left, 2 right), have_k, have_w]``;
* leg observer: ``lbuf`` (float) laid out by :func:`leg_offsets`, ``lib`` (int64) ``[nj, nv, n_points, n_ext,
  formulation (0 exact from C and dT/dt, 1 exact from C_c, 2 paper), compute_jac, ext_foot (n_ext),
  point_foot (n_points)]``; the per-tick outputs in ``out`` laid out by :func:`leg_out_offsets`.

Kernels return a status: 0 done; a nonzero status means an input was not finite (nothing was changed: the caller
re-runs the NumPy checks, which raise the error naming the argument) or, for the leg observer, 4: the matrix
of eq 17 is not positive definite (the observer step is done and ``out`` holds ``F_hat`` and the points; the
caller finishes with the NumPy least-squares path).
"""

from __future__ import annotations

import math

from .._jit import njit

#: Quadrature codes of ``oib[2]``.
QUADRATURE_CODES = {"trapezoidal": 0, "left": 1, "right": 2}
#: Formulation codes of ``lib[4]``: exact from C and dT/dt, exact from C_c, paper.
FORM_EXACT_FAST, FORM_EXACT, FORM_PAPER = 0, 1, 2
#: Statuses: inputs not finite (tau, f_gr, momentum or known force), eq 17 not positive definite.
ST_OK, ST_TAU, ST_FORCE, ST_MOMENTUM, ST_NOT_PD = range(5)


@njit
def observer_offsets(n, r):  # pragma: no cover - compiled
    """Offsets of the observer state in ``obuf`` and its length.

    ``obuf = [1 / dt, x (n r), scratch (r), k_prev (n), w_prev (n), raw (n), Phi (n r r), Gamma (n r)]``.
    """
    ox = 1
    ot = ox + n * r
    okp = ot + r
    owp = okp + n
    oraw = owp + n
    ophi = oraw + n
    og = ophi + n * r * r
    end = og + n * r
    return ox, ot, okp, owp, oraw, ophi, og, end


@njit
def leg_offsets(nj, nv, n_p, n_ext):  # pragma: no cover - compiled
    """Offsets of the leg observer's constants and scratch in ``lbuf`` and its length.

    ``lbuf = [lambda^2, damping (nj), weights (n_ext n_p), p (nv), y (nv), known (nj), J_ext (3 n_ext nv),
    A (m m), b (m)]`` with ``m = 3 n_ext``.
    """
    m = 3 * n_ext
    od = 1
    ow = od + nj
    op = ow + n_ext * n_p
    oy = op + nv
    ok = oy + nv
    oj = ok + nj
    oa = oj + m * nv
    ob = oa + m * m
    end = ob + m
    return od, ow, op, oy, ok, oj, oa, ob, end


@njit
def leg_out_offsets(nj, nv, n_ext):  # pragma: no cover - compiled
    """Offsets of the leg observer's outputs in ``out`` (after ``F_hat`` at 0) and its length.

    ``out = [F_hat (nj), residual (nj), f_hat, f_hat_st, f_hat_sw, points (3 n_ext each), tau_ext_stance,
    tau_ext_swing (nv each)]``.
    """
    m = 3 * n_ext
    o_res = nj
    o_f = 2 * nj
    o_fst = o_f + m
    o_fsw = o_fst + m
    o_pos = o_fsw + m
    o_tst = o_pos + m
    o_tsw = o_tst + nv
    end = o_tsw + nv
    return o_res, o_f, o_fst, o_fsw, o_pos, o_tst, o_tsw, end


@njit
def _observer_step(obuf, oib, k, w, est):  # pragma: no cover - compiled
    """``MomentumObserver._step`` on ``obuf``/``oib``: ``x_n = Phi x_{n-1} + Gamma Fbar_n``; ``est = x_n[:, -1]``."""
    n = oib[0]
    r = oib[1]
    ox, ot, okp, owp, oraw, ophi, og, _ = observer_offsets(n, r)
    if oib[3] == 0:  # first sample: it starts the integration, the estimate stays the initial one
        for i in range(n):
            obuf[okp + i] = k[i]
            obuf[owp + i] = w[i]
            est[i] = obuf[ox + i * r + r - 1]
        oib[3] = 1
        oib[4] = 1
        return
    inv_dt = obuf[0]
    quad = oib[2]
    have_w = oib[4] != 0
    for i in range(n):
        wp = obuf[owp + i] if have_w else w[i]
        d = (k[i] - obuf[okp + i]) * inv_dt
        if quad == 0:
            d -= (w[i] + wp) * 0.5
        elif quad == 1:
            d -= wp
        else:
            d -= w[i]
        obuf[oraw + i] = d
        xi = ox + i * r
        pi = ophi + i * r * r
        gi = og + i * r
        for a in range(r):
            s = 0.0
            for b in range(r):
                s += obuf[xi + b] * obuf[pi + a * r + b]
            obuf[ot + a] = s + d * obuf[gi + a]
        for a in range(r):
            obuf[xi + a] = obuf[ot + a]
        est[i] = obuf[xi + r - 1]
        obuf[okp + i] = k[i]
        obuf[owp + i] = w[i]
    oib[4] = 1


@njit
def momentum_step(obuf, oib, k, w, est):  # pragma: no cover - compiled
    """``MomentumObserver._step`` (checked inputs): one exact-ZOH step, the new estimate into ``est``."""
    _observer_step(obuf, oib, k, w, est)
    return ST_OK


@njit
def leg_observer_tick(
    M_c, nu, v, C, Tdot, T_inv, pjc, ppos, tau, f, contact, obuf, oib, lbuf, lib, out, in_contact
):  # pragma: no cover - compiled
    r"""``LegMomentumObserver.update``: observer inputs, observer step, eq 17 and the stance/swing split.

    Args:
        M_c: ``robot.M_c``.
        nu: ``robot.nu``.
        v: ``robot.v`` (formulation 0; unused otherwise).
        C: ``robot.C`` for formulation 0, ``robot.C_c`` for formulations 1 and 2.
        Tdot: ``robot.Tdot`` (formulation 0; unused otherwise).
        T_inv: ``robot.T_inv`` (formulation 0; unused otherwise).
        pjc: ``robot.point_jac_c`` (n_points x 3 x nv).
        ppos: ``robot.point_pos`` (n_points x 3).
        tau: applied joint torque (nj).
        f: the WBC's ground forces, flat (3 n_points).
        contact: per foot (2) or per contact point (n_points), bool.
        obuf: the joint-space observer's float state (see the module docstring).
        oib: the joint-space observer's int state.
        lbuf: constants and scratch; ``J_ext`` is read from it when ``lib[5] == 0`` (and ``points`` from
            ``out``), else formed from the contact-point weights.
        lib: integer constants.
        out: the float outputs (see :func:`leg_out_offsets`).
        in_contact: output, whether each external point counts as stance-side (n_ext).

    Formulation 0 is ``_exact_inputs``: ``k = (M_c nu)_j``, ``(C_c^T nu)_j = (T^-T (C^T v - dT/dt^T M_c nu))_j``;
    1 is ``k = M_c[6:] nu``, ``C_c[:, 6:]^T nu``; 2 (paper, eqs 6-8) ``k = M_q qdot``, ``C_q^T qdot``. The known
    force adds ``tau + J_st,j^T f_gr - D qdot``. Eq 17: ``(J J^T + lambda^2 I) f_hat = J F_hat``, J = J_ext,j.
    """
    nj = lib[0]
    nv = lib[1]
    n_p = lib[2]
    n_ext = lib[3]
    form = lib[4]
    m = 3 * n_ext
    od, ow, op, oy, ok, oj, oa, ob, _ = leg_offsets(nj, nv, n_p, n_ext)
    o_res, o_f, o_fst, o_fsw, o_pos, o_tst, o_tsw, _ = leg_out_offsets(nj, nv, n_ext)
    # input checks of _checked_inputs (tau entrywise as as_vector, f_gr on its sum)
    for j in range(nj):
        if not math.isfinite(tau[j]):
            return ST_TAU
    s = 0.0
    for i in range(3 * n_p):
        s += f[i]
    if not math.isfinite(s):
        return ST_FORCE
    # momentum k (into p[6:]) and the known force
    if form == FORM_EXACT_FAST:
        for i in range(nv):
            s = 0.0
            for j in range(nv):
                s += M_c[i, j] * nu[j]
            lbuf[op + i] = s
        for j in range(nv):
            s1 = 0.0
            s2 = 0.0
            for i in range(nv):
                s1 += v[i] * C[i, j]
                s2 += lbuf[op + i] * Tdot[i, j]
            lbuf[oy + j] = s1 - s2
        for j in range(nj):
            s = 0.0
            for i in range(nv):
                s += lbuf[oy + i] * T_inv[i, 6 + j]
            lbuf[ok + j] = s
    elif form == FORM_EXACT:
        for j in range(nj):
            s1 = 0.0
            s2 = 0.0
            for i in range(nv):
                s1 += M_c[6 + j, i] * nu[i]
                s2 += C[i, 6 + j] * nu[i]
            lbuf[op + 6 + j] = s1
            lbuf[ok + j] = s2
    else:
        for j in range(nj):
            s1 = 0.0
            s2 = 0.0
            for i in range(nj):
                s1 += M_c[6 + j, 6 + i] * nu[6 + i]
                s2 += C[6 + i, 6 + j] * nu[6 + i]
            lbuf[op + 6 + j] = s1
            lbuf[ok + j] = s2
    sk = 0.0
    sw = 0.0
    for j in range(nj):
        g = 0.0
        for pt in range(n_p):
            for a in range(3):
                g += f[3 * pt + a] * pjc[pt, a, 6 + j]
        w = lbuf[ok + j] + tau[j]
        w += g
        w -= lbuf[od + j] * nu[6 + j]
        lbuf[ok + j] = w
        sk += lbuf[op + 6 + j]
        sw += w
    if not (math.isfinite(sk) and math.isfinite(sw)):
        return ST_MOMENTUM
    F_hat = out[0:nj]
    _observer_step(obuf, oib, lbuf[op + 6 : op + 6 + nj], lbuf[ok : ok + nj], F_hat)
    # contact state per foot, then per external point (foot 2 = base: stance-side)
    foot0 = False
    foot1 = False
    if contact.shape[0] == 2:
        foot0 = contact[0]
        foot1 = contact[1]
    else:
        for pt in range(n_p):
            if contact[pt]:
                if lib[6 + n_ext + pt] == 0:
                    foot0 = True
                else:
                    foot1 = True
    for e in range(n_ext):
        fe = lib[6 + e]
        in_contact[e] = True if fe == 2 else (foot0 if fe == 0 else foot1)
    # J_ext (3 n_ext x nv) and the points from the contact-point weights
    if lib[5] != 0:
        for e in range(n_ext):
            for a in range(3):
                row = oj + (3 * e + a) * nv
                for c in range(nv):
                    s = 0.0
                    for pt in range(n_p):
                        s += lbuf[ow + e * n_p + pt] * pjc[pt, a, c]
                    lbuf[row + c] = s
                s = 0.0
                for pt in range(n_p):
                    s += lbuf[ow + e * n_p + pt] * ppos[pt, a]
                out[o_pos + 3 * e + a] = s
    # eq 17: A = J J^T + lambda^2 I, b = J F_hat (J = joint columns of J_ext), Cholesky A = L L^T in place
    lam2 = lbuf[0]
    for i in range(m):
        ri = oj + i * nv + 6
        s = 0.0
        for c in range(nj):
            s += lbuf[ri + c] * F_hat[c]
        lbuf[ob + i] = s
        for k in range(i + 1):
            rk = oj + k * nv + 6
            s = 0.0
            for c in range(nj):
                s += lbuf[ri + c] * lbuf[rk + c]
            lbuf[oa + i * m + k] = s + lam2 if k == i else s
    for j in range(m):
        d = lbuf[oa + j * m + j]
        for k in range(j):
            d -= lbuf[oa + j * m + k] ** 2
        if not d > 0.0:
            return ST_NOT_PD
        d = math.sqrt(d)
        lbuf[oa + j * m + j] = d
        for i in range(j + 1, m):
            s = lbuf[oa + i * m + j]
            for k in range(j):
                s -= lbuf[oa + i * m + k] * lbuf[oa + j * m + k]
            lbuf[oa + i * m + j] = s / d
    for i in range(m):  # L y = b
        s = lbuf[ob + i]
        for k in range(i):
            s -= lbuf[oa + i * m + k] * lbuf[ob + k]
        lbuf[ob + i] = s / lbuf[oa + i * m + i]
    for i in range(m - 1, -1, -1):  # L^T f = y
        s = lbuf[ob + i]
        for k in range(i + 1, m):
            s -= lbuf[oa + k * m + i] * out[o_f + k]
        out[o_f + i] = s / lbuf[oa + i * m + i]
    # stance/swing split, their generalized forces J_ext^T f and the residual F_hat - J^T f_hat
    for i in range(m):
        fi = out[o_f + i]
        if in_contact[i // 3]:
            out[o_fst + i] = fi
            out[o_fsw + i] = 0.0
        else:
            out[o_fst + i] = 0.0
            out[o_fsw + i] = fi
    for c in range(nv):
        s1 = 0.0
        s2 = 0.0
        for i in range(m):
            jv = lbuf[oj + i * nv + c]
            s1 += out[o_fst + i] * jv
            s2 += out[o_fsw + i] * jv
        out[o_tst + c] = s1
        out[o_tsw + c] = s2
    for j in range(nj):
        s = 0.0
        for i in range(m):
            s += out[o_f + i] * lbuf[oj + i * nv + 6 + j]
        out[o_res + j] = F_hat[j] - s
    return ST_OK


@njit
def com_wrench_tick(hg, com, p, f, prm, obuf, oib, est):  # pragma: no cover - compiled
    r"""``CoMWrenchObserver.update``: known wrench ``[sum f + m g; sum (p - c) x f]`` and the observer step.

    ``prm`` is ``[mass, g_x, g_y, g_z, known wrench (6, scratch)]``; ``p`` and ``f`` are (n x 3). A nonzero
    status means ``com``, ``p``, ``f`` or ``hg`` is not finite or the known wrench overflows (nothing changed: the
    NumPy path raises the matching error).
    """
    for a in range(3):
        if not math.isfinite(com[a]):
            return ST_TAU
    n = p.shape[0]
    for i in range(n):
        for a in range(3):
            if not (math.isfinite(f[i, a]) and math.isfinite(p[i, a])):
                return ST_FORCE
    for a in range(6):
        if not math.isfinite(hg[a]):
            return ST_MOMENTUM
    w = prm[4:10]
    mass = prm[0]
    fx = 0.0
    fy = 0.0
    fz = 0.0
    mx = 0.0
    my = 0.0
    mz = 0.0
    for i in range(n):
        dx = p[i, 0] - com[0]
        dy = p[i, 1] - com[1]
        dz = p[i, 2] - com[2]
        f0 = f[i, 0]
        f1 = f[i, 1]
        f2 = f[i, 2]
        fx += f0
        fy += f1
        fz += f2
        mx += dy * f2 - dz * f1
        my += dz * f0 - dx * f2
        mz += dx * f1 - dy * f0
    w[0] = fx + mass * prm[1]
    w[1] = fy + mass * prm[2]
    w[2] = fz + mass * prm[3]
    w[3] = mx
    w[4] = my
    w[5] = mz
    s = 0.0
    for a in range(6):
        s += w[a]
    if not math.isfinite(s):
        return ST_MOMENTUM
    _observer_step(obuf, oib, hg, w, est)
    return ST_OK
