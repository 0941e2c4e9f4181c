"""umdms against CasADi on the flexible benchmark (8 beam elements), each set up as well as it allows.

The CasADi side (``casadi`` from the ``bench`` extra) is what a strong CasADi user would write for this
model:
- the same beam model (geometrically exact planar beam elements, consistent mass, midpoint strains:
  ``cpp/src/evaluate.cpp``), read from the model's own text, in **minimal coordinates**: the cart's x, the
  two arm angles, and the strip's free nodes (x, y, θ); the strip's root is where arm 2's weld puts it.
  There the index-3 DAE is an ODE, M(p) p̈ = f(p, ṗ, u), from the kinetic energy and the strain energy by
  Lagrange's equations, symbolically;
- the strip is stiff (eigenfrequencies up to 2.4e6 rad/s: explicit RK4 needs h ≈ 1e-6 s, `docs/flexible.md`),
  so the integrator is implicit: **direct collocation** with 3-stage Radau IIA (the same scheme as
  umdms's `integrator="radau-iia"`), K = N·M steps, the stage positions and the node states NLP
  variables, the stage equations h² (M(Q_i) W_i − f(Q_i, V_i, u(t_i))) as constraints (V, W the stage
  velocities and accelerations from the collocation conditions; no inverse of M in the graph);
- inputs piecewise linear between the N + 1 nodes, outputs y = (x, tip_x, tip_y) equal to y_d at the
  nodes, the objective ∫ U dt by the trapezoidal rule over the nodes: as umdms;
- Ipopt through ``nlpsol`` with CasADi's exact sparse Jacobian and its exact Hessian or L-BFGS, same
  tol. Not compiled (jit): no variant converges, and compiling would shorten the iterations, not their
  number;
- the same initial guess as umdms (its rigid-motion guess, in minimal coordinates).

Before timing, the script checks that the minimal-coordinate model and umdms's absolute-coordinate
model have the same accelerations at the same states and inputs.

Accuracy, for both: the node inputs (linear between the nodes) replayed open loop on umdms's model by
Radau IIA at h/2, h/4, … until the replay's Richardson estimate is below a tenth of the error, from the
solution's first node (what ``Solution.verify()`` does for umdms's own solutions): max ‖y − y_d‖₂.

    python bench/compare_casadi_flexible.py [--N 80] [--M 1 2] [--umdms-M 1] [--repeats 3] [--threads 2]
        [--variants collocation-exact collocation-lbfgs collocation-exact-fullstep ...]

Variants: "exact" / "lbfgs" Ipopt's Hessian, "-fullstep" Ipopt's accept_every_trial_step (umdms's SQP
takes full steps). A failing solve is timed once.
"""
from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

import umdms
from umdms import _core
from umdms.examples import flexible_cart_arms_problem
from umdms.shooting import default_threads, rigid_motion

VARIANTS = ("collocation-exact", "collocation-lbfgs", "collocation-exact-fullstep", "collocation-lbfgs-fullstep")
ca = None  # casadi, imported in main (an optional dependency)


def _items(model):
    """The model text's records: (kind, tokens)."""
    out = []
    for line in model.core.to_text().splitlines()[3:]:
        if line == "end":
            break
        kind, *tokens = line.split()
        out.append((kind, tokens))
    return out


def _coord(token):
    """q index of a coordinate token ("q12"), or None for a fixed one ("=0")."""
    return None if token.startswith("=") else int(token[1:])


