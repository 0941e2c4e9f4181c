"""Design studies: many DMS solves, one per case of a parameter grid, on a Dask cluster (docs/sweeps.md).

A sweep writes a store folder that it can resume from:

    sweep.json          the solve options every case was solved with (a rerun must pass the same)
    case-<key>.npz      a case's Solution (Solution.save, atomic)
    case-<key>.json     its record, written after the npz: the marker that the case is done
    summary.csv         one row per case in case order (and summary.parquet where pyarrow is installed)

``<key>`` is a hash of the case's parameters, so a rerun with more or reordered cases finds the done ones.
The workers return their Solutions to the client, which alone writes the store: the workers need no
shared file system, and Ctrl-C or a dying worker never leaves a half-written case. A case that raises,
or whose worker dies, is retried (``retries``) and then recorded as failed with the exception's message;
it is not stored, so a rerun tries it again. A solve that returns without converging is a result: stored,
with its status and message.
"""
from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import math
import numbers
import os
import sys
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence

import numpy as np

from ._checks import available_cores, positive_int
from ._io import atomic_write, remove_stale_temporaries
from .solution import Solution, _json_ready

__all__ = ["grid", "sweep", "case_key", "read_summary", "write_summary", "plot_sweep", "solve_case", "RECORD_FIELDS"]

# The fields of a record besides the case's parameters; a parameter may not take one of these names.
RECORD_FIELDS = ("case", "key", "success", "status", "message", "iterations", "objective", "wall", "replay_wall",
                 "peak_inputs", "peak_internal", "internal_name", "tracking_error", "warm_start", "path", "error")
_FORMAT = "umdms.sweep/1"
_SUMMARY_EVERY = 2.0  # s between rewrites of the summary while cases finish (each rewrite is O(cases))


def _parameter_value(v: Any, where: str) -> Any:
    if isinstance(v, (bool, str)) or (isinstance(v, numbers.Integral) and abs(int(v)) < 2**53):
        return v.item() if isinstance(v, np.generic) else v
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


def case_key(case: Mapping[str, Any]) -> str:
    """16 hex digits of the SHA-256 of the case's parameters as canonical JSON (sorted names): the
    name of the case's files in a store. 50 and 50.0 are different cases."""
    return hashlib.sha256(json.dumps(case, sort_keys=True).encode()).hexdigest()[:16]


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
            if name in RECORD_FIELDS:
                raise ValueError(f"cases[{i}]: parameter name {name!r} is a record field ({', '.join(RECORD_FIELDS)})")
            checked[name] = _parameter_value(v, f"cases[{i}][{name!r}]")
        key = case_key(checked)
        if key in seen:
            raise ValueError(f"cases[{i}] repeats cases[{seen[key]}] ({checked})")
        seen[key] = i
        out.append(checked)
    return out


def _check_solve_options(options: Mapping[str, Any]) -> None:
    """TypeError or ValueError, naming the option, for what solve_dms would refuse in every case."""
    import inspect

    from .shooting import check_solver_args, solve_dms

    if "problem" in options:
        raise TypeError("problem: sweep makes each case's problem with make_problem")
    try:
        bound = inspect.signature(solve_dms).bind(None, **options)
    except TypeError as exc:
        raise TypeError(f"solve_options: {exc}") from None
    bound.apply_defaults()
    a = bound.arguments
    check_solver_args(a["rho_inf"], a["tol"], a["max_iter"], a["initial_guess"], None, a["line_search"],
                      a["nlp_solver"])


# ---------------------------------------------------------------------------------------------- worker
def solve_case(make_problem: Callable[..., Any], case: Mapping[str, Any], solve_options: Mapping[str, Any],
               threads: int, replay: bool, warm: Optional[Solution] = None) -> tuple[dict[str, Any], Solution]:
    """One case, where a worker runs it: ``solve_dms(make_problem(**case), threads=threads,
    warm_start=warm, **solve_options)``, then (``replay``) the true tracking error of its inputs
    replayed open loop (Solution.verify without local defects). Returns (the record's solve fields,
    the Solution)."""
    from .integrator import IntegrationError
    from .shooting import solve_dms

    problem = make_problem(**case)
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
           "tracking_error": tracking}
    return rec, sol


# ---------------------------------------------------------------------------------------------- store
def _record_path(store: Path, key: str, suffix: str) -> Path:
    return store / f"case-{key}{suffix}"


def _write_json(path: Path, data: Any) -> None:
    text = json.dumps(_json_ready(data), indent=1, allow_nan=False) + "\n"
    atomic_write(path, lambda fh: fh.write(text.encode()))


