"""The planar beam element (cpp/src/evaluate.cpp, `contribute(const Beam&...)`) against known results.

Each tolerance comes from the discretization error of the element that the test states: linear
interpolation with one-point (midpoint) integration. For the linear cantilever that error is known in
closed form (the element's rotations are exact at the nodes, its deflection is their trapezoidal
integral), elsewhere it is O(h²) and is checked by its rate under mesh doubling. docs/validation.md §7
has the numbers.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize

import umdms
from helpers import central_jacobian, rel_error
from umdms import _core, fixed

CLAMP = dict(x=fixed(0.0), y=fixed(0.0), theta=fixed(0.0))


def cantilever(n: int, *, L: float = 1.0, EA: float, GA: float, EI: float, rhoA: float = 1.0,
               rhoI: float = 1e-6, tip_mass: float = 0.0, damping: float = 0.0):
    """A straight beam along x clamped at the origin, n equal elements; returns (model, tip node)."""
    b = umdms.ModelBuilder("cantilever")
    b.add_node("root", **CLAMP)
    nodes = b.mesh_beam("root", length=L, elements=n, EA=EA, GA=GA, EI=EI, rhoA=rhoA, rhoI=rhoI,
                        damping=damping, prefix="n")
    if tip_mass > 0.0:
        b.add_point_mass(nodes[-1], mass=tip_mass)
    return b.build(), nodes[-1]


def tip_indices(model, tip):
    return model.index(tip, "x"), model.index(tip, "y"), model.index(tip, "theta")


def static_solve(model, q0, loads, *, tol=1e-10, max_iter=30):
    """Newton on g(q) − f = 0 with Kt through the load steps `loads` (each f (r,), applied in order).

    Converged when the Newton step is below tol times the displacement from q_ref: the residual itself
    stalls at the rounding of the axial forces (EA·1e-16), far above a small bending load of a slender
    beam, while that rounding moves q only by (EA·1e-16)/EA.
    """
    q = np.array(q0, dtype=float)
    for f in loads:
        for _ in range(max_iter):
            ev = model.evaluate(q, what=("g", "Kt"))
            dq = np.linalg.solve(ev.Kt, ev.g - f)
            q -= dq
            if np.linalg.norm(dq) <= tol * np.linalg.norm(q - model.q_ref):
                break
        else:
            raise AssertionError(f"Newton did not converge: |dq| = {np.linalg.norm(dq):.3e}")
    return q


def frequencies(model, k: int):
    """The k lowest ω of K φ = ω² M φ at the reference (K = Kt, M consistent, both symmetric).

    Solved as the k largest μ = 1/ω² of M φ = μ K φ: a slender beam's shear-rotation modes (GA/ρI per
    element) lie ~1e19 above ω₁², which leaves the smallest ω² of the direct pencil without digits, while
    the largest eigenvalues of the inverse pencil keep their relative precision.
    """
    ev = model.evaluate(model.q_ref, what=("M", "Kt"))
    mu = scipy.linalg.eigh(ev.M, ev.Kt, eigvals_only=True)
    return 1.0 / np.sqrt(mu[::-1][:k])


def free_chain(n: int = 3, *, damping: float = 0.0):
    """A free straight chain along a skew direction (no node grounded), no gravity; returns the model."""
    b = umdms.ModelBuilder("chain")
    b.add_node("root", x=0.2, y=-0.1, theta=0.4)
    b.mesh_beam("root", length=1.2, elements=n, EA=50.0, GA=30.0, EI=2.0, rhoA=0.7, rhoI=0.01,
                damping=damping, prefix="n")
    return b.build()


def rigidly_moved(q_ref: np.ndarray, alpha: float, c) -> np.ndarray:
    """q_ref (x, y, theta per node) rotated by alpha about the origin and translated by c."""
    P = q_ref.reshape(-1, 3)
    R = np.array([[np.cos(alpha), -np.sin(alpha)], [np.sin(alpha), np.cos(alpha)]])
    return np.column_stack([P[:, :2] @ R.T + c, P[:, 2] + alpha]).ravel()


# ---------------------------------------------------------------- 1. strain energy
def test_strain_energy_is_nonnegative_its_gradient_is_g_and_matches_central_differences():
    model = free_chain()
    beams = [0, 1, 2]
    rng = np.random.default_rng(19)
    Q = model.q_ref + 0.3 * rng.standard_normal((6, model.nq))
    U, dU = _core.beam_strain_energy(model.core, beams, Q)
    assert U.shape == (6,) and dU.shape == (6, model.nq)
    assert np.all(U > 0.0)  # strained everywhere: > 0, not only ≥ 0
    for k in range(Q.shape[0]):
        fd = central_jacobian(lambda q: _core.beam_strain_energy(model.core, beams, q[None, :])[0], Q[k])[0]
        assert rel_error(dU[k], fd) < 1e-8
        # without gravity and at zero velocity the beams' forces in g are exactly +∂U/∂q
        assert rel_error(model.evaluate(Q[k], what="g").g, dU[k]) < 1e-13
    # U is additive over the elements
    parts = sum(_core.beam_strain_energy(model.core, [k], Q)[0] for k in beams)
    np.testing.assert_allclose(parts, U, rtol=1e-13)


@pytest.mark.parametrize("alpha", [0.7, 2.5, -3.0, 2 * np.pi + 0.4])
def test_rigid_motion_of_a_straight_mesh_is_stress_free(alpha):
    """Objectivity: a finite rotation plus translation of the stress-free mesh leaves U = 0 and g = 0
    (to rounding: ε = t·d − 1 cancels to 1e-16, so |g| ≲ EA·1e-15)."""
    model = free_chain()
    q = rigidly_moved(model.q_ref, alpha, np.array([3.0, -1.5]))
    U, dU = _core.beam_strain_energy(model.core, [0, 1, 2], q[None, :])
    assert U[0] <= 1e-28
    g = model.evaluate(q, what="g").g
    assert np.abs(g).max() <= 50.0 * 1e-14 and np.abs(dU).max() <= 50.0 * 1e-14
    # a rigid motion with a strained configuration keeps U (the strains are invariant)
    rng = np.random.default_rng(3)
    q1 = model.q_ref + 0.2 * rng.standard_normal(model.nq)
    U1 = _core.beam_strain_energy(model.core, [0, 1, 2], q1[None, :])[0]
    U2 = _core.beam_strain_energy(model.core, [0, 1, 2], rigidly_moved(q1, alpha, np.array([-0.4, 2.0]))[None, :])[0]
    assert U2[0] == pytest.approx(U1[0], rel=1e-12)


# ---------------------------------------------------------------- 2. small tip load
SLENDER = umdms.rectangular_section(E=1.0, G=0.4, density=1.0, width=1.0, thickness=1e-3)  # L/t = 1000
STOCKY = umdms.rectangular_section(E=1.0, G=0.4, density=1.0, width=1.0, thickness=0.5)   # L/t = 2


@pytest.mark.parametrize("section", [SLENDER, STOCKY], ids=["slender", "stocky"])
def test_small_tip_load_gives_timoshenko_deflection_with_the_element_error_in_closed_form(section):
    """Tip load P on a cantilever of n elements: w_n = PL³/(3EI)·(1 − 1/(4n²)) + PL/(κGA).

    Why exactly this: with one-point integration each element carries the exact shear force P and
    the exact midpoint moment P(L − s_mid), so its curvature is exact at the midpoint, the nodal
    rotations (midpoint-rule integrals of a linear moment) are exact, and the deflection is their
    trapezoidal integral plus h·P/(κGA): the trapezoidal error of the quadratic θ(s) is −PLh²/(12EI).
    The bending part is the same fraction of PL³/(3EI) for the slender and the stocky beam: no shear
    locking. The load (PL²/EI = 1e-4) keeps the geometric nonlinearity at (PL²/EI)² = 1e-8 relative.
    """
    L, EI, GA = 1.0, section["EI"], section["GA"]
    P = 1e-4 * EI / L**2
    w_timoshenko = P * L**3 / (3 * EI) + P * L / GA
    errors = []
    for n in (1, 2, 4, 8):
        model, tip = cantilever(n, L=L, **section)
        f = np.zeros(model.nq)
        f[model.index(tip, "y")] = P
        w = static_solve(model, model.q_ref, [f])[model.index(tip, "y")]
        w_n = P * L**3 / (3 * EI) * (1 - 1 / (4 * n * n)) + P * L / GA
        assert abs(w - w_n) <= 1e-8 * w_timoshenko
        errors.append((w_timoshenko - w) / w_timoshenko)
    errors = np.array(errors)
    bending_fraction = P * L**3 / (3 * EI) / w_timoshenko
    # the error is O(1/n²): (1/4)(bending fraction)/n², a factor 4 per doubling
    np.testing.assert_allclose(errors * np.array([1, 4, 16, 64]), 0.25 * bending_fraction, rtol=1e-6)
    if section is STOCKY:
        assert P * L / GA / w_timoshenko > 0.15  # shear is a sixth of the deflection here


# ---------------------------------------------------------------- 3. elastica
def elastica(load: float) -> tuple[float, float]:
    """Tip deflection v/L and shortening u/L of the inextensible, shear-rigid cantilever under a dead
    vertical tip load, PL²/EI = load: θ'' = −load·cos θ, θ(0) = 0, θ'(1) = 0, by shooting."""
    def rhs(s, z):
        return [z[1], -load * np.cos(z[0]), np.cos(z[0]), np.sin(z[0])]

    def end(k):
        return scipy.integrate.solve_ivp(rhs, (0.0, 1.0), [0.0, k, 0.0, 0.0], rtol=1e-12, atol=1e-14).y[:, -1]

    k = scipy.optimize.brentq(lambda k: end(k)[1], 0.0, 2.0 * load + 1.0, xtol=1e-14)
    z = end(k)
    return float(z[3]), float(1.0 - z[2])


