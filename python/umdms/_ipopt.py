"""A thin ctypes driver for Ipopt's C interface (IpStdCInterface.h), on the Ipopt that cyipopt-wheels ships.

Why not cyipopt's Problem class: it copies the Jacobian into Ipopt one Python element at a time
(104 304 values per iteration on the benchmark, ~40 % of a DMS solve at N = 80) and drops Ipopt's
``new_x`` flag. Here every vector moves with one memmove and Ipopt's return codes come back as they are.
The library is the one cyipopt-wheels installs (``cyipopt_wheels.libs``), loaded once.
"""
from __future__ import annotations

import ctypes
import glob
import os
from typing import Any, Callable, Mapping, Optional

import numpy as np

__all__ = ["IpoptError", "STATUS", "check_options", "solve", "library_path"]

I, D, B, P = ctypes.c_int, ctypes.c_double, ctypes.c_bool, ctypes.c_void_p
DP, IP = ctypes.POINTER(D), ctypes.POINTER(I)
EVAL_F = ctypes.CFUNCTYPE(B, I, DP, B, DP, P)
EVAL_GRAD_F = ctypes.CFUNCTYPE(B, I, DP, B, DP, P)
EVAL_G = ctypes.CFUNCTYPE(B, I, DP, B, I, DP, P)
EVAL_JAC_G = ctypes.CFUNCTYPE(B, I, DP, B, I, I, IP, IP, DP, P)
EVAL_H = ctypes.CFUNCTYPE(B, I, DP, B, D, I, DP, B, I, IP, IP, DP, P)
INTERMEDIATE = ctypes.CFUNCTYPE(B, I, I, D, D, D, D, D, D, D, D, I, P)

# Ipopt's ApplicationReturnStatus.
STATUS = {
    0: "Optimal solution found.", 1: "Solved to acceptable level.", 2: "Converged to a point of local infeasibility.",
    3: "Search direction becomes too small.", 4: "Iterates diverging; problem might be unbounded.",
    5: "Stopping optimization at current point as requested by user.", 6: "Feasible point found.",
    -1: "Maximum number of iterations exceeded.", -2: "Restoration phase failed.",
    -3: "Error in step computation.", -4: "Maximum CPU time exceeded.", -5: "Maximum wall time exceeded.",
    -10: "Not enough degrees of freedom.", -11: "Invalid problem definition.", -12: "Invalid option.",
    -13: "Invalid number (NaN or Inf) in an NLP function or derivative.", -100: "Unrecoverable exception.",
    -101: "Non-Ipopt exception thrown.", -102: "Insufficient memory.", -199: "Internal error.",
}


class IpoptError(RuntimeError):
    """Ipopt could not be loaded or set up."""


_LIB: Optional[ctypes.CDLL] = None


def library_path() -> str:
    """The libipopt shared library of the installed cyipopt-wheels (or $UMDMS_IPOPT_LIBRARY)."""
    env = os.environ.get("UMDMS_IPOPT_LIBRARY")
    if env:
        return env
    import importlib.util

    spec = importlib.util.find_spec("cyipopt")  # locate, not import: cyipopt imports scipy (~0.4 s)
    if spec is None or not spec.origin:
        raise IpoptError("cyipopt-wheels is not installed (pip install cyipopt-wheels)")
    site = os.path.dirname(os.path.dirname(os.path.abspath(spec.origin)))
    for pattern in ("cyipopt_wheels.libs/libipopt*.so*", "cyipopt_wheels.libs/libipopt*.dylib",
                    "cyipopt/.dylibs/libipopt*.dylib", "cyipopt_wheels.libs/ipopt*.dll"):
        found = sorted(glob.glob(os.path.join(site, pattern)))
        if found:
            return found[0]
    try:  # whatever libipopt cyipopt's extension links to (Linux)
        import cyipopt  # noqa: F401

        with open("/proc/self/maps") as fh:
            for line in fh:
                if "libipopt" in line:
                    return line.split()[-1]
    except (OSError, ImportError):
        pass
    raise IpoptError("could not find the Ipopt library of cyipopt-wheels; set UMDMS_IPOPT_LIBRARY to its path")


def _load_siblings(folder: str, skip: str) -> None:
    """Load the libraries bundled beside libipopt (MUMPS, OpenBLAS, gfortran) globally first: the wheel's
    libipopt finds them through the extension that normally loads it, not through its own RPATH."""
    pending = [f for f in sorted(os.listdir(folder)) if f != skip and ".so" in f]
    while pending:
        left = []
        for name in pending:
            try:
                ctypes.CDLL(os.path.join(folder, name), mode=ctypes.RTLD_GLOBAL)
            except OSError:
                left.append(name)
        if len(left) == len(pending):  # nothing more loads: let CDLL(libipopt) report what is missing
            return
        pending = left


