"""Behaviour of the controller layer in closed loop, each checked against physics, not against the code.

These are the tests that fail when the controller breaks while every stage alone still agrees with its
reference (a sign flipped in a compensation, a fall detector that never fires, a torque limit bypassed, a
summary metric computed wrong). ``tests/mutants/run_mutants.py`` plants such bugs one at a time and checks
that the CI selection catches each (docs/testing.md).

The runs are short (2-6 s of simulated time) and deterministic; where an outcome depends on the moment of a
push, the docstring says at which moments it was measured to hold.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import momentum_wbc
from momentum_wbc.controller import BipedController, ControllerConfig
from momentum_wbc.sim.plant import MujocoPlant
from momentum_wbc.sim.scenarios import (
    FALL_MAX_TILT,
    FALL_MIN_HEIGHT,
    PushConfig,
    has_fallen,
    run_scenario,
    scenario_defaults,
    with_push,
)

MODES = ("standard", "com", "proposed")
G = 9.81


def _contact_cop_x(plant) -> tuple[float, float]:
    """Centre of pressure (x) and total normal force from MuJoCo's own contact forces (simulator truth)."""
    import mujoco

    m, d = plant.model, plant.data
    fz = mx = 0.0
    f6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        mujoco.mj_contactForce(m, d, i, f6)
        fw = c.frame.reshape(3, 3).T @ f6[:3]
        fz += fw[2]
        mx += fw[2] * c.pos[0]
    return mx / fz, fz


# ------------------------------------------------------------------ a force on the standing robot's torso
@pytest.fixture(scope="module")
def standing_torso_push():
    """Each controller standing, written as a user's own loop; 1.5 N forward on the base from 1 s to 4 s.

    ``"proposed_leg"`` is mode proposed with the paper's stance source (``stance_compensation_source="leg"``)."""
    force = np.array([1.5, 0.0, 0.0])
    out = {}
    for name in (*MODES, "proposed_leg"):
        mode = "proposed" if name == "proposed_leg" else name
        cfg = ControllerConfig(stance_compensation_source="leg") if name == "proposed_leg" else None
        robot = momentum_wbc.load_robot("bruce")
        plant = MujocoPlant(robot)
        plant.reset(robot.stand_configuration())
        ctl = BipedController(robot, mode=mode, config=cfg)
        rows = []
        com_before = None
        for k in range(int(4.0 / ctl.config.dt)):
            t = plant.time
            q, v = plant.state()
            if t >= 1.0:
                plant.set_push(plant.base_body_id, force)
            tau, _, _, _ = ctl.step(t, q, v, plant.contacts())
            plant.step(tau, 2)
            if k == int(0.98 / ctl.config.dt):
                com_before = robot.com.copy()
            if t >= 3.0:  # settled: the slowest closed-loop pole (standing PD) is about 2.6 rad/s
                cop_x, fz = _contact_cop_x(plant)
                rows.append((robot.com[0], cop_x, fz, plant.push_point_world()[2]))
        rows = np.array(rows)
        out[name] = {
            "offset": float(rows[:, 0].mean() - com_before[0]),
            "cop_minus_com": float(np.mean(rows[:, 1] - rows[:, 0])),
            "fz": float(rows[:, 2].mean()),
            "h": float(rows[:, 3].mean()),
            "mass": robot.mass,
            "kp": ctl.config.standing_kp,
            "force": float(force[0]),
            "qp_failures": ctl.qp_failures,
        }
    return out


@pytest.mark.parametrize("mode", MODES)
def test_torso_force_moves_the_cop_by_f_h_over_mg(standing_torso_push, mode):
    """Moment balance about the CoM of a robot at rest: the CoP sits F h / (m g) ahead of the CoM, whatever
    the controller (h: height of the push point). A check that the push, the plant and the contact forces are
    what the other tests assume."""
    r = standing_torso_push[mode]
    assert r["fz"] == pytest.approx(r["mass"] * G, rel=0.01)
    predicted = r["force"] * r["h"] / (r["mass"] * G)
    assert r["cop_minus_com"] == pytest.approx(predicted, rel=0.1)
    assert r["qp_failures"] == 0


def test_standard_yields_to_a_torso_force_as_its_standing_pd_predicts(standing_torso_push):
    """No estimate: the standing CoM PD (stiffness ``standing_kp`` [N/m]) holds the force F at an offset
    F / kp in steady state (measured 17.5 mm for 15 mm predicted: the torso also pitches a little)."""
    r = standing_torso_push["standard"]
    predicted = r["force"] / r["kp"]
    assert predicted * 0.9 < r["offset"] < predicted * 1.35


def test_com_observer_cancels_a_torso_force(standing_torso_push):
    """The CoM-wrench observer estimates the force and the CoM task compensates it: the offset falls to a
    fraction of the uncompensated one (measured 3.0 mm against 17.5 mm; a flipped sign gives about 109 mm)."""
    r, std = standing_torso_push["com"], standing_torso_push["standard"]
    assert abs(r["offset"]) < 0.3 * std["offset"]


def test_leg_observer_does_not_see_a_torso_force_in_double_support(standing_torso_push):
    """The paper's leg observer models disturbances at the feet (eq 17). A force on the base that both
    contacts balance changes nothing in the legs' joint rows once the standing PD has absorbed it, so
    ``proposed`` with the paper's stance source yields like ``standard`` (measured 20.5 mm against 17.5 mm). A
    limitation of the method, kept visible: if a later observer sees torso forces, this test is the one to
    change."""
    r, std = standing_torso_push["proposed_leg"], standing_torso_push["standard"]
    assert 0.7 * std["offset"] < r["offset"] < 1.5 * std["offset"]


def test_proposed_cancels_a_torso_force_with_its_default_stance_source(standing_torso_push):
    """The default ``stance_compensation_source="com_wrench"``: proposed's CoM task compensates the CoM-wrench
    observer's force, so it holds the torso force as mode com does (a fraction of standard's offset) where the
    paper's stance source yields like standard (the test above)."""
    r, std = standing_torso_push["proposed"], standing_torso_push["standard"]
    assert abs(r["offset"]) < 0.3 * std["offset"]


