"""Per-step contact quality of a ``benchmarks/walk_cases.py`` log: does the stance foot stay down, does the swing drag?

For each step (stance-side change to the next), from the foot switches of the log:

* ``single``: the fraction of the step's ticks in which fewer than all of the stance foot's points touch (a line
  foot rocking on its toe or heel);
* ``air``: the fraction in which none of them touches (the stance foot off the ground);
* ``drag``: the fraction of the middle 70 % of the swing in which a swing-foot point touches (a heel or toe
  dragging);
* the largest swing-foot error, and the base roll and pitch at the step's end.

Usage: ``python benchmarks/step_contacts.py LOG.npz [LOG.npz ...] [--from T]``.
"""

from __future__ import annotations

import argparse
import json
import logging

import numpy as np

LOGGER = logging.getLogger("step_contacts")


def step_table(log, t_from: float = 0.0) -> list[dict]:
    """One dict per step of ``log`` (a ``walk_cases`` npz or its dict) starting at or after ``t_from`` [s]."""
    t, stance, sw = log["t"], log["stance"], log["switches"]
    n_pts = sw.shape[1]
    half = n_pts // 2  # points 0..half-1 on the right foot (stance 0), the rest on the left (stance 1)
    edges = np.r_[0, np.where(np.diff(stance) != 0)[0] + 1, len(t)]
    rows = []
    for i, j in zip(edges[:-1], edges[1:], strict=True):
        if t[i] < t_from or stance[i] < 0:
            continue
        st = int(stance[i])
        st_pts = slice(0, half) if st == 0 else slice(half, n_pts)
        sw_pts = slice(half, n_pts) if st == 0 else slice(0, half)
        n = j - i
        a, b = i + int(0.15 * n), i + int(0.85 * n)
        touching = sw[i:j, st_pts].sum(axis=1)
        err = log["swing_err"][i:j]
        rows.append(
            {
                "t": float(t[i]),
                "duration": float(t[j - 1] - t[i]),
                "single": float(np.mean(touching < half)),
                "air": float(np.mean(touching == 0)),
                "drag": float(np.mean(sw[a:b, sw_pts].any(axis=1))) if b > a else 0.0,
                "swing_err": float(np.nanmax(err)) if np.isfinite(err).any() else float("nan"),
                "roll": float(log["base_rpy"][j - 1, 0]),
                "pitch": float(log["base_rpy"][j - 1, 1]),
            }
        )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("logs", nargs="+")
    ap.add_argument("--from", dest="t_from", type=float, default=0.0)
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    for path in args.logs:
        log = np.load(path)
        summary = json.loads(str(log["summary"])) if "summary" in log else {}
        LOGGER.info("%s: fell=%s at %s", path, summary.get("fell"), summary.get("fall_time_s"))
        LOGGER.info("  t [s]  T [s]  single  air   drag  swing err [m]  roll   pitch")
        for r in step_table(log, args.t_from):
            LOGGER.info("  %.3f  %.3f  %.2f    %.2f  %.2f  %.3f          %+.2f  %+.2f", r["t"], r["duration"],
                        r["single"], r["air"], r["drag"], r["swing_err"], r["roll"], r["pitch"])  # fmt: skip


if __name__ == "__main__":
    main()