@pytest.mark.parametrize("load, v_bd, u_bd", [(1.0, 0.3017, 0.0564), (3.0, 0.6033, 0.2544)])
def test_large_deflection_converges_to_the_elastica_of_bisshopp_and_drucker(load, v_bd, u_bd):
    """Errors (ours − elastica) fall by 4 per mesh doubling (O(h²)), and Richardson's extrapolation
    from n = 8, 16 is within the O(h⁴) remainder of the exact elastica (whose 4 digits are
    Bisshopp and Drucker's table). EA = GA = 1e7 EI/L² makes the stretch and shear 1e-7 of it."""
    v_ref, u_ref = elastica(load)
    assert abs(v_ref - v_bd) <= 5e-5 and abs(u_ref - u_bd) <= 5e-5
    ns = (4, 8, 16)
    ev, eu = [], []
    for n in ns:
        model, tip = cantilever(n, EA=1e7, GA=1e7, EI=1.0)
        f = np.zeros(model.nq)
        f[model.index(tip, "y")] = 1.0
        q = static_solve(model, model.q_ref, [s * load * f for s in np.linspace(0.0, 1.0, 6)[1:]])
        ev.append(q[model.index(tip, "y")] - v_ref)
        eu.append(1.0 - q[model.index(tip, "x")] - u_ref)
    for e in (np.array(ev), np.array(eu)):
        ratios = e[:-1] / e[1:]
        assert np.all((ratios > 3.7) & (ratios < 4.3)), ratios
        richardson = (4 * e[2] - e[1]) / 3
        assert abs(richardson) <= 0.05 * abs(e[2])
    assert abs(ev[2]) < 3e-4 and abs(eu[2]) < 4e-4  # n = 16: within 0.1 % of L


