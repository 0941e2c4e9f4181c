"""The sparse LU of the integrator's step (cpp/include/umdms/step_matrix.hpp): for a meshed beam it gives
the dense LU's steps and exact derivatives to rounding, and "auto" picks it only for large sparse models."""
from __future__ import annotations

import numpy as np
import pytest

import umdms
from umdms import _core
from umdms.examples import cart_three_arms
from umdms.examples.flexible_cart_arms import flexible_cart_arms, flexible_cart_arms_initial_configuration

H = 0.005


def start(model, seed: int = 0):
    """The benchmark's rest configuration, its strip's nodes pushed off by up to 1e-5 (an NLP iterate:
    strained, inconsistent), a random velocity and inputs."""
    rng = np.random.default_rng(seed)
    q0 = flexible_cart_arms_initial_configuration(model) + 1e-5 * rng.standard_normal(model.nq)
    return q0, 0.1 * rng.standard_normal(model.nq), np.array([10.0, 10.0, 5.0]), np.array([12.0, 8.0, 4.0])


def interval(model, p, M, linear_algebra, sensitivities=True):
    r, s = model.nq, model.n_inputs
    return umdms.interval_map(model, p[:r], p[r:2 * r], p[2 * r:2 * r + s], p[2 * r + s:], 0.0, H, M, tol=1e-13,
                              sensitivities=sensitivities, linear_algebra=linear_algebra)


def test_auto_chooses_sparse_for_a_finely_meshed_beam_only():
    density16, sparse16 = _core.step_matrix_pattern(flexible_cart_arms(16).core)
    density12, sparse12 = _core.step_matrix_pattern(flexible_cart_arms(12).core)
    assert sparse16 and density16 < 0.15  # r + m = 69
    assert not sparse12 and density12 < 0.15  # r + m = 57: where the two LUs cost the same
    assert not _core.step_matrix_pattern(cart_three_arms().core)[1]


@pytest.mark.parametrize("n", [12, 16])
def test_sparse_steps_and_derivatives_equal_the_dense_ones(n):
    model = flexible_cart_arms(n)
    p = np.concatenate(start(model))
    dense, sparse = interval(model, p, 5, "dense"), interval(model, p, 5, "sparse")
    scale = np.abs(dense.q_end).max()
    assert np.abs(sparse.q_end - dense.q_end).max() < 1e-13 * scale
    assert np.abs(sparse.v_end - dense.v_end).max() < 1e-11 * max(1.0, np.abs(dense.v_end).max())
    J, Js = dense.jacobian, sparse.jacobian
    assert np.abs(Js - J).max() < 1e-10 * np.abs(J).max()
    assert sparse.newton_iterations == dense.newton_iterations


def test_an_explicit_sparse_lu_serves_small_and_rigid_models_too():
    """Below the size where "auto" looks at the pattern, "sparse" finds it on demand."""
    model = flexible_cart_arms(2)
    p = np.concatenate(start(model))
    dense, sparse = interval(model, p, 5, "dense"), interval(model, p, 5, "sparse")
    assert np.abs(sparse.jacobian - dense.jacobian).max() < 1e-10 * np.abs(dense.jacobian).max()
    rigid = cart_three_arms()
    q0, r = rigid.q_ref, rigid.nq
    runs = [umdms.interval_map(rigid, q0, np.zeros(r), [1.0, 2.0, 0.5], [2.0, 1.0, 0.0], 0.0, H, 5, linear_algebra=la)
            for la in ("dense", "sparse")]
    assert np.abs(runs[1].q_end - runs[0].q_end).max() < 1e-13
    assert np.abs(runs[1].jacobian - runs[0].jacobian).max() < 1e-10 * np.abs(runs[0].jacobian).max()


def test_sparse_derivative_matches_central_differences_of_the_dense_map():
    """Independent of the dense path's derivative: fourth-order differences of the dense map, column by
    column. The strained strip makes columns of norm 1e4 whose differences are truncation-bound at one
    step and round-off-bound at a tenth of it, so each column takes the best of three steps a decade
    apart (a wrong derivative agrees at none of them)."""
    model = flexible_cart_arms(12)
    r = model.nq
    p0 = np.concatenate(start(model, seed=3))
    J = interval(model, p0, 3, "sparse").jacobian
    best = np.full(p0.size, np.inf)
    for scale in (1.0, 0.1, 0.01):
        eps = scale * np.r_[np.full(r, 1e-6), np.full(r, 1e-3), np.full(6, 1e-2)]
        cols = []
        for j in range(p0.size):
            d = np.zeros_like(p0)
            d[j] = eps[j]
            f = [interval(model, p0 + k * d, 3, "dense", sensitivities=False) for k in (-2, -1, 1, 2)]
            f = [np.concatenate([x.q_end, x.v_end]) for x in f]
            cols.append((f[0] - 8 * f[1] + 8 * f[2] - f[3]) / (12 * eps[j]))
        J_fd = np.array(cols).T
        norms = np.linalg.norm(J_fd, axis=0)
        best = np.minimum(best, np.linalg.norm(J - J_fd, axis=0) / np.maximum(norms, 1e-6 * norms.max()))
    assert best.max() < 1e-6, f"worst column {best.argmax()}: {best.max():.2e}"


def test_simulation_with_the_sparse_lu_equals_the_dense_one():
    model = flexible_cart_arms(16)
    q0 = flexible_cart_arms_initial_configuration(model)
    u = lambda t: np.array([20.0 * np.sin(10 * t), 5.0, -2.0 * t])  # noqa: E731
    runs = [umdms.simulate(model, q0, np.zeros(model.nq), 0.0, 0.2, H, u, linear_algebra=la)
            for la in ("dense", "sparse", "auto")]
    assert np.abs(runs[1].q - runs[0].q).max() < 1e-12
    np.testing.assert_array_equal(runs[2].q, runs[1].q)  # auto is the sparse path here


def test_a_bad_linear_algebra_is_refused_by_name():
    model = flexible_cart_arms(2)
    q0 = flexible_cart_arms_initial_configuration(model)
    with pytest.raises(ValueError, match="linear_algebra"):
        umdms.simulate(model, q0, np.zeros(model.nq), 0.0, 0.01, H, linear_algebra="banded")
    with pytest.raises(ValueError, match="linear_algebra"):
        _core.NewtonSettings(linear_algebra="lapack")
