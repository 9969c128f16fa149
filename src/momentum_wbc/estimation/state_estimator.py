"""The base state estimator: attitude filter + 15-state Kalman filter + stance-leg kinematics.

One :meth:`StateEstimator.update` per control tick (500 Hz) turns a :class:`SensorReading` into the
Pinocchio state ``(q, v)`` the controller takes instead of simulator truth:

1. :class:`OrientationFilter`: ``R`` and the bias-corrected rate ``omega`` from the gyro, tilt corrected by
   the accelerometer;
2. :class:`BaseKalmanFilter` prediction with the accelerometer;
3. :class:`LegKinematics`: ``r_i``, ``dr_i/dt`` of the contact points from the encoders and ``omega``;
4. contact: a foot is a stance contact when the gait schedules it as stance **and** at least
   ``min_switches`` of its switches have been pressed for ``contact_debounce``; its measured point is the
   mean of its pressed points (all of them if switches are not used). When that set changes during a stance,
   the filter's contact point moves by the kinematic offset between the old and the new point (an exact
   shift, no information added);
5. Kalman correction with ``z_p = R r_i`` and ``z_v = -R dr_i/dt`` of each stance foot (a velocity that fails
   the filter's chi-square gate is dropped for the tick, and so is the velocity of a foot still settling after
   its touchdown, ``velocity_settle``, or pressed on fewer than ``velocity_min_switches`` switches).

For ``gyro_calibration_time`` after :meth:`StateEstimator.reset` the robot is assumed to stand still on level
ground: the tilt is locked to the ground plane seen by the legs and the IMU biases are set from the window's means
(:meth:`StateEstimator._finish_calibration`).

Output: ``q = [p, quat(R), q_j]``, ``v = [R^T v, omega, qdot_j]`` (base twist in the base frame, as
:meth:`PinocchioRobot.update` expects). Joint angles and rates are passed through from the encoders.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .._jit import use_jit
from .._validation import as_vector, check_positive
from ..exceptions import InputError
from . import _kernels as _k
from .base_kf import N_FEET, BaseKalmanFilter, BaseKalmanFilterConfig
from .leg_kinematics import LegKinematics
from .orientation import OrientationFilter, OrientationFilterConfig
from .readings import SensorReading

FEET = ("right", "left")


def stance_schedule(walking: bool, stance_side: str) -> np.ndarray:
    """Feet the gait schedules as stance, ``(right, left)``: both while standing, else the stance side.

    Args:
        walking: whether the gait is stepping.
        stance_side: ``"right"`` or ``"left"``.

    Raises:
        InputError: an unknown side.
    """
    if stance_side not in FEET:
        raise InputError(f"stance_side={stance_side!r} but must be one of {FEET}")
    if not walking:
        return np.ones(N_FEET, dtype=bool)
    out = np.zeros(N_FEET, dtype=bool)
    out[FEET.index(stance_side)] = True
    return out


@dataclass
class StateEstimatorConfig:
    """Configuration of :class:`StateEstimator`.

    Attributes:
        dt: update period [s] (the controller's: 500 Hz).
        orientation: attitude filter gains.
        kf: Kalman filter noise model.
        use_switches: require pressed foot switches for a contact (and use the pressed points).
        use_gait: require the gait's stance schedule for a contact.
        min_switches: pressed switches a stance foot needs (with ``use_switches``).
        aided_gravity: give the attitude filter the base acceleration estimated by the Kalman filter (the
            velocity change of the last tick), so that its gravity reference is ``a_m - R^T a`` rather than
            ``a_m``: walking's horizontal accelerations, correlated with the base's sway, otherwise bias the
            tilt by about 0.01-0.02 rad on BRUCE (docs/estimation.md).
        velocity_settle: with ``use_switches``, a contact's velocity row is used only once its foot has been
            pressed for ``contact_debounce + velocity_settle`` [s] (its position row from the debounce on): on
            BRUCE in MuJoCo the pressed points of a landing foot slide and roll at a median 4-6 cm/s (p90 10-17
            cm/s) for the first 90 ms of a stance, against about 1 cm/s later (docs/estimation.md, "Why the
            kf fell"); meanwhile the velocity follows the accelerometer (0 disables it).
        pattern_settle: a foot's velocity row is also dropped for this long after its set of measured points
            changed (a heel lifting: its switch reports it pressed for the switch's delay while it rises; a
            bouncing switch) [s] (0, the default, disables it: measured 2026-12-17, swing-push seed 0, 1-3 s, the
            velocity RMS error was 0.0340 m/s with 0.01 s against 0.0333 m/s without).
        hold_contact: with ``use_switches``, a foot that was a contact stays one while its switches stay pressed,
            even after the gait has moved it to swing (the previous stance foot through the touchdown of the
            next one, so that the transition is not on the IMU alone). Experimental (2026-12-17, off by
            default): the compiled kernel does not have it, the estimator takes its NumPy path when it is on.
        settle_vertical: during ``velocity_settle`` keep the vertical row of the landing foot's velocity (the
            foot slides, it does not sink): the height then does not drift on the IMU alone. Experimental
            (2026-12-17, off by default; NumPy path only, as ``hold_contact``).
        contact_debounce: with ``use_switches``, a foot becomes a contact only after its switches have been
            pressed this long without a break [s]: the first milliseconds of a touchdown (heel strike, bounce)
            are not a stationary contact (0 disables it).
        gyro_calibration_time: for this long after :meth:`StateEstimator.reset` the robot is assumed still;
            the gyro bias is then set to the mean of the gyro over that window [s] (0 disables it).
        calibration_settle: the first part of that window that is not used (the feet settle into the ground: the
            soft contacts' toe and heel penetrations differ by a fraction of a millimetre, which turns the feet by
            mrad) [s].
        calibration_kp: gain [rad/s] that locks the tilt to the ground plane seen by the leg kinematics during
            the window (both feet flat on level ground).
        accel_calibration: at the end of that window also set the accelerometer bias from the ground plane
            (``b_a = mean(a_m - g n) - R^T mean acceleration``, ``n`` the ground normal in the base frame). Without
            it the bias and a tilt error of ``b_a / g`` cannot be told apart while walking (the attitude filter
            would level itself on the biased accelerometer).
        accel_calibration_std: std of that bias estimate, its initial covariance in the filter [m/s^2].
        calibration_accel_noise: the filter's prediction noise density during that window [m/s^2 sqrt(s)] (in
            place of ``kf.accel_noise``): high, so that the filter's velocity follows the legs (the base's real
            sway) and its velocity change, subtracted from the accelerometer mean, is the base's. With the walking
            value (0.05) the velocity lags the legs by about ``b_a`` times 70 ms, and the bias came out 6 mm/s^2
            off on a still stand (``test_given_gyro_bias_is_kept_and_the_accelerometer_calibrated``; 2026-12-17).
        velocity_min_switches: with ``use_switches``, a stance foot gives its velocity row only while at least
            this many of its switches are pressed (its position row from ``min_switches`` on): a foot on its heel
            or toe switch alone rocks on that edge, and after the swing push its pressed point slides at a median
            63 mm/s (p90 259 mm/s), under the chi-square gate (docs/estimation.md, "The estimator under the swing
            push"; 2026-12-17). 1 disables it.
    """

    dt: float = 0.002
    orientation: OrientationFilterConfig = field(default_factory=OrientationFilterConfig)
    kf: BaseKalmanFilterConfig = field(default_factory=BaseKalmanFilterConfig)
    use_switches: bool = True
    use_gait: bool = True
    min_switches: int = 1
    aided_gravity: bool = True
    gyro_calibration_time: float = 0.4
    contact_debounce: float = 0.01
    velocity_settle: float = 0.08
    pattern_settle: float = 0.0
    velocity_min_switches: int = 2
    hold_contact: bool = False
    settle_vertical: bool = False
    calibration_settle: float = 0.1
    calibration_kp: float = 10.0
    accel_calibration: bool = True
    accel_calibration_std: float = 0.02
    calibration_accel_noise: float = 0.5

    def __post_init__(self):
        check_positive(self.dt, "dt")
        if not (math.isfinite(self.gyro_calibration_time) and self.gyro_calibration_time >= 0):
            raise InputError(f"gyro_calibration_time={self.gyro_calibration_time} must be finite and >= 0")
        if not (self.use_switches or self.use_gait):
            raise InputError("use_switches and use_gait are both False: no contact source")
        check_positive(self.accel_calibration_std, "accel_calibration_std")
        check_positive(self.calibration_accel_noise, "calibration_accel_noise")
        if not (0.0 <= self.calibration_settle < self.gyro_calibration_time or self.gyro_calibration_time == 0):
            raise InputError(
                f"calibration_settle={self.calibration_settle} must be in [0, gyro_calibration_time="
                f"{self.gyro_calibration_time})"
            )
        if not (math.isfinite(self.contact_debounce) and self.contact_debounce >= 0):
            raise InputError(f"contact_debounce={self.contact_debounce} must be finite and >= 0")
        if not (math.isfinite(self.pattern_settle) and self.pattern_settle >= 0):
            raise InputError(f"pattern_settle={self.pattern_settle} must be finite and >= 0")
        if not (math.isfinite(self.velocity_settle) and self.velocity_settle >= 0):
            raise InputError(f"velocity_settle={self.velocity_settle} must be finite and >= 0")
        if int(self.velocity_min_switches) < 1:
            raise InputError(f"velocity_min_switches={self.velocity_min_switches} but must be >= 1")
        if int(self.min_switches) < 1:
            raise InputError(f"min_switches={self.min_switches} but must be >= 1")


class StateEstimator:
    """IMU + leg-kinematics base state estimator (module docstring).

    Args:
        kinematics: a :class:`LegKinematics` (or any object with its ``compute``, ``n_points``,
            ``foot_point_index`` and ``nj``).
        config: :class:`StateEstimatorConfig` (defaults if None).
        jit: use the compiled kernel (``estimation/_kernels.py``) for :meth:`update`; None: when Numba is
            available (:func:`momentum_wbc._jit.use_jit`). It needs a :class:`LegKinematics`; with another
            kinematics object the NumPy path is used.

    Attributes:
        orientation: the :class:`OrientationFilter`.
        kf: the :class:`BaseKalmanFilter`.
        contact: per foot, whether the last update used it as a stance contact.
        q, v: the last estimate (Pinocchio convention).
        last_update_s: wall time of the last :meth:`update` [s].
    """

    def __init__(self, kinematics: LegKinematics, config: StateEstimatorConfig | None = None, jit: bool | None = None):
        self.config = config or StateEstimatorConfig()
        self.kinematics = kinematics
        self.orientation = OrientationFilter(self.config.orientation)
        self.kf = BaseKalmanFilter(self.config.kf)
        self.nj = int(kinematics.nj)
        self.n_points = int(kinematics.n_points)
        self.foot_point_index = [np.asarray(i, dtype=int) for i in kinematics.foot_point_index]
        self.contact = np.zeros(N_FEET, dtype=bool)
        self.q = np.zeros(7 + self.nj)
        self.q[6] = 1.0
        self.v = np.zeros(6 + self.nj)
        self.last_update_s = 0.0
        # contact flags, per-foot averaging weights over the measured points and a per-foot pattern id,
        # cached per (switches, stance) pattern
        self._models: dict = {}
        self._pressed: dict = {}
        self._pressed_for = [0.0, 0.0]
        self._v_prev = np.zeros(3)
        self._calib_left = 0.0
        self._calib_sum = np.zeros(3)
        self._calib_accel_sum = np.zeros(3)
        self._calib_n = 0
        self._calib_v0 = np.zeros(3)
        self._calib_elapsed = 0.0
        self._zero3 = np.zeros(3)
        self._bias_anchored = False
        self._calib_gyro = True
        self._W = np.zeros((N_FEET, self.n_points))
        self._pattern: tuple = (None, None)
        self._pattern_age = [0.0, 0.0]
        # hold_contact exists on the NumPy path only (docstring of StateEstimatorConfig)
        self._jit = (use_jit(jit) and isinstance(kinematics, LegKinematics) and not self.config.hold_contact
                     and not self.config.settle_vertical)  # fmt: skip
        # compiled path: private state buffer, constants, flags, innovation and weight buffers, gait stand-in
        self._ks = np.zeros(_k.S_SIZE)
        self._ks[_k.S_PATTERN : _k.S_PATTERN + N_FEET] = -1.0
        self._kc = np.zeros(_k.C_SIZE)
        self._kflags = np.zeros(5, dtype=np.int64)
        self._kinnov = np.zeros(4 * 3 * N_FEET)
        self._kW = np.zeros((N_FEET, self.n_points))
        self._kW_prev = np.zeros((N_FEET, self.n_points))
        self._all_stance = np.ones(N_FEET, dtype=bool)
        self._load_constants()

    def _load_constants(self) -> None:
        """The configuration as the compiled kernel's constants (``_kernels.C_*``)."""
        cfg, c = self.config, self._kc
        o, kf = cfg.orientation, cfg.kf
        c[_k.C_DT], c[_k.C_KP], c[_k.C_KI], c[_k.C_GATE], c[_k.C_GO] = cfg.dt, o.kp, o.ki, o.accel_gate, o.gravity
        c[_k.C_MAXB], c[_k.C_CALKP], c[_k.C_GKF] = o.max_bias, cfg.calibration_kp, kf.gravity
        c[_k.C_QA], c[_k.C_QB], c[_k.C_QC] = kf.accel_noise**2, kf.bias_noise**2, kf.contact_noise**2
        c[_k.C_VARP], c[_k.C_VARV] = kf.kinematics_position_noise**2, kf.kinematics_velocity_noise**2
        c[_k.C_VGATE] = -1.0 if kf.velocity_gate is None else kf.velocity_gate
        c[_k.C_DEBOUNCE], c[_k.C_SETTLE], c[_k.C_MINSW] = cfg.contact_debounce, cfg.calibration_settle, cfg.min_switches
        c[_k.C_USESW], c[_k.C_USEGAIT], c[_k.C_AIDED] = cfg.use_switches, cfg.use_gait, cfg.aided_gravity
        c[_k.C_ACAL], c[_k.C_ACALVAR] = cfg.accel_calibration, cfg.accel_calibration_std**2
        c[_k.C_VSETTLE], c[_k.C_PSETTLE] = cfg.velocity_settle, cfg.pattern_settle
        c[_k.C_VMINSW], c[_k.C_QACAL] = cfg.velocity_min_switches, cfg.calibration_accel_noise**2

    def reset(self, q, v=None, gyro_bias=None, accel_bias=None) -> None:
        """Start from a known pose (e.g. the robot's initial stand): base position, orientation and joints.

        Args:
            q: Pinocchio configuration ``[x, y, z, qx, qy, qz, qw, q_j]`` (nq).
            v: Pinocchio velocity (nv), default zero.
            gyro_bias: initial gyro bias [rad/s]; None: zero, then the mean of the gyro over the first
                ``config.gyro_calibration_time`` (the robot must stand still that long).
            accel_bias: initial accelerometer bias [m/s^2] (default zero; given, it is trusted as the
                calibration of ``config.accel_calibration``).
        """
        q = as_vector(q, "q", 7 + self.nj)
        v = np.zeros(6 + self.nj) if v is None else as_vector(v, "v", 6 + self.nj)
        self.orientation.reset(q[3:7], gyro_bias)
        R = self.orientation.R
        self.kf.reset(q[:3], R @ v[:3], accel_bias)
        self._v_prev[:] = self.kf.velocity
        # the still window: for the gyro bias (unless given, e.g. by a fixture calibration, calibrate_gyro) and
        # the accelerometer bias (unless given); the tilt is locked to the ground plane while it lasts
        self._calib_gyro = gyro_bias is None
        needed = self._calib_gyro or (self.config.accel_calibration and accel_bias is None)
        self._calib_left = self.config.gyro_calibration_time if needed else 0.0
        self._calib_sum = np.zeros(3)
        self._calib_accel_sum = np.zeros(3)
        self._calib_n = 0
        self._calib_v0 = self.kf.velocity.copy()
        self._bias_anchored = accel_bias is not None
        self.contact[:] = False
        self._pattern = (None, None)
        self._pattern_age = [0.0, 0.0]
        self._pressed_for = [0.0, 0.0]
        self.q[:] = q
        self.q[3:7] = self.orientation.quat
        self.v[:] = v
        # the compiled path's copy of the private state (S_ELAPSED is not reset, as _calib_elapsed)
        ks = self._ks
        ks[_k.S_VPREV : _k.S_VPREV + 3] = self.kf.velocity
        ks[_k.S_CSUM : _k.S_CASUM + 3] = 0.0
        ks[_k.S_CV0 : _k.S_CV0 + 3] = self.kf.velocity
        ks[_k.S_LEFT] = self._calib_left
        ks[_k.S_N] = 0.0
        ks[_k.S_ANCHORED] = float(self._bias_anchored)
        ks[_k.S_CALGYRO] = float(self._calib_gyro)
        ks[_k.S_PRESSED : _k.S_PRESSED + N_FEET] = 0.0
        ks[_k.S_PATTERN : _k.S_PATTERN + N_FEET] = -1.0
        ks[_k.S_PAGE : _k.S_PAGE + N_FEET] = 0.0
        self._load_constants()

    def update(self, reading: SensorReading, stance=None) -> tuple[np.ndarray, np.ndarray]:
        """One estimator tick (module docstring, steps 1-5).

        Args:
            reading: IMU, encoders and foot switches of this tick.
            stance: per foot ``(right, left)``, whether the gait schedules it as stance (see
                :func:`stance_schedule`); required when ``config.use_gait``.

        Returns:
            ``(q, v)``: the estimated state, Pinocchio convention (copies).

        Raises:
            InputError: wrong reading sizes or a missing ``stance``.
        """
        t0 = time.perf_counter()
        cfg = self.config
        if not isinstance(reading, SensorReading):
            raise InputError(f"reading must be a SensorReading, got {type(reading).__name__}")
        enc = reading.encoders
        if enc.position.shape != (self.nj,):
            raise InputError(f"reading.encoders.position has shape {enc.position.shape} but nj={self.nj}")
        switches = reading.switches
        if switches.shape != (self.n_points,):
            raise InputError(f"reading.switches has shape {switches.shape} but n_points={self.n_points}")
        if cfg.use_gait:
            if stance is None:
                raise InputError("stance is required when config.use_gait (see stance_schedule)")
            stance = np.asarray(stance, dtype=bool)
            if stance.shape != (N_FEET,):
                raise InputError(f"stance has shape {stance.shape} but should be (2,)")
        imu = reading.imu
        if self._jit:
            return self._update_jit(imu, enc, switches, stance if cfg.use_gait else self._all_stance, t0)
        dt = cfg.dt

        calibrating = self._calib_left > 0
        if calibrating:
            # Still-stand calibration window (see _finish_calibration): the tilt is locked to the ground plane
            # seen by the leg kinematics, so a controller that levels the estimated base does not follow the
            # uncalibrated gyro's drift; the gyro's mean over the window is taken as its bias.
            self._calib_left -= dt
            self._calib_elapsed += dt
            r0, _ = self.kinematics.compute(enc.position, enc.velocity, self._zero3)
            up = _ground_normal(r0)
            accumulate = self._calib_elapsed > cfg.calibration_settle + 1e-9
            if accumulate:
                self._calib_n += 1
                self._calib_sum += imu.gyro
                self._calib_accel_sum += imu.accel - cfg.kf.gravity * up
            # the ground normal as a gravity reference of norm g: the filter's gate tests the norm (a unit vector
            # was rejected before 2026-12-17, and the lock never acted)
            R = self.orientation.update(imu.gyro, self.orientation.config.gravity * up, dt, None,
                                        kp=cfg.calibration_kp)  # fmt: skip
            omega = self.orientation.omega
        else:
            accel_world = None
            if cfg.aided_gravity:
                accel_world = (self.kf.velocity - self._v_prev) / dt
            # Gravity reference: the specific force (less the base acceleration), and less the estimated
            # accelerometer bias once a calibration has anchored it (before, the bias would absorb tilt errors).
            accel = imu.accel - self.kf.accel_bias if self._bias_anchored else imu.accel
            R = self.orientation.update(imu.gyro, accel, dt, accel_world)
            omega = self.orientation.omega
        self._v_prev[:] = self.kf.velocity
        self.kf.predict(R, imu.accel, dt, cfg.calibration_accel_noise if calibrating else None)
        r, r_dot = self.kinematics.compute(enc.position, enc.velocity, omega)
        if calibrating and accumulate and self._calib_n == 1:
            self._calib_v0 = self.kf.velocity.copy()

        contact, W, pattern = self._contact_model(switches, stance)
        if cfg.hold_contact and cfg.use_switches and (self.contact.any()):
            held = self._pressed_model(switches)
            keep = [bool(self.contact[f] and held[f] and not contact[f]) for f in range(N_FEET)]
            if any(keep):
                contact = contact | np.array(keep)
        vel_ok = None
        if cfg.use_switches and (cfg.contact_debounce > 0 or cfg.velocity_settle > 0):
            # a (re)contact counts once the foot has been pressed for contact_debounce: impacts and bounces
            pressed = self._pressed_model(switches)
            for foot in range(N_FEET):
                self._pressed_for[foot] = self._pressed_for[foot] + dt if pressed[foot] else 0.0
            # ... and its velocity once it has settled (velocity_settle)
            settled = cfg.contact_debounce + cfg.velocity_settle - 1e-9
            partial = "z" if cfg.settle_vertical else False
            vel_ok = tuple(True if self._pressed_for[f] >= settled else partial for f in range(N_FEET))
            if (
                contact[0]
                and self._pressed_for[0] < cfg.contact_debounce - 1e-9
                or (contact[1] and self._pressed_for[1] < cfg.contact_debounce - 1e-9)
            ):
                contact = contact & (np.array(self._pressed_for) >= cfg.contact_debounce - 1e-9)
        if cfg.use_switches and cfg.velocity_min_switches > 1:
            # a foot on fewer pressed switches (heel or toe only) rolls on its edge: no velocity row
            n_sw = self._pressed_count(switches)
            ok = [True, True] if vel_ok is None else list(vel_ok)
            for foot in range(N_FEET):
                if n_sw[foot] < cfg.velocity_min_switches:
                    ok[foot] = False
            vel_ok = (ok[0], ok[1])
        pts = W @ r
        rel_pos = pts @ R.T
        vel_meas = (W @ r_dot) @ -R.T
        if cfg.pattern_settle > 0:
            # a changed set of pressed points (heel lift, a bouncing switch): its point may be in the air for the
            # switch's delay, no velocity row for pattern_settle
            ok = [True, True] if vel_ok is None else list(vel_ok)
            for foot in range(N_FEET):
                same = pattern[foot] == self._pattern[foot]
                self._pattern_age[foot] = self._pattern_age[foot] + dt if same else 0.0
                if self._pattern_age[foot] < cfg.pattern_settle - 1e-9:
                    ok[foot] = False
            vel_ok = (ok[0], ok[1])
        for foot in range(N_FEET):
            if contact[foot] and self.contact[foot] and pattern[foot] != self._pattern[foot]:
                # same stance, other pressed points: move the filter's contact point by the kinematic offset
                self.kf.shift_contact(foot, rel_pos[foot] - R @ (self._W[foot] @ r))
        self._W, self._pattern = W, pattern
        self.kf.correct(contact, rel_pos, vel_meas, vel_ok)
        self.contact[:] = contact
        if calibrating and self._calib_left <= 0 and self._calib_n > 0:
            self._finish_calibration()

        q, v = self.q, self.v
        q[:3] = self.kf.position
        q[3:7] = self.orientation.quat
        q[7:] = enc.position
        v[:3] = R.T @ self.kf.velocity
        v[3:6] = omega
        v[6:] = enc.velocity
        self.last_update_s = time.perf_counter() - t0
        return q.copy(), v.copy()

    def _update_jit(self, imu, enc, switches, stance, t0: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`update` on the compiled path (checked inputs): Pinocchio's FK, then one kernel."""
        kin, o, kf = self.kinematics, self.orientation, self.kf
        kin.forward_joints(enc.position, enc.velocity)
        jR, jt, jv = kin.joint_views
        flags = self._kflags
        status = _k.estimator_update(
            imu.gyro, imu.accel, enc.position, enc.velocity, switches, stance, jR, jt, jv, kin.point_parent,
            kin.point_offset, kin.point_foot, o.quat, o.R, o.gyro_bias, o.omega, kf.x, kf.P, kf.in_contact,
            self.contact, self.q, self.v, kin.point_pos, kin.point_vel, self._kW, self._kW_prev, self._ks,
            self._kc, flags, self._kinnov,
        )  # fmt: skip
        if status != 0:
            raise InputError(f"the innovation covariance is not positive definite (Cholesky pivot {status})")
        o.corrected = bool(flags[_k.F_CORRECTED])
        kf.velocity_rejected = (bool(flags[_k.F_VREJ0]), bool(flags[_k.F_VREJ1]))
        if flags[_k.F_M] >= 0:
            kf.last_innovation = self._kinnov[: flags[_k.F_M]].copy()
        if flags[_k.F_CALIB_DONE]:
            self._bias_anchored = bool(self._ks[_k.S_ANCHORED])
        self.last_update_s = time.perf_counter() - t0
        return self.q.copy(), self.v.copy()

    def _finish_calibration(self) -> None:
        """End of the still window (its used part of length ``T``): set the IMU biases.

        During the window the tilt estimate was locked (gain ``calibration_kp``) to the ground plane through the
        contact points seen from the base (both feet flat on level ground: its normal is ``R^T e_z``), so the
        robot, held level by the controller, did not turn with the gyro's drift. Then

        * gyro bias ``b_g = mean(omega_m)`` (roll and pitch; yaw, which the ground plane does not fix, follows the
          gyro, so its mean holds little of the bias);
        * accelerometer bias ``b_a = mean(a_m - g n) - R^T dv / T`` with ``n`` the ground normal and ``dv`` the
          filter's (kinematics-corrected) velocity change over the window.
        """
        cfg = self.config
        n = max(1, self._calib_n)
        T = n * cfg.dt
        if self._calib_gyro:
            self.orientation.gyro_bias = self._calib_sum / n
        if cfg.accel_calibration and not self._bias_anchored:
            kf = self.kf
            mean_acc = (kf.velocity - self._calib_v0) / T
            kf.x[6:9] = self._calib_accel_sum / n - self.orientation.R.T @ mean_acc
            kf.P[6:9, :] = 0.0
            kf.P[:, 6:9] = 0.0
            kf.P[6:9, 6:9] = cfg.accel_calibration_std**2 * np.eye(3)
            self._bias_anchored = True

    def _pressed_count(self, switches: np.ndarray) -> tuple[int, int]:
        """Per foot, the number of its pressed switches."""
        return tuple(int(np.count_nonzero(switches[idx])) for idx in self.foot_point_index)

    def _pressed_model(self, switches: np.ndarray) -> tuple[bool, bool]:
        """Per foot, whether at least ``min_switches`` of its switches are pressed (cached per pattern)."""
        key = switches.tobytes()
        out = self._pressed.get(key)
        if out is None:
            n = self.config.min_switches
            out = tuple(int(np.count_nonzero(switches[idx])) >= n for idx in self.foot_point_index)
            self._pressed[key] = out
        return out

    def _contact_model(self, switches: np.ndarray, stance) -> tuple[np.ndarray, np.ndarray, tuple]:
        """Contact flags, the weights ``W`` (2 x n_points) of each foot's measured point and pattern ids."""
        cfg = self.config
        key = (tuple(switches.tolist()), None if stance is None else tuple(bool(s) for s in stance))
        model = self._models.get(key)
        if model is not None:
            return model
        contact = np.zeros(N_FEET, dtype=bool)
        W = np.zeros((N_FEET, self.n_points))
        pattern = []
        for foot in range(N_FEET):
            idx = self.foot_point_index[foot]
            pressed = switches[idx]
            n_pressed = int(np.count_nonzero(pressed))
            on = bool(stance[foot]) if cfg.use_gait else True
            if cfg.use_switches:
                on = on and n_pressed >= cfg.min_switches
            sel = idx[pressed] if (cfg.use_switches and n_pressed) else idx
            W[foot, sel] = 1.0 / len(sel)
            contact[foot] = on
            pattern.append(tuple(sel.tolist()))
        model = (contact, W, tuple(pattern))
        self._models[key] = model
        return model

    @property
    def velocity_world(self) -> np.ndarray:
        """Estimated base velocity, world frame [m/s]."""
        return self.kf.velocity.copy()

    @property
    def position(self) -> np.ndarray:
        """Estimated base position, world frame [m]."""
        return self.kf.position.copy()

    def __repr__(self) -> str:
        return f"StateEstimator(config={self.config!r}, kinematics={self.kinematics!r})"


def _ground_normal(points: np.ndarray) -> np.ndarray:
    """Unit normal of the least-squares plane through contact points (base frame), pointing to the base."""
    centred = points - points.mean(axis=0)
    normal = np.linalg.svd(centred)[2][-1]
    return normal if normal @ points.mean(axis=0) < 0 else -normal


def rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle of the rotation ``R_a^T R_b`` [rad] (an orientation error metric)."""
    c = (float(np.trace(R_a.T @ R_b)) - 1.0) / 2.0
    return math.acos(max(-1.0, min(1.0, c)))
