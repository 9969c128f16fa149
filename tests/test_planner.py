"""Tests of the DCM step planner (eq 23) and the LIPM/DCM utilities (eqs 18-22)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import qpsolvers
from hypothesis import given, settings
from hypothesis import strategies as st

from momentum_wbc.exceptions import InputError
from momentum_wbc.planner import (
    DCMStepPlanner,
    PlannerConfig,
    dcm,
    dcm_offset,
    dcm_trajectory,
    dcm_velocity,
    lipm_omega,
    nominal_step,
)
from momentum_wbc.qp import QPResult

CFG = PlannerConfig()
OMEGA = math.sqrt(9.81 / 0.365)


def rot(a):
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def steady_dcm(p0, yaw, side, t0, command=(0.0, 0.0, 0.0), cfg=CFG):
    """DCM of the periodic nominal gait at time t0 of a step on p0 (eq 21 from the nominal offset)."""
    b = rot(yaw) @ np.array(nominal_step(cfg, command).offset(side))
    return np.asarray(p0) + b * math.exp(cfg.omega * t0)


@pytest.fixture(scope="module")
def planner():
    return DCMStepPlanner(CFG)


# --- LIPM / DCM utilities -------------------------------------------------------------------------------
def test_omega_and_dcm_relations():
    assert lipm_omega(0.365) == pytest.approx(OMEGA)
    assert CFG.omega == pytest.approx(OMEGA)
    x, xd = np.array([0.1, -0.02]), np.array([0.3, 0.1])
    xi = dcm(x, xd, OMEGA)
    np.testing.assert_allclose(xi, x + xd / OMEGA)
    p = np.array([0.05, 0.0])
    np.testing.assert_allclose(dcm_velocity(xi, p, OMEGA), OMEGA * (xi - p))
    # eq 21 solves eq 20: finite-difference derivative equals omega (xi - p).
    t, h = 0.1, 1e-6
    d = (dcm_trajectory(xi, p, OMEGA, t + h) - dcm_trajectory(xi, p, OMEGA, t - h)) / (2 * h)
    np.testing.assert_allclose(d, OMEGA * (dcm_trajectory(xi, p, OMEGA, t) - p), rtol=1e-6)
    assert dcm_trajectory(xi, p, OMEGA, np.array([0.0, 0.1])).shape == (2, 2)
    np.testing.assert_allclose(dcm_offset(xi, p), xi - p)


def test_nominal_offsets_are_periodic():
    """Eq 22: b_{k+1} = b_k e^{omega T} - l_{k+1} for the nominal offsets and steps of a command."""
    for command in [(0.0, 0.0, 0.0), (0.3, 0.0, 0.0), (0.2, 0.1, 0.0), (-0.2, -0.15, 0.0)]:
        nom = nominal_step(CFG, command)
        for stance, landing in (("right", "left"), ("left", "right")):
            b_k = np.array(nom.offset(stance))
            b_next = np.array(nom.offset(landing))
            l_next = np.array(nom.step(landing))
            np.testing.assert_allclose(b_k * nom.sigma - l_next, b_next, atol=1e-12)


def test_nominal_step_in_place_and_signs():
    nom = nominal_step(CFG)
    assert nom.length == 0.0 and nom.drift == 0.0 and nom.duration == 0.24 and nom.width == 0.14
    assert nom.sigma == pytest.approx(math.exp(OMEGA * 0.24))
    # Right stance: the DCM sits inside (to the left of) the stance foot, by w / (1 + sigma).
    assert nom.offset("right")[1] == pytest.approx(0.14 / (1 + nom.sigma))
    assert nom.offset("left")[1] == pytest.approx(-0.14 / (1 + nom.sigma))
    assert nom.step("left") == (0.0, 0.14) and nom.step("right") == (0.0, -0.14)


def test_nominal_step_respects_limits():
    fast = nominal_step(CFG, (2.0, 1.0, 5.0))
    assert fast.duration == pytest.approx(CFG.t_min)  # shortened to fit the length limit, down to t_min
    assert fast.length == pytest.approx(CFG.step_x_max)
    assert abs(fast.drift) <= 0.06 + 1e-12 and fast.yaw_step == CFG.max_yaw_step
    mid = nominal_step(CFG, (0.9, 0.0, 0.0))
    assert mid.duration == pytest.approx(0.2 / 0.9) and mid.length == pytest.approx(0.2)


# --- step planner ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("side", ["right", "left"])
@pytest.mark.parametrize("t0", [0.0, 0.08, 0.2])
def test_zero_velocity_steady_state_steps_in_place(planner, side, t0):
    p0 = np.array([0.4, -0.07 if side == "right" else 0.07])
    plan = planner.plan(steady_dcm(p0, 0.0, side, t0), p0, 0.0, side, t0, (0.0, 0.0, 0.0))
    assert plan.found
    assert plan.T == pytest.approx(0.24, abs=1e-7)
    assert plan.time_remaining == pytest.approx(0.24 - t0, abs=1e-7)
    s = 1.0 if side == "right" else -1.0
    expect_y = [p0[1] + s * 0.14, p0[1], p0[1] + s * 0.14]
    np.testing.assert_allclose(plan.footholds[:, 0], p0[0], atol=1e-7)
    np.testing.assert_allclose(plan.footholds[:, 1], expect_y, atol=1e-7)
    b_in = 0.14 / (1 + math.exp(OMEGA * 0.24))
    np.testing.assert_allclose(plan.offsets[:, 1], [-s * b_in, s * b_in, -s * b_in], atol=1e-7)
    np.testing.assert_allclose(plan.offsets[:, 0], 0.0, atol=1e-7)
    assert plan.sides == (("left", "right", "left") if side == "right" else ("right", "left", "right"))


def test_closed_loop_lipm_stays_periodic():
    """Integrate eq 20 under the planner's footholds and timing: the gait stays on the nominal cycle."""
    pl = DCMStepPlanner(CFG)
    dt = 0.002
    p0, side, t0 = np.array([0.0, -0.07]), "right", 0.0
    xi = steady_dcm(p0, 0.0, side, 0.0)
    durations, ys = [], []
    for _ in range(6):
        while True:
            plan = pl.plan(xi, p0, 0.0, side, t0)
            if t0 + dt >= plan.T - 1e-9:
                break
            xi = p0 + (xi - p0) * math.exp(OMEGA * dt)
            t0 += dt
        rest = plan.T - t0
        xi = p0 + (xi - p0) * math.exp(OMEGA * rest)
        durations.append(t0 + rest)
        p0, side, t0 = plan.footholds[0].copy(), plan.sides[0], 0.0
        ys.append(p0[1])
    np.testing.assert_allclose(durations, 0.24, atol=1e-6)
    np.testing.assert_allclose(np.abs(ys), 0.07, atol=1e-6)


