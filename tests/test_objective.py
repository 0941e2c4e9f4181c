"""Objective terms: the NLP objective equals the quadrature written here; gravity needs the deviation;
the strain energy of beam elements, its exact gradient, and a solve that minimizes it."""
from __future__ import annotations

import numpy as np
import pytest

import umdms
from umdms import _core
from umdms import objective as obj
from umdms.examples import cart_three_arms, cart_three_arms_data, cart_three_arms_problem
from umdms.examples.cart_three_arms import BETA
from umdms.shooting import rigid_motion
from umdms.trajectory import Line, PathTrajectory, RestToRest


def test_mixed_objective_equals_trapezoidal_quadrature_of_the_terms():
    base = cart_three_arms_problem()
    W = np.array([[2.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 0.3]])
    terms = [obj.internal(BETA, 2.0), obj.internal_deviation(BETA, 0.5), obj.internal_rate({"theta8": 1.0}, 0.1),
             obj.inputs(W), obj.terminal(obj.internal_rate(BETA, 3.0))]
    problem = umdms.InverseDynamicsProblem(base.model, base.trajectory, 0.0, 2.0, terms)
    N = 10
    t = np.linspace(0.0, 2.0, N + 1)
    rigid = rigid_motion(problem, t)
    settings = _core.ShootingSettings(N=N, M=2, t0=0.0, tf=2.0, rho_inf=0.8, newton=_core.NewtonSettings(tol=1e-12))
    nlp = _core.ShootingNLP(problem.model.core, settings, problem.trajectory(t), problem.objective_terms(N, rigid.q))
    rng = np.random.default_rng(2)
    q, v, u = rng.standard_normal((N + 1, 16)), rng.standard_normal((N + 1, 16)), rng.standard_normal((N + 1, 3))
    x = np.hstack([q, v, u]).ravel()
    beta, beta_e = q[:, 13] - q[:, 8], rigid.q[:, 13] - rigid.q[:, 8]
    w = np.full(N + 1, 0.2)
    w[[0, -1]] = 0.1
    expected = (w @ (2.0 * beta**2 + 0.5 * (beta - beta_e) ** 2 + 0.1 * v[:, 13] ** 2 + np.einsum("ki,ij,kj->k", u, W, u))
                + 3.0 * (v[-1, 13] - v[-1, 8]) ** 2)
    assert nlp.objective(x)[0] == pytest.approx(expected, rel=1e-12)


def test_with_gravity_the_deviation_objective_gives_the_bounded_solution():
    """Gravity makes the rest value of β non-zero: ∫(β − β_e)² still finds a motion that starts and
    ends at the equilibrium."""
    data = cart_three_arms_data()
    data["gravity"] = [0.0, -9.81]
    problem = cart_three_arms_problem("beta_deviation", data=data)
    sol = umdms.solve_dms(problem, N=80, M=5, threads=2, progress=False)
    assert sol.success, sol.message
    beta_e = rigid_motion(problem, sol.t_nodes).q @ problem.internal
    dev = sol.q_nodes @ problem.internal - beta_e
    assert abs(beta_e[0]) > 0.05  # the spring sags under gravity
    assert abs(dev[0]) < 0.02 * np.max(np.abs(dev)) and abs(dev[-1]) < 0.02 * np.max(np.abs(dev))
    assert sol.output_error()["nodes_max"] < 1e-10


def test_bad_objectives():
    model = cart_three_arms()
    with pytest.raises(ValueError, match="weight must be >= 0"):
        obj.internal(BETA, -1.0)
    with pytest.raises(ValueError, match="symmetric positive semi-definite"):
        umdms.InverseDynamicsProblem(model, cart_three_arms_problem().trajectory, 0.0, 2.0, obj.inputs(-np.eye(3)))
    with pytest.raises(TypeError, match="terminal\\(\\) takes a Term"):
        obj.terminal("beta")


# ---------------------------------------------------------------------------- strain energy

def flexible_arm() -> umdms.Model:
    """A rigid arm hinged to ground and driven by a torque, with a two-element beam welded at its tip and
    a tip mass; the output is the arm angle. r = 10 (theta of the arm, x, y, theta of three beam nodes),
    the beams are elements 0 (root) and 1 (tip); first bending frequency about 4 Hz."""
    b = umdms.ModelBuilder("flexible_arm")
    b.add_node("A", x=umdms.fixed(0.0), y=umdms.fixed(0.0), theta=0.0)
    b.add_rigid_body("A", mass=1.0, com=(0.25, 0.0), inertia=0.02)
    b.add_node("R", x=0.5, y=0.0, theta=0.0)
    b.add_weld("R", on="A", offset=(0.5, 0.0))
    nodes = b.mesh_beam("R", length=0.5, elements=2, EA=1e3, GA=500.0, EI=2.6, rhoA=0.2, rhoI=1e-4)
    b.add_point_mass(nodes[-1], mass=0.1)
    b.add_torque_input("A", name="torque")
    b.add_coordinate_output("A", "theta", name="arm")
    return b.build()


