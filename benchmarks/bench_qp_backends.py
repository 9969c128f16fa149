"""QP backends on the controller's real problems: record the WBC's and the planner's QPs, replay them per backend.

1. **Record.** A short ``swing-push`` run of BRUCE (MuJoCo plant, mode ``proposed``; the 5 N swing-foot push
   starts at 3 s) with a recording wrapper around the controller's two :class:`momentum_wbc.qp.QPSolver`
   objects, ``controller.wbc.qp`` and ``controller.planner.qp``: every ``solve()`` first copies the problem
   (``P, q, G, h, A, b, lb, ub``) and then delegates. ``qp.py`` is not changed: the wrapper is an instance
   attribute set after the controller is built (the scenario runner's ``BipedController`` is swapped for a
   subclass that attaches it). The problems go to an ``.npz`` (one stacked array per field and QP).
2. **Replay.** For every installed qpsolvers backend, the last ``--problems`` consecutive problems of each QP
   (a window that contains the push) are solved in order through the project's QP front ``QPSolver`` (what
   the controller uses when ``WBCConfig.solver`` / ``PlannerConfig.solver`` names the backend): once warm
   started (DAQP: previous active set; others: previous solution as ``initvals``) and once cold. Per backend and
   start: success rate (found and constraint violation <= 1e-6), median and p99 wall time per call, median
   backend time, and the largest ``|x - x_ref|`` against a reference solution (DAQP cold, an exact active-set
   solve, cross-checked against quadprog when installed).
3. **Forms.** For the WBC QP, two forms of the same problem: ``full`` (``zeta = [nu_dot, f]``, the 6 CoM rows
   of the dynamics as equalities, as the WBC builds it) and ``condensed`` (``nu_dot`` eliminated in closed form
   through the equalities, a QP in the forces only, then ``nu_dot`` recovered), and for the backends that take
   both, the dense and the sparse (CSC) matrix format through ``qpsolvers.solve_problem``.

Usage::

    python benchmarks/bench_qp_backends.py [--duration 4.0] [--problems 750] [--out-dir runs/bench-qp]
        [--robot bruce|talos|g1] [--solvers daqp,osqp,...] [--npz FILE (replay a recording)] [--json FILE]

``--robot talos`` or ``g1`` records on :mod:`momentum_wbc.bench`'s synthetic drive instead (no MJCF): their
WBC QP has 8 contact points, 42 variables.

Prints the tables and writes ``qp_problems.npz`` and ``qp_backends.json`` in ``--out-dir``.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import time
import warnings
from pathlib import Path

import numpy as np
import qpsolvers
from scipy import sparse

from momentum_wbc.bench import machine_info
from momentum_wbc.qp import DEFAULT_SOLVER_OPTIONS, QPSolver
from momentum_wbc.wbc import _kernels as _wk

FIELDS = ("P", "q", "G", "h", "A", "b", "lb", "ub")
#: Tolerances for the interior-point backends, as tight as the front's for OSQP and ProxQP
#: (``momentum_wbc.qp.DEFAULT_SOLVER_OPTIONS``): their defaults (about 1e-8 on the duality gap, relative to a
#: cost of order 1e3) leave several 1e-3 on the accelerations.
BENCH_OPTIONS = {
    "piqp": {"eps_abs": 1e-10, "eps_rel": 1e-10},
    "clarabel": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10},
}
LOGGER = logging.getLogger("bench_qp_backends")


# ----------------------------------------------------------------------------------------------- recording
class QPRecorder:
    """Copies every problem a :class:`QPSolver` is asked to solve, without changing the solver."""

    def __init__(self):
        self.problems: dict[str, dict[str, list]] = {}
        self.meta: dict[str, dict] = {}

    def attach(self, qp: QPSolver, name: str) -> None:
        """Wrap ``qp.solve`` (instance attribute) so that each call records the data, then solves."""
        rec = self.problems.setdefault(name, {f: [] for f in (*FIELDS, "x", "found", "time_s")})
        self.meta[name] = {"n": qp.n, "n_eq": qp.n_eq, "n_in": qp.n_in, "bounds": qp.has_bounds}
        inner = qp.solve

        def solve():
            for f in FIELDS:
                rec[f].append(getattr(qp, f).copy())
            result = inner()
            rec["x"].append(np.full(qp.n, np.nan) if result.x is None else result.x.copy())
            rec["found"].append(bool(result.found))
            rec["time_s"].append(result.solve_time_s)
            return result

        qp.solve = solve

    def save(self, path: Path, extra: dict) -> None:
        """Save as ``<qp>/<field>`` arrays plus a JSON ``meta`` string."""
        arrays = {f"{name}/{f}": np.asarray(v) for name, rec in self.problems.items() for f, v in rec.items()}
        arrays["meta"] = np.array(json.dumps({"qps": self.meta, **extra}))
        np.savez_compressed(path, **arrays)


def record(duration: float, path: Path) -> None:
    """Run BRUCE's swing-push scenario with the recorder attached to the WBC and planner QPs."""
    from momentum_wbc.controller import BipedController
    from momentum_wbc.sim import scenarios

    recorder = QPRecorder()

    class RecordingController(BipedController):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.wbc.config.qp_form = "full"  # record eq 39 as written (the condensed form is replayed from it)
            recorder.attach(self.wbc.qp, "wbc")
            recorder.attach(self.planner.qp, "planner")
            recorder.meta["wbc"]["nv"] = self.wbc.nv

    original = scenarios.BipedController
    scenarios.BipedController = RecordingController
    try:
        cfg = scenarios.scenario_defaults("swing-push", controller="proposed", duration=duration)
        t0 = time.perf_counter()
        result = scenarios.run_scenario(cfg)
        wall = time.perf_counter() - t0
    finally:
        scenarios.BipedController = original
    s = result.summary
    print(
        f"recorded swing-push ({duration} s): fell={s['fell']}, {s['ticks']} ticks, real-time factor "
        f"{s['realtime_factor']:.2f}, wbc {len(recorder.problems['wbc']['P'])} QPs, "
        f"planner {len(recorder.problems['planner']['P'])} QPs -> {path}"
    )
    recorder.save(path, {"scenario": "swing-push", "duration_s": duration, "summary": s, "wall_s": wall})


