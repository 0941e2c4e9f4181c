"""Solution.verify: the open-loop replay's tracking error against an exact solution of the replayed
motion, its error estimate bracketing the exact error, and the benchmark figures it reports."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

import umdms
from umdms.examples import cart_three_arms_problem

from test_stable_inversion import K, L, M1, M2, two_mass_problem


def two_mass_dms_problem():
    """The two-mass system of the stable-inversion tests with the DMS objective ∫(x1 − x2 − (x1 − x2)_e)²:
    the spring's deviation from the rigid motion (its plain length would pull the masses through each
    other, out of the linear range of the exact replay)."""
    p = two_mass_problem()
    return umdms.InverseDynamicsProblem(p.model, p.trajectory, p.t0, p.tf,
                                        umdms.objective.internal_deviation({"P1.x": 1.0, "P2.x": -1.0}))


def exact_replay(sol, t):
    """y(t) of the two-mass system (linear while x2 > x1) under the node inputs, linear between
    the nodes, from the first node's state: the matrix exponential of the system augmented with the
    input, its slope and the spring's rest length, interval by interval."""
    A = np.zeros((7, 7))  # state (x1, x2, v1, v2, F, dF/dt, 1)
    A[0, 2] = A[1, 3] = 1.0
    A[2, :] = [-K / M1, K / M1, 0, 0, 1 / M1, 0, -K * L / M1]
    A[3, :] = [K / M2, -K / M2, 0, 0, 0, 0, K * L / M2]
    A[4, 5] = 1.0
    z = np.concatenate([sol.q_nodes[0], sol.v_nodes[0], [sol.u_nodes[0, 0], 0.0, 1.0]])
    y = np.empty(len(t))
    tn, un = sol.t_nodes, sol.u_nodes[:, 0]
    for j in range(len(tn) - 1):
        z[4], z[5] = un[j], (un[j + 1] - un[j]) / (tn[j + 1] - tn[j])
        sel = (t >= tn[j] - 1e-12) & (t <= tn[j + 1] + 1e-12)
        for i in np.flatnonzero(sel):
            zi = sla.expm(A * (t[i] - tn[j])) @ z
            y[i] = 2.0 * zi[1] - zi[0]
        z = sla.expm(A * (tn[j + 1] - tn[j])) @ z
    return y


def test_tracking_error_brackets_the_exact_one():
    """The replay's tracking error equals the exact one (matrix exponential) within its own error
    estimate (3× it, plus rounding), that estimate is small against the error (converged), the solve's
    dense error understates the truth, and the error at the solve's own step is within 3× of it."""
    problem = two_mass_dms_problem()
    sol = umdms.solve_dms(problem, N=40, M=5, threads=1, progress=False)
    assert sol.success, sol.message
    rep = sol.verify()
    assert np.all(rep.y[:, 0] > 0) and np.all(sol.q[:, 1] > sol.q[:, 0])  # the exact replay's linear range
    y_exact = exact_replay(sol, rep.t)
    exact = float(np.abs(y_exact - problem.trajectory(rep.t)[:, 0]).max())
    print(f"exact {exact:.4e}, verify {rep.tracking_error:.4e} ± {rep.replay_error:.1e}, "
          f"dense {sol.output_error()['dense_max']:.2e}, solve step {rep.solve_step_error:.2e}")
    assert rep.converged and rep.replay_error < 0.1 * rep.tracking_error
    assert abs(rep.tracking_error - exact) <= 3 * rep.replay_error + 1e-12
    assert np.abs(rep.y[:, 0] - y_exact).max() <= 3 * rep.replay_error + 1e-12
    assert sol.output_error()["dense_max"] < 0.5 * exact  # the self-consistent figure is optimistic
    assert exact / 3 <= rep.solve_step_error <= 3 * exact
    assert rep.local_defects.shape == (40, 3) and np.all(np.isfinite(rep.local_defects))
    assert 0 < rep.discretization_error <= rep.tracking_error


def test_benchmark_figures_and_repeatability():
    """The paper's benchmark at N = 80, M = 5: the true tracking error is 6.4e-5 m (an independent
    simulator gives 6.5e-5 m), a hundred times the dense error of 6.5e-7 m; a second call gives the same
    report; the summary is JSON-ready."""
    sol = umdms.solve_dms(cart_three_arms_problem(), N=80, M=5, threads=2, progress=False)
    rep = sol.verify()
    assert 5e-5 < rep.tracking_error < 8e-5 and rep.converged
    assert rep.tracking_error > 50 * sol.output_error()["dense_max"]
    again = sol.verify()
    assert again.tracking_error == rep.tracking_error and np.array_equal(again.y, rep.y)
    import json
    assert json.loads(json.dumps(rep.summary()))["refinements"] == rep.refinements


def test_loaded_solution_needs_the_trajectory(tmp_path):
    problem = two_mass_dms_problem()
    sol = umdms.solve_dms(problem, N=20, M=5, threads=1, progress=False)
    loaded = umdms.load(sol.save(tmp_path / "s.npz"))
    with pytest.raises(ValueError, match="trajectory"):
        loaded.verify()
    assert loaded.verify(problem.trajectory).tracking_error == sol.verify().tracking_error
    with pytest.raises(ValueError, match="outputs"):
        sol.verify(cart_three_arms_problem().trajectory)
    with pytest.raises(ValueError, match="max_refinements"):
        sol.verify(max_refinements=1, first_refinement=2)


def gravity_problem():
    from umdms.examples import cart_three_arms_data
    data = cart_three_arms_data()
    data["gravity"] = [0.0, -9.81]
    return cart_three_arms_problem(objective="beta_deviation", data=data)


def test_accuracy_request_refines_until_the_replay_meets_it():
    """With gravity (open-loop unstable plant) M = 5 tracks to 2.6e-3 m; asked for 2e-4 m the solve picks
    M from the h² law (22), warm-starts it from the M = 5 nodes and meets the request (measured 1.3e-4);
    the report is the returned solution's own verify()."""
    sol = umdms.solve_dms(gravity_problem(), N=80, M=5, threads=2, progress=False, accuracy=2e-4)
    acc = sol.settings["accuracy"]
    assert sol.success and acc["met"] and acc["reached"] <= 2e-4
    assert [r["M"] for r in acc["rounds"]][0] == 5 and acc["rounds"][0]["tracking_error"] > 1e-3
    assert len(acc["rounds"]) == 2 and acc["M"] == sol.settings["M"] == acc["rounds"][-1]["M"]
    assert sol.verify().tracking_error == acc["reached"]
    assert sol.settings["initial_guess"] == "warm_start"


def test_accuracy_not_met_is_a_failure_that_says_so():
    sol = umdms.solve_dms(gravity_problem(), N=80, M=5, threads=2, progress=False, accuracy=1e-5, max_M=10)
    acc = sol.settings["accuracy"]
    assert not sol.success and not acc["met"] and acc["M"] == 10
    assert "accuracy 1.00e-05 not met" in sol.message and "max_M = 10" in sol.message
    assert acc["reached"] > 1e-5


def test_accuracy_arguments():
    problem = two_mass_dms_problem()
    for bad in (0.0, -1e-3, float("nan")):
        with pytest.raises(ValueError, match="accuracy"):
            umdms.solve_dms(problem, N=10, accuracy=bad, progress=False)
    with pytest.raises(TypeError, match="accuracy"):
        umdms.solve_dms(problem, N=10, accuracy="fine", progress=False)
    with pytest.raises(ValueError, match="max_M"):
        umdms.solve_dms(problem, N=10, accuracy=1e-3, max_M=0, progress=False)
