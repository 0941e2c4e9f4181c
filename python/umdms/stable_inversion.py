"""Stable inversion: the reference for non-minimum-phase inversion (docs/theory.md §8.2, paper section 8).

The servo-constrained system (1–3) with y = y_d, unknowns q, λ, u, is solved on the time grid as one
boundary value problem. Discretization: the generalized-α formulas of direct transcription (the same
constraints as :func:`umdms.solve_dt`, second order). The discrete system leaves 2 n_z + 6 unknowns
free at t0 besides; they are fixed by

- the output rate and acceleration at t0: D v0 = ẏ_d(t0), D v̇0 + (∂(D v)/∂q) v0 = ÿ_d(t0);
- at t0, no component of the internal-dynamics state w = (Nᵀ(q − q_e), Nᵀ q̇) along the stable
  eigenvectors of the linearized zero dynamics at the initial rest configuration, and at tf none along
  the unstable ones at the final configuration (left eigenvectors ℓ: ℓᵀ w = 0).

The square system is solved by Newton with a sparse LU (Eigen) from the rigid motion.
"""
from __future__ import annotations

import time
from typing import Any, Optional

import numpy as np

from . import _core, _stable_inversion_shooting
from ._extrapolation import INTEGRATORS
from ._checks import finite_number, flag, newton_iterations, thread_count
from .integrator import check_constraint_rank
from .problem import InverseDynamicsProblem
from .nlp import check_size, check_solver_args
from .shooting import rigid_motion
from .solution import Solution
from .statics import zero_dynamics
from .transcription import dt_node_width

__all__ = ["solve_stable_inversion", "boundary_rows", "DISCRETIZATIONS"]

DISCRETIZATIONS = ("transcription", "shooting")


def _left_subspace(Az: np.ndarray, stable: bool) -> np.ndarray:
    """Real basis (rows) of the left eigenvectors of Az for Re λ < 0 (stable) or > 0."""
    lam, L = np.linalg.eig(Az.T)
    rows = []
    used = np.zeros(lam.size, dtype=bool)
    for i, l in enumerate(lam):
        if used[i] or (l.real < 0) != stable or abs(l.real) < 1e-9 * max(1.0, abs(l)):
            continue
        used[i] = True
        if abs(l.imag) > 1e-12 * max(1.0, abs(l)):
            j = int(np.argmin(np.abs(lam - np.conj(l)) + used * 1e300))
            used[j] = True
            rows += [L[:, i].real, L[:, i].imag]
        else:
            rows.append(L[:, i].real)
    return np.array(rows).reshape(len(rows), Az.shape[0])


