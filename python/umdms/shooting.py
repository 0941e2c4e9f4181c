"""Direct multiple shooting inverse dynamics: the DMS NLP of the C++ core (paper sections 3–7) on the NLP
layer of umdms.nlp."""
from __future__ import annotations

import sys
import time
from typing import Any, Mapping, Optional

import numpy as np

from . import _accuracy, _core
from ._checks import available_cores, finite_number, flag, newton_iterations, thread_count
from .integrator import check_constraint_rank, check_equilibrium_path
from .nlp import (DEFAULT_IPOPT_OPTIONS, HESSIANS, NLP_SOLVERS, check_size, check_solver_args,  # noqa: F401
                  nlp_solution, resolve_hessian, resolve_nlp_solver, run_nlp, shooting_memory)
from ._extrapolation import INTEGRATORS, ExtrapolatedNLP, core_method

# The order that solve_dms(accuracy=...) assumes of each integrator's tracking error: Radau IIA's is that
# of its velocities (3), the lower of the two orders its interval map propagates (positions: 5).
ORDERS = {"generalized-alpha": 2, "extrapolated": 3, "radau-iia": 3}
from .problem import InverseDynamicsProblem
from .solution import Solution

__all__ = ["solve_dms", "default_threads", "RigidMotion", "rigid_motion", "NLP_SOLVERS"]


def default_threads() -> int:
    """The cores this process may run on (the default of ``threads``)."""
    return available_cores()


class RigidMotion:
    """Equilibrium (rigid) motion at the node times: q, v, u, lam arrays with one row per node."""

    def __init__(self, t: np.ndarray, q: np.ndarray, v: np.ndarray, u: np.ndarray, lam: np.ndarray) -> None:
        self.t, self.q, self.v, self.u, self.lam = t, q, v, u, lam


def rigid_motion(problem: InverseDynamicsProblem, t: np.ndarray) -> RigidMotion:
    """Paper section 5: equilibrium (26) and its rate (30–32) at the times t. Raises ValueError when
    the trajectory leaves the workspace."""
    Y, Yd, _ = problem.trajectory.evaluate(t)
    bad = ~(np.all(np.isfinite(Y), axis=1) & np.all(np.isfinite(Yd), axis=1))
    if np.any(bad):
        raise ValueError(f"trajectory: y_d or its rate is NaN or inf at t = {t[np.argmax(bad)]:g}")
    res = _core.rigid_motion(problem.model.core, t, Y, Yd, problem.model.q_ref)  # the statics' Newton stop
    if not res.ok:
        k = max(res.failed_index, 0)  # dependent rows where it failed: named
        check_constraint_rank(problem.model, res.q[k - 1] if k else problem.model.q_ref,
                              "problem.model" if k == 0 else f"trajectory at t = {t[k]:g}", y_d=Y[k])
        raise ValueError(f"trajectory: no equilibrium configuration {res.message}")
    check_equilibrium_path(problem.model, t, res.q, res.lam)  # no singular configuration between the nodes
    return RigidMotion(t, res.q, res.v, res.u, res.lam)


def check_warm_start(sol: Any, problem: InverseDynamicsProblem) -> None:
    """TypeError or ValueError, naming warm_start, unless ``sol`` is a Solution with finite nodes of a
    model of the problem's sizes, at increasing times over the problem's [t0, tf]."""
    if not isinstance(sol, Solution):
        raise TypeError(f"warm_start must be a umdms Solution, got {type(sol).__name__}")
    r, s = problem.model.nq, problem.model.n_inputs
    t = np.asarray(sol.t_nodes)
    shapes = [np.shape(a) for a in (sol.q_nodes, sol.v_nodes, sol.u_nodes)]
    if t.ndim != 1 or len(t) < 2 or shapes != [(len(t), r), (len(t), r), (len(t), s)]:
        raise ValueError(f"warm_start: its nodes do not fit a model with r = {r} coordinates and s = {s} inputs "
                         f"(t_nodes {t.shape}, q_nodes, v_nodes, u_nodes {shapes})")
    if not all(np.all(np.isfinite(a)) for a in (t, sol.q_nodes, sol.v_nodes, sol.u_nodes)):
        raise ValueError("warm_start: its node times or values contain NaN or inf")
    if not np.all(np.diff(t) > 0):
        raise ValueError("warm_start: its node times do not increase")
    span = problem.tf - problem.t0
    if abs(t[0] - problem.t0) > 1e-9 * span or abs(t[-1] - problem.tf) > 1e-9 * span:
        raise ValueError(f"warm_start: its nodes cover [{t[0]:g}, {t[-1]:g}], the problem "
                         f"[{problem.t0:g}, {problem.tf:g}]")


