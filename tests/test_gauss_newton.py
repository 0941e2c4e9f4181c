"""The objective's Gauss–Newton Hessian (ShootingNLP.objective_hessian) against central differences of
its gradient, the SQP's Gauss–Newton step against a dense KKT solve, and the Gauss–Newton SQP on the
flexible benchmark, where the L-BFGS iteration does not converge (docs/flexible.md §2)."""
from __future__ import annotations

import numpy as np
import pytest

import umdms
from umdms import _core, _sqp
from umdms.cli import FLEXIBLE_SOLVE
from umdms.examples import cart_three_arms_problem, flexible_cart_arms_problem
from umdms.shooting import rigid_motion


def shooting_nlp(problem, N, M=5):
    """The DMS NLP of `problem` and its rigid-motion x0, as solve_dms builds them."""
    model = problem.model
    t = problem.t0 + (problem.tf - problem.t0) * np.arange(N + 1) / N
    rigid = rigid_motion(problem, t)
    x0 = np.hstack([rigid.q, rigid.v, rigid.u]).ravel()
    settings = _core.ShootingSettings(N=N, M=M, t0=problem.t0, tf=problem.tf, rho_inf=0.8,
                                      newton=_core.NewtonSettings(tol=1e-13, max_iter=100))
    return _core.ShootingNLP(model.core, settings, problem.trajectory(t), problem.objective_terms(N, rigid.q)), x0


def fd_node_hessians(nlp, x, n_nodes, eps=1e-6):
    """Central differences of the gradient, one coordinate of every node at a time (the objective couples
    no two nodes, so column j of every node block comes from one pair of gradients)."""
    nx = x.size // n_nodes
    X = x.reshape(n_nodes, nx)
    H = np.zeros((n_nodes, nx, nx))
    for j in range(nx):
        d = eps * max(1.0, float(np.abs(X[:, j]).max()))
        Xp, Xm = X.copy(), X.copy()
        Xp[:, j] += d
        Xm[:, j] -= d
        H[:, :, j] = (nlp.objective(Xp.ravel())[1] - nlp.objective(Xm.ravel())[1]).reshape(n_nodes, nx) / (2 * d)
    return H