# ------------------------------------------------------------------ a force on the swing foot in the air
def _swing_push_errors(mode: str, force) -> dict:
    """Walk at 0.2 m/s (user's own loop) and push the right foot with ``force`` through its first swing
    after 1.6 s. Returns the swing-foot tracking error during the push (after the observer's 60 ms rise)
    and the leg observer's swing estimate there."""
    robot = momentum_wbc.load_robot("bruce")
    plant = MujocoPlant(robot)
    plant.reset(robot.stand_configuration())
    ctl = BipedController(robot, mode=mode)
    force = np.asarray(force, dtype=float)
    errors, estimates = [], []
    pushed = pushing = False
    for _ in range(int(2.5 / ctl.config.dt)):
        t = plant.time
        q, v = plant.state()
        if t >= 0.3 and not ctl.gait.walking:
            ctl.start_walking(t)
        g = ctl.gait
        right_swing = g.walking and g.stance_side == "left"
        if right_swing and not pushed and t >= 1.6 and t - g.step_start < 0.01:
            pushed = pushing = True
        if pushing and not right_swing:
            pushing = False  # released at touchdown, as the paper's tether
        if pushing:
            plant.set_push(plant.foot_body_ids[0], force)
        else:
            plant.clear_push()
        cmd = (0.2 * min(1.0, max(0.0, t - 0.3)), 0.0, 0.0)
        tau, _, _, info = ctl.step(t, q, v, plant.contacts(), cmd)
        if pushing and 0.06 < t - g.step_start < 0.8 * g.T:
            ref = ctl.swing.evaluate(t)[0]
            errors.append(float(np.linalg.norm(robot.foot_pos[0] - ref)))
            if "f_hat_swing" in info["observer"]:
                estimates.append(info["observer"]["f_hat_swing"].copy())
        plant.step(tau, 2)
    assert len(errors) > 10, "the push window was not reached"
    return {"error": float(np.mean(errors)), "estimate": np.mean(estimates, axis=0) if estimates else None}


@pytest.fixture(scope="module")
def swing_pushes():
    return {(mode, fx): _swing_push_errors(mode, (fx, 0.0, 0.0)) for mode in MODES for fx in (3.0, -3.0)}


@pytest.mark.parametrize("fx", [3.0, -3.0])
def test_swing_foot_force_is_compensated_by_proposed_only(swing_pushes, fx):
    """Eq 33: ``proposed`` feeds the swing estimate through the projected dynamics and the swing foot keeps
    to its path; ``standard`` and ``com`` (whose CoM-wrench estimate never reaches the swing task) drift.
    Measured mean errors [mm] forward / backward: standard 30 / 65, com 32 / 66, proposed 9 / 30 (first version);
    with the gait's touchdown on the encoders (``touchdown_height``, eighteenth session) standard 36 / 43, com 28
    / 44, proposed 4 / 17 (before it 36 / 42, 35 / 42, 3.5 / 13).

    Each baseline against proposed: the assertion was ``com > 0.8 * standard`` (the two uncompensated swings
    alike) until the forward push's com run ended its pushed step at 0.15 s instead of 0.24 s: the foot, pushed
    16 mm below its path, is at the ground and now lands, so its mean covers a shorter swing (its error grows as
    standard's, 12 and 34 mm at 0.06 and 0.12 s against 13 and 33).
    """
    std, com, prop = (swing_pushes[(m, fx)]["error"] for m in MODES)
    assert prop < 0.6 * std
    assert prop < 0.6 * com
    est = swing_pushes[("proposed", fx)]["estimate"]
    assert est[0] == pytest.approx(fx, abs=1.0)  # measured 2.5 and -2.9 N of +-3 N
    assert abs(est[1]) < 1.0 and abs(est[2]) < 1.0


# ------------------------------------------------------------------ the paper's ordering, falls, limits, metrics
@pytest.fixture(scope="module")
def paper_swing_push():
    """Sec. 4.1.1: 5 N forward on the right swing foot for 0.2 s, first right swing after 3 s; run to 5.5 s."""
    return {
        mode: run_scenario(scenario_defaults("swing-push", controller=mode, duration=5.5))
        for mode in ("standard", "proposed")
    }


@pytest.fixture(scope="module")
def early_swing_push():
    """The same push at the first right swing after 2 s; run to 4.5 s."""
    return {
        mode: run_scenario(with_push(scenario_defaults("swing-push", controller=mode, duration=4.5), start=2.0))
        for mode in ("standard", "proposed")
    }


def test_paper_ordering_under_the_5N_swing_push(paper_swing_push, early_swing_push):
    """The paper's headline (Fig. 4): under the 5 N swing push the proposed controller keeps the swing foot
    within the paper's 2 cm and walks on; the standard WBC's foot drifts (and, in the paper, it falls).

    Measured on model 0.2.0 with its gait (2026-12-17, docs/walking_diagnosis.md section 13), swing error proposed
    / standard [cm] by onset: 1.6 s 1.4 / 8.8, 2.0 s 1.4 / 8.5, 2.4 s 1.4 / 8.5, 2.8 s 1.4 / 8.8, and the standard
    WBC walks at every onset. The paper's "standard falls" does not hold for us any more (on model 0.1.0 it fell
    at 1.6 and 2.0 s): what is tested is what holds, proposed within 2 cm and standard's error over 4 times it."""
    for runs in (early_swing_push, paper_swing_push):
        prop = runs["proposed"].summary
        assert not prop["fell"] and prop["qp_failures"] == 0
        assert prop["max_swing_foot_error_m"] < 0.02
        std = runs["standard"].summary
        assert std["max_swing_foot_error_m"] > 4 * prop["max_swing_foot_error_m"]


def test_torque_limits_hold_on_every_tick(paper_swing_push):
    """Box and coupled (knee-ankle) limits of the actuators on every tick of both runs, the falling one too."""
    robot = momentum_wbc.load_robot("bruce")
    tau_max = np.asarray(robot.torque_limits)
    coupled = robot.coupled_torque_limits
    for res in paper_swing_push.values():
        tau = res.log["tau"]
        assert np.isfinite(tau).all()
        assert np.all(np.abs(tau) <= tau_max + 1e-9)
        load = np.max(np.abs(tau) / tau_max)
        if coupled is not None:
            G_c, h_c = coupled
            assert np.all(tau @ np.asarray(G_c).T <= np.asarray(h_c) + 1e-9)
            load = max(load, np.max(tau @ np.asarray(G_c).T / np.asarray(h_c)))
        # the limits are reached (a run that never loads its actuators would prove nothing). Measured on model
        # 0.2.0: the box at 0.31-0.32 of its 10.5-21 N m, the knee-ankle rows at 0.62 of their 10.5 N m.
        assert load > 0.5


