r"""Linear Kalman filter of the base position and velocity from the accelerometer and stance-leg kinematics.

The design of BRUCE's official estimator (15 states; Bloesch et al., "State estimation for legged robots:
consistent fusion of leg kinematics and IMU", RSS 2012, with the orientation taken from a separate attitude
filter so that the filter is linear). State, world frame unless noted:

.. math::

    x = [\, p \;\; v \;\; b_a \;\; c_1 \;\; c_2 \,] \in \mathbb{R}^{15},

base position ``p`` [m], base velocity ``v`` [m/s], accelerometer bias ``b_a`` (base frame) [m/s^2] and one
contact point ``c_i`` per foot [m].

**Prediction** with the accelerometer (``a_m`` the specific force in the base frame, ``R`` the attitude
filter's orientation, ``g = (0, 0, -9.81)``), constant acceleration over ``dt``:

.. math::

    \hat a = R (a_m - b_a) + g, \qquad
    p^+ = p + v\,dt + \tfrac12 \hat a\, dt^2, \qquad v^+ = v + \hat a\, dt, \qquad
    b_a^+ = b_a, \qquad c_i^+ = c_i,

so ``F = I`` except ``F_{pv} = I dt``, ``F_{pb} = -R dt^2/2`` and ``F_{vb} = -R dt``. The process noise
``Q`` is white acceleration noise integrated twice (``q_a [dt^3/3, dt^2/2; dt^2/2, dt]``), a random walk of
the bias and of each stance contact (foot slip).

**Correction** by each stance foot ``i`` (the leg-kinematics vector ``r_i`` from the base origin to the
foot's contact point, base frame, and its velocity relative to the base
``\dot r_i = \omega \times r_i + J_i \dot q``):

.. math::

    z_{p,i} = R\, r_i = c_i - p + n_p, \qquad z_{v,i} = -R\, \dot r_i = v + n_v,

the second because a stance contact does not move (``\dot c_i = v + R \dot r_i = 0``). With ``H`` the
matching rows, the update is the standard ``K = P H^T (H P H^T + R_n)^{-1}``,
``x \leftarrow x + K (z - H x)``, ``P \leftarrow (I - K H) P``.

**New contact** (a foot that was not in contact is): its contact state is re-initialized from the
measurement, ``c_i = p + z_{p,i}``, with the covariance of that sum, ``P_{c_i c_i} = P_{pp} + R_{n,p}``,
``P_{c_i x} = P_{p x}``; that tick's position row of the foot is not used again (it was spent on the reset).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dposv

from .._validation import as_vector, check_positive
from ..exceptions import InputError


def _solve_spd(S: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, int]:
    """``S^-1 B`` for a symmetric positive-definite ``S`` (LAPACK ``dposv``: Cholesky, no checks)."""
    _, X, info = dposv(S, B)
    return X, info


#: State slices.
P_IDX = slice(0, 3)
V_IDX = slice(3, 6)
B_IDX = slice(6, 9)
N_STATES = 15
N_FEET = 2


def contact_slice(foot: int) -> slice:
    """Slice of foot ``foot``'s contact point in the state (0: right, 1: left)."""
    return slice(9 + 3 * foot, 12 + 3 * foot)