def test_objective_hessian_of_squared_terms_is_exact():
    """The rigid benchmark's objective is a sum of squared linear terms: its Hessian is constant and the
    blocks equal central differences of the gradient at any x (here a random one)."""
    nlp, x0 = shooting_nlp(cart_three_arms_problem(), N=6)
    x = x0 + 0.1 * np.random.default_rng(3).standard_normal(x0.size)
    H = nlp.objective_hessian(x)
    assert H.shape == (7, x0.size // 7, x0.size // 7)
    assert np.abs(H).max() > 0
    assert np.abs(H - fd_node_hessians(nlp, x, 7)).max() < 1e-7 * np.abs(H).max()


def test_strain_energy_hessian_is_exact_unstrained_and_semidefinite_strained():
    """At the unstrained rigid motion the stress term vanishes, so the Gauss–Newton blocks equal the
    differenced gradient (to 1e-7 of the largest entry); at a strained state (1e-3 random offsets) they
    stay symmetric positive semidefinite and differ from the exact Hessian only by the stress term,
    which scales with the strain: 1e-4 … 1e-2 of the largest entry."""
    nlp, x0 = shooting_nlp(flexible_cart_arms_problem(2), N=10)
    H = nlp.objective_hessian(x0)
    scale = np.abs(H).max()
    assert np.abs(H - fd_node_hessians(nlp, x0, 11)).max() < 1e-7 * scale
    x = x0 + 1e-3 * np.random.default_rng(5).standard_normal(x0.size)
    H = nlp.objective_hessian(x)
    assert np.abs(H - H.transpose(0, 2, 1)).max() < 1e-14 * np.abs(H).max()
    assert np.linalg.eigvalsh(H).min() > -1e-12 * np.abs(H).max()
    gap = np.abs(H - fd_node_hessians(nlp, x, 11)).max() / np.abs(H).max()
    assert 1e-5 < gap < 1e-2


def test_gauss_newton_step_solves_the_kkt_system():
    """The step that the SQP takes in the variables x̃ = Lᵀ x (sparse pattern of J P, per-node Cholesky)
    solves [B Jᵀ; J 0] [dx; λ] = −[g; c] with B = H + σ I, against numpy's dense solve (J, H, c of the
    flexible NLP at the rigid guess, a random g)."""
    nodes = 21
    nlp, x = shooting_nlp(flexible_cart_arms_problem(2), N=nodes - 1)
    n, m = nlp.n_variables, nlp.n_constraints
    out = nlp.evaluate(x, True)
    assert out["ok"], out["message"]
    rows, cols = (np.asarray(a, np.int32) for a in nlp.jacobian_structure())
    H = 1e3 * nlp.objective_hessian(x)  # large against σ, as on the benchmark
    metric = _sqp._NodeMetric(m, rows, cols, nodes, n // nodes, np.abs(H).max(axis=(0, 2)) > 0)
    kkt = _core.EqualityKKT(m, n, metric.rows, metric.cols)
    g, c, jac = np.random.default_rng(11).standard_normal(n), np.asarray(out["c"]), np.asarray(out["jac"])
    dx, lam, residual = _sqp._gauss_newton_step(metric, kkt, H, g, c, jac, 10)
    assert residual < 1e-12
    J = np.zeros((m, n))
    np.add.at(J, (rows, cols), jac)
    nx = n // nodes
    B = _sqp.GAUSS_NEWTON_SIGMA * np.einsum("kii->ki", H).max() * np.eye(n)
    for k in range(nodes):
        B[k * nx:(k + 1) * nx, k * nx:(k + 1) * nx] += H[k]
    K = np.block([[B, J.T], [J, np.zeros((m, m))]])
    ref = np.linalg.solve(K, -np.concatenate([g, c]))
    rhs = -np.concatenate([g, c])

    def backward_error(z):
        return np.abs(K @ z - rhs).max() / (np.abs(K).sum(axis=1).max() * np.abs(z).max() + np.abs(rhs).max())

    ours = np.concatenate([dx, lam])
    print(f"backward error: ours {backward_error(ours):.1e}, LAPACK {backward_error(ref):.1e}")
    assert backward_error(ours) < 1e-14
    # the system's condition (λ of 1e7 from H ≈ 1e6 against σ = 1e-6) allows λ to differ in the 6th digit
    assert np.abs(dx - ref[:n]).max() < 1e-7 * np.abs(ref[:n]).max()
    assert np.abs(lam - ref[n:]).max() < 1e-5 * np.abs(ref[n:]).max()


def test_gauss_newton_converges_where_lbfgs_does_not():
    """Two elements: the L-BFGS SQP runs out of iterations (300 measured; 40 here), the Gauss–Newton
    SQP that "auto" picks converges in at most 8 (5 measured) with the outputs at the nodes to rounding;
    a repeated solve gives the same iterates, 1 thread the same as 2."""
    problem = flexible_cart_arms_problem(2)
    kw = dict(N=40, M=5, rho_inf=0.8, progress=False, **FLEXIBLE_SOLVE)
    sol = umdms.solve_dms(problem, threads=2, **kw)
    assert sol.success, sol.message
    assert sol.settings["hessian"] == "gauss-newton" and sol.iterations <= 8
    assert sol.output_error()["nodes_max"] < 1e-9
    again = umdms.solve_dms(problem, threads=1, **kw)
    assert np.array_equal(again.u_nodes, sol.u_nodes) and again.iterations == sol.iterations
    lbfgs = umdms.solve_dms(problem, threads=2, max_iter=40, hessian="limited-memory", **kw)
    assert not lbfgs.success


def test_gauss_newton_does_not_depend_on_the_objective_scale():
    """σ is relative to the Hessian: weights 1e-2 … 1e2 on the strain energy give the same iterations
    and the same inputs to 1e-6 (an absolute σ made the 1e2 case stall). At 1e4 the iteration reaches
    the same inputs but its dual infeasibility stalls at 1e-5: the gradient-based NLP scaling, Ipopt's,
    sees a zero gradient at the unstrained start and leaves the objective unscaled."""
    from umdms.examples.flexible_cart_arms import link_beams
    base = flexible_cart_arms_problem(2)
    runs = []
    for w in (1e-2, 1.0, 1e2):
        problem = umdms.InverseDynamicsProblem(base.model, base.trajectory, base.t0, base.tf,
                                               umdms.objective.strain_energy(link_beams(base.model), weight=w))
        sol = umdms.solve_dms(problem, N=40, M=5, threads=2, progress=False, **FLEXIBLE_SOLVE)
        assert sol.success, (w, sol.message)
        runs.append(sol)
    assert len({s.iterations for s in runs}) == 1
    for s in runs[1:]:
        assert np.abs(s.u_nodes - runs[0].u_nodes).max() < 1e-6 * np.abs(runs[0].u_nodes).max()


def test_hessian_argument():
    problem = flexible_cart_arms_problem(2)
    with pytest.raises(ValueError, match="hessian must be one of"):
        umdms.solve_dms(problem, N=4, hessian="exact", progress=False)
    with pytest.raises(ValueError, match="hessian='gauss-newton' is the SQP's"):
        umdms.solve_dms(problem, N=4, hessian="gauss-newton", nlp_solver="ipopt", progress=False)
    rigid = umdms.solve_dms(cart_three_arms_problem(), N=10, progress=False)
    assert rigid.settings["hessian"] == "limited-memory"  # no strain energy: "auto" keeps L-BFGS
