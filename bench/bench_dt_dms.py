"""Solve time of direct transcription against DMS serial and DMS parallel on the same time grid
(paper Fig. 11): N shooting intervals of M = 3 steps for DMS, 3N steps for DT. Prints a table and,
with --plot FILE, draws it.

    python bench/bench_dt_dms.py [--N 30 60 90 120] [--threads 2] [--plot fig11.png]
"""
from __future__ import annotations

import argparse
import time

import umdms
from umdms.examples import cart_three_arms_problem


def timed(fn):
    t0 = time.perf_counter()
    sol = fn()
    return time.perf_counter() - t0, sol


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--N", type=int, nargs="+", default=[30, 60, 90, 120])
    ap.add_argument("--M", type=int, default=3)
    ap.add_argument("--threads", type=int, default=umdms.shooting.default_threads())
    ap.add_argument("--plot", default=None)
    args = ap.parse_args()
    problem = cart_three_arms_problem()
    umdms.solve_dms(problem, N=10, M=args.M, threads=1, progress=False)  # warm-up
    rows = []
    print(f"cart_three_arms, rho_inf = 0.8, tol = 1e-6; DMS with M = {args.M}, DT with M·N steps")
    print(f"{'N':>5s} {'DT steps':>9s} {'DT [s]':>8s} {'it':>4s} {'DMS 1 thr [s]':>14s} {'it':>4s} "
          f"{f'DMS {args.threads} thr [s]':>14s} {'DT/DMS-par':>11s}")
    for N in args.N:
        t_dt, dt = timed(lambda: umdms.solve_dt(problem, N=args.M * N, progress=False))
        t_s, s1 = timed(lambda: umdms.solve_dms(problem, N=N, M=args.M, threads=1, progress=False))
        t_p, sp = timed(lambda: umdms.solve_dms(problem, N=N, M=args.M, threads=args.threads, progress=False))
        flag = "" if (dt.success and s1.success and sp.success) else "  (a solve FAILED)"
        print(f"{N:5d} {args.M * N:9d} {t_dt:8.3f} {dt.iterations:4d} {t_s:14.3f} {s1.iterations:4d} {t_p:14.3f} "
              f"{t_dt / t_p:11.1f}{flag}", flush=True)
        rows.append((N, t_dt, t_s, t_p))
    if args.plot:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(6, 4), layout="constrained")
        ax = fig.add_subplot()
        Ns = [r[0] for r in rows]
        ax.plot(Ns, [r[1] for r in rows], "o-", label="DT")
        ax.plot(Ns, [r[2] for r in rows], "s-", label="DMS serial")
        ax.plot(Ns, [r[3] for r in rows], "^-", label=f"DMS {args.threads} threads")
        ax.set_xlabel("N (shooting intervals; DT: M N steps)")
        ax.set_ylabel("solve time [s]")
        ax.set_yscale("log")
        ax.legend()
        ax.grid(True, which="both", alpha=0.3)
        fig.savefig(args.plot, dpi=120)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