@dataclass
class BaseKalmanFilterConfig:
    """Noise model of :class:`BaseKalmanFilter` (standard deviations).

    Attributes:
        accel_noise: white acceleration noise density of the prediction ``sqrt(q_a)`` [m/s^2 sqrt(s)]:
            accelerometer noise plus what the constant-acceleration model misses (tilt error times g, impacts).
            0.05 since 2026-12-17 (0.5 before): the IMU prediction's velocity error measured on BRUCE in MuJoCo is
            about 1 mm/s over 0.1 s and 5 mm/s over 0.5 s (an equivalent 0.001-0.007); with 0.5 the filter
            followed every sliding stance foot within about 7 ms (docs/estimation.md, "The estimator under the
            swing push").
        bias_noise: random-walk density of the accelerometer bias [m/s^2/sqrt(s)].
        contact_noise: random-walk density of a stance contact (slip) [m/sqrt(s)].
        kinematics_position_noise: std of ``z_p`` per axis [m] (encoders, model, orientation error x leg).
        kinematics_velocity_noise: std of ``z_v`` per axis [m/s] (encoder rates via the leg Jacobian, gyro).
        initial_position_std, initial_velocity_std, initial_bias_std: initial state stds [m], [m/s], [m/s^2].
        velocity_gate: chi-square threshold (3 degrees of freedom) on a foot's velocity innovation, or None
            for no gate; 16.3 is the 99.9 % quantile.
        gravity: ``g`` [m/s^2].
    """

    accel_noise: float = 0.05
    bias_noise: float = 1e-3
    contact_noise: float = 2e-3
    kinematics_position_noise: float = 3e-3
    kinematics_velocity_noise: float = 0.08
    initial_position_std: float = 1e-3
    initial_velocity_std: float = 0.05
    initial_bias_std: float = 0.2
    velocity_gate: float | None = 16.3
    gravity: float = 9.81

    def __post_init__(self):
        for name in (
            "accel_noise",
            "bias_noise",
            "contact_noise",
            "kinematics_position_noise",
            "kinematics_velocity_noise",
            "initial_position_std",
            "initial_velocity_std",
            "initial_bias_std",
            "gravity",
        ):
            check_positive(getattr(self, name), name)
        if self.velocity_gate is not None:
            check_positive(self.velocity_gate, "velocity_gate")