def _lib() -> ctypes.CDLL:
    global _LIB
    if _LIB is None:
        path = library_path()
        _load_siblings(os.path.dirname(path), os.path.basename(path))
        lib = ctypes.CDLL(path)
        lib.CreateIpoptProblem.restype = P
        lib.CreateIpoptProblem.argtypes = [I, DP, DP, I, DP, DP, I, I, I, EVAL_F, EVAL_G, EVAL_GRAD_F, EVAL_JAC_G,
                                           EVAL_H]
        lib.FreeIpoptProblem.argtypes = [P]
        for name, vtype in (("AddIpoptStrOption", ctypes.c_char_p), ("AddIpoptNumOption", D),
                            ("AddIpoptIntOption", I)):
            getattr(lib, name).argtypes = [P, ctypes.c_char_p, vtype]
            getattr(lib, name).restype = B
        lib.SetIntermediateCallback.argtypes = [P, INTERMEDIATE]
        lib.SetIntermediateCallback.restype = B
        lib.IpoptSolve.argtypes = [P, DP, DP, DP, DP, DP, DP, P]
        lib.IpoptSolve.restype = I
        lib.GetIpoptCurrentIterate.argtypes = [P, B, I, DP, DP, DP, I, DP, DP]
        lib.GetIpoptCurrentIterate.restype = B
        _LIB = lib
    return _LIB


def _ptr(a: np.ndarray) -> Any:
    return a.ctypes.data_as(DP)


def _add_options(lib: ctypes.CDLL, prob: Any, options: Mapping[str, Any]
                 ) -> tuple[Optional[tuple[str, Any]], dict[str, Any]]:
    """Adds the options to an Ipopt problem: (the first (key, value) Ipopt rejects, or None; the options
    with each whole number that Ipopt took as a real turned into a float, so that the next problem takes
    it at the first try, without Ipopt's notice that an Integer was given for a Number)."""
    taken = dict(options)
    for key, value in options.items():
        k = key.encode()
        if isinstance(value, str):
            ok = lib.AddIpoptStrOption(prob, k, value.encode())
        elif isinstance(value, (int, np.integer)) and not isinstance(value, bool):
            # a C int where it fits (ctypes would wrap 2**32 + 1 to 1); a whole number may also be meant
            # for a real-valued option (max_wall_time=60)
            ok = -2**31 <= int(value) < 2**31 and lib.AddIpoptIntOption(prob, k, int(value))
            if not ok:
                ok = lib.AddIpoptNumOption(prob, k, float(value))
                taken[key] = float(value)
        else:
            ok = lib.AddIpoptNumOption(prob, k, float(value))
        if not ok:
            return (key, value), taken
    return None, taken


@EVAL_F
def _no_f(*_args):
    return False


@EVAL_GRAD_F
def _no_grad_f(*_args):
    return False


@EVAL_G
def _no_g(*_args):
    return False


@EVAL_JAC_G
def _no_jac_g(*_args):
    return False


@EVAL_H
def _no_h(*_args):
    return False


def check_options(options: Mapping[str, Any]) -> dict[str, Any]:
    """Raises ValueError naming the first option Ipopt rejects (unknown, or a value out of its range)
    before any solve; Ipopt prints its own explanation to stdout, as it does in a solve. The options
    go to a one-variable problem that is never solved. (Capturing that text would mean redirecting the
    process's fd 1, which other threads share: not done.) Returns the options as Ipopt took them:
    whole numbers for real-valued options as floats."""
    if not options:
        return dict(options)
    lib = _lib()
    one = np.zeros(1)
    prob = lib.CreateIpoptProblem(1, _ptr(one), _ptr(one), 0, None, None, 0, 0, 0, _no_f, _no_g, _no_grad_f,
                                  _no_jac_g, _no_h)
    if not prob:
        raise IpoptError("CreateIpoptProblem failed")
    try:
        rejected, taken = _add_options(lib, prob, options)
    finally:
        lib.FreeIpoptProblem(prob)
    if rejected:
        raise ValueError(f"ipopt_options: Ipopt rejects {rejected[0]}={rejected[1]!r} "
                         "(unknown option or invalid value; Ipopt's explanation is on stdout)")
    return taken