def record_synthetic(robot_name: str, ticks: int, path: Path) -> None:
    """Record a robot without an MJCF (Talos, G1) on ``momentum_wbc.bench``'s synthetic drive."""
    from momentum_wbc import load_robot
    from momentum_wbc.bench import _gait_contacts, _synthetic_state
    from momentum_wbc.controller import BipedController

    robot = load_robot(robot_name)
    ctl = BipedController(robot)
    ctl.wbc.config.qp_form = "full"  # record eq 39 as written (the condensed form is replayed from it)
    recorder = QPRecorder()
    recorder.attach(ctl.wbc.qp, "wbc")
    recorder.attach(ctl.planner.qp, "planner")
    recorder.meta["wbc"]["nv"] = ctl.wbc.nv
    rng = np.random.default_rng(0)
    q0 = robot.stand_configuration()
    for k in range(ticks):
        t = 0.002 * k
        if k >= ticks // 5 and not ctl.gait.walking:
            ctl.start_walking(t)
        q, v = _synthetic_state(robot, q0, rng, 0.01)
        ctl.step(t, q, v, _gait_contacts(ctl, robot, t), (0.2, 0.0, 0.0) if ctl.gait.walking else (0.0, 0.0, 0.0))
    print(f"recorded {robot_name} synthetic drive: {ticks} ticks -> {path}")
    recorder.save(path, {"scenario": f"{robot_name} synthetic", "duration_s": 0.002 * ticks})


def load(path: Path) -> tuple[dict[str, dict[str, np.ndarray]], dict]:
    """Read a recording: ``({qp: {field: stacked array}}, meta)``."""
    data = np.load(path)
    meta = json.loads(str(data["meta"]))
    out: dict[str, dict[str, np.ndarray]] = {}
    for key in data.files:
        if key == "meta":
            continue
        name, field = key.split("/")
        out.setdefault(name, {})[field] = data[key]
    return out, meta


# ----------------------------------------------------------------------------------------------- replay
def _fill(qp: QPSolver, rec: dict[str, np.ndarray], i: int) -> None:
    for f in FIELDS:
        getattr(qp, f)[...] = rec[f][i]


