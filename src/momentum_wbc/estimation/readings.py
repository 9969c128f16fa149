"""Sensor readings the estimator consumes: IMU, joint encoders and foot switches (plain arrays, any source).

Frames: the IMU frame is the base frame (BRUCE's ``imu`` site sits at the base origin with the base axes);
joint arrays are in the robot model's joint order (:attr:`PinocchioRobot.joint_names`); foot switches follow
the model's contact-point order (``robot.point_names``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import as_vector
from ..exceptions import InputError


@dataclass(frozen=True)
class ImuReading:
    """One IMU sample, base frame.

    Attributes:
        gyro: angular velocity of the base in the base frame [rad/s] (3).
        accel: specific force ``R^T (a - g)`` of the base origin in the base frame [m/s^2] (3); at rest it
            reads ``(0, 0, +9.81)`` with the base level.
    """

    gyro: np.ndarray
    accel: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "gyro", as_vector(self.gyro, "gyro", 3))
        object.__setattr__(self, "accel", as_vector(self.accel, "accel", 3))


@dataclass(frozen=True)
class EncoderReading:
    """Joint encoders, model joint order.

    Attributes:
        position: joint angles [rad] (nj).
        velocity: joint rates [rad/s] (nj).
    """

    position: np.ndarray
    velocity: np.ndarray

    def __post_init__(self):
        pos = as_vector(self.position, "position")
        vel = as_vector(self.velocity, "velocity")
        if vel.shape != pos.shape:
            raise InputError(f"velocity has shape {vel.shape} but position has {pos.shape}")
        object.__setattr__(self, "position", pos)
        object.__setattr__(self, "velocity", vel)


@dataclass(frozen=True)
class SensorReading:
    """Everything one control tick reads.

    Attributes:
        imu: the IMU sample.
        encoders: the joint encoders.
        switches: foot switch per contact point, True when pressed (n_points).
    """

    imu: ImuReading
    encoders: EncoderReading
    switches: np.ndarray

    def __post_init__(self):
        sw = np.asarray(self.switches)
        if sw.ndim != 1:
            raise InputError(f"switches has shape {sw.shape} but should be (n_points,)")
        object.__setattr__(self, "switches", sw.astype(bool))
