"""The benchmarks as functions of the parameters a design study varies: what ``umdms sweep`` solves.

:func:`benchmark_problem` is a module-level function of plain values, so that a sweep's workers, on any
host with umdms installed, unpickle it by reference.
"""
from __future__ import annotations

import copy
from typing import Any

from .._checks import finite_number, positive_int
from ..problem import InverseDynamicsProblem
from .cart_three_arms import cart_three_arms_data, cart_three_arms_problem
from .flexible_cart_arms import flexible_cart_arms_data, flexible_cart_arms_problem

__all__ = ["STUDY_PARAMETERS", "benchmark_problem"]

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


def _positive(x: Any, name: str) -> float:
    x = finite_number(x, name)
    if x <= 0:
        raise ValueError(f"{name} must be > 0, got {x}")
    return x


def _with_motion_time(data: dict[str, Any], motion_time: float) -> None:
    task = data["task"]
    post = task["tf"] - task["t2"]
    task["t2"] = task["t1"] + motion_time
    task["tf"] = task["t2"] + post


def benchmark_problem(benchmark: str, **parameters: Any) -> InverseDynamicsProblem:
    """The problem of ``benchmark`` ("cart-three-arms" or "flexible-cart-arms") with the given study
    parameters (STUDY_PARAMETERS[benchmark]; the others keep the JSON's values). ValueError naming the
    parameter for an unknown one or a value out of range; TypeError for a non-number."""
    if benchmark not in STUDY_PARAMETERS:
        raise ValueError(f"benchmark must be one of {sorted(STUDY_PARAMETERS)}, got {benchmark!r}")
    known = STUDY_PARAMETERS[benchmark]
    unknown = sorted(set(parameters) - set(known))
    if unknown:
        raise ValueError(f"{unknown[0]}: not a parameter of {benchmark} (its parameters: {', '.join(known)})")
    if benchmark == "cart-three-arms":
        data = copy.deepcopy(cart_three_arms_data())
        if "stiffness" in parameters:
            data["passive_joint"]["stiffness"] = _positive(parameters["stiffness"], "stiffness")
        if "damping" in parameters:
            d = finite_number(parameters["damping"], "damping")
            if d < 0:
                raise ValueError(f"damping must be >= 0, got {d}")
            data["passive_joint"]["damping"] = d
        if "motion_time" in parameters:
            _with_motion_time(data, _positive(parameters["motion_time"], "motion_time"))
        return cart_three_arms_problem(data=data)
    data = copy.deepcopy(flexible_cart_arms_data())
    if "youngs_modulus" in parameters:
        material = data["elastic_link"]["material"]
        E = _positive(parameters["youngs_modulus"], "youngs_modulus")
        material["G"] *= E / material["E"]  # the same Poisson ratio
        material["E"] = E
    if "payload" in parameters:
        m = finite_number(parameters["payload"], "payload")
        if m < 0:
            raise ValueError(f"payload must be >= 0, got {m}")
        data["elastic_link"]["payload"]["mass"] = m
    if "motion_time" in parameters:
        _with_motion_time(data, _positive(parameters["motion_time"], "motion_time"))
    elements = positive_int(parameters.get("elements", 8), "elements")
    damping = finite_number(parameters.get("damping", 0.0), "damping")
    if damping < 0:
        raise ValueError(f"damping must be >= 0, got {damping}")
    return flexible_cart_arms_problem(elements, data=data, damping=damping)