def _open_store(store: Any, manifest: dict[str, Any]) -> Path:
    if not isinstance(store, (str, os.PathLike)):
        raise TypeError(f"store must be a folder path, got {type(store).__name__}")
    path = Path(store)
    if path.exists() and not path.is_dir():
        raise ValueError(f"store {store}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"store {store}: cannot create the folder ({exc.strerror or exc})") from exc
    remove_stale_temporaries(path)
    mpath = path / "sweep.json"
    if mpath.exists():
        try:
            old = json.loads(mpath.read_text())
        except (OSError, ValueError) as exc:
            raise ValueError(f"store {store}: sweep.json is not readable ({exc})") from exc
        if old != _json_ready(manifest):
            raise ValueError(f"store {store}: its cases were solved with other options ({old.get('options')}, "
                             f"replay={old.get('replay')}); these are {manifest['options']}, "
                             f"replay={manifest['replay']}: use another store")
    else:
        _write_json(mpath, manifest)
    return path


def _stored(store: Path, key: str, case: Mapping[str, Any]) -> Optional[dict[str, Any]]:
    """The record of a done case, or None (not done, or its files unreadable: solved again)."""
    jpath, npath = _record_path(store, key, ".json"), _record_path(store, key, ".npz")
    if not (jpath.is_file() and npath.is_file()):
        return None
    try:
        rec = json.loads(jpath.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(rec, dict) or any(rec.get(k) != v for k, v in case.items()):
        return None
    return rec


def _columns(records: Sequence[Mapping[str, Any]]) -> list[str]:
    params: list[str] = []
    inputs: list[str] = []
    for rec in records:
        params += [k for k in rec if k not in RECORD_FIELDS and k not in params]
        inputs += [k for k in (rec.get("peak_inputs") or {}) if k not in inputs]
    return (["case", *params, "success", "status", "iterations", "wall", "objective"] + [f"peak_{n}" for n in inputs]
            + ["peak_internal", "internal_name", "tracking_error", "warm_start", "message", "error", "path"])


def _row(rec: Mapping[str, Any], columns: Sequence[str]) -> dict[str, Any]:
    peaks = rec.get("peak_inputs") or {}
    return {c: (peaks.get(c[5:]) if c.startswith("peak_") and c != "peak_internal" else rec.get(c)) for c in columns}


def write_summary(store: Path, records: Sequence[Mapping[str, Any]]) -> list[Path]:
    """summary.csv (and summary.parquet where pyarrow imports) of ``records``, atomically; returns the paths."""
    columns = _columns(records)
    rows = [_row(r, columns) for r in records]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows({k: ("" if v is None else v) for k, v in row.items()} for row in rows)
    paths = [atomic_write(store / "summary.csv", lambda fh: fh.write(buf.getvalue().encode()))]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return paths
    table = pa.Table.from_pylist(rows)
    paths.append(atomic_write(store / "summary.parquet", lambda fh: pq.write_table(table, fh)))
    return paths


def read_summary(store: str | os.PathLike) -> list[dict[str, Any]]:
    """The records of a store's done cases (its case-*.json), in case order of the sweep that wrote them."""
    recs = []
    for p in Path(store).glob("case-*.json"):
        try:
            recs.append(json.loads(p.read_text()))
        except (OSError, ValueError):
            continue
    return sorted(recs, key=lambda r: r.get("case", 0))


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
    """max(1, cores // Dask threads) over the cluster's hosts, the smallest: workers × threads ≤ cores."""
    info = client.scheduler_info().get("workers", {})
    cores = client.run(os.cpu_count)
    per_host: dict[str, list[int]] = {}
    for addr, w in info.items():
        host = w.get("host", addr)
        c = cores.get(addr) or 1
        per_host.setdefault(host, [0, c])[0] += int(w.get("nthreads", 1))
        per_host[host][1] = c
    return max(1, min((c // max(n, 1) for n, c in per_host.values()), default=1))


def _start_cluster(workers: Optional[int], n_cases: int, retries: int, progress: _Progress) -> tuple[Any, Any, int]:
    import dask
    from dask.distributed import Client, LocalCluster

    cores = available_cores()
    n = positive_int(workers, "workers") if workers is not None else max(1, min(cores, n_cases))
    try:
        import bokeh  # noqa: F401  - the dashboard's dependency
        dashboard = True
    except ImportError:
        dashboard = False
    # A free port: the scheduler serves HTTP (the dashboard where bokeh is installed) either way, and
    # Dask's 8787 may be another cluster's.
    # allowed-failures: a case whose worker dies is retried `retries` times. worker-saturation 1: a worker
    # holds only the case it solves, so a worker that dies takes no queued innocent case's attempt with it.
    with dask.config.set({"distributed.scheduler.allowed-failures": retries,
                          "distributed.scheduler.worker-saturation": 1.0}):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0")
    client = Client(cluster)
    progress.say(f"sweep: {n} Dask worker{'s' if n != 1 else ''}, dashboard "
                 + (client.dashboard_link if dashboard else "off (pip install bokeh)"))
    return cluster, client, max(1, cores // n)


# ---------------------------------------------------------------------------------------------- sweep
def sweep(make_problem: Callable[..., Any], cases: Sequence[Mapping[str, Any]], store: str | os.PathLike, *,
          client: Any = None, workers: Optional[int] = None, threads: Optional[int] = None, retries: int = 2,
          replay: bool = True, warm_start: Optional[str] = None, progress: bool = True,
          **solve_options: Any) -> list[dict[str, Any]]:
    """Solves ``solve_dms(make_problem(**case), **solve_options)`` for every case on a Dask cluster and
    returns one record per case, in case order (the module's docstring says what the store holds).

    ``make_problem``: case parameters -> InverseDynamicsProblem; it is pickled to the workers (a
    module-level function or a functools.partial of one for workers on other hosts, e.g.
    ``functools.partial(umdms.examples.benchmark_problem, "cart-three-arms")``). ``cases``: dicts of
    parameters (numbers, strings, bools; :func:`grid`). ``client``: a ``dask.distributed.Client``, a
    scheduler address, or None for a LocalCluster of ``workers`` processes (default one per core, at most
    one per case) started and closed here. ``threads``: OpenMP threads of each solve (default: cores //
    Dask threads per host, at least 1). ``retries``: further attempts of a case that raises or whose
    worker dies. ``replay``: measure each solution's true tracking error (an open-loop replay, about
    1.5× a solve's time at N = 80). ``warm_start``: a parameter name; cases that differ only in it are
    solved in its order, each from its predecessor's Solution (which must cover the same [t0, tf]).

    A record: the case's parameters, ``case`` (its index), ``key``, ``success``, ``status``,
    ``message``, ``iterations``, ``objective``, ``wall`` (the solve's seconds on its worker),
    ``replay_wall``, ``peak_inputs`` ({input name: max |u|}), ``peak_internal`` (max |internal
    coordinate|), ``internal_name``, ``tracking_error`` (NaN without replay, inf where the replay
    fails), ``warm_start`` (the predecessor's key or None), ``path`` (the saved Solution) and
    ``error`` (None, or why the case failed without a solution; then the solve fields are None).
    Ctrl-C cancels the cases in flight, writes the summary of the finished ones and raises
    KeyboardInterrupt; rerunning with the same store resumes.
    """
    if not callable(make_problem):
        raise TypeError(f"make_problem must be callable (case parameters -> problem), got {type(make_problem).__name__}")
    cases = _check_cases(cases)
    retries = positive_int(retries, "retries", minimum=0)
    if threads is not None:
        threads = positive_int(threads, "threads")
    _check_solve_options(solve_options)
    if warm_start is not None and not all(warm_start in c for c in cases):
        raise ValueError(f"warm_start: {warm_start!r} is not a parameter of every case")
    try:
        json.dumps(_json_ready(solve_options), allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"solve_options must be plain values (numbers, strings, dicts of them): {exc}") from exc
    try:
        from dask.distributed import Client, as_completed
    except ImportError as exc:
        raise ModuleNotFoundError("umdms.sweep needs Dask's distributed scheduler: pip install 'umdms[sweep]'") from exc

    path = _open_store(store, {"format": _FORMAT, "options": solve_options, "replay": bool(replay)})
    keys = [case_key(c) for c in cases]
    records: list[Optional[dict[str, Any]]] = [_stored(path, k, c) for k, c in zip(keys, cases)]
    for i, rec in enumerate(records):
        if rec is not None:
            rec["case"] = i
    todo = [i for i, r in enumerate(records) if r is None]
    bar = _Progress(len(cases), len(cases) - len(todo), progress)
    if not todo:
        write_summary(path, records)  # type: ignore[arg-type]
        return records  # type: ignore[return-value]

    # warm-start chains: the cases to solve, grouped by their other parameters, in warm_start's order
    chains: list[list[int]] = [[i] for i in todo]
    if warm_start is not None:
        groups: dict[str, list[int]] = {}
        for i in todo:
            rest = {k: v for k, v in cases[i].items() if k != warm_start}
            groups.setdefault(case_key(rest), []).append(i)
        chains = [sorted(g, key=lambda i: cases[i][warm_start]) for g in groups.values()]
    successor = {c[j]: c[j + 1] for c in chains for j in range(len(c) - 1)}

    cluster, own_client = None, None
    if client is None:
        cluster, client, default_threads = _start_cluster(workers, len(todo), retries, bar)
        own_client = client
    else:
        if isinstance(client, str):
            client = own_client = Client(client)
        default_threads = _threads_per_solve(client)
    threads = threads or default_threads
    bar.say(f"sweep: {len(todo)} of {len(cases)} cases to solve ({len(cases) - len(todo)} in the store), "
            f"{threads} thread{'s' if threads != 1 else ''} per solve")

    def submit(i: int, warm: Optional[Solution], warm_key: Optional[str]) -> Any:
        fut = client.submit(solve_case, make_problem, cases[i], solve_options, threads, bool(replay), warm,
                            key=f"umdms-case-{keys[i]}-{time.monotonic_ns()}", pure=False, retries=retries)
        meta[fut.key] = (i, warm_key)
        return fut

    meta: dict[str, tuple[int, Optional[str]]] = {}
    # On the sweep's client's loop, not the default client's (as_completed's default): where the process
    # holds several clients, waiting on another loop never wakes. with_results: the results come the same way.
    pending = as_completed([submit(c[0], None, None) for c in chains], loop=client.loop, with_results=True,
                           raise_errors=False)
    last_summary = time.perf_counter()
    try:
        for fut, result in pending:
            i, warm_key = meta.pop(fut.key)
            base = {**cases[i], "case": i, "key": keys[i], "warm_start": warm_key}
            sol = None
            if fut.status == "finished":
                rec, sol = result
                npath = _record_path(path, keys[i], ".npz")
                sol.save(npath)
                records[i] = {**base, **rec, "path": str(npath), "error": None}
                _write_json(_record_path(path, keys[i], ".json"), records[i])
            else:
                exc = result[1] if isinstance(result, tuple) else result  # (type, value, traceback)
                why = "a worker died solving it" if type(exc).__name__ == "KilledWorker" else type(exc).__name__
                records[i] = {**base, **{k: None for k in RECORD_FIELDS if k not in base}, "success": False,
                              "error": f"{why}: {exc} (after {retries + 1} attempt{'s' if retries else ''})"}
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
        if own_client is not None:
            own_client.close()
        if cluster is not None:
            cluster.close()
    return records  # type: ignore[return-value]


# ---------------------------------------------------------------------------------------------- plot
def plot_sweep(records: Sequence[Mapping[str, Any]], x: Optional[str] = None, units: Optional[Mapping[str, str]] = None):
    """The summary against the parameters: per input its peak |u|, the peak |internal coordinate| and
    the true tracking error (log), over parameter ``x`` (default the first), one line per combination
    of the other parameters. Failed cases are left out and counted in the title; solves that did not
    converge are hollow markers. ``units``: {name: unit} for the axis labels, name an input's, the internal
    coordinate's or "tracking_error". Returns a Figure."""
    from matplotlib.figure import Figure

    records = list(records)
    if not records:
        raise ValueError("records is empty")
    params = [k for k in records[0] if k not in RECORD_FIELDS]
    if not params:
        raise ValueError("records: they have no parameters")
    x = params[0] if x is None else x
    if x not in params:
        raise ValueError(f"x must be one of the parameters {params}, got {x!r}")
    rest = [p for p in params if p != x]
    solved = [r for r in records if r.get("error") is None and r.get("peak_inputs")]
    inputs = list(solved[0]["peak_inputs"]) if solved else []
    internal = solved[0]["internal_name"] if solved else "internal"

    def unit(name: str) -> str:
        return f" [{units[name]}]" if units and units.get(name) else ""

    panels = [(f"peak |{n}|{unit(n)}", lambda r, n=n: r["peak_inputs"][n]) for n in inputs]
    panels += [(f"peak |{internal}|{unit(internal)}", lambda r: r["peak_internal"]),
               (f"true tracking error{unit('tracking_error')}", lambda r: r["tracking_error"])]
    cols = min(3, len(panels))
    rows = -(-len(panels) // cols)
    fig = Figure(figsize=(4.6 * cols, 3.4 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    groups: dict[str, list[Mapping[str, Any]]] = {}
    for r in solved:
        groups.setdefault(", ".join(f"{p} = {r[p]}" for p in rest), []).append(r)
    for ax, (label, value) in zip(axes, panels):
        for name, rs in groups.items():
            rs = sorted(rs, key=lambda r: r[x])
            xs = [r[x] for r in rs]
            ys = [np.nan if value(r) is None else float(value(r)) for r in rs]
            line, = ax.plot(xs, ys, "-", lw=1.0, label=name or None)
            for xi, yi, r in zip(xs, ys, rs):
                ax.plot([xi], [yi], "o", ms=4, color=line.get_color(), mfc=line.get_color() if r["success"] else "none")
        if label.startswith("true tracking error"):
            ax.set_yscale("log")
        ax.set_xlabel(x)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    if rest and len(groups) > 1:
        axes[0].legend(fontsize="small")
    failed = len(records) - len(solved)
    hollow = any(not r["success"] for r in solved)
    fig.suptitle(f"sweep of {len(records)} cases" + (f"; {failed} failed (not shown)" if failed else "")
                 + ("; hollow markers: not converged" if hollow else ""), fontsize="medium")
    return fig
