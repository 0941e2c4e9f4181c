"""Studies of the flexible benchmark (flexible_cart_arms): zero dynamics and bending frequencies, the DMS
solve, convergence in the element count, stable inversion against DMS, the stiffness an explicit RK4
faces, an independent replay with another integrator (BDF2) and the energy balance, and the cost of one
generalized-α step with sensitivities against nq. Results in docs/flexible.md.

    python bench/flexible_studies.py [--quick] [--out docs]

``--quick`` runs a smoke version (fewer element counts, shorter runs) in about a minute. The figures
(docs/flexible_*.png) are written in both modes.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "2")

import numpy as np
import scipy.linalg as sla

import umdms
from umdms import _core
from umdms.cli import FLEXIBLE_SOLVE
from umdms.examples.flexible_cart_arms import (flexible_cart_arms, flexible_cart_arms_data,
                                               flexible_cart_arms_initial_configuration,
                                               flexible_cart_arms_problem, link_beams, link_nodes, _section)
from umdms.model import ModelBuilder, fixed

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from independent_bdf2 import bdf2_replay  # noqa: E402  (verification code, shared with the tests)

MAX_ITER = 300  # the L-BFGS comparison runs need more than the default 100 iterations
REQUEST = _core.MASS | _core.FORCES | _core.CONSTRAINTS | _core.CONSTRAINT_RATE


def header(title: str) -> None:
    print(f"\n## {title}", flush=True)


# ---------------------------------------------------------------------------------------------- helpers
def deformation(model, q: np.ndarray) -> dict[str, np.ndarray]:
    """Tip rotation θ_tip − θ_root and tip deflection w (normal to the root's tangent, i.e. relative to
    the rigid continuation of arm 2) for configurations q (k, r)."""
    nodes = link_nodes(model)
    ix = [[model.index(n, a) for a in ("x", "y", "theta")] for n in (nodes[0], nodes[-1])]
    length = flexible_cart_arms_data()["elastic_link"]["length"]
    th0 = q[:, ix[0][2]]
    d = q[:, ix[1][:2]] - q[:, ix[0][:2]]
    w = -np.sin(th0) * d[:, 0] + np.cos(th0) * d[:, 1]
    axial = np.cos(th0) * d[:, 0] + np.sin(th0) * d[:, 1] - length
    return {"rotation": q[:, ix[1][2]] - th0, "deflection": w, "axial": axial}


def strain_energy(model, Q: np.ndarray) -> np.ndarray:
    U = _core.beam_strain_energy(model.core, link_beams(model), np.atleast_2d(Q))
    return np.asarray(U[0] if isinstance(U, tuple) else U).ravel()


def peaks(sol) -> dict[str, float]:
    d = deformation(sol.model, sol.q)
    out = {name: float(np.abs(sol.u[:, j]).max()) for j, name in enumerate(sol.model.input_names)}
    out["rotation"] = float(np.abs(d["rotation"]).max())
    out["deflection"] = float(np.abs(d["deflection"]).max())
    out["U"] = float(strain_energy(sol.model, sol.q).max())
    return out


def rel(a: float, b: float) -> float:
    return abs(a - b) / max(abs(b), 1e-300)


def reduced_matrices(model, q: np.ndarray):
    """Null-space basis N of B(q) and the reduced mass and stiffness NᵀMN, NᵀK_tN at rest (λ = 0)."""
    ev = model.evaluate(q, what=("M", "Kt", "B"))
    N = sla.null_space(ev.B)
    return N, N.T @ ev.M @ N, N.T @ ev.Kt @ N


class Index1:
    """The index-1 form of the model: [M Bᵀ; B 0][q̈; λ] = [A u − g; −(∂(B q̇)/∂q) q̇ − 2a B q̇ − a² Φ]
    (a = 0: plain index 1; a > 0: Baumgarte stabilization of the position and velocity constraints)."""

    def __init__(self, model, baumgarte: float = 0.0):
        self.model, self.a = model, baumgarte
        self.data = model.new_data()
        self.r, self.m = model.nq, model.n_constraints
        self.A = np.asarray(model.A)
        self.zr, self.zm = np.zeros(self.r), np.zeros(self.m)
        self.K = np.zeros((self.r + self.m,) * 2)

    def accel(self, t: float, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
        d, r = self.data, self.r
        _core.evaluate(self.model.core, d, q, v, self.zr, self.zm, t, REQUEST)
        B = d.B
        self.K[:r, :r] = d.M
        self.K[:r, r:] = B.T
        self.K[r:, :r] = B
        rhs = np.concatenate([self.A @ u - d.g, -d.dBv_dq @ v - 2 * self.a * (B @ v) - self.a ** 2 * d.Phi])
        return np.linalg.solve(self.K, rhs)[:r]


# ---------------------------------------------------------------------------------------------- §1
def clamped_strip_frequencies(elements: int) -> np.ndarray:
    """Bending frequencies [rad/s] of the strip alone, clamped at a fixed base, with the tip payload
    (generalized eigenproblem K_t x = ω² M x at the straight, unstressed configuration)."""
    data = flexible_cart_arms_data()
    link = data["elastic_link"]
    b = ModelBuilder("clamped_strip")
    b.add_node("root", x=fixed(0.0), y=fixed(0.0), theta=fixed(0.0))
    nodes = b.mesh_beam("root", length=link["length"], elements=elements, **_section(link))
    b.add_point_mass(nodes[-1], mass=link["payload"]["mass"])
    m = b.build()
    ev = m.evaluate(m.q_ref, what=("M", "Kt"))
    return np.sqrt(np.abs(sla.eigh(ev.Kt, ev.M, eigvals_only=True)))


def study_zero_dynamics(n: int) -> dict:
    header(f"§1 zero dynamics and bending frequencies (n = {n})")
    model = flexible_cart_arms(n)
    q0 = flexible_cart_arms_initial_configuration(model)
    poles = umdms.statics.zero_dynamics_poles(model, q0)
    order = np.argsort(np.abs(poles))
    print(f"zero-dynamics poles at the initial configuration ({len(poles)}), by modulus [1/s]:")
    for p in poles[order][:8]:
        print(f"  {p.real:+.6g} {p.imag:+.6g}j")
    print(f"  ... largest |p| = {np.abs(poles).max():.4g}")
    unstable = poles[poles.real > 1e-9 * np.abs(poles).max()]
    print(f"poles with Re > 0: {len(unstable)}; smallest of them: "
          + (f"{unstable[np.argmin(np.abs(unstable))]:.6g}" if len(unstable) else "none"))
    imag = poles[np.abs(poles.real) <= 1e-9 * np.abs(poles).max()]
    print(f"purely imaginary poles (|Re| <= 1e-9 max|p|): {len(imag)}: "
          + ", ".join(f"{p.imag:+.6g}j" for p in imag[np.argsort(np.abs(imag))]))
    freqs = {k: clamped_strip_frequencies(k)[:2] for k in (n, 16)}
    for k, f in freqs.items():
        print(f"clamped strip with payload, n = {k}: omega_1 = {f[0]:.4f} rad/s, omega_2 = {f[1]:.2f} rad/s")
    N, Mz, Kz = reduced_matrices(model, q0)
    w = np.sqrt(np.abs(sla.eigh(Kz, Mz, eigvals_only=True)))
    print(f"linearized full model at q0 (constrained, inputs off): {len(w)} frequencies; lowest "
          + ", ".join(f"{x:.4g}" for x in w[:6]) + f" rad/s; largest {w.max():.4g} rad/s "
          f"(rigid modes, omega < 1: {int((w < 1.0).sum())})")
    return {"poles": poles, "freqs": freqs, "omega_max": float(w.max()), "model_omegas": w}


# ---------------------------------------------------------------------------------------------- §2
def dms(n: int, damping: float = 0.0, N: int = 80, M: int = 5, hessian: str = "auto", tol: float = 1e-6):
    """DMS with the CLI's Newton settings; hessian="auto" is the Gauss–Newton SQP on this objective."""
    problem = flexible_cart_arms_problem(n, damping=damping)
    t = time.perf_counter()
    sol = umdms.solve_dms(problem, N=N, M=M, rho_inf=0.8, threads=2, progress=False, max_iter=MAX_ITER,
                          hessian=hessian, ipopt_options={"tol": tol}, **FLEXIBLE_SOLVE)
    return problem, sol, time.perf_counter() - t


