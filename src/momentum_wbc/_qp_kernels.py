"""Compiled checks of :class:`~momentum_wbc.qp.QPSolver` (the NumPy methods in ``qp.py`` are the reference)."""

from __future__ import annotations

import math

from ._jit import njit


@njit
def data_finite(data, bnd):  # pragma: no cover - compiled
    """``QPSolver._data_finite``: ``P, q, C`` (``data``) all finite and the bounds (``bnd``) free of NaN."""
    for i in range(data.shape[0]):
        if not math.isfinite(data[i]):
            return False
    for i in range(bnd.shape[0]):
        if math.isnan(bnd[i]):
            return False
    return True


@njit
def max_violation(C, x, bu, bl, nb, n_in):  # pragma: no cover - compiled
    """``QPSolver.max_violation``: largest violation of ``bl <= [x_box; C x] <= bu`` (NaN if not finite).

    The equality rows' lower bounds are first set to their upper bounds (``b``), as the NumPy method does.
    """
    m = C.shape[0]
    for i in range(nb + n_in, nb + m):
        bl[i] = bu[i]
    viol = -math.inf
    for i in range(nb + m):
        if i < nb:
            r = x[i]
        else:
            r = 0.0
            row = i - nb
            for c in range(C.shape[1]):
                r += C[row, c] * x[c]
        d1 = r - bu[i]
        d2 = bl[i] - r
        if math.isnan(d1) or math.isnan(d2):
            return math.nan
        if d1 > viol:
            viol = d1
        if d2 > viol:
            viol = d2
    if math.isfinite(viol) or viol == -math.inf:
        return max(viol, 0.0)
    return math.nan


@njit
def changed_blocks(data, bnd, last_data, last_bnd, n):  # pragma: no cover - compiled
    """Which of ``P | q | C | bounds`` differ from the copies ``last_*`` (bits 1, 2, 4, 8); updates the copies.

    ``data`` is ``QPSolver``'s ``[P, q, C]`` buffer (``P`` is its first ``n * n`` entries, ``q`` the next ``n``),
    ``bnd`` its ``[bupper, blower]``. Entries are compared with ``!=`` (a NaN always counts as changed).
    """
    flags = 0
    for i in range(data.shape[0]):
        if data[i] != last_data[i]:
            if i < n * n:
                flags |= 1
            elif i < n * n + n:
                flags |= 2
            else:
                flags |= 4
            last_data[i] = data[i]
    for i in range(bnd.shape[0]):
        if bnd[i] != last_bnd[i]:
            flags |= 8
            last_bnd[i] = bnd[i]
    return flags


@njit
def prepare(data, bnd, last_data, last_bnd, n, n_fixed_rows, check_finite):  # pragma: no cover - compiled
    """The pre-solve work of ``QPSolver.solve`` for DAQP in one call.

    :func:`data_finite` (when ``check_finite``; -1 if not), then the equality rows' lower bounds set to ``b``
    (``bnd = [bupper, blower]``, the equality rows after the first ``n_fixed_rows`` = bounds + inequalities),
    then :func:`changed_blocks` (its flags are returned).
    """
    if check_finite and not data_finite(data, bnd):
        return -1
    m = bnd.shape[0] // 2
    for i in range(n_fixed_rows, m):
        bnd[m + i] = bnd[i]
    return changed_blocks(data, bnd, last_data, last_bnd, n)
