"""The NLP layer (umdms.nlp): Ipopt through cyipopt, the checks of ipopt_options, the shared Solution."""
from __future__ import annotations

import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import umdms
from helpers import unreachable_task
from umdms import _ipopt_options, nlp
from umdms.examples import cart_three_arms_problem

PROBLEM = cart_three_arms_problem()

# The README's pendulum on a cart ("Building a model"), moving its tip 0.5 m in one second.
PENDULUM = """
import numpy as np
import umdms
from umdms import fixed, objective, trajectory

b = umdms.ModelBuilder("pendulum_on_cart")
b.add_node("cart", x=0.0, y=fixed(0.0), theta=fixed(0.0))
b.add_node("arm", x=0.0, y=0.0, theta=-np.pi / 2)
b.add_node("tip", x=0.0, y=-1.0)
b.add_point_mass("cart", mass=2.0)
b.add_rigid_body("arm", mass=1.0, com=(0.5, 0.0), inertia=1 / 12)
b.add_hinge("cart", "arm")
b.add_rigid_offset("tip", on="arm", offset=(1.0, 0.0))
b.set_gravity((0.0, -9.81))
b.add_force_input("cart", "x", name="F")
b.add_coordinate_output("tip", "x", name="tip_x")
model = b.build()
move = trajectory.PathTrajectory(trajectory.Line([0.0], [0.5]), trajectory.RestToRest(1.0, 2.0))
problem = umdms.InverseDynamicsProblem(model, move, t0=0.0, tf=3.0, internal_name="phi",
                                       objective=objective.internal_deviation({"arm.theta": 1.0}))
"""


def _no_core_dump() -> None:
    import resource

    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                          preexec_fn=_no_core_dump)


def _registry_documentation() -> str:
    """The installed Ipopt's own option documentation (the text of its OPTIONS page)."""
    proc = _run(textwrap.dedent("""
        import numpy as np, cyipopt
        class P:
            def objective(self, x): return float(x @ x)
            def gradient(self, x): return 2 * x
        p = cyipopt.Problem(1, 0, P())
        for k, v in {"print_options_documentation": "yes", "print_options_mode": "doxygen",
                     "print_advanced_options": "yes", "max_iter": 0, "print_level": 5}.items():
            p.add_option(k, v)
        p.solve(np.ones(1))
    """))
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_the_option_table_is_the_installed_ipopts_registry():
    """Every option of the build with its kind and documented range (numbers) or values (strings), and
    no other: the table the checks use is the build's own."""
    numeric, strings = {}, {}
    for block in re.split(r"\\anchor OPT_", _registry_documentation())[1:]:
        name = block.split("\n", 1)[0].strip()
        ranged = re.search(r"The valid range for this (real|integer) option is (.*?) and its default", block, re.S)
        if ranged:
            text = ranged.group(2).replace("&le;", "<=")
            numeric[name] = (ranged.group(1), "x" if text == "unrestricted" else text.replace(name, "x"))
            continue
        values = re.search(r"Possible values:(.*?)</blockquote>", block, re.S).group(1)
        strings[name] = tuple(re.findall(r"^ - ([^:\n]+)", values, re.M) if values.startswith("\n")
                              else [v.strip() for v in values.split(",")])
    assert len(numeric) > 150 and len(strings) > 80
    assert numeric == _ipopt_options.NUMERIC
    assert strings == _ipopt_options.STRING


def test_an_empty_limited_memory_history_is_refused_instead_of_crashing():
    """limited_memory_max_history = 0 lies in Ipopt's documented range (0 <= x) but crashes the
    interpreter in the limited-memory update once the restoration phase starts; it is refused before
    any work, for either solver."""
    proc = _run(PENDULUM + textwrap.dedent("""
        for solver in ("ipopt", "auto"):
            try:
                umdms.solve_dms(problem, N=5, M=1, nlp_solver=solver, progress=False,
                                ipopt_options={"limited_memory_max_history": 0})
            except ValueError as exc:
                print("refused:", exc)
    """))
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert proc.stdout.count("refused: ipopt_options['limited_memory_max_history'] = 0: an empty history "
                             "crashes") == 2, proc.stdout


