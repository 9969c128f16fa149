"""QPSolver's compiled finiteness and feasibility checks against its NumPy methods."""

import math

import numpy as np
import pytest

from momentum_wbc._jit import jit_available
from momentum_wbc.qp import QPSolver

pytestmark = pytest.mark.skipif(not jit_available(), reason="numba not installed or MOMENTUM_WBC_JIT=0")


def _pair(n=6, n_eq=2, n_in=3, bounds=True):
    return QPSolver(n, n_eq, n_in, bounds, jit=True), QPSolver(n, n_eq, n_in, bounds, jit=False)


def _fill(qps, rng, special=None):
    n = qps[0].n
    data = {
        "P": np.eye(n) + 0.1 * rng.standard_normal((n, n)),
        "q": rng.standard_normal(n),
        "G": rng.standard_normal(qps[0].G.shape),
        "h": rng.standard_normal(qps[0].h.shape),
        "A": rng.standard_normal(qps[0].A.shape),
        "b": rng.standard_normal(qps[0].b.shape),
        "lb": -np.abs(rng.standard_normal(n)),
        "ub": np.abs(rng.standard_normal(n)),
    }
    if special is not None:
        name, idx, val = special
        data[name].flat[idx] = val
    for qp in qps:
        for k, v in data.items():
            if getattr(qp, k).size:
                getattr(qp, k)[...] = v


@pytest.mark.parametrize("bounds", [True, False])
def test_compiled_checks_equal_numpy(bounds):
    rng = np.random.default_rng(0)
    fast, ref = _pair(bounds=bounds)
    assert fast._jit and not ref._jit
    specials = [None, ("h", 1, np.inf), ("lb", 0, -np.inf), ("ub", 2, np.inf), ("h", 0, np.nan),
                ("q", 1, np.nan), ("P", 5, np.inf), ("b", 0, np.inf), ("G", 3, -np.inf)]  # fmt: skip
    for special in specials:
        if special is not None and special[0] in ("lb", "ub") and not bounds:
            continue
        _fill((fast, ref), rng, special)
        assert fast._data_finite() == ref._data_finite(), special
        for x in (rng.standard_normal(6), np.zeros(6), np.array([np.nan, 0, 0, 0, 0, 0]),
                  np.array([np.inf, 0, 0, 0, 0, 0]), 1e3 * rng.standard_normal(6)):  # fmt: skip
            with np.errstate(invalid="ignore"):
                a, b = fast.max_violation(x), ref.max_violation(x)
            assert (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=1e-12, abs=1e-12), (special, x)


def test_compiled_checks_catch_a_violated_solution():
    fast, _ = _pair()
    _fill((fast,), np.random.default_rng(1))
    fast.ub[:] = 0.5
    assert fast.max_violation(np.full(6, 2.0)) >= 1.5


def test_daqp_partial_updates_match_cold_solves():
    """Warm DAQP fed only the changed blocks gives the solution of a cold solve, whichever block changed."""
    rng = np.random.default_rng(5)
    n, n_eq, n_in = 8, 2, 6
    warm = QPSolver(n, n_eq, n_in, True, jit=True)
    cold = QPSolver(n, n_eq, n_in, True, jit=True, warm_start=False)

    def random_block(name):
        if name == "P":
            L = rng.standard_normal((n, n))
            return L @ L.T + n * np.eye(n)
        if name in ("lb", "ub"):
            return (-1.0 if name == "lb" else 1.0) * (1.0 + np.abs(rng.standard_normal(n)))
        shape = getattr(warm, name).shape
        return rng.standard_normal(shape) + (2.0 if name == "h" else 0.0)

    data = {k: random_block(k) for k in ("P", "q", "G", "h", "A", "b", "lb", "ub")}
    changes = ["P", "q", "G", "h", "A", "b", "lb", "ub", None, "P", "q", "P", "G", "b"] * 3
    for step, name in enumerate(changes):
        if name is not None:
            data[name] = random_block(name)
        for qp in (warm, cold):
            for k, v in data.items():
                getattr(qp, k)[...] = v
        a, b = warm.solve(), cold.solve()
        assert a.found and b.found, (step, name)
        np.testing.assert_allclose(a.x, b.x, rtol=1e-9, atol=1e-9, err_msg=f"step {step}, changed {name}")
    assert warm._daqp_model is not None


def test_warm_daqp_failure_then_recovery():
    """feasible (warm) -> infeasible (the fast warm path gives up, the general path reports) -> feasible again."""
    rng = np.random.default_rng(9)
    fast, ref = _pair()
    _fill((fast, ref), rng)
    x0 = 0.1 * rng.standard_normal(6)  # a feasible point: inside the bounds, on the equalities, inside G x <= h
    for qp in (fast, ref):
        qp.lb[:], qp.ub[:] = -1.0, 1.0
        qp.b[:] = qp.A @ x0
        qp.h[:] = qp.G @ x0 + 0.5
    assert fast.solve().found and fast.solve().found  # the second solve takes the warm path
    good = ref.solve()
    G0, h0 = fast.G.copy(), fast.h.copy()
    for qp in (fast, ref):  # x_0 <= -1 and x_0 >= 1
        qp.G[0] = 0.0
        qp.G[0, 0] = 1.0
        qp.h[0] = -1.0
        qp.G[1] = 0.0
        qp.G[1, 0] = -1.0
        qp.h[1] = -1.0
    bad = fast.solve()
    assert not bad.found and bad.used_fallback and np.all(np.isfinite(bad.x))
    assert fast.n_failures == 1
    for qp in (fast, ref):
        qp.G[...] = G0
        qp.h[...] = h0
    again, again_ref = fast.solve(), ref.solve()
    assert again.found and again_ref.found
    np.testing.assert_allclose(again.x, again_ref.x, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(again.x, good.x, rtol=1e-9, atol=1e-9)
