"""MomentumObserver and transfer-function tools: eq 16, discretization accuracy, stability, bad input."""

import runpy
from pathlib import Path

import numpy as np
import pytest
import scipy.signal as ss
from hypothesis import given, settings
from hypothesis import strategies as st

from momentum_wbc.exceptions import InputError
from momentum_wbc.observer import (
    PAPER_PRINTED_GAINS,
    MomentumObserver,
    ObserverConfig,
    gains_from_bandwidth,
    gains_from_den,
    gains_from_poles,
    is_hurwitz,
    poles,
    prototype_den,
    transfer_function,
)
from momentum_wbc.observer.momentum_observer import chain_matrices, zoh_matrices


def random_poles(rng, order, lo=5.0, hi=80.0):
    """Random Hurwitz pole set: real poles and conjugate pairs with |p| in [lo, hi] rad/s, damping >= 0.3."""
    out = []
    while len(out) < order:
        mag = rng.uniform(lo, hi)
        if order - len(out) >= 2 and rng.random() < 0.5:
            zeta = rng.uniform(0.3, 0.95)
            re, im = -zeta * mag, mag * np.sqrt(1 - zeta**2)
            out += [complex(re, im), complex(re, -im)]
        else:
            out.append(complex(-mag, 0.0))
    return np.array(out)


def simulate(obs, t, k, w):
    obs.reset(momentum=k[0], known_force=w[0])
    out = np.zeros_like(k)
    for i in range(1, t.shape[0]):
        out[i] = obs.update(k[i], w[i])
    return out


# ---------------------------------------------------------------- eq 16 and its tools
def test_transfer_function_matches_eq16_expansion():
    k1, k2, k3 = 2.0, 3.0, 5.0
    num, den = transfer_function([k1, k2, k3])
    np.testing.assert_allclose(den, [1.0, k3, k2 * k3, k1 * k2 * k3])
    np.testing.assert_allclose(num, [k1 * k2 * k3])
    # Eq 15 as a sum: sum_m s^m prod_{j>m} K_j.
    gains = [k1, k2, k3]
    s = 0.7 + 1.3j
    ref = sum(s**m * np.prod(gains[m:]) for m in range(4))
    assert np.isclose(np.polyval(den, s), ref)


def test_transfer_function_of_state_space_realization():
    rng = np.random.default_rng(0)
    for order in range(1, 6):
        gains = gains_from_poles(random_poles(rng, order))
        a, b = chain_matrices(gains)
        c = np.zeros(order)
        c[-1] = 1.0
        num_ss, den_ss = ss.ss2tf(a, b[:, None], c[None, :], np.zeros((1, 1)))
        num, den = transfer_function(gains)
        np.testing.assert_allclose(den_ss, den, rtol=1e-9)
        np.testing.assert_allclose(num_ss[0][-1], num[0], rtol=1e-9)
        np.testing.assert_allclose(num_ss[0][:-1], 0.0, atol=1e-9 * num[0])


@settings(max_examples=30, deadline=None)
@given(order=st.integers(1, 5), seed=st.integers(0, 2**31 - 1))
def test_dc_gain_is_exactly_one(order, seed):
    gains = gains_from_poles(random_poles(np.random.default_rng(seed), order, 0.5, 500.0))
    num, den = transfer_function(gains)
    assert num[0] / den[-1] == pytest.approx(1.0, rel=1e-12)
    # Discrete DC gain of the exact ZOH: e_r^T (I - Phi)^-1 Gamma = 1.
    phi, gam = zoh_matrices(gains, 0.002)
    assert np.linalg.solve(np.eye(order) - phi, gam)[-1] == pytest.approx(1.0, rel=1e-8)


def test_constant_disturbance_recovered_without_bias():
    rng = np.random.default_rng(1)
    dt, n = 0.002, 1500
    t = np.arange(n + 1) * dt
    for order in range(1, 6):
        gains = list(gains_from_poles(random_poles(rng, order, 10.0, 60.0)))
        f = np.array([1.5, -0.3, 7.0])
        w = np.sin(3 * t)[:, None] * np.array([1.0, 2.0, -1.0])
        k = ((1 - np.cos(3 * t)) / 3)[:, None] * np.array([1.0, 2.0, -1.0]) + t[:, None] * f
        est = simulate(MomentumObserver(gains, dt, 3), t, k, w)
        # Only the trapezoid of the oscillating known force remains: dt^2/12 max|w''| ||g||_1.
        np.testing.assert_allclose(est[-1], f, atol=2 * dt**2 / 12 * 18.0 * 1.5)
        k_const = t[:, None] * (f + 0.5)  # known force 0.5: exact
        est = simulate(MomentumObserver(gains, dt, 3), t, k_const, np.full_like(k_const, 0.5))
        np.testing.assert_allclose(est[-1], f, rtol=1e-9)


