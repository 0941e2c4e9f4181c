"""One small model per element and constraint kind, built with the public builder."""
from __future__ import annotations

import umdms
from umdms import fixed


def rigid_body() -> umdms.Model:
    b = umdms.ModelBuilder("rigid_body")
    b.add_node("A", x=0.1, y=-0.2, theta=0.3)
    b.add_rigid_body("A", mass=2.0, com=(0.4, -0.15), inertia=0.3)
    b.set_gravity((1.5, -9.81))
    return b.build()


def point_mass() -> umdms.Model:
    b = umdms.ModelBuilder("point_mass")
    b.add_node("P", x=0.2, y=fixed(0.5))  # y grounded: only x is in q
    b.add_node("Q", x=0.0, y=1.0)
    b.add_point_mass("P", mass=1.3)
    b.add_point_mass("Q", mass=0.7)
    b.set_gravity((0.3, -9.81))
    return b.build()


def rotational_spring() -> umdms.Model:
    b = umdms.ModelBuilder("rotational_spring")
    b.add_node("G", x=fixed(0.0), y=fixed(0.0), theta=fixed(0.2))
    b.add_node("A", x=0.0, y=0.0, theta=0.5)
    b.add_node("B", x=1.0, y=0.0, theta=-0.4)
    b.add_rigid_body("A", mass=1.0, com=(0.5, 0.0), inertia=0.1)
    b.add_rigid_body("B", mass=0.5, com=(0.2, 0.1), inertia=0.05)
    b.add_rotational_spring("A", "B", stiffness=40.0, damping=0.7, rest_angle=0.3)
    b.add_rotational_spring("G", "A", stiffness=15.0, damping=0.2, rest_angle=-0.1)
    return b.build()


def translational_spring() -> umdms.Model:
    b = umdms.ModelBuilder("translational_spring")
    b.add_node("G", x=fixed(-1.0), y=fixed(0.5))
    b.add_node("A", x=0.0, y=0.0, theta=0.5)
    b.add_node("B", x=1.2, y=0.3, theta=-0.4)
    b.add_node("P", x=0.4, y=1.1)
    b.add_rigid_body("A", mass=1.0, com=(0.5, 0.0), inertia=0.1)
    b.add_rigid_body("B", mass=0.5, com=(0.2, 0.1), inertia=0.05)
    b.add_point_mass("P", mass=0.3)
    b.add_translational_spring("A", "B", stiffness=30.0, damping=1.1, rest_length=0.6,
                               offset_a=(0.3, 0.2), offset_b=(-0.2, 0.4))
    b.add_translational_spring("G", "A", stiffness=12.0, damping=0.4, rest_length=0.5, offset_b=(0.1, -0.3))
    b.add_translational_spring("P", "B", stiffness=7.0, damping=0.3, rest_length=0.2)
    return b.build()


def rigid_offset() -> umdms.Model:
    b = umdms.ModelBuilder("rigid_offset")
    b.add_node("A", x=0.0, y=0.0, theta=0.7)
    b.add_node("T", x=0.3, y=0.5)
    b.add_node("U", x=fixed(0.2), y=0.1)
    b.add_rigid_body("A", mass=1.0, com=(0.2, 0.1), inertia=0.1)
    b.add_rigid_offset("T", on="A", offset=(0.6, -0.2))
    b.add_rigid_offset("U", on="A", offset=(-0.3, 0.4))
    return b.build()


def hinge() -> umdms.Model:
    b = umdms.ModelBuilder("hinge")
    b.add_node("G", x=fixed(0.0), y=fixed(0.0))
    b.add_node("A", x=0.1, y=0.0, theta=0.2)
    b.add_node("C", x=0.5, y=fixed(0.0))
    b.add_rigid_body("A", mass=1.0, com=(0.5, 0.0), inertia=0.1)
    b.add_hinge("G", "A")
    b.add_hinge("C", "A")
    return b.build()


def fixed_and_slider() -> umdms.Model:
    b = umdms.ModelBuilder("fixed_and_slider")
    b.add_node("A", x=0.1, y=0.2, theta=0.3)
    b.add_node("S", x=0.5, y=0.4)
    b.add_rigid_body("A", mass=1.0, com=(0.5, 0.0), inertia=0.1)
    b.add_fixed_coordinate("A", "theta", 0.25)
    b.add_slider("S", origin=(0.1, 0.3), direction=(2.0, 1.0))
    b.add_slider("A", origin=(0.0, 0.0), direction=(0.0, 1.0))
    return b.build()


def outputs_and_inputs() -> umdms.Model:
    b = umdms.ModelBuilder("outputs_and_inputs")
    b.add_node("C", x=0.0, y=fixed(0.0), theta=fixed(0.0))
    b.add_node("A", x=0.0, y=0.0, theta=0.4)
    b.add_rigid_body("A", mass=1.0, com=(0.5, 0.0), inertia=0.1)
    b.add_point_mass("C", mass=2.0)
    b.add_hinge("C", "A")
    b.add_force_input("C", "x", name="F")
    b.add_torque_input("A", reaction="C", name="T")
    b.add_torque_input("A", name="T_ground")
    b.add_coordinate_output("C", "x", name="x")
    b.add_point_output("A", offset=(0.8, 0.3), name="tip")
    b.add_coordinate_output("A", "theta", name="angle")
    return b.build()


def beam() -> umdms.Model:
    """A pre-bent, pre-stretched beam chain (non-zero stress everywhere) on a body it is welded to,
    with one node's x grounded, damping and gravity: every term of the beam and the weld matters."""
    b = umdms.ModelBuilder("beam")
    b.add_node("A", x=0.1, y=-0.2, theta=0.3)
    b.add_rigid_body("A", mass=2.0, com=(0.2, 0.0), inertia=0.1)
    b.add_node("R", x=0.5, y=-0.1, theta=0.6)
    b.add_weld("R", on="A", offset=(0.4, 0.05), angle=0.25)
    b.add_node("S", x=0.9, y=0.2, theta=0.9)
    b.add_node("T", x=fixed(1.3), y=0.35, theta=0.5)
    section = dict(EA=50.0, GA=30.0, EI=2.0, rhoA=0.7, rhoI=0.01)
    b.add_beam("R", "S", **section, damping=0.03, length=0.45)
    b.add_beam("S", "T", **section, length=0.5)
    b.add_point_mass("T", mass=0.2)
    b.set_gravity((0.4, -9.81))
    return b.build()


ALL = {f.__name__: f for f in (rigid_body, point_mass, rotational_spring, translational_spring, rigid_offset,
                               hinge, fixed_and_slider, outputs_and_inputs, beam)}
