"""Write the benchmark task as a case file for the C++ benchmarks (bench/cpp/): a header line, the
model as text (Model.to_text), then the desired outputs and their rates at the nodes of the finest grid, the objective
terms, and the Ipopt-free settings. Every N that divides --n-max reuses a subset of those nodes, so one
file serves N = 40 … 1280.

    python bench/write_case.py --out build/bench/cart_three_arms.case [--n-max 1280]
"""
from __future__ import annotations

import argparse
import os

import numpy as np

from umdms._io import atomic_write
from umdms.examples import cart_three_arms_problem
from umdms.shooting import rigid_motion


def case_text(n_max: int, rho_inf: float) -> str:
    problem = cart_three_arms_problem()
    model = problem.model
    t = problem.t0 + (problem.tf - problem.t0) * np.arange(n_max + 1) / n_max
    Y, Yd, _ = problem.trajectory.evaluate(t)
    terms = problem.objective_terms(n_max, rigid_motion(problem, t).q)
    fmt = lambda a: " ".join(repr(float(v)) for v in np.ravel(a))
    lines = ["umdms-bench-case 1", model.core.to_text().rstrip("\n"), f"name {model.name}", f"t0 {problem.t0!r}", f"tf {problem.tf!r}",
             f"rho_inf {rho_inf!r}", f"q_guess {fmt(model.q_ref)}", f"nodes {n_max + 1} {model.n_outputs}"]
    lines += [f"{fmt([tk])} {fmt(y)} {fmt(yd)}" for tk, y, yd in zip(t, Y, Yd)]
    lines.append(f"terms {len(terms)}")
    for a, b, weight, terminal in terms:
        lines.append(f"{weight!r} {int(terminal)} {fmt(a)}")
        lines.append(fmt(b))
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--n-max", type=int, default=1280)
    ap.add_argument("--rho-inf", type=float, default=0.8)
    args = ap.parse_args()
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    text = case_text(args.n_max, args.rho_inf).encode()
    atomic_write(args.out, lambda fh: fh.write(text))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
