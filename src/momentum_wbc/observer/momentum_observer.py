r"""The r-th order momentum observer of paper section 2.2 (eqs 6-16), discretized exactly.

The observer estimates the generalized force ``F_ext`` in ``k_dot = w + F_ext`` from the measured momentum
``k`` and the known part ``w`` of its rate (eq 8: :math:`w = C_q^T \dot q + \tau + J_{st,j}^T f_{gr}`).

Realization. Per coordinate the state is :math:`x = [\gamma_1, \dots, \gamma_r]` with
:math:`\gamma_1 = K_1 (k - \hat k)` (eq 10, :math:`\hat k` the integral of eq 9) and
:math:`\hat F = \gamma_r`.
Because :math:`\dot k - \dot{\hat k} = F_{ext} - \hat F`, eqs 10-12 are the linear system

.. math::

    \dot\gamma_1 = K_1 (F_{ext} - \gamma_r), \qquad \dot\gamma_i = K_i (\gamma_{i-1} - \gamma_r),\; i = 2..r,

i.e. :math:`\dot x = A x + b F_{ext}`, :math:`\hat F = e_r^T x`, whose transfer function is eq 16.

Discretization (exact zero-order hold on the interval-mean disturbance). Between samples
:math:`t_{n-1}, t_n` the measured momentum increment gives the *mean* disturbance over the interval,

.. math::

    \bar F_n = \frac{k_n - k_{n-1}}{\Delta t} - \frac{1}{\Delta t}\int_{t_{n-1}}^{t_n} w \, dt,

with the integral of the known force by the trapezoidal rule (default; or a held sample, see
:class:`ObserverConfig`). The state then advances exactly, :math:`x_n = \Phi x_{n-1} + \Gamma \bar F_n` with
:math:`\Phi = e^{A \Delta t}` and :math:`\Gamma = \int_0^{\Delta t} e^{A s} ds\, b`. Consequences:

* a disturbance that is constant over each interval (a step at a sample instant) gives *exactly* the samples
  of the continuous response of eq 16: the only approximation is the quadrature of ``w``;
* a smooth disturbance gives a second-order accurate result: replacing :math:`F_{ext}` by its interval mean
  leaves an output error below :math:`\tfrac{\Delta t^2}{12} \max|\dot F_{ext}| \, \|\dot g\|_1` (g the
  impulse response of eq 16, :math:`\|\dot g\|_1` its total variation, 0.92 omega for Butterworth
  order 3), i.e. 1.5e-5 s times the disturbance rate for 50 rad/s at 2 ms; the trapezoid adds
  :math:`\tfrac{\Delta t^2}{12} \max|\ddot w| \|g\|_1`;
* it is stable for any Hurwitz gains at any ``dt`` (poles map to :math:`e^{p \Delta t}`), unlike a
  forward-Euler recursion, which diverges once :math:`|p| \Delta t > 2` for a real pole ``p``.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.linalg import expm

from .._jit import use_jit
from .._validation import as_vector, check_positive
from ..exceptions import InputError
from . import _kernels as _k
from .transfer import as_gains, gains_from_bandwidth, is_hurwitz, poles

LOGGER = logging.getLogger(__name__)

#: The gains printed in the paper (section 4.1) for r = 3: K_1, K_2, K_3 (times I_10).
PAPER_PRINTED_GAINS = (0.02, 0.42, 19.0)
#: The paper's observer thread rate [Hz] (section 4).
PAPER_OBSERVER_RATE_HZ = 500.0

Quadrature = Literal["trapezoidal", "left", "right"]


@dataclass
class ObserverConfig:
    """Gains and discretization options of a :class:`MomentumObserver`.

    The defaults (order 3, Butterworth, 50 rad/s, i.e. ``K = [25, 50, 100]`` 1/s) are this library's choice:
    the paper's printed gains read as continuous gains are 50 s slow, see docs/observer.md and
    :meth:`paper`. With the measurement noise of the order study (docs/observer.md) they reproduce the
    paper's Fig. 3 ranking: order 3 has the smallest error overshoot of orders 1-4.

    Attributes:
        order: observer order r >= 1 (used when ``gains`` is None).
        bandwidth: prototype frequency omega [rad/s] (used when ``gains`` is None); see
            :func:`~momentum_wbc.observer.transfer.gains_from_bandwidth`.
        shape: prototype of the eq-16 denominator: ``"butterworth"``, ``"binomial"``, ``"bessel"`` or
            ``"itae"``.
        gains: explicit ``[K_1, ..., K_r]`` [1/s] (scalars or per-coordinate arrays); overrides the three
            above.
        quadrature: integral of the known force over a sample interval: ``"trapezoidal"`` (mean of the two
            samples, second order for a smooth known force), ``"left"`` (the previous sample held: exact when
            the known force is a torque applied with a zero-order hold from the previous tick and the plant is
            integrated by explicit/semi-implicit Euler at the control rate) or ``"right"`` (the new sample).
    """

    order: int = 3
    bandwidth: float = 50.0
    shape: str = "butterworth"
    gains: tuple | list | None = None
    quadrature: Quadrature = "trapezoidal"

    def resolve_gains(self, size: int | None = None) -> np.ndarray:
        """The gains ``[K_1, ..., K_r]`` this config describes (shape ``(r,)`` or ``(r, size)``).

        Raises:
            InputError: malformed gains, order, bandwidth or shape.
        """
        if self.gains is not None:
            return as_gains(self.gains, size, name="config.gains")
        k = gains_from_bandwidth(self.bandwidth, self.order, self.shape)
        if size is not None and k.ndim == 1:
            k = np.repeat(k[:, None], int(size), axis=1)
        return k

    @classmethod
    def paper(cls, rate_hz: float = PAPER_OBSERVER_RATE_HZ) -> ObserverConfig:
        """The paper's printed gains read as per-sample gains of a ``rate_hz`` loop: ``K_i = printed * rate``.

        At the paper's 500 Hz this is ``K = [10, 210, 9500]`` 1/s, poles -10.5, -204 and -9285 rad/s (see
        docs/observer.md for why this reading, and not the literal one, fits the paper's figures). The fastest
        pole lies beyond the Nyquist frequency of a 500 Hz loop: the exact discretization keeps it stable (a
        forward-Euler recursion of these gains diverges) but can only follow eq 16 below about 1000 rad/s.
        """
        rate = check_positive(rate_hz, "rate_hz")
        return cls(gains=tuple(g * rate for g in PAPER_PRINTED_GAINS))


def _fast_vector(x, name: str, size: int) -> np.ndarray:
    """``as_vector`` for the per-tick path: one shape test and one finiteness test on the sum."""
    arr = np.asarray(x, dtype=float)
    if arr.shape != (size,):
        raise InputError(f"{name} has shape {arr.shape} but should be ({size},)")
    if not math.isfinite(arr.sum()):
        raise InputError(f"{name} contains NaN or inf: {arr}")
    return arr


def chain_matrices(gains_1d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """State matrices ``(A, b)`` of one coordinate's chain (eqs 11-12), state ``[gamma_1..gamma_r]``."""
    r = gains_1d.shape[0]
    a = np.zeros((r, r))
    a[0, r - 1] -= gains_1d[0]
    for i in range(1, r):
        a[i, i - 1] += gains_1d[i]
        a[i, r - 1] -= gains_1d[i]
    b = np.zeros(r)
    b[0] = gains_1d[0]
    return a, b