def study_dms(n: int):
    header(f"§2 DMS solve (n = {n}, N = 80, M = 5, rho_inf = 0.8, 2 threads, tol 1e-6, Gauss-Newton SQP, "
           f"Newton tol {FLEXIBLE_SOLVE['newton_tol']:g}, max_iter {MAX_ITER})")
    problem, sol, wall = dms(n)
    err = sol.output_error()
    p = peaks(sol)
    print(f"success {sol.success} (status {sol.status}: {sol.message}); iterations {sol.iterations}; "
          f"J = {sol.objective:.9g} J s; time {wall:.2f} s (solver-reported total {sol.timings.get('total', float('nan')):.2f} s)")
    print(f"output error: nodes {err['nodes_max']:.3g} m, dense {err['dense_max']:.3g} m")
    print(f"peak |inputs|: F {p['F']:.4g} N, T1 {p['T1']:.4g} N m, T2 {p['T2']:.4g} N m")
    print(f"peak |tip rotation| {p['rotation']:.4g} rad, peak |tip deflection| {p['deflection']:.4g} m, "
          f"peak strain energy {p['U']:.4g} J")
    d = deformation(sol.model, sol.q)
    print(f"at tf: tip rotation {d['rotation'][-1]:.3g} rad, deflection {d['deflection'][-1]:.3g} m; "
          f"peak axial stretch {np.abs(d['axial']).max():.3g} m")
    print("the same with the L-BFGS SQP (hessian='limited-memory'):")
    for tol in (1e-6, 1e-4):
        _, lb, wall_lb = dms(n, hessian="limited-memory", tol=tol)
        print(f"  tol {tol:g}: success {lb.success} ({lb.message[:90]}), {lb.iterations} it, {wall_lb:.2f} s, "
              f"J = {lb.objective:.9g}, peak F {peaks(lb)['F']:.6g} N", flush=True)
    return problem, sol


