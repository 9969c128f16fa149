"""Commanded-path tracking of issue #12 item 1: battery metrics of one walk case, per-touchdown table, push onsets.

Usage::

    PYTHONPATH=src python benchmarks/path_tracking.py case CASE [--controller proposed] [--duration 10]
        [--overrides "field=value;sub.field=value"] [--steps N]
    PYTHONPATH=src python benchmarks/path_tracking.py push [--controller proposed] [--overrides ...]
        [--force 6] [--onsets 2.0,2.08,2.16,2.24,2.32,2.40]

``case`` runs a case of ``walk_cases.CASES`` (walk start 0.5 s, the command as a step, as the battery's command
group) and logs the battery's figures (``sim.battery.command_metrics``: largest distance from the commanded path
and from the start, mean velocity); ``--steps N`` also logs the first N touchdowns: the new stance foot, the CoM,
the controller's path, velocity correction and DCM-drift estimate, relative to the CoM at the walk start [cm].
``push`` is ``tests/test_behaviour.py::test_first_foothold_stays_within_the_swing_foots_reach`` at several onsets:
a forward torso push of ``--force`` N for 0.7 s while walking at 0.2 m/s (command from t = 0, walk start 0.5 s),
4 s after the onset at most; one fall time (or "walks") per onset.
"""

from __future__ import annotations

import argparse
import logging
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
import walk_cases  # noqa: E402
from walk_terrain_seeds import make_config  # noqa: E402

import momentum_wbc  # noqa: E402
from momentum_wbc.controller import BipedController  # noqa: E402
from momentum_wbc.sim.battery import command_metrics  # noqa: E402
from momentum_wbc.sim.plant import MujocoPlant  # noqa: E402

LOGGER = logging.getLogger("path_tracking")


def run_case(case: str, controller: str, duration: float, overrides: str, steps: int) -> None:
    """One walk case: the battery's command metrics and the first ``steps`` touchdowns."""
    _, log = walk_cases.run_case(case, controller, duration, 3.0, controller_config=make_config(overrides))
    command = walk_cases.CASES[case][0]
    m = command_metrics(log, command, 0.5)
    LOGGER.info("%s %s [%s]: path deviation %.1f cm, from start %.1f cm, mean velocity %s", case, controller,
                overrides, 100 * m["path_deviation_m"], 100 * m["start_deviation_m"],
                np.round(m.get("mean_velocity_mps", [np.nan, np.nan]), 3))  # fmt: skip
    if steps <= 0:
        return
    t, com = log["t"], log["com"][:, :2]
    k0 = int(np.flatnonzero(t >= 0.5)[0])
    o = com[k0]
    ax, ay = log["rec_anchor_x"], log["rec_anchor_y"]
    touchdowns = np.flatnonzero(np.abs(np.diff(ax)) + np.abs(np.diff(ay)) > 1e-6) + 1
    LOGGER.info("   t [s] | stance foot x, y | CoM x, y | path x, y [cm] | v corr x, y [m/s] | drift u x, y [cm]")
    for k in touchdowns[:steps]:
        LOGGER.info("%8.3f | %6.1f %6.1f | %6.1f %6.1f | %6.1f %6.1f | %6.3f %6.3f | %5.2f %5.2f", t[k],
                    100 * (ax[k] - o[0]), 100 * (ay[k] - o[1]), 100 * (com[k, 0] - o[0]), 100 * (com[k, 1] - o[1]),
                    100 * (log["rec_path_x"][k] - o[0]), 100 * (log["rec_path_y"][k] - o[1]),
                    log["rec_vcorr_x"][k], log["rec_vcorr_y"][k], 100 * log["rec_drift_x"][k],
                    100 * log["rec_drift_y"][k])  # fmt: skip


def push_fall_time(controller: str, overrides: str, force: float, onset: float) -> float | None:
    """The forward torso push of the reach test at ``onset``: the fall time [s] or None (walks)."""
    robot = momentum_wbc.load_robot("bruce")
    plant = MujocoPlant(robot)
    plant.reset(robot.stand_configuration())
    ctl = BipedController(robot, mode=controller, config=make_config(overrides))
    for _ in range(int((onset + 2.0) / ctl.config.dt)):
        t = plant.time
        if t >= 0.5:
            ctl.start_walking(t)
        if onset <= t < onset + 0.7:
            plant.set_push(plant.base_body_id, np.array([force, 0.0, 0.0]))
        else:
            plant.clear_push()
        q, v = plant.state()
        tau, _, _, _ = ctl.step(t, q, v, plant.contacts(), (0.2, 0.0, 0.0))
        if robot.com[2] < 0.25:
            return float(t)
        plant.step(tau, 2)
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("kind", choices=("case", "push"))
    ap.add_argument("case", nargs="?", default="inplace", choices=sorted(walk_cases.CASES))
    ap.add_argument("--controller", default="proposed")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--overrides", default="")
    ap.add_argument("--steps", type=int, default=0)
    ap.add_argument("--force", type=float, default=6.0)
    ap.add_argument("--onsets", default="2.0,2.08,2.16,2.24,2.32,2.40")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.kind == "case":
        run_case(args.case, args.controller, args.duration, args.overrides, args.steps)
        return
    falls = [push_fall_time(args.controller, args.overrides, args.force, float(x)) for x in args.onsets.split(",")]
    LOGGER.info("%s [%s] %g N forward: %d/%d walk; %s", args.controller, args.overrides, args.force,
                sum(f is None for f in falls), len(falls),
                ", ".join("walks" if f is None else f"falls {f:.2f} s" for f in falls))  # fmt: skip


if __name__ == "__main__":
    main()
