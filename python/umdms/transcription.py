"""Direct transcription (DT): the comparison method of paper section 9, on the same problem objects.

Every generalized-α step is a block of equality constraints of one sparse NLP (layout in
``cpp/include/umdms/transcription.hpp``): per step z_n = (q_n, v_n, v̇_n, a_n, λ_n, u_n). Same objective
as DMS (trapezoidal over the steps instead of the nodes), exact sparse Jacobian from C++, Ipopt with the
limited-memory Hessian, rigid-motion initial guess.
"""
from __future__ import annotations

import time
from typing import Any, Mapping, Optional

import numpy as np

from . import _core
from ._checks import flag, thread_count
from .integrator import check_constraint_rank
from .problem import InverseDynamicsProblem
from .nlp import check_size, check_solver_args, nlp_solution, resolve_nlp_solver, run_nlp
from .shooting import rigid_motion
from .solution import Solution

__all__ = ["solve_dt", "DT_IPOPT_OPTIONS", "dt_termination"]


def _start_multipliers(model: Any, q0: np.ndarray, v0: np.ndarray, t0: float, u0: np.ndarray) -> np.ndarray:
    """λ of the consistent start at (q0, v0) under u0: [M Bᵀ; B 0](v̇, λ) = (A u − g, −(∂(Bv)/∂q) v)."""
    s = _core.Stepper(model.core, _core.IntegrationSettings()).start(q0, v0, t0, u0)
    return np.asarray(s.lam)

# MUMPS's pivot threshold (Ipopt's default 1e-6) down to 1e-8 and kept there: the DT KKT matrix has a
# limited-memory (1,1) block with tiny curvature, and at 1e-6 MUMPS delays so many pivots that a
# factorization costs ~10× its fill (a DT solve 2–3× as long); Ipopt raising the threshold again when
# it suspects a bad solve (mumps_pivtolmax, default 0.1) costs another factor 1.3–2, with the same
# iterates (measured: docs/performance.md §6). No effect on DMS. Both are overridden by ipopt_options.
DT_IPOPT_OPTIONS = {"mumps_pivtol": 1e-8, "mumps_pivtolmax": 1e-8}


def dt_termination(tol: float, constr_viol_tol: float) -> dict[str, Any]:
    """Ipopt's "acceptable" stop for DT: two iterations in a row with the constraints still within
    ``constr_viol_tol``, the scaled optimality error within 10·tol and the unscaled dual
    infeasibility within Ipopt's normal bound (dual_inf_tol = 1). From about 360 steps on, DT's scaled
    dual infeasibility stalls at 1e-6–1e-5 while the objective has settled to 1e-9 relative: 540 steps
    then ran into the restoration phase after 22 iterations without reaching tol = 1e-6, and stop in 7
    iterations with this rule. The status says "Solved to acceptable level" whenever this rule, not
    ``tol``, ended the solve; ``ipopt_options={"acceptable_iter": 0}`` switches it off."""
    return {"acceptable_tol": 10.0 * tol, "acceptable_constr_viol_tol": constr_viol_tol,
            "acceptable_dual_inf_tol": 1.0, "acceptable_iter": 2}


def dt_node_width(model: Any, integrator: str = "generalized-alpha") -> int:
    """Variables per step of the DT NLP: q, v, v̇, a (r each), λ (m), u (s); with Radau IIA q, v, u and the
    step's stage values (two more positions and three multipliers, cpp/include/umdms/transcription.hpp)."""
    r, m, s = model.nq, model.n_constraints, model.n_inputs
    return (RADAU_STAGES + 1) * r + RADAU_STAGES * m + s if integrator == "radau-iia" else 4 * r + m + s


RADAU_STAGES = 3
DT_INTEGRATORS = ("generalized-alpha", "radau-iia")


def _radau_guess(problem: InverseDynamicsProblem, t: np.ndarray, rigid: Any, v: np.ndarray) -> np.ndarray:
    """The rigid motion at the steps (q, v, u) and at the stage times (Q_1, Q_2, Λ_1 … Λ_3) of each step;
    the last step's stage block zero, as its constraints fix it."""
    p = _core.RadauIIA(RADAU_STAGES)
    h = t[1] - t[0]
    stage_t = (t[:-1, None] + h * np.asarray(p.c)[None, :]).ravel()
    stages = rigid_motion(problem, stage_t)
    K, r, m = len(t) - 1, problem.model.nq, problem.model.n_constraints
    Q = stages.q.reshape(K, RADAU_STAGES, r)[:, :-1].reshape(K, -1)
    L = stages.lam.reshape(K, RADAU_STAGES, m).reshape(K, -1)
    block = np.vstack([np.hstack([Q, L]), np.zeros((1, Q.shape[1] + L.shape[1]))])
    return np.hstack([rigid.q, v, rigid.u, block]).ravel()


