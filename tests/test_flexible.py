"""The flexible benchmark (flexible_cart_arms.json): the model's structure, its initial configuration,
its modes and zero dynamics, the rigid-motion guess, and the command line."""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

import umdms
from umdms import _core
from umdms.cli import FLEXIBLE_SOLVE, main
from umdms.examples import (flexible_cart_arms, flexible_cart_arms_data, flexible_cart_arms_initial_configuration,
                            flexible_cart_arms_problem)
from umdms.examples.flexible_cart_arms import link_beams, link_nodes, tip_rotation
from umdms.shooting import rigid_motion
from umdms.statics import clamped_frequencies, zero_dynamics_poles

from independent_bdf2 import bdf2_replay

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "benchmark" / "flexible_cart_arms.json"


def test_the_shipped_definition_is_the_shared_one():
    """As for cart_three_arms: a user's clone has no ../shared, CI always has it beside the checkout."""
    if not SHARED.exists():
        assert not os.environ.get("CI"), f"CI runs with ../shared beside the checkout: {SHARED} is missing"
        pytest.skip("../shared/benchmark is not beside this checkout")
    assert flexible_cart_arms_data() == json.loads(SHARED.read_text())


@pytest.mark.parametrize("n", [1, 2, 8])
def test_sizes_and_degrees_of_freedom(n):
    """3 rigid + 3 per beam node beyond the clamp (the JSON's count), 3 inputs: underactuated by 3 n."""
    model = flexible_cart_arms(n)
    assert (model.nq, model.n_constraints, model.n_inputs, model.n_outputs) == (12 + 3 * n, 9, 3, 3)
    q0 = flexible_cart_arms_initial_configuration(model)
    assert model.degrees_of_freedom(q0) == 3 + 3 * n
    assert len(link_nodes(model)) == n + 1 and link_beams(model) == list(range(n))


def test_initial_configuration_is_the_path_start_with_an_unstressed_collinear_link():
    model = flexible_cart_arms(8)
    q0 = flexible_cart_arms_initial_configuration(model)
    ev = model.evaluate(q0, what=("Phi", "y", "g"))
    assert np.max(np.abs(ev.Phi)) < 1e-14
    assert np.allclose(ev.y, [0.0, 0.5, 0.5], atol=1e-12, rtol=0)
    U, _ = _core.beam_strain_energy(model.core, link_beams(model), q0[None, :])
    assert U[0] < 1e-18  # straight: the stiff strip's energy is at the rounding of q
    init = flexible_cart_arms_data()["task"]["initial_configuration"]
    th5 = q0[model.index("5", "theta")]
    assert math.degrees(th5) == pytest.approx(init["alpha1_deg"] + init["alpha2_deg"], abs=1e-3)
    for node in link_nodes(model):  # collinear with arm 2
        assert q0[model.index(node, "theta")] == pytest.approx(th5, abs=1e-12)
    assert tip_rotation(model) == {"link.8.theta": 1.0, "link.theta": -1.0}


def test_clamped_bending_frequencies_converge_to_the_json_value():
    """The JSON: 28.19 rad/s (first, with the payload), ~374 (second). The element's error falls like
    1/n² (docs/validation.md §7): the errors at n = 8 and 16 shrink by about 4."""
    reference = 28.188  # continuous Euler–Bernoulli with the payload (docs/validation.md §7)
    w = {n: clamped_frequencies(flexible_cart_arms(n), link_nodes(flexible_cart_arms(n))) for n in (4, 8, 16)}
    errors = [w[n][0] - reference for n in (4, 8, 16)]
    assert 0 < errors[2] < errors[1] < errors[0]
    assert 3.0 < errors[1] / errors[2] < 5.0
    assert abs(errors[1]) < 2e-3 * reference  # 28.24 at n = 8
    assert w[16][1] == pytest.approx(374.0, rel=0.02)


def test_zero_dynamics_are_non_minimum_phase_and_converge_with_the_mesh():
    """Undamped: the poles come in ± pairs (the linearized zero dynamics are conservative); the slowest
    pair is real, so the inverse is unstable (non-minimum phase), and it settles as the mesh is refined."""
    slow = {}
    for n in (4, 8, 16):
        model = flexible_cart_arms(n)
        p = zero_dynamics_poles(model, flexible_cart_arms_initial_configuration(model))
        # −p_i is a pole too; checked below 1e4 rad/s, where the generalized eigenvalues are accurate (the
        # shear–rotation poles near 1e6 rad/s carry the 1e-19 conditioning of the tiny rotary inertia)
        low = p[np.abs(p) < 1e4]
        mirror = np.min(np.abs(low[:, None] + p[None, :]), axis=1)
        assert low.size >= 4 and np.max(mirror) < 1e-8 * np.max(np.abs(low))
        real = np.sort(np.abs(p[np.abs(p.imag) < 1e-9 * np.abs(p)].real))
        assert real.size >= 2 and np.any(p.real > 0)
        slow[n] = real[0]
    assert abs(slow[16] - slow[8]) < 0.5 * abs(slow[8] - slow[4])
    assert abs(slow[16] - slow[8]) < 0.01 * slow[16]


@pytest.mark.parametrize("N", [20, 40, 80])
def test_rigid_motion_guess_holds_the_link_straight_along_the_path(N):
    problem = flexible_cart_arms_problem(8)
    t = np.linspace(problem.t0, problem.tf, N + 1)
    rigid = rigid_motion(problem, t)
    model = problem.model
    Y = _core.outputs(model.core, rigid.q)
    assert np.max(np.abs(Y - problem.trajectory(t))) < 1e-10
    U, _ = _core.beam_strain_energy(model.core, link_beams(model), rigid.q)
    assert np.max(U) < 1e-15  # zero gravity: the equilibrium motion leaves the strip unstressed
    assert np.max(np.abs(rigid.u)) < 1e-9


