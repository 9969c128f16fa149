"""Robot-model backend: the :class:`RobotModel` contract, its Pinocchio implementation and robot configs."""

from .base import FEET, ContactPoint, RobotConfig, RobotModel
from .configs import ROBOT_CONFIGS, bruce_config, g1_config, talos_config
from .conversion import (
    JointMap,
    mujoco_to_pinocchio,
    pinocchio_to_mujoco,
    quat_wxyz_to_xyzw,
    quat_xyzw_to_wxyz,
)
from .pinocchio_model import PinocchioRobot, build_pinocchio_model
from .registry import load_robot

__all__ = [
    "FEET",
    "ROBOT_CONFIGS",
    "ContactPoint",
    "JointMap",
    "PinocchioRobot",
    "RobotConfig",
    "RobotModel",
    "bruce_config",
    "build_pinocchio_model",
    "g1_config",
    "load_robot",
    "mujoco_to_pinocchio",
    "pinocchio_to_mujoco",
    "quat_wxyz_to_xyzw",
    "quat_xyzw_to_wxyz",
    "talos_config",
]
