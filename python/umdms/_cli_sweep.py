"""``umdms sweep EXAMPLE``: a design study over a benchmark's parameters (umdms.sweep), its store and plot."""
from __future__ import annotations

import argparse
import functools
import math
from pathlib import Path
from typing import Any

import numpy as np

from ._extrapolation import INTEGRATORS
from ._io import atomic_write, check_writable
from .examples.studies import STUDY_PARAMETERS, benchmark_problem, check_study_parameters

_PLOT = "sweep.png"


def add_parser(sub: Any, examples: tuple[str, ...]) -> argparse.ArgumentParser:
    params = "; ".join(f"{ex}: " + ", ".join(f"{k} ({v})" for k, v in STUDY_PARAMETERS[ex].items())
                       for ex in examples)
    p = sub.add_parser("sweep", help="solve a benchmark over a grid of parameters on Dask; writes a store and a plot",
                       description="Solves EXAMPLE for every combination of the parameters' values (umdms.sweep) "
                       f"and plots peak inputs, peak internal motion and tracking error against them. Parameters: {params}.")
    p.add_argument("example", choices=examples)
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUES",
                   help="a parameter's values: a,b,c or start:stop:num (num values, both ends included); repeatable")
    p.add_argument("--config", default=None, metavar="FILE.toml",
                   help="[parameters] NAME = [values] or {start, stop, num}; [solve] N, M, integrator, tol, "
                        "max_iter; --param and the flags given on the command line win")
    p.add_argument("--store", default="umdms-sweep", help="the store folder; a rerun resumes (default umdms-sweep)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running Dask scheduler (tcp://host:8786); default: a local cluster")
    p.add_argument("--workers", type=int, default=None, help="local cluster's worker processes (default: one per core)")
    p.add_argument("--threads", type=int, default=None, help="OpenMP threads per solve (default: cores / workers)")
    p.add_argument("--retries", type=int, default=2, help="attempts after a case raises or its worker dies (default 2)")
    p.add_argument("--warm-start", default=None, metavar="NAME",
                   help="solve along this parameter from the previous case's solution (same [t0, tf] only)")
    p.add_argument("--no-replay", action="store_true", help="skip the open-loop replay (no tracking error)")
    p.add_argument("--N", type=int, default=None, help="shooting intervals (default 80)")
    p.add_argument("--M", type=int, default=None, help="steps per interval (default 5)")
    p.add_argument("--integrator", choices=INTEGRATORS, default=None, help="default generalized-alpha")
    p.add_argument("--tol", type=float, default=None, help="NLP tolerance (default 1e-6)")
    p.add_argument("--max-iter", type=int, default=None, help="NLP iterations at most (default 100)")
    p.add_argument("--quiet", action="store_true", help="no progress")
    return p


def _integer(text: str) -> bool:
    return text.strip().lstrip("+-").isdigit()


def _range(start: Any, stop: Any, num: Any, name: str) -> list[Any]:
    """num values from start to stop, both included; integers where both ends are and every value is."""
    try:
        a, b, n = float(start), float(stop), int(num)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: start:stop:num needs two numbers and a count, got {start}:{stop}:{num}") from None
    if n < 1:
        raise ValueError(f"{name}: num must be >= 1, got {n}")
    values = np.linspace(a, b, n).tolist()
    if _integer(str(start)) and _integer(str(stop)) and all(v == round(v) for v in values):  # 2:8:4 -> 2, 4, 6, 8
        return [int(round(v)) for v in values]
    return values


def _values(text: str, name: str) -> list[Any]:
    """--param's VALUES: a,b,c or start:stop:num."""
    if text.count(":") == 2:
        return _range(*text.split(":"), f"--param {name}")
    out = []
    for v in text.split(","):
        try:
            out.append(int(v) if _integer(v) else float(v))
        except ValueError:
            raise ValueError(f"--param {name}: {v!r} is not a number") from None
    return out


def _axis(value: Any, name: str) -> list[Any]:
    """A TOML [parameters] entry: a list of values or {start, stop, num}."""
    if isinstance(value, dict):
        if set(value) != {"start", "stop", "num"}:
            raise ValueError(f"{name}: a range is {{start, stop, num}}, got keys {sorted(value)}")
        return _range(value["start"], value["stop"], value["num"], name)
    if isinstance(value, list):
        return value
    raise ValueError(f"{name}: give a list of values or {{start, stop, num}}, got {value!r}")