# ---------------------------------------------------------------- 4. end moment
@pytest.mark.parametrize("n", [2, 3, 8, 16])
def test_end_moment_rolls_the_beam_into_a_closed_circle(n):
    """M = 2πEI/L. The discrete solution has N = Q = 0 (no tip force), so ε = γ = 0 and every element
    carries κ = M/EI exactly: the element is exact for the curvature, the chords of length h turn by
    2π/n each and close the polygon exactly (n ≥ 2), whatever EA and GA. The nodes lie on a circle of
    radius h/(2 sin(π/n)) instead of L/(2π): O(1/n²) off the exact arc."""
    L, EI = 1.0, 1.0
    model, tip = cantilever(n, L=L, EA=1e3, GA=1e3, EI=EI)
    ix, iy, it = tip_indices(model, tip)
    f = np.zeros(model.nq)
    f[it] = 2 * np.pi * EI / L
    q = static_solve(model, model.q_ref, [s * f for s in np.linspace(0.0, 1.0, 9)[1:]])
    assert np.hypot(q[ix], q[iy]) <= 1e-12 * L
    assert q[it] == pytest.approx(2 * np.pi, abs=1e-12)
    U = _core.beam_strain_energy(model.core, list(range(n)), q[None, :])[0][0]
    assert U == pytest.approx(0.5 * (2 * np.pi) ** 2 * EI / L, rel=1e-12)
    P = np.vstack([[0.0, 0.0], q.reshape(-1, 3)[:, :2]])
    R = L / (2 * np.pi)
    s = np.linspace(0.0, L, n + 1)
    err = np.hypot(P[:, 0] - R * np.sin(s / R), P[:, 1] - R * (1 - np.cos(s / R))).max()
    centre = P[:-1].mean(axis=0)
    np.testing.assert_allclose(np.hypot(*(P - centre).T), L / n / (2 * np.sin(np.pi / n)), rtol=1e-10)
    # the node farthest off the exact arc is the one opposite the root: the polygon's diameter
    # h/sin(π/n) exceeds 2R by (π²/6)·2R/n² to leading order
    assert err <= 1.1 * (np.pi**2 / 6) * (2 * R) / n**2 * (1 + 2 / n**2)
    if n >= 8:
        assert err >= 0.5 * (np.pi**2 / 6) * (2 * R) / n**2  # and really O(1/n²), not better


