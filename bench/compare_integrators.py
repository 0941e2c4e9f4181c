"""Generalized-α against Radau IIA (and the extrapolated generalized-α) in DMS on the three benchmarks:
solve time (the better of two runs) and the true tracking error of the solution (Solution.verify: the
inputs replayed open loop on a converged refinement), N = 80, in one run so that the ratios compare.
Then the global order of each scheme on the benchmark's motion (positions, velocities, multipliers:
error ratio per halving of h against a fine Radau IIA integration of the same inputs). Results in
docs/validation.md §2.4.

    python bench/compare_integrators.py [--quick] [--threads 2] [--independent]
"""
from __future__ import annotations

import argparse
import copy
import time

import numpy as np

import umdms
from umdms.cli import FLEXIBLE_SOLVE
from umdms.examples import cart_three_arms_data, cart_three_arms_problem, flexible_cart_arms_problem


def gravity_problem():
    data = copy.deepcopy(cart_three_arms_data())
    data["gravity"] = [0.0, -9.81]
    return cart_three_arms_problem(objective="beta_deviation", data=data)


CASES = {
    "cart_three_arms": (cart_three_arms_problem, {}, [("generalized-alpha", 5), ("generalized-alpha", 20),
                                                      ("extrapolated", 4), ("radau-iia", 1), ("radau-iia", 2)]),
    "with gravity": (gravity_problem, {}, [("generalized-alpha", 5), ("generalized-alpha", 20), ("extrapolated", 4),
                                           ("radau-iia", 1), ("radau-iia", 2)]),
    "flexible, n = 8": (flexible_cart_arms_problem, FLEXIBLE_SOLVE, [("generalized-alpha", 5), ("generalized-alpha", 20),
                                                                    ("radau-iia", 1), ("radau-iia", 2)]),
}


def solves(threads: int, repeats: int) -> None:
    print(f"DMS, N = 80, tol 1e-6, threads = {threads}; solve time: best of {repeats}; tracking error: verify()")
    print("| task | integrator | M | iterations | solve [s] | tracking error [m] | replay's own error | "
          "at the solve's step | against generalized-α M = 5 |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---|")
    for name, (make, kw, runs) in CASES.items():
        problem = make()
        base = None
        for integrator, M in runs:
            best, sol = np.inf, None
            for _ in range(repeats):
                t = time.perf_counter()
                sol = umdms.solve_dms(problem, N=80, M=M, integrator=integrator, threads=threads, progress=False, **kw)
                best = min(best, time.perf_counter() - t)
            if not sol.success:
                print(f"| {name} | {integrator} | {M} | {sol.iterations} | failed: {sol.message[:60]} | | | | |")
                continue
            rep = sol.verify()
            ratio = f"{base[1] / rep.tracking_error:.0f}× smaller, {best / base[0]:.2f}× the time" if base else ""
            base = base or (best, rep.tracking_error)
            steps = f"{M} + {2 * M}" if integrator == "extrapolated" else str(M)
            print(f"| {name} | {integrator} | {steps} | {sol.iterations} | {best:.3f} | {rep.tracking_error:.2e} | "
                  f"{rep.replay_error:.1e} | {rep.solve_step_error:.1e} | {ratio} |", flush=True)


def orders() -> None:
    problem = cart_three_arms_problem()
    sol = umdms.solve_dms(problem, N=40, M=5, threads=1, progress=False)
    q0, v0, inputs, T = sol.q_nodes[0], sol.v_nodes[0], (sol.t_nodes, sol.u_nodes), 2.0

    def run(method: str, stages: int, h: float):
        return umdms.simulate(problem.model, q0, v0, 0.0, T, h, inputs, method=method, stages=stages, tol=1e-13,
                              consistency_tol=1e-6)

    h_ref = 0.00625 / 16
    ref = run("radau-iia", 3, h_ref)
    print("\nGlobal error on the benchmark's motion over 2 s (max over the steps; reference Radau IIA at h = "
          f"{h_ref:.3g} s), and the ratio per halving of h")
    print("| scheme | h [s] | positions | velocities | multipliers |")
    print("|---|---:|---:|---:|---:|")
    for method, stages in [("generalized-alpha", 3), ("radau-iia", 2), ("radau-iia", 3)]:
        prev = None
        for h in (0.05, 0.025, 0.0125, 0.00625):
            r = run(method, stages, h)
            k = int(round(h / h_ref))
            e = (np.abs(r.q - ref.q[::k]).max(), np.abs(r.v - ref.v[::k]).max(), np.abs(r.lam - ref.lam[::k]).max())
            cells = [f"{x:.2e}" + (f" ({p / x:.1f})" if prev else "") for x, p in zip(e, prev or e)]
            label = "generalized-α ρ∞ = 0.8" if method == "generalized-alpha" else f"Radau IIA, {stages} stages"
            print(f"| {label} | {h} | " + " | ".join(cells) + " |", flush=True)
            prev = e


def independent() -> None:
    """The verify figure against an independent simulator: DOP853 (rtol 1e-11) on the relative-coordinate
    model of bench/compare_casadi.py (built with CasADi, the bench extra), driven by the node inputs."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import compare_casadi as cc
    from umdms.examples import cart_three_arms_relative

    cc._import_casadi()
    print("\nIndependent replay (DOP853 on relative coordinates; max over 2001 times of max_i |y_i − y_d,i|) "
          "against verify() (max over the replay's steps of ‖y − y_d‖₂)")
    print("| task | integrator | M | verify [m] | DOP853 [m] | ratio |")
    print("|---|---|---:|---:|---:|---:|")
    for name, make in (("cart_three_arms", cart_three_arms_problem), ("with gravity", gravity_problem)):
        problem = make()
        data = copy.deepcopy(cart_three_arms_data())
        if name == "with gravity":
            data["gravity"] = [0.0, -9.81]
        f, yfun = cc.relative_model(data)
        for integrator, M in (("generalized-alpha", 5), ("radau-iia", 1)):
            sol = umdms.solve_dms(problem, N=80, M=M, integrator=integrator, threads=2, progress=False)
            x0 = np.concatenate([cart_three_arms_relative(sol.q_nodes[0]), cart_three_arms_relative(sol.v_nodes[0])])
            ref = cc.reference_error(f, yfun, problem, sol.t_nodes, x0, sol.u_nodes)
            mine = sol.verify().tracking_error
            print(f"| {name} | {integrator} | {M} | {mine:.2e} | {ref:.2e} | {mine / ref:.2f} |", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one run per solve, no order study")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--independent", action="store_true",
                        help="only the comparison with an independent simulator (needs casadi, the bench extra)")
    args = parser.parse_args()
    if args.independent:
        independent()
        return
    solves(args.threads, 1 if args.quick else 2)
    if not args.quick:
        orders()


if __name__ == "__main__":
    main()
