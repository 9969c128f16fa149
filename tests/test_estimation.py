"""Tests of the state estimator (momentum_wbc.estimation) and the simulated sensors
(momentum_wbc.sim.sensors).

Unit tests on the attitude filter, the 15-state Kalman filter and the leg kinematics; a synthetic walking-like
trace with known truth (convergence from wrong initial conditions); and MuJoCo runs of BRUCE: the estimator
observing a truth-fed controller (the velocity RMS figure), the controller fed the estimate, and the
swing-push scenario compared with truth (slow).
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np
import pinocchio as pin
import pytest

from momentum_wbc import load_robot
from momentum_wbc.estimation import (
    BaseKalmanFilter,
    BaseKalmanFilterConfig,
    EncoderReading,
    ImuReading,
    LegKinematics,
    OrientationFilter,
    OrientationFilterConfig,
    SensorReading,
    StateEstimator,
    StateEstimatorConfig,
    rotation_angle,
    stance_schedule,
)
from momentum_wbc.estimation.base_kf import contact_slice
from momentum_wbc.exceptions import InputError
from momentum_wbc.model.conversion import quat_xyzw_to_matrix

LOGGER = logging.getLogger(__name__)
G = 9.81


@pytest.fixture(scope="module")
def bruce():
    return load_robot("bruce")


def rot_zyx(yaw, pitch, roll):
    cy, sy, cp, sp, cr, sr = (
        math.cos(yaw),
        math.sin(yaw),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(roll),
        math.sin(roll),
    )
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def matrix_to_quat(R):
    w = math.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    return np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1], 4 * w * w]) / (4 * w)


def tilt_error(R_true, R_est):
    """Angle between the true and the estimated up direction in the base frame (roll/pitch error) [rad]."""
    return math.acos(max(-1.0, min(1.0, float(R_true[2] @ R_est[2]))))


# ------------------------------------------------------------------------------------------ orientation
def test_orientation_integrates_a_constant_rate_exactly():
    f = OrientationFilter(OrientationFilterConfig(kp=0.0, ki=0.0))
    w = np.array([0.3, -0.2, 0.5])
    for _ in range(500):
        f.update(w, np.array([0.0, 0.0, G]), 0.002)
    angle = np.linalg.norm(w)
    axis = w / angle
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R_ref = np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K  # exp of 1 s at w
    assert rotation_angle(R_ref, f.R) < 1e-9


def test_gravity_correction_levels_the_estimate_and_leaves_yaw():
    cfg = OrientationFilterConfig(kp=1.0, ki=0.0)
    f = OrientationFilter(cfg)
    f.reset(matrix_to_quat(rot_zyx(0.4, 0.15, -0.1)))  # wrong tilt, some yaw
    accel = np.array([0.0, 0.0, G])  # truth: level, at rest
    for _ in range(int(5.0 / 0.002)):  # 5 time constants
        f.update(np.zeros(3), accel, 0.002)
    assert tilt_error(np.eye(3), f.R) < 0.18 * math.exp(-5) * 1.5
    assert math.atan2(f.R[1, 0], f.R[0, 0]) == pytest.approx(0.4, abs=0.02)


def test_gyro_bias_integral_finds_roll_pitch_bias():
    f = OrientationFilter(OrientationFilterConfig(kp=1.0, ki=0.3))
    bias = np.array([0.01, -0.02, 0.0])
    for _ in range(int(40.0 / 0.002)):
        f.update(bias, np.array([0.0, 0.0, G]), 0.002)
    np.testing.assert_allclose(f.gyro_bias[:2], bias[:2], atol=1e-4)
    assert tilt_error(np.eye(3), f.R) < 1e-3


def test_accel_gate_skips_the_correction_on_impacts():
    f = OrientationFilter(OrientationFilterConfig(kp=1.0, accel_gate=2.0))
    f.reset(matrix_to_quat(rot_zyx(0.0, 0.1, 0.0)))
    f.update(np.zeros(3), np.array([0.0, 0.0, 3 * G]), 0.002)
    assert not f.corrected
    f.update(np.zeros(3), np.array([0.0, 0.0, G]), 0.002)
    assert f.corrected


def test_reset_from_accel_recovers_roll_and_pitch():
    R = rot_zyx(0.0, 0.2, -0.3)
    f = OrientationFilter()
    f.reset_from_accel(R.T @ np.array([0.0, 0.0, G]), yaw=0.7)
    assert tilt_error(R, f.R) < 1e-12
    assert math.atan2(f.R[1, 0], f.R[0, 0]) == pytest.approx(0.7)


def test_orientation_bad_input():
    f = OrientationFilter()
    with pytest.raises(InputError, match="quat"):
        f.reset([0.0, 0.0, 0.0, 2.0])
    with pytest.raises(InputError, match="gyro"):
        f.update([0.0, 0.0], [0.0, 0.0, G], 0.002)
    with pytest.raises(InputError, match="dt"):
        f.update(np.zeros(3), np.array([0.0, 0.0, G]), 0.0)
    with pytest.raises(InputError, match="kp"):
        OrientationFilterConfig(kp=-1.0)
    with pytest.raises(InputError, match="accel"):
        f.reset_from_accel(np.zeros(3))


# ------------------------------------------------------------------------------------------ Kalman filter
def test_kf_prediction_is_the_constant_acceleration_model():
    kf = BaseKalmanFilter()
    kf.reset(position=[1.0, 2.0, 0.4], velocity=[0.1, 0.0, -0.2], accel_bias=[0.05, 0.0, 0.0])
    R = rot_zyx(0.3, 0.1, 0.0)
    a_world = np.array([0.5, -0.3, 0.2])
    accel = R.T @ (a_world + [0.0, 0.0, G]) + [0.05, 0.0, 0.0]
    kf.predict(R, accel, 0.01)
    np.testing.assert_allclose(kf.velocity, [0.105, -0.003, -0.198], atol=1e-12)
    np.testing.assert_allclose(
        kf.position, [1.0 + 0.001 + 0.5 * 0.5e-4, 2.0 - 0.5 * 0.3e-4, 0.4 - 0.002 + 0.5 * 0.2e-4], atol=1e-12
    )


def test_kf_new_contact_takes_the_covariance_of_the_sum():
    cfg = BaseKalmanFilterConfig()
    kf = BaseKalmanFilter(cfg)
    kf.reset(position=[0.0, 0.0, 0.42])
    for _ in range(10):
        kf.predict(np.eye(3), np.array([0.0, 0.0, G]), 0.002)
    P_before = kf.P.copy()
    rel = np.array([[0.03, -0.07, -0.42], [0.03, 0.07, -0.42]])
    contact = np.array([True, False])
    kf.correct(contact, rel, np.zeros((2, 3)))
    np.testing.assert_allclose(kf.contact_points[0], kf.position + rel[0], atol=0.01)
    cs = contact_slice(0)
    assert kf.in_contact.tolist() == [True, False]
    # The new contact state starts as position + measurement (covariance P_pp + R) and the same tick's
    # correction can only shrink it, at most to the fused P_pp + R / 2 of one measurement taken twice.
    R = cfg.kinematics_position_noise**2
    p_cs, p_pp = np.diag(kf.P)[cs], np.diag(P_before)[:3]
    assert np.all(p_cs <= p_pp + R * (1 + 1e-9)) and np.all(p_cs >= p_pp + 0.5 * R)
    np.testing.assert_allclose(kf.P, kf.P.T)
    assert np.linalg.eigvalsh(kf.P).min() > 0


def test_kf_reset_equations_before_the_update():
    kf = BaseKalmanFilter()
    kf.reset(position=[0.1, 0.2, 0.4])
    kf.P = kf.P + 0.01 * np.ones((15, 15))  # some cross-covariance
    x_p, P = kf.position.copy(), kf.P.copy()
    rel = np.array([[0.0, -0.07, -0.4], [0.0, 0.07, -0.4]])
    # no velocity update: make its noise huge so the update does not move anything measurably
    kf.config.kinematics_velocity_noise = 1e6
    kf._models.clear()
    kf.correct(np.array([False, True]), rel, np.zeros((2, 3)))
    cs = contact_slice(1)
    np.testing.assert_allclose(kf.x[cs], x_p + rel[1], atol=1e-9)
    var = kf.config.kinematics_position_noise**2
    np.testing.assert_allclose(kf.P[cs, cs], P[:3, :3] + var * np.eye(3), atol=1e-9)
    np.testing.assert_allclose(kf.P[cs, :3], P[:3, :3], atol=1e-9)


def test_kf_stance_contact_pins_the_position_and_the_velocity():
    kf = BaseKalmanFilter()
    kf.reset(position=[0.0, 0.0, 0.4], velocity=[0.3, -0.2, 0.1])  # wrong velocity, truth at rest
    rel = np.array([[0.0, -0.07, -0.4], [0.0, 0.07, -0.4]])
    for _ in range(500):
        kf.predict(np.eye(3), np.array([0.0, 0.0, G]), 0.002)
        kf.correct(np.array([True, True]), rel, np.zeros((2, 3)))
    np.testing.assert_allclose(kf.velocity, 0.0, atol=1e-3)
    np.testing.assert_allclose(kf.contact_points - kf.position, rel, atol=1e-4)


def test_kf_shift_contact():
    kf = BaseKalmanFilter()
    before = kf.contact_points[1].copy()
    kf.shift_contact(1, [0.085, 0.0, 0.0])
    np.testing.assert_allclose(kf.contact_points[1] - before, [0.085, 0.0, 0.0])


def test_kf_bad_input():
    with pytest.raises(InputError, match="accel_noise"):
        BaseKalmanFilterConfig(accel_noise=0.0)
    kf = BaseKalmanFilter()
    with pytest.raises(InputError, match="position"):
        kf.reset(position=[0.0, 0.0])
    with pytest.raises(InputError, match="contact_points"):
        kf.reset(contact_points=np.zeros(3))
    with pytest.raises(InputError, match="dt"):
        kf.predict(np.eye(3), np.zeros(3), -1.0)


# ------------------------------------------------------------------------------------------ kinematics
def test_leg_kinematics_matches_the_world_model(bruce):
    """R (omega x r + J qdot) + v_world is the world velocity of a contact point; R r + p its position."""
    rng = np.random.default_rng(3)
    kin = LegKinematics(bruce)
    for _ in range(5):
        q = bruce.stand_configuration()
        q[:3] += rng.normal(0, 0.1, 3)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:] += rng.normal(0, 0.2, bruce.nj)
        v = rng.normal(0, 0.5, bruce.nv)
        bruce.update(q, v)
        R = bruce.R_base
        r, r_dot = kin.compute(q[7:], v[6:], v[3:6])
        np.testing.assert_allclose(r @ R.T + q[:3], bruce.point_pos, atol=1e-12)
        point_vel = np.einsum("pij,j->pi", bruce.point_jac, v)
        np.testing.assert_allclose(r_dot @ R.T + R @ v[:3], point_vel, atol=1e-12)


def test_stance_schedule():
    assert stance_schedule(False, "left").tolist() == [True, True]
    assert stance_schedule(True, "left").tolist() == [False, True]
    assert stance_schedule(True, "right").tolist() == [True, False]
    with pytest.raises(InputError, match="stance_side"):
        stance_schedule(True, "middle")


def test_readings_bad_input():
    with pytest.raises(InputError, match="gyro"):
        ImuReading([0.0, 0.0], [0.0, 0.0, G])
    with pytest.raises(InputError, match="accel"):
        ImuReading([0.0, 0.0, 0.0], [0.0, np.nan, G])
    with pytest.raises(InputError, match="velocity"):
        EncoderReading(np.zeros(10), np.zeros(9))
    with pytest.raises(InputError, match="switches"):
        SensorReading(ImuReading(np.zeros(3), np.zeros(3)), EncoderReading(np.zeros(2), np.zeros(2)), np.zeros((2, 2)))


def test_estimator_bad_input(bruce):
    est = StateEstimator(LegKinematics(bruce))
    est.reset(bruce.stand_configuration())
    imu = ImuReading(np.zeros(3), np.array([0.0, 0.0, G]))
    good = SensorReading(imu, EncoderReading(np.zeros(bruce.nj), np.zeros(bruce.nj)), np.ones(4, bool))
    with pytest.raises(InputError, match="stance"):
        est.update(good)
    with pytest.raises(InputError, match="encoders"):
        bad = SensorReading(imu, EncoderReading(np.zeros(3), np.zeros(3)), np.ones(4, bool))
        est.update(bad, [True, True])
    with pytest.raises(InputError, match="switches"):
        est.update(SensorReading(imu, good.encoders, np.ones(3, bool)), [True, True])
    with pytest.raises(InputError, match="reading"):
        est.update((imu, good.encoders), [True, True])
    with pytest.raises(InputError, match="q"):
        est.reset(np.zeros(5))
    with pytest.raises(InputError, match="use_switches"):
        StateEstimatorConfig(use_switches=False, use_gait=False)
    with pytest.raises(InputError, match="dt"):
        StateEstimatorConfig(dt=0.0)


# ------------------------------------------------------------------------------------------ synthetic trace
class ScriptedKinematics:
    """Stands in for LegKinematics: returns the r, r_dot the test sets (base frame)."""

    def __init__(self):
        self.n_points = 4
        self.nj = 1
        self.foot_point_index = [np.array([0, 1]), np.array([2, 3])]
        self.r = np.zeros((4, 3))
        self.r_dot = np.zeros((4, 3))

    def compute(self, joint_pos, joint_vel, omega):
        return self.r, self.r_dot


def synthetic_walk(duration=8.0, dt=0.002, seed=0, gyro_bias=(0.003, -0.004, 0.002), accel_bias=(0.05, -0.04, 0.08)):
    """Walking-like base motion, alternating stationary feet; yields (t, truth, reading, stance, kin)."""
    rng = np.random.default_rng(seed)
    kin = ScriptedKinematics()
    f, T_step = 2.0, 0.25  # sway frequency [Hz], step duration [s]
    toe, heel = np.array([0.05, 0.0, -0.024]), np.array([-0.035, 0.0, -0.024])

    def base(t):
        w = 2 * math.pi * f
        p = np.array([0.2 * t + 0.01 * math.sin(w * t), 0.03 * math.sin(w * t / 2), 0.42 + 0.005 * math.sin(w * t)])
        v = np.array([0.2 + 0.01 * w * math.cos(w * t), 0.015 * w * math.cos(w * t / 2), 0.005 * w * math.cos(w * t)])
        a = np.array(
            [-0.01 * w * w * math.sin(w * t), -0.0075 * w * w * math.sin(w * t / 2), -0.005 * w * w * math.sin(w * t)]
        )
        yaw, pitch, roll = 0.1 * math.sin(0.5 * t), 0.03 * math.sin(w * t), 0.05 * math.sin(w * t / 2)
        dyaw, dpitch = 0.05 * math.cos(0.5 * t), 0.03 * w * math.cos(w * t)
        droll = 0.025 * w * math.cos(w * t / 2)
        sp, cp, sr, cr = math.sin(pitch), math.cos(pitch), math.sin(roll), math.cos(roll)
        omega = np.array([droll - dyaw * sp, dpitch * cr + dyaw * cp * sr, -dpitch * sr + dyaw * cp * cr])
        return p, v, a, rot_zyx(yaw, pitch, roll), omega

    feet = [None, None]  # world foot-frame origins while in stance
    for k in range(int(duration / dt)):
        t = k * dt
        p, v, a, R, omega = base(t)
        side = int(t // T_step) % 2  # 0: right stance, 1: left stance
        stance = np.array([side == 0, side == 1]) if t >= 0.5 else np.array([True, True])
        for foot in range(2):
            y = -0.07 if foot == 0 else 0.07
            if stance[foot]:
                if feet[foot] is None:
                    feet[foot] = np.array([p[0] + 0.02, p[1] + y, 0.024])
                for j, off in enumerate((toe, heel)):
                    c = feet[foot] + off
                    kin.r[2 * foot + j] = R.T @ (c - p)
                    kin.r_dot[2 * foot + j] = R.T @ (-v)
            else:
                feet[foot] = None
                swing = np.array([0.0, y, -0.35 + 0.03 * math.sin(2 * math.pi * t / T_step)])
                kin.r[2 * foot : 2 * foot + 2] = swing
                kin.r_dot[2 * foot : 2 * foot + 2] = rng.normal(0, 0.5, 3)
        kin.r += rng.normal(0, 1e-3, kin.r.shape)
        kin.r_dot += rng.normal(0, 0.02, kin.r_dot.shape)
        gyro = omega + np.asarray(gyro_bias) + rng.normal(0, 0.005, 3)
        accel = R.T @ (a + [0.0, 0.0, G]) + np.asarray(accel_bias) + rng.normal(0, 0.05, 3)
        switches = np.repeat(stance, 2)
        reading = SensorReading(ImuReading(gyro, accel), EncoderReading(np.zeros(1), np.zeros(1)), switches)
        yield t, (p, v, R), reading, stance, kin


def test_synthetic_trace_converges_from_wrong_initial_state():
    """Start 0.37 m/s and 0.11 rad off with unknown IMU biases: the velocity settles within 2 s and the tilt
    within 4 s (with a gravity-correction time constant of 2 s); the position (observable only relative to the
    contacts) keeps the offset of the first tenth of a second and drifts less than 2 cm in the 6 s after."""
    est = None
    errs, tilts, pos_errs, times = [], [], [], []
    for t, (p, v, R), reading, stance, kin in synthetic_walk():
        if est is None:
            # kp = 0.5 (default 0.2) so that a 0.11 rad initial tilt error settles within the 8 s trace
            # velocity_settle 0: the synthetic feet are stationary from their first tick (the settle window is
            # for MuJoCo's sliding touchdowns; with it, 0.08 s of each step runs on the 0.1 rad-off tilt and
            # the position drifts 2.2 cm instead of 1.x cm)
            cfg = StateEstimatorConfig(gyro_calibration_time=0.0, orientation=OrientationFilterConfig(kp=0.5),
                                       velocity_settle=0.0)  # fmt: skip
            est = StateEstimator(kin, cfg)
            q0 = np.zeros(8)
            q0[:3] = p
            q0[3:7] = matrix_to_quat(R @ rot_zyx(0.0, 0.1, -0.05))
            v0 = np.zeros(7)
            v0[:3] = R.T @ (v + [0.3, -0.2, 0.1])
            est.reset(q0, v0)
            err0 = np.linalg.norm(est.velocity_world - v)
        est.update(reading, stance)
        errs.append(np.linalg.norm(est.velocity_world - v))
        tilts.append(tilt_error(R, est.orientation.R))
        pos_errs.append(est.position - p)
        times.append(t)
    errs, tilts, pos_errs, times = np.array(errs), np.array(tilts), np.array(pos_errs), np.array(times)
    assert err0 > 0.35
    assert tilts[0] > 0.1
    rms = float(np.sqrt(np.mean(errs[times > 2.0] ** 2)))
    LOGGER.info(
        "synthetic: velocity RMS after 2 s %.4f m/s, max tilt error after 4 s %.4f rad, max position error %.4f m",
        rms,
        tilts[times > 4.0].max(),
        np.linalg.norm(pos_errs, axis=1).max(),
    )
    # 0.0211 m/s with accel_noise 0.05 (2026-12-17), 0.0106 m/s with the previous 0.5: this trace's IMU is
    # uncalibrated (no standing window) and 4x noisier than the ISM330DHCX model, and its feet never slip, so the
    # leaner prediction noise costs here what it gains on MuJoCo's sliding feet (docs/estimation.md, "Limits")
    assert rms < 0.03
    assert tilts[times > 4.0].max() < 0.025
    drift = np.linalg.norm(pos_errs[times > 2.0] - pos_errs[np.searchsorted(times, 2.0)], axis=-1)
    assert np.linalg.norm(pos_errs, axis=1).max() < 0.06
    assert drift.max() < 0.02


def test_contact_needs_gait_and_switches(bruce):
    kin = ScriptedKinematics()
    est = StateEstimator(kin, StateEstimatorConfig(contact_debounce=0.0))
    q0 = np.zeros(8)
    q0[6] = 1.0
    est.reset(q0)
    imu = ImuReading(np.zeros(3), np.array([0.0, 0.0, G]))
    enc = EncoderReading(np.zeros(1), np.zeros(1))
    est.update(SensorReading(imu, enc, np.array([True, True, False, False])), [True, True])
    assert est.contact.tolist() == [True, False]  # left scheduled but no switch pressed
    est.update(SensorReading(imu, enc, np.array([True, True, True, True])), [False, True])
    assert est.contact.tolist() == [False, True]  # right pressed but scheduled as swing
    est_sw = StateEstimator(kin, StateEstimatorConfig(use_gait=False, contact_debounce=0.0))
    est_sw.reset(q0)
    est_sw.update(SensorReading(imu, enc, np.array([False, True, False, False])))
    assert est_sw.contact.tolist() == [True, False]


def test_contact_debounce_and_bounce():
    """A foot counts after 10 ms of pressed switches; a bounce (switches off for a tick) starts it again."""
    kin = ScriptedKinematics()
    est = StateEstimator(kin, StateEstimatorConfig(contact_debounce=0.01))
    q0 = np.zeros(8)
    q0[6] = 1.0
    est.reset(q0)
    imu = ImuReading(np.zeros(3), np.array([0.0, 0.0, G]))
    enc = EncoderReading(np.zeros(1), np.zeros(1))
    pressed = SensorReading(imu, enc, np.array([False, True, False, False]))
    released = SensorReading(imu, enc, np.zeros(4, bool))
    seen = [bool(est.update(pressed, [True, False]) and est.contact[0]) for _ in range(6)]
    assert seen == [False, False, False, False, True, True]
    est.update(released, [True, False])
    assert not est.contact[0]
    est.update(pressed, [True, False])
    assert not est.contact[0]


def test_velocity_gate_drops_a_moving_foot():
    """A stance foot whose kinematic velocity disagrees by 1 m/s is not fused; a consistent one is."""
    kf = BaseKalmanFilter(BaseKalmanFilterConfig(velocity_gate=16.3))
    kf.reset(position=[0.0, 0.0, 0.4])
    rel = np.array([[0.0, -0.07, -0.4], [0.0, 0.07, -0.4]])
    for _ in range(100):
        kf.predict(np.eye(3), np.array([0.0, 0.0, G]), 0.002)
        kf.correct(np.array([True, True]), rel, np.zeros((2, 3)))
    kf.predict(np.eye(3), np.array([0.0, 0.0, G]), 0.002)
    kf.correct(np.array([True, True]), rel, np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]))
    assert kf.velocity_rejected == (False, True)
    np.testing.assert_allclose(kf.velocity, 0.0, atol=1e-3)
    ungated = BaseKalmanFilter(BaseKalmanFilterConfig(velocity_gate=None))
    ungated.x, ungated.P, ungated.in_contact = kf.x.copy(), kf.P.copy(), kf.in_contact.copy()
    ungated.correct(np.array([True, True]), rel, np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]))
    # one tick of a 1 m/s innovation: 0.020 m/s with accel_noise 0.05 (0.1-0.2 m/s with the previous 0.5)
    assert ungated.velocity[0] > 0.01


def test_changed_pressed_points_shift_the_contact_state():
    """Heel lifts during stance: the measured point moves to the toe, the filter's contact point with it."""
    kin = ScriptedKinematics()
    kin.r[:] = [[0.05, -0.07, -0.42], [-0.035, -0.07, -0.42], [0.05, 0.07, -0.42], [-0.035, 0.07, -0.42]]
    est = StateEstimator(kin, StateEstimatorConfig(gyro_calibration_time=0.0, contact_debounce=0.0))
    q0 = np.zeros(8)
    q0[2], q0[6] = 0.42, 1.0
    est.reset(q0)
    imu = ImuReading(np.zeros(3), np.array([0.0, 0.0, G]))
    enc = EncoderReading(np.zeros(1), np.zeros(1))
    for _ in range(50):
        est.update(SensorReading(imu, enc, np.array([True, True, False, False])), [True, False])
    c_mid = est.kf.contact_points[0].copy()
    est.update(SensorReading(imu, enc, np.array([True, False, False, False])), [True, False])
    np.testing.assert_allclose(est.kf.contact_points[0] - c_mid, [0.0425, 0.0, 0.0], atol=1e-4)
    np.testing.assert_allclose(est.position, [0.0, 0.0, 0.42], atol=1e-4)


