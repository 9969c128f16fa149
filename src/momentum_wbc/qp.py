r"""One QP front over qpsolvers for problems of fixed structure, solved many times per second.

The problem solved is the qpsolvers standard form

.. math::

    \min_x \tfrac12 x^T P x + q^T x \quad \text{s.t.} \quad G x \le h,\quad A x = b,\quad
    lb \le x \le ub.

A :class:`QPSolver` is built once for a fixed structure (``n`` variables, ``n_eq`` equalities, ``n_in``
inequalities, box bounds or not). It owns preallocated arrays ``P, q, A, b, G, h, lb, ub`` that the caller
fills **in place** (``solver.q[:] = ...``; the attributes cannot be rebound) before each
:meth:`QPSolver.solve`.
Both the step planner (eq 23) and the whole-body controller (eqs 25-41) use it.

Backends: any name in ``qpsolvers.available_solvers``. ``"daqp"`` (the default) goes through DAQP's own
reusable workspace (``daqp.Model``) because the generic ``qpsolvers.solve_problem`` call costs tens of
microseconds of Python per call for a 28-variable problem (see ``docs/qp.md`` for the measurement). Every
other backend goes through ``qpsolvers.solve_problem`` with the previous solution as ``initvals``
(warm start).

The front never returns NaN. When the backend fails (no solution, non-finite output, an exception, or a
constraint violation above ``feasibility_tol``) or the data are not finite, the result has ``found=False``,
``used_fallback=True`` and ``x`` is the previous valid solution (or None if there is none); ``n_failures`` is
incremented and a warning is logged. With ``raise_on_failure=True`` a
:class:`~momentum_wbc.exceptions.QPFailure` is raised instead, carrying a copy of the problem.
"""

from __future__ import annotations

import logging
import math
import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import qpsolvers

from . import _qp_kernels as _qk
from ._jit import use_jit
from .exceptions import InputError, QPFailure, SolverNotFound

__all__ = ["QPResult", "QPSolver", "available_solvers"]

logger = logging.getLogger(__name__)

_DAQP_STATUS = {
    1: "optimal",
    2: "soft_optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration_limit",
    -5: "nonconvex",
    -6: "overdetermined_initial_active_set",
    -7: "time_limit",
}

#: Backend options applied unless the caller overrides them: tight tolerances so that every backend agrees
#: with the active-set solvers to about 1e-6 (OSQP's own defaults are 1e-3).
DEFAULT_SOLVER_OPTIONS: dict[str, dict[str, Any]] = {
    "osqp": {"eps_abs": 1e-9, "eps_rel": 1e-9, "polishing": True, "max_iter": 50_000},
    "proxqp": {"eps_abs": 1e-9, "eps_rel": 0.0},
}


def available_solvers() -> list[str]:
    """Return the sorted names of the installed qpsolvers backends."""
    return sorted(qpsolvers.available_solvers)


@dataclass(slots=True)
class QPResult:
    """Outcome of one :meth:`QPSolver.solve` call.

    Attributes:
        x: the solution (shape ``(n,)``), the previous valid solution when the solve failed, or None when it
            failed and there is no previous solution. Never contains NaN.
        found: True if this call produced a valid solution.
        status: backend status or failure reason (``"optimal"``, ``"infeasible"``, ``"non_finite_data"``,
            ``"constraint_violation"``, ``"exception: ..."``, ...).
        solver: backend name.
        solve_time_s: wall time of the backend call in [s] (zero if the backend was not called).
        iterations: backend iteration count when the backend reports it, else None.
        used_fallback: True when ``x`` is not this call's solution (it is the previous one or None).
        max_violation: largest constraint violation of this call's raw solution, NaN if not computed.
    """

    x: np.ndarray | None
    found: bool
    status: str
    solver: str
    solve_time_s: float
    iterations: int | None
    used_fallback: bool
    max_violation: float = float("nan")


