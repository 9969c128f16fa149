"""The same 6 sweep cells on --jobs 2, a local Dask cluster with Dask's worker profiler on, and with it off.

Prints one JSON line per run (wall time, the sum of the cells' wall_s, the load average, whether the rows equal the
first run's). docs/cluster.md, "Where the Dask time goes". Usage: ``python benchmarks/cluster_profile_ab.py``.
(The executor's local cluster runs without the profiler unless ``ExecutorConfig.dask_profiler``.)
"""

import json
import time

from momentum_wbc.sim.executor import ExecutorConfig
from momentum_wbc.sim.sweep import SweepConfig, run_sweep

CFG = SweepConfig(controllers=("proposed",), forces=(2.0, 6.0, 10.0), phases=(0.0,), directions=(0.0, 180.0),
                  duration=3.0)  # fmt: skip
RUNS = (
    ("jobs2", ExecutorConfig(jobs=2)),
    ("dask_profiler_on", ExecutorConfig(backend="dask", jobs=2, dask_profiler=True)),
    ("dask_profiler_off", ExecutorConfig(backend="dask", jobs=2)),
)


def rows(result):
    return [{k: v for k, v in c.items() if k != "wall_s"} for c in result["cells"]]


def main(reps: int = 2) -> None:
    ref = None
    for rep in range(reps):
        for name, executor in RUNS:
            load = open("/proc/loadavg").read().split()[:3]
            t0 = time.perf_counter()
            result = run_sweep(CFG, executor=executor)
            wall = time.perf_counter() - t0
            ref = ref or rows(result)
            rec = {"rep": rep, "name": name, "wall_s": wall, "cell_sum_s": sum(c["wall_s"] for c in result["cells"]),
                   "load": load, "same_rows": rows(result) == ref}  # fmt: skip
            print(json.dumps(rec), flush=True)


if __name__ == "__main__":
    main()
