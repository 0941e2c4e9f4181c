"""The exact derivative of the shooting-interval map against central differences of the same map."""
from __future__ import annotations

import threading

import numpy as np
import pytest

import umdms
from helpers import central_jacobian
from umdms.examples import cart_three_arms, cart_three_arms_absolute

MODEL = cart_three_arms()
H = 0.005


def random_consistent_state(seed: int):
    rng = np.random.default_rng(seed)
    rel = np.array([0.2 * rng.standard_normal(), 2.0 + 0.3 * rng.standard_normal(),
                    -2.4 + 0.3 * rng.standard_normal(), 0.2 * rng.standard_normal()])
    q0 = cart_three_arms_absolute(*rel)
    v0 = central_jacobian(lambda p: cart_three_arms_absolute(*p), rel) @ rng.standard_normal(4)
    return q0, v0, 5.0 * rng.standard_normal(3), 5.0 * rng.standard_normal(3)


def end_state(p, M, rho):
    out = umdms.interval_map(MODEL, p[:16], p[16:32], p[32:35], p[35:], 0.0, H, M, rho_inf=rho, tol=1e-14,
                             sensitivities=False)
    return np.concatenate([out.q_end, out.v_end])


def fd_jacobian(p0, M, rho):
    # Steps balance truncation and round-off: states are O(1); the end state moves by O(h²) per unit input.
    # Fourth-order differences: a start off the manifold (a perturbed x8 breaks a hinge) makes a column
    # of norm 600 whose second-order difference carries a 3e-6 truncation error at 1e-5.
    eps = np.r_[np.full(32, 1e-5), np.full(6, 1e-2)]
    cols = []
    for j in range(p0.size):
        d = np.zeros_like(p0)
        d[j] = eps[j]
        f = [end_state(p0 + k * d, M, rho) for k in (-2, -1, 1, 2)]
        cols.append((f[0] - 8 * f[1] + 8 * f[2] - f[3]) / (12 * eps[j]))
    return np.array(cols).T


def column_errors(J, J_fd):
    """Relative error per column. A column that vanishes in exact arithmetic (at ρ∞ = 0 the end state of one
    step does not depend on the velocity of a massless node) holds only the differences' round-off, so a
    column is measured against at least 1e-6 of the largest: its error must still be below 1e-12 of it."""
    norms = np.linalg.norm(J_fd, axis=0)
    return np.linalg.norm(J - J_fd, axis=0) / np.maximum(norms, 1e-6 * norms.max())


@pytest.mark.parametrize("M, rho", [(1, 0.0), (3, 0.5), (5, 0.8), (3, 1.0), (10, 0.8)])
@pytest.mark.parametrize("seed", [0, 1])
def test_interval_jacobian_matches_central_differences_in_every_column(M, rho, seed):
    q0, v0, u0, u1 = random_consistent_state(seed)
    out = umdms.interval_map(MODEL, q0, v0, u0, u1, 0.0, H, M, rho_inf=rho, tol=1e-14)
    assert out.jacobian.shape == (32, 38)
    J_fd = fd_jacobian(np.concatenate([q0, v0, u0, u1]), M, rho)
    col_err = column_errors(out.jacobian, J_fd)
    assert np.max(col_err) < 1e-6, f"worst column {np.argmax(col_err)}: {np.max(col_err):.2e}"


def test_interval_jacobian_at_an_inconsistent_state():
    """The NLP moves node states off the manifold; the derivative must stay exact there too."""
    q0, v0, u0, u1 = random_consistent_state(7)
    q0 = q0 + 1e-4 * np.random.default_rng(7).standard_normal(16)
    out = umdms.interval_map(MODEL, q0, v0, u0, u1, 0.0, H, 4, rho_inf=0.8, tol=1e-14)
    J_fd = fd_jacobian(np.concatenate([q0, v0, u0, u1]), 4, 0.8)
    col_err = column_errors(out.jacobian, J_fd)
    assert np.max(col_err) < 1e-6


def test_interval_map_equals_simulate_with_linear_inputs():
    q0, v0, u0, u1 = random_consistent_state(3)
    M = 6
    out = umdms.interval_map(MODEL, q0, v0, u0, u1, 0.2, H, M, store_steps=True)
    w = np.linspace(0.0, 1.0, M + 1)[:, None]
    sim = umdms.simulate(MODEL, q0, v0, 0.2, 0.2 + M * H, H, (1 - w) * u0 + w * u1, consistency_tol=1e-6)
    assert np.max(np.abs(out.steps["q"] - sim.q)) < 1e-12
    assert np.max(np.abs(out.q_end - sim.q[-1])) < 1e-12 and np.max(np.abs(out.v_end - sim.v[-1])) < 1e-12


def test_two_threads_give_the_serial_results():
    states = [random_consistent_state(s) for s in range(8)]

    def run(state):
        return umdms.interval_map(MODEL, *state, 0.0, H, 5).jacobian

    serial = [run(s) for s in states]
    results = [None] * len(states)

    def worker(idx):
        for i in idx:
            results[i] = run(states[i])

    threads = [threading.Thread(target=worker, args=(range(k, len(states), 2),)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(serial, results):
        assert np.array_equal(a, b)
    assert np.array_equal(run(states[0]), serial[0])  # and a repeated call equals the first


def test_interval_jacobian_without_constraints():
    """m = 0: the null space of B is everything; a free body with a spring to ground and two inputs."""
    b = umdms.ModelBuilder("free_body")
    b.add_node("G", x=umdms.fixed(0.0), y=umdms.fixed(0.0), theta=umdms.fixed(0.0))
    b.add_node("A", x=0.5, y=0.2, theta=0.3)
    b.add_rigid_body("A", mass=1.5, com=(0.2, 0.1), inertia=0.2)
    b.add_translational_spring("G", "A", stiffness=40.0, damping=0.5, rest_length=0.3, offset_b=(0.1, 0.0))
    b.add_rotational_spring("G", "A", stiffness=10.0, damping=0.1)
    b.set_gravity((0.0, -9.81))
    b.add_force_input("A", "x", name="F")
    b.add_torque_input("A", name="T")
    model = b.build()
    x0 = np.array([0.5, 0.2, 0.3, 0.1, -0.4, 1.0, 2.0, -1.0, 0.5, 3.0])

    def end(p):
        o = umdms.interval_map(model, p[:3], p[3:6], p[6:8], p[8:], 0.0, 0.01, 4, tol=1e-14, sensitivities=False)
        return np.concatenate([o.q_end, o.v_end])

    J = umdms.interval_map(model, x0[:3], x0[3:6], x0[6:8], x0[8:], 0.0, 0.01, 4, tol=1e-14).jacobian
    J_fd = central_jacobian(end, x0, eps=1e-5)
    col_err = np.linalg.norm(J - J_fd, axis=0) / np.linalg.norm(J_fd, axis=0)
    assert np.max(col_err) < 1e-6
