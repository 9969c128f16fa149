"""The gait trim (momentum_wbc.planner.trim) and the drift estimate's turn with the heading."""

from __future__ import annotations

import math

import pytest

from momentum_wbc.exceptions import InputError
from momentum_wbc.planner.drift import DCMDriftConfig, DCMDriftEstimator
from momentum_wbc.planner.trim import BRUCE_GAIT_TRIM, GaitTrim


def test_trim_interpolates_between_its_speeds_and_holds_beyond_them():
    trim = GaitTrim(speeds=(-0.2, 0.0, 0.2), velocity=(-0.1, -0.02, 0.02), drift=(0.002, 0.006, 0.012),
                    turn_lateral=-0.07)  # fmt: skip
    assert trim.at((0.0, 0.0, 0.0)) == pytest.approx((-0.02, 0.0, 0.006))
    assert trim.at((0.1, 0.3, 0.0)) == pytest.approx((0.0, 0.0, 0.009))  # v_y does not enter
    assert trim.at((-0.1, 0.0, 0.5)) == pytest.approx((-0.06, -0.035, 0.004))
    assert trim.at((0.5, 0.0, -1.0)) == pytest.approx((0.02, 0.07, 0.012))  # held at the last speed
    assert trim.at((-0.5, 0.0, 0.0)) == pytest.approx((-0.1, 0.0, 0.002))
    assert GaitTrim().at((0.3, 0.1, 0.5)) == (0.0, 0.0, 0.0)
    assert GaitTrim(turn_lateral=-0.1).at((0.0, 0.0, 0.5)) == pytest.approx((0.0, -0.05, 0.0))


def test_bruces_trim_is_a_forward_bias_that_grows_with_the_step():
    """What BRUCE's controller learns: it marches forward (a negative velocity correction, a forward DCM shift),
    the shift growing with the step length (the swing leg's push, docs/walking_diagnosis.md, section 12)."""
    v, _, d = BRUCE_GAIT_TRIM.at((0.0, 0.0, 0.0))
    assert v < 0.0 and d > 0.0
    assert all(b > a for a, b in zip(BRUCE_GAIT_TRIM.drift, BRUCE_GAIT_TRIM.drift[1:], strict=False))


@pytest.mark.parametrize(
    "kw",
    [
        {"speeds": (0.0, 0.1), "velocity": (0.0,), "drift": (0.0, 0.0)},
        {"speeds": (0.1, 0.0), "velocity": (0.0, 0.0), "drift": (0.0, 0.0)},
        {"speeds": (0.0,), "velocity": (math.nan,), "drift": (0.0,)},
        {"turn_lateral": math.inf},
    ],
)
def test_trim_rejects_bad_tables(kw):
    with pytest.raises(InputError):
        GaitTrim(**kw)


def _turning_estimate(rotate: bool) -> tuple[float, float]:
    """A residual fixed along a turning heading (0.05 m/s, 0.12 rad per step), folded in over 40 steps: the
    estimate's components along and across the last step's heading [m]."""
    omega, dt = 5.0, 0.01
    est = DCMDriftEstimator(omega, dt, DCMDriftConfig(gain=0.5, skip_first=False))
    r_body, heading, turn = 0.05, 0.0, 0.12
    xi = (0.0, 0.0)
    for _ in range(40):
        for _ in range(20):  # the DCM moves at r with the CoP under it
            est.update(xi[0], xi[1], xi[0], xi[1])
            xi = (xi[0] + r_body * math.cos(heading) * dt, xi[1] + r_body * math.sin(heading) * dt)
        if rotate:
            est.rotate(turn if _ > 0 else 0.0)  # the heading change since the previous touchdown
        est.touchdown()
        heading += turn
    h = heading - turn  # the heading of the step just folded in
    ux, uy = est.u
    return ux * math.cos(h) + uy * math.sin(h), -ux * math.sin(h) + uy * math.cos(h)


def test_drift_estimate_turns_with_the_heading():
    """A bias fixed in the walker's heading frame, measured while it turns: rotated at every touchdown (as the
    controller does), the estimate stays along the heading; left in the world frame, its step-to-step smoothing
    (gain 0.5) lags the turn by a step and a tenth of it points across."""
    along, across = _turning_estimate(rotate=True)
    # r / omega, less the trapezoid's omega * r * dt / 2 (the CoP given is the period's first DCM, not its mean)
    assert along == pytest.approx((0.05 - 5.0 * 0.05 * 0.01 / 2) / 5.0, rel=1e-3)
    assert abs(across) < 0.01 * along
    along0, across0 = _turning_estimate(rotate=False)
    assert abs(across0) > 0.1 * along0  # the counterfactual: the lag the rotation removes