# ---------------------------------------------------------------------------------------------- §3
def study_convergence(counts):
    header(f"§3 convergence in the element count n = {list(counts)} (DMS, N = 80, M = 5)")
    rows = []
    for n in counts:
        _, sol, wall = dms(n)
        p = peaks(sol)
        rows.append((n, sol, p, wall))
        print(f"n = {n:2d} (r = {sol.model.nq}): success {sol.success}, {sol.iterations} it, {wall:.1f} s, "
              f"J = {sol.objective:.9g}; F {p['F']:.5g}, T1 {p['T1']:.5g}, T2 {p['T2']:.5g}; rotation {p['rotation']:.5g} rad, "
              f"deflection {p['deflection']:.5g} m, U {p['U']:.5g} J", flush=True)
    keys = ["F", "T1", "T2", "rotation", "deflection", "U"]
    print("relative change from n to 2n: " + ", ".join(keys))
    for (n1, _, p1, _), (n2, _, p2, _) in zip(rows, rows[1:]):
        print(f"  {n1:2d} -> {n2:2d}: " + ", ".join(f"{rel(p2[k], p1[k]):.2e}" for k in keys))
    return rows


# ---------------------------------------------------------------------------------------------- §4
def compare_si_dms(si, sol, model) -> None:
    """Peaks and histories of a stable inversion against a DMS solution on the same grid."""
    ps, pd = peaks(si), peaks(sol)
    for k in ("F", "T1", "T2", "rotation", "deflection", "U"):
        print(f"  peak {k:10s}: SI {ps[k]:.7g}, DMS {pd[k]:.7g}, difference {100 * rel(pd[k], ps[k]):.2e} %")
    if si.q.shape != sol.q.shape:
        return
    du = np.abs(si.u - sol.u).max(axis=0) / np.abs(si.u).max(axis=0)
    ds, dd = deformation(model, si.q), deformation(model, sol.q)
    print("  max |u_SI - u_DMS| / max|u_SI| over the grid: " + ", ".join(f"{x:.2e}" for x in du)
          + f"; max |rotation difference| {np.abs(ds['rotation'] - dd['rotation']).max():.3g} rad, "
          f"max |deflection difference| {np.abs(ds['deflection'] - dd['deflection']).max():.3g} m")
    print(f"  tip rotation at t0: SI {ds['rotation'][0]:.3g} rad, DMS {dd['rotation'][0]:.3g} rad")


