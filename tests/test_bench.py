"""``momentum_wbc.bench``: the DESIGN.md schema of ``run_bench`` and its table (no timing assertions)."""

import json
import math

import pytest

from momentum_wbc.bench import STAGES, format_table, run_bench
from momentum_wbc.exceptions import InputError


def _check_schema(res, robot, ticks):
    assert res["robot"] == robot and res["solver"] == "daqp" and res["ticks"] == ticks
    assert set(res["stages"]) == set(STAGES)
    for stage in STAGES:
        s = res["stages"][stage]
        assert set(s) == {"median_s", "p99_s"}
        assert math.isfinite(s["median_s"]) and math.isfinite(s["p99_s"])
        assert 0.0 <= s["median_s"] <= s["p99_s"]
    assert res["stages"]["total"]["median_s"] >= res["stages"]["qp_solve"]["median_s"]
    assert res["budget_s"] == 0.002
    assert res["qp_failures"] == 0
    json.dumps(res)  # JSON-ready


def test_run_bench_synthetic_schema():
    res = run_bench("bruce", "daqp", ticks=50, drive="synthetic", warmup=5)
    _check_schema(res, "bruce", 50)
    assert res["drive"] == "synthetic" and res["walking_ticks"] > 0
    table = format_table(res)
    assert "qp_solve" in table and "median/2ms" in table


def test_run_bench_closed_loop_schema():
    pytest.importorskip("mujoco")
    res = run_bench("bruce", ticks=50, warmup=5)
    _check_schema(res, "bruce", 50)
    assert res["drive"] == "closed_loop" and res["realtime_factor"] > 0


def test_run_bench_rejects_bad_input():
    with pytest.raises(InputError, match="ticks"):
        run_bench("bruce", ticks=0)
    with pytest.raises(InputError, match="drive"):
        run_bench("bruce", ticks=5, drive="nope")
    with pytest.raises(ValueError, match="nope"):
        run_bench("bruce", solver="nope", ticks=5)


def test_run_bench_replay_schema():
    pytest.importorskip("mujoco")
    res = run_bench("bruce", ticks=400, warmup=100, drive="replay")
    _check_schema(res, "bruce", 400)
    assert res["drive"] == "replay" and res["walking_ticks"] > 0  # the replay starts walking at 0.5 s as recorded


def test_run_bench_replay_needs_a_plant():
    with pytest.raises(InputError, match="replay"):
        run_bench("talos", ticks=10, drive="replay")