class BaseKalmanFilter:
    """The 15-state filter of the module docstring (pure numpy).

    Args:
        config: :class:`BaseKalmanFilterConfig` (defaults if None).

    Attributes:
        x: state ``[p, v, b_a, c_1, c_2]`` (15).
        P: covariance (15 x 15).
        in_contact: per foot, whether the last correction used it (2).
    """

    def __init__(self, config: BaseKalmanFilterConfig | None = None):
        self.config = config or BaseKalmanFilterConfig()
        self.x = np.zeros(N_STATES)
        self.P = np.eye(N_STATES)
        self.in_contact = np.zeros(N_FEET, dtype=bool)
        self._F = np.eye(N_STATES)
        self._q_cache: dict = {}
        self._g = np.array([0.0, 0.0, -self.config.gravity])
        self._var_p_eye = self.config.kinematics_position_noise**2 * np.eye(3)
        self._var_v_eye = self.config.kinematics_velocity_noise**2 * np.eye(3)
        #: per foot, whether the last correction dropped its velocity row at the gate.
        self.velocity_rejected = (False, False)
        self._models: dict = {}
        self._z = np.zeros(4 * 3 * N_FEET)
        self._eye3 = np.eye(3)
        #: innovation ``z - H x`` of the last correction (position rows first per foot, then velocity).
        self.last_innovation = np.zeros(0)
        self.reset()

    # ------------------------------------------------------------------ state access
    @property
    def position(self) -> np.ndarray:
        """Base position, world [m]."""
        return self.x[P_IDX]

    @property
    def velocity(self) -> np.ndarray:
        """Base velocity, world [m/s]."""
        return self.x[V_IDX]

    @property
    def accel_bias(self) -> np.ndarray:
        """Accelerometer bias, base frame [m/s^2]."""
        return self.x[B_IDX]

    @property
    def contact_points(self) -> np.ndarray:
        """Contact point estimate per foot, world (2 x 3) [m]; meaningful while the foot is in contact."""
        return self.x[9:15].reshape(N_FEET, 3)

    # ------------------------------------------------------------------ reset
    def reset(self, position=None, velocity=None, accel_bias=None, contact_points=None) -> None:
        """Set the state and the initial covariance; no foot in contact (the next contact re-initializes it).

        Args:
            position: base position [m] (default 0).
            velocity: base velocity, world [m/s] (default 0).
            accel_bias: accelerometer bias, base frame [m/s^2] (default 0).
            contact_points: 2 x 3 contact points [m] (default: the base position).
        """
        cfg = self.config
        x = self.x
        x[P_IDX] = 0.0 if position is None else as_vector(position, "position", 3)
        x[V_IDX] = 0.0 if velocity is None else as_vector(velocity, "velocity", 3)
        x[B_IDX] = 0.0 if accel_bias is None else as_vector(accel_bias, "accel_bias", 3)
        if contact_points is None:
            x[9:15] = np.tile(x[P_IDX], N_FEET)
        else:
            cp = np.asarray(contact_points, dtype=float)
            if cp.shape != (N_FEET, 3) or not np.isfinite(cp).all():
                raise InputError(f"contact_points has shape {cp.shape} but should be finite (2, 3)")
            x[9:15] = cp.reshape(-1)
        diag = np.concatenate(
            [
                np.full(3, cfg.initial_position_std**2),
                np.full(3, cfg.initial_velocity_std**2),
                np.full(3, cfg.initial_bias_std**2),
                np.full(6, 1.0),
            ]
        )
        self.P = np.diag(diag)
        self.in_contact[:] = False

    # ------------------------------------------------------------------ prediction
    def _process_noise(self, dt: float, accel_noise: float | None = None) -> np.ndarray:
        """``Q`` for a step ``dt``, the current stance feet and ``accel_noise`` (None: the config's) (cached)."""
        key = (dt, bool(self.in_contact[0]), bool(self.in_contact[1]), accel_noise)
        Q = self._q_cache.get(key)
        if Q is None:
            cfg = self.config
            Q = np.zeros((N_STATES, N_STATES))
            qa = (cfg.accel_noise if accel_noise is None else accel_noise) ** 2
            eye = np.eye(3)
            Q[P_IDX, P_IDX] = qa * dt**3 / 3 * eye
            Q[P_IDX, V_IDX] = Q[V_IDX, P_IDX] = qa * dt**2 / 2 * eye
            Q[V_IDX, V_IDX] = qa * dt * eye
            Q[B_IDX, B_IDX] = cfg.bias_noise**2 * dt * eye
            for foot in range(N_FEET):
                if key[1 + foot]:
                    cs = contact_slice(foot)
                    Q[cs, cs] = cfg.contact_noise**2 * dt * eye
            self._q_cache[key] = Q
        return Q

    def predict(self, R: np.ndarray, accel, dt: float, accel_noise: float | None = None) -> None:
        """Propagate with the accelerometer (module docstring, prediction).

        Args:
            R: base orientation, base to world (3 x 3).
            accel: specific force, base frame [m/s^2] (3).
            dt: step [s].
            accel_noise: prediction noise density for this step [m/s^2 sqrt(s)] (None: ``config.accel_noise``).
        """
        if not (dt > 0.0 and math.isfinite(dt)):
            raise InputError(f"dt={dt} but must be finite and > 0")
        x = self.x
        a = R @ (accel - x[B_IDX]) + self._g
        x[P_IDX] += x[V_IDX] * dt + 0.5 * dt * dt * a
        x[V_IDX] += a * dt
        F = self._F
        F[P_IDX, V_IDX] = dt * self._eye3
        F[P_IDX, B_IDX] = -0.5 * dt * dt * R
        F[V_IDX, B_IDX] = -dt * R
        P = F @ self.P @ F.T
        P += self._process_noise(dt, accel_noise)
        self.P = P

    # ------------------------------------------------------------------ correction
    def shift_contact(self, foot: int, delta) -> None:
        """Move foot ``foot``'s contact point by a known offset (the foot's touching point set changed).

        Args:
            foot: 0 (right) or 1 (left).
            delta: world offset from the old to the new contact point [m] (3).
        """
        self.x[contact_slice(foot)] += delta

    def _measurement_model(self, key: tuple) -> tuple[np.ndarray, np.ndarray, list]:
        """``H``, the noise covariance and the ``(foot, kind)`` row layout of one measurement set (cached).

        ``key = (position used per foot..., velocity used per foot...)``; a velocity entry is False, True (3
        rows) or ``"z"`` (the vertical row only). ``kind``: 0 position, 1 velocity, 2 vertical velocity.
        """
        cached = self._models.get(key)
        if cached is not None:
            return cached
        cfg = self.config
        use_pos, use_vel = key[:N_FEET], key[N_FEET:]
        rows: list[np.ndarray] = []
        var: list[float] = []
        layout: list[tuple[int, int]] = []
        for foot in range(N_FEET):
            if use_pos[foot]:
                H = np.zeros((3, N_STATES))
                H[:, P_IDX] = -np.eye(3)
                H[:, contact_slice(foot)] = np.eye(3)
                rows.append(H)
                var += [cfg.kinematics_position_noise**2] * 3
                layout.append((foot, 0))
            if use_vel[foot] == "z":
                H = np.zeros((1, N_STATES))
                H[0, V_IDX.start + 2] = 1.0
                rows.append(H)
                var.append(cfg.kinematics_velocity_noise**2)
                layout.append((foot, 2))
            elif use_vel[foot]:
                H = np.zeros((3, N_STATES))
                H[:, V_IDX] = np.eye(3)
                rows.append(H)
                var += [cfg.kinematics_velocity_noise**2] * 3
                layout.append((foot, 1))
        model = (np.vstack(rows) if rows else np.zeros((0, N_STATES)), np.diag(var), layout)
        self._models[key] = model
        return model

    def _velocity_gate(self, vel_meas: np.ndarray) -> bool:
        """Chi-square test of one foot's velocity innovation, ``y^T (P_vv + R_v)^{-1} y <= gate``."""
        gate = self.config.velocity_gate
        if gate is None:
            return True
        y = vel_meas - self.x[V_IDX]
        S = self.P[V_IDX, V_IDX] + self._var_v_eye
        d2 = float(y @ _solve_spd(S, y)[0])
        return d2 <= gate

    def correct(self, contact, rel_pos, vel_meas, velocity_ok=None) -> None:
        """Fuse the stance-leg kinematics (module docstring, correction and new contact).

        A foot's velocity row is dropped for this tick when its innovation fails the chi-square gate
        ``config.velocity_gate`` (a foot that bounces, rolls or slips is not a stationary contact); the gate
        uses the predicted covariance, before any row of this tick is fused.

        Args:
            contact: per foot, True if the foot is a stance contact this tick (2).
            rel_pos: ``z_p = R r_i`` per foot, world axes [m] (2 x 3); rows of swing feet are ignored.
            vel_meas: ``z_v = -R dr_i/dt`` per foot, world [m/s] (2 x 3); rows of swing feet are ignored.
            velocity_ok: per foot, False drops its velocity rows this tick (a foot still settling after its
                touchdown), ``"z"`` keeps the vertical row only (a sliding foot does not go through the floor);
                None: all allowed. A dropped or reduced row counts in :attr:`velocity_rejected`.
        """
        x, P = self.x, self.P
        c0, c1 = bool(contact[0]), bool(contact[1])
        fresh = (c0 and not self.in_contact[0], c1 and not self.in_contact[1])
        ok = (True, True) if velocity_ok is None else tuple(velocity_ok)
        use_vel = tuple(
            ("z" if ok[f] == "z" else (bool(ok[f]) and self._velocity_gate(vel_meas[f]))) if (c0, c1)[f] else False
            for f in range(N_FEET)
        )
        self.velocity_rejected = (c0 and use_vel[0] is not True, c1 and use_vel[1] is not True)
        for foot in range(N_FEET):
            if fresh[foot]:
                # new contact: c_i = p + z_p, covariance of that sum
                cs = contact_slice(foot)
                x[cs] = x[P_IDX] + rel_pos[foot]
                P[cs, :] = P[P_IDX, :]
                P[:, cs] = P[:, P_IDX]
                P[cs, cs] += self._var_p_eye
        self.in_contact[0], self.in_contact[1] = c0, c1
        use_pos = (c0 and not fresh[0], c1 and not fresh[1])
        H, Rn, layout = self._measurement_model((*use_pos, *use_vel))
        if not layout:
            return
        z = self._z[: H.shape[0]]
        row = 0
        for foot, kind in layout:
            if kind == 0:
                cs = contact_slice(foot)
                z[row : row + 3] = rel_pos[foot] - (x[cs] - x[P_IDX])
                row += 3
            elif kind == 1:
                z[row : row + 3] = vel_meas[foot] - x[V_IDX]
                row += 3
            else:
                z[row] = vel_meas[foot][2] - x[V_IDX.start + 2]
                row += 1
        PHt = P @ H.T
        S = H @ PHt
        S += Rn
        Kt, info = _solve_spd(S, PHt.T)
        if info != 0:
            raise InputError(f"the innovation covariance is not positive definite (LAPACK dposv info={info})")
        K = Kt.T
        x += K @ z
        P -= K @ PHt.T
        self.P = 0.5 * (P + P.T)
        self.last_innovation = z.copy()

    def __repr__(self) -> str:
        return f"BaseKalmanFilter(config={self.config!r})"