def test_velocity_settle_drops_the_landing_foot_velocity():
    """A new contact's position row is fused at once, its velocity only after velocity_settle (both paths)."""
    kin = ScriptedKinematics()
    kin.r[:] = [[0.05, -0.07, -0.42], [-0.035, -0.07, -0.42], [0.05, 0.07, -0.42], [-0.035, 0.07, -0.42]]
    cfg = StateEstimatorConfig(gyro_calibration_time=0.0, contact_debounce=0.01, velocity_settle=0.03)
    est = StateEstimator(kin, cfg)
    q0 = np.zeros(8)
    q0[2], q0[6] = 0.42, 1.0
    est.reset(q0)
    imu = ImuReading(np.zeros(3), np.array([0.0, 0.0, G]))
    enc = EncoderReading(np.zeros(1), np.zeros(1))
    reading = SensorReading(imu, enc, np.array([True, True, False, False]))
    rejected = []
    for _ in range(25):
        est.update(reading, [True, False])
        rejected.append(bool(est.contact[0] and est.kf.velocity_rejected[0]))
    # contact from the 5th tick (10 ms), velocity from the 20th (10 + 30 ms)
    assert [bool(x) for x in rejected] == [False] * 4 + [True] * 15 + [False] * 6


@pytest.mark.parametrize("jit", [False, True])
def test_a_foot_on_one_switch_gives_no_velocity_row(bruce, jit):
    """``velocity_min_switches`` (2): a stance foot on its heel (or toe) switch alone is a position contact only.

    Issue 14 (2026-12-17): after the swing push the stance feet of the walker rock on one edge, and the pressed
    point of a foot on one switch slides at a median 63 mm/s (p90 259 mm/s; 11 mm/s before the push), under the
    chi-square gate; fused, it pulled the base velocity by 0.1-0.2 m/s (docs/estimation.md, "The estimator under
    the swing push"). Here the right leg's knee turns at 0.5 rad/s (the foot moves relative to the base), the IMU
    says the base is still: with one pressed switch the velocity row is dropped and the estimate stays still;
    with ``velocity_min_switches=1`` (before the fix) it follows the leg.
    """
    if jit:
        pytest.importorskip("numba")
    q0 = bruce.stand_configuration()
    R0 = quat_xyzw_to_matrix(q0[3:7])
    qd = np.zeros(bruce.nj)
    qd[bruce.joint_names.index("knee_pitch_r")] = 0.5
    heel_only = np.array([False, True, False, False])
    reading = SensorReading(ImuReading(np.zeros(3), R0.T @ np.array([0.0, 0.0, G])), EncoderReading(q0[7:], qd),
                            heel_only)  # fmt: skip
    speeds = {}
    for vmin in (None, 1):  # the default, and the rule off
        extra = {} if vmin is None else {"velocity_min_switches": vmin}
        cfg = StateEstimatorConfig(gyro_calibration_time=0.0, velocity_settle=0.0, **extra)
        est = StateEstimator(LegKinematics(bruce), cfg, jit=jit)
        est.reset(q0, gyro_bias=np.zeros(3))
        for _ in range(100):
            est.update(reading, [True, False])
        assert est.contact.tolist() == [True, False]
        speeds[vmin] = float(np.linalg.norm(est.velocity_world))
        assert est.kf.velocity_rejected[0] == (vmin is None)
    assert speeds[None] < 1e-3
    assert speeds[1] > 0.02


