"""A planar five-bar parallel manipulator with a passive spring–damper joint: a closed kinematic loop.

Two proximal links turn about ground pivots at (0, 0) and (d, 0), each driven by a torque whose
reaction goes to ground; two distal links join them at the end-effector hinge. The right distal link is
split in its middle by a passive rotational spring–damper (angle β). The loop has three degrees of
freedom and two inputs: with the end-effector point as the two outputs the system is underactuated by
one, and the passive joint is its internal motion. The plane is horizontal (zero gravity), as for the
table-top five-bar robots this models: the passive joint is then at rest at β = 0 and J = ∫β² dt is the
objective.

Default parameters (:class:`FiveBarParameters`): base d = 0.2 m, proximal links 0.3 m and 0.5 kg,
distal links 0.35 m and 0.3 kg (the right one in two halves of 0.15 kg), all uniform bars, a payload of
0.3 kg at the end effector; passive joint k = 1 N·m/rad, d = 0.005 N·m·s/rad, rest angle 0: with the end effector held
its mode is at 36 rad/s with 9 % damping, poles −3.27 ± 35.99j (:func:`umdms.zero_dynamics_poles`),
so the task is minimum phase.

Nodes (numbers, as in the paper): 1 and 5 the proximal links (x, y fixed at the pivots, θ free),
2 and 6 their tips, 3 the left distal link, 4 the end effector, 7 and 9 the two halves of the right
distal link, 8 the passive joint, 10 the tip of the outer half; the hinge (10, 4) closes the loop.
q = (θ1, x2, y2, x3, y3, θ3, x4, y4, θ5, x6, y6, x7, y7, θ7, x8, y8, x9, y9, θ9, x10, y10): r = 21,
m = 18 constraint rows, s = 2 inputs (T1, T2), outputs (EF_x, EF_y).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Sequence

import numpy as np

from .. import problem as objectives
from .._checks import finite_number, vec2
from ..model import Model, ModelBuilder, fixed
from ..problem import InverseDynamicsProblem
from ..statics import static_equilibrium
from ..trajectory import Line, PathTrajectory, RestToRest

__all__ = ["FiveBarParameters", "FIVE_BAR_BETA", "five_bar", "five_bar_configuration", "five_bar_relative",
           "five_bar_initial_configuration", "five_bar_trajectory", "five_bar_problem"]

FIVE_BAR_BETA = {"theta9": 1.0, "theta7": -1.0}  # β = θ9 − θ7, the passive joint


@dataclass(frozen=True)
class FiveBarParameters:
    """Geometry [m], masses [kg] and the passive joint [N·m/rad, N·m·s/rad] of the five-bar.

    Links are uniform bars (centre of mass at mid-length, inertia m l²/12 about it).
    """

    base: float = 0.2
    proximal_length: float = 0.3
    proximal_mass: float = 0.5
    distal_length: float = 0.35
    distal_mass: float = 0.3
    payload: float = 0.3
    stiffness: float = 1.0
    damping: float = 0.005
    gravity: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("base", "proximal_length", "proximal_mass", "distal_length", "distal_mass"):
            if finite_number(getattr(self, name), name) <= 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("payload", "stiffness", "damping"):
            if finite_number(getattr(self, name), name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        object.__setattr__(self, "gravity", vec2(self.gravity, "gravity"))


# The task: the end effector along a straight line, rest to rest, elbows out (left elbow left of the
# left pivot's vertical, right elbow right of the right one), far from both kinds of singularity.
START, END = (-0.05, 0.38), (0.22, 0.30)
T0, T1, T2, TF = 0.0, 0.1, 0.8, 1.0


def _bar(b: ModelBuilder, node: str, mass: float, length: float) -> None:
    b.add_rigid_body(node, mass=mass, com=(length / 2, 0.0), inertia=mass * length**2 / 12)


def _elbow(base: np.ndarray, point: np.ndarray, l1: float, l2: float, side: float) -> tuple[float, float]:
    """(proximal angle, distal angle) of a two-link chain from ``base`` to ``point``; side = +1 puts the
    elbow to the left of the line base → point, −1 to its right."""
    d = point - base
    c = float(np.hypot(*d))
    if not abs(l1 - l2) <= c <= l1 + l2:
        raise ValueError(f"point {point.tolist()} is out of reach of the chain at {base.tolist()} "
                         f"(distance {c:.4g} m, reach [{abs(l1 - l2):.4g}, {l1 + l2:.4g}] m)")
    gamma = math.acos(max(-1.0, min(1.0, (l1**2 + c**2 - l2**2) / (2 * l1 * c))))
    th1 = math.atan2(d[1], d[0]) + side * gamma
    elbow = base + l1 * np.array([math.cos(th1), math.sin(th1)])
    e = point - elbow
    return th1, math.atan2(e[1], e[0])


def five_bar_configuration(point: Sequence[float], beta: float = 0.0,
                           parameters: FiveBarParameters | None = None) -> np.ndarray:
    """q (21,) with the end effector at ``point`` and the passive joint at β = ``beta`` [rad], elbows out.

    The right chain is solved with its distal link bent by β (the chord of the two halves).
    """
    p = FiveBarParameters() if parameters is None else parameters
    P = np.asarray(vec2(point, "point"))
    beta = finite_number(beta, "beta")
    l1, l2, h = p.proximal_length, p.distal_length, p.distal_length / 2
    th1, th3 = _elbow(np.zeros(2), P, l1, l2, +1.0)  # left elbow: left of the line base → P
    # The bent distal link is a chord of length 2h cos(β/2), turned by β/2 from the inner half.
    chord = 2 * h * math.cos(beta / 2)
    th5, th_chord = _elbow(np.array([p.base, 0.0]), P, l1, chord, -1.0)
    th7, th9 = th_chord - beta / 2, th_chord + beta / 2
    e = lambda th: np.array([math.cos(th), math.sin(th)])
    p2 = l1 * e(th1)
    p6 = np.array([p.base, 0.0]) + l1 * e(th5)
    p8 = p6 + h * e(th7)
    p10 = p8 + h * e(th9)
    return np.array([th1, *p2, *p2, th3, *P, th5, *p6, *p6, th7, *p8, *p8, th9, *p10])


def five_bar_relative(q: Any) -> np.ndarray:
    """(θ1, θ5, β) in rad of a five-bar configuration q (21,): the two actuated angles and the passive joint."""
    q = np.asarray(q, dtype=float)
    if q.shape != (21,):
        raise ValueError(f"q must have shape (21,), got {q.shape}")
    return np.array([q[0], q[8], q[18] - q[13]])


def five_bar(parameters: FiveBarParameters | None = None, **overrides: Any) -> Model:
    """The five-bar model (r = 21, m = 18, s = 2, outputs EF_x, EF_y) at the start of the task.

    ``parameters`` (default :class:`FiveBarParameters`), or single fields as keywords:
    ``five_bar(stiffness=20.0)``.
    """
    p = FiveBarParameters() if parameters is None else parameters
    if not isinstance(p, FiveBarParameters):
        raise TypeError(f"parameters must be a FiveBarParameters, got {type(p).__name__}")
    p = replace(p, **overrides) if overrides else p
    q = five_bar_configuration(START, 0.0, p)
    l1, l2, h = p.proximal_length, p.distal_length, p.distal_length / 2

    b = ModelBuilder("five_bar")
    b.set_gravity(p.gravity)
    # Left chain: pivot 1 at the origin, elbow 2, distal link 3, end effector 4.
    b.add_node("1", x=fixed(0.0), y=fixed(0.0), theta=q[0])
    b.add_node("2", x=q[1], y=q[2])
    b.add_node("3", x=q[3], y=q[4], theta=q[5])
    b.add_node("4", x=q[6], y=q[7])
    # Right chain: pivot 5 at (d, 0), elbow 6, inner half 7, passive joint 8, outer half 9, tip 10.
    b.add_node("5", x=fixed(p.base), y=fixed(0.0), theta=q[8])
    b.add_node("6", x=q[9], y=q[10])
    b.add_node("7", x=q[11], y=q[12], theta=q[13])
    b.add_node("8", x=q[14], y=q[15])
    b.add_node("9", x=q[16], y=q[17], theta=q[18])
    b.add_node("10", x=q[19], y=q[20])

    _bar(b, "1", p.proximal_mass, l1)
    _bar(b, "3", p.distal_mass, l2)
    _bar(b, "5", p.proximal_mass, l1)
    _bar(b, "7", p.distal_mass / 2, h)
    _bar(b, "9", p.distal_mass / 2, h)
    if p.payload > 0:
        b.add_point_mass("4", mass=p.payload)
    b.add_rotational_spring("7", "9", stiffness=p.stiffness, damping=p.damping)

    b.add_rigid_offset("2", on="1", offset=(l1, 0.0))
    b.add_hinge("2", "3")
    b.add_rigid_offset("4", on="3", offset=(l2, 0.0))
    b.add_rigid_offset("6", on="5", offset=(l1, 0.0))
    b.add_hinge("6", "7")
    b.add_rigid_offset("8", on="7", offset=(h, 0.0))
    b.add_hinge("8", "9")
    b.add_rigid_offset("10", on="9", offset=(h, 0.0))
    b.add_hinge("10", "4")  # closes the loop

    b.add_torque_input("1", name="T1")
    b.add_torque_input("5", name="T2")
    b.add_point_output("4", name="EF")
    return b.build()


def five_bar_initial_configuration(model: Model | None = None) -> np.ndarray:
    """q (21,) at t0: the static equilibrium with the end effector at the start of the line (β = 0 there
    with zero gravity)."""
    model = five_bar() if model is None else model
    return static_equilibrium(model, START, T0, model.q_ref).q


def five_bar_trajectory(start: Sequence[float] = START, end: Sequence[float] = END, t1: float = T1,
                        t2: float = T2) -> PathTrajectory:
    """y_d = (EF_x, EF_y): the end effector along the line start → end, rest to rest from t1 to t2 with
    the degree-7 law. The default line stays in the elbows-out working mode, away from the
    singularities (stretched chains, aligned distal links)."""
    return PathTrajectory(Line(vec2(start, "start"), vec2(end, "end")), RestToRest(t1, t2))


def five_bar_problem(model: Model | None = None, trajectory: PathTrajectory | None = None,
                     objective: str = "beta", t0: float = T0, tf: float = TF) -> InverseDynamicsProblem:
    """The task on [t0, tf] = [0, 1] s: the line of :func:`five_bar_trajectory` with J = ∫β² dt
    (``objective="beta"``) or ∫(β − β_e)² dt (``"beta_deviation"``, for gravity or a preload)."""
    model = five_bar() if model is None else model
    trajectory = five_bar_trajectory() if trajectory is None else trajectory
    terms = {"beta": objectives.internal(FIVE_BAR_BETA), "beta_deviation": objectives.internal_deviation(FIVE_BAR_BETA)}
    if objective not in terms:
        raise ValueError(f"objective must be one of {sorted(terms)}, got {objective!r}")
    return InverseDynamicsProblem(model, trajectory, t0, tf, terms[objective], internal=FIVE_BAR_BETA,
                                  internal_name="beta")
