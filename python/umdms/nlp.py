"""The NLP layer: Ipopt (through cyipopt) or the SQP on an NLP object, the checks of their options, and the
Solution that solve_dms and solve_dt assemble from a run.

An NLP object has evaluate(x, with_jacobian) → {ok, message, f, grad, c, jac}, jacobian_structure() →
(rows, cols), n_variables and n_constraints (the C++ ShootingNLP and TranscriptionNLP). The problem is
min f(x) s.t. c(x) = 0 without bounds; Ipopt gets no Hessian (its limited-memory quasi-Newton
matrix), the SQP (umdms._sqp) takes Ipopt's full-step iteration on it.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Optional

import numpy as np
from threadpoolctl import threadpool_limits

from . import _core, _sqp
from ._extrapolation import core_method
from ._checks import INT32_MAX, finite_number, memory_limit, positive_int
from ._io import check_writable
from ._ipopt_options import STATUS, check_value
from .solution import Solution

__all__ = ["run_nlp", "NLPRun", "ipopt_solve", "check_options", "check_solver_args", "resolve_nlp_solver",
           "check_size", "shooting_memory", "transcription_memory", "nlp_solution", "LINE_SEARCH", "NLP_SOLVERS", "HESSIANS",
           "resolve_hessian", "DEFAULT_IPOPT_OPTIONS",
           "STATUS"]

# Options whose value would make the driver lie or crash: we give Ipopt no Hessian, and only MUMPS
# is in the cyipopt-wheels build (ma97 segfaults, the others return -12).
_FIXED_OPTIONS = {"hessian_approximation": "limited-memory", "linear_solver": "mumps"}
# Defaults chosen on the benchmark (N = 80, M = 5): MUMPS's permuting scaling and scaling are almost all
# of the solve's time (97 %) and change no iterate to the tolerance; AMD ordering halves what is left;
# the least-squares estimate of the initial multipliers costs a factorization and saves no iteration
# here (measured: docs/performance.md §6). All can be overridden through ipopt_options.
DEFAULT_IPOPT_OPTIONS = {"mumps_permuting_scaling": 0, "mumps_scaling": 0, "mumps_pivot_order": 0,
                         "constr_mult_init_max": 0.0}
# line_search="auto": full quasi-Newton steps first. On the benchmark (M = 5) Ipopt's filter rejects
# the first steps, whose constraint violation grows before it collapses, and backtracks: N = 320 needs
# 7 iterations and 17 evaluations, N = 640 14 and 75; full steps take 4/5, 5/6 (N = 1280: 16/17),
# and 4 to 13 for M = 1 … 10 (docs/performance.md §6). Should full steps fail, the solve restarts with
# the filter.
LINE_SEARCH = {"auto": ({"accept_every_trial_step": "yes"}, {}), "none": ({"accept_every_trial_step": "yes"},),
               "filter": ({},)}
# nlp_solver: "ipopt", "sqp" (umdms._sqp: Ipopt's full-step iteration on a block-tridiagonal KKT solve,
# same iterates; Ipopt takes over where it fails), or "auto": the SQP unless the call asks for Ipopt
# itself (line_search="filter", or an ipopt_options key the SQP does not share).
NLP_SOLVERS = ("auto", "ipopt", "sqp")
# hessian: "limited-memory" (Ipopt's L-BFGS, in Ipopt and in the SQP), "gauss-newton" (the SQP with the
# objective's Gauss–Newton Hessian, umdms._sqp), or "auto": "gauss-newton" where the objective holds a
# strain-energy term and the SQP runs, whose stiff curvatures L-BFGS cannot learn (docs/flexible.md §2).
HESSIANS = ("auto", "limited-memory", "gauss-newton")
# The Ipopt options the SQP understands too (as in ipopt_options); the others only reach Ipopt.
_SQP_SHARED = _sqp.IPOPT_NAMES
_QUIET = {"sb": "yes", "print_level": 0}


class _Probe:
    """min x₀² + x₁² s.t. x₀ + x₁ = 1, for options that Ipopt takes one by one but refuses when it starts."""

    def objective(self, x: np.ndarray) -> float:
        return float(x @ x)

    def gradient(self, x: np.ndarray) -> np.ndarray:
        return 2 * x

    def constraints(self, x: np.ndarray) -> np.ndarray:
        return np.array([x[0] + x[1] - 1.0])

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        return np.ones(2)

    def jacobianstructure(self) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros(2, np.int32), np.arange(2, dtype=np.int32)


# Statuses of the probe that say Ipopt could not start with its options (the problem itself is fine).
_REFUSED = (-12, -100, -101, -199)
_PROBED: dict[tuple[tuple[str, str], ...], Optional[int]] = {}


def _probe_status(options: Mapping[str, Any]) -> Optional[int]:
    """Ipopt's status on the probe problem with these options (checked by check_value), or None where it
    started; quiet whatever the options say, and without the files they name."""
    key = tuple(sorted((k, repr(v)) for k, v in options.items()))
    if key not in _PROBED:
        import cyipopt

        silent = {"print_user_options": "no", "print_options_documentation": "no", "option_file_name": "",
                  "print_timing_statistics": "no", **_QUIET}
        settings = {**DEFAULT_IPOPT_OPTIONS, **_FIXED_OPTIONS,
                    **{k: v for k, v in options.items() if k != "output_file"}, **silent}
        problem = cyipopt.Problem(2, 1, _Probe(), cl=np.zeros(1), cu=np.zeros(1))
        try:
            for k, v in settings.items():
                problem.add_option(k, v)
            status = int(problem.solve(np.zeros(2))[1]["status"])
        finally:
            problem.close()
        _PROBED[key] = status if status in _REFUSED else None
    return _PROBED[key]


def _probe(options: Mapping[str, Any]) -> None:
    """ValueError naming the option (or saying it is their combination) where Ipopt would refuse them
    only at its start: options of libraries this build lacks (HSL's MC19), values its start-up checks
    refuse."""
    status = _probe_status(options)
    if status is None:
        return
    culprits = [f"{k}={v!r}" for k, v in options.items() if _probe_status({k: v}) is not None]
    what = ", ".join(culprits) if culprits else "the combination " + ", ".join(f"{k}={v!r}" for k, v in options.items())
    raise ValueError(f"ipopt_options: Ipopt refuses {what} when it starts (status {status}, {STATUS[status]}: an "
                     "option of a library this Ipopt build lacks, or a value its start-up checks reject)")


def check_options(ipopt_options: Optional[Mapping[str, Any]]) -> dict[str, Any]:
    """``ipopt_options`` checked before any work, as the SQP's fallback Ipopt would check them at any
    point of its run: names and values against the build's registry, values that crash it, an
    output_file that cannot be written, then a probe start of Ipopt. Returns them with the Python
    types Ipopt takes (whole numbers for Number options as floats)."""
    if ipopt_options is not None and not isinstance(ipopt_options, Mapping):
        raise TypeError("ipopt_options must be a mapping of option names to values, got "
                        f"{type(ipopt_options).__name__}")
    opts = {}
    for key, value in dict(ipopt_options or {}).items():
        if not isinstance(key, str):
            raise TypeError("ipopt_options: keys must be option names (str)")
        if key in _FIXED_OPTIONS and value != _FIXED_OPTIONS[key]:
            raise ValueError(f"ipopt_options: {key}={value!r} is not available here; only "
                             f"{key}={_FIXED_OPTIONS[key]!r} works with this driver and the Ipopt build")
        opts[key] = check_value(key, value)
    if opts.get("output_file"):  # Ipopt would only fail at its start; "" (its default) writes no file
        try:
            check_writable(opts["output_file"])
        except ValueError as exc:
            raise ValueError(f"ipopt_options['output_file']: {exc}") from None
    if opts:
        _probe(opts)
    return opts


def check_solver_args(rho_inf: Any, tol: Any, max_iter: Any, initial_guess: Any,
                      ipopt_options: Optional[Mapping[str, Any]], line_search: Any = "auto",
                      nlp_solver: Any = "ipopt") -> tuple[float, float, int, dict[str, Any]]:
    """The arguments solve_dms and solve_dt share, checked: (rho_inf, tol, max_iter, ipopt options)."""
    if not isinstance(line_search, str) or line_search not in LINE_SEARCH:
        raise ValueError(f"line_search must be one of {sorted(LINE_SEARCH)}, got {line_search!r}")
    if not isinstance(nlp_solver, str) or nlp_solver not in NLP_SOLVERS:
        raise ValueError(f"nlp_solver must be one of {list(NLP_SOLVERS)}, got {nlp_solver!r}")
    if nlp_solver == "sqp" and line_search == "filter":
        raise ValueError("line_search='filter' is Ipopt's line search: it needs nlp_solver='ipopt'")
    rho = finite_number(rho_inf, "rho_inf")
    if not 0.0 <= rho <= 1.0:
        raise ValueError(f"rho_inf must lie in [0, 1], got {rho}")
    tol = finite_number(tol, "tol")
    if tol <= 0:
        raise ValueError(f"tol must be > 0, got {tol}")
    max_iter = positive_int(max_iter, "max_iter", minimum=0)
    if not isinstance(initial_guess, str) or initial_guess not in ("rigid", "rigid-zero-velocity"):
        raise ValueError(f"initial_guess must be 'rigid' or 'rigid-zero-velocity', got {initial_guess!r}")
    options = check_options(ipopt_options)
    max_iter = options.pop("max_iter", max_iter)  # an ipopt_options entry wins
    return rho, tol, max_iter, options


def resolve_nlp_solver(nlp_solver: str, line_search: str, options: Mapping[str, Any]) -> str:
    """"auto" → "sqp", unless line_search="filter" or an Ipopt option the SQP ignores asks for Ipopt."""
    if nlp_solver != "auto":
        return nlp_solver
    return "sqp" if line_search != "filter" and all(k in _SQP_SHARED for k in options) else "ipopt"


def resolve_hessian(hessian: Any, nlp_solver: str, has_strain_energy: bool) -> str:
    """The checked ``hessian`` argument for the resolved ``nlp_solver`` (HESSIANS): "auto" →
    "gauss-newton" where the objective has a strain-energy term and the SQP runs. ValueError for an
    unknown value, or "gauss-newton" with Ipopt (which gets no Hessian from us)."""
    if not isinstance(hessian, str) or hessian not in HESSIANS:
        raise ValueError(f"hessian must be one of {list(HESSIANS)}, got {hessian!r}")
    if hessian == "auto":
        return "gauss-newton" if has_strain_energy and nlp_solver == "sqp" else "limited-memory"
    if hessian == "gauss-newton" and nlp_solver != "sqp":
        raise ValueError("hessian='gauss-newton' is the SQP's: it needs nlp_solver='sqp' (or 'auto' without "
                         "Ipopt-only options and with line_search other than 'filter')")
    return hessian


def _kkt_group(nlp: Any) -> tuple[int, int, int]:
    """(rows, dense columns, QR panel rows) of the largest row group of the KKT solve's factor
    (EqualityKKT) on the Jacobian structure of ``nlp``: a small NLP of the same model has the groups of a
    large one."""
    rows, cols = nlp.jacobian_structure()
    kkt = _core.EqualityKKT(nlp.n_constraints, nlp.n_variables, rows, cols)
    return max(kkt.group_sizes), kkt.max_dense_columns, max(kkt.panel_rows)


def _solver_memory(groups: int, group: tuple[int, int, int], nnz: int) -> int:
    """The NLP solver's share: the KKT factor as the core counts it (``EqualityKKT.factor_bytes``,
    ``groups`` row groups of the shape ``group``, the Cholesky and the QR) and four values per Jacobian
    entry (the SQP's current and previous Jacobian, the KKT's scaled copy, Ipopt's copy)."""
    return _core.EqualityKKT.factor_bytes(groups, *group) + 4 * 8 * nnz


def shooting_memory(model: Any, N: int, M: int, integrator: str = "generalized-alpha") -> int:
    """Bytes a DMS solve of N intervals of M steps needs: what the core's NLP allocates
    (``ShootingNLP.memory_bytes``: workspaces, interval Jacobians, stored steps, structure) and the
    dense replay (``step_states_bytes`` of N·M steps), the NLP solver's share (:func:`_solver_memory`,
    a row group per node), and the solution's dense arrays per step (t, q, v, a, λ, u, y). ``integrator``:
    solve_dms's (Radau IIA's workspaces hold its stage system)."""
    r, m, s, ny = model.nq, model.n_constraints, model.n_inputs, model.n_outputs
    settings = _core.ShootingSettings(N=N, M=M, method=core_method(integrator))
    core = (_core.ShootingNLP.memory_bytes(model.core, settings)
            + _core.step_states_bytes(model.core, N * M))
    small = _core.ShootingNLP(model.core, _core.ShootingSettings(N=4, M=1), np.zeros((5, ny)), [])
    solver = _solver_memory(N + 1, _kkt_group(small), _core.ShootingNLP.jacobian_nonzeros(model.core, N))
    return core + solver + 8 * (N * M + 1) * (1 + 3 * r + m + s + ny)


def transcription_memory(model: Any, K: int, integrator: str = "generalized-alpha") -> int:
    """Bytes a DT solve of K steps needs: what the core's NLP allocates (``TranscriptionNLP.memory_bytes``),
    the NLP solver's share (:func:`_solver_memory`, a row group per step), and the solution's arrays per
    step. ``integrator``: solve_dt's."""
    ny = model.n_outputs
    scheme = _core.TranscriptionSettings(K=K, method=core_method(integrator))
    small_settings = _core.TranscriptionSettings(K=4, method=scheme.method)
    small = _core.TranscriptionNLP(model.core, small_settings, np.zeros((5, ny)), [], np.zeros(ny))
    width = small.variables_per_step
    nnz = _core.TranscriptionNLP.jacobian_nonzeros(model.core, K, scheme)
    core = _core.TranscriptionNLP.memory_bytes(model.core, scheme)
    return core + _solver_memory(K + 1, _kkt_group(small), nnz) + 8 * (K + 1) * (1 + width + ny)


def check_size(model: Any, N: Any, M: Any, method: str = "DMS", width: Optional[int] = None,
               integrator: str = "generalized-alpha") -> tuple[int, int]:
    """N and M checked: integers >= 1 whose NLP fits the core's and Ipopt's int indices and this
    machine's memory (ValueError before anything is allocated). ``width``: variables per step of a DT
    NLP (N steps; its Jacobian counted by the core's TranscriptionNLP), None for DMS's N intervals of
    ``integrator`` steps."""
    N, M = positive_int(N, "N"), positive_int(M, "M")
    if width is None:
        nx, nnz = 2 * model.nq + model.n_inputs, _core.ShootingNLP.jacobian_nonzeros(model.core, N)
    else:
        scheme = _core.TranscriptionSettings(method=core_method(integrator))
        nx, nnz = width, _core.TranscriptionNLP.jacobian_nonzeros(model.core, N, scheme)
    if (N + 1) * nx > INT32_MAX or N * M > INT32_MAX or nnz > INT32_MAX:
        raise ValueError(f"N = {N}, M = {M}: the NLP's {(N + 1) * nx} variables, {nnz} Jacobian entries and "
                         f"{N * M} steps must stay below 2^31 (the indices of the core and of Ipopt are C ints)")
    need = shooting_memory(model, N, M, integrator) if width is None else transcription_memory(model, N, integrator)
    have = memory_limit()
    if have and need > have:
        raise ValueError(f"N = {N}, M = {M}: the {method} NLP needs about {need / 1e9:.3g} GB of memory, more than "
                         f"this machine's {have / 1e9:.3g} GB (physical memory, or the cgroup's limit)")
    return N, M


class _Callbacks:
    """cyipopt's problem object on one evaluate(x): each callback takes its part of the evaluation at
    x (the caller caches it by x, as cyipopt does not pass Ipopt's new_x); the Jacobian structure is
    built once. A failed evaluation is Ipopt's evaluation error (a step cut, or status -13 where a
    derivative fails); an exception ends the solve at the next iteration and is kept for the caller,
    whereas cyipopt would hand Ipopt the values it has and re-raise only after the solve."""

    def __init__(self, n: int, evaluate: Callable[[np.ndarray], Mapping[str, Any]], rows: np.ndarray,
                 cols: np.ndarray, intermediate: Optional[Callable[[int, float, float, float, np.ndarray], bool]]) -> None:
        import cyipopt

        self._evaluation_error = cyipopt.CyIpoptEvaluationError
        self._n, self._evaluate, self._intermediate = n, evaluate, intermediate
        self._structure = (np.ascontiguousarray(rows, dtype=np.int32), np.ascontiguousarray(cols, dtype=np.int32))
        self.error: Optional[BaseException] = None
        self.problem: Any = None

    def _at(self, x: np.ndarray) -> Mapping[str, Any]:
        if self.error is not None:
            raise self._evaluation_error()
        try:
            out = self._evaluate(x)
        except ArithmeticError:  # a value that cannot be computed: an evaluation error, as ok = False
            raise self._evaluation_error() from None
        except BaseException as exc:  # Ctrl-C, a bug: stop the solve, re-raise or report after it
            self.error = exc
            raise self._evaluation_error() from None
        if not out["ok"]:
            raise self._evaluation_error()
        return out

    def objective(self, x: np.ndarray) -> float:
        return float(self._at(x)["f"])

    def gradient(self, x: np.ndarray) -> np.ndarray:
        return self._at(x)["grad"]

    def constraints(self, x: np.ndarray) -> np.ndarray:
        return self._at(x)["c"]

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        return self._at(x)["jac"]

    def jacobianstructure(self) -> tuple[np.ndarray, np.ndarray]:
        return self._structure

    def intermediate(self, _alg_mod: int, iteration: int, objective: float, inf_pr: float, inf_du: float,
                     *_rest: Any) -> bool:
        if self.error is not None:
            return False
        if self._intermediate is None:
            return True
        try:
            current = self.problem.get_current_iterate()
            x = current["x"] if current is not None else np.full(self._n, np.nan)
            return bool(self._intermediate(int(iteration), float(objective), float(inf_pr), float(inf_du), x))
        except BaseException as exc:
            self.error = exc
            return False


def ipopt_solve(n: int, m: int, rows: np.ndarray, cols: np.ndarray,
                evaluate: Callable[[np.ndarray], Mapping[str, Any]], x0: np.ndarray, options: Mapping[str, Any],
                intermediate: Optional[Callable[[int, float, float, float, np.ndarray], bool]] = None
                ) -> tuple[int, np.ndarray, float, str]:
    """Ipopt with a limited-memory Hessian on min f(x) s.t. c(x) = 0 (no bounds), through cyipopt.

    ``evaluate(x)`` returns a mapping with ok (bool), f, grad (n), c (m), jac (values in the order of
    rows/cols); it is called once per callback, so it caches on x itself. ``intermediate(iter, f,
    inf_pr, inf_du, x)`` is called after each iteration with the current iterate; returning False
    stops. ``options`` as check_options returns them. Returns (status, x, f, message) with Ipopt's
    status; an exception of a callback ends the solve: KeyboardInterrupt, SystemExit and MemoryError
    are raised again after it, others give status -101 (Ipopt's "non-Ipopt exception") and are named
    in the message."""
    import cyipopt

    callbacks = _Callbacks(int(n), evaluate, rows, cols, intermediate)
    unbounded = np.full(int(n), np.inf)  # beyond any nlp_*_bound_inf: no bounds
    problem = cyipopt.Problem(int(n), int(m), callbacks, lb=-unbounded, ub=unbounded, cl=np.zeros(m), cu=np.zeros(m))
    callbacks.problem = problem
    try:
        for key, value in options.items():
            try:
                problem.add_option(key, value)
            except TypeError:  # check_options took it: only a caller that skipped it gets here
                raise ValueError(f"ipopt_options: Ipopt rejects {key}={value!r}") from None
        x, info = problem.solve(np.array(x0, dtype=float))
    finally:
        callbacks.problem = None
        problem.close()
    error = callbacks.error
    if isinstance(error, (KeyboardInterrupt, SystemExit, MemoryError)):
        raise error
    status = int(info["status"]) if error is None else -101  # Ipopt's code for an exception not its own
    message = STATUS.get(status, f"Ipopt status {status}")
    if error is not None:
        message += f" (callback raised {type(error).__name__}: {error})"
    return status, x, float(info["obj_val"]), message


class _Driver:
    """The NLP's callbacks for either solver: one C++ evaluation per new x (Ipopt asks for f, c, ∇f, ∇c
    at the same x), the iteration history, the internal coordinate's iterates and the progress lines."""

    def __init__(self, nlp: Any, progress: bool, internal: np.ndarray, N: int, nx: int, r: int) -> None:
        self.nlp, self.progress = nlp, progress
        self._x: Optional[np.ndarray] = None
        self._out: dict[str, Any] = {}
        self.eval_time, self.evaluations, self.failures = 0.0, 0, 0
        self.last_failure = ""
        self.history: list[dict[str, float]] = []
        self.iterates: list[np.ndarray] = []
        self.t_start = time.perf_counter()
        self._internal, self._N, self._nx, self._r = internal, N, nx, r

    def evaluate(self, x: np.ndarray) -> dict[str, Any]:
        if self._x is None or not np.array_equal(x, self._x):
            t0 = time.perf_counter()
            self._out = self.nlp.evaluate(x, True)
            self.eval_time += time.perf_counter() - t0
            self.evaluations += 1
            self._x = np.array(x, copy=True)
            if not self._out["ok"]:
                self.failures += 1
                self.last_failure = self._out["message"]
        return self._out

    def intermediate(self, iteration: int, objective: float, inf_pr: float, inf_du: float, x: np.ndarray) -> bool:
        elapsed = time.perf_counter() - self.t_start
        self.history.append({"iteration": iteration, "objective": objective, "inf_pr": inf_pr, "inf_du": inf_du,
                             "time": elapsed})
        self.iterates.append(x.reshape(self._N + 1, self._nx)[:, : self._r] @ self._internal)
        if self.progress:
            if iteration == 0:
                print(f"{'iter':>4s}  {'objective':>14s}  {'constr viol':>11s}  {'dual inf':>9s}  {'time':>8s}",
                      flush=True)
            print(f"{iteration:4d}  {objective:14.6e}  {inf_pr:11.2e}  {inf_du:9.2e}  {elapsed:7.3f}s", flush=True)
        return True


@dataclass
class NLPRun:
    """What run_nlp returns: the status (Ipopt's codes), x, objective (NaN where x was never evaluated
    successfully) and message, the driver of the last attempt (its iterates), the solver and options
    it used, and over all attempts the iterations, the history (each entry with its "attempt" and
    "solver") and the evaluation time and count."""

    status: int
    x: np.ndarray
    objective: float
    message: str
    driver: _Driver
    nlp_solver: str
    settings: dict[str, Any]
    eval_time: float
    evaluations: int
    iterations: int
    history: list[dict[str, Any]]


def run_nlp(nlp: Any, x0: np.ndarray, n_blocks: int, block: int, internal: np.ndarray, r: int, tol: float,
            max_iter: int, options: Mapping[str, Any], progress: bool, banner: str, line_search: str = "auto",
            label: str = "umdms", nlp_solver: str = "ipopt", threads: int = 1,
            hessian: Optional[Callable[[np.ndarray], np.ndarray]] = None) -> NLPRun:
    """Ipopt or the SQP on an NLP object; x is n_blocks blocks of `block` values starting with q (r).
    ``line_search`` (see LINE_SEARCH): with "auto" a failed full-step solve is repeated from x0 with
    Ipopt's filter. ``options`` are Ipopt's (checked by check_options); the SQP takes those of
    _SQP_SHARED from them. ``max_iter`` bounds the iterations of all attempts together: a retry gets
    what the attempts before it left. BLAS runs on one thread meanwhile: its pool's threads would spin
    on the cores the evaluation's OpenMP threads need, which slows the evaluations and more than doubles
    the KKT work (measured: docs/performance.md §6). ``hessian``: the objective's Gauss–Newton Hessian
    in n_blocks node blocks, for the SQP (umdms._sqp.solve); Ipopt's attempts use its L-BFGS."""
    with threadpool_limits(limits=1, user_api="blas"):
        return _attempts(nlp, x0, n_blocks, block, internal, r, tol, max_iter, options, progress, banner,
                         line_search, label, nlp_solver, threads, hessian)


def _attempts(nlp: Any, x0: np.ndarray, n_blocks: int, block: int, internal: np.ndarray, r: int, tol: float,
              max_iter: int, options: Mapping[str, Any], progress: bool, banner: str, line_search: str, label: str,
              nlp_solver: str, threads: int, hessian: Optional[Callable[[np.ndarray], np.ndarray]]) -> NLPRun:
    rows, cols = nlp.jacobian_structure()
    eval_time, evaluations, notes, message, status = 0.0, 0, [], "", 0
    used, history = 0, []
    attempts = [("ipopt", extra) for extra in LINE_SEARCH[line_search]]
    if nlp_solver == "sqp":  # Ipopt takes over where the SQP fails: full steps (its same path), then the filter
        attempts = [("sqp", {})] + attempts
    previous = ""
    for solver, extra in attempts:
        full_steps = solver == "sqp" or extra.get("accept_every_trial_step") == "yes"
        sqp_iteration_failed = status != -3 or _sqp.EVALUATION_FAILED in message
        if previous == "the SQP" and sqp_iteration_failed and full_steps:
            continue  # the full-step iteration failed, not the SQP's linear algebra: Ipopt would retrace it
        if previous:
            what = "Ipopt (full steps)" if full_steps else "Ipopt's filter line search"
            if used >= max_iter:
                break  # max_iter bounds all attempts together: report the last one as it ended
            notes.append(f"{previous} failed ({message}); solved again with {what}")
            if progress:
                print(f"{label}: {notes[-1]}", flush=True)
        previous = "the SQP" if solver == "sqp" else "full steps" if full_steps else "the filter"
        driver = _Driver(nlp, progress, internal, n_blocks - 1, block, r)
        if progress:
            print(banner + ((", SQP (Gauss-Newton)" if hessian is not None else ", SQP") if solver == "sqp"
                            else ", Ipopt"), flush=True)
        driver.t_start = time.perf_counter()
        budget = max_iter - used
        ours = {"tol": tol, "constr_viol_tol": tol}
        if solver == "sqp":
            settings = {**ours, "max_iter": budget,
                        **{k: v for k, v in options.items() if k in _SQP_SHARED and k != "max_iter"}}
            status, x, f_opt, message = _sqp.solve(nlp.n_variables, nlp.n_constraints, rows, cols, driver.evaluate,
                                                   x0, settings, driver.intermediate, threads, hessian, n_blocks)
        else:
            settings = {**_QUIET, **ours, **DEFAULT_IPOPT_OPTIONS, **extra, **_FIXED_OPTIONS, **options,
                        "max_iter": budget}
            status, x, f_opt, message = ipopt_solve(nlp.n_variables, nlp.n_constraints, rows, cols, driver.evaluate,
                                                    x0, settings, driver.intermediate)
        if driver.failures:
            message += f" ({driver.failures} evaluations failed; last: {driver.last_failure})"
        eval_time, evaluations = eval_time + driver.eval_time, evaluations + driver.evaluations
        attempt = len(notes)
        history += [{**h, "attempt": attempt, "solver": solver} for h in driver.history]
        used += int(driver.history[-1]["iteration"]) if driver.history else 0
        ran = solver
        if status == -12:  # check_options probed the options: what is left is an ipopt.opt in the working directory
            message += (" Ipopt refused its options when it started: an ipopt.opt file in the working directory, "
                        "or an ipopt_options entry it cannot use")
            break  # every later attempt would be refused alike
        if driver.evaluations == driver.failures:
            f_opt = math.nan  # no successful evaluation: no objective value to report
            if driver.evaluations > 0:
                break  # x0 itself cannot be evaluated (each attempt starts there): no attempt can do better
        if status in (0, 1):
            break
    return NLPRun(status, x, f_opt, "; ".join([*notes, message]), driver, ran, settings, eval_time, evaluations,
                  used, history)


def nlp_solution(problem: Any, method: str, run: NLPRun, nodes: Mapping[str, np.ndarray],
                 dense: Mapping[str, np.ndarray], success: bool, message: str, started: float, t_guess: float,
                 t_dense: float, settings: Mapping[str, Any], label: str, progress: bool) -> Solution:
    """The Solution of an NLP solve (solve_dms, solve_dt): ``nodes`` holds t_nodes, q_nodes, v_nodes,
    u_nodes, y_desired_nodes; ``dense`` t, q, v, u, lam, y, y_desired; ``settings`` the method's own,
    to which the solver, its options and the core's build are added. Timings: total since
    ``started``, the NLP evaluations, the initial guess, the dense replay and the solver's share (the
    rest). ``progress``: the closing line, after ``label``."""
    total = time.perf_counter() - started
    timings = {"total": total, "evaluation": run.eval_time, "initial_guess": t_guess, "dense": t_dense,
               "solver": max(0.0, total - run.eval_time - t_guess - t_dense), "evaluations": run.evaluations}
    n_nodes = len(nodes["t_nodes"])
    iterates = np.array(run.driver.iterates) if run.driver.iterates else np.zeros((0, n_nodes))
    sol = Solution(model=problem.model, method=method, **{k: np.asarray(v) for k, v in nodes.items()},
                   **{k: np.asarray(v) for k, v in dense.items()}, internal_coefficients=problem.internal,
                   internal_name=problem.internal_name, success=success, status=run.status, message=message,
                   iterations=run.iterations, objective=run.objective, history=run.history,
                   internal_iterates=iterates, timings=timings,
                   settings={**settings, "nlp_solver": run.nlp_solver, "solver_options": dict(run.settings),
                             "core_build": _core.build})
    sol.trajectory = problem.trajectory
    if progress:
        print(f"{label}: {'success' if success else 'FAILED'} ({message}) after {run.iterations} iterations, "
              f"{total:.3f} s", flush=True)
    return sol
