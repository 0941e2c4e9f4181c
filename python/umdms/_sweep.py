"""Design studies: many DMS solves, one per case of a parameter grid, on a Dask cluster (docs/sweeps.md).

The workers return their Solutions to the process that runs the sweep, which alone writes the store
(``umdms._sweep_store``): the workers need no shared file system, and Ctrl-C or a dying worker never
leaves a half-written case. A case that raises, or whose worker dies, is retried (``retries``) and then
recorded as failed with the exception's message; it is not stored, so a rerun tries it again. A solve
that returns without converging is a result: stored, with its status and message.
"""
from __future__ import annotations

import itertools
import math
import numbers
import os
import sys
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence

import numpy as np

from ._checks import available_cores, positive_int
from ._io import write_json
from ._sweep_store import (FORMAT, RECORD_FIELDS, case_key, describe, open_store, read_summary, record_path,
                           stored, write_summary)
from .solution import Solution, load

__all__ = ["grid", "sweep", "case_key", "read_summary", "write_summary", "solve_case", "RECORD_FIELDS"]

_SUMMARY_EVERY = 2.0  # s between rewrites of the summary while cases finish (each rewrite is O(cases))
_WORKER_WAIT = 120.0  # s a sweep on a given cluster waits for its first worker


def _parameter_value(v: Any, where: str) -> Any:
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, (bool, str, int)):
        return v
    if isinstance(v, numbers.Integral):
        return int(v)
    if isinstance(v, numbers.Real):
        v = float(v)
        if math.isfinite(v):
            return v
        raise ValueError(f"{where} must be finite, got {v}")
    raise TypeError(f"{where} must be a number, a string or a bool, got {type(v).__name__}")


def grid(**axes: Iterable[Any]) -> list[dict[str, Any]]:
    """Every combination of the axes' values, the first axis varying slowest:
    ``grid(stiffness=[20, 50], tf=[1.5, 2.0])`` -> [{stiffness: 20, tf: 1.5}, {20, 2.0}, {50, 1.5}, {50, 2.0}].
    ValueError for no axis or an empty one; TypeError for a value that is not a number, string or bool."""
    if not axes:
        raise ValueError("grid needs at least one axis, e.g. grid(stiffness=[20, 50])")
    values = {}
    for name, axis in axes.items():
        if isinstance(axis, (str, bytes)) or not isinstance(axis, Iterable):
            raise TypeError(f"{name}: an axis must be a sequence of values, got {type(axis).__name__}")
        vals = [_parameter_value(v, f"{name}[{i}]") for i, v in enumerate(axis)]
        if not vals:
            raise ValueError(f"{name}: the axis is empty")
        values[name] = vals
    return [dict(zip(values, combo)) for combo in itertools.product(*values.values())]


def _check_cases(cases: Any) -> list[dict[str, Any]]:
    if isinstance(cases, Mapping) or not isinstance(cases, Sequence) or isinstance(cases, (str, bytes)):
        raise TypeError(f"cases must be a list of parameter dicts (e.g. umdms.grid(...)), got {type(cases).__name__}")
    if not cases:
        raise ValueError("cases is empty")
    out, seen = [], {}
    for i, case in enumerate(cases):
        if not isinstance(case, Mapping):
            raise TypeError(f"cases[{i}] must be a dict of parameters, got {type(case).__name__}")
        checked = {}
        for name, v in case.items():
            if not isinstance(name, str) or not name.isidentifier():
                raise ValueError(f"cases[{i}]: parameter name {name!r} is not an identifier")
            if name in RECORD_FIELDS or name.startswith("peak_"):
                raise ValueError(f"cases[{i}]: parameter name {name!r} is a record field or starts with peak_ "
                                 f"(the record's fields: {', '.join(RECORD_FIELDS)})")
            checked[name] = _parameter_value(v, f"cases[{i}][{name!r}]")
        key = case_key(checked)
        if key in seen:
            raise ValueError(f"cases[{i}] repeats cases[{seen[key]}] ({checked})")
        seen[key] = i
        out.append(checked)
    return out