def replay_front(rec: dict[str, np.ndarray], meta: dict, idx: np.ndarray, solver: str, warm: bool):
    """Solve the problems ``idx`` in order through ``QPSolver``; wall times, backend times, solutions."""
    qp = QPSolver(
        meta["n"], meta["n_eq"], meta["n_in"], bounds=meta["bounds"], solver=solver, warm_start=warm,
        solver_options=BENCH_OPTIONS.get(solver),
    )  # fmt: skip
    n = len(idx)
    wall, backend = np.empty(n), np.empty(n)
    xs = np.full((n, meta["n"]), np.nan)
    found = np.zeros(n, dtype=bool)
    for j, i in enumerate(idx):
        _fill(qp, rec, i)
        t0 = time.perf_counter()
        res = qp.solve()
        wall[j] = time.perf_counter() - t0
        backend[j] = res.solve_time_s
        found[j] = res.found
        if res.found:
            xs[j] = res.x
    return wall, backend, xs, found


def _problem(rec, i, fmt: str) -> qpsolvers.Problem:
    P, G, A = rec["P"][i], rec["G"][i], rec["A"][i]
    if fmt == "sparse":
        P, G, A = sparse.csc_matrix(P), sparse.csc_matrix(G), sparse.csc_matrix(A)
    return qpsolvers.Problem(
        P,
        rec["q"][i],
        G if G.shape[0] else None,
        rec["h"][i] if G.shape[0] else None,
        A if A.shape[0] else None,
        rec["b"][i] if A.shape[0] else None,
        rec["lb"][i] if rec["lb"].shape[1] else None,
        rec["ub"][i] if rec["ub"].shape[1] else None,
    )


def replay_format(rec, idx, solver: str, fmt: str):
    """``qpsolvers.solve_problem`` with the dense or the sparse format, warm started with the previous x."""
    n = len(idx)
    wall = np.empty(n)
    xs = np.full((n, rec["P"].shape[1]), np.nan)
    x_prev = None
    opts = {**DEFAULT_SOLVER_OPTIONS.get(solver, {}), **BENCH_OPTIONS.get(solver, {})}
    for j, i in enumerate(idx):
        prob = _problem(rec, i, fmt)
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                sol = qpsolvers.solve_problem(prob, solver=solver, initvals=x_prev, **opts)
            except Exception:  # noqa: BLE001 (a backend error is a failed solve here)
                sol = None
        wall[j] = time.perf_counter() - t0
        if sol is not None and sol.found and sol.x is not None:
            xs[j] = sol.x
            x_prev = sol.x
    return wall, xs


# ----------------------------------------------------------------------------------------------- condensing
class Condenser:
    """The WBC QP with ``nu_dot`` eliminated, through the library's own kernels (``WBCConfig.qp_form="condensed"``).

    :func:`momentum_wbc.wbc._kernels.condense` turns eq 39 into a QP in the forces alone (an exact elimination:
    the cost is block diagonal and the accelerations appear only in the six dynamics rows); the backend solves
    that, :func:`~momentum_wbc.wbc._kernels.expand` recovers ``[nu_dot, f]``.
    """

    def __init__(self, meta: dict, solver: str, warm: bool = True):
        self.nv = nv = meta["nv"]
        self.nf = nf = meta["n"] - self.nv
        opts = BENCH_OPTIONS.get(solver)
        self.qp = QPSolver(self.nf, 0, meta["n_in"], bounds=True, solver=solver, warm_start=warm, solver_options=opts)
        self.work = (np.zeros((nv, nv)), np.zeros((nv, 6)), np.zeros(nv), np.zeros((6, 6)), np.zeros(6),
                     np.zeros((6, nf)))  # fmt: skip

    def solve(self, rec, i) -> tuple[np.ndarray | None, float]:
        """Condense problem ``i``, solve it, recover ``[a, f]``; returns ``(x, backend time)``."""
        nv = self.nv
        qp = self.qp
        Lx, Y, x0, Ls, z, Z = self.work
        if not _wk.condense(rec["P"][i], rec["q"][i], rec["A"][i], rec["b"][i], nv, qp.P, qp.q, Lx, Y, x0, Ls, z, Z):
            return None, 0.0
        qp.G[...] = rec["G"][i][:, nv:]
        qp.h[...] = rec["h"][i]
        qp.lb[...] = rec["lb"][i][nv:]
        qp.ub[...] = rec["ub"][i][nv:]
        res = qp.solve()
        if not res.found:
            return None, res.solve_time_s
        x = np.empty(nv + self.nf)
        _wk.expand(res.x, Y, x0, z, Z, x)
        return x, res.solve_time_s


