"""Command line: ``umdms check cart-three-arms``."""
from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from . import examples
from .statics import zero_dynamics_poles

EXAMPLES = ("cart-three-arms",)


def _check(name: str) -> int:
    model = examples.cart_three_arms()
    q0 = examples.cart_three_arms_initial_configuration(model)
    rel = _clean(examples.cart_three_arms_relative(q0))
    ev = model.evaluate(q0, what=("Phi", "y"))
    poles = zero_dynamics_poles(model, q0)
    print(f"model {model.name}")
    print(f"  coordinates r = {model.nq}, constraints m = {model.n_constraints}, inputs s = {model.n_inputs}")
    print(f"  degrees of freedom r - rank B = {model.degrees_of_freedom(q0)}, "
          f"underactuation = {model.degrees_of_freedom(q0) - model.n_inputs}")
    print(f"  q = ({', '.join(model.coordinate_names)})")
    print("initial configuration (t0)")
    print(f"  x = {rel[0]:.6f} m, alpha1 = {math.degrees(rel[1]):.4f} deg, "
          f"alpha2 = {math.degrees(rel[2]):.4f} deg, beta = {math.degrees(rel[3]):.4f} deg")
    print(f"  outputs (x, EF_x, EF_y) = ({', '.join(f'{v:.6f}' for v in _clean(ev.y))}), "
          f"|Phi| = {np.max(np.abs(ev.Phi)):.1e}")
    print("zero dynamics poles (rad/s): " + ", ".join(_fmt(p) for p in poles))
    unstable = any(p.real > 0 for p in poles)
    print("  non-minimum phase: unstable zero dynamics" if unstable else "  minimum phase")
    return 0


def _clean(x: np.ndarray) -> np.ndarray:
    """Round-off below 1e-12 printed as 0 rather than -0.000000."""
    return np.where(np.abs(x) < 1e-12, 0.0, x)


def _fmt(p: complex) -> str:
    return f"{p.real:+.4f}" if abs(p.imag) < 1e-9 else f"{p.real:+.4f}{p.imag:+.4f}j"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="umdms", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    check = sub.add_parser("check", help="build an example model and print its structure and zero dynamics")
    check.add_argument("example", choices=EXAMPLES)
    args = parser.parse_args(argv)
    if args.command == "check":
        return _check(args.example)
    return 2  # pragma: no cover - argparse rejects unknown commands


if __name__ == "__main__":
    sys.exit(main())