# ---------------------------------------------------------------- 5. natural frequencies
def test_clamped_free_frequencies_converge_to_euler_bernoulli():
    """ω_k = (β_k L)² √(EI/(ρA L⁴)), βL = 1.8751, 4.6941, 7.8548, for L/t = 1000 (Timoshenko's shear
    and rotary-inertia corrections ~ (βL)²(r/L)²(1 + E/κG) ≤ 2e-5). The consistent mass makes the
    errors positive; they fall by 4 per doubling, and Richardson's value from n = 16, 32 is exact
    to the O(h⁴) remainder."""
    beta_L = np.array([1.8751040687, 4.6940911330, 7.8547574382])
    w_eb = beta_L**2 * np.sqrt(SLENDER["EI"] / SLENDER["rhoA"])
    errors = np.array([frequencies(cantilever(n, **SLENDER)[0], 3) / w_eb - 1.0 for n in (8, 16, 32)])
    assert np.all(errors > 0.0)
    ratios = errors[:-1] / errors[1:]
    assert np.all((ratios > 3.7) & (ratios < 4.3)), ratios
    richardson = (4 * errors[2] - errors[1]) / 3
    assert np.all(np.abs(richardson) <= 0.05 * errors[2] + 2e-5), richardson
    assert errors[2, 0] < 2e-4 and errors[2, 2] < 1e-2  # n = 32


# ---------------------------------------------------------------- 6. flexible pendulum
def pendulum(n: int = 4):
    """Hinged at the origin (x, y grounded, θ free), horizontal and straight at rest, under gravity.
    Pendulum ~4 rad/s, first bending mode 15 rad/s, axial and shear-rotation modes 500–4700 rad/s."""
    b = umdms.ModelBuilder("pendulum")
    b.add_node("root", x=fixed(0.0), y=fixed(0.0), theta=0.0)
    nodes = b.mesh_beam("root", length=1.0, elements=n, EA=1e5, GA=1e5, EI=1.0, rhoA=1.0, rhoI=1e-2, prefix="n")
    b.set_gravity((0.0, -9.81))
    return b.build(), nodes


def total_energy(model, n_beams: int, res) -> tuple[np.ndarray, np.ndarray]:
    """(E, T) along a simulation: E = ½vᵀMv + U + V with V = −f_gᵀ(q − q_ref), f_g the constant
    gravity load, read off g at the stress-free q_ref (where U = 0 and ∂U/∂q = 0)."""
    M = model.evaluate(model.q_ref, what="M").M  # constant for beams
    f_g = -model.evaluate(model.q_ref, what="g").g
    U = _core.beam_strain_energy(model.core, list(range(n_beams)), res.q)[0]
    T = 0.5 * np.einsum("ki,ij,kj->k", res.v, M, res.v)
    return T + U - (res.q - model.q_ref) @ f_g, T


def test_flexible_pendulum_conserves_energy_with_rho_inf_one():
    """ρ∞ = 1 (trapezoidal rule) is energy-conserving for linear systems; here the energy error is
    that of a second-order scheme on a nonlinear one: bounded, O(h²), no drift over two swings."""
    model, _ = pendulum()
    dev = []
    for h in (0.01, 0.005):
        res = umdms.simulate(model, model.q_ref, np.zeros(model.nq), 0.0, 4.0, h, rho_inf=1.0)
        E, T = total_energy(model, 4, res)
        dev.append(np.abs(E - E[0]).max() / T.max())
        assert abs(E[-1] - E[0]) <= dev[-1]
    assert 3.5 < dev[0] / dev[1] < 4.5, dev
    assert dev[1] < 5e-4


