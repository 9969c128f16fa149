"""Numba compilation of the per-tick numeric kernels, with a NumPy reference path beside each.

The hot path of a tick is small dense algebra (16 x 16 matrices for BRUCE) where each NumPy call costs 1-5 us of
interpreter overhead and does nanoseconds of arithmetic. The modules that matter (robot model, observers, WBC,
planner) therefore keep their NumPy implementation as the reference and, when Numba is importable, call a
compiled kernel instead (``*_kernels.py`` next to them). Tests run both paths on the same inputs.

``MOMENTUM_WBC_JIT=0`` in the environment disables the kernels (the NumPy path everywhere), for debugging and
for the equivalence tests. Kernels are compiled on first use and cached on disk (Numba's ``cache=True``).
"""

from __future__ import annotations

import logging
import os

LOGGER = logging.getLogger(__name__)

try:  # pragma: no cover - depends on the environment
    import numba as _numba
except ImportError:  # pragma: no cover
    _numba = None

__all__ = ["jit_available", "njit", "use_jit"]


def jit_available() -> bool:
    """True if Numba is importable and ``MOMENTUM_WBC_JIT`` is not ``"0"``."""
    return _numba is not None and os.environ.get("MOMENTUM_WBC_JIT", "1") != "0"


def use_jit(flag: bool | None = None) -> bool:
    """Resolve a per-object ``jit`` option: None follows :func:`jit_available`; True needs Numba."""
    if flag is None:
        return jit_available()
    if flag and _numba is None:
        LOGGER.warning("jit=True but numba is not installed: using the NumPy path")
        return False
    return bool(flag)


def njit(fn):
    """``numba.njit(cache=True)`` when Numba is installed, else the plain Python function."""
    if _numba is None:  # pragma: no cover
        return fn
    return _numba.njit(cache=True, nogil=True, fastmath=False)(fn)
