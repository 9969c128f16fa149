"""Closed-loop scenarios: short versions in CI, full ones under ``-m slow``; summary schema; seeded regression."""

import math

import numpy as np
import pytest

from momentum_wbc.sim.scenarios import PushConfig, run_scenario, scenario_defaults, with_push

SUMMARY_KEYS = {
    "scenario", "controller", "robot", "seed", "duration_s", "fell", "fall_time_s", "distance_m", "mean_speed_mps",
    "max_swing_foot_error_m", "max_com_lateral_dev_m", "force_estimate_rmse_N", "force_estimate_settle_s",
    "qp_failures", "ticks", "tick_time_median_s", "tick_time_p99_s", "realtime_factor",
}  # fmt: skip


def _short(name, controller, **kw):
    cfg = scenario_defaults(name, controller=controller, duration=3.0, seed=1, **kw)
    if cfg.push is not None:
        cfg = with_push(cfg, start=1.5)
    return run_scenario(cfg)


@pytest.mark.parametrize("name", ["walk", "terrain"])
def test_short_walks_do_not_fall(name):
    for controller in ("standard", "proposed"):
        s = _short(name, controller).summary
        assert set(s) == SUMMARY_KEYS
        assert not s["fell"], (name, controller)
        assert s["distance_m"] > 0.35  # 0.2 m/s after a 1 s ramp from t = 0.5 s
        assert s["qp_failures"] == 0


def test_short_walk_regression():
    """Seeded flat walk, proposed controller: metrics held to recorded values.

    Re-recorded for issue #12 (docs/walking_diagnosis.md): the walk no longer overshoots its command (0.60 m in 3 s
    before, for 0.4 m commanded; 0.45 m now), the stiffer swing task halves the swing error (0.027 m -> 0.013 m)
    and the lateral deviation bound is the old one.
    """
    s = _short("walk", "proposed").summary
    assert s["ticks"] == 1500
    assert s["distance_m"] == pytest.approx(0.45, abs=0.08)
    assert s["max_swing_foot_error_m"] == pytest.approx(0.013, abs=0.008)
    assert s["max_com_lateral_dev_m"] < 0.16


def test_short_kf_walk_on_the_sensor_model():
    """CI's kf case: 3 s walk on the estimator (ISM330DHCX noise, fixture gyro calibration, switch delay and bounce,
    one tick of actuation delay), two noise seeds: walks, and the estimate is close to truth after the window."""
    from momentum_wbc.sim.sensors import SensorNoiseConfig

    for seed in (0, 1):
        res = run_scenario(scenario_defaults("walk", controller="proposed", estimator="kf", duration=3.0,
                                             sensor_noise=SensorNoiseConfig(seed=seed)))  # fmt: skip
        s, log = res.summary, res.log
        assert not s["fell"], seed
        assert s["distance_m"] > 0.3
        w = log["t"] > 1.0
        vel = float(np.sqrt(np.mean(np.sum(log["base_vel_err"][w] ** 2, axis=1))))
        tilt = float(np.abs(log["est_rpy"][w, :2] - log["base_rpy"][w, :2]).max())
        assert vel < 0.05, seed  # measured 0.02-0.035 (docs/estimation.md)
        assert tilt < 0.01, seed
        # the fixture calibration found the gyro bias (true (8, -10, 6) mrad/s)
        np.testing.assert_allclose(log["est_gyro_bias"][-1], SensorNoiseConfig().gyro_bias, atol=1e-3)
    truth = run_scenario(scenario_defaults("walk", controller="proposed", duration=0.1)).log
    assert np.isnan(truth["est_rpy"]).all()  # estimator diagnostics only on kf runs


def test_actuation_delay_applies_the_previous_torque(monkeypatch):
    """actuation_delay_ticks=1: the plant gets tick k-1's torque at tick k (the first tick's at once)."""
    from momentum_wbc.sim import plant as plant_mod

    applied = []
    orig = plant_mod.MujocoPlant.step

    def step(self, tau, n_steps=1):
        applied.append(np.array(tau, dtype=float))
        return orig(self, tau, n_steps)

    monkeypatch.setattr(plant_mod.MujocoPlant, "step", step)
    res = run_scenario(scenario_defaults("walk", controller="standard", duration=0.02, actuation_delay_ticks=1))
    tau = res.log["tau"]
    per_tick = applied[::2]  # two physics steps per control tick
    np.testing.assert_array_equal(per_tick[0], tau[0])
    for k in range(1, len(tau)):
        np.testing.assert_array_equal(per_tick[k], tau[k - 1])
    with pytest.raises(Exception, match="actuation_delay_ticks"):
        run_scenario(scenario_defaults("walk", duration=0.01, actuation_delay_ticks=-1))


