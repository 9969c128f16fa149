"""momentum-wbc: robust biped locomotion control (Heng et al., Biomimetics 2025, 10, 189).

An r-th order momentum observer for stance- and swing-leg disturbances, a DCM step-location and step-timing
MPC, and a disturbance-compensated weighted whole-body-control QP, on a pluggable Pinocchio robot model.
"""

import logging

from .controller import BipedController, ControllerConfig
from .model import RobotConfig, RobotModel, load_robot

logging.getLogger(__name__).addHandler(logging.NullHandler())

__version__ = "0.1.0"

__all__ = ["BipedController", "ControllerConfig", "RobotConfig", "RobotModel", "__version__", "load_robot"]
