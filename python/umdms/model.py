"""Model building: a planar multibody system in absolute nodal coordinates.

A *node* owns any subset of the planar coordinates ``x``, ``y``, ``theta``. Each coordinate it owns
is either free (it becomes an entry of ``q``) or fixed to ground (``umdms.fixed(value)``: it keeps
that value and is not in ``q``). ``q`` is the concatenation of the free coordinates, node by node in
insertion order, and within a node in the order x, y, theta.

Example (a pendulum hinged to ground)::

    b = umdms.ModelBuilder("pendulum")
    b.add_node("O", x=umdms.fixed(0.0), y=umdms.fixed(0.0))
    b.add_node("A", x=0.0, y=0.0, theta=-1.0)
    b.add_rigid_body("A", mass=1.0, com=(0.5, 0.0), inertia=1 / 12)
    b.add_hinge("O", "A")
    b.set_gravity((0.0, -9.81))
    b.add_torque_input("A", name="T")
    b.add_point_output("A", offset=(1.0, 0.0), name="tip")
    model = b.build()

Every ``add_*`` checks its arguments at once and raises ``ValueError``/``TypeError`` naming the
problem; ``build()`` returns an immutable :class:`Model`.
"""
from __future__ import annotations

import math
import reprlib
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from . import _core
from ._checks import as_vector, finite_number, nonnegative_number, vec2

__all__ = ["fixed", "Fixed", "ModelBuilder", "Model", "Evaluation", "rectangular_section"]

AXES = ("x", "y", "theta")


@dataclass(frozen=True)
class Fixed:
    """A coordinate fixed to ground at ``value`` (it is not part of ``q``)."""

    value: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", finite_number(self.value, "fixed value"))


def fixed(value: float = 0.0) -> Fixed:
    """Mark a nodal coordinate as fixed to ground at ``value``."""
    return Fixed(finite_number(value, "fixed value"))


def rectangular_section(*, E: float, G: float, density: float, width: float, thickness: float,
                        shear_correction: float = 5.0 / 6.0) -> dict[str, float]:
    """EA, GA, EI, rhoA, rhoI of a solid rectangular section bending about its width (for
    :meth:`ModelBuilder.add_beam`): A = width·thickness, I = width·thickness³/12, GA = κ G A."""
    vals = {}
    for key, v in (("E", E), ("G", G), ("density", density), ("width", width), ("thickness", thickness),
                   ("shear_correction", shear_correction)):
        vals[key] = finite_number(v, key)
        if vals[key] <= 0.0:
            raise ValueError(f"{key} must be > 0, got {vals[key]}")
    A = vals["width"] * vals["thickness"]
    I = vals["width"] * vals["thickness"] ** 3 / 12.0
    return {"EA": vals["E"] * A, "GA": vals["shear_correction"] * vals["G"] * A, "EI": vals["E"] * I,
            "rhoA": vals["density"] * A, "rhoI": vals["density"] * I}


def coordinate_name(node: str, axis: str) -> str:
    """``x1``, ``theta2`` for numbered nodes (the paper's names), ``cart.x`` otherwise."""
    return f"{axis}{node}" if node.isdigit() else f"{node}.{axis}"


