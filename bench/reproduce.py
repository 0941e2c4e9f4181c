"""Reproduce the paper's studies (Figs. 7–11 and its statements on iterations) on the benchmark.
Each study writes its numbers (CSV) and a plot (PNG) into --out and prints a table; the last table
sets the paper's statements beside our numbers. Timings are medians of --repeats solves.

    python bench/reproduce.py --out results/reproduce [--quick] [--studies fig7 fig8 fig9 fig10 fig11 claims]

Fig. 7   objective integrand β² over t at every Ipopt iteration (N = 80, M = 5)
Fig. 8   solve time against N for M = 3, 5, 10, one thread
Fig. 9   the same with all threads
Fig. 10  solve time against the thread count for several N (M = 5)
Fig. 11  DT (3N steps), DMS serial and DMS parallel against N (M = 3; bench/bench_dt_dms.py)
claims   M = 1 does not converge; M = 2 needs more iterations than M = 3; N_min ≈ 29 is the smallest N
         that represents the inputs — each with line_search "auto" and Ipopt's own "filter"
"""
from __future__ import annotations

import argparse
import csv
import io
import statistics
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import umdms
from umdms._io import atomic_write
from umdms.examples import cart_three_arms_problem
from umdms.shooting import default_threads

PROBLEM = cart_three_arms_problem()


def write_csv(path: Path, header: list[str], rows: list[list]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(header)
    w.writerows(rows)
    atomic_write(path, lambda fh: fh.write(buf.getvalue().encode()))


def save(fig: Figure, path: Path) -> None:
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=120))
    print(f"  wrote {path}")


def timed_solves(repeats: int, **kw):
    sols = [umdms.solve_dms(PROBLEM, progress=False, **kw) for _ in range(repeats)]
    return statistics.median(s.timings["total"] for s in sols), sols[0]


def fig7(out: Path, args) -> None:
    sol = umdms.solve_dms(PROBLEM, N=80, M=5, threads=args.threads, progress=False)
    B = sol.internal_iterates  # (iterations + 1, N + 1): β at the nodes after each iteration
    write_csv(out / "fig7_beta2_per_iteration.csv", ["t", *[f"iter{k}" for k in range(len(B))]],
              [[t, *(B[:, j] ** 2)] for j, t in enumerate(sol.t_nodes)])
    fig = Figure(figsize=(6.5, 4), layout="constrained")
    ax = fig.add_subplot()
    for k, b in enumerate(B):
        ax.plot(sol.t_nodes, b ** 2, label=f"iteration {k}", lw=1.2)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"$\beta^2$ [rad$^2$]")
    ax.set_title("Fig. 7: objective integrand per Ipopt iteration (N = 80, M = 5)")
    ax.legend()
    ax.grid(alpha=0.3)
    save(fig, out / "fig7_beta2_per_iteration.png")
    dt = np.diff(sol.t_nodes)
    J = [float(np.sum(dt * (b[1:] ** 2 + b[:-1] ** 2) / 2)) for b in B]
    print("  iteration: " + ", ".join(f"{k}: J = {j:.3e}" for k, j in enumerate(J)))


def time_vs_N(out: Path, args, threads: int, name: str, title: str) -> None:
    rows = []
    print(f"  {'M':>3s} {'N':>5s} {'time [s]':>9s} {'iter':>5s} {'success':>8s}")
    for M in (3, 5, 10):
        for N in args.N:
            t, sol = timed_solves(args.repeats, N=N, M=M, threads=threads)
            rows.append([M, N, t, sol.iterations, int(sol.success)])
            print(f"  {M:3d} {N:5d} {t:9.3f} {sol.iterations:5d} {str(sol.success):>8s}", flush=True)
    write_csv(out / f"{name}.csv", ["M", "N", "seconds", "iterations", "success"], rows)
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.add_subplot()
    for M in (3, 5, 10):
        r = [x for x in rows if x[0] == M]
        ax.plot([x[1] for x in r], [x[2] for x in r], "o-", label=f"M = {M}")
    ax.set_xlabel("N")
    ax.set_ylabel("solve time [s]")
    ax.set_title(title)
    ax.legend()
    ax.grid(alpha=0.3)
    save(fig, out / f"{name}.png")


def fig10(out: Path, args) -> None:
    threads = sorted({1, *[t for t in (2, 4, 8, 16) if t < args.threads], args.threads})
    rows = []
    print(f"  {'N':>5s} {'threads':>8s} {'time [s]':>9s} {'speed-up':>9s}")
    for N in args.N:
        base = None
        for th in threads:
            t, _ = timed_solves(args.repeats, N=N, M=5, threads=th)
            base = t if base is None else base
            rows.append([N, th, t, base / t])
            print(f"  {N:5d} {th:8d} {t:9.3f} {base / t:9.2f}", flush=True)
    write_csv(out / "fig10_time_vs_threads.csv", ["N", "threads", "seconds", "speedup"], rows)
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.add_subplot()
    for N in args.N:
        r = [x for x in rows if x[0] == N]
        ax.plot([x[1] for x in r], [x[2] for x in r], "o-", label=f"N = {N}")
    ax.set_xlabel("threads")
    ax.set_ylabel("solve time [s]")
    ax.set_title("Fig. 10: solve time against threads (M = 5)")
    ax.legend()
    ax.grid(alpha=0.3)
    save(fig, out / "fig10_time_vs_threads.png")


