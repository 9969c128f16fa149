"""State estimation from IMU, joint encoders and foot switches (no simulator dependency).

The design of BRUCE's official estimator: gyro-integrated orientation with a slow gravity correction, and a
15-state linear Kalman filter (base position, velocity, accelerometer bias, two foot contact points) corrected
by stance-leg kinematics. See docs/estimation.md.
"""

from .base_kf import BaseKalmanFilter, BaseKalmanFilterConfig
from .leg_kinematics import LegKinematics
from .orientation import OrientationFilter, OrientationFilterConfig
from .readings import EncoderReading, ImuReading, SensorReading
from .state_estimator import StateEstimator, StateEstimatorConfig, rotation_angle, stance_schedule

__all__ = [
    "BaseKalmanFilter",
    "BaseKalmanFilterConfig",
    "EncoderReading",
    "ImuReading",
    "LegKinematics",
    "OrientationFilter",
    "OrientationFilterConfig",
    "SensorReading",
    "StateEstimator",
    "StateEstimatorConfig",
    "rotation_angle",
    "stance_schedule",
]
