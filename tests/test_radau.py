"""Radau IIA for the index-3 DAE (cpp/include/umdms/radau.hpp): orders in positions, velocities and
multipliers, exact interval derivatives, L-stability, and its use by DMS and the shooting stable inversion."""
from __future__ import annotations

import numpy as np
import pytest

import umdms
from test_integrator import double_pendulum, rotational_oscillator
from test_sensitivity import MODEL, H, random_consistent_state
from umdms.examples import cart_three_arms_problem


# s stages: positions of order 2s − 1, velocities of order s, multipliers of order s − 1 (s > 1) on an
# index-3 system (Hairer, Lubich & Roche 1989); s = 1 (implicit Euler) is first order in all three. The
# steps lie where each order is asymptotic on the double pendulum's fall.
ORDERS = {1: ((1, 1, 1), (0.1 / 32, 0.1 / 64, 0.1 / 128)), 2: ((3, 2, 1), (0.05, 0.025, 0.0125)),
          3: ((5, 3, 2), (0.025, 0.0125, 0.00625))}


@pytest.mark.parametrize("stages", [1, 2, 3])
def test_orders_in_positions_velocities_and_multipliers_on_the_double_pendulum(stages):
    """Constraints nonlinear in the angles (a ground hinge at the body node would make them linear, and
    the orders those of an ODE). The reference: three stages at h = 0.1/128."""
    model, T, h_ref = double_pendulum(), 1.0, 0.1 / 128
    fine = umdms.simulate(model, model.q_ref, np.zeros(model.nq), 0.0, T, h_ref, method="radau-iia", tol=1e-14)
    expected, steps = ORDERS[stages]
    errors = []
    for h in steps:
        res = umdms.simulate(model, model.q_ref, np.zeros(model.nq), 0.0, T, h, method="radau-iia", stages=stages,
                             tol=1e-14)
        k = int(round(h / h_ref))
        errors.append([np.abs(res.q - fine.q[::k]).max(), np.abs(res.v - fine.v[::k]).max(),
                       np.abs(res.lam - fine.lam[::k]).max()])
    observed = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(observed - expected) < 0.25), f"s = {stages}: orders {observed}, errors {errors}"


def fd_jacobian(p0, M, stages):
    # Wider steps than generalized-α's test (test_sensitivity.py): a column that vanishes exactly (an end
    # state that does not depend on a coordinate the constraints fix) holds only the differences'
    # round-off, 1e-13/eps of the velocities that come from position differences over h.
    eps = np.r_[np.full(32, 1e-4), np.full(6, 1e-1)]

    def end(p):
        out = umdms.interval_map(MODEL, p[:16], p[16:32], p[32:35], p[35:], 0.0, H, M, tol=1e-14,
                                 sensitivities=False, method="radau-iia", stages=stages)
        return np.concatenate([out.q_end, out.v_end])

    cols = []
    for j in range(p0.size):
        d = np.zeros_like(p0)
        d[j] = eps[j]
        f = [end(p0 + k * d) for k in (-2, -1, 1, 2)]
        cols.append((f[0] - 8 * f[1] + 8 * f[2] - f[3]) / (12 * eps[j]))
    return np.array(cols).T


@pytest.mark.parametrize("stages, M, seed, off_manifold", [(1, 3, 0, False), (2, 1, 0, False), (2, 4, 1, True),
                                                          (3, 1, 1, False), (3, 3, 0, False), (3, 4, 7, True)])
def test_interval_jacobian_matches_central_differences(stages, M, seed, off_manifold):
    q0, v0, u0, u1 = random_consistent_state(seed)
    if off_manifold:  # the NLP moves node states off the manifold
        q0 = q0 + 1e-4 * np.random.default_rng(seed).standard_normal(16)
    out = umdms.interval_map(MODEL, q0, v0, u0, u1, 0.0, H, M, tol=1e-14, method="radau-iia", stages=stages)
    J_fd = fd_jacobian(np.concatenate([q0, v0, u0, u1]), M, stages)
    norms = np.linalg.norm(J_fd, axis=0)
    err = np.linalg.norm(out.jacobian - J_fd, axis=0) / (1e-6 * norms + 1e-9 * norms.max())
    assert err.max() < 1.0, f"worst column {err.argmax()}: {err.max():.3g}"


def test_interval_map_equals_simulate_with_linear_inputs():
    """The two drivers of the step agree. The inputs at the stage times are checked against an exact
    solution in tests/test_verify.py (the Radau replay of a linear system driven by piecewise-linear
    inputs matches its matrix exponential to 1e-11)."""
    q0, v0, u0, u1 = random_consistent_state(3)
    M = 6
    out = umdms.interval_map(MODEL, q0, v0, u0, u1, 0.2, H, M, store_steps=True, method="radau-iia")
    w = np.linspace(0.0, 1.0, M + 1)[:, None]
    sim = umdms.simulate(MODEL, q0, v0, 0.2, 0.2 + M * H, H, (1 - w) * u0 + w * u1, consistency_tol=1e-6,
                         method="radau-iia")
    # the same steps; the inputs at the stage times differ in rounding (weights of u0, u1 against samples)
    assert np.max(np.abs(out.steps["q"] - sim.q)) < 1e-12 and np.max(np.abs(out.steps["lam"] - sim.lam)) < 1e-9
    assert np.max(np.abs(out.q_end - sim.q[-1])) < 1e-12 and np.max(np.abs(out.v_end - sim.v[-1])) < 1e-12