def fig11(out: Path, args) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_dt_dms import measure, plot  # the same measurement as bench/bench_dt_dms.py

    rows = measure(PROBLEM, args.dt_N, 3, args.threads, args.repeats, out / "fig11_dt_dms.csv", args.dt_rho_inf)
    plot(rows, args.threads, out / "fig11_dt_dms.png")


def claims(out: Path, args) -> list[list[str]]:
    rows, table = [], []
    for ls in ("auto", "filter"):
        its = {}
        for M in (1, 2, 3):
            sol = umdms.solve_dms(PROBLEM, N=80, M=M, threads=args.threads, progress=False, line_search=ls, max_iter=200)
            its[M] = sol
            rows.append(["M", ls, 80, M, int(sol.success), sol.iterations, sol.output_error()["dense_max"]])
        table.append([f"M = 1 does not converge ({ls})", "does not converge",
                      f"{'converges' if its[1].success else 'fails'} in {its[1].iterations} iterations (N = 80)"])
        table.append([f"M = 2 needs more iterations than M = 3 ({ls})", "more",
                      f"M = 2: {its[2].iterations}, M = 3: {its[3].iterations} (N = 80)"])
    ref = umdms.solve_dms(PROBLEM, N=320, M=3, threads=args.threads, progress=False)
    scale = np.max(np.abs(ref.u_nodes), axis=0)
    Ns = [10, 15, 20, 25, 29, 30, 35, 40, 60]
    found = None
    for N in Ns:
        sol = umdms.solve_dms(PROBLEM, N=N, M=3, threads=args.threads, progress=False)
        # the node inputs against the fine reference interpolated to the same nodes, per input, relative
        u_ref = np.column_stack([np.interp(sol.t_nodes, ref.t_nodes, ref.u_nodes[:, j]) for j in range(scale.size)])
        du = float(np.max(np.abs(sol.u_nodes - u_ref) / scale))
        err = sol.output_error()["dense_max"]
        rows.append(["N", "auto", N, 3, int(sol.success), sol.iterations, err, du])
        print(f"  N = {N:3d}: success {sol.success}, {sol.iterations} iterations, dense output error {err:.2e} m, "
              f"max input deviation from N = 320: {du:.1%}", flush=True)
        if found is None and sol.success and du < 0.05:
            found = (N, du)
    table.append(["N_min ≈ 29 represents the inputs", "29",
                  f"{found[0]} (first N with inputs within 5 % of N = 320)" if found else "none of the N tried"])
    write_csv(out / "claims.csv", ["study", "line_search", "N", "M", "success", "iterations", "dense_error",
                                   "input_deviation"], rows)
    return table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="results/reproduce")
    ap.add_argument("--studies", nargs="+", default=["fig7", "fig8", "fig9", "fig10", "fig11", "claims"],
                    choices=["fig7", "fig8", "fig9", "fig10", "fig11", "claims"])
    ap.add_argument("--N", type=int, nargs="+", default=[30, 40, 60, 80, 120, 160, 240, 320])
    ap.add_argument("--dt-N", type=int, nargs="+", default=[30, 60, 120, 180, 240])
    ap.add_argument("--dt-rho-inf", type=float, default=0.8, help="rho_inf of Fig. 11 (DT and DMS)")
    ap.add_argument("--threads", type=int, default=default_threads())
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="N = 30, 80, 160; DT N = 30; one repeat")
    args = ap.parse_args()
    if args.quick:
        args.N, args.dt_N, args.repeats = [30, 80, 160], [30], 1
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    umdms.solve_dms(PROBLEM, N=20, M=3, threads=1, progress=False)  # warm-up
    table = []
    for study in args.studies:
        print(f"{study}:", flush=True)
        if study == "fig7":
            fig7(out, args)
        elif study == "fig8":
            time_vs_N(out, args, 1, "fig8_time_vs_N_serial", "Fig. 8: solve time, one thread")
        elif study == "fig9":
            time_vs_N(out, args, args.threads, "fig9_time_vs_N_parallel", f"Fig. 9: solve time, {args.threads} threads")
        elif study == "fig10":
            fig10(out, args)
        elif study == "fig11":
            fig11(out, args)
        else:
            table = claims(out, args)
    if table:
        print(f"\n{'statement':52s} {'paper':18s} ours")
        for s, p, o in table:
            print(f"{s:52s} {p:18s} {o}")
        write_csv(out / "claims_table.csv", ["statement", "paper", "ours"], table)


if __name__ == "__main__":
    main()
