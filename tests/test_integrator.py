"""Generalized-α index-3 integration: order, constraints, energy, numerical damping, robustness."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import umdms
from umdms import _core, fixed
from umdms.examples import (cart_three_arms, cart_three_arms_absolute, cart_three_arms_absolute_velocity,
                            cart_three_arms_initial_configuration)

RHOS = (0.0, 0.5, 0.8, 1.0)
M_P, LC, J_P, G = 1.3, 0.45, 0.08, 9.81  # pendulum: mass, com distance, inertia about the com, gravity


def pendulum() -> umdms.Model:
    """A rigid body on a hinge to ground, in absolute coordinates (x, y, θ of the body node)."""
    b = umdms.ModelBuilder("pendulum")
    b.add_node("O", x=fixed(0.0), y=fixed(0.0))
    b.add_node("A", x=0.0, y=0.0, theta=0.0)
    b.add_rigid_body("A", mass=M_P, com=(LC, 0.0), inertia=J_P)
    b.add_hinge("O", "A")
    b.set_gravity((0.0, -G))
    return b.build()


def pendulum_reference(theta0: float, T: float):
    """θ(t) of (J + m lc²) θ̈ = −m g lc cos θ, the relative-coordinate ODE, to 1e-13 (dense)."""
    Jo = J_P + M_P * LC**2
    sol = solve_ivp(lambda t, x: [x[1], -M_P * G * LC * np.cos(x[0]) / Jo], (0.0, T), [theta0, 0.0],
                    method="DOP853", rtol=1e-13, atol=1e-13, dense_output=True)
    return lambda t: sol.sol(t)[0]


def pendulum_energy(res: umdms.SimulationResult, model: umdms.Model) -> np.ndarray:
    kinetic = np.array([0.5 * v @ model.evaluate(q, what="M").M @ v for q, v in zip(res.q, res.v)])
    return kinetic + M_P * G * LC * np.sin(res.q[:, 2])


@pytest.mark.parametrize("rho", RHOS)
def test_second_order_convergence_against_the_relative_coordinate_ode(rho):
    """Error in θ at the fixed times t = 0.01 k (the coarsest grid), maximum over k, for h, h/2, h/4."""
    model, T, th0 = pendulum(), 1.0, 0.3
    ref = pendulum_reference(th0, T)
    t_fixed = np.linspace(0.0, T, 101)
    errors = []
    for h in (0.01, 0.005, 0.0025):
        res = umdms.simulate(model, [0.0, 0.0, th0], np.zeros(3), 0.0, T, h, rho_inf=rho, tol=1e-13)
        stride = int(round(0.01 / h))
        errors.append(np.max(np.abs(res.q[::stride, 2] - ref(t_fixed))))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 3.7) & (ratios < 4.3)), f"rho={rho}: errors {errors}, ratios {ratios}"


def double_pendulum() -> umdms.Model:
    """Two bars joined by a rigid offset and a hinge: constraints nonlinear in θ (unlike a ground hinge)."""
    b = umdms.ModelBuilder("double_pendulum")
    b.add_node("O", x=fixed(0.0), y=fixed(0.0))
    b.add_node("A", x=0.0, y=0.0, theta=0.3)
    b.add_node("T", x=np.cos(0.3), y=np.sin(0.3))
    b.add_node("B", x=np.cos(0.3), y=np.sin(0.3), theta=-0.2)
    b.add_rigid_body("A", mass=1.0, com=(0.5, 0.0), inertia=1 / 12)
    b.add_rigid_body("B", mass=0.7, com=(0.4, 0.0), inertia=0.05)
    b.add_hinge("O", "A")
    b.add_rigid_offset("T", on="A", offset=(1.0, 0.0))
    b.add_hinge("T", "B")
    b.set_gravity((0.0, -G))
    return b.build()


@pytest.mark.parametrize("rho", (0.0, 0.8))
def test_position_constraints_hold_and_velocity_constraints_drift_as_h_squared(rho):
    model, tol = double_pendulum(), 1e-11
    q0 = model.q_ref
    drift = []
    for h in (0.01, 0.005):
        res = umdms.simulate(model, q0, np.zeros(model.nq), 0.0, 1.0, h, rho_inf=rho, tol=tol)
        phi = np.array([model.evaluate(q, what="Phi").Phi for q in res.q])
        bv = np.array([model.evaluate(q, what="B").B @ v for q, v in zip(res.q, res.v)])
        assert np.max(np.abs(phi)) <= tol
        drift.append(np.max(np.abs(bv)))
    assert drift[1] > 1e-9  # there is a drift to measure
    assert 3.0 < drift[0] / drift[1] < 5.0, drift


def test_energy_stays_bounded_for_rho_one():
    """Conservative pendulum, ρ∞ = 1, about 50 periods: the energy error oscillates, it does not drift."""
    model = pendulum()
    res = umdms.simulate(model, [0.0, 0.0, 0.3], np.zeros(3), 0.0, 60.0, 0.01, rho_inf=1.0, tol=1e-12)
    err = pendulum_energy(res, model) - pendulum_energy(res, model)[0]
    quarter = err.size // 4
    first, last = np.max(np.abs(err[:quarter])), np.max(np.abs(err[-quarter:]))
    assert first < 1e-3 * M_P * G * LC
    assert last < 1.5 * first, (first, last)


def rotational_oscillator(omega: float) -> umdms.Model:
    b = umdms.ModelBuilder("oscillator")
    b.add_node("G", theta=fixed(0.0))
    b.add_node("P", x=fixed(0.0), y=fixed(0.0), theta=0.0)
    b.add_rigid_body("P", mass=1.0, inertia=1.0)
    b.add_rotational_spring("G", "P", stiffness=omega**2)
    return b.build()


def amplification_matrix(omega: float, h: float, rho: float) -> np.ndarray:
    """One step of θ̈ + ω²θ = 0 as a linear map of (q, v, a), a the pseudo-acceleration."""
    stepper = _core.Stepper(rotational_oscillator(omega).core,
                            _core.IntegrationSettings(h=h, rho_inf=rho, newton=_core.NewtonSettings(tol=1e-12)))
    A = np.zeros((3, 3))
    for j, e in enumerate(np.eye(3)):
        s = stepper.start(e[:1], e[1:2], 0.0, np.zeros(0))
        s.a = e[2:]
        assert stepper.step(s, np.zeros(0)).converged
        A[:, j] = [s.q[0], s.v[0], s.a[0]]
    return A


@pytest.mark.parametrize("rho", [0.0, 0.5, 0.8, 1.0])
def test_shift_start_sets_the_pseudo_acceleration_of_the_shifted_time(rho):
    """The scheme's a approximates v̇(t + δ), δ = (α_m − α_f) h: shift_start puts a there by one Newmark
    step (γ = 1, β = ½) of length δ, O(δ²) off in general, while start() leaves a = v̇(t), off by δ v̈
    (0.005 at ρ∞ = 0.8 and 0.045 at ρ∞ = 0 here). On θ̈ = −ω² θ the step gives
    a = −ω² (θ0 + δ ω0) / (1 + ω² δ²/2)."""
    omega, h, th0, om0 = 3.0, 1e-2, 0.3, 0.5
    p = umdms.generalized_alpha_parameters(rho)
    delta = (p["alpha_m"] - p["alpha_f"]) * h
    stepper = _core.Stepper(rotational_oscillator(omega).core,
                            _core.IntegrationSettings(h=h, rho_inf=rho, newton=_core.NewtonSettings(tol=1e-12)))
    s = stepper.start([th0], [om0], 0.0, np.zeros(0))
    assert s.a[0] == s.vdot[0]
    stepper.shift_start(s, np.zeros(0), np.zeros(0))
    assert s.a[0] == pytest.approx(-omega**2 * (th0 + delta * om0) / (1 + 0.5 * (omega * delta) ** 2), rel=1e-10, abs=1e-14)
    exact = -omega**2 * (th0 * np.cos(omega * delta) + om0 / omega * np.sin(omega * delta))
    assert abs(s.a[0] - exact) <= 1.05 * 0.5 * omega**4 * delta**2 * th0 + 1e-12  # the leading δ² term
    assert s.vdot[0] == pytest.approx(-omega**2 * th0, rel=1e-12)  # the true acceleration stays that of t


@pytest.mark.parametrize("rho", RHOS)
def test_spectral_radius_at_high_frequency_equals_rho_inf(rho):
    # The limit eigenvalue is triple, so the eigenvalues converge like (ωh)^(-2/3): take ωh = 1e12.
    spectral_radius = np.max(np.abs(np.linalg.eigvals(amplification_matrix(1.0, 1e12, rho))))
    assert abs(spectral_radius - rho) < 1e-6
    # And the method damps nothing of a well-resolved oscillation (second-order accuracy).
    low = np.max(np.abs(np.linalg.eigvals(amplification_matrix(1.0, 1e-2, rho))))
    assert abs(low - 1.0) < 1e-6


def test_parameters_follow_chung_hulbert():
    for rho in RHOS:
        p = umdms.generalized_alpha_parameters(rho)
        am, af = (2 * rho - 1) / (rho + 1), rho / (rho + 1)
        assert p["alpha_m"] == pytest.approx(am) and p["alpha_f"] == pytest.approx(af)
        assert p["gamma"] == pytest.approx(0.5 + af - am) and p["beta"] == pytest.approx(0.25 * (1 + af - am) ** 2)


def benchmark_energy(model, res, k):
    kinetic = np.array([0.5 * v @ model.evaluate(q, what="M").M @ v for q, v in zip(res.q, res.v)])
    beta = res.q[:, 13] - res.q[:, 8]
    return kinetic + 0.5 * k * beta**2


def test_benchmark_released_from_a_deformed_state_loses_energy_only_through_the_damper():
    """u = 0, β(0) = 0.2 rad, ρ∞ = 1: E_n − E_0 + ∫ d β̇² dt vanishes to O(h²), and E never grows
    beyond that."""
    data = umdms.examples.cart_three_arms_data()
    k, d = data["passive_joint"]["stiffness"], data["passive_joint"]["damping"]
    model = cart_three_arms()
    q0 = cart_three_arms_absolute(0.0, 2.0, -2.4, 0.2)
    balance = []
    for h in (2e-3, 1e-3):
        res = umdms.simulate(model, q0, np.zeros(16), 0.0, 2.0, h, np.zeros((int(round(2.0 / h)) + 1, 3)),
                             rho_inf=1.0, tol=1e-12)
        E = benchmark_energy(model, res, k)
        beta_dot = res.v[:, 13] - res.v[:, 8]
        dissipated = np.concatenate([[0.0], np.cumsum(0.5 * h * d * (beta_dot[1:] ** 2 + beta_dot[:-1] ** 2))])
        residual = E - E[0] + dissipated
        balance.append(np.max(np.abs(residual)))
        assert dissipated[-1] > 0.01 * E[0]  # the damper really did work
        assert np.max(np.diff(E)) <= 2 * balance[-1]
    assert 3.0 < balance[0] / balance[1] < 5.0, balance


def test_repeated_calls_are_bit_identical_and_inputs_forms_agree():
    model = cart_three_arms()
    q0 = cart_three_arms_initial_configuration(model)
    t = np.linspace(0.0, 0.5, 101)
    U = np.stack([np.sin(3 * t), np.cos(2 * t), 0.5 * t], axis=1)
    a = umdms.simulate(model, q0, np.zeros(16), 0.0, 0.5, 0.005, U)
    b = umdms.simulate(model, q0, np.zeros(16), 0.0, 0.5, 0.005, U)
    c = umdms.simulate(model, q0, np.zeros(16), 0.0, 0.5, 0.005, lambda tt: [np.sin(3 * tt), np.cos(2 * tt), 0.5 * tt])
    d = umdms.simulate(model, q0, np.zeros(16), 0.0, 0.5, 0.005, (t, U))
    for x in (b, c, d):
        for name in ("q", "v", "a", "lam"):
            assert np.array_equal(getattr(a, name), getattr(x, name)), name


def test_non_convergence_is_reported_with_the_step():
    model = cart_three_arms()
    q0 = cart_three_arms_initial_configuration(model)
    with pytest.raises(umdms.IntegrationError, match="Newton did not converge in step 1") as info:
        umdms.simulate(model, q0, np.zeros(16), 0.0, 0.1, 0.01, np.full((11, 3), 1e4), max_iter=1, tol=1e-15,
                       rho_inf=1.0)
    assert info.value.step == 1 and info.value.residual > 1e-15
    # For ρ∞ < 1 the second-order start is a Newton step of its own, and fails first.
    with pytest.raises(umdms.IntegrationError, match="second-order start failed: Newton did not converge") as info:
        umdms.simulate(model, q0, np.zeros(16), 0.0, 0.1, 0.01, np.full((11, 3), 1e4), max_iter=1, tol=1e-15)
    assert info.value.step == 0 and info.value.residual > 1e-15


def test_inconsistent_initial_state_is_rejected_or_projected():
    model = cart_three_arms()
    q0 = cart_three_arms_initial_configuration(model)
    bad_q = q0 + 1e-3
    with pytest.raises(ValueError, match="q0 violates the constraints"):
        umdms.simulate(model, bad_q, np.zeros(16), 0.0, 0.1, 0.01, np.zeros((11, 3)))
    with pytest.raises(ValueError, match="v0 violates the velocity constraints"):
        umdms.simulate(model, q0, np.ones(16), 0.0, 0.1, 0.01, np.zeros((11, 3)))
    res = umdms.simulate(model, bad_q, np.ones(16), 0.0, 0.1, 0.01, np.zeros((11, 3)), project=True)
    ev = model.evaluate(res.q[0], what=("Phi", "B"))
    assert np.max(np.abs(ev.Phi)) < 1e-12 and np.max(np.abs(ev.B @ res.v[0])) < 1e-10
    # The projection is mass-orthogonal: the correction is M-orthogonal to the constraint manifold.
    qp, vp = umdms.project_state(model, bad_q, np.ones(16))
    Mq = model.evaluate(bad_q, what="M").M
    N = np.linalg.svd(ev.B)[2][12:].T  # tangent directions at the projected point
    assert np.max(np.abs(N.T @ Mq @ (qp - bad_q))) < 1e-6


@pytest.mark.parametrize("kwargs, match", [
    ({"h": 0.0}, "h must be > 0"),
    ({"h": -0.01}, "h must be > 0"),
    ({"h": 0.03}, "must be a positive integer multiple of h"),
    ({"rho_inf": 1.2}, r"rho_inf must lie in \[0, 1\]"),
    ({"rho_inf": -0.1}, r"rho_inf must lie in \[0, 1\]"),
    ({"tol": 0.0}, "tol must be > 0"),
    ({"max_iter": 0}, "max_iter must be >= 1"),
    ({"tf": 0.0}, "must be a positive integer multiple"),
])
def test_bad_arguments_to_simulate(kwargs, match):
    model = cart_three_arms()
    q0 = cart_three_arms_initial_configuration(model)
    args = {"h": 0.01, "tf": 0.1, "rho_inf": 0.8, "tol": 1e-10, "max_iter": 25, **kwargs}
    tf, h = args.pop("tf"), args.pop("h")
    with pytest.raises(ValueError, match=match):
        umdms.simulate(model, q0, np.zeros(16), 0.0, tf, h, lambda t: np.zeros(3), **args)


def test_bad_shapes_and_nan_in_simulate_and_interval_map():
    model = cart_three_arms()
    q0 = cart_three_arms_initial_configuration(model)
    with pytest.raises(ValueError, match=r"inputs must have shape \(11, 3\)"):
        umdms.simulate(model, q0, np.zeros(16), 0.0, 0.1, 0.01, np.zeros((10, 3)))
    with pytest.raises(ValueError, match=r"q0 must have shape \(16,\)"):
        umdms.simulate(model, q0[:3], np.zeros(16), 0.0, 0.1, 0.01, np.zeros((11, 3)))
    with pytest.raises(ValueError, match="inputs contains NaN"):
        umdms.simulate(model, q0, np.zeros(16), 0.0, 0.1, 0.01, np.full((11, 3), np.nan))
    with pytest.raises(ValueError, match="v0 contains NaN"):
        umdms.interval_map(model, q0, np.full(16, np.nan), np.zeros(3), np.zeros(3), 0.0, 0.01, 3)
    with pytest.raises(ValueError, match="M must be >= 1"):
        umdms.interval_map(model, q0, np.zeros(16), np.zeros(3), np.zeros(3), 0.0, 0.01, 0)
    with pytest.raises(ValueError, match="do not cover"):
        umdms.simulate(model, q0, np.zeros(16), 0.0, 0.1, 0.01, ([0.0, 0.05], np.zeros((2, 3))))
    with pytest.raises(ValueError, match="the model has 3 inputs"):
        umdms.simulate(model, q0, np.zeros(16), 0.0, 0.1, 0.01)
    # A Newton bound past 1000 only delays a failure, inside C++ where Ctrl-C waits for it.
    with pytest.raises(ValueError, match=r"max_iter must be <= 1000 \(Newton converges"):
        umdms.simulate(model, q0, np.zeros(16), 0.0, 0.1, 0.01, np.zeros((11, 3)), max_iter=10**6)
    with pytest.raises(ValueError, match=r"max_iter must be <= 1000"):
        umdms.interval_map(model, q0, np.zeros(16), np.zeros(3), np.zeros(3), 0.0, 0.01, 3, max_iter=2**31 - 1)


def test_small_steps_stay_second_order_whatever_the_newton_tolerance():
    """The Newton residual is in length units (βh² r): at small h a predictor inside the tolerance can
    be off by tol/(βh²) in acceleration. The integrator never accepts the predictor, so the result
    does not depend on the tolerance and the error keeps falling like h² (an integrator that accepted
    the predictor would stall at h = 2.5e-5, with an error 140 times the one at tol = 1e-14)."""
    model = cart_three_arms()
    rel, rel_dot = np.array([0.1, 2.0, -2.4, 0.3]), np.array([0.2, -0.5, 0.8, 1.5])
    q0, v0 = cart_three_arms_absolute(*rel), cart_three_arms_absolute_velocity(rel, rel_dot)
    u = np.array([3.0, 2.0, -1.0])
    theta8 = {}
    for h in (1e-4, 5e-5, 2.5e-5, 1.25e-5):
        for tol in (1e-10, 1e-14):
            sim = umdms.simulate(model, q0, v0, 0.0, 0.1, h, lambda t: u, tol=tol)
            theta8[h, tol] = sim.q[-1, 13]
        assert abs(theta8[h, 1e-10] - theta8[h, 1e-14]) < 1e-9
    e = [abs(theta8[h, 1e-14] - theta8[1.25e-5, 1e-14]) for h in (1e-4, 5e-5, 2.5e-5)]
    assert 3.0 < e[0] / e[1] < 5.5 and 2.5 < e[1] / e[2] < 5.5  # Richardson against h = 1.25e-5: 4.67, 4
