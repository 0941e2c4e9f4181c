"""Command line: ``umdms check EXAMPLE``, ``umdms solve EXAMPLE`` and ``umdms sweep EXAMPLE`` for the benchmarks
``cart-three-arms`` (the paper's) and ``flexible-cart-arms`` (its flexible counterpart)."""
from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

import numpy as np

from . import examples
from ._extrapolation import INTEGRATORS
from ._io import atomic_write, check_writable, write_json
from .integrator import IntegrationError
from .solution import _json_ready
from .statics import zero_dynamics_poles

EXAMPLES = ("cart-three-arms", "flexible-cart-arms")
# The flexible benchmark's integrator Newton settings. A Newton tolerance of 1e-13 (length units, scaled
# by the axial stiffness) keeps the stiff rotations' end velocities smooth to 3e-7 rad/s; at 1e-12
# their rounding is 5e-6, above the constraint tolerance, and the SQP needs 32 iterations instead of 6
# (n = 8). 100 iterations let the step's Newton recover from the first NLP step's strained strip
# (n = 16: 103 over 5 steps). docs/flexible.md §2.
FLEXIBLE_SOLVE = {"newton_tol": 1e-13, "newton_max_iter": 100}


def _check(name: str) -> int:
    if name == "flexible-cart-arms":
        return _check_flexible()
    model = examples.cart_three_arms()
    q0 = examples.cart_three_arms_initial_configuration(model)
    rel = _clean(examples.cart_three_arms_relative(q0))
    ev = model.evaluate(q0, what=("Phi", "y"))
    _print_structure(model, q0)
    print("initial configuration (t0)")
    print(f"  x = {rel[0]:.6f} m, alpha1 = {math.degrees(rel[1]):.4f} deg, "
          f"alpha2 = {math.degrees(rel[2]):.4f} deg, beta = {math.degrees(rel[3]):.4f} deg")
    print(f"  outputs (x, EF_x, EF_y) = ({', '.join(f'{v:.6f}' for v in _clean(ev.y))}), "
          f"|Phi| = {np.max(np.abs(ev.Phi)):.1e}")
    _print_poles(zero_dynamics_poles(model, q0))
    return 0


def _print_structure(model, q0) -> None:
    print(f"model {model.name}")
    print(f"  coordinates r = {model.nq}, constraints m = {model.n_constraints}, inputs s = {model.n_inputs}")
    print(f"  degrees of freedom r - rank B = {model.degrees_of_freedom(q0)}, "
          f"underactuation = {model.degrees_of_freedom(q0) - model.n_inputs}")
    print(f"  q = ({', '.join(model.coordinate_names)})")


def _print_poles(poles: np.ndarray, shown: int | None = None) -> None:
    if shown is not None:
        poles = poles[np.argsort(np.abs(poles), kind="stable")][:shown]
    print(("zero dynamics poles (rad/s)" + (f", the {shown} slowest" if shown else "") + ": ")
          + ", ".join(_fmt(p) for p in poles))
    unstable = any(p.real > 0 for p in poles)
    print("  non-minimum phase: unstable zero dynamics" if unstable else "  minimum phase")


def _check_flexible() -> int:
    from .examples.flexible_cart_arms import flexible_cart_arms_data, link_nodes
    from .statics import clamped_frequencies

    model = examples.flexible_cart_arms()
    q0 = examples.flexible_cart_arms_initial_configuration(model)
    ev = model.evaluate(q0, what=("Phi", "y"))
    _print_structure(model, q0)
    nodes = link_nodes(model)
    print(f"  link: {len(nodes) - 1} beam elements, nodes {nodes[0]} … {nodes[-1]}, payload "
          f"{flexible_cart_arms_data()['elastic_link']['payload']['mass']} kg at the tip")
    print("initial configuration (t0)")
    print(f"  outputs (x, tip_x, tip_y) = ({', '.join(f'{v:.6f}' for v in _clean(ev.y))}), "
          f"|Phi| = {np.max(np.abs(ev.Phi)):.1e}")
    w = clamped_frequencies(model, nodes, q0)
    print("clamped link natural frequencies (rad/s), the lowest: " + ", ".join(f"{x:.2f}" for x in w[:3]) +
          f"; highest of the mesh {w[-1]:.3g}")
    _print_poles(zero_dynamics_poles(model, q0), shown=6)
    return 0


