"""A full-step SQP for min f(x) s.t. c(x) = 0 (no bounds) with a limited-memory BFGS Hessian: what Ipopt
does on these NLPs with ``accept_every_trial_step`` (same update, same multiplier re-estimate, the same
iterates to rounding), on a KKT solve that knows the problem has no inequalities.

Why: on the DMS NLP Ipopt's own work (MUMPS on the (n + m)² augmented system, once per iteration, and
up to 2·history back-solves) is two thirds of a solve at N = 80. Here each iteration costs one
block-tridiagonal Cholesky of the row-scaled J Jᵀ and a few refined solves
(:class:`umdms._core.EqualityKKT`): about a fifth of Ipopt's KKT work at N = 80, and O(N)
(measured: docs/performance.md §6).

The L-BFGS matrix is Ipopt's: B₀ = σ I with σ = sᵀy/sᵀs of the newest pair (1 before the first),
y = ∇ₓL(x⁺, λ⁺) − ∇ₓL(x, λ⁺), pairs with sᵀy ≤ √ε ‖s‖‖y‖ skipped. As Ipopt's ``recalc_y`` does for
limited-memory runs, the multipliers of a new iterate are re-estimated by least squares once its scaled
‖c‖₁ < 1e-6, before the pair is formed. The NLP is scaled as Ipopt's default gradient-based scaling
does (objective and each constraint by min(1, 100/‖gradient‖∞) at x0); the scaled problem is what the
iteration sees, and the convergence
test is Ipopt's: scaled ‖c‖∞ ≤ tol and scaled ‖∇ₓL‖∞ / s_d ≤ tol (s_d = max(100, ‖λ‖₁/m)/100), the
unscaled ‖c‖∞ ≤ constr_viol_tol and ‖∇ₓL‖∞ ≤ dual_inf_tol. The progress callback gets the scaled
violation and dual infeasibility, as from Ipopt. One test is ours (``least_squares_test``, on by
default): an iterate that passes the primal tests but not the dual one is tested again with its
least-squares multipliers, which do not enter the iteration; it can only stop a solve earlier than
Ipopt would (N = 40, M = 5, ρ∞ = 0.5: after 3 iterations instead of 4). Ipopt's acceptable stop (status 1: 15 iterates in a
row within the acceptable tolerances), its reset of the memory after 2 skipped updates and its
divergence test are here too.

There is no globalization beyond halving a step whose evaluation fails: callers fall back to Ipopt's
filter line search when this returns a failure.

With ``hessian`` (the objective's Gauss–Newton Hessian, block-diagonal over the NLP's nodes) the
iteration is a Gauss–Newton SQP instead: B = H(x) + σ I (σ = GAUSS_NEWTON_SIGMA times H's largest
diagonal entry) at every iterate, no quasi-Newton pairs. Why: a strain-energy objective has
curvatures that differ by EA L²/EI ≈ 2e5 per element, which a few L-BFGS pairs on σ I cannot
represent (docs/flexible.md §2); the constraint curvature it neglects is small where the objective
measures a deformation that the constraints nearly fix. The KKT solve stays the range-space one, in the variables x̃ = Lᵀ x of the
per-node Cholesky factor L Lᵀ = B (:class:`_NodeMetric`), where B is the identity.
"""
from __future__ import annotations

import math
from typing import Any, Callable, Mapping, Optional

import numpy as np

from . import _core
from ._checks import positive_int
from ._ipopt_options import STATUS, check_value

__all__ = ["solve", "check_options", "DEFAULTS"]

DEFAULTS = {"tol": 1e-8, "constr_viol_tol": 1e-4, "dual_inf_tol": 1.0, "max_iter": 100,
            "acceptable_tol": 1e-6, "acceptable_iter": 15, "acceptable_constr_viol_tol": 1e-2,
            "acceptable_dual_inf_tol": 1e10, "limited_memory_max_history": 6, "limited_memory_max_skipping": 2,
            "nlp_scaling_max_gradient": 100.0, "nlp_scaling_min_value": 1e-8, "recalc_y_feas_tol": 1e-6,
            "diverging_iterates_tol": 1e20, "refine": 10, "max_step_halvings": 10, "least_squares_test": 1}
