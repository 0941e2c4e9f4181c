"""Stable inversion on the shooting discretization (umdms._stable_inversion_shooting) against the exact
stable inverse of a linear system, against the transcription's stable inversion on the paper's
benchmark, and against DMS on the flexible benchmark, where the transcription's does not converge."""
from __future__ import annotations

import numpy as np
import pytest

import umdms
from umdms.cli import FLEXIBLE_SOLVE
from umdms.examples import cart_three_arms_problem, flexible_cart_arms_problem
from umdms.stable_inversion import solve_stable_inversion

from test_stable_inversion import K, M2, exact_stable_inverse, mass_chain_with_output_between, two_mass_problem


def test_linear_non_minimum_phase_system_matches_the_exact_stable_inverse_to_second_order():
    """The inputs at the nodes converge to the exact bounded inverse like h²: the error ratio when N doubles
    lies in 3 … 5 (measured 3.2, 3.6, 3.4 from N = 40 to 320) and the error at N = 320 is below 5e-4 of
    the peak input (measured 2.4e-4)."""
    problem = two_mass_problem()
    errors = []
    for N in (160, 320):
        si = solve_stable_inversion(problem, N=N, M=5, discretization="shooting", progress=False)
        assert si.success, si.message
        assert si.settings["resolved_unstable_poles"] == [[pytest.approx(np.sqrt(K / M2), rel=1e-9), 0.0]]
        F_exact = exact_stable_inverse(problem, si.t_nodes)
        errors.append(np.max(np.abs(si.u_nodes[:, 0] - F_exact)) / np.max(np.abs(F_exact)))
    assert errors[1] < 5e-4
    assert 3.0 < errors[0] / errors[1] < 5.0, errors


def test_agrees_with_the_transcription_on_the_rigid_benchmark():
    """Same step (5 ms), two discretizations of the same boundary value problem: the internal coordinate
    β agrees to 1e-5 rad (measured 3.5e-6 of a 0.151 rad peak), the inputs to 1 % of their peak
    (measured 0.36 %: DMS inputs are linear over the 25 ms intervals, the transcription's per step)."""
    problem = cart_three_arms_problem()
    dt = solve_stable_inversion(problem, N=400, progress=False)
    sh = solve_stable_inversion(problem, N=80, M=5, discretization="shooting", progress=False)
    assert dt.success and sh.success, (dt.message, sh.message)
    assert sh.settings["resolved_unstable_poles"] and np.allclose(dt.t, sh.t)
    assert np.abs(dt.q @ problem.internal - sh.q @ problem.internal).max() < 1e-5
    assert np.all(np.abs(dt.u - sh.u).max(axis=0) < 1e-2 * np.abs(dt.u).max(axis=0))
    assert sh.output_error()["nodes_max"] < 1e-9


def link_deformation(sol):
    from umdms.examples.flexible_cart_arms import link_nodes
    names = sol.model.coordinate_names
    root, tip = (names.index(f"{k}.theta") for k in (link_nodes(sol.model)[0], link_nodes(sol.model)[-1]))
    return sol.q[:, tip] - sol.q[:, root]


@pytest.mark.parametrize("n", [2, pytest.param(8, marks=pytest.mark.slow)])
def test_flexible_benchmark_agrees_with_dms(n):
    """The issue's comparison, far inside its 2 %: peak inputs and peak tip rotation of stable inversion
    and of the strain-energy DMS agree to 1e-4 (measured 1e-6 … 1e-7), the input histories to 5e-3 of
    their peaks (measured 2e-5 at n = 2, 2e-3 at n = 8: DMS lets the strip start 1e-5 rad bent).
    Parallel equals serial."""
    problem = flexible_cart_arms_problem(n)
    si = solve_stable_inversion(problem, N=80, M=5, discretization="shooting", threads=2, progress=False,
                                **FLEXIBLE_SOLVE)
    dms = umdms.solve_dms(problem, N=80, M=5, rho_inf=0.8, threads=2, progress=False, **FLEXIBLE_SOLVE)
    assert si.success and dms.success, (si.message, dms.message)
    assert si.iterations <= 10 and si.output_error()["nodes_max"] < 1e-9
    peak_u_si, peak_u_dms = np.abs(si.u).max(axis=0), np.abs(dms.u).max(axis=0)
    assert np.all(np.abs(peak_u_si - peak_u_dms) < 1e-4 * peak_u_dms)
    rot_si, rot_dms = link_deformation(si), link_deformation(dms)
    assert abs(np.abs(rot_si).max() - np.abs(rot_dms).max()) < 1e-4 * np.abs(rot_dms).max()
    assert np.all(np.abs(si.u - dms.u).max(axis=0) < 5e-3 * peak_u_dms)
    if n == 2:
        serial = solve_stable_inversion(problem, N=80, M=5, discretization="shooting", threads=1, progress=False,
                                        **FLEXIBLE_SOLVE)
        assert np.array_equal(serial.u_nodes, si.u_nodes)


