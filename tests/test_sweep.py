"""umdms.sweep on Dask: results bit-identical to serial solves, faults, resume, a multi-process cluster."""
from __future__ import annotations

import csv
import functools
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import umdms
from umdms.examples.studies import benchmark_problem
from umdms._sweep import _check_cases, _Progress, case_key, grid, read_summary, solve_case, sweep

distributed = pytest.importorskip("distributed")
import cloudpickle  # noqa: E402  - distributed's dependency

# The fault-injecting problem makers below are pickled by value: workers started as separate
# processes (the multi-process cluster test) cannot import this test module.
cloudpickle.register_pickle_by_value(sys.modules[__name__])

CART = functools.partial(benchmark_problem, "cart-three-arms")
SMALL = {"N": 20, "M": 2}  # a 0.05 s solve
ARRAYS = ("t_nodes", "q_nodes", "v_nodes", "u_nodes", "t", "q", "v", "u", "lam", "y", "internal_iterates")


def same_solution(a, b):
    """Bit for bit: every array, status, iterations, objective (timings differ by nature)."""
    assert (a.success, a.status, a.iterations, a.message) == (b.success, b.status, b.iterations, b.message)
    assert a.objective == b.objective
    for name in ARRAYS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as lc, \
            Client(lc) as client:
        yield client


# ------------------------------------------------------------------------------------------- inputs
def test_grid_is_the_product_first_axis_slowest():
    assert grid(a=[1, 2], b=["x", "y", "z"]) == [{"a": a, "b": b} for a in (1, 2) for b in "xyz"]
    assert grid(k=np.array([1.5, 2.5])) == [{"k": 1.5}, {"k": 2.5}]
    assert type(grid(k=np.array([1.5]))[0]["k"]) is float  # numpy scalars become JSON-ready Python ones
    with pytest.raises(ValueError, match="k: the axis is empty"):
        grid(k=[])
    with pytest.raises(ValueError, match="at least one axis"):
        grid()
    with pytest.raises(TypeError, match="k: an axis must be a sequence"):
        grid(k=3.0)
    with pytest.raises(TypeError, match=r"k\[1\] must be a number"):
        grid(k=[1.0, None])
    with pytest.raises(ValueError, match=r"k\[0\] must be finite"):
        grid(k=[float("nan")])


def test_cases_are_checked_before_any_work(tmp_path):
    with pytest.raises(ValueError, match=r"cases\[1\] repeats cases\[0\]"):
        _check_cases([{"k": 1.0}, {"k": 1.0}])
    with pytest.raises(ValueError, match="'success' is a record field"):
        _check_cases([{"success": 1}])
    with pytest.raises(ValueError, match="'peak_load' is a record field or starts with peak_"):
        _check_cases([{"peak_load": 1}])
    assert _check_cases([{"soft": np.True_, "n": np.int64(3), "big": 2**60 + 1}]) == [{"soft": True, "n": 3,
                                                                                        "big": 2**60 + 1}]
    with pytest.raises(TypeError, match=r"cases\[0\] must be a dict"):
        _check_cases([3])
    with pytest.raises(TypeError, match="cases must be a list"):
        _check_cases({"k": 1.0})
    with pytest.raises(ValueError, match="cases is empty"):
        sweep(CART, [], tmp_path / "s")
    with pytest.raises(TypeError, match="problem: sweep makes each case's problem"):
        sweep(CART, [{"stiffness": 1.0}], tmp_path / "s", problem=1)
    with pytest.raises(TypeError, match="solve_options: got an unexpected keyword argument 'NN'"):
        sweep(CART, [{"stiffness": 1.0}], tmp_path / "s", NN=20)
    for bad, message in [({"tol": -1.0}, "tol"), ({"N": -1}, "N must be"), ({"M": 0}, "M must be"),
                         ({"integrator": "nope"}, "integrator must be one of"), ({"accuracy": -1.0}, "accuracy"),
                         ({"hessian": "x"}, "hessian"), ({"ipopt_options": {"bogus": 1}}, "bogus")]:
        with pytest.raises((TypeError, ValueError), match=message):
            sweep(CART, [{"stiffness": 1.0}], tmp_path / "s", **bad)
    with pytest.raises(TypeError, match="client must be a dask.distributed.Client"):
        sweep(CART, [{"stiffness": 1.0}], tmp_path / "s", client=5)
    with pytest.raises(ValueError, match="workers: only for the sweep's own cluster"):
        sweep(CART, [{"stiffness": 1.0}], tmp_path / "s", client="tcp://127.0.0.1:1", workers=2)
    (tmp_path / "file").write_text("")
    with pytest.raises(ValueError, match="exists and is not a folder"):
        sweep(CART, [{"stiffness": 1.0}], tmp_path / "file")
    with pytest.raises(ValueError, match="retries must be"):
        sweep(CART, [{"stiffness": 1.0}], tmp_path / "s", retries=-1)
    with pytest.raises(ValueError, match="warm_start: 'tf' is not a parameter"):
        sweep(CART, [{"stiffness": 1.0}], tmp_path / "s", warm_start="tf")
    assert not (tmp_path / "s").exists()  # nothing written for a call that fails anyway
    assert case_key({"a": 1, "b": 2.0}) == case_key({"b": 2.0, "a": 1}) != case_key({"a": 1.0, "b": 2.0})