def test_fall_detector_fires_on_a_falling_robot():
    """15 N backward on the torso for 0.7 s while walking: the standard WBC goes over (measured on model 0.2.0:
    falls at 2.40 s; 12 N, the figure before, now fells it only at 3.90 s). The run must report the fall, at a
    tick where the logged state meets the fall criterion, and stop there."""
    cfg = scenario_defaults(
        "walk", controller="standard", duration=4.0,
        push=PushConfig(force=(-15.0, 0.0, 0.0), body="torso", start=1.5, duration=0.7),
    )  # fmt: skip
    res = run_scenario(cfg)
    s = res.summary
    assert s["fell"] and 1.5 < s["fall_time_s"] < 3.5
    log = res.log
    assert log["t"][-1] == pytest.approx(s["fall_time_s"])
    # the criterion re-evaluated from the logged MuJoCo state through the model's own kinematics
    from momentum_wbc.model import mujoco_to_pinocchio

    robot = momentum_wbc.load_robot("bruce")
    plant = MujocoPlant(robot)
    q, v = mujoco_to_pinocchio(log["qpos"][-1], np.zeros(plant.model.nv), plant.joint_map)
    robot.update(q, v)
    height = robot.com[2] - robot.point_pos[:, 2].min()
    tilt = math.acos(max(-1.0, min(1.0, robot.R_base[2, 2])))
    assert has_fallen(height, tilt)
    assert height < FALL_MIN_HEIGHT + 0.01 or tilt > FALL_MAX_TILT - 0.02  # at the first tick it fell, not later
    assert len(log["t"]) < cfg.duration / 0.002


def test_has_fallen_thresholds():
    assert has_fallen(0.30, 0.0) is False
    assert has_fallen(FALL_MIN_HEIGHT - 1e-3, 0.0) is True
    assert has_fallen(0.30, FALL_MAX_TILT + 1e-3) is True


def test_no_spurious_swing_force_while_walking_unpushed(paper_swing_push):
    """No force on the swing foot, none estimated: in the flat walk before the push (1-2.9 s) the swing
    estimate stays small (measured: median 0.5 N, p99 2.5 N, max 5.3 N). The lift-off transient, where the
    ground force decays while the WBC's force is already zero, is what the observer's contact set (stance or
    switches) keeps out of it (docs/controller.md: 100 N spikes otherwise)."""
    log = paper_swing_push["proposed"].log
    pre = (log["t"] > 1.0) & (log["t"] < 2.9)
    f = np.linalg.norm(log["f_hat_swing"][pre], axis=1)
    assert np.percentile(f, 99) < 4.0 and f.max() < 10.0


def test_a_walk_that_does_not_fall_stays_up(paper_swing_push):
    """The converse: a run reported standing kept its CoM near walking height on every tick."""
    res = paper_swing_push["proposed"]
    assert not res.summary["fell"]
    assert res.log["com"][:, 2].min() > 0.3


def test_summary_metrics_recomputed_from_the_log(paper_swing_push):
    """Each summary figure from the log by an independent computation (DESIGN.md's definitions)."""
    for res in paper_swing_push.values():
        s, log, cfg = res.summary, res.log, res.config
        t = log["t"]
        walking = t >= cfg.walk_start
        x0 = log["com"][np.flatnonzero(walking)[0]]
        assert s["distance_m"] == pytest.approx(np.hypot(*(log["com"][-1, :2] - x0[:2])), abs=1e-9)
        assert s["max_com_lateral_dev_m"] == pytest.approx(np.abs(log["com"][walking, 1] - x0[1]).max(), abs=1e-9)
        assert s["max_swing_foot_error_m"] == pytest.approx(np.nanmax(log["swing_err"][walking]), abs=1e-9)
        assert s["ticks"] == len(t)
        on = log["push_on"] > 0.5
        if res.config.controller == "proposed":
            e = np.linalg.norm(log["f_hat"][on] - log["push_force"][on], axis=1)
            assert s["force_estimate_rmse_N"] == pytest.approx(math.sqrt(np.mean(e**2)), rel=1e-9)
            # settle: first tick after which the error stays within 20 % of |F| to the end of the push
            within = e <= 0.2 * np.linalg.norm(log["push_force"][on][0])
            last_out = np.flatnonzero(~within)
            expected = 0.0 if not last_out.size else t[on][last_out[-1]] - t[on][0] + 0.002
            assert s["force_estimate_settle_s"] == pytest.approx(expected, abs=1e-9)
            assert 0.0 < s["force_estimate_settle_s"] < 0.15  # the observer's rise at 150 rad/s
            assert s["force_estimate_rmse_N"] < 3.0
        else:
            assert s["force_estimate_rmse_N"] is None


# ------------------------------------------------------------------ walking on raised ground
def test_com_height_follows_the_stance_ground_on_a_platform():
    """Walking in place on a 3 cm platform: the CoM task keeps ``com_height`` above the ground the stance foot
    stands on (eq 25 with z_ground from the touchdown), not above z = 0 (measured: 0.365 m above the platform;
    a reference that ignores the ground would sit 3 cm lower)."""
    from momentum_wbc.sim.plant import Board

    robot = momentum_wbc.load_robot("bruce")
    h = 0.03
    plant = MujocoPlant(robot, boards=[Board(x=0.0, y=0.0, length=2.0, width=2.0, height=h)])
    q0 = robot.stand_configuration()
    q0[2] += h
    plant.reset(q0)
    ctl = BipedController(robot, mode="proposed")
    heights = []
    for _ in range(int(3.0 / ctl.config.dt)):
        t = plant.time
        if t >= 0.5:
            ctl.start_walking(t)
        q, v = plant.state()
        tau, _, _, _ = ctl.step(t, q, v, plant.contacts(), (0.0, 0.0, 0.0))
        plant.step(tau, 2)
        if t > 1.5:
            heights.append(robot.com[2] - h)
    assert np.mean(heights) == pytest.approx(ctl.config.com_height, abs=0.008)


