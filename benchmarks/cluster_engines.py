"""Ray against Dask distributed for the sweep executor: startup, overhead per cell, a dead worker (issue 16).

Each engine on loopback with two single-threaded workers, in a fresh process each (``--engine``):

* ``startup_s``: import + cluster start + the first task's round trip;
* ``overhead_per_cell_ms``: 400 trivial tasks (``x + 1``), wall time / 400;
* ``sleep_efficiency``: 40 tasks of ``sleep(0.1)`` on 2 workers, ideal wall time (2 s) / measured;
* ``dead_worker``: 6 tasks of 0.3 s, one of which kills its worker process (``os._exit``) on its first attempt:
  did every task finish with its value, in how long, with the engine's default retry settings;
* ``shutdown_s``.

Usage: ``python benchmarks/cluster_engines.py --out docs/benchmarks/cluster_engines.json`` (runs both).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LOGGER = logging.getLogger("cluster_engines")


def trivial(x):
    return x + 1


def sleepy(x):
    time.sleep(0.1)
    return x


def die_once(arg):
    x, marker = arg
    time.sleep(0.3)
    if x == 2 and not os.path.exists(marker):
        Path(marker).write_text("died")
        os._exit(1)
    return x * 10


def bench_dask() -> dict:
    t0 = time.perf_counter()
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None)
    client = Client(cluster)
    client.submit(trivial, 0).result()
    out = {"engine": "dask", "startup_s": time.perf_counter() - t0}

    t0 = time.perf_counter()
    res = client.gather(client.map(trivial, range(400), pure=False))
    out["overhead_per_cell_ms"] = 1e3 * (time.perf_counter() - t0) / 400
    assert res == [x + 1 for x in range(400)]

    t0 = time.perf_counter()
    client.gather(client.map(sleepy, range(40), pure=False))
    out["sleep_efficiency"] = 2.0 / (time.perf_counter() - t0)

    marker = tempfile.mktemp(prefix="dask-die-")
    t0 = time.perf_counter()
    try:
        res = client.gather(client.map(die_once, [(x, marker) for x in range(6)], pure=False))
        out["dead_worker"] = {"all_finished": res == [x * 10 for x in range(6)], "wall_s": time.perf_counter() - t0}
    except Exception as err:  # noqa: BLE001
        out["dead_worker"] = {"all_finished": False, "error": repr(err)}
    t0 = time.perf_counter()
    client.close()
    cluster.close()
    out["shutdown_s"] = time.perf_counter() - t0
    return out


def bench_ray() -> dict:
    t0 = time.perf_counter()
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    rt = ray.remote(num_cpus=1)(trivial)
    rs = ray.remote(num_cpus=1)(sleepy)
    rd = ray.remote(num_cpus=1)(die_once)
    ray.get(rt.remote(0))
    out = {"engine": "ray", "startup_s": time.perf_counter() - t0}

    t0 = time.perf_counter()
    res = ray.get([rt.remote(x) for x in range(400)])
    out["overhead_per_cell_ms"] = 1e3 * (time.perf_counter() - t0) / 400
    assert res == [x + 1 for x in range(400)]

    t0 = time.perf_counter()
    ray.get([rs.remote(x) for x in range(40)])
    out["sleep_efficiency"] = 2.0 / (time.perf_counter() - t0)

    marker = tempfile.mktemp(prefix="ray-die-")
    t0 = time.perf_counter()
    try:
        res = ray.get([rd.remote((x, marker)) for x in range(6)])
        out["dead_worker"] = {"all_finished": res == [x * 10 for x in range(6)], "wall_s": time.perf_counter() - t0}
    except Exception as err:  # noqa: BLE001
        out["dead_worker"] = {"all_finished": False, "error": repr(err)}
    t0 = time.perf_counter()
    ray.shutdown()
    out["shutdown_s"] = time.perf_counter() - t0
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--engine", choices=("dask", "ray"), help="run one engine in this process (else both, each in a child)"
    )
    ap.add_argument("--out", help="write the JSON here")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.engine:
        result = bench_dask() if args.engine == "dask" else bench_ray()
        sys.stdout.write(json.dumps(result) + "\n")
        return
    results = []
    for engine in ("dask", "ray"):
        proc = subprocess.run(
            [sys.executable, __file__, "--engine", engine], capture_output=True, text=True, timeout=600
        )
        if proc.returncode != 0:
            results.append({"engine": engine, "error": proc.stderr[-2000:]})
            continue
        results.append(json.loads(proc.stdout.strip().splitlines()[-1]))
        LOGGER.info("%s", results[-1])
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
