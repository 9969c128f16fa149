"""Calibrating the gait trim in simulation (momentum_wbc.sim.calibration)."""

from __future__ import annotations

import pytest

from momentum_wbc.controller import ControllerConfig
from momentum_wbc.exceptions import InputError
from momentum_wbc.planner.trim import BRUCE_GAIT_TRIM, GaitTrim
from momentum_wbc.sim.calibration import calibrate_gait_trim


def test_bruces_trim_is_what_its_controller_converges_to():
    """Stepping in place 6 s with BRUCE's trim, the controller learns almost nothing on top of it (measured
    -0.0278 m/s and 0.62 cm against the trim's -0.028 and 0.62); from no trim it learns a forward bias of the
    same sign, still converging at 6 s (-0.044 m/s, 0.55 cm: docs/walking_diagnosis.md, section 19).

    The trim was calibrated with the switches' touchdown, so the test runs that configuration
    (``touchdown_height=None``). With the gait's touchdown on the encoders (the default since the eighteenth
    session) the controller converges to -0.042 m/s on top of the trim, and ``benchmarks/calibrate_trim.py bruce
    --from-zero`` measures velocity (-0.157, -0.039, 0.029, 0.073) and turn_lateral -0.014 against the trim's
    (-0.127, -0.028, 0.015, 0.042) and -0.07: the trim is not yet recalibrated for it (docs/walking_diagnosis.md,
    section 28)."""
    kw = {"speeds": (0.0,), "turn_rate": 0.0, "duration": 6.0, "average": 2.0}
    refined = calibrate_gait_trim("bruce", "proposed", ControllerConfig(touchdown_height=None), **kw)
    v0, _, d0 = BRUCE_GAIT_TRIM.at((0.0, 0.0, 0.0))
    assert refined.velocity[0] == pytest.approx(v0, abs=0.005)
    assert refined.drift[0] == pytest.approx(d0, abs=0.002)
    assert refined.turn_lateral == BRUCE_GAIT_TRIM.turn_lateral  # no turning walk: kept
    learnt = calibrate_gait_trim(
        "bruce", "proposed", ControllerConfig(gait_trim=GaitTrim(), touchdown_height=None), **kw
    )
    assert learnt.velocity[0] < -0.01 and learnt.drift[0] > 0.003


def test_calibration_rejects_bad_arguments():
    with pytest.raises(InputError, match="average"):
        calibrate_gait_trim(duration=2.0, average=3.0)
    with pytest.raises(InputError, match="speeds"):
        calibrate_gait_trim(speeds=(0.2, 0.0))
