"""Configurations with the outputs prescribed (paper section 5) and the linearized zero dynamics."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _core
from ._checks import as_vector, check_model, count, finite_number, flag, positive_int
from .integrator import check_constraint_rank
from .model import Model

__all__ = ["solve_kinematics", "static_equilibrium", "equilibrium_rate", "Equilibrium", "ZeroDynamics",
           "zero_dynamics", "zero_dynamics_poles"]


def _tol(tol: Any) -> float:
    tol = finite_number(tol, "tol")
    if tol <= 0:
        raise ValueError(f"tol must be > 0, got {tol}")
    return tol


def solve_kinematics(model: Model, y_d: Any, q_guess: Any = None, *, tol: float = 1e-12,
                     max_iter: int = 100) -> np.ndarray:
    """q (r,) on Φ(q) = 0 with y(q) = y_d (n_y,), the solution nearest to ``q_guess`` (default ``q_ref``).

    Damped least-squares Newton: where outputs and constraints leave freedom (an underactuated
    system), the least-norm steps keep the unconstrained motion close to the guess.
    Raises ValueError when the target is out of reach (the iteration stalls with a residual).
    Dependent constraint rows (redundant constraints) are accepted: positions need no multipliers.
    """
    check_model(model)
    y_d = as_vector(y_d, model.n_outputs, "y_d")
    q0 = model.q_ref if q_guess is None else as_vector(q_guess, model.nq, "q_guess")
    newton = _core.NewtonSettings(tol=_tol(tol), max_iter=positive_int(max_iter, "max_iter"))
    res = _core.solve_kinematics(model.core, y_d, q0, newton)
    if not res.converged:
        raise ValueError(f"y_d = {y_d.tolist()} is not reachable: {res.message}")
    return res.q


@dataclass(frozen=True)
class Equilibrium:
    """Static equilibrium (26): q (r,), lam (m,), u (s,); Newton iterations and the scaled residual."""

    q: np.ndarray
    lam: np.ndarray
    u: np.ndarray
    iterations: int
    residual: float


def static_equilibrium(model: Model, y_d: Any, t: float = 0.0, q_guess: Any = None, *, tol: float = 1e-12,
                       max_iter: int = 100) -> Equilibrium:
    """Rigid-motion equilibrium with the outputs at ``y_d``: g(q, 0, t) + Bᵀλ − A u = 0, Φ = 0, y = y_d.

    Needs as many outputs as inputs. Raises ValueError if the target is unreachable, Newton fails or
    matrix (27) is singular there (the inputs would not be determined).
    """
    check_model(model)
    if model.n_outputs != model.n_inputs:
        raise ValueError(f"model: static equilibrium needs n_outputs == n_inputs, got "
                         f"{count(model.n_outputs, 'output')} and {count(model.n_inputs, 'input')}")
    y_d = as_vector(y_d, model.n_outputs, "y_d")
    q0 = model.q_ref if q_guess is None else as_vector(q_guess, model.nq, "q_guess")
    newton = _core.NewtonSettings(tol=_tol(tol), max_iter=positive_int(max_iter, "max_iter"))
    res = _core.solve_static_equilibrium(model.core, y_d, finite_number(t, "t"), q0, newton)
    if not res.converged:
        check_constraint_rank(model, res.q, "model")  # dependent rows: named
        raise ValueError(f"no static equilibrium at y_d = {y_d.tolist()}: {res.message}")
    return Equilibrium(res.q, res.lam, res.u, res.iterations, res.residual)


def equilibrium_rate(model: Model, eq: Equilibrium, y_d_dot: Any, t: float = 0.0
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q̇_e (r,), λ̇ (m,), u̇ (s,)) of the equilibrium motion for ẏ_d (n_y,): eqs. (30–32)."""
    check_model(model)
    if not isinstance(eq, Equilibrium):
        raise TypeError(f"eq must be a umdms.Equilibrium (from static_equilibrium), got {type(eq).__name__}")
    rate = _core.equilibrium_rate(model.core, as_vector(eq.q, model.nq, "eq.q"),
                                  as_vector(eq.lam, model.n_constraints, "eq.lam"),
                                  as_vector(y_d_dot, model.n_outputs, "y_d_dot"), finite_number(t, "t"))
    if not rate.ok:
        raise ValueError(f"equilibrium rate: {rate.message}")
    return rate.q_dot, rate.lam_dot, rate.u_dot


@dataclass(frozen=True)
class ZeroDynamics:
    """Linearized zero dynamics at a rest configuration: det(s² Mz + s Cz + Kz) = 0.

    N (r, n_z) spans the motions with constraints and outputs fixed; W (r, n_z) the projections that
    eliminate λ and u; Mz, Cz, Kz = Wᵀ(M, C_t, K_t)N; poles ascending by real part; lam, u the
    equilibrium multipliers and inputs at q; q (r,) the rest configuration linearized at (the one
    given, or the static equilibrium found from it: see :func:`zero_dynamics`).
    """

    poles: np.ndarray
    N: np.ndarray
    W: np.ndarray
    Mz: np.ndarray
    Cz: np.ndarray
    Kz: np.ndarray
    lam: np.ndarray
    u: np.ndarray
    q: np.ndarray


