"""Time one full evaluation (M, g, K_t, C_t, Φ, B, ∂(Bq̇)/∂q, y, D) of the benchmark model.

Calls go through the binding, so each figure contains the Python→C++ call; the same call with an
empty request (nothing evaluated, same argument checks) is timed in the same run as the baseline,
and the difference is the C++ assembly itself. Medians of repeated batches.

    python bench/bench_model.py [--repeats 30] [--batch 2000]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import umdms
from umdms import _core


def per_call(fn, batch: int, repeats: int) -> float:
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(batch):
            fn()
        samples.append((time.perf_counter() - t0) / batch)
    return statistics.median(samples)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--batch", type=int, default=2000)
    args = ap.parse_args()

    model = umdms.examples.cart_three_arms()
    rng = np.random.default_rng(0)
    q = umdms.examples.cart_three_arms_initial_configuration(model)
    v, a, lam = rng.standard_normal(16), rng.standard_normal(16), rng.standard_normal(12)
    data = model.new_data()
    core = model.core

    rows = [("empty request (binding baseline)", lambda: _core.evaluate(core, data, q, v, a, lam, 0.0, 0))]
    for label, req in (("M", _core.MASS), ("g", _core.FORCES), ("K_t, C_t", _core.TANGENT),
                       ("Phi, B", _core.CONSTRAINTS), ("all matrices", _core.ALL)):
        rows.append((label, lambda req=req: _core.evaluate(core, data, q, v, a, lam, 0.0, req)))
    times = [(label, per_call(fn, args.batch, args.repeats)) for label, fn in rows]
    base = times[0][1]
    print(f"benchmark cart_three_arms (r = {model.nq}, m = {model.n_constraints}), "
          f"median of {args.repeats} x {args.batch} calls")
    print(f"{'request':34s} {'per call [us]':>14s} {'minus baseline [us]':>20s}")
    for label, t in times:
        print(f"{label:34s} {t * 1e6:14.3f} {(t - base) * 1e6:20.3f}")


if __name__ == "__main__":
    main()