def test_touchdown_impacts_do_not_reach_the_com_task():
    """No external force in a flat walk: the stance compensation the CoM task receives (eq 27) stays small,
    while the leg observer's raw stance estimate carries each touchdown impact, which the WBC's forces do not
    know yet (issue 13: ``stance_touchdown_hold``). Measured 1-3 s: applied p99 3.7 N, max 4.9 N; raw p99 25 N,
    max 31 N; without the hold the applied equals the raw."""
    robot = momentum_wbc.load_robot("bruce")
    plant = MujocoPlant(robot)
    plant.reset(robot.stand_configuration())
    ctl = BipedController(robot, mode="proposed")
    applied, raw = [], []
    for _ in range(int(3.0 / ctl.config.dt)):
        t = plant.time
        if t >= 0.5:
            ctl.start_walking(t)
        q, v = plant.state()
        tau, _, _, info = ctl.step(t, q, v, plant.contacts(), (0.2 * min(1.0, max(0.0, t - 0.5)), 0.0, 0.0))
        plant.step(tau, 2)
        if t > 1.0:
            applied.append(np.linalg.norm(info["observer"]["stance_compensation"][:3]))
            raw.append(np.linalg.norm(info["observer"]["leg"].tau_ext_stance[:3]))
    assert np.percentile(raw, 99) > 15.0  # the impacts are there ...
    assert np.percentile(applied, 99) < 8.0 and max(applied) < 12.0  # ... and kept out of the CoM task


def _walk_under_6N_forward_torso_push(robot, ctl, onset=2.0, force=(6.0, 0.0, 0.0), duration=4.0, push_time=0.7):
    """A user's loop: walk 0.2 m/s from 0.5 s, 6 N forward on the torso (``force``) from ``onset`` for
    ``push_time`` (0.7 s), ``duration`` s in all.

    Yields ``(t, info)`` after each control step, before the plant steps (the caller may stop early).
    """
    plant = MujocoPlant(robot)
    plant.reset(robot.stand_configuration())
    for _ in range(int(duration / ctl.config.dt)):
        t = plant.time
        if t >= 0.5:
            ctl.start_walking(t)
        if onset <= t < onset + push_time:
            plant.set_push(plant.base_body_id, np.array(force, dtype=float))
        else:
            plant.clear_push()
        q, v = plant.state()
        tau, _, _, info = ctl.step(t, q, v, plant.contacts(), (0.2, 0.0, 0.0))
        yield t, info
        plant.step(tau, 2)


def test_first_foothold_stays_within_the_swing_foots_reach():
    """6 N forward on the torso for 0.7 s while walking: the recovery asks for long steps. Every plan's first
    foothold stays within ``swing_speed * T_ref`` of the swing foot's lift-off point along each axis, ``T_ref``
    the step's previous planned duration (the reach bound of issue 12, ``PlannerConfig.swing_speed``),
    checked against the foot's own lift-off position, except where the reach and the kinematic step limits do
    not meet and the foothold sits on the kinematic limit (``planner.step_planner._cut``). Measured: 0.0 mm beyond
    it; 65 mm without the bound; with ``force_feedforward=True`` (off by default) one backward step after the
    push sat on ``step_x_min`` 3.4 mm beyond the reach. With the model 0.2.0 defaults a backward step after the
    release sat 32 mm beyond it: eq 23 had shortened the step (0.196 -> 0.168 s) and kept the foothold on the
    reach written from the longer duration; the planner now re-solves until the plan is within its own reach
    (``tests/test_planner.py::test_a_plan_that_shortens_its_step_keeps_its_own_reach``)."""
    robot = momentum_wbc.load_robot("bruce")
    ctl = BipedController(robot, mode="proposed")
    pc = ctl.config.planner
    speed, t_min = pc.swing_speed, pc.t_min
    lift_off, start, T_prev, worst, steps, kinematic_wins = None, None, None, 0.0, 0, 0
    for t, info in _walk_under_6N_forward_torso_push(robot, ctl):
        g = ctl.gait
        if robot.com[2] < 0.3:  # fallen: what the planner plans for a robot on the ground is not checked
            break
        if g.walking and g.swing_side is not None:
            if start != g.step_start:  # a new step: where the swing foot lifts off
                start, T_prev, steps = g.step_start, None, steps + 1
                foot = 0 if g.swing_side == "right" else 1
                lift_off = robot.point_pos[robot.foot_point_index[foot]].mean(axis=0)[:2].copy()
            plan = info["plan"]
            if plan is not None and T_prev is not None and t - g.step_start > 0.01:
                excess = np.abs(plan.footholds[0] - lift_off) - speed * max(T_prev, t_min)
                # the documented exception (planner._cut): where the reach and the kinematic step limits do
                # not meet, the foothold sits on the kinematic limit
                c, s = math.cos(g.heading), math.sin(g.heading)
                d = plan.footholds[0] - g.stance_anchor[:2]
                step_x = c * d[0] + s * d[1]
                on_limit = min(abs(step_x - pc.step_x_min), abs(step_x - pc.step_x_max)) < 1e-3
                kinematic_wins += bool(on_limit and excess.max() > 1e-3)
                if not on_limit:
                    worst = max(worst, float(excess.max()))
            if plan is not None:
                T_prev = plan.T
    # the recovery was reached (10 steps, the push from 2.0 s); whether BRUCE walks on is the next test's
    assert steps >= 10
    assert worst < 1e-3
    assert kinematic_wins < 100  # measured with force_feedforward=True: one backward step at step_x_min


