"""Closed kinematic loops: the five-bar example solved by DMS and stable inversion, a four-bar built as a
new user would, redundant constraints named by every entry point, and a path through a singular
configuration refused before any solve (docs/closed_loops.md)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import umdms
from umdms import fixed
from umdms.examples import (FiveBarParameters, five_bar, five_bar_configuration, five_bar_initial_configuration,
                            five_bar_problem, five_bar_relative, five_bar_trajectory)
from umdms.integrator import _rows_repeating_earlier
from umdms.shooting import rigid_motion
from umdms.trajectory import Line, PathTrajectory, RestToRest


def loop_residual(model, q):
    """max |Φ(q_k)| over the rows of q (K, r)."""
    return max(float(np.max(np.abs(model.evaluate(qk, what=("Phi",)).Phi))) for qk in q)


# ---------------------------------------------------------------------------------------------- the five-bar
def test_five_bar_is_a_loop_with_three_degrees_of_freedom():
    model = five_bar()
    assert (model.nq, model.n_constraints, model.n_inputs, model.n_outputs) == (21, 18, 2, 2)
    assert model.degrees_of_freedom() == 3  # two actuated angles and the passive joint
    for beta in (0.0, 0.3, -0.2):  # the configuration helper closes the loop with the joint bent
        q = five_bar_configuration((0.05, 0.35), beta)
        ev = model.evaluate(q, what=("Phi", "y"))
        assert np.max(np.abs(ev.Phi)) < 1e-14
        assert np.allclose(ev.y, [0.05, 0.35], atol=1e-14)
        assert five_bar_relative(q)[2] == pytest.approx(beta, abs=1e-14)
    with pytest.raises(ValueError, match="out of reach"):
        five_bar_configuration((0.1, 0.7))
    with pytest.raises(ValueError, match="stiffness must be >= 0"):
        FiveBarParameters(stiffness=-1.0)


def test_five_bar_zero_dynamics_are_the_damped_passive_joint():
    """With the end effector held the one internal mode is J β̈ + d β̇ + k β = 0 for some J: two complex
    poles with Re p = −d/(2J) and |p|² = k/J, the same J from both; stable, so minimum phase."""
    params = FiveBarParameters()
    poles = umdms.zero_dynamics_poles(five_bar(), five_bar_initial_configuration())
    assert poles.size == 2 and np.all(poles.real < 0)  # minimum phase
    p = poles[np.argmax(poles.imag)]
    assert -2 * p.real / params.damping == pytest.approx(abs(p) ** 2 / params.stiffness, rel=1e-9)
    assert 20.0 < abs(p) < 60.0  # "some tens of rad/s"
    stiffer = umdms.zero_dynamics_poles(five_bar(stiffness=4 * params.stiffness), five_bar_initial_configuration())
    assert np.allclose(stiffer.real, p.real, rtol=1e-9)  # the same J: |p|² four times k/J
    assert np.max(stiffer.imag) == pytest.approx(np.sqrt(4 * abs(p) ** 2 - p.real ** 2), rel=1e-9)


@pytest.fixture(scope="module")
def five_bar_solutions():
    problem = five_bar_problem()
    dms = umdms.solve_dms(problem, N=40, M=5, progress=False)
    si = umdms.solve_stable_inversion(problem, N=200, progress=False)  # the same steps of 5 ms
    return problem, dms, si


def test_dms_solves_the_five_bar(five_bar_solutions):
    problem, dms, _ = five_bar_solutions
    assert dms.success, dms.message
    err = dms.output_error()
    assert err["nodes_max"] < 1e-8  # at the solver tolerance (measured 1e-13)
    assert err["dense_max"] < 1e-5  # between the nodes (measured 1.4e-6)
    assert loop_residual(problem.model, dms.q) < 1e-9  # the loop stays closed at every step


def test_dms_and_stable_inversion_agree_on_the_five_bar(five_bar_solutions):
    """Peak inputs within 1 % and peak passive-joint deflection within 2 % (measured 0.4 % and 0.6 %: DMS
    may start the internal motion where ∫β² is least, stable inversion starts it at rest)."""
    problem, dms, si = five_bar_solutions
    assert si.success, si.message
    assert np.max(np.abs(si.y - si.y_desired)) < 1e-9
    assert loop_residual(problem.model, si.q) < 1e-9
    u_dms, u_si = np.max(np.abs(dms.u), axis=0), np.max(np.abs(si.u), axis=0)
    assert np.all(np.abs(u_dms - u_si) < 1e-2 * u_si)
    assert np.allclose(dms.t, si.t, rtol=0, atol=1e-12)
    assert np.max(np.abs(dms.u - si.u)) < 2e-2 * np.max(u_si)  # step by step, not only the peaks
    b_dms, b_si = np.max(np.abs(dms.internal)), np.max(np.abs(si.internal))
    assert abs(b_dms - b_si) < 2e-2 * b_si


def test_a_finer_replay_of_the_dms_inputs_tracks_the_path(five_bar_solutions):
    problem, dms, _ = five_bar_solutions
    model = problem.model
    rep = umdms.simulate(model, dms.q_nodes[0], dms.v_nodes[0], problem.t0, problem.tf, 1e-3,
                         (dms.t_nodes, dms.u_nodes), tol=1e-12)  # 5 times finer than the DMS steps
    y = umdms._core.outputs(model.core, rep.q)
    assert np.max(np.abs(y - problem.trajectory(rep.t))) < 1e-4  # on a 0.28 m line (measured 1.1e-5 m)
    assert loop_residual(model, rep.q) < 1e-9
    beta = rep.q @ problem.internal
    assert np.max(np.abs(beta)) == pytest.approx(np.max(np.abs(dms.internal)), rel=1e-2)


# ---------------------------------------------------------------------------------------------- a four-bar
def four_bar_with_elastic_tool() -> umdms.Model:
    """A crank-rocker four-bar, its coupler carrying a tool behind a torsion spring, built from rough
    positions (to the centimetre) as a new user would: the solves close the loop."""
    b = umdms.ModelBuilder("four_bar_tool")
    b.add_node("A", x=fixed(0.0), y=fixed(0.0), theta=1.2)  # crank, driven
    b.add_node("B", x=0.04, y=0.09)
    b.add_node("C", x=0.04, y=0.09, theta=0.55)  # coupler
    b.add_node("E", x=0.29, y=0.25)
    b.add_node("D", x=fixed(0.3), y=fixed(0.0), theta=1.6)  # rocker
    b.add_node("F", x=0.29, y=0.25)
    b.add_rigid_body("A", mass=0.2, com=(0.05, 0.0), inertia=0.2 * 0.1**2 / 12)
    b.add_rigid_body("C", mass=0.4, com=(0.15, 0.0), inertia=0.4 * 0.3**2 / 12)
    b.add_rigid_body("D", mass=0.3, com=(0.125, 0.0), inertia=0.3 * 0.25**2 / 12)
    b.add_rigid_offset("B", on="A", offset=(0.1, 0.0))
    b.add_hinge("B", "C")
    b.add_rigid_offset("E", on="C", offset=(0.3, 0.0))
    b.add_rigid_offset("F", on="D", offset=(0.25, 0.0))
    b.add_hinge("E", "F")  # closes the loop
    b.add_node("G", x=0.16, y=0.17)  # the coupler's middle
    b.add_node("T", x=0.16, y=0.17, theta=0.55 - math.pi / 2)  # the tool, hanging from it
    b.add_node("P", x=0.22, y=0.05)
    b.add_rigid_offset("G", on="C", offset=(0.15, 0.0))
    b.add_hinge("G", "T")
    b.add_rigid_body("T", mass=0.05, com=(0.06, 0.0), inertia=0.05 * 0.12**2 / 12)
    b.add_rigid_offset("P", on="T", offset=(0.12, 0.0))
    b.add_point_mass("P", mass=0.1)
    b.add_rotational_spring("C", "T", stiffness=0.5, damping=0.002, rest_angle=-math.pi / 2)
    b.add_torque_input("A", name="T")
    b.add_coordinate_output("P", "x", name="tool_x")
    return b.build()


def test_a_four_bar_with_an_elastic_tool_solves_by_dms():
    model = four_bar_with_elastic_tool()
    assert model.degrees_of_freedom() == 2
    tool = {"T.theta": 1.0, "C.theta": -1.0}  # rests at −π/2: the deviation from the rigid motion
    path = PathTrajectory(Line([0.2], [0.25]), RestToRest(0.1, 0.6))
    problem = umdms.InverseDynamicsProblem(model, path, 0.0, 0.8, umdms.objective.internal_deviation(tool),
                                           internal=tool)
    sol = umdms.solve_dms(problem, N=40, M=5, progress=False)
    assert sol.success, sol.message
    err = sol.output_error()
    assert err["nodes_max"] < 1e-8 and err["dense_max"] < 1e-4
    assert loop_residual(model, sol.q) < 1e-9
    rep = umdms.simulate(model, sol.q_nodes[0], sol.v_nodes[0], 0.0, 0.8, 1e-3, (sol.t_nodes, sol.u_nodes), tol=1e-12)
    assert np.max(np.abs(umdms._core.outputs(model.core, rep.q)[:, 0] - path(rep.t)[:, 0])) < 1e-4


# ---------------------------------------------------------------------------------------------- redundant rows
def double_parallelogram(th: float = 1.2) -> umdms.Model:
    """Three parallel cranks under one coupler: Grübler counts 0 degrees of freedom, it has 1, and one
    row of the last hinge repeats the others."""
    b = umdms.ModelBuilder("double_parallelogram")
    L, a = 0.3, 0.5
    for i in range(3):
        b.add_node(f"c{i}", x=fixed(a * i), y=fixed(0.0), theta=th)
        b.add_rigid_body(f"c{i}", mass=0.5, com=(L / 2, 0.0), inertia=0.5 * L * L / 12)
        b.add_node(f"t{i}", x=a * i + L * math.cos(th), y=L * math.sin(th))
        b.add_rigid_offset(f"t{i}", on=f"c{i}", offset=(L, 0.0))
    b.add_node("K", x=L * math.cos(th), y=L * math.sin(th), theta=0.0)
    b.add_rigid_body("K", mass=1.0, com=(a, 0.0), inertia=(2 * a) ** 2 / 12)
    b.add_hinge("t0", "K")
    for i in (1, 2):
        b.add_node(f"k{i}", x=a * i + L * math.cos(th), y=L * math.sin(th))
        b.add_rigid_offset(f"k{i}", on="K", offset=(a * i, 0.0))
        b.add_hinge(f"k{i}", f"t{i}")
    b.add_torque_input("c0", name="T")
    b.add_coordinate_output("K", "x", name="x")
    return b.build()


def five_bar_with_repeated_offset() -> umdms.Model:
    """The five-bar with the end effector also offset on the outer half: the closing hinge and the
    tip's offset already impose it (2 dependent rows)."""
    spec = five_bar().spec()
    calls = spec["calls"] + [["add_rigid_offset", {"node": "4", "on": "9", "offset": [0.175, 0.0]}]]
    return umdms.Model.from_spec({**spec, "calls": calls})