@pytest.mark.parametrize("stages", [1, 2, 3])
def test_a_stiff_mode_is_damped_within_steps_where_generalized_alpha_keeps_rho_inf(stages):
    """L-stability: at ωh = 100 one step multiplies the mode by |R(iωh)| ≈ 0.01, 0.02, 0.03 (s = 1, 2, 3;
    R(∞) = 0); the energy falls below 0.05² of its value per step."""
    model, h = rotational_oscillator(1e4), 0.01
    radau = umdms.simulate(model, [0.1], [0.0], 0.0, 3 * h, h, method="radau-iia", stages=stages, tol=1e-14)
    alpha = umdms.simulate(model, [0.1], [0.0], 0.0, 3 * h, h, rho_inf=0.8, tol=1e-14)
    energy = lambda res: 0.5 * res.v[:, 0] ** 2 + 0.5 * 1e8 * res.q[:, 0] ** 2  # noqa: E731
    assert np.all(energy(radau)[1:] / energy(radau)[:-1] < 0.05**2)
    assert energy(alpha)[-1] / energy(alpha)[0] > 0.1  # ρ∞⁶ of it, about: no such damping


@pytest.mark.parametrize("stages", [2, 3])
def test_velocity_constraint_drift_has_the_velocities_order(stages):
    """Φ(q) = 0 holds at every step by construction (q_{n+1} = Q_s); B v = 0 is not imposed and drifts
    like the velocities' error, h^s (double pendulum: measured 1.94, 1.98 for s = 2 and 2.93, 2.99 for
    s = 3)."""
    model = double_pendulum()
    drift = []
    for h in (0.025, 0.0125, 0.00625):
        res = umdms.simulate(model, model.q_ref, np.zeros(model.nq), 0.0, 1.0, h, method="radau-iia", stages=stages,
                             tol=1e-14)
        drift.append(max(np.abs(model.evaluate(q, what="B").B @ v).max() for q, v in zip(res.q, res.v)))
    observed = np.log2(np.array(drift[:-1]) / np.array(drift[1:]))
    assert np.all(np.abs(observed - stages) < 0.25), (drift, observed)


@pytest.fixture(scope="module")
def radau_solution():
    return umdms.solve_dms(cart_three_arms_problem(), N=80, M=1, integrator="radau-iia", threads=2, progress=False)


def test_dms_with_radau_tracks_the_benchmark_30_times_closer_than_generalized_alpha(radau_solution):
    """The paper's benchmark at N = 80: one 3-stage step per interval against generalized-α's five
    (docs/validation.md §2.4). The independent replay's tracking error, not the solve's own."""
    sol = radau_solution
    assert sol.success and sol.settings["integrator"] == "radau-iia"
    alpha = umdms.solve_dms(cart_three_arms_problem(), N=80, M=5, threads=2, progress=False)
    e_radau, e_alpha = sol.verify().tracking_error, alpha.verify().tracking_error
    assert e_radau < 2e-6 and e_radau < e_alpha / 30, (e_radau, e_alpha)
    # the node states lie on the constraints: every step of the scheme ends on Φ = 0
    phi = max(np.abs(sol.model.evaluate(q, what="Phi").Phi).max() for q in sol.q_nodes)
    assert phi < 1e-9


def test_dms_with_radau_is_bit_identical_for_any_thread_count(radau_solution):
    serial = umdms.solve_dms(cart_three_arms_problem(), N=80, M=1, integrator="radau-iia", threads=1, progress=False)
    assert np.array_equal(serial.u_nodes, radau_solution.u_nodes)
    assert np.array_equal(serial.q, radau_solution.q)


def test_shooting_stable_inversion_with_radau_tracks_better():
    """The same interval map in the shooting stable inversion: one Radau step per interval tracks the
    benchmark ten times better than five generalized-α steps, as in DMS."""
    problem = cart_three_arms_problem()
    plain = umdms.solve_stable_inversion(problem, N=80, M=5, discretization="shooting", progress=False)
    radau = umdms.solve_stable_inversion(problem, N=80, M=1, discretization="shooting", integrator="radau-iia",
                                         progress=False)
    assert radau.success and radau.settings["integrator"] == "radau-iia"
    assert radau.verify().tracking_error < 0.1 * plain.verify().tracking_error


