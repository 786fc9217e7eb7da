"""Input checks that name the field, the value and the allowed range."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def check_scalar(name: str, value: float, lo: float | None = None, hi: float | None = None,
                 *, lo_open: bool = False, hi_open: bool = False) -> float:
    """Return ``value`` as float if finite and within the range, else raise ``ValueError``."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    if (lo is not None and (x < lo or (lo_open and x == lo))) or (
            hi is not None and (x > hi or (hi_open and x == hi))):
        allowed = _range(lo, hi, lo_open, hi_open)
        raise ValueError(f"{name}={x:g} is outside the allowed range {allowed}")
    return x


def check_vector(name: str, value: Sequence[float] | np.ndarray, size: int,
                 lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
                 hi_open: bool = False) -> tuple[float, ...]:
    """Return ``value`` as a tuple of ``size`` checked floats, else raise ``ValueError``."""
    arr = np.atleast_1d(np.asarray(value, dtype=object))
    if arr.ndim != 1 or arr.shape[0] != size:
        raise ValueError(f"{name} must have {size} values, got {np.shape(value)}: {value!r}")
    return tuple(check_scalar(f"{name}[{i}]", v, lo, hi, lo_open=lo_open, hi_open=hi_open)
                 for i, v in enumerate(arr))


def _range(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    left = "(" if lo_open or lo is None else "["
    right = ")" if hi_open or hi is None else "]"
    low = "-inf" if lo is None else f"{lo:g}"
    high = "inf" if hi is None else f"{hi:g}"
    return f"{left}{low}, {high}{right}"
