"""Turning on G1 (or any robot): one battery command cell with per-tick heading, foot yaws, swing rows, joints.

Usage::

    PYTHONPATH=src python benchmarks/g1_turn.py [--robot g1] [--case "cmd yaw+0.5"] [--controller standard]
        [--duration 20.5] [--out /tmp/g1t]

Writes ``OUT/ROBOT_CASE_CONTROLLER.npz``: the scenario log plus ``rec``, one row per tick: time, gait heading,
stance side (0 right, 1 left), swing target yaw, the right and left foot's yaw, 1 while the swing rows differ from
the configured ones, the measured joints (model order), then |tau| / tau_max per joint. Logs one summary line.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import pathlib

import numpy as np

from momentum_wbc.sim import battery as bt
from momentum_wbc.sim import scenarios as sc

LOGGER = logging.getLogger("g1_turn")
ROWS: list = []


def _install():
    base = sc.BipedController

    class Recording(base):
        def step(self, t, q, v, contacts, command=(0.0, 0.0, 0.0)):
            out = super().step(t, q, v, contacts, command)
            g = self.gait
            yaws = [self._foot_yaw(f) for f in (0, 1)]
            switched = float(tuple(map(tuple, self.wbc.swing_rows)) != tuple(map(tuple, self.config.wbc.swing_rows)))
            ROWS.append([t, g.heading, 0.0 if g.stance_side == "right" else 1.0, g.target_yaw, *yaws, switched,
                         *np.asarray(q)[7:], *(np.abs(out[0]) / self.limiter.tau_max)])  # fmt: skip
            return out

    sc.BipedController = Recording


def run(robot, case_name, controller, duration, out):
    cfg_b = bt.BatteryConfig(robot=robot, groups=("command",))
    case = next(c for c in bt.cases(cfg_b) if c.name == case_name)
    cfg = bt.case_config(cfg_b, case, controller)
    cfg.duration = duration
    ROWS.clear()
    res = sc.run_scenario(cfg)
    rec = np.array(ROWS)
    log = dict(res.log)
    log["rec"] = rec
    name = f"{robot}_{case_name.replace(' ', '_')}_{controller}.npz"
    np.savez_compressed(pathlib.Path(out) / name, **log, summary=json.dumps(res.summary))
    return res.summary, log


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="g1")
    ap.add_argument("--case", default="cmd yaw+0.5")
    ap.add_argument("--controller", default="standard")
    ap.add_argument("--duration", type=float, default=20.5)
    ap.add_argument("--out", default="/tmp/g1t")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    pathlib.Path(args.out).mkdir(parents=True, exist_ok=True)
    _install()
    s, log = run(args.robot, args.case, args.controller, args.duration, args.out)
    LOGGER.info("%s %s %s fell=%s t_fall=%s heading_end=%.1f deg", args.robot, args.case, args.controller,
                s["fell"], s["fall_time_s"], math.degrees(log["rec"][-1, 1]))  # fmt: skip


if __name__ == "__main__":
    main()