def test_accuracy_request_with_radau_is_met_at_once_or_names_N():
    """With gravity, one Radau step per interval already meets 2e-6 m (measured 8.9e-7, where
    generalized-α needs M = 96 for 1e-5); below the N = 80 floor of the task's time discretization
    (the outputs pinned at the nodes, ~9e-7 m) the loop stops and names N."""
    from test_verify import gravity_problem
    met = umdms.solve_dms(gravity_problem(), N=80, M=1, integrator="radau-iia", threads=2, progress=False,
                          accuracy=2e-6)
    acc = met.settings["accuracy"]
    assert met.success and acc["met"] and len(acc["rounds"]) == 1 and acc["order"] == 3
    floor = umdms.solve_dms(gravity_problem(), N=80, M=1, integrator="radau-iia", threads=2, progress=False,
                            accuracy=1e-7)
    assert not floor.success and "increase N" in floor.message and floor.settings["accuracy"]["M"] < 200


@pytest.mark.parametrize("stages", [1, 2, 3])
def test_radau_transcription_jacobian_matches_central_differences(stages):
    from helpers import nlp_derivative_errors
    from umdms.shooting import rigid_motion
    from umdms.transcription import _radau_guess
    problem, N = cart_three_arms_problem(), 4
    t = np.linspace(problem.t0, problem.tf, N + 1)
    rigid = rigid_motion(problem, t)
    Y, Yd, _ = problem.trajectory.evaluate(t)
    settings = umdms._core.TranscriptionSettings(K=N, t0=problem.t0, tf=problem.tf, method="radau-iia",
                                                 stages=stages)
    nlp = umdms._core.TranscriptionNLP(problem.model.core, settings, Y, problem.objective_terms(N, rigid.q), Yd[0])
    x = 0.3 * np.random.default_rng(5).standard_normal(nlp.n_variables)
    if stages == 3:  # near the guess too (its layout is solve_dt's)
        x = _radau_guess(problem, t, rigid, rigid.v) + 1e-3 * np.random.default_rng(5).standard_normal(nlp.n_variables)
    duplicates, jac_error, missed, grad_error = nlp_derivative_errors(nlp, x)
    assert duplicates == 0 and jac_error < 1e-7 and missed < 1e-7  # the pattern misses no entry
    assert umdms._core.TranscriptionNLP.jacobian_nonzeros(problem.model.core, N, settings) == nlp.n_nonzeros
    assert grad_error < 1e-6 and np.abs(nlp.evaluate(x, False)["grad"]).max() > 0


def test_radau_transcription_agrees_with_radau_shooting(radau_solution):
    """DT with 80 Radau steps and DMS with 80 intervals of one Radau step discretize alike; they differ by
    DT's output rate condition at t0 (measured: β within 2.9e-5 of a 0.151 rad peak, inputs within 1.1e-3
    of their peaks), and both track to 9.2e-7 m."""
    problem = cart_three_arms_problem()
    dt = umdms.solve_dt(problem, N=80, integrator="radau-iia", progress=False)
    assert dt.success and dt.settings["integrator"] == "radau-iia"
    beta_dt, beta_dms = dt.q_nodes @ problem.internal, radau_solution.q_nodes @ problem.internal
    assert np.abs(beta_dt - beta_dms).max() < 1e-3 * np.abs(beta_dms).max()
    peak = np.abs(radau_solution.u_nodes).max(axis=0)
    assert np.all(np.abs(dt.u_nodes - radau_solution.u_nodes).max(axis=0) < 3e-3 * peak)
    assert dt.verify().tracking_error < 2e-6
    # λ(t0) is the consistent start's, as DMS's first column; λ(t_n) the last stage's
    assert np.abs(dt.lam - radau_solution.lam).max() < 3e-3 * np.abs(radau_solution.lam).max()
    with pytest.raises(ValueError, match="integrator must be one of"):
        umdms.solve_dt(problem, N=10, integrator="extrapolated", progress=False)


def test_bad_method_and_stages_are_named():
    q0, v0, u0, u1 = random_consistent_state(0)
    with pytest.raises(ValueError, match="method must be one of"):
        umdms.interval_map(MODEL, q0, v0, u0, u1, 0.0, H, 2, method="radau")
    with pytest.raises(ValueError, match="stages must be 1, 2 or 3"):
        umdms.interval_map(MODEL, q0, v0, u0, u1, 0.0, H, 2, method="radau-iia", stages=4)
    with pytest.raises(ValueError, match="stages must be"):
        umdms.simulate(MODEL, q0, v0, 0.0, 0.01, H, np.zeros((3, 3)), method="radau-iia", stages=0,
                       consistency_tol=1e-6)
    with pytest.raises(ValueError, match="integrator='radau-iia' needs discretization='shooting'"):
        umdms.solve_stable_inversion(cart_three_arms_problem(), integrator="radau-iia")
    with pytest.raises(ValueError, match="stages must be 1, 2 or 3"):
        umdms._core.ShootingNLP(MODEL.core, umdms._core.ShootingSettings(N=4, M=1, method="radau-iia", stages=5),
                                np.zeros((5, 3)), [])
