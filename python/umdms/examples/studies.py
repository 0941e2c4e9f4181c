"""The benchmarks as functions of the parameters a design study varies: what ``umdms sweep`` solves.

:func:`benchmark_problem` is a module-level function of plain values, so that a sweep's workers, on any
host with umdms installed, unpickle it by reference.
"""
from __future__ import annotations

import copy
from typing import Any, Mapping

from .._checks import nonnegative_number, positive_int, positive_number
from ..problem import InverseDynamicsProblem
from .cart_three_arms import cart_three_arms_data, cart_three_arms_problem
from .flexible_cart_arms import flexible_cart_arms_data, flexible_cart_arms_problem

__all__ = ["STUDY_PARAMETERS", "benchmark_problem", "check_study_parameters"]

# Per benchmark: parameter name -> what it sets (the JSON's value). motion_time moves t2 = t1 + T and tf
# with it, keeping the pre- and post-actuation phases.
STUDY_PARAMETERS: dict[str, dict[str, str]] = {
    "cart-three-arms": {
        "stiffness": "the passive joint's spring k [N m/rad] (50)",
        "damping": "the passive joint's damper d [N m s/rad] (0.25)",
        "motion_time": "the semicircle's duration t2 - t1 [s] (1.5)",
    },
    "flexible-cart-arms": {
        "youngs_modulus": "the strip's E [Pa], G scaled with it (70e9)",
        "payload": "the mass at the strip's free end [kg] (0.5)",
        "damping": "the strip's stiffness-proportional damping [s] (0)",
        "elements": "beam elements of the strip (8)",
        "motion_time": "the semicircle's duration t2 - t1 [s] (1.5)",
    },
}


_CHECKS = {"stiffness": positive_number, "motion_time": positive_number, "youngs_modulus": positive_number,
           "damping": nonnegative_number, "payload": nonnegative_number, "elements": positive_int}


def check_study_parameters(benchmark: str, parameters: Mapping[str, Any]) -> dict[str, Any]:
    """The parameters checked and converted (ValueError naming an unknown one, a value out of range or
    a benchmark that does not exist; TypeError for a non-number), without building the model: what a
    sweep's command line checks for every case before a worker starts."""
    if benchmark not in STUDY_PARAMETERS:
        raise ValueError(f"benchmark must be one of {sorted(STUDY_PARAMETERS)}, got {benchmark!r}")
    known = STUDY_PARAMETERS[benchmark]
    unknown = sorted(set(parameters) - set(known))
    if unknown:
        raise ValueError(f"{unknown[0]}: not a parameter of {benchmark} (its parameters: {', '.join(known)})")
    return {name: _CHECKS[name](value, name) for name, value in parameters.items()}


def _with_motion_time(data: dict[str, Any], motion_time: float) -> None:
    task = data["task"]
    post = task["tf"] - task["t2"]
    task["t2"] = task["t1"] + motion_time
    task["tf"] = task["t2"] + post


def benchmark_problem(benchmark: str, **parameters: Any) -> InverseDynamicsProblem:
    """The problem of ``benchmark`` ("cart-three-arms" or "flexible-cart-arms") with the given study
    parameters (STUDY_PARAMETERS[benchmark]; the others keep the JSON's values), checked by
    :func:`check_study_parameters`."""
    p = check_study_parameters(benchmark, parameters)
    if benchmark == "cart-three-arms":
        data = copy.deepcopy(cart_three_arms_data())
        joint = data["passive_joint"]
        joint["stiffness"] = p.get("stiffness", joint["stiffness"])
        joint["damping"] = p.get("damping", joint["damping"])
        if "motion_time" in p:
            _with_motion_time(data, p["motion_time"])
        return cart_three_arms_problem(data=data)
    data = copy.deepcopy(flexible_cart_arms_data())
    link = data["elastic_link"]
    if "youngs_modulus" in p:
        link["material"]["G"] *= p["youngs_modulus"] / link["material"]["E"]  # the same Poisson ratio
        link["material"]["E"] = p["youngs_modulus"]
    link["payload"]["mass"] = p.get("payload", link["payload"]["mass"])
    if "motion_time" in p:
        _with_motion_time(data, p["motion_time"])
    return flexible_cart_arms_problem(p.get("elements", 8), data=data, damping=p.get("damping", 0.0))