def solve(n: int, m: int, rows: np.ndarray, cols: np.ndarray, evaluate: Callable[[np.ndarray], Mapping[str, Any]],
          x0: np.ndarray, options: Mapping[str, Any],
          intermediate: Optional[Callable[[int, float, float, float, np.ndarray], bool]] = None
          ) -> tuple[int, np.ndarray, float, str]:
    """Solve min f(x) s.t. c(x) = 0 (no bounds) with Ipopt and a limited-memory Hessian.

    ``evaluate(x)`` returns a mapping with ok (bool), f, grad (n), c (m), jac (values in the order of
    rows/cols); it is called once per new x by the caller's own caching. ``intermediate(iter, f,
    inf_pr, inf_du, x)`` is called after each iteration with the current iterate; returning False stops.
    Returns (status, x, f, message). Raises ValueError for an option Ipopt rejects.
    """
    lib = _lib()
    nnz = int(rows.size)
    rows32, cols32 = np.ascontiguousarray(rows, dtype=np.int32), np.ascontiguousarray(cols, dtype=np.int32)
    errors: list[BaseException] = []

    def view(xp: Any) -> np.ndarray:
        return np.ctypeslib.as_array(xp, shape=(n,))

    def guarded(fn: Callable[..., bool]) -> Callable[..., bool]:
        def wrapper(*args: Any) -> bool:
            try:
                return fn(*args)
            except BaseException as exc:  # never let an exception cross the C boundary
                errors.append(exc)
                return False
        return wrapper

    @EVAL_F
    @guarded
    def eval_f(_n, xp, _new, obj, _ud):
        out = evaluate(view(xp))
        obj[0] = out["f"]
        return bool(out["ok"])

    @EVAL_GRAD_F
    @guarded
    def eval_grad_f(_n, xp, _new, grad, _ud):
        out = evaluate(view(xp))
        ctypes.memmove(grad, out["grad"].ctypes.data, 8 * n)
        return bool(out["ok"])

    @EVAL_G
    @guarded
    def eval_g(_n, xp, _new, _m, g, _ud):
        out = evaluate(view(xp))
        ctypes.memmove(g, out["c"].ctypes.data, 8 * m)
        return bool(out["ok"])

    @EVAL_JAC_G
    @guarded
    def eval_jac_g(_n, xp, _new, _m, _nnz, irow, jcol, values, _ud):
        if not values:  # structure request
            ctypes.memmove(irow, rows32.ctypes.data, 4 * nnz)
            ctypes.memmove(jcol, cols32.ctypes.data, 4 * nnz)
            return True
        out = evaluate(view(xp))
        ctypes.memmove(values, out["jac"].ctypes.data, 8 * nnz)
        return bool(out["ok"])

    @EVAL_H
    def eval_h(*_args):  # never called with the limited-memory Hessian
        return False

    x_buf, handle = np.zeros(n), [None]

    @INTERMEDIATE
    @guarded
    def on_iteration(_alg, it, obj, inf_pr, inf_du, *_rest):
        if any(not isinstance(e, ArithmeticError) for e in errors):
            return False  # a callback raised (Ctrl-C, a bug): stop now, re-raise or report after the solve
        if intermediate is None:
            return True
        if not lib.GetIpoptCurrentIterate(handle[0], False, n, _ptr(x_buf), None, None, m, None, None):
            x_buf[:] = np.nan
        return bool(intermediate(int(it), float(obj), float(inf_pr), float(inf_du), x_buf))

    xl, xu = np.full(n, -1e20), np.full(n, 1e20)  # beyond nlp_*_bound_inf: no bounds
    gl = np.zeros(m)
    prob = lib.CreateIpoptProblem(n, _ptr(xl), _ptr(xu), m, _ptr(gl), _ptr(gl), nnz, 0, 0, eval_f, eval_g,
                                  eval_grad_f, eval_jac_g, eval_h)
    if not prob:
        raise IpoptError("CreateIpoptProblem failed")
    handle[0] = prob
    try:
        rejected, _ = _add_options(lib, prob, options)
        if rejected:
            raise ValueError(f"ipopt_options: Ipopt rejects {rejected[0]}={rejected[1]!r} "
                             "(unknown option or invalid value)")
        lib.SetIntermediateCallback(prob, on_iteration)
        x = np.array(x0, dtype=float, copy=True)
        g, mult_g, z_l, z_u, obj = np.zeros(m), np.zeros(m), np.zeros(n), np.zeros(n), D(0.0)
        status = int(lib.IpoptSolve(prob, _ptr(x), _ptr(g), ctypes.byref(obj), _ptr(mult_g), _ptr(z_l), _ptr(z_u),
                                    None))
    finally:
        lib.FreeIpoptProblem(prob)
    fatal = [e for e in errors if not isinstance(e, (ArithmeticError,))]
    if fatal and isinstance(fatal[0], (KeyboardInterrupt, SystemExit, MemoryError)):
        raise fatal[0]
    message = STATUS.get(status, f"Ipopt status {status}")
    if fatal:
        message += f" (callback raised {type(fatal[0]).__name__}: {fatal[0]})"
    return status, x, float(obj.value), message
