"""Direct transcription: exact sparse derivatives, and agreement with direct multiple shooting."""
from __future__ import annotations

import numpy as np
import pytest

import umdms
from helpers import nlp_derivative_errors, unreachable_task
from umdms import _core
from umdms.examples import cart_three_arms_problem
from umdms.shooting import rigid_motion

PROBLEM = cart_three_arms_problem()


def small_dt(N=6):
    t = np.linspace(PROBLEM.t0, PROBLEM.tf, N + 1)
    rigid = rigid_motion(PROBLEM, t)
    Y, Yd, _ = PROBLEM.trajectory.evaluate(t)
    settings = _core.TranscriptionSettings(K=N, t0=PROBLEM.t0, tf=PROBLEM.tf, rho_inf=0.8)
    nlp = _core.TranscriptionNLP(PROBLEM.model.core, settings, Y, PROBLEM.objective_terms(N, rigid.q), Yd[0])
    vdot = np.gradient(rigid.v, t[1] - t[0], axis=0)
    x0 = np.hstack([rigid.q, rigid.v, vdot, vdot, rigid.lam, rigid.u]).ravel()
    return nlp, x0


def test_dt_jacobian_and_gradient_match_central_differences():
    nlp, x0 = small_dt()
    x = x0 + 1e-3 * np.random.default_rng(5).standard_normal(x0.size)
    duplicates, jac_error, missed, grad_error = nlp_derivative_errors(nlp, x)
    assert duplicates == 0 and jac_error < 1e-6 and grad_error < 1e-6
    assert missed < 1e-7  # the discovered pattern misses no entry


def test_dt_agrees_with_dms_on_the_same_time_grid():
    """DT with 120 steps against DMS with N = 40, M = 3 (same h): the same bounded inverse (measured: β
    0.023 % and T1 1.1 % of their peaks apart; bounds about 10× and 3× that)."""
    dt = umdms.solve_dt(PROBLEM, N=120, progress=False)
    dms = umdms.solve_dms(PROBLEM, N=40, M=3, threads=2, progress=False)
    assert dt.success, dt.message
    assert dms.success, dms.message
    assert np.allclose(dt.t, dms.t)
    peak = np.max(np.abs(dms.internal))
    assert np.max(np.abs(dt.internal - dms.internal)) <= 0.003 * peak
    T1 = 1  # the torque of arm 1
    assert np.max(np.abs(dt.u[:, T1] - dms.u[:, T1])) <= 0.03 * np.max(np.abs(dms.u[:, T1]))
    assert dt.output_error()["dense_max"] < 1e-8  # DT enforces the outputs at every step
    # and the output rate at t0 (the task starts at rest); DMS's comes out near it by itself
    D = PROBLEM.model.evaluate(dt.q[0], what="D").D
    assert np.max(np.abs(D @ dt.v[0] - PROBLEM.trajectory.evaluate(PROBLEM.t0)[1])) < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("rho_inf", [0.8, 0.0])
def test_dt_360_steps_agrees_with_dms_120_intervals(rho_inf):
    """DT with 360 steps against DMS with N = 120, M = 3 (same h): β and T1 within 0.5 % of their peaks
    (measured: β 0.013 %, T1 0.12 % at ρ∞ = 0.8; 0.025 % and 0.16 % at ρ∞ = 0). Without the
    output rate condition at t0, DT does not converge at ρ∞ = 0.8 and its T1 zig-zags 13 % off.
    Without the second-order start of DMS's intervals, β is 2.1 % off at ρ∞ = 0 (a0 = v̇0 there is a
    whole step off what a approximates), hence the tighter 0.5 % on β. DT runs the SQP here (its
    default); with Ipopt its convergence depends on rounding."""
    dt = umdms.solve_dt(PROBLEM, N=360, rho_inf=rho_inf, progress=False)
    dms = umdms.solve_dms(PROBLEM, N=120, M=3, rho_inf=rho_inf, threads=2, progress=False,
                          ipopt_options={"tol": 1e-9, "constr_viol_tol": 1e-6})
    assert dt.success and dt.status == 0, dt.message
    assert dms.success, dms.message
    assert np.allclose(dt.t, dms.t)
    assert np.max(np.abs(dt.internal - dms.internal)) <= 0.005 * np.max(np.abs(dms.internal))
    T1 = 1
    assert np.max(np.abs(dt.u[:, T1] - dms.u[:, T1])) <= 0.005 * np.max(np.abs(dms.u[:, T1]))