def _check_solve_options(make_problem: Callable[..., Any], case: Mapping[str, Any], options: Mapping[str, Any]) -> None:
    """What solve_dms would refuse in every case, raised before any worker starts (TypeError or
    ValueError naming the option), on the first case's problem; where making that problem raises, the
    workers record it instead."""
    from .shooting import check_dms_arguments

    if "problem" in options:
        raise TypeError("problem: sweep makes each case's problem with make_problem")
    try:
        problem = make_problem(**case)
    except Exception:  # noqa: BLE001 - the case's own failure, recorded by the sweep
        return
    check_dms_arguments(problem, **options)


# ---------------------------------------------------------------------------------------------- worker
def solve_case(make_problem: Callable[..., Any], case: Mapping[str, Any], solve_options: Mapping[str, Any],
               threads: int, replay: bool, warm: Optional[Solution] = None) -> tuple[dict[str, Any], Solution]:
    """One case, where a worker runs it: ``solve_dms(make_problem(**case), threads=threads,
    warm_start=warm, **solve_options)``, then (``replay``) the true tracking error of its inputs
    replayed open loop (Solution.verify without local defects). A ``warm`` Solution that does not fit
    the problem (another [t0, tf]) is not used: the solve starts cold and the record's ``warm_used``
    says so. Returns (the record's solve fields, the Solution)."""
    from .integrator import IntegrationError
    from .shooting import check_warm_start, solve_dms

    problem = make_problem(**case)
    if warm is not None:
        try:
            check_warm_start(warm, problem)
        except ValueError:
            warm = None
    options = {"progress": False, **solve_options}
    t0 = time.perf_counter()
    sol = solve_dms(problem, threads=threads, warm_start=warm, **options)
    wall = time.perf_counter() - t0
    tracking, replay_wall = math.nan, 0.0
    if replay:
        t0 = time.perf_counter()
        try:
            tracking = float(sol.verify(local_defects=False).tracking_error)
        except (IntegrationError, ValueError):  # inputs that drive the model where the replay fails
            tracking = math.inf
        replay_wall = time.perf_counter() - t0
    peaks = np.max(np.abs(sol.u_nodes), axis=0)
    rec = {"success": bool(sol.success), "status": int(sol.status), "message": str(sol.message),
           "iterations": int(sol.iterations), "objective": float(sol.objective), "wall": wall,
           "replay_wall": replay_wall,
           "peak_inputs": {name: float(p) for name, p in zip(sol.model.input_names, peaks)},
           "peak_internal": float(np.max(np.abs(sol.internal))), "internal_name": sol.internal_name,
           "tracking_error": tracking, "warm_used": warm is not None}
    return rec, sol


# ---------------------------------------------------------------------------------------------- progress
class _Progress:
    """A bar on a terminal (rewritten in place), else a line per finished case."""

    def __init__(self, total: int, done: int, enabled: bool, stream: Any = None) -> None:
        self.total, self.done, self.failed, self.enabled = total, done, 0, enabled
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start, self.fresh = time.perf_counter(), 0

    def say(self, text: str) -> None:
        if self.enabled:
            print(text, file=self.stream, flush=True)

    def step(self, label: str, ok: bool) -> None:
        self.done, self.fresh = self.done + 1, self.fresh + 1
        self.failed += not ok
        if not self.enabled:
            return
        rate = self.fresh / max(time.perf_counter() - self.start, 1e-9)
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        text = (f"sweep {self.done}/{self.total} ({self.failed} failed), {rate:.2f} cases/s, "
                f"{eta:.0f} s left: {label} {'ok' if ok else 'FAILED'}")
        if self.tty:
            width = 24
            fill = int(width * self.done / max(self.total, 1))
            print(f"\r[{'#' * fill}{'.' * (width - fill)}] {text}\033[K", end="", file=self.stream, flush=True)
            if self.done == self.total:
                print(file=self.stream, flush=True)
        else:
            print(text, file=self.stream, flush=True)


