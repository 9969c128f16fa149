"""Robot-specific controller settings: the :class:`~momentum_wbc.controller.ControllerConfig` of each robot.

The library's defaults (:class:`ControllerConfig`) are BRUCE's (the paper's robot). Another biped gets them
scaled by dynamic similarity (Froude scaling) from quantities read off its own model (docs/robots.md):

* length scale ``lam = z_c / z_c_ref``, the stand CoM height above the soles of the config's stand posture
  against BRUCE's (0.3730 m); the LIPM frequency ``omega = sqrt(g / z)`` follows;
* time scale ``tau = sqrt(lam)`` (equal Froude number: the same gait in units of ``1/omega``);
* mass scale ``mu = m / m_ref``, the model's total mass against BRUCE's 4.4497 kg.

So lengths (step limits, apex, CoM height) scale with ``lam``, durations with ``tau``, velocities with
``sqrt(lam)``, accelerations not at all; forces with ``mu``, moments with ``mu lam``; a stiffness [N/m] with
``mu / lam``, a damping [N s/m] with ``mu / tau``; rotational stiffness [N m/rad] with ``mu lam``, damping with
``mu lam tau``; acceleration-task gains [1/s^2], [1/s] with ``1 / tau^2``, ``1 / tau``; observer bandwidths
[rad/s] with ``1 / tau``; QP weights on forces [1/N^2] with ``1 / mu^2`` (on moments ``1 / (mu lam)^2``) so
that the trade-offs between tasks stay the same. The nominal stance width is the model's stand foot
separation. Per-point normal-force bounds scale with the weight per contact point.

The joint PD of eq 41 is the exception: with ``q_des = q + qd_des dt`` and ``qd_des = qd + qdd dt`` it adds
``Kp dt qd + (Kp dt^2 + Kd dt) qdd`` to the torque, a velocity feedback and an acceleration feed-forward whose
effect is set by the joint's inertia at the fixed control period, not by the robot's size. Its gains scale with
the smallest effective leg-joint inertia against BRUCE's (``joint_inertia``): scaled by ``mu lam`` G1's ankle
roll (3.3e-4 kg m^2, no armature in the URDF) would get 35 times its desired acceleration fed forward and an
anti-damping of 850 1/s, and the swing foot tips over within 0.1 s (measured).

The swing-foot task gains (eq 28) are kept at BRUCE's values rather than scaled by ``1 / tau^2``, ``1 / tau``:
measured on G1 stepping in place (standard mode), the scaled gains (53.5 1/s^2, 18.3 1/s) let the heavier
swing leg lag its reference and the robot fell after 6 steps (1.97 s), BRUCE's (100, 25) walked the 4 s and 8 s
runs. (That was measured at the paper's swing gains; the controller's defaults are now 400 1/s^2 and 40 1/s,
``ControllerConfig.wbc``, and G1 keeps those unscaled too.)

Touchdown: a foot with four or more sole corners ends the swing when three of them touch (three points fix
the sole's plane), not at the first corner as BRUCE's toe-or-heel rule. Measured on G1 (proposed, stepping in
place): with the first corner the new stance foot is still tilted when the WBC loads it, the contacts chatter and
the robot fell at 1.05-2.2 s whatever the observer bandwidth (20-110 rad/s); with two or three corners it walks
(5 s in place; 8 s at 0.3 m/s: 2.58 m).

What the model cannot give is set per robot in :data:`ROBOT_TUNINGS` (documented there), never by a
robot-name branch in the controller.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass

import numpy as np

from .controller import ControllerConfig, resolve_swing_contact_hold
from .model.base import FEET
from .planner.trim import GaitTrim

LOGGER = logging.getLogger(__name__)

#: BRUCE, the robot the defaults were tuned on: total mass [kg], stand CoM height above the soles [m], contact
#: points per foot (tests/test_tuning.py checks these against the model)
REFERENCE_MASS = 4.4497076
REFERENCE_COM_HEIGHT = 0.37296966
REFERENCE_POINTS_PER_FOOT = 2
#: BRUCE's smallest effective joint inertia of a free-hanging leg at the stand (its ankle, armature included)
#: [kg m^2]
REFERENCE_JOINT_INERTIA = 0.00184825
#: the swing rows of a 6-DoF leg with three or more non-collinear sole points: point 0 in x, y, z, point 1 in z
#: (roll, the points differ in y), point 2 in y and z (yaw and pitch, it differs from point 0 in x)
SIX_DOF_SWING_ROWS = ((0, 0), (0, 1), (0, 2), (1, 2), (2, 1), (2, 2))


@dataclass(frozen=True)
class RobotScale:
    """The scale factors of a robot against BRUCE (module docstring).

    Attributes:
        mass: total mass [kg].
        com_height: stand CoM height above the soles [m].
        stance_width: lateral distance of the foot centres at the stand [m].
        points_per_foot: contact points per foot.
        leg_dof: joints per leg.
        joint_inertia: smallest effective inertia of a leg joint with the base held, ``1 / max diag(M_jj^-1)``
            over the leg joints at the stand [kg m^2] (the distal joint, that sets what the joint PD of eq 41
            can do at the control rate).
        lam, tau, mu: length, time and mass scales.
    """

    mass: float
    com_height: float
    stance_width: float
    points_per_foot: int
    leg_dof: int
    joint_inertia: float
    lam: float
    tau: float
    mu: float

    @property
    def weight_ratio(self) -> float:
        """The robot's weight over BRUCE's: the factor a push of the paper's size is multiplied by."""
        return self.mu


