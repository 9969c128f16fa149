"""The swing leg's estimate against the push's true generalized force, and the pushed foot's pitch.

Usage::

    PYTHONPATH=src python benchmarks/swing_estimate_probe.py MODE START DELAY [OVERRIDES] [--force 10]

Runs the swing-push scenario (``--force`` N forward on the right swing foot for 0.2 s, ``DELAY`` into the first
right swing after ``START``) and prints, every 6 ticks of the push, the foot's pitch (heel up positive, from its
two contact points) and the swing-leg estimate ``tau_ext_swing`` of the leg joints next to the truth, ``J_c^T F``
at the push point (the centre of the foot's contact points, where the plant applies it) in the controller's CoM
coordinates (docs/walking_diagnosis.md, section 29: on BRUCE the two agree to 0.05 N m while proposed's foot
pitches toe down).
"""

from __future__ import annotations

import argparse
import logging

import numpy as np
from walk_terrain_seeds import make_config

import momentum_wbc.controller as controller_module
import momentum_wbc.sim.plant as plant_module
from momentum_wbc.sim.scenarios import PushConfig, run_scenario, scenario_defaults

LOGGER = logging.getLogger("swing_estimate_probe")


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode")
    ap.add_argument("start", type=float)
    ap.add_argument("delay", type=float)
    ap.add_argument("overrides", nargs="?", default="")
    ap.add_argument("--force", type=float, default=10.0)
    a = ap.parse_args()
    applied = {"F": np.zeros(3)}
    set_push, clear_push = plant_module.MujocoPlant.set_push, plant_module.MujocoPlant.clear_push

    def recording_set_push(self, body, force, point_local=None):
        set_push(self, body, force, point_local)
        applied["F"] = np.asarray(force, dtype=float).copy()

    def recording_clear_push(self):
        clear_push(self)
        applied["F"] = np.zeros(3)

    plant_module.MujocoPlant.set_push, plant_module.MujocoPlant.clear_push = recording_set_push, recording_clear_push
    rows = []
    observe = controller_module.BipedController._observe

    def recording_observe(self, t, stance_mask, contacts):
        out = observe(self, t, stance_mask, contacts)
        robot = self.robot
        idx = robot.foot_point_index[0]
        truth = robot.point_jac_c[idx].mean(axis=0).T @ applied["F"]
        leg = out[2].get("leg")
        est = out[1] if out[1] is not None else (leg.tau_ext_swing if leg is not None else np.zeros(robot.nv))
        pp = robot.point_pos[idx]
        pitch = float(np.degrees(np.arctan2(pp[1, 2] - pp[0, 2], pp[0, 0] - pp[1, 0])))
        rows.append((t, est.copy(), truth, pitch))
        return out

    controller_module.BipedController._observe = recording_observe
    cfg = scenario_defaults("swing-push", controller=a.mode, controller_config=make_config(a.overrides),
                            duration=a.start + 2.0)  # fmt: skip
    cfg.push = PushConfig(force=(a.force, 0.0, 0.0), body="swing_foot", start=a.start, duration=0.2,
                          phase_delay=a.delay)  # fmt: skip
    res = run_scenario(cfg)
    LOGGER.info("fell %s %s", res.summary["fell"], res.summary["fall_time_s"])
    pushed = [k for k, r in enumerate(rows) if np.abs(r[2]).sum() > 0]
    if not pushed:
        LOGGER.info("the push was not applied")
        return
    nj = len(rows[0][1]) - 6
    for k in range(max(pushed[0] - 2, 0), min(pushed[-1] + 4, len(rows)), 6):
        t, est, truth, pitch = rows[k]
        LOGGER.info("%.3f pitch %+5.1f deg  estimate %s  truth %s", t, pitch, np.round(est[6 : 6 + nj // 2], 3),
                    np.round(truth[6 : 6 + nj // 2], 3))  # fmt: skip


if __name__ == "__main__":
    main()
