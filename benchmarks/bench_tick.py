"""The control tick stage by stage for BRUCE, Talos and G1, against the paper's 2 ms; before/after ratios.

For each robot, :func:`momentum_wbc.bench.run_bench` times ``--ticks`` ticks of the ``proposed`` controller
(BRUCE: closed loop in MuJoCo, standing then walking at 0.2 m/s; Talos and G1, which have no MJCF: synthetic
noisy stand states with the gait's contacts) and reports median and p99 per stage and as a fraction of 2 ms.

``--baseline REV`` adds an A/B measurement in the same process: the robot model (``model/pinocchio_model.py``)
and the WBC (``wbc/weighted_wbc.py``) as they are at git revision ``REV`` are loaded next to the working tree's,
two controllers are built (one on each), and both are fed the same inputs tick by tick (alternating which goes
first); the result is the ratio of medians per stage, baseline over current, and the largest torque difference.
Ratios measured this way are robust to the machine's load, absolute figures are not.

``--ab-numpy`` is the same measurement with the NumPy reference path as the baseline: one controller (and
robot model) built with ``jit=False``, one with the compiled kernels (:mod:`momentum_wbc._jit`).

``--planner`` adds the step planner's horizons N_s = 1..5 (``bench_planner.py``'s measurement, fewer ticks).

Usage::

    python benchmarks/bench_tick.py [--robots bruce,talos,g1] [--ticks 2000] [--solver daqp]
        [--baseline REV] [--ab-numpy] [--planner] [--json FILE] [--markdown FILE]
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from momentum_wbc import load_robot
from momentum_wbc.bench import PAPER_TICK_S, STAGES, _gait_contacts, _synthetic_state, format_table, run_bench
from momentum_wbc.controller import BipedController

REPO = Path(__file__).resolve().parents[1]
KEYS = ("model", "planner", "observer", "wbc_total", "qp_solve", "total")


# ----------------------------------------------------------------------------------------------- A/B
def load_revision(rev: str, tmp: Path):
    """``(PinocchioRobot, WeightedWBC)`` classes of ``rev``'s model and WBC files (relative imports made absolute)."""
    mods = []
    for rel, pkg, name in (
        ("src/momentum_wbc/model/pinocchio_model.py", "model", "_ab_model"),
        ("src/momentum_wbc/wbc/weighted_wbc.py", "wbc", "_ab_wbc"),
    ):
        src = subprocess.run(
            ["git", "show", f"{rev}:{rel}"], cwd=REPO, check=True, capture_output=True, text=True
        ).stdout
        src = re.sub(r"^from \.\.(\w+)", r"from momentum_wbc.\1", src, flags=re.M)
        src = re.sub(r"^from \.(\w+)", rf"from momentum_wbc.{pkg}.\1", src, flags=re.M)
        src = re.sub(r"^from \. import", rf"from momentum_wbc.{pkg} import", src, flags=re.M)
        path = tmp / f"{name}.py"
        path.write_text(src)
        spec = importlib.util.spec_from_file_location(name, path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
        mods.append(mod)
    return mods[0].PinocchioRobot, mods[1].WeightedWBC


def closed_loop_inputs(robot_name: str, ticks: int):
    """Inputs ``(t, q, v, contacts, command)`` of a closed-loop BRUCE run (current code) to replay."""
    from momentum_wbc.sim.plant import MujocoPlant

    robot = load_robot(robot_name)
    ctl = BipedController(robot)
    plant = MujocoPlant(robot)
    plant.reset(robot.stand_configuration())
    out = []
    for _ in range(ticks):
        t = plant.time
        q, v = plant.state()
        walk = t >= 0.5
        cmd = (0.2 * min(1.0, max(0.0, t - 0.5)), 0.0, 0.0)
        c = plant.contacts()
        out.append((t, q, v, c, cmd, walk))
        if walk and not ctl.gait.walking:
            ctl.start_walking(t)
        tau, _, _, _ = ctl.step(t, q, v, c, cmd)
        plant.step(tau, 2)
    return out


def ab_compare(robot_name: str, rev: str, ticks: int, warmup: int = 100) -> dict:
    """Baseline-over-current ratio of the per-stage medians, both controllers on the same inputs.

    The baseline is the robot model and WBC of git revision ``rev`` (the rest of the controller is current).
    """
    with tempfile.TemporaryDirectory() as tmp:
        OldRobot, OldWBC = load_revision(rev, Path(tmp))
        new_robot = load_robot(robot_name)
        old_robot = OldRobot(new_robot.config)
        ctl_new = BipedController(new_robot)
        ctl_old = BipedController(old_robot)
        ctl_old.wbc = OldWBC(old_robot, ctl_old.config.wbc)
        return _ab_loop(robot_name, rev, ctl_old, ctl_new, ticks, warmup)


def ab_numpy(robot_name: str, ticks: int, warmup: int = 100) -> dict:
    """The compiled tick against the NumPy reference path (``jit=False`` everywhere), same process and inputs."""
    ctl_new = BipedController(load_robot(robot_name, jit=True), jit=True)
    ctl_old = BipedController(load_robot(robot_name, jit=False), jit=False)
    return _ab_loop(robot_name, "numpy (jit=False)", ctl_old, ctl_new, ticks, warmup)


def _ab_loop(robot_name: str, label: str, ctl_old, ctl_new, ticks: int, warmup: int) -> dict:
    """Feed both controllers the same inputs tick by tick (alternating which goes first); stage medians."""
    new_robot = ctl_new.robot
    rec = {w: {k: [] for k in KEYS} for w in ("old", "new")}
    max_dtau = 0.0
    inputs = closed_loop_inputs(robot_name, warmup + ticks) if new_robot.config.mjcf_path else None
    rng = np.random.default_rng(0)
    q0 = new_robot.stand_configuration()
    for k in range(warmup + ticks):
        if inputs is not None:
            t, q, v, c, cmd, walk = inputs[k]
        else:
            t = 0.002 * k
            walk = k >= warmup + ticks // 5
            q, v = _synthetic_state(new_robot, q0, rng, 0.01)
            c = _gait_contacts(ctl_new, new_robot, t)
            cmd = (0.2, 0.0, 0.0) if walk else (0.0, 0.0, 0.0)
        taus = {}
        order = (("old", ctl_old), ("new", ctl_new)) if k % 2 else (("new", ctl_new), ("old", ctl_old))
        for who, ctl in order:
            if walk and not ctl.gait.walking:
                ctl.start_walking(t)
            tau, _, _, info = ctl.step(t, q, v, c, cmd)
            taus[who] = tau
            if k >= warmup:
                for key in KEYS:
                    rec[who][key].append(info["timing"][key])
        max_dtau = max(max_dtau, float(np.abs(taus["old"] - taus["new"]).max()))
    med = {}
    for who in ("old", "new"):
        r = {k: np.asarray(v) for k, v in rec[who].items()}
        r["wbc_build"] = r["wbc_total"] - r["qp_solve"]
        r["other"] = r["total"] - r["model"] - r["planner"] - r["observer"] - r["wbc_total"]
        med[who] = {k: float(np.median(v)) for k, v in r.items()}
    stages = (*STAGES[:-1], "other", "total", "wbc_total")
    return {
        "robot": robot_name,
        "baseline": label,
        "ticks": ticks,
        "median_baseline_s": {k: med["old"][k] for k in stages},
        "median_current_s": {k: med["new"][k] for k in stages},
        "speedup": {k: med["old"][k] / med["new"][k] if med["new"][k] > 0 else None for k in stages},
        "max_abs_tau_diff_Nm": max_dtau,
    }


def ab_table(res: dict) -> str:
    lines = [
        f"{res['robot']}: baseline {res['baseline']} vs working tree, same inputs, {res['ticks']} ticks "
        f"(max |tau difference| {res['max_abs_tau_diff_Nm']:.1e} N m)",
        f"{'stage':<10} {'baseline [us]':>14} {'current [us]':>13} {'speed-up':>9}",
    ]
    for k, sp in res["speedup"].items():
        lines.append(
            f"{k:<10} {1e6 * res['median_baseline_s'][k]:>14.1f} {1e6 * res['median_current_s'][k]:>13.1f} "
            f"{'-' if sp is None else f'x{sp:.2f}':>9}"
        )
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------------- planner
def planner_horizons(ticks: int, solver: str) -> list[dict]:
    """``bench_planner.py``'s horizon sweep (N_s = 1..5) with its closed-form KKT baseline."""
    sys.path.insert(0, str(Path(__file__).parent))
    import bench_planner

    from momentum_wbc.planner import DCMStepPlanner, PlannerConfig

    rows = []
    for horizon in range(1, 6):
        cfg = PlannerConfig(horizon=horizon, solver=solver)
        planner = DCMStepPlanner(cfg)
        seq = bench_planner.states(cfg, ticks)
        bench_planner.timed(planner.plan, seq[:200])
        plan_t = bench_planner.timed(planner.plan, seq)
        base_t = bench_planner.timed(bench_planner.kkt_baseline(planner), seq)
        rows.append(
            {
                "horizon": horizon,
                "n_var": planner.n_var,
                "median_s": float(np.median(plan_t)),
                "p99_s": float(np.percentile(plan_t, 99)),
                "baseline_median_s": float(np.median(base_t)),
                "ratio_to_baseline": float(np.median(plan_t) / np.median(base_t)),
                "budget_fraction_median": float(np.median(plan_t) / PAPER_TICK_S),
                "failures": planner.qp.n_failures,
            }
        )
    return rows


# ----------------------------------------------------------------------------------------------- report
def markdown(results: list[dict]) -> str:
    """One Markdown table: robots as column groups, median and p99 per stage and as % of 2 ms."""
    head = "| stage | " + " | ".join(f"{r['robot']} median [µs] | p99 [µs] | median / 2 ms" for r in results) + " |"
    sep = "|---|" + "---:|---:|---:|" * len(results)
    lines = [head, sep]
    for stage in (*STAGES[:-1], "other", "total"):
        cells = []
        for r in results:
            s = r["other"] if stage == "other" else r["stages"][stage]
            frac = 100 * s["median_s"] / PAPER_TICK_S
            cells.append(f"{1e6 * s['median_s']:.1f} | {1e6 * s['p99_s']:.1f} | {frac:.1f} %")
        name = "(other: gait, swing trajectory, references, PD, limits)" if stage == "other" else stage
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="bruce,talos,g1")
    parser.add_argument("--ticks", type=int, default=2000)
    parser.add_argument("--solver", default="daqp")
    parser.add_argument("--baseline", default=None, metavar="REV", help="A/B against this git revision")
    parser.add_argument("--ab-ticks", type=int, default=1500)
    parser.add_argument(
        "--ab-numpy", action="store_true", help="A/B of the compiled tick against the NumPy path (jit=False)"
    )
    parser.add_argument("--planner", action="store_true", help="also time the planner horizons N_s = 1..5")
    parser.add_argument("--json", default=None)
    parser.add_argument("--markdown", default=None)
    args = parser.parse_args()
    out: dict = {"ticks": args.ticks, "solver": args.solver, "results": []}
    t0 = time.time()
    for name in args.robots.split(","):
        res = run_bench(name, args.solver, args.ticks)
        out["results"].append(res)
        print(format_table(res), flush=True)
        print()
    ab_runs = []
    if args.baseline:
        ab_runs.append(("ab", lambda name: ab_compare(name, args.baseline, args.ab_ticks)))
    if args.ab_numpy:
        ab_runs.append(("ab_numpy", lambda name: ab_numpy(name, args.ab_ticks)))
    for key, run in ab_runs:
        out[key] = []
        for name in args.robots.split(","):
            res = run(name)
            out[key].append(res)
            print(ab_table(res), flush=True)
            print()
    if args.planner:
        out["planner"] = planner_horizons(2000, args.solver)
        print("planner horizon  n_var  median [us]  p99 [us]  KKT baseline [us]  ratio  median/2ms")
        for r in out["planner"]:
            print(
                f"{r['horizon']:>15} {r['n_var']:>6} {1e6 * r['median_s']:>12.1f} {1e6 * r['p99_s']:>9.1f} "
                f"{1e6 * r['baseline_median_s']:>18.1f} {r['ratio_to_baseline']:>6.2f} "
                f"{100 * r['budget_fraction_median']:>9.1f}%"
            )
    out["wall_s"] = time.time() - t0
    table = markdown(out["results"])
    print("\n" + table)
    if args.markdown:
        Path(args.markdown).write_text(table + "\n")
    if args.json:
        from momentum_wbc.sim.io import write_json

        write_json(out, args.json)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
