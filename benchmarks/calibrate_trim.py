"""Measure a robot's gait trim (momentum_wbc.planner.trim.GaitTrim) in simulation and print it.

Usage::

    PYTHONPATH=src python benchmarks/calibrate_trim.py [ROBOT] [--controller proposed] [--overrides "a=b;..."]
        [--speeds -0.2,0,0.2,0.3] [--turn-rate 0.5] [--duration 20] [--from-zero]

Walks at each speed and turns in place (``momentum_wbc.sim.calibration.calibrate_gait_trim``), starting from the
configuration's own trim, or from none with ``--from-zero`` (how ``BRUCE_GAIT_TRIM`` was measured).
"""

from __future__ import annotations

import argparse
import dataclasses
import logging

from walk_terrain_seeds import make_config

import momentum_wbc
from momentum_wbc.planner.trim import GaitTrim
from momentum_wbc.sim.calibration import calibrate_gait_trim
from momentum_wbc.tuning import controller_config_for

LOGGER = logging.getLogger("calibrate_trim")


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("robot", nargs="?", default="bruce")
    ap.add_argument("--controller", default="proposed")
    ap.add_argument("--overrides", default="")
    ap.add_argument("--speeds", default="-0.2,0,0.2,0.3")
    ap.add_argument("--turn-rate", type=float, default=0.5)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--from-zero", action="store_true")
    a = ap.parse_args()
    cfg = make_config(a.overrides, controller_config_for(momentum_wbc.load_robot(a.robot)))
    if a.from_zero:
        cfg = dataclasses.replace(cfg, gait_trim=GaitTrim())
    speeds = tuple(float(v) for v in a.speeds.split(","))
    trim = calibrate_gait_trim(a.robot, a.controller, cfg, speeds=speeds, turn_rate=a.turn_rate, duration=a.duration)
    LOGGER.info("%r", trim)


if __name__ == "__main__":
    main()
