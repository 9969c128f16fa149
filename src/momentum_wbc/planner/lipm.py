r"""LIPM / DCM relations (paper eqs 18-22) and the nominal gait of a velocity command (Khadiv et al. 2020).

With the CoM at constant height :math:`z_{com}` and the CoP :math:`p` on the ground (eq 18),

.. math::

    \ddot x = \omega^2 (x - p), \qquad \omega = \sqrt{g / z_{com}}.

The divergent component of motion (eq 19) :math:`\xi = x + \dot x / \omega` splits the dynamics (eq 20) into
:math:`\dot x = -\omega (x - \xi)` (stable) and :math:`\dot \xi = \omega (\xi - p)` (unstable), solved for a
fixed CoP by (eq 21)

.. math::

    \xi(t) = p_0 + (\xi_0 - p_0) e^{\omega t}.

The DCM offset of a step is :math:`b = \xi_0 - p_0` at its start; a periodic gait has the same offset at the
start and the end of each step relative to the next foothold (eq 22): :math:`b = \xi_T - p_T`.

Nominal gait (paper's ref [14], Khadiv et al., T-RO 2020). For a commanded velocity :math:`(v_x, v_y)` in the
heading frame, a step of duration :math:`T` has length :math:`L = v_x T`, lateral drift :math:`d = v_y T` and
alternating lateral separation :math:`\pm w` (``stance_width``). Eq 22 applied to consecutive steps gives,
with :math:`\sigma = e^{\omega T}`,

.. math::

    b_x = \frac{L}{\sigma - 1}, \qquad
    b_y = s \frac{w}{1 + \sigma} + \frac{d}{\sigma - 1},

where :math:`s = +1` when the stance foot is the right one (the next step lands the left foot, to the left)
and :math:`s = -1` when it is the left one. So at zero velocity the DCM sits :math:`w / (1 + \sigma)` *inside*
the stance foot, towards the other foot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import as_vector, check_positive
from ..exceptions import InputError
from .config import PlannerConfig

__all__ = [
    "NominalStep",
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

SIDES = ("right", "left")


def lipm_omega(com_height: float, gravity: float = 9.81) -> float:
    """LIPM natural frequency ``omega = sqrt(g / z_com)`` in [1/s] (eq 18).

    Raises:
        InputError: non-positive ``com_height`` or ``gravity``.
    """
    return math.sqrt(check_positive(gravity, "gravity") / check_positive(com_height, "com_height"))


def dcm(com_position, com_velocity, omega: float) -> np.ndarray:
    """DCM ``xi = x + xdot / omega`` (eq 19) of the horizontal CoM state [m, m/s] -> [m], shape (2,)."""
    omega = check_positive(omega, "omega")
    return as_vector(com_position, "com_position", 2) + as_vector(com_velocity, "com_velocity", 2) / omega


def com_velocity(com_position, xi, omega: float) -> np.ndarray:
    """Stable part of eq 20: ``xdot = -omega (x - xi)`` in [m/s], shape (2,)."""
    omega = check_positive(omega, "omega")
    return -omega * (as_vector(com_position, "com_position", 2) - as_vector(xi, "xi", 2))


def dcm_velocity(xi, cop, omega: float) -> np.ndarray:
    """Unstable part of eq 20: ``xi_dot = omega (xi - p)`` in [m/s], shape (2,)."""
    omega = check_positive(omega, "omega")
    return omega * (as_vector(xi, "xi", 2) - as_vector(cop, "cop", 2))


def dcm_trajectory(xi0, cop, omega: float, t) -> np.ndarray:
    """DCM under a fixed CoP (eq 21): ``xi(t) = p + (xi0 - p) e^{omega t}``.

    Args:
        xi0: DCM at ``t = 0`` [m], shape (2,).
        cop: fixed CoP [m], shape (2,).
        omega: LIPM frequency [1/s].
        t: time [s], a scalar or an array of shape (k,).

    Returns:
        Shape (2,) for a scalar ``t``, else (k, 2).
    """
    omega = check_positive(omega, "omega")
    xi0 = as_vector(xi0, "xi0", 2)
    cop = as_vector(cop, "cop", 2)
    t_arr = np.asarray(t, dtype=float)
    if t_arr.ndim > 1 or not np.all(np.isfinite(t_arr)):
        raise InputError(f"t must be a finite scalar or 1-D array, got shape {t_arr.shape}")
    growth = np.exp(omega * t_arr)
    return cop + (xi0 - cop) * (growth[..., None] if t_arr.ndim else growth)


def dcm_offset(xi, foothold) -> np.ndarray:
    """DCM offset ``b = xi - p`` (eq 22) in [m], shape (2,)."""
    return as_vector(xi, "xi", 2) - as_vector(foothold, "foothold", 2)


def side_sign(side: str) -> float:
    """+1 for a right stance foot (next step goes left, +y), -1 for a left one.

    Raises:
        InputError: ``side`` is not "right" or "left".
    """
    if side == "right":
        return 1.0
    if side == "left":
        return -1.0
    raise InputError(f"stance_side={side!r} but must be 'right' or 'left'")


def other_side(side: str) -> str:
    """The other foot's name."""
    side_sign(side)
    return "left" if side == "right" else "right"