class ModelBuilder:
    """Collects nodes, elements, constraints, inputs and outputs; :meth:`build` makes the model.

    Constraint rows, input columns and output rows follow the order of the ``add_*`` calls.
    """

    def __init__(self, name: str = "model") -> None:
        if not isinstance(name, str) or not name:
            raise TypeError("name must be a non-empty string")
        self._name = name
        self._nodes: dict[str, dict[str, float | Fixed]] = {}
        self._calls: list[tuple[str, dict[str, Any]]] = []
        self._gravity = (0.0, 0.0)
        self._constraint_names: list[str] = []
        self._input_names: list[str] = []
        self._output_names: list[str] = []
        self._fixed_coords: set[tuple[str, str]] = set()
        self._forced_coords: set[tuple[str, str]] = set()
        self._beam_count = 0

    # ------------------------------------------------------------------ nodes
    def add_node(self, name: str, *, x: float | Fixed | None = None, y: float | Fixed | None = None,
                 theta: float | Fixed | None = None) -> str:
        """Add a node owning the coordinates that are not ``None``.

        A number makes the coordinate free with that reference value (used as ``Model.q_ref``, the
        starting guess of kinematic solves); ``fixed(v)`` grounds it at ``v``. Returns ``name``.
        """
        if not isinstance(name, str) or not name:
            raise TypeError(f"node name must be a non-empty string, got {name!r}")
        if name in self._nodes:
            raise ValueError(f"node {name!r} already exists (every node name, and so every coordinate, once)")
        coords: dict[str, float | Fixed] = {}
        for axis, val in zip(AXES, (x, y, theta)):
            if val is None:
                continue
            coords[axis] = val if isinstance(val, Fixed) else finite_number(val, f"node {name!r} {axis}")
        if not coords:
            raise ValueError(f"node {name!r} owns no coordinate: give at least one of x, y, theta")
        self._nodes[name] = coords
        self._record("add_node", name=name, **{axis: coords.get(axis) for axis in AXES})  # the checked values
        return name

    def set_gravity(self, gravity: Sequence[float]) -> None:
        """Gravitational acceleration (g_x, g_y) acting on rigid bodies and point masses."""
        self._gravity = vec2(gravity, "gravity")
        self._record("set_gravity", gravity=list(self._gravity))

    # ------------------------------------------------------------------ elements
    def add_rigid_body(self, node: str, *, mass: float, com: Sequence[float] = (0.0, 0.0),
                       inertia: float) -> None:
        """Rigid body on a node with x, y, theta: ``com`` in the body frame, ``inertia`` about the com."""
        self._need(node, ("x", "y", "theta"), "rigid body")
        m = nonnegative_number(mass, "mass")
        j = nonnegative_number(inertia, "inertia")
        self._record("add_rigid_body", node=node, mass=m, com=list(vec2(com, "com")), inertia=j)

    def add_point_mass(self, node: str, *, mass: float) -> None:
        """Point mass on a node with x and y (either may be fixed)."""
        self._need(node, ("x", "y"), "point mass")
        self._record("add_point_mass", node=node, mass=nonnegative_number(mass, "mass"))

    def add_rotational_spring(self, a: str, b: str, *, stiffness: float, damping: float = 0.0,
                              rest_angle: float = 0.0) -> None:
        """Spring–damper between rotations: torque on b = −k(θb − θa − rest) − d(θ̇b − θ̇a), reaction on a."""
        self._two_nodes(a, b, ("theta",), "rotational spring")
        self._record("add_rotational_spring", a=a, b=b, stiffness=nonnegative_number(stiffness, "stiffness"),
                     damping=nonnegative_number(damping, "damping"),
                     rest_angle=finite_number(rest_angle, "rest_angle"))

    def add_translational_spring(self, a: str, b: str, *, stiffness: float, damping: float = 0.0,
                                 rest_length: float, offset_a: Sequence[float] = (0.0, 0.0),
                                 offset_b: Sequence[float] = (0.0, 0.0)) -> None:
        """Spring–damper along the line between two material points (node + body-frame offset)."""
        self._two_nodes(a, b, ("x", "y"), "translational spring")
        oa, ob = vec2(offset_a, "offset_a"), vec2(offset_b, "offset_b")
        self._point_ok(a, oa, "translational spring")
        self._point_ok(b, ob, "translational spring")
        self._record("add_translational_spring", a=a, b=b, stiffness=nonnegative_number(stiffness, "stiffness"),
                     damping=nonnegative_number(damping, "damping"),
                     rest_length=nonnegative_number(rest_length, "rest_length"),
                     offset_a=list(oa), offset_b=list(ob))

    def add_beam(self, a: str, b: str, *, EA: float, GA: float, EI: float, rhoA: float, rhoI: float,
                 damping: float = 0.0, length: float | None = None) -> None:
        """Geometrically exact planar beam element from node a to node b (both with x, y, theta).

        Stiffness EA (axial), GA (shear, with the correction factor), EI (bending); inertia rhoA (mass
        per length) and rhoI (rotary inertia per length); ``damping`` the stiffness-proportional
        coefficient [s]. The element is stress-free when straight of ``length`` (default: the distance
        of the nodes' reference positions) with both node rotations equal to its direction: a node's
        theta is the angle of the cross-section's normal (the beam axis), see docs/theory.md §1.4.
        :meth:`mesh_beam` meshes a whole link; :func:`rectangular_section` gives the five constants.
        """
        self._two_nodes(a, b, AXES, "beam")
        if length is None:
            pa, pb = self._reference(a), self._reference(b)
            length = math.hypot(pb[0] - pa[0], pb[1] - pa[1])
            if not length > 0.0:
                raise ValueError(f"beam: nodes {a!r} and {b!r} have the same reference position; give length")
        length = finite_number(length, "length")
        if length <= 0.0:
            raise ValueError(f"length must be > 0, got {length}")
        values = {}
        for key, val in (("EA", EA), ("GA", GA), ("EI", EI)):
            values[key] = finite_number(val, key)
            if values[key] <= 0.0:
                raise ValueError(f"{key} must be > 0, got {values[key]}")
        self._record("add_beam", a=a, b=b, **values, rhoA=nonnegative_number(rhoA, "rhoA"),
                     rhoI=nonnegative_number(rhoI, "rhoI"), damping=nonnegative_number(damping, "damping"),
                     length=length)
        self._beam_count += 1

    def mesh_beam(self, root: str, *, length: float, elements: int, EA: float, GA: float, EI: float,
                      rhoA: float, rhoI: float, damping: float = 0.0, prefix: str | None = None) -> list[str]:
        """Mesh a straight link of ``length`` from ``root`` along the root's reference rotation into
        ``elements`` equal beam elements; returns the node names from root to tip.

        The new nodes (``prefix`` + "1" … , default ``root + "."``) get free x, y, theta at their
        stress-free reference positions. Clamp the root to a body with :meth:`add_weld`, put a payload on
        the tip with :meth:`add_point_mass`. The beams are elements ``beam_count`` … of the model, in
        order from the root (what :func:`umdms.problem.strain_energy` refers to).
        """
        self._need(root, AXES, "beam mesh")
        n = elements
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"elements must be an integer >= 1, got {n!r}")
        length = finite_number(length, "length")
        if length <= 0.0:
            raise ValueError(f"length must be > 0, got {length}")
        prefix = f"{root}." if prefix is None else prefix
        if not isinstance(prefix, str):
            raise TypeError(f"prefix must be a str, got {type(prefix).__name__}")
        names = [f"{prefix}{i}" for i in range(1, int(n) + 1)]
        for name in names:
            if name in self._nodes:
                raise ValueError(f"beam mesh: node {name!r} already exists (choose another prefix)")
        x0, y0 = self._reference(root)
        th = self._nodes[root]["theta"]
        th = th.value if isinstance(th, Fixed) else th
        nodes = [root]
        for i, name in enumerate(names, start=1):
            s = length * i / n
            self.add_node(name, x=x0 + s * math.cos(th), y=y0 + s * math.sin(th), theta=th)
            self.add_beam(nodes[-1], name, EA=EA, GA=GA, EI=EI, rhoA=rhoA, rhoI=rhoI, damping=damping,
                          length=length / n)
            nodes.append(name)
        return nodes

    @property
    def beam_count(self) -> int:
        """The number of beam elements added so far (the index the next one gets)."""
        return self._beam_count

    # ------------------------------------------------------------------ constraints
    def add_weld(self, node: str, *, on: str, offset: Sequence[float] = (0.0, 0.0), angle: float | None = None) -> None:
        """Clamp ``node`` to the rotation node ``on``: its position at the body-frame ``offset`` of ``on``
        and its rotation at θ_on + ``angle`` (default: the difference of their reference rotations), 3 rows."""
        self._two_nodes(node, on, AXES, "weld")
        if angle is None:
            ta, tb = (self._nodes[n]["theta"] for n in (on, node))
            angle = (tb.value if isinstance(tb, Fixed) else tb) - (ta.value if isinstance(ta, Fixed) else ta)
        self._record("add_weld", node=node, on=on, offset=list(vec2(offset, "offset")),
                     angle=finite_number(angle, "angle"))
        self._constraint_names += [f"weld({node} on {on}).{c}" for c in ("x", "y", "theta")]

    def add_rigid_offset(self, node: str, *, on: str, offset: Sequence[float]) -> None:
        """Fix the translation of ``node`` to the rotation node ``on`` at a body-frame offset (2 rows)."""
        self._two_nodes(node, on, ("x", "y"), "rigid offset")
        self._need(on, ("x", "y", "theta"), "rigid offset")
        self._record("add_rigid_offset", node=node, on=on, offset=list(vec2(offset, "offset")))
        self._constraint_names += [f"rigid_offset({node} on {on}).{c}" for c in "xy"]

    def add_hinge(self, a: str, b: str) -> None:
        """The two nodes share their translation (2 rows)."""
        self._two_nodes(a, b, ("x", "y"), "hinge")
        self._record("add_hinge", a=a, b=b)
        self._constraint_names += [f"hinge({a}, {b}).{c}" for c in "xy"]

    def add_fixed_coordinate(self, node: str, axis: str, value: float | None = None) -> None:
        """Constrain one free coordinate to ``value`` (default: its reference value), 1 row."""
        self._need_free(node, axis, "fixed coordinate")
        if (node, axis) in self._fixed_coords:
            raise ValueError(f"coordinate {coordinate_name(node, axis)} is already constrained by a fixed coordinate")
        v = self._nodes[node][axis] if value is None else finite_number(value, "value")
        self._fixed_coords.add((node, axis))
        self._record("add_fixed_coordinate", node=node, axis=axis, value=float(v))
        self._constraint_names.append(f"fixed({coordinate_name(node, axis)})")

    def add_slider(self, node: str, *, origin: Sequence[float] = (0.0, 0.0),
                   direction: Sequence[float] = (1.0, 0.0)) -> None:
        """Keep the translation of ``node`` on the ground line through ``origin`` along ``direction`` (1 row)."""
        self._need(node, ("x", "y"), "slider")
        dx, dy = vec2(direction, "direction")
        length = math.hypot(dx, dy)  # no overflow for (1e200, 1e200), no underflow for (1e-200, 1e-200)
        if length == 0.0:
            raise ValueError("direction must be non-zero")
        if abs(length - 1.0) > 4 * np.finfo(float).eps:  # a unit direction stays as given (exact round trip)
            dx, dy = dx / length, dy / length
        self._record("add_slider", node=node, origin=list(vec2(origin, "origin")), direction=[dx, dy])
        self._constraint_names.append(f"slider({node})")

    # ------------------------------------------------------------------ inputs and outputs
    def add_force_input(self, node: str, axis: str, *, name: str) -> None:
        """Input force (or torque, for axis theta) on one free coordinate."""
        self._need_free(node, axis, "force input")
        if (node, axis) in self._forced_coords:
            raise ValueError(f"coordinate {coordinate_name(node, axis)} already has a force input")
        self._new_name(name, self._input_names, "input")
        self._forced_coords.add((node, axis))
        self._record("add_force_input", node=node, axis=axis, name=name)

    def add_torque_input(self, node: str, *, reaction: str | None = None, name: str) -> None:
        """Torque on the rotation of ``node`` with its reaction on ``reaction`` (None: on ground).

        A reaction node whose theta is fixed to ground (a cart on a rail) passes the reaction to ground.
        """
        self._need_free(node, "theta", "torque input")
        if reaction is not None:
            self._two_nodes(node, reaction, ("theta",), "torque input")
        self._new_name(name, self._input_names, "input")
        self._record("add_torque_input", node=node, reaction=reaction, name=name)

    def add_coordinate_output(self, node: str, axis: str, *, name: str) -> None:
        """Output y_i = one coordinate of a node."""
        self._need(node, (axis,), "coordinate output")
        self._new_name(name, self._output_names, "output")
        self._record("add_coordinate_output", node=node, axis=axis, name=name)

    def add_point_output(self, node: str, *, offset: Sequence[float] = (0.0, 0.0), name: str) -> None:
        """Two outputs, ``name_x`` and ``name_y``: a material point of the node (body-frame offset)."""
        self._need(node, ("x", "y"), "point output")
        off = vec2(offset, "offset")
        self._point_ok(node, off, "point output")
        if not isinstance(name, str) or not name:
            raise TypeError("output name must be a non-empty string")
        for n in (f"{name}_x", f"{name}_y"):
            if n in self._output_names:
                raise ValueError(f"output name {n!r} is used twice")
        self._output_names += [f"{name}_x", f"{name}_y"]
        self._record("add_point_output", node=node, offset=list(off), name=name)

    def add_linear_output(self, coefficients: Mapping[str, float], *, name: str) -> None:
        """Output y = Σ c_i q_i over free coordinates named as in ``Model.coordinate_names`` ("x1",
        "cart.x"), e.g. a relative joint angle {"theta8": 1, "theta5": -1}."""
        if not isinstance(coefficients, Mapping) or not coefficients:
            raise TypeError("coefficients must be a non-empty mapping coordinate name -> weight")
        names = {coordinate_name(n, a): (n, a) for n, cs in self._nodes.items() for a, v in cs.items()
                 if not isinstance(v, Fixed)}
        terms = []
        for coord, w in coefficients.items():
            if coord not in names:
                raise ValueError(f"linear output: unknown free coordinate {coord!r}")
            terms.append([*names[coord], finite_number(w, f"coefficient of {coord}")])
        self._new_name(name, self._output_names, "output")
        self._record("add_linear_output", terms=terms, name=name)

    # ------------------------------------------------------------------ build
    def build(self) -> "Model":
        """The immutable model (validated again in C++)."""
        index: dict[tuple[str, str], int] = {}
        q_ref: list[float] = []
        for node, coords in self._nodes.items():
            for axis in AXES:
                val = coords.get(axis)
                if val is not None and not isinstance(val, Fixed):
                    index[(node, axis)] = len(q_ref)
                    q_ref.append(float(val))
        if not q_ref:
            raise ValueError("the model has no free coordinate")

        coords = _Coords(self._nodes, index)
        desc = _core.ModelDescription(len(q_ref))
        desc.gravity = np.asarray(self._gravity)
        for call, kw in self._calls:
            make = _CALLS[call].item
            if make is not None:
                desc.add(make(coords, kw))
        core = _core.Model(desc)
        names = [coordinate_name(n, a) for (n, a) in index]
        return Model(self._name, core, np.array(q_ref), names, list(self._constraint_names),
                     list(self._input_names), list(self._output_names), index, self.spec())

    def spec(self) -> dict[str, Any]:
        """JSON-able record of the calls made so far; :meth:`Model.from_spec` replays it."""
        def enc(v: Any) -> Any:  # numpy scalars (np.float32(0.5) as a coordinate) as Python numbers
            if isinstance(v, Fixed):
                return {"fixed": enc(v.value)}
            if isinstance(v, np.generic):
                return v.item()
            if isinstance(v, (list, tuple)):
                return [enc(e) for e in v]
            return v
        return {"name": self._name,
                "calls": [[k, {key: enc(v) for key, v in kw.items()}] for k, kw in self._calls]}

    # ------------------------------------------------------------------ checks
    def _record(self, kind: str, **kw: Any) -> None:
        self._calls.append((kind, kw))

    def _node(self, node: str, what: str) -> dict[str, float | Fixed]:
        if not isinstance(node, str):
            raise TypeError(f"{what}: node must be a node name (str), got {node!r}")
        if node not in self._nodes:
            raise ValueError(f"{what}: unknown node {node!r} (add it with add_node first)")
        return self._nodes[node]

    def _need(self, node: str, axes: Iterable[str], what: str) -> None:
        coords = self._node(node, what)
        for axis in axes:
            if axis not in AXES:
                raise ValueError(f"{what}: axis must be one of {AXES}, got {axis!r}")
            if axis not in coords:
                raise ValueError(f"{what}: node {node!r} has no coordinate {axis!r} "
                                 f"(it owns {', '.join(coords)})")

    def _reference(self, node: str) -> tuple[float, float]:
        """The reference position of a node with x and y (fixed or free)."""
        c = self._nodes[node]
        return tuple(v.value if isinstance(v, Fixed) else float(v) for v in (c["x"], c["y"]))  # type: ignore[return-value]

    def _need_free(self, node: str, axis: str, what: str) -> None:
        self._need(node, (axis,), what)
        if isinstance(self._nodes[node][axis], Fixed):
            raise ValueError(f"{what}: coordinate {coordinate_name(node, axis)} is fixed to ground, not free")

    def _two_nodes(self, a: str, b: str, axes: Iterable[str], what: str) -> None:
        axes = tuple(axes)
        self._need(a, axes, what)
        self._need(b, axes, what)
        if a == b:
            raise ValueError(f"{what}: node {a!r} is used twice (the same coordinates on both sides)")

    def _point_ok(self, node: str, offset: tuple[float, float], what: str) -> None:
        if "theta" not in self._nodes[node] and offset != (0.0, 0.0):
            raise ValueError(f"{what}: node {node!r} has no rotation, so the offset must be (0, 0)")

    @staticmethod
    def _new_name(name: str, names: list[str], what: str) -> None:
        if not isinstance(name, str) or not name:
            raise TypeError(f"{what} name must be a non-empty string, got {name!r}")
        if name in names:
            raise ValueError(f"{what} name {name!r} is used twice")
        names.append(name)


