r"""Transfer-function tools of the r-th order momentum observer (paper eqs 13-16) and gain design.

Per coordinate the observer chain of eqs 11-13 is

.. math::

    s\gamma_1 = K_1 (F_{ext} - \hat F), \qquad s\gamma_i = K_i (\gamma_{i-1} - \hat F) \; (i = 2..r),
    \qquad \hat F = \gamma_r,

and eliminating :math:`\gamma_1..\gamma_{r-1}` gives eq 15-16:

.. math::

    G(s) = \frac{\hat F(s)}{F_{ext}(s)} = \frac{\prod_{j=1}^r K_j}{\sum_{m=0}^r s^m \prod_{j=m+1}^r K_j}
         = \frac{K_1 \cdots K_r}{s^r + K_r s^{r-1} + K_{r-1} K_r s^{r-2} + \dots + K_2 \cdots K_r s
           + K_1 \cdots K_r}.

So the coefficient of :math:`s^m` is :math:`c_m = \prod_{j>m} K_j` and conversely :math:`K_m = c_{m-1}/c_m`:
every monic Hurwitz polynomial (all of whose coefficients are positive) is reached by exactly one set of
positive gains, and :math:`G(0) = 1` for any gains (a constant disturbance is recovered without bias).

Gains are given as a sequence ``[K_1, ..., K_r]`` in [1/s], each a scalar or a per-coordinate array; functions
here return 1-D results for scalar gains and results with a leading coordinate axis for per-coordinate gains.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import signal

from ..exceptions import InputError

#: Prototype denominators (monic, highest power first, unit frequency) of the ITAE-optimal step response,
#: Graham and Lathrop (1953) as tabulated by Dorf and Bishop, "Modern Control Systems", table 5.6.
ITAE_PROTOTYPES: dict[int, tuple[float, ...]] = {
    1: (1.0, 1.0),
    2: (1.0, 1.4, 1.0),
    3: (1.0, 1.75, 2.15, 1.0),
    4: (1.0, 2.1, 3.4, 2.7, 1.0),
    5: (1.0, 2.8, 5.0, 5.5, 3.4, 1.0),
    6: (1.0, 3.25, 6.60, 8.60, 7.45, 3.95, 1.0),
}

#: Prototype shapes accepted by :func:`gains_from_bandwidth`.
SHAPES = ("butterworth", "binomial", "bessel", "itae")


def as_gains(gains, size: int | None = None, name: str = "gains") -> np.ndarray:
    """Parse ``[K_1, ..., K_r]`` (each a scalar or a per-coordinate array) into a float array.

    Args:
        gains: sequence of r >= 1 gains [1/s]; each a scalar or an array of shape ``(size,)``.
        size: number of coordinates; None keeps scalar gains as a 1-D array.
        name: argument name used in error messages.

    Returns:
        Shape ``(r,)`` when every gain is a scalar and ``size`` is None, else ``(r, n)``.

    Raises:
        InputError: empty, ragged, wrongly sized or non-finite gains.
    """
    if isinstance(gains, (str, bytes)) or not isinstance(gains, (Sequence, np.ndarray)):
        raise InputError(f"{name} must be a sequence [K_1, ..., K_r] of scalars or arrays, got {gains!r}")
    items = [np.asarray(g, dtype=float) for g in gains]
    if not items:
        raise InputError(f"{name} is empty: the observer order r = len({name}) must be >= 1")
    if any(g.ndim > 1 for g in items):
        shapes = [g.shape for g in items]
        raise InputError(f"{name} entries must be scalars or 1-D per-coordinate arrays, got shapes {shapes}")
    lengths = {g.shape[0] for g in items if g.ndim == 1}
    if size is not None:
        lengths.add(int(size))
    if len(lengths) > 1:
        shapes = [g.shape for g in items]
        want = f"({size},)" if size is not None else "one common length"
        raise InputError(f"{name} entries have shapes {shapes} but per-coordinate gains need shape {want}")
    if lengths:
        n = lengths.pop()
        out = np.stack([np.broadcast_to(g, (n,)) for g in items]).astype(float)
    else:
        out = np.array([float(g) for g in items])
    if not np.all(np.isfinite(out)):
        raise InputError(f"{name} contains NaN or inf: {out.tolist()}")
    return out


def _monic_den(gains: np.ndarray) -> np.ndarray:
    """Denominator coefficients, highest power first, along the last axis; gains along the first axis."""
    g = np.moveaxis(gains, 0, -1)  # (..., r)
    tail = np.cumprod(g[..., ::-1], axis=-1)  # K_r, K_r K_{r-1}, ..., K_r...K_1
    return np.concatenate([np.ones(g.shape[:-1] + (1,)), tail], axis=-1)


def transfer_function(gains) -> tuple[np.ndarray, np.ndarray]:
    """Continuous transfer function ``G(s)`` of eq 16 from ``F_ext`` to ``F_hat``.

    Args:
        gains: ``[K_1, ..., K_r]`` [1/s], each a scalar or a per-coordinate array.

    Returns:
        ``(num, den)``, highest power first: ``num = [K_1 ... K_r]`` and
        ``den = [1, K_r, K_r K_{r-1}, ..., K_r ... K_1]``. Shapes ``(1,)`` and ``(r + 1,)`` for scalar gains,
        ``(n, 1)`` and ``(n, r + 1)`` for per-coordinate gains.

    Raises:
        InputError: malformed gains.
    """
    k = as_gains(gains)
    den = _monic_den(k)
    num = den[..., -1:].copy()
    return num, den


def _routh_first_column(den: np.ndarray) -> np.ndarray:
    """First column of the Routh array of a real polynomial (highest power first)."""
    n = den.shape[0] - 1
    rows = [den[0::2].astype(float), den[1::2].astype(float)]
    width = rows[0].shape[0]
    rows = [np.pad(r, (0, width - r.shape[0])) for r in rows]
    col = [rows[0][0], rows[1][0]]
    for _ in range(n - 1):
        a, b = rows[-2], rows[-1]
        if b[0] == 0.0:
            col.append(0.0)
            break
        new = np.zeros(width)
        new[:-1] = (b[0] * a[1:] - a[0] * b[1:]) / b[0]
        rows.append(new)
        col.append(new[0])
    return np.array(col[: n + 1])


def is_hurwitz(gains) -> bool:
    r"""Whether every coordinate's denominator of eq 16 is Hurwitz (the observer is asymptotically stable).

    Uses the Routh criterion, so marginal cases (poles on the imaginary axis) are reported unstable. Since
    the coefficients are :math:`c_m = \prod_{j>m} K_j`, a Hurwitz set has all gains positive; orders 1 and 2
    are Hurwitz for any positive gains, order 3 iff :math:`K_3 > K_1`, order 4 iff
    :math:`K_3 K_4 > K_2 K_3 + K_1 K_4`.

    Args:
        gains: ``[K_1, ..., K_r]`` [1/s], each a scalar or a per-coordinate array.

    Raises:
        InputError: malformed gains.
    """
    k = as_gains(gains)
    if np.any(k <= 0.0):
        return False
    den = _monic_den(k).reshape(-1, k.shape[0] + 1)
    return bool(all(np.all(_routh_first_column(d) > 0.0) for d in den))


def poles(gains) -> np.ndarray:
    """Poles of eq 16 [rad/s], slowest (largest real part) first.

    Args:
        gains: ``[K_1, ..., K_r]`` [1/s], each a scalar or a per-coordinate array.

    Returns:
        Complex array of shape ``(r,)``, or ``(n, r)`` for per-coordinate gains.

    Raises:
        InputError: malformed gains.
    """
    k = as_gains(gains)
    den = _monic_den(k)
    flat = den.reshape(-1, k.shape[0] + 1)
    out = np.empty((flat.shape[0], k.shape[0]), dtype=complex)
    for i, d in enumerate(flat):
        p = np.roots(d).astype(complex)
        out[i] = p[np.lexsort((p.imag, -p.real))]
    return out[0] if k.ndim == 1 else out


def gains_from_den(den, name: str = "den") -> np.ndarray:
    """Gains ``[K_1, ..., K_r]`` placing the observer's denominator at a given monic polynomial.

    Args:
        den: denominator coefficients, highest power first, shape ``(r + 1,)`` or ``(n, r + 1)``; normalized
            to monic. All coefficients must be positive (necessary for Hurwitz).
        name: argument name used in error messages.

    Returns:
        ``K_m = c_{m-1} / c_m`` with ``c_m`` the coefficient of ``s^m``: shape ``(r,)`` or ``(r, n)``.

    Raises:
        InputError: wrong shape, non-finite or non-positive coefficients.
    """
    d = np.asarray(den, dtype=float)
    if d.ndim not in (1, 2) or d.shape[-1] < 2:
        raise InputError(f"{name} has shape {d.shape} but should be (r + 1,) or (n, r + 1) with r >= 1")
    if not np.all(np.isfinite(d)):
        raise InputError(f"{name} contains NaN or inf")
    d = d / d[..., :1]
    if np.any(d <= 0.0):
        raise InputError(f"{name} has non-positive coefficients {d.tolist()}: not a Hurwitz polynomial")
    # d[..., i] is the coefficient of s^(r-i); K_m = c_{m-1}/c_m = d[r-m+1]/d[r-m] -> K_r = d[1]/d[0], ...
    ratios = d[..., 1:] / d[..., :-1]  # index i -> K_{r-i}
    k = ratios[..., ::-1]  # K_1 ... K_r
    return np.moveaxis(k, -1, 0).copy()


def gains_from_poles(poles_, name: str = "poles") -> np.ndarray:
    """Gains that place the observer poles (eq 16) at the given locations.

    Args:
        poles_: r poles [rad/s] with negative real parts, complex ones in conjugate pairs; shape ``(r,)``, or
            ``(n, r)`` for per-coordinate poles.
        name: argument name used in error messages.

    Returns:
        Gains of shape ``(r,)`` or ``(r, n)``.

    Raises:
        InputError: wrong shape, non-finite values, a pole with a non-negative real part, or poles not closed
            under conjugation.
    """
    p = np.asarray(poles_, dtype=complex)
    if p.ndim not in (1, 2) or p.shape[-1] < 1:
        raise InputError(f"{name} has shape {p.shape} but should be (r,) or (n, r) with r >= 1")
    if not np.all(np.isfinite(p)):
        raise InputError(f"{name} contains NaN or inf")
    if np.any(p.real >= 0.0):
        raise InputError(f"{name} must all have negative real parts, got {p.tolist()}")
    flat = p.reshape(-1, p.shape[-1])
    dens = []
    for row in flat:
        c = np.poly(row)
        scale = np.max(np.abs(c))
        if np.max(np.abs(c.imag)) > 1e-9 * scale:
            raise InputError(f"{name} {row.tolist()} are not closed under complex conjugation")
        dens.append(c.real)
    den = np.array(dens) if p.ndim == 2 else dens[0]
    return gains_from_den(den, name=name)


def prototype_den(order: int, shape: str = "butterworth") -> np.ndarray:
    """Monic prototype denominator at unit frequency, highest power first.

    Args:
        order: r >= 1.
        shape: ``"butterworth"`` (maximally flat, -3 dB at 1 rad/s), ``"binomial"`` (all poles at -1),
            ``"bessel"`` (maximally flat group delay, -3 dB at 1 rad/s) or ``"itae"`` (ITAE-optimal step
            response, natural frequency 1 rad/s; orders 1-6).

    Raises:
        InputError: unknown shape or unsupported order.
    """
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise InputError(f"order={order!r} but must be an integer >= 1")
    order = int(order)
    if shape == "butterworth":
        den = signal.butter(order, 1.0, analog=True, output="ba")[1]
    elif shape == "binomial":
        den = np.poly(-np.ones(order))
    elif shape == "bessel":
        den = signal.bessel(order, 1.0, analog=True, output="ba", norm="mag")[1]
    elif shape == "itae":
        if order not in ITAE_PROTOTYPES:
            raise InputError(f"order={order} but the ITAE table covers orders {sorted(ITAE_PROTOTYPES)}")
        den = np.array(ITAE_PROTOTYPES[order])
    else:
        raise InputError(f"shape={shape!r} but must be one of {SHAPES}")
    den = np.real(np.asarray(den, dtype=complex))
    return den / den[0]


def gains_from_bandwidth(bandwidth, order: int, shape: str = "butterworth") -> np.ndarray:
    r"""Gains of an observer whose eq-16 denominator is a standard prototype scaled to ``bandwidth``.

    Scaling the prototype's frequency by :math:`\omega` scales every gain by :math:`\omega`
    (``K_m = c_{m-1}/c_m`` and :math:`c_m \propto \omega^{r-m}`), so ``gains = bandwidth * gains(1 rad/s)``.
    Butterworth order 3, for instance, gives ``[omega/2, omega, 2 omega]``; binomial order r gives
    ``K_m = omega m / (r - m + 1)``.

    Args:
        bandwidth: frequency scale omega [rad/s] (> 0): the -3 dB cutoff for Butterworth and Bessel, the pole
            for binomial, the natural frequency for ITAE. A scalar or a per-coordinate array.
        order: r >= 1.
        shape: one of :data:`SHAPES`.

    Returns:
        Gains of shape ``(r,)`` for a scalar bandwidth, ``(r, n)`` for a per-coordinate one.

    Raises:
        InputError: non-positive or non-finite bandwidth, unknown shape, unsupported order.
    """
    w = np.asarray(bandwidth, dtype=float)
    if w.ndim > 1 or not np.all(np.isfinite(w)) or np.any(w <= 0.0):
        raise InputError(f"bandwidth={bandwidth!r} but must be a finite scalar or 1-D array, > 0 [rad/s]")
    unit = np.round(gains_from_den(prototype_den(order, shape)), 12)  # drop the prototypes' float noise
    return unit[:, None] * w[None, :] if w.ndim == 1 else unit * float(w)
