"""Per-step account of one battery terrain cell on any robot (any number of contact points per foot).

For the battery's terrain, 2 cm or complex cell of ``--seed`` (``momentum_wbc.sim.battery.case_config``, so the
boards, push and robot are the battery's): per step, the touchdown time against the planned duration ``T``, the
ground (board height from the seeded terrain) under each point of the landing foot at touchdown, how many points
touch, the landed foot's offset from its target, the DCM's offset from the new stance foot, the base roll, pitch
and yaw, the torso push, and for the swing that ended there: ``drag``, the ticks its switches touched in the first
half of the step (a toe or heel left on the ground or a board after the lift-off), the largest horizontal stance-side
estimate of the leg observer in the step (``|f_st|``; the observer counts a touching foot stance-side and takes the
WBC's forces, zero on a swing foot, as its ground force) and the swing leg's largest ankle-roll angle (joints named
``*ankle_roll*``, if any). ``--last S`` prints only the steps of the last S seconds (0: all).

Usage::

    PYTHONPATH=src:benchmarks python benchmarks/terrain_cell_steps.py --robot g1 --case "complex" --seed 0
        --controller proposed [--no-boards] [--no-push] [--scaled] [--last 3] [--npz log.npz]
        [--set "field=value;sub.field=value"]

``--set`` overrides the robot's controller config (after :func:`momentum_wbc.tuning.controller_config_for`), as
``walk_terrain_seeds.make_config``.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging

import numpy as np
from board_steps import ground_height
from walk_terrain_seeds import make_config

from momentum_wbc import load_robot
from momentum_wbc.sim import battery
from momentum_wbc.sim.scenarios import run_scenario, scenario_boards
from momentum_wbc.tuning import controller_config_for

LOGGER = logging.getLogger("terrain_cell_steps")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robot", default="g1")
    ap.add_argument("--case", default="terrain 2cm", help="terrain 1cm | terrain 2cm | complex")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--controller", default="proposed")
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--scaled", action="store_true", help="boards magnified by the robot's length scale")
    ap.add_argument("--no-boards", action="store_true", help="the cell without its boards")
    ap.add_argument("--no-push", action="store_true", help="the cell without its push")
    ap.add_argument("--last", type=float, default=3.0)
    ap.add_argument("--npz", default=None)
    ap.add_argument("--min-drag", type=int, default=0, help="print only steps with at least this many drag ticks")
    ap.add_argument("--set", default="", help="controller overrides on the robot's config")
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING, format="%(message)s")

    bcfg = battery.BatteryConfig(robot=args.robot, groups=("terrain",), terrain_seeds=(args.seed,),
                                 terrain_scale_with_robot=args.scaled)  # fmt: skip
    case = next(c for c in battery.cases(bcfg) if c.name == f"{args.case} s{args.seed}")
    cfg = battery.case_config(bcfg, case, args.controller)
    if args.no_boards:
        cfg = dataclasses.replace(cfg, terrain=None)
    if args.no_push:
        cfg = dataclasses.replace(cfg, push=None)
    if args.duration is not None:
        cfg = dataclasses.replace(cfg, duration=args.duration)
    if args.set:
        cfg = dataclasses.replace(
            cfg, controller_config=make_config(args.set, controller_config_for(load_robot(args.robot)))
        )
    boards = scenario_boards(cfg) or []
    res = run_scenario(cfg)
    log, s = res.log, res.summary
    n = int(np.sum(np.isfinite(log["t"])))
    log = {k: v[:n] for k, v in log.items()}
    print(f"{case.name} {args.controller} boards={'no' if args.no_boards else len(boards)} "
          f"push={'no' if cfg.push is None else cfg.push.force} set={args.set!r}: "
          f"fell={s['fell']} at {s['fall_time_s']}")  # fmt: skip
    t, st = log["t"], log["stance"]
    pp, cont = log["point_pos"], log["contacts"] > 0.5
    npts = pp.shape[1] // 2
    feet = (tuple(range(npts)), tuple(range(npts, 2 * npts)))  # right, left points (robot.config order)
    starts = np.flatnonzero(np.diff(st) != 0) + 1
    t_end = t[-1]
    robot = load_robot(args.robot)
    roll = {side: [7 + j for j, name in enumerate(robot.joint_names) if "ankle_roll" in name and name.startswith(side)]
            for side in ("right", "left")}  # fmt: skip
    fst = np.linalg.norm(log["f_hat_stance"][:, :2], axis=1)
    print("  t_td     T  dur  side  pts  ground under points [mm]   land-target [cm]  dcm-stance [cm]  "
          "roll pitch yaw [deg]  push  drag  |f_st| [N]  ankle roll [rad]")  # fmt: skip
    for a, b in zip(starts[:-1], starts[1:], strict=True):
        if args.last > 0 and t[b] < t_end - args.last:
            continue
        side = int(st[b])  # new stance foot: 0 right, 1 left (the foot that just landed)
        pts = feet[side]
        grounds = [1000 * ground_height(boards, *pp[b, i, :2]) for i in pts]
        touching = int(np.sum(cont[b, list(pts)]))
        foot = log["foot_r"][b] if side == 0 else log["foot_l"][b]
        tgt = log["target"][b - 1]
        dcm = log["dcm"][b]
        rpy = np.degrees(log["base_rpy"][b])
        half = a + (b - a) // 2
        drag = int(np.sum(cont[a:half][:, list(pts)].any(axis=1)))
        idx = roll["right" if side == 0 else "left"]
        ankle = float(log["qpos"][a:b, idx[0]][np.argmax(np.abs(log["qpos"][a:b, idx[0]]))]) if idx else float("nan")
        if drag < args.min_drag:
            continue
        print(f"  {t[b]:5.2f} {log['T'][b - 1]:5.3f} {t[b] - t[a]:4.2f}  {'RL'[side]:>4}  {touching:3d}  "
              f"{' '.join(f'{g:4.0f}' for g in grounds):24s}  "
              f"{100 * (foot[0] - tgt[0]):+5.1f} {100 * (foot[1] - tgt[1]):+5.1f}      "
              f"{100 * (dcm[0] - foot[0]):+5.1f} {100 * (dcm[1] - foot[1]):+5.1f}     "
              f"{rpy[0]:+5.1f} {rpy[1]:+5.1f} {rpy[2]:+6.1f}  {np.linalg.norm(log['push_force'][b]):4.0f}  "
              f"{drag:4d}  {np.nanmax(fst[a:b]):10.1f}  {ankle:+.2f}")  # fmt: skip
    if args.npz:
        np.savez_compressed(args.npz, **log)


if __name__ == "__main__":
    main()