@dataclass(frozen=True)
class Evaluation:
    """Result of :meth:`Model.evaluate` (copies; ``None`` where not requested).

    Shapes: M, Kt, Ct (r, r); g (r,); Phi (m,); B, dBv_dq, dHv_dq (m, r); y (n_y,); D, dDv_dq (n_y, r); A (r, s).
    """

    M: np.ndarray | None = None
    g: np.ndarray | None = None
    Kt: np.ndarray | None = None
    Ct: np.ndarray | None = None
    Phi: np.ndarray | None = None
    B: np.ndarray | None = None
    dBv_dq: np.ndarray | None = None
    dHv_dq: np.ndarray | None = None
    y: np.ndarray | None = None
    D: np.ndarray | None = None
    dDv_dq: np.ndarray | None = None
    A: np.ndarray | None = None


_REQUEST = {"M": _core.MASS, "g": _core.FORCES, "Kt": _core.TANGENT, "Ct": _core.TANGENT,
            "Phi": _core.CONSTRAINTS, "B": _core.CONSTRAINTS, "dBv_dq": _core.CONSTRAINT_RATE, "dHv_dq": _core.CONSTRAINT_RATE,
            "y": _core.OUTPUTS, "D": _core.OUTPUTS, "dDv_dq": _core.OUTPUTS, "A": 0}


