"""The store folder of a sweep (docs/sweeps.md §2): what is done, the records, the summary table.

    sweep.json          what every case was solved with: the solve options, replay, make_problem's name
    case-<key>.npz      a case's Solution (Solution.save, atomic)
    case-<key>.json     its record, written after the npz: the mark that the case is done
    summary.csv         one row per case in case order (and summary.parquet where pyarrow is installed)

Only the process that runs the sweep writes here, each file atomically.
"""
from __future__ import annotations

import csv
import functools
import hashlib
import io
import json
import os
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence

from ._io import atomic_write, remove_stale_temporaries, write_json
from .solution import _json_ready

# The fields of a record besides the case's parameters; a parameter may not take one of these names
# (nor start with peak_, the summary's prefix of the inputs' peaks).
RECORD_FIELDS = ("case", "key", "success", "status", "message", "iterations", "objective", "wall", "replay_wall",
                 "peak_inputs", "peak_internal", "internal_name", "tracking_error", "warm_start", "path", "error")
FORMAT = "umdms.sweep/1"
INPUT_PEAK = "peak_u_"  # summary column of an input's peak: peak_u_<input name>


def case_key(case: Mapping[str, Any]) -> str:
    """16 hex digits of the SHA-256 of the case's parameters as canonical JSON (sorted names): the
    name of the case's files in a store. 50 and 50.0 are different cases."""
    return hashlib.sha256(json.dumps(case, sort_keys=True).encode()).hexdigest()[:16]


def describe(make_problem: Callable[..., Any]) -> str:
    """A name for make_problem that a rerun compares: module.qualname, and a partial's arguments."""
    if isinstance(make_problem, functools.partial):
        args = ", ".join([*map(repr, make_problem.args), *(f"{k}={v!r}" for k, v in sorted(make_problem.keywords.items()))])
        return f"partial({describe(make_problem.func)}, {args})"
    return f"{getattr(make_problem, '__module__', '?')}.{getattr(make_problem, '__qualname__', type(make_problem).__name__)}"


def record_path(store: Path, key: str, suffix: str) -> Path:
    return store / f"case-{key}{suffix}"


def open_store(store: Any, manifest: dict[str, Any]) -> Path:
    """The store folder, created if need be; ValueError where it is not a folder or its sweep.json says
    its cases were solved otherwise than ``manifest``."""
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
        new = _json_ready(manifest)
        if old != new:
            diff = [k for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)]
            raise ValueError(f"store {store}: its cases were solved otherwise ("
                             + "; ".join(f"{k}: {old.get(k)!r} there, {new.get(k)!r} here" for k in diff)
                             + "): use another store")
    else:
        write_json(mpath, _json_ready(manifest))
    return path


def stored(store: Path, key: str, case: Mapping[str, Any], index: int) -> Optional[dict[str, Any]]:
    """The record of a done case, as case ``index`` of this sweep (its json rewritten where it was
    another index), with ``path`` where the npz is now; None where it is not done or its files are
    unreadable (then it is solved again)."""
    jpath, npath = record_path(store, key, ".json"), record_path(store, key, ".npz")
    if not (jpath.is_file() and npath.is_file()):
        return None
    try:
        rec = json.loads(jpath.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(rec, dict) or any(rec.get(k) != v for k, v in case.items()):
        return None
    if rec.get("case") != index:
        rec["case"] = index
        write_json(jpath, rec, allow_nan=True)
    rec["path"] = str(npath)
    return rec


def _columns(records: Sequence[Mapping[str, Any]]) -> list[str]:
    params: list[str] = []
    inputs: list[str] = []
    for rec in records:
        params += [k for k in rec if k not in RECORD_FIELDS and k not in params]
        inputs += [k for k in (rec.get("peak_inputs") or {}) if k not in inputs]
    return (["case", *params, "success", "status", "iterations", "wall", "objective"]
            + [INPUT_PEAK + n for n in inputs]
            + ["peak_internal", "internal_name", "tracking_error", "warm_start", "message", "error", "path"])


def _row(rec: Mapping[str, Any], columns: Sequence[str]) -> dict[str, Any]:
    peaks = rec.get("peak_inputs") or {}
    return {c: (peaks.get(c[len(INPUT_PEAK):]) if c.startswith(INPUT_PEAK) else rec.get(c)) for c in columns}


def write_summary(store: Path, records: Sequence[Mapping[str, Any]]) -> list[Path]:
    """summary.csv of ``records``, and summary.parquet where pyarrow imports and each column has one
    type (else a stale one is removed); atomically. Returns the paths written."""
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
    parquet = store / "summary.parquet"
    try:
        table = pa.Table.from_pylist(rows)
    except (pa.ArrowException, TypeError, ValueError):  # a parameter of several types (1.0 and "soft")
        parquet.unlink(missing_ok=True)
        return paths
    paths.append(atomic_write(parquet, lambda fh: pq.write_table(table, fh)))
    return paths


def read_summary(store: str | os.PathLike) -> list[dict[str, Any]]:
    """The records of a store's done cases (its case-*.json), in the case order of the last sweep that
    ran on it."""
    recs = []
    for p in Path(store).glob("case-*.json"):
        try:
            rec = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
        rec["path"] = str(p.with_suffix(".npz"))
        recs.append(rec)
    return sorted(recs, key=lambda r: r.get("case", 0))
