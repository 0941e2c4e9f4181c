"""Richardson extrapolation of the shooting intervals: a third-order option beside generalized-α.

Each interval is integrated twice, with M steps of h and 2M steps of h/2, and the NLP sees the
combination (4 F_{h/2} − F_h)/3 of the two interval maps. Generalized-α's interval map has an error
expansion C₂h² + C₃h³ + …, so the combination's error is O(h³): on the paper's benchmark the interval
maps at M = 5 are 400 times more accurate than with 2M = 10 steps alone (docs/theory.md §2.5). The
Jacobian is the same combination of the two exact Jacobians, so it is exact; the two NLPs share the
node layout and hence the Jacobian pattern. Costs 3M steps per interval instead of M.

What the combination does not keep: the extrapolated end state satisfies Φ = 0 only to O(h³), and so
do the node states it is continuous with (node 0 keeps its kinematic rows). Each interval's first step
returns to Φ = 0 (index 3), so the drift does not accumulate; the Solution reports the largest |Φ| at the
nodes. Stiff modes that the step does not resolve have no such expansion (their discrete transients
decay like (−ρ∞)^M): there the gain is small or none (flexible benchmark, docs/validation.md §2.3).
"""
from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["ExtrapolatedNLP", "INTEGRATORS", "core_method"]

# solve_dms(integrator=...): "generalized-alpha" (the paper's), "extrapolated" (this module), "radau-iia"
# (the 3-stage Radau IIA steps of cpp/include/umdms/radau.hpp)
INTEGRATORS = ("generalized-alpha", "extrapolated", "radau-iia")


def core_method(integrator: str) -> str:
    """The core's step scheme (ShootingSettings.method, TranscriptionSettings.method) of an integrator:
    the extrapolation combines generalized-α interval maps."""
    return "radau-iia" if integrator == "radau-iia" else "generalized-alpha"


class ExtrapolatedNLP:
    """The NLP interface of :class:`umdms._core.ShootingNLP` (evaluate, jacobian_structure, objective,
    objective_hessian, dense, n_variables, n_constraints, step, settings) over two shooting NLPs of the
    same problem and N, with M and 2M steps per interval: values and Jacobian (4 fine − coarse)/3."""

    def __init__(self, coarse: Any, fine: Any) -> None:
        rows_c, cols_c = coarse.jacobian_structure()
        rows_f, cols_f = fine.jacobian_structure()
        if not (np.array_equal(rows_c, rows_f) and np.array_equal(cols_c, cols_f)):
            raise ValueError("extrapolation: the two shooting NLPs have different Jacobian patterns")
        self.coarse, self.fine = coarse, fine
        self.n_variables, self.n_constraints = fine.n_variables, fine.n_constraints
        self.step, self.settings = fine.step, fine.settings

    def jacobian_structure(self) -> tuple[np.ndarray, np.ndarray]:
        return self.fine.jacobian_structure()

    def evaluate(self, x: np.ndarray, with_jacobian: bool = True) -> dict[str, Any]:
        out_c = self.coarse.evaluate(x, with_jacobian)
        if not out_c["ok"]:
            return out_c
        out_f = self.fine.evaluate(x, with_jacobian)
        if not out_f["ok"]:
            return out_f
        out = dict(out_f)
        out["c"] = (4.0 * np.asarray(out_f["c"]) - np.asarray(out_c["c"])) / 3.0
        if with_jacobian:
            out["jac"] = (4.0 * np.asarray(out_f["jac"]) - np.asarray(out_c["jac"])) / 3.0
        return out

    def objective(self, x: np.ndarray) -> Any:
        return self.fine.objective(x)

    def objective_hessian(self, x: np.ndarray) -> np.ndarray:
        return self.fine.objective_hessian(x)

    def dense(self, x: np.ndarray) -> dict[str, Any]:
        """The steps of the fine integration (2M per interval) from the node values."""
        return self.fine.dense(x)