def test_benchmark_problem_sets_the_study_parameters():
    base, p = benchmark_problem("cart-three-arms"), benchmark_problem("cart-three-arms", stiffness=80.0,
                                                                      motion_time=1.2)
    assert (base.tf, p.tf) == (2.0, pytest.approx(1.7))  # t2 = t1 + 1.2, the 0.3 s after it kept
    assert '"add_rotational_spring", {"a": "5", "b": "8", "stiffness": 80.0' in json.dumps(p.model.spec())
    assert '"stiffness": 80.0' not in json.dumps(base.model.spec())
    with pytest.raises(ValueError, match="payload: not a parameter of cart-three-arms"):
        benchmark_problem("cart-three-arms", payload=1.0)
    with pytest.raises(ValueError, match="stiffness must be > 0"):
        benchmark_problem("cart-three-arms", stiffness=0.0)
    flex = benchmark_problem("flexible-cart-arms", elements=2, payload=0.25, youngs_modulus=35e9)
    assert flex.model.nq < benchmark_problem("flexible-cart-arms").model.nq
    beams = [args for kind, args in flex.model.spec()["calls"] if kind == "add_beam"]
    assert len(beams) == 2 and beams[0]["EA"] == pytest.approx(0.5 * 14e6) and beams[0]["GA"] == pytest.approx(
        0.5 * 0.8333333333333334 * 26e9 * 0.05 * 0.004)  # E halved, G with it
    assert '"mass": 0.25' in json.dumps(flex.model.spec())


def test_progress_prints_a_line_per_case_off_a_terminal(capsys):
    bar = _Progress(3, 1, True, sys.stdout)
    bar.step("k=1", True)
    bar.step("k=2", False)
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("sweep 2/3 (0 failed)") and out[0].endswith("k=1 ok")
    assert out[1].startswith("sweep 3/3 (1 failed)") and out[1].endswith("k=2 FAILED")