def robot_scale(robot) -> RobotScale:
    """:class:`RobotScale` read off a :class:`~momentum_wbc.model.PinocchioRobot` at its stand configuration."""
    q = robot.stand_configuration()
    robot.update(q, np.zeros(robot.nv))
    z_c = float(robot.com[2] - robot.point_pos[:, 2].min())
    centres = [robot.point_pos[idx].mean(axis=0) for idx in robot.foot_point_index]
    width = float(abs(centres[FEET.index("left")][1] - centres[FEET.index("right")][1]))
    lam = z_c / REFERENCE_COM_HEIGHT
    return RobotScale(
        mass=float(robot.mass),
        com_height=z_c,
        stance_width=width,
        points_per_foot=len(robot.foot_point_index[0]),
        leg_dof=robot.nj // 2,
        joint_inertia=float((1.0 / np.diag(np.linalg.inv(robot.M[6:, 6:]))).min()),
        lam=lam,
        tau=math.sqrt(lam),
        mu=float(robot.mass) / REFERENCE_MASS,
    )


def scaled_controller_config(robot, base: ControllerConfig | None = None) -> ControllerConfig:
    """``base`` (default: the BRUCE defaults) scaled to ``robot`` by :func:`robot_scale` (module docstring)."""
    base = base or ControllerConfig()
    s = robot_scale(robot)
    lam, tau, mu = s.lam, s.tau, s.mu
    sv = math.sqrt(lam)
    wbc = base.wbc
    point_ratio = REFERENCE_POINTS_PER_FOOT / s.points_per_foot
    lin = np.array([1, 1, 1, 0, 0, 0], dtype=bool)
    kp_com = np.where(lin, wbc.kp_com * mu / lam, wbc.kp_com * mu * lam)
    kd_com = np.where(lin, wbc.kd_com * mu / tau, wbc.kd_com * mu * lam * tau)
    w_com = np.where(lin, wbc.w_com / mu**2, wbc.w_com / (mu * lam) ** 2)
    swing_rows = wbc.swing_rows
    if s.leg_dof == 6 and s.points_per_foot >= 3:
        swing_rows = SIX_DOF_SWING_ROWS
    wbc = dataclasses.replace(
        wbc,
        kp_com=kp_com,
        kd_com=kd_com,
        w_com=w_com,
        w_reg_force=wbc.w_reg_force / mu**2,
        fz_min=wbc.fz_min * mu * point_ratio,
        fz_max=wbc.fz_max * mu * point_ratio,
        kp_joint=wbc.kp_joint * s.joint_inertia / REFERENCE_JOINT_INERTIA,
        kd_joint=wbc.kd_joint * s.joint_inertia / REFERENCE_JOINT_INERTIA,
        swing_rows=swing_rows,
        kp_orientation=wbc.kp_orientation / tau**2,
        kd_orientation=wbc.kd_orientation / tau,
        k_angular_momentum=wbc.k_angular_momentum / tau,
        # The base config's joint ranges name its own robot's joints (BRUCE's hip yaws by default): kept only for
        # the joints this robot has. Another robot's operating ranges are its own to measure.
        joint_ranges=tuple(r for r in wbc.joint_ranges if r[0] in robot.joint_names),
        joint_limit_bounds=tuple(n for n in wbc.joint_limit_bounds if n in robot.joint_names),
    )
    pl = base.planner
    width = s.stance_width
    planner = dataclasses.replace(
        pl,
        com_height=pl.com_height * lam,
        step_duration=pl.step_duration * tau,
        t_min=pl.t_min * tau,
        t_max=pl.t_max * tau,
        stance_width=width,
        step_x_min=pl.step_x_min * lam,
        step_x_max=pl.step_x_max * lam,
        step_y_min=min(pl.step_y_min * lam, width),
        step_y_max=max(pl.step_y_max * lam, width),
        leg_reach=pl.leg_reach * lam,
        next_swing_travel=pl.next_swing_travel * lam,
        swing_speed=pl.swing_speed * sv,
    )
    swing = dataclasses.replace(
        base.swing,
        apex_height=base.swing.apex_height * lam,
        touchdown_velocity=tuple(v * sv for v in base.swing.touchdown_velocity),
        replan_cutoff=base.swing.replan_cutoff * tau,
        min_segment_time=base.swing.min_segment_time * tau,
    )
    touchdown_points = base.touchdown_min_points
    if s.points_per_foot >= 4:
        touchdown_points = max(touchdown_points, 3)
    return dataclasses.replace(
        base,
        com_height=base.com_height * lam,
        touchdown_min_points=touchdown_points,
        gait=dataclasses.replace(base.gait, timeout_margin=base.gait.timeout_margin * tau),
        touchdown_tolerance=base.touchdown_tolerance * lam,
        path_proportional_gate=base.path_proportional_gate * lam,
        edge_contact_height=base.edge_contact_height * lam,
        touchdown_height=None if base.touchdown_height is None else base.touchdown_height * lam,
        stand_dcm_margin=base.stand_dcm_margin * lam,
        # None (the default) resolves by the touchdown rule: on by default for feet that need three points
        swing_contact_hold=resolve_swing_contact_hold(
            dataclasses.replace(base, touchdown_min_points=touchdown_points), tau
        )
        if base.swing_contact_hold is None
        else base.swing_contact_hold * tau,
        start_shift_time=base.start_shift_time * tau,
        start_shift_offset=base.start_shift_offset * lam,
        force_feedforward_margin=base.force_feedforward_margin * lam,
        force_feedforward_limit=base.force_feedforward_limit * lam,
        start_dcm_tolerance=base.start_dcm_tolerance * lam,
        # the gait trim is BRUCE's calibration (momentum_wbc.sim.calibration), not a length: none for another robot
        gait_trim=GaitTrim(),
        start_shift_timeout=base.start_shift_timeout * tau,
        swing_ground_margin=base.swing_ground_margin * lam,
        replan_stop=base.replan_stop * tau,
        swing=swing,
        velocity_integral_window=base.velocity_integral_window * sv,
        velocity_correction_limit=base.velocity_correction_limit * sv,
        standing_kp=base.standing_kp * mu / lam,
        standing_kd=base.standing_kd * mu / tau,
        wbc=wbc,
        planner=planner,
        drift=dataclasses.replace(
            base.drift, limit=base.drift.limit * lam, min_step_time=base.drift.min_step_time * tau
        ),
        observer=dataclasses.replace(base.observer, bandwidth=base.observer.bandwidth / tau),
        com_observer=dataclasses.replace(base.com_observer, bandwidth=base.com_observer.bandwidth / tau),
    )


