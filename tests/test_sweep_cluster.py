"""Sweeps of real closed-loop cells on the executor: same rows on every backend, resume, a killed Dask worker."""

import json
import os
import signal
import threading
import time

import pytest

from momentum_wbc.sim import cli
from momentum_wbc.sim.executor import ExecutorConfig
from momentum_wbc.sim.sweep import SweepConfig, run_sweep

TIMING = ("wall_s",)  # the only field of a row that depends on where and when it ran


def rows(result):
    return [{k: v for k, v in c.items() if k not in TIMING} for c in result["cells"]]


def json_rows(path):
    return rows(json.loads(path.read_text()))


def tiny_sweep(**kw):
    base = dict(controllers=("proposed",), forces=(2.0, 8.0), phases=(0.0,), directions=(0.0,), duration=1.0,
                push_start=0.6)  # fmt: skip
    base.update(kw)
    return SweepConfig(**base)


def test_cli_sweep_resumes_an_interrupted_run(tmp_path, capsys):
    argv = ["sweep", "--controller", "standard", "--forces", "2,8", "--phases", "0", "--directions", "0",
            "--duration", "1", "--push-start", "0.6", "--jobs", "1", "-q", "--no-plots"]  # fmt: skip
    out = tmp_path / "sw"
    assert cli.main([*argv, "--out", str(out)]) == 0
    full = json.loads((out / "sweep.json").read_text())
    stream = out / "sweep.jsonl"
    lines = stream.read_text().splitlines()
    assert len(lines) == 1 + 2 and json.loads(lines[0])["header"]["kind"] == "sweep"
    # interrupted after the first cell: its line stays, the second is lost
    stream.write_text("\n".join(lines[:2]) + "\n")
    (out / "sweep.json").unlink()
    assert cli.main([*argv, "--out", str(out)]) == cli.EXIT_BAD_INPUT  # refuses to overwrite the stream
    assert "--resume" in capsys.readouterr().err
    assert cli.main([*argv, "--out", str(out), "--resume"]) == 0
    again = json.loads((out / "sweep.json").read_text())
    assert again["cells"][0] == full["cells"][0]  # reused as streamed, wall time included: not rerun
    assert rows(again) == rows(full)
    assert len(stream.read_text().splitlines()) == 1 + 2
    # another grid in the same directory is refused, not mixed in
    assert cli.main([*argv[:4], "2,6", *argv[5:], "--out", str(out), "--resume"]) == cli.EXIT_BAD_INPUT


def test_cli_rejects_address_without_dask_and_resume_without_out(capsys):
    assert cli.main(["sweep", "--address", "tcp://127.0.0.1:8786"]) == cli.EXIT_BAD_INPUT
    assert cli.main(["battery", "--resume"]) == cli.EXIT_BAD_INPUT
    assert "--out" in capsys.readouterr().err


def test_dask_local_cluster_rows_equal_local_rows_bit_for_bit():
    import distributed  # noqa: F401  - in [test]: a missing engine fails, it does not skip

    cfg = tiny_sweep()
    local = run_sweep(cfg, executor=ExecutorConfig(jobs=1))
    dask = run_sweep(cfg, executor=ExecutorConfig(backend="dask", jobs=2))
    assert rows(dask) == rows(local)  # == on floats: bit for bit
    assert dask["survival"] == local["survival"]


@pytest.mark.slow
def test_sweep_on_a_cluster_survives_a_killed_worker_and_matches_jobs_2(tmp_path):
    distributed = pytest.importorskip("distributed")
    cfg = tiny_sweep(forces=(2.0, 6.0, 10.0), directions=(0.0, 90.0, 180.0, 270.0), duration=3.0, push_start=2.5)
    n = len(cfg.cells())
    local = run_sweep(cfg, executor=ExecutorConfig(jobs=2))
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=None)  # fmt: skip
    client = distributed.Client(cluster)
    stream = tmp_path / "sweep.jsonl"
    killed = []

    def kill_a_worker_mid_sweep():
        deadline = time.monotonic() + 600
        while time.monotonic() < deadline:  # after the first finished cell, while the others run
            if stream.exists() and len(stream.read_text().splitlines()) >= 2:
                pid = next(iter(client.run(os.getpid).values()))
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_a_worker_mid_sweep, daemon=True)
    killer.start()
    try:
        remote = run_sweep(cfg, executor=ExecutorConfig(backend="dask", address=cluster.scheduler_address),
                           stream=stream)  # fmt: skip
    finally:
        killer.join(timeout=5)
        client.close()
        cluster.close()
    assert killed, "no worker was killed"
    assert not [c for c in remote["cells"] if "error" in c]
    assert rows(remote) == rows(local)
    assert len(stream.read_text().splitlines()) == 1 + n