# ------------------------------------------------------------------------------------------- results
def test_two_workers_equal_serial_solves_bit_for_bit(cluster, tmp_path):
    cases = grid(stiffness=[30.0, 80.0], motion_time=[1.2, 1.5])
    recs = sweep(CART, cases, tmp_path / "store", client=cluster, progress=False, **SMALL)
    assert [r["case"] for r in recs] == [0, 1, 2, 3]
    assert [(r["stiffness"], r["motion_time"]) for r in recs] == [(c["stiffness"], c["motion_time"]) for c in cases]
    for case, rec in zip(cases, recs):
        ref_rec, ref = solve_case(CART, case, SMALL, 1, True)
        stored = umdms.load(rec["path"])
        same_solution(stored, ref)
        assert rec["success"] and rec["error"] is None and rec["tracking_error"] == ref_rec["tracking_error"]
        assert rec["peak_inputs"] == ref_rec["peak_inputs"] and rec["peak_internal"] == ref_rec["peak_internal"]
        assert rec["peak_inputs"]["F"] == np.max(np.abs(ref.u_nodes[:, 0]))
    # the stiffer joint bends less: the records carry the study's physics, not placeholders
    assert recs[2]["peak_internal"] < recs[0]["peak_internal"]
    with open(tmp_path / "store" / "summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["stiffness"]) for r in rows] == [c["stiffness"] for c in cases]
    assert [float(r["peak_u_T2"]) for r in rows] == [r["peak_inputs"]["T2"] for r in recs]
    assert [float(r["tracking_error"]) for r in rows] == [r["tracking_error"] for r in recs]
    import pyarrow.parquet as pq

    table = pq.read_table(tmp_path / "store" / "summary.parquet").to_pylist()
    assert [r["peak_internal"] for r in table] == [r["peak_internal"] for r in recs]
    assert [r["case"] for r in read_summary(tmp_path / "store")] == [0, 1, 2, 3]


@pytest.mark.parametrize("replay", [True, False])
def test_a_rerun_solves_nothing_and_other_options_are_refused(cluster, tmp_path, replay):
    cases = grid(stiffness=[30.0, 80.0])
    calls = [tmp_path / "calls", tmp_path / "calls-again", tmp_path / "calls-more"]
    first = sweep(Counting(calls[0]), cases, tmp_path / "store", client=cluster, progress=False, replay=replay,
                  **SMALL)
    assert len(calls[0].read_text().split()) == 3  # the first case's problem made here too, for the checks
    again = sweep(Counting(calls[1]), cases, tmp_path / "store", client=cluster, progress=False, replay=replay,
                  **SMALL)
    assert calls[1].read_text().split() == [case_key(cases[0])]  # the check's problem only: nothing solved
    assert json.dumps(again) == json.dumps(first)  # NaN (no replay) comes back as NaN
    assert np.isnan(first[0]["tracking_error"]) != replay
    more = sweep(Counting(calls[2]), [{"stiffness": 50.0}, *cases[::-1]], tmp_path / "store", client=cluster,
                 progress=False, replay=replay, **SMALL)
    assert calls[2].read_text().split() == [case_key({"stiffness": 50.0})] * 2
    assert [r["stiffness"] for r in more] == [50.0, 80.0, 30.0] and [r["case"] for r in more] == [0, 1, 2]
    assert [r["stiffness"] for r in read_summary(tmp_path / "store")] == [50.0, 80.0, 30.0]
    # the store moved elsewhere: the records point to where the files are now
    (tmp_path / "store").rename(tmp_path / "moved")
    moved = read_summary(tmp_path / "moved")
    assert all(Path(r["path"]).parent == tmp_path / "moved" and Path(r["path"]).is_file() for r in moved)
    for kw, message in [({"N": 20, "M": 3}, "options: "), ({"replay": not replay, **SMALL}, "replay: ")]:
        with pytest.raises(ValueError, match=f"solved otherwise .*{message}"):
            sweep(Counting(calls[0]), cases, tmp_path / "moved", client=cluster, progress=False,
                  **{"replay": replay, **kw})
    with pytest.raises(ValueError, match="make_problem: .*Counting.* there, .*benchmark_problem"):
        sweep(CART, cases, tmp_path / "moved", client=cluster, progress=False, replay=replay, **SMALL)


def test_threads_per_solve_do_not_change_the_results(cluster, tmp_path):
    cases = grid(stiffness=[30.0, 80.0])
    recs = sweep(CART, cases, tmp_path / "store", client=cluster, threads=2, replay=False, progress=False, **SMALL)
    for case, rec in zip(cases, recs):
        same_solution(umdms.load(rec["path"]), solve_case(CART, case, SMALL, 1, False)[1])


def test_warm_start_chains_follow_the_axis(cluster, tmp_path):
    cases = grid(motion_time=[1.5], stiffness=[80.0, 30.0, 50.0])
    recs = sweep(CART, cases, tmp_path / "store", client=cluster, warm_start="stiffness", progress=False, **SMALL)
    by = {r["stiffness"]: r for r in recs}
    assert by[30.0]["warm_start"] is None
    assert by[50.0]["warm_start"] == by[30.0]["key"] and by[80.0]["warm_start"] == by[50.0]["key"]
    _, cold = solve_case(CART, cases[2], SMALL, 1, False)
    _, warm = solve_case(CART, cases[2], SMALL, 1, False, warm=umdms.load(by[30.0]["path"]))
    same_solution(umdms.load(by[50.0]["path"]), warm)
    assert not np.array_equal(warm.q_nodes, cold.q_nodes)  # it did start elsewhere
    # a resumed chain starts from its stored predecessor, as the uninterrupted one did
    resumed = sweep(CART, [*cases, {"motion_time": 1.5, "stiffness": 65.0}], tmp_path / "store", client=cluster,
                    warm_start="stiffness", progress=False, **SMALL)
    assert resumed[3]["warm_start"] == by[50.0]["key"]
    _, ref = solve_case(CART, {"motion_time": 1.5, "stiffness": 65.0}, SMALL, 1, True,
                        warm=umdms.load(by[50.0]["path"]))
    same_solution(umdms.load(resumed[3]["path"]), ref)


def test_a_warm_start_over_another_interval_starts_cold(cluster, tmp_path):
    cases = grid(motion_time=[1.2, 1.5])  # tf = 1.5 and 1.8: no solution of one starts the other
    recs = sweep(CART, cases, tmp_path / "store", client=cluster, warm_start="motion_time", progress=False, **SMALL)
    assert [r["success"] for r in recs] == [True, True] and [r["warm_start"] for r in recs] == [None, None]
    same_solution(umdms.load(recs[1]["path"]), solve_case(CART, cases[1], SMALL, 1, True)[1])


# ------------------------------------------------------------------------------------------- faults
class Counting:
    """CART that logs each case it makes; the store knows it by its class, whatever its log."""

    def __init__(self, log):
        self.log = log

    def __call__(self, **case):
        with open(self.log, "a") as fh:
            fh.write(case_key(case) + "\n")
        return CART(**case)


def raising(log, **case):
    with open(log, "a") as fh:
        fh.write(case_key(case) + "\n")
    if case["stiffness"] == 13.0:
        raise RuntimeError("no such joint")
    return CART(**case)


def dying(marker_dir, **case):
    """Kills its worker: the first time for stiffness 30, every time for 13 (on a worker only: the sweep
    also makes the first case's problem itself, to check the solve options)."""
    try:
        distributed.get_worker()
    except ValueError:
        return CART(**case)
    marker = Path(marker_dir) / f"{case['stiffness']}"
    if case["stiffness"] == 13.0 or (case["stiffness"] == 30.0 and not marker.exists()):
        marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return CART(**case)


def test_a_case_that_raises_is_retried_then_recorded_and_the_rest_go_on(cluster, tmp_path):
    log = tmp_path / "calls"
    cases = grid(stiffness=[30.0, 13.0, 80.0])
    recs = sweep(functools.partial(raising, log), cases, tmp_path / "store", client=cluster, retries=1,
                 progress=False, **SMALL)
    assert [r["success"] for r in recs] == [True, False, True]
    assert "RuntimeError: no such joint (after 2 attempts)" in recs[1]["error"]
    assert recs[1]["path"] is None and recs[1]["iterations"] is None
    assert log.read_text().split().count(case_key({"stiffness": 13.0})) == 2
    assert not (tmp_path / "store" / f"case-{case_key({'stiffness': 13.0})}.json").exists()
    with open(tmp_path / "store" / "summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert rows[1]["success"] == "False" and "no such joint" in rows[1]["error"]
    # a rerun tries the failed case again, and only it
    log.unlink()
    sweep(functools.partial(raising, log), cases, tmp_path / "store", client=cluster, retries=0, progress=False,
          **SMALL)
    # (the first case's problem is also made in this process, to check the solve options)
    assert sorted(log.read_text().split()) == sorted([case_key({"stiffness": 30.0}), case_key({"stiffness": 13.0})])


@pytest.mark.slow
def test_a_dying_worker_is_survived(tmp_path):
    markers = tmp_path / "markers"
    markers.mkdir()
    cases = grid(stiffness=[30.0, 13.0, 80.0, 50.0])
    recs = sweep(functools.partial(dying, markers), cases, tmp_path / "store", workers=2, retries=1,
                 progress=False, **SMALL)
    assert [r["success"] for r in recs] == [True, False, True, True]
    assert recs[1]["error"].startswith("a worker died solving it") and recs[1]["error"].endswith("(after 2 attempts)")
    for case, rec in zip(cases, recs):
        if rec["success"]:
            same_solution(umdms.load(rec["path"]), solve_case(CART, case, SMALL, 1, True)[1])


SCRIPT = """
import functools, sys
from umdms.examples.studies import benchmark_problem
from umdms import grid, sweep
if __name__ == "__main__":
    sweep(functools.partial(benchmark_problem, "cart-three-arms"), grid(stiffness=[{ks}]), sys.argv[1],
          workers=1, progress=True, N=20, M=2)
"""


@pytest.mark.slow
def test_ctrl_c_leaves_finished_cases_and_a_rerun_resumes(tmp_path):
    ks = [20.0 + 5 * i for i in range(12)]
    script = tmp_path / "run.py"
    script.write_text(textwrap.dedent(SCRIPT.format(ks=", ".join(map(str, ks)))))
    store = tmp_path / "store"
    proc = subprocess.Popen([sys.executable, str(script), str(store)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 120
    while len(list(store.glob("case-*.json"))) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode != 0, out
    assert "interrupted" in out and "rerun with the same store to resume" in out
    done = read_summary(store)
    assert 2 <= len(done) < len(ks), out
    assert not [p for p in store.iterdir() if p.name.startswith(".")]  # no half-written file
    with open(store / "summary.csv") as fh:
        assert len(list(csv.DictReader(fh))) == len(done)
    for rec in done:
        assert umdms.load(rec["path"]).success
    written = {rec["path"]: os.stat(rec["path"]).st_mtime_ns for rec in done}
    recs = sweep(CART, grid(stiffness=ks), store, workers=2, progress=False, N=20, M=2)
    assert all(r["success"] for r in recs)
    assert {p: os.stat(p).st_mtime_ns for p in written} == written  # the finished cases were not solved again
    assert len(list(store.glob("case-*.npz"))) == len(ks)
    for k, rec in zip(ks, recs):
        assert rec["stiffness"] == k and (rec["path"] in written) == (k in {r["stiffness"] for r in done})


@pytest.mark.slow
def test_scheduler_and_workers_as_separate_processes(tmp_path):
    """The multi-machine recipe of docs/sweeps.md, on one host: dask scheduler and dask worker commands."""
    from dask.distributed import Client

    sched_file = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    bindir = Path(sys.executable).parent
    procs = [subprocess.Popen([str(bindir / "dask"), "scheduler", "--scheduler-file", str(sched_file),
                               "--port", "0", "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        for _ in range(2):
            procs.append(subprocess.Popen([str(bindir / "dask"), "worker", "--scheduler-file", str(sched_file),
                                           "--nthreads", "1", "--no-dashboard"], env=env,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        address = json.loads(sched_file.read_text())["address"]
        with Client(address) as client:
            client.wait_for_workers(2, timeout=60)
        cases = grid(stiffness=[30.0, 80.0])
        recs = sweep(CART, cases, tmp_path / "store", client=address, progress=False, **SMALL)
        for case, rec in zip(cases, recs):
            same_solution(umdms.load(rec["path"]), solve_case(CART, case, SMALL, 1, True)[1])
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)


# ------------------------------------------------------------------------------------------- CLI
def test_cli_sweep_writes_the_store_and_plot_and_resumes(tmp_path, capsys):
    from umdms.cli import main

    config = tmp_path / "study.toml"
    config.write_text('[parameters]\nstiffness = {start = 30.0, stop = 80.0, num = 2}\n[solve]\nN = 20\nM = 3\n')
    store = tmp_path / "store"
    argv = ["sweep", "cart-three-arms", "--config", str(config), "--param", "motion_time=1.2,1.5", "--M", "2",
            "--workers", "2", "--store", str(store), "--quiet"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "4 of 4 cases converged" in out and "sweep.png" in out
    recs = read_summary(store)
    assert [(r["stiffness"], r["motion_time"]) for r in recs] == [(30.0, 1.2), (30.0, 1.5), (80.0, 1.2), (80.0, 1.5)]
    assert json.loads((store / "sweep.json").read_text())["options"] == {"N": 20, "M": 2}  # --M beat the file
    same_solution(umdms.load(recs[3]["path"]), solve_case(CART, {"stiffness": 80.0, "motion_time": 1.5},
                                                          SMALL, 1, True)[1])
    assert (store / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    mtime = recs[0]["path"] and os.path.getmtime(recs[0]["path"])
    assert main(argv) == 0  # everything in the store: nothing solved again
    assert os.path.getmtime(recs[0]["path"]) == mtime


@pytest.mark.parametrize("args, message", [
    (["--param", "stiffness"], "--param: give NAME=VALUES"),
    (["--param", "stiffness=1:2"], "is not a number"),
    (["--param", "stiffness=1:2:0"], "num must be >= 1"),
    (["--param", "payload=1,2"], "--param payload: not a parameter of cart-three-arms"),
    (["--param", "stiffness=-1,2"], "stiffness must be > 0"),
    ([], "--param: give at least one parameter"),
])
def test_cli_sweep_refuses_bad_parameters_before_any_work(tmp_path, capsys, args, message):
    from umdms.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["sweep", "cart-three-arms", "--store", str(tmp_path / "s"), *args])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_cli_sweep_config_errors_name_the_file(tmp_path, capsys):
    from umdms.cli import main

    bad = tmp_path / "bad.toml"
    for text, message in [("[solver]\nN = 3\n", "unknown table 'solver'"), ("[solve]\nrho = 3\n", "no setting 'rho'"),
                          ("[parameters]\nstiffness = 3\n", "give a list of values"), ("x = [", "not valid TOML")]:
        bad.write_text(text)
        with pytest.raises(SystemExit):
            main(["sweep", "cart-three-arms", "--config", str(bad), "--store", str(tmp_path / "s")])
        assert message in capsys.readouterr().err


def test_a_summary_whose_column_mixes_types_is_csv_only(tmp_path):
    from umdms._sweep_store import write_summary

    (tmp_path / "summary.parquet").write_bytes(b"stale")
    recs = [{"joint": 1.0, "case": 0, "success": True}, {"joint": "soft", "case": 1, "success": False}]
    assert write_summary(tmp_path, recs) == [tmp_path / "summary.csv"]
    assert not (tmp_path / "summary.parquet").exists()  # no table that disagrees with the CSV
    with open(tmp_path / "summary.csv") as fh:
        assert [r["joint"] for r in csv.DictReader(fh)] == ["1.0", "soft"]


def test_cli_ranges_of_whole_numbers_are_integers():
    from umdms._cli_sweep import _values

    assert _values("2:8:4", "elements") == [2, 4, 6, 8] and all(type(v) is int for v in _values("2:8:4", "e"))
    assert _values("1.0:2.0:3", "motion_time") == [1.0, 1.5, 2.0]
    assert _values("20:80:3", "stiffness") == [20, 50, 80] and _values("1,2.5", "k") == [1, 2.5]