def _label(case: Mapping[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in case.items())


# ---------------------------------------------------------------------------------------------- cluster
def _threads_per_solve(client: Any) -> int:
    """max(1, cores // Dask threads) over the cluster's hosts, the smallest (cores: what each worker's
    process may use): workers × threads ≤ cores."""
    info = client.scheduler_info().get("workers", {})
    cores = client.run(available_cores)
    per_host: dict[str, list[int]] = {}
    for addr, w in info.items():
        host = w.get("host", addr)
        entry = per_host.setdefault(host, [0, 1])
        entry[0] += int(w.get("nthreads", 1))
        entry[1] = max(entry[1], int(cores.get(addr) or 1))
    return max(1, min((c // max(n, 1) for n, c in per_host.values()), default=1))


def _start_cluster(n: int, retries: int, progress: _Progress) -> tuple[Any, Any]:
    import dask
    from dask.distributed import Client, LocalCluster

    try:
        import bokeh  # noqa: F401  - the dashboard's dependency
        dashboard = True
    except ImportError:
        dashboard = False
    # A free port: the scheduler serves HTTP (the dashboard where bokeh is installed) either way, and
    # Dask's 8787 may be another cluster's. allowed-failures: a case whose worker dies is tried again
    # `retries` times. worker-saturation 1: a worker holds only the case it solves, so a worker that
    # dies costs no queued case an attempt.
    with dask.config.set({"distributed.scheduler.allowed-failures": retries,
                          "distributed.scheduler.worker-saturation": 1.0}):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0")
    try:
        client = Client(cluster)
    except BaseException:
        cluster.close()
        raise
    progress.say(f"sweep: {n} Dask worker{'s' if n != 1 else ''}, dashboard "
                 + (client.dashboard_link if dashboard else "off (pip install bokeh)"))
    return cluster, client


def _chains(cases: Sequence[Mapping[str, Any]], records: Sequence[Any], warm_start: Optional[str]
            ) -> tuple[list[tuple[int, Optional[int]]], dict[int, int]]:
    """(the cases to start with, each with the stored case it starts from or None; the successor of a
    case to solve in its chain). Without warm_start every case to solve is its own chain. With it, the
    cases that differ only in warm_start are ordered by it; a case whose predecessor is stored starts
    from that one, whatever the sweep that solved it."""
    todo = [i for i, r in enumerate(records) if r is None]
    if warm_start is None:
        return [(i, None) for i in todo], {}
    groups: dict[str, list[int]] = {}
    for i, case in enumerate(cases):
        groups.setdefault(case_key({k: v for k, v in case.items() if k != warm_start}), []).append(i)
    starts, successor = [], {}
    for g in groups.values():
        chain = sorted(g, key=lambda i: cases[i][warm_start])
        for j, i in enumerate(chain):
            if records[i] is not None:
                continue
            prev = chain[j - 1] if j else None
            if prev is None or records[prev] is not None:
                starts.append((i, prev))
            else:
                successor[prev] = i
    return starts, successor


# ---------------------------------------------------------------------------------------------- sweep
def sweep(make_problem: Callable[..., Any], cases: Sequence[Mapping[str, Any]], store: str | os.PathLike, *,
          client: Any = None, workers: Optional[int] = None, threads: Optional[int] = None, retries: int = 2,
          replay: bool = True, warm_start: Optional[str] = None, progress: bool = True,
          **solve_options: Any) -> list[dict[str, Any]]:
    """Solves ``solve_dms(make_problem(**case), **solve_options)`` for every case on a Dask cluster and
    returns one record per case, in case order; each case's Solution and record are saved in the
    ``store`` folder as it finishes, and a rerun with the same store solves only the cases not in it
    (docs/sweeps.md).

    ``make_problem``: case parameters -> InverseDynamicsProblem; it is pickled to the workers (a
    module-level function or a functools.partial of one for workers on other hosts, e.g.
    ``functools.partial(umdms.examples.studies.benchmark_problem, "cart-three-arms")``); the store
    remembers its name and a rerun must pass the same. ``cases``: dicts of parameters (numbers,
    strings, bools; :func:`grid`). ``client``: a ``dask.distributed.Client``, a scheduler address, or
    None for a LocalCluster of ``workers`` processes (default one per core, at most as many as cases can
    run at once) started and closed here. ``threads``: OpenMP threads of each solve (default: cores //
    Dask threads per host, at least 1). ``retries``: further attempts of a case that raises or whose
    worker dies (on your own cluster its scheduler's allowed-failures bounds the latter). ``replay``:
    measure each solution's true tracking error (an open-loop replay, about 1.5× a solve's time at
    N = 80). ``warm_start``: a parameter name; cases that differ only in it are solved in its order,
    each from its predecessor's Solution where that covers the same [t0, tf].

    A record: the case's parameters, ``case`` (its index), ``key``, ``success``, ``status``,
    ``message``, ``iterations``, ``objective``, ``wall`` (the solve's seconds on its worker),
    ``replay_wall``, ``peak_inputs`` ({input name: max |u|}), ``peak_internal`` (max |internal
    coordinate|), ``internal_name``, ``tracking_error`` (NaN without replay, inf where the replay
    fails), ``warm_start`` (the key of the case it started from, or None), ``path`` (the saved
    Solution) and ``error`` (None, or why the case has no solution; its solve fields are then None).
    Ctrl-C cancels the cases in flight, writes the summary of the finished ones and raises
    KeyboardInterrupt. A given cluster that has no worker within 120 s raises TimeoutError.
    """
    if not callable(make_problem):
        raise TypeError(f"make_problem must be callable (case parameters -> problem), got {type(make_problem).__name__}")
    cases = _check_cases(cases)
    retries = positive_int(retries, "retries", minimum=0)
    if threads is not None:
        threads = positive_int(threads, "threads")
    if client is not None and not isinstance(client, str) and not hasattr(client, "submit"):
        raise TypeError(f"client must be a dask.distributed.Client, a scheduler address or None, "
                        f"got {type(client).__name__}")
    if client is not None and workers is not None:
        raise ValueError("workers: only for the sweep's own cluster (client=None); size your cluster yourself")
    if workers is not None:
        workers = positive_int(workers, "workers")
    if warm_start is not None and not all(warm_start in c for c in cases):
        raise ValueError(f"warm_start: {warm_start!r} is not a parameter of every case")
    _check_solve_options(make_problem, cases[0], solve_options)
    try:
        from dask.distributed import Client, as_completed
    except ImportError as exc:
        raise ModuleNotFoundError("umdms.sweep needs Dask's distributed scheduler: pip install 'umdms[sweep]'") from exc

    path = open_store(store, {"format": FORMAT, "make_problem": describe(make_problem), "options": solve_options,
                              "replay": bool(replay)})
    keys = [case_key(c) for c in cases]
    records: list[Optional[dict[str, Any]]] = [stored(path, k, c, i) for i, (k, c) in enumerate(zip(keys, cases))]
    starts, successor = _chains(cases, records, warm_start)
    bar = _Progress(len(cases), sum(r is not None for r in records), progress)
    if not starts:
        write_summary(path, records)  # type: ignore[arg-type]
        return records  # type: ignore[return-value]

    cluster = own_client = None
    try:
        if client is None:
            n = workers or max(1, min(available_cores(), len(starts)))
            cluster, client = _start_cluster(n, retries, bar)
            own_client, default_threads = client, max(1, available_cores() // n)
        else:
            if isinstance(client, str):
                client = own_client = Client(client)
            try:
                client.wait_for_workers(1, timeout=_WORKER_WAIT)
            except TimeoutError:
                raise TimeoutError(f"client: no Dask worker joined the cluster within {_WORKER_WAIT:.0f} s") from None
            default_threads = _threads_per_solve(client)
        records = _run(client, as_completed, make_problem, cases, keys, records, starts, successor, path,
                       threads or default_threads, retries, bool(replay), solve_options, bar, own_client is not None)
    finally:
        try:
            if own_client is not None:
                own_client.close()
        finally:
            if cluster is not None:
                cluster.close()
    return records  # type: ignore[return-value]


def _run(client: Any, as_completed: Any, make_problem: Callable[..., Any], cases: list[dict[str, Any]],
         keys: list[str], records: list[Optional[dict[str, Any]]], starts: list[tuple[int, Optional[int]]],
         successor: dict[int, int], path: Path, threads: int, retries: int, replay: bool,
         solve_options: Mapping[str, Any], bar: _Progress, own_cluster: bool) -> list[Optional[dict[str, Any]]]:
    """The sweep's loop: submits the chains' first cases, stores each result as it comes, submits its
    successor; on any exit cancels what is in flight and writes the summary."""
    bar.say(f"sweep: {sum(r is None for r in records)} of {len(cases)} cases to solve "
            f"({sum(r is not None for r in records)} in the store), {threads} thread{'s' if threads != 1 else ''} per solve")
    meta: dict[str, tuple[int, Optional[str]]] = {}

    def submit(i: int, warm: Optional[Solution], warm_key: Optional[str]) -> Any:
        fut = client.submit(solve_case, make_problem, cases[i], solve_options, threads, replay, warm,
                            key=f"umdms-case-{keys[i]}-{time.monotonic_ns()}", pure=False, retries=retries)
        meta[fut.key] = (i, warm_key)
        return fut

    def start(i: int, prev: Optional[int]) -> Any:
        rec = records[prev] if prev is not None else None
        if rec is not None and rec.get("success"):
            return submit(i, load(rec["path"]), keys[prev])
        return submit(i, None, None)

    # On the sweep's client's loop, not the default client's (as_completed's default): where the process
    # holds several clients, waiting on another loop never wakes. with_results: the results come the same way.
    pending = as_completed([], loop=client.loop, with_results=True, raise_errors=False)
    last_summary = time.perf_counter()
    try:
        for i, prev in starts:
            pending.add(start(i, prev))
        for fut, result in pending:
            i, warm_key = meta.pop(fut.key)
            base = {**cases[i], "case": i, "key": keys[i]}
            sol = None
            if fut.status == "finished":
                rec, sol = result
                used = rec.pop("warm_used")
                npath = record_path(path, keys[i], ".npz")
                sol.save(npath)
                records[i] = {**base, **rec, "warm_start": warm_key if used else None, "path": str(npath),
                              "error": None}
                write_json(record_path(path, keys[i], ".json"), records[i], allow_nan=True)
            else:
                exc = result[1] if isinstance(result, tuple) else result  # (type, value, traceback)
                killed = type(exc).__name__ == "KilledWorker"
                tries = (f"after {retries + 1} attempt{'s' if retries else ''}" if own_cluster or not killed
                         else "attempts bounded by the scheduler's allowed-failures")
                why = "a worker died solving it" if killed else type(exc).__name__
                records[i] = {**base, **{k: None for k in RECORD_FIELDS if k not in base}, "success": False,
                              "error": f"{why}: {exc} ({tries})"}
            fut.release()
            bar.step(_label(cases[i]), bool(records[i]["success"]))
            nxt = successor.get(i)
            if nxt is not None:
                ok = sol is not None and sol.success
                pending.add(submit(nxt, sol if ok else None, keys[i] if ok else None))
            if time.perf_counter() - last_summary > _SUMMARY_EVERY:
                write_summary(path, [r for r in records if r is not None])
                last_summary = time.perf_counter()
    except KeyboardInterrupt:
        bar.say(f"\nsweep: interrupted; {sum(r is not None for r in records)} of {len(cases)} cases done, "
                f"rerun with the same store to resume")
        raise
    finally:
        try:
            client.cancel(list(pending.futures))
        except Exception:  # noqa: BLE001 - a cluster already gone
            pass
        write_summary(path, [r for r in records if r is not None])
    return records
