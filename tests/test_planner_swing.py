"""Tests of the quintic swing trajectories (eq 24)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from momentum_wbc.planner import Quintic, SwingConfig, SwingTrajectory, quintic_coefficients


def test_quintic_boundary_conditions():
    rng = np.random.default_rng(0)
    for _ in range(20):
        start = tuple(rng.standard_normal(3) for _ in range(3))
        end = tuple(rng.standard_normal(3) for _ in range(3))
        dur = rng.uniform(0.05, 2.0)
        q = Quintic(1.5, dur, start, end)
        for got, want in zip(q.evaluate(1.5), start, strict=True):
            np.testing.assert_allclose(got, want, atol=1e-9)
        for got, want in zip(q.evaluate(1.5 + dur), end, strict=True):
            np.testing.assert_allclose(got, want, atol=1e-8)
        # Derivatives are consistent with the position (finite differences).
        t, h = 1.5 + 0.37 * dur, 1e-6
        p_plus, v_plus, _ = q.evaluate(t + h)
        p_minus, v_minus, _ = q.evaluate(t - h)
        _, v, a = q.evaluate(t)
        np.testing.assert_allclose((p_plus - p_minus) / (2 * h), v, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose((v_plus - v_minus) / (2 * h), a, rtol=1e-5, atol=1e-5)


def test_quintic_coefficients_match_linear_solve():
    dur = 0.3
    M = np.array([[dur**i for i in range(6)], [i * dur ** (i - 1) if i else 0 for i in range(6)]])
    M = np.vstack(
        [
            [1, 0, 0, 0, 0, 0],
            [0, 1, 0, 0, 0, 0],
            [0, 0, 2, 0, 0, 0],
            M,
            [i * (i - 1) * dur ** (i - 2) if i > 1 else 0 for i in range(6)],
        ]
    )
    bc = np.array([0.1, -0.2, 0.5, 0.3, 0.05, -1.0])
    np.testing.assert_allclose(quintic_coefficients(*bc, dur), np.linalg.solve(M, bc), atol=1e-9)


def test_quintic_extension_outside_interval():
    q = Quintic(0.0, 1.0, (0.0, 0.0, 0.0), (1.0, -0.5, 0.0))
    p, v, a = q.evaluate(1.2)
    assert p == pytest.approx(1.0 - 0.1) and v == pytest.approx(-0.5) and a == 0.0


def make_swing(cfg=None):
    sw = SwingTrajectory(cfg)
    sw.start(0.0, [0.0, 0.07, 0.0], [0.1, 0.07, 0.0], 0.24)
    return sw


def test_swing_boundary_conditions_and_apex():
    cfg = SwingConfig()
    sw = make_swing(cfg)
    p, v, a = sw.evaluate(0.0)
    np.testing.assert_allclose(p, [0.0, 0.07, 0.0], atol=1e-12)
    np.testing.assert_allclose(v, 0.0, atol=1e-12)
    np.testing.assert_allclose(a, 0.0, atol=1e-12)
    p, v, a = sw.evaluate(0.24)
    np.testing.assert_allclose(p, [0.1, 0.07, 0.0], atol=1e-9)
    np.testing.assert_allclose(v, cfg.touchdown_velocity, atol=1e-9)
    np.testing.assert_allclose(a, 0.0, atol=1e-6)
    p, v, _ = sw.evaluate(0.12)
    assert p[2] == pytest.approx(cfg.apex_height) and v[2] == pytest.approx(0.0, abs=1e-12)
    z = np.array([sw.evaluate(t)[0][2] for t in np.linspace(0.0, 0.24, 241)])
    assert z.max() <= cfg.apex_height + 1e-9 and z.min() >= -1e-9  # monotone segments: no overshoot


def test_apex_junction_is_c2():
    sw = make_swing()
    eps = 1e-9
    before, after = sw.evaluate(sw.t_apex - eps), sw.evaluate(sw.t_apex + eps)
    for b, a in zip(before, after, strict=True):
        np.testing.assert_allclose(b, a, atol=1e-6)


def test_terrain_height_apex_above_higher_end():
    sw = SwingTrajectory()
    sw.start(0.0, [0.0, 0.0, 0.0], [0.1, 0.0, 0.02], 0.24)
    assert sw.evaluate(sw.t_apex)[0][2] == pytest.approx(0.02 + 0.035)
    assert sw.evaluate(0.24)[0][2] == pytest.approx(0.02)


@settings(max_examples=40, deadline=None)
@given(
    replans=st.lists(
        st.tuples(
            st.floats(0.002, 0.03),  # time to the next re-plan
            st.floats(-0.05, 0.05),  # target x change
            st.floats(-0.03, 0.03),  # target y change
            st.floats(-0.04, 0.04),  # touchdown time change
        ),
        min_size=1,
        max_size=15,
    )
)
def test_replans_are_continuous_in_acceleration(replans):
    sw = make_swing()
    t, target, t_td = 0.0, np.array([0.1, 0.07, 0.0]), 0.24
    for dt, dx, dy, dT in replans:
        t += dt
        target = target + [dx, dy, 0.0]
        t_td = max(t_td + dT, t + 0.06)
        before = sw.evaluate(t)
        changed = sw.replan(t, target, t_td)
        after = sw.evaluate(t)
        for b, a in zip(before, after, strict=True):
            np.testing.assert_allclose(a, b, atol=1e-7)
        if changed:
            p, v, acc = sw.evaluate(t_td)
            np.testing.assert_allclose(p, target, atol=1e-7)
            np.testing.assert_allclose(acc, 0.0, atol=1e-4)


def test_apex_moves_earlier_than_now_switches_to_descent():
    sw = make_swing()
    t = 0.10
    before = sw.evaluate(t)
    assert sw.replan(t, [0.1, 0.07, 0.0], 0.19)  # new apex (0.095) already passed
    after = sw.evaluate(t)
    for b, a in zip(before, after, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-9)
    np.testing.assert_allclose(sw.evaluate(0.19)[0], [0.1, 0.07, 0.0], atol=1e-9)


def test_no_replan_near_touchdown():
    sw = make_swing()
    assert not sw.replan(0.20, [0.2, 0.07, 0.0], 0.24)
    np.testing.assert_allclose(sw.evaluate(0.24)[0], [0.1, 0.07, 0.0], atol=1e-9)
    assert not sw.replan(0.1, [0.2, 0.07, 0.0], 0.12)  # new touchdown inside the cutoff


def test_replan_from_given_state():
    sw = make_swing()
    state = ([0.03, 0.07, 0.02], [0.5, 0.0, 0.1], [0.0, 0.0, 0.0])
    assert sw.replan(0.05, [0.1, 0.07, 0.0], 0.24, state=state)
    np.testing.assert_allclose(sw.evaluate(0.05)[0], state[0], atol=1e-12)


@pytest.mark.parametrize(
    "call",
    [
        lambda sw: sw.start(0.0, [0.0, 0.0], [0.1, 0.0, 0.0], 0.24),
        lambda sw: sw.start(0.0, [0.0, 0.0, 0.0], [0.1, np.nan, 0.0], 0.24),
        lambda sw: sw.start(0.3, [0.0, 0.0, 0.0], [0.1, 0.0, 0.0], 0.24),
        lambda sw: sw.replan(0.1, [0.1, 0.0, 0.0], 0.24),
        lambda sw: sw.evaluate(0.1),
    ],
)
def test_bad_input_raises_value_error(call):
    with pytest.raises(ValueError):
        call(SwingTrajectory())


def test_bad_config():
    with pytest.raises(ValueError):
        SwingConfig(apex_height=-0.01)
    with pytest.raises(ValueError):
        SwingConfig(apex_fraction=1.0)
    with pytest.raises(ValueError):
        quintic_coefficients(0, 0, 0, 1, 0, 0, 0.0)