def arm_problem(objective) -> umdms.InverseDynamicsProblem:
    """Rest to rest, the arm through 0.5 rad in 0.8 s of the 1 s horizon."""
    traj = PathTrajectory(Line([0.0], [0.5]), RestToRest(0.1, 0.9))
    return umdms.InverseDynamicsProblem(flexible_arm(), traj, 0.0, 1.0, objective)


def energy(model: umdms.Model, beams, Q: np.ndarray) -> np.ndarray:
    return _core.beam_strain_energy(model.core, list(beams), Q)[0]


def trapezoid(n: int, h: float) -> np.ndarray:
    w = np.full(n, h)
    w[[0, -1]] = 0.5 * h
    return w


ENERGY_TERMS = [obj.strain_energy([1], 2.0), obj.strain_energy(weight=0.5), obj.inputs(0.3),
                obj.terminal(obj.strain_energy([0], 1.5))]


def energy_expected(model: umdms.Model, Q: np.ndarray, U: np.ndarray, h: float) -> float:
    w = trapezoid(len(Q), h)
    return float(w @ (2.0 * energy(model, [1], Q) + 0.5 * energy(model, [0, 1], Q) + 0.3 * U[:, 0] ** 2)
                 + 1.5 * energy(model, [0], Q[-1:])[0])