# The options above that are Ipopt's too (same meaning); the last three are ours.
_OURS = ("refine", "max_step_halvings", "least_squares_test")
IPOPT_NAMES = tuple(k for k in DEFAULTS if k not in _OURS)
# The least and greatest value of each of ours (Ipopt's are checked as Ipopt documents them).
_OUR_RANGE = {"refine": (0, None), "max_step_halvings": (0, None), "least_squares_test": (0, 1)}
# The regularization of the Gauss–Newton Hessian, relative to its largest diagonal entry: B = H + σ I
# must be positive definite for the range-space KKT solve, and σ is the curvature given to directions
# the objective does not see (velocities, inputs). Relative, because the multipliers, and with them the
# constraint curvature that σ stands in for, scale with the objective as H does (a weight of 1e4 on the
# strain energy with an absolute σ made B singular to working precision). On the flexible benchmark
# (largest diagonal 1e7 at n = 8) an absolute σ from 1e-8 to 1e-3 converged in 4–11 iterations, 1e-1 in
# 56; this is 1e-6 there. Where B or J̃ cannot be factored, σ grows 100-fold, up to three times.
GAUSS_NEWTON_SIGMA = 1e-13
_MESSAGES = STATUS  # the same statuses, worded as Ipopt words them
# Status −3 has two causes here: the KKT solve failed (Ipopt's linear algebra may still succeed), or
# the iteration reached points where the NLP cannot be evaluated (Ipopt's full steps would retrace
# them); where it is the second, the message holds this (run_nlp then skips Ipopt's full steps).
EVALUATION_FAILED = "The NLP evaluation failed along the step."


class _Memory:
    """The newest limited-memory pairs (s, y) and the compact form B = σI − W C Wᵀ."""

    def __init__(self, n: int, history: int, max_skipping: int) -> None:
        self.n, self.history, self.max_skipping = n, history, max_skipping
        self.reset()

    def reset(self) -> None:
        self.S, self.Y, self.sigma, self.skipped = [], [], 1.0, 0

    def update(self, s: np.ndarray, y: np.ndarray) -> bool:
        """Adds the pair unless it is too small or not curved enough; after max_skipping skips in a row
        the memory starts again (Ipopt's rule)."""
        eps = np.finfo(float).eps
        sy = float(s @ y)
        if float(np.abs(s).max()) < 100 * eps or not sy > math.sqrt(eps * float(s @ s) * float(y @ y)):
            self.skipped += 1
            if self.skipped >= self.max_skipping:
                self.reset()
            return False
        self.skipped = 0
        self.S.append(s)
        self.Y.append(y)
        if len(self.S) > self.history:
            self.S.pop(0)
            self.Y.pop(0)
        self.sigma = min(max(sy / float(s @ s), 1e-8), 1e8)
        return True

    def compact(self) -> tuple[float, np.ndarray, np.ndarray]:
        if not self.S:
            return self.sigma, np.zeros((self.n, 0)), np.zeros((0, 0))
        S, Y = np.column_stack(self.S), np.column_stack(self.Y)
        SY = S.T @ Y
        L = np.tril(SY, -1)
        C_inv = np.block([[self.sigma * S.T @ S, L], [L.T, -np.diag(np.diag(SY))]])
        return self.sigma, np.hstack([self.sigma * S, Y]), C_inv


