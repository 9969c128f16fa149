"""Solve time of the DCM step planner (eq 23) for horizons N_s = 1..5, against a trivial baseline.

The planner is called as in a 500 Hz loop: one planner object, the elapsed time t0 advancing by 2 ms and the
DCM following the nominal gait plus noise (so the warm start sees realistic tick-to-tick changes), the stance
foot switching every nominal step. The baseline, timed in the same process on the same states, is the
equality-constrained least-squares version of the same problem solved in closed form with
``numpy.linalg.solve`` on its KKT system (no inequalities, no timing bounds): it normalises the figures for
the speed of the machine.

``--qp-overhead`` adds the measurement behind docs/qp.md: a WBC-sized dense QP (28 variables, 6 equalities,
30 inequalities, box bounds) with a perturbed cost at every call, solved through ``qpsolvers.solve_problem``,
through ``daqp.solve`` directly, and through :class:`momentum_wbc.qp.QPSolver` (DAQP workspace fast path) with
and without its input/feasibility checks.

Usage::

    python benchmarks/bench_planner.py [--ticks 5000] [--solver daqp] [--json out.json] [--qp-overhead]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from momentum_wbc.planner import DCMStepPlanner, PlannerConfig, nominal_step


def states(cfg: PlannerConfig, ticks: int, seed: int = 0):
    """A walking-like sequence of (xi, stance_pos, yaw, side, t0, command)."""
    rng = np.random.default_rng(seed)
    command = (0.2, 0.0, 0.0)
    nom = nominal_step(cfg, command)
    out = []
    p0, side, t0 = np.array([0.0, -0.07]), "right", 0.0
    for _ in range(ticks):
        b = np.array(nom.offset(side))
        xi = p0 + b * math.exp(cfg.omega * t0) + rng.normal(0.0, 0.005, 2)
        out.append((xi, p0.copy(), 0.0, side, t0, command))
        t0 += 0.002
        if t0 >= nom.duration:
            p0 = p0 + np.array(nom.step("left" if side == "right" else "right"))
            side, t0 = ("left" if side == "right" else "right"), 0.0
    return out


def kkt_baseline(planner: DCMStepPlanner):
    """Closed-form equality-constrained LS with the planner's own matrices (a trivial planner)."""
    qp = planner.qp
    n, m = qp.n, qp.n_eq
    kkt = np.zeros((n + m, n + m))
    rhs = np.zeros(n + m)

    def solve(xi, p0, yaw, side, t0, command):
        dx, dy = xi[0] - p0[0], xi[1] - p0[1]
        decay = math.exp(-planner.omega * t0)
        qp.A[0, -1] = -dx * decay
        qp.A[1, -1] = -dy * decay
        kkt[:n, :n] = qp.P
        kkt[:n, n:] = qp.A.T
        kkt[n:, :n] = qp.A
        rhs[:n] = -qp.q
        rhs[n:] = qp.b
        return np.linalg.solve(kkt, rhs)

    return solve


def timed(fn, seq):
    ts = np.empty(len(seq))
    for i, args in enumerate(seq):
        t = time.perf_counter()
        fn(*args)
        ts[i] = time.perf_counter() - t
    return ts