def test_dt_by_the_sqp_and_by_ipopt_reach_the_same_optimum():
    """Two independent NLP solvers on the DT NLP of 90 steps: the same inputs and internal motion (to
    far below the 5 % that DT and DMS are held to), and the SQP within a few iterations."""
    sqp = umdms.solve_dt(PROBLEM, N=90, progress=False, nlp_solver="sqp", tol=1e-8)
    ipopt = umdms.solve_dt(PROBLEM, N=90, progress=False, nlp_solver="ipopt", tol=1e-8)
    assert sqp.success and ipopt.success, (sqp.message, ipopt.message)
    assert sqp.settings["nlp_solver"] == "sqp" and ipopt.settings["nlp_solver"] == "ipopt"
    for a, b in ((sqp.u, ipopt.u), (sqp.internal, ipopt.internal)):
        assert np.max(np.abs(a - b)) <= 1e-4 * np.max(np.abs(b))
    assert sqp.iterations <= 5


@pytest.mark.parametrize("kwargs, match", [({"N": 0}, "N must be >= 1"), ({"rho_inf": 2.0}, "rho_inf"),
                                           ({"tol": 0.0}, "tol must be > 0"),
                                           ({"nlp_solver": "newton"}, "nlp_solver must be one of"),
                                           ({"threads": 0}, "threads")])
def test_dt_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        umdms.solve_dt(PROBLEM, progress=False, **kwargs)


def test_dt_unreachable_task_raises_before_any_ipopt_work():
    """The rigid-motion guess finds no equilibrium for the unreachable target: ValueError from solve_dt."""
    problem = unreachable_task(PROBLEM)
    with pytest.raises(ValueError, match="no equilibrium configuration"):
        umdms.solve_dt(problem, N=30, progress=False)


def test_dt_that_runs_out_of_iterations_reports_it():
    """Two iterations cannot reach tol from the rigid guess: success False, Ipopt's status and
    message, and the iterate it stopped at (not the guess)."""
    sol = umdms.solve_dt(PROBLEM, N=60, max_iter=2, progress=False)
    assert not sol.success
    assert sol.status == -1 and "Maximum number of iterations" in sol.message
    assert sol.iterations == 2
    assert sol.objective > 0.0  # the rigid guess has β = 0, J = 0


@pytest.mark.parametrize("tol, options, expected", [
    (1e-6, {}, (1e-5, 1e-6)),
    (1e-6, {"tol": 1e-8}, (1e-7, 1e-6)),  # run_ipopt keeps constr_viol_tol at the argument
    (1e-6, {"constr_viol_tol": 1e-9}, (1e-5, 1e-9)),
])
def test_dt_acceptable_stop_follows_the_tolerances_ipopt_uses(tol, options, expected):
    """The acceptable stop loosens optimality to 10·tol and keeps the constraint tolerance Ipopt itself
    uses, also when ipopt_options change tol or constr_viol_tol; a user's own acceptable_* wins."""
    sol = umdms.solve_dt(PROBLEM, N=30, tol=tol, progress=False, ipopt_options=options)
    used = sol.settings["solver_options"]
    assert sol.success, sol.message
    assert (used["acceptable_tol"], used["acceptable_constr_viol_tol"]) == pytest.approx(expected)
    assert used["acceptable_constr_viol_tol"] == used["constr_viol_tol"]
    assert used["acceptable_dual_inf_tol"] == 1.0
    off = umdms.solve_dt(PROBLEM, N=30, progress=False, ipopt_options={"acceptable_iter": 0})
    assert off.settings["solver_options"]["acceptable_iter"] == 0
