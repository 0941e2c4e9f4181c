"""Stable inversion on the shooting discretization (docs/theory.md §8.3): the servo-constrained system
y = y_d as the square system of the DMS constraints (interval maps, outputs at the nodes, kinematics
at t0) closed by boundary rows instead of an objective.

The DMS constraints leave 2(r − m) node values free: 2 n_z along the zero dynamics and 2 n_y output
rates. They are fixed by

- the output rate at both ends: D(q) v = ẏ_d at t0 and at tf;
- at tf, no component of the zero-dynamics state w = (Nᵀ(q − q_e), Nᵀ v) along the *resolved unstable*
  modes (poles with Re λ > 0 and h |λ| ≤ 1, h the step), left eigenvectors of the pencil
  ([0 I; −K_z −C_z], diag(I, M_z)) at the final configuration;
- at t0, w in the span of those modes' right eigenvectors at the initial configuration (an
  orthonormal complement of that span gives the rows): every other mode starts at zero.

Why the resolution test and not the sign alone: the scheme does not follow a mode with h |λ| > 1 as the
continuous equations do (for ẍ = λ²x at h λ = 5 its growth per step is 2.2, not e⁵ = 148), and on the
flexible benchmark boundary rows at tf for all the unstable poles the scheme propagates as unstable
(h |λ| up to ~50) made Newton diverge, while starting those with h |λ| > 3 at zero, as DMS's
rigid-motion start does, reproduces DMS's inputs to 1e-6: the motion barely excites these stiff modes.
What cannot be fixed that way is the slowest unstable pole, the non-minimum-phase zero the inversion
is about; a grid that does not resolve it, or that puts an unstable pole between h |λ| = 1 and 3, is
refused (ValueError naming the step it needs). On a rigid model every pole is resolved at the usual
steps.

Only the rows touch the nodes at t0 and tf; the rest is the DMS NLP, so the Jacobian is exact and
sparse, and Newton (sparse LU, backtracking on the scaled residual) solves it from the rigid motion.
"""
from __future__ import annotations

import time
from typing import Any

import numpy as np
import scipy.linalg as sla

from . import _core
from ._extrapolation import ExtrapolatedNLP, core_method
from .problem import InverseDynamicsProblem
from .shooting import node_and_step_values, rigid_motion
from .solution import Solution
from .statics import zero_dynamics

__all__ = ["solve", "boundary_rows"]

# A pole is resolved by the step h where h |λ| ≤ 1: generalized-α's root of ẍ = λ² x then approximates
# e^{hλ} to 11 % (ρ∞ = 0.8; at h λ = 0.75 to 4 %). An unstable pole beyond STIFF is taken as a stiff
# mode that the motion barely excites (the strip's 1020 1/s and faster at h = 5 ms: its start at zero
# gives DMS's inputs to 1e-6) and starts at zero; one between the two is refused, and so is a slowest
# unstable pole that is not resolved: that is the non-minimum-phase zero the inversion is about, and
# fixing it at t0 gives the causal inverse (inputs 50 times too large at h = 12.5 ms on the flexible
# benchmark) with no sign of failure.
RESOLVED, STIFF = 1.0, 3.0


def _real_basis(vectors: np.ndarray) -> np.ndarray:
    """An orthonormal real basis (columns) of the span of the real and imaginary parts of ``vectors``."""
    if vectors.shape[1] == 0:
        return np.zeros((vectors.shape[0], 0))
    parts = np.column_stack([vectors.real, vectors.imag])
    Q, R, _ = sla.qr(parts, mode="economic", pivoting=True)
    rank = int((np.abs(np.diag(R)) > 1e-10 * abs(R[0, 0])).sum())
    return Q[:, :rank]


