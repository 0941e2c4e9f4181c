"""Central finite differences and comparisons shared by the tests."""
from __future__ import annotations

from typing import Callable

import numpy as np


def central_jacobian(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """∂f/∂x by central differences, columns by coordinate."""
    x = np.asarray(x, dtype=float)
    f0 = np.atleast_1d(f(x))
    J = np.zeros((f0.size, x.size))
    for j in range(x.size):
        dx = np.zeros_like(x)
        dx[j] = eps
        J[:, j] = (np.atleast_1d(f(x + dx)) - np.atleast_1d(f(x - dx))) / (2 * eps)
    return J


def rel_error(analytic: np.ndarray, reference: np.ndarray) -> float:
    """‖analytic − reference‖ / ‖reference‖ (Frobenius); absolute when the reference is zero."""
    diff = np.linalg.norm(np.asarray(analytic) - np.asarray(reference))
    scale = np.linalg.norm(reference)
    return float(diff / scale) if scale > 0 else float(diff)


def nlp_derivative_errors(nlp, x: np.ndarray) -> tuple[int, float, float, float]:
    """At x, for an NLP of the core (evaluate, jacobian_structure, objective): (duplicate triplets, relative
    error of the triplet Jacobian against central differences, the largest difference quotient outside
    the pattern, relative error of the gradient)."""
    out = nlp.evaluate(x, True)
    rows, cols = nlp.jacobian_structure()
    J = np.zeros((nlp.n_constraints, nlp.n_variables))
    J[rows, cols] = out["jac"]
    J_fd = central_jacobian(lambda xx: nlp.evaluate(xx, False)["c"], x, eps=1e-6)
    outside = np.ones_like(J, dtype=bool)
    outside[rows, cols] = False
    g_fd = central_jacobian(lambda xx: np.array([nlp.objective(xx)[0]]), x, eps=1e-6)[0]
    return (rows.size - len(set(zip(rows.tolist(), cols.tolist()))), rel_error(J, J_fd),
            float(np.max(np.abs(J_fd[outside]))), rel_error(out["grad"], g_fd))


def unreachable_task(problem):
    """The benchmark task with the end effector sent along a 3 m arc (the arms reach 2 m)."""
    import umdms
    from umdms import trajectory

    far = trajectory.Stack(trajectory.Constant([0.0]),
                           trajectory.PathTrajectory(trajectory.CircularArc((1.0, 0.5), 3.0, np.pi, 0),
                                                     trajectory.RestToRest(0.2, 1.7)))
    return umdms.InverseDynamicsProblem(problem.model, far, 0.0, 2.0, umdms.objective.internal({"theta8": 1.0}))
