"""The SQP's KKT solver against dense linear algebra, the SQP against closed forms and against Ipopt."""
from __future__ import annotations

import numpy as np
import pytest

import umdms
from umdms import _core, _sqp
from umdms.examples import cart_three_arms_problem
from umdms.nlp import resolve_nlp_solver
from umdms.shooting import rigid_motion

PROBLEM = cart_three_arms_problem()
RNG = np.random.default_rng(7)


def banded_jacobian(m, n, rng, dense_row=False):
    """A random J (m × n) with the pattern of a time-ordered NLP: row block k touches columns of nodes k
    and k + 1 (dense on node k, a −I-like single entry and a few dense columns on node k + 1)."""
    rows, cols, vals = [], [], []
    nb = 5  # variables per node
    for i in range(m):
        k = i // 4
        for j in range(nb * k, min(n, nb * k + nb)):
            rows.append(i), cols.append(j), vals.append(rng.normal())
        if nb * (k + 1) + i % 4 < n:
            rows.append(i), cols.append(nb * (k + 1) + i % 4), vals.append(-1.0)
    if dense_row:
        rows += [m - 1] * n
        cols += list(range(n))
        vals += list(rng.normal(size=n))
    return np.array(rows, np.int32), np.array(cols, np.int32), np.array(vals)


def dense(m, n, rows, cols, vals):
    J = np.zeros((m, n))
    np.add.at(J, (rows, cols), vals)
    return J


def lbfgs_pairs(n, k, rng):
    """σ, W, C⁻¹ of a compact L-BFGS matrix from k pairs with sᵀy > 0 (an SPD model Hessian)."""
    H = np.diag(rng.uniform(0.5, 5.0, n))
    S = rng.normal(size=(n, k))
    Y = H @ S
    sigma = float(Y[:, -1] @ S[:, -1] / (S[:, -1] @ S[:, -1]))
    SY = S.T @ Y
    L = np.tril(SY, -1)
    C_inv = np.block([[sigma * S.T @ S, L], [L.T, -np.diag(np.diag(SY))]])
    W = np.hstack([sigma * S, Y])
    return sigma, W, C_inv


