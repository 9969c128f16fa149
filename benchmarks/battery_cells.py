"""Battery cells of any robot with ``ControllerConfig`` overrides on the robot's own tuning: A/B checks.

Usage::

    PYTHONPATH=src python benchmarks/battery_cells.py ROBOT MODES "OVERRIDES|OVERRIDES..." [--groups torso,swing]
        [--short] [--onsets 3.0,3.12,3.24,3.36] [--jobs 2]

The cells are ``momentum_wbc.sim.battery``'s (``BatteryConfig(robot=ROBOT)``, pushes scaled by weight as the
battery scales them); each ``|``-separated item of the third argument is one override set (``field=value;
sub.field=value``, as ``walk_terrain_seeds.make_config``), applied to ``tuning.controller_config_for(robot)``
instead of BRUCE's defaults; an empty item is the robot's tuning as it is. One line per (overrides, mode):
passed/total and each cell's outcome: ``ok`` (passed), ``miss`` (walked, missed its criterion), or the fall time;
command cells add the figure their criterion reads (distance from the commanded path, or from the start for
stepping and turning in place) [cm]. Example (docs/robots.md, seventh session: G1 with BRUCE's new observer
use)::

    PYTHONPATH=src python benchmarks/battery_cells.py g1 proposed \
        "|force_feedforward=None;stance_compensation_source='com_wrench'" --groups torso,swing
"""

from __future__ import annotations

import argparse
import logging
import multiprocessing as mp
from collections import defaultdict

from walk_terrain_seeds import make_config

import momentum_wbc
from momentum_wbc.sim.battery import BatteryConfig, cases, run_cell
from momentum_wbc.tuning import controller_config_for

LOGGER = logging.getLogger("battery_cells")


def _battery(robot_name: str, short: bool, groups: tuple, onsets: tuple | None) -> BatteryConfig:
    kw = {"robot": robot_name, "groups": groups} | ({"onsets": onsets} if onsets else {})
    return BatteryConfig.short(**kw) if short else BatteryConfig(**kw)


def _run(job):
    robot_name, short, groups, onsets, name, mode, ov = job
    bat = _battery(robot_name, short, groups, onsets)
    case = next(c for c in cases(bat) if c.name == name)
    base = controller_config_for(momentum_wbc.load_robot(robot_name))
    row = run_cell(bat, case, mode, controller_config=make_config(ov, base))
    if not row["survived"] or row.get("qp_failures"):
        return (ov, mode), name, f"{row.get('fall_time_s') or 0:.2f}"
    res = "ok" if row["passed"] else "miss"
    if case.criterion in ("command", "in_place"):  # the figure the criterion reads [cm]
        dev = row.get("start_deviation_m") if case.criterion == "in_place" else row.get("path_deviation_m")
        res += f" {100 * (dev if dev is not None else float('nan')):.1f}cm"
    return (ov, mode), name, res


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
    bat.validate()  # an unknown group name raises (it was silently skipped)
    names = [c.name for c in cases(bat)]
    jobs = [(a.robot, a.short, groups, onsets, n, m, ov) for ov in a.overrides.split("|") for m in a.modes.split(",")
            for n in names]  # fmt: skip
    with mp.get_context("spawn").Pool(a.jobs) as pool:
        out = pool.map(_run, jobs)
    rows = defaultdict(list)
    for key, name, res in out:
        rows[key].append(f"{name}: {res}")
    for (ov, mode), cells in rows.items():
        ok = sum(": ok" in c for c in cells)
        LOGGER.info("%s %-50s %-9s %d/%d  %s", a.robot, ov or "tuning", mode, ok, len(cells), " | ".join(cells))


if __name__ == "__main__":
    main()
