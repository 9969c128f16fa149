r"""Gait trim: the walker's own DCM bias at each commanded speed, fed forward to the step planner.

Eq 23 plans on the LIPM about the stance foot. A real walker's DCM also moves with what the LIPM leaves out: the
swing leg's angular momentum, which the WBC pays with the centroidal moment pivot, and the touchdown impact. On
BRUCE that is about 3.4 cm of DCM per step forward while stepping in place, and more with longer steps
(docs/walking_diagnosis.md, sections 12 and 15). The controller learns it online in two places, both per step:
the DCM-drift shift ``u`` (:mod:`momentum_wbc.planner.drift`) and the velocity correction of the planner's
command (``ControllerConfig.velocity_integral_gain`` / ``path_integral_gain``). Both start from zero at a walk's
start and lag every command change; while they learn, the steps march (9 cm in BRUCE's first 1.5 s stepping in
place, docs/walking_diagnosis.md, section 19).

:class:`GaitTrim` is what they converge to, measured once per robot and controller settings as a function of the
command (:func:`momentum_wbc.sim.calibration.calibrate_gait_trim` walks in simulation and reads it; on hardware
the same is read from ``controller.velocity_correction`` and ``controller.drift.u`` after walking at each
speed). The controller adds it to the planner's command and DCM shift at every tick; the online estimates then
learn only what the trim does not hold. Not in the paper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..exceptions import InputError

__all__ = ["BRUCE_GAIT_TRIM", "GaitTrim"]


@dataclass(frozen=True)
class GaitTrim:
    """The gait's bias at each forward speed (heading frame), linearly interpolated, held beyond the ends.

    Attributes:
        speeds: commanded forward speeds ``v_x`` at which it was measured [m/s], increasing (empty: no trim).
        velocity: the velocity correction along the heading at each speed [m/s].
        drift: the DCM-drift shift along the heading at each speed [m].
        turn_lateral: the velocity correction across the heading per unit commanded yaw rate [m/s per rad/s].
    """

    speeds: tuple[float, ...] = ()
    velocity: tuple[float, ...] = ()
    drift: tuple[float, ...] = ()
    turn_lateral: float = 0.0

    def __post_init__(self):
        n = len(self.speeds)
        if len(self.velocity) != n or len(self.drift) != n:
            raise InputError(f"speeds, velocity and drift have lengths {n}, {len(self.velocity)}, {len(self.drift)}"
                             " but must be equal")  # fmt: skip
        vals = (*self.speeds, *self.velocity, *self.drift, self.turn_lateral)
        if not all(math.isfinite(float(v)) for v in vals):
            raise InputError(f"GaitTrim values must be finite, got {self!r}")
        if any(b <= a for a, b in zip(self.speeds, self.speeds[1:], strict=False)):
            raise InputError(f"speeds={self.speeds} but must be strictly increasing")

    def at(self, command: tuple[float, float, float]) -> tuple[float, float, float]:
        """``(velocity along, velocity across, drift along)`` for a command ``(v_x, v_y, yaw_rate)``."""
        s = self.speeds
        lateral = self.turn_lateral * command[2]
        if not s:
            return 0.0, lateral, 0.0
        vx = command[0]
        if vx <= s[0]:
            return self.velocity[0], lateral, self.drift[0]
        if vx >= s[-1]:
            return self.velocity[-1], lateral, self.drift[-1]
        i = 1
        while s[i] < vx:
            i += 1
        w = (vx - s[i - 1]) / (s[i] - s[i - 1])
        v = self.velocity[i - 1] + w * (self.velocity[i] - self.velocity[i - 1])
        d = self.drift[i - 1] + w * (self.drift[i] - self.drift[i - 1])
        return v, lateral, d


#: BRUCE's trim at the library defaults, mode proposed: what the controller had learnt (with no trim) after 20 s
#: at each speed, mean over the last 5 s (``PYTHONPATH=src python benchmarks/calibrate_trim.py --from-zero``
#: reproduces the table to 0.001 m/s and 0.1 mm; docs/walking_diagnosis.md, section 19). Standard and com learn
#: the same to within 0.3 cm and 0.003 m/s stepping in place. ``turn_lateral`` was read off the per-step logs
#: turning in place (-0.033 to -0.04 m/s at 0.5 rad/s); the tool's 20 s mean gives -0.060, with which the
#: battery's two turning rows measure the same (2.6 and 4.0 cm). Measured with the switches' touchdown
#: (``touchdown_height=None``); at the eighteenth session's encoders' touchdown the tool reads velocity (-0.157,
#: -0.039, 0.029, 0.073), drift (0.0024, 0.0068, 0.0154, 0.0189). That trim (turn_lateral kept) walked every command
#: cell of the battery but lost pushed cells (254 / 272 / 286 of 288 against 261 / 276 / 287), so it is not the
#: default (docs/walking_diagnosis.md, section 29).
BRUCE_GAIT_TRIM = GaitTrim(
    speeds=(-0.2, 0.0, 0.2, 0.3),
    velocity=(-0.127, -0.028, 0.015, 0.042),
    drift=(0.0024, 0.0062, 0.0120, 0.0142),
    turn_lateral=-0.07,
)
