"""Disturbance-compensated weighted whole-body control (paper section 3.2)."""

from .config import WBCConfig
from .torque import TorqueLimiter
from .weighted_wbc import CoMReference, WBCSolution, WeightedWBC

__all__ = ["CoMReference", "TorqueLimiter", "WBCConfig", "WBCSolution", "WeightedWBC"]