def test_poles_and_roundtrip():
    rng = np.random.default_rng(2)
    for order in range(1, 6):
        p = random_poles(rng, order)
        gains = gains_from_poles(p)
        assert np.all(gains > 0)
        got = poles(gains)
        np.testing.assert_allclose(np.sort_complex(got), np.sort_complex(p), rtol=1e-7)
        assert np.all(np.diff(got.real) <= 1e-9)  # slowest first
        np.testing.assert_allclose(gains_from_den(transfer_function(gains)[1]), gains, rtol=1e-12)


def test_hurwitz_closed_forms():
    rng = np.random.default_rng(3)
    for _ in range(200):
        k = np.exp(rng.uniform(-3, 3, 4))
        assert is_hurwitz(k[:1]) and is_hurwitz(k[:2])
        assert is_hurwitz(k[:3]) == (k[2] > k[0])
        assert is_hurwitz(k) == (k[2] * k[3] > k[1] * k[2] + k[0] * k[3])
        assert is_hurwitz(k[:3]) == bool(np.all(poles(k[:3]).real < 0))
    assert not is_hurwitz([2.0, 2.0, 2.0])  # equal gains, order 3: poles +-2j (marginal)
    assert not is_hurwitz([-1.0])


def test_bandwidth_prototypes():
    w = 40.0
    np.testing.assert_allclose(gains_from_bandwidth(w, 3, "butterworth"), [w / 2, w, 2 * w], rtol=1e-12)
    for r in range(1, 6):
        np.testing.assert_allclose(
            transfer_function(gains_from_bandwidth(w, r, "binomial"))[1], np.poly(-w * np.ones(r)), rtol=1e-12
        )
        for shape in ("butterworth", "bessel"):
            num, den = transfer_function(gains_from_bandwidth(w, r, shape))
            _, h = ss.freqs(num, den, worN=[w])
            assert abs(h[0]) == pytest.approx(1 / np.sqrt(2), rel=1e-6)
        assert is_hurwitz(gains_from_bandwidth(w, r, "itae"))
    per = gains_from_bandwidth([10.0, 20.0], 2)
    assert per.shape == (2, 2)
    np.testing.assert_allclose(per[:, 1], 2 * per[:, 0])
    assert prototype_den(2, "binomial").tolist() == [1.0, 2.0, 1.0]


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
def test_high_frequency_rolloff(order):
    gains = gains_from_poles(random_poles(np.random.default_rng(order), order))
    num, den = transfer_function(gains)
    top = np.max(np.abs(poles(gains)))
    w = np.array([1e3, 1e4]) * top
    _, h = ss.freqs(num, den, worN=w)
    slope = 20 * np.log10(abs(h[1]) / abs(h[0]))  # dB per decade
    assert slope == pytest.approx(-20.0 * order, abs=0.05)


# ---------------------------------------------------------------- discretization vs the continuous TF
def _lsim_reference(num, den, u_fn, t0, t1, dt_fine):
    tf = np.arange(0.0, t1 - t0 + 0.5 * dt_fine, dt_fine)
    _, y, _ = ss.lsim((num, den), u_fn(t0 + tf), tf)
    return t0 + tf, y


def _tolerance(num, den, dt, max_du, max_ddw):
    """The bound of the module docstring: dt^2/12 (max|dF/dt| TV(g) + max|w''| ||g||_1), with margin."""
    t = np.linspace(0.0, 40.0 / np.min(np.abs(np.roots(den))), 20001)
    _, g = ss.impulse((num, den), T=t)
    tv = np.abs(np.diff(g)).sum() + abs(g[0])
    l1 = np.trapezoid(np.abs(g), t)
    return 1.5 * dt**2 / 12 * (max_du * tv + max_ddw * l1) + 1e-7