def boundary_rows(model: Any, q_start: np.ndarray, q_end: np.ndarray, h: float) -> tuple[tuple, tuple, np.ndarray]:
    """((Cq, Cv, q_e) at t0, (Cq, Cv, q_e) at tf, the resolved unstable poles at t0): rows C_q (q − q_e) +
    C_v v = 0 as the module's docstring sets them (zero dynamics at the rest configurations near
    q_start and q_end). ValueError where a resolved pole lies on the imaginary axis (an undamped zero:
    stable inversion is not defined), where the slowest unstable pole is not resolved or an unstable
    pole lies between RESOLVED and STIFF (the step needed is named), or where the two ends do not have
    the same number of resolved unstable poles (the rows would not close the system). Unresolved poles on the axis (a beam's stiff
    shear-rotation modes) start at zero with the rest."""
    ends = []
    for q in (q_start, q_end):
        z = zero_dynamics(model, q)
        nz = z.N.shape[1]
        A = np.block([[np.zeros((nz, nz)), np.eye(nz)], [-z.Kz, -z.Cz]])
        B = sla.block_diag(np.eye(nz), z.Mz)
        lam, left, right = sla.eig(A, B, left=True, right=True)
        on_axis = (np.abs(lam.real) <= 1e-9 * np.abs(lam)) & (np.abs(lam) > 0) & (h * np.abs(lam) <= RESOLVED)
        if on_axis.any():
            raise ValueError(f"stable inversion: the zero dynamics at q = {np.round(q, 6).tolist()[:6]}… have poles "
                             f"on the imaginary axis that the step resolves ({lam[on_axis][:4]}): no solution is "
                             "bounded both ways; add damping")
        unstable = (lam.real > 1e-9 * np.abs(lam)) & np.isfinite(lam)
        resolved = unstable & (h * np.abs(lam) <= RESOLVED)
        slowest = np.abs(lam[unstable]).min() if unstable.any() else 0.0
        between = unstable & (h * np.abs(lam) > RESOLVED) & (h * np.abs(lam) <= STIFF)
        if h * slowest > RESOLVED or between.any():
            p = slowest if h * slowest > RESOLVED else np.abs(lam[between]).min()
            raise ValueError(f"stable inversion: the step h = {h:.3g} s does not resolve the unstable "
                             f"zero-dynamics pole {p:.4g} 1/s (h|λ| = {h * p:.2f}; its boundary condition "
                             f"needs h|λ| <= {RESOLVED:g}, stiff modes start beyond {STIFF:g}): take h <= "
                             f"{RESOLVED / p:.3g} s (a larger N or M)")
        ends.append((z, nz, lam, left, right, B, resolved))
    (z0, nz, lam0, _, right0, _, res0), (zf, _, lamf, leftf, _, Bf, resf) = ends
    if res0.sum() != resf.sum():
        raise ValueError(f"stable inversion: {int(res0.sum())} resolved unstable poles at t0 and "
                         f"{int(resf.sum())} at tf; the rows would not close the system")
    R0 = sla.null_space(_real_basis(right0[:, res0]).T).T  # w(t0) in the span of the resolved unstable modes
    Rf = _real_basis((leftf[:, resf].conj().T @ Bf).T).T    # no component along them at tf
    return ((R0[:, :nz] @ z0.N.T, R0[:, nz:] @ z0.N.T, z0.q), (Rf[:, :nz] @ zf.N.T, Rf[:, nz:] @ zf.N.T, zf.q),
            lam0[res0])


