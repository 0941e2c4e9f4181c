"""Solve time against N up to 10⁴ intervals: is the DMS solve linear in N? The benchmark, the same
interval length for both integrators (generalized-α with M = 5 steps an interval, Radau IIA with one),
the SQP on 2 threads, N from --N, every N once per round and the rounds interleaved so that the shared
machine's slow and fast phases fall on every N alike. Per N the medians over rounds of: iterations,
the solve, the solve per interval, per interval and iteration, one evaluation per interval, the NLP
solver (KKT and driver) per interval and iteration, and each against the smallest N of the same round.

    python bench/bench_large_n.py [--N 160 640 2560 10240] [--integrator generalized-alpha radau-iia]
                                  [--rounds 1] [--threads 2]

At N = 10240 one round takes about a minute with both integrators on a 2-core machine.
"""
from __future__ import annotations

import argparse
import statistics
import time

import umdms
from umdms.examples import cart_three_arms_problem

STEPS = {"generalized-alpha": 5, "radau-iia": 1}


def one_solve(problem, N, integrator, threads):
    started = time.perf_counter()
    sol = umdms.solve_dms(problem, N=N, M=STEPS[integrator], integrator=integrator, threads=threads,
                          progress=False)
    wall = time.perf_counter() - started
    t = sol.timings
    its = max(sol.iterations, 1)
    return {"success": sol.success, "iterations": sol.iterations, "solve": wall, "per_interval": wall / N,
            "per_interval_iteration": wall / N / its,
            "evaluation": t["evaluation"] / max(t["evaluations"], 1) / N,
            "solver": t["solver"] / N / its, "message": sol.message}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--N", type=int, nargs="+", default=[160, 640, 2560, 10240])
    ap.add_argument("--integrator", nargs="+", default=list(STEPS), choices=list(STEPS))
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    problem = cart_three_arms_problem()
    Ns = sorted(args.N)
    runs = {(i, N): [] for i in args.integrator for N in Ns}
    for r in range(args.rounds):
        for integrator in args.integrator:
            for N in Ns:
                runs[integrator, N].append(one_solve(problem, N, integrator, args.threads))
                res = runs[integrator, N][-1]
                print(f"round {r + 1}: {integrator} N = {N}: {res['iterations']} iterations, {res['solve']:.2f} s, "
                      f"{'ok' if res['success'] else 'FAILED: ' + res['message']}", flush=True)
    keys = ["per_interval", "per_interval_iteration", "evaluation", "solver"]
    print(f"\nthe benchmark, SQP, {args.threads} threads, medians of {args.rounds} round(s); ratio = against "
          f"N = {Ns[0]} in the same round")
    print("| integrator | N | iterations | solve [s] | per interval [ms] (ratio) | per interval and iteration [ms] "
          "(ratio) | one evaluation per interval [µs] (ratio) | solver per interval and iteration [µs] (ratio) |")
    print("|---|---|---|---|---|---|---|---|")
    for integrator in args.integrator:
        base = runs[integrator, Ns[0]]
        for N in Ns:
            rs = runs[integrator, N]
            med = {k: statistics.median(x[k] for x in rs) for k in ["solve", *keys]}
            ratio = {k: statistics.median(x[k] / b[k] for x, b in zip(rs, base)) for k in keys}
            its = "/".join(str(x["iterations"]) for x in rs)
            ok = "" if all(x["success"] for x in rs) else " (failed)"
            print(f"| {integrator} M = {STEPS[integrator]} | {N} | {its}{ok} | {med['solve']:.2f} | "
                  f"{1e3 * med['per_interval']:.2f} ({ratio['per_interval']:.2f}) | "
                  f"{1e3 * med['per_interval_iteration']:.3f} ({ratio['per_interval_iteration']:.2f}) | "
                  f"{1e6 * med['evaluation']:.0f} ({ratio['evaluation']:.2f}) | "
                  f"{1e6 * med['solver']:.0f} ({ratio['solver']:.2f}) |")


if __name__ == "__main__":
    main()