class Model:
    """Immutable planar multibody model (build it with :class:`ModelBuilder`).

    Attributes: ``name``; ``nq`` (r), ``n_constraints`` (m), ``n_inputs`` (s), ``n_outputs``;
    ``coordinate_names`` (r), ``constraint_names`` (m), ``input_names`` (s), ``output_names``;
    ``q_ref`` (r,) the reference configuration of the builder; ``A`` (r, s) the input matrix;
    ``core`` the C++ model (``umdms._core.Model``).
    """

    def __init__(self, name: str, core: _core.Model, q_ref: np.ndarray, coordinate_names: list[str],
                 constraint_names: list[str], input_names: list[str], output_names: list[str],
                 index: Mapping[tuple[str, str], int], spec: dict[str, Any]) -> None:
        self.name = name
        self.core = core
        self._q_ref = q_ref
        self._q_ref.setflags(write=False)
        self.coordinate_names = tuple(coordinate_names)
        self.constraint_names = tuple(constraint_names)
        self.input_names = tuple(input_names)
        self.output_names = tuple(output_names)
        self._index = dict(index)
        self._spec = spec
        self._A = core.input_matrix
        self._A.setflags(write=False)

    # sizes
    nq = property(lambda self: self.core.nq, doc="r, the number of free coordinates")
    n_constraints = property(lambda self: self.core.n_constraints, doc="m, the number of constraint rows")
    n_inputs = property(lambda self: self.core.n_inputs, doc="s, the number of inputs")
    n_outputs = property(lambda self: self.core.n_outputs, doc="the number of outputs")
    q_ref = property(lambda self: self._q_ref, doc="reference configuration (r,), read-only")
    A = property(lambda self: self._A, doc="input matrix A (r, s), read-only")

    def index(self, node: str, axis: str) -> int:
        """Position in q of the free coordinate ``axis`` of ``node``."""
        try:
            return self._index[(node, axis)]
        except KeyError:
            raise ValueError(f"node {node!r} has no free coordinate {axis!r}") from None

    def degrees_of_freedom(self, q: Any = None) -> int:
        """r − rank B(q) (at ``q_ref`` by default)."""
        B = self.evaluate(self.q_ref if q is None else q, what=("B",)).B
        return self.nq - (int(np.linalg.matrix_rank(B)) if B.size else 0)

    def new_data(self) -> _core.ModelData:
        """A fresh workspace for :func:`umdms._core.evaluate` (one per thread)."""
        return _core.ModelData(self.core)

    def evaluate(self, q: Any, v: Any = None, a: Any = None, lam: Any = None, t: float = 0.0,
                 what: Sequence[str] = ("M", "g", "Kt", "Ct", "Phi", "B", "dBv_dq", "dHv_dq", "y", "D", "dDv_dq", "A")
                 ) -> Evaluation:
        """Evaluate the requested quantities at (q, v = q̇, a = q̈, λ, t); omitted v, a, λ are zero.

        ``Kt`` = ∂(M a + g + Bᵀλ)/∂q, ``Ct`` = ∂g/∂v, ``dBv_dq`` = ∂(B v)/∂q,
        ``dHv_dq`` = ∂[(∂(B v)/∂q) v]/∂q, ``dDv_dq`` = ∂(D v)/∂q. Returns copies.
        """
        r, m = self.nq, self.n_constraints
        q = as_vector(q, r, "q")
        v = np.zeros(r) if v is None else as_vector(v, r, "v")
        a = np.zeros(r) if a is None else as_vector(a, r, "a")
        lam = np.zeros(m) if lam is None else as_vector(lam, m, "lam")
        if isinstance(what, str):
            what = (what,)
        request = 0
        for w in what:
            if w not in _REQUEST:
                raise ValueError(f"what: unknown quantity {w!r}; choose from {sorted(_REQUEST)}")
            request |= _REQUEST[w]
        data = self.new_data()
        _core.evaluate(self.core, data, q, v, a, lam, finite_number(t, "t"), request)
        out = {w: (self._A.copy() if w == "A" else getattr(data, w)) for w in what}
        return Evaluation(**out)

    def spec(self) -> dict[str, Any]:
        """JSON-able description; ``Model.from_spec(model.spec())`` rebuilds an equal model."""
        return self._spec

    @staticmethod
    def from_spec(spec: Mapping[str, Any]) -> "Model":
        """Rebuild a model from :meth:`spec` output."""
        if not isinstance(spec, Mapping) or "calls" not in spec:
            raise TypeError("spec must be a mapping with 'name' and 'calls' (from Model.spec())")
        b = ModelBuilder(spec.get("name", "model"))
        for call in spec["calls"]:
            if not (isinstance(call, (list, tuple)) and len(call) == 2 and isinstance(call[0], str)
                    and isinstance(call[1], Mapping)):
                raise ValueError(f"spec: each call must be [name, {{arguments}}], got {_short(call)}")
            kind, kw = call
            if kind not in _CALLS:
                raise ValueError(f"spec: unknown call {_short(kind)}")
            for key, value in kw.items():
                if not _nests_at_most(value, _SPEC_DEPTH):
                    raise ValueError(f"spec: call {kind!r}, argument {_short(key)}: nested deeper than "
                                     f"{_SPEC_DEPTH} levels, got {_short(value)}")
            entry = _CALLS[kind]
            try:
                kw = {k: (Fixed(v["fixed"]) if isinstance(v, Mapping) and "fixed" in v else v) for k, v in kw.items()}
                if entry.replay is not None:
                    args, kwargs = entry.replay(kw)
                else:
                    kwargs = dict(kw)
                    args = tuple(kwargs.pop(p) for p in entry.positional)
                getattr(b, kind)(*args, **kwargs)
            except (KeyError, TypeError, AttributeError) as exc:  # a call with missing or unknown arguments
                raise ValueError(f"spec: call {kind!r} with {_short(kw)}: {_short(str(exc))}") from None
        return b.build()

    # The C++ model cannot be pickled: pickle (and copy) go through the spec; the model is immutable,
    # so a deep copy (of a Solution, say) may share it.
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return Model.from_spec, (self._spec,)

    def __deepcopy__(self, memo: dict[int, Any]) -> "Model":
        return self

    def __repr__(self) -> str:
        return (f"<umdms.Model {self.name!r}: r={self.nq}, m={self.n_constraints}, s={self.n_inputs}, "
                f"outputs={self.n_outputs}>")


