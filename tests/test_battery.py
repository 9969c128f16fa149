"""The robustness battery: its metrics against synthetic logs with known answers, and a short run."""

import json
import math

import numpy as np
import pytest

from momentum_wbc.sim import cli
from momentum_wbc.sim.battery import BatteryConfig, case_config, cases, command_metrics, commanded_path


def test_commanded_path_straight_and_circle():
    t = np.linspace(0.0, 4.0, 401)
    p = commanded_path(t, np.array([1.0, 2.0]), math.pi / 2, (0.2, 0.0, 0.0), 1.0)
    np.testing.assert_allclose(p[-1], [1.0, 2.0 + 0.2 * 3.0], atol=1e-12)  # heading +y
    np.testing.assert_allclose(p[:101], np.tile([1.0, 2.0], (101, 1)), atol=1e-12)  # nothing before t0
    # A circle of radius v / w about the point left of the start, one full turn in 2 pi / w.
    w, v = 0.5, 0.2
    t = np.linspace(0.0, 2 * math.pi / w, 2001)
    p = commanded_path(t, np.zeros(2), 0.0, (v, 0.0, w), 0.0)
    np.testing.assert_allclose(np.linalg.norm(p - [0.0, v / w], axis=1), v / w, atol=1e-12)
    np.testing.assert_allclose(p[-1], [0.0, 0.0], atol=1e-9)


def _log(t, com_xy, yaw, vcom_xy):
    n = len(t)
    return {"t": t, "com": np.column_stack([com_xy, np.full(n, 0.4)]),
            "base_rpy": np.column_stack([np.zeros(n), np.zeros(n), yaw]),
            "vcom": np.column_stack([vcom_xy, np.zeros(n)])}  # fmt: skip


def test_command_metrics_of_a_perfect_and_an_offset_walker():
    t = np.arange(0.0, 10.0, 0.002)
    cmd = (0.2, 0.0, 0.0)
    x = 0.2 * np.clip(t - 0.5, 0, None)
    perfect = _log(t, np.column_stack([x, np.zeros_like(t)]), np.zeros_like(t), np.column_stack([np.where(
        t >= 0.5, 0.2, 0.0), np.zeros_like(t)]))  # fmt: skip
    m = command_metrics(perfect, cmd, 0.5)
    assert m["path_deviation_m"] < 1e-3 and m["mean_velocity_error_mps"] < 1e-12
    # 4 cm to the side after 5 s and 10 % slow: the path deviation is the side offset, not the lag
    side = 0.04 * np.clip((t - 5.0) / 0.5, 0, 1)
    slow = _log(t, np.column_stack([0.9 * x, side]), np.zeros_like(t), np.column_stack([np.where(
        t >= 0.5, 0.18, 0.0), np.zeros_like(t)]))  # fmt: skip
    m = command_metrics(slow, cmd, 0.5)
    assert m["path_deviation_m"] == pytest.approx(0.04, abs=2e-3)
    assert m["mean_velocity_error_mps"] == pytest.approx(0.02, abs=1e-9)


def test_battery_cases_cover_the_issue_list():
    names = [c.name for c in cases(BatteryConfig())]
    assert len(names) == len(set(names))
    assert sum(n.startswith("torso") for n in names) == 16  # 4 directions x 4 onsets
    assert sum(n.startswith("terrain 1cm") for n in names) == 10 and sum(n.startswith("complex") for n in names) == 10
    assert "cmd in-place" in names and "start-stop" in names
    place = [c for c in cases(BatteryConfig()) if c.group == "place"]
    assert len(place) == 16  # the torso group's pushes while stepping in place
    cfg = case_config(BatteryConfig(), place[0], "proposed")
    assert tuple(cfg.command) == (0.0, 0.0, 0.0) and cfg.push is not None and cfg.push.force[0] == 10.0
    # forward pushes against a backward walk (the soak's weak case): 8 N and 10 N at each onset
    back = [c for c in cases(BatteryConfig()) if c.group == "backward"]
    assert len(back) == 8
    cfg = case_config(BatteryConfig(), back[0], "proposed")
    assert tuple(cfg.command) == (-0.2, 0.0, 0.0) and cfg.push.force[0] == 8.0 and cfg.push.duration == 0.7
    # the swing pushes meet four strides (one start hid a touchdown rule's loss over onsets: section 29)
    swing = [c for c in cases(BatteryConfig()) if c.group == "swing"]
    assert len(swing) == 16
    starts = sorted({c.push["start"] for c in swing})
    assert len(starts) == 4 and min(b - a for a, b in zip(starts, starts[1:], strict=False)) > 2 * 0.24
    assert all(c.overrides["duration"] >= c.push["start"] + 3.0 for c in swing)
    with pytest.raises(Exception, match="swing_starts"):
        BatteryConfig(swing_starts=()).validate()
    BatteryConfig(groups=("torso",), swing_starts=()).validate()  # no swing group, no starts needed


