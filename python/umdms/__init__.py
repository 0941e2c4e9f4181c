"""umdms: feedforward control of underactuated and flexible manipulators.

Models are planar multibody systems in absolute nodal coordinates (an index-3 DAE)
built with :class:`ModelBuilder`; the numerics run in the C++ core ``umdms._core`` (the build for this
CPU, see :data:`core_build`).
"""
from ._select_core import load_core as _load_core

_core = _load_core()  # umdms._core from here on: the build of the C++ core for this CPU
core_build: str = _core.build  # "x86-64-v3" (AVX2/FMA kernels) or "baseline"

from .model import Evaluation, Fixed, Model, ModelBuilder, fixed, rectangular_section
from .statics import (
    Equilibrium,
    ZeroDynamics,
    equilibrium_rate,
    solve_kinematics,
    static_equilibrium,
    zero_dynamics,
    zero_dynamics_poles,
)
from .integrator import (
    IntegrationError,
    IntervalMap,
    SimulationResult,
    generalized_alpha_parameters,
    interval_map,
    project_state,
    simulate,
)
from . import problem as objective
from . import trajectory
from .problem import InverseDynamicsProblem
from .shooting import solve_dms
from .solution import Solution, load
from .transcription import solve_dt
from .stable_inversion import solve_stable_inversion
from .verify import VerifyReport, verify
from ._sweep import grid, read_summary, sweep
from . import examples

__version__ = "0.1.0"


def __getattr__(name: str):
    # plot_sweep lives with the other plots; importing umdms does not import matplotlib
    if name == "plot_sweep":
        from .plots import plot_sweep

        return plot_sweep
    raise AttributeError(f"module 'umdms' has no attribute {name!r}")

__all__ = [
    "_core", "core_build", "examples", "Evaluation", "Fixed", "Model", "ModelBuilder", "fixed", "rectangular_section", "Equilibrium",
    "ZeroDynamics", "equilibrium_rate", "solve_kinematics", "static_equilibrium", "zero_dynamics",
    "zero_dynamics_poles", "IntegrationError", "IntervalMap", "SimulationResult", "generalized_alpha_parameters",
    "interval_map", "project_state", "simulate", "objective", "trajectory", "InverseDynamicsProblem",
    "solve_dms", "solve_dt", "solve_stable_inversion", "Solution", "load", "verify", "VerifyReport", "sweep", "grid",
    "read_summary", "plot_sweep", "__version__",
]