def test_transcription_fails_where_shooting_converges():
    """On the undamped strip the transcription refuses (its poles on the imaginary axis are counted as
    neither side); with damping 1e-4 s its Newton does not converge (docs/flexible.md §4). The shooting
    discretization solves both: the shear-rotation modes on the axis are unresolved and start at zero."""
    with pytest.raises(ValueError, match="hyperbolic"):
        solve_stable_inversion(flexible_cart_arms_problem(2), N=80, progress=False)
    damped = flexible_cart_arms_problem(2, damping=1e-4)
    dt = solve_stable_inversion(damped, N=80, max_iter=8, progress=False)
    assert not dt.success
    sh = solve_stable_inversion(damped, N=80, M=5, discretization="shooting", progress=False, **FLEXIBLE_SOLVE)
    assert sh.success, sh.message
    # an integrator that cannot take the steps: a failed result that says why, no exception
    starved = solve_stable_inversion(damped, N=80, M=5, discretization="shooting", progress=False, newton_tol=1e-13,
                                     newton_max_iter=1)
    assert not starved.success and "cannot be integrated" in starved.message and starved.iterations == 0


def test_a_grid_that_does_not_resolve_the_unstable_zero_is_refused():
    """h = 12.5 ms puts the strip's slowest unstable pole (139 1/s) at h|λ| = 1.74: fixed at t0 it would
    give the causal inverse (peak inputs of 3000 N and more instead of 68 N, reported as converged);
    the call names the step it needs instead."""
    with pytest.raises(ValueError, match=r"does not resolve the unstable zero-dynamics pole 139.2 1/s .*h <= 0.00718 s"):
        solve_stable_inversion(flexible_cart_arms_problem(2), N=160, M=1, discretization="shooting", progress=False,
                               **FLEXIBLE_SOLVE)


def test_arguments_and_undamped_zeros():
    problem = mass_chain_with_output_between(damping=0.0)
    with pytest.raises(ValueError, match="imaginary axis"):
        solve_stable_inversion(problem, N=40, discretization="shooting", progress=False)
    with pytest.raises(ValueError, match="discretization must be one of"):
        solve_stable_inversion(problem, N=40, discretization="collocation", progress=False)
    with pytest.raises(ValueError, match="newton_tol"):
        solve_stable_inversion(cart_three_arms_problem(), N=40, discretization="shooting", newton_tol=0.0,
                               progress=False)


def test_extrapolated_stable_inversion_tracks_better():
    """The extrapolated interval maps in the shooting stable inversion: 2 + 4 steps track the benchmark
    ten times better than generalized-α with 5 (the same gain as in DMS); the option needs the shooting
    discretization."""
    problem = cart_three_arms_problem()
    plain = solve_stable_inversion(problem, N=80, M=5, discretization="shooting", progress=False)
    extrap = solve_stable_inversion(problem, N=80, M=2, discretization="shooting", integrator="extrapolated",
                                    progress=False)
    assert extrap.success and extrap.settings["M"] == 4
    assert extrap.verify().tracking_error < 0.1 * plain.verify().tracking_error
    with pytest.raises(ValueError, match="needs discretization='shooting'"):
        solve_stable_inversion(problem, N=80, integrator="extrapolated", progress=False)