def test_check_flexible_cart_arms_prints_modes_and_poles(capsys):
    assert main(["check", "flexible-cart-arms"]) == 0
    out = capsys.readouterr().out
    assert "r = 36, constraints m = 9, inputs s = 3" in out
    assert "degrees of freedom r - rank B = 27, underactuation = 24" in out
    assert "clamped link natural frequencies (rad/s), the lowest: 28.24" in out
    assert "non-minimum phase" in out


def test_bad_arguments():
    with pytest.raises(ValueError, match="elements"):
        flexible_cart_arms(0)
    with pytest.raises(ValueError, match="objective must be one of"):
        flexible_cart_arms_problem(2, objective="beta")
    with pytest.raises(ValueError, match="nodes: 'nowhere'"):
        model = flexible_cart_arms(2)
        clamped_frequencies(model, ["link", "nowhere"])



@pytest.mark.slow
@pytest.mark.parametrize("n", [4, 8])
def test_dms_solves_the_flexible_benchmark_and_a_finer_replay_tracks_the_path(n):
    """DMS from the rigid-motion guess (N = 80, M = 5, ρ∞ = 0.8, tol 1e-6; the CLI's Newton settings, the
    Gauss–Newton SQP that "auto" picks, in at most 10 iterations): the outputs at the nodes to rounding; the strip starts and ends near rest
    (its strain energy at t0 and tf below 1 % of the peak); a replay of the inputs with 4 times smaller
    steps, which shares no node values with the NLP, keeps the tip within 1e-4 m of y_d; and so does an
    independent BDF2 replay, which converges to the generalized-α one and balances the energy."""
    problem = flexible_cart_arms_problem(n)
    model = problem.model
    sol = umdms.solve_dms(problem, N=80, M=5, rho_inf=0.8, threads=2, progress=False, **FLEXIBLE_SOLVE)
    assert sol.success, sol.message
    assert sol.iterations <= 10 and sol.settings["hessian"] == "gauss-newton" and sol.settings["tol"] == 1e-6
    err = sol.output_error()
    assert err["nodes_max"] < 1e-9 and err["dense_max"] < 1e-5  # measured 3.1e-7, 3.2e-7
    U, _ = _core.beam_strain_energy(model.core, link_beams(model), sol.q)
    assert U[0] < 1e-2 * U.max() and U[-1] < 1e-2 * U.max()
    steps = 80 * 5 * 4
    t = np.linspace(problem.t0, problem.tf, steps + 1)
    u = np.array([np.interp(t, sol.t_nodes, sol.u_nodes[:, j]) for j in range(3)]).T
    replay = umdms.simulate(model, sol.q_nodes[0], sol.v_nodes[0], problem.t0, problem.tf,
                            (problem.tf - problem.t0) / steps, u)
    assert np.max(np.abs(_core.outputs(model.core, replay.q) - problem.trajectory(t))) < 1e-4
    assert np.max(np.abs(sol.u_nodes[:, 0])) > 10.0  # the motion needs the inputs (the rigid guess has none)

    # The independent check: the same inputs through BDF2 on the DAE (no generalized-α code), at h = 0.5
    # ms and 0.25 ms. It converges (outputs change by less than 1e-5 m from one to the other; measured
    # 1.8e-6 and 2.0e-6 for n = 4 and 8), its finer run agrees with generalized-α at the same step to
    # 1e-5 m (measured 5.5e-7 and 8.2e-7), the outputs follow y_d to 1e-4 m (measured 4.5e-5: the true
    # motion, against 3e-7 on the solve's own dense grid), and the input work equals the change of
    # kinetic and strain energy to 1e-5 of the work done.
    u_of = lambda tt: np.array([np.interp(tt, sol.t_nodes, sol.u_nodes[:, j]) for j in range(3)])  # noqa: E731
    runs = [bdf2_replay(model, sol.q_nodes[0], sol.v_nodes[0], problem.t0, problem.tf, h, u_of) for h in (5e-4, 2.5e-4)]
    (_, Q1, _), (tb, Q2, V2) = runs
    Y1, Y2 = _core.outputs(model.core, Q1), _core.outputs(model.core, Q2)
    assert np.abs(Y2[::2] - Y1).max() < 1e-5
    Ub = np.array([u_of(x) for x in tb])
    ga = umdms.simulate(model, sol.q_nodes[0], sol.v_nodes[0], problem.t0, problem.tf, tb[1] - tb[0], Ub)
    assert np.abs(_core.outputs(model.core, ga.q) - Y2).max() < 1e-5
    assert np.abs(Y2 - problem.trajectory(tb)).max() < 1e-4
    T = np.array([0.5 * v @ model.evaluate(q, what=("M",)).M @ v for q, v in zip(Q2, V2)])
    Ue, _ = _core.beam_strain_energy(model.core, link_beams(model), Q2)
    P = np.einsum("ij,ij->i", Ub, V2 @ np.asarray(model.A))
    W = np.concatenate([[0.0], np.cumsum(0.5 * (P[1:] + P[:-1]) * np.diff(tb))])
    assert np.abs(W - (T + Ue - T[0] - Ue[0])).max() < 1e-5 * np.abs(W).max()