def test_walking_command_gives_nominal_gait(planner):
    command = (0.3, 0.05, 0.0)
    nom = nominal_step(CFG, command)
    p0, yaw = np.array([1.0, 2.0]), 0.7
    plan = planner.plan(steady_dcm(p0, yaw, "left", 0.05, command), p0, yaw, "left", 0.05, command)
    steps = np.diff(np.vstack([p0, plan.footholds]), axis=0) @ rot(yaw)  # in the heading frame
    np.testing.assert_allclose(steps[:, 0], nom.length, atol=1e-7)
    np.testing.assert_allclose(steps[:, 1], [-0.14 + nom.drift, 0.14 + nom.drift, -0.14 + nom.drift], atol=1e-7)
    assert plan.T == pytest.approx(nom.duration, abs=1e-7)


def closed_form(cfg, xi, p0, yaw, side, t0, command):
    """Equality-constrained least squares of eq 23 built independently in the world frame, solved by KKT."""
    n_s = cfg.horizon
    nom = nominal_step(cfg, command)
    sig = math.exp(cfg.omega * nom.duration)
    R = rot(yaw)
    n = 4 * n_s + 1
    rows, refs, weights = [], [], []
    E, f = np.zeros((2 * n_s, n)), np.zeros(2 * n_s)
    for k in range(1, n_s + 1):
        landing = ("left" if side == "right" else "right") if k % 2 else side
        s = 1.0 if landing == "right" else -1.0  # stance side of step k is the landing foot
        b_nom = np.array([nom.length / (sig - 1), s * nom.width / (1 + sig) + nom.drift / (sig - 1)])
        l_nom = np.array([nom.length, -s * nom.width + nom.drift])
        ip, ib = 4 * (k - 1), 4 * (k - 1) + 2
        for axis in range(2):
            r = np.zeros(n)
            r[ib + axis] = 1.0
            rows.append(r)
            refs.append((R @ b_nom)[axis])
            weights.append(cfg.weight_offset[axis])
            r = np.zeros(n)
            r[ip + axis] = 1.0
            ref = (R @ l_nom)[axis]
            if k > 1:
                r[ip - 4 + axis] = -1.0
            else:
                ref += p0[axis]
            rows.append(r)
            refs.append(ref)
            weights.append(cfg.weight_step[axis])
            e = 2 * (k - 1) + axis
            E[e, ip + axis] = E[e, ib + axis] = 1.0
            if k == 1:
                E[e, -1] = -(xi[axis] - p0[axis]) * math.exp(-cfg.omega * t0)
                f[e] = p0[axis]
            else:
                E[e, ip - 4 + axis] = -1.0
                E[e, ip - 2 + axis] = -sig
    r = np.zeros(n)
    r[-1] = 1.0
    rows.append(r)
    refs.append(sig)
    weights.append(cfg.weight_eta)
    S, y, W = np.array(rows), np.array(refs), np.diag(weights)
    kkt = np.block([[S.T @ W @ S, E.T], [E, np.zeros((2 * n_s, 2 * n_s))]])
    sol = np.linalg.solve(kkt, np.concatenate([S.T @ W @ y, f]))
    return sol[:n]


