"""Results of an inverse dynamics solve: node and dense arrays, status, history, save/load."""
from __future__ import annotations

import json
import math
import os
import stat
import zipfile
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from ._checks import INT32_MAX, count, show_number
from ._io import atomic_write
from .model import Model

__all__ = ["Solution", "load"]

_ARRAYS = ("t_nodes", "q_nodes", "v_nodes", "u_nodes", "t", "q", "v", "u", "lam", "y", "y_desired",
           "y_desired_nodes", "internal_coefficients", "internal_iterates")
_FORMAT = "umdms.solution/1"


@dataclass
class Solution:
    """Feedforward inputs and the motion they produce.

    Node arrays (N + 1 rows): ``t_nodes``, ``q_nodes`` (r), ``v_nodes`` (r), ``u_nodes`` (s),
    ``y_desired_nodes`` (n_y). Dense arrays over every integration step (N M + 1 rows), recomputed
    by integrating each interval from the optimal node values: ``t``, ``q``, ``v``, ``u`` (linear in
    each interval, eq. 19), ``lam``, ``y``, ``y_desired``.

    ``success``, ``status`` (Ipopt's code), ``message``; ``iterations`` (over all attempts: a solve
    that falls back to Ipopt counts both); ``history`` (one dict per iteration: iteration, objective,
    inf_pr, inf_du, time, and the attempt and solver it belongs to; iteration and time restart with
    each attempt); ``internal_iterates`` (one row per iterate of the last attempt, N + 1), the
    internal coordinate at the nodes at each iterate
    (paper Fig. 7); ``timings`` (total, evaluation, solver, initial_guess, dense in s, and
    ``evaluations``, the number of NLP evaluations); ``settings``.

    ``repr`` is a one-line summary; ``==`` compares every field, arrays included (``load(save(s)) == s``).
    """

    model: Model
    method: str
    t_nodes: np.ndarray
    q_nodes: np.ndarray
    v_nodes: np.ndarray
    u_nodes: np.ndarray
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    lam: np.ndarray
    y: np.ndarray
    y_desired: np.ndarray
    y_desired_nodes: np.ndarray
    internal_coefficients: np.ndarray
    internal_name: str
    success: bool
    status: int
    message: str
    iterations: int
    objective: float
    history: list[dict[str, float]] = field(default_factory=list)
    internal_iterates: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    timings: dict[str, float] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)

    def __repr__(self) -> str:
        n = len(self.t_nodes) - 1
        return (f"<umdms.Solution {self.method.upper()} of {self.model.name!r}: N = {n}, "
                f"{'success' if self.success else 'FAILED'} (status {self.status}), "
                f"{count(self.iterations, 'iteration')}, J = {_number(self.objective)}>")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Solution):
            return NotImplemented
        for f in fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if f.name == "model":
                if a.spec() != b.spec():
                    return False
            elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                if not np.array_equal(np.asarray(a), np.asarray(b), equal_nan=np.asarray(a).dtype.kind == "f"):
                    return False
            elif not _same(a, b):
                return False
        return True

    __hash__ = None  # mutable arrays inside: not hashable

    # The solve's desired trajectory, for verify(): set by the solvers, not a field (neither saved nor
    # compared: a loaded Solution has none). last_verify: the report of a verify() the solve already ran
    # (an accuracy request's last round), likewise not saved.
    trajectory = None
    last_verify = None

    def __getstate__(self) -> dict[str, Any]:
        """Pickle without a trajectory that does not pickle (a class defined in a function): a Solution
        must pickle whatever y_d it was solved for; verify() then needs the trajectory given."""
        import pickle

        state = dict(self.__dict__)
        if state.get("trajectory") is not None:
            try:
                pickle.dumps(state["trajectory"])
            except Exception:  # noqa: BLE001 - any failure to pickle it: leave it out
                state["trajectory"] = None
        return state

    # ------------------------------------------------------------------ derived quantities
    @property
    def internal(self) -> np.ndarray:
        """The internal coordinate (e.g. β) at every step."""
        return self.q @ self.internal_coefficients

    @property
    def internal_rate(self) -> np.ndarray:
        """Its rate (e.g. β̇) at every step."""
        return self.v @ self.internal_coefficients

    def output_error(self) -> dict[str, Any]:
        """|y − y_d| per output: ``dense`` (N M + 1, n_y) and ``nodes`` (N + 1, n_y) arrays, and their
        largest entries. "Dense" is every step of the dense arrays, i.e. of each interval integrated
        from its optimal node values (the NLP's own discretization). Replaying the inputs open loop
        from the first node (:func:`umdms.simulate`) is another computation: one integration carries
        the pseudo-acceleration across the nodes, where DMS starts each interval afresh, and nothing
        corrects the continuity residuals the tolerance leaves; on the benchmark at N = 80 it gave
        4.2e-6 m against the 6.5e-7 m here (both well within the 1e-4 m of the paper's accuracy)."""
        dense = np.abs(self.y - self.y_desired)
        stride = int(self.settings.get("M", 1))
        nodes = dense[::stride]
        return {"dense": dense, "nodes": nodes, "dense_max": float(dense.max()), "nodes_max": float(nodes.max())}

    def verify(self, trajectory: Any = None, **options: Any) -> Any:
        """The true tracking error: the inputs replayed open loop on a refined step, and the local
        defects of each interval (:func:`umdms.verify.verify`, which takes the ``options``). A Solution
        from a solve keeps its desired trajectory; one loaded from a file needs ``trajectory``."""
        from .verify import verify

        return verify(self, trajectory, **options)

    def summary(self) -> dict[str, Any]:
        """The scalars of the solve (status, iterations, objective, max |internal|, output errors,
        timings, settings) as a JSON-ready dict (NaN and inf as None: a failed solve's objective): what
        the CLI writes to summary.json."""
        err = self.output_error()
        return _json_ready({"method": self.method, "success": self.success, "status": self.status,
                            "message": self.message, "iterations": self.iterations, "objective": self.objective,
                            "max_abs_internal": float(np.max(np.abs(self.internal))),
                            "internal_name": self.internal_name,
                            "output_error_nodes_max": err["nodes_max"], "output_error_dense_max": err["dense_max"],
                            "timings": self.timings, "settings": self.settings})

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | os.PathLike) -> Path:
        """Write one ``.npz`` (arrays plus JSON metadata, no pickle), atomically: a temporary file in
        the same folder is renamed over ``path`` only once it is complete.

        Only a regular file is replaced, keeping its permissions. ValueError, naming ``path``, where
        it is a folder, a FIFO, a device, a socket or a symbolic link (refused rather than followed:
        renaming over a link's target would bypass the kernel's protection of links in shared
        folders). Temporary files that a killed writer left in the folder are removed
        (only those whose process is gone)."""
        path = Path(path)
        meta = {"format": _FORMAT, "model": self.model.spec(), "method": self.method,
                "internal_name": self.internal_name, "success": self.success, "status": self.status,
                "message": self.message, "iterations": self.iterations, "objective": self.objective,
                "history": self.history, "timings": self.timings, "settings": self.settings}
        arrays = {name: np.asarray(getattr(self, name)) for name in _ARRAYS}
        atomic_write(path, lambda fh: np.savez(fh, metadata=np.array(json.dumps(meta)), **arrays))
        return path


