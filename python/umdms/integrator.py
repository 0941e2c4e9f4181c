"""Generalized-α time integration of the index-3 DAE (docs/theory.md §2–3).

Two entry points: :func:`simulate` over a horizon with given inputs, and :func:`interval_map`, the
shooting-interval map of direct multiple shooting with its exact derivative. The integration runs in
C++ with the GIL released; nothing here loops over time steps.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Optional, Union

import numpy as np

from . import _core
from ._checks import (INT32_MAX, as_array, as_vector, check_model, count, finite_number, flag, memory_limit,
                      newton_iterations, positive_int, positive_number)
from .model import Model

__all__ = ["IntegrationError", "SimulationResult", "IntervalMap", "simulate", "interval_map", "project_state",
           "generalized_alpha_parameters"]

Inputs = Union[None, Callable[[float], Any], np.ndarray, tuple]


class IntegrationError(RuntimeError):
    """Newton did not converge (or the start was singular); ``step``, ``t`` and ``residual`` say where."""

    def __init__(self, message: str, step: int, t: float, residual: float) -> None:
        super().__init__(message)
        self.step, self.t, self.residual = step, t, residual


def generalized_alpha_parameters(rho_inf: float) -> dict[str, float]:
    """Chung–Hulbert α_m, α_f, γ, β for the spectral radius ρ∞ ∈ [0, 1]."""
    p = _core.GeneralizedAlpha(_rho(rho_inf))
    return {"rho_inf": p.rho_inf, "alpha_m": p.alpha_m, "alpha_f": p.alpha_f, "gamma": p.gamma, "beta": p.beta}


def _rho(rho_inf: Any) -> float:
    rho = finite_number(rho_inf, "rho_inf")
    if not 0.0 <= rho <= 1.0:
        raise ValueError(f"rho_inf must lie in [0, 1], got {rho}")
    return rho


LINEAR_ALGEBRA = ("auto", "dense", "sparse")


def _linear_algebra(x: Any) -> str:
    """The LU of each step's Newton iteration: "dense", "sparse" (a model whose elements couple few
    coordinates, e.g. meshed beams: the same iterates to rounding, cheaper from r + m ≈ 60 on) or "auto"
    (sparse from r + m ≥ 64 at a pattern density ≤ 0.25; cpp/include/umdms/step_matrix.hpp)."""
    if not isinstance(x, str) or x not in LINEAR_ALGEBRA:
        raise ValueError(f"linear_algebra must be one of {LINEAR_ALGEBRA}, got {x!r}")
    return x


# The step schemes of simulate and interval_map: the paper's, and Radau IIA (cpp/include/umdms/radau.hpp)
METHODS = ("generalized-alpha", "radau-iia")


def _method(method: Any, stages: Any) -> tuple[str, int]:
    if not isinstance(method, str) or method not in METHODS:
        raise ValueError(f"method must be one of {list(METHODS)}, got {method!r}")
    stages = positive_int(stages, "stages")
    if stages > 3:
        raise ValueError(f"stages must be 1, 2 or 3 (Radau IIA), got {stages}")
    return method, stages


@dataclass(frozen=True)
class SimulationResult:
    """States at the step times: t (n+1,), q, v, a (n+1, r) with a the true acceleration q̈,
    lam (n+1, m), u (n+1, s) the inputs used; newton_iterations in total."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    lam: np.ndarray
    u: np.ndarray
    newton_iterations: int
    max_step_iterations: int


