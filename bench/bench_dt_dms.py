"""Solve time of direct transcription against DMS serial and DMS parallel on the same time grid
(paper Fig. 11): N shooting intervals of M = 3 steps for DMS, 3N steps for DT, both with the same
ρ∞. Prints a table; with --csv FILE writes its numbers, with --plot FILE draws it. DT is one solve per
N, DMS the median of --repeats solves; both with solve_*'s default NLP solver (the SQP) unless
--dt-solver ipopt (the paper's DT: Ipopt with MUMPS; minutes from N = 180 on, and at ρ∞ = 0.8 its
convergence depends on rounding). `bench/reproduce.py fig11` runs the same measurement.

    python bench/bench_dt_dms.py [--N 30 60 120 180 240] [--rho-inf 0.8] [--threads 2] [--dt-solver auto]
                                 [--csv F] [--plot F]
"""
from __future__ import annotations

import argparse
import csv
import io
import statistics
import time

import umdms
from umdms._io import atomic_write
from umdms.examples import cart_three_arms_problem

COLUMNS = ["N", "rho_inf", "dt_steps", "dt_solver", "dt_seconds", "dt_iterations", "dt_status",
           "dms_serial_seconds", "dms_serial_iterations", "dms_parallel_seconds", "dms_parallel_iterations"]


def _timed(fn):
    t0 = time.perf_counter()
    sol = fn()
    return time.perf_counter() - t0, sol


def measure(problem, Ns, M=3, threads=2, repeats=1, csv_path=None, rho_inf=0.8, dt_solver="auto") -> list[dict]:
    """One row per N (keys: COLUMNS), printed as it is measured and, with csv_path, written after every
    row (a long DT solve stopped by hand keeps the rows before it). A failed solve is flagged, not hidden."""
    umdms.solve_dms(problem, N=10, M=M, threads=1, progress=False)  # warm-up
    print(f"{'N':>5s} {'DT steps':>9s} {'DT [s]':>8s} {'it':>4s} {'DMS 1 thr [s]':>14s} {'it':>4s} "
          f"{f'DMS {threads} thr [s]':>14s} {'it':>4s} {'DT/DMS-par':>11s}", flush=True)
    rows = []
    for N in Ns:
        t_dt, dt = _timed(lambda: umdms.solve_dt(problem, N=M * N, rho_inf=rho_inf, progress=False,
                                                 nlp_solver=dt_solver, threads=threads))
        serial = [_timed(lambda: umdms.solve_dms(problem, N=N, M=M, rho_inf=rho_inf, threads=1, progress=False))
                  for _ in range(repeats)]
        par = [_timed(lambda: umdms.solve_dms(problem, N=N, M=M, rho_inf=rho_inf, threads=threads, progress=False))
               for _ in range(repeats)]
        t_s, t_p = statistics.median(t for t, _ in serial), statistics.median(t for t, _ in par)
        s1, sp = serial[0][1], par[0][1]
        row = dict(zip(COLUMNS, [N, rho_inf, M * N, dt.settings["nlp_solver"], t_dt, dt.iterations, dt.status, t_s,
                                 s1.iterations, t_p,
                                 sp.iterations]))
        rows.append(row)
        if csv_path:
            write_csv(rows, csv_path)
        flag = "" if all(s.success for s in (dt, s1, sp)) else "  (a solve FAILED)"
        flag += "  (DT: the acceptable level)" if dt.status == 1 else ""
        print(f"{N:5d} {M * N:9d} {t_dt:8.2f} {dt.iterations:4d} {t_s:14.3f} {s1.iterations:4d} {t_p:14.3f} "
              f"{sp.iterations:4d} {t_dt / t_p:11.0f}{flag}", flush=True)
    return rows


def write_csv(rows: list[dict], path) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, COLUMNS)
    w.writeheader()
    w.writerows(rows)
    atomic_write(path, lambda fh: fh.write(buf.getvalue().encode()))


def plot(rows: list[dict], threads: int, path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.add_subplot()
    Ns = [r["N"] for r in rows]
    M = rows[0]["dt_steps"] // rows[0]["N"] if rows else 3
    ax.plot(Ns, [r["dt_seconds"] for r in rows], "o-", label=f"DT ({M}N steps)")
    for r in rows:  # the NLP solver that produced each DT point (the SQP hands over to Ipopt where it fails)
        ax.annotate(r["dt_solver"], (r["N"], r["dt_seconds"]), textcoords="offset points", xytext=(4, -12),
                    fontsize=8)
    ax.plot(Ns, [r["dms_serial_seconds"] for r in rows], "s-", label="DMS serial")
    ax.plot(Ns, [r["dms_parallel_seconds"] for r in rows], "^-", label=f"DMS {threads} threads")
    ax.set_xlabel(f"N (shooting intervals, M = {M}; DT: {M}N steps)")
    ax.set_ylabel("solve time [s]")
    ax.set_yscale("log")
    ax.set_title(f"Fig. 11: DT against DMS (ρ∞ = {rows[0]['rho_inf'] if rows else 0.8})")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=120))
    print(f"wrote {path}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--N", type=int, nargs="+", default=[30, 60, 120, 180, 240])
    ap.add_argument("--M", type=int, default=3)
    ap.add_argument("--rho-inf", type=float, default=0.8, help="for DT and DMS alike")
    ap.add_argument("--threads", type=int, default=umdms.shooting.default_threads())
    ap.add_argument("--repeats", type=int, default=3, help="DMS solves per N (median); DT is solved once")
    ap.add_argument("--dt-solver", default="auto", choices=["auto", "sqp", "ipopt"], help="DT's nlp_solver")
    ap.add_argument("--csv", default=None)
    ap.add_argument("--plot", default=None)
    args = ap.parse_args()
    print(f"cart_three_arms, rho_inf = {args.rho_inf}, tol = 1e-6; DMS with M = {args.M}, DT with M·N steps "
          f"(DT solver: {args.dt_solver}); core build {umdms.core_build}")
    rows = measure(cart_three_arms_problem(), args.N, args.M, args.threads, args.repeats, args.csv, args.rho_inf,
                   args.dt_solver)
    if args.csv:
        print(f"wrote {args.csv}")
    if args.plot:
        plot(rows, args.threads, args.plot)


if __name__ == "__main__":
    main()