def solve_dt(problem: InverseDynamicsProblem, N: int = 240, rho_inf: float = 0.8, tol: float = 1e-6,
             max_iter: int = 200, initial_guess: str = "rigid", progress: bool = True,
             ipopt_options: Optional[Mapping[str, Any]] = None, line_search: str = "auto",
             nlp_solver: str = "auto", threads: Optional[int] = None,
             integrator: str = "generalized-alpha") -> Solution:
    """Feedforward inputs by direct transcription with N generalized-α steps (h = (tf − t0)/N), or with
    ``integrator="radau-iia"`` N steps of the 3-stage Radau IIA collocation, its stage values NLP variables
    (the same discrete equations as :func:`umdms.solve_dms` with N intervals of one Radau step).

    Compare with :func:`umdms.solve_dms` on the same time grid: DT with N steps against DMS with N/M
    intervals of M steps. Returns a :class:`Solution` (method "dt") whose node and dense arrays are the
    step values; a failed solve has ``success = False`` and Ipopt's message. Besides y(t_n) = y_d(t_n) at
    every step, the output rate at t0 is ẏ_d(t0), the one output condition that no step implies (without
    it the start's output velocity is free and the first inputs spike to absorb it). ``line_search`` and
    ``nlp_solver`` as for :func:`umdms.solve_dms` (default: the SQP with full steps; its KKT solve groups the
    constraints step by step, ``threads`` for its factorization, default all cores). Ipopt on DT walks a
    path that rounding changes: at 360 steps and ρ∞ = 0.8 it converges in 6 iterations with one build of
    the core and stalls at a dual infeasibility of 1e-2 for 40 with the other, from the second iterate on;
    the SQP takes 3 iterations with either. Besides ``tol``, the solve also ends at the acceptable level
    of :func:`dt_termination` (constraints still within tol; ``status`` 1, counted as success).
    """
    if not isinstance(problem, InverseDynamicsProblem):
        raise TypeError("problem must be a umdms.InverseDynamicsProblem")
    if not isinstance(integrator, str) or integrator not in DT_INTEGRATORS:
        raise ValueError(f"integrator must be one of {list(DT_INTEGRATORS)}, got {integrator!r}")
    radau = integrator == "radau-iia"
    model = problem.model
    check_constraint_rank(model, model.q_ref, "problem.model", y_d=problem.trajectory(problem.t0))
    N, _ = check_size(model, N, 1, "DT", width=dt_node_width(model, integrator), integrator=integrator)
    rho, tol, max_iter, options = check_solver_args(rho_inf, tol, max_iter, initial_guess, ipopt_options,
                                                    line_search, nlp_solver)
    nlp_solver = resolve_nlp_solver(nlp_solver, line_search, options)  # DT's own Ipopt options do not count
    threads = thread_count(threads)
    progress = flag(progress, "progress")

    t_total = time.perf_counter()
    model = problem.model
    r, m = model.nq, model.n_constraints
    t = problem.t0 + (problem.tf - problem.t0) * np.arange(N + 1) / N
    h = (problem.tf - problem.t0) / N

    t_guess = time.perf_counter()
    rigid = rigid_motion(problem, t)
    v = rigid.v if initial_guess == "rigid" else np.zeros_like(rigid.v)
    vdot = np.gradient(v, h, axis=0) if N > 1 else np.zeros_like(v)
    x0 = (_radau_guess(problem, t, rigid, v) if radau else
          np.hstack([rigid.q, v, vdot, vdot, rigid.lam, rigid.u]).ravel())
    t_guess = time.perf_counter() - t_guess
    check_constraint_rank(model, rigid.q[0], "the initial guess")

    Y, Yd, _ = problem.trajectory.evaluate(t)
    settings = _core.TranscriptionSettings(K=N, t0=problem.t0, tf=problem.tf, rho_inf=rho,
                                           method=integrator, stages=RADAU_STAGES)
    nlp = _core.TranscriptionNLP(model.core, settings, Y, problem.objective_terms(N, rigid.q), Yd[0])
    nz = nlp.variables_per_step
    scheme = f"Radau IIA ({RADAU_STAGES} stages)" if radau else f"rho_inf = {rho}"
    banner = (f"umdms DT: N = {N} steps, h = {h:.4g} s, {scheme}, {nlp.n_variables} variables, "
              f"{nlp.n_constraints} constraints, {nlp.n_nonzeros} Jacobian entries")
    # The rule follows the tolerances Ipopt will use, a "tol" in ipopt_options included.
    rule = dt_termination(float(options.get("tol", tol)), float(options.get("constr_viol_tol", tol)))
    settings = {**DT_IPOPT_OPTIONS, **rule, **options}
    run = run_nlp(nlp, x0, N + 1, nz, problem.internal, r, tol, max_iter, settings,
                  progress, banner, line_search, "umdms DT", nlp_solver, threads)
    Z = np.asarray(run.x).reshape(N + 1, nz)
    if radau:  # λ at t_{n+1} is the last stage's of step n; at t0 the consistent one of (q0, v0, u0)
        s_in = model.n_inputs
        q, vv, u = Z[:, :r], Z[:, r:2 * r], Z[:, 2 * r:2 * r + s_in]
        lam = np.empty((N + 1, m))
        lam[1:] = Z[:-1, nz - m:]
        lam[0] = _start_multipliers(model, q[0], vv[0], problem.t0, u[0])
    else:
        q, vv, lam, u = Z[:, :r], Z[:, r:2 * r], Z[:, 4 * r:4 * r + m], Z[:, 4 * r + m:]
    nodes = {"t_nodes": t, "q_nodes": q.copy(), "v_nodes": vv.copy(), "u_nodes": u.copy(), "y_desired_nodes": Y}
    steps = {"t": t, "q": q.copy(), "v": vv.copy(), "u": u.copy(), "lam": lam.copy(),
             "y": _core.outputs(model.core, q), "y_desired": Y}
    recorded = {"N": N, "M": 1, "rho_inf": rho, "integrator": integrator, "tol": tol, "max_iter": max_iter, "h": h,
                "initial_guess": initial_guess, "line_search": line_search, "t0": problem.t0, "tf": problem.tf,
                "initial_objective": float(nlp.objective(x0)[0]), "threads": threads}
    return nlp_solution(problem, "dt", run, nodes, steps, run.status in (0, 1), run.message, t_total, t_guess, 0.0,
                        recorded, "umdms DT", progress)
