"""An integrator that shares nothing with umdms' generalized-α but the model's evaluation: BDF2 (the first
step backward Euler) on the index-3 DAE M q̈ + g + Bᵀλ − A u = 0, Φ(q) = 0, in numpy, for replays that
check computed inputs independently of the scheme that computed them (tests/test_flexible.py,
bench/flexible_studies.py §6).

Each step solves for q_{n+1} and λ̃ = h² λ with v, q̈ from the BDF formulas
(v = (3q − 4q_n + q_{n−1})/(2h), q̈ = (3v − 4v_n + v_{n−1})/(2h)) by Newton on [h²(c_a M + c_v C_t + K_t)
Bᵀ; B 0], the model's own tangents. BDF2 is A-stable and damps unresolved stiff modes, so it runs a
model with 2.4e6 rad/s modes at h = 1e-4 s; it is second order, so a sequence of halved steps shows
its own convergence. Python per step: for tests and benchmarks, not for the package.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from umdms import _core


class ReplayError(RuntimeError):
    """Newton did not converge in a step."""


def bdf2_replay(model, q0: np.ndarray, v0: np.ndarray, t0: float, tf: float, h: float,
                u_of: Callable[[float], np.ndarray], tol: float = 1e-11, max_iter: int = 30
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, Q, V) of the DAE from (q0, v0) at t0 to tf with the inputs u_of(t), steps of (about) h.
    Raises ReplayError where a step's Newton does not converge to |Δq|∞ ≤ tol (1 + |q|∞), |Φ|∞ ≤ tol."""
    r, m = model.nq, model.n_constraints
    n = max(1, int(round((tf - t0) / h)))
    h = (tf - t0) / n
    A = np.asarray(model.A)
    d = model.new_data()
    flags = _core.MASS | _core.FORCES | _core.CONSTRAINTS | _core.TANGENT
    t = t0 + h * np.arange(n + 1)
    Q, V = np.zeros((n + 1, r)), np.zeros((n + 1, r))
    Q[0], V[0] = q0, v0
    lam = np.zeros(m)
    J = np.zeros((r + m, r + m))
    for k in range(n):
        if k == 0:  # backward Euler
            cv, ca = 1.0 / h, 1.0 / h ** 2
            v_of = lambda q: (q - Q[0]) / h  # noqa: E731
            a_of = lambda v: (v - V[0]) / h  # noqa: E731
            q = Q[0] + h * V[0]
        else:
            cv, ca = 1.5 / h, 2.25 / h ** 2
            v_of = lambda q, k=k: (3 * q - 4 * Q[k] + Q[k - 1]) / (2 * h)  # noqa: E731
            a_of = lambda v, k=k: (3 * v - 4 * V[k] + V[k - 1]) / (2 * h)  # noqa: E731
            q = 2 * Q[k] - Q[k - 1]
        u = u_of(t[k + 1])
        lt = h ** 2 * lam
        for it in range(max_iter + 1):
            v = v_of(q)
            a = a_of(v)
            _core.evaluate(model.core, d, q, v, a, lt / h ** 2, t[k + 1], flags)
            res = np.concatenate([h ** 2 * (d.M @ a + d.g - A @ u) + d.B.T @ lt, d.Phi])
            J[:r, :r] = h ** 2 * (ca * d.M + cv * d.Ct + d.Kt)
            J[:r, r:] = d.B.T
            J[r:, :r] = d.B
            dx = np.linalg.solve(J, -res)
            q, lt = q + dx[:r], lt + dx[r:]
            if np.abs(dx[:r]).max() <= tol * (1 + np.abs(q).max()) and np.abs(d.Phi).max() <= tol:
                break
        else:
            raise ReplayError(f"BDF2: Newton did not converge in step {k + 1} (t = {t[k + 1]:.6f})")
        Q[k + 1], V[k + 1], lam = q, v_of(q), lt / h ** 2
    return t, Q, V
