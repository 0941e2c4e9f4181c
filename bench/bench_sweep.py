"""Throughput of umdms.sweep against a serial loop over the same cases, and what warm starts save.

    python bench/bench_sweep.py [--cases 16] [--rounds 3] [--N 80] [--M 5] [--no-replay]

The cases: cart_three_arms over the passive joint's stiffness (20 … 80 N m/rad) and two motion times
(1.2, 1.5 s). Per round, in turn: a serial loop in this process with 1 OpenMP thread per solve, the
same loop with one thread per core (what a user without Dask runs), and umdms.sweep on a LocalCluster of
one worker per core (1 thread each) started before the round, whose start is reported apart. Each
prints cases per second; the ratios are per round, then the median over rounds. The sweep's results
are checked equal to the serial loop's (objective and iterations per case).

Warm starts: along the stiffness at one motion time, each case solved cold and from its predecessor's
Solution (serially, 1 thread): total iterations and time of the chain.
"""
from __future__ import annotations

import argparse
import functools
import statistics
import tempfile
import time

import numpy as np

import umdms
from umdms._checks import available_cores
from umdms._sweep import solve_case
from umdms.examples.studies import benchmark_problem

CART = functools.partial(benchmark_problem, "cart-three-arms")


def serial(cases, options, threads, replay):
    t0 = time.perf_counter()
    out = [solve_case(CART, c, options, threads, replay)[0] for c in cases]
    return time.perf_counter() - t0, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=16, help="cases (even; half per motion time)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--N", type=int, default=80)
    ap.add_argument("--M", type=int, default=5)
    ap.add_argument("--no-replay", action="store_true", help="without the open-loop replay of each solution")
    args = ap.parse_args()
    from dask.distributed import Client, LocalCluster

    cores, replay = available_cores(), not args.no_replay
    options = {"N": args.N, "M": args.M}
    cases = umdms.grid(stiffness=np.linspace(20.0, 80.0, args.cases // 2).tolist(), motion_time=[1.2, 1.5])
    print(f"{len(cases)} cases of cart_three_arms, N = {args.N}, M = {args.M}, replay {replay}, {cores} cores, "
          f"umdms core {umdms.core_build}")
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=cores, threads_per_worker=1, processes=True, dashboard_address=":0")
    client = Client(cluster)
    print(f"LocalCluster of {cores} workers started in {time.perf_counter() - t0:.2f} s (not in the times below)")
    serial(cases[:2], options, 1, replay)  # warm the imports and caches of this process
    umdms.sweep(CART, cases[:cores], tempfile.mkdtemp(), client=client, progress=False, replay=replay, **options)
    rows = {"serial, 1 thread": [], f"serial, {cores} threads": [], f"sweep, {cores} workers x 1 thread": []}
    for r in range(args.rounds):
        t1, ref = serial(cases, options, 1, replay)
        tT, _ = serial(cases, options, cores, replay)
        with tempfile.TemporaryDirectory() as store:
            t0 = time.perf_counter()
            recs = umdms.sweep(CART, cases, store, client=client, progress=False, replay=replay, **options)
            tD = time.perf_counter() - t0
        same = all(a["objective"] == b["objective"] and a["iterations"] == b["iterations"] for a, b in zip(ref, recs))
        for key, t in zip(rows, (t1, tT, tD)):
            rows[key].append(t)
        print(f"round {r + 1}: serial 1 thread {t1:.2f} s, serial {cores} threads {tT:.2f} s, sweep {tD:.2f} s; "
              f"sweep equal to serial: {same}")
    base = rows["serial, 1 thread"]
    print(f"\n{'':34s} {'median [s]':>10s} {'cases/s':>8s} {'speed-up vs serial 1 thread':>28s}")
    for key, ts in rows.items():
        med = statistics.median(ts)
        ratio = statistics.median(b / t for b, t in zip(base, ts))
        print(f"{key:34s} {med:10.2f} {len(cases) / med:8.2f} {ratio:28.2f}")
    client.close()
    cluster.close()

    chain = [c for c in cases if c["motion_time"] == 1.5]
    cold_it = warm_it = 0
    t0 = time.perf_counter()
    for c in chain:
        cold_it += solve_case(CART, c, options, 1, False)[1].iterations
    t_cold = time.perf_counter() - t0
    t0, prev = time.perf_counter(), None
    for c in chain:
        rec, prev = solve_case(CART, c, options, 1, False, warm=prev)
        warm_it += rec["iterations"]
    t_warm = time.perf_counter() - t0
    print(f"\nwarm starts along the stiffness ({len(chain)} cases, motion time 1.5 s, no replay): "
          f"cold {cold_it} iterations in {t_cold:.2f} s, warm {warm_it} in {t_warm:.2f} s")


if __name__ == "__main__":
    main()