def test_ipopt_itself_still_crashes_with_an_empty_history():
    """The reason for the refusal above: the same solve with the check bypassed kills the process. Should
    a new Ipopt build survive it, this fails and the refusal in umdms._ipopt_options.CRASHING can go.
    The crash is in the restoration phase: start_with_resto enters it at once, so that whether this
    solve's own iterates would lead there (they did before the implicit second-order start, and no
    longer do) does not decide the test."""
    proc = _run(PENDULUM + textwrap.dedent("""
        from umdms import _ipopt_options
        _ipopt_options.CRASHING.clear()
        sol = umdms.solve_dms(problem, N=5, M=1, nlp_solver="ipopt", progress=False,
                              ipopt_options={"limited_memory_max_history": 0, "start_with_resto": "yes"})
        print("survived", sol.status, sol.message)
    """))
    assert proc.returncode < 0, (proc.returncode, proc.stdout[-2000:])


@pytest.mark.parametrize("key, value", [("linear_system_scaling", "mc19"),
                                        ("nlp_scaling_method", "equilibration-based"),
                                        ("theta_max_fact", 1e-300)])
def test_options_ipopt_refuses_only_at_its_start_are_refused_before_any_work(key, value, capfd):
    """Ipopt takes these one by one and refuses them when it starts (a library this build lacks, a
    start-up check): a ValueError naming the option, before any work (the unreachable task would
    fail in its initial guess otherwise), and the probe that finds it prints nothing."""
    with pytest.raises(ValueError, match=rf"ipopt_options: Ipopt refuses {key}={value!r} when it starts \(status -12"):
        umdms.solve_dms(unreachable_task(PROBLEM), N=10, progress=False, ipopt_options={key: value, "tol": 1e-7})
    assert capfd.readouterr() == ("", "")


def test_the_probe_is_quiet_whatever_the_options_ask_and_cached(capfd, monkeypatch):
    options = {"print_level": 12, "print_user_options": "yes", "print_options_documentation": "yes",
               "print_timing_statistics": "yes", "mu_init": 0.05}
    calls = []
    probe = nlp._probe_status
    monkeypatch.setattr(nlp, "_probe_status", lambda o: calls.append(dict(o)) or probe(o))
    assert nlp.check_options(options) == options
    assert nlp.check_options(options) == options
    assert capfd.readouterr() == ("", "")
    assert len(calls) == 2 and len(nlp._PROBED) >= 1
    key = tuple(sorted((k, repr(v)) for k, v in options.items()))
    assert key in nlp._PROBED and nlp._PROBED[key] is None


@pytest.mark.parametrize("options, error, match", [
    ({"tol": 10**400}, ValueError, r"ipopt_options\['tol'\] = 1\.000e\+400: beyond the range of a float"),
    ({"max_iter": 10**400}, ValueError, r"ipopt_options\['max_iter'\] = 1\.000e\+400: .* C ints"),
    ({"tol": 10**5000}, ValueError, r"ipopt_options\['tol'\] = 1\.000e\+5000: beyond the range of a float"),
    ({"max_iter": -10**5000}, ValueError, r"ipopt_options\['max_iter'\] = -1\.000e\+5000: .* C ints"),
    ({"mu_init": float("inf")}, ValueError, r"ipopt_options\['mu_init'\] must be a finite number, got inf"),
    ({"obj_scaling_factor": -float("inf")}, ValueError, r"ipopt_options\['obj_scaling_factor'\] must be a finite"),
    ({"acceptable_iter": -2**31 - 1}, ValueError, r"ipopt_options\['acceptable_iter'\] = -2147483649: .* C ints"),
    ({"bound_frac": 0.6}, ValueError, r"ipopt_options\['bound_frac'\] = 0.6: Ipopt's range for bound_frac is "
                                      r"0 < bound_frac <= 0.5"),
    ({"mu_linear_decrease_factor": 1}, ValueError, r"range for mu_linear_decrease_factor is 0 < .* < 1"),
    ({"mu_init": "0.1"}, TypeError, r"ipopt_options\['mu_init'\] must be a real number, got str"),
    ({"max_iter": 3.0}, TypeError, r"ipopt_options\['max_iter'\] must be an integer \(Ipopt's max_iter is an Integer"),
    ({"mu_strategy": "fast"}, ValueError, r"ipopt_options\['mu_strategy'\] = 'fast': Ipopt knows monotone, adaptive"),
    ({"mu_strategy": 1}, TypeError, r"ipopt_options\['mu_strategy'\] must be a str"),
    ({"limited_memory_max_histroy": 4}, ValueError, r"Ipopt rejects limited_memory_max_histroy=4: no such option "
                                                    r"in this Ipopt \(did you mean limited_memory_max_history"),
    ({"tol": True}, TypeError, r"ipopt_options\['tol'\] must be a real number, got bool"),
])
def test_bad_ipopt_options_name_the_option(options, error, match, capfd):
    """Before any work and without Ipopt's own text on stdout: numbers beyond the float range (they
    raised a bare OverflowError), ranges as Ipopt documents them, types, values of string options,
    unknown names."""
    with pytest.raises(error, match=match):
        umdms.solve_dms(unreachable_task(PROBLEM), N=10, progress=False, ipopt_options=options)
    assert capfd.readouterr() == ("", "")


