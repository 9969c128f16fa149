"""Battery cells of any robot with ``ControllerConfig`` overrides on the robot's own tuning: A/B checks.

Usage::

    PYTHONPATH=src python benchmarks/battery_cells.py ROBOT MODES "OVERRIDES|OVERRIDES..." [--groups torso,swing]
        [--short] [--onsets 3.0,3.12,3.24,3.36] [--jobs 2]

The cells are ``momentum_wbc.sim.battery``'s (``BatteryConfig(robot=ROBOT)``, pushes scaled by weight as the
battery scales them); each ``|``-separated item of the third argument is one override set (``field=value;
sub.field=value``, as ``walk_terrain_seeds.make_config``), applied to ``tuning.controller_config_for(robot)``
instead of BRUCE's defaults; an empty item is the robot's tuning as it is. One line per (overrides, mode):
passed/total and each cell's outcome. Example (docs/robots.md, seventh session: G1 with BRUCE's new observer
use)::

    PYTHONPATH=src python benchmarks/battery_cells.py g1 proposed \
        "|force_feedforward=None;stance_compensation_source='com_wrench'" --groups torso,swing
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import multiprocessing as mp
from collections import defaultdict

from walk_terrain_seeds import make_config

import momentum_wbc
from momentum_wbc.sim.battery import BatteryConfig, case_config, cases
from momentum_wbc.sim.scenarios import run_scenario
from momentum_wbc.tuning import controller_config_for

LOGGER = logging.getLogger("battery_cells")


def _battery(robot_name: str, short: bool, groups: tuple, onsets: tuple | None) -> BatteryConfig:
    kw = {"robot": robot_name, "groups": groups} | ({"onsets": onsets} if onsets else {})
    return BatteryConfig.short(**kw) if short else BatteryConfig(**kw)


def _run(job):
    robot_name, short, groups, onsets, name, mode, ov = job
    bat = _battery(robot_name, short, groups, onsets)
    case = next(c for c in cases(bat) if c.name == name)
    cfg = case_config(bat, case, mode)
    base = controller_config_for(momentum_wbc.load_robot(robot_name))
    cfg = dataclasses.replace(cfg, controller_config=make_config(ov, base))
    s = run_scenario(cfg).summary
    return (ov, mode), name, "ok" if not s["fell"] and s["qp_failures"] == 0 else f"{s['fall_time_s'] or 0:.2f}"


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("robot")
    ap.add_argument("modes")
    ap.add_argument("overrides")
    ap.add_argument("--groups", default="torso,swing")
    ap.add_argument("--short", action="store_true")
    ap.add_argument("--onsets", default="", help="push onsets [s], comma list (default: the battery's)")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    groups = tuple(a.groups.split(","))
    onsets = tuple(float(x) for x in a.onsets.split(",") if x) or None
    bat = _battery(a.robot, a.short, groups, onsets)
    names = [c.name for c in cases(bat) if c.criterion not in ("command", "in_place", "stop")]
    jobs = [(a.robot, a.short, groups, onsets, n, m, ov) for ov in a.overrides.split("|") for m in a.modes.split(",")
            for n in names]  # fmt: skip
    with mp.get_context("spawn").Pool(a.jobs) as pool:
        out = pool.map(_run, jobs)
    rows = defaultdict(list)
    for key, name, res in out:
        rows[key].append(f"{name}: {res}")
    for (ov, mode), cells in rows.items():
        ok = sum(c.endswith(": ok") for c in cells)
        LOGGER.info("%s %-50s %-9s %d/%d  %s", a.robot, ov or "tuning", mode, ok, len(cells), " | ".join(cells))


if __name__ == "__main__":
    main()
