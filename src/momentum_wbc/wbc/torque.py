"""Joint torque command of eq 41 within box and coupled (linear) limits."""

from __future__ import annotations

import math

import numpy as np

from .._jit import use_jit
from ..qp import QPSolver
from . import _kernels as _k


class TorqueLimiter:
    """Project a torque command onto ``{|tau| <= tau_max, G tau <= h}`` (eq 41's ``tau_min <= tau <= tau_max``).

    With only box limits this is a clip. With coupled limits (BRUCE's hip cable differential
    ``|tau_pitch| + |tau_roll| <= 21`` and knee-ankle linkage ``|tau_ankle - tau_knee| <= 10.5``) a clip can
    leave the polytope, so a command outside it is replaced by its Euclidean projection (a small QP); a command
    inside is passed through untouched.

    Args:
        tau_max: symmetric box limit per joint [N m].
        coupled: ``(G, h)`` extra rows, or None.
        jit: clip and check with the compiled kernel (None: when Numba is available).
    """

    def __init__(
        self, tau_max: np.ndarray, coupled: tuple[np.ndarray, np.ndarray] | None = None, *, jit: bool | None = None
    ):
        self._jit = use_jit(jit)
        self.tau_max = np.asarray(tau_max, dtype=float)
        self.G = None if coupled is None else np.asarray(coupled[0], dtype=float)
        self.h = None if coupled is None else np.asarray(coupled[1], dtype=float)
        self.n_projections = 0
        self._neg_tau_max = -self.tau_max
        self._h_tol = None if self.h is None else self.h + 1e-9
        self._qp = None
        n = self.tau_max.size
        self._G_k = np.zeros((0, n)) if self.G is None else np.ascontiguousarray(self.G)
        self._h_k = np.zeros(0) if self.G is None else np.ascontiguousarray(self._h_tol)
        if self.G is not None:
            n = self.tau_max.size
            self._qp = QPSolver(n, n_in=self.G.shape[0], bounds=True, solver="daqp", warm_start=False)
            self._qp.P[:] = np.eye(n)
            self._qp.G[:] = self.G
            self._qp.h[:] = self.h
            self._qp.lb[:] = -self.tau_max
            self._qp.ub[:] = self.tau_max

    def __call__(self, tau: np.ndarray) -> np.ndarray:
        """The limited torque (finite input assumed; NaN is mapped to 0 as a last guard)."""
        tau = np.asarray(tau, dtype=float)
        # tau . tau is finite only if every entry is (NaN and inf propagate); if not (or on overflow), the
        # element-wise guard below gives the same result as always.
        if not (tau.ndim == 1 and math.isfinite(tau @ tau)):
            tau = np.where(np.isfinite(tau), tau, 0.0)
        if self._jit and tau.shape == self.tau_max.shape:
            out = np.empty_like(tau)
            if _k.clip_in_polytope(tau, self.tau_max, self._G_k, self._h_k, out):
                return out
        else:
            # np.clip(tau, -tau_max, tau_max) for finite tau, without its overhead.
            out = np.minimum(np.maximum(tau, self._neg_tau_max), self.tau_max)
            if self.G is None or (self.G @ out <= self._h_tol).all():
                return out
        self._qp.q[:] = -tau
        res = self._qp.solve()
        self.n_projections += 1
        if res.found and res.x is not None:
            return np.clip(res.x, -self.tau_max, self.tau_max)
        # Conservative fallback: scale into the polytope (0 is inside it).
        scale = np.min(np.where(self.G @ out > self.h, self.h / np.maximum(self.G @ out, 1e-12), 1.0))
        return out * max(0.0, float(scale))
