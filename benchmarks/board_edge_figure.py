"""One board-edge landing, before and after ``edge_contact_height`` (docs/terrain_diagnosis.md, "2 cm boards").

Runs the ``terrain`` scenario twice on the same seed (``edge_contact_height`` = 1e9, the rule before, and the
default) and plots, over a time window, for the left foot (points 2, 3) and the right foot: the toe and heel
heights with the swing reference's sole height, MuJoCo's normal force per point, the lateral DCM and CoM
relative to the stance foot, and the CoM height against its reference.

Usage::

    PYTHONPATH=src:benchmarks python benchmarks/board_edge_figure.py --controller proposed --seed 6 --height 0.02
        --t0 1.3 --t1 2.6 --png docs/img/board_edge_proposed_s6.png
"""

from __future__ import annotations

import argparse
import logging

import numpy as np

LOGGER = logging.getLogger("board_edge_figure")
ANKLE_OVER_SOLE = 0.024  # BRUCE: the contact points sit 2.4 cm below the ankle frame


def main() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from board_steps import run

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controller", default="proposed")
    ap.add_argument("--seed", type=int, default=6)
    ap.add_argument("--height", type=float, default=0.02)
    ap.add_argument("--t0", type=float, default=1.3)
    ap.add_argument("--t1", type=float, default=2.6)
    ap.add_argument("--png", required=True)
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    cases = (("before (edge_contact_height off)", ["edge_contact_height=1e9"]), ("after (default)", []))
    fig, ax = plt.subplots(4, 2, figsize=(14, 12), sharex=True, sharey="row")
    for col, (name, sets) in enumerate(cases):
        summary, log, _, _ = run(args.controller, args.seed, args.height, args.t1 + 0.2, sets)
        LOGGER.info("%s: fell=%s at %s", name, summary["fell"], summary["fall_time_s"])
        t = log["t"]
        m = (t >= args.t0) & (t <= args.t1)
        tt, pp, tf = t[m], log["point_pos"][m], log["touch_force"][m]
        a = ax[0, col]
        for i, (lab, c) in enumerate((("R toe", "C0"), ("R heel", "C0"), ("L toe", "C1"), ("L heel", "C1"))):
            a.plot(tt, pp[:, i, 2] * 100, c, ls="-" if i % 2 == 0 else "--", label=lab)
        a.plot(tt, (log["swing_ref"][m, 2] - ANKLE_OVER_SOLE) * 100, "k:", label="swing ref (sole)")
        a.axhline(args.height * 100, color="0.6", lw=0.8)
        a.set_ylabel("height [cm]")
        a.set_title(f"{args.controller} seed {args.seed}, {args.height * 100:.0f} cm boards: {name}")
        a.legend(loc="upper right", ncol=3, fontsize=8)
        a = ax[1, col]
        for i, (lab, c) in enumerate((("R toe", "C0"), ("R heel", "C0"), ("L toe", "C1"), ("L heel", "C1"))):
            a.plot(tt, tf[:, i], c, ls="-" if i % 2 == 0 else "--", label=lab)
        a.set_ylim(-5, 200)
        a.set_ylabel("MuJoCo normal force [N]")
        a.legend(loc="upper right", ncol=4, fontsize=8)
        st = log["stance"][m]
        foot_y = np.where(st == 0, log["foot_r"][m, 1], log["foot_l"][m, 1])
        a = ax[2, col]
        a.plot(tt, (log["dcm"][m, 1] - foot_y) * 100, "k", label="DCM y - stance foot y")
        a.plot(tt, (log["com"][m, 1] - foot_y) * 100, "k--", label="CoM y - stance foot y")
        a.plot(tt, st * 10 - 5, "C2", drawstyle="steps-post", label="stance (-5 R, +5 L)")
        a.set_ylabel("lateral [cm]")
        a.legend(loc="lower left", fontsize=8)
        a = ax[3, col]
        a.plot(tt, log["com"][m, 2] * 100, "k", label="CoM z")
        a.plot(tt, log["com_ref"][m, 2] * 100, "k:", label="CoM z reference (stance anchor + 0.365)")
        a.set_ylabel("[cm]")
        a.set_xlabel("t [s]")
        a.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(args.png, dpi=80)
    plt.close(fig)


if __name__ == "__main__":
    main()