def _warm_start_x(sol: Solution, t_nodes: np.ndarray) -> np.ndarray:
    """The node values of a checked warm start (check_warm_start), interpolated to t_nodes."""
    cols = [np.column_stack([np.interp(t_nodes, sol.t_nodes, a[:, j]) for j in range(a.shape[1])])
            for a in (sol.q_nodes, sol.v_nodes, sol.u_nodes)]
    return np.hstack(cols).ravel()


def node_and_step_values(nlp: Any, problem: InverseDynamicsProblem, x: np.ndarray, t_nodes: np.ndarray,
                         Y_nodes: np.ndarray) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], str]:
    """The node values of a shooting NLP's x and its steps replayed (``nlp.dense``, u linear between the
    nodes), as Solution fields: (nodes, steps, the replay's error message or "")."""
    model = problem.model
    r, s = model.nq, model.n_inputs
    N = len(t_nodes) - 1
    dense = nlp.dense(x)
    t = problem.t0 + nlp.step * np.arange(N * nlp.settings.M + 1)
    X = x.reshape(N + 1, 2 * r + s)
    u_dense = np.column_stack([np.interp(t, t_nodes, X[:, 2 * r + j]) for j in range(s)])
    nodes = {"t_nodes": t_nodes, "q_nodes": X[:, :r].copy(), "v_nodes": X[:, r:2 * r].copy(),
             "u_nodes": X[:, 2 * r:].copy(), "y_desired_nodes": Y_nodes}
    steps = {"t": t, "q": dense["q"], "v": dense["v"], "u": u_dense, "lam": dense["lam"],
             "y": _core.outputs(model.core, dense["q"]), "y_desired": problem.trajectory(t)}
    return nodes, steps, "" if dense["ok"] else str(dense["message"])


def _checked_arguments(problem, N, M, rho_inf, threads, tol, max_iter, initial_guess, warm_start, progress,
                       ipopt_options, newton_tol, newton_max_iter, line_search, nlp_solver, hessian, accuracy, max_M,
                       integrator) -> tuple:
    """solve_dms's arguments checked (TypeError or ValueError naming the argument) and normalized, before
    any work."""
    if not isinstance(problem, InverseDynamicsProblem):
        raise TypeError("problem must be a umdms.InverseDynamicsProblem")
    if not isinstance(integrator, str) or integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {list(INTEGRATORS)}, got {integrator!r}")
    N, M = check_size(problem.model, N, M, integrator=integrator)
    rho, tol, max_iter, options = check_solver_args(rho_inf, tol, max_iter, initial_guess, ipopt_options,
                                                    line_search, nlp_solver)
    nlp_solver = resolve_nlp_solver(nlp_solver, line_search, options)
    hessian = resolve_hessian(hessian, nlp_solver, any(t.kind == "strain_energy" for t in problem.terms))
    threads = thread_count(threads)
    newton_tol = finite_number(newton_tol, "newton_tol")
    if newton_tol <= 0:
        raise ValueError("newton_tol must be > 0")
    newton_max_iter = newton_iterations(newton_max_iter, "newton_max_iter")
    progress = flag(progress, "progress")
    if warm_start is not None:
        check_warm_start(warm_start, problem)
    if integrator == "extrapolated":
        check_size(problem.model, N, 2 * M)
    if accuracy is not None:
        accuracy, max_M = _accuracy.check_accuracy(accuracy, max_M, M)
    return (N, M, rho, tol, max_iter, options, nlp_solver, hessian, threads, newton_tol, newton_max_iter, progress,
            accuracy, max_M)


def check_dms_arguments(problem: InverseDynamicsProblem, **options: Any) -> None:
    """What ``solve_dms(problem, **options)`` would refuse before any work, raised here (TypeError for an
    unknown option, else as solve_dms raises); ``umdms.sweep`` checks its solve options with it."""
    import inspect

    try:
        bound = inspect.signature(solve_dms).bind(problem, **options)
    except TypeError as exc:
        raise TypeError(f"solve_options: {exc}") from None
    bound.apply_defaults()
    _checked_arguments(**bound.arguments)


