"""The battery on the executor, with a stand-in for the closed-loop run: error rows, the stream, resume."""

import json

import pytest

from momentum_wbc.exceptions import InputError
from momentum_wbc.sim import battery
from momentum_wbc.sim.battery import BatteryConfig, battery_table, run_battery


@pytest.fixture
def fake_runs(monkeypatch):
    """``battery.run_cell`` replaced (jobs=1 runs in this process): the swing 'back 5N' case raises."""
    calls = []

    def fake(config, case, controller, estimator=None, noise_seed=None):
        calls.append((case.name, controller))
        if "back 5N" in case.name:
            raise RuntimeError("the stand-in fails here")
        return {"survived": controller == "proposed", "passed": controller == "proposed", "fall_time_s": 1.5,
                "wall_s": 0.0}  # fmt: skip

    monkeypatch.setattr(battery, "run_cell", fake)
    return calls


def test_battery_reports_a_raising_run_streams_and_resumes(tmp_path, fake_runs):
    cfg = BatteryConfig.short(groups=("swing",), controllers=("standard", "proposed"))
    stream = tmp_path / "battery.jsonl"
    result = run_battery(cfg, jobs=1, stream=stream)
    assert len(fake_runs) == 4 * 2
    bad = [name for name, cell in result["cases"].items() if "error" in cell["proposed"]]
    assert bad == ["swing back 5N +0ms @3.00s"]
    assert result["cases"][bad[0]]["proposed"]["error"].startswith("RuntimeError: the stand-in fails here")
    assert result["totals"]["proposed"]["swing"] == {"passed": 3, "survived": 3, "total": 4}
    assert "ERROR" in battery_table(result)
    lines = [json.loads(s) for s in stream.read_text().splitlines()]
    assert lines[0]["header"]["kind"] == "battery" and len(lines) == 1 + 8
    assert sum("error" in rec for rec in lines[1:]) == 2

    fake_runs.clear()
    with pytest.raises(InputError, match="--resume"):
        run_battery(cfg, jobs=1, stream=stream)
    again = run_battery(cfg, jobs=1, stream=stream, resume=True)
    assert sorted(fake_runs) == [("swing back 5N +0ms @3.00s", "proposed"), ("swing back 5N +0ms @3.00s", "standard")]
    assert again["cases"] == result["cases"] and again["totals"] == result["totals"]
