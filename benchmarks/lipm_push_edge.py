"""Point-foot LIPM push edge: which torso pushes the step planner can survive with perfect steps.

The LIPM of eqs 18-21 driven by :class:`~momentum_wbc.planner.DCMStepPlanner` (re-planned every 2 ms, the foot
placed exactly at the plan at the planned time), under a constant horizontal force on the CoM for a while,
``xi_dot = omega (xi - p) + f / (m omega)``. Survival: the DCM stays within 0.4 m of the stance foot for 3 s
after the push. Compares the planner's options: the swing reach bound (``PlannerConfig.swing_speed``), the
drift shift (:mod:`momentum_wbc.planner.drift`) and the force feed-forward of ``ControllerConfig.force_feedforward``
(the force known through a first-order lag of ``ff_bw`` rad/s, the CoM-wrench observer's 20 rad/s, less the part a
CoP range of ``ankle`` m inside the foot cancels), over onsets spread across a gait cycle.

Usage: ``python benchmarks/lipm_push_edge.py [--forces 6,8,10,12,15] [--onsets 8]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import math

import numpy as np

from momentum_wbc.planner import DCMStepPlanner, PlannerConfig
from momentum_wbc.planner.drift import DCMDriftConfig, DCMDriftEstimator
from momentum_wbc.planner.swing import SwingTrajectory

LOGGER = logging.getLogger("lipm_push_edge")
DT = 0.002
MASS = 4.45


def survives(cfg, drift: bool, force, duration, onset, command=(0.2, 0.0, 0.0), swing_reach=True,
             ff_bw: float | None = None, ankle: float = 0.0, hip_reach: bool = False,
             swing_state: bool = False) -> bool:  # fmt: skip
    """One push on the LIPM walker; True if the DCM stays within 0.4 m of the stance foot.

    ``ff_bw``: the planner knows the force through a first-order lag of this bandwidth [rad/s] (``inf``: at
    once; None: not at all); ``ankle``: the CoP moves up to this far inside the foot against the sagittal part of
    the force [m] (a line foot: no lateral range), as the compensated CoM task does; ``swing_state``: the
    swing foot follows the quintic of eq 24 (:class:`~momentum_wbc.planner.swing.SwingTrajectory`, re-planned
    every tick to the plan) and the planner gets its state for ``cfg.swing_acceleration``, as the controller
    gives it.
    """
    planner = DCMStepPlanner(cfg, jit=False)
    omega = cfg.omega
    est = DCMDriftEstimator(omega, DT, DCMDriftConfig(enabled=drift))
    d_push = np.asarray(force, dtype=float) / (MASS * omega**2)  # the force's CoP shift [m]
    f_known = np.zeros(2)
    stance, p = "left", np.array([0.0, 0.07])
    swing_from = np.array([0.0, -0.07])
    xi = np.array([0.0, 0.07 - 0.031])
    com = xi.copy()
    t_step, t = 0.0, 0.0
    planner_T = cfg.step_duration
    if swing_reach:
        planner.set_swing_origin(swing_from)
    swing = SwingTrajectory(jit=False) if swing_state else None
    if swing is not None:
        swing.start(0.0, (*swing_from, 0.0), (*swing_from, 0.0), cfg.step_duration)
    t_end = onset + duration + 3.0
    while t < t_end:
        d = d_push if onset <= t < onset + duration else np.zeros(2)
        d_eff = d - np.array([min(max(d[0], -ankle), ankle), 0.0])  # what the CoP inside the foot leaves
        if ff_bw is None:
            u_ff = np.zeros(2)
        elif math.isinf(ff_bw):
            u_ff = d_eff
        else:
            f_known += (1.0 - math.exp(-ff_bw * DT)) * (d_eff - f_known)
            u_ff = f_known
        u = est.update(float(xi[0]), float(xi[1]), float(p[0] - u_ff[0]), float(p[1] - u_ff[1]))
        if hip_reach:
            T_prev = planner_T if t_step > 0.0 else cfg.step_duration
            tau = max(T_prev - t_step, 0.0)
            vcom = omega * (xi - com)
            c_td = p + (com - p) * math.cosh(omega * tau) + vcom / omega * math.sinh(omega * tau)
            half = 0.5 * cfg.stance_width * (1.0 if stance == "right" else -1.0)  # the swing side's hip
            planner.set_hip_reach((c_td[0], c_td[1] + half))
        if swing is not None:
            sp, sv, sa = swing.evaluate(t)
            planner.set_swing_state(sp[:2], sv[:2], sa[:2])
        plan = planner.plan(xi + np.array(u) + u_ff, p, 0.0, stance, t_step, command)
        planner_T = plan.T
        if swing is not None:
            swing.replan(t, (*plan.footholds[0], 0.0), t - t_step + plan.T)
        pe = p - d_eff  # the effective CoP: xi_dot = omega (xi - pe)
        xi_new = pe + (xi - pe) * math.exp(omega * DT)
        com = com + omega * DT * (0.5 * (xi + xi_new) - com)
        xi = xi_new
        t += DT
        t_step += DT
        if np.linalg.norm(xi - p) > 0.4:
            return False
        if t_step >= plan.T:
            swing_from, p = p, plan.footholds[0].copy()
            stance = "right" if stance == "left" else "left"
            t_step = 0.0
            est.touchdown()
            if swing_reach:
                planner.set_swing_origin(swing_from)
            if swing is not None:
                swing.start(t, (*swing_from, 0.0), (*plan.footholds[0], 0.0), t + planner_T)
    return True


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--forces", default="6,8,10,12,15")
    ap.add_argument("--onsets", type=int, default=8)
    ap.add_argument("--controller-bounds", action="store_true",
                    help="only the controller's default planner bounds (ControllerConfig().planner), "
                    "with and without the hip's leg reach")  # fmt: skip
    ap.add_argument("--swing-accelerations", type=lambda a: [float(v) for v in a.split(",")], default=[],
                    help="with --controller-bounds: also the planner's swing_acceleration bound at these values "
                    "[m/s^2], the swing reference simulated")  # fmt: skip
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    forces = [float(f) for f in args.forces.split(",")]
    onsets = 3.0 + np.linspace(0.0, 0.48, args.onsets, endpoint=False)  # one stride of nominal steps
    base = PlannerConfig()
    variants = {
        "paper bounds": (dataclasses.replace(base, swing_speed=math.inf), False, False),
        "paper bounds + drift": (dataclasses.replace(base, swing_speed=math.inf), True, False),
        "reach 1.2 m/s": (base, False, True),
        "reach 1.2 m/s + drift": (base, True, True),
        "reach + ff 20 rad/s + drift": (base, True, True, 20.0, 0.0),
        "reach + ff 20 rad/s + 3 cm CoP + drift": (base, True, True, 20.0, 0.03),
    }
    pushes = {"fwd 0.7 s": ((1, 0), 0.7), "back 0.7 s": ((-1, 0), 0.7), "left 0.5 s": ((0, 1), 0.5),
              "right 0.5 s": ((0, -1), 0.5)}  # fmt: skip
    if args.controller_bounds:
        from momentum_wbc.controller import ControllerConfig

        ctl = ControllerConfig().planner
        variants = {
            "controller, no leg reach": (dataclasses.replace(ctl, leg_reach=math.inf), True, True, None, 0.0,
                                         False),
            "controller bounds": (ctl, True, True, None, 0.0, True),
            "controller + 3 cm CoP": (ctl, True, True, None, 0.03, True),
            "controller + ff inf + 3 cm CoP": (ctl, True, True, math.inf, 0.03, True),
            "controller, reach 0.17": (dataclasses.replace(ctl, leg_reach=0.17), True, True, None, 0.0, True),
        }  # fmt: skip
        for a_max in args.swing_accelerations:
            variants[f"controller, swing acc {a_max:g}"] = (
                dataclasses.replace(ctl, swing_acceleration=a_max),
                True,
                True,
                None,
                0.0,
                True,
                True,
            )
    for name, (cfg, drift, reach, *ff) in variants.items():
        ff_bw, ankle = (ff[0], ff[1]) if ff else (None, 0.0)
        hip = bool(ff[2]) if len(ff) > 2 else False
        sw_state = bool(ff[3]) if len(ff) > 3 else False
        for pname, (direction, dur) in pushes.items():
            row = []
            for f in forces:
                ok = sum(survives(cfg, drift, (f * direction[0], f * direction[1]), dur, o, swing_reach=reach,
                                  ff_bw=ff_bw, ankle=ankle, hip_reach=hip, swing_state=sw_state)
                         for o in onsets)  # fmt: skip
                row.append(f"{f:g} N: {ok}/{len(onsets)}")
            LOGGER.info("%-22s %-12s %s", name, pname, "  ".join(row))


if __name__ == "__main__":
    main()