@pytest.mark.parametrize("horizon", [1, 2, 3, 5])
def test_unconstrained_solution_equals_closed_form(horizon):
    cfg = PlannerConfig(horizon=horizon)
    pl = DCMStepPlanner(cfg)
    rng = np.random.default_rng(horizon)
    for _ in range(5):
        yaw = rng.uniform(-np.pi, np.pi)
        side = ["right", "left"][rng.integers(2)]
        p0 = rng.uniform(-1, 1, 2)
        command = (rng.uniform(-0.2, 0.3), rng.uniform(-0.1, 0.1), 0.0)
        t0 = rng.uniform(0.0, 0.1)
        xi = steady_dcm(p0, yaw, side, t0, command, cfg) + rng.uniform(-0.01, 0.01, 2)
        plan = pl.plan(xi, p0, yaw, side, t0, command)
        x = closed_form(cfg, xi, p0, yaw, side, t0, command)
        # Inequalities must be inactive for the comparison to be meaningful.
        assert math.exp(OMEGA * 0.18) + 1e-3 < x[-1] < math.exp(OMEGA * 0.30) - 1e-3
        blocks = x[:-1].reshape(horizon, 4)
        np.testing.assert_allclose(plan.footholds, blocks[:, :2], atol=1e-7)
        np.testing.assert_allclose(plan.offsets, blocks[:, 2:], atol=1e-7)
        assert plan.eta == pytest.approx(x[-1], abs=1e-7)


def check_eq23_constraints(cfg, plan, xi, p0, yaw, side, t0, command, tol=1e-6):
    nom = nominal_step(cfg, command)
    sig = math.exp(cfg.omega * nom.duration)
    # Intra-step DCM dynamics: p_1 + b_1 = p_0 + (xi - p_0) e^{-omega t0} eta.
    np.testing.assert_allclose(
        plan.footholds[0] + plan.offsets[0], p0 + (xi - p0) * math.exp(-cfg.omega * t0) * plan.eta, atol=tol
    )
    prev_p, prev_yaw = p0, yaw
    for k in range(cfg.horizon):
        if k > 0:  # inter-step dynamics
            np.testing.assert_allclose(
                plan.footholds[k] + plan.offsets[k],
                plan.footholds[k - 1] + plan.offsets[k - 1] * sig,
                atol=tol * (1 + sig),
            )
        step = rot(prev_yaw).T @ (plan.footholds[k] - prev_p)
        lo_y, hi_y = (cfg.step_y_min, cfg.step_y_max) if plan.sides[k] == "left" else (-cfg.step_y_max, -cfg.step_y_min)
        assert cfg.step_x_min - tol <= step[0] <= cfg.step_x_max + tol
        assert lo_y - tol <= step[1] <= hi_y + tol
        prev_p, prev_yaw = plan.footholds[k], plan.yaws[k]
    t_lo = max(cfg.t_min, t0)
    assert (
        math.exp(cfg.omega * t_lo) * (1 - 1e-9) <= plan.eta <= math.exp(cfg.omega * max(cfg.t_max, t_lo)) * (1 + 1e-9)
    )
    assert plan.T >= t0 - 1e-9


@settings(max_examples=150, deadline=None)
@given(
    xi_off=st.tuples(st.floats(-0.4, 0.4), st.floats(-0.4, 0.4)),
    p0=st.tuples(st.floats(-2, 2), st.floats(-2, 2)),
    yaw=st.floats(-math.pi, math.pi),
    side=st.sampled_from(["right", "left"]),
    t0=st.floats(0.0, 0.4),
    command=st.tuples(st.floats(-0.6, 0.6), st.floats(-0.3, 0.3), st.floats(-1.5, 1.5)),
)
def test_random_states_satisfy_every_constraint(xi_off, p0, yaw, side, t0, command):
    pl = _shared_planner()
    p0 = np.array(p0)
    xi = p0 + np.array(xi_off)
    plan = pl.plan(xi, p0, yaw, side, t0, command)
    assert plan.found, plan.status
    assert np.all(np.isfinite(plan.footholds)) and np.all(np.isfinite(plan.offsets))
    check_eq23_constraints(CFG, plan, xi, p0, yaw, side, t0, command)


