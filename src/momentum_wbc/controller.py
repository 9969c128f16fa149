"""``BipedController``: planner + observer + WBC wired at their rates (paper Fig. 2), simulator-free.

One :meth:`BipedController.step` per control tick (the paper: 500 Hz for everything):

1. the robot model is updated at the measured ``(q, v)``;
2. the gait (:class:`~momentum_wbc.planner.GaitScheduler`) decides stance/swing (touchdown by contact after a
   minimum time, or by timeout) and shapes the command (rate limits);
3. the DCM planner (eq 23) re-plans the current swing target and step duration, and the quintic swing
   trajectory (eq 24) is re-planned from the previous reference state, continuous in acceleration;
4. the observer (eqs 6-17) estimates the external forces from the applied torque and the last WBC forces;
5. the WBC QP (eq 39) gives the feed-forward torque (eq 40); the joint PD of eq 41 is added and the result is
   limited to the actuators' limits.

Modes: ``"standard"`` (no estimate), ``"com"`` (the CoM-wrench observer compensates the CoM task: the
literature baseline) and ``"proposed"`` (stance- and swing-leg estimates, both compensated).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ._jit import use_jit
from ._validation import as_scalar, as_vector
from .exceptions import InputError
from .model.base import FEET
from .observer import CoMWrenchObserver, LegMomentumObserver, LegObserverConfig, MomentumObserver, ObserverConfig
from .observer.stance_filter import FirstOrderLowPass
from .planner import DCMStepPlanner, GaitConfig, GaitScheduler, PlannerConfig
from .planner.drift import DCMDriftConfig, DCMDriftEstimator
from .planner.gait import EVENT_STAND, EVENT_START, EVENT_TOUCHDOWN
from .planner.swing import SwingConfig, SwingTrajectory
from .planner.trim import BRUCE_GAIT_TRIM, GaitTrim
from .wbc import CoMReference, TorqueLimiter, WBCConfig, WeightedWBC
from .wbc import _kernels as _wk

LOGGER = logging.getLogger(__name__)

MODES = ("standard", "com", "proposed")
#: ``ControllerConfig.swing_contact_hold`` for a foot whose touchdown needs more than one point [s]
SWING_CONTACT_HOLD = 0.02


#: ``WBCConfig.joint_ranges`` of BRUCE's controller (``ControllerConfig.wbc``): the hip yaws held within +-0.8 rad
#: by the joint-limit task, the mechanical stop being +-pi/2. Every fall of the heading-frame soak went through a
#: hip yaw at its stop, turned there by the QP using the swing leg as a reaction wheel for the base's yaw; the
#: baselines' recoveries from sideways pushes turn both hip yaws by about 0.7 rad. Measured in all three modes
#: (soak of 30 seeds; 240 pushed cells), the model's limits -> +-0.8 rad: standard 9 -> 8 seeds, 185 -> 189 cells;
#: com 9 -> 13, 201 -> 203; proposed 18 -> 22, 223 -> 232. +-0.6 rad gives proposed 25 seeds but costs the
#: baselines 11-12 of 96 walking cells (docs/walking_diagnosis.md, section 23).
BRUCE_JOINT_RANGES: tuple[tuple[str, float, float], ...] = (("hip_yaw_r", -0.8, 0.8), ("hip_yaw_l", -0.8, 0.8))

#: ``WBCConfig.joint_limit_bounds`` of BRUCE's controller: the knees' joint-limit task is a one-sided bound. As a
#: cost the task holds a joint at its zone's inner edge still, and a leg lifted off straight (its knee within
#: 0.15 rad of the straight stop, as after a stance that reached for a lean's foothold) kept its knee at -0.15 rad
#: through the swing: the foot could not lift, dragged and landed short. At the cost each of the soak's 25 falls
#: over 150 seeds came after a knee straighter than -0.3 rad. Measured in all three modes (docs/walking_diagnosis.md,
#: section 26), cost -> knees bounded: soak (proposed, 150 seeds) 125 -> 143; soak seeds 0-29 standard 8 -> 15, com
#: 13 -> 16; 288 pushed cells 233 -> 246, 251 -> 257, 275 -> 282; proposed on boards (seeds 0-49) 148 -> 145 of
#: 150. The hip yaws keep the cost: their hold in the zone damps the baselines' sideways recoveries (a bound on
#: every joint: com's 8 N sideways cells 24 -> 19).
BRUCE_JOINT_LIMIT_BOUNDS: tuple[str, ...] = ("knee_pitch_l", "knee_pitch_r")


def swing_rows_for_yaw(rows, offsets, yaw: float) -> tuple[tuple[int, int], ...]:
    """The swing rows ``rows`` with each lone horizontal row moved to the axis that sees the foot's yaw at ``yaw``.

    ``rows`` are ``(point index in the foot, axis)`` pairs (``WBCConfig.swing_rows``) and ``offsets`` the foot's
    point offsets in the foot frame [m]. The first point tracked in both x and y pins the foot's horizontal
    position; another point tracked in one horizontal axis only sees the yaw through that axis with the gain
    ``|d(world axis)/d yaw|`` of its offset from the first point, ``|L sin|`` or ``|L cos|`` of the foot's yaw:
    the row goes to the other horizontal axis where that gain is larger. The paper's rows (toe x, y, z; heel y,
    z) become toe x, y, z, heel x, z when the foot points closer to +-90 deg than to 0/180; a 6-DoF leg's rows
    (corner 0 x, y, z; corner 1 z; corner 2 y, z) likewise move corner 2 to x. Rows without such a point are
    returned as they are.
    """
    rows = tuple((int(p), int(a)) for p, a in rows)
    pinned = [p for p, a in rows if a == 0 and (p, 1) in rows]
    if not pinned:
        return rows
    p0 = pinned[0]
    c, s = math.cos(yaw), math.sin(yaw)
    out = []
    for p, a in rows:
        if a < 2 and p != p0 and (p, 1 - a) not in rows:
            dx = float(offsets[p][0] - offsets[p0][0])
            dy = float(offsets[p][1] - offsets[p0][1])
            wx, wy = c * dx - s * dy, s * dx + c * dy  # the offset in the world frame
            gain = (abs(wy), abs(wx))  # |d/dyaw| of the world x and y of the offset
            if gain[1 - a] > gain[a]:
                a = 1 - a
        out.append((p, a))
    return tuple(out)


@dataclass
class ControllerConfig:
    """Rates, gait timing and the sub-module configs.

    Attributes:
        dt: control period [s] (paper: 500 Hz).
        com_height: CoM height reference above the stance sole [m] (BRUCE planner: 0.365).
        swing: swing-trajectory configuration (apex 0.035 m, re-planning cut-off 0.05 s as BRUCE). Touchdown
            velocity 0.3 m/s down (``SwingConfig``: 0.05): with the stiff swing task (``wbc``) the foot tracks its
            reference to the millimetre, and on the 1 cm boards it hovered 2-4 mm above a board lower than the
            stance foot's until the 0.1 s timeout (the reference goes on down at the touchdown velocity); the
            late step felled the standard WBC at 3.0 s. At 0.3 m/s the standard and proposed WBC walk the boards
            for 8 s on seeds 1-3 (docs/walking_diagnosis.md).
        gait: the gait scheduler (:mod:`momentum_wbc.planner.gait`): a swing-foot contact ends the step only
            after ``min_contact_fraction`` (0.5) of the planned duration (earlier contacts are the lift-off
            scuffing the ground), a step ends at ``T + timeout_margin`` (0.1 s) without contact, the right foot
            swings first, and the command is clipped to ``max_command`` and rate-limited by
            ``max_command_rate`` (a joystick step becomes a ramp). Its ``step_duration`` is replaced by the
            planner's.
        swing_ground_margin: the swing foot aims this far below the stance foot's ground height [m] (0: at it).
            5 mm was tried against the hovering foot described under ``swing`` and was worse on the boards than
            the faster touchdown velocity (docs/walking_diagnosis.md).
        touchdown_tolerance: before the planned duration is over, a swing-foot contact ends the step only
            when the foot's contact-point centre is within this horizontal distance of the planned foothold
            [m]; a contact farther away is a scuff, typically the trailing toe at lift-off after a long step,
            which ended steps 5 cm after lift-off and felled BRUCE (docs/walking_diagnosis.md). After the
            planned duration any contact ends the step. ``inf`` accepts every contact (the previous rule).
        edge_contact_height: before the planned duration, a swing-foot contact does not end the step when
            every touching point of the foot is more than this above the swing target's ground [m] and another
            point of the foot is still in the air: the foot met a board higher than the ground it aims at with
            one point (a toe on a board's near edge, the heel over the floor). The step goes on, the reference
            keeps descending, and it ends when the second point touches (the foot rests across the edge on both
            points, the stance height from the lower one) or at ``T``. On 2 cm boards a step that ended at the
            toe's contact (0.73 T, median) left the heel to drop 2 cm onto the floor in stance (170-430 N), the
            stance height at the toe's and the DCM up to twice as far from the new stance foot as at a normal
            touchdown: the first event in the last 2 s before 9 of 9 standard, 9 of 10 com and 7 of 8 proposed
            falls (docs/terrain_diagnosis.md, "2 cm boards"). 0.005 m (default): 2 cm boards 2/7/6 of 10 walks
            (standard/com/proposed; inf: 1/0/2). ``inf`` disables it (the rule before).
        start_shift_time: :meth:`BipedController.start_walking` first shifts the standing CoM reference from
            where it stands to ``start_shift_offset`` inside the first stance foot over this time [s] (a
            double-support weight shift, smoothstep), then lifts the first swing foot. Without it the first
            step starts with the DCM between the feet, 7 cm (nominal stance) or more (a stance left by
            :meth:`~BipedController.stop_walking`) from the stance foot; it grows to 0.175 m or more in the
            0.18 s step, past the 0.20 m width bound: the first steps hit the bounds and a restart from a
            0.19 m stance fell (docs/walking_diagnosis.md). 0 lifts off at once (the previous behaviour).
        start_shift_offset: lateral distance of the shifted CoM reference from the stance foot's centre,
            towards the other foot [m]; 0.031 m is the nominal DCM offset ``w / (1 + sigma)`` of eq 22.
        start_dcm_tolerance: finite: the first foot lifts off as soon as the measured DCM is within this
            distance of the shift target along the line between the feet (no farther than
            ``start_shift_offset + start_dcm_tolerance`` from the stance foot's centre) [m], or at
            ``start_shift_timeout``. The CoM lags the smoothstep reference: at the end of the 0.3 s shift
            BRUCE's DCM was 5.3 cm from the stance foot (target 3.1 cm); eq 21 grew that to 9 cm by
            touchdown, the first step went to the 0.20 m width bound and the whole stepping-in-place gait
            sat 4-5 cm to the side for 2 s (docs/walking_diagnosis.md, section 14). The DCM, not the CoM, is
            the state eq 23 plans from, and reaching it while the CoM is still moving keeps the CoM nearer
            the middle. ``inf``: lift off at ``start_shift_time``, the previous rule (G1 and Talos keep it,
            ``momentum_wbc.tuning.timed_start``). Default 0.005 m with ``start_shift_feedforward``: stepping
            in place lifts off 0.09 s into the shift, the first step lands at its nominal place and the CoM
            stays within 1 cm across; walking at 0.2-0.3 m/s the largest distance from the commanded path
            drops from 6.3-6.4 cm (the start's lateral offset, returned over 3 s) to 1.9-3.1 cm
            (docs/walking_diagnosis.md, section 19). At the fourth session's defaults it had cost the 6 N
            forward torso push at 2.0-2.4 s (section 14); at the seventh's it moved the pushes within their
            one-run noise (that push 7 / 8 / 8 -> 5 / 8 / 8 of 8 for standard / com / proposed, the 48 torso
            runs at 3.0-3.44 s 18 / 21 / 38 -> 20 / 21 / 36, the swing grid 47 / 48 / 59 -> 46 / 48 / 60).
        start_shift_timeout: with a finite ``start_dcm_tolerance``, the latest lift-off after
            :meth:`BipedController.start_walking` [s].
        start_shift_feedforward: give the weight shift's CoM reference the smoothstep's velocity and
            acceleration along the line between the feet (default True, with ``start_dcm_tolerance``; False:
            the position alone, the rule before the eighth session).
        path_from_walk_request: the commanded path starts where the CoM stood at
            :meth:`BipedController.start_walking`, not where the weight shift left it at lift-off (up to 3-4 cm
            to the side with the DCM start). Default False: with it the 5 mm board-edge case of
            ``tests/test_terrain.py::test_a_foot_on_a_board_edge_lands_on_both_points`` had one one-point
            touchdown (docs/walking_diagnosis.md, section 14).
        touchdown_min_points: contact points of the swing foot whose switches must close for it to count as
            touching (BRUCE: 1 of its toe and heel; a flat foot with corners can ask for more, momentum_wbc.tuning).
        early_touchdown_points: before the planned duration is over, the points that must touch for the
            contact to end the step (``None``: every point of the foot; at most the foot's points, at least
            ``touchdown_min_points``); after it, ``touchdown_min_points`` do. With one point, a pitched foot's
            first touch ended the step: under an 8 N forward swing-foot push BRUCE's toe touched 1 cm before
            the sole, the WBC loaded the foot at once, and it bounced off the ground for 0.1 s (touch sensors
            at zero from 3.34 to 3.46 s) and the robot fell (docs/walking_diagnosis.md). Default 1 (off): over the
            swing-push cells it measured within one or two cells of the previous rule, and on boards the
            narrower ``edge_contact_height`` rule is what the 2 cm measurements support (requiring both points
            at every touchdown there lost steps down from a board: docs/terrain_diagnosis.md).
        touchdown_grace: ``early_touchdown_points`` apply until this long after the planned duration [s]; later
            (a foot rocking on a board edge), ``touchdown_min_points`` end the step, until the timeout.
        touchdown_height: a swing-foot contact point within this height of the swing target's ground (the
            ground ``swing_target_ground`` picks, in the controller's own state) counts, for the gait's touchdown
            rules only, as a closed switch [m] (not in the paper). Default 0.002 (BRUCE; ``momentum_wbc.tuning``
            scales it with the robot); ``None``: the switches alone (the behaviour before). Foot switches are
            late: a debounced switch reports a touch 3-6 ms after it (``SensorNoiseConfig``), and on the
            simulated sensors that latency alone cost most of the forward-push cells while walking; even on truth
            the switch's one tick cost cells. The joint encoders see the foot at the ground when it gets there
            (docs/walking_diagnosis.md, section 28). On a step down to unseen lower ground the foot counts as
            landed at the target's height, about when the timeout would have ended the step. Its cost (section
            29): on truth 2 mm ends every step 4-6 ms before the touch (the foot descends at about 0.3 m/s), and a
            swing foot pushed 10 N forward lands pitched with its toe alone; over 20 push onsets standard / com /
            proposed walk 45 / 48 / 37 of 60 such pushes, against 60 / 60 / 58 with ``None``. Smaller heights
            (0, 0.5 mm) or waiting for the whole foot gave those back only by losing the torso and sensor-loop
            gains.
        stand_dcm_margin: after :meth:`BipedController.stop_walking`, the gait stands at a touchdown once the
            command has ramped to zero and the DCM is within this distance of the segment joining the feet
            [m]; otherwise it takes another step.
        replan_stop: stop re-planning this long before the planned touchdown [s] (BRUCE: 0.05).
        compensate_stance: mode ``"proposed"`` passes the stance-leg estimate to the CoM task (eq 27); False
            keeps only the swing-leg compensation (an ablation of the paper's method).
        compensate_swing: mode ``"proposed"`` passes the swing-leg estimate to the swing-foot task (eq 33);
            False keeps only the stance-side compensation (the other ablation).
        stance_compensation_source: mode ``"proposed"``: what the CoM task (eq 27) compensates. ``"leg"``
            (the paper): the leg observer's stance-side estimate; ``"com_wrench"`` (default since the seventh
            session, a deliberate change from the paper, docs/design_changes.md): the CoM-wrench observer
            (``com_observer``) run alongside the leg observer, the total external wrench at the CoM, which
            holds a force that is not at one of the leg observer's points (a torso push) as it is; the swing
            estimate of the leg observer still goes through eq 33 and splits the planner's force
            (``force_feedforward``). The leg observer cannot see a force on the base (under a 10 N torso push
            its estimate stays within 1-4 N). Alone the source changes little (torso pushes at 48 onsets: 27
            against 28 walked); with ``force_feedforward`` it is 38 against 31 (docs/walking_diagnosis.md,
            section 18). See also docs/terrain_diagnosis.md.
        stance_compensation_bandwidth: mode ``"proposed"`` with ``stance_compensation_source="leg"``:
            first-order low-pass [rad/s] on the stance-side compensation before the CoM task
            (:mod:`momentum_wbc.observer.stance_filter`); 20 rad/s is the bandwidth of the CoM-wrench
            baseline's observer. 0 (default) passes the 150 rad/s estimate through. Filtered at 20 rad/s the
            proposed controller traversed 6 of 10 board seeds against 7 with the touchdown hold below, and both
            survive 49 of 60 cases of the swing-push grid (docs/terrain_diagnosis.md). The swing-side estimate
            (eq 33) is never filtered.
        stance_touchdown_hold: mode ``"proposed"``: for this long after a foot's switches first touch [s], the
            stance-side compensation of the CoM task is held at its value before the contact. The leg
            observer takes the WBC's forces as the known ground force (eqs 6-8); the landing foot's WBC force
            is zero until the gait switches and the impact (150-190 N for a few ms, median per step) is read
            as a stance-side disturbance of 20-90 N that the observer carries for 20-40 ms at 150 rad/s; fed to
            the CoM task it makes the CoM drift at every step. 40 ms: 7 of 10 seeds on 1 cm boards (20 ms: 1,
            none: 0) and 49/60 on the swing-push grid, but the single default 5 N swing-push run falls at
            4.24 s (it walks without the hold). 0 disables it (before issue #13).
        swing_contact_hold: mode ``"proposed"``: while a switch of the swing foot touches and for this long
            after the last one opened [s], the swing-side compensation of eq 33 is held at its last value from
            before the contact; only touches after the lift-off count (once the foot has been clear of the
            ground for this long in one stretch: a scuff, or the touchdown). The leg observer takes the WBC's
            forces as the ground force (eqs 6-8), zero on a swing foot, so a swing foot that scuffs the ground
            shows the ground's reaction in its estimate, and the 3rd-order estimate carries it for its settling
            time after the switches open (0.06 s at 110 rad/s); eq 33 then compensates the ground's push as an
            external force on a foot in the air, pressing it back into the ground and sideways. On G1 (0.027 s
            scaled) after the 75 N forward swing-foot push of the battery: without it the scuffing foot got
            up to 78 N down and 30 N inwards, landed 5-11 cm inside its target, and proposed fell at all three
            battery onsets; with it all three walk (docs/results.md, "Unitree G1"). 0.04 s walked fewer extra
            onsets on G1. 0 disables it. ``None`` (default): by the touchdown rule,
            :data:`SWING_CONTACT_HOLD` (0.02 s) when ``touchdown_min_points > 1`` (a touch of one or two of
            G1's sole corners late in the swing is a scuff that the swing goes on through) and 0 when one
            point's touch can end the step (BRUCE's line foot: the touches it goes on through are lift-off
            stubs and a toe resting on a board edge while the heel comes down). On BRUCE's 2 cm boards the
            hold there held 0.1-0.4 N (median) and kept out post-contact estimates of 4-6 N (median) and
            walked 83 of 120 runs (seeds 0-39 at 0.1995/0.2/0.2005 m/s) against 98 without; it changed
            nothing measured on BRUCE's swing pushes (docs/terrain_diagnosis.md, last section).
            ``momentum_wbc.tuning`` scales the resolved value with the robot.
        standing_kp, standing_kd: horizontal CoM PD in double support [N/m], [N s/m].
        velocity_integral_gain: per-step integral gain of the commanded velocity against the measured mean
            CoM velocity of each step (heading frame); the planner receives the corrected command. Not in
            the paper: the LIPM of eqs 18-23 puts the CoP at the foot centre, but BRUCE's legs carry 31 % of
            its mass and the moment that lifts and swings them moves the centroidal moment pivot about
            1.2 cm behind the foot centre on average, so that without it the robot walks about 0.15 m/s
            faster than commanded (docs/controller.md). 0 disables it.
        velocity_correction_limit: bound on that correction [m/s].
        path_integral_gain: integral gain on the position error against the commanded path [1/s^2]: the
            controller integrates the shaped command (heading frame, turned by the gait heading) from the
            CoM at lift-off into a path, and at every touchdown adds ``gain * e * T_step`` (``e`` the path
            minus the CoM, heading frame) to the velocity correction. The per-step velocity integral alone is
            a proportional term on this error (about ``velocity_integral_gain / T_step`` = 0.45 1/s), so the
            velocity bias it removes (0.1 m/s stepping in place with the drift shift, 0.25 m/s without) is
            paid for by a standing position error (0.21 m, 0.47 m in 10 s); the integral removes it. Not in
            the paper; 0 disables it.
        path_proportional_gain: proportional gain on the same position error [1/s], added to the planner's
            command at every re-plan (heading frame, within ``velocity_correction_limit``, errors beyond
            ``path_window`` not used), while ``path_proportional_gate`` is open. The per-step velocity and
            path integrals learn the gait's bias (0.1-0.13 m/s forward while stepping in place) over about
            2 s, and the robot walked 13-14 cm away meanwhile; 2.5 1/s (along the heading,
            ``path_proportional_lateral``) brings that to 8-9 cm (docs/walking_diagnosis.md, sections 11 and
            13). Ungated it felled BRUCE under a 6 N forward torso push it otherwise survives. 0 (default)
            disables it: gated and along the heading, the swing-push grid was 53/60 (52 without) and the 6 N
            push survived at 5 of 6 onsets (2-3 without), but with it the standard WBC survives the early 5 N
            swing push that ``test_paper_ordering_under_the_5N_swing_push`` has it fall under, and one plan's
            first foothold of ``test_first_foothold_stays_within_the_swing_foots_reach`` sat 24 mm beyond the
            swing foot's reach (not traced; the command then changes at every re-plan, so the planner rebuilds
            its QP data every tick); walking while turning tracked 2 cm worse.
        path_proportional_gate: the P term acts only while the last completed step's own mean DCM residual
            (``DCMDriftEstimator.last_step``, ``r / omega``) is within this distance of the drift estimate it
            started from [m]: a force the estimate has not learnt shows there first (a 6 N torso push: 4.5 cm
            against 1-1.6 cm between unpushed steps, the lateral residual alternating with the stance side),
            and the gate stays closed while the estimate follows the residual up and back down, two to three
            steps after the push. Without a gate the term pulled the footholds back against the recovery
            from that push and BRUCE fell (docs/walking_diagnosis.md, sections 11 and 13). It is measured
            from the DCM, so it is the same in every mode. ``inf``: no gate.
        path_proportional_lateral: the P term's gain across the heading, as a fraction of
            ``path_proportional_gain`` (default 0: along the heading only). Across (1.0, and 0.4), it felled
            mode ``com`` walking at 0.2 m/s under a constant 3 N sideways torso force with the force
            feed-forward (``tests/test_behaviour.py::test_planner_leans_into_a_known_torso_force``): the
            first step's lateral error (4-5 cm, the weight shift's) had it commanding 0.11 m/s sideways when
            the force came. The sideways cases' path deviation is mostly the sagittal march
            (docs/walking_diagnosis.md, section 14), which the term along the heading removes; along only,
            the 6 N forward torso push was survived at 5 of 6 onsets (3 of 6 with 1.0). With 1.0 the battery's
            command cases track 1-2 cm better, walking while turning most (docs/walking_diagnosis.md).
        gait_trim: the gait's own DCM bias at each commanded speed (:class:`~momentum_wbc.planner.trim.GaitTrim`),
            added to the planner's command and DCM shift every tick; the velocity and path integrals and the
            drift estimate then learn only what it does not hold. Default: BRUCE's
            (:data:`~momentum_wbc.planner.trim.BRUCE_GAIT_TRIM`, what those had learnt after 20 s at -0.2, 0, 0.2
            and 0.3 m/s and turning at 0.5 rad/s); other robots get none (``momentum_wbc.tuning``) until
            calibrated (:func:`momentum_wbc.sim.calibration.calibrate_gait_trim`). Not in the paper. Without it
            the bias (about 3.4 cm of DCM per step forward stepping in place: docs/walking_diagnosis.md,
            section 15) is learnt from zero at every start and after every command change: BRUCE marched 9 cm
            in its first 1.5 s stepping in place, and turning in place at 0.5 rad/s the integrals needed 4 s
            to learn -0.035 m/s across the heading while the CoM went 6 cm from its start (section 19; that
            lateral part's cause is not traced).
        path_window: path errors larger than this are not integrated [m] (a push being recovered).
        velocity_integral_window: steps whose mean velocity differs from the command by more than this are
            not integrated [m/s]: they are a push being recovered, not a bias, and winding the integral up
            on them makes the planner under-step during the recovery.
        wbc: WBC configuration. Default: the paper's values except the swing task, ``kp_swing = 400``,
            ``kd_swing = 40``, ``w_swing = 100`` (paper: 100, 25, 10). At the paper's swing gains BRUCE's foot
            lags its quintic by 1.8 cm (median per step) at mean swing speeds up to 0.6 m/s and by 4-11 cm
            above 1.2 m/s; the lagging foot lands short or scuffs, and a 0 -> 0.3 m/s command falls. With
            these it lags 1.0 cm and 1.5 cm (docs/walking_diagnosis.md). All three modes share them. And the
            joint-limit task (``joint_limit_margin = 0.15`` rad, ``w_joint_limit = 1e4``; not in the paper):
            in fast recovery steps the knee was driven through its straight stop and the leg then reached with
            its hip yaw (docs/walking_diagnosis.md, section 13); the knees' part of it is a one-sided bound
            (``joint_limit_bounds = BRUCE_JOINT_LIMIT_BOUNDS``), so that a knee lifted off straight can bend
            (section 26). And the CoM task's horizontal force rows,
            ``w_com = (50, 50, 100, 5, 5, 5)`` (paper: 5 on fx, fy): the swing weight was raised tenfold over
            the paper's and the horizontal CoM rows with it, which restores the paper's ratio of the two. The
            planner's eqs 20-23 hold only if the WBC realises eq 25's ``rdd = omega^2 (x_c - p_0)``; a line
            foot's CoP cannot carry the swing leg's angular-momentum rate just after lift-off, and the QP pays
            it with the CoM's horizontal force, front-loaded in the step, which moves the DCM forward (2.3 cm
            per step stepping in place at 5, 2.2 at 50, 1.3 at 150, 0.2 at 500). Stepping in place 20 s,
            13.4 -> 10.5 cm (proposed); 150 costs the swing foot's tracking under the 5 N swing push
            (1.2 -> 3.8 cm), 500 falls under the 6 N torso push at every onset (docs/walking_diagnosis.md,
            section 15).
        planner: planner configuration. Default: the paper's (section 4.1) except what BRUCE's legs allow,
            measured on model 0.2.0 (docs/walking_diagnosis.md, section 13): ``t_min = 0.15`` s (paper 0.18), the leg
            reach ``leg_reach = 0.14`` m around the swing hip at touchdown, and ``swing_speed = 2.0`` m/s. And the
            next swing foot's travel ``next_swing_travel = 0.24`` m (eighth session: 10 N forward on the torso
            at 12 onsets, proposed, 6 -> 10 of 12; docs/walking_diagnosis.md, section 19). And the step region:
            ``step_y_max = 0.24`` m (BRUCE's controller: 0.20) with its outer corners cut,
            ``step_y_slope = 0.8`` (the outward width at most ``0.24 - 0.8 |l_x|``: 0.20 m at 5 cm forward,
            0.08 m at the 0.20 m sagittal limit). The box's corner let a recovery step go 0.2 m forward and
            0.18-0.2 m out at ``t_min``; those landed 2.8 cm off (median) and were followed by a step of no
            length. Torso pushes at 24 onsets (10 N forward / backward 0.7 s, 8 N left / right 0.5 s), proposed,
            75 -> 95 of 96 walked (ninth session, docs/walking_diagnosis.md, section 20; the box at 0.24 alone
            78, at 0.20 with the cut 90; a wider box without the cut, ``step_y_max = 0.28``, cost 2 cm boards
            6/10 -> 1/10 in section 13).
        drift: the DCM-drift estimate given to the planner (:mod:`momentum_wbc.planner.drift`): the planner
            sees ``xi + u`` with ``u`` the per-step mean of the DCM motion eq 20 does not explain (a constant
            external force, the legs' swing moment), in every mode. Not in the paper (issue #12's lever
            ``xi_dot = omega (xi - p) + f / (m omega)``); ``DCMDriftConfig(enabled=False)`` is the paper's
            planner. Default limit 0.02 m (``DCMDriftConfig``: 0.15): the estimate is for the slowly varying
            model error (1-2 cm on BRUCE, docs/walking_diagnosis.md sections 14-15); a push's residual, learnt a
            step late and forgotten over 2-3 steps, leaned the footholds into a force that had gone (6 N
            backward on the torso for 0.7 s: -4.9 cm at the release, every mode fell at 4 of 4 onsets; with the
            limit 4 of 4 walk in every mode; torso battery cells 7/6/6 -> 6/5/11 of 16 for standard/com/proposed,
            section 16).
        observer: gains and discretization of the leg momentum observer of mode ``"proposed"``. Default:
            order 3, Butterworth, 150 rad/s, the fastest of {50, 100, 150, 250} rad/s that keeps BRUCE's flat
            walk stable with the estimate compensated; it brings a 5 N swing-foot push within 2 cm (the
            paper's figure) where 50 rad/s lets the foot drift 5 cm. The paper's printed gains read literally
            are 50 s slow (docs/observer.md).
        com_observer: the CoM-wrench observer of mode ``"com"`` (the literature baseline). Default: order 3,
            Butterworth, 20 rad/s: at 50 rad/s and above the compensated baseline falls on flat ground within
            3 s (touch-down transients fed back through the CoM task), at 10 and 20 rad/s it walks; we keep
            the faster of the two so the baseline is as good as we could make it.
        actuation_delay_ticks: control ticks between the state the controller is given and the torque it returns taking
            effect (a loop that reads, estimates, solves and sends within one tick and applies the torque at the next
            tick's start has 1; the simulator's sensor loop, ``ScenarioConfig.actuation_delay_ticks``, has 1 with
            ``estimator="kf"``). With ``d > 0`` the controller predicts the state the torque will act on, tick by tick
            with a constant acceleration each: ``q_{j+1} = q_j (+) (v_j dt + a_j dt^2 / 2)``, ``v_{j+1} = v_j + a_j dt``
            from the measured ``(q_1, v_1)``, ``a_j`` the WBC's generalized accelerations (the QP's ``nu_dot``, mapped
            back by ``T^-1``) of the torques still pending, oldest first; every stage then runs on the predicted state.
            The observers keep their inputs (the last tick's torque and QP forces): on the predicted state those are, to
            first order, the ones that moved it, where on the measured state they are one tick early (their difference
            from the torque that really acted reads as an external force). 0 (default): no prediction, the paper's loop
            and the truth simulations'. Not in the paper (issue #14).
        stance_from_switches: while walking, a stance point whose switch does not touch gets no force in the
            WBC (``WeightedWBC.solve(contact_mask=...)``: eq 38's bounds zeroed, its stance motion task of
            eq 36 kept), so that the QP's forces, and the forces the observer takes as known (eqs 6-8),
            are ones the ground can give; False: every point of the stance foot carries at least ``fz_min``
            (the behaviour before issue #13). See docs/terrain_diagnosis.md.
        swing_target_ground: height of the swing target: ``"lower"`` (default): the lower of the stance
            foot's ground and the swing foot's own lift-off ground, the two heights the robot knows, so that a
            step down from a board lands on time and a step up ends early by contact; ``"stance"``: the
            stance foot's ground (before issue #13), which makes every step down from a board late.
        force_feedforward: lean into the estimated external force (not in the paper; issue #12's lever). A
            constant horizontal force ``f`` on the CoM turns eq 20 into ``xi_dot = omega (xi - (p - d))`` with
            ``d = f / (m omega^2)`` (8.4 cm for 10 N on BRUCE), so the planner is given ``xi + u_f`` with
            ``u_f = d - a``: ``a`` is the part of ``d`` the WBC already pays for by moving the CoP inside the
            stance foot, ``f_c / (m omega^2)`` of the force ``f_c`` the CoM task compensates, clipped to the
            foot's contact-point extent less ``force_feedforward_margin`` (a line foot: along its length
            only). ``f`` is the CoM-wrench observer's force (``com_observer``): mode ``"com"`` has it; mode
            ``"proposed"`` runs it alongside the leg observer and subtracts the leg observer's swing-foot force
            (eq 33 compensates that one, and it ends at touchdown). Mode ``"standard"`` has no estimate and no
            feed-forward. The DCM-drift estimate (``drift``) then learns only what ``u_f`` does not explain.
            ``None`` (default since the seventh session; docs/walking_diagnosis.md, section 18): on in mode
            ``"proposed"``, off in ``"com"``. BRUCE walking 0.2 m/s under 10 N forward / backward for 0.7 s and
            8 N left / right for 0.5 s, 12 onsets each (48 runs), walked standard 18, proposed 28 -> 38 (10 N
            forward 0 -> 8 of 12), and com 21 -> 34, but com's swing-push grid fell from 48 to 35 of 60 and its
            soak from 1 to 0 of 5 seeds: it cannot tell a swing-foot force, which ends at touchdown, from a
            torso force, and leans into both. So the literature baseline keeps its planner as it was; proposed,
            whose leg observer takes the swing-foot force out, keeps its grid (59/60). Before the matched filter
            below proposed's grid lost 12 cells (48/60) and the option was off in every mode.
        force_feedforward_margin: margin inside the foot's contact points for the CoP part ``a`` [m].
        force_feedforward_limit: bound on each heading-frame component of ``u_f`` [m] (0.15 m: 18 N on BRUCE).
        force_feedforward_matched: mode ``"proposed"``: pass the leg observer's estimates (150 rad/s) through
            the CoM-wrench observer's own transfer function (a :class:`MomentumObserver` of the same gains fed
            the estimate as its disturbance) before they are subtracted from, or compared with, the CoM-wrench
            force, so that ``u_f`` is a difference of two equally filtered forces. Unmatched, the swing
            estimate's fast transients went straight into the footholds (``u_f`` along x swung 0 -> 5 cm
            within 40 ms with no force along x) and the swing-push grid lost 12 cells.
        force_feedforward_lateral: lean across the heading too. ``None`` (default): in mode ``"com"`` yes, in
            ``"proposed"`` no, each mode's better of the two at 48 torso-push runs (com 34 with against 27
            without; proposed 32 with against 38 without). Across a line foot the lean puts the DCM beyond the
            stance foot's outer side under the force, and when the force ends the next swing foot is on the
            inner side and cannot cross to catch it (measured: 8 N right, released with the DCM 5 cm outside
            the left stance foot, the following steps at the 0.20 m width bound). Mode ``"com"`` has no eq 33:
            proposed without it (``compensate_swing=False``) gains from the lateral lean as com does (left /
            right of 12: 5 / 7 -> 9 / 10), with it loses (10 / 10 -> 7 / 7); that interaction is not traced.
        ankle_dcm_gain: the CoM task's CoP inside the stance foot follows the DCM error (not in the paper; issue
            #12). The walking CoM reference is the LIPM about the stance foot's centre (eq 18), so the foot's
            length is used only by the compensated force. With a gain ``G > 0`` the reference's CoP moves to
            ``p_0 + delta``, ``delta = G (xi + u - xi_nom(t))`` in the stance foot's frame, clipped to the
            contact-point extent less ``force_feedforward_margin`` and less the part the compensated force
            takes (``a`` of ``force_feedforward``). ``xi + u`` is the DCM the planner is given and ``xi_nom(t) =
            p_0 + b_nom e^{omega t}`` the nominal gait's DCM (eq 22's offset ``b_nom`` of this step). ``G = 1
            + k / omega`` makes the error decay at rate ``k`` while the CoP is inside the foot (the ankle
            strategy of DCM tracking) and leaves the planner to step for the rest. 0 (default): off.
        ankle_dcm_reference: the error ``ankle_dcm_gain`` acts on: ``"nominal"`` (above) or ``"plan"``: the
            step plan's DCM-offset residual ``b_1 - R_1 b_nom`` (eq 23's first offset against its nominal) turned
            into the CoP shift that removes it by the planned touchdown, ``(b_1 - R_1 b_nom) / (e^{omega tau} -
            1)`` with ``tau`` the time left; with eq 23's weights (``W_b`` 100 against ``W_l`` 1) the residual
            is non-zero mostly where a bound of the plan binds.
        observer_contact_gate: the observers' ground forces (the WBC's, as in the paper: no force sensor) are
            zero at the contact points whose switches were open at both ends of the period (not in the paper;
            issue #12). The paper's observers take the QP's forces as applied; when a loaded stance foot
            bounces, the force that did not act reads as an external force on the CoM (-40 N within 0.1 s in
            the soak's seed 16, docs/walking_diagnosis.md, section 24) and the CoM task and the planner act on
            it. False (default): the paper's.
        leg_observer: the leg observer's points and formulation (its ``observer`` field is replaced by
            ``observer`` above). Default ``formulation="exact"``: the joint rows of the full generalized
            momentum, which cost the same as eq 5's decoupled leg momentum and do not see the base's rotation
            as a disturbance (docs/observer.md: 3.6 N of spurious swing force at 6 rad/s with "paper").
    """

    dt: float = 0.002
    com_height: float = 0.365
    gait: GaitConfig = field(default_factory=lambda: GaitConfig(first_swing="right", timeout_margin=0.1))
    swing_ground_margin: float = 0.0
    touchdown_tolerance: float = 0.05
    edge_contact_height: float = 0.005
    stand_dcm_margin: float = 0.04
    touchdown_min_points: int = 1
    early_touchdown_points: int | None = 1
    touchdown_grace: float = 0.0
    touchdown_height: float | None = 0.002
    start_shift_time: float = 0.3
    start_shift_offset: float = 0.031
    start_dcm_tolerance: float = 0.005
    start_shift_timeout: float = 1.0
    start_shift_feedforward: bool = True
    path_from_walk_request: bool = False
    replan_stop: float = 0.05
    swing: SwingConfig = field(default_factory=lambda: SwingConfig(touchdown_velocity=(0.0, 0.0, -0.3)))
    velocity_integral_gain: float = 0.1
    velocity_integral_window: float = 0.25
    velocity_correction_limit: float = 0.3
    path_integral_gain: float = 0.3
    path_window: float = 0.15
    path_proportional_gain: float = 0.0
    path_proportional_gate: float = 0.025
    path_proportional_lateral: float = 0.0
    gait_trim: GaitTrim = field(default_factory=lambda: BRUCE_GAIT_TRIM)
    compensate_stance: bool = True
    compensate_swing: bool = True
    stance_compensation_source: str = "com_wrench"
    stance_compensation_bandwidth: float = 0.0
    stance_touchdown_hold: float = 0.04
    swing_contact_hold: float | None = None
    stance_from_switches: bool = False
    actuation_delay_ticks: int = 0
    force_feedforward: bool | None = None
    force_feedforward_margin: float = 0.01
    force_feedforward_limit: float = 0.15
    force_feedforward_matched: bool = True
    force_feedforward_lateral: bool | None = None
    ankle_dcm_gain: float = 0.0
    ankle_dcm_reference: str = "nominal"
    observer_contact_gate: bool = False
    swing_target_ground: str = "lower"
    standing_kp: float = 100.0
    standing_kd: float = 50.0
    wbc: WBCConfig = field(
        default_factory=lambda: WBCConfig(
            kp_swing=400.0,
            kd_swing=40.0,
            w_swing=100.0,
            joint_limit_margin=0.15,
            joint_ranges=BRUCE_JOINT_RANGES,
            joint_limit_bounds=BRUCE_JOINT_LIMIT_BOUNDS,
            w_joint_limit=1e4,
            w_com=np.array((50.0, 50.0, 100.0, 5.0, 5.0, 5.0)),
        )
    )
    planner: PlannerConfig = field(
        default_factory=lambda: PlannerConfig(
            t_min=0.15, leg_reach=0.14, swing_speed=2.0, next_swing_travel=0.24, step_y_max=0.24, step_y_slope=0.8
        )
    )
    drift: DCMDriftConfig = field(default_factory=lambda: DCMDriftConfig(limit=0.02))
    observer: ObserverConfig = field(default_factory=lambda: ObserverConfig(bandwidth=150.0))
    com_observer: ObserverConfig = field(default_factory=lambda: ObserverConfig(bandwidth=20.0))
    leg_observer: LegObserverConfig = field(default_factory=lambda: LegObserverConfig(formulation="exact"))


def resolve_swing_contact_hold(config: ControllerConfig, scale: float = 1.0) -> float:
    """``config.swing_contact_hold`` [s]; ``None`` resolves by the touchdown rule (``ControllerConfig``).

    ``scale`` multiplies the default (:data:`SWING_CONTACT_HOLD`), the robot's time scale in
    ``momentum_wbc.tuning``; a value set explicitly is returned as it is.
    """
    hold = config.swing_contact_hold
    if hold is None:
        return SWING_CONTACT_HOLD * scale if config.touchdown_min_points > 1 else 0.0
    return float(hold)


class BipedController:
    """The paper's framework behind one ``step`` call.

    Args:
        robot: a :class:`~momentum_wbc.model.PinocchioRobot` (updated in place every tick).
        mode: ``"standard"``, ``"com"`` or ``"proposed"``.
        config: :class:`ControllerConfig`; None: the robot's own, :func:`momentum_wbc.tuning.controller_config_for`
            (BRUCE: ``ControllerConfig()``; another robot: BRUCE's scaled to it, whose ``wbc.joint_ranges`` then
            name none of BRUCE's joints).
        jit: compiled kernels in the tick (None: when Numba is available, see :mod:`momentum_wbc._jit`);
            passed to the WBC, planner, swing trajectory, observers and torque limiter; False keeps every stage
            the controller builds on the NumPy path (the robot model has its own ``jit`` option).
    """

    def __init__(self, robot, mode: str = "proposed", config: ControllerConfig | None = None, *,
                 jit: bool | None = None):  # fmt: skip
        if mode not in MODES:
            raise InputError(f"mode={mode!r} but must be one of {MODES}")
        if config is None:
            from .tuning import controller_config_for  # tuning imports this module

            config = controller_config_for(robot)
        h_td = config.touchdown_height
        ok = isinstance(h_td, int | float) and not isinstance(h_td, bool) and math.isfinite(h_td) and h_td >= 0.0
        if h_td is not None and not ok:
            raise InputError(f"touchdown_height={h_td!r} but must be None or a finite height >= 0 [m]")
        if config.swing_target_ground not in ("lower", "stance"):
            raise InputError("swing_target_ground must be 'lower' or 'stance'")
        if config.stance_compensation_source not in ("leg", "com_wrench"):
            raise InputError("stance_compensation_source must be 'leg' or 'com_wrench'")
        if config.ankle_dcm_reference not in ("nominal", "plan"):
            raise InputError(f"ankle_dcm_reference={config.ankle_dcm_reference!r} but must be 'nominal' or 'plan'")
        if not (math.isfinite(config.ankle_dcm_gain) and config.ankle_dcm_gain >= 0.0):
            raise InputError(f"ankle_dcm_gain={config.ankle_dcm_gain!r} but must be a finite gain >= 0")
        delay = config.actuation_delay_ticks
        if isinstance(delay, bool) or not isinstance(delay, int | np.integer) or delay < 0:
            raise InputError(f"actuation_delay_ticks={delay!r} but must be an int >= 0")
        self.robot = robot
        self.mode = mode
        self.config = config
        cfg = self.config
        self._jit = use_jit(jit)
        self.wbc = WeightedWBC(robot, cfg.wbc, jit=jit)
        #: per foot, its contact points' offsets in the foot frame [m] (the swing rows' yaw gains)
        self._point_offsets = [
            np.array([robot.config.contact_points[int(i)].offset for i in robot.foot_point_index[f]], dtype=float)
            for f in range(2)
        ]
        self.planner = DCMStepPlanner(cfg.planner, jit=jit)
        self.omega = cfg.planner.omega
        self.limiter = TorqueLimiter(robot.torque_limits, robot.coupled_torque_limits, jit=jit)
        self.swing = SwingTrajectory(cfg.swing, jit=jit)
        self.drift = DCMDriftEstimator(self.omega, cfg.dt, cfg.drift)
        #: the gait: phases, touchdowns, command shaping, and the current step's foothold and heading
        self.gait = GaitScheduler(dataclasses.replace(cfg.gait, step_duration=cfg.planner.step_duration))
        self.leg_observer = None
        self.com_observer = None
        self._stance_filter = None
        self._foot_contact_prev = np.zeros(2, dtype=bool)
        self._hold_until = -1.0
        self._tau_st_held = None
        self._sw_hold_side: str | None = None  # config.swing_contact_hold: the swing side the hold belongs to
        self._sw_hold_until = -1.0
        self._sw_clear_since = math.inf  # the swing foot's switches have all been open since then [s]
        self._sw_lifted = False  # the swing foot has been clear for swing_contact_hold in one stretch this step
        self._tau_sw_clean: np.ndarray | None = None  # the last swing compensation formed clear of the ground
        #: ``config.swing_contact_hold`` resolved [s] (``None``: by ``touchdown_min_points``)
        self.swing_contact_hold = resolve_swing_contact_hold(cfg)
        ff = cfg.force_feedforward
        #: ``config.force_feedforward`` resolved (``None``: on in mode ``"proposed"``, off in ``"com"``)
        self.force_feedforward = (mode == "proposed") if ff is None else bool(ff)
        if mode == "proposed":
            leg_cfg = dataclasses.replace(cfg.leg_observer, observer=cfg.observer)
            self.leg_observer = LegMomentumObserver(robot, cfg.dt, leg_cfg, jit=jit)
            if cfg.stance_compensation_source == "com_wrench" or self.force_feedforward:
                self.com_observer = CoMWrenchObserver.for_robot(robot, cfg.dt, cfg.com_observer, jit=jit)
            if cfg.stance_compensation_source != "com_wrench" and cfg.stance_compensation_bandwidth > 0:
                self._stance_filter = FirstOrderLowPass(cfg.stance_compensation_bandwidth, cfg.dt, robot.nv)
        elif mode == "com":
            self.com_observer = CoMWrenchObserver.for_robot(robot, cfg.dt, cfg.com_observer, jit=jit)
        #: the planner's force feed-forward ``u_f`` (world x, y) [m] (``config.force_feedforward``)
        self.force_shift = (0.0, 0.0)
        self._lift_off_xy: tuple[float, float] | None = None  # the swing foot's lift-off point (world x, y)
        self._f_plan: tuple[float, float] | None = None  # the CoM-wrench observer's force (world x, y) [N]
        self._f_comp = (0.0, 0.0)  # the force the CoM task compensates (world x, y) [N]
        self._f_stance = (0.0, 0.0)  # the CoM task's compensation as applied last tick (world x, y) [N]
        self.cop_shift = (0.0, 0.0)  # config.ankle_dcm_gain: the CoM reference's CoP shift (world x, y) [m]
        self._ff_k = 1.0 / (robot.mass * self.omega**2)
        lat = cfg.force_feedforward_lateral
        self._ff_lateral = (mode == "com") if lat is None else bool(lat)  # config.force_feedforward_lateral
        self._ff_match = None  # config.force_feedforward_matched: the leg estimates through com_observer's filter
        if mode == "proposed" and self.force_feedforward and cfg.force_feedforward_matched:
            k = cfg.com_observer.resolve_gains(6)[:, [0, 1, 0, 1]]
            self._ff_match = MomentumObserver(k, cfg.dt, 4, quadrature=cfg.com_observer.quadrature, jit=self._jit)
            self._ff_zero4 = np.zeros(4)
            self._ff_in = np.zeros(4)  # the leg estimates fed to it each tick (-swing x, y, -stance x, y)
        #: velocity correction added to the planner's command (heading frame, vx and vy) [m/s]
        self.velocity_correction = np.zeros(2)
        self._velocity_integral = np.zeros(2)
        #: the commanded path (world x, y) the CoM should follow while walking [m], None before walking
        self.path: np.ndarray | None = None
        self._path_integral = np.zeros(2)
        self._trim_key: tuple | None = None  # the command config.gait_trim was last evaluated at
        self._trim = (0.0, 0.0, 0.0)
        self._path_p_open = True  # config.path_proportional_gate: no push seen in the last step's DCM residual
        self._td_com = None
        self._td_time = 0.0
        self._drift_heading = 0.0  # the gait heading at the drift estimate's last touchdown [rad]
        self._td_heading = 0.0  # the gait heading at _td_time [rad]
        self._cmd_heading = 0.0  # the shaped yaw-rate command integrated in time since the lift-off [rad]
        self._tau_prev = np.zeros(robot.nj)
        self._forces_prev = np.zeros((robot.n_points, 3))
        self._contacts_prev = np.ones(robot.n_points, dtype=bool)  # config.observer_contact_gate
        self._kin_ground: float | None = None  # config.touchdown_height: the ground of this tick's kinematic touch
        # config.actuation_delay_ticks: the generalized accelerations of the torques still pending, oldest first
        self._pending_acc = [np.zeros(robot.nv) for _ in range(int(self.config.actuation_delay_ticks))]
        self._initialized = False
        self._shift: tuple[float, np.ndarray, np.ndarray] | None = None  # (start time, from, to) of the weight shift
        self._shift_dir = (0.0, 0.0)  # unit vector from the first stance foot to the other foot (world x, y)
        self._t_last = -math.inf
        # Constants of the hot path: contact-point offsets (foot frame) per foot, the contact-point centre of a
        # foot (foot frame) and the stance masks.
        offsets = np.array([c.offset for c in robot.config.contact_points], dtype=float).reshape(-1, 3)
        self._foot_offsets = [offsets[idx] for idx in robot.foot_point_index]
        idx0 = robot.foot_point_index[0]
        self._foot_center_offset = np.mean([robot.config.contact_points[k].offset for k in idx0], axis=0)
        self._stance_masks = [robot.point_foot == foot for foot in range(len(FEET))]
        self._foot_points = [tuple(int(i) for i in idx) for idx in robot.foot_point_index]
        rel = self._foot_offsets[0] - self._foot_offsets[0].mean(axis=0)
        m = self.config.force_feedforward_margin
        self._cop_half = (max(0.0, float(np.ptp(rel[:, 0])) / 2 - m), max(0.0, float(np.ptp(rel[:, 1])) / 2 - m))
        self._foot_offset_tuples = [tuple(tuple(float(x) for x in o) for o in offs) for offs in self._foot_offsets]
        self._foot_center_tuple = tuple(float(x) for x in self._foot_center_offset)
        self._zero3 = np.zeros(3)
        self._zero3.setflags(write=False)  # shared by the CoM references: the WBC only reads them
        self.ticks = 0
        self.qp_failures = 0
        self.last_plan = None

    # ------------------------------------------------------------------ gait
    def start_walking(self, t: float) -> None:
        """Leave double-support standing and start stepping now (first swing: ``config.gait.first_swing``)."""
        g = self.gait
        if g.walking or self._shift is not None:
            return
        t = float(t)
        if self.config.start_shift_time > 0.0 and self._initialized:
            robot = self.robot
            st = 1 - FEET.index(self.config.gait.first_swing)
            stance, other = self._foot_center(st)[:2], self._foot_center(1 - st)[:2]
            d = other - stance
            n = float(np.linalg.norm(d))
            target = stance + (d / n) * min(self.config.start_shift_offset, 0.5 * n) if n > 1e-9 else stance
            self._shift_dir = (float(d[0] / n), float(d[1] / n)) if n > 1e-9 else (0.0, 0.0)
            self._shift = (t, robot.com[:2].copy(), target)
            return
        self._lift_off(t)

    def _shift_done(self, t: float) -> bool:
        """The weight shift is over: ``start_shift_time`` passed and the DCM reached the target (or timeout)."""
        cfg = self.config
        t_s, _, target = self._shift
        if not math.isfinite(cfg.start_dcm_tolerance):
            return t - t_s >= cfg.start_shift_time
        if t - t_s >= cfg.start_shift_timeout:
            return True
        robot = self.robot
        st = 1 - FEET.index(cfg.gait.first_swing)
        stance = self._foot_center(st)[:2]
        d = self._foot_center(1 - st)[:2] - stance
        n = float(np.linalg.norm(d))
        if n < 1e-9:
            return True
        xi = robot.com[:2] + robot.vcom[:2] / self.omega
        # the DCM's distance from the stance foot towards the other foot, against the target's
        reach = float(np.dot(xi - stance, d)) / n
        return reach <= float(np.dot(target - stance, d)) / n + cfg.start_dcm_tolerance

    def _lift_off(self, t: float) -> None:
        """Start the gait's first step at ``t``."""
        g = self.gait
        # The commanded path starts where the CoM stood when the walk was asked for, not where the weight shift
        # left it (up to 3-4 cm to the side): the shift is part of walking in place, not a path error to undo.
        use_request = self.config.path_from_walk_request and self._shift is not None
        origin = self._shift[1] if use_request else self.robot.com[:2]
        self._shift = None
        g.start()
        self.drift.reset()
        self._drift_heading = g.heading
        self._cmd_heading = g.heading
        self._path_p_open = True
        self._td_com = None
        self.path = np.array(origin, dtype=float)
        if g.advance(t, True, True) == EVENT_START:
            self._begin_step(t)

    def stop_walking(self) -> None:
        """Return to double-support standing.

        The command ramps to zero, then the gait stands at a touchdown with the DCM over the feet
        (``config.stand_dcm_margin``).
        """
        self.gait.stop()

    def _dcm_over_support(self) -> bool:
        """True when the DCM is within ``stand_dcm_margin`` of the segment joining the two feet's centres."""
        robot = self.robot
        xi = robot.com[:2] + robot.vcom[:2] / self.omega
        a, b = self._foot_center(0)[:2], self._foot_center(1)[:2]
        ab = b - a
        s = float(np.clip(np.dot(xi - a, ab) / max(float(np.dot(ab, ab)), 1e-12), 0.0, 1.0))
        return float(np.linalg.norm(xi - (a + s * ab))) <= self.config.stand_dcm_margin

    def _foot_center(self, foot: int) -> np.ndarray:
        idx = self.robot.foot_point_index[foot]
        return self.robot.point_pos[idx].mean(axis=0)

    def _foot_yaw(self, foot: int) -> float:
        R = self.robot.foot_rot[foot]
        return math.atan2(R[1, 0], R[0, 0])

    def _begin_step(self, t: float, touched: bool = True) -> None:
        g, robot = self.gait, self.robot
        st = FEET.index(g.stance_side)
        sw = 1 - st
        ground_z = g.stance_anchor[2]
        g.swing_ground = float(ground_z)
        g.stance_anchor = self._foot_center(st).copy()
        # Ground height: the lowest point of the foot (a toe-first touchdown leaves the heel up); after a
        # time-out the new stance foot is still in the air, so the known ground height is kept.
        idx = robot.foot_point_index[st]
        g.stance_anchor[2] = float(robot.point_pos[idx, 2].min()) if touched else ground_z
        if touched and self._kin_ground is not None:  # config.touchdown_height: landed by the encoders alone
            g.stance_anchor[2] = min(float(g.stance_anchor[2]), self._kin_ground)
        g.target = self._foot_center(sw)[:2].copy()
        g.target_yaw = self._foot_yaw(sw)
        self._lift_off_xy = (float(g.target[0]), float(g.target[1]))
        self.planner.set_swing_origin(g.target)  # the lift-off point bounds the foot's reach
        # A lone horizontal row of a second point sees the foot's yaw only while the foot points along that row's
        # axis' normal: towards +-90 deg of heading it moves to the other axis (turning in place, BRUCE's right
        # hip yaw otherwise drifted to its -pi/2 limit by 5 s, and G1's feet lagged the heading by 24-90 deg from
        # 270 deg on and it fell: docs/walking_diagnosis.md, docs/results.md).
        self.wbc.set_swing_rows(swing_rows_for_yaw(self.config.wbc.swing_rows, self._point_offsets[sw], g.heading))
        p = robot.foot_pos[sw]
        self.swing.start(t, p, np.array(self._foot_target()), t + g.T)

    def _target_ground(self) -> float:
        """The ground height the swing target is built on (``config.swing_target_ground``), without its margin."""
        g = self.gait
        ground = float(g.stance_anchor[2])
        return min(ground, g.swing_ground) if self.config.swing_target_ground == "lower" else ground

    def _foot_target(self) -> tuple[float, float, float]:
        """Foot-frame target such that the foot's contact-point centre lands on the planned foothold."""
        g = self.gait
        cx, cy, cz = self._foot_center_tuple
        c, s = math.cos(g.target_yaw), math.sin(g.target_yaw)
        ground = self._target_ground()
        return (
            float(g.target[0]) - (c * cx - s * cy),
            float(g.target[1]) - (s * cx + c * cy),
            ground - self.config.swing_ground_margin - cz,
        )

    def _gait_update(self, t: float, contacts: np.ndarray, cmd: tuple[float, float, float]) -> int:
        """Advance the gait to ``t`` and start the next step at a touchdown; return the gait event.

        While standing the gait's command target is zero (a command given before :meth:`start_walking` does
        not ramp up in place); while walking it is ``cmd``, which the gait clips and rate-limits.
        """
        g = self.gait
        if t < self._t_last:
            raise InputError(f"t={t} is before the previous tick's {self._t_last}: time must not go back")
        self._t_last = t
        if not g.walking:
            self._kin_ground = None
            if self._shift is not None and self._shift_done(t):
                self._lift_off(t)
                return EVENT_START
            g.set_command(0.0, 0.0, 0.0)
            return g.advance(t, True, True)
        g.set_command(*cmd)
        fp = self._foot_points
        n_min = self.config.touchdown_min_points
        sw = g.swing_side
        if self.config.touchdown_height is not None and sw is not None:
            contacts = self._kinematic_touch(contacts, sw)
        t_in = t - g.step_start
        early = t_in < g.T
        n_r, n_l = sum(bool(contacts[i]) for i in fp[0]), sum(bool(contacts[i]) for i in fp[1])
        if t_in < g.T + self.config.touchdown_grace and sw is not None:
            # before the planned touchdown the swing foot must be down on its points (early_touchdown_points)
            n_early = self.config.early_touchdown_points
            n_sw = len(fp[0 if sw == "right" else 1])
            need = max(n_min, n_sw if n_early is None else min(int(n_early), n_sw))
            right = n_r >= (need if sw == "right" else n_min)
            left = n_l >= (need if sw == "left" else n_min)
        else:
            right, left = n_r >= n_min, n_l >= n_min
        if (right if sw == "right" else left) and early:
            # Before the planned touchdown, a contact away from the foothold is a scuff, not a landing, and so
            # is a board edge under one point of a foot whose other point is still over lower ground.
            c = self._foot_center(0 if sw == "right" else 1)
            dx, dy = float(c[0]) - float(g.target[0]), float(c[1]) - float(g.target[1])
            if dx * dx + dy * dy > self.config.touchdown_tolerance**2 or self._on_edge_above_target(contacts):
                if sw == "right":
                    right = False
                else:
                    left = False
        ready = self._dcm_over_support() if g.stop_requested else True
        event = g.advance(t, right, left, ready)
        if event == EVENT_TOUCHDOWN or event == EVENT_STAND:
            # The gait heading is the shaped yaw-rate command integrated in time. It was the landed foot's
            # planned yaw, which eq 23 advances by yaw_rate * T_nom per step whatever the step lasts: steps of
            # 0.23 s for T_nom 0.24 s turned BRUCE 4 % faster than commanded, and the controller's own path
            # (integrated along that heading) left the commanded arc by 10 cm in 20 s (docs/walking_diagnosis.md,
            # section 19).
            # Never more than a yaw step from the landed foot, whose yaw eq 23 bounds (max_yaw_step).
            lead = self.config.planner.max_yaw_step
            g.heading = g.target_yaw + min(max(self._cmd_heading - g.target_yaw, -lead), lead)
            self._cmd_heading = g.heading
            self._update_velocity_correction(t, g.command)
            self.drift.rotate(g.heading - self._drift_heading)  # the drift lives in the heading frame
            self._drift_heading = g.heading
            u_before = self.drift.u
            self.drift.last_step = None
            self.drift.touchdown()
            self._update_path_gate(u_before)
            if event == EVENT_TOUCHDOWN:
                self._begin_step(t, right if sw == "right" else left)
            else:
                self._td_com = None
        return event

    def _kinematic_touch(self, contacts: np.ndarray, sw: str) -> np.ndarray:
        """``config.touchdown_height``: ``contacts`` with the swing foot's points near its target ground closed.

        The ground is the one the swing target is built on (``_foot_target`` without its margin), taken relative
        to the stance foot's lowest point now, so that a drift of the state's height over the step (the
        estimator's) cancels; a point counts when it is at most ``touchdown_height`` above it, and only while none
        of the swing foot's switches is closed (then the switches decide, as before). For the gait only: the
        observers and the WBC keep the switches. A step ended by this rule alone sets its ground height to that
        ground, not to the landed points' (up to ``touchdown_height`` above it: the ground would climb step by
        step).
        """
        g, robot = self.gait, self.robot
        ground = self._target_ground()
        st_idx = robot.foot_point_index[1 if sw == "right" else 0]
        ground += float(robot.point_pos[st_idx, 2].min()) - float(g.stance_anchor[2])
        idx = robot.foot_point_index[0 if sw == "right" else 1]
        self._kin_ground = None
        near = robot.point_pos[idx, 2] <= ground + self.config.touchdown_height
        if not near.any() or contacts[idx].any():
            return contacts
        self._kin_ground = ground
        out = contacts.copy()
        out[idx[near]] = True
        return out

    def _update_path_gate(self, u_before: tuple[float, float]) -> None:
        """``config.path_proportional_gate``: open the path P term after a step whose DCM residual was usual.

        A step whose own mean residual (``DCMDriftEstimator.last_step``) differs from the drift estimate it
        started with by more than the gate met a force the estimate did not know (a push), and so does a step
        after it until the estimate has followed the residual back: the P term is closed meanwhile. Steps the
        estimate does not use (the first, a very short one) leave the gate as it was.
        """
        last = self.drift.last_step
        if last is None:
            return
        dx, dy = last[0] - u_before[0], last[1] - u_before[1]
        self._path_p_open = dx * dx + dy * dy <= self.config.path_proportional_gate**2

    def _on_edge_above_target(self, contacts: np.ndarray) -> bool:
        """``ControllerConfig.edge_contact_height``: the swing foot touches only with points above its target.

        True when some of the swing foot's points touch, all of those are more than ``edge_contact_height``
        above the swing target's ground, and at least one point of the foot does not touch: the foot met a
        board higher than the ground it aims at with one point (toe on a board's near edge, heel over the
        floor), and the rest of the foot is still coming down.
        """
        tol = self.config.edge_contact_height
        if not math.isfinite(tol):
            return False
        g, robot = self.gait, self.robot
        rows = self._foot_points[0 if g.swing_side == "right" else 1]
        ground = self._target_ground()
        ground -= self.config.swing_ground_margin
        touching = [i for i in rows if contacts[i]]
        if not touching or len(touching) == len(rows):
            return False
        return all(float(robot.point_pos[i, 2]) > ground + tol for i in touching)

    def _update_velocity_correction(self, t: float, cmd) -> None:
        """Per-step integral of (commanded - measured mean step velocity), heading frame."""
        cfg, robot = self.config, self.robot
        if self._td_com is not None and t - self._td_time > 1e-3 and cfg.velocity_integral_gain > 0:
            v = (robot.com[:2] - self._td_com) / (t - self._td_time)
            # The step's chord lies along the heading at mid-step: in the step's end heading a walk on an arc
            # reads a false lateral error of v * dpsi / 2 every step (0.007 m/s at 0.2 m/s, 0.3 rad/s), which the
            # integral summed to a 0.02-0.03 m/s lateral correction and a 10 cm deviation from the arc.
            h_mid = 0.5 * (self.gait.heading + self._td_heading)
            cm, sm = math.cos(h_mid), math.sin(h_mid)
            v_h = np.array([cm * v[0] + sm * v[1], -sm * v[0] + cm * v[1]])
            c, s = math.cos(self.gait.heading), math.sin(self.gait.heading)
            err = np.asarray(cmd[:2]) - v_h
            if np.all(np.abs(err) <= cfg.velocity_integral_window):
                self._velocity_integral += err
            lim = cfg.velocity_correction_limit
            if self.path is not None and cfg.path_integral_gain > 0.0:
                e = self.path - robot.com[:2]
                e_h = np.array([c * e[0] + s * e[1], -s * e[0] + c * e[1]])
                if np.all(np.abs(e_h) <= cfg.path_window):
                    self._path_integral += cfg.path_integral_gain * (t - self._td_time) * e_h
                    np.clip(self._path_integral, -lim, lim, out=self._path_integral)
            total = cfg.velocity_integral_gain * self._velocity_integral + self._path_integral
            self.velocity_correction = np.clip(total, -lim, lim)
            # anti-windup: the velocity integral keeps what the bound leaves after the path integral
            self._velocity_integral = (self.velocity_correction - self._path_integral) / cfg.velocity_integral_gain
        self._td_com = robot.com[:2].copy()
        self._td_time = t
        self._td_heading = self.gait.heading

    def _touchdown_hold(self, t: float, contacts: np.ndarray, tau_st: np.ndarray) -> np.ndarray:
        """``ControllerConfig.stance_touchdown_hold``: the stance compensation held through a touchdown impact.

        A foot whose switches go from none touching to any touching starts a hold of ``stance_touchdown_hold``
        seconds, during which the value of the tick before the contact is returned.
        """
        feet = np.array([contacts[list(idx)].any() for idx in self._foot_points])
        new_contact = bool((feet & ~self._foot_contact_prev).any())
        self._foot_contact_prev = feet
        if new_contact and self._tau_st_held is not None and t >= self._hold_until:
            self._hold_until = t + self.config.stance_touchdown_hold
        if t < self._hold_until and self._tau_st_held is not None:
            return self._tau_st_held
        self._tau_st_held = tau_st.copy()
        return tau_st

    def _swing_contact_hold(self, t: float, contacts: np.ndarray, tau_sw: np.ndarray) -> np.ndarray:
        """``ControllerConfig.swing_contact_hold``: the swing compensation held through the swing foot's contacts.

        A touching switch of the swing foot, once the foot has lifted off (been clear of the ground for
        ``swing_contact_hold`` in one stretch in this step), (re)starts a hold of ``swing_contact_hold`` seconds,
        during which the value of the last tick clear of the ground and of any hold is returned (zero if there was
        none). The lift-off itself starts no hold, its toe or heel chattering on the ground included (BRUCE: a
        touch 10-20 ms after the lift-off; held there for 0.04 s, the compensation of the paper's 5 N push starting
        with the swing came 40 ms late and the swing error went from 1.3 to 2.8 cm): while its switches touch the
        estimate is counted stance-side, as before.
        """
        side = self.gait.swing_side
        if side is None:
            self._sw_hold_side = None
            return tau_sw
        hold = self.swing_contact_hold
        if side != self._sw_hold_side:  # a new step: the foot is lifting off, nothing of this swing is known yet
            self._sw_hold_side = side
            self._sw_hold_until = -1.0
            self._sw_clear_since = math.inf
            self._sw_lifted = False
            self._tau_sw_clean = np.zeros_like(tau_sw)
        if any(contacts[i] for i in self._foot_points[FEET.index(side)]):
            self._sw_clear_since = math.inf
            if self._sw_lifted:  # a touch after the lift-off: a scuff (or the touchdown)
                self._sw_hold_until = t + hold
        else:
            self._sw_clear_since = min(self._sw_clear_since, t)
            if t - self._sw_clear_since >= hold:
                self._sw_lifted = True
        if t < self._sw_hold_until:
            return self._tau_sw_clean
        self._tau_sw_clean = tau_sw.copy()
        return tau_sw

    def _joint_command(self, sol) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Eq 41 within the torque limits.

        ``qd_des = qd + qdd dt``, ``q_des = q + qd_des dt`` and ``tau_ff + Kp (q_des - q) + Kd (qd_des - qd)``,
        limited by :attr:`limiter`.
        """
        robot, cfg = self.robot, self.config
        wcfg = cfg.wbc
        if self._jit:
            nj = robot.nj
            lim = self.limiter
            qd_des, q_des, tau_raw, tau = np.empty(nj), np.empty(nj), np.empty(nj), np.empty(nj)
            if not _wk.joint_command(robot.q, robot.v, sol.nu_dot, sol.tau_ff, cfg.dt, wcfg.kp_joint, wcfg.kd_joint,
                                     lim.tau_max, lim._G_k, lim._h_k, q_des, qd_des, tau_raw, tau):  # fmt: skip
                tau = lim(tau_raw)  # outside the coupled limits (a projection QP) or not finite
            return qd_des, q_des, tau
        qd_des = robot.v[6:] + sol.nu_dot[6:] * cfg.dt
        q_des = robot.q[7:] + qd_des * cfg.dt
        tau = sol.tau_ff + wcfg.kp_joint * (q_des - robot.q[7:]) + wcfg.kd_joint * (qd_des - robot.v[6:])
        return qd_des, q_des, self.limiter(tau)

    # ------------------------------------------------------------------ the stages of the tick
    def _plan(self, t: float) -> float:
        """Planner stage: the commanded path, the DCM drift, and eq 23 until ``replan_stop`` before touchdown.

        Writes the plan into the gait (``T``, ``target``, ``target_yaw``) and returns the planner's time [s].
        """
        cfg, robot, g = self.config, self.robot, self.gait
        cmd = g.command
        path, hd = self.path, g.heading
        if path is not None:  # the commanded path: the shaped command integrated along the commanded heading
            hc = self._cmd_heading + 0.5 * cfg.dt * cmd[2]  # the period's mid-point
            self._cmd_heading += cfg.dt * cmd[2]
            ch, sh = math.cos(hc), math.sin(hc)
            path[0] += cfg.dt * (ch * cmd[0] - sh * cmd[1])
            path[1] += cfg.dt * (sh * cmd[0] + ch * cmd[1])
        t_in = t - g.step_start
        com, vcom = robot.com, robot.vcom
        xi_x = float(com[0]) + float(vcom[0]) / self.omega
        xi_y = float(com[1]) + float(vcom[1]) / self.omega
        anchor = g.stance_anchor
        fx, fy = self._force_feedforward()
        if cmd != self._trim_key:  # config.gait_trim at this command (a few float operations, once per change)
            self._trim_key, self._trim = cmd, cfg.gait_trim.at(cmd)
        t_vx, t_vy, t_u = self._trim
        if t_u != 0.0:  # the trim's DCM shift, along the heading, joins the force feed-forward's
            fx += math.cos(hd) * t_u
            fy += math.sin(hd) * t_u
        # The drift estimate learns what the planner's model does not explain: the residual about p - u_f - u_k,
        # u_k the constant shift whose DCM effect over the step equals the swing term kappa (p_1 - o).
        kx = ky = 0.0
        kappa = cfg.planner.swing_dcm_gain
        if kappa > 0.0 and self._lift_off_xy is not None:
            e1 = math.exp(self.omega * max(g.T, cfg.dt)) - 1.0
            kx = kappa * (float(g.target[0]) - self._lift_off_xy[0]) / e1
            ky = kappa * (float(g.target[1]) - self._lift_off_xy[1]) / e1
        ux, uy = self.drift.update(xi_x, xi_y, float(anchor[0]) - fx - kx, float(anchor[1]) - fy - ky)
        ux, uy = ux + fx, uy + fy
        tp = time.perf_counter()
        if kappa > 0.0:  # the rest of the swing (planner.swing_dcm_gain)
            sw_pts = robot.point_pos[robot.foot_point_index[0 if g.swing_side == "right" else 1]]
            self.planner.set_swing_position(sw_pts[:, :2].mean(axis=0))
        if g.T - t_in > cfg.replan_stop or t_in < 1e-9:
            if math.isfinite(cfg.planner.leg_reach):  # only when the planner plans
                self.planner.set_hip_reach(self._hip_at_touchdown(t_in, fx, fy))
            if math.isfinite(cfg.planner.swing_acceleration) and self.swing.started:  # what is left of the swing
                (px, py, _), (vx, vy, _), (ax, ay, _) = self.swing._eval(t)
                ft = self._foot_target()  # the foot frame's target: the foothold plus the contact centre's offset
                ox, oy = ft[0] - float(g.target[0]), ft[1] - float(g.target[1])
                self.planner.set_swing_state((px - ox, py - oy), (vx, vy), (ax, ay))
            # The gait heading (integrated yaw-rate command), not the measured stance-foot yaw: a foot that
            # lands slightly yawed would otherwise set the next target's yaw and the error accumulates.
            vc0, vc1 = float(self.velocity_correction[0]), float(self.velocity_correction[1])
            kp = cfg.path_proportional_gain
            if kp > 0.0 and path is not None and self._path_p_open:  # P on the path error, heading frame
                ch, sh = math.cos(hd), math.sin(hd)
                ex, ey = float(path[0]) - float(com[0]), float(path[1]) - float(com[1])
                ehx, ehy = ch * ex + sh * ey, -sh * ex + ch * ey
                if abs(ehx) <= cfg.path_window and abs(ehy) <= cfg.path_window:  # not a push being recovered
                    lim = cfg.velocity_correction_limit
                    vc0 = min(max(vc0 + kp * ehx, -lim), lim)
                    if cfg.path_proportional_lateral > 0.0:
                        vc1 = min(max(vc1 + cfg.path_proportional_lateral * kp * ehy, -lim), lim)
            cmd_plan = (cmd[0] + vc0 + t_vx, cmd[1] + vc1 + t_vy, cmd[2])
            # plan() without its input checks: every argument is a finite float built here (the state was
            # checked by robot.update, t and the command at the top of step()).
            plan = self.planner._plan_checked(
                xi_x + ux, xi_y + uy, float(anchor[0]), float(anchor[1]), float(g.heading), g.stance_side, t_in,
                cmd_plan,
            )  # fmt: skip
            self.last_plan = plan
            g.T = float(plan.T)
            g.target = plan.footholds[0].copy()
            g.target_yaw = float(plan.yaws[0])
        if cfg.ankle_dcm_gain > 0.0:
            self.cop_shift = self._ankle_shift(xi_x + ux, xi_y + uy, t_in)
        return time.perf_counter() - tp

    def _ankle_shift(self, xi_x: float, xi_y: float, t_in: float) -> tuple[float, float]:
        """``config.ankle_dcm_gain``: the CoP shift ``delta`` of the CoM reference (world x, y) [m].

        ``ankle_dcm_reference="nominal"``: ``delta = G (xi - xi_nom(t))`` with ``xi_nom(t) = p_0 + R(psi) b_nom
        e^{omega t}`` (eq 22's nominal offset of this step, eq 21's intra-step DCM). ``"plan"``: ``delta = G (b_1 -
        R_1 b_nom) / (e^{omega tau} - 1)``, the CoP shift that moves eq 21's DCM at the planned touchdown (``tau``
        from now) by the plan's own offset residual, so it acts only where the planner's bounds leave one. Then,
        in the stance foot's frame, clipped per axis to the contact points' half extent ``h`` (less
        ``force_feedforward_margin``) shifted by the compensated force's own CoP part ``a = clip(f_c / (m
        omega^2), -h, h)``, so that ``a + delta`` stays inside ``[-h, h]``.
        """
        g, plan = self.gait, self.last_plan
        if plan is None:
            return 0.0, 0.0
        nom = plan.nominal
        if self.config.ankle_dcm_reference == "plan":
            bx, by = nom.offset(plan.sides[0])
            y1 = float(plan.yaws[0])
            c1, s1 = math.cos(y1), math.sin(y1)
            b1 = plan.offsets[0]
            tau = max(g.T - t_in, self.config.dt)
            d = math.exp(self.omega * tau) - 1.0
            ex = (float(b1[0]) - (c1 * bx - s1 * by)) / d
            ey = (float(b1[1]) - (s1 * bx + c1 * by)) / d
        else:
            hd, a = g.heading, g.stance_anchor
            bx, by = nom.offset(g.stance_side)
            e = math.exp(self.omega * t_in)
            ch, sh = math.cos(hd), math.sin(hd)
            ex = xi_x - (float(a[0]) + (ch * bx - sh * by) * e)
            ey = xi_y - (float(a[1]) + (sh * bx + ch * by) * e)
        fyaw = self._foot_yaw(FEET.index(g.stance_side))
        c, s = math.cos(fyaw), math.sin(fyaw)
        G, k = self.config.ankle_dcm_gain, self._ff_k
        fc = self._f_stance
        out = []
        for (u, v), h in zip(((c, s), (-s, c)), self._cop_half, strict=True):
            ac = min(max(k * (u * fc[0] + v * fc[1]), -h), h)
            out.append(min(max(G * (u * ex + v * ey), -h - ac), h - ac))
        dx, dy = out
        return c * dx - s * dy, s * dx + c * dy

    def _hip_at_touchdown(self, t_in: float, fx: float, fy: float) -> tuple[float, float] | None:
        """The swing hip's horizontal position at the planned touchdown (world x, y) [m], for ``planner.leg_reach``.

        The CoM follows the LIPM of eq 18 about the stance foot (less the force feed-forward's shift) for the
        rest of the step, ``c(T) = a + (c - a) cosh(omega tau) + (v / omega) sinh(omega tau)``, ``tau = T - t``;
        the swing hip sits half the nominal stance width across the heading from it. None while standing.
        """
        g = self.gait
        if g.swing_side is None:
            return None
        w = self.omega
        tau = max(g.T - t_in, 0.0)
        ch, sh = math.cosh(w * tau), math.sinh(w * tau)
        com, vcom, anchor = self.robot.com, self.robot.vcom, g.stance_anchor
        ax, ay = float(anchor[0]) - fx, float(anchor[1]) - fy
        cx = ax + (float(com[0]) - ax) * ch + float(vcom[0]) / w * sh
        cy = ay + (float(com[1]) - ay) * ch + float(vcom[1]) / w * sh
        half = 0.5 * self.config.planner.stance_width * (1.0 if g.swing_side == "left" else -1.0)
        return cx - math.sin(g.heading) * half, cy + math.cos(g.heading) * half

    def _force_feedforward(self) -> tuple[float, float]:
        """``config.force_feedforward``: the shift ``u_f = d - a`` of the planner's DCM (world x, y) [m]."""
        f = self._f_plan
        if f is None:
            return 0.0, 0.0
        k, lim = self._ff_k, self.config.force_feedforward_limit
        hd = self.gait.heading
        c, s = math.cos(hd), math.sin(hd)
        fc = self._f_comp
        # heading frame: the force's CoP shift d, less the CoP shift a the compensated CoM task makes in the foot
        dx, dy = k * (c * f[0] + s * f[1]), k * (-s * f[0] + c * f[1])
        ax, ay = k * (c * fc[0] + s * fc[1]), k * (-s * fc[0] + c * fc[1])
        hx, hy = self._cop_half
        ux = min(max(dx - min(max(ax, -hx), hx), -lim), lim)
        uy = min(max(dy - min(max(ay, -hy), hy), -lim), lim) if self._ff_lateral else 0.0
        self.force_shift = (c * ux - s * uy, s * ux + c * uy)
        return self.force_shift

    def _swing_reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Swing stage (eq 24): re-plan the quintic to the gait's target; the swing points' references.

        Returns position, velocity and acceleration per contact point (the stance points' rows are zero).
        """
        robot, g = self.robot, self.gait
        sw = 1 - FEET.index(g.stance_side)
        # The internal, unchecked re-plan: the target is built here from finite planner output (checked
        # below, as the public replan() would), the times are floats.
        foot_target = self._foot_target()
        if not (math.isfinite(foot_target[0]) and math.isfinite(foot_target[1]) and math.isfinite(foot_target[2])):
            raise InputError(f"target contains NaN or inf: {foot_target}")
        swing = self.swing
        swing._replan(t, np.array(foot_target), float(g.step_start + g.T))
        pos, vel, acc = swing._eval(t)
        # Every point of the swing foot: the foot-frame trajectory plus its offset turned by the target yaw.
        n_p = robot.n_points
        pr, vr, ar = np.zeros((n_p, 3)), np.zeros((n_p, 3)), np.zeros((n_p, 3))
        c_y, s_y = math.cos(g.target_yaw), math.sin(g.target_yaw)
        for row, (ox, oy, oz) in zip(self._foot_points[sw], self._foot_offset_tuples[sw], strict=True):
            pr[row] = (pos[0] + (c_y * ox - s_y * oy), pos[1] + (s_y * ox + c_y * oy), pos[2] + oz)
            vr[row] = vel
            ar[row] = acc
        return pr, vr, ar

    def _com_reference(self, t: float, event: int) -> tuple[np.ndarray, CoMReference, int]:
        """CoM-task stage: the stance mask, the CoM reference of eq 25 and the phase (0 stand, 1/2 right/left).

        Walking: horizontally the LIPM itself, ``rdd = omega^2 (x_c - p_0)`` at the measured CoM, vertically the
        stance ground plus ``com_height``; the base yaw turns from the gait heading to the swing foot's target yaw
        through the step. Standing: the CoM over ``_stand_center`` (moved by the start weight shift).
        """
        cfg, robot, g = self.config, self.robot, self.gait
        if g.walking:
            st = FEET.index(g.stance_side)
            t_in = t - g.step_start
            com, vcom = robot.com, robot.vcom
            cx, cy = float(com[0]), float(com[1])
            cop = g.stance_anchor
            dcx, dcy = self.cop_shift
            w2 = self.omega**2
            # A yaw reference that jumped at every touchdown left the torso 0.35 rad behind the feet when turning
            # at 0.5 rad/s (docs/walking_diagnosis.md).
            d_yaw = float(g.target_yaw) - float(g.heading)
            T_step = g.T if g.T > 1e-3 else 1e-3
            if t_in < T_step:
                yaw_ref, yaw_rate = float(g.heading) + d_yaw * t_in / T_step, d_yaw / T_step
            else:
                yaw_ref, yaw_rate = float(g.target_yaw), 0.0
            com_ref = CoMReference(
                np.array((cx, cy, float(cop[2]) + cfg.com_height)),
                np.array((float(vcom[0]), float(vcom[1]), 0.0)),
                np.array((w2 * (cx - float(cop[0]) - dcx), w2 * (cy - float(cop[1]) - dcy), 0.0)),
                _rotz(yaw_ref),
                np.array((0.0, 0.0, yaw_rate)) if yaw_rate != 0.0 else self._zero3,
                self._zero3,
            )
            return self._stance_masks[st].copy(), com_ref, (1 if g.stance_side == "right" else 2)
        if event == EVENT_STAND:
            self._stand_center = robot.point_pos.mean(axis=0)
        c = self._stand_center
        cx, cy = float(c[0]), float(c[1])
        vel = acc = None
        if self._shift is not None:  # the weight shift before the first step (smoothstep from -> to)
            t_s, a, b = self._shift
            ts = cfg.start_shift_time
            u = min(1.0, (t - t_s) / ts)
            s = u * u * (3.0 - 2.0 * u)
            cx, cy = float(a[0] + s * (b[0] - a[0])), float(a[1] + s * (b[1] - a[1]))
            if cfg.start_shift_feedforward and u < 1.0:
                # The smoothstep's velocity and acceleration along the line between the feet: with the position
                # alone the CoM PD (eq 25) let the CoM lag, 0.6 cm of the 3.9 cm shift done at 0.3 s. Not along
                # the feet: there the shift is the standing CoM's own settling (under a centimetre), and a
                # feed-forward put the DCM 0.7 cm ahead of the stance foot at the (early) lift-off, the first
                # step 5 cm forward (docs/walking_diagnosis.md, section 14).
                nx, ny = self._shift_dir
                dist = (b[0] - a[0]) * nx + (b[1] - a[1]) * ny
                ds, dds = 6.0 * u * (1.0 - u) / ts * dist, (6.0 - 12.0 * u) / (ts * ts) * dist
                vel = np.array((ds * nx, ds * ny, 0.0))
                acc = np.array((dds * nx, dds * ny, 0.0))
        com_ref = CoMReference(pos=np.array([cx, cy, c[2] + cfg.com_height]), rot=_rotz(g.heading))
        if vel is not None:
            com_ref.vel, com_ref.acc = vel, acc
        return np.ones(robot.n_points, dtype=bool), com_ref, 0

    def _predict_state(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``config.actuation_delay_ticks``: the state after the pending torques' ticks (constant acceleration each)."""
        dt = self.config.dt
        dq = np.zeros_like(v)
        v_pred = v.copy()
        for acc in self._pending_acc:  # oldest first: its tick comes first
            dq += dt * v_pred + (0.5 * dt * dt) * acc
            v_pred += dt * acc
        return self.robot.integrate(q, dq), v_pred

    def _observe(self, t: float, stance_mask: np.ndarray, contacts: np.ndarray):
        """Observer stage (eqs 6-17): ``(tau_ext_stance, tau_ext_swing, info)`` for the WBC, by mode.

        Mode ``"proposed"``: the leg observer's swing estimate (eq 33) and, for the CoM task (eq 27), its stance
        estimate (or the CoM-wrench observer's, ``stance_compensation_source``), optionally low-passed and held
        through touchdown impacts (``stance_compensation_bandwidth``, ``stance_touchdown_hold``).
        """
        robot, cfg = self.robot, self.config
        forces = self._forces_prev
        if cfg.observer_contact_gate:  # the WBC's force on a point whose switch was open over the period is 0
            touched = contacts | self._contacts_prev
            self._contacts_prev = contacts.copy()
            if not touched.all():
                forces = forces * touched[:, None]
        if self.leg_observer is not None:
            # A foot counts as in contact for the observer when the gait says stance or its switches touch: at
            # lift-off the ground force decays over a few ms while the WBC's force on that foot is already 0,
            # and that difference must not be read as a swing-leg disturbance.
            est = self.leg_observer.update(self._tau_prev, forces, stance_mask | contacts)
            info = {"leg": est}
            tau_st = est.tau_ext_stance if cfg.compensate_stance else None
            if self.com_observer is not None:  # the planner's force, or stance_compensation_source="com_wrench"
                w_hat = self.com_observer.update_from_model(robot, forces)
                info["com_wrench" if cfg.stance_compensation_source == "com_wrench" else "planner_wrench"] = w_hat
                if tau_st is not None and cfg.stance_compensation_source == "com_wrench":
                    tau_st = np.zeros(robot.nv)
                    tau_st[:6] = w_hat
            if tau_st is not None and self._stance_filter is not None:
                tau_st = self._stance_filter.update(tau_st).copy()
            if cfg.stance_touchdown_hold > 0 and tau_st is not None:
                tau_st = self._touchdown_hold(t, contacts, tau_st)
            tau_sw = est.tau_ext_swing if cfg.compensate_swing else None
            if tau_sw is not None and self.swing_contact_hold > 0:
                tau_sw = self._swing_contact_hold(t, contacts, tau_sw)
            return tau_st, tau_sw, info
        if self.com_observer is not None:
            w_hat = self.com_observer.update_from_model(robot, forces)
            tau_st = np.zeros(robot.nv)
            tau_st[:6] = w_hat
            return tau_st, None, {"com_wrench": w_hat, "f_hat_ext": w_hat[:3].copy()}
        return None, None, {}

    # ------------------------------------------------------------------ the tick
    def step(self, t: float, q, v, contacts, command=(0.0, 0.0, 0.0)):
        """One control tick.

        Args:
            t: time [s].
            q: measured configuration (Pinocchio convention, xyzw quaternion).
            v: measured velocity (Pinocchio convention, base twist in the base frame).
            contacts: boolean per contact point (foot switches).
            command: ``(vx, vy, yaw_rate)`` in the heading frame [m/s, m/s, rad/s]; walking starts when
                :meth:`start_walking` was called.

        Returns:
            ``(tau, q_des, qd_des, info)``: joint torque (model joint order), desired joint positions and
            velocities of eq 41, and a dict of internals for logging.
        """
        t0_wall = time.perf_counter()
        robot, g = self.robot, self.gait
        if type(t) is not float:
            t = as_scalar(t, "t", "time in [s]")
        elif not math.isfinite(t):
            raise InputError(f"t={t!r} but should be a finite time in [s]")
        if self._pending_acc:  # config.actuation_delay_ticks: the state the torque will act on
            q, v = self._predict_state(*robot.check_state(q, v))
        robot.update(q, v)
        contacts = np.asarray(contacts, dtype=bool)
        if contacts.shape != (robot.n_points,):
            raise InputError(f"contacts has shape {contacts.shape} but the robot has {robot.n_points} points")
        cmd = _fast_command(command)  # the common case (a tuple of 3 finite floats or ints), same values
        if cmd is None:
            cmd = tuple(float(c) for c in as_vector(command, "command", 3))
        if not self._initialized:
            self._initialized = True
            self._stand_center = robot.point_pos.mean(axis=0)
            self._stand_yaw = 0.5 * (self._foot_yaw(0) + self._foot_yaw(1))
            g.heading = self._stand_yaw
        t_model = time.perf_counter()

        # --- the stages of Fig. 2, one call each
        event = self._gait_update(t, contacts, cmd)  # gait: phases, touchdowns, the shaped command
        plan_time = self._plan(t) if g.walking else 0.0  # DCM step planner (eq 23)
        swing_ref = self._swing_reference(t) if g.walking else None  # swing trajectory (eq 24)
        stance_mask, com_ref, info_phase = self._com_reference(t, event)  # CoM task reference (eq 25)
        t_plan = time.perf_counter()
        tau_st, tau_sw, obs_info = self._observe(t, stance_mask, contacts)  # observer (eqs 6-17)
        t_obs = time.perf_counter()
        _observer_sums(obs_info)  # logging, after the stage's clock
        if tau_st is not None:  # the CoM task's compensation as applied (after the filter and the hold)
            obs_info["stance_compensation"] = tau_st[:6]
        if self.config.ankle_dcm_gain > 0.0:  # its CoP part bounds the next tick's ankle shift
            self._f_stance = (float(tau_st[0]), float(tau_st[1])) if tau_st is not None else (0.0, 0.0)
        if tau_sw is not None:  # the swing task's (eq 33) as applied (after swing_contact_hold)
            obs_info["swing_compensation"] = tau_sw[:6]
        if self.force_feedforward and self.com_observer is not None:  # for the next tick's planner
            w = obs_info["com_wrench"] if "com_wrench" in obs_info else obs_info["planner_wrench"]
            fx, fy = float(w[0]), float(w[1])
            sw = (float(tau_sw[0]), float(tau_sw[1])) if tau_sw is not None else (0.0, 0.0)
            st = (float(tau_st[0]), float(tau_st[1])) if tau_st is not None else (0.0, 0.0)
            if self._ff_match is not None:
                # The leg observer's estimates (150 rad/s) seen through the CoM-wrench observer's own filter
                # (a momentum observer of the same gains fed the estimate as its disturbance), so that the
                # difference below is of two equally filtered forces: unmatched, the fast swing estimate's
                # transients went straight into the footholds (docs/walking_diagnosis.md, section 18).
                u = self._ff_in
                u[0], u[1], u[2], u[3] = -sw[0], -sw[1], -st[0], -st[1]
                m = self._ff_match.update(self._ff_zero4, u)
                sw = (float(m[0]), float(m[1]))
                if self.config.stance_compensation_source == "leg":  # "com_wrench": st is that filter's own output
                    st = (float(m[2]), float(m[3]))
            if self.mode == "proposed":
                # The leg observer's swing-foot force is the swing task's to compensate (eq 33) and ends at
                # touchdown: the footholds lean into the rest of the CoM-level force only.
                fx, fy = fx - sw[0], fy - sw[1]
            self._f_plan = (fx, fy)
            self._f_comp = st

        # --- WBC
        sol = self.wbc.solve(
            stance_mask,
            com_ref,
            swing_ref,
            tau_ext_stance=tau_st,
            tau_ext_swing=tau_sw if self.mode == "proposed" else None,
            compensate_swing=self.mode == "proposed",
            contact_mask=contacts if (self.config.stance_from_switches and g.walking) else None,
        )
        if not sol.found:
            self.qp_failures += 1
        t_wbc = time.perf_counter()
        qd_des, q_des, tau = self._joint_command(sol)
        self._tau_prev = tau.copy()
        self._forces_prev = sol.forces.copy()
        if self._pending_acc:  # this torque's acceleration, in Pinocchio coordinates: v_dot = T^-1 (nu_dot - Tdot v)
            acc = self._pending_acc.pop(0)
            np.matmul(robot.T_inv, sol.nu_dot - robot.Tdot @ robot.v, out=acc)
            self._pending_acc.append(acc)
        self.ticks += 1
        t_end = time.perf_counter()
        info = {
            "phase": info_phase,
            "stance_mask": stance_mask,
            "wbc": sol,
            "com_ref": com_ref,
            "swing_ref": swing_ref,
            "plan": self.last_plan if g.walking else None,
            "observer": obs_info,
            "timing": {
                "model": t_model - t0_wall,
                "planner": plan_time,
                "observer": t_obs - t_plan,
                "wbc_total": t_wbc - t_obs,
                "qp_solve": sol.solve_time_s,
                "total": t_end - t0_wall,
            },
        }
        return tau, q_des, qd_des, info


def _observer_sums(obs_info: dict) -> None:
    """Add the leg observer's total and swing-side force estimates to ``obs_info`` (for logging)."""
    est = obs_info.get("leg")
    if est is None:
        return
    f, f_sw = est.f_hat, est.f_hat_sw
    if len(f) == 2:  # one point per foot (the default): a row addition costs less than a reduction
        obs_info["f_hat_ext"], obs_info["f_hat_swing"] = f[0] + f[1], f_sw[0] + f_sw[1]
    else:
        obs_info["f_hat_ext"], obs_info["f_hat_swing"] = f.sum(axis=0), f_sw.sum(axis=0)
    if "com_wrench" in obs_info:  # the CoM task's compensation: the total external force
        obs_info["f_hat_ext"] = obs_info["com_wrench"][:3].copy()


def _rotz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _fast_command(command) -> tuple[float, float, float] | None:
    """``command`` as three floats if it is a tuple of three finite floats or ints, else None (checked path)."""
    if type(command) is not tuple or len(command) != 3:
        return None
    a, b, c = command
    for x in command:
        if type(x) is not float and type(x) is not int:
            return None
    a, b, c = float(a), float(b), float(c)
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        return None
    return (a, b, c)
