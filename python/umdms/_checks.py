"""Argument checks: bad input becomes a ValueError or TypeError that names the argument."""
from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np


def finite_number(x: Any, name: str) -> float:
    if isinstance(x, bool) or not isinstance(x, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {type(x).__name__}")
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    return x


def nonnegative_number(x: Any, name: str) -> float:
    x = finite_number(x, name)
    if x < 0.0:
        raise ValueError(f"{name} must be >= 0, got {x}")
    return x


def positive_int(x: Any, name: str, minimum: int = 1) -> int:
    if isinstance(x, bool) or not isinstance(x, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {type(x).__name__}")
    if x < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {x}")
    return int(x)


def as_array(x: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    """float64 C-contiguous copy of x with exactly `shape`, all finite."""
    try:
        arr = np.array(x, dtype=np.float64, copy=True)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of real numbers") from None
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return np.ascontiguousarray(arr)


def as_vector(x: Any, n: int, name: str) -> np.ndarray:
    return as_array(x, (n,), name)


def vec2(x: Any, name: str) -> tuple[float, float]:
    a = as_array(x, (2,), name)
    return float(a[0]), float(a[1])