def _solve(args: argparse.Namespace) -> int:
    from ._checks import thread_count
    from .plots import plot_paths, save_plots
    from .shooting import check_size, check_solver_args, solve_dms

    flexible = args.example == "flexible-cart-arms"
    problem = examples.flexible_cart_arms_problem() if flexible else examples.cart_three_arms_problem()
    # The arguments first (no folder for a call that fails anyway), then the folder, then the work:
    # a folder that cannot be created or written is found at once, not after the solve.
    check_size(problem.model, args.N, args.M, integrator=args.integrator)
    check_solver_args(args.rho_inf, args.tol, args.max_iter, "rigid", None, args.line_search, args.nlp_solver)
    thread_count(args.threads)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"--out {args.out}: cannot create the folder ({exc.strerror or exc})") from exc
    extra = (_flexible_plot_paths(out) if flexible else []) + [out / "tracking_error.png"]
    for path in (out / "solution.npz", out / "summary.json", *plot_paths(out).values(), *extra):
        check_writable(path)
    sol = solve_dms(problem, N=args.N, M=args.M, rho_inf=args.rho_inf, threads=args.threads, tol=args.tol,
                    max_iter=args.max_iter, progress=not args.quiet, line_search=args.line_search,
                    nlp_solver=args.nlp_solver, accuracy=args.accuracy, integrator=args.integrator,
                    **(FLEXIBLE_SOLVE if flexible else {}))
    sol.save(out / "solution.npz")
    report, replay_failure = None, ""
    try:
        report = sol.last_verify if sol.last_verify is not None else sol.verify()
    except (IntegrationError, ValueError) as exc:
        replay_failure = str(exc)
    summary = sol.summary()
    summary["verify"] = report.summary() if report is not None else {"failed": replay_failure}
    write_json(out / "summary.json", _json_ready(summary))
    pngs = save_plots(sol, out)
    if flexible:
        pngs += _save_flexible_plots(sol, out)
    if report is not None:
        from .plots import plot_tracking_error
        fig = plot_tracking_error(sol, report)
        pngs.append(atomic_write(out / "tracking_error.png", lambda fh: fig.savefig(fh, format="png", dpi=120)))
    t = sol.timings
    err = sol.output_error()
    solver = "SQP" if sol.settings["nlp_solver"] == "sqp" else "Ipopt"
    name = "tip rotation" if flexible else "beta"
    print(f"status: {'success' if sol.success else 'FAILED'} ({solver} {sol.status}: {sol.message})")
    print(f"iterations: {sol.iterations}, objective J = {sol.objective:.6e}")
    print(f"time: total {t['total']:.3f} s = evaluation {t['evaluation']:.3f} s + solver {t['solver']:.3f} s "
          f"+ initial guess {t['initial_guess']:.3f} s + dense replay {t['dense']:.3f} s")
    print(f"max |{name}| = {np.max(np.abs(sol.internal)):.6f} rad; {name}(t0) = {sol.internal[0]:+.2e}, "
          f"{name}(tf) = {sol.internal[-1]:+.2e}")
    if flexible:
        from .examples.flexible_cart_arms import link_beams
        U, _ = _core_strain_energy(sol, link_beams(sol.model))
        print(f"peak inputs (F, T1, T2) = ({', '.join(f'{v:.4g}' for v in np.max(np.abs(sol.u_nodes), axis=0))}), "
              f"peak strain energy {np.max(U):.4e} J")
    print(f"output error on the solve's own grid: nodes {err['nodes_max']:.2e} m, dense {err['dense_max']:.2e} m")
    if report is not None:
        worst = int(np.argmax(report.output_errors))
        print(f"true tracking error (the inputs replayed open loop at h/{2 ** report.refinements} = "
              f"{report.h:.3g} s, its own error {report.replay_error:.1e}): {report.tracking_error:.2e} m "
              f"(output {sol.model.output_names[worst]} at t = {report.output_error_times[worst]:.3g} s); "
              f"local defects per interval <= {report.discretization_error:.2e} m")
    else:
        print(f"true tracking error: the open-loop replay failed ({replay_failure})")
    acc = sol.settings.get("accuracy")
    if acc:
        print(f"accuracy {acc['requested']:.2e} m {'met' if acc['met'] else 'NOT met'}: " + ", ".join(
            f"M = {r['M']}: {r['tracking_error']:.2e} m ({r['solve_time']:.2f} s + verify {r['verify_time']:.2f} s)"
            for r in acc["rounds"]))
    print(f"wrote {out / 'solution.npz'}, {out / 'summary.json'}, " + ", ".join(str(p) for p in pngs))
    return 0 if sol.success else 1


def _core_strain_energy(sol, beams):
    from . import _core
    return _core.beam_strain_energy(sol.model.core, beams, sol.q)


def _flexible_plot_paths(out: Path) -> list[Path]:
    return [out / "shapes.png", out / "deformation.png"]


def _save_flexible_plots(sol, out: Path) -> list[Path]:
    """Snapshots of the arm and its deformation over time."""
    from . import plots
    from .examples.flexible_cart_arms import link_nodes
    nodes = link_nodes(sol.model)
    figs = {"shapes.png": plots.plot_link_shapes(sol, nodes), "deformation.png": plots.plot_link_deformation(sol, nodes)}
    return [atomic_write(out / name, lambda fh, fig=fig: fig.savefig(fh, format="png", dpi=120))
            for name, fig in figs.items()]