@dataclass(frozen=True)
class NominalStep:
    """Nominal periodic gait of a velocity command, in the heading frame of the stance foot.

    Attributes:
        duration: nominal step duration ``T_nom`` [s].
        length: sagittal step length ``L_nom = v_x T_nom`` (clipped to the kinematic limits) [m].
        width: lateral separation ``w`` of the alternating lateral step [m].
        drift: lateral drift per step ``d = v_y T_nom`` (clipped) [m].
        yaw_step: heading change per step ``yaw_rate T_nom`` (clipped) [rad].
        omega: LIPM frequency [1/s].
        sigma: ``e^{omega T_nom}``, the nominal value of ``eta`` in eq 23.
    """

    duration: float
    length: float
    width: float
    drift: float
    yaw_step: float
    omega: float
    sigma: float

    def step(self, landing_side: str) -> tuple[float, float]:
        """Nominal step ``l_nom = (L_nom, +-w + d)`` [m] of a step that lands ``landing_side``."""
        return self.length, -side_sign(landing_side) * self.width + self.drift

    def offset(self, stance_side: str) -> tuple[float, float]:
        """Nominal DCM offset ``b_nom`` [m] at the start of a step on ``stance_side`` (eq 22)."""
        s = side_sign(stance_side)
        return (
            self.length / (self.sigma - 1.0),
            s * self.width / (1.0 + self.sigma) + self.drift / (self.sigma - 1.0),
        )


def nominal_step(config: PlannerConfig, command=(0.0, 0.0, 0.0)) -> NominalStep:
    """Nominal step length, width, duration, heading change and ``sigma`` of a velocity command.

    Follows Khadiv et al. (2020): the duration is ``config.step_duration`` unless the commanded sagittal
    speed would need a longer step than ``step_x_min/max`` allow, in which case it shortens (down to
    ``t_min``); the length is then ``v_x T`` clipped to the limits. The lateral drift ``v_y T`` is clipped so
    that both the outward (``w + d``) and the inward (``w - |d|``) steps stay inside
    ``[step_y_min, step_y_max]``.

    Args:
        config: planner configuration.
        command: ``(v_x [m/s], v_y [m/s], yaw_rate [rad/s])`` in the heading frame.

    Raises:
        InputError: ``command`` is not three finite numbers.
    """
    vx, vy, yaw_rate = (float(c) for c in as_vector(command, "command", 3))
    duration = config.step_duration
    if vx > 0.0 and vx * duration > config.step_x_max:
        duration = max(config.t_min, config.step_x_max / vx)
    elif vx < 0.0 and vx * duration < config.step_x_min:
        duration = max(config.t_min, config.step_x_min / vx)
    length = min(max(vx * duration, config.step_x_min), config.step_x_max)
    w = config.stance_width
    drift_max = max(0.0, min(w - config.step_y_min, config.step_y_max - w))
    drift = min(max(vy * duration, -drift_max), drift_max)
    yaw_step = min(max(yaw_rate * duration, -config.max_yaw_step), config.max_yaw_step)
    omega = config.omega
    return NominalStep(duration, length, w, drift, yaw_step, omega, math.exp(omega * duration))