def solve_dms(problem: InverseDynamicsProblem, N: int = 80, M: int = 5, rho_inf: float = 0.8,
              threads: Optional[int] = None, tol: float = 1e-6, max_iter: int = 100, initial_guess: str = "rigid",
              warm_start: Optional[Solution] = None, progress: bool = True,
              ipopt_options: Optional[Mapping[str, Any]] = None, newton_tol: float = 1e-12,
              newton_max_iter: int = 25, line_search: str = "auto", nlp_solver: str = "auto",
              hessian: str = "auto", accuracy: Optional[float] = None, max_M: int = 200,
              integrator: str = "generalized-alpha") -> Solution:
    """Feedforward inputs by direct multiple shooting (paper sections 3–7).

    N shooting intervals of M generalized-α steps (ρ∞, h = (tf − t0)/(N M)); one evaluation per
    iterate integrates all intervals with their exact sensitivities in parallel on ``threads``
    (default: all cores this process may use; at most 8 per core; the results do not depend on it).
    umdms sets OMP_WAIT_POLICY=PASSIVE when it is imported unless you set OMP_WAIT_POLICY or
    GOMP_SPINCOUNT (see ``umdms._select_core``). The NLP solver is Ipopt's limited-memory quasi-Newton
    iteration; ``tol`` is both its overall and its constraint-violation tolerance, ``max_iter`` bounds
    the iterations of all attempts together (a fallback gets what is left).

    ``initial_guess``: "rigid" (the equilibrium motion, paper section 5) or "rigid-zero-velocity";
    ``warm_start``: a Solution over the same [t0, tf] whose nodes start the solve (interpolated if its N
    differs; checked before any work).
    ``newton_tol``, ``newton_max_iter`` (at most 1000): the integrator's Newton tolerance and iterations;
    the constraint values must be smooth well below ``tol`` for the steps to converge (a Newton
    tolerance of 1e-10 makes N = 320 need 25 iterations instead of 7).
    ``line_search``: "auto" (full steps, and Ipopt's filter line search from the same guess if they
    fail), "filter" (Ipopt's default globalization only) or "none" (full steps only).
    ``nlp_solver``: "ipopt"; "sqp": Ipopt's full-step iteration (same L-BFGS update, multiplier
    estimate, scaling and convergence test: the same iterates; its test also tries least-squares
    multipliers at a feasible iterate, which can stop it an iteration earlier) on a block-tridiagonal KKT solve in O(N),
    ~5× faster than Ipopt's own work at N = 80; where it fails (its linear algebra loses accuracy beyond
    N ≈ 640), Ipopt takes over; "auto" (default): "sqp", unless line_search="filter" or
    ``ipopt_options`` holds an option only Ipopt knows. ``ipopt_options`` are checked before any work
    (:func:`umdms.nlp.check_options`: names, types and Ipopt's documented ranges, values that crash
    Ipopt, and a probe start of Ipopt for what it refuses only when it starts); the SQP reads those it
    shares (``umdms._sqp.IPOPT_NAMES``, i.e. tol, constr_viol_tol, dual_inf_tol, max_iter, the
    acceptable_* stop, limited_memory_max_history and _max_skipping, nlp_scaling_max_gradient and
    _min_value, recalc_y_feas_tol, diverging_iterates_tol).
    ``hessian``: "limited-memory" (the L-BFGS matrix above), "gauss-newton" (the SQP with the objective's
    Gauss–Newton Hessian, exact for squared terms, without the stress term for strain energy, and no
    quasi-Newton pairs: ``umdms._sqp``), or "auto" (default): "gauss-newton" where the objective holds a
    strain-energy term and the SQP runs. The stiff curvatures of a beam's strain energy defeat L-BFGS
    (the flexible benchmark: n = 2 and 16 elements do not converge, n = 8 needs tol 1e-4 and 29
    iterations; Gauss–Newton: 4 to 9 iterations at tol 1e-6, docs/flexible.md §2). Ipopt, also as the
    fallback of a failed SQP, uses L-BFGS.
    ``integrator``: "generalized-alpha" (the paper's, second order); "radau-iia": M steps of the 3-stage
    Radau IIA collocation (cpp/include/umdms/radau.hpp: order 5 in the positions, 3 in the velocities,
    L-stable, so stiff beam modes are damped within a step; one step per interval tracks the three
    benchmarks 70–2900× better than five generalized-α steps at 0.5–1.4× their time, docs/validation.md
    §2.4; ρ∞ does not apply); or "extrapolated": each interval also with 2M steps of h/2 and the NLP on
    (4 F_{h/2} − F_h)/3, third order, exact Jacobian, three times the integration
    (``umdms._extrapolation``; the dense arrays are the 2M-step integration and ``settings["M"]`` says 2M).
    ``accuracy``: a true tracking error to reach, in output units (max over time of ‖y − y_d‖₂ of the
    inputs replayed open loop, :meth:`Solution.verify`). The solve is repeated with more steps per
    interval, each from the last one's nodes, until the replay meets it or M reaches ``max_M``
    (``umdms._accuracy``); ``settings["accuracy"]`` reports each round, and a request not met makes
    the result a failure that says so.

    Returns a :class:`Solution`; a failed solve has ``success = False`` and says why. Raises TypeError
    or ValueError for bad arguments, and ValueError when the trajectory leaves the workspace (no
    equilibrium configuration at some node) or N, M need more memory than the machine has.
    """
    (N, M, rho, tol, max_iter, options, nlp_solver, hessian, threads, newton_tol, newton_max_iter, progress,
     accuracy, max_M) = _checked_arguments(problem, N, M, rho_inf, threads, tol, max_iter, initial_guess, warm_start,
                                           progress, ipopt_options, newton_tol, newton_max_iter, line_search,
                                           nlp_solver, hessian, accuracy, max_M, integrator)
    extrapolated = integrator == "extrapolated"
    if accuracy is not None:
        return _accuracy.refine(
            lambda m, start: solve_dms(problem, N=N, M=m, rho_inf=rho, threads=threads, tol=tol, max_iter=max_iter,
                                       initial_guess=initial_guess, warm_start=start, progress=progress,
                                       ipopt_options=ipopt_options, newton_tol=newton_tol,
                                       newton_max_iter=newton_max_iter, line_search=line_search,
                                       nlp_solver=nlp_solver, hessian=hessian, integrator=integrator),
            M, accuracy, max_M, warm_start, progress, order=ORDERS[integrator])

    t_total = time.perf_counter()
    model = problem.model
    r, s, nx = model.nq, model.n_inputs, 2 * model.nq + model.n_inputs
    t_nodes = problem.t0 + (problem.tf - problem.t0) * np.arange(N + 1) / N

    t_guess = time.perf_counter()
    rigid = rigid_motion(problem, t_nodes)
    if warm_start is not None:
        x0 = _warm_start_x(warm_start, t_nodes)
    else:
        v0 = rigid.v if initial_guess == "rigid" else np.zeros_like(rigid.v)
        x0 = np.hstack([rigid.q, v0, rigid.u]).ravel()
    t_guess = time.perf_counter() - t_guess
    check_constraint_rank(model, x0[:r], "the initial guess")

    Y_nodes = problem.trajectory(t_nodes)
    terms = problem.objective_terms(N, rigid.q)

    def shooting_nlp(steps: int) -> Any:
        settings = _core.ShootingSettings(N=N, M=steps, t0=problem.t0, tf=problem.tf, rho_inf=rho, threads=threads,
                                          method=core_method(integrator),
                                          newton=_core.NewtonSettings(tol=newton_tol, max_iter=newton_max_iter))
        return _core.ShootingNLP(model.core, settings, Y_nodes, terms)

    nlp = ExtrapolatedNLP(shooting_nlp(M), shooting_nlp(2 * M)) if extrapolated else shooting_nlp(M)
    scheme = "Radau IIA (3 stages)" if integrator == "radau-iia" else f"rho_inf = {rho}"
    banner = (f"umdms DMS: N = {N}, M = {M}{f' and {2 * M} (extrapolated)' if extrapolated else ''}, "
              f"h = {nlp.step:.4g} s, {scheme}, threads = {threads}, "
              f"{nlp.n_variables} variables, {nlp.n_constraints} constraints, core {_core.build}")
    run = run_nlp(nlp, x0, N + 1, nx, problem.internal, r, tol, max_iter, options, progress, banner,
                  line_search, "umdms DMS", nlp_solver, threads,
                  nlp.objective_hessian if hessian == "gauss-newton" else None)
    success, message = run.status in (0, 1), run.message

    t_dense = time.perf_counter()
    nodes, steps, replay_error = node_and_step_values(nlp, problem, np.asarray(run.x), t_nodes, Y_nodes)
    if replay_error:
        success = False
        message += f"; replaying the solution failed: {replay_error}"
    t_dense = time.perf_counter() - t_dense
    settings = {"N": N, "M": 2 * M if extrapolated else M, "rho_inf": rho, "integrator": integrator,
                "threads": threads, "tol": tol, "max_iter": max_iter,
                "initial_guess": "warm_start" if warm_start is not None else initial_guess,
                "newton_tol": newton_tol, "newton_max_iter": newton_max_iter, "line_search": line_search,
                "hessian": hessian if run.nlp_solver == "sqp" else "limited-memory", "h": nlp.step, "t0": problem.t0,
                "tf": problem.tf, "initial_objective": float(nlp.objective(x0)[0])}
    if extrapolated:  # the O(h³) constraint drift the combination leaves at the nodes
        drift = max(float(np.abs(model.evaluate(q, what=("Phi",)).Phi).max(initial=0.0)) for q in nodes["q_nodes"])
        settings["extrapolation"] = {"M": M, "node_constraint_drift": drift}
    sol = nlp_solution(problem, "dms", run, nodes, steps, success, message, t_total, t_guess, t_dense, settings,
                       "umdms DMS", progress)
    sys.stdout.flush()
    return sol