class MinimalModel:
    """The flexible benchmark in minimal coordinates p = (x, θ_arm1, θ_arm2, strip nodes 1 … n as x, y, θ):
    q(p) (umdms's absolute coordinates, on the constraint manifold by construction), the dynamics
    residual M(p) a − f(p, v, u), the outputs and the strain energy, as CasADi functions."""

    def __init__(self, model):
        names = list(model.coordinate_names)
        ix = {n: i for i, n in enumerate(names)}
        items = _items(model)
        n_nodes = sum(1 for n in names if n.startswith("link.") and n.endswith(".theta")) - 1
        self.np = 3 + 3 * n_nodes
        self.nq = model.nq
        p, v = ca.SX.sym("p", self.np), ca.SX.sym("v", self.np)
        a, u = ca.SX.sym("a", self.np), ca.SX.sym("u", model.n_inputs)
        R = lambda th: ca.vertcat(ca.horzcat(ca.cos(th), -ca.sin(th)), ca.horzcat(ca.sin(th), ca.cos(th)))
        offset = next(np.array(t[5:7], float) for k, t in items if k == "rigid_offset")
        weld = next(t for k, t in items if k == "weld")
        weld_offset, weld_angle = np.array(weld[6:8], float), float(weld[8])
        q = [None] * self.nq
        x, th2, th5 = p[0], p[1], p[2]
        q[ix["x1"]], q[ix["x2"]], q[ix["y2"]], q[ix["theta2"]] = x, x, 0, th2
        p3 = ca.vertcat(x, 0) + ca.mtimes(R(th2), ca.DM(offset))
        q[ix["x3"]], q[ix["y3"]] = p3[0], p3[1]
        q[ix["x5"]], q[ix["y5"]], q[ix["theta5"]] = p3[0], p3[1], th5
        root = p3 + ca.mtimes(R(th5), ca.DM(weld_offset))
        q[ix["link.x"]], q[ix["link.y"]], q[ix["link.theta"]] = root[0], root[1], th5 + weld_angle
        for k in range(1, n_nodes + 1):
            for j, c in enumerate(("x", "y", "theta")):
                q[ix[f"link.{k}.{c}"]] = p[3 + 3 * (k - 1) + j]
        q = ca.vertcat(*q)
        qd = ca.jtimes(q, p, v)
        T, U = 0, 0
        for kind, t in items:
            if kind == "point_mass":
                for c in t[:2]:
                    if _coord(c) is not None:
                        T += 0.5 * float(t[2]) * qd[_coord(c)] ** 2
            elif kind == "rigid_body":
                i, m = [_coord(c) for c in t[:3]], float(t[3])
                com, inertia = ca.DM([float(t[4]), float(t[5])]), float(t[6])
                vcom = ca.vertcat(qd[i[0]], qd[i[1]]) + ca.mtimes(R(q[i[2]] + math.pi / 2), com) * qd[i[2]]
                T += 0.5 * m * ca.dot(vcom, vcom) + 0.5 * inertia * qd[i[2]] ** 2
            elif kind == "beam":
                i = [_coord(c) for c in t[:6]]
                L, EA, GA, EI, rhoA, rhoI, damping = (float(s) for s in t[6:13])
                if damping:
                    raise ValueError("the CasADi peer has no beam damping")
                for c in range(3):  # consistent mass (L/6)[2 1; 1 2] per coordinate pair
                    mu = (rhoI if c == 2 else rhoA) * L / 6
                    va, vb = qd[i[c]], qd[i[c + 3]]
                    T += 0.5 * mu * (2 * va ** 2 + 2 * va * vb + 2 * vb ** 2)
                th = 0.5 * (q[i[2]] + q[i[5]])
                d = ca.vertcat(q[i[3]] - q[i[0]], q[i[4]] - q[i[1]]) / L
                eps = ca.cos(th) * d[0] + ca.sin(th) * d[1] - 1
                gam = -ca.sin(th) * d[0] + ca.cos(th) * d[1]
                kap = (q[i[5]] - q[i[2]]) / L
                U += 0.5 * L * (EA * eps ** 2 + GA * gam ** 2 + EI * kap ** 2)
            elif kind in ("hinge", "rigid_offset", "weld", "force_input", "torque_input", "coordinate_output",
                          "point_output"):
                pass  # the kinematics above, the input matrix and the outputs below
            else:
                raise ValueError(f"the CasADi peer does not know the item kind {kind!r}")
        if np.any(np.array(model.core.to_text().splitlines()[2].split()[1:], float) != 0):
            raise ValueError("the CasADi peer assumes zero gravity (the benchmark's)")
        J = ca.jacobian(q, p)
        A = ca.DM(np.asarray(model.core.input_matrix))
        Mp = ca.hessian(T, v)[0]
        f = (ca.mtimes(J.T, ca.mtimes(A, u)) - ca.gradient(U, p) - ca.jtimes(ca.gradient(T, v), p, v)
             + ca.gradient(T, p))
        residual = ca.mtimes(Mp, a) - f
        self.residual = ca.Function("dyn", [p, v, a, u], [residual])
        # for the check's reference ODE: M and f, and the residual's derivative, for numerical solves (a
        # symbolic inverse of the 27 × 27 M would dwarf the rest of the graph)
        self.mass_force = ca.Function("mass_force", [p, v, u], [Mp, f])
        self.residual_jacobian = ca.Function("residual_jacobian", [p, v, a, u],
                                             [ca.jacobian(residual, ca.vertcat(p, v))])
        self.q = ca.Function("q", [p], [q])
        self.qdot = ca.Function("qdot", [p, v], [qd])
        self.absolute_acceleration = ca.Function("qddot", [p, v, a], [ca.mtimes(J, a) + ca.jtimes(qd, p, v)])
        out = next(t for k, t in items if k == "point_output")
        if float(out[3]) or float(out[4]):
            raise ValueError("the CasADi peer assumes a point output at its node")
        cx = next(t for k, t in items if k == "coordinate_output")
        self.y = ca.Function("y", [p], [ca.vertcat(q[_coord(cx[0])], q[_coord(out[0])], q[_coord(out[1])])])
        self.energy = ca.Function("U", [p], [U])
        self.from_q_index = [ix["x1"], ix["theta2"], ix["theta5"]] + [
            ix[f"link.{k}.{c}"] for k in range(1, n_nodes + 1) for c in ("x", "y", "theta")]

    def minimal(self, q):
        """p (or ṗ) from q (or q̇): the coordinates p keeps are umdms coordinates."""
        return np.asarray(q)[..., self.from_q_index]


