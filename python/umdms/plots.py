"""Plots of a solution (the content of the paper's Fig. 4): output error, phase diagram of the
internal coordinate, inputs. Figures are built with matplotlib's object API (no pyplot state), so
they work headless; :func:`save_plots` writes PNGs atomically."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import numpy as np
from matplotlib.figure import Figure

from ._checks import positive_int
from ._io import atomic_write, check_writable
from .solution import Solution

__all__ = ["plot_output_error", "plot_phase", "plot_inputs", "plot_summary", "save_plots", "plot_link_shapes",
           "plot_link_deformation", "plot_sweep"]


def _axes(ax: Any, sol: Solution, size=(6.0, 4.0)):
    """(figure, axes): the given axes, or a new figure titled with the solve's settings."""
    if ax is not None:
        return ax.figure, ax
    fig = Figure(figsize=size, layout="constrained")
    fig.suptitle(_settings_title(sol), fontsize="medium")
    return fig, fig.add_subplot()


def _settings_title(sol: Solution) -> str:
    st = sol.settings
    return (f"{sol.model.name}: {sol.method.upper()}, N = {st.get('N')}, M = {st.get('M')}, "
            f"rho_inf = {st.get('rho_inf')}" + ("" if sol.success else " (FAILED)"))


def _units(sol: Solution) -> tuple[list[str], list[str]]:
    """Units of the inputs (N, N m) and outputs (m, rad; "" for a linear combination), from the model's
    description."""
    inputs, outputs = [], []
    for kind, kw in sol.model.spec()["calls"]:
        if kind == "add_force_input":  # on a theta coordinate it is a torque
            inputs.append("N m" if kw.get("axis") == "theta" else "N")
        elif kind == "add_torque_input":
            inputs.append("N m")
        elif kind == "add_coordinate_output":
            outputs.append("rad" if kw.get("axis") == "theta" else "m")
        elif kind == "add_point_output":
            outputs += ["m", "m"]
        elif kind == "add_linear_output":
            outputs.append("")
    return inputs, outputs


def _joined(units: list[str]) -> str:
    distinct = list(dict.fromkeys(u for u in units if u))
    return f" [{', '.join(distinct)}]" if distinct and "" not in units else ""


def plot_output_error(sol: Solution, ax: Any = None) -> Figure:
    """The largest output error max_i |y_i − y_d,i| over time, log scale (paper Fig. 4a), as the CLI and
    :meth:`Solution.output_error` report it; circles at the shooting nodes. Errors below the rounding
    level of the outputs, ε·max|y_d| (the nodes, where the constraints hold to the last digits), are
    drawn on that level, a dashed line."""
    fig, ax = _axes(ax, sol)
    stride = int(sol.settings.get("M", 1))
    err = np.abs(sol.y - sol.y_desired).max(axis=1) if sol.y.size else np.zeros(len(sol.t))
    rounding = np.finfo(float).eps * max(1.0, float(np.abs(sol.y_desired).max()) if sol.y_desired.size else 1.0)
    shown = np.maximum(err, rounding)
    ax.semilogy(sol.t, shown, lw=1.0, label="every step")
    ax.semilogy(sol.t[::stride], shown[::stride], "o", ms=2.5, label="shooting nodes")
    ax.axhline(rounding, ls="--", lw=0.8, color="0.5", label=f"rounding level {rounding:.1e}")
    return _log_error_axes(fig, ax, "max |y_i - y_d,i|" + _joined(_units(sol)[1]), "output error")


def _log_error_axes(fig: Figure, ax: Any, ylabel: str, title: str) -> Figure:
    """The labels, legend and grid of an error-over-time plot."""
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize="small")
    ax.grid(True, which="both", alpha=0.3)
    return fig


