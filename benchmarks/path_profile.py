"""Where a command case's path deviation comes from: per window, the largest distance and its direction; per step,
the heading-frame error against the time-indexed path and what the controller had learnt.

Usage::

    PYTHONPATH=src python benchmarks/path_profile.py CASE [--controller proposed] [--duration 20]
        [--overrides "field=value;..."] [--window 0.5] [--every 4]

``CASE`` is a ``walk_cases.CASES`` key (``inplace``, ``step02``, ``turn``, ``arc``, ...; walk start 0.5 s, the
command as a step, as the battery's command group). The battery's metric (``sim.battery.command_metrics``) is the
nearest-point distance from the commanded path, so a lag along a straight path does not count and a lag along an
arc does through the heading; the per-step table shows both (docs/walking_diagnosis.md, section 19).
"""

from __future__ import annotations

import argparse
import logging

import numpy as np
import walk_cases
from walk_terrain_seeds import make_config

from momentum_wbc.sim.battery import command_metrics, commanded_path

LOGGER = logging.getLogger("path_profile")


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("case", choices=sorted(walk_cases.CASES))
    ap.add_argument("--controller", default="proposed")
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--overrides", default="")
    ap.add_argument("--window", type=float, default=0.5)
    ap.add_argument("--every", type=int, default=4, help="log every N-th touchdown")
    a = ap.parse_args()
    _, log = walk_cases.run_case(a.case, a.controller, a.duration, 3.0, controller_config=make_config(a.overrides))
    cmd = walk_cases.CASES[a.case][0]
    m = command_metrics(log, cmd, 0.5)
    t, com, yaw = log["t"], log["com"][:, :2], np.unwrap(log["base_rpy"][:, 2])
    w = t >= 0.5
    path = commanded_path(t[w], com[np.flatnonzero(w)[0]], float(yaw[np.flatnonzero(w)[0]]), cmd, 0.5)
    LOGGER.info("%s %s [%s]: path deviation %.1f cm, mean velocity %s", a.case, a.controller, a.overrides,
                100 * m["path_deviation_m"], np.round(m.get("mean_velocity_mps", [np.nan, np.nan]), 3))  # fmt: skip
    c = com[w]
    for t0 in np.arange(0.5, a.duration, a.window):
        sel = (t[w] >= t0) & (t[w] < t0 + a.window)
        pts = c[sel][::5]
        if not len(pts):
            break
        d = np.linalg.norm(pts[:, None, :] - path[None, :, :], axis=2)
        i = int(d.min(axis=1).argmax())
        dev = pts[i] - path[d[i].argmin()]
        LOGGER.info("%5.1f-%5.1f s: largest %5.1f cm (world dx %5.1f, dy %5.1f)", t0, t0 + a.window,
                    100 * d.min(axis=1).max(), 100 * dev[0], 100 * dev[1])  # fmt: skip
    ax = log["rec_anchor_x"]
    tds = np.flatnonzero(np.abs(np.diff(ax)) > 1e-6) + 1
    vc, dr = log["velocity_correction"], log["dcm_drift"]
    LOGGER.info("  t [s] | yaw [rad] | path - CoM, heading frame [cm] | v corr [m/s] | drift u, world [cm]")
    for k in tds[:: a.every]:
        j = min(int(np.searchsorted(t[w], t[k])), len(path) - 1)
        e, h = path[j] - com[k], yaw[k]
        eh = (np.cos(h) * e[0] + np.sin(h) * e[1], -np.sin(h) * e[0] + np.cos(h) * e[1])
        LOGGER.info("%7.2f | %6.2f | %6.1f %6.1f | %6.3f %6.3f | %5.2f %5.2f", t[k], h, 100 * eh[0], 100 * eh[1],
                    vc[k, 0], vc[k, 1], 100 * dr[k, 0], 100 * dr[k, 1])  # fmt: skip


if __name__ == "__main__":
    main()
