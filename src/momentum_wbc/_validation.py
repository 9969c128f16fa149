"""Input checks shared by the modules: each raises :class:`InputError` naming the argument."""

from __future__ import annotations

import math

import numpy as np

from .exceptions import InputError


def as_vector(x, name: str, size: int | None = None) -> np.ndarray:
    """Return ``x`` as a finite 1-D float array, checking its size.

    Args:
        x: array-like input.
        name: argument name used in error messages.
        size: required length, or None for any.

    Raises:
        InputError: wrong shape or non-finite entries.
    """
    arr = x if type(x) is np.ndarray and x.dtype == np.float64 else np.asarray(x, dtype=float)
    if arr.ndim != 1 or (size is not None and arr.shape[0] != size):
        want = f"({size},)" if size is not None else "a 1-D array"
        raise InputError(f"{name} has shape {arr.shape} but should be {want}")
    if not np.isfinite(arr).all():
        raise InputError(f"{name} contains NaN or inf: {arr}")
    return arr


def as_matrix(x, name: str, shape: tuple[int | None, int | None] | None = None) -> np.ndarray:
    """Return ``x`` as a finite 2-D float array, checking its shape (None entries match any size)."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 2 or (
        shape is not None and any(s is not None and s != a for s, a in zip(shape, arr.shape, strict=True))
    ):
        raise InputError(f"{name} has shape {arr.shape} but should be {shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} contains NaN or inf")
    return arr


def as_scalar(value, name: str, what: str = "number") -> float:
    """Return ``float(value)`` if it is a finite number, else raise :class:`InputError` naming the argument.

    Args:
        value: the input.
        name: argument name used in error messages.
        what: what the number is, for the message (``"number"``, ``"time in [s]"``).
    """
    try:
        val = float(value)
    except (TypeError, ValueError) as err:
        raise InputError(f"{name}={value!r} but should be a finite {what}") from err
    if not math.isfinite(val):
        raise InputError(f"{name}={value!r} but should be a finite {what}")
    return val


def check_positive(x: float, name: str) -> float:
    """Return ``float(x)`` if finite and > 0, else raise :class:`InputError`."""
    val = float(x)
    if not np.isfinite(val) or val <= 0.0:
        raise InputError(f"{name}={x} but must be finite and > 0")
    return val