def check_models(mm, problem, states=5, seed=1):
    """The two models' accelerations at the same states (random p, ṗ, u around the initial configuration,
    the strip bent): umdms's from its index-3 DAE ([M Bᵀ; B 0][q̈; λ] = [A u − g; −(∂(B q̇)/∂q) q̇]) against
    the minimal model's mapped to umdms's coordinates (q̈ = J p̈ + (∂(J ṗ)/∂p) ṗ). The largest difference,
    relative to the largest acceleration. The strip's stiff modes (to 2.4e6 rad/s) make an integration
    to a tolerance that would show agreement slow in scipy; the accelerations are the equations themselves."""
    from umdms.examples.flexible_cart_arms import flexible_cart_arms_initial_configuration
    model = problem.model
    rng = np.random.default_rng(seed)
    p_ref = mm.minimal(flexible_cart_arms_initial_configuration(model))
    data = _core.ModelData(model.core)
    request = _core.MASS | _core.FORCES | _core.CONSTRAINTS | _core.CONSTRAINT_RATE
    worst = 0.0
    for _ in range(states):
        p = p_ref + 1e-3 * rng.normal(size=mm.np)
        pd, u = rng.normal(size=mm.np), rng.normal(size=3) * 10
        M, f = (np.asarray(z) for z in mm.mass_force(p, pd, u))
        pdd = np.linalg.solve(M, f.ravel())
        qdd_min = np.asarray(mm.absolute_acceleration(p, pd, pdd)).ravel()
        q, qd = np.asarray(mm.q(p)).ravel(), np.asarray(mm.qdot(p, pd)).ravel()
        _core.evaluate(model.core, data, q, qd, np.zeros(model.nq), np.zeros(model.n_constraints), 0.0, request)
        m = model.n_constraints
        K = np.block([[data.M, data.B.T], [data.B, np.zeros((m, m))]])
        rhs = np.concatenate([np.asarray(model.core.input_matrix) @ u - data.g, -data.dBv_dq @ qd])
        qdd = np.linalg.solve(K, rhs)[:model.nq]
        worst = max(worst, float(np.abs(qdd - qdd_min).max() / np.abs(qdd).max()))
    return worst


def replay_error(problem, t_nodes, u_nodes, q0, v0, h):
    """max ‖y − y_d‖₂ of the node inputs replayed open loop from (q0, v0) by Radau IIA at h/2, h/4, …
    until the Richardson estimate |y_h − y_{h/2}|/7 is below a tenth of it (at most h/64)."""
    previous, k = None, 1
    while True:
        sim = umdms.simulate(problem.model, q0, v0, problem.t0, problem.tf, h / 2 ** k, (t_nodes, u_nodes),
                             method="radau-iia", tol=1e-14, max_iter=50, project=True)
        y = _core.outputs(problem.model.core, sim.q)
        err = float(np.linalg.norm(y - problem.trajectory(sim.t), axis=1).max())
        if previous is not None:
            estimate = float(np.abs(y[::2] - previous).max()) / 7.0
            if estimate <= 0.1 * err or k >= 6:
                return err
        previous, k = y, k + 1


