r"""Calibrating the gait trim (:class:`~momentum_wbc.planner.trim.GaitTrim`) in simulation.

:func:`calibrate_gait_trim` walks at each of a few forward speeds, then turns in place, for ``duration``
seconds each (MuJoCo, simulator truth), with the configuration's own trim, and reads what the controller learnt
on top of it at the end: the velocity correction (``controller.velocity_correction``) and the DCM-drift shift
(``controller.drift.u``), turned into the heading frame. Added to the trim it ran with, that is the new trim:
a second call refines the first. Re-measure it after changing the gait, the WBC weights or the robot.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from ..controller import ControllerConfig
from ..exceptions import InputError
from ..planner.trim import GaitTrim

__all__ = ["calibrate_gait_trim", "learnt_corrections"]

LOGGER = logging.getLogger(__name__)


def learnt_corrections(log: dict, average: float) -> tuple[np.ndarray, np.ndarray]:
    """The velocity correction [m/s] and the DCM-drift shift [m] a run's log ends with (heading frame).

    Means over the last ``average`` seconds; the shift's lateral part alternates with the stance side and averages
    out.
    """
    late = log["t"] >= log["t"][-1] - average
    vc = np.nanmean(log["velocity_correction"][late], axis=0)
    u = log["dcm_drift"][late]
    yaw = log["base_rpy"][late, 2]
    c, s = np.cos(yaw), np.sin(yaw)
    u_h = np.column_stack([c * u[:, 0] + s * u[:, 1], -s * u[:, 0] + c * u[:, 1]])
    return vc, np.nanmean(u_h, axis=0)


def _walk(robot, controller, config, command, duration, average):
    from .scenarios import run_scenario, scenario_defaults

    walk_start = 0.5
    cfg = scenario_defaults("walk", controller=controller, robot=robot, walk_start=walk_start, command=command,
                            command_ramp=0.0, duration=walk_start + duration, controller_config=config)  # fmt: skip
    res = run_scenario(cfg)
    if res.summary["fell"]:
        raise RuntimeError(f"{robot} / {controller} fell at {res.summary['fall_time_s']:.2f} s under the command "
                           f"{command}: no trim to read")  # fmt: skip
    return learnt_corrections(res.log, average)


def calibrate_gait_trim(robot: str = "bruce", controller: str = "proposed",
                        controller_config: ControllerConfig | None = None,
                        speeds: tuple[float, ...] = (-0.2, 0.0, 0.2, 0.3), turn_rate: float = 0.5,
                        duration: float = 20.0, average: float = 5.0) -> GaitTrim:  # fmt: skip
    """Walk at each of ``speeds`` and turn in place at ``turn_rate``; return the trim the controller converged to.

    Args:
        robot: robot name (:func:`momentum_wbc.load_robot`).
        controller: controller mode.
        controller_config: the configuration to calibrate (None: the robot's tuning); its ``gait_trim`` is the
            starting point.
        speeds: forward speeds [m/s], increasing (each a walk of ``duration`` seconds).
        turn_rate: yaw rate of the turning walk [rad/s]; 0 keeps the configuration's ``turn_lateral``.
        duration: time of each walk [s].
        average: the corrections are the mean over each walk's last ``average`` seconds [s].

    Raises:
        InputError: ``average`` not in (0, duration), or ``speeds`` empty or not increasing.
        RuntimeError: the robot fell in one of the walks.
    """
    if not (math.isfinite(duration) and 0.0 < average < duration):
        raise InputError(f"average={average}, duration={duration} but need 0 < average < duration")
    if not speeds or any(b <= a for a, b in zip(speeds, speeds[1:], strict=False)):
        raise InputError(f"speeds={speeds} but must be a non-empty increasing sequence")
    if controller_config is None:
        from .. import load_robot
        from ..tuning import controller_config_for

        controller_config = controller_config_for(load_robot(robot))
    old = controller_config.gait_trim
    velocity, drift = [], []
    lateral0 = 0.0
    for v in speeds:
        vc, d = _walk(robot, controller, controller_config, (float(v), 0.0, 0.0), duration, average)
        tv, _, tu = old.at((float(v), 0.0, 0.0))
        velocity.append(tv + float(vc[0]))
        drift.append(tu + float(d[0]))
        if v == 0.0:
            lateral0 = float(vc[1])
    k = old.turn_lateral
    if turn_rate != 0.0:
        vc_turn, _ = _walk(robot, controller, controller_config, (0.0, 0.0, float(turn_rate)), duration, average)
        k += (float(vc_turn[1]) - lateral0) / float(turn_rate)
    trim = GaitTrim(tuple(float(s) for s in speeds), tuple(velocity), tuple(drift), k)
    LOGGER.info("%s / %s: %s", robot, controller, trim)
    return trim
