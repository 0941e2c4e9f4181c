"""Accuracy as a request: solve_dms(accuracy=...) refines the steps per interval until the true tracking
error (Solution.verify, an open-loop replay on a converged step) meets it.

Generalized-α is second order, so the tracking error falls like h² at a fixed N (docs/validation.md
§2.1: 2.6e-3, 6.4e-4, 1.6e-4 m at M = 5, 10, 20 on the benchmark with gravity). From the error e at M the
next M is ⌈M (e / (SAFETY · accuracy))^½⌉, at least M + 1, and the finer solve starts from the coarser
one's nodes (the same N: the same node times). Each round costs a solve and a verify.
"""
from __future__ import annotations

import math
import time
from typing import Any, Callable

from ._checks import finite_number, positive_int

__all__ = ["refine", "check_accuracy"]

SAFETY = 0.7     # aim below the request: the h² law holds only asymptotically
MAX_ROUNDS = 5


def check_accuracy(accuracy: Any, max_M: Any) -> tuple[float, int]:
    """(accuracy, max_M) checked: a positive finite error in output units, and the largest M to try."""
    acc = finite_number(accuracy, "accuracy")
    if acc <= 0:
        raise ValueError(f"accuracy must be > 0 (a tracking error in output units), got {acc}")
    return acc, positive_int(max_M, "max_M", minimum=1)


def refine(solve: Callable[[int, Any], Any], M: int, accuracy: float, max_M: int, warm_start: Any,
           progress: bool, order: int = 2) -> Any:
    """``solve(M, warm_start)`` → Solution, repeated with finer M until its verify() tracking error is at
    most ``accuracy`` or M reaches ``max_M`` (or MAX_ROUNDS rounds); ``order``: the integrator's (2 for
    generalized-α, 3 extrapolated), for the next M. Returns the last Solution with
    ``settings["accuracy"]``: the request, what was reached, whether it was met, and each round's M,
    tracking error, solve and verify times. A request not met makes the Solution a failure that says so."""
    rounds: list[dict[str, Any]] = []
    sol = None
    while True:
        t0 = time.perf_counter()
        sol = solve(M, warm_start)
        t_solve = time.perf_counter() - t0
        if not sol.success:
            break
        t0 = time.perf_counter()
        report = sol.verify()
        error = report.tracking_error
        rounds.append({"M": M, "tracking_error": error, "replay_error": report.replay_error,
                       "solve_time": t_solve, "verify_time": time.perf_counter() - t0,
                       "iterations": sol.iterations})
        if error <= accuracy or M >= max_M or len(rounds) >= MAX_ROUNDS:
            break
        M_next = min(max_M, max(M + 1, math.ceil(M * (error / (SAFETY * accuracy)) ** (1.0 / order))))
        if progress:
            print(f"umdms DMS accuracy: M = {M}: tracking error {error:.2e} > {accuracy:.2e}; solving again "
                  f"with M = {M_next} from these nodes", flush=True)
        M, warm_start = M_next, sol
    reached = rounds[-1]["tracking_error"] if rounds else math.nan
    met = bool(rounds) and reached <= accuracy
    sol.settings["accuracy"] = {"requested": accuracy, "reached": reached, "met": met, "M": M, "rounds": rounds,
                                "order": order}
    if sol.success and not met:
        sol.success = False
        why = f"M reached max_M = {max_M}" if M >= max_M else f"{len(rounds)} rounds"
        sol.message += (f"; accuracy {accuracy:.2e} not met: tracking error {reached:.2e} at M = {M} ({why})")
    if progress:
        print(f"umdms DMS accuracy: {'met' if met else 'NOT met'}: tracking error {reached:.2e} "
              f"(requested {accuracy:.2e}) at M = {M} after {len(rounds)} round(s)", flush=True)
    return sol