def qp_overhead(calls: int = 3000) -> dict[str, float]:
    """Median wall time per call [s] of the same changing 28-variable QP through four paths."""
    import daqp
    import qpsolvers

    from momentum_wbc.qp import QPSolver

    rng = np.random.default_rng(0)
    n, n_eq, n_in = 28, 6, 30
    M = rng.standard_normal((n, n))
    P = M @ M.T + np.eye(n)
    q0 = rng.standard_normal(n)
    A = rng.standard_normal((n_eq, n))
    x0 = rng.standard_normal(n)
    b = A @ x0
    G = rng.standard_normal((n_in, n))
    h = G @ x0 + rng.uniform(0.0, 1.0, n_in)
    lb, ub = np.full(n, -2.0), np.full(n, 2.0)
    qs = [q0 + 1e-2 * rng.standard_normal(n) for _ in range(calls)]
    out: dict[str, float] = {}

    def run(name, fn):
        ts = np.empty(calls)
        for i, q in enumerate(qs):
            t = time.perf_counter()
            fn(q)
            ts[i] = time.perf_counter() - t
        out[name] = float(np.median(ts))

    run(
        "qpsolvers.solve_problem(daqp)",
        lambda q: qpsolvers.solve_problem(qpsolvers.Problem(P, q, G, h, A, b, lb, ub), solver="daqp"),
    )
    c_mat = np.vstack([G, A])
    bu = np.concatenate([ub, h, b])
    bl = np.concatenate([lb, np.full(n_in, -np.inf), b])
    sense = np.zeros(n + n_in + n_eq, dtype=np.intc)
    sense[n + n_in :] = 5
    run("daqp.solve (native, cold)", lambda q: daqp.solve(P, q, c_mat, bu, bl, sense))
    native_times = []
    run(
        "daqp.solve backend time (info)",
        lambda q: native_times.append(
            sum(daqp.solve(P, q, c_mat, bu, bl, sense)[3][k] for k in ("setup_time", "solve_time"))
        ),
    )
    out["daqp.solve backend time (info)"] = float(np.median(native_times))
    for label, kwargs in (
        ("QPSolver daqp (checks on)", {}),
        ("QPSolver daqp (checks off)", {"check_finite": False, "feasibility_tol": None}),
    ):
        qp = QPSolver(n, n_eq, n_in, bounds=True, **kwargs)
        qp.P[:], qp.A[:], qp.b[:], qp.G[:], qp.h[:], qp.lb[:], qp.ub[:] = P, A, b, G, h, lb, ub
        backend = []

        def front(q, _qp=qp, _backend=backend):
            _qp.q[:] = q
            _backend.append(_qp.solve().solve_time_s)

        run(label, front)
        out[label + " backend time"] = float(np.median(backend))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=5000)
    parser.add_argument("--solver", default="daqp")
    parser.add_argument("--json", default=None, help="write the results to this file")
    parser.add_argument("--qp-overhead", action="store_true", help="also time the QP front against qpsolvers")
    args = parser.parse_args()
    rows = []
    print(f"solver={args.solver} ticks={args.ticks}")
    print(f"{'N_s':>3} {'n_var':>5} {'median_us':>10} {'p99_us':>8} {'qp_median_us':>12} {'base_us':>8} {'ratio':>6}")
    for horizon in range(1, 6):
        cfg = PlannerConfig(horizon=horizon, solver=args.solver)
        planner = DCMStepPlanner(cfg)
        seq = states(cfg, args.ticks)
        timed(planner.plan, seq[:200])  # warm-up
        qp_times = []

        def plan_and_record(*a, _planner=planner, _qp=qp_times):
            _qp.append(_planner.plan(*a).solve_time_s)

        plan_t = timed(plan_and_record, seq)
        base = kkt_baseline(planner)
        base_t = timed(base, seq)
        row = {
            "horizon": horizon,
            "n_var": planner.n_var,
            "median_s": float(np.median(plan_t)),
            "p99_s": float(np.percentile(plan_t, 99)),
            "qp_backend_median_s": float(np.median(qp_times)),
            "baseline_median_s": float(np.median(base_t)),
            "failures": planner.qp.n_failures,
        }
        row["ratio_to_baseline"] = row["median_s"] / row["baseline_median_s"]
        rows.append(row)
        print(
            f"{horizon:>3} {planner.n_var:>5} {row['median_s'] * 1e6:>10.1f} {row['p99_s'] * 1e6:>8.1f} "
            f"{row['qp_backend_median_s'] * 1e6:>12.1f} {row['baseline_median_s'] * 1e6:>8.1f} "
            f"{row['ratio_to_baseline']:>6.2f}"
        )
    result = {"solver": args.solver, "ticks": args.ticks, "rows": rows}
    if args.qp_overhead:
        overhead = qp_overhead()
        result["qp_overhead_median_s"] = overhead
        print("\nQP front, 28 variables / 6 eq / 30 ineq / bounds, median per call:")
        for name, val in overhead.items():
            print(f"  {name:<45} {val * 1e6:8.1f} us")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)


if __name__ == "__main__":
    main()