def test_whole_numbers_become_floats_for_real_options_and_stay_ints_for_integer_ones():
    opts = nlp.check_options({"tol": 1, "max_wall_time": np.int64(60), "max_iter": np.int32(7),
                              "mu_init": np.float32(0.25), "nlp_lower_bound_inf": -1e30})
    assert opts == {"tol": 1.0, "max_wall_time": 60.0, "max_iter": 7, "mu_init": 0.25, "nlp_lower_bound_inf": -1e30}
    assert [type(v) for v in opts.values()] == [float, float, int, float, float]  # cyipopt takes exact types


def _quadratic(calls):
    """min ‖x − t‖² s.t. Σx = 1 (n = 3): x = t + (1 − Σt)/3, its evaluations counted in ``calls``."""
    t = np.array([0.3, -0.2, 0.5])

    def evaluate(x):
        calls.append(np.array(x, copy=True))
        return {"ok": True, "f": float((x - t) @ (x - t)), "grad": 2 * (x - t), "c": np.array([x.sum() - 1.0]),
                "jac": np.ones(3)}

    return evaluate, t + (1 - t.sum()) / 3


def test_ipopt_solve_reaches_the_closed_form_and_reports_every_iterate():
    calls, seen = [], []
    evaluate, exact = _quadratic(calls)
    status, x, f, message = nlp.ipopt_solve(3, 1, np.zeros(3, np.int32), np.arange(3), evaluate, np.zeros(3),
                                            {**nlp._QUIET, "tol": 1e-10},
                                            lambda it, f, pr, du, x: seen.append((it, x.copy())) or True)
    assert status == 0 and message == "Optimal solution found."
    assert np.max(np.abs(x - exact)) < 1e-8 and abs(f - evaluate(exact)["f"]) < 1e-12
    assert [it for it, _ in seen] == list(range(len(seen))) and np.max(np.abs(seen[-1][1] - x)) < 1e-14
    assert np.array_equal(seen[0][1], np.zeros(3))  # the iterate Ipopt holds, from get_current_iterate


def test_ipopt_solve_stops_on_request_and_cuts_steps_at_failed_evaluations():
    calls = []
    evaluate, exact = _quadratic(calls)
    status, *_ = nlp.ipopt_solve(3, 1, np.zeros(3, np.int32), np.arange(3), evaluate, np.zeros(3), nlp._QUIET,
                                 lambda it, *a: it < 1)
    assert status == 5
    failed = []

    def far_fails(x):  # the first step overshoots into points that cannot be evaluated: Ipopt cuts it
        if np.max(np.abs(x)) > 0.8:
            failed.append(1)
            return {**evaluate(x), "ok": False, "message": "too far"}
        return evaluate(x)

    status, x, *_ = nlp.ipopt_solve(3, 1, np.zeros(3, np.int32), np.arange(3), far_fails, np.zeros(3),
                                    {**nlp._QUIET, "tol": 1e-9})
    assert status == 0 and np.max(np.abs(x - exact)) < 1e-9 and len(failed) == 1
    status, x, f, message = nlp.ipopt_solve(3, 1, np.zeros(3, np.int32), np.arange(3), far_fails, np.full(3, 2.0),
                                            nlp._QUIET)
    assert status == -13 and np.array_equal(x, np.full(3, 2.0))  # x0 itself fails: Ipopt's status for it