def replay_condensed(rec, meta, idx, solver: str, warm: bool):
    """The condensed form of the WBC problems through ``QPSolver``: wall time includes condensing and recovery."""
    cond = Condenser(meta, solver, warm)
    n = len(idx)
    wall, backend = np.empty(n), np.empty(n)
    xs = np.full((n, meta["n"]), np.nan)
    for j, i in enumerate(idx):
        t0 = time.perf_counter()
        x, bt = cond.solve(rec, i)
        wall[j] = time.perf_counter() - t0
        backend[j] = bt
        if x is not None:
            xs[j] = x
    return wall, backend, xs


# ----------------------------------------------------------------------------------------------- report
def _violation(rec, i, x) -> float:
    if not np.all(np.isfinite(x)):
        return math.inf
    v = 0.0
    if rec["G"].shape[1]:
        v = max(v, float(np.max(rec["G"][i] @ x - rec["h"][i], initial=0.0)))
    if rec["A"].shape[1]:
        v = max(v, float(np.max(np.abs(rec["A"][i] @ x - rec["b"][i]), initial=0.0)))
    if rec["lb"].shape[1]:
        v = max(v, float(np.max(rec["lb"][i] - x, initial=0.0)), float(np.max(x - rec["ub"][i], initial=0.0)))
    return v


def summarize(wall, backend, xs, x_ref, rec, idx, tol: float = 1e-6, nv: int | None = None) -> dict:
    """Success rate, timings [s] and agreement with the reference (all of x, and x[nv:] if ``nv``)."""
    ok = np.array([np.all(np.isfinite(x)) and _violation(rec, i, x) <= tol for x, i in zip(xs, idx, strict=True)])
    err = np.abs(xs - x_ref).max(axis=1)
    err_f = np.abs(xs[:, nv:] - x_ref[:, nv:]).max(axis=1) if nv is not None else None
    row = {
        "success_rate": float(ok.mean()),
        "median_s": float(np.median(wall)),
        "p99_s": float(np.percentile(wall, 99)),
        "max_abs_err": float(np.nanmax(err[ok])) if ok.any() else None,
        "median_abs_err": float(np.nanmedian(err[ok])) if ok.any() else None,
    }
    if err_f is not None:
        row["max_abs_err_forces"] = float(np.nanmax(err_f[ok])) if ok.any() else None
    if backend is not None:
        row["backend_median_s"] = float(np.median(backend))
    return row


def _fmt_err(v) -> str:
    return "-" if v is None else f"{v:.1e}"


def print_table(title: str, rows: list[dict]) -> None:
    print(f"\n{title}")
    head = (
        f"{'backend':<10} {'form':<10} {'start':<5} {'success':>8} {'median [us]':>12} {'p99 [us]':>10} "
        f"{'backend [us]':>12} {'max|x-xref|':>12} {'forces':>9}"
    )
    print(head)
    for r in rows:
        bt = r.get("backend_median_s")
        print(
            f"{r['solver']:<10} {r['form']:<10} {r['start']:<5} {100 * r['success_rate']:>7.1f}% "
            f"{1e6 * r['median_s']:>12.1f} {1e6 * r['p99_s']:>10.1f} "
            f"{'-' if bt is None else f'{1e6 * bt:.1f}':>12} {_fmt_err(r['max_abs_err']):>12} "
            f"{_fmt_err(r.get('max_abs_err_forces')):>9}"
        )


def pick_default(rows: list[dict], min_success: float = 1.0, max_err: float = 1e-6) -> str | None:
    """The backend with the lowest median wall time (warm, the project's front) among those that solved every
    problem and agree with the reference to ``max_err``."""
    good = [
        r
        for r in rows
        if r["start"] == "warm"
        and r["form"] in ("front", "full")
        and r["success_rate"] >= min_success
        and r["max_abs_err"] is not None
        and r["max_abs_err"] <= max_err
    ]
    return min(good, key=lambda r: r["median_s"])["solver"] if good else None