def _bruce(robot) -> ControllerConfig:
    """BRUCE: the library defaults, as tuned (docs/controller.md)."""
    return ControllerConfig()


def sixth_session_compensation(config: ControllerConfig) -> ControllerConfig:
    """``config`` with the observer use of the sixth session: no force feed-forward, the paper's stance source.

    The seventh session made ``force_feedforward`` and ``stance_compensation_source="com_wrench"`` the defaults,
    on BRUCE (docs/walking_diagnosis.md, section 18). On G1 they gain nothing (proposed, the battery's torso and
    swing groups with its pushes scaled by weight: torso 4 -> 3 of 16, 9 -> 8 of 48 at 12 onsets, swing 4 -> 3
    of 4; ``PYTHONPATH=src python benchmarks/battery_cells.py g1 proposed
    "|force_feedforward=None;stance_compensation_source='com_wrench'"``), so G1 keeps the settings its batteries
    were measured with. Talos gains from them and has them (:func:`_talos`).
    """
    return dataclasses.replace(config, force_feedforward=False, stance_compensation_source="leg")


def timed_start(config: ControllerConfig) -> ControllerConfig:
    """``config`` with the lift-off rule before the eighth session: at ``start_shift_time``, the position reference.

    The eighth session made the DCM start the default on BRUCE (``start_dcm_tolerance`` 5 mm with
    ``start_shift_feedforward``: the first foot lifts off when the DCM reaches the shift target;
    docs/walking_diagnosis.md, section 19). It was measured on BRUCE only, so G1 and Talos keep the rule their
    batteries were measured with; and likewise no bound on the next swing foot's travel
    (``PlannerConfig.next_swing_travel``, BRUCE 0.24 m since the same session).
    """
    return dataclasses.replace(config, start_dcm_tolerance=math.inf, start_shift_feedforward=False,
                               planner=dataclasses.replace(config.planner, next_swing_travel=math.inf))  # fmt: skip