REDUNDANT = {
    "double_parallelogram": (double_parallelogram, "rank B = 15 < m = 16: 1 dependent row",
                             ["'hinge(k2, t2).y' (row 15)"]),
    "five_bar_repeated_offset": (five_bar_with_repeated_offset, "rank B = 18 < m = 20: 2 dependent rows",
                                 ["'rigid_offset(4 on 9).x' (row 18)", "'rigid_offset(4 on 9).y' (row 19)"]),
}


def _problem(model):
    y0 = model.evaluate(model.q_ref, what=("y",)).y
    path = PathTrajectory(Line(y0, y0 - 0.02), RestToRest(0.1, 0.4))
    return umdms.InverseDynamicsProblem(model, path, 0.0, 0.5, umdms.objective.inputs(1.0))


ENTRY_POINTS = {  # each: (the argument it names, the call)
    "simulate": ("q0", lambda m: umdms.simulate(m, m.q_ref, np.zeros(m.nq), 0.0, 0.1, 0.01,
                                                 lambda t: np.zeros(m.n_inputs))),
    "simulate(project=True)": ("q", lambda m: umdms.simulate(m, m.q_ref, np.zeros(m.nq), 0.0, 0.1, 0.01,
                                                              lambda t: np.zeros(m.n_inputs), project=True)),
    "interval_map": ("q0", lambda m: umdms.interval_map(m, m.q_ref, np.zeros(m.nq), np.zeros(m.n_inputs),
                                                         np.zeros(m.n_inputs), 0.0, 0.01, 3)),
    "static_equilibrium": ("model", lambda m: umdms.static_equilibrium(m, m.evaluate(m.q_ref, what=("y",)).y,
                                                                        0.0, m.q_ref)),
    "zero_dynamics": ("q", lambda m: umdms.zero_dynamics(m, m.q_ref)),
    "rigid_motion": ("problem.model", lambda m: rigid_motion(_problem(m), np.linspace(0.0, 0.5, 6))),
    "solve_dms": ("problem.model", lambda m: umdms.solve_dms(_problem(m), N=10, M=2, progress=False)),
    "solve_dt": ("problem.model", lambda m: umdms.solve_dt(_problem(m), N=20, progress=False)),
    "solve_stable_inversion": ("problem.model", lambda m: umdms.solve_stable_inversion(_problem(m), N=20,
                                                                                        progress=False)),
}