def study_stable_inversion(n: int, damping: float):
    header(f"§4 stable inversion vs DMS (n = {n}; N = 80, M = 5, h = 5 ms, rho_inf = 0.8)")
    for d in (0.0, damping):
        model = flexible_cart_arms(n, damping=d)
        poles = umdms.statics.zero_dynamics_poles(model, flexible_cart_arms_initial_configuration(model))
        print(f"damping {d:g} s: zero dynamics {int((poles.real > 1e-9 * np.abs(poles)).sum())} unstable, "
              f"{int((poles.real < -1e-9 * np.abs(poles)).sum())} stable, {int((np.abs(poles.real) <= 1e-9 * np.abs(poles)).sum())} "
              f"on the imaginary axis")
        problem = flexible_cart_arms_problem(n, damping=d)
        t = time.perf_counter()
        si = umdms.solve_stable_inversion(problem, N=80, M=5, discretization="shooting", threads=2, progress=False,
                                          **FLEXIBLE_SOLVE)
        t_si = time.perf_counter() - t
        _, sol, t_dms = dms(n, d)
        print(f"SI, shooting: success {si.success} ({si.message}), {si.iterations} it, {t_si:.2f} s, resolved "
              f"unstable poles {si.settings['resolved_unstable_poles']}, output error nodes "
              f"{si.output_error()['nodes_max']:.3g} m, dense {si.output_error()['dense_max']:.3g} m")
        print(f"DMS: success {sol.success}, {sol.iterations} it, {t_dms:.2f} s")
        compare_si_dms(si, sol, model)
    problem = flexible_cart_arms_problem(n, damping=damping)
    t = time.perf_counter()
    dt = umdms.solve_stable_inversion(problem, N=400, progress=False)
    print(f"SI, transcription (damping {damping:g} s, N = 400): success {dt.success} ({dt.message[:120]}), "
          f"{time.perf_counter() - t:.1f} s")
    try:
        umdms.solve_stable_inversion(flexible_cart_arms_problem(n), N=400, progress=False)
    except ValueError as exc:
        print(f"SI, transcription, undamped: refused ({exc})")


# ---------------------------------------------------------------------------------------------- §5
def rk4_bounded(sys1: Index1, q0, v0, h: float, T: float, limit: float) -> bool:
    u = np.zeros(sys1.model.n_inputs)
    q, v = q0.copy(), v0.copy()
    steps = int(np.ceil(T / h))
    f = lambda q, v: sys1.accel(0.0, q, v, u)
    for _ in range(steps):
        a1 = f(q, v)
        q2, v2 = q + 0.5 * h * v, v + 0.5 * h * a1
        a2 = f(q2, v2)
        q3, v3 = q + 0.5 * h * v2, v + 0.5 * h * a2
        a3 = f(q3, v3)
        q4, v4 = q + h * v3, v + h * a3
        a4 = f(q4, v4)
        q = q + h / 6 * (v + 2 * v2 + 2 * v3 + v4)
        v = v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        if not (np.all(np.isfinite(v)) and np.abs(v).max() < limit):
            return False
    return True