def test_battery_short_runs_and_writes(tmp_path, capsys):
    rc = cli.main(["battery", "--short", "--groups", "swing,terrain", "--controller", "standard,proposed",
                   "--jobs", "2", "-q", "--out", str(tmp_path / "b")])  # fmt: skip
    out = capsys.readouterr().out
    assert rc == 0
    data = json.loads((tmp_path / "b" / "battery.json").read_text())
    assert data["robot"] == "bruce" and data["estimator"] == "truth"
    assert set(data["totals"]) == {"standard", "proposed"}
    assert set(data["case_info"]) == set(data["cases"])
    assert len(data["cases"]) == 4 + 3
    for name, cell in data["cases"].items():
        for ctrl in ("standard", "proposed"):
            row = cell[ctrl]
            assert "error" not in row, (name, ctrl, row)
            assert isinstance(row["survived"], bool) and isinstance(row["passed"], bool)
            assert row["passed"] <= row["survived"]
            if not row["survived"]:
                assert row["fall_time_s"] > 0
        if name.startswith("swing"):
            assert cell["proposed"]["push_applied"]
    assert "passed" in out and (tmp_path / "b" / "battery.txt").exists()


def test_battery_estimator_column_and_agreement(monkeypatch):
    """``estimator="both"``: truth and kf per noise seed side by side; the agreement counts outcomes, not seeds."""
    from momentum_wbc.sim import battery

    def fake(config, case, controller, estimator=None, noise_seed=None):
        cfg = battery.case_config(config, case, controller, estimator, noise_seed)
        assert cfg.estimator == estimator
        if estimator == "kf":
            assert cfg.sensor_noise.seed == noise_seed
        fell = controller == "standard" or (estimator == "kf" and noise_seed == 3 and case.group == "swing")
        return {"survived": not fell, "passed": not fell, "fall_time_s": 3.5 if fell else None}

    monkeypatch.setattr(battery, "run_cell", fake)
    cfg = BatteryConfig.short(groups=("swing",), controllers=("standard", "proposed"), estimator="both",
                              noise_seeds=(0, 1, 2, 3))  # fmt: skip
    result = battery.run_battery(cfg, jobs=1)
    cell = result["cases"]["swing fwd 10N +0ms @3.00s"]
    assert cell["proposed"]["estimator"] == "truth" and cell["proposed"]["survived"]
    assert cell["proposed"]["kf"]["survived"] == [True, True, True, False]
    assert cell["proposed"]["kf_agrees"] == 3 and cell["standard"]["kf_agrees"] == 4
    ag = battery.agreement(result)
    assert ag["runs"] == 2 * 4 * 4 and ag["agree"] == 4 * 4 + 4 * 3
    assert ag["by_controller"]["proposed"] == (12, 16)
    text = battery.battery_table(result)
    assert "proposed kf" in text and "kf 3/4" in text and "28/32" in text
    with pytest.raises(Exception, match="estimator"):
        BatteryConfig(estimator="sometimes").validate()


def test_battery_cli_takes_the_swing_starts(monkeypatch, tmp_path):
    """``--swing-starts`` reaches ``BatteryConfig.swing_starts``; a bad list is refused by argparse."""
    from momentum_wbc.sim import battery

    seen = {}

    class Stop(Exception):
        pass

    def fake_run(cfg, **kw):
        seen["cfg"] = cfg
        raise Stop

    monkeypatch.setattr(battery, "run_battery", fake_run)
    with pytest.raises(Stop):
        cli.main(["battery", "--groups", "swing", "--swing-starts", "3.0,3.5", "-q", "--out", str(tmp_path / "b")])
    assert seen["cfg"].swing_starts == (3.0, 3.5)
    assert sum(c.group == "swing" for c in cases(seen["cfg"])) == 8
    with pytest.raises(SystemExit):
        cli.main(["battery", "--swing-starts", "-1", "-q"])