def test_swing_acceleration_bounds_the_swing_reference_in_the_loop():
    """``PlannerConfig.swing_acceleration`` in a user's loop (6 N forward on the torso, the recovery's steps are
    long and fast): the controller gives the planner the swing reference's state every tick, and the reference the
    WBC gets then stays within the bound horizontally (5 % for the sampling of ``quintic_reach``, after each step's
    first 10 ms, whose plan starts the swing from rest), where without the bound it reaches more than twice it.
    Measured: 15.0 m/s^2 with the bound at 15 (BRUCE falls at the recovery then, too slow a swing: the check runs
    until the fall), 70 m/s^2 without."""
    import dataclasses

    def peak(a_max):
        robot = momentum_wbc.load_robot("bruce")
        base = ControllerConfig()
        cfg = dataclasses.replace(base, planner=dataclasses.replace(base.planner, swing_acceleration=a_max))
        ctl = BipedController(robot, mode="proposed", config=cfg)
        worst = 0.0
        for t, _ in _walk_under_6N_forward_torso_push(robot, ctl, duration=3.0):
            g = ctl.gait
            if robot.com[2] < 0.3:
                break
            if g.walking and g.swing_side is not None and t - g.step_start > 0.01:
                _, _, acc = ctl.swing.evaluate(t)
                worst = max(worst, float(np.max(np.abs(acc[:2]))))
        return worst

    a_max = 15.0
    assert peak(a_max) <= 1.05 * a_max
    assert peak(math.inf) > 2.0 * a_max


def test_proposed_walks_on_after_6N_forward_on_the_torso_at_any_of_four_onsets():
    """6 N forward on the torso for 0.7 s from 2.0, 2.06, 2.12 and 2.18 s (the loop of the test above). With the
    model 0.2.0 defaults proposed fell at all four onsets in the scenario runner, after the push's release
    (`benchmarks/push_cells.py torso standard,com,proposed "" --cases torso_fwd --force 6 --onsets
    2.0,2.06,2.12,2.18,3.0,3.12,3.24,3.36`: standard 5/8, com 6/8, proposed 2/8), and 3 of 4 in this loop (a
    strict xfail). With the CoM task's horizontal weight at 50 (docs/walking_diagnosis.md, section 15) and the
    drift estimate bounded to 2 cm (section 16) the same sweep gives standard 7/8, com 8/8, proposed 8/8. One
    onset would pass by chance at the edge, so all four must walk."""
    survived = []
    for onset in (2.0, 2.06, 2.12, 2.18):
        robot = momentum_wbc.load_robot("bruce")
        for _ in _walk_under_6N_forward_torso_push(robot, BipedController(robot, mode="proposed"), onset):
            if robot.com[2] < 0.3:
                break
        survived.append(robot.com[2] > 0.3)
    assert all(survived), survived


def _walks_after_10N_forward(config, onsets) -> list[bool]:
    """Proposed, the loop above with 10 N forward on the torso for 0.7 s, 4.5 s: walked per onset."""
    walked = []
    for onset in onsets:
        robot = momentum_wbc.load_robot("bruce")
        ctl = BipedController(robot, mode="proposed", config=config)
        for _ in _walk_under_6N_forward_torso_push(robot, ctl, onset, (10.0, 0.0, 0.0), 4.5):
            if robot.com[2] < 0.3:
                break
        walked.append(bool(robot.com[2] > 0.3))
    return walked


ONSETS_10N = (2.0, 2.06, 2.12, 2.18, 2.24, 2.30)


@pytest.mark.parametrize("onset", ONSETS_10N)
def test_proposed_walks_on_after_10N_forward_on_the_torso(onset):
    """10 N forward on the torso for 0.7 s while walking 0.2 m/s (issue 12), six onsets over a stride. The
    planner leans into the CoM-wrench observer's force along the heading (``force_feedforward``) and the CoM
    task compensates it (``stance_compensation_source="com_wrench"``); its step region has its outer corners
    cut (``PlannerConfig.step_y_slope``, ninth session): measured 6 of 6 onsets walk. With the step box
    without the cut 4 of 6 (the slow test below), with the sixth session's observer use 0 of 6. Over 24 onsets
    of the battery's stride the cut walks 24 of 24 (docs/walking_diagnosis.md, section 20), so all six are
    asked. With the hip yaws held within +-0.8 rad (``BRUCE_JOINT_RANGES``, thirteenth session) all six walk;
    within +-0.6 rad the 2.0 s onset falls at 3.01 s, running forward at ``t_min`` steps with the hip yaws held
    at the range (docs/walking_diagnosis.md, section 23)."""
    assert _walks_after_10N_forward(None, (onset,)) == [True]


def _box_step_region() -> ControllerConfig:
    """The controller's defaults with the eighth session's step box (0.20 m wide, no corner cut)."""
    import dataclasses

    base = ControllerConfig()
    return dataclasses.replace(base, planner=dataclasses.replace(base.planner, step_y_max=0.20, step_y_slope=0.0))


@pytest.mark.slow
def test_10N_forward_fells_proposed_at_some_onsets_in_the_uncut_step_box():
    """The counterfactual of the test above: the step box without the corner cut (measured 4 of 6: falls at
    2.84 s and 3.56 s after the 2.0 s and 2.24 s onsets; the long and wide recovery steps of
    docs/walking_diagnosis.md, section 20)."""
    walked = _walks_after_10N_forward(_box_step_region(), ONSETS_10N)
    assert sum(walked) <= 5, walked


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_proposed_walks_on_after_8N_sideways_on_the_torso(side):
    """8 N to the left or right on the torso for 0.5 s while walking 0.2 m/s (issue 12), three onsets in the
    loop above. With BRUCE's 0.20 m width bound the outward steps sat on it at ``t_min`` with the DCM 8-24 cm
    outside the new stance foot (docs/walking_diagnosis.md, section 20); the controller's 0.24 m, cut at the
    corners, walks every onset here (and 48 of 48 battery onsets over 3.00-3.46 s). Measured with the 0.20 m
    box: left 6 of 6, right 5 of 6 at 2.0-2.3 s (fell at 3.27 s after the 2.18 s onset)."""
    for onset in (2.12, 2.18, 2.24):
        robot = momentum_wbc.load_robot("bruce")
        ctl = BipedController(robot, mode="proposed")
        t_end = 0.0
        for t, _ in _walk_under_6N_forward_torso_push(robot, ctl, onset, (0.0, 8.0 * side, 0.0), 4.5, 0.5):
            t_end = t
            if robot.com[2] < 0.3:
                break
        assert robot.com[2] > 0.3, f"fell at {t_end:.2f} s after the push at {onset} s"