def study_rk4(n: int, T: float, omega_max: float, bisections: int):
    header(f"§5 stiffness: largest stable step of an explicit RK4 (index-1 form, n = {n}, {T} s free run)")
    model = flexible_cart_arms(n)
    q0 = flexible_cart_arms_initial_configuration(model)
    N, _, _ = reduced_matrices(model, q0)
    rng = np.random.default_rng(0)
    v0 = N @ (1e-3 * rng.standard_normal(N.shape[1]))  # a small consistent velocity in every mode
    sys1 = Index1(model)
    limit = 1e3 * max(1.0, np.abs(v0).max())
    est = 2.0 * np.sqrt(2.0) / omega_max  # RK4 reaches the imaginary axis to |h omega| = 2 sqrt 2
    print(f"largest eigenfrequency of the linearized model {omega_max:.4g} rad/s; RK4 bound 2 sqrt2 / omega = {est:.4g} s")
    lo, hi = 0.5 * est, 2.0 * est
    t = time.perf_counter()
    assert rk4_bounded(sys1, q0, v0, lo, T, limit), "RK4 unstable at half the linear bound"
    assert not rk4_bounded(sys1, q0, v0, hi, T, limit), "RK4 stable at twice the linear bound"
    for _ in range(bisections):
        mid = np.sqrt(lo * hi)
        if rk4_bounded(sys1, q0, v0, mid, T, limit):
            lo = mid
        else:
            hi = mid
    print(f"bisection ({bisections} steps, {time.perf_counter() - t:.0f} s): bounded at h = {lo:.4g} s, "
          f"unbounded at h = {hi:.4g} s (ratio to the linear bound {lo / est:.3f})")
    print(f"generalized-alpha h = 5 ms is {5e-3 / lo:.3g} times larger; {T} s needs {int(np.ceil(T / lo))} RK4 steps, "
          f"the 2 s task {int(np.ceil(2.0 / lo))} steps ({4 * int(np.ceil(2.0 / lo))} evaluations) against 400")
    return lo, est


# ---------------------------------------------------------------------------------------------- §6
def study_replay(sol, problem, steps=(1e-3, 5e-4, 2.5e-4, 1.25e-4)):
    header("§6 independent replay: BDF2 on the index-3 DAE (tests/independent_bdf2.py), inputs linear between the nodes")
    model = sol.model
    A = np.asarray(model.A)
    u_of = lambda t: np.array([np.interp(t, sol.t_nodes, sol.u_nodes[:, j]) for j in range(sol.u_nodes.shape[1])])  # noqa: E731
    previous = None
    for h in steps:
        tw = time.perf_counter()
        t, Q, V = bdf2_replay(model, sol.q_nodes[0], sol.v_nodes[0], problem.t0, problem.tf, h, u_of)
        Y = _core.outputs(model.core, Q)
        e = np.abs(Y - problem.trajectory(t))
        tip = np.hypot(e[:, 1], e[:, 2])
        moving = t <= 1.7 + 1e-12
        line = (f"h = {h:g} s ({time.perf_counter() - tw:.1f} s): max |x - x_d| {e[:, 0].max():.3g} m, tip {tip.max():.3g} m "
                f"(during the motion {tip[moving].max():.3g}, after it {tip[~moving].max():.3g})")
        if previous is not None and len(Y) == 2 * len(previous) - 1:
            line += f"; outputs change from 2h by {np.abs(Y[::2] - previous).max():.3g} m"
        print(line, flush=True)
        previous = Y
    # the same inputs through generalized-alpha (rho_inf = 0.8) at the finest step: two schemes, one limit
    U = np.array([u_of(x) for x in t])
    ga = umdms.simulate(model, sol.q_nodes[0], sol.v_nodes[0], problem.t0, problem.tf, steps[-1], U)
    print(f"generalized-alpha at h = {steps[-1]:g} s against BDF2 at the same h: max output difference "
          f"{np.abs(_core.outputs(model.core, ga.q) - Y).max():.3g} m")
    # energy balance on the finest replay: W(t) = ∫ uᵀ Aᵀ q̇ dt against Δ(T + U) (BDF2 dissipates O(h²))
    T = np.array([0.5 * v @ model.evaluate(q, what=("M",)).M @ v for q, v in zip(Q, V)])
    Ue = strain_energy(model, Q)
    P = np.einsum("ij,ij->i", U, V @ A)
    W = np.concatenate([[0.0], np.cumsum(0.5 * (P[1:] + P[:-1]) * np.diff(t))])
    bal = W - (T + Ue - T[0] - Ue[0])
    print(f"energy balance: max |W - d(T + U)| = {np.abs(bal).max():.3g} J against max W {np.abs(W).max():.4g} J "
          f"(W(tf) = {W[-1]:.5g} J, T(tf) + U(tf) = {T[-1] + Ue[-1]:.5g} J)")
    return {"error": e, "balance": np.abs(bal).max()}