_PLANNER: list[DCMStepPlanner] = []


def _shared_planner() -> DCMStepPlanner:
    if not _PLANNER:
        _PLANNER.append(DCMStepPlanner(CFG))
    return _PLANNER[0]


def test_forward_push_shortens_current_step(planner):
    """Timing adaptation: a DCM pushed forward gives a shorter current step (eq 23 adapts only this one).

    With eq 23 as written the later steps keep T_nom. For a moderate push the first step absorbs the push
    (a longer step, slightly shorter duration) and later steps are in place again; for a large push the
    first step saturates at l_max, the duration drops to T_min, and the next step is lengthened in space.
    """
    p0, t0 = np.array([0.0, -0.07]), 0.08
    nominal = planner.plan(steady_dcm(p0, 0.0, "right", t0), p0, 0.0, "right", t0)
    b_nom = np.array(nominal_step(CFG).offset("right"))
    small = planner.plan(steady_dcm(p0, 0.0, "right", t0) + [0.05, 0.0], p0, 0.0, "right", t0)
    assert small.T < nominal.T - 1e-3
    assert small.footholds[0, 0] > 0.05  # the step lengthens to catch the DCM
    # Later offsets return to nominal within the horizon (here by the last step, to 0.1 mm).
    np.testing.assert_allclose(
        small.offsets[-1], [0.0, b_nom[1]] if CFG.horizon % 2 == 0 else [0.0, -b_nom[1]], atol=1e-4
    )
    big = planner.plan(steady_dcm(p0, 0.0, "right", t0) + [0.15, 0.0], p0, 0.0, "right", t0)
    assert big.T == pytest.approx(CFG.t_min, abs=1e-6)
    assert big.footholds[0, 0] == pytest.approx(CFG.step_x_max, abs=1e-6)
    assert big.footholds[1, 0] - big.footholds[0, 0] > 0.05  # next step longer than nominal (0)
    assert abs(big.offsets[-1, 0]) < 2e-3


def test_backward_push_is_mirrored(planner):
    p0, t0 = np.array([0.0, -0.07]), 0.08
    plan = planner.plan(steady_dcm(p0, 0.0, "right", t0) - [0.05, 0.0], p0, 0.0, "right", t0)
    assert plan.T < 0.24 and plan.footholds[0, 0] < -0.05


def test_elapsed_time_beyond_bounds_clamps_duration(planner):
    p0 = np.array([0.0, -0.07])
    late = planner.plan(steady_dcm(p0, 0.0, "right", 0.25), p0, 0.0, "right", 0.25)
    assert late.T >= 0.25 - 1e-9
    overdue = planner.plan(steady_dcm(p0, 0.0, "right", 0.35), p0, 0.0, "right", 0.35)
    assert overdue.T == pytest.approx(0.35, abs=1e-9) and overdue.time_remaining == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("solver", ["proxqp", "osqp"])
def test_other_backends_agree(solver):
    if solver not in qpsolvers.available_solvers:
        pytest.skip(f"{solver} not installed")
    p0 = np.array([0.0, -0.07])
    xi = steady_dcm(p0, 0.0, "right", 0.1) + [0.15, 0.02]
    ref = DCMStepPlanner(CFG).plan(xi, p0, 0.0, "right", 0.1)
    other = DCMStepPlanner(PlannerConfig(solver=solver))
    for _ in range(3):  # warm-started repeats agree too
        plan = other.plan(xi, p0, 0.0, "right", 0.1)
        assert plan.found
        np.testing.assert_allclose(plan.footholds, ref.footholds, atol=1e-5)
        assert plan.T == pytest.approx(ref.T, abs=1e-5)