@pytest.mark.slow
def test_10N_forward_fells_proposed_without_the_force_feedforward():
    """The counterfactual of the test above: the sixth session's settings (no feed-forward, the paper's stance
    source) fall at every onset (measured 0 of 6, 2.80-3.11 s). Those settings had the switches' touchdown: with
    the gait's touchdown on the encoders (``touchdown_height``, the eighteenth session's default) the same
    settings walk 4 of the 6 onsets (2.00 and 2.12 s fall), so the counterfactual keeps ``touchdown_height=None``."""
    cfg = ControllerConfig(force_feedforward=False, stance_compensation_source="leg", touchdown_height=None)
    walked = _walks_after_10N_forward(cfg, ONSETS_10N)
    assert sum(walked) <= 1, walked


@pytest.mark.parametrize("mode", ["standard", "proposed"])
def test_walks_on_after_6N_backward_on_the_torso_at_any_of_four_onsets(mode):
    """6 N backward on the torso for 0.7 s from 2.0, 2.06, 2.12 and 2.18 s while walking 0.2 m/s forward (the
    loop above), 4.5 s. The DCM-drift estimate learnt the push (-4.9 cm at the release) a step late and forgot
    it over 2-3 steps, so after the release the planner placed the feet for a force that had gone; the DCM ran
    ahead, the steps went to their bounds and the swing heel dragged (docs/walking_diagnosis.md, section 16).
    With the estimate's default limit of 0.15 m, measured in this loop: standard falls at all four onsets
    (3.36-3.95 s), proposed at 2.0 s, com walks; with the controller's 0.02 m every mode walks at all four."""
    for onset in (2.0, 2.06, 2.12, 2.18):
        robot = momentum_wbc.load_robot("bruce")
        ctl = BipedController(robot, mode=mode)
        t_end = 0.0
        for t, _ in _walk_under_6N_forward_torso_push(robot, ctl, onset, (-6.0, 0.0, 0.0), 4.5):
            t_end = t
            if robot.com[2] < 0.3:
                break
        assert robot.com[2] > 0.3, f"fell at {t_end:.2f} s after the push at {onset} s"


@pytest.mark.parametrize("mode", ["com", "proposed"])
def test_planner_leans_into_a_known_torso_force(mode):
    """3 N sideways on the torso while walking at 0.2 m/s: the planner's force feed-forward
    (``ControllerConfig.force_feedforward``) shifts its DCM by ``f / (m omega^2)`` (2.5 cm; a line foot moves no
    CoP sideways, so none of it is paid for inside the foot), and the DCM-drift estimate, which now learns only
    what the feed-forward leaves, does not count the force twice. Mode ``proposed`` gets the force from the
    CoM-wrench observer it runs for the planner (its leg observer does not see a base force)."""
    robot = momentum_wbc.load_robot("bruce")
    plant = MujocoPlant(robot)
    plant.reset(robot.stand_configuration())
    # lateral on in both modes (proposed's default leans along the heading only): the lean is what is checked
    cfg = ControllerConfig(force_feedforward=True, force_feedforward_lateral=True)
    ctl = BipedController(robot, mode=mode, config=cfg)
    force = 3.0
    expected = force / (robot.mass * ctl.omega**2)
    shift, drift = [], []
    for _ in range(int(4.5 / ctl.config.dt)):
        t = plant.time
        if t >= 0.5:
            ctl.start_walking(t)
        if t >= 1.5:
            plant.set_push(plant.base_body_id, np.array([0.0, force, 0.0]))
        q, v = plant.state()
        tau, _, _, _ = ctl.step(t, q, v, plant.contacts(), (0.2, 0.0, 0.0))
        plant.step(tau, 2)
        if t >= 3.0:
            shift.append(ctl.force_shift[1])
            drift.append(ctl.drift.u[1])
    assert robot.com[2] > 0.3
    assert abs(np.mean(shift) - expected) < 0.25 * expected, (np.mean(shift), expected)
    assert abs(np.mean(drift)) < 0.4 * expected, np.mean(drift)


def test_proposed_leans_along_the_heading_less_what_the_cop_pays():
    """Proposed's defaults (the seventh session): a constant 6 N forward and 2 N sideways torso force while walking
    0.2 m/s. The planner's shift ``u_f`` along the heading is ``d - a``: ``d = f / (m omega^2)`` (5.0 cm) less the
    CoP shift ``a`` the compensated CoM task makes inside the foot, clipped to the foot's 3.25 cm (so 1.8 cm from
    the applied force). Measured: 2.4 cm, from a CoM-wrench estimate of 6.8 N (the estimate also holds the
    ground forces the WBC asked for and did not get). Across the heading it is zero (``force_feedforward_lateral``;
    in the world frame below 1e-12 m while walking straight). Without the CoP part the shift would be 5 cm,
    without the feed-forward 0."""
    robot = momentum_wbc.load_robot("bruce")
    plant = MujocoPlant(robot)
    plant.reset(robot.stand_configuration())
    ctl = BipedController(robot, mode="proposed")
    force = np.array([6.0, 2.0, 0.0])
    shift = []
    for _ in range(int(4.5 / ctl.config.dt)):
        t = plant.time
        if t >= 0.5:
            ctl.start_walking(t)
        if t >= 1.5:
            plant.set_push(plant.base_body_id, force)
        q, v = plant.state()
        tau, _, _, _ = ctl.step(t, q, v, plant.contacts(), (0.2, 0.0, 0.0))
        plant.step(tau, 2)
        if t >= 3.0:
            shift.append(ctl.force_shift)
    assert robot.com[2] > 0.3
    shift = np.array(shift)
    k = 1.0 / (robot.mass * ctl.omega**2)
    expected = force[0] * k - min(force[0] * k, ctl._cop_half[0])  # the heading is the world x here (no turn)
    assert 0.5 * expected < shift[:, 0].mean() < 2.0 * expected, (shift[:, 0].mean(), expected)
    assert np.abs(shift[:, 1]).max() < 1e-3  # zero in the heading frame; 2 N across would lean 1.7 cm