def test_a_raising_callback_ends_the_solve_and_is_named_or_raised_again():
    """An exception never crosses into C: a bug is named in the message; Ctrl-C is raised again once
    Ipopt has returned, after at most one more iteration."""
    calls = []
    evaluate, _ = _quadratic(calls)

    def boom(x):
        if len(calls) > 2:
            raise RuntimeError("boom")
        return evaluate(x)

    status, x, f, message = nlp.ipopt_solve(3, 1, np.zeros(3, np.int32), np.arange(3), boom, np.zeros(3), nlp._QUIET)
    assert status == -101 and message == "Non-Ipopt exception thrown. (callback raised RuntimeError: boom)"
    assert len(calls) == 3  # nothing evaluated after it

    def interrupted(it, *args):
        if it == 1:
            raise KeyboardInterrupt
        return True

    calls.clear()
    with pytest.raises(KeyboardInterrupt):
        nlp.ipopt_solve(3, 1, np.zeros(3, np.int32), np.arange(3), evaluate, np.zeros(3), nlp._QUIET, interrupted)


class _CountingNLP:
    """A one-block quadratic NLP with the C++ NLP's interface, counting its calls and the BLAS threads
    that its evaluations see."""

    n_variables, n_constraints = 3, 1

    def __init__(self):
        self.structure_calls, self.evaluations, self.blas_threads = 0, [], set()
        self._evaluate, self.exact = _quadratic(self.evaluations)

    def jacobian_structure(self):
        self.structure_calls += 1
        return np.zeros(3, np.int32), np.arange(3, dtype=np.int32)

    def evaluate(self, x, with_jacobian):
        from threadpoolctl import threadpool_info

        self.blas_threads |= {lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"}
        return {**self._evaluate(x), "message": ""}


@pytest.mark.parametrize("solver", ["ipopt", "sqp"])
def test_run_nlp_evaluates_each_x_once_hands_the_structure_once_and_keeps_blas_on_one_thread(solver):
    problem = _CountingNLP()
    run = nlp.run_nlp(problem, np.zeros(3), 1, 3, np.array([1.0]), 1, 1e-9, 50, {}, False, "", "auto",
                      "test", solver)
    assert run.status == 0 and np.max(np.abs(run.x - problem.exact)) < 1e-7
    xs = problem.evaluations
    assert len(xs) == run.evaluations and all(not np.array_equal(a, b) for a, b in zip(xs, xs[1:]))
    assert problem.structure_calls == 1
    assert problem.blas_threads == {1}
    assert run.driver.iterates and np.allclose(run.driver.iterates[-1], [run.x[0]])


def test_dms_and_dt_share_one_solution_assembly():
    dms = umdms.solve_dms(PROBLEM, N=20, M=5, threads=1, progress=False)
    dt = umdms.solve_dt(PROBLEM, N=30, threads=1, progress=False)
    for sol, method in ((dms, "dms"), (dt, "dt")):
        assert sol.success and sol.method == method
        assert set(sol.timings) == {"total", "evaluation", "initial_guess", "dense", "solver", "evaluations"}
        assert {"nlp_solver", "solver_options", "core_build", "threads", "initial_objective"} <= set(sol.settings)
        assert sol.internal_iterates.shape[1] == len(sol.t_nodes) and sol.iterations == sol.history[-1]["iteration"]
        assert abs(sum(sol.timings[k] for k in ("evaluation", "initial_guess", "dense", "solver"))
                   - sol.timings["total"]) < 1e-9


def test_an_empty_output_file_is_ipopts_default_no_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert nlp.check_options({"output_file": ""}) == {"output_file": ""}
    assert list(tmp_path.iterdir()) == []
