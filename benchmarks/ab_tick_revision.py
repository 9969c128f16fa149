"""Same-process A/B of the whole control tick against another git revision of the package.

``bench_tick.py --baseline`` swaps in only the model and WBC files of the old revision; this one loads the whole
``momentum_wbc`` package of ``REV`` (``git archive`` into a temporary directory, imported as
``momentum_wbc_base``), records a closed-loop BRUCE walk (stand 0.3 s, then 0.2 m/s ramped over 1 s) with the
working tree's controller, and replays the same inputs to both controllers tick by tick, alternating which goes
first. Reports the median tick of the walking part (after the first fifth) and the ratio; ratios measured this way
are robust to the machine's load, absolute figures are not.

Usage: ``PYTHONPATH=src python benchmarks/ab_tick_revision.py REV [--ticks 3000] [--mode proposed]``.
"""

from __future__ import annotations

import argparse
import importlib
import io
import logging
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

LOGGER = logging.getLogger("ab_tick_revision")
REPO = Path(__file__).resolve().parents[1]


def _base_package(rev: str, tmp: Path):
    cmd = ["git", "archive", rev, "src/momentum_wbc", "robots"]
    data = subprocess.run(cmd, cwd=REPO, check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(tmp, filter="data")
    (tmp / "src" / "momentum_wbc").rename(tmp / "momentum_wbc_base")
    # the package looks for robots/ inside itself (as in the wheel): the revision's own model files
    (tmp / "robots").rename(tmp / "momentum_wbc_base" / "robots")
    sys.path.insert(0, str(tmp))
    return importlib.import_module("momentum_wbc_base")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev")
    ap.add_argument("--ticks", type=int, default=3000)
    ap.add_argument("--mode", default="proposed")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    import momentum_wbc as new
    from momentum_wbc.controller import BipedController, ControllerConfig
    from momentum_wbc.sim.plant import MujocoPlant

    with tempfile.TemporaryDirectory() as tmp:
        old = _base_package(args.rev, Path(tmp))
        old_controller = importlib.import_module("momentum_wbc_base.controller")
        cfg = ControllerConfig(start_shift_time=0.0)  # lift off at 0.3 s as the old revision does
        robot = new.load_robot("bruce")
        plant = MujocoPlant(robot)
        plant.reset(robot.stand_configuration())
        recorder = BipedController(robot, mode=args.mode, config=cfg)
        rec = []
        for _ in range(args.ticks):
            t = plant.time
            q, v = plant.state()
            c = plant.contacts()
            if t >= 0.3 and not recorder.gait.walking:
                recorder.start_walking(t)
            cmd = (0.2 * min(1.0, max(0.0, t - 0.3)), 0.0, 0.0)
            tau, *_ = recorder.step(t, q, v, c, cmd)
            plant.step(tau, 2)
            rec.append((t, q.copy(), v.copy(), c.copy(), cmd))
        base = old_controller.BipedController(old.load_robot("bruce"), mode=args.mode)
        cur = BipedController(new.load_robot("bruce"), mode=args.mode, config=cfg)
        times = {"base": [], "current": []}
        for k, (t, q, v, c, cmd) in enumerate(rec):
            for ctl in (base, cur):
                if t >= 0.3 and not ctl.gait.walking:
                    ctl.start_walking(t)
            order = (("base", base), ("current", cur)) if k % 2 == 0 else (("current", cur), ("base", base))
            for name, ctl in order:
                w = time.perf_counter()
                ctl.step(t, q, v, c, cmd)
                times[name].append(time.perf_counter() - w)
        walk = slice(args.ticks // 5, None)
        mb, mc = (float(np.median(times[n][walk])) * 1e6 for n in ("base", "current"))
        LOGGER.info("%s vs working tree, %d walking ticks: median %.1f us vs %.1f us, ratio current/base %.3f",
                    args.rev, len(times["base"][walk]), mb, mc, mc / mb)  # fmt: skip


if __name__ == "__main__":
    main()