def plot_tracking_error(sol: Solution, report: Any, ax: Any = None) -> Figure:
    """The true tracking error of :meth:`Solution.verify` over time, ‖y − y_d‖₂ of the open-loop replay,
    against the solve's own dense error and the local defect of each interval (at its end), log scale."""
    fig, ax = _axes(ax, sol)
    floor = np.finfo(float).eps * max(1.0, float(np.abs(report.y_desired).max()))
    ax.semilogy(report.t, np.maximum(np.linalg.norm(report.y - report.y_desired, axis=1), floor), lw=1.2,
                label=f"open-loop replay at h = {report.h:.3g} s (max {report.tracking_error:.2e})")
    if sol.y.size:
        ax.semilogy(sol.t, np.maximum(np.linalg.norm(sol.y - sol.y_desired, axis=1), floor), lw=0.8, alpha=0.7,
                    label="the solve's own dense grid")
    defects = report.local_defects[:, 0]
    if defects.size and np.any(np.isfinite(defects)):
        ax.semilogy(sol.t_nodes[1:], np.maximum(defects, floor), "o", ms=2.5,
                    label=f"local defect of each interval (max {report.discretization_error:.2e})")
    return _log_error_axes(fig, ax, "|y - y_d|" + _joined(_units(sol)[1]), "true tracking error")


def _internal_unit(sol: Solution) -> str:
    names = [n for n, c in zip(sol.model.coordinate_names, sol.internal_coefficients) if c != 0.0]
    angles = [n.split(".")[-1].startswith("theta") for n in names]
    return "rad" if names and all(angles) else "m" if names and not any(angles) else ""


def plot_phase(sol: Solution, ax: Any = None) -> Figure:
    """Phase diagram (internal coordinate, its rate), circles at the nodes, the start and end marked
    (paper Fig. 4b, 12)."""
    fig, ax = _axes(ax, sol)
    stride = int(sol.settings.get("M", 1))
    x, v = sol.internal, sol.internal_rate
    ax.plot(x, v, lw=1.0, label="every step")
    ax.plot(x[::stride], v[::stride], "o", ms=2.5, label="shooting nodes")
    ax.plot(x[:1], v[:1], "s", ms=6, mfc="none", label=f"t0 = {sol.t[0]:g} s")
    ax.plot(x[-1:], v[-1:], "D", ms=6, mfc="none", label=f"tf = {sol.t[-1]:g} s")
    name, unit = sol.internal_name, _internal_unit(sol)
    ax.set_xlabel(f"{name}" + (f" [{unit}]" if unit else ""))
    ax.set_ylabel(f"d{name}/dt" + (f" [{unit}/s]" if unit else ""))
    ax.set_title("internal dynamics")
    ax.legend(fontsize="small")
    ax.grid(True, alpha=0.3)
    return fig


def plot_inputs(sol: Solution, ax: Any = None) -> Figure:
    """Feedforward inputs over time (paper Fig. 4c), each with its unit."""
    fig, ax = _axes(ax, sol)
    units = _units(sol)[0]
    for j, name in enumerate(sol.model.input_names):
        unit = units[j] if j < len(units) else ""
        ax.plot(sol.t, sol.u[:, j], lw=1.0, label=f"{name} [{unit}]" if unit else name)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("u" + _joined(units))
    ax.set_title("feedforward inputs")
    ax.legend(fontsize="small")
    ax.grid(True, alpha=0.3)
    return fig


def plot_summary(sol: Solution) -> Figure:
    """The three panels side by side."""
    fig = Figure(figsize=(15.0, 4.2), layout="constrained")
    axes = fig.subplots(1, 3)
    plot_output_error(sol, axes[0])
    plot_phase(sol, axes[1])
    plot_inputs(sol, axes[2])
    fig.suptitle(_settings_title(sol))
    return fig


def _chain_indices(sol: Solution, nodes: Any) -> np.ndarray:
    """(n_nodes, 3) positions in q of (x, y, theta) of each node of the beam chain ``nodes`` (root to
    tip); ValueError naming the node that lacks a free coordinate, or the argument where it is not a
    list of at least two node names."""
    if isinstance(nodes, str) or not hasattr(nodes, "__len__"):
        raise TypeError(f"nodes must be a list of node names (root to tip), got {type(nodes).__name__}")
    nodes = list(nodes)
    if len(nodes) < 2:
        raise ValueError(f"nodes must name at least two nodes of a beam chain (root and tip), got {nodes!r}")
    for node in nodes:
        if not isinstance(node, str):
            raise TypeError(f"nodes: a node name must be a str, got {node!r}")
    return np.array([[sol.model.index(node, axis) for axis in ("x", "y", "theta")] for node in nodes])