def test_qp_failure_falls_back(monkeypatch):
    pl = DCMStepPlanner(CFG)
    p0 = np.array([0.0, -0.07])
    xi = steady_dcm(p0, 0.0, "right", 0.05) + [0.03, 0.0]
    good = pl.plan(xi, p0, 0.0, "right", 0.05)
    prev_x = pl.qp.x_prev
    monkeypatch.setattr(pl.qp, "solve", lambda: QPResult(prev_x, False, "infeasible", "daqp", 0.0, None, True))
    same_step = pl.plan(xi, p0, 0.0, "right", 0.06)
    assert not same_step.found
    np.testing.assert_allclose(same_step.footholds, good.footholds, atol=1e-6)
    monkeypatch.setattr(pl.qp, "solve", lambda: QPResult(None, False, "infeasible", "daqp", 0.0, None, True))
    nominal = pl.plan(xi, p0, 0.0, "right", 0.06)
    assert not nominal.found and nominal.T == pytest.approx(0.24)
    np.testing.assert_allclose(nominal.footholds[0], [0.0, 0.07], atol=1e-12)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"xi": [0.0, 0.0, 0.0]},
        {"xi": [np.nan, 0.0]},
        {"stance_pos": "ab"},
        {"stance_pos": np.zeros((2, 1))},
        {"stance_yaw": np.inf},
        {"stance_side": "middle"},
        {"t0": -0.01},
        {"t0": None},
        {"command": (0.1, 0.0)},
        {"command": (0.1, np.nan, 0.0)},
    ],
)
def test_bad_input_raises_value_error(planner, kwargs):
    args = {
        "xi": [0.0, -0.04],
        "stance_pos": [0.0, -0.07],
        "stance_yaw": 0.0,
        "stance_side": "right",
        "t0": 0.05,
        "command": (0.0, 0.0, 0.0),
    }
    args.update(kwargs)
    with pytest.raises(ValueError):
        planner.plan(**args)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"horizon": 0},
        {"horizon": 6},
        {"t_min": 0.3, "t_max": 0.2},
        {"step_duration": 0.5},
        {"weight_offset": (1.0, -1.0)},
        {"com_height": 0.0},
        {"step_y_min": 0.3},
    ],
)
def test_bad_config_raises_input_error(kwargs):
    with pytest.raises(InputError):
        PlannerConfig(**kwargs)


def test_config_defaults_are_the_papers():
    cfg = PlannerConfig()
    assert cfg.weight_offset == (100.0, 100.0) and cfg.weight_step == (1.0, 1.0) and cfg.weight_eta == 0.1
    assert cfg.horizon == 3 and (cfg.t_min, cfg.t_max) == (0.18, 0.30)


@pytest.mark.parametrize("jit", [False, True])
def test_swing_reach_bounds_the_first_foothold(jit):
    """A DCM far ahead asks for the longest step; the reach from a lift-off point 0.2 m behind cuts it."""
    planner = DCMStepPlanner(PlannerConfig(swing_speed=1.0), jit=jit)
    p0, xi = np.array([0.0, -0.07]), np.array([0.15, -0.04])
    free = planner.plan(xi, p0, 0.0, "right", 0.0, (0.2, 0.0, 0.0))
    assert free.footholds[0, 0] == pytest.approx(0.2, abs=1e-6)  # at the kinematic limit l_max,x
    planner.set_swing_origin((-0.2, 0.07))
    cut = planner.plan(xi, p0, 0.0, "right", 0.0, (0.2, 0.0, 0.0))
    reach = 1.0 * max(planner._T_ref, PlannerConfig().t_min)  # the bound used by the next plan
    assert cut.footholds[0, 0] <= -0.2 + 1.0 * 0.24 + 1e-6  # T_ref = step_duration before the first plan
    assert cut.footholds[0, 0] < free.footholds[0, 0] - 0.1
    planner.plan(xi, p0, 0.0, "right", 0.0, (0.2, 0.0, 0.0))
    again = planner.plan(xi, p0, 0.0, "right", 0.0, (0.2, 0.0, 0.0))
    assert again.footholds[0, 0] <= -0.2 + reach + 1e-3
    planner.set_swing_origin(None)
    back = planner.plan(xi, p0, 0.0, "right", 0.0, (0.2, 0.0, 0.0))
    np.testing.assert_allclose(back.footholds, free.footholds, atol=1e-6)


@pytest.mark.parametrize("jit", [False, True])
def test_a_plan_that_shortens_its_step_keeps_its_own_reach(jit, monkeypatch):
    """Eq 23 optimizes the duration with the footholds, and the swing reach is written from the previous plan's
    duration (``step_duration`` before the first): a plan that shortens the step must still leave its first
    foothold within ``swing_speed * max(T, t_min)`` of the lift-off point, unless the foothold sits on the
    kinematic limit (where the two bounds do not meet). The planner re-solves with the new duration
    (``step_planner._REACH_ITERATIONS``); without it the excess is 9 cm on this grid (checked below), and
    32 mm on the robot in ``tests/test_behaviour.py::test_first_foothold_stays_within_the_swing_foots_reach``."""
    import itertools

    import momentum_wbc.planner.step_planner as sp

    v = 1.0
    cfg = PlannerConfig(swing_speed=v, t_min=0.15)
    p0, o = np.array([0.0, -0.07]), np.array([0.15, 0.07])  # lift-off ahead of the stance foot

    def worst_excess():
        worst = 0.0
        for dx, t0 in itertools.product(np.linspace(-0.12, 0.12, 13), (0.0, 0.05, 0.1)):
            planner = DCMStepPlanner(cfg, jit=jit)
            planner.set_swing_origin(o)
            plan = planner.plan(p0 + np.array([dx, 0.035]), p0, 0.0, "right", t0, (0.2, 0.0, 0.0))
            step_x = plan.footholds[0, 0] - p0[0]
            if min(abs(step_x - cfg.step_x_min), abs(step_x - cfg.step_x_max)) < 1e-6:
                continue
            worst = max(worst, float(np.max(np.abs(plan.footholds[0] - o) - v * max(plan.T, cfg.t_min))))
        return worst

    assert worst_excess() < 1e-6
    monkeypatch.setattr(sp, "_REACH_ITERATIONS", 0)
    assert worst_excess() > 0.05  # the case this test is about occurs on the grid


