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
    # the tracking error is a maximum over the replay's own (finer) steps: the exact one over the same times
    t_fine = rep.t[0] + rep.h * np.arange(round((rep.t[-1] - rep.t[0]) / rep.h) + 1)
    exact = float(np.abs(exact_replay(sol, t_fine) - problem.trajectory(t_fine)[:, 0]).max())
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


def test_accuracy_limited_by_N_stops_and_says_so():
    """At N = 40 the benchmark's tracking error has a floor of 1.7e-5 m whatever M (the outputs are
    pinned at the nodes only): asked for 1e-6 the loop sees its second round gain far less than the h²
    law predicts and stops, naming N, instead of running on to max_M."""
    sol = umdms.solve_dms(cart_three_arms_problem(), N=40, M=5, threads=2, progress=False, accuracy=1e-6)
    acc = sol.settings["accuracy"]
    assert not sol.success and not acc["met"] and len(acc["rounds"]) == 2
    assert "increase N" in sol.message and acc["M"] < 200


def test_solution_with_a_local_trajectory_pickles():
    """A trajectory class defined in a function does not pickle; the Solution still does, without it."""
    import pickle

    from umdms import trajectory as tr

    class Local(tr.Trajectory):
        n_outputs = 1

        def __init__(self, inner):
            self.inner = inner

        def _evaluate(self, t):
            return self.inner.evaluate(t)

    p = two_mass_dms_problem()
    local = umdms.InverseDynamicsProblem(p.model, Local(p.trajectory), p.t0, p.tf, p.terms)
    sol = umdms.solve_dms(local, N=20, M=5, threads=1, progress=False)
    assert sol.verify().tracking_error > 0
    back = pickle.loads(pickle.dumps(sol))
    assert back == sol and back.trajectory is None
    assert back.verify(p.trajectory).tracking_error == sol.verify().tracking_error


def test_accuracy_arguments():
    problem = two_mass_dms_problem()
    for bad in (0.0, -1e-3, float("nan")):
        with pytest.raises(ValueError, match="accuracy"):
            umdms.solve_dms(problem, N=10, accuracy=bad, progress=False)
    with pytest.raises(TypeError, match="accuracy"):
        umdms.solve_dms(problem, N=10, accuracy="fine", progress=False)
    with pytest.raises(ValueError, match="max_M"):
        umdms.solve_dms(problem, N=10, accuracy=1e-3, max_M=0, progress=False)
    with pytest.raises(ValueError, match="max_M must be >= M = 8"):
        umdms.solve_dms(problem, N=10, M=8, accuracy=1e-3, max_M=5, progress=False)


def interval_end(model, sol, k, M):
    H = sol.t_nodes[1] - sol.t_nodes[0]
    r = umdms.interval_map(model, sol.q_nodes[k], sol.v_nodes[k], sol.u_nodes[k], sol.u_nodes[k + 1], sol.t_nodes[k],
                           H / M, M, sensitivities=False, tol=1e-13, max_iter=100)
    return np.concatenate([r.q_end, r.v_end])


def test_extrapolated_interval_map_is_third_order_in_the_positions():
    """On a benchmark interval, against 1280 steps: generalized-α's end positions converge 4× per halving
    of h (second order), the extrapolation (4 F_{h/2} − F_h)/3 of M and 2M steps 7× or more (measured 14
    and 19, between third and fourth order), and at M = 4 they are 100 times more accurate than 2M = 8
    steps alone. The end velocities do not gain (measured 0.5× … 1.7× at M = 2 … 8: they carry the
    transient of generalized-α's algorithmic acceleration, which has no expansion in h at small M)."""
    problem = cart_three_arms_problem()
    sol = umdms.solve_dms(problem, N=80, M=5, threads=2, progress=False)
    model, k, r = problem.model, 40, problem.model.nq
    ref = interval_end(model, sol, k, 1280)
    plain, extrap = [], []
    for M in (2, 4, 8):
        a, b = interval_end(model, sol, k, M), interval_end(model, sol, k, 2 * M)
        plain.append(np.abs(b - ref)[:r].max())
        extrap.append(np.abs((4 * b - a) / 3 - ref)[:r].max())
    print("plain", plain, "extrapolated", extrap)
    assert all(3.8 < plain[i] / plain[i + 1] < 4.2 for i in range(2))
    assert all(extrap[i] / extrap[i + 1] > 7.0 for i in range(2))
    assert extrap[1] < 1e-2 * plain[1]