def test_a_short_slide_of_the_stance_foot_moves_the_velocity_little():
    """The prediction noise ``accel_noise`` (0.05 m/s^2 sqrt(s)) lets the IMU carry the velocity through a slip.

    A stance foot on both switches slides at 0.2 m/s for 30 ms (under the chi-square gate: d^2 about 6), the IMU
    says the base is still. Measured 2026-12-17: the velocity estimate moves by at most 0.084 m/s with the default,
    0.199 m/s with the previous ``accel_noise=0.5`` (which follows the leg within 10 ms). The IMU's real
    prediction error on BRUCE is about 1 mm/s over 0.1 s (docs/estimation.md, "The estimator under the swing
    push"); 0.5 m/s^2 sqrt(s) claimed 0.16 m/s.
    """
    peaks = {}
    for accel_noise in (None, 0.5):
        kin = ScriptedKinematics()
        r0 = np.array([[0.05, -0.07, -0.42], [-0.035, -0.07, -0.42], [0.05, 0.07, -0.42], [-0.035, 0.07, -0.42]])
        kin.r[:] = r0
        kf = BaseKalmanFilterConfig() if accel_noise is None else BaseKalmanFilterConfig(accel_noise=accel_noise)
        est = StateEstimator(kin, StateEstimatorConfig(gyro_calibration_time=0.0, kf=kf))
        q0 = np.zeros(8)
        q0[2], q0[6] = 0.42, 1.0
        est.reset(q0)
        imu = ImuReading(np.zeros(3), np.array([0.0, 0.0, G]))
        reading = SensorReading(imu, EncoderReading(np.zeros(1), np.zeros(1)), np.array([True, True, False, False]))
        for _ in range(150):  # past the debounce and the touchdown settling
            est.update(reading, [True, False])
        peak = 0.0
        for k in range(15):
            kin.r[:2, 0] = r0[:2, 0] + 0.2 * 0.002 * (k + 1)
            kin.r_dot[:2, 0] = 0.2
            est.update(reading, [True, False])
            assert not est.kf.velocity_rejected[0]
            peak = max(peak, abs(float(est.velocity_world[0])))
        peaks[accel_noise] = peak
    assert peaks[None] < 0.12
    assert peaks[0.5] > 0.15