def build(mm, variant, problem, N, M, threads, print_level=0):
    """nlpsol, the variables' packing and the node times for one CasADi variant: K = N M Radau IIA steps."""
    H = (problem.tf - problem.t0) / N
    K, h, n, nu = N * M, H / M, mm.np, 3
    r6 = math.sqrt(6.0)
    Ab = np.array([[(88 - 7 * r6) / 360, (296 - 169 * r6) / 1800, (-2 + 3 * r6) / 225],
                   [(296 + 169 * r6) / 1800, (88 + 7 * r6) / 360, (-2 - 3 * r6) / 225],
                   [(16 - r6) / 36, (16 + r6) / 36, 1 / 9]])
    c = Ab.sum(axis=1)
    A_inv = np.linalg.inv(Ab)
    # one step: node state (p, v), stage positions Q (n × 3), the inputs at the step's interval ends and
    # where the step starts in its interval (fraction) → the stage residuals, scaled by h² (as umdms's
    # Radau: rows of M + h² K against unknowns in length units), and the end state. The stage positions
    # are the unknowns, not the accelerations: they are the well-scaled ones (with accelerations Ipopt
    # ran 300 iterations at N = 20 without converging).
    x, Q = ca.SX.sym("x", 2 * n), ca.SX.sym("Q", n, 3)
    u0, u1, s0 = ca.SX.sym("u0", nu), ca.SX.sym("u1", nu), ca.SX.sym("s0")
    p, v = x[:n], x[n:]
    V = ca.mtimes(Q - ca.repmat(p, 1, 3), ca.DM(A_inv.T)) / h
    W = ca.mtimes(V - ca.repmat(v, 1, 3), ca.DM(A_inv.T)) / h
    res = [h * h * mm.residual(Q[:, i], V[:, i], W[:, i], u0 + (u1 - u0) * (s0 + c[i] * h / H)) for i in range(3)]
    step = ca.Function("step", [x, Q, u0, u1, s0], [ca.vertcat(*res), ca.vertcat(Q[:, 2], V[:, 2])])
    X = ca.MX.sym("X", 2 * n, K + 1)
    Qs = ca.MX.sym("Q", 3 * n, K)
    Un = ca.MX.sym("U", nu, N + 1)
    interval = np.arange(K) // M
    fraction = (np.arange(K) % M) / M
    stepm = step.map(K, "thread", threads)
    res_all, ends = stepm(X[:, :K], ca.reshape(Qs, n, 3 * K), Un[:, list(interval)],
                          Un[:, list(interval + 1)], ca.DM(fraction).T)
    t_nodes = problem.t0 + H * np.arange(N + 1)
    Yd = problem.trajectory(t_nodes)
    ym = mm.y.map(N + 1)
    nodes = X[:n, ::M]
    g = ca.veccat(ym(nodes) - ca.DM(Yd.T), ends - X[:, 1:], res_all)
    weights = np.full(N + 1, H)
    weights[[0, -1]] = H / 2
    J = ca.dot(ca.DM(weights), mm.energy.map(N + 1)(nodes).T)
    w = ca.veccat(X, Qs, Un)
    opts = {"print_time": False, "ipopt": {
        "print_level": print_level, "sb": "yes", "tol": 1e-6, "constr_viol_tol": 1e-6, "max_iter": 300,
        "hessian_approximation": "limited-memory" if "lbfgs" in variant else "exact",
        **({"accept_every_trial_step": "yes"} if "fullstep" in variant else {})}}
    solver = ca.nlpsol("S", "ipopt", {"x": w, "f": J, "g": g}, opts)
    return solver, g.size1(), t_nodes, (n, K, N, M)


def guess(mm, problem, dims):
    """umdms's rigid-motion guess on the step grid and at the stage times, in minimal coordinates."""
    n, K, N, M = dims
    t_steps = np.linspace(problem.t0, problem.tf, K + 1)
    rigid = rigid_motion(problem, t_steps)
    X = np.hstack([mm.minimal(rigid.q), mm.minimal(rigid.v)]).T
    r6 = math.sqrt(6.0)
    c = np.array([(4 - r6) / 10, (4 + r6) / 10, 1.0])
    t_stages = (t_steps[:-1, None] + c[None, :] * (t_steps[1] - t_steps[0])).ravel()
    Q = mm.minimal(rigid_motion(problem, t_stages).q)  # (K·3) × n, step-major
    U = rigid.u[::M].T
    return np.concatenate([X.ravel(order="F"), Q.ravel(), U.ravel(order="F")])


def unpack(mm, w, dims):
    n, K, N, M = dims
    X = w[:2 * n * (K + 1)].reshape(2 * n, K + 1, order="F")
    U = w[len(w) - 3 * (N + 1):].reshape(3, N + 1, order="F").T
    return X, U


