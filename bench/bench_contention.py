"""DMS solve of the benchmark on 1 and 2 threads, on an idle machine and beside one busy process, for
each OpenMP wait policy: why umdms sets OMP_WAIT_POLICY=PASSIVE (umdms/_select_core.py).

The OpenMP runtime reads its wait policy once, when it loads, so every policy runs in a process of its
own; "GNU default" is libgomp without OMP_WAIT_POLICY (threads spin 300 000 rounds, then sleep),
reproduced with GOMP_SPINCOUNT=300000, which also stops umdms from setting its default. The busy process
is a Python loop that never sleeps. Thread counts interleaved solve by solve; medians of the rounds, with
the split evaluation / NLP solver.

    python bench/bench_contention.py [--N 80] [--rounds 5] [--policies default PASSIVE ACTIVE]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

POLICIES = {"default": {"GOMP_SPINCOUNT": "300000"}, "PASSIVE": {"OMP_WAIT_POLICY": "PASSIVE"},
            "ACTIVE": {"OMP_WAIT_POLICY": "ACTIVE"}}

WORKER = r"""
import json, sys
import umdms
from umdms.examples import cart_three_arms_problem
N, rounds = int(sys.argv[1]), int(sys.argv[2])
problem = cart_three_arms_problem()
umdms.solve_dms(problem, N=N, M=5, threads=2, progress=False)  # warm up
out = {1: [], 2: []}
for _ in range(rounds):
    for threads in (1, 2):
        s = umdms.solve_dms(problem, N=N, M=5, threads=threads, progress=False)
        if not s.success:
            raise SystemExit(f"solve failed: {s.message}")
        out[threads].append([s.timings["total"], s.timings["evaluation"], s.timings["solver"]])
print(json.dumps(out))
"""


def run_policy(policy: str, N: int, rounds: int) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")}
    env.update(POLICIES[policy])
    done = subprocess.run([sys.executable, "-c", WORKER, str(N), str(rounds)], env=env, capture_output=True,
                          text=True, check=True)
    return {int(k): v for k, v in json.loads(done.stdout.strip().splitlines()[-1]).items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--N", type=int, default=80)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--policies", nargs="+", default=list(POLICIES), choices=list(POLICIES))
    args = ap.parse_args()
    print(f"DMS, cart_three_arms, N = {args.N}, M = 5, SQP; {os.cpu_count()} cores; medians of {args.rounds} "
          "rounds, thread counts interleaved")
    print(f"{'machine':>14s} {'wait policy':>12s} {'thr':>4s} {'solve [s]':>10s} {'eval [s]':>9s} "
          f"{'NLP solver [s]':>15s} {'2 thr / 1 thr':>14s}")
    for busy in (False, True):
        for policy in args.policies:
            hog = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if busy else None
            try:
                res = run_policy(policy, args.N, args.rounds)
            finally:
                if hog is not None:
                    hog.kill()
                    hog.wait()
            med = {th: [statistics.median(r[i] for r in v) for i in range(3)] for th, v in res.items()}
            for th in (1, 2):
                ratio = f"{med[2][0] / med[1][0]:14.2f}" if th == 2 else ""
                print(f"{'1 core busy' if busy else 'idle':>14s} {policy:>12s} {th:4d} {med[th][0]:10.3f} "
                      f"{med[th][1]:9.3f} {med[th][2]:15.3f} {ratio}", flush=True)


if __name__ == "__main__":
    main()
