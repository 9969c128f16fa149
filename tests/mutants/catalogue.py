"""The planted bugs of the mutation check (docs/testing.md): each is a list of exact text edits.

Every ``old`` text must occur exactly once in its file, so a catalogue that no longer matches the code fails
loudly instead of planting nothing. A mutant plants the same bug in the NumPy path and the compiled kernel when
the stage has both (the tests comparing the two paths would otherwise catch it for the wrong reason).
"""

from __future__ import annotations

from dataclasses import dataclass

WBC = "src/momentum_wbc/wbc/weighted_wbc.py"
WBC_K = "src/momentum_wbc/wbc/_kernels.py"
CTL = "src/momentum_wbc/controller.py"
SCN = "src/momentum_wbc/sim/scenarios.py"
SWING = "src/momentum_wbc/planner/swing.py"


@dataclass(frozen=True)
class Mutant:
    """A bug: ``edits`` are ``(path, old, new)`` triples applied to a copy of the project."""

    name: str
    description: str
    edits: tuple[tuple[str, str, str], ...]


MUTANTS = (
    Mutant(
        "fall-detector-off",
        "fall thresholds that can never trigger (a falling robot reports fell=False)",
        (
            (SCN, "FALL_MIN_HEIGHT = 0.22", "FALL_MIN_HEIGHT = -1.0"),
            (SCN, "FALL_MAX_TILT = 1.0", "FALL_MAX_TILT = 9.0"),
        ),
    ),
    Mutant(
        "stance-compensation-sign",
        "the stance-side estimate added instead of subtracted in the CoM task (eq 27), NumPy and compiled",
        (
            (WBC, "np.subtract(w_des, t_st[:6], out=bt[:6])", "np.add(w_des, t_st[:6], out=bt[:6])"),
            (WBC_K, "bt[r] = w_out[r] - t_st[r]", "bt[r] = w_out[r] + t_st[r]"),
        ),
    ),
    Mutant(
        "swing-compensation-sign",
        "eq 33's correction added instead of subtracted, NumPy and compiled",
        (
            (WBC, "acc_cmd = acc_cmd - compensation", "acc_cmd = acc_cmd + compensation"),
            (WBC_K, "cmd[j] -= comp[j]", "cmd[j] += comp[j]"),
        ),
    ),
    Mutant(
        "torque-limits-off",
        "the joint command returned before the torque limiter (both paths)",
        (
            (CTL, "tau = lim(tau_raw)  # outside", "tau = tau_raw  # outside"),
            (CTL, "            return qd_des, q_des, tau\n", "            return qd_des, q_des, tau_raw\n"),
            (CTL, "return qd_des, q_des, self.limiter(tau)", "return qd_des, q_des, tau"),
        ),
    ),
    Mutant(
        "com-estimate-dropped",
        "mode 'com' computes its CoM-wrench estimate but passes zeros to the WBC",
        (
            (
                CTL,
                "tau_st[:6] = w_hat\n            return tau_st, None",
                "tau_st[:6] = 0.0 * w_hat\n            return tau_st, None",
            ),
        ),
    ),
    Mutant(
        "swing-estimate-dropped",
        "mode 'proposed' never passes the swing-leg estimate to the WBC (eq 33 off)",
        ((CTL, 'tau_ext_swing=tau_sw if self.mode == "proposed" else None', "tau_ext_swing=None"),),
    ),
    Mutant(
        "observer-known-forces-dropped",
        "the leg observer is given zero ground forces instead of the WBC's (eq 17 without the QP forces)",
        (
            (
                CTL,
                "self.leg_observer.update(self._tau_prev, self._forces_prev,",
                "self.leg_observer.update(self._tau_prev, 0.0 * self._forces_prev,",
            ),
        ),
    ),
    Mutant(
        "observer-contact-ignores-switches",
        "the leg observer's contact set is the gait's stance only, not stance or switches",
        ((CTL, "stance_mask | contacts)", "stance_mask)"),),
    ),
    Mutant(
        "gait-ignores-switches",
        "touchdown only by the time-out, never by a closing foot switch",
        (
            (CTL, "right = sum(bool(contacts[i]) for i in fp[0]) >= n_min", "right = False"),
            (CTL, "left = sum(bool(contacts[i]) for i in fp[1]) >= n_min", "left = False"),
        ),
    ),
    Mutant(
        "planner-ignores-dcm-velocity",
        "the planner is given the CoM position as the DCM (xi = c, no c_dot / omega)",
        (
            (CTL, "xi_x = float(com[0]) + float(vcom[0]) / self.omega", "xi_x = float(com[0])"),
            (CTL, "xi_y = float(com[1]) + float(vcom[1]) / self.omega", "xi_y = float(com[1])"),
        ),
    ),
    Mutant(
        "planner-timing-ignored",
        "the step duration the planner optimises is not used (always the nominal)",
        ((CTL, "g.T = float(plan.T)", "g.T = g.T"),),
    ),
    Mutant(
        "swing-not-replanned",
        "the swing trajectory keeps the target of lift-off (no online re-planning, eq 24)",
        ((CTL, "swing._replan(t, np.array(foot_target), float(g.step_start + g.T))", "pass"),),
    ),
    Mutant(
        "velocity-integral-sign",
        "the per-step velocity correction integrates the error with the wrong sign",
        ((CTL, "err = np.asarray(cmd[:2]) - v_h", "err = v_h - np.asarray(cmd[:2])"),),
    ),
    Mutant(
        "com-height-ignores-ground",
        "the CoM height reference ignores the stance ground height (z_ref = 0.365 above z = 0)",
        ((CTL, "np.array((cx, cy, float(cop[2]) + cfg.com_height))", "np.array((cx, cy, cfg.com_height))"),),
    ),
    # --- issue 12 (the walker) and 13 (terrain)
    Mutant(
        "stop-ignored",
        "stop_walking() does nothing (the bug issue 12 found)",
        ((CTL, "        self.gait.stop()\n", "        pass\n"),),
    ),
    Mutant(
        "scuff-ends-the-step",
        "a toe scuff away from the foothold before T ends the step (no touchdown tolerance)",
        (
            (
                CTL,
                "if dx * dx + dy * dy > self.config.touchdown_tolerance**2 or self._on_edge_above_target(contacts):",
                "if self._on_edge_above_target(contacts):",
            ),
        ),
    ),
    Mutant(
        "edge-contact-ends-the-step",
        "a toe on a board's edge with the heel over the floor ends the step (no edge_contact_height rule)",
        (
            (
                CTL,
                "if dx * dx + dy * dy > self.config.touchdown_tolerance**2 or self._on_edge_above_target(contacts):",
                "if dx * dx + dy * dy > self.config.touchdown_tolerance**2:",
            ),
        ),
    ),
    Mutant(
        "drift-shift-ignored",
        "the DCM drift estimate is computed but not given to the planner",
        (
            (
                CTL,
                "ux, uy = self.drift.update(xi_x, xi_y, float(anchor[0]), float(anchor[1]))",
                "ux, uy = self.drift.update(xi_x, xi_y, float(anchor[0]), float(anchor[1]))\n        ux = uy = 0.0",
            ),
        ),
    ),
    Mutant(
        "swing-reach-unbounded",
        "the planner forgets the swing foot's lift-off point (no reach bound on the first foothold)",
        ((CTL, "self.planner.set_swing_origin(g.target)", "self.planner.set_swing_origin(None)"),),
    ),
    Mutant(
        "swing-rows-never-switch",
        "the heel's tracked axis never switches with the heading (turning in place loses the foot's yaw)",
        ((CTL, "along_x = abs(math.cos(g.heading)) >= abs(math.sin(g.heading))", "along_x = True"),),
    ),
    Mutant(
        "swing-target-stance-ground",
        "the swing foot aims at the stance foot's ground even when stepping down from a board",
        ((CTL, "ground = min(ground, g.swing_ground)", "ground = ground"),),
    ),
    Mutant(
        "late-descent-off",
        "the swing reference stops descending after T (late contact on lower ground)",
        ((SWING, "if t > self.t_touchdown and self.config.late_descent_acceleration > 0.0:", "if False:"),),
    ),
    Mutant(
        "touchdown-hold-off",
        "the stance compensation is not held through a touchdown impact",
        ((CTL, "if cfg.stance_touchdown_hold > 0 and tau_st is not None:", "if False:"),),
    ),
    Mutant(
        "summary-rmse-wrong",
        "the summary's force RMSE computed as a mean absolute component error",
        ((SCN, "rmse = float(np.sqrt(np.mean(np.sum(err**2, axis=1))))", "rmse = float(np.mean(np.abs(err)))"),),
    ),
)