def _read_config(path: str) -> dict[str, Any]:
    try:
        import tomllib
    except ImportError:  # Python 3.10
        try:
            import tomli as tomllib  # type: ignore[no-redef]
        except ImportError:
            raise ValueError("--config: reading TOML needs Python >= 3.11 or pip install tomli") from None
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except OSError as exc:
        raise ValueError(f"--config {path}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"--config {path}: not valid TOML ({exc})") from None
    unknown = sorted(set(data) - {"parameters", "solve"})
    if unknown:
        raise ValueError(f"--config {path}: unknown table {unknown[0]!r} (known: parameters, solve)")
    solve = data.get("solve", {})
    bad = sorted(set(solve) - {"N", "M", "integrator", "tol", "max_iter"})
    if bad:
        raise ValueError(f"--config {path}: [solve] has no setting {bad[0]!r} (known: N, M, integrator, tol, max_iter)")
    return data


def run(args: argparse.Namespace, flexible_solve: dict[str, Any]) -> int:
    from ._sweep import RECORD_FIELDS, grid, sweep
    from .plots import plot_sweep

    config = _read_config(args.config) if args.config else {}
    axes = {name: _axis(v, f"[parameters] {name}") for name, v in config.get("parameters", {}).items()}
    for item in args.param:
        name, eq, text = item.partition("=")
        if not eq or not name:
            raise ValueError(f"--param: give NAME=VALUES, got {item!r}")
        axes[name.strip()] = _values(text, name.strip())
    if not axes:
        raise ValueError(f"--param: give at least one parameter (of {args.example}: "
                         f"{', '.join(STUDY_PARAMETERS[args.example])})")
    for name in axes:
        if name not in STUDY_PARAMETERS[args.example]:
            raise ValueError(f"--param {name}: not a parameter of {args.example} "
                             f"(its parameters: {', '.join(STUDY_PARAMETERS[args.example])})")
    cases = grid(**axes)
    for case in cases:  # every case's parameters in range before a worker starts
        check_study_parameters(args.example, case)
    solve = {"N": 80, "M": 5, **config.get("solve", {})}
    for key in ("N", "M", "integrator", "tol", "max_iter"):
        if getattr(args, key) is not None:
            solve[key] = getattr(args, key)
    if args.example == "flexible-cart-arms":
        solve = {**flexible_solve, **solve}
    store = Path(args.store)
    if store.is_dir():  # a plot name that cannot be written is found before the solves
        check_writable(store / _PLOT)
    try:
        records = sweep(functools.partial(benchmark_problem, args.example), cases, store, client=args.scheduler, workers=args.workers,
                        threads=args.threads, retries=args.retries, replay=not args.no_replay,
                        warm_start=args.warm_start, progress=not args.quiet, **solve)
    except KeyboardInterrupt:
        return 130
    from .plots import _internal_unit, _joined, _units

    solved = [r for r in records if r.get("error") is None]
    units = {}
    if solved:
        from .solution import load
        sol = load(solved[0]["path"])
        inputs, outputs = _units(sol)
        units = {**dict(zip(sol.model.input_names, inputs)), sol.internal_name: _internal_unit(sol),
                 "tracking_error": _joined(outputs).strip(" []")}
    fig = plot_sweep(records, units=units)
    plot = atomic_write(store / _PLOT, lambda fh: fig.savefig(fh, format="png", dpi=120))
    ok = sum(bool(r["success"]) for r in records)
    print(f"{ok} of {len(records)} cases converged"
          + (f"; {len(records) - len(solved)} failed without a solution" if len(solved) < len(records) else ""))
    params = [k for k in records[0] if k not in RECORD_FIELDS]
    width = max(len(p) for p in params)
    print("  ".join(f"{p:>{width}}" for p in params) + "  success  iters  peak |u|" + " " * 16 + "peak |internal|  tracking [m]")
    for r in records:
        peaks = ", ".join(f"{v:.4g}" for v in (r.get("peak_inputs") or {}).values()) or "-"
        te = r.get("tracking_error")
        print("  ".join(f"{r[p]:>{width}}" for p in params) + f"  {str(bool(r['success'])):>7}  "
              f"{r['iterations'] if r['iterations'] is not None else '-':>5}  {peaks:<24}"
              f"{r['peak_internal'] if r['peak_internal'] is not None else math.nan:>15.4g}  "
              f"{te if te is not None else math.nan:>12.3g}")
    print(f"wrote {store / 'summary.csv'}, {plot}")
    return 0 if ok == len(records) else 1