@pytest.mark.parametrize("factorization", ["cholesky", "qr"])
@pytest.mark.parametrize("k, dense_row", [(0, False), (3, False), (3, True)])
def test_kkt_solve_matches_a_dense_solve(k, dense_row, factorization):
    m, n = 38, 55
    rows, cols, vals = banded_jacobian(m, n, RNG, dense_row)
    kkt = _core.EqualityKKT(m, n, rows, cols, 2)
    kkt.factorization = factorization
    assert sum(kkt.group_sizes) == m and (len(kkt.group_sizes) <= 2) == dense_row  # a dense row couples all
    assert kkt.factorize(vals) and kkt.orthogonal == (factorization == "qr")
    sigma, W, C_inv = lbfgs_pairs(n, k, RNG) if k else (2.5, np.zeros((n, 0)), np.zeros((0, 0)))
    assert kkt.set_hessian(sigma, W, C_inv)
    J = dense(m, n, rows, cols, vals)
    B = sigma * np.eye(n) - (W @ np.linalg.solve(C_inv, W.T) if k else 0)
    K = np.block([[B, J.T], [J, np.zeros((m, m))]])
    r1, r2 = RNG.normal(size=(n, 2)), RNG.normal(size=(m, 2))
    a, b, error = kkt.solve(r1, r2, 5)
    ref = np.linalg.solve(K, np.vstack([r1, r2]))
    assert error < 1e-13
    assert np.max(np.abs(np.vstack([a, b]) - ref)) < 1e-10 * np.max(np.abs(ref))
    assert np.allclose(kkt.multiply(r1[:, 0]), J @ r1[:, 0], rtol=1e-13, atol=1e-13)
    assert np.allclose(kkt.multiply_transpose(r2[:, 0]), J.T @ r2[:, 0], rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("factorization", ["cholesky", "qr"])
@pytest.mark.parametrize("m", [1, 2, 3, 4, 5, 8, 9, 12, 13, 160, 163])
def test_the_twisted_factorization_matches_a_dense_solve_and_any_thread_count(m, factorization):
    """Every split of the groups into the two chains and the middle one (1 to 41 groups, odd and even),
    against a dense solve, for both factorizations (the QR's panels also meet columns without entries
    here); and 1, 2, 3 threads give the same bits (the twisted order and the parity loops do not depend
    on the thread count)."""
    n = m + 2 * (m // 4) + 3
    rows, cols, vals = banded_jacobian(m, n, RNG)
    J = dense(m, n, rows, cols, vals)
    sigma, W, C_inv = lbfgs_pairs(n, 2, RNG)
    B = sigma * np.eye(n) - W @ np.linalg.solve(C_inv, W.T)
    r1, r2 = RNG.normal(size=(n, 3)), RNG.normal(size=(m, 3))
    ref = np.linalg.solve(np.block([[B, J.T], [J, np.zeros((m, m))]]), np.vstack([r1, r2]))
    results = []
    for threads in (1, 2, 3):
        kkt = _core.EqualityKKT(m, n, rows, cols, threads)
        kkt.factorization = factorization
        assert sum(kkt.group_sizes) == m and (m < 160 or len(kkt.group_sizes) >= 16)  # the parallel loops run
        assert kkt.factorize(vals) and kkt.set_hessian(sigma, W, C_inv)
        a, b, error = kkt.solve(r1, r2, 5)
        assert error < 1e-13
        assert np.max(np.abs(np.vstack([a, b]) - ref)) < 1e-10 * np.max(np.abs(ref))
        results.append((a, b, kkt.least_squares_multipliers(r1[:, 0], 3), kkt.multiply_transpose(r2[:, 0])))
    for other in results[1:]:
        assert all(np.array_equal(x, y) for x, y in zip(results[0], other))


def test_least_squares_multipliers_match_lstsq():
    m, n = 30, 45
    rows, cols, vals = banded_jacobian(m, n, RNG)
    kkt = _core.EqualityKKT(m, n, rows, cols)
    assert kkt.factorize(vals)
    g = RNG.normal(size=n)
    ref = np.linalg.lstsq(dense(m, n, rows, cols, vals).T, -g, rcond=None)[0]
    assert np.max(np.abs(kkt.least_squares_multipliers(g, 3) - ref)) < 1e-11 * np.max(np.abs(ref))


def test_a_rank_deficient_jacobian_is_reported():
    m, n = 12, 20
    rows, cols, vals = banded_jacobian(m, n, RNG)
    J = dense(m, n, rows, cols, vals)
    J[5] = J[4]  # two equal rows (same pattern: rows 4 and 5 share a block)
    r, c = np.nonzero(J)
    kkt = _core.EqualityKKT(m, n, r.astype(np.int32), c.astype(np.int32))
    assert not kkt.factorize(J[r, c])  # the Cholesky, then the QR
    kkt.factorization = "qr"
    assert not kkt.factorize(J[r, c]) and kkt.min_pivot < 1e-12
    with pytest.raises(ValueError, match="values must have length"):  # not a read past the end
        kkt.factorize(J[r, c][:-1])
    with pytest.raises(ValueError, match="outside"):
        _core.EqualityKKT(m, n, np.array([m], np.int32), np.array([0], np.int32))


def test_an_ill_conditioned_jacobian_is_solved_by_the_qr_where_the_cholesky_falls_short():
    """Two rows 1e-5 or 3e-8 apart: cond(J Jᵀ) ~ 1e10 or ~ 1e15. The Cholesky of J Jᵀ is kept at the first
    (a pivot above 1e-6) and refused at the second, where the QR takes over; each way the refined solve
    ends backward stable: ‖r − Kx‖ / (‖K‖‖x‖ + ‖r‖) at rounding level, checked with numpy (forward errors
    mean little at cond(K) ~ 1e15), and its own error measure below 1e-12. After a solve on the QR the
    next factorization starts there. The QR alone is backward stable without refinement. (The switch
    after a stalled refinement on a kept Cholesky guards pivots that understate cond(S); the
    factorization="cholesky" test below shows such a stall.)"""
    m, n = 24, 40
    ways = set()
    for seed in range(1, 9):
        rng = np.random.default_rng(seed)
        rows, cols, vals = banded_jacobian(m, n, rng)
        J = dense(m, n, rows, cols, vals)
        J[5] = J[4] + (1e-5 if seed % 2 else 3e-8) * np.where(J[4] != 0, rng.normal(size=n), 0.0)
        r, c = np.nonzero(J)
        K = np.block([[1.5 * np.eye(n), J.T], [J, np.zeros((m, m))]])
        rhs = rng.normal(size=(n + m, 1))

        def backward(kkt, refine):
            assert kkt.set_hessian(1.5, np.zeros((n, 0)), np.zeros((0, 0)))
            a, b, error = kkt.solve(rhs[:n], rhs[n:], refine)
            x = np.vstack([a, b])
            return error, np.max(np.abs(rhs - K @ x)) / (np.linalg.norm(K, np.inf) * np.max(np.abs(x))
                                                        + np.max(np.abs(rhs)))

        kkt = _core.EqualityKKT(m, n, r.astype(np.int32), c.astype(np.int32))
        assert kkt.factorization == "automatic"
        assert kkt.factorize(J[r, c]) and kkt.min_pivot < 1e-4
        factored_qr = kkt.orthogonal
        assert factored_qr == (kkt.min_pivot < 1e-6)
        error, numpy_error = backward(kkt, 10)
        ways.add((factored_qr, kkt.orthogonal))
        assert error < 1e-12 and numpy_error < 1e-15
        if kkt.orthogonal:
            assert kkt.factorize(J[r, c]) and kkt.orthogonal
        qr = _core.EqualityKKT(m, n, r.astype(np.int32), c.astype(np.int32))
        qr.factorization = "qr"
        assert qr.factorize(J[r, c]) and qr.orthogonal
        error, numpy_error = backward(qr, 0)
        assert error < 1e-14 and numpy_error < 1e-15
    assert ways == {(True, True), (False, False)}


def test_the_factorization_setting_is_checked_and_the_cholesky_alone_fails_where_the_qr_solves():
    """cond(J) ~ 1e11: past what J Jᵀ holds in double. The Cholesky alone refuses it or stalls above a
    backward error of 1e-10; the QR solves it backward stably with a pivot |R_ii| near 1e-11."""
    m, n = 24, 40
    rows, cols, vals = banded_jacobian(m, n, np.random.default_rng(3))
    J = dense(m, n, rows, cols, vals)
    J[5] = J[4] + 1e-11 * np.where(J[4] != 0, np.random.default_rng(4).normal(size=n), 0.0)
    r, c = np.nonzero(J)
    rhs = np.random.default_rng(5).normal(size=(n + m, 1))
    kkt = _core.EqualityKKT(m, n, r.astype(np.int32), c.astype(np.int32))
    with pytest.raises(ValueError, match="factorization must be"):
        kkt.factorization = "lu"
    kkt.factorization = "cholesky"
    if kkt.factorize(J[r, c]):
        assert kkt.set_hessian(1.0, np.zeros((n, 0)), np.zeros((0, 0)))
        assert kkt.solve(rhs[:n], rhs[n:], 10)[2] > 1e-10 and not kkt.orthogonal
    kkt.factorization = "automatic"
    assert kkt.factorize(J[r, c]) and kkt.set_hessian(1.0, np.zeros((n, 0)), np.zeros((0, 0)))
    assert kkt.solve(rhs[:n], rhs[n:], 10)[2] < 1e-14 and kkt.orthogonal and 1e-12 < kkt.min_pivot < 1e-10


def test_the_qr_panels_stay_bounded_where_every_group_adds_free_variables():
    """banded_jacobian's groups have more columns than rows, so n − m grows with m: the rows a chain
    carries on are squeezed to the next group's row count, and the largest panel does not grow with m
    (unsqueezed, it held ~(n − m)/2 rows). The solve on such a pattern is checked against dense solves
    in test_the_twisted_factorization_matches_a_dense_solve_and_any_thread_count."""
    largest = []
    for m in (40, 160, 640):
        n = m + 2 * (m // 4) + 3
        rows, cols, vals = banded_jacobian(m, n, RNG)
        kkt = _core.EqualityKKT(m, n, rows, cols)
        largest.append(max(kkt.panel_rows))
    assert largest[0] == largest[1] == largest[2], largest
    assert 10 * largest[2] < (n - m) / 2  # what the middle panel would hold unsqueezed at m = 640


def test_the_benchmark_kkt_groups_are_the_shooting_nodes():
    """Row groups = c_kin with node 0, then one node's c_tr and c_cont each: O(N) blocks of 35 rows."""
    N = 20
    t = np.linspace(PROBLEM.t0, PROBLEM.tf, N + 1)
    rigid = rigid_motion(PROBLEM, t)
    settings = _core.ShootingSettings(N=N, M=3, t0=PROBLEM.t0, tf=PROBLEM.tf, rho_inf=0.8,
                                      newton=_core.NewtonSettings(tol=1e-12))
    nlp = _core.ShootingNLP(PROBLEM.model.core, settings, PROBLEM.trajectory(t), PROBLEM.objective_terms(N, rigid.q))
    rows, cols = nlp.jacobian_structure()
    kkt = _core.EqualityKKT(nlp.n_constraints, nlp.n_variables, rows, cols)
    sizes = kkt.group_sizes
    nx = 2 * PROBLEM.model.nq + PROBLEM.model.n_inputs
    assert sizes[2:-1] == [nx] * (N - 1) and sum(sizes) == nlp.n_constraints
    assert kkt.max_dense_columns <= nx + PROBLEM.model.n_inputs


def test_sqp_solves_an_equality_constrained_problem_to_its_closed_form():
    """min ½ xᵀQx + pᵀx on a sphere and a hyperplane: the result satisfies the KKT conditions (with the
    least-squares multipliers, computed here densely) and the second-order condition of a minimum."""
    n = 6
    Q = np.diag(np.arange(1.0, n + 1))
    p = np.linspace(-1, 1, n)
    rows = np.array([0] * n + [1] * n, np.int32)
    cols = np.array(list(range(n)) * 2, np.int32)

    def evaluate(x):
        c = np.array([x @ x - 2.0, x.sum() - 1.0])
        jac = np.concatenate([2 * x, np.ones(n)])
        return {"ok": True, "f": 0.5 * x @ Q @ x + p @ x, "grad": Q @ x + p, "c": c, "jac": jac}

    status, x, f, message = _sqp.solve(n, 2, rows, cols, evaluate, np.linspace(0.2, 0.9, n),
                                       {"tol": 1e-8, "constr_viol_tol": 1e-10})
    assert status == 0, message
    out = evaluate(x)
    J = np.vstack([2 * x, np.ones(n)])
    lam = np.linalg.lstsq(J.T, -out["grad"], rcond=None)[0]
    assert np.max(np.abs(out["c"])) < 1e-10
    assert np.max(np.abs(out["grad"] + J.T @ lam)) < 1e-8
    # second-order: the reduced Hessian of the Lagrangian is positive definite (a minimum)
    Z = np.linalg.svd(J)[2][2:].T
    assert np.linalg.eigvalsh(Z.T @ (Q + 2 * lam[0] * np.eye(n)) @ Z).min() > 0


def test_sqp_retraces_ipopts_full_step_iterates():
    """A small nonconvex problem (a sphere and a trigonometric constraint): every iterate of the SQP
    equals Ipopt's with accept_every_trial_step to rounding, multiplier re-estimates included."""
    from umdms.nlp import DEFAULT_IPOPT_OPTIONS, ipopt_solve

    n, t = 8, np.linspace(-1, 2, 8)
    rows = np.array([0] * n + [1] * n, np.int32)
    cols = np.array(list(range(n)) * 2, np.int32)

    def evaluate(x):
        return {"ok": True, "f": float(np.sum(np.cosh(x - t)) + 0.1 * np.sum(x ** 4)),
                "grad": np.sinh(x - t) + 0.4 * x ** 3, "c": np.array([x @ x - 2.0, np.sum(np.sin(x)) - 1.0]),
                "jac": np.concatenate([2 * x, np.cos(x)])}

    tol = {"tol": 1e-10, "constr_viol_tol": 1e-10}
    iterates = {"sqp": [], "ipopt": []}
    x0 = np.linspace(0.1, 0.6, n)
    st_s, x_s, *_ = _sqp.solve(n, 2, rows, cols, evaluate, x0, {**tol, "least_squares_test": 0},
                               lambda it, f, pr, du, x: iterates["sqp"].append((x.copy(), pr, du)) or True)
    options = {"sb": "yes", "print_level": 0, "max_iter": 50, "accept_every_trial_step": "yes",
               **DEFAULT_IPOPT_OPTIONS, **tol}
    st_i, x_i, *_ = ipopt_solve(n, 2, rows, cols, evaluate, x0, options,
                                lambda it, f, pr, du, x: iterates["ipopt"].append((x.copy(), pr, du)) or True)
    assert st_s == st_i == 0 and len(iterates["sqp"]) == len(iterates["ipopt"]) > 5
    for (xs, prs, dus), (xi, pri, dui) in zip(iterates["sqp"], iterates["ipopt"]):
        assert np.max(np.abs(xs - xi)) < 1e-12
        assert abs(prs - pri) <= 1e-9 * pri + 1e-15 and abs(dus - dui) <= 1e-6 * dui + 1e-13


def test_low_rank_updates_of_any_scale_and_non_finite_solves():
    """The capacitance test is scale-free (pairs of length 1e-9 are as good as pairs of length 1), and a
    solve that produced inf/NaN reports an infinite backward error, not a small one."""
    m, n = 12, 20
    rows, cols, vals = banded_jacobian(m, n, RNG)
    kkt = _core.EqualityKKT(m, n, rows, cols)
    assert kkt.factorize(vals)
    sigma, W, C_inv = lbfgs_pairs(n, 2, RNG)
    for scale in (1.0, 1e-9):
        S = W[:, :2] / sigma * scale
        Y = W[:, 2:] * scale
        SY = S.T @ Y
        L = np.tril(SY, -1)
        Ci = np.block([[sigma * S.T @ S, L], [L.T, -np.diag(np.diag(SY))]])
        assert kkt.set_hessian(sigma, np.hstack([sigma * S, Y]), Ci), scale
    *_, error = kkt.solve(np.full((n, 1), 1e308), np.full((m, 1), 1e308), 2)
    assert error == np.inf


def test_sqp_reports_iteration_limits_and_failed_evaluations():
    rows, cols = np.array([0], np.int32), np.array([0], np.int32)

    def evaluate(x):
        return {"ok": True, "f": float(np.cos(3 * x[0]) + x[1] ** 2), "grad": np.array([-3 * np.sin(3 * x[0]), 2 * x[1]]),
                "c": np.array([x[0] ** 3 - 0.5]), "jac": np.array([3 * x[0] ** 2])}

    status, x, f, message = _sqp.solve(2, 1, rows, cols, evaluate, np.array([1.0, 1.0]), {"max_iter": 1})
    assert status == -1 and "Maximum number of iterations" in message
    status, *_ , message = _sqp.solve(2, 1, rows, cols, lambda x: {**evaluate(x), "ok": False}, np.ones(2))
    assert status == -13 and "initial point" in message
    with pytest.raises(ValueError, match="sqp option 'mu_init' is unknown"):
        _sqp.solve(2, 1, rows, cols, evaluate, np.ones(2), {"mu_init": 0.1})
    # an iterate reached with non-finite values still counts: history 0, 1, 2 for a failure at the 3rd point
    calls, seen = [], []

    def turns_nan(x):
        calls.append(1)
        out = evaluate(x)
        return {**out, "grad": out["grad"] * np.nan} if len(calls) == 3 else out

    status, *_ = _sqp.solve(2, 1, rows, cols, turns_nan, np.ones(2),
                            intermediate=lambda it, f, pr, du, x: seen.append((it, np.isnan(du))) or True)
    assert status == -13 and seen == [(0, False), (1, False), (2, True)]


def test_sqp_and_ipopt_take_the_same_iterates_on_the_benchmark(monkeypatch):
    """The SQP is Ipopt's full-step iteration: same history, same solution, fewer seconds (with Ipopt's
    own convergence test: the least-squares one can only stop it earlier, tested below)."""
    monkeypatch.setitem(_sqp.DEFAULTS, "least_squares_test", 0)
    sqp = umdms.solve_dms(PROBLEM, N=40, M=5, threads=2, progress=False, nlp_solver="sqp")
    ipopt = umdms.solve_dms(PROBLEM, N=40, M=5, threads=2, progress=False, nlp_solver="ipopt")
    assert sqp.success and ipopt.success and sqp.settings["nlp_solver"] == "sqp"
    assert ipopt.settings["nlp_solver"] == "ipopt" and sqp.iterations == ipopt.iterations
    for a, b in zip(sqp.history, ipopt.history):
        assert abs(a["objective"] - b["objective"]) <= 1e-9 * max(abs(b["objective"]), 1e-12)
        assert abs(a["inf_pr"] - b["inf_pr"]) <= 1e-6 * b["inf_pr"] + 1e-12
        assert abs(a["inf_du"] - b["inf_du"]) <= 1e-4 * b["inf_du"] + 1e-8
    scale = np.max(np.abs(ipopt.u_nodes))
    assert np.max(np.abs(sqp.u_nodes - ipopt.u_nodes)) <= 1e-9 * scale
    assert np.max(np.abs(sqp.q_nodes - ipopt.q_nodes)) <= 1e-11
    assert sqp.output_error()["nodes_max"] <= 1e-10


def test_a_feasible_iterate_is_also_tested_with_its_least_squares_multipliers(monkeypatch):
    """Where an iterate passes the primal tests but not the dual one with the QP's multipliers, the SQP
    tests it again with least-squares multipliers, which stay out of the iteration: the iterates are
    Ipopt's, and the solve stops where they certify the tolerance (N = 40, M = 5, ρ∞ = 0.5: after 3
    iterations, before Ipopt's own test at 4), at the same solution to the tolerance."""
    ours = umdms.solve_dms(PROBLEM, N=40, M=5, rho_inf=0.5, threads=2, tol=1e-6, progress=False, nlp_solver="sqp")
    ipopt = umdms.solve_dms(PROBLEM, N=40, M=5, rho_inf=0.5, threads=2, tol=1e-6, progress=False, nlp_solver="ipopt")
    monkeypatch.setitem(_sqp.DEFAULTS, "least_squares_test", 0)
    plain = umdms.solve_dms(PROBLEM, N=40, M=5, rho_inf=0.5, threads=2, tol=1e-6, progress=False, nlp_solver="sqp")
    assert ours.success and ipopt.success and plain.success
    assert plain.iterations == ipopt.iterations > ours.iterations  # Ipopt's iterates, certified sooner
    k = ours.iterations
    assert np.max(np.abs(ours.internal_iterates - plain.internal_iterates[:k + 1])) <= 1e-12
    assert ours.history[k]["inf_pr"] <= 1e-6 and ours.history[k]["inf_du"] <= 1e-6
    assert plain.history[k]["inf_du"] > 1e-6  # Ipopt's test at the same iterate fails
    assert np.max(np.abs(ours.u_nodes - ipopt.u_nodes)) <= 1e-5 * np.max(np.abs(ipopt.u_nodes))
    assert ours.objective == pytest.approx(ipopt.objective, rel=1e-6)


def test_sqp_one_and_two_threads_are_equal():
    one = umdms.solve_dms(PROBLEM, N=30, M=5, threads=1, progress=False, nlp_solver="sqp")
    two = umdms.solve_dms(PROBLEM, N=30, M=5, threads=2, progress=False, nlp_solver="sqp")
    assert one.iterations == two.iterations
    for name in ("q_nodes", "v_nodes", "u_nodes"):
        assert np.array_equal(getattr(one, name), getattr(two, name)), name


def test_ipopt_takes_over_where_the_sqp_linear_algebra_fails(monkeypatch):
    def broken(*args, **kwargs):
        return -3, np.array(args[5], copy=True), float("nan"), "Error in step computation. (test)"

    monkeypatch.setattr(_sqp, "solve", broken)
    sol = umdms.solve_dms(PROBLEM, N=20, M=5, threads=1, progress=False)
    assert sol.success and sol.settings["nlp_solver"] == "ipopt"
    assert "the SQP failed (Error in step computation. (test)); solved again with Ipopt (full steps)" in sol.message


def test_where_the_sqp_iteration_meets_unevaluable_points_the_filter_takes_over(monkeypatch):
    """Ipopt's full steps would retrace a full-step iteration that failed because the NLP could not be
    evaluated along its step (at N = 10 that nearly triples a failing solve: docs/performance.md §6):
    the filter line search is next."""
    def failed(*args, **kwargs):
        return -3, np.array(args[5], copy=True), float("nan"), f"Error in step computation. {_sqp.EVALUATION_FAILED}"

    monkeypatch.setattr(_sqp, "solve", failed)
    sol = umdms.solve_dms(PROBLEM, N=20, M=5, threads=1, progress=False)
    assert sol.success and sol.settings["nlp_solver"] == "ipopt"
    assert "solved again with Ipopt's filter line search" in sol.message
    assert "full steps" not in sol.message


def test_which_solver_auto_picks():
    assert resolve_nlp_solver("auto", "auto", {}) == "sqp"
    assert resolve_nlp_solver("auto", "auto", {"tol": 1e-8, "max_iter": 5}) == "sqp"
    assert resolve_nlp_solver("auto", "filter", {}) == "ipopt"
    assert resolve_nlp_solver("auto", "auto", {"print_level": 5}) == "ipopt"
    assert resolve_nlp_solver("ipopt", "auto", {}) == "ipopt"


@pytest.mark.parametrize("kwargs, match", [
    ({"nlp_solver": "newton"}, "nlp_solver must be one of"),
    ({"nlp_solver": "sqp", "line_search": "filter"}, "needs nlp_solver='ipopt'"),
])
def test_bad_solver_choices_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        umdms.solve_dms(PROBLEM, N=10, progress=False, **kwargs)