def _sample_inputs(model: Model, inputs: Inputs, t: np.ndarray) -> np.ndarray:
    s, n1 = model.n_inputs, t.size
    if inputs is None:
        if s:
            raise ValueError(f"inputs: the model has {count(s, 'input')}; give values, a callable or (t_nodes, u_nodes)")
        return np.zeros((n1, 0))
    if callable(inputs):
        return np.stack([as_vector(inputs(float(tk)), s, f"inputs({tk:g})") for tk in t])
    if isinstance(inputs, tuple):
        if len(inputs) != 2:
            raise ValueError("inputs: a tuple must be (t_nodes, u_nodes)")
        tn = np.asarray(inputs[0], dtype=float)
        if tn.ndim != 1 or tn.size < 2 or np.any(np.diff(tn) <= 0) or not np.all(np.isfinite(tn)):
            raise ValueError("inputs: t_nodes must be a strictly increasing finite 1-D array of >= 2 times")
        un = as_array(inputs[1], (tn.size, s), "inputs u_nodes")
        if t[0] < tn[0] - 1e-12 or t[-1] > tn[-1] + 1e-12:
            raise ValueError(f"inputs: t_nodes [{tn[0]}, {tn[-1]}] do not cover [{t[0]}, {t[-1]}]")
        return np.stack([np.interp(t, tn, un[:, j]) for j in range(s)], axis=1) if s else np.zeros((n1, 0))
    return as_array(inputs, (n1, s), "inputs")


def _steps(t0: float, tf: float, h: float) -> int:
    with np.errstate(all="ignore"):
        ratio = np.float64(tf - t0) / np.float64(h)  # inf for h = 5e-324, or t0, tf near ±1e308
    if not np.isfinite(ratio) or ratio > INT32_MAX - 1:
        raise ValueError(f"h = {h:g}: (tf - t0)/h = {ratio:.3g} steps, more than the 2^31 - 1 the core counts")
    n = int(round(float(ratio)))
    if n < 1 or abs(n * h - (tf - t0)) > 1e-9 * max(1.0, abs(tf - t0)):
        raise ValueError(f"tf - t0 = {tf - t0} must be a positive integer multiple of h = {h}")
    return n


def _check_trajectory_memory(model: Model, steps: int, name: str) -> None:
    """ValueError naming ``name`` where storing every step (t, q, v, v̇, λ, u) would not fit in memory: the
    core's states (its own count) and their row-major copies for Python, with t and u."""
    need = 2 * _core.step_states_bytes(model.core, steps) + 8 * (steps + 1) * (1 + model.n_inputs)
    limit = memory_limit()
    if limit and need > limit // 2:
        raise ValueError(f"{name}: storing {count(steps, 'step')} needs about {need / 1e9:.3g} GB, more than half of "
                         f"this machine's {limit / 1e9:.3g} GB")


def check_constraint_rank(model: Model, q: Any, name: str = "q0", *, y_d: Any = None) -> None:
    """ValueError naming ``name`` where the constraint rows are dependent at q (rank B(q) < m).

    Dependent rows leave the multipliers λ undetermined: the index-3 iteration matrix [M Bᵀ; B 0], the
    statics' matrix (27) and the KKT systems of DMS, DT and stable inversion are singular there. They
    come from redundant constraints (a hinge that repeats what rigid offsets already impose, the third
    crank of a double parallelogram) or from a loop at a singular configuration. The message gives the
    rank deficiency and names the rows: each row that lies in the span of the rows before it (in the
    order of the builder's calls, ``model.constraint_names``), i.e. the later of the constraints that
    repeat each other, and all rows that take part in the dependencies (the left null space of B).

    ``y_d`` (n_y,): q is then a guess, and the check is at the configuration with the outputs at y_d
    that the kinematics (which needs no independent rows) finds from it; where it finds none, no check
    (the caller's own solve says why).
    """
    m = model.n_constraints
    if m == 0:
        return
    q = as_vector(q, model.nq, name)
    if y_d is not None:
        kin = _core.solve_kinematics(model.core, as_vector(y_d, model.n_outputs, "y_d"), q)
        if not kin.converged:
            return
        q = kin.q
    B = model.evaluate(q, what=("B",)).B
    U, sigma, _ = np.linalg.svd(B)
    tol = (sigma[0] if sigma.size else 0.0) * max(B.shape) * np.finfo(float).eps  # numpy's matrix_rank
    rank = int(np.sum(sigma > tol))
    if rank == m:
        return
    names = [f"{model.constraint_names[i]!r} (row {i})" for i in range(m)]
    dependent = _rows_repeating_earlier(B, m - rank)
    involved = np.flatnonzero(np.max(np.abs(U[:, rank:]), axis=1) > 1e-8)
    shown = [names[i] for i in involved[:8]] + ([f"... ({involved.size} rows in all)"] if involved.size > 8 else [])
    raise ValueError(
        f"{name}: the constraints are redundant there (rank B = {rank} < m = {m}: {count(m - rank, 'dependent row')}): "
        f"{', '.join(names[i] for i in dependent)} {'lies' if len(dependent) == 1 else 'lie'} in the span of the rows "
        f"before; the dependent set: {', '.join(shown)}. Remove the constraint that repeats the others (a hinge "
        "that repeats rigid offsets or a fixed coordinate, the extra bar of an overconstrained loop), or keep the "
        "motion away from the singular configuration where a loop's rows become dependent (docs/closed_loops.md §4)")


