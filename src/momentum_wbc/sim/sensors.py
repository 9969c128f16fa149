"""Simulated sensors: MuJoCo's IMU, joint encoders and foot switches with seeded, configurable noise and bias.

The readings are :class:`~momentum_wbc.estimation.SensorReading` objects in the robot model's conventions
(joint arrays in model order, switches in contact-point order), so that a
:class:`~momentum_wbc.estimation.StateEstimator` runs the same way on the simulator as on hardware.

Noise model per reading (``n`` white Gaussian, drawn from a generator seeded by ``SensorNoiseConfig.seed``):

* gyro: ``omega_m = omega + b_g + n_g`` (``b_g`` constant);
* accelerometer: ``a_m = R^T (a - g) + b_a + n_a`` (``b_a`` constant);
* encoders: ``q_m = q + n_q``, ``qdot_m = qdot + n_qd``;
* foot switches: MuJoCo's touch sensors against a force threshold.

MuJoCo evaluates the sensors in the ``mj_forward`` part of ``mj_step``, i.e. before the integration of that
physics step: the readings lag the simulator state by one physics step (1 ms at 1 kHz).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ..estimation import EncoderReading, ImuReading, SensorReading
from ..exceptions import InputError

LOGGER = logging.getLogger(__name__)


def _vec3(val, name: str) -> np.ndarray:
    arr = np.asarray(val, dtype=float)
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise InputError(f"{name}={val!r} but must be 3 finite numbers")
    return arr


@dataclass
class SensorNoiseConfig:
    """Noise and bias of the simulated sensors (defaults: a small MEMS IMU and geared-motor encoders).

    Attributes:
        gyro_noise: std of the gyro's white noise per sample [rad/s].
        gyro_bias: constant gyro bias, base frame [rad/s] (3).
        accel_noise: std of the accelerometer's white noise per sample [m/s^2].
        accel_bias: constant accelerometer bias, base frame [m/s^2] (3).
        joint_position_noise: std of the encoder angle noise [rad].
        joint_velocity_noise: std of the encoder rate noise [rad/s].
        touch_threshold: a foot switch is pressed above this normal force [N].
        seed: seed of the noise generator.
        gyro_name, accel_name: MJCF sensor names of the IMU.
        joint_position_suffix, joint_velocity_suffix: encoder sensor names are ``joint + suffix``.
    """

    gyro_noise: float = 0.005
    gyro_bias: tuple[float, float, float] = (0.002, -0.003, 0.002)
    accel_noise: float = 0.05
    accel_bias: tuple[float, float, float] = (0.05, -0.04, 0.08)
    joint_position_noise: float = 2e-4
    joint_velocity_noise: float = 0.02
    touch_threshold: float = 0.5
    seed: int = 0
    gyro_name: str = "imu_gyro"
    accel_name: str = "imu_accel"
    joint_position_suffix: str = "_pos"
    joint_velocity_suffix: str = "_vel"

    def __post_init__(self):
        for name in ("gyro_noise", "accel_noise", "joint_position_noise", "joint_velocity_noise", "touch_threshold"):
            val = float(getattr(self, name))
            if not (math.isfinite(val) and val >= 0.0):
                raise InputError(f"{name}={val} but must be finite and >= 0")
        _vec3(self.gyro_bias, "gyro_bias")
        _vec3(self.accel_bias, "accel_bias")

    @classmethod
    def ideal(cls, **overrides) -> SensorNoiseConfig:
        """No noise and no bias (keyword overrides of any field)."""
        fields = {
            "gyro_noise": 0.0,
            "gyro_bias": (0.0, 0.0, 0.0),
            "accel_noise": 0.0,
            "accel_bias": (0.0, 0.0, 0.0),
            "joint_position_noise": 0.0,
            "joint_velocity_noise": 0.0,
        }
        fields.update(overrides)
        return cls(**fields)


class MujocoSensors:
    """Reads a :class:`~momentum_wbc.sim.plant.MujocoPlant`'s sensors into estimator readings.

    Args:
        plant: the plant (its ``model``, ``data``, ``robot`` and ``touch_adr`` are used).
        config: :class:`SensorNoiseConfig` (defaults if None).

    Raises:
        InputError: a sensor is missing, or the IMU site is not at the base origin with the base axes.
    """

    def __init__(self, plant, config: SensorNoiseConfig | None = None):
        self.config = cfg = config or SensorNoiseConfig()
        self.plant = plant
        m = plant.model
        self.rng = np.random.default_rng(cfg.seed)
        self._gyro = self._adr(m, cfg.gyro_name, 3)
        self._accel = self._adr(m, cfg.accel_name, 3)
        names = plant.robot.joint_names
        self._qpos = np.array([self._adr(m, j + cfg.joint_position_suffix, 1)[0] for j in names], dtype=int)
        self._qvel = np.array([self._adr(m, j + cfg.joint_velocity_suffix, 1)[0] for j in names], dtype=int)
        self._touch = np.asarray(plant.touch_adr, dtype=int)
        self._check_imu_site(m, cfg.gyro_name, plant.base_body_id)
        self._gyro_bias = _vec3(cfg.gyro_bias, "gyro_bias")
        self._accel_bias = _vec3(cfg.accel_bias, "accel_bias")
        self.nj = len(names)

    @staticmethod
    def _adr(m, name: str, dim: int) -> np.ndarray:
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
        if sid < 0:
            raise InputError(f"the MJCF has no sensor {name!r}")
        if m.sensor_dim[sid] != dim:
            raise InputError(f"sensor {name!r} has dimension {m.sensor_dim[sid]} but {dim} is expected")
        return m.sensor_adr[sid] + np.arange(dim)

    @staticmethod
    def _check_imu_site(m, gyro_name: str, base_body: int) -> None:
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, gyro_name)
        site = m.sensor_objid[sid]
        if m.site_bodyid[site] != base_body:
            raise InputError(f"the IMU site of {gyro_name!r} is not on the base body")
        if np.linalg.norm(m.site_pos[site]) > 1e-9 or np.linalg.norm(m.site_quat[site] - [1, 0, 0, 0]) > 1e-9:
            raise InputError(f"the IMU site of {gyro_name!r} must sit at the base origin with the base axes")

    def read(self) -> SensorReading:
        """One reading of every sensor, noise and bias added.

        Returns:
            The :class:`~momentum_wbc.estimation.SensorReading` (model joint order).
        """
        cfg, rng = self.config, self.rng
        sd = self.plant.data.sensordata
        gyro = sd[self._gyro] + self._gyro_bias
        accel = sd[self._accel] + self._accel_bias
        qj = sd[self._qpos].copy()
        qdj = sd[self._qvel].copy()
        if cfg.gyro_noise > 0:
            gyro += rng.normal(0.0, cfg.gyro_noise, 3)
        if cfg.accel_noise > 0:
            accel += rng.normal(0.0, cfg.accel_noise, 3)
        if cfg.joint_position_noise > 0:
            qj += rng.normal(0.0, cfg.joint_position_noise, self.nj)
        if cfg.joint_velocity_noise > 0:
            qdj += rng.normal(0.0, cfg.joint_velocity_noise, self.nj)
        switches = sd[self._touch] > cfg.touch_threshold
        return SensorReading(ImuReading(gyro, accel), EncoderReading(qj, qdj), switches)

    def __repr__(self) -> str:
        return f"MujocoSensors(config={self.config!r})"
