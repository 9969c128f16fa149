"""Configuration of the DCM step planner (paper section 3.1, values of section 4.1)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..exceptions import InputError

__all__ = ["PlannerConfig"]


def _finite(name: str, value: float) -> float:
    val = float(value)
    if not math.isfinite(val):
        raise InputError(f"{name}={value} but must be finite")
    return val


def _positive(name: str, value: float) -> float:
    val = _finite(name, value)
    if val <= 0.0:
        raise InputError(f"{name}={value} but must be > 0")
    return val


@dataclass(frozen=True)
class PlannerConfig:
    """Parameters of the LIPM/DCM step-location and step-timing QP (eq 23).

    Lengths in [m], times in [s], angles in [rad]. Step quantities are expressed in the *heading frame* of
    the foot the step starts from (x forward along the foot's yaw, y to its left). The lateral limits are
    given for a step that lands the **left** foot (a positive lateral step); a step landing the right foot
    uses the mirrored interval ``[-step_y_max, -step_y_min]``.

    Attributes:
        com_height: constant CoM height above the stance sole, ``z_com`` of eq 18 (BRUCE planner: 0.365).
        gravity: gravitational acceleration ``g`` [m/s^2]; ``omega = sqrt(g / z_com)`` (eq 18).
        horizon: number of steps ``N_s`` in the QP (eq 23), 1 to 5; paper section 4.1 uses 3.
        step_duration: nominal step duration ``T_nom`` (BRUCE: 0.24).
        t_min: minimum step duration ``T_min`` (section 4.1: 0.18).
        t_max: maximum step duration ``T_max`` (section 4.1: 0.30).
        stance_width: nominal lateral foot separation at zero lateral speed (BRUCE: 0.14, feet at y = +-0.07).
        step_x_min: lower sagittal step limit ``l_min,x`` (BRUCE: -0.20).
        step_x_max: upper sagittal step limit ``l_max,x`` (BRUCE: 0.20).
        step_y_min: smallest lateral separation ``l_min,y`` of a left-landing step (BRUCE: 0.04).
        step_y_max: largest lateral separation ``l_max,y`` of a left-landing step (BRUCE: 0.20).
        step_y_slope: the outward lateral limit falls with the sagittal step: ``|l_y| <= step_y_max -
            step_y_slope |l_x|`` on the outward side of every step (two rows per step of eq 23), so that the
            step region is the box cut at its two outer corners. Not in the paper (0, the default: the box).
            A leg that must reach far forward *and* far out in one short step does not land where planned:
            BRUCE's controller default is 0.8 with ``step_y_max = 0.24`` (docs/walking_diagnosis.md, section
            20). Must leave ``step_y_max - step_y_slope * max(step_x_max, -step_x_min) >= step_y_min``.
        max_yaw_step: largest heading change per step from a yaw-rate command [rad].
        swing_speed: the swing foot's reach: when the controller gives the planner the swing foot's lift-off
            position (:meth:`DCMStepPlanner.set_swing_origin`), the first foothold is kept within
            ``swing_speed * T_ref`` of it along each heading-frame axis, ``T_ref`` being the step's latest
            planned duration (at least ``t_min``) [m/s]. Not in the paper. Default 1.2 m/s: the mean swing
            speed up to which BRUCE's foot landed within 2 cm of its target on model 0.1.0 (every leg joint
            clipped at 10.5 N m); at 1.5-2 m/s it lagged 8-14 cm and the step ended (touchdown or timeout) with
            the foot far short of the foothold (docs/walking_diagnosis.md). With model 0.2.0's hip and knee
            torques (21 N m) the median landing error is 1.4 cm (p90 5.8 cm) at 1.6-2.0 m/s and 4.7 cm above:
            the controller's default is 2.0 (``ControllerConfig.planner``). ``inf`` disables it (the paper's
            bounds only).
        leg_reach: the legs' kinematic reach [m]: when the controller gives the planner the swing hip's
            predicted position at touchdown (:meth:`DCMStepPlanner.set_hip_reach`), the first foothold is kept
            within ``leg_reach`` of it along each heading-frame axis. Not in the paper, whose bounds are relative
            to the stance foot only: in a fast recovery step the CoM lags the DCM by ``v / omega`` (12-17 cm at
            0.6-0.9 m/s), a foothold 0.2 m ahead of the stance foot is then out of the swing leg's reach, the knee
            is driven through its stop and the 5-DoF leg reaches with its hip yaw instead (to 1.0-1.7 rad;
            docs/walking_diagnosis.md, section 13). ``inf`` disables it.
        swing_acceleration: the swing foot's largest horizontal acceleration [m/s^2]: when the controller gives
            the planner the swing reference's present state (:meth:`DCMStepPlanner.set_swing_state`), the first
            foothold is kept where the quintic of eq 24 from that state (position, velocity, acceleration) to
            the foothold at rest, over the step's remaining time ``T_ref - t_0``, stays within this acceleration
            along each heading-frame axis. Not in the paper, whose LIPM has massless legs. The swing-speed
            reach above bounds the mean speed from lift-off, not what is left of the swing: a plan that moves
            the foothold or cuts the step late in the swing compresses the rest of it (BRUCE under 10 N forward
            on the torso: 222 m/s^2, docs/walking_diagnosis.md, section 17). ``inf`` (default) disables it.
        swing_dcm_gain: the swing leg's push on the DCM, ``kappa`` [-]: the planner's first-step constraint
            becomes ``xi_T = p_0 + (xi - p_0) e^{omega (T - t_0)} + kappa (p_1 - o)`` with ``o`` the swing foot's
            present position (:meth:`DCMStepPlanner.set_swing_position`, else the lift-off point of
            :meth:`DCMStepPlanner.set_swing_origin`; no effect without either). Not in the paper,
            whose LIPM has massless legs: on BRUCE (legs 31 % of the mass, line feet) the WBC pays for a fast
            swing's angular momentum with a ground force along the swing (fx = +17.5 N in a forward recovery
            step), and over unpushed steps the DCM at touchdown exceeds eq 21's prediction by ``0.165 D`` plus a
            constant (R^2 = 0.86 sagittally, 110 steps in place and at 0.2-0.4 m/s; ``D`` the swing distance;
            docs/walking_diagnosis.md, section 12). 0 (default) is the paper's planner: 0.165 cost 7 of the
            swing-push grid's 60 cells for 2 of 16 torso cases gained.
        next_swing_travel: bound on the next swing foot's travel [m]: the foot in stance now swings at step 2,
            from ``p_0`` to ``p_2``, and ``|p_2 - p_0|`` along the stance foot's heading is kept within this (two
            rows of eq 23's inequalities). Not in the paper, whose bounds are on each step alone: under 10 N forward
            on the torso BRUCE's steps alternated long and short, and the foot that swung from behind the long step
            had to travel 20-26 cm in 0.13-0.15 s, lifted 0.8-1.8 cm and dragged (docs/walking_diagnosis.md,
            sections 18 and 19). ``inf`` (default): no bound. Measured, proposed, 10 N forward at 12 onsets:
            0.20 m 9, 0.24 m 10, 0.28 m 6 of 12 against 6 without (NumPy path; the kernels have the rows too).
        weight_offset: diagonal of ``W_b``, the DCM-offset weight (section 4.1: diag(100, 100)).
        weight_step: diagonal of ``W_l``, the step-length weight (section 4.1: diag(1, 1)).
        weight_eta: ``w_eta``, the step-timing weight on ``(eta - e^{omega T_nom})^2`` (section 4.1: 0.1).
        solver: qpsolvers backend name for the QP front (:class:`momentum_wbc.qp.QPSolver`).
        solver_options: backend options passed through the QP front.
    """

    com_height: float = 0.365
    gravity: float = 9.81
    horizon: int = 3
    step_duration: float = 0.24
    t_min: float = 0.18
    t_max: float = 0.30
    stance_width: float = 0.14
    step_x_min: float = -0.20
    step_x_max: float = 0.20
    step_y_min: float = 0.04
    step_y_max: float = 0.20
    step_y_slope: float = 0.0
    max_yaw_step: float = 0.25
    swing_speed: float = 1.2
    leg_reach: float = math.inf
    swing_acceleration: float = math.inf
    swing_dcm_gain: float = 0.0
    next_swing_travel: float = math.inf
    weight_offset: tuple[float, float] = (100.0, 100.0)
    weight_step: tuple[float, float] = (1.0, 1.0)
    weight_eta: float = 0.1
    solver: str = "daqp"
    solver_options: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        _positive("com_height", self.com_height)
        _positive("gravity", self.gravity)
        if isinstance(self.horizon, bool) or not isinstance(self.horizon, int) or not 1 <= self.horizon <= 5:
            raise InputError(f"horizon={self.horizon!r} but must be an integer in [1, 5]")
        _positive("t_min", self.t_min)
        if _finite("t_max", self.t_max) < self.t_min:
            raise InputError(f"t_max={self.t_max} but must be >= t_min={self.t_min}")
        if not self.t_min <= _finite("step_duration", self.step_duration) <= self.t_max:
            raise InputError(f"step_duration={self.step_duration} but must lie in [t_min, t_max]")
        if _finite("step_x_max", self.step_x_max) <= _finite("step_x_min", self.step_x_min):
            raise InputError(f"step_x_max={self.step_x_max} but must be > step_x_min={self.step_x_min}")
        if not 0.0 <= _finite("step_y_min", self.step_y_min) < _finite("step_y_max", self.step_y_max):
            raise InputError(f"step_y_min={self.step_y_min}, step_y_max={self.step_y_max} but need 0 <= min < max")
        x_reach = max(self.step_x_max, -self.step_x_min)
        if _finite("step_y_slope", self.step_y_slope) < 0.0 or (
            self.step_y_max - self.step_y_slope * x_reach < self.step_y_min
        ):
            raise InputError(
                f"step_y_slope={self.step_y_slope} but must be >= 0 and leave step_y_max - slope * "
                f"{x_reach:g} >= step_y_min={self.step_y_min} (the outward limit at the sagittal limits)"
            )
        if not self.step_y_min <= _finite("stance_width", self.stance_width) <= self.step_y_max:
            raise InputError(f"stance_width={self.stance_width} but must lie in [step_y_min, step_y_max]")
        if not self.step_x_min <= 0.0 <= self.step_x_max:
            raise InputError("step_x_min <= 0 <= step_x_max is required (stepping in place must be allowed)")
        _positive("max_yaw_step", self.max_yaw_step)
        if not (float(self.leg_reach) > 0.0):
            raise InputError(f"leg_reach={self.leg_reach} but must be > 0 (inf: no hip reach bound)")
        if not (float(self.swing_acceleration) > 0.0):
            raise InputError(f"swing_acceleration={self.swing_acceleration} but must be > 0 (inf: no bound)")
        if not (float(self.next_swing_travel) > 0.0):
            raise InputError(f"next_swing_travel={self.next_swing_travel} but must be > 0 (inf: no bound)")
        if not (float(self.swing_speed) > 0.0):
            raise InputError(f"swing_speed={self.swing_speed} but must be > 0 (inf: no reach bound)")
        for name in ("weight_offset", "weight_step"):
            val = getattr(self, name)
            if len(val) != 2 or not all(math.isfinite(float(w)) and float(w) > 0.0 for w in val):
                raise InputError(f"{name}={val} but must be two finite weights > 0")
        _positive("weight_eta", self.weight_eta)
        if not (math.isfinite(self.swing_dcm_gain) and 0.0 <= self.swing_dcm_gain < 1.0):
            raise InputError(f"swing_dcm_gain={self.swing_dcm_gain} but must lie in [0, 1)")

    @property
    def omega(self) -> float:
        """LIPM natural frequency ``omega = sqrt(g / z_com)`` in [1/s] (eq 18)."""
        return math.sqrt(self.gravity / self.com_height)
