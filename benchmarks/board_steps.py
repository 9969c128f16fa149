"""Per-step account of a board run (issue #13 item 3, docs/terrain_diagnosis.md "2 cm boards").

For every step of one ``terrain`` run: the ground under the swing foot at lift-off and under each of its two
points at touchdown (board or floor, from the seeded terrain), the swing reference's apex against the highest
board the foot passes over, the swing points' smallest clearance over the terrain under them, contacts of the
swing foot before its touchdown (against a board's side or edge, resting on a board's top, scuffing the
floor), the touchdown time against T and how the step ended (contact or time-out), and the stance height the
controller took (anchor) against the ground under the stance points. The last steps before a fall are
printed; ``--npz`` keeps the log.

Usage::

    PYTHONPATH=src:benchmarks python benchmarks/board_steps.py --controller proposed --seed 0 --height 0.02
        [--last 6] [--duration 20] [--set key=value ...] [--json out.json] [--npz log.npz]
    # a battery with the account of the last 2 s before each fall, one JSON per run
    PYTHONPATH=src:benchmarks python benchmarks/board_steps.py --controller standard,com,proposed --seed 0-9
        --last 0 --outdir runs/board_steps
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math

import numpy as np

LOGGER = logging.getLogger("board_steps")

#: contact-sphere radius of BRUCE's toe and heel points [m] (robots/bruce/bruce.json)
SPHERE_RADIUS = 0.005
#: point rows per foot (0 right toe, 1 right heel, 2 left toe, 3 left heel)
FOOT_POINTS = ((0, 1), (2, 3))


def ground_height(boards, x: float, y: float, radius: float = 0.0) -> float:
    """Terrain height at ``(x, y)`` [m]: the highest board whose footprint is within ``radius`` of it, else 0."""
    h = 0.0
    for b in boards:
        c, s = math.cos(b.yaw), math.sin(b.yaw)
        dx, dy = x - b.x, y - b.y
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        ex = max(abs(lx) - 0.5 * b.length, 0.0)
        ey = max(abs(ly) - 0.5 * b.width, 0.0)
        if ex * ex + ey * ey <= radius * radius and b.height > h:
            h = b.height
    return h


def step_records(log: dict, boards, sphere: float = SPHERE_RADIUS) -> list[dict]:
    """One record per completed step (see the module docstring for the fields)."""
    t, st = log["t"], log["stance"]
    pp, cont, touch = log["point_pos"], log["contacts"] > 0.5, log["touch_force"]
    starts = np.flatnonzero(np.diff(st) != 0) + 1
    out = []
    for a, b in zip(starts[:-1], starts[1:], strict=True):
        side = int(st[a])  # stance 0 right -> left (points 2, 3) swings
        sw = FOOT_POINTS[1 - side]
        stp = FOOT_POINTS[side]
        T = float(log["T"][b - 1])
        dur = float(t[b] - t[a])
        lift_ground = max(ground_height(boards, *pp[a, i, :2]) for i in sw)
        td_ground = [ground_height(boards, *pp[b, i, :2]) for i in sw]
        # the swing: clearance of each swing point over the terrain under it (sphere footprint), apex
        clear = np.inf
        obstacle = 0.0
        stub = None  # first contact of a swing point with a board's side or edge (below its top, or off it)
        on_top = None  # first contact of a swing point resting on a board's top before the touchdown
        scuff = None  # first contact with the floor before the touchdown
        ref_apex = float(np.nanmax(log["swing_ref"][a:b, 2])) - 0.024
        target_ground = float(np.nanmin(log["swing_ref"][b - 1 : b, 2])) - 0.024
        for k in range(a + 1, b):
            for i in sw:
                g = ground_height(boards, pp[k, i, 0], pp[k, i, 1], sphere)
                obstacle = max(obstacle, g)
                clear = min(clear, float(pp[k, i, 2]) - g)
                if touch[k, i] > 1.0 and (t[k] - t[a]) > 0.03:
                    ev = {
                        "tau": round(float(t[k] - t[a]) / T, 2),
                        "point": "toe" if i in (0, 2) else "heel",
                        "z": round(float(pp[k, i, 2]), 4),
                        "ground_under": round(g, 3),
                        "ground_at_centre": round(ground_height(boards, pp[k, i, 0], pp[k, i, 1]), 3),
                    }
                    if k >= b - 1:
                        continue
                    side = ev["ground_at_centre"] < g - 1e-9 or float(pp[k, i, 2]) < g - 0.002
                    if g > 0.005 and side and stub is None:
                        stub = ev
                    elif g > 0.005 and not side and on_top is None:
                        on_top = ev
                    elif g <= 0.005 and scuff is None:
                        scuff = ev
        st_ground = [ground_height(boards, *pp[a + 1, i, :2]) for i in stp]
        first = np.flatnonzero(cont[a + 1 : b + 1][:, list(sw)].any(axis=1) & (t[a + 1 : b + 1] - t[a] > 0.04))
        out.append(
            {
                "t": round(float(t[a]), 3),
                "swing": "L" if side == 0 else "R",
                "T": round(T, 3),
                "dur_over_T": round(dur / T, 2),
                "ended": "timeout" if not cont[b, list(sw)].any() else "contact",
                "first_contact_over_T": round(float(t[a + 1 + first[0]] - t[a]) / T, 2) if first.size else None,
                "liftoff_ground": round(lift_ground, 3),
                "target_ground": round(target_ground, 3),
                "td_ground_toe_heel": [round(g, 3) for g in td_ground],
                "td_points_touching": [bool(cont[b, i]) for i in sw],
                "ref_apex": round(ref_apex, 4),
                "obstacle": round(obstacle, 3),
                "min_clearance": round(clear, 4),
                "stub": stub,
                "on_top": on_top,
                "scuff": scuff,
                "anchor": round(float(log["anchor_z"][a + 1]), 4),
                "stance_ground_toe_heel": [round(g, 3) for g in st_ground],
                "stance_one_point_frac": round(float((cont[a:b][:, list(stp)].sum(axis=1) == 1).mean()), 2),
                "com_y": round(float(log["com"][a, 1]), 3),
                "dcm_y": round(float(log["dcm"][a, 1]), 3),
            }
        )
    return out


def run(
    controller: str, seed: int, height: float, duration: float, overrides: list[str]
) -> tuple[dict, dict, list[dict], list]:
    """One ``terrain`` run with ``height`` boards; ``(summary, log, steps, boards)``."""
    from terrain_seeds import controller_config

    from momentum_wbc.sim.scenarios import run_scenario, scenario_defaults
    from momentum_wbc.sim.terrain import make_boards

    cfg = scenario_defaults("terrain", controller=controller, seed=seed, duration=duration)
    cfg.controller_config = controller_config(overrides)
    cfg.terrain = dataclasses.replace(cfg.terrain, heights=(height,))
    boards = make_boards(cfg.terrain, seed)
    res = run_scenario(cfg)
    return res.summary, res.log, step_records(res.log, boards), boards


def fall_account(summary: dict, steps: list[dict], window: float = 2.0) -> dict:
    """What the steps of the last ``window`` seconds before a fall did (all steps if the run did not fall).

    Counts: ``edge`` touchdowns (the swing foot's toe and heel over different ground heights), ``one_point``
    touchdowns among them (one point touching, the other in the air), ``stubs`` (a swing point against a board's
    side or edge before touchdown), ``timeouts`` and ``early`` touchdowns (before 0.8 T), and the first step
    of the window with any of them.
    """
    ft = summary["fall_time_s"]
    win = [s for s in steps if ft is None or s["t"] >= ft - window]
    out = {"edge": 0, "one_point": 0, "stubs": 0, "timeouts": 0, "early": 0, "first": None}
    for s in win:
        kinds = []
        if len(set(s["td_ground_toe_heel"])) > 1:
            out["edge"] += 1
            kinds.append("edge")
            if sum(s["td_points_touching"]) == 1:
                out["one_point"] += 1
                kinds.append("one-point")
        if s["stub"] is not None:
            out["stubs"] += 1
            kinds.append(f"stub {s['stub']['point']} at {s['stub']['tau']} T")
        if s["ended"] == "timeout":
            out["timeouts"] += 1
            kinds.append("timeout")
        if s["ended"] == "contact" and s["dur_over_T"] < 0.8:
            out["early"] += 1
            kinds.append(f"early {s['dur_over_T']} T")
        if kinds and out["first"] is None:
            out["first"] = f"{s['t']:.2f} s {s['swing']} swing: " + ", ".join(kinds)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controller", default="proposed", help="one, or several comma-separated")
    ap.add_argument("--seed", default="0", help="one seed, a range 0-9 or a list 0,3,4")
    ap.add_argument("--height", type=float, default=0.02)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--last", type=int, default=6)
    ap.add_argument("--set", action="append", default=[], help="controller config override key=value (repeat)")
    ap.add_argument("--json", default=None, help="write the summary and every step record here")
    ap.add_argument("--npz", default=None)
    ap.add_argument("--outdir", default=None, help="write <controller>_s<seed>.json (summary, steps) here")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    from terrain_seeds import _seeds

    for ctl in args.controller.split(","):
        for seed in _seeds(args.seed):
            summary, log, steps, _ = run(ctl, seed, args.height, args.duration, args.set)
            acc = fall_account(summary, steps)
            LOGGER.info(
                "%s seed %d h=%.3f: fell=%s t=%s steps=%d | last 2 s: %s",
                ctl,
                seed,
                args.height,
                summary["fell"],
                summary["fall_time_s"],
                len(steps),
                json.dumps(acc),
            )
            for s in steps[-args.last :] if args.last > 0 else []:
                LOGGER.info("%s", json.dumps(s))
            record = {"summary": summary, "steps": steps, "fall_account": acc, "overrides": args.set}
            if args.outdir:
                import os

                os.makedirs(args.outdir, exist_ok=True)
                with open(os.path.join(args.outdir, f"{ctl}_s{seed}.json"), "w") as fh:
                    json.dump(record, fh)
            if args.json:
                with open(args.json, "w") as fh:
                    json.dump(record, fh)
            if args.npz:
                np.savez_compressed(args.npz, **log)


if __name__ == "__main__":
    main()
