r"""Compiled kernels of the step planner (eq 23) and of the swing trajectory (eq 24).

The NumPy / Python-float code in ``step_planner.py`` and ``swing.py`` is the reference;
``tests/test_jit_planner.py`` runs both paths on the same inputs. Each kernel mirrors one method and does the
same operations in the same order (results agree to rounding, ~1e-16).

Layouts:

* ``cfg`` (planner constants, :func:`planner_constants`): ``step_duration, t_min, step_x_min, step_x_max,
  stance_width, step_y_min, step_y_max, max_yaw_step, omega, W_b[0], W_b[1], W_l[0], W_l[1], w_eta,
  t_max, next_swing_travel, step_y_slope``.
* ``nom`` (:func:`build_qp` output, the fields of :class:`~momentum_wbc.planner.lipm.NominalStep`):
  ``duration, length, width, drift, yaw_step, omega, sigma``.
* swing state ``seg`` (4 x 14): one row per polynomial coordinate, rows ``x, y`` (horizontal segment),
  ``z_up`` (lift segment, absent when ``flags[0] == 0``), ``z_down``; columns ``t_start, duration, p0, v0, a0,
  p1, v1, a1, c0..c5``.
* swing parameters ``spar`` (:func:`swing_parameters`): ``apex_height, apex_fraction, v_td_x, v_td_y, v_td_z,
  replan_cutoff, min_segment_time, horizontal_end_fraction``; ``flags[0]`` (int64) is 1 while the lift segment exists.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit

# Columns of a swing segment row.
S_T0, S_DUR, S_BC, S_C = 0, 1, 2, 8
SEG_COLS = 14
ROW_X, ROW_Y, ROW_UP, ROW_DOWN = 0, 1, 2, 3
# Entries of the swing parameter vector.
P_APEX_H, P_APEX_F, P_VTD, P_CUTOFF, P_MIN_SEG, P_XY_END = 0, 1, 2, 5, 6, 7
N_SPAR = 8


def planner_constants(cfg) -> np.ndarray:
    """The ``cfg`` vector of :func:`build_qp` from a :class:`~momentum_wbc.planner.PlannerConfig`."""
    return np.array(
        [
            cfg.step_duration,
            cfg.t_min,
            cfg.step_x_min,
            cfg.step_x_max,
            cfg.stance_width,
            cfg.step_y_min,
            cfg.step_y_max,
            cfg.max_yaw_step,
            cfg.omega,
            cfg.weight_offset[0],
            cfg.weight_offset[1],
            cfg.weight_step[0],
            cfg.weight_step[1],
            cfg.weight_eta,
            cfg.t_max,
            cfg.next_swing_travel,
            cfg.step_y_slope,
        ],
        dtype=float,
    )


def swing_parameters(cfg) -> np.ndarray:
    """The ``spar`` vector of the swing kernels from a :class:`~momentum_wbc.planner.SwingConfig`."""
    out = np.zeros(N_SPAR)
    out[P_APEX_H] = cfg.apex_height
    out[P_APEX_F] = cfg.apex_fraction
    out[P_VTD : P_VTD + 3] = [float(v) for v in cfg.touchdown_velocity]
    out[P_CUTOFF] = cfg.replan_cutoff
    out[P_MIN_SEG] = cfg.min_segment_time
    out[P_XY_END] = cfg.horizontal_end_fraction
    return out


# --- step planner ---------------------------------------------------------------------------------------
@njit
def build_qp(cfg, vx, vy, yaw_rate, stance_right, P, q, A, b, G, h, x_nom, rel_yaws, nom):  # pragma: no cover
    r"""QP data of eq 23 for (stance side, command): mirrors ``nominal_step`` and ``DCMStepPlanner._build``.

    Fills ``P, q, A, b, G`` (zeroed first), the kinematic rows of ``h`` (its last two, the timing bounds,
    are set per tick), the nominal solution ``x_nom``, the relative yaws ``k * yaw_step`` and ``nom``.
    ``stance_right`` is True when the right foot is in stance (the first step then lands left).
    """
    # nominal_step (Khadiv et al. 2020): duration, length, drift, yaw step, sigma = e^{omega T_nom}.
    duration = cfg[0]
    t_min, x_min, x_max = cfg[1], cfg[2], cfg[3]
    if vx > 0.0 and vx * duration > x_max:
        duration = max(t_min, x_max / vx)
    elif vx < 0.0 and vx * duration < x_min:
        duration = max(t_min, x_min / vx)
    length = min(max(vx * duration, x_min), x_max)
    w = cfg[4]
    y_min, y_max = cfg[5], cfg[6]
    drift_max = max(0.0, min(w - y_min, y_max - w))
    drift = min(max(vy * duration, -drift_max), drift_max)
    yaw_step = min(max(yaw_rate * duration, -cfg[7]), cfg[7])
    omega = cfg[8]
    sigma = math.exp(omega * duration)
    nom[0] = duration
    nom[1] = length
    nom[2] = w
    nom[3] = drift
    nom[4] = yaw_step
    nom[5] = omega
    nom[6] = sigma
    wb0, wb1, wl0, wl1 = cfg[9], cfg[10], cfg[11], cfg[12]
    P[:, :] = 0.0
    q[:] = 0.0
    A[:, :] = 0.0
    b[:] = 0.0
    G[:, :] = 0.0
    n_s = rel_yaws.shape[0]
    ppx, ppy = 0.0, 0.0  # p_{k-1} of the nominal solution (p_0 = 0 in the local frame)
    for k in range(1, n_s + 1):
        # The foot landing at step k: the swing foot for odd k, the stance foot for even k.
        landing_left = stance_right if k % 2 == 1 else not stance_right
        sgn = -1.0 if landing_left else 1.0  # side_sign(landing)
        ip = 4 * (k - 1)
        ib = ip + 2
        ipp = 4 * (k - 2)
        ck, sk = math.cos(k * yaw_step), math.sin(k * yaw_step)  # R_k
        cp, sp = math.cos((k - 1) * yaw_step), math.sin((k - 1) * yaw_step)  # R_{k-1}
        # b_ref = R_k b_nom (NominalStep.offset(landing)); W_b in the world frame R_k W_b R_k^T.
        bnx = length / (sigma - 1.0)
        bny = sgn * w / (1.0 + sigma) + drift / (sigma - 1.0)
        brx = ck * bnx - sk * bny
        bry = sk * bnx + ck * bny
        w00 = ck * wb0 * ck + (-sk) * wb1 * (-sk)
        w01 = ck * wb0 * sk + (-sk) * wb1 * ck
        w11 = sk * wb0 * sk + ck * wb1 * ck
        P[ib, ib] += w00
        P[ib, ib + 1] += w01
        P[ib + 1, ib] += w01
        P[ib + 1, ib + 1] += w11
        q[ib] -= w00 * brx + w01 * bry
        q[ib + 1] -= w01 * brx + w11 * bry
        # l_ref = R_{k-1} l_nom (NominalStep.step(landing)); weight R_{k-1} W_l R_{k-1}^T.
        lnx = length
        lny = -sgn * w + drift
        lrx = cp * lnx - sp * lny
        lry = sp * lnx + cp * lny
        v00 = cp * wl0 * cp + (-sp) * wl1 * (-sp)
        v01 = cp * wl0 * sp + (-sp) * wl1 * cp
        v11 = sp * wl0 * sp + cp * wl1 * cp
        ql0 = v00 * lrx + v01 * lry
        ql1 = v01 * lrx + v11 * lry
        P[ip, ip] += v00
        P[ip, ip + 1] += v01
        P[ip + 1, ip] += v01
        P[ip + 1, ip + 1] += v11
        q[ip] -= ql0
        q[ip + 1] -= ql1
        if k > 1:
            P[ipp, ipp] += v00
            P[ipp, ipp + 1] += v01
            P[ipp + 1, ipp] += v01
            P[ipp + 1, ipp + 1] += v11
            P[ip, ipp] -= v00
            P[ip, ipp + 1] -= v01
            P[ip + 1, ipp] -= v01
            P[ip + 1, ipp + 1] -= v11
            P[ipp, ip] -= v00
            P[ipp, ip + 1] -= v01
            P[ipp + 1, ip] -= v01
            P[ipp + 1, ip + 1] -= v11
            q[ipp] += ql0
            q[ipp + 1] += ql1
        # DCM dynamics p_k + b_k - p_{k-1} - sigma b_{k-1} = 0 (the eta column of k = 1 is set per tick).
        r = 2 * (k - 1)
        A[r, ip] = 1.0
        A[r + 1, ip + 1] = 1.0
        A[r, ib] = 1.0
        A[r + 1, ib + 1] = 1.0
        if k > 1:
            A[r, ipp] = -1.0
            A[r + 1, ipp + 1] = -1.0
            A[r, ipp + 2] = -sigma
            A[r + 1, ipp + 3] = -sigma
        # Kinematic limits l_min <= R_{k-1}^T (p_k - p_{k-1}) <= l_max (rows: upper x, y; lower x, y).
        if landing_left:
            y_lo, y_hi = y_min, y_max
        else:
            y_lo, y_hi = -y_max, -y_min
        g = 4 * (k - 1)
        G[g, ip] = cp
        G[g, ip + 1] = sp
        G[g + 1, ip] = -sp
        G[g + 1, ip + 1] = cp
        G[g + 2, ip] = -cp
        G[g + 2, ip + 1] = -sp
        G[g + 3, ip] = sp
        G[g + 3, ip + 1] = -cp
        if k > 1:
            G[g, ipp] = -cp
            G[g, ipp + 1] = -sp
            G[g + 1, ipp] = sp
            G[g + 1, ipp + 1] = -cp
            G[g + 2, ipp] = cp
            G[g + 2, ipp + 1] = sp
            G[g + 3, ipp] = -sp
            G[g + 3, ipp + 1] = cp
        h[g] = x_max
        h[g + 1] = y_hi
        h[g + 2] = -x_min
        h[g + 3] = -y_lo
        ppx = ppx + lrx
        ppy = ppy + lry
        x_nom[ip] = ppx
        x_nom[ip + 1] = ppy
        x_nom[ib] = brx
        x_nom[ib + 1] = bry
        rel_yaws[k - 1] = yaw_step * k
    i_eta = 4 * n_s
    P[i_eta, i_eta] = cfg[13]
    q[i_eta] = -cfg[13] * sigma
    n_rows = G.shape[0]
    r = 4 * n_s
    if math.isfinite(cfg[15]) and n_s >= 2:  # PlannerConfig.next_swing_travel: |p_2 - p_0| along the heading
        G[r, 4] = 1.0
        G[r + 1, 4] = -1.0
        h[r] = cfg[15]
        h[r + 1] = cfg[15]
        r += 2
    slope = cfg[16]
    if slope > 0.0:  # PlannerConfig.step_y_slope: +-s l_x + sigma_k l_y <= y_max, l = R_{k-1}^T (p_k - p_{k-1})
        for k in range(1, n_s + 1):
            landing_left = stance_right if k % 2 == 1 else not stance_right
            sy = 1.0 if landing_left else -1.0
            cp, sp = math.cos((k - 1) * yaw_step), math.sin((k - 1) * yaw_step)
            ip = 4 * (k - 1)
            for j in range(2):
                sx = slope if j == 0 else -slope
                gx = sx * cp - sy * sp
                gy = sx * sp + sy * cp
                row = r + 2 * (k - 1) + j
                G[row, ip] = gx
                G[row, ip + 1] = gy
                if k > 1:
                    G[row, ip - 4] = -gx
                    G[row, ip - 3] = -gy
                h[row] = y_max
    G[n_rows - 2, i_eta] = 1.0  # the timing rows are the last two (plan_inputs writes h[-2:])
    G[n_rows - 1, i_eta] = -1.0
    x_nom[i_eta] = sigma


@njit
def plan_inputs(A, h, i_eta, xi_x, xi_y, p0x, p0y, yaw, t0, cfg):  # pragma: no cover - compiled
    """Per-tick entries of the eq 23 QP: mirrors the arithmetic of ``DCMStepPlanner._plan_checked``.

    The measured DCM offset ``b_0 = R^T (xi - p_0)`` brought back to the start of the step (eq 21,
    ``e^{-omega t0}``) goes into the ``eta`` column of the intra-step rows (``A[:2, i_eta] = -b_0``), the
    timing bounds ``e^{omega max(T_min, t0)} <= eta <= e^{omega max(T_max, T_min, t0)}`` into ``h[-2:]``.

    Returns:
        ``(cos yaw, sin yaw, b0x, b0y, eta_lo, eta_hi)``.
    """
    omega = cfg[8]
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = xi_x - p0x, xi_y - p0y
    decay = math.exp(-omega * t0)
    b0x = (c * dx + s * dy) * decay
    b0y = (-s * dx + c * dy) * decay
    A[0, i_eta] = -b0x
    A[1, i_eta] = -b0y
    t_min, t_max = cfg[1], cfg[14]
    t_lo = t0 if t0 > t_min else t_min
    t_hi = t_lo if t_lo > t_max else t_max
    eta_lo, eta_hi = math.exp(omega * t_lo), math.exp(omega * t_hi)
    n = h.shape[0]
    h[n - 2] = eta_hi
    h[n - 1] = -eta_lo
    return c, s, b0x, b0y, eta_lo, eta_hi


@njit
def plan_output(x, b0x, b0y, p0x, p0y, c, s, yaw, rel_yaws, omega):  # pragma: no cover - compiled
    """The numbers of a ``StepPlan`` from the QP solution: mirrors ``DCMStepPlanner._output``.

    ``x`` alternates ``p_k, b_k`` in the heading frame of the stance foot (yaw ``(c, s)``, origin ``p0``),
    then ``eta``. Returns ``(out, eta, T)`` with ``T = ln(eta) / omega`` and ``out`` (``5 N_s + 2``) holding,
    in the world frame, the footholds ``p_1..p_Ns`` (x, y pairs), the offsets ``b_1..b_Ns``, the yaws and
    ``dcm_end = p0 + R b0 eta`` (eq 21 at the end of the current step), the layout of ``_output``'s array.
    """
    n_s = rel_yaws.shape[0]
    n2 = 2 * n_s
    out = np.empty(5 * n_s + 2)
    ms = -s
    for k in range(n_s):
        px, py = x[4 * k], x[4 * k + 1]
        out[2 * k] = p0x + (px * c + py * ms)
        out[2 * k + 1] = p0y + (px * s + py * c)
        bx, by = x[4 * k + 2], x[4 * k + 3]
        out[n2 + 2 * k] = bx * c + by * ms
        out[n2 + 2 * k + 1] = bx * s + by * c
        out[2 * n2 + k] = yaw + rel_yaws[k]
    eta = x[4 * n_s]
    ex, ey = b0x * eta, b0y * eta
    out[5 * n_s] = p0x + c * ex - s * ey
    out[5 * n_s + 1] = p0y + s * ex + c * ey
    return out, eta, math.log(eta) / omega


# --- swing trajectory -------------------------------------------------------------------------------------
@njit
def _seg_set(seg, row, t_start, dur, p0, v0, a0, p1, v1, a1):  # pragma: no cover - compiled
    """One coordinate of a quintic (eq 24): mirrors ``swing._Seg.__init__`` (``quintic_coefficients``)."""
    # math.pow is libm's pow, as Python's float ** int (Numba's ** multiplies, 1 ulp apart for d3..d5).
    d2, d3, d4, d5 = math.pow(dur, 2.0), math.pow(dur, 3.0), math.pow(dur, 4.0), math.pow(dur, 5.0)
    dp = p1 - p0 - v0 * dur - 0.5 * a0 * d2
    dv = v1 - v0 - a0 * dur
    da = a1 - a0
    seg[row, 0] = t_start
    seg[row, 1] = dur
    seg[row, 2] = p0
    seg[row, 3] = v0
    seg[row, 4] = a0
    seg[row, 5] = p1
    seg[row, 6] = v1
    seg[row, 7] = a1
    seg[row, 8] = p0
    seg[row, 9] = v0
    seg[row, 10] = 0.5 * a0
    seg[row, 11] = (10.0 * dp - 4.0 * dv * dur + 0.5 * da * d2) / d3
    seg[row, 12] = (-15.0 * dp + 7.0 * dv * dur - da * d2) / d4
    seg[row, 13] = (6.0 * dp - 3.0 * dv * dur + 0.5 * da * d2) / d5


@njit
def _seg_eval(seg, row, t):  # pragma: no cover - compiled
    """``(position, velocity, acceleration)`` of one coordinate at ``t``: mirrors ``swing._Seg.evaluate``.

    Outside ``[t_start, t_start + duration]`` the boundary acceleration is held constant.
    """
    tau = t - seg[row, 0]
    dur = seg[row, 1]
    if tau > dur:
        dt = tau - dur
        p1, v1, a1 = seg[row, 5], seg[row, 6], seg[row, 7]
        return p1 + dt * (v1 + 0.5 * dt * a1), v1 + dt * a1, a1
    if tau < 0.0:
        p0, v0, a0 = seg[row, 2], seg[row, 3], seg[row, 4]
        return p0 + tau * (v0 + 0.5 * tau * a0), v0 + tau * a0, a0
    c0, c1, c2, c3, c4, c5 = seg[row, 8], seg[row, 9], seg[row, 10], seg[row, 11], seg[row, 12], seg[row, 13]
    pos = c0 + tau * (c1 + tau * (c2 + tau * (c3 + tau * (c4 + tau * c5))))
    vel = c1 + tau * (2.0 * c2 + tau * (3.0 * c3 + tau * (4.0 * c4 + tau * 5.0 * c5)))
    acc = 2.0 * c2 + tau * (6.0 * c3 + tau * (12.0 * c4 + tau * 20.0 * c5))
    return pos, vel, acc


@njit
def swing_eval(seg, flags, t):  # pragma: no cover - compiled
    """Swing reference at ``t``: ``((px, py, pz), (vx, vy, vz), (ax, ay, az))``, as ``SwingTrajectory._eval``.

    z comes from the lift segment while ``t`` is before its end (when it exists, ``flags[0] == 1``), else from
    the descent segment.
    """
    px, vx, ax = _seg_eval(seg, ROW_X, t)
    py, vy, ay = _seg_eval(seg, ROW_Y, t)
    if flags[0] != 0 and t < seg[ROW_UP, 0] + seg[ROW_UP, 1]:
        pz, vz, az = _seg_eval(seg, ROW_UP, t)
    else:
        pz, vz, az = _seg_eval(seg, ROW_DOWN, t)
    return (px, py, pz), (vx, vy, vz), (ax, ay, az)


@njit
def swing_plan(
    seg, flags, spar, t, px, py, pz, vx, vy, vz, ax, ay, az, target, t_td, t_lift, z_lift
):  # pragma: no cover
    """Quintics from the state ``(p, v, a)`` at ``t`` to ``target`` at ``t_td``: mirrors ``SwingTrajectory._plan``.

    x, y: one segment to the touchdown velocity with zero end acceleration, ending at
    ``t_lift + horizontal_end_fraction (t_td - t_lift)`` (at ``t_td`` once that is less than ``min_segment_time``
    ahead). z: lift to the apex
    ``(max(z_lift, z_target) + apex_height, 0, a_apex)`` at ``t_lift + apex_fraction (t_td - t_lift)`` and
    descent, or the descent alone once the apex is less than ``min_segment_time`` ahead (``flags[0] = 0``).
    """
    vtx, vty, vtz = spar[P_VTD], spar[P_VTD + 1], spar[P_VTD + 2]
    tx, ty, tz = target[0], target[1], target[2]
    dur = t_td - t
    dur_xy = t_lift + spar[P_XY_END] * (t_td - t_lift) - t
    if dur_xy < spar[P_MIN_SEG]:
        dur_xy = dur
    _seg_set(seg, ROW_X, t, dur_xy, px, vx, ax, tx, vtx, 0.0)
    _seg_set(seg, ROW_Y, t, dur_xy, py, vy, ay, ty, vty, 0.0)
    t_apex = t_lift + spar[P_APEX_F] * (t_td - t_lift)
    z_apex = max(z_lift, tz) + spar[P_APEX_H]
    if t_apex - t >= spar[P_MIN_SEG]:
        d_up, d_down = t_apex - t, t_td - t_apex
        rise = max(z_apex - pz, 0.0)
        fall = z_apex - tz
        a_apex = -6.0 * min(rise / math.pow(d_up, 2.0), fall / math.pow(d_down, 2.0))
        _seg_set(seg, ROW_UP, t, d_up, pz, vz, az, z_apex, 0.0, a_apex)
        _seg_set(seg, ROW_DOWN, t_apex, d_down, z_apex, 0.0, a_apex, tz, vtz, 0.0)
        flags[0] = 1
    else:
        _seg_set(seg, ROW_DOWN, t, dur, pz, vz, az, tz, vtz, 0.0)
        flags[0] = 0


@njit
def swing_replan(seg, flags, spar, t, target, t_td, t_td_old, t_lift, z_lift):  # pragma: no cover - compiled
    """``SwingTrajectory._replan``: re-plan from the reference's own state at ``t`` (C2) unless in the cut-off.

    Returns:
        True if re-planned; False (polynomials kept) within ``replan_cutoff`` of the old or the new touchdown
        time ``t_td_old`` / ``t_td``, or when ``t_td <= t``.
    """
    cutoff = spar[P_CUTOFF]
    if t >= t_td_old - cutoff or t >= t_td - cutoff or t_td <= t:
        return False
    (px, py, pz), (vx, vy, vz), (ax, ay, az) = swing_eval(seg, flags, t)
    swing_plan(seg, flags, spar, t, px, py, pz, vx, vy, vz, ax, ay, az, target, t_td, t_lift, z_lift)
    return True
