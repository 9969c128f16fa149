"""Planner: LIPM/DCM utilities, step-location and timing QP, swing trajectories and gait scheduler.

Equations 18-22 (LIPM/DCM), 23 (step QP) and 24 (quintic swing) of the paper, section 3.1.
"""

from .config import PlannerConfig
from .gait import GaitConfig, GaitScheduler, GaitState
from .lipm import (
    NominalStep,
    com_velocity,
    dcm,
    dcm_offset,
    dcm_trajectory,
    dcm_velocity,
    lipm_omega,
    nominal_step,
    other_side,
    side_sign,
)
from .step_planner import DCMStepPlanner, StepPlan
from .swing import Quintic, SwingConfig, SwingTrajectory, quintic_coefficients
from .trim import BRUCE_GAIT_TRIM, GaitTrim

__all__ = [
    "BRUCE_GAIT_TRIM",
    "DCMStepPlanner",
    "GaitConfig",
    "GaitScheduler",
    "GaitState",
    "GaitTrim",
    "NominalStep",
    "PlannerConfig",
    "Quintic",
    "StepPlan",
    "SwingConfig",
    "SwingTrajectory",
    "com_velocity",
    "dcm",
    "dcm_offset",
    "dcm_trajectory",
    "dcm_velocity",
    "lipm_omega",
    "nominal_step",
    "other_side",
    "quintic_coefficients",
    "side_sign",
]