@pytest.mark.parametrize("entry", ENTRY_POINTS)
@pytest.mark.parametrize("which", REDUNDANT)
def test_every_entry_point_names_the_dependent_rows(which, entry):
    build, rank, rows = REDUNDANT[which]
    argument, call = ENTRY_POINTS[entry]
    model = build()
    with pytest.raises(ValueError) as info:
        call(model)
    message = str(info.value)
    assert message.startswith(f"{argument}: the constraints are redundant there ({rank})"), message
    named = message.split("):", 1)[1].split("lie")[0]  # the rows named as repeating the ones before
    assert all(row in named for row in rows) and named.count("(row ") == len(rows), message


@pytest.mark.parametrize("which", REDUNDANT)
def test_the_kinematics_accept_dependent_rows(which):
    """Positions need no multipliers: the documented treatment is to solve them (consistent rows)."""
    model = REDUNDANT[which][0]()
    y = model.evaluate(model.q_ref, what=("y",)).y - 0.01
    q = umdms.solve_kinematics(model, y, model.q_ref)
    ev = model.evaluate(q, what=("Phi", "y"))
    assert np.max(np.abs(ev.Phi)) < 1e-12 and np.allclose(ev.y, y, atol=1e-12)


def test_removing_the_named_rows_restores_full_rank():
    """Where rounding blurs the in-order count, the rows named still leave an independent rest."""
    B = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 1e-12], [0.0, 1.0, 0.0]])
    assert np.linalg.matrix_rank(B) == 3
    named = _rows_repeating_earlier(B, 1)  # Gram–Schmidt finds rows 1 and 3, the rank says 1
    assert len(named) == 1
    assert np.linalg.matrix_rank(np.delete(B, named, axis=0)) == 3
    assert _rows_repeating_earlier(np.delete(B, [2, 3], axis=0), 1) == [1]  # in order: the later one


