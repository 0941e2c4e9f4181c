"""DMS solve of the benchmark: time, iterations and the split evaluation / Ipopt, 1 and 2 threads,
for N = 40 … 320 (M = 5), plus the speed-up of one NLP evaluation (all intervals with sensitivities)
on 2 threads against 1, timed in the same run. Medians of repeats.

    python bench/bench_solve.py [--N 40 80 160 320 640 1280] [--M 5] [--repeats 5] [--threads 1 2]
                                [--line-search auto filter]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import umdms
from umdms import _core
from umdms.examples import cart_three_arms_problem
from umdms.shooting import rigid_motion


def eval_time(problem, N, M, threads, repeats):
    t = np.linspace(problem.t0, problem.tf, N + 1)
    rigid = rigid_motion(problem, t)
    nlp = _core.ShootingNLP(problem.model.core, N, M, problem.t0, problem.tf, 0.8, 1e-10, 25, threads, True,
                            problem.trajectory(t), problem.objective_terms(N, rigid.q))
    x = np.hstack([rigid.q, rigid.v, rigid.u]).ravel()
    nlp.evaluate(x, True)
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        nlp.evaluate(x, True)
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--N", type=int, nargs="+", default=[40, 80, 160, 320, 640, 1280])
    ap.add_argument("--M", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--line-search", nargs="+", default=["auto"], choices=["auto", "filter", "none"])
    args = ap.parse_args()
    problem = cart_three_arms_problem()
    umdms.solve_dms(problem, N=20, M=args.M, threads=1, progress=False)  # warm up imports and caches

    print(f"DMS, cart_three_arms, M = {args.M}, rho_inf = 0.8, tol = 1e-6; medians of {args.repeats} solves")
    print(f"{'N':>5s} {'line search':>11s} {'thr':>4s} {'solve [s]':>10s} {'iter':>5s} {'evals':>6s} {'eval [s]':>9s} "
          f"{'Ipopt+py [s]':>13s} {'guess [s]':>10s} {'1 eval [ms]':>12s}")
    for N in args.N:
        evals = {}
        for ls, th in ((ls, th) for ls in args.line_search for th in args.threads):
            reps = args.repeats if N <= 320 else 1  # one solve at N = 1280 takes seconds
            runs = [umdms.solve_dms(problem, N=N, M=args.M, threads=th, progress=False, line_search=ls)
                    for _ in range(reps)]
            med = lambda key: statistics.median(r.timings[key] for r in runs)
            if th not in evals:
                evals[th] = eval_time(problem, N, args.M, th, 3 * args.repeats)
            r0 = runs[0]
            print(f"{N:5d} {ls:>11s} {th:4d} {med('total'):10.3f} {r0.iterations:5d} {r0.timings['evaluations']:6d} "
                  f"{med('evaluation'):9.3f} {med('solver'):13.3f} {med('initial_guess'):10.4f} {evals[th] * 1e3:12.2f}"
                  + ("" if r0.success else "  FAILED"))
        if 1 in evals:
            for th in args.threads:
                if th != 1:
                    print(f"      evaluation speed-up on {th} threads: {evals[1] / evals[th]:.2f} "
                          f"(efficiency {evals[1] / evals[th] / th:.0%})")


if __name__ == "__main__":
    main()
