"""Momentum observers (paper section 2.2).

The r-th order observer and its transfer-function tools (eqs 9-16), the leg observer of eqs 6-17 and the
CoM-wrench observer baseline (refs 25, 27).
"""

from .com_wrench_observer import CoMWrenchObserver
from .leg_observer import DEFAULT_POINTS, ExternalPoint, LegEstimate, LegMomentumObserver, LegObserverConfig
from .momentum_observer import (
    PAPER_OBSERVER_RATE_HZ,
    PAPER_PRINTED_GAINS,
    MomentumObserver,
    ObserverConfig,
)
from .transfer import (
    gains_from_bandwidth,
    gains_from_den,
    gains_from_poles,
    is_hurwitz,
    poles,
    prototype_den,
    transfer_function,
)

__all__ = [
    "DEFAULT_POINTS",
    "PAPER_OBSERVER_RATE_HZ",
    "PAPER_PRINTED_GAINS",
    "CoMWrenchObserver",
    "ExternalPoint",
    "LegEstimate",
    "LegMomentumObserver",
    "LegObserverConfig",
    "MomentumObserver",
    "ObserverConfig",
    "gains_from_bandwidth",
    "gains_from_den",
    "gains_from_poles",
    "is_hurwitz",
    "poles",
    "prototype_den",
    "transfer_function",
]