def _chain_deformation(sol: Solution, idx: np.ndarray, q: np.ndarray):
    """For configurations q (k, r): node positions P (k, n, 2), their rigid continuation R (k, n, 2)
    (the root's position plus the reference arc length along the root's rotation: the chain clamped
    to the root's tangent and undeformed) and the rotations relative to the root (k, n)."""
    P = q[:, idx[:, :2]]
    ref = sol.model.q_ref[idx[:, :2]]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ref, axis=0), axis=1))])
    th0 = q[:, idx[0, 2]]
    tangent = np.stack([np.cos(th0), np.sin(th0)], axis=1)
    R = P[:, :1, :] + s[None, :, None] * tangent[:, None, :]
    return P, R, q[:, idx[:, 2]] - th0[:, None]


def plot_link_shapes(sol: Solution, nodes: Any, times: Any = None, ax: Any = None, scale: Optional[float] = None
                     ) -> Figure:
    """Snapshots of the mechanism with a flexible link: at each of ``times`` (default: 8 instants evenly
    over [t0, tf], taken at the nearest dense step) the rest of the mechanism as the polyline through
    the model's other nodes that have free x and y (in the model's order, ending at the link's root:
    for flexible_cart_arms the cart's hinge, arm 1 and arm 2) and the link as the polyline of its
    ``nodes`` (beam-chain node names, root to tip, each with free x, y, theta). The link's deformation,
    its displacement from the rigid continuation of the root's tangent, is drawn magnified ``scale``
    times (default: so that the largest deflection shows as 15 % of the link's length; stated in the
    title), as the deflection of a slender link is invisible at the scale of the arm. The tip's path
    over the whole motion is drawn thin. Lines: 2 per snapshot and 1 for the path.
    """
    idx = _chain_indices(sol, nodes)
    fig, ax = _axes(ax, sol, size=(7.0, 5.0))
    t = np.asarray(sol.t)
    if times is None:
        times = np.linspace(t[0], t[-1], 8)
    times = np.atleast_1d(np.asarray(times, dtype=float))
    if times.ndim != 1 or times.size == 0 or not np.all(np.isfinite(times)):
        raise ValueError("times must be a non-empty list of finite instants")
    if times.min() < t[0] - 1e-12 or times.max() > t[-1] + 1e-12:
        raise ValueError(f"times must lie in [{t[0]:g}, {t[-1]:g}] (the solution's interval), got "
                         f"[{times.min():g}, {times.max():g}]")
    k = np.abs(t[None, :] - times[:, None]).argmin(axis=1)
    P, R, _ = _chain_deformation(sol, idx, sol.q)
    length = float(np.linalg.norm(np.diff(sol.model.q_ref[idx[:, :2]], axis=0), axis=1).sum())
    if scale is None:
        peak = float(np.abs(P - R).max())
        scale = 1.0 if peak == 0.0 else max(1.0, 0.15 * length / peak)
    scale = float(scale)
    if not np.isfinite(scale) or scale <= 0.0:
        raise ValueError(f"scale must be a finite number > 0, got {scale}")
    chain = set(nodes)
    others = [kw["name"] for kind, kw in sol.model.spec()["calls"]
              if kind == "add_node" and kw["name"] not in chain and _has_free(sol.model, kw["name"], ("x", "y"))]
    oidx = np.array([[sol.model.index(n, a) for a in ("x", "y")] for n in others], dtype=int).reshape(-1, 2)
    colors = [f"C{i % 10}" for i in range(len(k))]
    ax.plot(P[:, -1, 0], P[:, -1, 1], lw=0.6, color="0.6", label="tip path")
    for j, (step, c) in enumerate(zip(k, colors)):
        rigid = np.vstack([sol.q[step, oidx], P[step, :1]])
        ax.plot(rigid[:, 0], rigid[:, 1], "o-", color=c, lw=1.5, ms=3, alpha=0.7)
        link = R[step] + scale * (P[step] - R[step])
        ax.plot(link[:, 0], link[:, 1], "-", color=c, lw=2.2, label=f"t = {t[step]:.2f} s")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"shapes (link deformation x{scale:.3g})")
    ax.legend(fontsize="x-small", ncol=2)
    ax.grid(True, alpha=0.3)
    return fig


