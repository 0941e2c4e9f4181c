"""The inverse dynamics problem: model, desired outputs over [t0, tf], objective (paper eq. 4).

The objective is a weighted sum of terms, each a function of the node variables (q, q̇, u):

- :func:`internal` — (cᵀq)², e.g. β² with c picking θ8 − θ5 (paper eq. 40);
- :func:`internal_deviation` — (cᵀ(q − q_e(t)))², the deviation from the equilibrium (rigid) motion of
  eqs. (26–32): the right choice as soon as gravity or a preload makes the rest value of cᵀq non-zero;
- :func:`internal_rate` — (cᵀq̇)²;  :func:`inputs` — uᵀWu;
- :func:`strain_energy` — U(q), the elastic strain energy of a group of beam elements (of all by default);
- :func:`terminal` — any of these evaluated at tf only (the term E of eq. 4).

Running terms are integrated over the shooting nodes (the steps, for direct transcription) by the
trapezoidal rule. The gradient is exact for every term (for strain_energy, ∂U/∂q of the beam element).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Mapping, Sequence, Union

import numpy as np

from ._checks import as_array, check_model, count, finite_number, real_array
from .model import Model
from .trajectory import Trajectory

__all__ = ["Term", "internal", "internal_deviation", "internal_rate", "inputs", "strain_energy", "terminal",
           "InverseDynamicsProblem"]

Coefficients = Union[Mapping[str, float], Sequence[float], np.ndarray]


@dataclass(frozen=True)
class Term:
    """weight · (c_qᵀ q + c_vᵀ q̇ + c_uᵀ u − target(t))², one squared linear function of a node, or
    (kind "strain_energy") weight · U(q), the strain energy of the beam elements ``beams``.

    ``kind`` names the term; ``coefficients`` is what the user gave (coordinate names or an array);
    ``relative_to_equilibrium`` makes target(t) = c_qᵀ q_e(t); ``terminal`` evaluates it at tf only.
    Inputs terms (uᵀWu) are expanded into one Term per eigenvector of W. ``beams``: a tuple of beam
    indices in model order, or None for all beams of the model.
    """

    kind: str
    coefficients: Any
    weight: float = 1.0
    relative_to_equilibrium: bool = False
    terminal: bool = False
    input_vector: Any = None
    beams: Any = None


def _weight(w: Any) -> float:
    w = finite_number(w, "weight")
    if w < 0:
        raise ValueError(f"weight must be >= 0, got {w}")
    return w


def _coefficients(c: Any) -> Coefficients:
    """c as given, if it has the form of coefficients: a mapping of coordinate names to real numbers or
    an array of real numbers (its length is checked against the model by the problem)."""
    if isinstance(c, Mapping):
        for name, value in c.items():
            if not isinstance(name, str):
                raise TypeError(f"coefficients: keys must be coordinate names (str), got {type(name).__name__}")
            finite_number(value, f"coefficients[{name!r}]")
        return c
    arr = real_array(c, "coefficients")
    if arr.ndim != 1 or not np.all(np.isfinite(arr)):
        raise ValueError("coefficients must be a mapping {coordinate name: number} or a finite 1-D array")
    return c


def internal(coefficients: Coefficients, weight: float = 1.0) -> Term:
    """(cᵀq)²; coefficients by coordinate name ({'theta8': 1, 'theta5': -1}) or as an array (r,)."""
    return Term("internal", _coefficients(coefficients), _weight(weight))


def internal_deviation(coefficients: Coefficients, weight: float = 1.0) -> Term:
    """(cᵀ(q − q_e(t)))² with q_e the equilibrium (rigid) motion along the trajectory."""
    return Term("internal_deviation", _coefficients(coefficients), _weight(weight), relative_to_equilibrium=True)


def internal_rate(coefficients: Coefficients, weight: float = 1.0) -> Term:
    """(cᵀq̇)²."""
    return Term("internal_rate", _coefficients(coefficients), _weight(weight))


def inputs(weight: Union[float, Sequence[float], np.ndarray] = 1.0) -> Term:
    """uᵀWu with W = weight·I (a number), diag(weight) (a vector) or a symmetric PSD matrix."""
    real_array(weight, "inputs weight")
    return Term("inputs", None, 1.0, input_vector=weight)


def strain_energy(beams: Sequence[int] | None = None, weight: float = 1.0) -> Term:
    """U(q) = Σ_e (L/2) eᵀ C e, the elastic strain energy of the beam elements ``beams``: their indices in
    model order (the order of ModelBuilder.add_beam calls; ModelBuilder.beam_count before a
    mesh_beam is the index of its first element), or None for all beams of the model. The indices are
    checked against the model by the problem."""
    if beams is not None:
        if isinstance(beams, (str, bytes)) or not isinstance(beams, (Sequence, np.ndarray)):
            raise TypeError(f"beams must be a sequence of beam indices (int) or None, got {type(beams).__name__}")
        idx = []
        for k in beams:
            if isinstance(k, (bool, np.bool_)) or not isinstance(k, (int, np.integer)):
                raise TypeError(f"beams: indices must be integers, got {k!r}")
            if k < 0:
                raise ValueError(f"beams: index {int(k)} is negative")
            if int(k) in idx:
                raise ValueError(f"beams: index {int(k)} is given twice")
            idx.append(int(k))
        if not idx:
            raise ValueError("beams must name at least one beam element (None: all beams of the model)")
        beams = tuple(idx)
    return Term("strain_energy", None, _weight(weight), beams=beams)


def _beam_count(model: Model) -> int:
    """The number of beam elements of ``model`` (its add_beam calls; mesh_beam makes one per element)."""
    return sum(1 for kind, _ in model.spec()["calls"] if kind == "add_beam")


def terminal(term: Term) -> Term:
    """The same function evaluated at tf only (no quadrature)."""
    if not isinstance(term, Term):
        raise TypeError("terminal() takes a Term")
    return replace(term, terminal=True)


def coefficient_vector(model: Model, coefficients: Coefficients, name: str = "coefficients") -> np.ndarray:
    if isinstance(coefficients, Mapping):
        c = np.zeros(model.nq)
        for coord, val in coefficients.items():
            if coord not in model.coordinate_names:
                raise ValueError(f"{name}: unknown coordinate {coord!r}; the model has {model.coordinate_names}")
            c[model.coordinate_names.index(coord)] += finite_number(val, f"{name}[{coord!r}]")
        return c
    return as_array(coefficients, (model.nq,), name)


class InverseDynamicsProblem:
    """Find u(t) on [t0, tf] so that y(q) follows ``trajectory`` with bounded internal motion.

    ``objective``: a Term or a list of Terms (default: none given is an error). ``internal``: the
    internal coordinate shown in results and plots (default: that of the first internal term).
    """

    def __init__(self, model: Model, trajectory: Trajectory, t0: float, tf: float,
                 objective: Union[Term, Sequence[Term]], *, internal: Coefficients | None = None,
                 internal_name: str = "internal") -> None:
        check_model(model)
        if not isinstance(trajectory, Trajectory):
            raise TypeError("trajectory must be a umdms.trajectory.Trajectory")
        if model.n_outputs != model.n_inputs:
            raise ValueError(f"model: inverse dynamics needs as many outputs as inputs, got "
                             f"{count(model.n_outputs, 'output')} and {count(model.n_inputs, 'input')}")
        if trajectory.n_outputs != model.n_outputs:
            raise ValueError(f"trajectory has {count(trajectory.n_outputs, 'output')}, the model {model.n_outputs}")
        self.t0, self.tf = finite_number(t0, "t0"), finite_number(tf, "tf")
        if not self.t0 < self.tf:
            raise ValueError(f"t0 must be < tf, got t0 = {self.t0}, tf = {self.tf}")
        if isinstance(objective, Term):
            terms = [objective]
        else:
            terms = list(objective) if isinstance(objective, (list, tuple)) else []
        if not terms or not all(isinstance(t, Term) for t in terms):
            raise TypeError("objective must be a Term or a non-empty list of Terms (umdms.problem.internal, ...)")
        self.model, self.trajectory, self.terms = model, trajectory, terms
        for t in terms:  # validate coefficients now, not inside the solver
            if t.kind == "strain_energy":
                self._beams(t)
            elif t.coefficients is not None:
                coefficient_vector(model, t.coefficients)
            else:
                self._input_matrix(t.input_vector)
        if internal is None:
            first = next((t for t in terms if t.coefficients is not None), None)
            internal = first.coefficients if first is not None else np.zeros(model.nq)
        self.internal = coefficient_vector(model, internal, "internal")
        if not isinstance(internal_name, str):
            raise TypeError(f"internal_name must be a str, got {type(internal_name).__name__}")
        self.internal_name = internal_name

    def _input_matrix(self, w: Any) -> np.ndarray:
        s = self.model.n_inputs
        arr = real_array(w, "inputs weight")
        if arr.ndim == 0:
            W = finite_number(float(arr), "inputs weight") * np.eye(s)
        elif arr.ndim == 1:
            W = np.diag(as_array(arr, (s,), "inputs weight"))
        else:
            W = as_array(arr, (s, s), "inputs weight")
        if not np.allclose(W, W.T) or np.min(np.linalg.eigvalsh(W)) < -1e-12 * max(1.0, np.abs(W).max()):
            raise ValueError("inputs weight must be symmetric positive semi-definite")
        return W

    def _beams(self, t: Term) -> list[int]:
        """The beam indices of a strain_energy term, checked against the model."""
        n = _beam_count(self.model)
        if n == 0:
            raise ValueError(f"strain_energy: model {self.model.name!r} has no beam elements")
        if t.beams is None:
            return list(range(n))
        for k in t.beams:
            if k >= n:
                raise ValueError(f"strain_energy: beams: index {k} is not a beam of the model (it has {n}, "
                                 f"indices 0 … {n - 1})")
        return list(t.beams)

    def needs_equilibrium(self) -> bool:
        return any(t.relative_to_equilibrium for t in self.terms)

    def objective_terms(self, N: int, q_equilibrium: np.ndarray | None) -> list[tuple[Any, ...]]:
        """The (a (2r+s), b (N+1), weight, terminal) tuples of the C++ NLP; a strain_energy term is
        (empty, empty, weight, terminal, beams)."""
        r, s = self.model.nq, self.model.n_inputs
        out: list[tuple[Any, ...]] = []
        for t in self.terms:
            if t.kind == "strain_energy":
                out.append((np.zeros(0), np.zeros(0), t.weight, t.terminal, self._beams(t)))
                continue
            if t.kind == "inputs":
                lam, vec = np.linalg.eigh(self._input_matrix(t.input_vector))
                for l, e in zip(lam, vec.T):
                    if l > 0:
                        out.append((np.concatenate([np.zeros(2 * r), e]), np.zeros(N + 1), float(l), t.terminal))
                continue
            c = coefficient_vector(self.model, t.coefficients)
            a = np.concatenate([c, np.zeros(r + s)]) if t.kind != "internal_rate" else np.concatenate(
                [np.zeros(r), c, np.zeros(s)])
            b = q_equilibrium @ c if t.relative_to_equilibrium else np.zeros(N + 1)
            out.append((a, b, t.weight, t.terminal))
        return out