def box_step_region(robot, config: ControllerConfig) -> ControllerConfig:
    """``config`` with the step region before the ninth session: BRUCE's box, ``step_y_max`` 0.20 m times lam.

    The ninth session widened BRUCE's lateral limit to 0.24 m and cut the box's outer corners
    (``PlannerConfig.step_y_slope`` 0.8; docs/walking_diagnosis.md, section 20). It was measured on BRUCE only,
    so G1 and Talos keep the box their batteries were measured with.
    """
    s = robot_scale(robot)
    planner = dataclasses.replace(config.planner, step_y_max=max(0.20 * s.lam, s.stance_width), step_y_slope=0.0)
    return dataclasses.replace(config, planner=planner)


def _g1(robot) -> ControllerConfig:
    """Unitree G1: BRUCE's settings scaled by the model (lam 1.87, tau 1.37, mu 7.49: docs/robots.md).

    With :func:`sixth_session_compensation` (the seventh session's observer use loses G1 cells),
    :func:`timed_start` and :func:`box_step_region`.
    """
    return box_step_region(robot, timed_start(sixth_session_compensation(scaled_controller_config(robot))))


def width_scaled_start_shift(robot, config: ControllerConfig, base: ControllerConfig | None = None) -> ControllerConfig:
    """``config`` with the weight shift's offset scaled by the stance width instead of the length scale.

    ``start_shift_offset`` is the nominal DCM offset ``w / (1 + sigma)`` of eq 22 (BRUCE: 0.14 m / 4.47 =
    0.031 m). At equal ``omega T`` (``sigma`` unchanged by the Froude scaling) it is proportional to the stance
    width ``w``, not to ``lam``: the two agree only for a robot whose stand foot separation is BRUCE's times
    ``lam`` (G1: 0.237 m against 0.262 m, kept at ``lam`` as measured). ``base`` is the unscaled config
    (default: the library defaults) whose offset and planner width are the reference.
    """
    base = base or ControllerConfig()
    s = robot_scale(robot)
    offset = base.start_shift_offset * s.stance_width / base.planner.stance_width
    return dataclasses.replace(config, start_shift_offset=offset)