def _has_free(model: Any, node: str, axes: tuple[str, ...]) -> bool:
    try:
        for axis in axes:
            model.index(node, axis)
    except ValueError:
        return False
    return True


def plot_link_deformation(sol: Solution, nodes: Any, ax: Any = None) -> Figure:
    """The deformation of a flexible link over time: the tip's deflection w [m], its displacement
    normal to the clamped tangent at the root (the rigid continuation of the body it is welded to), on
    ``ax``, and the tip rotation θ_tip − θ_root [rad] on a twin axis. ``nodes``: the beam chain's node
    names, root to tip (each with free x, y, theta). Lines: 1 on ``ax``, 1 on the twin."""
    idx = _chain_indices(sol, nodes)
    fig, ax = _axes(ax, sol)
    P, R, rot = _chain_deformation(sol, idx, sol.q)
    th0 = sol.q[:, idx[0, 2]]
    normal = np.stack([-np.sin(th0), np.cos(th0)], axis=1)
    w = np.einsum("ij,ij->i", P[:, -1] - R[:, -1], normal)
    ax.plot(sol.t, w, color="C0", lw=1.2, label="tip deflection w")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tip deflection w [m]", color="C0")
    twin = ax.twinx()
    twin.plot(sol.t, rot[:, -1], color="C3", lw=1.2, label="tip rotation")
    twin.set_ylabel(f"θ({nodes[-1]}) − θ({nodes[0]}) [rad]", color="C3")
    ax.set_title("link deformation")
    ax.grid(True, alpha=0.3)
    return fig


def save_plots(sol: Solution, directory: str | os.PathLike, dpi: int = 120, prefix: Optional[str] = None) -> list[Path]:
    """Write summary, output_error, phase and inputs PNGs into ``directory``; returns the paths.
    ``prefix`` (a plain file-name part, no folders) starts each file name. Each file is written
    atomically and only over a regular file (see :meth:`umdms.Solution.save`); ValueError, before any
    is written, where one of the names is a folder, a FIFO, a device or a symbolic link."""
    if not isinstance(sol, Solution):
        raise TypeError(f"sol must be a umdms.Solution, got {type(sol).__name__}")
    if prefix is not None and (not isinstance(prefix, str) or Path(prefix).name != prefix or prefix in (".", "..")):
        raise ValueError(f"prefix must be a plain file-name part without folders, got {prefix!r}")
    dpi = positive_int(dpi, "dpi", maximum=2400, why="a 2400-dpi summary is already ~100 MB of pixels")
    d = Path(directory)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:  # the folder is a file, or lies under one, or may not be created
        raise ValueError(f"directory {directory}: cannot create the folder ({exc.strerror or exc})") from None
    paths = plot_paths(d, prefix)
    for path in paths.values():  # all before the first: no half of the set written for a bad name
        check_writable(path)
    figs = {"summary": plot_summary(sol), "output_error": plot_output_error(sol), "phase": plot_phase(sol),
            "inputs": plot_inputs(sol)}
    return [atomic_write(paths[name], lambda fh, fig=fig: fig.savefig(fh, format="png", dpi=dpi))
            for name, fig in figs.items()]


PLOT_NAMES = ("summary", "output_error", "phase", "inputs")


def plot_paths(directory: str | os.PathLike, prefix: Optional[str] = None) -> dict[str, Path]:
    """The files :func:`save_plots` writes into ``directory``, by plot name (checked by the CLI before
    a solve)."""
    pre = f"{prefix}_" if prefix else ""
    return {name: Path(directory) / f"{pre}{name}.png" for name in PLOT_NAMES}


def plot_sweep(records: Sequence[Mapping[str, Any]], x: Optional[str] = None, units: Optional[Mapping[str, str]] = None):
    """The summary against the parameters: per input its peak |u|, the peak |internal coordinate| and
    the true tracking error (log), over parameter ``x`` (default the first), one line per combination
    of the other parameters. Failed cases are left out and counted in the title; solves that did not
    converge are hollow markers. ``units``: {name: unit} for the axis labels, name an input's, the internal
    coordinate's or "tracking_error". Returns a Figure."""
    from ._sweep_store import RECORD_FIELDS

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