def run_replay(problems, meta, n_problems: int, solvers: list[str]) -> dict:
    """Replay every QP with every backend; returns the JSON-ready result."""
    out = {"solvers": solvers, "qps": {}}
    for name in ("wbc", "planner"):
        rec, qmeta = problems[name], meta["qps"][name]
        nv = qmeta.get("nv")
        total = rec["P"].shape[0]
        idx = np.arange(max(0, total - n_problems), total)
        # reference: DAQP cold (exact active set); cross-check with quadprog
        _, _, x_ref, found_ref = replay_front(rec, qmeta, idx, "daqp", warm=False)
        ref_note = "daqp cold"
        if "quadprog" in solvers:
            _, _, x_qp, f_qp = replay_front(rec, qmeta, idx, "quadprog", warm=False)
            both = found_ref & f_qp
            ref_note += f"; quadprog agrees to {np.abs(x_ref[both] - x_qp[both]).max():.1e}"
        rows = []
        for solver in solvers:
            for warm in (True, False):
                wall, backend, xs, _ = replay_front(rec, qmeta, idx, solver, warm)
                row = summarize(wall, backend, xs, x_ref, rec, idx, nv=nv)
                row.update(solver=solver, form="front", start="warm" if warm else "cold")
                rows.append(row)
                print(f"  {name:8s} {solver:9s} front {row['start']}: {1e6 * row['median_s']:.1f} us", flush=True)
            formats = [f for f in ("dense", "sparse") if solver in getattr(qpsolvers, f"{f}_solvers")]
            if len(formats) == 2:
                for fmt in formats:
                    wall, xs = replay_format(rec, idx, solver, fmt)
                    row = summarize(wall, None, xs, x_ref, rec, idx, nv=nv)
                    row.update(solver=solver, form=fmt, start="warm")
                    rows.append(row)
            if name == "wbc":
                for warm in (True, False):
                    wall, backend, xs = replay_condensed(rec, qmeta, idx, solver, warm)
                    row = summarize(wall, backend, xs, x_ref, rec, idx, nv=nv)
                    row.update(solver=solver, form="condensed", start="warm" if warm else "cold")
                    rows.append(row)
        out["qps"][name] = {
            "size": qmeta,
            "problems": int(len(idx)),
            "window": [int(idx[0]), int(idx[-1])],
            "reference": ref_note,
            "rows": rows,
            "pick": pick_default(rows),
        }
        print_table(
            f"{name} QP (n={qmeta['n']}, n_eq={qmeta['n_eq']}, n_in={qmeta['n_in']}, bounds={qmeta['bounds']}), "
            f"{len(idx)} consecutive problems of the {meta.get('scenario')} run; reference: {ref_note}",
            rows,
        )
        print(f"fastest warm backend that solves all and agrees to 1e-6: {out['qps'][name]['pick']}")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=4.0, help="swing-push run length [s] (push at 3 s)")
    parser.add_argument(
        "--robot", default="bruce", help="bruce: the swing-push scenario; talos or g1: the synthetic drive"
    )
    parser.add_argument("--problems", type=int, default=750, help="consecutive problems replayed per QP")
    parser.add_argument("--out-dir", default="runs/bench-qp")
    parser.add_argument("--npz", default=None, help="replay this recording instead of recording a new one")
    parser.add_argument("--solvers", default=None, help="comma-separated backends (default: all installed)")
    parser.add_argument("--json", default=None, help="result JSON (default: OUT_DIR/qp_backends.json)")
    args = parser.parse_args()
    out_dir = Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    npz = Path(args.npz) if args.npz else out_dir / "qp_problems.npz"
    if not args.npz:
        if args.robot == "bruce":
            record(args.duration, npz)
        else:
            record_synthetic(args.robot, int(round(args.duration / 0.002)), npz)
    problems, meta = load(npz)
    solvers = args.solvers.split(",") if args.solvers else sorted(qpsolvers.available_solvers)
    result = run_replay(problems, meta, args.problems, solvers)
    result["recording"] = {k: meta[k] for k in ("scenario", "duration_s") if k in meta}
    result["machine"] = machine_info()
    path = Path(args.json) if args.json else out_dir / "qp_backends.json"
    path.write_text(json.dumps(result, indent=2))
    print(f"\nwrote {path} and {npz}")


if __name__ == "__main__":
    main()
