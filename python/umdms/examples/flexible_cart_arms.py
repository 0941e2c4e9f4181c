"""The flexible counterpart of the paper's benchmark: the cart and arms 1 and 2 of cart_three_arms, with
the passive joint and rigid arm 3 replaced by a thin aluminium strip clamped to arm 2 and carrying a
payload. The shipped ``flexible_cart_arms.json`` is the definition.

Nodes: 1 (cart, x only), 2 and 5 (proximal ends of arms 1 and 2, with rotation), 3 (distal end of
arm 1, translation only), ``link`` (the strip's root, welded to arm 2's distal end) and ``link.1`` …
``link.n`` (the strip's nodes, ``link.n`` its tip). r = 3 + 3 (n + 1) + 5, m = 10; the strip's
elements are the model's beams 0 … n − 1 from the root. Underactuation comes from the flexibility
alone: 3 + 3 n degrees of freedom, 3 inputs.
"""
from __future__ import annotations

import json
import math
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np

from .. import problem as objectives
from .._checks import positive_int
from ..model import Model, ModelBuilder, fixed
from ..problem import InverseDynamicsProblem
from ..statics import static_equilibrium
from .cart_three_arms import PATH_CENTRE, PATH_RADIUS, cart_three_arms_trajectory

ROOT, TIP = "link", "link.{n}"


@lru_cache(maxsize=1)
def _data_text() -> str:
    return resources.files(__package__).joinpath("flexible_cart_arms.json").read_text(encoding="utf-8")


def flexible_cart_arms_data() -> dict[str, Any]:
    """The benchmark definition (a fresh dict parsed from the shipped JSON)."""
    return json.loads(_data_text())


def _section(link: dict[str, Any]) -> dict[str, float]:
    """EA, GA, EI, rhoA, rhoI from the material and the section (the JSON's "derived" block rounds them)."""
    mat, sec = link["material"], link["section"]
    A = sec["width"] * sec["thickness"]
    I = sec["width"] * sec["thickness"] ** 3 / 12.0
    return {"EA": mat["E"] * A, "GA": sec["shear_correction"] * mat["G"] * A, "EI": mat["E"] * I,
            "rhoA": mat["density"] * A, "rhoI": mat["density"] * I}


def flexible_cart_arms(elements: int = 8, data: dict[str, Any] | None = None, damping: float = 0.0) -> Model:
    """The flexible benchmark with the strip meshed into ``elements`` beam elements.

    r = 11 + 3·elements, m = 10, s = 3, outputs (x, tip_x, tip_y). ``damping``: the strip's
    stiffness-proportional coefficient [s] (the JSON's link is undamped). ``data`` replaces the shipped
    definition (same layout), for studies of other parameters.
    """
    n = positive_int(elements, "elements")
    data = flexible_cart_arms_data() if data is None else data
    init = data["task"]["initial_configuration"]
    arm1, arm2 = data["rigid_arms"]
    link = data["elastic_link"]
    x, th2 = init["x"], math.radians(init["alpha1_deg"])
    th5 = th2 + math.radians(init["alpha2_deg"])
    p3 = np.array([x, 0.0]) + arm1["length"] * np.array([math.cos(th2), math.sin(th2)])
    p6 = p3 + arm2["length"] * np.array([math.cos(th5), math.sin(th5)])

    b = ModelBuilder("flexible_cart_arms")
    b.set_gravity(data["gravity"])
    b.add_node("1", x=x, y=fixed(0.0), theta=fixed(0.0))
    b.add_node("2", x=x, y=0.0, theta=th2)
    b.add_node("3", x=p3[0], y=p3[1])
    b.add_node("5", x=p3[0], y=p3[1], theta=th5)
    b.add_node(ROOT, x=p6[0], y=p6[1], theta=th5)
    nodes = b.mesh_beam(ROOT, length=link["length"], elements=n, **_section(link), damping=damping)

    b.add_point_mass("1", mass=data["cart"]["mass"])
    for node, arm in (("2", arm1), ("5", arm2)):
        b.add_rigid_body(node, mass=arm["mass"], com=(arm["com"], 0.0), inertia=arm["inertia_com"])
    payload = link["payload"]
    b.add_point_mass(nodes[-1], mass=payload["mass"])
    if payload.get("inertia", 0.0):
        b.add_rigid_body(nodes[-1], mass=0.0, inertia=payload["inertia"])

    b.add_hinge("1", "2")
    b.add_rigid_offset("3", on="2", offset=(arm1["length"], 0.0))
    b.add_hinge("3", "5")
    b.add_weld(ROOT, on="5", offset=(arm2["length"], 0.0), angle=0.0)

    b.add_force_input("1", "x", name="F")
    b.add_torque_input("2", reaction="1", name="T1")
    b.add_torque_input("5", reaction="2", name="T2")

    b.add_coordinate_output("1", "x", name="x")
    b.add_point_output(nodes[-1], name="tip")
    return b.build()


