r"""Base orientation from the IMU: gyro integration with a slow gravity correction (Mahony's filter).

The attitude kinematics ``dR/dt = R [omega]x`` are integrated with the bias-corrected gyro rate plus a
correction that turns the estimated "up" direction ``R^T e_z`` towards the direction of the measured specific
force (Mahony, Hamel, Pflimlin, "Nonlinear complementary filters on the special orthogonal group", IEEE TAC
2008, eqs 32-33 with one vector measurement):

.. math::

    e = \frac{a_m}{\lVert a_m \rVert} \times R^T e_z, \qquad
    \omega = \omega_m - \hat b_g + k_P\, e, \qquad
    \dot{\hat b}_g = -k_I\, e, \qquad
    q_{k+1} = q_k \otimes \exp(\tfrac{1}{2}\omega\, \Delta t).

The accelerometer measures gravity only when the base does not accelerate, so the correction is slow (its
time constant ``1/k_P`` spans several steps, over which the horizontal accelerations of walking average out)
and is switched off while ``| ||a_m|| - g |`` exceeds a gate (impacts). Yaw is not observable from gravity: it
follows the gyro alone (``e`` is orthogonal to the up direction, so neither the correction nor the bias
estimate acts on it).

Quaternions are Pinocchio's ``(x, y, z, w)``; ``R`` maps base to world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import as_vector, check_positive
from ..exceptions import InputError
from ..model.conversion import quat_xyzw_to_matrix

GRAVITY = 9.81


@dataclass
class OrientationFilterConfig:
    """Gains of :class:`OrientationFilter`.

    Attributes:
        kp: gravity-correction gain ``k_P`` [rad/s] (time constant ``1/k_P`` of the tilt correction).
        ki: gyro-bias gain ``k_I`` [rad/s^2]; 0 keeps the bias at its initial value.
        accel_gate: the correction is applied only while ``| ||a_m|| - g |`` is below this [m/s^2].
        gravity: ``g`` [m/s^2].
        max_bias: bound on each component of the estimated gyro bias [rad/s].
    """

    kp: float = 0.2
    ki: float = 0.01
    accel_gate: float = 2.0
    gravity: float = GRAVITY
    max_bias: float = 0.1

    def __post_init__(self):
        for name in ("kp", "ki", "max_bias"):
            val = float(getattr(self, name))
            if not (math.isfinite(val) and val >= 0.0):
                raise InputError(f"{name}={val} but must be finite and >= 0")
        check_positive(self.accel_gate, "accel_gate")
        check_positive(self.gravity, "gravity")


class OrientationFilter:
    """Complementary (Mahony) attitude filter on the gyro and the accelerometer.

    Args:
        config: :class:`OrientationFilterConfig` (defaults if None).

    Attributes:
        quat: estimated base orientation ``(x, y, z, w)``, base to world.
        R: the same as a rotation matrix (3 x 3).
        gyro_bias: estimated gyro bias [rad/s] (3, base frame).
        omega: last bias-corrected angular velocity of the base, base frame [rad/s] (without the gravity
            correction term: this is the rate the controller receives).
        corrected: whether the last update applied the gravity correction.
    """

    def __init__(self, config: OrientationFilterConfig | None = None):
        self.config = config or OrientationFilterConfig()
        self.quat = np.array([0.0, 0.0, 0.0, 1.0])
        self.R = np.eye(3)
        self.gyro_bias = np.zeros(3)
        self.omega = np.zeros(3)
        self.corrected = False

    def reset(self, quat=None, gyro_bias=None) -> None:
        """Set the orientation (default identity) and the gyro bias (default zero).

        Args:
            quat: ``(x, y, z, w)``, normalized here.
            gyro_bias: initial bias [rad/s].

        Raises:
            InputError: a quaternion of norm far from 1, or a wrong size.
        """
        q = np.array([0.0, 0.0, 0.0, 1.0]) if quat is None else as_vector(quat, "quat", 4)
        norm = float(np.linalg.norm(q))
        if abs(norm - 1.0) > 1e-3:
            raise InputError(f"quat must be a unit (x, y, z, w) quaternion; its norm is {norm}")
        self.quat = q / norm
        self.R = quat_xyzw_to_matrix(self.quat)
        self.gyro_bias = np.zeros(3) if gyro_bias is None else as_vector(gyro_bias, "gyro_bias", 3).copy()
        self.omega = np.zeros(3)

    def reset_from_accel(self, accel, yaw: float = 0.0) -> None:
        """Initialize roll and pitch from a specific-force sample at rest (``a_m = R^T e_z g``), yaw given.

        Args:
            accel: accelerometer sample [m/s^2] (3, base frame).
            yaw: initial yaw [rad].
        """
        a = as_vector(accel, "accel", 3)
        norm = float(np.linalg.norm(a))
        if norm < 1e-6:
            raise InputError(f"accel={a} has no direction: cannot level the filter")
        ax, ay, az = a / norm
        roll = math.atan2(ay, az)
        pitch = math.atan2(-ax, math.hypot(ay, az))
        cr, sr = math.cos(roll / 2), math.sin(roll / 2)
        cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
        cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
        # R = Rz(yaw) Ry(pitch) Rx(roll)
        quat = np.array(
            [
                sr * cp * cy - cr * sp * sy,
                cr * sp * cy + sr * cp * sy,
                cr * cp * sy - sr * sp * cy,
                cr * cp * cy + sr * sp * sy,
            ]
        )
        self.reset(quat, self.gyro_bias)

    def update(
        self, gyro, accel, dt: float, accel_world=None, correct: bool = True, kp: float | None = None
    ) -> np.ndarray:
        """One filter step (the equations of the module docstring).

        Args:
            gyro: measured angular velocity, base frame [rad/s] (3).
            accel: measured specific force, base frame [m/s^2] (3).
            dt: time since the last update [s].
            accel_world: an estimate of the base's linear acceleration, world frame [m/s^2] (3), e.g. from the
                leg-kinematics velocity; if given, the gravity reference is ``a_m - R^T accel_world`` instead
                of ``a_m`` (the correction then no longer mistakes walking accelerations for tilt).
            correct: False integrates the gyro alone (no gravity correction, no bias update).
            kp: a gravity-correction gain for this step instead of ``config.kp`` (then no bias update), e.g. to
                lock the tilt to a reference known to be good.

        Returns:
            The rotation matrix ``R`` (base to world), also in :attr:`R`.
        """
        cfg = self.config
        g = gyro if type(gyro) is np.ndarray and gyro.shape == (3,) else as_vector(gyro, "gyro", 3)
        a = accel if type(accel) is np.ndarray and accel.shape == (3,) else as_vector(accel, "accel", 3)
        if not (dt > 0.0 and math.isfinite(dt)):
            raise InputError(f"dt={dt} but must be finite and > 0")
        R = self.R
        if accel_world is not None:
            a = a - R.T @ accel_world
        ax, ay, az = a.tolist()
        an = math.sqrt(ax * ax + ay * ay + az * az)
        ex = ey = ez = 0.0
        self.corrected = correct and abs(an - cfg.gravity) < cfg.accel_gate
        if self.corrected:
            ax, ay, az = ax / an, ay / an, az / an
            ux, uy, uz = R[2].tolist()  # R^T e_z
            ex, ey, ez = ay * uz - az * uy, az * ux - ax * uz, ax * uy - ay * ux
            if cfg.ki > 0.0 and kp is None:
                lim, k = cfg.max_bias, cfg.ki * dt
                bx, by, bz = self.gyro_bias.tolist()
                self.gyro_bias = np.array(
                    [
                        min(lim, max(-lim, bx - k * ex)),
                        min(lim, max(-lim, by - k * ey)),
                        min(lim, max(-lim, bz - k * ez)),
                    ]
                )
        omega = g - self.gyro_bias
        self.omega = omega
        wx, wy, wz = omega.tolist()
        k_p = cfg.kp if kp is None else kp
        wx, wy, wz = wx + k_p * ex, wy + k_p * ey, wz + k_p * ez
        # q <- q (x) exp(omega dt / 2), exact for a constant rate over dt
        angle = math.sqrt(wx * wx + wy * wy + wz * wz) * dt
        if angle > 1e-12:
            s = math.sin(angle / 2) / (angle / dt)
            dx, dy, dz, dw = wx * s, wy * s, wz * s, math.cos(angle / 2)
        else:
            dx, dy, dz, dw = 0.5 * wx * dt, 0.5 * wy * dt, 0.5 * wz * dt, 1.0
        x, y, z, w = self.quat.tolist()
        x, y, z, w = (
            w * dx + x * dw + y * dz - z * dy,
            w * dy - x * dz + y * dw + z * dx,
            w * dz + x * dy - y * dx + z * dw,
            w * dw - x * dx - y * dy - z * dz,
        )
        n = 1.0 / math.sqrt(x * x + y * y + z * z + w * w)
        x, y, z, w = x * n, y * n, z * n, w * n
        self.quat = np.array([x, y, z, w])
        self.R = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )
        return self.R

    def __repr__(self) -> str:
        return f"OrientationFilter(config={self.config!r})"
