"""Leg-joint excursions under torso pushes: does a leg joint pass its position limit before BRUCE falls?

Runs the torso cases of ``walk_cases.py`` (walking 0.2 m/s; 10 N forward/backward for 0.7 s, 8 N sideways for
0.5 s) at several onsets and reports, per run, the fall time, the largest knee angle (its stop is the straight
knee, 0 rad), the largest ``|hip yaw|`` (limit pi/2) and the largest excursion of any leg joint past its limit,
all taken before the torso first tilts past 0.15 rad (the fall itself bends every joint). Issue #12's
mechanism of docs/walking_diagnosis.md, section 13.

Usage::

    PYTHONPATH=src python benchmarks/leg_limits.py MODES ["OVERRIDES|OVERRIDES..."] [--cases torso_fwd,...]
        [--onsets 3.0,3.12,3.24,3.36]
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

LOGGER = logging.getLogger("leg_limits")


def excursions(log: dict, robot) -> dict:
    """Largest knee angle, ``|hip yaw|`` and limit excursion of the leg joints before the torso tilts."""
    t, q = log["t"], log["qpos"][:, 7:]  # MuJoCo's joint order = bruce.json's (hip_yaw, hip_pitch, ...)_r, _l
    tilt = np.abs(log["base_rpy"][:, :2]).max(axis=1) > 0.15
    end = int(np.argmax(tilt)) if tilt.any() else len(t)
    q = q[: max(end, 1)]
    names = robot.config.leg_joints
    lo = np.array([robot.q_lower[robot.joint_names.index(n)] for n in names])
    hi = np.array([robot.q_upper[robot.joint_names.index(n)] for n in names])
    knees = [names.index(n) for n in names if n.startswith("knee")]
    yaws = [names.index(n) for n in names if n.startswith("hip_yaw")]
    past = np.maximum(q - hi, lo - q).max(axis=0)
    worst = int(np.argmax(past))
    return {
        "knee_max": float(q[:, knees].max()),
        "hip_yaw_max": float(np.abs(q[:, yaws]).max()),
        "past_limit": float(max(past[worst], 0.0)),
        "past_joint": names[worst] if past[worst] > 0 else "-",
        "tilt_time": float(t[end]) if end < len(t) else None,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("modes")
    ap.add_argument("overrides", nargs="?", default="")
    ap.add_argument("--cases", default="torso_fwd,torso_back,torso_left,torso_right")
    ap.add_argument("--onsets", default="3.0,3.12,3.24,3.36")
    ap.add_argument("--duration", type=float, default=6.0)
    a = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    robot = momentum_wbc.load_robot("bruce")
    for ov in a.overrides.split("|"):
        cfg = make_config(ov) if ov else None
        for mode in a.modes.split(","):
            rows = []
            for case in a.cases.split(","):
                for onset in (float(x) for x in a.onsets.split(",")):
                    s, log = walk_cases.run_case(case, mode, a.duration, onset, controller_config=cfg)
                    e = excursions(log, robot)
                    rows.append((s["fell"], e))
                    LOGGER.info(
                        "%-28s %-8s %-11s %.2f %-9s knee max %+.2f  |hip yaw| max %.2f  past limit %.2f (%s)",
                        ov or "default", mode, case, onset,
                        f"fell {s['fall_time_s']:.2f}" if s["fell"] else "walks",
                        e["knee_max"], e["hip_yaw_max"], e["past_limit"], e["past_joint"],
                    )  # fmt: skip
            fell = [f for f, _ in rows]
            knee_past = sum(e["knee_max"] > 0.0 for _, e in rows)
            yaw_big = sum(e["hip_yaw_max"] > 0.5 for _, e in rows)
            LOGGER.info(
                "SUMMARY %-28s %-8s survived %d/%d; knee past its stop in %d, |hip yaw| > 0.5 rad in %d",
                ov or "default", mode, len(fell) - sum(fell), len(fell), knee_past, yaw_big,
            )  # fmt: skip


if __name__ == "__main__":
    main()
