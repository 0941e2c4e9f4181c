"""The benchmark of the method paper (section 8): a cart carrying three arms, the last one behind a
passive spring–damper joint. The shipped ``cart_three_arms.json`` is the definition.

Nodes 1 (cart), 2/5/8 (proximal ends of arms 1–3, with rotation) and 3/6/9 (distal ends,
translation only); q = (x1, x2, y2, θ2, x3, y3, x5, y5, θ5, x6, y6, x8, y8, θ8, x9, y9), eq. (37).
"""
from __future__ import annotations

import json
import math
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np

from .. import problem as objectives
from .._checks import finite_number
from ..model import Model, ModelBuilder, fixed
from ..problem import InverseDynamicsProblem
from ..statics import static_equilibrium
from ..trajectory import CircularArc, Constant, PathTrajectory, RestToRest, Stack

# End-effector path of the JSON task: EF_d = c + R (cos φ, sin φ), starting at φ = π.
PATH_CENTRE = (1.0, 0.5)
PATH_RADIUS = 0.5


@lru_cache(maxsize=1)
def _data_text() -> str:
    return resources.files(__package__).joinpath("cart_three_arms.json").read_text(encoding="utf-8")


def cart_three_arms_data() -> dict[str, Any]:
    """The benchmark definition (a fresh dict parsed from the shipped JSON)."""
    return json.loads(_data_text())


def cart_three_arms_absolute(x: float, alpha1: float, alpha2: float, beta: float,
                             data: dict[str, Any] | None = None) -> np.ndarray:
    """Absolute coordinates q (16,) of the relative configuration (x, α1, α2, β), angles in rad."""
    data = cart_three_arms_data() if data is None else data
    l1, l2, l3 = (arm["length"] for arm in data["arms"])
    th2, th5 = alpha1, alpha1 + alpha2
    th8 = th5 + beta
    p2 = np.array([x, 0.0])
    p3 = p2 + l1 * np.array([math.cos(th2), math.sin(th2)])
    p6 = p3 + l2 * np.array([math.cos(th5), math.sin(th5)])
    p9 = p6 + l3 * np.array([math.cos(th8), math.sin(th8)])
    return np.array([x, *p2, th2, *p3, *p3, th5, *p6, *p6, th8, *p9])


def cart_three_arms_absolute_velocity(relative: Any, relative_rate: Any,
                                      data: dict[str, Any] | None = None) -> np.ndarray:
    """Absolute velocities v (16,) of the relative configuration (x, α1, α2, β) moving with the
    rates (ẋ, α̇1, α̇2, β̇): the time derivative of :func:`cart_three_arms_absolute`."""
    data = cart_three_arms_data() if data is None else data
    _, a1, a2, b = (float(v) for v in relative)
    xd, a1d, a2d, bd = (float(v) for v in relative_rate)
    l1, l2, l3 = (arm["length"] for arm in data["arms"])
    th2, th5, th8 = a1, a1 + a2, a1 + a2 + b
    w2, w5, w8 = a1d, a1d + a2d, a1d + a2d + bd
    turn = lambda th, w, length: length * w * np.array([-math.sin(th), math.cos(th)])
    p2 = np.array([xd, 0.0])
    p3 = p2 + turn(th2, w2, l1)
    p6 = p3 + turn(th5, w5, l2)
    p9 = p6 + turn(th8, w8, l3)
    return np.array([xd, *p2, w2, *p3, *p3, w5, *p6, *p6, w8, *p9])


def cart_three_arms_relative(q: Any) -> np.ndarray:
    """(x, α1, α2, β) in rad of a benchmark configuration q (16,)."""
    q = np.asarray(q, dtype=float)
    if q.shape != (16,):
        raise ValueError(f"q must have shape (16,), got {q.shape}")
    return np.array([q[0], q[3], q[8] - q[3], q[13] - q[8]])