def boundary_rows(model: Any, q_e: np.ndarray, stable: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows (Cq, Cv, rhs) with Cq q + Cv v = rhs: no component of the zero-dynamics state at q_e along its
    stable (``stable=True``) or unstable eigenvectors."""
    z = zero_dynamics(model, q_e)
    nz = z.N.shape[1]
    try:
        Minv = np.linalg.inv(z.Mz)
    except np.linalg.LinAlgError:
        raise ValueError("stable inversion: the zero dynamics have a singular mass matrix (Wᵀ M N)") from None
    Az = np.block([[np.zeros((nz, nz)), np.eye(nz)], [-Minv @ z.Kz, -Minv @ z.Cz]])
    ell = _left_subspace(Az, stable)
    Cq, Cv = ell[:, :nz] @ z.N.T, ell[:, nz:] @ z.N.T
    return Cq, Cv, Cq @ q_e


def _output_acceleration_row(model: Any, q0, v0, vd0, ydd0):
    """ÿ(t0) − ÿ_d(t0) = D v̇0 + (∂(D v)/∂q) v0 − ÿ_d; the rate row D v0 − ẏ_d is the transcription's own."""
    ev = model.evaluate(q0, v0, what=("D", "dDv_dq"))
    return ev.D @ vd0 + ev.dDv_dq @ v0 - ydd0


def solve_stable_inversion(problem: InverseDynamicsProblem, N: int = 240, rho_inf: float = 0.8,
                           tol: Optional[float] = None, max_iter: int = 30, progress: bool = True, *,
                           discretization: str = "transcription", M: int = 5, threads: Optional[int] = None,
                           newton_tol: float = 1e-12, newton_max_iter: int = 25,
                           integrator: str = "generalized-alpha") -> Solution:
    """Stable inverse of the problem's model and trajectory (the objective is not used).

    ``discretization``: "transcription" (default): N steps of the direct transcription's
    generalized-α formulas, the boundary rows from the continuous zero dynamics (this module's
    docstring), Newton to |F|∞ ≤ tol (default 1e-9). "shooting": N intervals of M steps of the DMS
    constraints, the boundary rows set only for the modes the step resolves
    (:mod:`umdms._stable_inversion_shooting`), Newton to a scaled |F|∞ ≤ tol (default 1e-8), the
    intervals integrated in parallel on ``threads`` with the integrator's ``newton_tol`` and
    ``newton_max_iter`` and ``integrator`` (as in :func:`umdms.solve_dms`). Models with beams need "shooting": their stiff
    modes make the transcription's Newton matrix singular to working precision (docs/flexible.md §4).

    Returns a :class:`Solution` (method "si"); ``success`` is False with a message if Newton does not
    converge in ``max_iter`` iterations.
    """
    if not isinstance(problem, InverseDynamicsProblem):
        raise TypeError("problem must be a umdms.InverseDynamicsProblem")
    if not isinstance(discretization, str) or discretization not in DISCRETIZATIONS:
        raise ValueError(f"discretization must be one of {list(DISCRETIZATIONS)}, got {discretization!r}")
    check_constraint_rank(problem.model, problem.model.q_ref, "problem.model", y_d=problem.trajectory(problem.t0))
    if not isinstance(integrator, str) or integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {list(INTEGRATORS)}, got {integrator!r}")
    if integrator != "generalized-alpha" and discretization != "shooting":
        raise ValueError(f"integrator={integrator!r} needs discretization='shooting'")
    if discretization == "shooting":
        N, M = check_size(problem.model, N, M, integrator=integrator)
        if integrator == "extrapolated":
            check_size(problem.model, N, 2 * M)
        rho, tol, max_iter, _ = check_solver_args(rho_inf, 1e-8 if tol is None else tol, max_iter, "rigid", None)
        newton_tol = finite_number(newton_tol, "newton_tol")
        if newton_tol <= 0:
            raise ValueError("newton_tol must be > 0")
        return _stable_inversion_shooting.solve(problem, N, M, rho, tol, max_iter, flag(progress, "progress"),
                                                thread_count(threads), newton_tol,
                                                newton_iterations(newton_max_iter, "newton_max_iter"), integrator)
    tol = 1e-9 if tol is None else tol
    N, _ = check_size(problem.model, N, 1, "stable inversion", width=dt_node_width(problem.model))  # DT's NLP
    rho, tol, max_iter, _ = check_solver_args(rho_inf, tol, max_iter, "rigid", None)
    progress = flag(progress, "progress")
    t_total = time.perf_counter()
    model = problem.model
    r, m, s = model.nq, model.n_constraints, model.n_inputs
    t = problem.t0 + (problem.tf - problem.t0) * np.arange(N + 1) / N
    h = t[1] - t[0]
    rigid = rigid_motion(problem, t)
    check_constraint_rank(model, rigid.q[0], "the initial guess")
    Y, Yd, Ydd = problem.trajectory.evaluate(t)
    settings = _core.TranscriptionSettings(K=N, t0=problem.t0, tf=problem.tf, rho_inf=rho)
    nlp = _core.TranscriptionNLP(model.core, settings, Y, [], Yd[0])  # with ẏ(t0)
    nz, n = nlp.variables_per_step, nlp.n_variables
    bc0 = boundary_rows(model, rigid.q[0], stable=True)
    bcf = boundary_rows(model, rigid.q[-1], stable=False)
    n_bc = bc0[0].shape[0] + bcf[0].shape[0]
    if nlp.n_constraints + s + n_bc != n:
        raise ValueError(f"stable inversion: {bc0[0].shape[0]} stable poles at t0 and {bcf[0].shape[0]} unstable "
                         f"at tf do not close the system ({nlp.n_variables - nlp.n_constraints - s} conditions "
                         "needed); the zero dynamics must be hyperbolic at both ends")
    rows_dt, cols_dt = nlp.jacobian_structure()
    vdot = np.gradient(rigid.v, h, axis=0) if N > 1 else np.zeros_like(rigid.v)
    x = np.hstack([rigid.q, rigid.v, vdot, vdot, rigid.lam, rigid.u]).ravel()
    K = N * nz  # first variable of the last step
    i_q0, i_v0, i_vd0 = np.arange(r), r + np.arange(r), 2 * r + np.arange(r)

    def residual(xx):
        out = nlp.evaluate(xx, True)
        extra = _output_acceleration_row(model, xx[i_q0], xx[i_v0], xx[i_vd0], Ydd[0])
        b0 = bc0[0] @ xx[i_q0] + bc0[1] @ xx[i_v0] - bc0[2]
        bf = bcf[0] @ xx[K + np.arange(r)] + bcf[1] @ xx[K + r + np.arange(r)] - bcf[2]
        return np.concatenate([out["c"], extra, b0, bf]), out

    history = []
    F, out = residual(x)
    status, message = -1, f"Newton did not reach |F| <= {tol:g} in {max_iter} iterations"
    for it in range(max_iter + 1):
        err = float(np.max(np.abs(F)))
        history.append({"iteration": it, "objective": 0.0, "inf_pr": err, "inf_du": 0.0,
                        "time": time.perf_counter() - t_total})
        if progress:
            print(f"umdms SI: iteration {it:3d}  |F| = {err:.3e}", flush=True)
        if not np.isfinite(err):
            status, message = -13, "non-finite residual"
            break
        if err <= tol:
            status, message = 0, "converged"
            break
        if it == max_iter:
            break
        # Jacobian: DT triplets (the output rate row at t0 among them), then the s output acceleration
        # rows (central differences over q0, v0, v̇0), then BCs.
        cols_x = np.concatenate([i_q0, i_v0, i_vd0])
        E = np.zeros((s, cols_x.size))
        for j, c in enumerate(cols_x):
            d = 1e-7 * max(1.0, abs(x[c]))
            xp, xm = x[[i_q0, i_v0, i_vd0]].copy(), x[[i_q0, i_v0, i_vd0]].copy()
            xp.flat[j] += d
            xm.flat[j] -= d
            E[:, j] = (_output_acceleration_row(model, *xp, Ydd[0]) - _output_acceleration_row(model, *xm, Ydd[0])) / (2 * d)
        m_dt = nlp.n_constraints
        er, ec = np.nonzero(E)
        B0 = np.hstack([bc0[0], bc0[1]])
        Bf = np.hstack([bcf[0], bcf[1]])
        b0r, b0c = np.nonzero(np.ones_like(B0))
        bfr, bfc = np.nonzero(np.ones_like(Bf))
        rows = np.concatenate([rows_dt, m_dt + er, m_dt + s + b0r, m_dt + s + bc0[0].shape[0] + bfr])
        cols = np.concatenate([cols_dt, cols_x[ec], b0c, K + bfc])
        vals = np.concatenate([out["jac"], E[er, ec], B0[b0r, b0c], Bf[bfr, bfc]])
        try:
            dx = _core.sparse_solve(n, rows.astype(np.int32), cols.astype(np.int32), vals, -F)
        except ValueError as exc:
            status, message = -3, f"Newton step failed: {exc}"
            break
        step = 1.0
        for _ in range(20):  # backtracking on the residual
            F_try, out_try = residual(x + step * dx)
            if np.all(np.isfinite(F_try)) and np.max(np.abs(F_try)) < err:
                break
            step *= 0.5
        x, F, out = x + step * dx, F_try, out_try
    Z = x.reshape(N + 1, nz)
    q, v, lam, u = Z[:, :r], Z[:, r:2 * r], Z[:, 4 * r:4 * r + m], Z[:, 4 * r + m:]
    total = time.perf_counter() - t_total
    sol = Solution(model=model, method="si", t_nodes=t, q_nodes=q.copy(), v_nodes=v.copy(), u_nodes=u.copy(), t=t,
                   q=q.copy(), v=v.copy(), u=u.copy(), lam=lam.copy(), y=_core.outputs(model.core, q), y_desired=Y,
                   y_desired_nodes=Y, internal_coefficients=problem.internal, internal_name=problem.internal_name,
                   success=status == 0, status=status, message=message, iterations=len(history) - 1,
                   objective=float("nan"), history=history, timings={"total": total},
                   settings={"N": N, "M": 1, "rho_inf": rho, "tol": tol, "max_iter": max_iter, "h": h,
                             "discretization": "transcription",
                             "t0": problem.t0, "tf": problem.tf})
    sol.trajectory = problem.trajectory
    if progress:
        print(f"umdms SI: {'success' if sol.success else 'FAILED'} ({message}), {total:.3f} s", flush=True)
    return sol