# ---------------------------------------------------------------------- the table of calls
class _Coords:
    """Node coordinates of a model being built, as the C++ items take them."""

    def __init__(self, nodes: Mapping[str, Mapping[str, float | Fixed]], index: Mapping[tuple[str, str], int]):
        self._nodes = nodes
        self._index = index

    def coord(self, node: str, axis: str) -> _core.Coord:
        val = self._nodes[node].get(axis)
        if isinstance(val, Fixed):
            return _core.Coord.fixed(val.value)
        if val is None:  # a node without rotation: its material points have zero offset
            return _core.Coord.fixed(0.0)
        return _core.Coord.free(self._index[(node, axis)])

    def point(self, node: str, offset: Sequence[float]) -> _core.Point:
        return _core.Point(self.coord(node, "x"), self.coord(node, "y"), self.coord(node, "theta"),
                           np.asarray(offset))

    def index(self, node: str, axis: str) -> int:
        """Position in q of a free coordinate."""
        return self._index[(node, axis)]

    def ground_or_index(self, node: str | None, axis: str) -> int:
        """Position in q, or -1 (ground) for no node or a coordinate fixed to ground."""
        return -1 if node is None else self._index.get((node, axis), -1)


@dataclass(frozen=True)
class _Call:
    """One builder call: how :meth:`Model.from_spec` replays it and which C++ item it adds.

    ``positional``: the method's arguments given by position, in order (the others by keyword);
    ``kind``: the record name of the item it adds (one of ``umdms._core.kinds``), None for none;
    ``item``: that ``umdms._core`` item from the recorded arguments;
    ``replay``: (args, kwargs) of the method from the recorded arguments, where they differ.
    """

    positional: tuple[str, ...]
    kind: str | None = None
    item: Callable[[_Coords, dict[str, Any]], Any] | None = None
    replay: Callable[[dict[str, Any]], tuple[tuple[Any, ...], dict[str, Any]]] | None = None