def test_stepping_in_place_stays_near_its_start_with_the_path_p_term():
    """Zero command as a step at 0.5 s (the battery's ``cmd in-place`` case, truth state), proposed mode, 4 s,
    with the gated path P term on (``path_proportional_gain=2.5``, an option, off by default):
    the CoM's largest horizontal distance from where it stood when told to walk. The excursion is the start:
    the velocity and path integrals learn the gait's forward bias (0.1-0.13 m/s) over about 2 s, and without
    the term the robot marches 13.4 cm away by 2.5 s; with it 9.3 cm at 1.58 s (docs/walking_diagnosis.md,
    section 14). Bound: 11 cm."""
    excursion, _ = _walk_in_place(ControllerConfig(path_proportional_gain=2.5), duration=4.5)
    assert excursion < 0.11, excursion


def _walk_in_place(config: ControllerConfig, yaw_rate: float = 0.0, duration: float = 6.5) -> tuple[float, dict]:
    """The battery's ``cmd in-place`` / ``cmd yaw+...`` start (command as a step at the 0.5 s walk start), proposed,
    truth: the CoM's largest horizontal distance from where it stood when told to walk [m], and the log."""
    cfg = scenario_defaults("walk", controller="proposed", duration=duration, command=(0.0, 0.0, yaw_rate),
                            command_ramp=0.0, controller_config=config)  # fmt: skip
    res = run_scenario(cfg)
    assert not res.summary["fell"]
    log = res.log
    com = log["com"][log["t"] >= cfg.walk_start, :2]
    return float(np.linalg.norm(com - com[0], axis=1).max()), log


def test_stepping_in_place_holds_its_start_with_the_gait_trim():
    """Issue 12 asks 3 cm from the start stepping in place. The gait's own forward bias (about 3.4 cm of DCM per
    step: docs/walking_diagnosis.md, section 15) is learnt online by the drift estimate and the velocity and
    path integrals, from zero at each start: without a trim BRUCE marches 9 cm in its first 1.5 s. With
    BRUCE's trim (``ControllerConfig.gait_trim``, what those estimates converge to) the learning starts
    there. 6 s from the walk start: measured 2.1 cm (20 s in the battery: 2.1 cm), bound 3 cm; without the
    trim measured 9.2 cm, bound > 6 cm (section 19)."""
    from momentum_wbc.planner.trim import GaitTrim

    trimmed, _ = _walk_in_place(ControllerConfig())
    assert trimmed < 0.03, trimmed
    untrimmed, _ = _walk_in_place(ControllerConfig(gait_trim=GaitTrim()))
    assert untrimmed > 0.06, untrimmed


def test_turning_in_place_turns_at_the_commanded_rate_and_stays_put():
    """Turning in place at 0.5 rad/s (the battery's ``cmd yaw+0.5``), 6 s: the base turns at the commanded rate
    and the CoM stays within the issue's 5 cm of its start. The gait heading was the landed foot's planned yaw,
    which eq 23 advances by ``yaw_rate * T_nom`` per step however long the step lasts: 4 % fast on BRUCE,
    the controller's commanded path turned with it and an arc at 0.2 m/s and 0.3 rad/s left its commanded
    path by 10 cm in 20 s (docs/walking_diagnosis.md, section 19). Now the heading is the command integrated in
    time. Measured: yaw rate over 2-6.5 s 0.5000 rad/s (0.52 before), CoM 2.5 cm from its start; bounds 0.5 %
    and 5 cm."""
    excursion, log = _walk_in_place(ControllerConfig(), yaw_rate=0.5)
    t, yaw = log["t"], np.unwrap(log["base_rpy"][:, 2])
    late = t >= 2.0
    rate = float(np.polyfit(t[late], yaw[late], 1)[0])
    assert rate == pytest.approx(0.5, rel=5e-3), rate
    assert excursion < 0.05, excursion


def _ground_force(plant) -> tuple[np.ndarray, float]:
    """Total ground force on the robot (world frame) and the x of its centre of pressure, from MuJoCo's contacts."""
    import mujoco

    m, d = plant.model, plant.data
    f, mx, f6 = np.zeros(3), 0.0, np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        mujoco.mj_contactForce(m, d, i, f6)
        fw = c.frame.reshape(3, 3).T @ f6[:3]
        if m.geom_bodyid[c.geom2] == 0:  # the force on geom1 is the opposite of the one on geom2
            fw = -fw
        f += fw
        mx += fw[2] * c.pos[0]
    return f, mx / max(f[2], 1e-9)


def _stepping_in_place_decomposition(mode: str, duration: float = 3.5) -> dict:
    """Stepping in place (zero command, walk start 0.5 s), per step after 1 s: what each part of the motion does
    to the DCM at the step's end against eq 20 about the stance anchor ``p_0``, i.e.
    ``omega * int_0^T e^{omega (T - s)} (p_0 - q(s)) ds`` along x [m] for a point ``q``: the WBC's planned
    ``x_c - xdd_qp / omega^2``, the executed ``x_c - xdd / omega^2`` (``xdd`` from MuJoCo's ground force) and
    MuJoCo's centre of pressure; and the model checks: the controller's CoM against MuJoCo's, the CoM's
    height above the stance sole against the planner's ``com_height`` (the LIPM's ``omega``)."""
    robot = momentum_wbc.load_robot("bruce")
    plant = MujocoPlant(robot)
    plant.reset(robot.stand_configuration())
    ctl = BipedController(robot, mode=mode)
    w, dt, mass = ctl.omega, ctl.config.dt, robot.mass
    steps, cur, com_err, heights = [], None, 0.0, []
    for _ in range(int(duration / dt)):
        t = plant.time
        if t >= 0.5:
            ctl.start_walking(t)
        q, v = plant.state()
        tau, _, _, info = ctl.step(t, q, v, plant.contacts(), (0.0, 0.0, 0.0))
        com_err = max(com_err, float(np.linalg.norm(plant.data.subtree_com[1] - robot.com)))  # the same state
        x_c = float(robot.com[0])
        g = ctl.gait
        p_qp = x_c - float(info["wbc"].nu_dot[0]) / w**2
        plant.step(tau, 1)
        f1, cop1 = _ground_force(plant)
        plant.step(tau, 1)
        f2, cop2 = _ground_force(plant)
        if not g.walking or t < 1.0:
            continue
        if cur is None or cur[0] != g.step_start:
            if cur is not None:
                steps.append(cur)
            cur = (g.step_start, [])
        a = float(g.stance_anchor[0])
        p_true = x_c - 0.5 * (f1[0] + f2[0]) / (mass * w**2)
        cur[1].append((t - g.step_start, a - p_qp, a - p_true, a - 0.5 * (cop1 + cop2)))
        heights.append(float(robot.com[2]) - float(g.stance_anchor[2]))
    assert robot.com[2] > 0.3
    out = []
    for _, rows in steps[:-1]:
        s, e_qp, e_true, e_cop = (np.array(c) for c in zip(*rows, strict=True))
        weight = w * np.exp(w * (s[-1] + dt - s)) * dt
        late = s >= 0.02  # after the touchdown impact
        out.append((weight @ e_qp, weight @ e_cop, weight @ np.where(late, e_true - e_qp, 0.0),
                    weight @ np.where(late, 0.0, e_true - e_qp)))  # fmt: skip
    return {
        "excess": np.array(out),
        "com_error": com_err,
        "height": float(np.mean(heights)),
        "com_height": ctl.config.com_height,
    }


