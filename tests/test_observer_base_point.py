"""Base-fixed disturbance points of the leg observer (ExternalPoint(foot="base"))."""

import numpy as np
import pinocchio as pin
import pytest

import momentum_wbc
from momentum_wbc.observer import ExternalPoint, LegMomentumObserver, LegObserverConfig


@pytest.fixture(scope="module")
def bruce():
    return momentum_wbc.load_robot("bruce")


def _observer(bruce):
    points = (ExternalPoint("right"), ExternalPoint("left"), ExternalPoint("base", (0.02, 0.0, 0.06), "torso"))
    return LegMomentumObserver(bruce, 0.002, LegObserverConfig(points=points, formulation="exact"))


def test_base_point_jacobian_matches_finite_differences(bruce):
    obs = _observer(bruce)
    q = bruce.stand_configuration()
    v = np.random.default_rng(0).normal(size=bruce.nv)
    bruce.update(q, v)
    jac, pos = obs.external_jacobian()
    vel = jac[2] @ bruce.nu
    dt = 1e-7
    bruce.update(pin.integrate(bruce.model, q, v * dt), v)
    _, pos1 = obs.external_jacobian()
    np.testing.assert_allclose(vel, (pos1[2] - pos[2]) / dt, atol=1e-5)
    assert obs.point_names[2] == "torso"


def test_base_point_counts_as_stance_side(bruce):
    obs = _observer(bruce)
    bruce.update(bruce.stand_configuration(), np.zeros(bruce.nv))
    est = obs.update(np.zeros(bruce.nj), np.zeros((bruce.n_points, 3)), np.zeros(2, bool))
    assert est.in_contact.tolist() == [False, False, True]


def test_unknown_point_kind_raises(bruce):
    with pytest.raises(ValueError, match="foot"):
        LegMomentumObserver(bruce, 0.002, LegObserverConfig(points=(ExternalPoint("head"),)))
