"""The true tracking error of a solution: its inputs replayed open loop on a refined integration.

What a machine does under the computed inputs is the continuous motion, not the solve's discretization
of it. ``Solution.output_error()`` measures the solution against its own integration (each interval
from its optimal node values); :func:`verify` answers the user's question instead:

- **tracking error**: the node inputs (linear between the nodes, as the solve defines u(t)) replayed
  open loop from the first node by Radau IIA (3 stages; or generalized-α) at steps h/2^k of the solve's
  step h, refined until the replay's own error (Richardson's estimate from the last two refinements,
  |y_h − y_{h/2}|/(2^p − 1), p = 3 for Radau IIA's velocities, 2 for generalized-α) is at most a tenth
  of the tracking error it reports, or ``max_refinements`` halvings are done; max over time of
  ‖y − y_d‖₂ and per output, with the times;
- **local defects**: each interval replayed on the finest step from its own node state; the mismatch of
  its end with the next node is the solve's discretization error of that interval, without the
  amplification an unstable plant adds to an open-loop replay (``discretization_error``: their largest
  output mismatch);
- the deviation of the internal coordinate of the replay from the solution's.

The replay shares the model with the solve, not its discretization: at h/2^k the scheme converges to
the DAE's solution. By default a generalized-α solve is replayed by another scheme, and a generalized-α
replay of a Radau solve would be limited by its own error (docs/validation.md §2.1; an independent BDF2
replay agrees to 3e-7 m on the flexible benchmark, docs/flexible.md §6).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from . import _core
from ._checks import positive_int
from .integrator import IntegrationError, interval_map, simulate

__all__ = ["verify", "VerifyReport"]


@dataclass
class VerifyReport:
    """What :func:`verify` measured. Errors in output units (the outputs' own: m for positions).

    ``tracking_error``: max over the replay's steps of ‖y − y_d‖₂; ``output_errors`` (n_y,) and
    ``output_error_times`` (n_y,) the largest |y_i − y_d,i| and where; ``replay_error``: the estimate of
    the replay's own error (NaN where one replay only); ``converged``: whether that estimate is at most a
    tenth of the tracking error (or below 1e-12); ``h``: the replay's step and ``refinements`` the
    halvings of the solve's step it took; ``internal_deviation``: max |c·q| difference from the
    solution on its grid (NaN where the grids differ); ``local_defects`` (N, 3): per interval the output,
    position and velocity mismatch (∞-norms) of its fine replay's end with the next node (NaN where not
    computed or where the interval fails); ``discretization_error``: the
    largest output mismatch among them; ``solve_step_error``: max ‖y‖∞ difference between an open-loop
    replay at the solve's own step and scheme (generalized-α or Radau IIA) and the finest one (the global
    error of integrating at that step, which is what the tracking error is made of where the solve
    converged; NaN for an extrapolated solve, whose scheme no single replay reproduces); ``method``: the
    replay's scheme; ``t``, ``y`` (the replay on
    the solution's grid) and ``y_desired``.
    """

    tracking_error: float
    output_errors: np.ndarray
    output_error_times: np.ndarray
    replay_error: float
    converged: bool
    h: float
    refinements: int
    internal_deviation: float
    local_defects: np.ndarray = field(repr=False)
    discretization_error: float
    solve_step_error: float
    t: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    y_desired: np.ndarray = field(repr=False)
    method: str = "radau-iia"

    def summary(self) -> dict[str, Any]:
        """The scalars as a JSON-ready dict."""
        return {"tracking_error": self.tracking_error, "output_errors": self.output_errors.tolist(),
                "output_error_times": self.output_error_times.tolist(), "replay_error": self.replay_error,
                "replay_converged": self.converged, "replay_h": self.h, "refinements": self.refinements,
                "internal_deviation": self.internal_deviation, "discretization_error": self.discretization_error,
                "solve_step_error": self.solve_step_error, "replay_method": self.method}


def _replay(sol: Any, h: float, rho: float, newton: dict[str, Any], method: str = "generalized-alpha"):
    t0, tf = float(sol.t_nodes[0]), float(sol.t_nodes[-1])
    try:
        return simulate(sol.model, sol.q_nodes[0], sol.v_nodes[0], t0, tf, h, (sol.t_nodes, sol.u_nodes),
                        rho_inf=rho, consistency_tol=1e-6, method=method, **newton)
    except ValueError:  # a first node off the constraints beyond 1e-6: replay its projection
        return simulate(sol.model, sol.q_nodes[0], sol.v_nodes[0], t0, tf, h, (sol.t_nodes, sol.u_nodes),
                        rho_inf=rho, project=True, method=method, **newton)


# The replay's schemes and the order its Richardson estimate assumes: Radau IIA's velocities are third
# order (its positions fifth), so |y_h − y_{h/2}|/7 is the conservative estimate.
REPLAY_ORDERS = {"radau-iia": 3, "generalized-alpha": 2}
# The first replay's step h/2^k of the solve's: Radau IIA from h/2 on is far more accurate than the solves
# it checks (its own error 1e-10 … 2e-8 against tracking errors of 5e-7 … 3e-3 on the benchmarks,
# docs/validation.md §2.4), and h/2 is not the solve's own step.
FIRST_REFINEMENT = {"radau-iia": 1, "generalized-alpha": 2}
REPLAY_NEWTON_TOL = 1e-14


def verify(sol: Any, trajectory: Any = None, *, first_refinement: Optional[int] = None, max_refinements: int = 6,
           local_defects: bool = True, newton_tol: Optional[float] = None,
           newton_max_iter: Optional[int] = None, method: str = "radau-iia") -> VerifyReport:
    """The report of the module's docstring for ``sol`` (a :class:`umdms.Solution` of DMS, DT or stable
    inversion). ``trajectory``: the y_d of the solve; by default the one the solve kept (a Solution
    loaded from a file has none: pass it). The replay starts at step h/2^first_refinement (default 1 for
    Radau IIA, 2 for generalized-α) and halves it up to ``max_refinements`` times in all.
    ``newton_tol``, ``newton_max_iter``: the replay's Newton (default the solve's, at most 1e-14 and at
    least 50 iterations). ``method``: the replay's scheme, "radau-iia" (3 stages, default) or
    "generalized-alpha" (at ρ∞ of the solve). Raises ValueError for a solution without nodes or
    trajectory, and :class:`umdms.IntegrationError` where the replay cannot be integrated (the inputs drive the model
    where the integrator fails)."""
    trajectory = trajectory if trajectory is not None else getattr(sol, "trajectory", None)
    if trajectory is None:
        raise ValueError("trajectory: this Solution keeps no desired trajectory (one loaded from a file, or "
                         "a copy made by dataclasses.replace); pass the problem's, e.g. verify(sol, "
                         "problem.trajectory)")
    if getattr(trajectory, "n_outputs", None) != sol.model.n_outputs:
        raise ValueError(f"trajectory: it has {getattr(trajectory, 'n_outputs', None)} outputs, the model "
                         f"{sol.model.n_outputs}")
    if not isinstance(method, str) or method not in REPLAY_ORDERS:
        raise ValueError(f"method must be one of {list(REPLAY_ORDERS)}, got {method!r}")
    first = positive_int(first_refinement if first_refinement is not None else FIRST_REFINEMENT[method],
                         "first_refinement", minimum=0)
    most = positive_int(max_refinements, "max_refinements", minimum=first)
    if len(sol.t_nodes) < 2 or not np.all(np.isfinite(sol.u_nodes)):
        raise ValueError("sol: verify needs a solution with at least two nodes and finite inputs")
    h_solve = float(sol.settings.get("h", sol.t[1] - sol.t[0]))
    rho = float(sol.settings.get("rho_inf", 0.8))
    # Each step's Newton error is amplified like the discretization's: on the benchmark with gravity
    # (open-loop unstable, e^(5.9 · 2) over the horizon) a tolerance of 1e-12 leaves 1e-6 m of noise in the
    # replay, above the tracking error of a Radau solve (docs/validation.md §2.4); 1e-14 leaves 2e-9.
    newton = {"tol": float(newton_tol if newton_tol is not None else
                           min(float(sol.settings.get("newton_tol", 1e-12)), REPLAY_NEWTON_TOL)),
              "max_iter": int(newton_max_iter if newton_max_iter is not None else
                              max(int(sol.settings.get("newton_max_iter", 25)), 50))}
    runs = []
    k = first
    while True:
        h = h_solve / 2 ** k
        run = _replay(sol, h, rho, newton, method)
        y = _core.outputs(sol.model.core, run.q)
        runs.append((k, h, run, y))
        err = np.linalg.norm(y - trajectory(run.t), axis=1).max()
        if len(runs) >= 2:
            (_, _, _, y_coarse), (_, _, _, y_fine) = runs[-2], runs[-1]
            replay_error = float(np.abs(y_fine[::2] - y_coarse).max()) / (2.0 ** REPLAY_ORDERS[method] - 1.0)
            if replay_error <= max(0.1 * err, 1e-12) or k >= most:
                break
        elif k >= most:
            replay_error = math.nan
            break
        k += 1
    k, h, run, y = runs[-1]
    y_d = trajectory(run.t)
    e = np.abs(y - y_d)
    i_max = e.argmax(axis=0)
    tracking = float(np.linalg.norm(y - y_d, axis=1).max())
    on_grid = 2 ** k  # replay steps per solve step
    solve_step_error = math.nan  # an extrapolated scheme has no single-scheme replay at its step
    integrator = sol.settings.get("integrator", "generalized-alpha")
    if integrator in ("generalized-alpha", "radau-iia"):
        try:
            coarse = _replay(sol, h_solve, rho, newton, integrator)
            grid = y[::on_grid]
            if len(coarse.q) == len(grid):
                solve_step_error = float(np.abs(_core.outputs(sol.model.core, coarse.q) - grid).max())
        except IntegrationError:  # the solve's step fails open loop where the fine one did not
            pass
    internal = run.q[::on_grid] @ sol.internal_coefficients
    # the replay's grid is the solution's where the solution's steps are uniform (every solver's are)
    deviation = (float(np.abs(internal - sol.internal).max()) if len(internal) == len(sol.q) else math.nan)
    defects = np.full((len(sol.t_nodes) - 1, 3), np.nan)
    if local_defects:
        M_fine = max(1, int(round((sol.t_nodes[1] - sol.t_nodes[0]) / h)))
        for j in range(len(sol.t_nodes) - 1):
            dt = (sol.t_nodes[j + 1] - sol.t_nodes[j]) / M_fine
            try:
                end = interval_map(sol.model, sol.q_nodes[j], sol.v_nodes[j], sol.u_nodes[j], sol.u_nodes[j + 1],
                                   sol.t_nodes[j], dt, M_fine, rho_inf=rho, sensitivities=False, method=method,
                                   **newton)
            except IntegrationError:
                defects[j] = np.nan
                continue
            y_end = _core.outputs(sol.model.core, end.q_end[None, :])[0]
            y_node = _core.outputs(sol.model.core, sol.q_nodes[j + 1][None, :])[0]
            defects[j] = (np.abs(y_end - y_node).max(), np.abs(end.q_end - sol.q_nodes[j + 1]).max(),
                          np.abs(end.v_end - sol.v_nodes[j + 1]).max())
    return VerifyReport(tracking_error=tracking, output_errors=e.max(axis=0), output_error_times=run.t[i_max],
                        replay_error=replay_error, converged=bool(replay_error <= max(0.1 * tracking, 1e-12)),
                        h=h, refinements=k, internal_deviation=deviation, local_defects=defects,
                        discretization_error=(float(np.nanmax(defects[:, 0])) if np.isfinite(defects[:, 0]).any()
                                              else math.nan),
                        solve_step_error=solve_step_error,
                        t=run.t[::on_grid], y=y[::on_grid], y_desired=y_d[::on_grid], method=method)