def test_hold_contact_keeps_the_previous_stance_foot_while_pressed():
    """hold_contact: the old stance foot stays a contact after the gait switch, until its switches release."""
    kin = ScriptedKinematics()
    est = StateEstimator(kin, StateEstimatorConfig(gyro_calibration_time=0.0, contact_debounce=0.0,
                                                   hold_contact=True))  # fmt: skip
    assert not est._jit  # the option is on the NumPy path only
    q0 = np.zeros(8)
    q0[2], q0[6] = 0.42, 1.0
    est.reset(q0)
    imu = ImuReading(np.zeros(3), np.array([0.0, 0.0, G]))
    enc = EncoderReading(np.zeros(1), np.zeros(1))
    both = SensorReading(imu, enc, np.array([True, True, True, True]))
    est.update(both, [True, False])
    assert est.contact.tolist() == [True, False]
    est.update(both, [False, True])  # touchdown of the left foot: the right one is still pressed
    assert est.contact.tolist() == [True, True]
    est.update(SensorReading(imu, enc, np.array([False, False, True, True])), [False, True])  # right lifts
    assert est.contact.tolist() == [False, True]
    est.update(both, [False, True])  # pressed again while scheduled as swing: no contact
    assert est.contact.tolist() == [False, True]
    plain = StateEstimator(kin, StateEstimatorConfig(gyro_calibration_time=0.0, contact_debounce=0.0))
    plain.reset(q0)
    plain.update(both, [True, False])
    plain.update(both, [False, True])
    assert plain.contact.tolist() == [False, True]