def _number(x: Any) -> str:
    """x in 6 digits where it is a float (or converts to one), else as show_number prints it: a repr
    must not fail on the value of a field (an integer beyond the float range, a string)."""
    try:
        return f"{float(x):.6g}"
    except (TypeError, ValueError, OverflowError):
        return show_number(x)


def _same(a: Any, b: Any) -> bool:
    """Equality of metadata values, with NaN equal to NaN (a failed solve's objective, a history
    entry's dual infeasibility), also inside lists and dicts."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b)


def _json_ready(value: Any) -> Any:
    """value with NaN and ±inf as None (JSON has no such numbers), inside lists and dicts too."""
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def _array_header(z: Any, name: str) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype of the archive's array ``name`` from its header, before its data are read:
    a small file must not make load allocate more than the file holds, so the array must be stored
    uncompressed, as save writes it, and its header must describe the bytes that follow it."""
    info = z.zip.getinfo(f"{name}.npy")
    if info.compress_type != zipfile.ZIP_STORED:
        raise ValueError(f"{name} is compressed (save stores arrays uncompressed)")
    with z.zip.open(info) as fh:
        version = np.lib.format.read_magic(fh)
        read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
        shape, _, dtype = read(fh)
        data = info.file_size - fh.tell()
    if math.prod(shape) * dtype.itemsize != data:  # numpy allocates the header's shape before it reads
        raise ValueError(f"{name}: its header says {shape} of {dtype}, its data hold {data} bytes")
    return shape, dtype


