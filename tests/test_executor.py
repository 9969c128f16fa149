"""The cell executor: order, error outcomes, a dead worker retried, the stream file and resume (issue 16)."""

import json

import pytest
from cells_for_tests import die_once, fail_on_three, square

from momentum_wbc.exceptions import InputError
from momentum_wbc.sim.cellstream import CellStream
from momentum_wbc.sim.executor import ExecutorConfig, run_cells


def keys(n):
    return [f"c{k}" for k in range(n)]


@pytest.mark.parametrize("jobs", [1, 2])
def test_outcomes_in_input_order_and_an_error_is_an_outcome(jobs):
    items = list(range(7))
    out = run_cells(fail_on_three, items, keys(7), ExecutorConfig(jobs=jobs))
    assert [o.key for o in out] == keys(7)
    assert [o.value for o in out] == [0, 10, 20, None, 40, 50, 60]
    assert [o.ok for o in out] == [True, True, True, False, True, True, True]
    assert out[3].error.startswith("ValueError: three is not allowed")
    assert "fail_on_three" in out[3].error  # the traceback's last lines name where it raised


def test_a_dead_worker_is_replaced_and_its_cell_rerun(tmp_path):
    items = [(x, 2, str(tmp_path / "marker")) for x in range(6)]
    out = run_cells(die_once, items, keys(6), ExecutorConfig(jobs=2, retries=2))
    assert (tmp_path / "marker").exists()  # the worker did die once
    assert [o.value for o in out] == [0, 10, 20, 30, 40, 50]
    assert all(o.ok for o in out)


def test_a_worker_that_keeps_dying_is_reported_not_raised(tmp_path):
    items = [(x, 1, str(tmp_path / "marker")) for x in range(3)]
    out = run_cells(die_once, items, keys(3), ExecutorConfig(jobs=2, retries=0))
    failed = [o for o in out if not o.ok]
    assert failed and all(o.error.startswith("WorkerDied") for o in failed)
    # with no retries the dead worker's cell fails; the others are either done or failed, never lost
    assert all(o.ok or o.error for o in out)


def test_stream_records_each_cell_and_resume_skips_finished(tmp_path):
    path = tmp_path / "cells.jsonl"
    header = {"kind": "test", "n": 5}
    calls = []

    def on_done(d, n):
        calls.append((d, n))

    with CellStream(path, header) as stream:
        out = run_cells(fail_on_three, list(range(5)), keys(5), ExecutorConfig(jobs=1), stream, on_done)
    lines = [json.loads(s) for s in path.read_text().splitlines()]
    assert lines[0] == {"header": header}
    assert {rec["key"] for rec in lines[1:]} == set(keys(5))
    assert [rec for rec in lines[1:] if "error" in rec][0]["key"] == "c3"
    assert calls[-1] == (5, 5)

    # an interrupted run: drop the last two cells' lines and cut a third one short
    text = path.read_text().splitlines()
    path.write_text("\n".join(text[:-2]) + "\n" + text[-2][:7])
    with pytest.raises(InputError, match="--resume"):
        CellStream(path, header)
    with pytest.raises(InputError, match="another run"):
        CellStream(path, {"kind": "test", "n": 6}, resume=True)
    with CellStream(path, header, resume=True) as stream:
        finished = set(stream.finished)
        again = run_cells(fail_on_three, list(range(5)), keys(5), ExecutorConfig(jobs=1), stream)
    assert finished == {"c0", "c1", "c2"}  # c3 failed (rerun on resume), c4's line was lost
    assert [o.resumed for o in again] == [True, True, True, False, False]
    assert [o.value for o in again] == [o.value for o in out]
    # the resumed file reads back whole: every key finished once more
    recs = []
    for line in path.read_text().splitlines()[1:]:
        try:
            recs.append(json.loads(line))
        except json.JSONDecodeError:
            assert line == text[-2][:7]  # only the cut-short line, on a line of its own
    assert {r["key"] for r in recs if "result" in r} == {"c0", "c1", "c2", "c4"}


def test_resumed_values_equal_computed_ones_bit_for_bit(tmp_path):
    items = [0.1 * k + 1e-17 for k in range(6)]
    path = tmp_path / "s.jsonl"
    with CellStream(path, {"k": 1}) as stream:
        first = run_cells(square, items, keys(6), ExecutorConfig(jobs=2), stream)
    with CellStream(path, {"k": 1}, resume=True) as stream:
        second = run_cells(square, items, keys(6), ExecutorConfig(jobs=2), stream)
    assert all(o.resumed for o in second)
    assert [o.value for o in second] == [o.value for o in first]


def test_bad_config_and_keys():
    with pytest.raises(InputError, match="backend"):
        run_cells(square, [1], ["a"], ExecutorConfig(backend="spark"))
    with pytest.raises(InputError, match="unique"):
        run_cells(square, [1, 2], ["a", "a"])
    with pytest.raises(InputError, match="--backend dask"):
        run_cells(square, [1], ["a"], ExecutorConfig(address="tcp://127.0.0.1:8786"))


def test_dask_local_cluster_same_values_and_a_dead_worker_survived(tmp_path):
    import distributed  # noqa: F401  - in [test]: a missing engine fails, it does not skip

    items = [(x, 4, str(tmp_path / "marker")) for x in range(8)]
    out = run_cells(die_once, items, keys(8), ExecutorConfig(backend="dask", jobs=2))
    assert (tmp_path / "marker").exists()
    assert [o.value for o in out] == [x * 10 for x in range(8)]
    bad = run_cells(fail_on_three, list(range(5)), keys(5), ExecutorConfig(backend="dask", jobs=2))
    assert [o.ok for o in bad] == [True, True, True, False, True]
    assert bad[3].error.startswith("ValueError")


def test_a_missing_engine_names_the_extra(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(InputError, match=r"momentum-wbc\[cluster\]"):
        run_cells(square, [1], ["a"], ExecutorConfig(backend="dask"))


def test_the_library_imports_without_the_extras():
    import subprocess
    import sys

    code = ("import sys; sys.modules['distributed'] = sys.modules['rerun'] = sys.modules['ray'] = None\n"
            "import momentum_wbc, momentum_wbc.sim.cli, momentum_wbc.sim.sweep, momentum_wbc.sim.battery\n"
            "import momentum_wbc.sim.executor, momentum_wbc.sim.view\n"
            "from momentum_wbc.sim.view import build_recording\n"
            "try:\n    build_recording('.')\nexcept Exception as e:\n    print(type(e).__name__, e)\n")  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "momentum-wbc[viz]" in proc.stdout
