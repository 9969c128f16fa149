"""The DCM drift estimate (planner/drift.py) and the planner leaning into a constant force with it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from momentum_wbc.planner import DCMStepPlanner, PlannerConfig
from momentum_wbc.planner.drift import DCMDriftConfig, DCMDriftEstimator

DT = 0.002


def _feed_step(est, n, r, omega, xi0=(0.0, 0.0), p=(0.0, 0.0)):
    """``n`` ticks of the exact LIPM with a drift ``r`` (m/s) about the CoP ``p``; returns the last DCM."""
    xi = np.array(xi0, dtype=float)
    p = np.asarray(p, dtype=float)
    for _ in range(n):
        est.update(float(xi[0]), float(xi[1]), float(p[0]), float(p[1]))
        xi = p - np.asarray(r) / omega + (xi - p + np.asarray(r) / omega) * math.exp(omega * DT)
    return xi


def test_constant_drift_is_measured_after_the_first_step():
    omega = 5.18
    est = DCMDriftEstimator(omega, DT, DCMDriftConfig(gain=1.0))
    r = (0.3, -0.1)
    xi = _feed_step(est, 100, r, omega, xi0=(0.01, 0.02))
    assert est.touchdown() == (0.0, 0.0)  # the first step after a start is the weight shift: not used
    _feed_step(est, 100, r, omega, xi0=xi)
    u = est.touchdown()
    assert u == pytest.approx((r[0] / omega, r[1] / omega), rel=1e-2)


def test_drift_is_smoothed_clipped_and_can_be_disabled():
    omega = 5.18
    est = DCMDriftEstimator(omega, DT, DCMDriftConfig(gain=0.5, limit=0.05))
    xi = (0.0, 0.0)
    for _ in range(2):
        xi = _feed_step(est, 100, (0.1, 0.0), omega, xi0=xi)
        est.touchdown()
    assert est.u[0] == pytest.approx(0.5 * 0.1 / omega, rel=1e-2)  # one used step at gain 0.5
    for _ in range(3):
        xi = _feed_step(est, 100, (1.0, -1.0), omega, xi0=xi)
        est.touchdown()
    assert est.u == (0.05, -0.05)
    off = DCMDriftEstimator(omega, DT, DCMDriftConfig(enabled=False))
    for _ in range(3):
        _feed_step(off, 100, (0.3, 0.0), omega)
        off.touchdown()
    assert off.u == (0.0, 0.0)
    short = DCMDriftEstimator(omega, DT, DCMDriftConfig(gain=1.0, min_step_time=0.1))
    for _ in range(3):
        _feed_step(short, 20, (0.3, 0.0), omega)  # 0.04 s steps
        short.touchdown()
    assert short.u == (0.0, 0.0)


def test_bad_config():
    with pytest.raises(ValueError):
        DCMDriftConfig(gain=0.0)
    with pytest.raises(ValueError):
        DCMDriftConfig(limit=-1.0)
    with pytest.raises(ValueError):
        DCMDriftEstimator(0.0, DT)


def _lipm_walk(force_x: float, compensate: bool, seconds: float = 8.0) -> float:
    """Point-foot LIPM stepping in place under a constant force; returns its mean speed over the last 3 s."""
    cfg = PlannerConfig()
    planner = DCMStepPlanner(cfg, jit=False)
    omega = cfg.omega
    est = DCMDriftEstimator(omega, DT, DCMDriftConfig(enabled=compensate))
    mass = 4.45
    r = np.array([force_x / (mass * omega), 0.0])  # xi_dot = omega (xi - p) + f / (m omega)
    stance, p = "left", np.array([0.0, 0.07])
    xi = np.array([0.0, 0.0])
    t_step, t, xs = 0.0, 0.0, []
    while t < seconds:
        u = est.update(float(xi[0]), float(xi[1]), float(p[0]), float(p[1]))
        plan = planner.plan(xi + np.array(u), p, 0.0, stance, t_step, (0.0, 0.0, 0.0))
        xi = p - r / omega + (xi - p + r / omega) * math.exp(omega * DT)
        t += DT
        t_step += DT
        xs.append((t, xi[0]))
        if t_step >= plan.T:
            p = plan.footholds[0].copy()
            stance = "right" if stance == "left" else "left"
            t_step = 0.0
            est.touchdown()
    xs = np.array(xs)
    late = xs[xs[:, 0] > seconds - 3.0]
    return float((late[-1, 1] - late[0, 1]) / (late[-1, 0] - late[0, 0]))


def test_planner_leans_into_a_constant_force_instead_of_walking_away():
    """6 N forward on an in-place LIPM walker: without the drift shift it walks off, with it it stays."""
    v_plain = _lipm_walk(6.0, compensate=False)
    v_comp = _lipm_walk(6.0, compensate=True)
    assert v_plain > 0.05
    assert abs(v_comp) < 0.01


def _feed_profile(est, rs, omega, xi0=(0.0, 0.0)):
    """One step with the drift ``rs[k]`` (m/s, x only) at tick ``k``, about the CoP at the origin."""
    xi = np.array(xi0, dtype=float)
    for r in rs:
        est.update(float(xi[0]), float(xi[1]), 0.0, 0.0)
        xi = -np.array((r, 0.0)) / omega + (xi + np.array((r, 0.0)) / omega) * math.exp(omega * DT)
    return xi


def test_endpoint_weighting_matches_the_end_of_step_effect():
    """``weighting="endpoint"``: for a constant drift the same ``u`` as the mean; for a drift in the first half
    of the step only, the constant shift with the same effect on the DCM at the step's end (eq 21), which the
    plain mean underrates."""
    omega, n = 5.18, 120
    T = n * DT
    mean = DCMDriftEstimator(omega, DT, DCMDriftConfig(gain=1.0, skip_first=False))
    end = DCMDriftEstimator(omega, DT, DCMDriftConfig(gain=1.0, skip_first=False, weighting="endpoint"))
    for est in (mean, end):
        _feed_profile(est, [0.2] * n, omega)
        assert est.touchdown()[0] == pytest.approx(0.2 / omega, rel=1e-2)
    mean = DCMDriftEstimator(omega, DT, DCMDriftConfig(gain=1.0, skip_first=False))
    end = DCMDriftEstimator(omega, DT, DCMDriftConfig(gain=1.0, skip_first=False, weighting="endpoint"))
    rs = [0.2] * (n // 2) + [0.0] * (n // 2)
    xi_end = _feed_profile(end, rs, omega)[0]
    _feed_profile(mean, rs, omega)
    u_end, u_mean = end.touchdown()[0], mean.touchdown()[0]
    # the constant shift u that moves the DCM from 0 to xi_end over T: xi_end = u (e^{omega T} - 1)
    assert u_end == pytest.approx(xi_end / (math.exp(omega * T) - 1.0), rel=2e-2)
    # T = 0.24 s: the mean is 1.3 times short of it, 2 e^{omega T / 2} / (e^{omega T / 2} + 1)
    ratio = 2.0 * math.exp(omega * T / 2) / (math.exp(omega * T / 2) + 1.0)
    assert u_mean == pytest.approx(0.1 / omega, rel=2e-2)
    assert u_end / u_mean == pytest.approx(ratio, rel=2e-2)


def test_warm_start_takes_the_first_steps_mean():
    """``warm_start``: the first used step sets ``u`` (gain 1), the second halves, then the smoothing gain; the
    first step after a reset is used with ``skip_first=False``."""
    omega = 5.18
    est = DCMDriftEstimator(omega, DT, DCMDriftConfig(gain=0.25, skip_first=False, warm_start=True))
    xi = _feed_step(est, 100, (0.2, 0.0), omega)
    assert est.touchdown()[0] == pytest.approx(0.2 / omega, rel=1e-2)
    assert est.last_step[0] == pytest.approx(0.2 / omega, rel=1e-2)
    _feed_step(est, 100, (0.4, 0.0), omega, xi0=xi)
    assert est.touchdown()[0] == pytest.approx(0.3 / omega, rel=1e-2)
    with pytest.raises(ValueError):
        DCMDriftConfig(weighting="median")
