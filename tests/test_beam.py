"""The planar beam element (cpp/src/evaluate.cpp, `contribute(const Beam&...)`) against known results.

Each tolerance comes from the discretization error of the element that the test states: linear
interpolation with one-point (midpoint) integration. For the linear cantilever that error is known in
closed form (the element's rotations are exact at the nodes, its deflection is their trapezoidal
integral), elsewhere it is O(h²) and is checked by its rate under mesh doubling. docs/validation.md §7
has the numbers.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize

import umdms
from helpers import central_jacobian, rel_error
from umdms import _core, fixed

CLAMP = dict(x=fixed(0.0), y=fixed(0.0), theta=fixed(0.0))


def cantilever(n: int, *, L: float = 1.0, EA: float, GA: float, EI: float, rhoA: float = 1.0,
               rhoI: float = 1e-6, tip_mass: float = 0.0, damping: float = 0.0):
    """A straight beam along x clamped at the origin, n equal elements; returns (model, tip node)."""
    b = umdms.ModelBuilder("cantilever")
    b.add_node("root", **CLAMP)
    nodes = b.mesh_beam("root", length=L, elements=n, EA=EA, GA=GA, EI=EI, rhoA=rhoA, rhoI=rhoI,
                        damping=damping, prefix="n")
    if tip_mass > 0.0:
        b.add_point_mass(nodes[-1], mass=tip_mass)
    return b.build(), nodes[-1]


def tip_indices(model, tip):
    return model.index(tip, "x"), model.index(tip, "y"), model.index(tip, "theta")


def static_solve(model, q0, loads, *, tol=1e-10, max_iter=30):
    """Newton on g(q) − f = 0 with Kt through the load steps `loads` (each f (r,), applied in order).

    Converged when the Newton step is below tol times the displacement from q_ref: the residual itself
    stalls at the rounding of the axial forces (EA·1e-16), far above a small bending load of a slender
    beam, while that rounding moves q only by (EA·1e-16)/EA.
    """
    q = np.array(q0, dtype=float)
    for f in loads:
        for _ in range(max_iter):
            ev = model.evaluate(q, what=("g", "Kt"))
            dq = np.linalg.solve(ev.Kt, ev.g - f)
            q -= dq
            if np.linalg.norm(dq) <= tol * np.linalg.norm(q - model.q_ref):
                break
        else:
            raise AssertionError(f"Newton did not converge: |dq| = {np.linalg.norm(dq):.3e}")
    return q


def frequencies(model, k: int):
    """The k lowest ω of K φ = ω² M φ at the reference (K = Kt, M consistent, both symmetric).

    Solved as the k largest μ = 1/ω² of M φ = μ K φ: a slender beam's shear-rotation modes (GA/ρI per
    element) lie ~1e19 above ω₁², which leaves the smallest ω² of the direct pencil without digits, while
    the largest eigenvalues of the inverse pencil keep their relative precision.
    """
    ev = model.evaluate(model.q_ref, what=("M", "Kt"))
    mu = scipy.linalg.eigh(ev.M, ev.Kt, eigvals_only=True)
    return 1.0 / np.sqrt(mu[::-1][:k])


def free_chain(n: int = 3, *, damping: float = 0.0):
    """A free straight chain along a skew direction (no node grounded), no gravity; returns the model."""
    b = umdms.ModelBuilder("chain")
    b.add_node("root", x=0.2, y=-0.1, theta=0.4)
    b.mesh_beam("root", length=1.2, elements=n, EA=50.0, GA=30.0, EI=2.0, rhoA=0.7, rhoI=0.01,
                damping=damping, prefix="n")
    return b.build()


def rigidly_moved(q_ref: np.ndarray, alpha: float, c) -> np.ndarray:
    """q_ref (x, y, theta per node) rotated by alpha about the origin and translated by c."""
    P = q_ref.reshape(-1, 3)
    R = np.array([[np.cos(alpha), -np.sin(alpha)], [np.sin(alpha), np.cos(alpha)]])
    return np.column_stack([P[:, :2] @ R.T + c, P[:, 2] + alpha]).ravel()


# ---------------------------------------------------------------- 1. strain energy
def test_strain_energy_is_nonnegative_its_gradient_is_g_and_matches_central_differences():
    model = free_chain()
    beams = [0, 1, 2]
    rng = np.random.default_rng(19)
    Q = model.q_ref + 0.3 * rng.standard_normal((6, model.nq))
    U, dU = _core.beam_strain_energy(model.core, beams, Q)
    assert U.shape == (6,) and dU.shape == (6, model.nq)
    assert np.all(U > 0.0)  # strained everywhere: > 0, not only ≥ 0
    for k in range(Q.shape[0]):
        fd = central_jacobian(lambda q: _core.beam_strain_energy(model.core, beams, q[None, :])[0], Q[k])[0]
        assert rel_error(dU[k], fd) < 1e-8
        # without gravity and at zero velocity the beams' forces in g are exactly +∂U/∂q
        assert rel_error(model.evaluate(Q[k], what="g").g, dU[k]) < 1e-13
    # U is additive over the elements
    parts = sum(_core.beam_strain_energy(model.core, [k], Q)[0] for k in beams)
    np.testing.assert_allclose(parts, U, rtol=1e-13)


@pytest.mark.parametrize("alpha", [0.7, 2.5, -3.0, 2 * np.pi + 0.4])
def test_rigid_motion_of_a_straight_mesh_is_stress_free(alpha):
    """Objectivity: a finite rotation plus translation of the stress-free mesh leaves U = 0 and g = 0
    (to rounding: ε = t·d − 1 cancels to 1e-16, so |g| ≲ EA·1e-15)."""
    model = free_chain()
    q = rigidly_moved(model.q_ref, alpha, np.array([3.0, -1.5]))
    U, dU = _core.beam_strain_energy(model.core, [0, 1, 2], q[None, :])
    assert U[0] <= 1e-28
    g = model.evaluate(q, what="g").g
    assert np.abs(g).max() <= 50.0 * 1e-14 and np.abs(dU).max() <= 50.0 * 1e-14
    # a rigid motion with a strained configuration keeps U (the strains are invariant)
    rng = np.random.default_rng(3)
    q1 = model.q_ref + 0.2 * rng.standard_normal(model.nq)
    U1 = _core.beam_strain_energy(model.core, [0, 1, 2], q1[None, :])[0]
    U2 = _core.beam_strain_energy(model.core, [0, 1, 2], rigidly_moved(q1, alpha, np.array([-0.4, 2.0]))[None, :])[0]
    assert U2[0] == pytest.approx(U1[0], rel=1e-12)