def _talos(robot) -> ControllerConfig:
    """TALOS: BRUCE's settings scaled by the model; the weight shift by the stance width; torque limits in the QP.

    The seventh session's observer use (the CoM-wrench stance source, the force feed-forward) as on BRUCE: the
    battery's torso cells (pushes scaled by weight), proposed, 5 -> 9 of 16, swing 4 -> 4 of 4
    (``benchmarks/battery_cells.py talos proposed "|force_feedforward=False;stance_compensation_source='leg'"``).

    Scaled as G1 (lam 2.35, tau 1.53, mu 20.3: docs/robots.md; with :func:`timed_start`) but for
    :func:`width_scaled_start_shift` and
    ``wbc.torque_limit_margin = 0.1`` (the eq-40 torque within 0.9 of the URDF efforts as QP rows).

    Talos stands with its feet 0.17 m apart, 0.19 of its CoM height (BRUCE 0.38, G1 0.34). Scaled by ``lam`` the
    shift's target (0.073 m inside the stance foot's centre) lay 1.2 cm from the middle of the feet, the DCM was
    still at the middle at lift-off, the first step landed 0.305 m from the stance foot (nominal 0.17 m), the
    whole gait stood 13.5 cm to the side and stepping in place (proposed) fell at 5.66 s on a step that came back
    too narrow (measured). With the width-scaled 0.038 m it steps in place for 20 s in all three modes.

    Talos's pushes saturate its hips (the stance hip pitch at its 160 N m for 0.1 s in a backward swing-push cell):
    with the limits in the QP, ``battery --robot talos --short --groups command,torso,swing``, passed for standard /
    com / proposed, goes from commands 1 / 2 / 1 of 9, torso 1 / 1 / 1 of 4, swing 4 / 4 / 0 of 4 to 1 / 2 / 1,
    2 / 3 / 2 and 4 / 4 / 4 (docs/robots.md). On G1 the same option changed no cell but one (standard's swing
    cells 4 -> 3 of 4) and on BRUCE none of proposed's (docs/wbc.md), so they keep it off (it costs about 1.5
    times the WBC solve).
    """
    cfg = box_step_region(robot, timed_start(width_scaled_start_shift(robot, scaled_controller_config(robot))))
    return dataclasses.replace(cfg, wbc=dataclasses.replace(cfg.wbc, torque_limit_margin=0.1))


#: the controller configuration factory of each registered robot (a robot not listed gets
#: :func:`scaled_controller_config`)
ROBOT_TUNINGS = {"bruce": _bruce, "g1": _g1, "talos": _talos}


def controller_config_for(robot) -> ControllerConfig:
    """The controller configuration of a :class:`~momentum_wbc.model.PinocchioRobot` (by its config name)."""
    factory = ROBOT_TUNINGS.get(robot.config.name, scaled_controller_config)
    cfg = factory(robot)
    LOGGER.debug("controller config for %r: %s", robot.config.name, cfg)
    return cfg


__all__ = [
    "REFERENCE_COM_HEIGHT",
    "REFERENCE_MASS",
    "ROBOT_TUNINGS",
    "RobotScale",
    "controller_config_for",
    "robot_scale",
    "scaled_controller_config",
    "sixth_session_compensation",
    "timed_start",
    "width_scaled_start_shift",
]
