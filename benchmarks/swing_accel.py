"""Per step of a walking case: the swing reference's duration and its peak horizontal and vertical acceleration.

Usage::

    PYTHONPATH=src python benchmarks/swing_accel.py CASE [--controller proposed] [--onset 3.0] [--force F]
        [--duration 5] [--overrides "field=value;sub.field=value"]

Runs ``walk_cases.CASE`` (a torso push while walking at 0.2 m/s, say) and records, per control tick, the
swing reference of eq 24 as the WBC gets it (``SwingTrajectory`` evaluated at the tick) and the step's planned
duration. Then prints one line per step from 0.5 s before the onset: the step's start, its last planned ``T``
and the range ``T`` took during the step (a push cuts it in flight), and the largest ``|a_x|``, ``|a_z|`` of the
reference [m/s^2]. Used for docs/walking_diagnosis.md, section 17 (unpushed steps: about 20 and 15 m/s^2).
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

from momentum_wbc.sim import scenarios as sc  # noqa: E402

LOGGER = logging.getLogger("swing_accel")
ROWS: list = []


def _install() -> None:
    base = sc.BipedController  # walk_cases' recording controller

    class SwingRecording(base):
        def step(self, t, q, v, contacts, command=(0.0, 0.0, 0.0)):
            out = super().step(t, q, v, contacts, command)
            g = self.gait
            acc = self.swing._eval(t)[2] if g.swing_side is not None and self.swing.started else (np.nan,) * 3
            ROWS.append((t, g.step_start, g.T, *acc))
            return out

    sc.BipedController = SwingRecording


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", choices=sorted(walk_cases.CASES))
    ap.add_argument("--controller", default="proposed")
    ap.add_argument("--onset", type=float, default=3.0)
    ap.add_argument("--force", type=float, default=None)
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--overrides", default="")
    a = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    _install()
    s, _ = walk_cases.run_case(a.case, a.controller, a.duration, a.onset, a.force,
                               controller_config=make_config(a.overrides))  # fmt: skip
    LOGGER.info("%s %s onset %.3f: fell=%s at %s", a.case, a.controller, a.onset, s["fell"], s["fall_time_s"])
    r = np.array(ROWS)
    LOGGER.info("  start [s]  T [s]  T range [s]   max|a_x|  max|a_z| [m/s^2]")
    for start in np.unique(r[:, 1]):
        m = (r[:, 1] == start) & (r[:, 0] > a.onset - 0.5)
        if not m.any() or np.all(np.isnan(r[m, 3])):
            continue
        T = r[m, 2]
        LOGGER.info("  %8.3f  %5.3f  %5.3f-%5.3f  %8.0f  %8.0f", start, T[-1], T.min(), T.max(),
                    np.nanmax(np.abs(r[m, 3])), np.nanmax(np.abs(r[m, 5])))  # fmt: skip


if __name__ == "__main__":
    main()