def cart_three_arms(data: dict[str, Any] | None = None) -> Model:
    """The benchmark manipulator: r = 16, m = 12, s = 3, outputs (x, EF_x, EF_y).

    ``data`` replaces the shipped definition (same layout as ``cart_three_arms_data()``), for studies
    of other parameters.
    """
    data = cart_three_arms_data() if data is None else data
    init = data["task"]["initial_configuration"]
    q0 = cart_three_arms_absolute(init["x"], math.radians(init["alpha1_deg"]),
                                  math.radians(init["alpha2_deg"]), math.radians(init["beta_deg"]), data)
    arm1, arm2, arm3 = data["arms"]
    joint = data["passive_joint"]

    b = ModelBuilder("cart_three_arms")
    b.set_gravity(data["gravity"])
    # The rail holds the cart's y and rotation: fixed to ground, so not in q.
    b.add_node("1", x=q0[0], y=fixed(0.0), theta=fixed(0.0))
    b.add_node("2", x=q0[1], y=q0[2], theta=q0[3])
    b.add_node("3", x=q0[4], y=q0[5])
    b.add_node("5", x=q0[6], y=q0[7], theta=q0[8])
    b.add_node("6", x=q0[9], y=q0[10])
    b.add_node("8", x=q0[11], y=q0[12], theta=q0[13])
    b.add_node("9", x=q0[14], y=q0[15])

    b.add_point_mass("1", mass=data["cart"]["mass"])
    for node, arm in (("2", arm1), ("5", arm2), ("8", arm3)):
        b.add_rigid_body(node, mass=arm["mass"], com=(arm["com"], 0.0), inertia=arm["inertia_com"])
    b.add_rotational_spring("5", "8", stiffness=joint["stiffness"], damping=joint["damping"],
                            rest_angle=joint["rest_angle"])

    b.add_hinge("1", "2")
    b.add_rigid_offset("3", on="2", offset=(arm1["length"], 0.0))
    b.add_hinge("3", "5")
    b.add_rigid_offset("6", on="5", offset=(arm2["length"], 0.0))
    b.add_hinge("6", "8")
    b.add_rigid_offset("9", on="8", offset=(arm3["length"], 0.0))

    b.add_force_input("1", "x", name="F")
    b.add_torque_input("2", reaction="1", name="T1")
    b.add_torque_input("5", reaction="2", name="T2")

    b.add_coordinate_output("1", "x", name="x")
    b.add_point_output("9", name="EF")
    return b.build()


def cart_three_arms_initial_configuration(model: Model | None = None) -> np.ndarray:
    """q (16,) at t0: the static equilibrium with the cart at x = 0 and EF at the path's start point.

    With zero gravity the passive joint is at rest there (β = 0); arm 1 points up as in the JSON.
    """
    model = cart_three_arms() if model is None else model
    y0 = np.array([0.0, PATH_CENTRE[0] - PATH_RADIUS, PATH_CENTRE[1]])
    return static_equilibrium(model, y0, 0.0, model.q_ref).q


BETA = {"theta8": 1.0, "theta5": -1.0}  # β = θ8 − θ5, the passive joint


def cart_three_arms_trajectory(data: dict[str, Any] | None = None) -> Stack:
    """y_d = (x_d, EF_x, EF_y): cart held at 0, end effector over the semicircle with the degree-7 law."""
    task = (cart_three_arms_data() if data is None else data)["task"]
    law = RestToRest(task["t1"], task["t2"])
    return Stack(Constant([0.0]), PathTrajectory(CircularArc(PATH_CENTRE, PATH_RADIUS, math.pi, 0.0), law))


def cart_three_arms_problem(objective: str = "beta", data: dict[str, Any] | None = None,
                            model: Model | None = None, phase: float | None = None) -> InverseDynamicsProblem:
    """The benchmark task of the JSON: t0 = 0, tf = 2.0 (pre-actuation to t1 = 0.2, post from t2 = 1.7).

    objective: "beta" (J = ∫β², the JSON's), "beta_deviation" (∫(β − β_e)², needed with gravity).
    phase: other pre- and post-actuation lengths [s] around the same motion (t2 − t1 of the JSON).
    """
    data = cart_three_arms_data() if data is None else data
    if phase is not None:
        phase = finite_number(phase, "phase")
        if phase < 0:
            raise ValueError(f"phase must be >= 0, got {phase}")
        task = data["task"]
        motion = task["t2"] - task["t1"]
        data = {**data, "task": {**task, "t0": 0.0, "t1": phase, "t2": phase + motion, "tf": motion + 2 * phase}}
    model = cart_three_arms(data) if model is None else model
    terms = {"beta": objectives.internal(BETA), "beta_deviation": objectives.internal_deviation(BETA)}
    if objective not in terms:
        raise ValueError(f"objective must be one of {sorted(terms)}, got {objective!r}")
    task = data["task"]
    return InverseDynamicsProblem(model, cart_three_arms_trajectory(data), task["t0"], task["tf"], terms[objective],
                                  internal=BETA, internal_name="beta")
