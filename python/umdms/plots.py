"""Plots of a solution (the content of the paper's Fig. 4): output error, phase diagram of the
internal coordinate, inputs. Figures are built with matplotlib's object API (no pyplot state), so
they work headless; :func:`save_plots` writes PNGs atomically."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Optional

import numpy as np
from matplotlib.figure import Figure

from ._checks import positive_int
from ._io import atomic_write
from .solution import Solution

__all__ = ["plot_output_error", "plot_phase", "plot_inputs", "plot_summary", "save_plots"]


def _axes(ax: Any, size=(6.0, 4.0)):
    if ax is not None:
        return ax.figure, ax
    fig = Figure(figsize=size, layout="constrained")
    return fig, fig.add_subplot()


def plot_output_error(sol: Solution, ax: Any = None) -> Figure:
    """‖y − y_d‖ over time, log scale (paper Fig. 4a); circles at the shooting nodes."""
    fig, ax = _axes(ax)
    floor = 1e-17  # exact zeros have no logarithm
    stride = int(sol.settings.get("M", 1))
    err = np.maximum(np.linalg.norm(sol.y - sol.y_desired, axis=1), floor)
    ax.semilogy(sol.t, err, lw=1.0, label="every step")
    ax.semilogy(sol.t[::stride], err[::stride], "o", ms=2.5, label="shooting nodes")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|y - y_d|")
    ax.set_title("output error")
    ax.legend(fontsize="small")
    ax.grid(True, which="both", alpha=0.3)
    return fig


def plot_phase(sol: Solution, ax: Any = None) -> Figure:
    """Phase diagram (internal coordinate, its rate), circles at the nodes (paper Fig. 4b, 12)."""
    fig, ax = _axes(ax)
    stride = int(sol.settings.get("M", 1))
    ax.plot(sol.internal, sol.internal_rate, lw=1.0)
    ax.plot(sol.internal[::stride], sol.internal_rate[::stride], "o", ms=2.5)
    name = sol.internal_name
    ax.set_xlabel(f"{name} [rad]")
    ax.set_ylabel(f"d{name}/dt [rad/s]")
    ax.set_title("internal dynamics")
    ax.grid(True, alpha=0.3)
    return fig


def plot_inputs(sol: Solution, ax: Any = None) -> Figure:
    """Feedforward inputs over time (paper Fig. 4c)."""
    fig, ax = _axes(ax)
    for j, name in enumerate(sol.model.input_names):
        ax.plot(sol.t, sol.u[:, j], lw=1.0, label=name)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("u")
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
    fig.suptitle(f"{sol.model.name}: {sol.method.upper()}, N = {sol.settings.get('N')}, "
                 f"M = {sol.settings.get('M')}, rho_inf = {sol.settings.get('rho_inf')}")
    return fig


def save_plots(sol: Solution, directory: str | os.PathLike, dpi: int = 120, prefix: Optional[str] = None) -> list[Path]:
    """Write summary, output_error, phase and inputs PNGs into ``directory``; returns the paths.
    ``prefix`` (a plain file-name part, no folders) starts each file name."""
    if not isinstance(sol, Solution):
        raise TypeError(f"sol must be a umdms.Solution, got {type(sol).__name__}")
    if prefix is not None and (not isinstance(prefix, str) or Path(prefix).name != prefix or prefix in (".", "..")):
        raise ValueError(f"prefix must be a plain file-name part without folders, got {prefix!r}")
    dpi = positive_int(dpi, "dpi")
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    pre = f"{prefix}_" if prefix else ""
    figs = {"summary": plot_summary(sol), "output_error": plot_output_error(sol), "phase": plot_phase(sol),
            "inputs": plot_inputs(sol)}
    return [atomic_write(d / f"{pre}{name}.png", lambda fh, fig=fig: fig.savefig(fh, format="png", dpi=dpi))
            for name, fig in figs.items()]