@pytest.mark.parametrize(
    ("order", "dt"), [(1, 0.002), (2, 0.002), (3, 0.002), (4, 0.002), (5, 0.002), (1, 0.001), (3, 0.001)]
)
def test_discrete_response_matches_lsim(order, dt):
    rng = np.random.default_rng(10 * order + int(dt * 1e3))
    gains = list(gains_from_poles(random_poles(rng, order, 10.0, 80.0)))
    num, den = transfer_function(gains)
    duration = 1.2
    n = int(round(duration / dt))
    t = np.arange(n + 1) * dt
    aw, ww = 4.0, 9.0  # known force w = aw sin(ww t): exercises the trapezoidal rule
    w = aw * np.sin(ww * t)
    w_int = aw * (1 - np.cos(ww * t)) / ww
    t_on = 50 * dt
    wf = 2 * np.pi * 3
    cases = {
        "step": (lambda s: np.where(s >= t_on, 2.0, 0.0), lambda s: 2.0 * np.maximum(s - t_on, 0.0), 0.0),
        "ramp": (lambda s: 3.0 * s, lambda s: 1.5 * s**2, 3.0),
        "sine": (lambda s: np.sin(wf * s), lambda s: (1 - np.cos(wf * s)) / wf, wf),
    }
    for name, (force, force_int, max_du) in cases.items():
        k = (w_int + force_int(t) + 0.4)[:, None]
        est = simulate(MomentumObserver(gains, dt, 1), t, k, w[:, None])[:, 0]
        if name == "step":
            # Piecewise-constant input: lsim from the step time is exact, and so is the ZOH observer.
            ts, y = _lsim_reference(num, den, lambda s: np.full_like(s, 2.0), t_on, duration, dt)
            mask = t >= t_on - 1e-12
            ref = np.interp(t[mask], ts, y)
            tol = _tolerance(num, den, dt, 0.0, aw * ww**2)
            err = np.max(np.abs(est[mask] - ref))
            assert np.max(np.abs(est[~mask])) < tol
        else:
            ts, y = _lsim_reference(num, den, force, 0.0, duration, dt / 5)
            ref = np.interp(t, ts, y)
            tol = _tolerance(num, den, dt, max_du, aw * ww**2)
            err = np.max(np.abs(est - ref))
        assert err < tol, f"{name}: error {err:.3e} > tolerance {tol:.3e}"


def test_discretization_is_second_order():
    gains = list(gains_from_bandwidth(50.0, 3))
    errs = []
    num, den = transfer_function(gains)
    wf = 2 * np.pi * 4
    ts, y = _lsim_reference(num, den, lambda s: np.sin(wf * s), 0.0, 1.0, 2e-5)
    for dt in (0.004, 0.002, 0.001):
        n = int(round(1.0 / dt))
        t = np.arange(n + 1) * dt
        k = ((1 - np.cos(wf * t)) / wf + 5 * (1 - np.cos(7 * t)) / 7)[:, None]
        est = simulate(MomentumObserver(gains, dt, 1), t, k, (5 * np.sin(7 * t))[:, None])[:, 0]
        errs.append(np.max(np.abs(est - np.interp(t, ts, y))))
    assert errs[0] / errs[1] > 3.0 and errs[1] / errs[2] > 3.0


UNSTABLE = [[30.0, 10.0, 5.0], [1.0, 5.0, 2.0, 1.0], [4.0, 1.0, 3.0, 1.0, 2.0], [-5.0]]


@pytest.mark.parametrize("gains", UNSTABLE)
def test_non_hurwitz_reported_and_diverges(gains):
    assert not is_hurwitz(gains)
    with pytest.raises(InputError, match="gains"):
        MomentumObserver(gains, 0.002, 2)
    growth = np.max(poles(gains).real)  # > 0
    obs = MomentumObserver(gains, 0.002, 2, check_stability=False)
    t = np.arange(int(16.0 / growth / 0.002) + 1) * 0.002  # e^16 ~ 1e7 times the start-up amplitude
    k = np.stack([t, -t], axis=1)  # unit disturbance
    est = simulate(obs, t, k, np.zeros_like(k))
    amp = np.abs(est[:, 0])
    tenth = t.shape[0] // 10
    assert amp[-tenth:].max() > 1e4 * max(1.0, amp[:tenth].max())