def _linear_output_replay(kw: dict[str, Any]) -> tuple[tuple[Any, ...], dict[str, Any]]:
    return ({coordinate_name(n, a): w for n, a, w in kw["terms"]},), {"name": kw["name"]}


# Every ModelBuilder call that a spec records, keyed by method name; build() and from_spec() read it.
_CALLS: dict[str, _Call] = {
    "add_node": _Call(("name",)),
    "set_gravity": _Call(("gravity",)),
    "add_rigid_body": _Call(("node",), "rigid_body", lambda c, kw: _core.RigidBody(
        x=c.coord(kw["node"], "x"), y=c.coord(kw["node"], "y"), theta=c.coord(kw["node"], "theta"),
        mass=kw["mass"], com=np.asarray(kw["com"]), inertia=kw["inertia"])),
    "add_point_mass": _Call(("node",), "point_mass", lambda c, kw: _core.PointMass(
        x=c.coord(kw["node"], "x"), y=c.coord(kw["node"], "y"), mass=kw["mass"])),
    "add_rotational_spring": _Call(("a", "b"), "rotational_spring", lambda c, kw: _core.RotationalSpring(
        a=c.coord(kw["a"], "theta"), b=c.coord(kw["b"], "theta"), stiffness=kw["stiffness"],
        damping=kw["damping"], rest_angle=kw["rest_angle"])),
    "add_translational_spring": _Call(("a", "b"), "translational_spring", lambda c, kw: _core.TranslationalSpring(
        a=c.point(kw["a"], kw["offset_a"]), b=c.point(kw["b"], kw["offset_b"]), stiffness=kw["stiffness"],
        damping=kw["damping"], rest_length=kw["rest_length"])),
    "add_beam": _Call(("a", "b"), "beam", lambda c, kw: _core.Beam(
        *(c.coord(kw[n], axis) for n in ("a", "b") for axis in AXES), length=kw["length"], EA=kw["EA"],
        GA=kw["GA"], EI=kw["EI"], rhoA=kw["rhoA"], rhoI=kw["rhoI"], damping=kw["damping"])),
    "add_weld": _Call(("node",), "weld", lambda c, kw: _core.Weld(
        *(c.coord(kw[n], axis) for n in ("on", "node") for axis in AXES), offset=np.asarray(kw["offset"]),
        angle=kw["angle"])),
    "add_rigid_offset": _Call(("node",), "rigid_offset", lambda c, kw: _core.RigidOffset(
        tx=c.coord(kw["node"], "x"), ty=c.coord(kw["node"], "y"), rx=c.coord(kw["on"], "x"),
        ry=c.coord(kw["on"], "y"), rtheta=c.coord(kw["on"], "theta"), offset=np.asarray(kw["offset"]))),
    "add_hinge": _Call(("a", "b"), "hinge", lambda c, kw: _core.Hinge(
        ax=c.coord(kw["a"], "x"), ay=c.coord(kw["a"], "y"), bx=c.coord(kw["b"], "x"), by=c.coord(kw["b"], "y"))),
    "add_fixed_coordinate": _Call(("node", "axis"), "fixed_coordinate", lambda c, kw: _core.FixedCoordinate(
        c=c.coord(kw["node"], kw["axis"]), value=kw["value"])),
    # The slider's normal is its direction turned by +90°.
    "add_slider": _Call(("node",), "slider", lambda c, kw: _core.Slider(
        x=c.coord(kw["node"], "x"), y=c.coord(kw["node"], "y"), origin=np.asarray(kw["origin"]),
        normal=np.array([-kw["direction"][1], kw["direction"][0]], dtype=float))),
    "add_force_input": _Call(("node", "axis"), "force_input", lambda c, kw: _core.ForceInput(
        index=c.index(kw["node"], kw["axis"]))),
    "add_torque_input": _Call(("node",), "torque_input", lambda c, kw: _core.TorqueInput(
        driven=c.index(kw["node"], "theta"), reaction=c.ground_or_index(kw["reaction"], "theta"))),
    "add_coordinate_output": _Call(("node", "axis"), "coordinate_output", lambda c, kw: _core.CoordinateOutput(
        c=c.coord(kw["node"], kw["axis"]))),
    "add_point_output": _Call(("node",), "point_output", lambda c, kw: _core.PointOutput(
        p=c.point(kw["node"], kw["offset"]))),
    "add_linear_output": _Call((), "linear_output", lambda c, kw: _core.LinearOutput(
        index=[c.index(n, a) for n, a, _ in kw["terms"]], weight=[w for _, _, w in kw["terms"]]),
        replay=_linear_output_replay),
}

# The deepest value a recorded call holds: linear output terms, a list of [node, axis, weight].
_SPEC_DEPTH = 2
_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxstring, _REPR.maxother = 3, 60, 60


def _short(value: Any) -> str:
    """A repr of bounded length and depth, for messages about values from outside."""
    return _REPR.repr(value)


def _nests_at_most(value: Any, depth: int) -> bool:
    """Whether lists, tuples and mappings nest at most ``depth`` levels in ``value`` (no recursion)."""
    stack = [(value, 0)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, Mapping):
            children = list(v.values())
        elif isinstance(v, (list, tuple)):
            children = list(v)
        else:
            continue
        if d == depth:
            return False
        stack.extend((c, d + 1) for c in children)
    return True