@pytest.mark.parametrize("jit", [False, True])
def test_swing_dcm_gain_enters_the_first_step_constraint(jit):
    """``PlannerConfig.swing_dcm_gain``: the first step's DCM at touchdown is eq 21's plus ``kappa (p_1 - o)``
    with ``o`` the swing foot's present position, ``p_1 + b_1 = dcm_end + kappa (p_1 - o)`` (``dcm_end`` is eq 21's
    prediction), on both code paths; kappa = 0 is eq 23 as printed."""
    from momentum_wbc.planner import DCMStepPlanner, PlannerConfig

    o = np.array([-0.05, -0.07])
    for kappa in (0.0, 0.2):
        planner = DCMStepPlanner(PlannerConfig(swing_dcm_gain=kappa), jit=jit)
        planner.set_swing_origin(np.array([-0.1, -0.07]))
        planner.set_swing_position(o)
        plan = planner.plan(np.array([0.04, 0.03]), np.array([0.0, 0.07]), 0.0, "left", 0.05, (0.2, 0.0, 0.0))
        lhs = plan.footholds[0] + plan.offsets[0] - plan.dcm_end
        np.testing.assert_allclose(lhs, kappa * (plan.footholds[0] - o), atol=1e-7)


@pytest.mark.parametrize("jit", [False, True])
def test_leg_reach_bounds_the_first_foothold_around_the_hip(jit):
    """``PlannerConfig.leg_reach``: with the swing hip's touchdown position given, the first foothold stays
    within ``leg_reach`` of it along each heading-frame axis, on both code paths; None lifts the bound."""
    r = 0.12
    planner = DCMStepPlanner(PlannerConfig(leg_reach=r), jit=jit)
    p0, xi = np.array([0.0, -0.07]), np.array([0.15, -0.04])
    free = planner.plan(xi, p0, 0.0, "right", 0.0, (0.2, 0.0, 0.0))
    assert free.footholds[0, 0] == pytest.approx(0.2, abs=1e-6)  # at the kinematic limit l_max,x
    hip = np.array([0.0, 0.07])  # the left hip above the stance foot's x: the foothold is out of its reach
    planner.set_hip_reach(hip)
    cut = planner.plan(xi, p0, 0.0, "right", 0.0, (0.2, 0.0, 0.0))
    assert np.all(np.abs(cut.footholds[0] - hip) <= r + 1e-6)
    assert cut.footholds[0, 0] == pytest.approx(r, abs=1e-6)  # the DCM still asks for the longest step
    # a yawed stance frame: the bound is along its axes
    yaw = 0.5
    R = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    planner.set_hip_reach(p0 + R @ (hip - p0))
    rot = planner.plan(p0 + R @ (xi - p0), p0, yaw, "right", 0.0, (0.2, 0.0, 0.0))
    local = R.T @ (rot.footholds[0] - p0) - (hip - p0)
    assert np.all(np.abs(local) <= r + 1e-6)
    planner.set_hip_reach(None)
    back = planner.plan(xi, p0, 0.0, "right", 0.0, (0.2, 0.0, 0.0))
    np.testing.assert_allclose(back.footholds, free.footholds, atol=1e-6)


def test_leg_reach_must_be_positive():
    with pytest.raises(InputError, match="leg_reach"):
        PlannerConfig(leg_reach=0.0)