def test_forward_euler_of_paper_gains_diverges_but_zoh_is_stable():
    dt = 0.002
    gains = np.array(ObserverConfig.paper().resolve_gains())
    a, _ = chain_matrices(gains)
    assert np.max(np.abs(np.linalg.eigvals(np.eye(3) + a * dt))) > 10.0
    phi, _ = zoh_matrices(gains, dt)
    assert np.max(np.abs(np.linalg.eigvals(phi))) < 1.0


# ---------------------------------------------------------------- the paper's printed gains
def test_printed_gains_readings():
    p = poles(PAPER_PRINTED_GAINS)
    np.testing.assert_allclose(p.real, [-0.02105, -0.4082, -18.571], rtol=1e-3)
    assert -1.0 / p[0].real > 45.0  # a 47.5 s time constant read as continuous gains
    assert not is_hurwitz(PAPER_PRINTED_GAINS[::-1])  # reversed order: unstable
    cfg = ObserverConfig.paper()
    np.testing.assert_allclose(cfg.resolve_gains(), [10.0, 210.0, 9500.0])
    np.testing.assert_allclose(poles(cfg.resolve_gains()).real, [-10.527, -204.10, -9285.4], rtol=1e-3)


def test_default_config():
    cfg = ObserverConfig()
    np.testing.assert_allclose(cfg.resolve_gains(), [25.0, 50.0, 100.0], rtol=1e-12)
    assert cfg.resolve_gains(4).shape == (3, 4)


# ---------------------------------------------------------------- operation
def test_reset_from_moving_state_has_no_transient():
    dt = 0.002
    t = np.arange(501) * dt
    qd = 2.0 + np.sin(5 * t)
    k = np.stack([0.04 * qd, 0.01 * qd], axis=1)  # moving leg, no disturbance
    w = np.stack([0.04 * 5 * np.cos(5 * t), 0.01 * 5 * np.cos(5 * t)], axis=1)
    obs = MomentumObserver.from_bandwidth(50.0, 3, dt, 2)
    est = simulate(obs, t, k, w)
    assert np.max(np.abs(est)) < 1e-5
    obs.reset()  # no momentum given: the next update is the start
    assert np.all(obs.update(k[0], w[0]) == 0.0)
    assert np.max(np.abs(obs.update(k[1], w[1]))) < 1e-6
    # Eq 9's convention k_hat(0) = 0 is an impulse of k(0): a large start-up transient.
    obs.reset(momentum=np.zeros(2))
    peak = max(np.max(np.abs(obs.update(k[i], w[i]))) for i in range(1, 100))
    assert peak > 1.0


def test_reset_with_estimate_is_an_equilibrium():
    obs = MomentumObserver.from_bandwidth(30.0, 4, 0.002, 2)
    f0 = np.array([3.0, -1.0])
    obs.reset(momentum=np.zeros(2), estimate=f0)
    for i in range(1, 200):
        est = obs.update(f0 * i * 0.002, np.zeros(2))
    np.testing.assert_allclose(est, f0, atol=1e-12)


def test_per_coordinate_gains_match_scalar_observers():
    rng = np.random.default_rng(5)
    dt = 0.002
    bw = np.array([15.0, 40.0, 70.0])
    obs = MomentumObserver.from_bandwidth(bw, 3, dt, 3)
    singles = [MomentumObserver.from_bandwidth(b, 3, dt, 1) for b in bw]
    k = np.cumsum(rng.normal(size=(300, 3)), axis=0) * dt
    w = rng.normal(size=(300, 3))
    for i in range(300):
        est = obs.update(k[i], w[i])
        ref = [s.update(k[i, j : j + 1], w[i, j : j + 1])[0] for j, s in enumerate(singles)]
        np.testing.assert_allclose(est, ref, rtol=1e-12, atol=1e-12)
    mixed = MomentumObserver([10.0, np.array([20.0, 30.0, 40.0]), 100.0], dt, 3)
    assert mixed.gains.shape == (3, 3)


