"""Argument checks: bad input becomes a ValueError or TypeError that names the argument."""
from __future__ import annotations

import decimal
import math
import numbers
import os
import re
from typing import Any

import numpy as np


_FLOAT_RANGE = "beyond the floating-point range (±1.8e308)"


def show_number(x: Any) -> str:
    """x for an error message: an integer of more than 20 digits in scientific notation (Python
    refuses to print one of more than 4300 digits, and hundreds of digits say nothing), anything
    else as str()."""
    if isinstance(x, numbers.Integral) and not isinstance(x, bool) and abs(int(x)) >= 10**20:
        return f"{decimal.Decimal(int(x)):.3e}"  # exact, of any size: neither str() nor float()
    return str(x)


def count(n: int, noun: str) -> str:
    """"1 input", "2 inputs", "0 inputs": a count in a message, the noun plural only where it is."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def finite_number(x: Any, name: str) -> float:
    if isinstance(x, bool) or not isinstance(x, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {type(x).__name__}")
    try:
        x = float(x)
    except OverflowError:  # an int (or Fraction) of more than 308 digits: not a float, not a TypeError
        raise ValueError(f"{name} must be finite, got {show_number(x)}, {_FLOAT_RANGE}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    return x


def nonnegative_number(x: Any, name: str) -> float:
    x = finite_number(x, name)
    if x < 0.0:
        raise ValueError(f"{name} must be >= 0, got {x}")
    return x


def positive_number(x: Any, name: str) -> float:
    x = finite_number(x, name)
    if x <= 0.0:
        raise ValueError(f"{name} must be > 0, got {x}")
    return x


INT32_MAX = 2**31 - 1  # the core's counts and indices are C++ ints


def positive_int(x: Any, name: str, minimum: int = 1, maximum: int = INT32_MAX, why: str = "") -> int:
    """x as an int in [minimum, maximum]; ``why`` explains the maximum in the error."""
    if isinstance(x, bool) or not isinstance(x, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {type(x).__name__}")
    if x < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {show_number(x)}")
    if x > maximum:
        raise ValueError(f"{name} must be <= {maximum}{' (' + why + ')' if why else ''}, got {show_number(x)}")
    return int(x)


# Newton on one step converges in a few iterations or not at all; a larger bound only delays the
# failure, inside C++ where Ctrl-C waits for it: at 10⁵ iterations a step, a failing evaluation runs
# long enough to look hung (measured: docs/performance.md §6).
NEWTON_MAX_ITER = 1000


def newton_iterations(x: Any, name: str) -> int:
    """A Newton iteration bound (a step of the integrator, the projection onto the constraints),
    checked: 1 … NEWTON_MAX_ITER."""
    return positive_int(x, name, maximum=NEWTON_MAX_ITER,
                        why="Newton converges in a few iterations or not at all; more only delays the failure")


def flag(x: Any, name: str) -> bool:
    """x as a bool; TypeError for anything else (a string such as "no" would read as true)."""
    if not isinstance(x, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {type(x).__name__}")
    return bool(x)


def available_cores() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def max_threads() -> int:
    """The most threads a solve accepts: 8 per core this process may use. More never runs faster,
    and the OpenMP runtime crashes when it cannot create them (100 000 threads do)."""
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


# Module attributes, so that tests can point them at a fake tree.
CGROUP_ROOT, SELF_CGROUP, MOUNTINFO = "/sys/fs/cgroup", "/proc/self/cgroup", "/proc/self/mountinfo"


def _cgroup_mounts() -> tuple[str, str]:
    """Where the cgroup v2 hierarchy and v1's memory controller are mounted, from /proc/self/mountinfo
    (a v1 memory controller can share its mount with others, e.g. /sys/fs/cgroup/cpu,memory; hybrid
    systems put v2 at /sys/fs/cgroup/unified); the usual places where mountinfo does not say."""
    v2 = v1 = ""
    try:
        with open(MOUNTINFO, encoding="utf-8", errors="replace") as fh:
            lines = fh.read().splitlines()
    except OSError:
        lines = []
    for line in lines:
        # "id parent major:minor root mount-point options [optional fields] - fstype source super-options"
        fields, _, rest = line.partition(" - ")
        mount, fs = fields.split(), rest.split()
        if len(mount) < 5 or len(fs) < 3:
            continue
        point = re.sub(r"\\([0-7]{3})", lambda m: chr(int(m.group(1), 8)), mount[4])  # \040 is a space
        if fs[0] == "cgroup2" and not v2:
            v2 = point
        elif fs[0] == "cgroup" and "memory" in fs[2].split(",") and not v1:
            v1 = point
    return v2 or CGROUP_ROOT, v1 or os.path.join(CGROUP_ROOT, "memory")


def _cgroup_limits() -> list[int]:
    """The memory limits (bytes) of this process's cgroup and its parents, v2 (memory.max) and v1
    (memory.limit_in_bytes); "max" and v1's near-2⁶³ "unlimited" are no limit."""
    try:
        with open(SELF_CGROUP, encoding="ascii", errors="replace") as fh:
            lines = fh.read().splitlines()
    except OSError:
        return []
    v2_root, v1_root = _cgroup_mounts()
    candidates = []
    for line in lines:
        hier, _, path = line.partition(":")[2].partition(":")
        path = path.strip("/")
        if hier == "":  # v2: 0::/path
            base, name = v2_root, "memory.max"
        elif "memory" in hier.split(","):
            base, name = v1_root, "memory.limit_in_bytes"
        else:
            continue
        parts = path.split("/") if path else []
        # Inside a cgroup namespace the process's own cgroup is mounted as the root: try both.
        for depth in range(len(parts), -1, -1):
            candidates.append(os.path.join(base, *parts[:depth], name))
    limits = []
    for file in dict.fromkeys(candidates):
        try:
            with open(file, encoding="ascii", errors="replace") as fh:
                text = fh.read().strip()
        except (OSError, ValueError):
            continue
        if text.isdigit() and int(text) < 2**62:
            limits.append(int(text))
    return limits


def memory_limit() -> int:
    """Bytes this process may use: physical memory, or less where a cgroup (a container, a CI job)
    limits it; 0 where neither says. A solve past the cgroup's limit is killed, not refused."""
    limits = [b for b in [physical_memory(), *_cgroup_limits()] if b > 0]
    return min(limits) if limits else 0


def real_array(x: Any, name: str) -> np.ndarray:
    """x as a float64 array; TypeError naming the argument for None, strings or other non-numbers."""
    try:
        arr = np.asarray(x)
    except (TypeError, ValueError):  # ragged nesting
        raise TypeError(f"{name} must be an array of real numbers (or one number), got {type(x).__name__}") from None
    if arr.dtype == object and arr.size and all(isinstance(v, numbers.Real) and not isinstance(v, bool)
                                                for v in arr.flat):
        # Python ints beyond int64 (numpy keeps them as objects): numbers, if floats can hold them.
        try:
            return arr.astype(np.float64)
        except OverflowError:
            big = next(v for v in arr.flat if not _fits_float(v))
            raise ValueError(f"{name} holds {show_number(big)}, {_FLOAT_RANGE}") from None
    if arr.dtype.kind not in "iuf" or arr.dtype == np.bool_:
        raise TypeError(f"{name} must be an array of real numbers (or one number), got {type(x).__name__}"
                        + (f" of {arr.dtype}" if arr.dtype.kind not in "O" else ""))
    return arr.astype(np.float64)


def _fits_float(v: Any) -> bool:
    try:
        float(v)
    except OverflowError:
        return False
    return True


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