# ---------------------------------------------------------------------------------------------- §7
def study_step_cost(counts, repeats: int):
    header(f"§7 cost of one generalized-alpha step with sensitivities against nq (interval_map, M = 5, h = 5 ms), "
           "dense and sparse LU of the step")
    rows = []
    for n in counts:
        model = flexible_cart_arms(n)
        q0 = flexible_cart_arms_initial_configuration(model)
        v0 = np.zeros(model.nq)
        u0, u1 = np.array([10.0, 10.0, 5.0]), np.array([12.0, 8.0, 4.0])
        density, preferred = _core.step_matrix_pattern(model.core)
        samples = {(la, sens): [] for la in ("dense", "sparse") for sens in (True, False)}
        for _ in range(repeats):  # interleaved, so that a load change on the shared machine hits both alike
            for la, sens in samples:
                t = time.perf_counter()
                im = umdms.interval_map(model, q0, v0, u0, u1, 0.0, 5e-3, 5, sensitivities=sens, linear_algebra=la)
                samples[la, sens].append((time.perf_counter() - t) / 5)
        times = {key: float(np.median(ts)) for key, ts in samples.items()}
        rows.append((n, model.nq, times))
        print(f"n = {n:2d}, nq = {model.nq:3d} (density {density:.3f}, auto: {'sparse' if preferred else 'dense'}): "
              f"with sensitivities {1e6 * times['dense', True]:8.1f} us dense, {1e6 * times['sparse', True]:8.1f} us sparse "
              f"({times['dense', True] / times['sparse', True]:.2f}x); without {1e6 * times['dense', False]:7.1f} / "
              f"{1e6 * times['sparse', False]:7.1f} us ({im.newton_iterations} Newton iterations in 5 steps)", flush=True)
    nq = np.array([r[1] for r in rows], float)
    for la in ("dense", "sparse"):
        ts = np.array([r[2][la, True] for r in rows])
        slope = np.polyfit(np.log(nq[-3:]), np.log(ts[-3:]), 1)[0]
        print(f"{la}: log-log slope of the time with sensitivities over the largest three nq: {slope:.2f}")
    return rows


# ---------------------------------------------------------------------------------------------- plots
def save_figures(sol, out: Path) -> None:
    from umdms import plots
    nodes = link_nodes(sol.model)
    plots.plot_link_shapes(sol, nodes).savefig(out / "flexible_shapes.png", dpi=120)
    plots.plot_link_deformation(sol, nodes).savefig(out / "flexible_deformation.png", dpi=120)
    written = plots.save_plots(sol, out, prefix="flexible")
    print("figures: " + ", ".join(str(p) for p in [out / "flexible_shapes.png", out / "flexible_deformation.png", *written]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="a smoke version: fewer element counts, shorter runs")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "docs"), help="folder of the figures")
    args = ap.parse_args(argv)
    out = Path(args.out)
    print(f"umdms {umdms.__version__}, numpy {np.__version__}, python {sys.version.split()[0]}; "
          f"{'quick' if args.quick else 'full'} run; OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}")
    t_all = time.perf_counter()
    zd = study_zero_dynamics(8)
    problem, sol = study_dms(8)
    save_figures(sol, out)
    study_convergence((2, 4) if args.quick else (2, 4, 8, 16, 32))
    try:
        study_stable_inversion(8, 1e-4)
    except ValueError as exc:
        print(f"stable inversion refused: {exc}")
    study_rk4(8, 0.002 if args.quick else 0.05, zd["omega_max"], 3 if args.quick else 7)
    study_replay(sol, problem, (1e-3, 5e-4) if args.quick else (1e-3, 5e-4, 2.5e-4, 1.25e-4))
    study_step_cost((2, 4, 8) if args.quick else (2, 4, 8, 16, 32), 5 if args.quick else 21)
    print(f"\ntotal {time.perf_counter() - t_all:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