def _flag_names(message: str) -> str:
    """An error of solve_dms in the words of the command line: ``rho_inf`` → ``--rho-inf``."""
    for name in ("rho_inf", "max_iter", "threads", "tol", "N", "M"):
        message = re.sub(rf"(?<![\w\-'\[]){name}(?= must| =)", "--" + name.replace("_", "-"), message)
    return message


def _clean(x: np.ndarray) -> np.ndarray:
    """Round-off below 1e-12 printed as 0 rather than -0.000000."""
    return np.where(np.abs(x) < 1e-12, 0.0, x)


def _fmt(p: complex) -> str:
    return f"{p.real:+.4f}" if abs(p.imag) < 1e-9 else f"{p.real:+.4f}{p.imag:+.4f}j"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="umdms", description="Feedforward control of underactuated and flexible manipulators: "
        "'umdms check cart-three-arms' prints the benchmark model, 'umdms solve cart-three-arms' computes its "
        "inputs by direct multiple shooting; flexible-cart-arms is its flexible counterpart (an elastic link).")
    sub = parser.add_subparsers(dest="command", required=True)
    check = sub.add_parser("check", help="build an example model and print its structure and zero dynamics")
    check.add_argument("example", choices=EXAMPLES, help="cart-three-arms: the paper's benchmark (section 8); "
                       "flexible-cart-arms: its arm 3 replaced by an elastic strip")
    solve = sub.add_parser("solve", help="feedforward inputs by direct multiple shooting; writes npz, JSON, PNGs")
    solve.add_argument("example", choices=EXAMPLES, help="the benchmark task: semicircle, t = 0 … 2 s")
    solve.add_argument("--N", type=int, default=80, help="shooting intervals (default 80)")
    solve.add_argument("--M", type=int, default=5,
                       help="integrator steps per interval, h = (tf - t0)/(N M) (default 5)")
    solve.add_argument("--integrator", choices=INTEGRATORS, default="generalized-alpha",
                       help="generalized-alpha: the paper's, second order (default); radau-iia: 3-stage Radau "
                            "IIA, order 5 in positions and 3 in velocities, L-stable (--M 1 tracks the "
                            "benchmarks 70-2900x better than --M 5 of generalized-alpha at 0.5-1.4x the "
                            "time); extrapolated: "
                            "generalized-alpha with M and 2M steps combined, third order")
    solve.add_argument("--rho-inf", type=float, default=0.8, help="spectral radius at infinity (default 0.8)")
    solve.add_argument("--threads", type=int, default=None, help="threads for the intervals (default: all cores)")
    solve.add_argument("--tol", type=float, default=1e-6, help="NLP tolerance (default 1e-6)")
    solve.add_argument("--max-iter", type=int, default=100,
                       help="NLP iterations at most, all attempts together (default 100)")
    solve.add_argument("--line-search", choices=("auto", "filter", "none"), default="auto",
                       help="auto: full steps, Ipopt's filter if they fail (default); filter; none")
    solve.add_argument("--nlp-solver", choices=("auto", "ipopt", "sqp"), default="auto",
                       help="sqp: Ipopt's full-step iteration on umdms's O(N) KKT solve, Ipopt where it fails; "
                            "ipopt; auto: sqp unless --line-search filter (default)")
    solve.add_argument("--accuracy", type=float, default=None,
                       help="a true tracking error to reach in output units (m): M is refined until the "
                            "open-loop replay of the inputs meets it (default: solve once at --M)")
    solve.add_argument("--out", default="umdms-out", help="output folder (default umdms-out)")
    solve.add_argument("--quiet", action="store_true", help="no per-iteration progress")
    from . import _cli_sweep

    sweep_parser = _cli_sweep.add_parser(sub, EXAMPLES)
    args = parser.parse_args(argv)
    if args.command == "sweep":
        try:
            return _cli_sweep.run(args, FLEXIBLE_SOLVE)
        except (ValueError, TypeError) as exc:
            sweep_parser.error(_flag_names(str(exc)))
        except (ModuleNotFoundError, OSError, TimeoutError) as exc:  # no sweep extra; a refused write; no worker
            print(f"umdms sweep: {exc}", file=sys.stderr)
            return 1
    if args.command == "check":
        return _check(args.example)
    if args.command == "solve":
        try:
            return _solve(args)
        except (ValueError, TypeError) as exc:
            solve.error(_flag_names(str(exc)))
        except OSError as exc:  # the system refused a write after the solve (disk full, permissions)
            print(f"umdms solve: {exc}", file=sys.stderr)
            return 1
    return 2  # pragma: no cover - argparse rejects unknown commands


if __name__ == "__main__":
    sys.exit(main())