def test_quadrature_options():
    dt = 0.002
    t = np.arange(301) * dt
    tau = np.repeat(np.sin(8 * t[:-1]), 1)  # a torque held over each interval (ZOH)
    k = np.concatenate([[0.0], np.cumsum(tau * dt)])[:, None]
    w_left = np.concatenate([tau, [0.0]])[:, None]  # w_n is the torque applied from t_n on
    obs = MomentumObserver.from_bandwidth(50.0, 2, dt, 1, quadrature="left")
    assert np.max(np.abs(simulate(obs, t, k, w_left))) < 1e-9
    obs = MomentumObserver.from_bandwidth(50.0, 2, dt, 1, quadrature="right")
    assert np.max(np.abs(simulate(obs, t, k, np.concatenate([[0.0], tau])[:, None]))) < 1e-9


def test_constructors_and_properties():
    obs = MomentumObserver.from_poles([-10.0, -20.0 + 5j, -20.0 - 5j], 0.001, 4)
    assert obs.order == 3 and obs.size == 4 and obs.dt == 0.001
    np.testing.assert_allclose(np.sort_complex(poles(obs.gains[:, 0])), [-20 - 5j, -20 + 5j, -10], rtol=1e-9)
    obs2 = MomentumObserver.from_config(ObserverConfig(order=2, bandwidth=20.0, shape="bessel"), 0.002, 2)
    assert obs2.order == 2
    assert "MomentumObserver(" in repr(obs)
    assert obs.state.shape == (4, 3)
    phi, gam = obs.discrete_matrices()
    assert phi.shape == (3, 3) and gam.shape == (3,)


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"gains": []}, "gains"),
        ({"gains": [1.0, np.ones(3)]}, "gains"),  # size is 2
        ({"gains": [np.ones((2, 2))]}, "gains"),
        ({"gains": [1.0, np.nan]}, "gains"),
        ({"gains": "abc"}, "gains"),
        ({"gains": 5.0}, "gains"),
        ({"dt": 0.0}, "dt"),
        ({"dt": -0.002}, "dt"),
        ({"dt": np.nan}, "dt"),
        ({"size": 0}, "size"),
        ({"quadrature": "simpson"}, "quadrature"),
    ],
)
def test_bad_constructor_input(kwargs, word):
    args = {"gains": [10.0, 20.0], "dt": 0.002, "size": 2} | kwargs
    with pytest.raises(ValueError, match=word):
        MomentumObserver(args.pop("gains"), **args)


def test_bad_update_input():
    obs = MomentumObserver([10.0], 0.002, 3)
    with pytest.raises(ValueError, match="momentum"):
        obs.update(np.zeros(2), np.zeros(3))
    with pytest.raises(ValueError, match="momentum"):
        obs.update([0.0, np.nan, 0.0], np.zeros(3))
    with pytest.raises(ValueError, match="known_force"):
        obs.update(np.zeros(3), [np.inf, 0.0, 0.0])
    with pytest.raises(ValueError, match="estimate"):
        obs.reset(estimate=np.zeros(4))


def test_bad_design_input():
    with pytest.raises(ValueError, match="bandwidth"):
        gains_from_bandwidth(-1.0, 3)
    with pytest.raises(ValueError, match="shape"):
        gains_from_bandwidth(10.0, 3, "chebyshev")
    with pytest.raises(ValueError, match="order"):
        gains_from_bandwidth(10.0, 0)
    with pytest.raises(ValueError, match="order"):
        gains_from_bandwidth(10.0, 7, "itae")
    with pytest.raises(ValueError, match="poles"):
        gains_from_poles([-1.0, 2.0])
    with pytest.raises(ValueError, match="poles"):
        gains_from_poles([-1.0 + 1j, -2.0])
    with pytest.raises(ValueError, match="rate_hz"):
        ObserverConfig.paper(0.0)
    with pytest.raises(ValueError, match="config.gains"):
        ObserverConfig(gains=[]).resolve_gains()


def test_order_study_reproduces_fig3_ranking():
    from momentum_wbc.observer.order_study import fig3_ranking_holds, order_study

    rows = order_study(include_paper=False)
    assert fig3_ranking_holds(rows)
    steady = [row.steady_rms for row in rows]
    assert steady == sorted(steady, reverse=True)  # noise falls with the order
    assert all(abs(row.steady_bias) < 0.01 for row in rows)


def test_standalone_example_runs():
    path = Path(__file__).resolve().parents[1] / "examples" / "observer_standalone.py"
    runpy.run_path(str(path), run_name="__main__")
