"""Planner: LIPM/DCM utilities (eqs 18-22), the step-location/timing QP (eq 23), swing trajectories (eq 24)."""

from .config import PlannerConfig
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

__all__ = [
    "DCMStepPlanner",
    "NominalStep",
    "PlannerConfig",
    "StepPlan",
    "com_velocity",
    "dcm",
    "dcm_offset",
    "dcm_trajectory",
    "dcm_velocity",
    "lipm_omega",
    "nominal_step",
    "other_side",
    "side_sign",
]