def test_extrapolated_dms_jacobian_and_accuracy():
    """The extrapolated NLP's Jacobian is the derivative of its constraints (central differences along
    random directions, 1e-6); on the benchmark, 2 + 4 steps per interval track 20 times better than
    generalized-α with 5 (measured 2.7e-6 against 6.4e-5 m) and the nodes drift off Φ = 0 by O(h³)
    only (measured 8e-11)."""
    from umdms._extrapolation import ExtrapolatedNLP
    problem = cart_three_arms_problem()
    N = 10
    t = problem.t0 + (problem.tf - problem.t0) * np.arange(N + 1) / N
    from umdms.shooting import rigid_motion
    rig = rigid_motion(problem, t)
    x = np.hstack([rig.q, rig.v, rig.u]).ravel()
    x = x + 1e-3 * np.random.default_rng(2).standard_normal(x.size)

    def nlp(M):
        s = umdms._core.ShootingSettings(N=N, M=M, t0=problem.t0, tf=problem.tf, newton=umdms._core.NewtonSettings(tol=1e-13))
        return umdms._core.ShootingNLP(problem.model.core, s, problem.trajectory(t), problem.objective_terms(N, rig.q))

    ex = ExtrapolatedNLP(nlp(2), nlp(4))
    out = ex.evaluate(x, True)
    rows, cols = ex.jacobian_structure()
    J = np.zeros((ex.n_constraints, ex.n_variables))
    np.add.at(J, (rows, cols), out["jac"])
    rng = np.random.default_rng(4)
    for _ in range(3):
        d = rng.standard_normal(x.size)
        eps = 1e-6
        fd = (np.asarray(ex.evaluate(x + eps * d, False)["c"]) - np.asarray(ex.evaluate(x - eps * d, False)["c"])) / (2 * eps)
        assert np.abs(fd - J @ d).max() < 1e-6 * np.abs(J @ d).max()
    plain = umdms.solve_dms(problem, N=80, M=5, threads=2, progress=False)
    extrap = umdms.solve_dms(problem, N=80, M=2, threads=2, progress=False, integrator="extrapolated")
    assert extrap.success and extrap.settings["M"] == 4 and extrap.settings["integrator"] == "extrapolated"
    assert extrap.verify().tracking_error < 0.1 * plain.verify().tracking_error
    assert extrap.settings["extrapolation"]["node_constraint_drift"] < 1e-8
    assert np.isnan(extrap.verify().solve_step_error)
    with pytest.raises(ValueError, match="integrator must be one of"):
        umdms.solve_dms(problem, N=10, integrator="rk4", progress=False)


def test_three_methods_track_alike():
    """DMS, direct transcription and both stable inversions of the benchmark, verified by the same
    replay: their true tracking errors agree within 10 % (measured 6.44e-5, 6.30e-5, 6.30e-5 and 6.44e-5
    m), though their dense errors differ by orders of magnitude."""
    p = cart_three_arms_problem()
    sols = [umdms.solve_dms(p, N=80, M=5, threads=2, progress=False), umdms.solve_dt(p, N=400, progress=False),
            umdms.solve_stable_inversion(p, N=400, progress=False),
            umdms.solve_stable_inversion(p, N=80, M=5, discretization="shooting", progress=False)]
    errors = [s.verify().tracking_error for s in sols]
    assert all(s.success for s in sols)
    assert max(errors) < 1.1 * min(errors), errors