def check_equilibrium_path(model: Model, t: np.ndarray, q: np.ndarray, lam: np.ndarray,
                           name: str = "trajectory") -> None:
    """ValueError naming ``name`` where the equilibrium (rigid) motion q (K, r), λ (K, m) at the times
    t (K,) passes a singular configuration between two nodes: the determinant of matrix (27)
    [K_t Bᵀ −A; B 0 0; D 0 0] changes sign there. Along a continuous motion that is possible only
    through a zero: a configuration where the inputs cannot hold the outputs (aligned distal links of a
    parallel mechanism, a stretched chain at the workspace boundary). The nodes themselves are regular
    (the statics checked them), so without this check a path that crosses one between nodes would give
    inputs that depend on the grid instead of an error."""
    r, m, s = model.nq, model.n_constraints, model.n_inputs
    n = r + m + s
    A = model.A
    sign = np.zeros(len(t))
    S = np.zeros((n, n))
    S[:r, r + m:] = -A
    data, zero = model.new_data(), np.zeros(r)
    request = _core.TANGENT | _core.CONSTRAINTS | _core.OUTPUTS
    for k in range(len(t)):
        _core.evaluate(model.core, data, np.ascontiguousarray(q[k]), zero, zero, np.ascontiguousarray(lam[k]),
                       float(t[k]), request)
        B = data.B
        S[:r, :r], S[:r, r:r + m], S[r:r + m, :r], S[r + m:, :r] = data.Kt, B.T, B, data.D
        sign[k] = np.linalg.slogdet(S)[0]
    flips = np.flatnonzero(sign[1:] * sign[:-1] <= 0)
    if flips.size:
        k = int(flips[0])
        raise ValueError(f"{name}: the equilibrium motion passes a singular configuration between t = {t[k]:g} and "
                         f"t = {t[k + 1]:g} (the determinant of matrix (27) [K_t B^T -A; B 0 0; D 0 0] changes sign "
                         "there): the inputs cannot hold the outputs at that configuration (aligned links of a closed "
                         "loop, a stretched chain), and the inverse dynamics generically has no bounded inputs "
                         "through it; keep the path away from it (docs/closed_loops.md §4)")


def _rows_repeating_earlier(B: np.ndarray, deficiency: int) -> list[int]:
    """Rows of B (m, r) in the span of the rows before them (Gram–Schmidt in row order, twice for
    accuracy): ``deficiency`` of them. Where rounding blurs the count, the last ``deficiency`` pivots of
    a column-pivoted QR of Bᵀ instead (the rows the others span best)."""
    scale = max(float(np.max(np.linalg.norm(B, axis=1))), np.finfo(float).tiny)
    basis: list[np.ndarray] = []
    dependent = []
    for i, row in enumerate(B):
        res = row.copy()
        for _ in range(2):
            for e in basis:
                res -= (e @ res) * e
        norm = float(np.linalg.norm(res))
        if norm <= 1e-9 * scale:
            dependent.append(i)
        else:
            basis.append(res / norm)
    if len(dependent) == deficiency:
        return dependent
    from scipy.linalg import qr  # here: `import umdms` loads no scipy

    _, _, pivots = qr(B.T, mode="economic", pivoting=True)
    return sorted(int(i) for i in pivots[B.shape[0] - deficiency:])