def solve(problem: InverseDynamicsProblem, N: int, M: int, rho: float, tol: float, max_iter: int, progress: bool,
          threads: int, newton_tol: float, newton_max_iter: int, integrator: str = "generalized-alpha") -> Solution:
    """The checked arguments of :func:`umdms.solve_stable_inversion` with discretization="shooting"."""
    t_total = time.perf_counter()
    model = problem.model
    r, s = model.nq, model.n_inputs
    nx = 2 * r + s
    t_nodes = problem.t0 + (problem.tf - problem.t0) * np.arange(N + 1) / N
    rigid = rigid_motion(problem, t_nodes)
    x = np.hstack([rigid.q, rigid.v, rigid.u]).ravel()
    _, Yd, _ = problem.trajectory.evaluate(t_nodes[[0, -1]])
    Y_nodes = problem.trajectory(t_nodes)
    def shooting_nlp(steps: int) -> Any:
        settings = _core.ShootingSettings(N=N, M=steps, t0=problem.t0, tf=problem.tf, rho_inf=rho, threads=threads,
                                          method=core_method(integrator),
                                          newton=_core.NewtonSettings(tol=newton_tol, max_iter=newton_max_iter))
        return _core.ShootingNLP(model.core, settings, Y_nodes, [])

    nlp = ExtrapolatedNLP(shooting_nlp(M), shooting_nlp(2 * M)) if integrator == "extrapolated" else shooting_nlp(M)
    # the resolution test on the coarse step where the maps are extrapolated: the conservative one
    bc0, bcf, resolved = boundary_rows(model, rigid.q[0], rigid.q[-1], (problem.tf - problem.t0) / (N * M))
    n, n_c = nlp.n_variables, nlp.n_constraints
    n_rows = n_c + bc0[0].shape[0] + bcf[0].shape[0] + 2 * model.n_outputs
    if n_rows != n:
        raise ValueError(f"stable inversion: the boundary rows do not close the shooting system ({n_rows} "
                         f"equations, {n} unknowns); the zero dynamics must be hyperbolic in their resolved poles")
    rows_nlp, cols_nlp = (np.asarray(a, dtype=np.int64) for a in nlp.jacobian_structure())

    def residual(xx: np.ndarray, with_jacobian: bool) -> tuple[dict, np.ndarray, Any]:
        """F(x) (n) and, with_jacobian, its triplets: the NLP's, then the end rows."""
        out = nlp.evaluate(xx, with_jacobian)
        if not out["ok"]:
            return out, np.full(n, np.nan), None
        X = xx.reshape(N + 1, nx)
        values, er, ec, ev, row = [np.asarray(out["c"])], [], [], [], n_c
        for k, (Cq, Cv, q_e), yd in ((0, bc0, Yd[0]), (N, bcf, Yd[1])):
            q, v = X[k, :r], X[k, r:2 * r]
            e = model.evaluate(q, v, what=("D", "dDv_dq"))
            for value, Jq, Jv in ((Cq @ (q - q_e) + Cv @ v, Cq, Cv), (e.D @ v - yd, e.dDv_dq, e.D)):
                values.append(value)
                if with_jacobian:
                    J = np.hstack([Jq, Jv])
                    i, j = np.nonzero(J)
                    er.append(row + i), ec.append(k * nx + j), ev.append(J[i, j])
                row += len(value)
        F = np.concatenate(values)
        if not with_jacobian:
            return out, F, None
        return out, F, (np.concatenate([rows_nlp, *er]).astype(np.int32),
                        np.concatenate([cols_nlp, *ec]).astype(np.int32), np.concatenate([out["jac"], *ev]))

    out, F, J = residual(x, True)
    history, status = [], -1
    message = f"Newton did not reach a scaled |F| <= {tol:g} in {max_iter} iterations"
    if J is None:
        status, message, max_iter = -13, f"the rigid-motion start cannot be integrated: {out['message']}", -1
    else:  # Ipopt's gradient-based row scaling at the start: the test is on the scaled residual, as DMS's
        row_max = np.zeros(n)
        np.maximum.at(row_max, J[0], np.abs(J[2]))
        scale = np.minimum(1.0, 100.0 / np.maximum(row_max, 1e-300))
    for it in range(max_iter + 1):
        err = float(np.max(np.abs(scale * F)))
        history.append({"iteration": it, "objective": 0.0, "inf_pr": err, "inf_du": 0.0,
                        "time": time.perf_counter() - t_total})
        if progress:
            print(f"umdms SI (shooting): iteration {it:3d}  scaled |F| = {err:.3e}", flush=True)
        if err <= tol:
            status, message = 0, "converged"
            break
        if it == max_iter:
            break
        try:
            dx = _core.sparse_solve(n, *J, -F)
        except ValueError as exc:
            status, message = -3, f"Newton step failed: {exc}"
            break
        for _ in range(11):  # backtracking on the scaled residual; an interval that fails halves too
            out_try, F_try, _ = residual(x + dx, False)
            if np.all(np.isfinite(F_try)) and np.max(np.abs(scale * F_try)) < err:
                break
            dx *= 0.5
        else:
            status, message = -2, (f"no step along the Newton direction reduces the scaled |F| = {err:.2e}"
                                   + (" (near the interval integrations' rounding: a tol below it cannot be met)"
                                      if err < 1e-6 else ""))
            break
        x = x + dx
        out, F, J = residual(x, True)
        if J is None:
            status, message = -13, f"the Jacobian cannot be evaluated at iteration {it + 1}: {out['message']}"
            break
    nodes, steps, replay_error = node_and_step_values(nlp, problem, x, t_nodes, Y_nodes)
    if replay_error:
        status, message = (status if status != 0 else -13), f"{message}; replaying the solution failed: {replay_error}"
    total = time.perf_counter() - t_total
    sol = Solution(model=model, method="si", **nodes, **steps, internal_coefficients=problem.internal,
                   internal_name=problem.internal_name, success=status == 0, status=status, message=message,
                   iterations=max(len(history) - 1, 0), objective=float("nan"), history=history, timings={"total": total},
                   settings={"N": N, "M": 2 * M if integrator == "extrapolated" else M, "integrator": integrator,
                             "rho_inf": rho, "tol": tol, "max_iter": max_iter, "h": nlp.step,
                             "t0": problem.t0, "tf": problem.tf, "discretization": "shooting", "threads": threads,
                             "newton_tol": newton_tol, "newton_max_iter": newton_max_iter,
                             "resolved_unstable_poles": [[float(p.real), float(p.imag)] for p in resolved]})
    sol.trajectory = problem.trajectory
    if progress:
        print(f"umdms SI (shooting): {'success' if sol.success else 'FAILED'} ({message}), {total:.3f} s", flush=True)
    return sol
