"""M and g against independent physics: energies written here in plain numpy."""
from __future__ import annotations

import numpy as np
import pytest

import umdms
from helpers import central_jacobian, rel_error
from umdms import fixed
from umdms.examples import cart_three_arms, cart_three_arms_data


def rot(th):
    return np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])


def two_bodies(gravity=(0.0, 0.0)):
    b = umdms.ModelBuilder()
    b.add_node("A", x=0.1, y=-0.2, theta=0.3)
    b.add_node("B", x=0.7, y=0.4, theta=-1.1)
    b.add_rigid_body("A", mass=2.0, com=(0.4, -0.15), inertia=0.3)
    b.add_rigid_body("B", mass=0.5, com=(-0.2, 0.35), inertia=0.02)
    b.set_gravity(gravity)
    return b.build()


BODIES = [(0, 2.0, np.array([0.4, -0.15]), 0.3), (3, 0.5, np.array([-0.2, 0.35]), 0.02)]


def test_complementary_inertia_forces_follow_from_lagrange():
    """g(q, v) with no forces = Ṁ v − ∂T/∂q (Lagrange's equations), T = ½ vᵀ M(q) v."""
    model = two_bodies()
    rng = np.random.default_rng(4)
    for _ in range(5):
        q, v = rng.standard_normal(6), rng.standard_normal(6)
        M = lambda qq: model.evaluate(qq, what="M").M
        eps = 1e-6
        Mdot_v = (M(q + eps * v) - M(q - eps * v)) @ v / (2 * eps)
        dT_dq = central_jacobian(lambda qq: np.array([0.5 * v @ M(qq) @ v]), q)[0]
        g = model.evaluate(q, v, what="g").g
        assert rel_error(g, Mdot_v - dT_dq) < 1e-7


def test_kinetic_energy_of_rigid_bodies_from_com_velocity():
    """½ vᵀ M v = Σ ½ m |ṗ_com|² + ½ J θ̇², with ṗ_com from a finite difference of p_com."""
    model = two_bodies()
    rng = np.random.default_rng(5)
    q, v = rng.standard_normal(6), rng.standard_normal(6)
    T_model = 0.5 * v @ model.evaluate(q, what="M").M @ v
    T_ref, eps = 0.0, 1e-6
    for i, m, c, J in BODIES:
        p = lambda qq: qq[i:i + 2] + rot(qq[i + 2]) @ c
        pdot = (p(q + eps * v) - p(q - eps * v)) / (2 * eps)
        T_ref += 0.5 * m * pdot @ pdot + 0.5 * J * v[i + 2] ** 2
    assert T_model == pytest.approx(T_ref, rel=1e-9)


def test_gravity_forces_are_the_gradient_of_the_potential():
    grav = np.array([1.5, -9.81])
    model = two_bodies(gravity=tuple(grav))

    def V(q):
        return np.array([sum(-m * grav @ (q[i:i + 2] + rot(q[i + 2]) @ c) for i, m, c, _ in BODIES)])

    q = np.random.default_rng(6).standard_normal(6)
    assert rel_error(model.evaluate(q, what="g").g, central_jacobian(V, q)[0]) < 1e-8


def test_spring_forces_are_the_gradient_of_their_energy_and_dampers_dissipate():
    b = umdms.ModelBuilder()
    b.add_node("G", x=fixed(-1.0), y=fixed(0.5), theta=fixed(0.2))
    b.add_node("A", x=0.0, y=0.0, theta=0.5)
    b.add_node("B", x=1.2, y=0.3, theta=-0.4)
    b.add_translational_spring("A", "B", stiffness=30.0, damping=1.1, rest_length=0.6,
                               offset_a=(0.3, 0.2), offset_b=(-0.2, 0.4))
    b.add_rotational_spring("G", "B", stiffness=15.0, damping=0.2, rest_angle=-0.1)
    model = b.build()

    def pa(q):
        return q[0:2] + rot(q[2]) @ [0.3, 0.2]

    def pb(q):
        return q[3:5] + rot(q[5]) @ [-0.2, 0.4]

    def V(q):
        l = np.linalg.norm(pb(q) - pa(q))
        return np.array([0.5 * 30.0 * (l - 0.6) ** 2 + 0.5 * 15.0 * (q[5] - 0.2 + 0.1) ** 2])

    rng = np.random.default_rng(7)
    q, v = rng.standard_normal(6), rng.standard_normal(6)
    g0 = model.evaluate(q, what="g").g
    assert rel_error(g0, central_jacobian(V, q)[0]) < 1e-8
    # Dissipated power vᵀ(g(q, v) − g(q, 0)) = d_t l̇² + d_r (θ̇B − θ̇G)², l̇ by a finite difference.
    eps = 1e-6
    ldot = (np.linalg.norm(pb(q + eps * v) - pa(q + eps * v)) - np.linalg.norm(pb(q - eps * v) - pa(q - eps * v))) / (
        2 * eps)
    power = v @ (model.evaluate(q, v, what="g").g - g0)
    assert power == pytest.approx(1.1 * ldot**2 + 0.2 * v[5] ** 2, rel=1e-8)


def relative_kinetic_energy(rel, rel_dot, data):
    """Kinetic energy of the benchmark in relative coordinates (x, α1, α2, β), written independently."""
    x, a1, a2, be = rel
    xd, a1d, a2d, bed = rel_dot
    (L1, L2, _), (s1, s2, s3) = [a["length"] for a in data["arms"]], [a["com"] for a in data["arms"]]
    (m1, m2, m3), (J1, J2, J3) = [a["mass"] for a in data["arms"]], [a["inertia_com"] for a in data["arms"]]
    th = np.array([a1, a1 + a2, a1 + a2 + be])
    om = np.array([a1d, a1d + a2d, a1d + a2d + bed])
    de = lambda t, w: w * np.array([-np.sin(t), np.cos(t)])
    v_base = np.array([xd, 0.0])
    v1 = v_base + s1 * de(th[0], om[0])
    v_elbow = v_base + L1 * de(th[0], om[0])
    v2 = v_elbow + s2 * de(th[1], om[1])
    v_joint = v_elbow + L2 * de(th[1], om[1])
    v3 = v_joint + s3 * de(th[2], om[2])
    return 0.5 * (data["cart"]["mass"] * xd**2 + m1 * v1 @ v1 + m2 * v2 @ v2 + m3 * v3 @ v3
                  + J1 * om[0] ** 2 + J2 * om[1] ** 2 + J3 * om[2] ** 2)


def test_benchmark_kinetic_energy_equals_relative_coordinate_formula():
    data = cart_three_arms_data()
    model = cart_three_arms()
    to_abs = umdms.examples.cart_three_arms_absolute
    rng = np.random.default_rng(8)
    for _ in range(10):
        rel, rel_dot = rng.standard_normal(4), rng.standard_normal(4)
        q = to_abs(*rel)
        v = central_jacobian(lambda p: to_abs(*p), rel) @ rel_dot  # a consistent velocity: B v = 0
        ev = model.evaluate(q, what=("M", "B", "Phi"))
        assert np.max(np.abs(ev.Phi)) < 1e-12
        assert np.max(np.abs(ev.B @ v)) < 1e-8
        T_fe = 0.5 * v @ ev.M @ v
        assert T_fe == pytest.approx(relative_kinetic_energy(rel, rel_dot, data), rel=1e-8)
