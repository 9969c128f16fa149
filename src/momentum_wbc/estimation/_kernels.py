r"""Compiled kernel of :meth:`StateEstimator.update <momentum_wbc.estimation.StateEstimator.update>`.

The NumPy path (``state_estimator.py``, ``orientation.py``, ``base_kf.py``, ``leg_kinematics.py``) is the
reference; ``tests/test_jit_estimation.py`` replays recorded sensor readings into both and compares them tick by
tick. With :class:`~momentum_wbc.estimation.LegKinematics`, one tick on the compiled path is one Pinocchio call
(``forwardKinematics`` with the base at the origin and the base rate left out) and one call of
:func:`estimator_update`, which does in place on preallocated arrays what the NumPy path does after it
(docs/estimation.md, "One tick", steps 1-5, and the still-stand calibration):

1. the Mahony attitude step (``OrientationFilter.update``; Mahony et al. 2008, eqs 32-33 with one vector);
2. the Kalman prediction ``x <- F x + ...``, ``P <- F P F^T + Q`` (``BaseKalmanFilter.predict``);
3. the contact points ``r_i = p_j + R_j t_i`` and ``dr_i/dt = omega x r_i + R_j (v_j + w_j x t_i)``
   (LOCAL_WORLD_ALIGNED, as ``pin.getFrameVelocity``; ``v_j, w_j`` the parent joint's local twist, computed
   with zero base rate, so the base's ``omega x r_i`` is added here, the same as ``LegKinematics.compute``);
4. the contact model with the switch debounce (``StateEstimator._contact_model``, ``_pressed_model``);
5. the chi-square velocity gate, the new-contact reset and the Kalman correction
   ``K = P H^T (H P H^T + R_n)^{-1}`` (``BaseKalmanFilter.correct``; ``H`` is a selection, used as such), and
   the end of the calibration window (``StateEstimator._finish_calibration``).

The estimator's private scalars live in the float buffer ``s`` (layout: the ``S_*`` offsets below).
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit

# layout of the state buffer s
S_VPREV = 0  # kf velocity of the previous tick (3)
S_CSUM = 3  # calibration: gyro sum (3)
S_CASUM = 6  # calibration: accel - g n sum (3)
S_CV0 = 9  # calibration: filter velocity at the first accumulated tick (3)
S_LEFT = 12  # calibration time left [s]
S_ELAPSED = 13  # calibration time elapsed [s] (not reset by reset(), as on the NumPy path)
S_N = 14  # accumulated calibration ticks
S_ANCHORED = 15  # accelerometer bias anchored (0 / 1)
S_PRESSED = 16  # per foot, pressed time [s] (2)
S_PATTERN = 18  # per foot, bit mask of the measured points of the last tick, -1: none (2)
S_CALGYRO = 20  # the window sets the gyro bias (0: a bias given to reset() is kept)
S_PAGE = 21  # per foot, time since its measured-point pattern last changed [s] (2)
S_SIZE = 23

# layout of the constants c
(
    C_DT, C_KP, C_KI, C_GATE, C_GO, C_MAXB, C_CALKP, C_GKF, C_QA, C_QB, C_QC, C_VARP, C_VARV, C_VGATE,
    C_DEBOUNCE, C_SETTLE, C_MINSW, C_USESW, C_USEGAIT, C_AIDED, C_ACAL, C_ACALVAR, C_VSETTLE, C_PSETTLE,
    C_VMINSW, C_QACAL,
) = range(26)  # fmt: skip
C_SIZE = 26

# layout of the integer flags f (outputs)
F_CORRECTED, F_VREJ0, F_VREJ1, F_M, F_CALIB_DONE = range(5)


@njit
def _orientation_step(  # pragma: no cover - compiled
    quat, R, bias, omega, gyro, ax, ay, az, dt, kp, ki, gate, gravity, max_bias, bias_update
):
    """``OrientationFilter.update`` in place (Mahony 2008, eqs 32-33): returns whether it corrected."""
    an = math.sqrt(ax * ax + ay * ay + az * az)
    ex = ey = ez = 0.0
    corrected = abs(an - gravity) < gate
    if corrected:
        ax, ay, az = ax / an, ay / an, az / an
        ux, uy, uz = R[2, 0], R[2, 1], R[2, 2]
        ex, ey, ez = ay * uz - az * uy, az * ux - ax * uz, ax * uy - ay * ux
        if ki > 0.0 and bias_update:
            k = ki * dt
            bias[0] = min(max_bias, max(-max_bias, bias[0] - k * ex))
            bias[1] = min(max_bias, max(-max_bias, bias[1] - k * ey))
            bias[2] = min(max_bias, max(-max_bias, bias[2] - k * ez))
    for i in range(3):
        omega[i] = gyro[i] - bias[i]
    wx, wy, wz = omega[0] + kp * ex, omega[1] + kp * ey, omega[2] + kp * ez
    angle = math.sqrt(wx * wx + wy * wy + wz * wz) * dt
    if angle > 1e-12:
        s = math.sin(angle / 2) / (angle / dt)
        dx, dy, dz, dw = wx * s, wy * s, wz * s, math.cos(angle / 2)
    else:
        dx, dy, dz, dw = 0.5 * wx * dt, 0.5 * wy * dt, 0.5 * wz * dt, 1.0
    x, y, z, w = quat[0], quat[1], quat[2], quat[3]
    x, y, z, w = (
        w * dx + x * dw + y * dz - z * dy,
        w * dy - x * dz + y * dw + z * dx,
        w * dz + x * dy - y * dx + z * dw,
        w * dw - x * dx - y * dy - z * dz,
    )
    n = 1.0 / math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x * n, y * n, z * n, w * n
    quat[0], quat[1], quat[2], quat[3] = x, y, z, w
    R[0, 0], R[0, 1], R[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
    R[1, 0], R[1, 1], R[1, 2] = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
    R[2, 0], R[2, 1], R[2, 2] = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
    return corrected


@njit
def _ground_normal(r, up):  # pragma: no cover - compiled
    """``state_estimator._ground_normal``: unit normal of the LSQ plane through ``r``, towards the base."""
    n = r.shape[0]
    mean = np.zeros(3)
    for k in range(n):
        for i in range(3):
            mean[i] += r[k, i]
    for i in range(3):
        mean[i] /= n
    centred = np.empty((n, 3))
    for k in range(n):
        for i in range(3):
            centred[k, i] = r[k, i] - mean[i]
    vt = np.linalg.svd(centred)[2]
    d = vt[2, 0] * mean[0] + vt[2, 1] * mean[1] + vt[2, 2] * mean[2]
    sign = 1.0 if d < 0 else -1.0
    for i in range(3):
        up[i] = sign * vt[2, i]


@njit
def _gate(P, x, y0, y1, y2, var_v):  # pragma: no cover - compiled
    """``BaseKalmanFilter._velocity_gate`` statistic ``y^T (P_vv + R_v)^{-1} y`` (Cholesky)."""
    S = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            S[i, j] = P[3 + i, 3 + j]
        S[i, i] += var_v
    y = np.array([y0 - x[3], y1 - x[4], y2 - x[5]])
    L = np.zeros((3, 3))
    for j in range(3):
        d = S[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return np.inf
        L[j, j] = math.sqrt(d)
        for i in range(j + 1, 3):
            s = S[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    # d2 = |L^-1 y|^2
    d2 = 0.0
    u = np.empty(3)
    for i in range(3):
        s = y[i]
        for k in range(i):
            s -= L[i, k] * u[k]
        u[i] = s / L[i, i]
        d2 += u[i] * u[i]
    return d2


@njit
def estimator_update(
    gyro, accel, enc_pos, enc_vel, switches, stance, joint_R, joint_t, joint_v, point_parent, point_t,
    point_foot, quat, R, bias, omega, x, P, in_contact, contact_out, q_out, v_out, r, r_dot, W, W_prev,
    s, c, flags, innov,
):  # fmt: skip  # pragma: no cover - compiled
    """One :meth:`StateEstimator.update` after Pinocchio's ``forwardKinematics`` (module docstring, steps 1-5).

    Args:
        gyro: the gyro sample (3).
        accel: the accelerometer sample (3).
        enc_pos: encoder angles (nj).
        enc_vel: encoder rates (nj).
        switches: (n_points) bool.
        stance: (2) bool (all True when the gait is not used).
        joint_R: per parent joint of the points, a view of Pinocchio's ``oMi`` rotation (tuple).
        joint_t: the same, ``oMi`` translation.
        joint_v: the same, the joint's local twist ``[v, w]`` (``data.v``).
        point_parent: per point, its index in those tuples.
        point_t: per point, its translation in its joint (n_points x 3).
        point_foot: per point, its foot (0, 1).
        quat: the orientation filter's quaternion (in place).
        R: its rotation matrix (in place).
        bias: its gyro bias (in place).
        omega: its bias-corrected rate (in place).
        x: the Kalman filter's state (in place).
        P: its covariance (in place).
        in_contact: its contact flags (in place).
        contact_out: the estimator's ``contact`` (in place).
        q_out: the estimator's ``q`` (in place).
        v_out: the estimator's ``v`` (in place).
        r: the kinematics' ``point_pos`` (in place).
        r_dot: the kinematics' ``point_vel`` (in place).
        W: scratch for this tick's per-foot averaging weights (2 x n_points).
        W_prev: last tick's weights (in place).
        s: the state buffer (``S_*`` layout).
        c: the constants (``C_*`` layout).
        flags: int outputs (``F_*``).
        innov: the innovation ``z - H x`` (its first ``flags[F_M]`` entries; ``F_M`` is -1 when not updated).

    Returns:
        0, or the failing pivot (> 0) of the Cholesky factorization of ``H P H^T + R_n``.
    """
    n_p = r.shape[0]
    nj = enc_pos.shape[0]
    dt = c[C_DT]
    flags[F_M] = -1
    flags[F_CALIB_DONE] = 0
    # ---- leg kinematics, positions (the base rate is added below once omega is known)
    for k in range(n_p):
        jr = joint_R[point_parent[k]]
        jt = joint_t[point_parent[k]]
        jv = joint_v[point_parent[k]]
        tx, ty, tz = point_t[k, 0], point_t[k, 1], point_t[k, 2]
        lx = jv[0] + (jv[4] * tz - jv[5] * ty)
        ly = jv[1] + (jv[5] * tx - jv[3] * tz)
        lz = jv[2] + (jv[3] * ty - jv[4] * tx)
        for i in range(3):
            r[k, i] = jt[i] + (jr[i, 0] * tx + jr[i, 1] * ty + jr[i, 2] * tz)
            r_dot[k, i] = jr[i, 0] * lx + jr[i, 1] * ly + jr[i, 2] * lz
    # ---- 1. attitude (and the calibration window)
    calibrating = s[S_LEFT] > 0
    accumulate = False
    if calibrating:
        s[S_LEFT] -= dt
        s[S_ELAPSED] += dt
        up = np.empty(3)
        _ground_normal(r, up)
        accumulate = s[S_ELAPSED] > c[C_SETTLE] + 1e-9
        if accumulate:
            s[S_N] += 1.0
            for i in range(3):
                s[S_CSUM + i] += gyro[i]
                s[S_CASUM + i] += accel[i] - c[C_GKF] * up[i]
        # the ground normal as a gravity reference of norm g (the filter's gate tests the norm)
        corrected = _orientation_step(
            quat,
            R,
            bias,
            omega,
            gyro,
            c[C_GO] * up[0],
            c[C_GO] * up[1],
            c[C_GO] * up[2],
            dt,
            c[C_CALKP],
            c[C_KI],
            c[C_GATE],
            c[C_GO],
            c[C_MAXB],
            False,
        )
    else:
        ax, ay, az = accel[0], accel[1], accel[2]
        if s[S_ANCHORED] > 0:
            ax, ay, az = ax - x[6], ay - x[7], az - x[8]
        if c[C_AIDED] > 0:
            wx, wy, wz = (x[3] - s[S_VPREV]) / dt, (x[4] - s[S_VPREV + 1]) / dt, (x[5] - s[S_VPREV + 2]) / dt
            ax -= R[0, 0] * wx + R[1, 0] * wy + R[2, 0] * wz
            ay -= R[0, 1] * wx + R[1, 1] * wy + R[2, 1] * wz
            az -= R[0, 2] * wx + R[1, 2] * wy + R[2, 2] * wz
        corrected = _orientation_step(
            quat, R, bias, omega, gyro, ax, ay, az, dt, c[C_KP], c[C_KI], c[C_GATE], c[C_GO], c[C_MAXB], True
        )
    flags[F_CORRECTED] = 1 if corrected else 0
    for i in range(3):
        s[S_VPREV + i] = x[3 + i]
    # ---- 2. prediction (BaseKalmanFilter.predict, _process_noise)
    bx, by, bz = accel[0] - x[6], accel[1] - x[7], accel[2] - x[8]
    a = np.empty(3)
    for i in range(3):
        a[i] = R[i, 0] * bx + R[i, 1] * by + R[i, 2] * bz
    a[2] -= c[C_GKF]
    for i in range(3):
        x[i] += x[3 + i] * dt + 0.5 * dt * dt * a[i]
        x[3 + i] += a[i] * dt
    F = np.eye(15)
    for i in range(3):
        F[i, 3 + i] = dt
        for j in range(3):
            F[i, 6 + j] = -0.5 * dt * dt * R[i, j]
            F[3 + i, 6 + j] = -dt * R[i, j]
    FP = np.zeros((15, 15))
    for i in range(15):
        for k in range(15):
            f = F[i, k]
            if f != 0.0:
                for j in range(15):
                    FP[i, j] += f * P[k, j]
    for i in range(15):
        for j in range(15):
            acc = 0.0
            for k in range(15):
                acc += FP[i, k] * F[j, k]
            P[i, j] = acc
    qa = c[C_QACAL] if calibrating else c[C_QA]
    for i in range(3):
        P[i, i] += qa * dt**3 / 3
        P[i, 3 + i] += qa * dt**2 / 2
        P[3 + i, i] += qa * dt**2 / 2
        P[3 + i, 3 + i] += qa * dt
        P[6 + i, 6 + i] += c[C_QB] * dt
        for foot in range(2):
            if in_contact[foot]:
                P[9 + 3 * foot + i, 9 + 3 * foot + i] += c[C_QC] * dt
    # ---- 3. base rate in the point velocities
    for k in range(n_p):
        r_dot[k, 0] += omega[1] * r[k, 2] - omega[2] * r[k, 1]
        r_dot[k, 1] += omega[2] * r[k, 0] - omega[0] * r[k, 2]
        r_dot[k, 2] += omega[0] * r[k, 1] - omega[1] * r[k, 0]
    if calibrating and accumulate and s[S_N] == 1.0:
        for i in range(3):
            s[S_CV0 + i] = x[3 + i]
    # ---- 4. contact model and debounce
    use_sw = c[C_USESW] > 0
    min_sw = c[C_MINSW]
    contact = np.zeros(2, dtype=np.bool_)
    vel_ok = np.ones(2, dtype=np.bool_)
    pattern = np.zeros(2)
    for foot in range(2):
        n_pressed = 0
        n_all = 0
        for k in range(n_p):
            if point_foot[k] == foot:
                n_all += 1
                if switches[k]:
                    n_pressed += 1
        on = stance[foot] if c[C_USEGAIT] > 0 else True
        if use_sw:
            on = on and n_pressed >= min_sw
        only_pressed = use_sw and n_pressed > 0
        n_sel = n_pressed if only_pressed else n_all
        mask = 0
        for k in range(n_p):
            W[foot, k] = 0.0
            if point_foot[k] == foot and (switches[k] or not only_pressed):
                W[foot, k] = 1.0 / n_sel
                mask += 1 << k
        pattern[foot] = mask
        contact[foot] = on
        vel_ok[foot] = True
        if use_sw and (c[C_DEBOUNCE] > 0 or c[C_VSETTLE] > 0):
            pressed = n_pressed >= min_sw
            s[S_PRESSED + foot] = s[S_PRESSED + foot] + dt if pressed else 0.0
            if s[S_PRESSED + foot] < c[C_DEBOUNCE] - 1e-9:
                contact[foot] = False
            # touchdown settling: the landing foot slides and rolls for tens of ms, no velocity row yet
            vel_ok[foot] = s[S_PRESSED + foot] >= c[C_DEBOUNCE] + c[C_VSETTLE] - 1e-9
        if use_sw and n_pressed < c[C_VMINSW]:
            # a foot on fewer switches (one edge: heel or toe only) rolls and slides, no velocity row
            vel_ok[foot] = False
    # measured points: rel_pos = R (W r), vel_meas = -R (W r_dot), per foot
    rel = np.zeros((2, 3))
    vel = np.zeros((2, 3))
    for foot in range(2):
        pr = np.zeros(3)
        pv = np.zeros(3)
        for k in range(n_p):
            w = W[foot, k]
            if w != 0.0:
                for i in range(3):
                    pr[i] += w * r[k, i]
                    pv[i] += w * r_dot[k, i]
        for i in range(3):
            rel[foot, i] = R[i, 0] * pr[0] + R[i, 1] * pr[1] + R[i, 2] * pr[2]
            vel[foot, i] = -(R[i, 0] * pv[0] + R[i, 1] * pv[1] + R[i, 2] * pv[2])
        if contact[foot] and contact_out[foot] and pattern[foot] != s[S_PATTERN + foot]:
            # same stance, other pressed points: shift the contact state by R (r_new - r_old)
            po = np.zeros(3)
            for k in range(n_p):
                w = W_prev[foot, k]
                if w != 0.0:
                    for i in range(3):
                        po[i] += w * r[k, i]
            for i in range(3):
                x[9 + 3 * foot + i] += rel[foot, i] - (R[i, 0] * po[0] + R[i, 1] * po[1] + R[i, 2] * po[2])
    if c[C_PSETTLE] > 0:
        for foot in range(2):
            if pattern[foot] == s[S_PATTERN + foot]:
                s[S_PAGE + foot] += dt
            else:
                s[S_PAGE + foot] = 0.0
            if s[S_PAGE + foot] < c[C_PSETTLE] - 1e-9:
                vel_ok[foot] = False
    for foot in range(2):
        s[S_PATTERN + foot] = pattern[foot]
        for k in range(n_p):
            W_prev[foot, k] = W[foot, k]
    # ---- 5. correction (BaseKalmanFilter.correct)
    status = _correct(x, P, in_contact, contact, vel_ok, rel, vel, c, flags, innov)
    for foot in range(2):
        contact_out[foot] = contact[foot]
    if calibrating and s[S_LEFT] <= 0 and s[S_N] > 0:
        _finish_calibration(x, P, R, bias, s, c)
        flags[F_CALIB_DONE] = 1
    # ---- outputs
    for i in range(3):
        q_out[i] = x[i]
        v_out[i] = R[0, i] * x[3] + R[1, i] * x[4] + R[2, i] * x[5]
        v_out[3 + i] = omega[i]
    for i in range(4):
        q_out[3 + i] = quat[i]
    for j in range(nj):
        q_out[7 + j] = enc_pos[j]
        v_out[6 + j] = enc_vel[j]
    return status


@njit
def _correct(x, P, in_contact, contact, vel_ok, rel, vel, c, flags, innov):  # pragma: no cover - compiled
    """``BaseKalmanFilter.correct``: gate, new-contact reset, update; returns the Cholesky status."""
    var_p, var_v, vgate = c[C_VARP], c[C_VARV], c[C_VGATE]
    use_vel = np.zeros(2, dtype=np.bool_)
    fresh = np.zeros(2, dtype=np.bool_)
    for foot in range(2):
        fresh[foot] = contact[foot] and not in_contact[foot]
        if contact[foot] and vel_ok[foot]:
            use_vel[foot] = vgate < 0 or _gate(P, x, vel[foot, 0], vel[foot, 1], vel[foot, 2], var_v) <= vgate
    flags[F_VREJ0] = 1 if (contact[0] and not use_vel[0]) else 0
    flags[F_VREJ1] = 1 if (contact[1] and not use_vel[1]) else 0
    for foot in range(2):
        if fresh[foot]:
            cs = 9 + 3 * foot
            for i in range(3):
                x[cs + i] = x[i] + rel[foot, i]
            for i in range(3):
                for j in range(15):
                    P[cs + i, j] = P[i, j]
            for i in range(15):
                for j in range(3):
                    P[i, cs + j] = P[i, j]
            for i in range(3):
                P[cs + i, cs + i] += var_p
    for foot in range(2):
        in_contact[foot] = contact[foot]
    # rows: (foot, kind) with kind 0 position, 1 velocity, in the NumPy layout order
    kinds = np.empty(4, dtype=np.int64)
    feet = np.empty(4, dtype=np.int64)
    nr = 0
    for foot in range(2):
        if contact[foot] and not fresh[foot]:
            feet[nr], kinds[nr] = foot, 0
            nr += 1
        if use_vel[foot]:
            feet[nr], kinds[nr] = foot, 1
            nr += 1
    if nr == 0:
        return 0
    m = 3 * nr
    PHt = np.empty((15, m))
    z = np.empty(m)
    Rn = np.empty(m)
    for b in range(nr):
        foot = feet[b]
        cs = 9 + 3 * foot
        for a in range(3):
            col = 3 * b + a
            if kinds[b] == 0:
                z[col] = rel[foot, a] - (x[cs + a] - x[a])
                Rn[col] = var_p
                for i in range(15):
                    PHt[i, col] = P[i, cs + a] - P[i, a]
            else:
                z[col] = vel[foot, a] - x[3 + a]
                Rn[col] = var_v
                for i in range(15):
                    PHt[i, col] = P[i, 3 + a]
    S = np.empty((m, m))
    for b in range(nr):
        foot = feet[b]
        cs = 9 + 3 * foot
        for a in range(3):
            row = 3 * b + a
            for col in range(m):
                if kinds[b] == 0:
                    S[row, col] = PHt[cs + a, col] - PHt[a, col]
                else:
                    S[row, col] = PHt[3 + a, col]
            S[row, row] += Rn[row]
    # Cholesky S = L L^T
    L = np.zeros((m, m))
    for j in range(m):
        d = S[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return j + 1
        L[j, j] = math.sqrt(d)
        for i in range(j + 1, m):
            sij = S[i, j]
            for k in range(j):
                sij -= L[i, k] * L[j, k]
            L[i, j] = sij / L[j, j]
    # K^T = S^-1 PHt^T (m x 15)
    Kt = np.empty((m, 15))
    for col in range(15):
        for i in range(m):
            sv = PHt[col, i]
            for k in range(i):
                sv -= L[i, k] * Kt[k, col]
            Kt[i, col] = sv / L[i, i]
        for i in range(m - 1, -1, -1):
            sv = Kt[i, col]
            for k in range(i + 1, m):
                sv -= L[k, i] * Kt[k, col]
            Kt[i, col] = sv / L[i, i]
    for i in range(15):
        acc = 0.0
        for k in range(m):
            acc += Kt[k, i] * z[k]
        x[i] += acc
    for i in range(15):
        for j in range(15):
            acc = 0.0
            for k in range(m):
                acc += Kt[k, i] * PHt[j, k]
            P[i, j] -= acc
    for i in range(15):
        for j in range(i + 1, 15):
            sym = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = sym
            P[j, i] = sym
    for i in range(m):
        innov[i] = z[i]
    flags[F_M] = m
    return 0


@njit
def _finish_calibration(x, P, R, bias, s, c):  # pragma: no cover - compiled
    """``StateEstimator._finish_calibration``: the IMU biases from the still window's means."""
    n = max(1.0, s[S_N])
    T = n * c[C_DT]
    if s[S_CALGYRO] > 0:
        for i in range(3):
            bias[i] = s[S_CSUM + i] / n
    if c[C_ACAL] > 0 and s[S_ANCHORED] == 0:
        ma = np.empty(3)
        for i in range(3):
            ma[i] = (x[3 + i] - s[S_CV0 + i]) / T
        for i in range(3):
            x[6 + i] = s[S_CASUM + i] / n - (R[0, i] * ma[0] + R[1, i] * ma[1] + R[2, i] * ma[2])
        for i in range(3):
            for j in range(15):
                P[6 + i, j] = 0.0
                P[j, 6 + i] = 0.0
        for i in range(3):
            P[6 + i, 6 + i] = c[C_ACALVAR]
        s[S_ANCHORED] = 1.0
