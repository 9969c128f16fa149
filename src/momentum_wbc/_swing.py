"""Quintic swing-foot trajectory (eq 24) re-planned every tick from the previous reference state.

x, y: one quintic from the current reference (position, velocity, acceleration) to the target at rest at the
planned touchdown. z: a quintic to the apex (at rest) at mid-swing, then one to the ground height with the
touchdown velocity. Re-planning from the reference state itself keeps the reference C2 at every re-plan.
"""

from __future__ import annotations

import numpy as np


def quintic_coefficients(p0, v0, a0, p1, v1, a1, T):
    """Coefficients ``c_0..c_5`` (rows) of ``p(s) = sum c_i s^i`` meeting the boundary states at s = 0, T."""
    p0, v0, a0, p1, v1, a1 = (np.asarray(x, dtype=float) for x in (p0, v0, a0, p1, v1, a1))
    T2, T3, T4, T5 = T * T, T**3, T**4, T**5
    c0, c1, c2 = p0, v0, 0.5 * a0
    h = p1 - p0 - v0 * T - 0.5 * a0 * T2
    hv = v1 - v0 - a0 * T
    ha = a1 - a0
    c3 = (10 * h - 4 * hv * T + 0.5 * ha * T2) / T3
    c4 = (-15 * h + 7 * hv * T - ha * T2) / T4
    c5 = (6 * h - 3 * hv * T + 0.5 * ha * T2) / T5
    return np.array([c0, c1, c2, c3, c4, c5])


def quintic_eval(c, s):
    """Position, velocity and acceleration of the quintic at ``s``."""
    p = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))))
    v = c[1] + s * (2 * c[2] + s * (3 * c[3] + s * (4 * c[4] + s * 5 * c[5])))
    a = 2 * c[2] + s * (6 * c[3] + s * (12 * c[4] + s * 20 * c[5]))
    return p, v, a


class SwingTrajectory:
    """Swing-foot reference, re-planned each call from its own previous state."""

    def __init__(self):
        self.p = np.zeros(3)
        self.v = np.zeros(3)
        self.a = np.zeros(3)
        self.t = 0.0

    def reset(self, p, v, a, t: float) -> None:
        """Start a swing at time ``t`` from state (p, v, a)."""
        self.p, self.v, self.a = (np.array(x, dtype=float) for x in (p, v, a))
        self.t = float(t)
        self._apex_done = False

    def update(self, t, t_end, target, apex_z, t_start, touchdown_velocity=0.0):
        """Advance to time ``t`` and return the reference ``(p, v, a)`` at ``t``.

        The polynomial is re-planned from the stored state at the previous call's time, evaluated at ``t``.
        """
        dt = t - self.t
        p, v, a = self.p.copy(), self.v.copy(), self.a.copy()
        rem = t_end - self.t
        if rem > 1e-3 and dt > 0:
            c = quintic_coefficients(p[:2], v[:2], a[:2], target[:2], np.zeros(2), np.zeros(2), rem)
            pxy, vxy, axy = quintic_eval(c, dt)
            t_mid = 0.5 * (t_start + t_end)
            if not self._apex_done and t_mid - self.t > 1e-3:
                cz = quintic_coefficients(p[2], v[2], a[2], apex_z, 0.0, 0.0, t_mid - self.t)
                if dt >= t_mid - self.t:
                    self._apex_done = True
            else:
                self._apex_done = True
                cz = quintic_coefficients(p[2], v[2], a[2], target[2], -touchdown_velocity, 0.0, rem)
            pz, vz, az = quintic_eval(cz, dt)
            p = np.array([pxy[0], pxy[1], pz])
            v = np.array([vxy[0], vxy[1], vz])
            a = np.array([axy[0], axy[1], az])
        elif rem <= 1e-3:
            p = np.asarray(target, dtype=float).copy()
            v = np.array([0.0, 0.0, -touchdown_velocity])
            a = np.zeros(3)
        self.p, self.v, self.a, self.t = p, v, a, float(t)
        return p.copy(), v.copy(), a.copy()