class _NodeMetric:
    """The change of variables x = P x̃, P = L⁻ᵀ block-diagonal over the nodes (B = L Lᵀ per node), that
    turns the KKT system with B = H + σ I into one with the identity: J̃ = J P, g̃ = Pᵀ g, dx = P dx̃.
    Only the coordinates where some node's H has an entry (``active``) get a dense block; the others
    scale by 1/√σ. J̃'s pattern: J's entries in inactive columns, and every (row, active column) of a
    node whose active columns the row touches."""

    def __init__(self, m: int, rows: np.ndarray, cols: np.ndarray, n_nodes: int, block: int,
                 active: np.ndarray) -> None:
        self.nb, self.nx = n_nodes, block
        self.active = np.flatnonzero(active)
        na = len(self.active)
        position = np.full(block, -1)
        position[self.active] = np.arange(na)
        node, local = np.divmod(cols, block)
        self.dense_t = np.flatnonzero(position[local] >= 0)  # J triplets in active columns
        self.sparse_t = np.flatnonzero(position[local] < 0)
        # per node, the rows touching its active columns, numbered 0 … R_k − 1
        key = node[self.dense_t] * (m + 1) + rows[self.dense_t]
        uniq, inverse = np.unique(key, return_inverse=True)
        u_node, u_row = np.divmod(uniq, m + 1)
        first = np.searchsorted(u_node, np.arange(n_nodes))
        row_pos = np.arange(len(uniq)) - first[u_node]
        self.R = int(row_pos.max()) + 1 if len(uniq) else 0
        self.t_node, self.t_row, self.t_col = node[self.dense_t], row_pos[inverse], position[local[self.dense_t]]
        self.u_node, self.u_pos = u_node, row_pos
        self.rows = np.concatenate([rows[self.sparse_t], np.repeat(u_row, na)]).astype(np.int32)
        self.cols = np.concatenate([cols[self.sparse_t],
                                    (u_node[:, None] * block + self.active[None, :]).ravel()]).astype(np.int32)
        self.P = np.zeros((n_nodes, na, na))
        self.p_diag = 1.0

    def update(self, H: np.ndarray, sigma: float) -> bool:
        """P from the node blocks H (n_nodes, block, block) and σ; False where some H + σ I is not
        positive definite."""
        A = H[:, self.active[:, None], self.active[None, :]] + sigma * np.eye(len(self.active))
        try:
            L = np.linalg.cholesky(A)
        except np.linalg.LinAlgError:
            return False
        self.P = np.linalg.inv(L).transpose(0, 2, 1)  # L⁻ᵀ, per node
        self.p_diag = 1.0 / math.sqrt(sigma)
        return True

    def jacobian(self, jac: np.ndarray) -> np.ndarray:
        """The values of J̃ = J P in the pattern (rows, cols)."""
        D = np.zeros((self.nb, self.R, len(self.active)))
        np.add.at(D, (self.t_node, self.t_row, self.t_col), jac[self.dense_t])
        dense = np.matmul(D, self.P)[self.u_node, self.u_pos]
        return np.concatenate([jac[self.sparse_t] * self.p_diag, dense.ravel()])

    def transpose_times(self, g: np.ndarray) -> np.ndarray:  # Pᵀ g
        G = g.reshape(self.nb, self.nx) * self.p_diag
        G[:, self.active] = np.einsum("kij,ki->kj", self.P, g.reshape(self.nb, self.nx)[:, self.active])
        return G.ravel()

    def times(self, d: np.ndarray) -> np.ndarray:  # P d
        X = d.reshape(self.nb, self.nx) * self.p_diag
        X[:, self.active] = np.einsum("kij,kj->ki", self.P, d.reshape(self.nb, self.nx)[:, self.active])
        return X.ravel()


def check_options(options: Mapping[str, Any]) -> dict[str, Any]:
    """The values of options named in DEFAULTS, checked: Ipopt's as Ipopt documents them
    (umdms._ipopt_options), ours as integers in their range; other keys pass unchanged. Raises
    TypeError or ValueError naming the option."""
    out = dict(options)
    for key, value in options.items():
        if key in _OUR_RANGE:
            least, most = _OUR_RANGE[key]
            out[key] = positive_int(value, f"sqp option {key!r}", minimum=least,
                                    **({"maximum": most} if most is not None else {}))
        elif key in DEFAULTS:
            out[key] = check_value(key, value)
    return out