def test_quintic_reach_is_the_set_of_end_points_the_swing_quintic_reaches_within_its_acceleration():
    """``quintic_reach`` against the polynomial itself (``planner.swing.Quintic``, sampled densely): from random
    states, an end point on either bound of the interval keeps the quintic's peak acceleration within 0.3 % of
    ``a_max`` (36 samples of the shape functions), and one 2 % of the interval's width beyond it exceeds ``a_max``;
    from rest the interval is ``+- a_max tau^2 / 5.77`` (eq 24's rest-to-rest peak, ``10 sqrt(3) / 3``)."""
    from momentum_wbc.planner.step_planner import quintic_reach
    from momentum_wbc.planner.swing import Quintic

    def peak(p0, v0, a0, p1, tau):
        start = (np.array([p0]), np.array([v0]), np.array([a0]))
        q = Quintic(0.0, tau, start, (np.array([p1]), np.zeros(1), np.zeros(1)))
        return max(abs(float(q.evaluate(t)[2][0])) for t in np.linspace(0.0, tau, 801))

    lo, hi = quintic_reach(0.1, 0.0, 0.0, 0.15, 40.0)
    assert hi - 0.1 == pytest.approx(40.0 * 0.15**2 / (10.0 * np.sqrt(3.0) / 3.0), rel=3e-3)
    assert 0.1 - lo == pytest.approx(hi - 0.1, rel=1e-9)
    rng = np.random.default_rng(3)
    checked = 0
    while checked < 40:
        p0, v0, a0 = rng.normal(0.0, 0.1), rng.normal(0.0, 1.0), rng.normal(0.0, 15.0)
        tau, a_max = rng.uniform(0.04, 0.25), rng.uniform(30.0, 100.0)
        if abs(a0) > 0.9 * a_max:  # the start already beyond the bound: no end point meets it
            continue
        lo, hi = quintic_reach(p0, v0, a0, tau, a_max)
        assert lo < hi
        w = hi - lo
        assert peak(p0, v0, a0, lo, tau) <= 1.003 * a_max and peak(p0, v0, a0, hi, tau) <= 1.003 * a_max
        assert peak(p0, v0, a0, hi + 0.02 * w, tau) > a_max and peak(p0, v0, a0, lo - 0.02 * w, tau) > a_max
        checked += 1
    assert quintic_reach(0.0, 1.0, 0.0, 0.1, float("inf")) == (-float("inf"), float("inf"))


@pytest.mark.parametrize("jit", [False, True])
def test_swing_acceleration_keeps_the_first_foothold_where_the_swing_can_still_go(jit):
    """``PlannerConfig.swing_acceleration`` with :meth:`DCMStepPlanner.set_swing_state`: late in a swing moving
    forward, a DCM far ahead asks for a foothold the rest of the swing cannot reach within the bound; the plan's
    foothold then lies within ``quintic_reach`` of the swing state for its own remaining time (both code paths,
    after the re-solves of a shortened step), while without the state (or with an infinite bound) it goes to the
    kinematic limit."""
    from momentum_wbc.planner.step_planner import quintic_reach

    a_max = 40.0
    p0, xi, t0 = np.array([0.0, -0.07]), np.array([0.2, -0.05]), 0.12
    state = ((0.02, 0.07), (0.6, 0.0), (0.0, 0.0))  # the swing foot mid-way, moving forward at 0.6 m/s
    free = DCMStepPlanner(PlannerConfig(swing_acceleration=a_max), jit=jit)
    plan_free = free.plan(xi, p0, 0.0, "right", t0, (0.2, 0.0, 0.0))
    assert plan_free.footholds[0, 0] == pytest.approx(0.2, abs=1e-6)  # l_max,x
    bound = DCMStepPlanner(PlannerConfig(swing_acceleration=a_max), jit=jit)
    bound.set_swing_state(*state)
    plan = bound.plan(xi, p0, 0.0, "right", t0, (0.2, 0.0, 0.0))
    tau = max(plan.T, bound.config.t_min) - t0
    lo, hi = quintic_reach(state[0][0], state[1][0], state[2][0], tau, a_max)
    assert lo - 1e-6 <= plan.footholds[0, 0] <= hi + 1e-6
    assert plan.footholds[0, 0] < plan_free.footholds[0, 0] - 0.02  # the bound acts
    unbounded = DCMStepPlanner(PlannerConfig(), jit=jit)
    unbounded.set_swing_state(*state)
    assert unbounded.plan(xi, p0, 0.0, "right", t0, (0.2, 0.0, 0.0)).footholds[0, 0] == pytest.approx(0.2, abs=1e-6)
    with pytest.raises(InputError, match="swing_acceleration"):
        PlannerConfig(swing_acceleration=float("nan"))


