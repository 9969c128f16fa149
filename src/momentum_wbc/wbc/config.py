"""Gains, weights and limits of the weighted WBC, with the paper's simulation values (section 4.1) as defaults."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def _arr(*vals: float):
    return field(default_factory=lambda: np.array(vals, dtype=float))


@dataclass
class WBCConfig:
    """Configuration of :class:`~momentum_wbc.wbc.WeightedWBC`.

    Attributes:
        kp_com: CoM-wrench PD stiffness of eq 25, (x, y, z, roll, pitch, yaw) [N/m, N m/rad]; paper
            sec. 4.1: diag(100, 100, 900, 250, 250, 100).
        kd_com: CoM-wrench PD damping of eq 25 [N s/m, N m s/rad]; paper: diag(50, 50, 120, 100, 100, 50).
        kp_swing: swing-foot acceleration stiffness of eq 28 [1/s^2]; paper: 100 I_5.
        kd_swing: swing-foot acceleration damping of eq 28 [1/s]; paper: 25 I_5.
        w_com: weights W_com of eq 27 on (fx, fy, fz, mx, my, mz) [cost/N^2]; paper: diag(5, 5, 100, 5, 5, 5).
        w_swing: weight W_sw of eq 34 per swing row [cost/(m/s^2)^2]; paper: 10 I_5.
        w_stance: weight W_st of eq 36 per stance-point row; paper: 1e3.
        kd_stance: velocity damping of eq 36's stance points [1/s]: ``J_st nu_dot + Jdot_st nu = -kd_stance J_st nu``
            (not in the paper). 0 (default, the paper's): zero acceleration, so that a stance point that moves, a
            foot sliding or turning about one contact point, keeps its velocity. BRUCE at 20: pushes while
            stepping in place 113 / 123 / 128 -> 123 / 124 / 137 of 144 (standard / com / proposed), the swing grid
            +1 to +2 each, but proposed's soak (world-frame pushes, seeds 0-29) 19 -> 15 of 30; not adopted
            (docs/walking_diagnosis.md, sections 21 and 22). Over the heading-frame soak's 150 seeds at the
            fifteenth session's defaults: 119 against 125 walked (14 seeds gained, 20 lost; sign test p = 0.39),
            still not adopted (section 25).
        w_reg_acc: regularisation R of eq 39 on the generalized accelerations; paper: R = I.
        w_reg_force: regularisation R of eq 39 on the contact forces; paper: R = I.
        mu: friction coefficient of the pyramid of eq 38 (BRUCE's controller: 0.5).
        fz_min, fz_max: normal force bounds of eq 38 per stance point [N] (BRUCE's controller: 1, 100).
        kp_joint, kd_joint: joint PD of eq 41 [N m/rad], [N m s/rad].
        swing_rows: which coordinates of which swing contact point the swing task tracks, as
            ``(point_index_in_foot, axis)`` pairs; the paper tracks the toe's x, y, z and the heel's y, z (5 rows
            for a 5-DoF leg), so the heel's x is left free. At each lift-off the controller moves a point's lone
            horizontal row to the axis that sees the foot's yaw at the gait heading
            (:func:`momentum_wbc.controller.swing_rows_for_yaw`).
        w_orientation: weight of the base-orientation acceleration task (not in the paper; BRUCE's official
            WBC uses 10), see ``angular_task``: a scalar or a 3-vector of world-axis row weights (roll, pitch,
            yaw), so that the base's yaw can be held more loosely than its tilt. Measured on BRUCE with a yaw
            weight of 1 (the soak, 30 seeds, proposed): 17 walked against 18 at 10 (docs/walking_diagnosis.md,
            section 23); the default stays 10 on every axis.
        kp_orientation, kd_orientation: its PD gains [1/s^2], [1/s] on the base orientation error
            ``log(R_ref R^T)`` and angular velocity error; defaults reuse eq 25's rotational numbers.
        angular_task: ``"momentum"`` (default): the CoM task's rotational rows ask for
            ``-k_L L`` (damping of the centroidal angular momentum L) and the base orientation is tracked by the
            orientation task; ``"paper"``: eq 25 as printed, the orientation PD in the CoM wrench. With the
            exact CoM-coordinate dynamics and BRUCE's line feet the printed form demands moments the feet cannot
            give (26 N m for 0.1 rad of pitch, against about 3 N m available), see docs/wbc.md.
        k_angular_momentum: ``k_L`` [1/s].
        decoupled_dynamics: use the paper's simplified eq 5 (M12 = M21 = 0, C1 = C2 = 0) in the dynamics
            constraint and the feed-forward torque; False (default) keeps the exact CoM-coordinate rows, which
            cost the same (see docs/wbc.md).
        stance_estimate_in_dynamics: also put the stance-side estimate in the dynamics rows (eq 37) and the
            feed-forward torque (eq 40), as printed. A force on a stance foot is indistinguishable from a
            ground-force error: with it in eq 37 the QP's forces and the estimate can trade off freely (their
            sum is what the physics fixes), the observer sees its own compensation, and the estimate has a
            neutral mode that the force regularisation slowly drives until the friction cones bind (BRUCE
            falls within 2-4 s of walking). False (default): the stance estimate compensates the CoM task
            (eq 27) only, which makes the loop a plain disturbance observer; swing-side estimates always enter
            eqs 33, 37 and 40. See docs/wbc.md.
        swing_compensation: how the swing-side estimate is compensated. ``"projected"`` (default): eq 33,
            ``p_des = p_cmd - J_sw M_c^-1 P J_sw^T f_sw``, with the swing estimate left out of eqs 37 and 40,
            so that the QP's accelerations are those of the torques alone and the disturbance adds its
            projected-dynamics effect (eq 32) on top. ``"inverse_dynamics"``: the swing estimate in eqs 37 and
            40 (the QP's accelerations are then the predicted true motion) and ``p_des = p_cmd``. ``"both"``:
            the equations as printed, which counts the disturbance twice (the swing foot is pushed against
            the estimated force by as much as the force pushes it; measured in docs/wbc.md).
        joint_limit_margin: width of the zone inside each leg joint's position limits where the joint-limit
            task acts [rad]; 0 (default) disables it. Not in the paper, whose QP has no joint limits: in fast
            recovery steps BRUCE's knee was driven through its straight stop (to +0.2 rad past 0, the soft
            MuJoCo limit) and the 5-DoF leg then reached with its hip yaw (to 1.0-1.7 rad), see
            docs/walking_diagnosis.md, section 13. In the zone, the joint's acceleration is asked for
            ``kp_joint_limit (q_b - q) - kd_joint_limit qd`` with ``q_b`` the zone's inner edge, weighted by
            ``w_joint_limit`` times the depth into the zone over its width (0 at the inner edge, full at the
            limit and beyond), so the task switches on continuously.
        joint_limit_lookahead: the zone test is made at ``q + lookahead * qd`` [s], so that a joint running
            into its limit is braked in time (BRUCE's swing knee reached its straight stop at 28 rad/s).
        joint_ranges: operating ranges of the joint-limit task, ``((joint name, lower, upper), ...)`` [rad]:
            for the joints named the task uses these limits where they lie inside the model's (the model's
            elsewhere), so a joint is held within the range a walking gait needs rather than at its stop. Not
            in the paper. Empty (default): the model's limits. BRUCE's controller holds its hip yaws within
            +-0.8 rad (:data:`momentum_wbc.controller.BRUCE_JOINT_RANGES`): every fall of the 120 s soak went
            through a hip yaw at its +-pi/2 stop, turned there by the QP using the light swing leg as a reaction
            wheel for the yaw the line foot cannot give; a range ending at 0.6 rad stops that sooner but also
            the baselines' recoveries from sideways pushes, which turn the hip yaws by 0.7 rad
            (docs/walking_diagnosis.md, section 23).
        joint_limit_bounds: the joints whose joint-limit task is a one-sided bound on the acceleration rather
            than a cost (names; empty by default, every joint a cost). The cost ``w (qdd - a)^2`` also resists a
            joint moving *out* of its zone: at the zone's inner edge its target is ``-kd_joint_limit qd``, so a
            joint there is held still. The bound (the same target, relaxed by ``kp_joint_limit
            joint_limit_margin`` at the inner edge) acts only towards the limit. Ticks with a bound joint in its
            zone solve eq 39 in the full form. Not in the paper. BRUCE's controller bounds its knees
            (:data:`momentum_wbc.controller.BRUCE_JOINT_LIMIT_BOUNDS`, docs/walking_diagnosis.md, section 26).
        w_joint_limit: weight of the joint-limit task at the limit [cost/(rad/s^2)^2].
        kp_joint_limit, kd_joint_limit: its gains [1/s^2], [1/s].
        swing_compensation_locks_stops: eq 33 with the joints the joint-limit task holds at full weight (``q +
            joint_limit_lookahead qd`` at or beyond a position limit; only with ``joint_limit_margin > 0``) as
            constraints of the projected dynamics: ``P`` of eq 32 is the null-space projector of the stance
            rows and those joints' rows, so the predicted effect of the swing disturbance is that of a leg
            whose joint at its stop does not move. Not in the paper. Without it eq 33 predicts the motion of
            the free model, the QP cannot realise the joint's share (the limit row, weight ``w_joint_limit``
            = 1e4 against ``w_swing`` = 100, fixes its acceleration) and cancels the predicted swing-row
            acceleration with the other joints: on G1 (ankle roll of 3.3e-4 kg m^2 at its +-0.26 rad stop under
            a 15 N sideways sole push) the swing rows' predicted 50 m/s^2 became 48 N m on the hip roll against the
            push's 7.7 N m and the foot went 9 cm against the push (docs/results.md, "G1 sweep: the ankle-roll
            stop"). True (default): G1's sweep 39 -> 56 of 60 (proposed); on BRUCE it engages in 0-2 of 2500
            ticks per swing-push cell and its 60 swing-push cells are unchanged. Ticks with a locked joint use
            the NumPy build (the compiled kernel has no locked rows).
        torque_limit_margin: actuation limits in the QP (not in the paper, whose QP has none): the eq-40
            feed-forward torque of the actuated joints is bounded by hard rows ``|tau_ff| <= (1 - margin) tau_max``
            and, where the robot has coupled limits ``G tau <= h`` (BRUCE's hip differential and knee-ankle
            linkage), ``G tau_ff <= (1 - margin) h``, with ``tau_max``, ``(G, h)`` the limits the controller's
            :class:`~momentum_wbc.wbc.TorqueLimiter` clips to (``robot.torque_limits``,
            ``robot.coupled_torque_limits``). The margin (a fraction in [0, 1)) leaves room for eq 41's joint PD,
            which is added after the QP. None (default): no torque rows, the QP as before. The rows involve the
            accelerations, which the condensed form eliminates in closed form only when they are unconstrained, so
            with the rows the QP is solved in the ``"full"`` form whatever ``qp_form`` says
            (:meth:`~momentum_wbc.wbc.WeightedWBC.torque_limit_rows`, docs/wbc.md).
        solver: qpsolvers backend of the QP.
        qp_form: ``"full"``: eq 39 as written, accelerations and forces (28 variables for BRUCE) with the six
            dynamics rows as equalities; ``"condensed"`` (default, measured faster: docs/benchmarks.md): the
            accelerations eliminated in closed form (the cost is block diagonal and they appear only in the
            dynamics rows), a QP in the forces alone (12 variables, friction pyramids and bounds), the same
            optimum; the full problem's arrays are still filled for inspection and recording.
    """

    kp_com: np.ndarray = _arr(100, 100, 900, 250, 250, 100)
    kd_com: np.ndarray = _arr(50, 50, 120, 100, 100, 50)
    kp_swing: float = 100.0
    kd_swing: float = 25.0
    w_com: np.ndarray = _arr(5, 5, 100, 5, 5, 5)
    w_swing: float = 10.0
    w_stance: float = 1e3
    kd_stance: float = 0.0
    w_reg_acc: float = 1e-4
    w_reg_force: float = 1e-3
    mu: float = 0.5
    fz_min: float = 1.0
    fz_max: float = 100.0
    kp_joint: float = 10.0
    kd_joint: float = 0.3
    swing_rows: tuple[tuple[int, int], ...] = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2))
    w_orientation: float | np.ndarray = 10.0
    kp_orientation: np.ndarray = _arr(250, 250, 100)
    kd_orientation: np.ndarray = _arr(100, 100, 50)
    angular_task: str = "momentum"
    k_angular_momentum: float = 10.0
    decoupled_dynamics: bool = False
    stance_estimate_in_dynamics: bool = False
    swing_compensation: str = "projected"
    joint_limit_margin: float = 0.0
    joint_limit_lookahead: float = 0.03
    joint_ranges: tuple[tuple[str, float, float], ...] = ()
    joint_limit_bounds: tuple[str, ...] = ()
    w_joint_limit: float = 100.0
    kp_joint_limit: float = 400.0
    kd_joint_limit: float = 40.0
    swing_compensation_locks_stops: bool = True
    torque_limit_margin: float | None = None
    solver: str = "daqp"
    qp_form: str = "condensed"