def solve(n: int, m: int, rows: np.ndarray, cols: np.ndarray, evaluate: Callable[[np.ndarray], Mapping[str, Any]],
          x0: np.ndarray, options: Optional[Mapping[str, Any]] = None,
          intermediate: Optional[Callable[[int, float, float, float, np.ndarray], bool]] = None,
          threads: int = 1, hessian: Optional[Callable[[np.ndarray], np.ndarray]] = None,
          n_nodes: int = 0) -> tuple[int, np.ndarray, float, str]:
    """Same contract as :func:`umdms.nlp.ipopt_solve` (evaluate, intermediate, the returned (status, x, f,
    message) with Ipopt's status codes; −3 when the KKT solve fails); ``options`` are keys of
    :data:`DEFAULTS`; ``threads`` for the KKT factorization. ``hessian``: x ↦ the objective's
    Gauss–Newton Hessian as (n_nodes, n/n_nodes, n/n_nodes) node blocks (x is n_nodes blocks of
    variables); with it the iteration is the Gauss–Newton SQP of the module's docstring. Raises
    ValueError for an unknown option."""
    opts = dict(DEFAULTS)
    for key, value in check_options(options or {}).items():
        if key not in DEFAULTS:
            raise ValueError(f"sqp option {key!r} is unknown; known: {sorted(DEFAULTS)}")
        opts[key] = value
    rows32, cols32 = np.ascontiguousarray(rows, dtype=np.int32), np.ascontiguousarray(cols, dtype=np.int32)
    try:
        kkt = _core.EqualityKKT(m, n, rows32, cols32, threads)
    except ValueError as exc:  # e.g. a constraint without Jacobian entries
        return -3, np.array(x0, dtype=float, copy=True), math.nan, f"{_MESSAGES[-3]} {exc}"
    memory = _Memory(n, int(opts["limited_memory_max_history"]), int(opts["limited_memory_max_skipping"]))
    x, lam = np.array(x0, dtype=float, copy=True), np.zeros(m)
    out = evaluate(x)
    if not out["ok"]:
        return -13, x, math.nan, "the NLP evaluation failed at the initial point"
    # Ipopt's gradient-based scaling, fixed at x0: f̃ = df·f, c̃ = dc∘c (λ below belongs to c̃).
    max_grad, min_scale = float(opts["nlp_scaling_max_gradient"]), float(opts["nlp_scaling_min_value"])
    g0 = float(np.abs(out["grad"]).max())
    df = max(min(1.0, max_grad / g0), min_scale) if g0 > 0 else 1.0
    row_max = np.zeros(m)
    np.maximum.at(row_max, rows32, np.abs(np.asarray(out["jac"])))
    dc = np.clip(max_grad / np.maximum(row_max, 1e-300), min_scale, 1.0)
    dc_rows = dc[rows32]

    def scaled(o: Mapping[str, Any]) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        return df * float(o["f"]), df * np.asarray(o["grad"]), dc * np.asarray(o["c"]), np.asarray(o["jac"]) * dc_rows

    def jt(jac_values: np.ndarray, y: np.ndarray) -> np.ndarray:  # Jᵀy for any J values of the pattern
        return _core.EqualityKKT.transpose_times(rows32, cols32, jac_values, y, n)

    metric, kkt_gn = None, None
    if hessian is not None:
        block = n // n_nodes
        H = df * np.asarray(hessian(x))
        active = np.abs(H).max(axis=(0, 2)) > 0
        if not active.any():  # no curvature to use: the L-BFGS iteration
            hessian = None
    if hessian is not None:
        metric = _NodeMetric(m, rows32, cols32, n_nodes, block, active)
        try:
            kkt_gn = _core.EqualityKKT(m, n, metric.rows, metric.cols, threads)
        except ValueError as exc:
            return -3, x, float(out["f"]), f"{_MESSAGES[-3]} {exc}"
    previous: Optional[tuple[np.ndarray, np.ndarray, np.ndarray]] = None  # (step, g, J values) before it
    acceptable = 0
    f, g, c, jac = scaled(out)
    def report_failed_iterate(it: int) -> None:
        """An iterate reached but unusable (non-finite values, a rank-deficient J) still counts as an
        iteration taken, as in Ipopt: one history entry, with what can be said of it."""
        if intermediate is not None and it > 0:
            inf_pr = float(np.abs(c).max()) if np.all(np.isfinite(c)) else math.nan
            intermediate(it, f / df, inf_pr, math.nan, x)

    for it in range(int(opts["max_iter"]) + 1):
        if not (np.isfinite(f) and np.all(np.isfinite(g)) and np.all(np.isfinite(c)) and np.all(np.isfinite(jac))):
            report_failed_iterate(it)
            return -13, x, f / df, _MESSAGES[-13]
        if not kkt.factorize(jac):
            report_failed_iterate(it)
            return -3, x, f / df, _MESSAGES[-3] + " The constraint Jacobian is rank-deficient."
        # Ipopt's order at a new iterate: least-squares multipliers once feasible (recalc_y, scaled
        # 1-norm), then the quasi-Newton pair with those multipliers, then the convergence test.
        recalculated = previous is not None and float(np.abs(c).sum()) < opts["recalc_y_feas_tol"]
        if recalculated:
            lam = kkt.least_squares_multipliers(g, int(opts["refine"]))
        if previous is not None and metric is None:
            step, g_old, jac_old = previous
            memory.update(step, g - g_old + jt(jac - jac_old, lam))
        def dual_infeasibility(y: np.ndarray) -> tuple[float, float]:
            """‖∇ₓL‖∞ (scaled) for multipliers y, and Ipopt's scaling s_d of it in the test."""
            return float(np.abs(g + kkt.multiply_transpose(y)).max()), max(100.0, float(np.abs(y).sum()) / m) / 100.0

        inf_pr, viol = float(np.abs(c).max()), float(np.abs(c / dc).max())  # scaled, unscaled
        inf_du, s_d = dual_infeasibility(lam)
        error = max(inf_pr, inf_du / s_d)
        if (opts["least_squares_test"] and not recalculated and error > opts["tol"] and inf_pr <= opts["tol"]
                and viol <= opts["constr_viol_tol"]):
            # Feasible to the tolerance, but the multipliers Ipopt has here are the QP's, whose dual
            # infeasibility reflects the L-BFGS matrix more than the iterate. Test again with this
            # iterate's least-squares multipliers (its factorization is at hand); they stay out of
            # the iteration, which remains Ipopt's, so this can only stop it earlier.
            lam_ls = kkt.least_squares_multipliers(g, int(opts["refine"]))
            inf_du_ls, s_d_ls = dual_infeasibility(lam_ls)
            if max(inf_pr, inf_du_ls / s_d_ls) <= opts["tol"] and inf_du_ls / df <= opts["dual_inf_tol"]:
                lam, inf_du, s_d, error = lam_ls, inf_du_ls, s_d_ls, max(inf_pr, inf_du_ls / s_d_ls)
        if intermediate is not None and not intermediate(it, f / df, inf_pr, inf_du, x):
            return 5, x, f / df, _MESSAGES[5]
        dual = inf_du / df  # unscaled
        if error <= opts["tol"] and viol <= opts["constr_viol_tol"] and dual <= opts["dual_inf_tol"]:
            return 0, x, f / df, _MESSAGES[0]
        ok = (error <= opts["acceptable_tol"] and viol <= opts["acceptable_constr_viol_tol"]
              and dual <= opts["acceptable_dual_inf_tol"])
        acceptable = acceptable + 1 if ok else 0
        if opts["acceptable_iter"] > 0 and acceptable >= opts["acceptable_iter"]:
            return 1, x, f / df, _MESSAGES[1]
        if float(np.abs(x).max()) > opts["diverging_iterates_tol"]:
            return 4, x, f / df, _MESSAGES[4]
        if it == opts["max_iter"]:
            return -1, x, f / df, _MESSAGES[-1]
        if metric is not None:
            dx, lam_new, residual = _gauss_newton_step(metric, kkt_gn, df * np.asarray(hessian(x)), g, c, jac,
                                                       int(opts["refine"]))
            if dx is None:  # this iterate was reported above
                return -3, x, f / df, _MESSAGES[-3] + f" {lam_new}"
        else:
            sigma, W, C_inv = memory.compact()
            if not kkt.set_hessian(sigma, W, C_inv):
                memory.reset()  # a degenerate memory: start it again
                kkt.set_hessian(1.0, np.zeros((n, 0)), np.zeros((0, 0)))
            dx, lam_new, residual = kkt.solve(-g[:, None], -c[:, None], int(opts["refine"]))
            dx, lam_new = dx[:, 0], lam_new[:, 0]
        if not residual < 1e-10:
            return -3, x, f / df, _MESSAGES[-3] + f" The KKT solve has a backward error of {residual:.1e}."
        for _ in range(int(opts["max_step_halvings"]) + 1):
            out_new = evaluate(x + dx)
            if out_new["ok"]:
                break
            dx, lam_new = 0.5 * dx, 0.5 * (lam + lam_new)
        else:
            return -3, x, f / df, f"{_MESSAGES[-3]} {EVALUATION_FAILED}"
        previous = (dx, g, jac)
        x, lam = x + dx, lam_new
        f, g, c, jac = scaled(out_new)
    return -1, x, f / df, _MESSAGES[-1]  # pragma: no cover - the loop returns at it == max_iter


