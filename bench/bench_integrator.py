"""Time per generalized-α step of the benchmark, nominal and with sensitivities (2r + 2s = 38 directions).

One call integrates a long interval (default 400 steps), so the Python→C++ call is amortized; the
state starts deformed and moving with non-zero inputs, so Newton iterates as in a real solve.
Medians of repeated calls. Finite differences of the interval map would cost 1 + 2(2r + 2s) = 77
nominal integrations for the same Jacobian; the ratio below is what exact sensitivities cost instead.

    python bench/bench_integrator.py [--steps 400] [--repeats 25] [--rho-inf 0.8] [--h 0.005]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import umdms
from umdms.examples import cart_three_arms, cart_three_arms_absolute, cart_three_arms_absolute_velocity


def median_time(fn, repeats: int) -> float:
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--repeats", type=int, default=25)
    ap.add_argument("--rho-inf", type=float, default=0.8)
    ap.add_argument("--h", type=float, default=0.005)
    args = ap.parse_args()

    model = cart_three_arms()
    rel, rel_dot = np.array([0.0, 2.0, -2.4, 0.2]), np.array([0.3, -1.0, 0.5, 2.0])
    q0 = cart_three_arms_absolute(*rel)
    v0 = cart_three_arms_absolute_velocity(rel, rel_dot)
    u0, u1 = np.array([5.0, 2.0, 1.0]), np.array([-3.0, 4.0, -1.0])

    def run(sens: bool):
        return umdms.interval_map(model, q0, v0, u0, u1, 0.0, args.h, args.steps, rho_inf=args.rho_inf,
                                  sensitivities=sens)

    iters = run(False).newton_iterations / args.steps
    t_nom = median_time(lambda: run(False), args.repeats) / args.steps
    t_sens = median_time(lambda: run(True), args.repeats) / args.steps
    print(f"benchmark cart_three_arms, r = {model.nq}, m = {model.n_constraints}, s = {model.n_inputs}; "
          f"h = {args.h}, rho_inf = {args.rho_inf}, {args.steps} steps per call, median of {args.repeats}")
    print(f"Newton iterations per step (mean):        {iters:8.2f}")
    print(f"nominal step:                             {t_nom * 1e6:8.2f} us")
    print(f"step with sensitivities (38 directions):  {t_sens * 1e6:8.2f} us")
    print(f"ratio sensitivity step / nominal step:    {t_sens / t_nom:8.2f}   (target <= 3)")
    print(f"central finite differences would cost:    {77:8.2f}   nominal steps per step")


if __name__ == "__main__":
    main()
