"""Argument checks: bad input becomes a ValueError or TypeError that names the argument."""
from __future__ import annotations

import math
import numbers
import os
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


INT32_MAX = 2**31 - 1  # the core's counts and indices are C++ ints


def positive_int(x: Any, name: str, minimum: int = 1, maximum: int = INT32_MAX, why: str = "") -> int:
    """x as an int in [minimum, maximum]; ``why`` explains the maximum in the error."""
    if isinstance(x, bool) or not isinstance(x, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {type(x).__name__}")
    if x < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {x}")
    if x > maximum:
        raise ValueError(f"{name} must be <= {maximum}{' (' + why + ')' if why else ''}, got {x}")
    return int(x)


def available_cores() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def max_threads() -> int:
    """The most threads a solve accepts: 8 per core this process may use. More never runs faster,
    and the OpenMP runtime crashes when it cannot create them (100 000 did)."""
    return 8 * available_cores()


def thread_count(threads: Any, name: str = "threads") -> int:
    """``threads`` checked (1 … max_threads()); None: all available cores."""
    if threads is None:
        return available_cores()
    return positive_int(threads, name, maximum=max_threads(), why="8 per core this process may use")


def physical_memory() -> int:
    """Bytes of physical memory, or 0 where the platform does not say."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):  # pragma: no cover - not POSIX
        return 0


def real_array(x: Any, name: str) -> np.ndarray:
    """x as a float64 array; TypeError naming the argument for None, strings or other non-numbers."""
    try:
        arr = np.asarray(x)
    except (TypeError, ValueError):  # ragged nesting
        raise TypeError(f"{name} must be an array of real numbers (or one number), got {type(x).__name__}") from None
    if arr.dtype.kind not in "iuf" or arr.dtype == np.bool_:
        raise TypeError(f"{name} must be an array of real numbers (or one number), got {type(x).__name__}"
                        + (f" of {arr.dtype}" if arr.dtype.kind not in "O" else ""))
    return arr.astype(np.float64)


def check_model(model: Any, name: str = "model") -> Any:
    """model, if it is a umdms.Model; TypeError otherwise."""
    from .model import Model  # here: model.py imports this module

    if not isinstance(model, Model):
        raise TypeError(f"{name} must be a umdms.Model (ModelBuilder.build(), umdms.examples), "
                        f"got {type(model).__name__}")
    return model


def as_array(x: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    """float64 C-contiguous copy of x with exactly `shape`, all finite."""
    arr = np.array(real_array(x, name), dtype=np.float64, copy=True)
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