def test_next_swing_travel_bounds_the_second_footholds_distance_from_the_stance_foot():
    """``PlannerConfig.next_swing_travel``: the foot in stance now swings at step 2, from ``p_0`` to ``p_2``; with
    the bound its travel along the stance heading stays within it (the QP's own constraint), without it a fast
    command plans 0.4 m. Yawed stance foot, so the heading frame is not the world frame. Both paths
    (``tests/test_jit_planner.py`` compares them with the bound too)."""
    yaw = 0.4
    c, s = np.cos(yaw), np.sin(yaw)
    kw = {"xi": [0.15 * c, 0.15 * s - 0.04], "stance_pos": [0.0, -0.07], "stance_yaw": yaw, "stance_side": "right",
          "t0": 0.05, "command": (0.3, 0.0, 0.0)}  # fmt: skip
    free = DCMStepPlanner(PlannerConfig()).plan(**kw)
    bounded = DCMStepPlanner(PlannerConfig(next_swing_travel=0.12)).plan(**kw)
    assert free.found and bounded.found

    def travel(plan):
        d = plan.footholds[1] - np.array(kw["stance_pos"])
        return float(c * d[0] + s * d[1])

    assert travel(free) > 0.3
    assert abs(travel(bounded)) <= 0.12 + 1e-6
    with pytest.raises(InputError):
        PlannerConfig(next_swing_travel=0.0)


def test_step_y_slope_cuts_the_outer_corners_of_the_step_box():
    """``PlannerConfig.step_y_slope``: a DCM far ahead and far out asks for a long and wide step; with the slope
    the step stays inside ``|l_y| <= step_y_max - s |l_x|`` on its outward side (the QP's own rows), without it
    the plan takes the box's corner. Yawed stance foot, left and right landings (the outward sign), both paths
    (``tests/test_jit_planner.py`` compares them with the rows)."""
    yaw = -0.3
    c, s = np.cos(yaw), np.sin(yaw)
    for side, sy in (("right", 1.0), ("left", -1.0)):
        p0 = np.array([0.1, -0.07 * sy])
        local = np.array([0.25, 0.25 * sy])  # DCM 0.25 m ahead and 0.25 m out, in the stance heading frame
        xi = p0 + np.array([c * local[0] - s * local[1], s * local[0] + c * local[1]])
        kw = {"xi": xi, "stance_pos": p0, "stance_yaw": yaw, "stance_side": side, "t0": 0.05,
              "command": (0.2, 0.0, 0.0)}  # fmt: skip
        box = DCMStepPlanner(PlannerConfig(step_y_max=0.24)).plan(**kw)
        cut = DCMStepPlanner(PlannerConfig(step_y_max=0.24, step_y_slope=0.8)).plan(**kw)
        assert box.found and cut.found

        def step(plan, p0=p0, sy=sy):
            d = plan.footholds[0] - p0
            return float(c * d[0] + s * d[1]), float(sy * (-s * d[0] + c * d[1]))

        bx, by = step(box)
        cx, cy = step(cut)
        assert bx > 0.19 and by > 0.23  # the corner (0.2, 0.24)
        assert cy <= 0.24 - 0.8 * abs(cx) + 1e-6
        assert cx > 0.05 and cy > 0.04  # still a step forward and out, inside the cut box
    with pytest.raises(InputError, match="step_y_slope"):
        PlannerConfig(step_y_slope=-0.1)
    with pytest.raises(InputError, match="step_y_slope"):
        PlannerConfig(step_y_max=0.24, step_y_slope=1.2)  # 0.24 - 1.2 * 0.2 < step_y_min


@pytest.mark.parametrize("jit", [False, True])
def test_step_y_slope_stays_feasible_when_the_swing_reach_leaves_only_a_cut_corner(jit):
    """The first step's box is cut by the swing reach; where what is left lies wholly beyond the corner rows
    (the swing foot lifted off far forward and out), the rows give way to the nearest point of that box instead
    of making eq 23 infeasible (the QP fell back to its previous solution 3 times in 1400 solves before)."""
    cfg = PlannerConfig(t_min=0.15, step_y_max=0.24, step_y_slope=0.8, swing_speed=0.2)
    planner = DCMStepPlanner(cfg, jit=jit)
    p0 = np.array([0.0, 0.07])  # left stance, the right foot lands: outward is -y
    planner.set_swing_origin(p0 + np.array([0.19, -0.19]))  # reach 0.2 m/s * 0.24 s = 4.8 cm around it
    plan = planner.plan(p0 + np.array([0.2, -0.1]), p0, 0.0, "left", 0.05, (0.2, 0.0, 0.0))
    assert plan.found
    d = plan.footholds[0] - p0
    assert d[0] >= 0.19 - 0.048 - 1e-6 and -d[1] >= 0.19 - 0.048 - 1e-6  # inside the reach box
    assert planner.qp.n_failures == 0