class QPSolver:
    """A QP of fixed structure with preallocated data, solved repeatedly with warm start.

    Args:
        n: number of variables.
        n_eq: number of equality rows (``A x = b``).
        n_in: number of inequality rows (``G x <= h``).
        bounds: whether the problem has box bounds ``lb <= x <= ub`` (initialised to -inf / +inf).
        solver: qpsolvers backend name; ``"daqp"`` uses DAQP's reusable workspace directly.
        warm_start: pass the previous solution (or, for DAQP, the previous active set) to the backend.
        raise_on_failure: raise :class:`QPFailure` instead of returning a fallback result.
        feasibility_tol: largest accepted constraint violation of a returned solution, absolute, in the units
            of ``b``/``h``/``lb``/``ub``. ``None`` skips the check.
        check_finite: check that ``P, q, A, b, G`` are finite and ``h, lb, ub`` contain no NaN before calling
            the backend (about 2 µs). Non-finite data give ``found=False, status="non_finite_data"``.
        solver_options: keyword arguments for the backend, merged over :data:`DEFAULT_SOLVER_OPTIONS`.
        jit: run the finiteness and feasibility checks as compiled kernels (None: when Numba is available, see
            :mod:`momentum_wbc._jit`); False uses the NumPy methods, the reference.

    Raises:
        InputError: a negative size or a non-integer size.
        SolverNotFound: ``solver`` is not installed; the message lists ``qpsolvers.available_solvers``.

    Example:
        >>> qp = QPSolver(2, n_in=1)
        >>> qp.P[:] = np.eye(2); qp.q[:] = [-1.0, -1.0]; qp.G[:] = [[1.0, 1.0]]; qp.h[:] = [1.0]
        >>> qp.solve().x  # doctest: +SKIP
        array([0.5, 0.5])
    """

    def __init__(
        self,
        n: int,
        n_eq: int = 0,
        n_in: int = 0,
        bounds: bool = False,
        solver: str = "daqp",
        *,
        warm_start: bool = True,
        raise_on_failure: bool = False,
        feasibility_tol: float | None = 1e-6,
        check_finite: bool = True,
        solver_options: dict[str, Any] | None = None,
        jit: bool | None = None,
    ):
        for name, val, low in (("n", n, 1), ("n_eq", n_eq, 0), ("n_in", n_in, 0)):
            if isinstance(val, bool) or not isinstance(val, int | np.integer) or val < low:
                raise InputError(f"{name}={val!r} but must be an integer >= {low}")
        if solver not in qpsolvers.available_solvers:
            raise SolverNotFound(solver, list(qpsolvers.available_solvers))
        if feasibility_tol is not None and not (np.isfinite(feasibility_tol) and feasibility_tol > 0):
            raise InputError(f"feasibility_tol={feasibility_tol} but must be finite and > 0, or None")
        self.n, self.n_eq, self.n_in, self.has_bounds = int(n), int(n_eq), int(n_in), bool(bounds)
        self.solver = solver
        self.warm_start = bool(warm_start)
        self.raise_on_failure = bool(raise_on_failure)
        self.feasibility_tol = feasibility_tol
        self.check_finite = bool(check_finite)
        self.solver_options: dict[str, Any] = {
            **DEFAULT_SOLVER_OPTIONS.get(solver, {}),
            **(solver_options or {}),
        }
        self.n_solves = 0
        self.n_failures = 0
        self.last_result: QPResult | None = None
        self._jit = use_jit(jit)

        nb = self.n if self.has_bounds else 0
        m = self.n_in + self.n_eq
        self._nb = nb
        # One storage layout for every backend, the one DAQP reads:
        # C = [G; A] and blower <= [x_box; C x] <= bupper.
        # P, q and C share one buffer and bupper, blower another, so that the finiteness check is two dot
        # products (each numpy call costs about 1-2 µs, more than the arithmetic at these sizes).
        self._data = np.zeros(self.n * self.n + self.n + m * self.n)
        self._P = self._data[: self.n * self.n].reshape(self.n, self.n)
        self._q = self._data[self.n * self.n : self.n * self.n + self.n]
        self._C = self._data[self.n * self.n + self.n :].reshape(m, self.n)
        self._ones = np.ones_like(self._data)
        self._bnd = np.zeros(2 * (nb + m))
        self._bu = self._bnd[: nb + m]
        self._bl = self._bnd[nb + m :]
        self._bu[:nb] = np.inf
        self._bl[:nb] = -np.inf
        self._bl[nb : nb + self.n_in] = -np.inf
        self._sense = np.zeros(nb + m, dtype=np.intc)
        self._sense[nb + self.n_in :] = 5  # DAQP's "equality" flag
        self._G = self._C[: self.n_in]
        self._A = self._C[self.n_in :]
        self._ub = self._bu[:nb]
        self._h = self._bu[nb : nb + self.n_in]
        self._b = self._bu[nb + self.n_in :]
        self._lb = self._bl[:nb]
        self._bl_eq = self._bl[nb + self.n_in :]
        # Scratch for the feasibility check: r = [x_box; C x], compared with bupper and blower.
        self._r = np.zeros(nb + m)
        self._r_box = self._r[:nb]
        self._r_rows = self._r[nb:]
        self._t1 = np.zeros(nb + m)
        self._t2 = np.zeros(nb + m)
        self._x_prev: np.ndarray | None = None
        self._daqp_model: Any = None
        self._changed: int | None = None  # DAQP blocks changed, found by solve() for the next _solve_daqp
        self._last_data = np.full_like(self._data, np.nan)  # the data DAQP's workspace holds (compiled path)
        self._last_bnd = np.full_like(self._bnd, np.nan)
        self._daqp_settings = dict(self.solver_options) if solver == "daqp" else {}
        self._sparse = solver in qpsolvers.sparse_solvers and solver not in qpsolvers.dense_solvers

    # --- the arrays the caller fills in place (read-only attributes: fill with arr[...] = value) -----------
    @property
    def P(self) -> np.ndarray:  # noqa: N802 (qpsolvers' name)
        """Cost matrix, shape (n, n), symmetric positive (semi)definite."""
        return self._P

    @property
    def q(self) -> np.ndarray:
        """Cost vector, shape (n,)."""
        return self._q

    @property
    def A(self) -> np.ndarray:  # noqa: N802
        """Equality matrix, shape (n_eq, n)."""
        return self._A

    @property
    def b(self) -> np.ndarray:
        """Equality right-hand side, shape (n_eq,)."""
        return self._b

    @property
    def G(self) -> np.ndarray:  # noqa: N802
        """Inequality matrix, shape (n_in, n)."""
        return self._G

    @property
    def h(self) -> np.ndarray:
        """Inequality right-hand side, shape (n_in,); +inf disables a row."""
        return self._h

    @property
    def lb(self) -> np.ndarray:
        """Lower bounds, shape (n,) if ``bounds`` else (0,); -inf for none."""
        return self._lb

    @property
    def ub(self) -> np.ndarray:
        """Upper bounds, shape (n,) if ``bounds`` else (0,); +inf for none."""
        return self._ub

    @property
    def x_prev(self) -> np.ndarray | None:
        """Last valid solution (a copy), or None."""
        return None if self._x_prev is None else self._x_prev.copy()

    def __repr__(self) -> str:
        return (
            f"QPSolver(n={self.n}, n_eq={self.n_eq}, n_in={self.n_in}, bounds={self.has_bounds}, "
            f"solver={self.solver!r}, warm_start={self.warm_start}, "
            f"raise_on_failure={self.raise_on_failure}, "
            f"feasibility_tol={self.feasibility_tol}, n_solves={self.n_solves}, n_failures={self.n_failures})"
        )

    def reset(self) -> None:
        """Forget the previous solution and the warm start (the problem data are kept)."""
        self._x_prev = None
        self._daqp_model = None
        self.last_result = None

    def problem(self) -> qpsolvers.Problem:
        """Return a qpsolvers ``Problem`` holding copies of the current data (None for empty blocks)."""
        return qpsolvers.Problem(
            self._P.copy(),
            self._q.copy(),
            self._G.copy() if self.n_in else None,
            self._h.copy() if self.n_in else None,
            self._A.copy() if self.n_eq else None,
            self._b.copy() if self.n_eq else None,
            self._lb.copy() if self._nb else None,
            self._ub.copy() if self._nb else None,
        )

    def max_violation(self, x: np.ndarray) -> float:
        """Largest violation of ``G x <= h``, ``A x = b``, ``lb <= x <= ub`` at ``x`` (NaN if not finite).

        The equality right-hand side is read from ``b`` (copied into the lower-bound row block first).
        """
        if not self._r.size:
            return 0.0 if math.isfinite(float(x @ x)) else float("nan")
        if self._jit and type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (self.n,):
            return _qk.max_violation(self._C, x, self._bu, self._bl, self._nb, self.n_in)
        np.copyto(self._bl_eq, self._b)
        if self._nb:
            np.copyto(self._r_box, x)
        np.dot(self._C, x, out=self._r_rows)
        np.subtract(self._r, self._bu, out=self._t1)
        np.subtract(self._bl, self._r, out=self._t2)
        np.maximum(self._t1, self._t2, out=self._t1)
        viol = float(np.maximum.reduce(self._t1))  # NaN propagates through maximum and reduce
        return max(viol, 0.0) if math.isfinite(viol) or viol == -math.inf else float("nan")

    def _data_finite(self) -> bool:
        if self._jit:
            return _qk.data_finite(self._data, self._bnd)
        # A dot product propagates NaN and inf at the cost of one BLAS call. P, q, A, G must be finite;
        # b, h, lb, ub may hold +-inf (an infinite b is then caught as a constraint violation) but not NaN.
        return math.isfinite(float(self._ones @ self._data)) and not math.isnan(float(self._bnd @ self._bnd))

    # --- solving ---------------------------------------------------------------------------------------
    def solve(self) -> QPResult:
        """Solve the QP held in the arrays and return a :class:`QPResult` (never NaN).

        Raises:
            QPFailure: only with ``raise_on_failure=True``, when no valid solution was found. The exception
                keeps ``.problem`` (a copy as a qpsolvers ``Problem``) and ``.result``.
        """
        self.n_solves += 1
        self._last_exception: Exception | None = None
        if self._jit and self.solver == "daqp":
            # finiteness check, equality bounds and DAQP's changed blocks in one compiled call
            changed = _qk.prepare(self._data, self._bnd, self._last_data, self._last_bnd, self.n,
                                  self._nb + self.n_in, self.check_finite)  # fmt: skip
            if changed < 0:
                return self._fail("non_finite_data", 0.0, None, float("nan"))
            if self._daqp_model is not None and self.warm_start:
                result = self._solve_daqp_warm(changed)
                if result is not None:
                    return result
                changed = 0  # the workspace already holds this data: the general path below retries, then cold
            self._changed = changed
        elif self.check_finite and not self._data_finite():
            return self._fail("non_finite_data", 0.0, None, float("nan"))
        warm = self.warm_start and (self._daqp_model is not None or self._x_prev is not None)
        x, status, dt, iters, viol = self._attempt(warm)
        if x is None and warm:
            # A warm start can fail where a cold one succeeds (e.g. DAQP keeps a bound active that has just
            # become +inf and returns NaN): retry once from scratch before reporting a failure.
            x, status, dt2, iters, viol = self._attempt(False)
            dt += dt2
        if x is None:
            return self._fail(status, dt, iters, viol)
        self._x_prev = x
        result = QPResult(x.copy(), True, status, self.solver, dt, iters, False, viol)
        self.last_result = result
        return result

    def _daqp_update(self, model, changed: int) -> int:
        """``model.update`` with the blocks flagged in ``changed`` (bits 1 H, 2 f, 4 A, 8 bounds); 1 if none."""
        if not changed:
            return 1
        return model.update(
            H=self._P if changed & 1 else None,
            f=self._q if changed & 2 else None,
            A=self._C if changed & 4 else None,
            bupper=self._bu if changed & 8 else None,
            blower=self._bl if changed & 8 else None,
        )

    def _solve_daqp_warm(self, changed: int) -> QPResult | None:
        """The common case of :meth:`solve` in one place: a warm DAQP workspace handed the changed blocks.

        Returns the result when DAQP succeeds and the solution passes the feasibility check, else None (the
        caller then takes the general path: a warm retry, then a cold start, then the fallback).
        """
        model = self._daqp_model
        t_start = time.perf_counter()
        try:
            if self._daqp_update(model, changed) < 0:
                return None
            x, _, exitflag, info = model.solve()
        except Exception:  # noqa: BLE001 (the general path reports it)
            return None
        dt = time.perf_counter() - t_start
        if exitflag <= 0 or x is None:
            return None
        if self.feasibility_tol is None:
            viol = 0.0 if math.isfinite(float(x @ x)) else float("nan")
            if viol != 0.0:
                return None
        else:
            viol = _qk.max_violation(self._C, x, self._bu, self._bl, self._nb, self.n_in)
            if not viol <= self.feasibility_tol:  # NaN fails too
                return None
        self._x_prev = x
        status = _DAQP_STATUS.get(exitflag) or f"exitflag_{exitflag}"
        result = QPResult(x.copy(), True, status, "daqp", dt, int(info["iterations"]), False, viol)
        self.last_result = result
        return result

    def _attempt(self, warm: bool) -> tuple[np.ndarray | None, str, float, int | None, float]:
        """One backend call; returns (x or None, status, backend time, iterations, violation)."""
        if not warm:
            self._daqp_model = None
        try:
            if self.solver == "daqp":
                x, status, ok, dt, iters = self._solve_daqp()
            else:
                x, status, ok, dt, iters = self._solve_qpsolvers(warm)
        except Exception as err:  # noqa: BLE001 (any backend error becomes a reported failure)
            self._daqp_model = None
            self._last_exception = err
            return None, f"exception: {type(err).__name__}: {err}", 0.0, None, float("nan")
        if not ok or x is None:
            self._daqp_model = None  # start the next solve cold
            return None, status, dt, iters, float("nan")
        if self.feasibility_tol is None:
            viol = 0.0 if math.isfinite(float(x @ x)) else float("nan")
        else:
            viol = self.max_violation(x)
        if not math.isfinite(viol):
            self._daqp_model = None
            return None, "non_finite_solution", dt, iters, viol
        if self.feasibility_tol is not None and viol > self.feasibility_tol:
            self._daqp_model = None
            return None, "constraint_violation", dt, iters, viol
        return x, status, dt, iters, viol

    def _solve_daqp(self) -> tuple[np.ndarray | None, str, bool, float, int | None]:
        import daqp

        changed, self._changed = self._changed, None  # from solve()'s prepare(), for this call only
        if changed is None:
            np.copyto(self._bl_eq, self._b)
        t_start = time.perf_counter()
        model = self._daqp_model
        if model is None:
            model = daqp.Model()
            if self._daqp_settings:
                model.settings = self._daqp_settings
            flag, _ = model.setup(self._P, self._q, self._C, self._bu, self._bl, self._sense.copy())
            if self._jit and changed is None:
                _qk.changed_blocks(self._data, self._bnd, self._last_data, self._last_bnd, self.n)
        elif self._jit:
            # Hand DAQP only the blocks that changed since its last setup/update: a new H costs a Cholesky
            # factorization and the constraint transform, which the planner's QP (H fixed between re-plans)
            # would otherwise redo every tick.
            if changed is None:
                changed = _qk.changed_blocks(self._data, self._bnd, self._last_data, self._last_bnd, self.n)
            flag = self._daqp_update(model, changed)
        else:
            flag = model.update(H=self._P, f=self._q, A=self._C, bupper=self._bu, blower=self._bl)
        if flag < 0:
            dt = time.perf_counter() - t_start
            return None, _DAQP_STATUS.get(flag, f"setup_exitflag_{flag}"), False, dt, None
        x, _, exitflag, info = model.solve()
        dt = time.perf_counter() - t_start
        self._daqp_model = model
        status = _DAQP_STATUS.get(exitflag) or f"exitflag_{exitflag}"
        return x, status, exitflag > 0, dt, int(info["iterations"])

    def _solve_qpsolvers(self, warm: bool) -> tuple[np.ndarray | None, str, bool, float, int | None]:
        P, G, A = self._P, self._G, self._A
        if self._sparse:
            from scipy import sparse

            P = sparse.csc_matrix(P)
            G = sparse.csc_matrix(G)
            A = sparse.csc_matrix(A)
        problem = qpsolvers.Problem(
            P,
            self._q,
            G if self.n_in else None,
            self._h if self.n_in else None,
            A if self.n_eq else None,
            self._b if self.n_eq else None,
            self._lb if self._nb else None,
            self._ub if self._nb else None,
        )
        initvals = self._x_prev if warm else None
        t_start = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            solution = qpsolvers.solve_problem(problem, solver=self.solver, initvals=initvals, **self.solver_options)
        dt = time.perf_counter() - t_start
        iters = _iterations(solution.extras)
        if not solution.found or solution.x is None:
            return None, "not_found", False, dt, iters
        return np.asarray(solution.x, dtype=float), "optimal", True, dt, iters

    def _fail(self, status: str, dt: float, iters: int | None, viol: float) -> QPResult:
        self.n_failures += 1
        x = None if self._x_prev is None else self._x_prev.copy()
        result = QPResult(x, False, status, self.solver, dt, iters, True, viol)
        self.last_result = result
        if self.raise_on_failure:
            err = QPFailure(f"QP ({self.solver}) failed: {status}; max violation {viol:.3g}")
            err.problem = self.problem()
            err.result = result
            raise err from self._last_exception
        logger.warning(
            "QP (%s, n=%d) failed: %s (failure %d of %d solves); returning %s",
            self.solver,
            self.n,
            status,
            self.n_failures,
            self.n_solves,
            "the previous solution" if x is not None else "x=None",
        )
        return result


def _iterations(extras: dict | None) -> int | None:
    """Iteration count from a qpsolvers ``Solution.extras`` dict, when the backend reports it."""
    if not extras:
        return None
    info = extras.get("info")
    for attr in ("iter", "iterations", "iter_ext"):
        val = getattr(info, attr, None) if info is not None else None
        if val is None and isinstance(info, dict):
            val = info.get(attr)
        if val is not None:
            try:
                return int(val)
            except (TypeError, ValueError):
                return None
    return None