def _check_contents(meta: dict[str, Any], headers: dict[str, tuple[tuple[int, ...], np.dtype]], model: Model) -> None:
    """ValueError unless the metadata have their types and the arrays the shapes of one solution of
    ``model``: N + 1 nodes and N M + 1 dense rows (M from the settings)."""
    for key, kind in (("method", str), ("internal_name", str), ("message", str), ("success", bool),
                      ("history", list), ("timings", dict), ("settings", dict)):
        if key in meta and not isinstance(meta[key], kind):
            raise ValueError(f"{key} is not a {kind.__name__}")
    for key in ("status", "iterations"):
        if not isinstance(meta[key], int) or isinstance(meta[key], bool):
            raise ValueError(f"{key} is not an integer")
        if not -INT32_MAX - 1 <= meta[key] <= INT32_MAX:  # the solvers' codes and counts are C ints
            raise ValueError(f"{key} = {show_number(meta[key])} is beyond the range of an int")
    if meta["iterations"] < 0:
        raise ValueError("iterations is negative")
    if not isinstance(meta["objective"], (int, float)) or isinstance(meta["objective"], bool):
        raise ValueError("objective is not a number")
    # JSON holds integers of any size; a solution's numbers are floats (NaN and inf: a failed solve).
    _check_numbers({k: meta[k] for k in ("objective", "history", "timings", "settings") if k in meta})
    if not all(isinstance(h, dict) for h in meta.get("history", [])):
        raise ValueError("history is not a list of dicts")
    M = meta.get("settings", {}).get("M", 1)
    if not isinstance(M, int) or isinstance(M, bool) or M < 1:
        raise ValueError("settings['M'] is not a positive integer")
    for name, (shape, dtype) in headers.items():
        if dtype.kind != "f":
            raise ValueError(f"{name} holds {dtype}, not floating-point numbers")
    nodes = headers["t_nodes"][0]
    if len(nodes) != 1 or nodes[0] < 2:
        raise ValueError(f"t_nodes has shape {nodes}, not (N + 1,) with N >= 1")
    n, r, s = nodes[0], model.nq, model.n_inputs
    k, m, ny = (n - 1) * M + 1, model.n_constraints, model.n_outputs
    expected = {"t_nodes": (n,), "q_nodes": (n, r), "v_nodes": (n, r), "u_nodes": (n, s), "y_desired_nodes": (n, ny),
                "t": (k,), "q": (k, r), "v": (k, r), "u": (k, s), "lam": (k, m), "y": (k, ny), "y_desired": (k, ny),
                "internal_coefficients": (r,)}
    for name, shape in expected.items():
        if headers[name][0] != shape:
            raise ValueError(f"{name} has shape {headers[name][0]}, expected {shape} (N = {n - 1}, M = {M}, "
                             f"and the model's sizes)")
    iterates = headers["internal_iterates"][0]
    if len(iterates) != 2 or (iterates[0] > 0 and iterates[1] != n):
        raise ValueError(f"internal_iterates has shape {iterates}, expected (iterates, {n})")


def _check_numbers(value: Any, where: str = "") -> None:
    """ValueError naming the entry where an integer inside ``value`` (dicts and lists) is beyond the
    float range: formatting it as a float (repr, plots, summary) would raise OverflowError."""
    if isinstance(value, dict):
        for k, v in value.items():
            _check_numbers(v, f"{where}[{k!r}]" if where else str(k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _check_numbers(v, f"{where}[{i}]")
    elif isinstance(value, int) and not isinstance(value, bool) and abs(value) > _FLOAT_MAX:
        raise ValueError(f"{where} = {show_number(value)} is beyond the floating-point range")


_FLOAT_MAX = int(np.finfo(np.float64).max)


def load(path: str | os.PathLike) -> Solution:
    """Read a solution written by :meth:`Solution.save`. Raises FileNotFoundError for a missing file
    and ValueError, naming the file, for one that is not a regular file or not a complete umdms
    solution (wrong types, shapes that do not fit together or the model, compressed arrays)."""
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    if not stat.S_ISREG(os.stat(path).st_mode):  # a FIFO would block open(), a folder fail in it
        raise ValueError(f"{path}: not a regular file")
    try:
        with open(path, "rb") as fh:  # our handle, closed on any error (np.load's own leaks on a bad zip)
            z = np.load(fh, allow_pickle=False)
            if not hasattr(z, "files"):
                raise ValueError("a single array, not an .npz archive")
            if "metadata" not in z.files:
                raise ValueError("no metadata")
            _array_header(z, "metadata")
            meta = json.loads(str(z["metadata"]))
            if not isinstance(meta, dict) or meta.get("format") != _FORMAT:
                raise ValueError(f"unknown format {meta.get('format') if isinstance(meta, dict) else None!r}")
            missing = [name for name in _ARRAYS if name not in z.files]
            missing += [f.name for f in fields(Solution) if f.name not in meta and f.name not in _ARRAYS
                        and f.default is MISSING and f.default_factory is MISSING]
            if missing:
                raise ValueError(f"missing {', '.join(missing)}")
            model = Model.from_spec(meta["model"])
            _check_contents(meta, {name: _array_header(z, name) for name in _ARRAYS}, model)
            arrays = {name: z[name] for name in _ARRAYS}
        kw = {f.name: meta[f.name] for f in fields(Solution) if f.name in meta and f.name != "model"}
        kw["objective"] = float(kw["objective"])  # a whole number in the JSON reads as an int
        return Solution(model=model, **kw, **arrays)
    except (ValueError, TypeError, KeyError, zipfile.BadZipFile, EOFError, RecursionError) as exc:  # not I/O errors
        raise ValueError(f"{path}: not a umdms solution file, or a damaged one ({exc})") from exc