def _gauss_newton_step(metric: _NodeMetric, kkt: Any, H: np.ndarray, g: np.ndarray, c: np.ndarray,
                       jac: np.ndarray, refine: int) -> tuple[Optional[np.ndarray], Any, float]:
    """(dx, λ, backward error) of the KKT system with B = H + σ I (σ = GAUSS_NEWTON_SIGMA times H's largest
    diagonal entry), solved in x̃ = Lᵀ x; (None, the reason, inf) where neither that σ nor one grown
    100-fold up to three times lets B and J̃ be factored."""
    sigma = GAUSS_NEWTON_SIGMA * max(float(np.einsum("kii->ki", H).max()), 1e-300)
    for _ in range(4):
        if metric.update(H, sigma) and kkt.factorize(metric.jacobian(jac)):
            break
        sigma *= 100.0
    else:
        return None, (f"The Gauss-Newton KKT system cannot be factored (B = H + sigma I not positive definite "
                      f"or J L^-T rank-deficient, up to sigma = {sigma / 100:.1e})."), math.inf
    kkt.set_hessian(1.0, np.zeros((len(g), 0)), np.zeros((0, 0)))
    dxt, lam, residual = kkt.solve(-metric.transpose_times(g)[:, None], -c[:, None], refine)
    return metric.times(dxt[:, 0]), lam[:, 0], residual
