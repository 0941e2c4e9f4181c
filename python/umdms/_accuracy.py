"""Accuracy as a request: solve_dms(accuracy=...) refines the steps per interval until the true tracking
error (Solution.verify, an open-loop replay on a converged step) meets it.

Generalized-α is second order, so the tracking error falls like h² at a fixed N (docs/validation.md
§2.1: 2.6e-3, 6.4e-4, 1.6e-4 m at M = 5, 10, 20 on the benchmark with gravity). From the error e at M the
next M is ⌈M (e / (SAFETY · accuracy))^(1/order)⌉, at least M + 1, and the finer solve starts from the
coarser one's nodes (the same N: the same node times). Each round costs a solve and a verify. The law
holds only while the steps limit the error: the outputs are pinned at the nodes only, so at a fixed N
the error has a floor (the benchmark at N = 40: 1.7e-5 m for any M ≥ 20). A round that gains less than
a third of its predicted factor ends the loop with a message that names N as the limit.
"""
from __future__ import annotations

import math
import time
from typing import Any, Callable

from ._checks import finite_number, positive_int
from .integrator import IntegrationError

__all__ = ["refine", "check_accuracy"]

SAFETY = 0.7     # aim below the request: the h² law holds only asymptotically
MAX_ROUNDS = 5


def check_accuracy(accuracy: Any, max_M: Any, M: int) -> tuple[float, int]:
    """(accuracy, max_M) checked: a positive finite error in output units, and the largest M to try
    (at least M)."""
    acc = finite_number(accuracy, "accuracy")
    if acc <= 0:
        raise ValueError(f"accuracy must be > 0 (a tracking error in output units), got {acc}")
    most = positive_int(max_M, "max_M", minimum=1)
    if most < M:
        raise ValueError(f"max_M must be >= M = {M} (the first round's), got {most}")
    return acc, most


def refine(solve: Callable[[int, Any], Any], M: int, accuracy: float, max_M: int, warm_start: Any,
           progress: bool, order: int = 2) -> Any:
    """``solve(M, warm_start)`` → Solution, repeated with finer M until its verify() tracking error plus
    the replay's own error is at most ``accuracy``, M reaches ``max_M``, a round gains far less than the
    h^order law predicts, or MAX_ROUNDS rounds are done. ``order``: the integrator's (``umdms.shooting.ORDERS``: 2
    generalized-α, 3 extrapolated and Radau IIA). Returns the last Solution with ``settings["accuracy"]``: the request, what was
    reached (NaN where the last round failed), whether it was met, the last M (the base M of an
    extrapolated solve, whose settings["M"] is 2M), the order and each round's M, tracking error,
    replay error, solve and verify times (or its failure). A request not met makes the Solution a
    failure that says why."""
    rounds: list[dict[str, Any]] = []
    why = ""
    predicted = math.nan
    while True:
        t0 = time.perf_counter()
        try:
            sol = solve(M, warm_start)
        except ValueError as exc:  # e.g. M too large for the memory: the last round's solution stands
            if not rounds:
                raise
            rounds.append({"M": M, "failed": str(exc)})
            why = f"the solve at M = {M} was refused: {exc}"
            sol = warm_start
            break
        t_solve = time.perf_counter() - t0
        if not sol.success:
            rounds.append({"M": M, "failed": sol.message, "solve_time": t_solve})
            why = f"the solve at M = {M} failed"
            break
        t0 = time.perf_counter()
        try:
            report = sol.verify()
        except (IntegrationError, ValueError) as exc:
            rounds.append({"M": M, "failed": f"verify: {exc}", "solve_time": t_solve})
            why = f"the replay of the M = {M} solution failed ({exc})"
            break
        sol.last_verify = report  # the CLI prints it without replaying again
        error = report.tracking_error
        rounds.append({"M": M, "tracking_error": error, "replay_error": report.replay_error,
                       "replay_converged": report.converged, "solve_time": t_solve,
                       "verify_time": time.perf_counter() - t0, "iterations": sol.iterations})
        if report.converged and error + report.replay_error <= accuracy:
            break
        if len(rounds) >= 2 and error > 3.0 * predicted:
            why = (f"the error stopped falling with M ({rounds[-2]['tracking_error']:.2e} at M = "
                   f"{rounds[-2]['M']}, {error:.2e} at M = {M}, {predicted:.2e} expected): it is limited by "
                   f"the N nodes that pin the outputs; increase N")
            break
        if M >= max_M:
            why = f"M reached max_M = {max_M}"
            break
        if len(rounds) >= MAX_ROUNDS:
            why = f"{len(rounds)} rounds"
            break
        M_next = min(max_M, max(M + 1, math.ceil(M * (error / (SAFETY * accuracy)) ** (1.0 / order))))
        predicted = error * (M / M_next) ** order
        if progress:
            print(f"umdms DMS accuracy: M = {M}: tracking error {error:.2e} > {accuracy:.2e}; solving again "
                  f"with M = {M_next} from these nodes", flush=True)
        M, warm_start = M_next, sol
    measured = [r for r in rounds if "tracking_error" in r]
    last_ok = "failed" not in rounds[-1]
    reached = rounds[-1]["tracking_error"] if last_ok else math.nan
    met = last_ok and not why and rounds[-1]["replay_converged"] and reached + rounds[-1]["replay_error"] <= accuracy
    sol.settings["accuracy"] = {"requested": accuracy, "reached": reached, "met": met, "M": rounds[-1]["M"],
                                "order": order, "rounds": rounds}
    if not met:
        sol.success = False
        if not why:
            why = "the replay did not converge" if last_ok else "the last round failed"
        best = min(measured, key=lambda r: r["tracking_error"]) if measured else None
        sol.message += (f"; accuracy {accuracy:.2e} not met: {why}"
                        + (f" (best: {best['tracking_error']:.2e} at M = {best['M']})" if best else ""))
    if progress:
        print(f"umdms DMS accuracy: {'met' if met else 'NOT met'}: tracking error {reached:.2e} "
              f"(requested {accuracy:.2e}) at M = {rounds[-1]['M']} after {len(rounds)} round(s)"
              + ("" if met else f"; {why}"), flush=True)
    return sol