def test_settle_vertical_keeps_the_vertical_velocity_row():
    """settle_vertical: during velocity_settle only the vertical velocity row of the landing foot is fused."""
    kin = ScriptedKinematics()
    kin.r[:] = [[0.05, -0.07, -0.42], [-0.035, -0.07, -0.42], [0.05, 0.07, -0.42], [-0.035, 0.07, -0.42]]
    kin.r_dot[:2] = [0.0, 0.2, 0.3]  # the right foot slides sideways and sinks (relative to the base)
    cfg = StateEstimatorConfig(gyro_calibration_time=0.0, contact_debounce=0.0, velocity_settle=0.05,
                               settle_vertical=True)  # fmt: skip
    est = StateEstimator(kin, cfg)
    q0 = np.zeros(8)
    q0[2], q0[6] = 0.42, 1.0
    est.reset(q0)
    imu = ImuReading(np.zeros(3), np.array([0.0, 0.0, G]))
    reading = SensorReading(imu, EncoderReading(np.zeros(1), np.zeros(1)), np.array([True, True, False, False]))
    for _ in range(10):
        est.update(reading, [True, False])
    v = est.velocity_world
    assert abs(v[1]) < 1e-9  # the lateral slide is not fused
    assert v[2] < -0.05  # the vertical row is: z_v = -R r_dot pulls v_z towards -0.3
    assert est.kf.velocity_rejected[0]


@pytest.mark.parametrize("jit", [False, True])
def test_calibration_tilt_lock_acts(bruce, jit):
    """The still window locks the tilt to the legs' ground plane (bug of 2026-12-13: the lock never acted).

    The robot stands level, the estimator starts 0.02 rad off in pitch: after the 0.4 s window at 10 rad/s the
    error is below 1 mrad (exp(-4) * 0.02 = 0.37 mrad); with the lock off (gain 0) it stays at 0.02 rad.
    """
    if jit:
        pytest.importorskip("numba")
    q0 = bruce.stand_configuration()
    level = q0.copy()
    R_level = quat_xyzw_to_matrix(level[3:7])
    tilted = q0.copy()
    tilted[3:7] = pin.Quaternion(R_level @ rot_zyx(0.0, 0.02, 0.0)).coeffs()  # (x, y, z, w)
    accel = R_level.T @ np.array([0.0, 0.0, G])
    reading = SensorReading(ImuReading(np.zeros(3), accel), EncoderReading(q0[7:], np.zeros(bruce.nj)),
                            np.ones(bruce.n_points, dtype=bool))  # fmt: skip
    errors = {}
    for kp in (10.0, 0.0):
        est = StateEstimator(LegKinematics(bruce), StateEstimatorConfig(calibration_kp=kp), jit=jit)
        est.reset(tilted, gyro_bias=np.zeros(3))
        corrected = 0
        for _ in range(200):
            est.update(reading, [True, True])
            corrected += bool(est.orientation.corrected)
        errors[kp] = rotation_angle(est.orientation.R, R_level)
        if kp > 0:
            assert corrected == 200
    assert errors[10.0] < 1e-3
    assert abs(errors[0.0] - 0.02) < 1e-3


def test_given_gyro_bias_is_kept_and_the_accelerometer_calibrated(bruce):
    """reset(gyro_bias=b) (a fixture calibration): the window keeps b and still sets the accelerometer bias."""
    q0 = bruce.stand_configuration()
    R0 = quat_xyzw_to_matrix(q0[3:7])
    b_a = np.array([0.05, -0.04, 0.08])
    b_g = np.array([0.008, -0.01, 0.006])
    imu = ImuReading(b_g, R0.T @ np.array([0.0, 0.0, G]) + b_a)
    reading = SensorReading(imu, EncoderReading(q0[7:], np.zeros(bruce.nj)), np.ones(bruce.n_points, dtype=bool))
    est = StateEstimator(LegKinematics(bruce))
    est.reset(q0, gyro_bias=b_g)
    for _ in range(250):
        est.update(reading, [True, True])
    np.testing.assert_allclose(est.orientation.gyro_bias, b_g, atol=1e-4)  # k_I may move it a little
    np.testing.assert_allclose(est.kf.accel_bias, b_a, atol=5e-3)