def _check_consistent(model: Model, q0: np.ndarray, v0: np.ndarray, tol: float) -> None:
    check_constraint_rank(model, q0)
    ev = model.evaluate(q0, what=("Phi", "B"))
    phi = float(np.max(np.abs(ev.Phi))) if ev.Phi.size else 0.0
    bv = float(np.max(np.abs(ev.B @ v0))) if ev.Phi.size else 0.0
    if phi > tol:
        raise ValueError(f"q0 violates the constraints: |Phi(q0)| = {phi:.3e} > {tol:g}; "
                         "pass project=True for the mass-orthogonal projection")
    if bv > tol * (1.0 + float(np.max(np.abs(v0)))):
        raise ValueError(f"v0 violates the velocity constraints: |B v0| = {bv:.3e}; "
                         "pass project=True for the mass-orthogonal projection")


def project_state(model: Model, q: Any, v: Any, *, tol: float = 1e-12, max_iter: int = 50
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Mass-orthogonal projection of (q, v) onto Φ(q) = 0 and B(q) v = 0 (paper section 4)."""
    check_model(model)
    newton = _core.NewtonSettings(tol=positive_number(tol, "tol"), max_iter=newton_iterations(max_iter, "max_iter"))
    qq, vv, ok, msg = _core.project_state(model.core, as_vector(q, model.nq, "q"), as_vector(v, model.nq, "v"), newton)
    if not ok:
        check_constraint_rank(model, q, "q")  # dependent rows: named
        raise ValueError(f"q: {msg}")
    return qq, vv


def simulate(model: Model, q0: Any, v0: Any, t0: float, tf: float, h: float, inputs: Inputs = None, *,
             rho_inf: float = 0.8, tol: float = 1e-10, max_iter: int = 25, project: bool = False,
             consistency_tol: float = 1e-8, linear_algebra: str = "auto", method: str = "generalized-alpha",
             stages: int = 3) -> SimulationResult:
    """Integrate M q̈ + g + Bᵀλ − A u = 0, Φ = 0 from (t0, q0, v0) to tf with the constant step h.

    inputs: ``None`` (no inputs), a callable ``u(t) -> (s,)`` sampled at the step times, an array
    (n+1, s) of values at the step times, or ``(t_nodes, u_nodes)`` interpolated piecewise linearly.
    (q0, v0) must satisfy Φ = 0 and B v = 0 within ``consistency_tol`` unless ``project=True``.
    ``tol`` and ``max_iter`` set the Newton iteration of each step, ``linear_algebra`` its LU ("auto",
    "dense" or "sparse"); non-convergence raises :class:`IntegrationError` naming the step. ``method``:
    "generalized-alpha" (ρ∞ = ``rho_inf``) or "radau-iia" (``stages`` 1, 2 or 3; u linear between the
    step times at the stage times, so a smooth callable caps Radau's order at 2: pass a smaller h, or
    ``(t_nodes, u_nodes)`` whose nodes are step times, docs/theory.md §2.6).
    """
    t0, tf, h = finite_number(t0, "t0"), finite_number(tf, "tf"), positive_number(h, "h")
    check_model(model)
    q0, v0 = as_vector(q0, model.nq, "q0"), as_vector(v0, model.nq, "v0")
    rho, tol, max_iter = _rho(rho_inf), positive_number(tol, "tol"), newton_iterations(max_iter, "max_iter")
    linear_algebra = _linear_algebra(linear_algebra)
    method, stages = _method(method, stages)
    n = _steps(t0, tf, h)
    _check_trajectory_memory(model, n, "h")
    if project:
        q0, v0 = project_state(model, q0, v0)
    else:
        _check_consistent(model, q0, v0, positive_number(consistency_tol, "consistency_tol"))
    t = t0 + h * np.arange(n + 1)
    U = _sample_inputs(model, inputs, t)
    newton = _core.NewtonSettings(tol=tol, max_iter=max_iter, linear_algebra=linear_algebra)
    settings = _core.IntegrationSettings(h=h, rho_inf=rho, newton=newton, method=method, stages=stages)
    traj, rep = _core.simulate(model.core, q0, v0, t0, U, settings)
    if not rep["ok"]:
        k = rep["failed_step"]
        raise IntegrationError(rep["message"], k, float(t[k]), rep["residual"])
    return SimulationResult(t, traj["q"], traj["v"], traj["vdot"], traj["lam"], U, rep["newton_iterations"],
                            rep["max_step_iterations"])


@dataclass(frozen=True)
class IntervalMap:
    """End state of one shooting interval and, on request, its derivative.

    jacobian (2r, 2r + 2s): rows (q_end, v_end), columns (q0, v0, u0, u1). steps: the states at every
    inner step (a dict of q, v, vdot (M+1, r) and lam (M+1, m)) when asked for.
    """

    q_end: np.ndarray
    v_end: np.ndarray
    jacobian: Optional[np.ndarray]
    steps: Optional[dict[str, np.ndarray]]
    newton_iterations: int


def interval_map(model: Model, q0: Any, v0: Any, u0: Any, u1: Any, t0: float, h: float, M: int, *,
                 rho_inf: float = 0.8, tol: float = 1e-10, max_iter: int = 25, sensitivities: bool = True,
                 store_steps: bool = False, linear_algebra: str = "auto", method: str = "generalized-alpha",
                 stages: int = 3) -> IntervalMap:
    """The shooting-interval map (paper eqs. 5–6): M steps of h from (q0, v0) with u linear from u0 to u1.

    The derivative is that of the discrete scheme (direct differentiation), exact to the Newton
    tolerance. (q0, v0) need not be consistent: the NLP moves them freely. ``linear_algebra``: the LU of
    each step and of its derivative ("auto", "dense" or "sparse", see :func:`simulate`; Radau IIA's are dense),
    ``method`` and ``stages`` as there. A signal's Python handler
    runs within kCheckEvery steps (cpp/include/umdms/integrator.hpp), as in :func:`simulate`:
    Ctrl-C raises KeyboardInterrupt in a long interval too.
    """
    check_model(model)
    r, s = model.nq, model.n_inputs
    M = positive_int(M, "M")
    sensitivities, store_steps = flag(sensitivities, "sensitivities"), flag(store_steps, "store_steps")
    if store_steps:
        _check_trajectory_memory(model, M, "M")
    check_constraint_rank(model, as_vector(q0, r, "q0"))
    settings = _core.IntegrationSettings(h=positive_number(h, "h"), rho_inf=_rho(rho_inf), newton=_core.NewtonSettings(
        tol=positive_number(tol, "tol"), max_iter=newton_iterations(max_iter, "max_iter"),
        linear_algebra=_linear_algebra(linear_algebra)), **dict(zip(("method", "stages"), _method(method, stages))))
    out = _core.shooting_interval(model.core, as_vector(q0, r, "q0"), as_vector(v0, r, "v0"),
                                  as_vector(u0, s, "u0"), as_vector(u1, s, "u1"), finite_number(t0, "t0"), M,
                                  settings, sensitivities, store_steps)
    rep = out["report"]
    if not rep["ok"]:
        k = rep["failed_step"]
        raise IntegrationError(rep["message"], k, float(t0 + k * h), rep["residual"])
    return IntervalMap(out["q_end"], out["v_end"], out.get("jacobian"), out.get("steps"), rep["newton_iterations"])
