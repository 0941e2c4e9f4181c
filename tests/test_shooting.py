"""Direct multiple shooting on the benchmark: solution quality, exact NLP derivatives, parallel = serial."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import umdms
from helpers import central_jacobian, rel_error, unreachable_task
from umdms import _core
from umdms.examples import cart_three_arms_problem
from umdms.shooting import rigid_motion

PROBLEM = cart_three_arms_problem()


@pytest.fixture(scope="module")
def solution():
    return umdms.solve_dms(PROBLEM, N=80, M=5, rho_inf=0.8, threads=2, tol=1e-6, progress=False)


def test_benchmark_solution(solution):
    sol = solution
    assert sol.success, sol.message
    assert sol.status == 0
    err = sol.output_error()
    assert err["nodes_max"] <= 1e-10
    assert err["dense_max"] <= 1e-4
    beta, beta_dot = sol.internal, sol.internal_rate
    peak = np.max(np.abs(beta))
    assert peak > 0.05  # the arm really deflects
    # The bounded solution: at both ends β and β̇ are small compared with the motion.
    for value in (beta[0], beta[-1]):
        assert abs(value) < 0.01 * peak
    for value in (beta_dot[0], beta_dot[-1]):
        assert abs(value) < 0.01 * np.max(np.abs(beta_dot))
    # Constraint violation falls from the rigid initial guess to the tolerance.
    viol = [h["inf_pr"] for h in sol.history]
    assert viol[0] > 1e-2 and viol[-1] <= 1e-6
    assert sol.iterations == len(sol.history) - 1
    assert sol.internal_iterates.shape == (len(sol.history), 81)
    # The rigid guess: β = 0 at every node, to rounding (the equilibria solve (27) for all of q).
    assert np.max(np.abs(sol.internal_iterates[0])) < 1e-14 * peak


def test_the_bounded_solution_does_not_depend_on_the_objective(solution):
    """Non-minimum phase (pole +28.3 rad/s over 2 s): tracking at the nodes leaves almost no freedom,
    and the bounded inverse is what any objective selects. Minimizing ∫uᵀu instead of ∫β² must find
    the same motion; ∫β² of it equals the optimum (a property of the task, not of the solver)."""
    other_problem = umdms.InverseDynamicsProblem(PROBLEM.model, PROBLEM.trajectory, PROBLEM.t0, PROBLEM.tf,
                                                 umdms.objective.inputs(1e-4), internal=PROBLEM.internal)
    other = umdms.solve_dms(other_problem, N=80, M=5, threads=2, progress=False)
    assert other.success, other.message
    x_other = np.hstack([other.q_nodes, other.v_nodes, other.u_nodes]).ravel()
    terms = PROBLEM.objective_terms(80, rigid_motion(PROBLEM, other.t_nodes).q)
    nlp = _core.ShootingNLP(PROBLEM.model.core, _core.ShootingSettings(N=80, M=5, t0=0.0, tf=2.0, rho_inf=0.8),
                            PROBLEM.trajectory(other.t_nodes), terms)
    J_other = nlp.objective(x_other)[0]
    assert solution.objective <= J_other * (1 + 1e-6)
    assert J_other == pytest.approx(solution.objective, rel=1e-4)
    assert np.max(np.abs(other.u_nodes - solution.u_nodes)) < 1e-3 * np.max(np.abs(solution.u_nodes))


def small_nlp(threads=1):
    N, M = 8, 3
    t = np.linspace(PROBLEM.t0, PROBLEM.tf, N + 1)
    rigid = rigid_motion(PROBLEM, t)
    settings = _core.ShootingSettings(N=N, M=M, t0=PROBLEM.t0, tf=PROBLEM.tf, rho_inf=0.8, threads=threads,
                                      newton=_core.NewtonSettings(tol=1e-13, max_iter=40))
    nlp = _core.ShootingNLP(PROBLEM.model.core, settings, PROBLEM.trajectory(t), PROBLEM.objective_terms(N, rigid.q))
    x0 = np.hstack([rigid.q, rigid.v, rigid.u]).ravel()
    return nlp, x0


def test_nlp_jacobian_and_gradient_match_central_differences():
    nlp, x0 = small_nlp()
    rng = np.random.default_rng(11)
    x = x0 + 1e-3 * rng.standard_normal(x0.size) * np.maximum(1.0, np.abs(x0))
    out = nlp.evaluate(x, True)
    assert out["ok"], out["message"]
    rows, cols = nlp.jacobian_structure()
    J = np.zeros((nlp.n_constraints, nlp.n_variables))
    np.add.at(J, (rows, cols), out["jac"])
    assert len(set(zip(rows.tolist(), cols.tolist()))) == rows.size  # no duplicate triplets
    # Steps scaled to each variable: inputs are O(10) N, positions O(1) m.
    scale = np.maximum(1.0, np.abs(x))
    J_fd = central_jacobian(lambda xx: nlp.evaluate(xx * scale, False)["c"], x / scale, eps=1e-6) / scale
    assert rel_error(J, J_fd) < 1e-6
    col_err = np.linalg.norm(J - J_fd, axis=0) / np.maximum(np.linalg.norm(J_fd, axis=0), 1e-300)
    assert np.max(col_err[np.linalg.norm(J_fd, axis=0) > 1e-8]) < 1e-5
    g_fd = central_jacobian(lambda xx: np.array([nlp.objective(xx)[0]]), x, eps=1e-6)[0]
    assert rel_error(out["grad"], g_fd) < 1e-6
    # Entries outside the structure are zero in the finite differences too.
    mask = np.ones_like(J, dtype=bool)
    mask[rows, cols] = False
    assert np.max(np.abs(J_fd[mask])) < 1e-7


def test_parallel_evaluation_equals_serial():
    nlp1, x0 = small_nlp(threads=1)
    nlp2, _ = small_nlp(threads=2)
    a, b = nlp1.evaluate(x0, True), nlp2.evaluate(x0, True)
    for key in ("c", "jac", "grad"):
        assert np.array_equal(a[key], b[key]), key
    again = nlp2.evaluate(x0, True)
    assert np.array_equal(again["jac"], b["jac"])


def test_dense_reuses_the_last_evaluation_with_the_same_numbers_as_a_fresh_replay():
    """dense(x) right after evaluate(x) takes the steps that evaluation integrated: bit for bit what a
    fresh integration gives, with and without sensitivities before it; at any other x it integrates."""
    nlp, x0 = small_nlp()
    x1 = x0 + 1e-3 * np.random.default_rng(3).standard_normal(x0.size)
    fresh = {}
    for x, name in ((x0, "x0"), (x1, "x1")):
        other, _ = small_nlp()
        fresh[name] = other.dense(x)
    for with_jacobian in (True, False):
        assert nlp.evaluate(x0, with_jacobian)["ok"]
        reused = nlp.dense(x0)
        elsewhere = nlp.dense(x1)
        for key in ("q", "v", "vdot", "lam"):
            assert np.array_equal(reused[key], fresh["x0"][key]), key
            assert np.array_equal(elsewhere[key], fresh["x1"][key]), key
        assert not np.array_equal(reused["q"], elsewhere["q"])


def test_one_and_two_threads_give_the_same_iterates_and_solution(solution):
    serial = umdms.solve_dms(PROBLEM, N=80, M=5, threads=1, progress=False)
    assert serial.iterations == solution.iterations
    hist_s = np.array([[h["objective"], h["inf_pr"], h["inf_du"]] for h in serial.history])
    hist_p = np.array([[h["objective"], h["inf_pr"], h["inf_du"]] for h in solution.history])
    assert np.max(np.abs(hist_s - hist_p)) <= 1e-12 * max(1.0, np.max(np.abs(hist_p)))
    for name in ("q_nodes", "v_nodes", "u_nodes", "q", "u"):
        assert np.max(np.abs(getattr(serial, name) - getattr(solution, name))) <= 1e-12, name


def test_replayed_inputs_are_feedforward_inputs(solution):
    """simulate() from the first node with the node inputs (piecewise linear) tracks y_d."""
    sol = solution
    res = umdms.simulate(sol.model, sol.q_nodes[0], sol.v_nodes[0], sol.t[0], sol.t[-1], sol.settings["h"],
                         (sol.t_nodes, sol.u_nodes), rho_inf=0.8, consistency_tol=1e-6)
    y = _core.outputs(sol.model.core, res.q)
    assert np.max(np.abs(y - PROBLEM.trajectory(res.t))) <= 1e-4
    assert np.max(np.abs(res.q - sol.q)) < 1e-4


def test_more_shooting_intervals_shrink_the_dense_output_error(solution):
    coarse = umdms.solve_dms(PROBLEM, N=40, M=5, threads=2, progress=False)
    assert coarse.success
    assert solution.output_error()["dense_max"] < 0.5 * coarse.output_error()["dense_max"]


def replayed_output_error(sol, h=1e-4):
    """max |y − y_d| when simulate() at the step h drives the model with the node inputs from the first node."""
    res = umdms.simulate(sol.model, sol.q_nodes[0], sol.v_nodes[0], sol.t[0], sol.t[-1], h,
                         (sol.t_nodes, sol.u_nodes), rho_inf=0.8, tol=1e-12, consistency_tol=1e-6)
    return float(np.max(np.abs(_core.outputs(sol.model.core, res.q) - PROBLEM.trajectory(res.t))))


def test_dense_error_is_second_order_in_h_at_a_fixed_number_of_steps_per_interval(solution):
    """At fixed M, halving h doubles N and so the number of interval starts. With a0 = v̇0 at every start
    (the scheme's a approximates v̇(t0 + (α_m − α_f) h)), each start adds an O(h²) error and the N of them
    a first-order term: from N = 80 to 320 the output error of the replayed inputs falls 8.4× (order 1.5).
    With the second-order start (shift_start) it falls like h²: 5.29e-5 → 3.30e-6 m, 16.0× (measured)."""
    fine = umdms.solve_dms(PROBLEM, N=320, M=5, threads=2, progress=False)
    assert fine.success, fine.message
    for sol in (solution, fine):  # converged far below the errors compared
        assert sol.output_error()["nodes_max"] < 1e-9
    ratio = replayed_output_error(solution) / replayed_output_error(fine)
    assert ratio > 2 ** (2 * 1.9), ratio  # order above 1.9


def test_warm_start_and_zero_velocity_guess_converge_to_the_same_solution(solution):
    warm = umdms.solve_dms(PROBLEM, N=80, M=5, threads=2, warm_start=solution, progress=False)
    assert warm.success and warm.iterations <= 1
    zero_v = umdms.solve_dms(PROBLEM, N=80, M=5, threads=2, initial_guess="rigid-zero-velocity", progress=False)
    assert zero_v.success
    assert np.max(np.abs(zero_v.u_nodes - solution.u_nodes)) < 1e-3 * np.max(np.abs(solution.u_nodes))


def test_save_load_round_trip(solution, tmp_path):
    path = solution.save(tmp_path / "sol.npz")
    back = umdms.load(path)
    for name in ("t_nodes", "q_nodes", "v_nodes", "u_nodes", "t", "q", "v", "u", "lam", "y", "y_desired",
                 "internal_iterates"):
        assert np.array_equal(getattr(back, name), getattr(solution, name)), name
    for name in ("success", "status", "message", "iterations", "objective", "history", "timings", "settings",
                 "internal_name", "method"):
        assert getattr(back, name) == getattr(solution, name), name
    assert back.model.coordinate_names == solution.model.coordinate_names
    assert back == solution and not back != solution  # == compares every field, arrays included
    back.u_nodes[3, 1] += 1e-12
    assert back != solution
    assert len(repr(solution)) < 200 and "N = 80" in repr(solution)  # a summary, not 70 000 characters
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(ValueError, match="not a umdms solution"):
        umdms.load(tmp_path / "other.npz")


def test_damaged_files_and_unwritable_paths_are_named(solution, tmp_path):
    good = solution.save(tmp_path / "good.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(good[: len(good) // 2])  # a truncated copy
    with pytest.raises(ValueError, match=r"cut\.npz: not a umdms solution file, or a damaged one"):
        umdms.load(tmp_path / "cut.npz")
    with np.load(tmp_path / "good.npz") as z:  # the same file without its dense q
        np.savez(tmp_path / "no_q.npz", **{k: z[k] for k in z.files if k != "q"})
    with pytest.raises(ValueError, match=r"no_q\.npz: .*missing q"):
        umdms.load(tmp_path / "no_q.npz")
    with pytest.raises(ValueError, match=r"the folder .*nope does not exist"):
        solution.save(tmp_path / "nope" / "sol.npz")
    with pytest.raises(ValueError, match="it is a folder"):
        solution.save(tmp_path)
    with pytest.raises(OSError, match="cannot write /proc/sol.npz"):
        solution.save("/proc/sol.npz")  # the system refuses: the error names the path given, not a temp file
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cut.npz", "good.npz", "no_q.npz"]


def test_a_solution_can_be_copied_and_pickled(solution):
    import copy
    import pickle
    deep = copy.deepcopy(solution)
    assert deep == solution and deep.q is not solution.q
    back = pickle.loads(pickle.dumps(solution))
    assert back == solution and back.model.spec() == solution.model.spec()


def test_a_history_with_nan_loads_back_equal(solution, tmp_path):
    """A failed iterate's dual infeasibility is NaN; NaN equals NaN in == (also inside the history)."""
    sol = dataclasses.replace(solution, history=[{**h} for h in solution.history])
    sol.history[0]["inf_du"] = float("nan")
    assert umdms.load(sol.save(tmp_path / "nan.npz")) == sol


def _rewrite(path, out, **replace):
    """A copy of the saved solution at ``path`` with some archive members replaced."""
    with np.load(path) as z:
        members = {k: z[k] for k in z.files}
    meta = json.loads(str(members["metadata"]))
    meta.update(replace.pop("meta", {}))
    members.update(metadata=np.array(json.dumps(meta)), **replace)
    np.savez(out, **members)
    return out


@pytest.mark.parametrize("replace, match", [
    ({"q_nodes": np.zeros(3)}, r"q_nodes has shape \(3,\), expected \(81, 16\)"),
    ({"y": np.zeros((7, 3))}, r"y has shape \(7, 3\), expected \(401, 3\)"),
    ({"t": np.array(["a"] * 401)}, "t holds <U1, not floating-point numbers"),
    ({"internal_iterates": np.zeros((2, 5))}, r"internal_iterates has shape \(2, 5\), expected \(iterates, 81\)"),
    ({"meta": {"success": "yes"}}, "success is not a bool"),
    ({"meta": {"status": "x"}}, "status is not an integer"),
    ({"meta": {"iterations": -5}}, "iterations is negative"),
    ({"meta": {"settings": [1]}}, "settings is not a dict"),
    ({"meta": {"history": [1, 2]}}, "history is not a list of dicts"),
])
def test_load_refuses_contents_that_do_not_fit_together(solution, tmp_path, replace, match):
    good = solution.save(tmp_path / "good.npz")
    bad = _rewrite(good, tmp_path / "bad.npz", **replace)
    with pytest.raises(ValueError, match=r"bad\.npz: not a umdms solution file.*" + match):
        umdms.load(bad)


def test_load_allocates_no_more_than_the_file_holds(solution, tmp_path):
    """A compressed member could expand a small file into gigabytes: save stores arrays uncompressed,
    and load refuses compressed ones before reading them; deep JSON nesting is a ValueError too."""
    good = solution.save(tmp_path / "good.npz")
    with np.load(good) as z:
        members = {k: z[k] for k in z.files}
    np.savez_compressed(tmp_path / "bomb.npz", **{**members, "internal_iterates": np.zeros((5000, 5000))})
    assert (tmp_path / "bomb.npz").stat().st_size < 10**6
    with pytest.raises(ValueError, match="is compressed"):
        umdms.load(tmp_path / "bomb.npz")
    np.savez(tmp_path / "deep.npz", **{**members, "metadata": np.array("[" * 100000 + "]" * 100000)})
    with pytest.raises(ValueError, match=r"deep\.npz: not a umdms solution file"):
        umdms.load(tmp_path / "deep.npz")


def test_load_refuses_a_header_that_claims_more_than_its_data(solution, tmp_path):
    """numpy allocates the shape a member's header gives before it reads the data: a header of
    10⁹ rows over 64 bytes must be refused, not allocated (82 GB)."""
    import io
    import zipfile
    good = solution.save(tmp_path / "good.npz")
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(tmp_path / "lie.npz", "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "internal_iterates.npy":
                header = {"descr": "<f8", "fortran_order": False, "shape": (10**9, 81)}
                buf = io.BytesIO()
                np.lib.format.write_array_header_1_0(buf, header)
                data = buf.getvalue() + bytes(64)
            dst.writestr(info.filename, data)
    with pytest.raises(ValueError, match=r"lie\.npz: .*internal_iterates: its header says \(1000000000, 81\)"):
        umdms.load(tmp_path / "lie.npz")


def test_load_refuses_what_is_not_a_regular_file(tmp_path):
    """A FIFO would block open() forever; a folder is named as such."""
    import os
    os.mkfifo(tmp_path / "fifo")
    with pytest.raises(ValueError, match="fifo: not a regular file"):
        umdms.load(tmp_path / "fifo")
    with pytest.raises(ValueError, match="not a regular file"):
        umdms.load(tmp_path)
    with pytest.raises(FileNotFoundError):
        umdms.load(tmp_path / "missing.npz")


def test_progress_prints_one_line_per_iteration(capsys):
    sol = umdms.solve_dms(PROBLEM, N=20, M=5, threads=1, progress=True)
    out = capsys.readouterr().out
    lines = [l for l in out.splitlines() if l[:4].strip().isdigit()]
    assert len(lines) == len(sol.history)
    quiet = umdms.solve_dms(PROBLEM, N=20, M=5, threads=1, progress=False)
    assert capsys.readouterr().out == "" and quiet.iterations == sol.iterations


def test_a_failing_solve_reports_honestly():
    sol = umdms.solve_dms(PROBLEM, N=40, M=5, threads=1, max_iter=1, progress=False)
    assert not sol.success
    assert sol.status == -1 and "Maximum number of iterations" in sol.message
    # max_iter bounds all attempts together: no fallback solve from the start once it is spent
    assert sol.iterations == 1 and "solved again" not in sol.message
    assert [(h["attempt"], h["solver"]) for h in sol.history] == [(0, "sqp"), (0, "sqp")]
    failed = umdms.solve_dms(PROBLEM, N=20, M=3, threads=1, newton_max_iter=1, progress=False)
    assert not failed.success and "Newton did not converge" in failed.message
    assert np.isnan(failed.objective)  # never evaluated successfully: no objective to report


@pytest.mark.parametrize("N, filter_tol, J_tol", [(40, 1e-6, 1e-7), pytest.param(320, 1e-8, 2e-7, marks=pytest.mark.slow)])
def test_full_steps_and_the_filter_line_search_reach_the_same_solution(N, filter_tol, J_tol):
    """line_search="auto" takes full steps; Ipopt's filter takes its own path (more iterations) to the same
    optimum: J to J_tol, β to 1e-3 of its peak (the optimum is flat along the slow decay of β into the
    pre-actuation phase), both within the dense output bound. At N = 320 the filter path, stopped at the
    default tolerance, is still 5.8e-7 above the full steps' J in that flat direction (β(t0) 5.7e-4 rad
    against 9.5e-5), so it runs to 1e-8 there, where it stops "acceptable" 1.25e-7 above (β within
    2.6e-4 of its peak); at tol = 1e-9 its inputs oscillate from node to node: outputs at the nodes and
    ∫β² over the nodes do not see that direction."""
    auto = umdms.solve_dms(PROBLEM, N=N, M=5, threads=2, progress=False)
    filt = umdms.solve_dms(PROBLEM, N=N, M=5, threads=2, progress=False, line_search="filter", tol=filter_tol)
    assert auto.success and filt.success and "full steps failed" not in auto.message
    assert auto.iterations <= filt.iterations
    assert np.max(np.abs(auto.internal - filt.internal)) < 1e-3 * np.max(np.abs(filt.internal))
    assert abs(auto.objective - filt.objective) < J_tol * filt.objective
    assert max(auto.output_error()["dense_max"], filt.output_error()["dense_max"]) < 1e-4


@pytest.mark.parametrize("kwargs, error, match", [
    ({"N": 0}, ValueError, "N must be >= 1"),
    ({"M": 0}, ValueError, "M must be >= 1"),
    ({"N": 2.5}, TypeError, "N must be an integer"),
    ({"rho_inf": 1.5}, ValueError, r"rho_inf must lie in \[0, 1\]"),
    ({"threads": 0}, ValueError, "threads must be >= 1"),
    ({"tol": -1.0}, ValueError, "tol must be > 0"),
    ({"initial_guess": "random"}, ValueError, "initial_guess must be"),
    ({"ipopt_options": {"linear_solver": "ma97"}}, ValueError, "linear_solver='ma97' is not available"),
    ({"ipopt_options": {"hessian_approximation": "exact"}}, ValueError, "not available"),
    ({"warm_start": "previous"}, TypeError, "warm_start must be a umdms Solution"),
    ({"line_search": "armijo"}, ValueError, "line_search must be one of"),
    ({"N": 2**31}, ValueError, "N must be <= 2147483647"),  # the core's indices are C++ ints
    ({"N": 1000, "M": 10**6}, ValueError, r"needs about .* GB of memory, more than this machine's"),
    ({"M": 2**31}, ValueError, "M must be <= 2147483647"),
    ({"threads": 10**5}, ValueError, r"threads must be <= \d+ \(8 per core"),  # 100 000 crashed OpenMP
    ({"ipopt_options": 5}, TypeError, "ipopt_options must be a mapping"),
    ({"ipopt_options": {"tol": float("nan")}}, ValueError, r"ipopt_options\['tol'\] must be a finite number, got nan"),
    ({"ipopt_options": {"limited_memory_max_history": -3}}, ValueError,
     r"ipopt_options\['limited_memory_max_history'\] = -3: Ipopt's range .* is 0 <= limited_memory_max_history"),
    ({"ipopt_options": {"acceptable_tol": 0.0}}, ValueError,
     r"ipopt_options\['acceptable_tol'\] = 0.0: Ipopt's range for acceptable_tol is 0 < acceptable_tol"),
    ({"ipopt_options": {"max_iter": "ten"}}, TypeError, r"ipopt_options\['max_iter'\] must be an integer"),
    ({"nlp_solver": "sqp", "ipopt_options": {"bogus_option": 1}}, ValueError,
     "Ipopt rejects bogus_option=1"),  # checked although the SQP does not use it
    ({"ipopt_options": {"print_frequency_iter": 0}}, ValueError,
     r"ipopt_options\['print_frequency_iter'\] = 0: Ipopt's range .* is 1 <= print_frequency_iter"),
    ({"N": 1000, "M": 2**22}, ValueError, r"\d+ steps must stay below 2\^31"),
    ({"N": 2 * 10**6}, ValueError, r"\d+ Jacobian entries .* must stay below 2\^31"),
    ({"line_search": []}, ValueError, "line_search must be one of"),
    ({"nlp_solver": ["sqp"]}, ValueError, "nlp_solver must be one of"),
    ({"newton_max_iter": 10**5}, ValueError, r"newton_max_iter must be <= 1000 \(Newton converges"),
])
def test_bad_arguments_raise_before_any_work(kwargs, error, match):
    with pytest.raises(error, match=match):
        umdms.solve_dms(PROBLEM, progress=False, **kwargs)


@pytest.mark.parametrize("layout", ["v2", "v2 hybrid", "v1", "v1 co-mounted", "v1 without mountinfo"])
def test_the_memory_check_sees_a_cgroup_limit(tmp_path, monkeypatch, layout):
    """In a container or CI job the cgroup's limit, not the host's memory, is what a solve may use:
    past it the process is killed. A fake cgroup tree of 1 GB (its parent unlimited) must refuse a
    solve that needs 1.5 GB, and an unlimited one must not count. The hierarchy is found where
    /proc/self/mountinfo says it is mounted (v2 under unified/ on hybrid systems, a v1 memory
    controller sharing its mount with cpu), and at the usual places where there is no mountinfo."""
    from umdms import _checks
    from umdms.nlp import shooting_memory
    mount = {"v2": "", "v2 hybrid": "unified", "v1": "memory", "v1 co-mounted": "cpu,memory",
             "v1 without mountinfo": "memory"}[layout]
    base = tmp_path / mount if mount else tmp_path
    if layout.startswith("v2"):
        (base / "ci" / "job").mkdir(parents=True)
        (base / "ci" / "job" / "memory.max").write_text("1000000000\n")
        (base / "ci" / "memory.max").write_text("max\n")
        (tmp_path / "self").write_text("0::/ci/job\n")
        line = f"42 32 0:39 / {base} rw,relatime - cgroup2 cgroup2 rw\n"
    else:
        (base / "docker" / "abc").mkdir(parents=True)
        (base / "docker" / "abc" / "memory.limit_in_bytes").write_text("1000000000\n")
        (base / "memory.limit_in_bytes").write_text("9223372036854771712\n")  # unlimited
        (tmp_path / "self").write_text(f"5:cpuacct:/docker/abc\n4:{mount}:/docker/abc\n")
        line = f"36 32 0:33 / {base} rw,relatime - cgroup cgroup rw,{mount}\n"
    if layout != "v1 without mountinfo":
        (tmp_path / "mountinfo").write_text("32 23 0:29 / /somewhere rw - tmpfs tmpfs rw\n"
                                            "35 32 0:32 / /elsewhere rw - cgroup cgroup rw,cpuset\n" + line)
    monkeypatch.setattr(_checks, "CGROUP_ROOT", str(tmp_path))
    monkeypatch.setattr(_checks, "SELF_CGROUP", str(tmp_path / "self"))
    monkeypatch.setattr(_checks, "MOUNTINFO", str(tmp_path / "mountinfo"))
    assert _checks.memory_limit() == min(10**9, _checks.physical_memory())
    assert 10**9 < shooting_memory(PROBLEM.model, 5000, 5) < _checks.physical_memory()
    with pytest.raises(ValueError, match=r"needs about 1\.\d+ GB of memory, more than this machine's 1 GB"):
        umdms.solve_dms(PROBLEM, N=5000, M=5, progress=False)
    (tmp_path / "self").write_text("0::/\n")  # no limit: the physical memory again
    assert _checks.memory_limit() == _checks.physical_memory()


def test_a_mount_point_with_a_space_is_decoded(tmp_path, monkeypatch):
    """mountinfo writes a space in a path as \\040."""
    from umdms import _checks
    (tmp_path / "mountinfo").write_text("42 32 0:39 / /my\\040cgroups rw - cgroup2 cgroup2 rw\n")
    monkeypatch.setattr(_checks, "MOUNTINFO", str(tmp_path / "mountinfo"))
    assert _checks._cgroup_mounts()[0] == "/my cgroups"


@pytest.mark.parametrize("change, match", [
    (lambda s: {"t_nodes": s.t_nodes[::-1].copy()}, "warm_start: its node times do not increase"),
    (lambda s: {"q_nodes": np.full_like(s.q_nodes, np.nan)}, "warm_start: its node times or values contain NaN"),
    (lambda s: {"t_nodes": 10 * s.t_nodes}, r"warm_start: its nodes cover \[0, 20\], the problem \[0, 2\]"),
    (lambda s: {"u_nodes": s.u_nodes[:-1]}, "warm_start: its nodes do not fit a model with r = 16"),
    (lambda s: {"v_nodes": s.v_nodes[:, :3]}, "warm_start: its nodes do not fit"),
])
def test_a_warm_start_that_does_not_fit_the_problem_is_refused(solution, change, match):
    with pytest.raises(ValueError, match=match):
        umdms.solve_dms(PROBLEM, N=20, progress=False, warm_start=dataclasses.replace(solution, **change(solution)))


def test_progress_must_be_a_bool():
    with pytest.raises(TypeError, match="progress must be True or False, got str"):  # "no" would read as true
        umdms.solve_dms(PROBLEM, N=10, progress="no")


def test_warm_start_is_checked_before_the_initial_guess():
    """Before any work: the wrong type is named even where the rigid-motion guess would fail."""
    with pytest.raises(TypeError, match="warm_start must be a umdms Solution, got int"):
        umdms.solve_dms(unreachable_task(PROBLEM), N=10, progress=False, warm_start=3)


def test_an_unevaluable_initial_point_ends_the_solve_without_a_retry():
    """Newton cannot reach 1e-300 (it stalls at ~1e-16): x0 itself cannot be evaluated, which every
    attempt would retrace, so no second attempt is made and the message says why."""
    sol = umdms.solve_dms(PROBLEM, N=10, M=2, threads=1, newton_tol=1e-300, progress=False)
    assert not sol.success and sol.iterations == 0
    assert "failed at the initial point" in sol.message and "Newton did not converge" in sol.message
    assert "solved again" not in sol.message
    assert sol.summary()["objective"] is None  # JSON has no NaN
    json.dumps(sol.summary(), allow_nan=False)


def test_options_ipopt_refuses_at_its_start(tmp_path, monkeypatch):
    """An output_file Ipopt could not open is refused before any work; options Ipopt refuses only
    when it starts (here an ipopt.opt in the working directory, which Ipopt reads) end the solve
    with that said, without a retry that would be refused alike."""
    with pytest.raises(ValueError, match=r"ipopt_options\['output_file'\]: cannot write .*does not exist"):
        umdms.solve_dms(PROBLEM, N=10, progress=False, ipopt_options={"output_file": str(tmp_path / "no" / "x.txt")})
    (tmp_path / "ipopt.opt").write_text("no_such_option 3\n")
    monkeypatch.chdir(tmp_path)
    sol = umdms.solve_dms(PROBLEM, N=10, progress=False, nlp_solver="ipopt")
    assert not sol.success and sol.status == -12
    assert "Ipopt refused its options when it started" in sol.message and "solved again" not in sol.message


def test_bad_problems_raise():
    model, traj = PROBLEM.model, PROBLEM.trajectory
    with pytest.raises(ValueError, match="t0 must be < tf"):
        umdms.InverseDynamicsProblem(model, traj, 1.0, 1.0, umdms.objective.internal({"theta8": 1.0}))
    with pytest.raises(ValueError, match="unknown coordinate 'beta'"):
        umdms.InverseDynamicsProblem(model, traj, 0.0, 2.0, umdms.objective.internal({"beta": 1.0}))
    with pytest.raises(TypeError, match="objective must be a Term"):
        umdms.InverseDynamicsProblem(model, traj, 0.0, 2.0, [])
    with pytest.raises(ValueError, match="trajectory has 2 outputs"):
        umdms.InverseDynamicsProblem(model, umdms.trajectory.Constant([0.0, 0.0]), 0.0, 2.0,
                                     umdms.objective.internal({"theta8": 1.0}))


def test_an_unreachable_task_fails_cleanly():
    """The end effector is sent 3 m away (the arms reach 2 m): a clear error before any Ipopt work."""
    problem = unreachable_task(PROBLEM)
    with pytest.raises(ValueError, match="no equilibrium configuration"):
        umdms.solve_dms(problem, N=20, progress=False)


def test_integrator_failures_inside_the_solve_are_reported():
    """Newton in the intervals cannot converge (one iteration, impossible tolerance): the solve
    ends with success = False and a message naming the interval and the step."""
    sol = umdms.solve_dms(PROBLEM, N=20, M=5, threads=1, newton_max_iter=1, newton_tol=1e-15, progress=False)
    assert not sol.success
    assert "Newton did not converge" in sol.message and "interval" in sol.message


def test_unknown_ipopt_option_is_rejected_by_name():
    with pytest.raises(ValueError, match="Ipopt rejects no_such_option=3"):
        umdms.solve_dms(PROBLEM, N=10, progress=False, ipopt_options={"no_such_option": 3})


def test_ipopt_driver_surfaces_a_callback_exception():
    """An exception inside a callback must not cross into C: the solve stops and says what happened."""
    from umdms import nlp

    def evaluate(x):
        raise RuntimeError("boom")

    rows, cols = np.array([0]), np.array([0])
    status, x, f, message = nlp.ipopt_solve(1, 1, rows, cols, evaluate, np.zeros(1), {"sb": "yes", "print_level": 0})
    assert status != 0 and "RuntimeError: boom" in message


def test_concurrent_calls_on_one_nlp_are_serialized_and_correct():
    import threading

    nlp, x0 = small_nlp(threads=2)
    xs = [x0 + 1e-4 * k for k in range(6)]
    serial = [nlp.evaluate(x, True)["jac"] for x in xs]
    results = [None] * len(xs)

    def worker(i):
        results[i] = nlp.evaluate(xs[i], True)["jac"]

    threads = [threading.Thread(target=worker, args=(i,)) for i in range(len(xs))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(serial, results):
        assert np.array_equal(a, b)


def test_plots_label_what_the_summary_reports(solution):
    """The output-error panel shows the largest component (as output_error() and the CLI report it) in
    the outputs' unit, the inputs carry theirs, and a lone figure names the solve."""
    from umdms.plots import plot_inputs, plot_output_error, plot_phase

    fig = plot_output_error(solution)
    ax = fig.axes[0]
    curve = ax.get_lines()[0].get_ydata()
    rounding = np.finfo(float).eps * np.abs(solution.y_desired).max()
    assert np.isclose(np.max(curve), solution.output_error()["dense_max"], rtol=1e-12)
    assert np.min(curve) >= rounding * (1 - 1e-12)
    assert ax.get_ylabel().endswith("[m]") and "N = 80" in fig._suptitle.get_text()
    labels = [line.get_label() for line in plot_inputs(solution).axes[0].get_lines()]
    assert labels == ["F [N]", "T1 [N m]", "T2 [N m]"]
    phase = plot_phase(solution).axes[0]
    assert phase.get_xlabel() == f"{solution.internal_name} [rad]"


def test_plot_units_follow_the_model_description():
    from umdms.plots import _units

    b = umdms.ModelBuilder("units")
    b.add_node("A", x=0.0, y=umdms.fixed(0.0), theta=0.0)
    b.add_rigid_body("A", mass=1.0, inertia=0.1)
    b.add_force_input("A", "x", name="F")
    b.add_force_input("A", "theta", name="tau")  # a generalized force on an angle: a torque
    b.add_coordinate_output("A", "x", name="x")
    b.add_coordinate_output("A", "theta", name="angle")
    model = b.build()

    class Fake:  # _units reads only the model
        pass

    fake = Fake()
    fake.model = model
    assert _units(fake) == (["N", "N m"], ["m", "rad"])