@pytest.mark.parametrize("knows, expected", [(True, 1), (False, 0)])
def test_the_controller_is_told_the_loops_actuation_delay(monkeypatch, knows, expected):
    """``controller_knows_delay``: the loop's delay reaches ``ControllerConfig.actuation_delay_ticks`` (state
    prediction), or the controller keeps its own setting (0)."""
    from momentum_wbc.sim import scenarios as sc

    seen = []

    class Spy(sc.BipedController):
        def __init__(self, robot, mode="proposed", config=None, **kw):
            seen.append(config.actuation_delay_ticks)
            super().__init__(robot, mode=mode, config=config, **kw)

    monkeypatch.setattr(sc, "BipedController", Spy)
    run_scenario(scenario_defaults("walk", controller="standard", duration=0.01, actuation_delay_ticks=1,
                                   controller_knows_delay=knows))  # fmt: skip
    assert seen == [expected]


def test_short_swing_push_estimates_the_force():
    """A 5 N swing-foot push (sec. 4.1.1): the leg observer's swing-foot estimate tracks the applied force."""
    res = _short("swing-push", "proposed")
    log = res.log
    on = log["push_on"] > 0.5
    assert on.sum() > 40  # at least 80 ms of push before touchdown released it
    t_on = log["t"][on]
    late = on & (log["t"] >= t_on[0] + 0.06)
    err = np.linalg.norm(log["f_hat_swing"][late] - log["push_force"][late], axis=1)
    assert np.median(err) < 1.0  # N, of 5 N applied
    assert res.summary["force_estimate_rmse_N"] is not None


def test_short_complex_runs_and_reports():
    s = _short("complex", "com").summary
    assert set(s) == SUMMARY_KEYS and s["ticks"] > 0
    assert isinstance(s["fell"], bool)


def test_bad_scenario_input():
    with pytest.raises(ValueError, match="scenario"):
        scenario_defaults("moonwalk")
    with pytest.raises(ValueError, match="controller"):
        run_scenario(scenario_defaults("walk", controller="fancy", duration=0.1))
    with pytest.raises(ValueError, match="push.body"):
        run_scenario(scenario_defaults("walk", push=PushConfig(body="head"), duration=0.1))
    with pytest.raises(ValueError, match="duration"):
        run_scenario(scenario_defaults("walk", duration=-1.0))


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["standard", "com", "proposed"])
def test_full_walk_20s(controller):
    """Issue 6: >= 20 s on flat ground at 0.2 m/s."""
    s = run_scenario(scenario_defaults("walk", controller=controller, duration=22.0)).summary
    assert not s["fell"]
    assert math.isclose(s["mean_speed_mps"], 0.2, abs_tol=0.03)


@pytest.mark.slow
def test_full_swing_push_proposed_keeps_the_swing_foot_where_standard_drifts():
    """Sec. 4.1.1 at the default onset (first right swing after 3 s), the full scenario runner. The paper's
    standard WBC falls under this push; ours has walked through it since BRUCE model 0.2.0 (README, "Results"),
    so this test (until the seventh session: "standard falls", failing since then) asks what still holds: both
    walk, the proposed controller's swing foot stays within the paper's 2 cm and below a quarter of standard's
    drift (measured 1.20 cm against 8.90 cm)."""
    std = run_scenario(scenario_defaults("swing-push", controller="standard")).summary
    prop = run_scenario(scenario_defaults("swing-push", controller="proposed")).summary
    assert not std["fell"] and not prop["fell"]
    assert prop["max_swing_foot_error_m"] < 0.02
    assert prop["max_swing_foot_error_m"] < 0.25 * std["max_swing_foot_error_m"]