def link_nodes(model: Model) -> list[str]:
    """The strip's node names from the root to the tip."""
    n = sum(1 for name in model.coordinate_names if name.startswith("link.") and name.endswith(".theta"))
    return [ROOT] + [f"link.{i}" for i in range(1, n)]


def link_beams(model: Model) -> list[int]:
    """The strip's beam elements (all beams of the model), root to tip."""
    return list(range(len(link_nodes(model)) - 1))


def tip_rotation(model: Model) -> dict[str, float]:
    """θ_tip − θ_root, the strip's tip rotation relative to its root (the analogue of β), as coefficients."""
    nodes = link_nodes(model)
    return {f"{nodes[-1]}.theta": 1.0, f"{ROOT}.theta": -1.0}


def flexible_cart_arms_initial_configuration(model: Model | None = None) -> np.ndarray:
    """q at t0: the cart at x = 0, the tip at the path's start point, the strip straight and unstressed
    (the static equilibrium there: with zero gravity, the JSON's configuration)."""
    model = flexible_cart_arms() if model is None else model
    y0 = np.array([0.0, PATH_CENTRE[0] - PATH_RADIUS, PATH_CENTRE[1]])
    return static_equilibrium(model, y0, 0.0, model.q_ref).q


def flexible_cart_arms_trajectory(data: dict[str, Any] | None = None):
    """y_d = (x_d, tip_x, tip_y): the cart held at 0, the tip over cart_three_arms' semicircle and time law."""
    task = (flexible_cart_arms_data() if data is None else data)["task"]
    return cart_three_arms_trajectory({"task": task})


def flexible_cart_arms_problem(elements: int = 8, objective: str = "strain_energy",
                               data: dict[str, Any] | None = None, model: Model | None = None,
                               damping: float = 0.0) -> InverseDynamicsProblem:
    """The benchmark task of the JSON (t0 = 0, tf = 2.0; the motion from t1 = 0.2 to t2 = 1.7).

    objective: "strain_energy" (J = ∫ U_link dt, the JSON's) or "tip_rotation" (∫(θ_tip − θ_root)²).
    The problem's internal coordinate (results, plots) is the relative tip rotation.
    """
    data = flexible_cart_arms_data() if data is None else data
    model = flexible_cart_arms(elements, data, damping) if model is None else model
    rot = tip_rotation(model)
    if objective == "strain_energy":
        term = objectives.strain_energy(link_beams(model))
    elif objective == "tip_rotation":
        term = objectives.internal(rot)
    else:
        raise ValueError(f"objective must be one of ['strain_energy', 'tip_rotation'], got {objective!r}")
    task = data["task"]
    return InverseDynamicsProblem(model, flexible_cart_arms_trajectory(data), task["t0"], task["tf"], term,
                                  internal=rot, internal_name="tip rotation")