def time_casadi(mm, variant, problem, N, M, threads, repeats):
    t_build = time.perf_counter()
    solver, m, t_nodes, dims = build(mm, variant, problem, N, M, threads)
    x0 = guess(mm, problem, dims)
    zeros = np.zeros(m)
    setup = time.perf_counter() - t_build  # building the graphs and nlpsol
    t0 = time.perf_counter()
    res = solver(x0=x0, lbg=zeros, ubg=zeros)
    times = [time.perf_counter() - t0]
    for _ in range(repeats - 1 if solver.stats()["success"] else 0):  # a failing solve is timed once
        t0 = time.perf_counter()
        res = solver(x0=x0, lbg=zeros, ubg=zeros)
        times.append(time.perf_counter() - t0)
    stats = solver.stats()
    X, U = unpack(mm, np.asarray(res["x"]).ravel(), dims)
    n = dims[0]
    q0 = np.asarray(mm.q(X[:n, 0])).ravel()
    v0 = np.asarray(mm.qdot(X[:n, 0], X[n:, 0])).ravel()
    h = (problem.tf - problem.t0) / N
    try:
        err = replay_error(problem, t_nodes, U, q0, v0, h)
    except umdms.IntegrationError:  # the inputs of a failed solve drive the model where Newton fails
        err = math.nan
    return {"time": statistics.median(times), "setup": setup, "iterations": stats["iter_count"],
            "success": stats["success"], "status": stats["return_status"], "error": err,
            "variables": int(x0.size), "constraints": int(m)}


def time_umdms(problem, N, M, integrator, threads, repeats):
    """Radau IIA with the default Newton settings, generalized-α with the CLI's for this benchmark
    (``umdms.cli.FLEXIBLE_SOLVE``: with the default tolerance a trial evaluation fails and the SQP takes
    41 iterations instead of 6)."""
    from umdms.cli import FLEXIBLE_SOLVE
    newton = FLEXIBLE_SOLVE if integrator == "generalized-alpha" else {}
    times, sol = [], None
    for _ in range(repeats + 1):  # the first solve warms up (as the first CasADi call compiles)
        t0 = time.perf_counter()
        sol = umdms.solve_dms(problem, N=N, M=M, integrator=integrator, threads=threads, progress=False, **newton)
        times.append(time.perf_counter() - t0)
    return {"time": statistics.median(times[1:]), "iterations": sol.iterations, "success": sol.success,
            "error": sol.verify(local_defects=False).tracking_error}


def main() -> None:
    global ca
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--N", type=int, default=80)
    ap.add_argument("--M", type=int, nargs="+", default=[1], help="CasADi's Radau steps per interval")
    ap.add_argument("--umdms-M", type=int, default=1, help="umdms's Radau IIA steps per interval")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=min(2, default_threads()))
    ap.add_argument("--variants", nargs="+", default=["collocation-exact", "collocation-lbfgs",
                                                     "collocation-exact-fullstep"], choices=VARIANTS)
    args = ap.parse_args()
    import casadi
    ca = casadi
    problem = flexible_cart_arms_problem()
    mm = MinimalModel(problem.model)
    print(f"models agree: accelerations at 5 random states {check_models(mm, problem):.1e} apart (relative)",
          flush=True)
    rows = []
    for integrator, M in (("radau-iia", args.umdms_M), ("generalized-alpha", 5)):
        r = time_umdms(problem, args.N, M, integrator, args.threads, args.repeats)
        rows.append((f"umdms {integrator} M = {M}", r))
        print(f"{rows[-1][0]}: {r['time']:.3f} s, {r['iterations']} iterations, tracking {r['error']:.2e} m",
              flush=True)
    for variant in args.variants:
        for M in args.M:
            r = time_casadi(mm, variant, problem, args.N, M, args.threads, args.repeats)
            rows.append((f"CasADi {variant} M = {M}", r))
            print(f"{rows[-1][0]}: {r['time']:.3f} s ({r['setup']:.0f} s setup), {r['iterations']} iterations, "
                  f"{r['status']}, tracking {r['error']:.2e} m, {r['variables']} variables", flush=True)
    base = rows[0][1]
    print(f"\nflexible benchmark (8 elements), N = {args.N}, {args.threads} threads, medians of {args.repeats}")
    print("| solver | solve [s] | iterations | tracking error [m] (replay) | time / umdms Radau |")
    print("|---|---|---|---|---|")
    for name, r in rows:
        ok = "" if r["success"] else " (failed)"
        print(f"| {name} | {r['time']:.3f}{ok} | {r['iterations']} | {r['error']:.2e} | "
              f"{r['time'] / base['time']:.1f} |")


if __name__ == "__main__":
    main()