def random_nodes(model: umdms.Model, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Node values near the reference, the beams bent and stretched (every strain non-zero)."""
    rng = np.random.default_rng(seed)
    Q = model.q_ref + 0.05 * rng.standard_normal((n, model.nq))
    return Q, rng.standard_normal((n, model.nq)), rng.standard_normal((n, model.n_inputs))


def shooting_nlp(problem: umdms.InverseDynamicsProblem, N: int) -> _core.ShootingNLP:
    t = np.linspace(0.0, 1.0, N + 1)
    settings = _core.ShootingSettings(N=N, M=2, t0=0.0, tf=1.0, rho_inf=0.8)
    return _core.ShootingNLP(problem.model.core, settings, problem.trajectory(t), problem.objective_terms(N, None))


def transcription_nlp(problem: umdms.InverseDynamicsProblem, K: int) -> _core.TranscriptionNLP:
    t = np.linspace(0.0, 1.0, K + 1)
    settings = _core.TranscriptionSettings(K=K, t0=0.0, tf=1.0, rho_inf=0.8)
    return _core.TranscriptionNLP(problem.model.core, settings, problem.trajectory(t), problem.objective_terms(K, None))


def dt_x(model: umdms.Model, Q: np.ndarray, V: np.ndarray, U: np.ndarray, seed: int) -> np.ndarray:
    """DT variables z_n = (q, v, v̇, a, λ, u): the ones the objective does not read are random too."""
    rng = np.random.default_rng(seed)
    r, m = model.nq, model.n_constraints
    return np.hstack([Q, V, rng.standard_normal((len(Q), 2 * r + m)), U]).ravel()


def central_differences(f, x: np.ndarray, step: float = 1e-6) -> np.ndarray:
    g = np.zeros_like(x)
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = step
        g[i] = (f(x + e) - f(x - e)) / (2.0 * step)
    return g


def test_strain_energy_objective_equals_its_quadrature_dms_and_dt():
    """Trapezoidal over the nodes (DMS) or the steps (DT), terminal at tf only, per group of beams."""
    problem = arm_problem(ENERGY_TERMS)
    model = problem.model
    assert _core.beam_strain_energy(model.core, [0, 1], model.q_ref[None, :])[0][0] == pytest.approx(0.0, abs=1e-20)
    N = 6
    Q, V, U = random_nodes(model, N + 1, 3)
    expected = energy_expected(model, Q, U, 1.0 / N)
    assert expected > 1.0  # the perturbed beams hold energy: the comparison below is not 0 == 0
    f_dms = shooting_nlp(problem, N).objective(np.hstack([Q, V, U]).ravel())[0]
    assert f_dms == pytest.approx(expected, rel=1e-12)
    f_dt = transcription_nlp(problem, N).objective(dt_x(model, Q, V, U, 4))[0]
    assert f_dt == pytest.approx(expected, rel=1e-12)
    # evaluate() returns the same objective as objective()
    nlp = shooting_nlp(problem, N)
    assert nlp.evaluate(np.hstack([Q, V, U]).ravel(), False)["f"] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("method", ["dms", "dt"])
def test_strain_energy_gradient_against_central_differences(method):
    problem = arm_problem(ENERGY_TERMS)
    model = problem.model
    N = 4
    Q, V, U = random_nodes(model, N + 1, 5)
    if method == "dms":
        nlp, x = shooting_nlp(problem, N), np.hstack([Q, V, U]).ravel()
    else:
        nlp, x = transcription_nlp(problem, N), dt_x(model, Q, V, U, 6)
    grad = nlp.objective(x)[1]
    fd = central_differences(lambda y: nlp.objective(y)[0], x)
    r = model.nq
    stride = x.size // (N + 1)
    q_part = np.zeros((N + 1, stride), dtype=bool)
    q_part[:, :r] = True
    assert np.abs(grad[q_part.ravel()]).max() > 1.0  # the energy's gradient is there to compare
    np.testing.assert_allclose(grad, fd, rtol=0.0, atol=1e-7 * np.abs(grad).max())


def test_strain_energy_bad_arguments():
    with pytest.raises(ValueError, match="index 0 is given twice"):
        obj.strain_energy([0, 0])
    with pytest.raises(ValueError, match="index -1 is negative"):
        obj.strain_energy([-1])
    with pytest.raises(ValueError, match="at least one beam"):
        obj.strain_energy([])
    with pytest.raises(TypeError, match="indices must be integers"):
        obj.strain_energy([1.0])
    with pytest.raises(TypeError, match="indices must be integers"):
        obj.strain_energy([True])
    with pytest.raises(TypeError, match="sequence of beam indices"):
        obj.strain_energy("01")
    with pytest.raises(ValueError, match="weight must be >= 0"):
        obj.strain_energy(weight=-1.0)
    with pytest.raises(ValueError, match="index 2 is not a beam of the model \\(it has 2"):
        arm_problem(obj.strain_energy([0, 2]))
    with pytest.raises(ValueError, match="has no beam elements"):
        umdms.InverseDynamicsProblem(cart_three_arms(), cart_three_arms_problem().trajectory, 0.0, 2.0,
                                     obj.strain_energy())
    assert obj.strain_energy(np.array([1, 0])).beams == (1, 0)


@pytest.mark.parametrize("method", ["dms", "dt"])
def test_strain_energy_terms_checked_in_cpp(method):
    """The core names the bad index itself (the NLPs can be built without the Python problem)."""
    problem = arm_problem(obj.strain_energy())
    model, N = problem.model, 3
    y = problem.trajectory(np.linspace(0.0, 1.0, N + 1))
    empty = np.zeros(0)

    def build(terms):
        if method == "dms":
            return _core.ShootingNLP(model.core, _core.ShootingSettings(N=N, M=1), y, terms)
        return _core.TranscriptionNLP(model.core, _core.TranscriptionSettings(K=N), y, terms)

    with pytest.raises(ValueError, match="objective term 1: beam index 2 is not a beam of the model \\(it has 2\\)"):
        build([(empty, empty, 1.0, False, [0]), (empty, empty, 1.0, False, [1, 2])])
    with pytest.raises(ValueError, match="objective term 0: beam index -3 is not a beam"):
        build([(empty, empty, 1.0, False, [-3])])
    with pytest.raises(ValueError, match="beam index 1 is given twice"):
        build([(empty, empty, 1.0, True, [1, 0, 1])])
    with pytest.raises(ValueError, match="takes no a and b"):
        build([(np.zeros(2 * model.nq + 1), np.zeros(N + 1), 1.0, False, [0])])
    with pytest.raises(ValueError, match="objective term 0: a must have length 2r \\+ s = 21"):
        build([(np.zeros(3), np.zeros(N + 1), 1.0, False)])
    # an empty beam list is a quadratic term, as a 4-tuple is
    build([(np.zeros(2 * model.nq + 1), np.zeros(N + 1), 1.0, False, [])])


def test_dms_minimizes_the_strain_energy_at_equal_tracking():
    """The same flexible-arm solve with ∫U and with ∫(y_tip − y_tip,e)² (the tip's lateral deviation from
    the rigid motion) as objective: both track the arm angle at the nodes, and the first has the smaller
    ∫U (1 % smaller here; it is the minimum over the same constraints). The rigid guess has U = 0 and
    ∇U = 0, so the objective scaling at x0 keeps the factor 1. ∫u² or ∫β² alone would not do as the
    other objective: they leave beam modes unpenalized, and the solve wanders into them and fails."""
    N, M = 20, 3
    solutions = {}
    for name, term in (("energy", obj.strain_energy()), ("tip", obj.internal_deviation({"R.2.y": 1.0}))):
        sol = umdms.solve_dms(arm_problem(term), N=N, M=M, threads=1, progress=False)
        assert sol.success, (name, sol.message)
        assert sol.output_error()["nodes_max"] < 1e-9, name
        solutions[name] = sol
    model = flexible_arm()
    w = trapezoid(N + 1, 1.0 / N)
    J = {name: float(w @ energy(model, [0, 1], sol.q_nodes)) for name, sol in solutions.items()}
    assert solutions["energy"].objective == pytest.approx(J["energy"], rel=1e-12)
    assert J["energy"] > 1e-4  # the arm's acceleration bends the beam
    assert J["energy"] < 0.995 * J["tip"], J