def zoh_matrices(gains_1d: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretization ``(Phi, Gamma)`` of one coordinate's chain over ``dt`` [s]."""
    a, b = chain_matrices(gains_1d)
    r = a.shape[0]
    aug = np.zeros((r + 1, r + 1))
    aug[:r, :r] = a * dt
    aug[:r, r] = b * dt
    e = expm(aug)
    return e[:r, :r].copy(), e[:r, r].copy()


class MomentumObserver:
    r"""r-th order momentum observer (eqs 9-16) on ``size`` independent coordinates, exact ZOH discretization.

    Per coordinate, ``F_hat`` follows ``F_ext`` through eq 16,
    :math:`G(s) = K_1 \cdots K_r / (s^r + K_r s^{r-1} + \dots + K_1 \cdots K_r)`; see the module docstring
    for the discretization and its error.

    Args:
        gains: ``[K_1, ..., K_r]`` [1/s], r >= 1; each a scalar or an array of shape ``(size,)``.
        dt: sample period [s] (> 0).
        size: number of coordinates (the momentum's length).
        quadrature: integral of the known force over an interval, see :class:`ObserverConfig`.
        check_stability: raise if the gains are not Hurwitz (set False only to study unstable gains).
        jit: compiled update (:mod:`momentum_wbc.observer._kernels`) if True, the NumPy reference if False;
            None follows :func:`momentum_wbc._jit.jit_available`.

    Raises:
        InputError: malformed gains, non-positive ``dt`` or ``size``, unknown quadrature, or (with
            ``check_stability``) gains that are not Hurwitz.

    Example:
        >>> obs = MomentumObserver.from_bandwidth(50.0, order=3, dt=0.002, size=10)
        >>> obs.reset(momentum=k0)                 # no start-up transient from a moving state
        >>> F_hat = obs.update(k, known_force)     # each tick; k = M_q qdot, known = C_q^T qdot + tau + ...
    """

    def __init__(
        self,
        gains,
        dt: float,
        size: int,
        *,
        quadrature: Quadrature = "trapezoidal",
        check_stability: bool = True,
        jit: bool | None = None,
    ):
        if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 1:
            raise InputError(f"size={size!r} but must be an integer >= 1")
        self._size = int(size)
        self._dt = check_positive(dt, "dt")
        if quadrature not in ("trapezoidal", "left", "right"):
            raise InputError(f"quadrature={quadrature!r} but must be 'trapezoidal', 'left' or 'right'")
        self._quadrature = quadrature
        k = as_gains(gains, self._size)
        if check_stability and not is_hurwitz(k):
            raise InputError(
                f"gains {np.unique(k, axis=1).T.tolist()} are not Hurwitz (eq 16 poles "
                f"{np.unique(np.round(poles(k), 6), axis=0).tolist()}); pass check_stability=False to allow"
            )
        self._gains = k
        r = k.shape[0]
        uniq, inverse = np.unique(k.T, axis=0, return_inverse=True)
        mats = [zoh_matrices(row, self._dt) for row in uniq]
        if uniq.shape[0] == 1:
            self._phi_t = mats[0][0].T.copy()  # x_new = x @ Phi^T + d Gamma
            self._gamma = mats[0][1].copy()
            self._phi = None
        else:
            inverse = np.asarray(inverse).reshape(-1)
            self._phi = np.stack([mats[i][0] for i in inverse])  # (n, r, r)
            self._gamma = np.stack([mats[i][1] for i in inverse])  # (n, r)
            self._phi_t = None
        nyquist = np.pi / self._dt
        fastest = float(np.max(np.abs(poles(uniq.T))))
        if fastest > nyquist:
            LOGGER.info(
                "observer pole at %.4g rad/s is beyond the Nyquist frequency %.4g rad/s of dt=%g s: "
                "the exact ZOH stays stable but cannot follow eq 16 there",
                fastest,
                nyquist,
                self._dt,
            )
        LOGGER.debug("MomentumObserver order %d, size %d, dt %g s, gains %s", r, self._size, self._dt, uniq.tolist())
        self._x = np.zeros((self._size, r))
        self._x_spare = np.zeros((self._size, r))
        self._tmp_nr = np.zeros((self._size, r))
        self._tmp_n = np.zeros(self._size)
        self._inv_dt = 1.0 / self._dt
        self._raw = np.zeros(self._size)
        self._k_prev = np.zeros(self._size)
        self._w_prev = np.zeros(self._size)
        self._have_k = False
        self._have_w = False
        self._jit = use_jit(jit)
        if self._jit:
            self._init_jit_buffers(uniq, inverse, mats)

    def _init_jit_buffers(self, uniq, inverse, mats) -> None:
        """The compiled path's flat state (``_k.observer_offsets``); ``_x``, ``_k_prev``, ... become views of it."""
        n, r = self._size, self._gains.shape[0]
        ophi, og, end = _k.observer_offsets(n, r)[5:]
        buf = np.zeros(end)
        buf[0] = self._inv_dt
        idx = np.zeros(n, dtype=int) if uniq.shape[0] == 1 else np.asarray(inverse).reshape(-1)
        buf[ophi:og] = np.stack([mats[i][0] for i in idx]).reshape(-1)
        buf[og:end] = np.stack([mats[i][1] for i in idx]).reshape(-1)
        self._buf = buf
        self._ib = np.array([n, r, _k.QUADRATURE_CODES[self._quadrature], 0, 0], dtype=np.int64)
        self._bind_jit_views()

    def _bind_jit_views(self) -> None:
        n, r = self._size, self._gains.shape[0]
        ox, ot, okp, owp, oraw, _, _, _ = _k.observer_offsets(n, r)
        buf = self._buf
        self._x = buf[ox:ot].reshape(n, r)
        self._k_prev = buf[okp:owp]
        self._w_prev = buf[owp:oraw]
        self._raw = buf[oraw : oraw + n]
        self._x_spare = None  # the compiled step updates _x in place

    def __setstate__(self, state: dict) -> None:
        """Restore a pickled or deep-copied observer (the compiled path's state arrays are views of ``_buf``)."""
        self.__dict__.update(state)
        if self.__dict__.get("_jit"):
            self._bind_jit_views()

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_config(cls, config: ObserverConfig, dt: float, size: int, **kwargs) -> MomentumObserver:
        """Build from an :class:`ObserverConfig` (its gains and quadrature)."""
        return cls(config.resolve_gains(size), dt, size, quadrature=config.quadrature, **kwargs)

    @classmethod
    def from_bandwidth(
        cls, bandwidth, order: int, dt: float, size: int, shape: str = "butterworth", **kwargs
    ) -> MomentumObserver:
        """Observer whose eq-16 denominator is a ``shape`` prototype at ``bandwidth`` [rad/s].

        See :func:`~momentum_wbc.observer.transfer.gains_from_bandwidth`; ``bandwidth`` may be per-coordinate.
        """
        return cls(list(gains_from_bandwidth(bandwidth, order, shape)), dt, size, **kwargs)

    @classmethod
    def from_poles(cls, poles_, dt: float, size: int, **kwargs) -> MomentumObserver:
        """Observer with the eq-16 poles at ``poles_`` [rad/s]: shape ``(r,)``, or ``(size, r)``."""
        from .transfer import gains_from_poles

        return cls(list(gains_from_poles(poles_)), dt, size, **kwargs)

    # ------------------------------------------------------------------ properties
    @property
    def order(self) -> int:
        """Observer order r."""
        return self._gains.shape[0]

    @property
    def size(self) -> int:
        """Number of coordinates."""
        return self._size

    @property
    def dt(self) -> float:
        """Sample period [s]."""
        return self._dt

    @property
    def gains(self) -> np.ndarray:
        """Gains ``(r, size)`` [1/s] (a copy)."""
        return self._gains.copy()

    @property
    def estimate(self) -> np.ndarray:
        """The last estimate ``F_hat`` (a copy)."""
        return self._x[:, -1].copy()

    @property
    def state(self) -> np.ndarray:
        """Observer state ``(size, r)``: ``[gamma_1, ..., gamma_r]`` per coordinate (a copy)."""
        return self._x.copy()

    @property
    def raw_disturbance(self) -> np.ndarray:
        """The unfiltered interval-mean disturbance of the last update (momentum rate minus known force)."""
        return self._raw.copy()

    def discrete_matrices(self, coordinate: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """``(Phi, Gamma)`` of one coordinate: ``x_n = Phi x_{n-1} + Gamma Fbar_n``, ``F_hat = x_n[-1]``."""
        if self._phi is None:
            return self._phi_t.T.copy(), self._gamma.copy()
        return self._phi[coordinate].copy(), self._gamma[coordinate].copy()

    # ------------------------------------------------------------------ operation
    def reset(self, momentum=None, known_force=None, estimate=None) -> None:
        """Restart the observer.

        Args:
            momentum: the current momentum; the next :meth:`update` integrates from it, so an observer started
                on a moving robot has no start-up transient (the paper's eq 9 starts from ``k_hat(0) = 0`` and
                would see ``k(0)`` as an impulse). If None, the next update's momentum is taken as the start
                and that update returns the initial estimate.
            known_force: the known force at this instant (for the trapezoidal rule); if None the next update's
                value is used for both ends of the first interval.
            estimate: initial estimate ``F_hat(0)`` (default 0): every stage starts at it, which is the
                equilibrium for a constant disturbance of that value.

        Raises:
            InputError: wrongly sized or non-finite arguments.
        """
        n = self._size
        f0 = np.zeros(n) if estimate is None else as_vector(estimate, "estimate", n)
        self._x[:] = f0[:, None]
        self._raw[:] = 0.0
        self._have_k = momentum is not None
        if self._have_k:
            self._k_prev[:] = as_vector(momentum, "momentum", n)
        self._have_w = known_force is not None
        if self._have_w:
            self._w_prev[:] = as_vector(known_force, "known_force", n)
        if self._jit:
            self._ib[3] = self._have_k
            self._ib[4] = self._have_w

    def update(self, momentum, known_force) -> np.ndarray:
        """Advance one sample and return the estimate ``F_hat`` of the generalized disturbance.

        Args:
            momentum: measured momentum ``k`` at this sample (``size``), e.g. ``M_q qdot`` (eq 6).
            known_force: everything in ``k_dot`` except the disturbance at this sample (``size``), e.g.
                ``C_q^T qdot + tau + J_st,j^T f_gr`` (eq 8).

        Returns:
            ``F_hat`` (``size``), a new array.

        Raises:
            InputError: wrongly sized or non-finite arguments.
        """
        n = self._size
        k = _fast_vector(momentum, "momentum", n)
        w = _fast_vector(known_force, "known_force", n)
        return self._step(k, w)

    def _step(self, k: np.ndarray, w: np.ndarray) -> np.ndarray:
        """:meth:`update` on checked inputs: float arrays of shape ``(size,)``, finite."""
        if self._jit:
            est = np.empty(self._size)
            _k.momentum_step(self._buf, self._ib, k, w, est)
            return est
        if not self._have_k:
            self._k_prev[:] = k
            self._w_prev[:] = w
            self._have_k = self._have_w = True
            return self._x[:, -1].copy()
        w_prev = self._w_prev if self._have_w else w
        d = self._raw
        np.subtract(k, self._k_prev, out=d)
        d *= self._inv_dt
        if self._quadrature == "trapezoidal":
            tmp = self._tmp_n
            np.add(w, w_prev, out=tmp)
            tmp *= 0.5
            d -= tmp
        else:
            d -= w_prev if self._quadrature == "left" else w
        if self._phi is None:
            # double buffer: the new state never aliases the old one (matmul's out= must not)
            x = self._x_spare
            np.matmul(self._x, self._phi_t, out=x)
        else:
            x = np.einsum("nij,nj->ni", self._phi, self._x)
        np.multiply(d[:, None], self._gamma, out=self._tmp_nr)
        x += self._tmp_nr
        self._x_spare = self._x
        self._x = x
        np.copyto(self._k_prev, k)
        np.copyto(self._w_prev, w)
        self._have_w = True
        return x[:, -1].copy()

    def __repr__(self) -> str:
        """Constructor-like representation."""
        g = np.unique(self._gains, axis=1)
        gains = g[:, 0].tolist() if g.shape[1] == 1 else "per-coordinate"
        return f"MomentumObserver(gains={gains}, dt={self._dt}, size={self._size}, quadrature={self._quadrature!r})"