@pytest.mark.parametrize("mode", MODES)
def test_the_planners_model_matches_the_robot_stepping_in_place(mode):
    """Issue 12: stepping in place, the planner's footholds (eqs 20-23) walked BRUCE forward. The candidates on
    the planner's side, measured and excluded (docs/walking_diagnosis.md, section 15), each with a check that
    fails if it comes back:

    * the CoM the planner and the WBC use is MuJoCo's (0.35 mm at most, MuJoCo's value being one physics
      step old; bound 2 mm);
    * the LIPM's height ``com_height`` (0.365 m) is the CoM's mean height above the stance sole (0.3654-0.3671 m:
      ``omega`` within 0.3 %); bound 1 cm;
    * the centre of pressure the robot walks on, against the planner's anchor (the foot's contact-point
      centre): its effect on the DCM at the step's end is 1.2-1.7 cm per step (the CoP sits 0.4-0.9 cm behind
      the centre on average); bound 3 cm, which an anchor put 1.5 cm ahead of the centre reaches (3.0 cm
      measured; 1.5 cm behind gives 0);
    * the robot does what the WBC plans, outside the touchdown impact (the first 20 ms): 0.15-0.2 cm per step
      of DCM effect between the executed and the planned CoM acceleration; bound 0.6 cm.

    What does move the DCM forward, measured here but not bounded: the WBC's own plan (1.8-2.2 cm per step
    with the defaults, 2.3 cm with the paper's CoM-task weights: the QP pays the swing leg's angular-momentum
    rate with the CoM's horizontal force, which the line foot's CoP cannot carry just after lift-off) and the
    touchdown impact (1.0-1.1 cm, a forward ground impulse of about 0.12 N s)."""
    r = _stepping_in_place_decomposition(mode)
    excess = r["excess"]
    assert len(excess) >= 8
    planned, cop, execution, impact = excess.mean(axis=0)
    assert r["com_error"] < 0.002, r["com_error"]
    assert abs(r["height"] - r["com_height"]) < 0.01, (r["height"], r["com_height"])
    assert abs(cop) < 0.03, (planned, cop, execution, impact)
    assert abs(execution) < 0.006, (planned, cop, execution, impact)


#: Two of the soak's falls (``benchmarks/soak.py``, heading frame, seeds 24 and 29) as a user's loop: the joystick
#: commands and the torso push (world frame) up to the fall, values as the soak prints them.
SOAK_SCENARIOS = {
    "seed24_right_push_turning_back_left": (
        ((0.5, (0.04, 0.0, 0.06)), (6.78, (-0.25, 0.07, 0.32))), (7.15, 0.5, (3.4, -6.7, 0.0))),
    "seed29_forward_push_turning": (
        ((0.5, (0.01, -0.07, -0.37)), (4.58, (-0.07, -0.14, -0.26))), (5.75, 0.7, (-1.6, -9.7, 0.0))),
}  # fmt: skip


def _soak_scenario_fall(name: str, config, duration: float = 10.0):
    """The scenario's fall time in a user's loop (CoM 0.22 m above the lowest contact point), None if it walks."""
    commands, (t_push, push_time, force) = SOAK_SCENARIOS[name]
    robot = momentum_wbc.load_robot("bruce")
    ctl = BipedController(robot, mode="proposed", config=config)
    plant = MujocoPlant(robot)
    plant.reset(robot.stand_configuration())
    cmd = (0.0, 0.0, 0.0)
    for _ in range(int(duration / ctl.config.dt)):
        t = plant.time
        if t >= 0.5:
            ctl.start_walking(t)
        for t_cmd, c in commands:
            if t >= t_cmd:
                cmd = c
        if t_push <= t < t_push + push_time:
            plant.set_push(plant.base_body_id, np.array(force))
        else:
            plant.clear_push()
        q, v = plant.state()
        tau, _, _, _ = ctl.step(t, q, v, plant.contacts(), cmd)
        if robot.com[2] - robot.point_pos[:, 2].min() < 0.22:
            return t
        plant.step(tau, 2)
    return None


@pytest.mark.parametrize("name", sorted(SOAK_SCENARIOS))
def test_proposed_walks_the_soaks_pushes_while_turning(name):
    """A torso push while turning (soak seeds 24 and 29): the QP used the swing leg as a reaction wheel for the
    base's yaw, the leg turned to its +-pi/2 hip-yaw stop and BRUCE fell (docs/walking_diagnosis.md, section 23).
    With the hip yaws held within +-0.8 rad by the joint-limit task (``BRUCE_JOINT_RANGES``, the default) both
    walk the 10 s; the slow test below checks that with the model's hip-yaw limits they fall (measured at 8.48 s
    and 7.06 s). The soak's own seed 29 still falls at +-0.8 rad (7.82 s); this loop replays its commands and
    push as the soak prints them, rounded."""
    assert _soak_scenario_fall(name, None) is None


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SOAK_SCENARIOS))
def test_the_soaks_pushes_while_turning_fell_without_the_hip_yaw_range(name):
    """The counterfactual of the test above: the model's hip-yaw limits (+-pi/2) in the joint-limit task."""
    import dataclasses

    base = ControllerConfig()
    assert base.wbc.joint_ranges
    config = dataclasses.replace(base, wbc=dataclasses.replace(base.wbc, joint_ranges=()))
    assert _soak_scenario_fall(name, config) is not None