def test_flexible_pendulum_with_rho_inf_below_one_damps_only_the_high_frequencies():
    """ρ∞ = 0.8 (the benchmark's), h = 5 ms: an axial zig-zag stretch, stored as strain energy in the
    axial and shear-rotation modes (ωh ≈ 2.5–24), is gone within 0.5 s, while the pendulum and bending motion (ωh ≤ 0.08) swings
    as with ρ∞ = 1: its energy error stays that of the conservative scheme."""
    model, nodes = pendulum()
    h, t_end = 0.005, 4.0
    q_stretched = model.q_ref.copy()
    for i, name in enumerate(nodes[1:]):
        q_stretched[model.index(name, "x")] += 1e-3 * (-1) ** i
    runs = {}
    for key, rho, q0 in (("conservative", 1.0, model.q_ref), ("plain", 0.8, model.q_ref),
                         ("stretched", 0.8, q_stretched)):
        res = umdms.simulate(model, q0, np.zeros(model.nq), 0.0, t_end, h, rho_inf=rho)
        E, T = total_energy(model, 4, res)
        runs[key] = (E, T, res.q[:, model.index("root", "theta")])
    E1, T1, th1 = runs["conservative"]
    E0, T0, th0 = runs["plain"]
    Es, _, ths = runs["stretched"]
    E_hf = Es[0] - E0[0]
    assert E_hf > 0.3 * T0.max()  # a perturbation of the size of the swing
    late = slice(int(0.5 / h), None)
    assert np.abs(Es[late] - E0[late]).max() <= 0.01 * E_hf
    assert np.abs(E0).max() <= 1.5 * np.abs(E1).max()
    half = slice(len(th0) // 2, None)
    for th in (th0, ths):
        assert th[half].min() == pytest.approx(th1[half].min(), abs=2e-3)


# ---------------------------------------------------------------- 7. the benchmark's strip
def euler_bernoulli_cantilever(EI: float, rhoA: float, L: float, tip_mass: float, k: int) -> np.ndarray:
    """The k lowest ω of the continuous clamped-free Euler–Bernoulli beam with a tip point mass:
    1 + cos x cosh x + (m/(ρA L)) x (cos x sinh x − sin x cosh x) = 0, x = βL."""
    r = tip_mass / (rhoA * L)

    def f(x):
        return 1 + np.cos(x) * np.cosh(x) + r * x * (np.cos(x) * np.sinh(x) - np.sin(x) * np.cosh(x))

    xs = np.linspace(0.1, 3.5 * k + 2.0, 400 * k)
    v = f(xs)
    roots = [scipy.optimize.brentq(f, xs[i], xs[i + 1], xtol=1e-14) for i in np.flatnonzero(v[:-1] * v[1:] < 0)]
    return np.array(roots[:k]) ** 2 * np.sqrt(EI / (rhoA * L**4))


STRIP = umdms.rectangular_section(E=70e9, G=26e9, density=2700.0, width=0.05, thickness=0.004)  # ../shared/benchmark


@pytest.mark.parametrize("payload, stated, digits", [(0.5, (28.19, 374.0), (0.005, 0.5)), (0.0, (82.7,), (0.05,))],
                         ids=["payload", "bare"])
def test_benchmark_strip_frequencies(payload, stated, digits):
    """The strip of flexible_cart_arms (L = 0.5 m, clamped at a fixed base): the continuous EB values
    are the file's (28.19 and 374 with the 0.5 kg payload, 82.7 without); ours at n = 2…16 converge
    to them at O(h²) (ratio ≈ 4 per doubling from n = 4), and Richardson's value from n = 8, 16 lies
    within Timoshenko's correction (βL)²(r/L)²(1 + E/κG) plus the O(h⁴) remainder."""
    L, k = 0.5, len(stated)
    w_eb = euler_bernoulli_cantilever(STRIP["EI"], STRIP["rhoA"], L, payload, k)
    assert np.all(np.abs(w_eb - stated) <= digits), w_eb  # to the rounding of the stated digits
    ns = (2, 4, 8, 16)
    w = np.array([frequencies(cantilever(n, L=L, **STRIP, tip_mass=payload)[0], k) for n in ns])
    err = w / w_eb - 1.0
    assert np.all(err > 0.0) and np.all(np.diff(err, axis=0) < 0.0)
    ratios = err[1:-1] / err[2:]  # 4→8 and 8→16
    assert np.all((ratios > 3.5) & (ratios < 4.6)), ratios
    rich = (4 * w[3] - w[2]) / 3, (4 * w[2] - w[1]) / 3
    beta_L2 = w_eb / np.sqrt(STRIP["EI"] / (STRIP["rhoA"] * L**4))
    r2 = STRIP["EI"] / STRIP["EA"]  # (radius of gyration)²
    timoshenko = beta_L2 * r2 / L**2 * (1 + STRIP["EA"] / STRIP["GA"])
    assert np.all(np.abs(rich[0] / w_eb - 1.0) <= timoshenko + np.abs(rich[0] - rich[1]) / w_eb)
    if payload > 0.0:
        assert abs(w[2, 0] / 28.19 - 1.0) < 2.5e-3  # n = 8, the benchmark's default mesh