_NOT_AT_REST = "q is not a rest configuration"  # how the core's message starts


def zero_dynamics(model: Model, q: Any = None, t: float = 0.0, *, find_rest: bool = True) -> ZeroDynamics:
    """Linearized zero dynamics (outputs fixed) at a rest configuration: ``q`` (r,), default ``q_ref``.

    A linearization of the zero dynamics means something only where the system can rest, i.e. where
    some (λ, u) balances g(q, 0, t). Under gravity a model's reference configuration is usually not
    such a place (a spring deflected by nothing, an arm held by no torque). With ``find_rest`` (the
    default) such a q is read as the outputs it puts the system at: the linearization is at the
    static equilibrium with the outputs y(q), found by Newton from q (:func:`static_equilibrium`;
    it needs as many outputs as inputs); ``ZeroDynamics.q`` says where that is. A q at rest is used as
    it is. With ``find_rest=False`` a q not at rest raises ValueError. A q that violates the
    constraints raises ValueError either way.
    """
    check_model(model)
    q = model.q_ref if q is None else as_vector(q, model.nq, "q")
    t = finite_number(t, "t")
    find_rest = flag(find_rest, "find_rest")
    check_constraint_rank(model, q, "q")  # λ (and so K_t) is not determined by dependent rows
    z = _core.zero_dynamics(model.core, q, t, 1e-8)
    if not z.ok and z.message.startswith(_NOT_AT_REST):
        hint = "pass a rest configuration, e.g. umdms.static_equilibrium(model, y_d, t).q for the outputs y_d"
        if not find_rest:
            raise ValueError(f"q: {z.message}; {hint}, or find_rest=True for the one at the outputs y(q)")
        if model.n_outputs != model.n_inputs:
            raise ValueError(f"q: {z.message}, and the static equilibrium at its outputs is not defined with "
                             f"{count(model.n_outputs, 'output')} and {count(model.n_inputs, 'input')}; {hint}")
        y = model.evaluate(q, what=("y",)).y
        try:
            q = static_equilibrium(model, y, t, q_guess=q).q
        except ValueError as exc:
            raise ValueError(f"q: {z.message}, and Newton found no static equilibrium at its outputs y(q) = "
                             f"{y.tolist()} from it ({exc}); {hint}") from None
        z = _core.zero_dynamics(model.core, q, t, 1e-8)
    if not z.ok:
        raise ValueError(f"q: {z.message}")
    return ZeroDynamics(np.asarray(z.poles, dtype=complex), z.N, z.W, z.Mz, z.Cz, z.Kz, z.lam, z.u, q.copy())


def zero_dynamics_poles(model: Model, q: Any = None, t: float = 0.0, *, find_rest: bool = True) -> np.ndarray:
    """Poles (complex, rad/s, ascending real part) of the linearized zero dynamics at the rest
    configuration ``q`` (default ``q_ref``), or at the static equilibrium with its outputs where q is
    not at rest: see :func:`zero_dynamics`."""
    return zero_dynamics(model, q, t, find_rest=find_rest).poles


def clamped_frequencies(model: Model, nodes: Any, q: Any = None) -> np.ndarray:
    """Natural frequencies (rad/s, ascending) of the chain of nodes ``nodes`` (root first, e.g. a meshed
    link) clamped at its root, linearized about q (default ``q_ref``): K_t φ = ω² M φ on the free
    coordinates of nodes[1:], everything else held, so the elements and point masses on those nodes
    (a payload) count. Solved as the inverse pencil M φ = ω⁻² K_t φ: a beam's shear–rotation modes lie
    1e19 above ω₁² in the direct one. Raises ValueError for an unknown node or a chain whose K_t is
    not positive definite there (it is not held by the clamp, or it buckles)."""
    import scipy.linalg

    check_model(model)
    q = model.q_ref if q is None else as_vector(q, model.nq, "q")
    if isinstance(nodes, str) or not isinstance(nodes, (list, tuple)) or len(nodes) < 2:
        raise TypeError("nodes must be a list of at least two node names, root first")
    idx = []
    for node in nodes[1:]:
        found = [model.index(node, axis) for axis in ("x", "y", "theta")
                 if (node, axis) in model._index]  # noqa: SLF001 - the model's own table
        if not found:
            raise ValueError(f"nodes: {node!r} has no free coordinate in the model")
        idx += found
    ev = model.evaluate(q, what=("M", "Kt"))
    K, M = ev.Kt[np.ix_(idx, idx)], ev.M[np.ix_(idx, idx)]
    K = 0.5 * (K + K.T)
    try:
        mu = scipy.linalg.eigh(M, K, eigvals_only=True)
    except np.linalg.LinAlgError:
        raise ValueError("nodes: the chain's stiffness is not positive definite at q (not clamped at its root, "
                         "or buckled)") from None
    return np.sort(1.0 / np.sqrt(mu[mu > 0]))