# ---------------------------------------------------------------------------------------------- singularities
SINGULAR_Y = math.sqrt(0.3**2 - 0.25**2)  # end effector on the line of both elbows: distal links aligned


@pytest.mark.parametrize("shift", [0.0, 0.004])
def test_a_path_through_a_singular_configuration_is_refused(shift):
    """The vertical line x = d/2 through the configuration with both distal links aligned (where the
    torques cannot hold the end effector): shift 0 puts it at a node, 0.004 m between two. Both solvers
    raise before any iteration instead of returning grid-dependent inputs."""
    line = five_bar_trajectory((0.1, SINGULAR_Y + 0.1 + shift), (0.1, SINGULAR_Y - 0.1 + shift))
    problem = five_bar_problem(trajectory=line)
    for solve in (lambda: umdms.solve_dms(problem, N=40, M=5, progress=False),
                  lambda: umdms.solve_stable_inversion(problem, N=200, progress=False)):
        with pytest.raises(ValueError, match="trajectory: .*(singular configuration between t = |"
                                             "no equilibrium configuration at t = 0.4)"):
            solve()


def test_a_path_that_stops_short_of_the_singular_configuration_solves():
    line = five_bar_trajectory((0.1, SINGULAR_Y + 0.1), (0.1, SINGULAR_Y + 0.03))
    sol = umdms.solve_dms(five_bar_problem(trajectory=line), N=40, M=5, progress=False)
    assert sol.success, sol.message
    assert sol.output_error()["nodes_max"] < 1e-8