def test_update_time_is_inside_the_control_budget(bruce):
    """Median update time well under the 2 ms control period (measured on a quiet machine: see the docs)."""
    est = StateEstimator(LegKinematics(bruce))
    q0 = bruce.stand_configuration()
    est.reset(q0)
    rng = np.random.default_rng(0)
    times = []
    for k in range(600):
        imu = ImuReading(rng.normal(0, 0.01, 3), np.array([0.0, 0.0, G]) + rng.normal(0, 0.05, 3))
        reading = SensorReading(imu, EncoderReading(q0[7:], np.zeros(bruce.nj)), np.ones(4, bool))
        t0 = time.perf_counter()
        est.update(reading, stance_schedule(k > 100, "right" if (k // 120) % 2 else "left"))
        times.append(time.perf_counter() - t0)
    median = float(np.median(times[100:]))
    LOGGER.info("estimator update: median %.1f us", 1e6 * median)
    assert median < 1e-3


# ------------------------------------------------------------------------------------------ MuJoCo
def simulate(
    duration,
    mode="standard",
    feed="truth",
    noise=None,
    est_config=None,
    push=None,
    command=0.2,
    walk_start=0.5,
    command_ramp=1.0,
):
    """Closed loop mirroring :func:`momentum_wbc.sim.scenarios.run_scenario`, with the estimator in it (fixture
    gyro calibration and 1 kHz IMU samples as there; no actuation delay and truth switches for the controller).

    The estimator always runs on the simulated sensors; ``feed`` says what the controller gets: ``"truth"``
    (the estimator only observes: open loop) or ``"kf"`` (the estimate: closed loop). Metrics come from
    simulator truth (a second model updated at the true state).

    Args:
        push: None or ``(force, start, duration)``: a world force on the right foot from the start of its
            first swing after ``start``, released after ``duration`` or at its touchdown (as ``swing-push``).

    Returns:
        dict of logs (``t``, ``v_true``, ``v_est`` world base velocities, ``update_s``, ``tick_s``) and
        metrics (``fell``, ``fall_time``, ``distance``, ``mean_speed``).
    """
    pytest.importorskip("mujoco")
    from momentum_wbc.controller import BipedController, ControllerConfig
    from momentum_wbc.sim.plant import MujocoPlant
    from momentum_wbc.sim.sensors import MujocoSensors

    robot = load_robot("bruce")
    truth = load_robot("bruce")
    plant = MujocoPlant(robot)
    ccfg = ControllerConfig()
    ctl = BipedController(robot, mode=mode, config=ccfg)
    q0 = robot.stand_configuration()
    plant.reset(q0)
    sensors = MujocoSensors(plant, noise)
    est = StateEstimator(LegKinematics(robot), est_config or StateEstimatorConfig(dt=ccfg.dt))
    # as run_scenario: the gyro bias from 1 s of the robot held still (fixture), the IMU sampled every physics step
    for _ in range(1000):
        sensors.sample()
    est.reset(q0, gyro_bias=sensors.read().imu.gyro)
    n_sub = int(round(ccfg.dt / plant.model.opt.timestep))
    center = np.mean([cp.offset for cp in robot.config.contact_points if cp.foot == "right"], axis=0)
    push_state = "off" if push is not None else "done"
    push_t0 = 0.0
    n = int(round(duration / ccfg.dt))
    log = {key: [] for key in ("t", "v_true", "v_est", "update_s", "tick_s", "tilt_err")}
    fell, fall_time, x_start = False, None, None
    for _ in range(n):
        t = plant.time
        q_true, v_true = plant.state()
        reading = sensors.read()
        q_est, v_est = est.update(reading, stance_schedule(ctl.gait.walking, ctl.gait.stance_side))
        if t >= walk_start and not ctl.gait.walking:
            ctl.start_walking(t)
        ramp = 0.0 if t < walk_start else min(1.0, (t - walk_start) / command_ramp)
        cmd = (ramp * command, 0.0, 0.0)
        if (
            push_state == "off"
            and t >= push[1]
            and ctl.gait.walking
            and ctl.gait.stance_side == "left"
            and (t - ctl.gait.step_start < 1.5 * ccfg.dt)
        ):
            plant.set_push(plant.foot_body_ids[0], np.asarray(push[0], dtype=float), point_local=center)
            push_state, push_t0 = "on", t
        elif push_state == "on" and (t - push_t0 >= push[2] or ctl.gait.stance_side == "right"):
            plant.clear_push()
            push_state = "done"
        tw = time.perf_counter()
        q_c, v_c = (q_true, v_true) if feed == "truth" else (q_est, v_est)
        tau, *_ = ctl.step(t, q_c, v_c, plant.contacts(), cmd)
        log["tick_s"].append(time.perf_counter() - tw)
        for _ in range(n_sub):
            plant.step(tau, 1)
            sensors.sample()

        truth.update(q_true, v_true)
        R = truth.R_base
        log["t"].append(t)
        log["v_true"].append(R @ v_true[:3])
        log["v_est"].append(est.velocity_world)
        log["update_s"].append(est.last_update_s)
        log["tilt_err"].append(tilt_error(R, est.orientation.R))
        if x_start is None and t >= walk_start:
            x_start = truth.com.copy()
        if truth.com[2] - truth.point_pos[:, 2].min() < 0.22 or math.acos(min(1.0, R[2, 2])) > 1.0:
            fell, fall_time = True, t
            break
    out = {key: np.array(val) for key, val in log.items()}
    walked = max(1e-9, out["t"][-1] - walk_start)
    disp = truth.com - (x_start if x_start is not None else truth.com)
    out.update(
        fell=fell, fall_time=fall_time, distance=float(np.linalg.norm(disp[:2])), mean_speed=float(disp[0] / walked)
    )
    return out


def velocity_rms(out, t_from=0.0):
    m = out["t"] >= t_from
    err = out["v_est"][m] - out["v_true"][m]
    return float(np.sqrt(np.mean(np.sum(err**2, axis=1)))), np.sqrt(np.mean(err**2, axis=0))


def test_sensors_read_the_plant(bruce):
    pytest.importorskip("mujoco")
    import mujoco

    from momentum_wbc.sim.plant import MujocoPlant
    from momentum_wbc.sim.sensors import MujocoSensors, SensorNoiseConfig

    plant = MujocoPlant(bruce)
    q0 = bruce.stand_configuration()
    q0[7:] += 0.05
    v0 = np.zeros(bruce.nv)
    v0[6:] = np.linspace(-0.5, 0.5, bruce.nj)
    v0[3:6] = [0.1, -0.2, 0.3]
    plant.reset(q0, v0)  # mj_forward: sensordata at this state
    ideal = MujocoSensors(plant, SensorNoiseConfig.ideal()).read()
    np.testing.assert_allclose(ideal.encoders.position, q0[7:], atol=1e-12)
    np.testing.assert_allclose(ideal.encoders.velocity, v0[6:], atol=1e-12)
    np.testing.assert_allclose(ideal.imu.gyro, v0[3:6], atol=1e-12)
    assert ideal.switches.shape == (bruce.n_points,)
    noisy_a = MujocoSensors(plant, SensorNoiseConfig(seed=4))
    noisy_b = MujocoSensors(plant, SensorNoiseConfig(seed=4))
    ra, rb = noisy_a.read(), noisy_b.read()
    np.testing.assert_array_equal(ra.imu.accel, rb.imu.accel)
    cfg = SensorNoiseConfig(gyro_noise=0.0, gyro_bias=(0.01, 0.02, 0.03))
    np.testing.assert_allclose(MujocoSensors(plant, cfg).read().imu.gyro - ideal.imu.gyro, [0.01, 0.02, 0.03])
    # the accelerometer reads the specific force R^T (a - g) of the base origin (a: the free joint's qacc)
    mujoco.mj_forward(plant.model, plant.data)
    R = plant.data.xmat[plant.base_body_id].reshape(3, 3)
    specific = R.T @ (plant.data.qacc[:3] - plant.model.opt.gravity)
    np.testing.assert_allclose(MujocoSensors(plant, SensorNoiseConfig.ideal()).read().imu.accel, specific, atol=1e-6)
    with pytest.raises(InputError, match="accel_noise"):
        SensorNoiseConfig(accel_noise=-1.0)
    with pytest.raises(InputError, match="gyro_bias"):
        SensorNoiseConfig(gyro_bias=(0.0, 0.0))
    with pytest.raises(InputError, match="no sensor"):
        MujocoSensors(plant, SensorNoiseConfig(gyro_name="nope"))


def test_sensor_model_averages_quantizes_delays_and_bounces(bruce):
    """The 1 kHz IMU samples are averaged per read; encoders are quantized; switches are delayed, then bounce."""
    pytest.importorskip("mujoco")
    import mujoco

    from momentum_wbc.sim.plant import MujocoPlant
    from momentum_wbc.sim.sensors import ISM330DHCX_GYRO_NOISE_DENSITY, MujocoSensors, SensorNoiseConfig

    # the datasheet figure per sample: 5 mdps/sqrt(Hz) over half the 1 kHz sample rate
    assert SensorNoiseConfig().gyro_noise == pytest.approx(ISM330DHCX_GYRO_NOISE_DENSITY * math.sqrt(500.0))
    plant = MujocoPlant(bruce)
    plant.reset(bruce.stand_configuration())
    # averaging: two samples with noise, the read is their mean (same generator, same draws)
    cfg = SensorNoiseConfig.ideal(gyro_noise=0.01, seed=3)
    a, b = MujocoSensors(plant, cfg), MujocoSensors(plant, cfg)
    a.sample()
    a.sample()
    r1, r2 = b.read(), b.read()
    np.testing.assert_allclose(a.read().imu.gyro, 0.5 * (r1.imu.gyro + r2.imu.gyro), atol=1e-12)
    # quantization of the joint angle
    res = 2 * math.pi / (2**14 * 9)
    qj = MujocoSensors(plant, SensorNoiseConfig.ideal(encoder_resolution=res)).read().encoders.position
    np.testing.assert_allclose(qj / res, np.round(qj / res), atol=1e-9)
    assert np.abs(qj - bruce.stand_configuration()[7:]).max() <= res / 2 + 1e-12
    # switch delay: a change of the true state shows switch_delay later; bounce: random for switch_bounce
    sens = MujocoSensors(plant, SensorNoiseConfig.ideal(switch_delay=0.004, switch_bounce=0.0))
    before = sens.read().switches.copy()
    assert before.any()  # standing: the heels at least are pressed
    plant.data.qpos[2] += 0.05  # lift the robot: the true switches open
    mujoco.mj_forward(plant.model, plant.data)
    seen = []
    for _ in range(4):
        seen.append(bool(sens.read().switches.any()))
        plant.data.time += 0.002
    assert seen == [True, True, False, False]
    bouncy = MujocoSensors(plant, SensorNoiseConfig.ideal(switch_delay=0.0, switch_bounce=0.01, seed=1))
    bouncy.read()  # lifted: all open
    plant.data.qpos[2] -= 0.05
    mujoco.mj_forward(plant.model, plant.data)
    states = []
    for _ in range(8):
        states.append(bouncy.read().switches.copy())
        plant.data.time += 0.002
    states = np.array(states)
    true_state = plant.contacts()
    assert (states[-2:] == true_state).all()  # settled after the bounce time
    assert (states[:5] != true_state).any()  # random while bouncing (seeded)
    # the default: 3 ms of bounce sampled at 1 kHz, then the 3 ms debounce filter: one clean change, late
    for seed in range(4):
        clean = MujocoSensors(plant, SensorNoiseConfig.ideal(switch_bounce=0.003, switch_debounce=0.003, seed=seed))
        clean.read()
        plant.data.qpos[2] += 0.05
        mujoco.mj_forward(plant.model, plant.data)
        seq = []
        for _ in range(12):  # 12 ms at 1 kHz
            clean.sample()
            seq.append(bool(clean.read().switches.any()))
            plant.data.time += 0.001
        changes = int(np.count_nonzero(np.diff(np.array(seq, dtype=int))))
        assert changes == 1 and seq[-1] is False, (seed, seq)
        assert seq[:3] == [True] * 3, (seed, seq)  # not before the debounce time
        plant.data.qpos[2] -= 0.05
        mujoco.mj_forward(plant.model, plant.data)


def test_mujoco_open_loop_velocity_rms():
    """10 s of walking at 0.2 m/s, controller on truth, estimator on noisy biased sensors: RMS < 0.05 m/s."""
    out = simulate(10.0, feed="truth")
    assert not out["fell"]
    rms, per_axis = velocity_rms(out)
    med = 1e6 * float(np.median(out["update_s"]))
    LOGGER.info(
        "open loop: velocity RMS %.4f m/s (x, y, z: %s), max tilt error %.4f rad, "
        "update median %.0f us (controller tick median %.0f us)",
        rms,
        np.round(per_axis, 4),
        out["tilt_err"].max(),
        med,
        1e6 * float(np.median(out["tick_s"])),
    )
    assert rms < 0.05
    assert out["tilt_err"].max() < 0.05


def test_mujoco_closed_loop_walks_short():
    """The controller fed the estimate walks (CI length: 4 s, 3.5 s of it stepping)."""
    out = simulate(4.0, feed="kf")
    assert not out["fell"]
    rms, _ = velocity_rms(out)
    LOGGER.info("closed loop (4 s): velocity RMS %.4f m/s, mean speed %.3f m/s", rms, out["mean_speed"])
    assert rms < 0.05
    assert out["mean_speed"] > 0.05


@pytest.mark.slow
def test_mujoco_closed_loop_walks_10s():
    out = simulate(10.0, feed="kf")
    assert not out["fell"]
    rms, per_axis = velocity_rms(out)
    LOGGER.info(
        "closed loop (10 s): velocity RMS %.4f m/s (%s), mean speed %.3f m/s",
        rms,
        np.round(per_axis, 4),
        out["mean_speed"],
    )
    assert rms < 0.05
    assert 0.1 < out["mean_speed"] < 0.3


#: sensor-noise seeds of the seed-dependent estimator tests (issue 14: a test that depends on a seed runs several)
NOISE_SEEDS = (0, 1, 2, 3)


def _estimate_errors(log, t0=1.0, t1=3.0):
    """Base velocity RMS (3-D norm) [m/s] and roll/pitch RMS [rad] of the estimate over ``t0 <= t < t1``."""
    w = (log["t"] >= t0) & (log["t"] < t1)
    vel = float(np.sqrt(np.mean(np.sum(log["base_vel_err"][w] ** 2, axis=1))))
    tilt = float(np.sqrt(np.mean((log["est_rpy"][w, :2] - log["base_rpy"][w, :2]) ** 2)))
    return vel, tilt


@pytest.mark.slow
def test_swing_push_with_the_estimator_over_noise_seeds():
    """Swing-push (5 N forward on the right swing foot) with the estimator in the loop, noise seeds 0-3.

    Measured 2026-12-17 on the estimator with ``velocity_min_switches=2``, ``accel_noise=0.05`` and
    ``calibration_accel_noise=0.5`` (docs/estimation.md, "The estimator under the swing push"). Asserted:

    * the proposed controller walks the 8 s in every seed. The margin is thin in seed 2, which falls at 5.5 N and
      6 N (seeds 0, 1 and 3 walk 6 N; on truth 7 N walks, 8 N falls); before the fix seeds 1-3 fell at 5 N;
    * before the push (1-3 s) the base velocity RMS error is below 0.012 m/s (measured 0.0066-0.0070 m/s; 0.0152-
      0.0156 m/s in seeds 0-2 with the estimator before the fix) and the roll/pitch RMS error below 3 mrad
      (0.7-1.6 mrad);
    * from the push to the end (t >= 3 s) the velocity RMS error is below 0.03 m/s (0.009-0.014 m/s; before the
      fix the runs of seeds 1-3 fell with 0.05-0.11 m/s).

    Not asserted: the baselines' outcomes.
    """
    from momentum_wbc.sim.scenarios import run_scenario, scenario_defaults
    from momentum_wbc.sim.sensors import SensorNoiseConfig

    for seed in NOISE_SEEDS:
        res = run_scenario(scenario_defaults("swing-push", controller="proposed", estimator="kf",
                                             sensor_noise=SensorNoiseConfig(seed=seed)))  # fmt: skip
        vel, tilt = _estimate_errors(res.log)
        vel_after, _ = _estimate_errors(res.log, 3.0, float("inf"))
        LOGGER.info("swing-push kf seed %d: fell=%s at %s, velocity RMS %.4f m/s, tilt RMS %.2f mrad (1-3 s), "
                    "velocity RMS %.4f m/s (3 s to the end)", seed, res.summary["fell"], res.summary["fall_time_s"],
                    vel, 1e3 * tilt, vel_after)  # fmt: skip
        assert not res.summary["fell"], seed
        assert vel < 0.012, seed
        assert tilt < 3e-3, seed
        assert vel_after < 0.03, seed


@pytest.mark.slow
def test_the_state_prediction_carries_the_10N_backward_push_on_the_sensors():
    """Issue 14's torso-back cell (10 N backward for 0.7 s at 3.0 s, proposed, the kf loop with its one tick of
    actuation delay): with the controller told the delay (``controller_knows_delay``, the state predicted over
    the tick) every seed asked walks; without, some seed falls (the counterfactual).

    Measured (docs/estimation.md, last section), noise seeds 0-23: at the ninth session's defaults with
    prediction 24 of 24, without 15 of 24 (seeds 0, 2 and 3 fell without). With the hip yaws held within +-0.8
    rad (thirteenth session) with prediction 23 of 24, without 19 of 24: seeds 0-3 now walk either way, seeds 6
    and 10 fall without (4.44, 4.96 s). The seeds are 0, 1 (both walk either way) and 6, 10: chosen from that
    measurement, seed-dependent by nature.

    The cell is run at that measurement's configuration, the knees' joint-limit task a cost
    (``wbc.joint_limit_bounds = ()``). At the sixteenth session's default (the knees bounded, docs/walking_diagnosis.md
    section 26) the same 24 seeds read 23 with prediction (seed 0 falls at 5.18 s) against 23 without (seed 2 at
    4.80 s): the knees' bound took the falls this cell showed, and the cell no longer measures the prediction
    (docs/estimation.md). The gait's touchdown on the encoders (``touchdown_height``, eighteenth session) is a later
    default the measurement predates too, so the cell keeps ``touchdown_height=None``.
    """
    import dataclasses

    from momentum_wbc.controller import ControllerConfig
    from momentum_wbc.sim.scenarios import run_scenario, scenario_defaults, with_push
    from momentum_wbc.sim.sensors import SensorNoiseConfig

    base = ControllerConfig()
    measured = dataclasses.replace(
        base, wbc=dataclasses.replace(base.wbc, joint_limit_bounds=()), touchdown_height=None
    )

    def walks(seed: int, knows: bool) -> bool:
        cfg = scenario_defaults("walk", controller="proposed", duration=8.0, estimator="kf",
                                sensor_noise=SensorNoiseConfig(seed=seed), controller_knows_delay=knows,
                                controller_config=measured)  # fmt: skip
        cfg = with_push(cfg, force=(-10.0, 0.0, 0.0), body="torso", start=3.0, duration=0.7)
        return not run_scenario(cfg).summary["fell"]

    seeds = (0, 1, 6, 10)
    with_prediction = [walks(s, True) for s in seeds]
    without = [walks(s, False) for s in seeds]
    LOGGER.info("torso-back on kf, seeds %s: with prediction %s, without %s", seeds, with_prediction, without)
    assert all(with_prediction)
    assert not all(without)


@pytest.mark.slow
def test_touchdown_height_walks_the_forward_pushes_the_late_switches_felled():
    """10 N forward on the torso for 0.7 s while walking 0.2 m/s, proposed, on the sensors (noise seed 0): at
    the onsets 3.10, 3.12 and 3.16 s the debounced switches, which report a touch 3-6 ms late, felled the walker
    when they alone ended its steps (``touchdown_height=None``); with the encoders' touchdown (the default) it
    walks (docs/walking_diagnosis.md, section 28: over 24 onsets 17 -> 23 of 24 at this seed).
    """
    import dataclasses

    from momentum_wbc.controller import ControllerConfig
    from momentum_wbc.sim.scenarios import PushConfig, ScenarioConfig, run_scenario

    def walks(onset: float, height) -> bool:
        push = PushConfig(force=(10.0, 0.0, 0.0), body="torso", start=onset, duration=0.7)
        ctl = dataclasses.replace(ControllerConfig(), touchdown_height=height)
        cfg = ScenarioConfig(scenario="walk", controller="proposed", duration=6.0, command=(0.2, 0.0, 0.0),
                             command_ramp=1.0, push=push, seed=0, estimator="kf", controller_config=ctl)  # fmt: skip
        return not run_scenario(cfg).summary["fell"]

    onsets = (3.10, 3.12, 3.16)
    with_encoders = [walks(o, ControllerConfig().touchdown_height) for o in onsets]
    switches_only = [walks(o, None) for o in onsets]
    LOGGER.info("torso forward on kf, onsets %s: encoders %s, switches only %s", onsets, with_encoders, switches_only)
    assert ControllerConfig().touchdown_height is not None
    assert all(with_encoders)
    assert not any(switches_only)
