"""umdms against the same task written as a CasADi user would write it (issue #6), in one run.

The CasADi side (``casadi`` from the ``bench`` extra) is set up as well as CasADi allows:
- the benchmark in relative coordinates (x, α1, α2, β): 4 DOF, state 8, Lagrange's equations built
  symbolically from the kinetic energy and the spring–damper of the shipped JSON;
- direct multiple shooting on the same grid: N intervals of M steps of explicit RK4 (the same step h
  as umdms's M generalized-α steps), inputs piecewise linear between the nodes (as umdms), the
  outputs y = (x, EF_x, EF_y) equal to y_d at every node, the objective ∫β² by the trapezoidal rule
  over the nodes (as umdms);
- the interval map as one CasADi Function called through ``map(N, "thread", threads)``;
- Ipopt through ``nlpsol`` with CasADi's exact sparse Jacobian, either its exact Hessian or the
  limited-memory one; same tol and constraint tolerance as umdms, MUMPS, same Ipopt linear algebra
  settings as umdms;
- the variant "collocation": CasADi's own collocation integrator (Legendre, degree 3) instead of RK4;
- the variants "-jit": the same NLP with its functions compiled by CasADi (jit, -O3; compile time
  reported apart as setup), the setup a user who cares about speed runs;
- the same rigid-motion initial guess as umdms.
Setup (building the expression graphs and nlpsol) is not timed; the time is the nlpsol call.

umdms runs twice per N: generalized-α with M steps per interval, and Radau IIA with --radau-M (one
3-stage step per interval by default: about as accurate as RK4 with M steps).

Equal accuracy: at the same h, RK4 (fourth order) is more accurate than generalized-α (second
order). Two more rows per N compare at equal accuracy both ways: umdms with 2, 3, 4, 6, 8, 12 or 16
times M, the first that is as accurate as the most accurate CasADi solution (the fastest CasADi time
over its time); and the fastest CasADi variant with 1 … M − 1 RK4 steps per interval, the fewest that
is as accurate as umdms at M (its time over umdms's).

Accuracy: each solution's node inputs, interpolated linearly, drive one reference simulation of the
relative-coordinate model (scipy DOP853, rtol 1e-11) from the solution's own first node; the dense
output error is max |y − y_d| over [t0, tf] of that simulation. Before that, the script checks that the
relative model and umdms's absolute-coordinate model agree (same motion from the same state and
inputs).

    python bench/compare_casadi.py [--N 40 80 160 320 640 1280] [--M 5] [--radau-M 1] [--threads 2] [--repeats 3]
        [--variants rk4-lbfgs rk4-lbfgs-map rk4-exact-map collocation-lbfgs-map rk4-lbfgs-jit rk4-lbfgs-map-jit]
        [--interleaved 15] [--json out.json]

``--interleaved K`` then times umdms (both integrators) and the fastest CasADi variant in K rounds taken
in turn, the comparison that a drifting shared machine still allows.
"""
from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from scipy.integrate import solve_ivp

import umdms
from umdms.examples import (cart_three_arms_absolute, cart_three_arms_absolute_velocity, cart_three_arms_data,
                            cart_three_arms_problem, cart_three_arms_relative)
from umdms.shooting import default_threads, rigid_motion

VARIANTS = ("rk4-lbfgs", "rk4-lbfgs-map", "rk4-exact-map", "collocation-lbfgs-map", "rk4-lbfgs-jit",
            "rk4-lbfgs-map-jit")
# "-jit": the NLP's functions compiled to C by CasADi (nlpsol options jit, compiler "shell", -O3), as a
# CasADi user who cares about speed runs it; the compile time is part of the setup and reported apart.
JIT_OPTIONS = {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O3"], "verbose": False}}


def relative_model(data):
    """xdot = f(x, u) of the benchmark in relative coordinates, and the outputs y(q)."""
    q, qd = ca.SX.sym("q", 4), ca.SX.sym("qd", 4)
    u = ca.SX.sym("u", 3)
    (l1, l2, l3), arms = (a["length"] for a in data["arms"]), data["arms"]
    x, a1, a2, b = q[0], q[1], q[2], q[3]
    th = [a1, a1 + a2, a1 + a2 + b]
    e = lambda t: ca.vertcat(ca.cos(t), ca.sin(t))
    joints = [ca.vertcat(x, 0)]
    for length, t in zip((l1, l2, l3), th):
        joints.append(joints[-1] + length * e(t))
    T = 0.5 * data["cart"]["mass"] * qd[0] ** 2
    for arm, p, t in zip(arms, joints[:3], th):
        com = p + arm["com"] * e(t)
        vcom = ca.jtimes(com, q, qd)
        thd = ca.jtimes(t, q, qd)
        T += 0.5 * arm["mass"] * ca.dot(vcom, vcom) + 0.5 * arm["inertia_com"] * thd ** 2
    joint = data["passive_joint"]
    V = 0.5 * joint["stiffness"] * (b - joint["rest_angle"]) ** 2
    g = ca.DM(data["gravity"])
    for arm, p, t in zip(arms, joints[:3], th):
        V -= arm["mass"] * ca.dot(g, p + arm["com"] * e(t))
    V -= data["cart"]["mass"] * g[0] * x
    Mq = ca.hessian(T, qd)[0]
    dTdqd = ca.gradient(T, qd)
    rhs = (ca.vertcat(u[0], u[1], u[2], -joint["damping"] * qd[3]) - ca.jtimes(dTdqd, q, qd)
           + ca.gradient(T, q) - ca.gradient(V, q))
    qdd = ca.solve(Mq, rhs)
    f = ca.Function("f", [ca.vertcat(q, qd), u], [ca.vertcat(qd, qdd)])
    y = ca.Function("y", [q], [ca.vertcat(x, joints[3])])
    return f, y


def build(variant, problem, f, yfun, N, M, threads):
    """nlpsol and the packing of the variables for one variant."""
    jit = variant.endswith("-jit")
    variant = variant[:-len("-jit")] if jit else variant
    t0, tf = problem.t0, problem.tf
    H = (tf - t0) / N
    h = H / M
    X0, U0, U1 = ca.MX.sym("X0", 8), ca.MX.sym("U0", 3), ca.MX.sym("U1", 3)
    if variant.startswith("rk4"):
        X = X0
        for j in range(M):  # u linear over the interval, sampled at the RK4 stage times
            uu = lambda s: U0 + (U1 - U0) * (j * h + s) / H
            k1 = f(X, uu(0))
            k2 = f(X + h / 2 * k1, uu(h / 2))
            k3 = f(X + h / 2 * k2, uu(h / 2))
            k4 = f(X + h * k3, uu(h))
            X = X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        F = ca.Function("F", [X0, U0, U1], [X])
    else:
        xs, p, t = ca.MX.sym("x", 8), ca.MX.sym("p", 6), ca.MX.sym("t")
        uu = p[:3] + (p[3:] - p[:3]) * t / H
        dae = {"x": xs, "p": p, "t": t, "ode": f(xs, uu)}
        integ = ca.integrator("I", "collocation", dae, 0.0, H,
                              {"number_of_finite_elements": M, "interpolation_order": 3,
                               "collocation_scheme": "legendre", "rootfinder": "fast_newton"})
        F = ca.Function("F", [X0, U0, U1], [integ(x0=X0, p=ca.vertcat(U0, U1))["xf"]])
    w_x = ca.MX.sym("x", 8, N + 1)
    w_u = ca.MX.sym("u", 3, N + 1)
    if variant.endswith("-map"):
        Fm = F.map(N, "thread", threads)
        ends = Fm(w_x[:, :N], w_u[:, :N], w_u[:, 1:])
    else:
        ends = ca.horzcat(*[F(w_x[:, k], w_u[:, k], w_u[:, k + 1]) for k in range(N)])
    t_nodes = t0 + H * np.arange(N + 1)
    Yd = problem.trajectory(t_nodes)
    ym = yfun.map(N + 1)
    g = ca.veccat(ym(w_x[:4, :]) - ca.DM(Yd.T), ends - w_x[:, 1:])
    weights = np.full(N + 1, H)
    weights[[0, -1]] = H / 2
    J = ca.dot(ca.DM(weights), (w_x[3, :] ** 2).T)
    w = ca.veccat(w_x, w_u)
    opts = {"print_time": False, "ipopt": {
        "print_level": 0, "sb": "yes", "tol": 1e-6, "constr_viol_tol": 1e-6, "max_iter": 200,
        "hessian_approximation": "limited-memory" if "lbfgs" in variant else "exact",
        "mumps_permuting_scaling": 0, "mumps_scaling": 0, "mumps_pivot_order": 0}}
    if jit:
        opts.update(JIT_OPTIONS)
    solver = ca.nlpsol("S", "ipopt", {"x": w, "f": J, "g": g}, opts)
    return solver, g.size1(), t_nodes


def guess(problem, t_nodes):
    rigid = rigid_motion(problem, t_nodes)
    qr = np.array([cart_three_arms_relative(q) for q in rigid.q])
    vr = np.array([cart_three_arms_relative(v) for v in rigid.v])  # the map to (x, α1, α2, β) is linear
    x = np.hstack([qr, vr]).T  # 8 × (N+1)
    return np.concatenate([x.ravel(order="F"), rigid.u.T.ravel(order="F")])


def reference_error(f, yfun, problem, t_nodes, x0, U):
    """max |y − y_d| of a DOP853 simulation of the relative model driven by the node inputs U."""
    fn = lambda t, x: np.asarray(f(x, [np.interp(t, t_nodes, U[:, j]) for j in range(3)])).ravel()
    t_eval = np.linspace(problem.t0, problem.tf, 2001)
    sim = solve_ivp(fn, (problem.t0, problem.tf), x0, method="DOP853", rtol=1e-11, atol=1e-12, t_eval=t_eval,
                    max_step=(t_nodes[1] - t_nodes[0]) / 2)
    y = np.array([np.asarray(yfun(q)).ravel() for q in sim.y[:4].T])
    return float(np.max(np.abs(y - problem.trajectory(t_eval))))


def check_models(f, model):
    """Both models from the same relative state with the same constant inputs over 0.3 s."""
    rel, rel_dot, u = np.array([0.1, 2.0, -2.4, 0.3]), np.array([0.2, -0.5, 0.8, 1.5]), np.array([3.0, 2.0, -1.0])
    q0, v0 = cart_three_arms_absolute(*rel), cart_three_arms_absolute_velocity(rel, rel_dot)
    ref = solve_ivp(lambda t, x: np.asarray(f(x, u)).ravel(), (0, 0.3), np.concatenate([rel, rel_dot]),
                    method="DOP853", rtol=1e-12, atol=1e-12)
    out = []
    for h in (1e-4, 5e-5):  # the difference falls like h²: the models agree, what is left is generalized-α's error
        sim = umdms.simulate(model, q0, v0, 0.0, 0.3, h, lambda t: u, tol=1e-12)
        out.append(float(np.max(np.abs(cart_three_arms_relative(sim.q[-1]) - ref.y[:4, -1]))))
    return out


def time_umdms(problem, f, yfun, N, M, threads, repeats, integrator="generalized-alpha"):
    """(first solution, median solve time, dense error) of `repeats` umdms solves."""
    runs = [umdms.solve_dms(problem, N=N, M=M, threads=threads, progress=False, integrator=integrator)
            for _ in range(repeats)]
    sol = runs[0]
    x0_rel = np.concatenate([cart_three_arms_relative(sol.q_nodes[0]), cart_three_arms_relative(sol.v_nodes[0])])
    err = reference_error(f, yfun, problem, sol.t_nodes, x0_rel, sol.u_nodes)
    return sol, statistics.median(r.timings["total"] for r in runs), err


ca = None  # casadi, imported once the arguments are read: --help works without the bench extra


def _import_casadi() -> None:
    global ca
    try:
        import casadi
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise SystemExit("compare_casadi.py needs CasADi: pip install '.[bench]'") from exc
    ca = casadi


def time_casadi(variant, problem, f, yfun, N, M, threads, repeats, max_seconds=float("inf")):
    """(solver stats, median solve time, slowest solve, dense error) of up to `repeats` CasADi solves
    (fewer once one took longer than max_seconds); the stats carry the setup time (compilation for a
    "-jit" variant) as "setup_seconds"."""
    t_setup = time.perf_counter()
    solver, _, t_nodes = build(variant, problem, f, yfun, N, M, threads)
    t_setup = time.perf_counter() - t_setup
    w0, times = guess(problem, t_nodes), []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = solver(x0=w0, lbg=0, ubg=0)
        times.append(time.perf_counter() - t0)
        if times[-1] > max_seconds:
            break
    w = np.asarray(res["x"]).ravel()
    X, U = w[: 8 * (N + 1)].reshape(N + 1, 8), w[8 * (N + 1):].reshape(N + 1, 3)
    stats = dict(solver.stats(), setup_seconds=t_setup)
    return stats, statistics.median(times), max(times), reference_error(f, yfun, problem, t_nodes, X[0], U)


def interleaved(problem, f, yfun, N, M, radau_M, variant, threads, rounds):
    """Medians of `rounds` rounds, each one umdms generalized-α solve, one umdms Radau IIA solve and one
    CasADi `variant` solve in turn: on a shared machine whose speed drifts, the three see the same drift,
    and the median of the per-round ratios compares them."""
    solver, _, t_nodes = build(variant, problem, f, yfun, N, M, threads)
    w0 = guess(problem, t_nodes)
    t = {"alpha": [], "radau": [], "casadi": []}
    for _ in range(rounds):
        for key, run in (("alpha", lambda: umdms.solve_dms(problem, N=N, M=M, threads=threads, progress=False)),
                         ("radau", lambda: umdms.solve_dms(problem, N=N, M=radau_M, threads=threads, progress=False,
                                                           integrator="radau-iia")),
                         ("casadi", lambda: solver(x0=w0, lbg=0, ubg=0))):
            t0 = time.perf_counter()
            run()
            t[key].append(time.perf_counter() - t0)
    med = {k: statistics.median(v) for k, v in t.items()}
    ratio = {k: statistics.median(c / u for c, u in zip(t["casadi"], t[k])) for k in ("alpha", "radau")}
    print(f"{N:5d} interleaved, {rounds} rounds (median; median per-round ratio CasADi {variant} / umdms): "
          f"umdms generalized-α M = {M} {med['alpha']:.3f} s ({ratio['alpha']:.2f}x), umdms Radau IIA M = {radau_M} "
          f"{med['radau']:.3f} s ({ratio['radau']:.2f}x), CasADi {med['casadi']:.3f} s", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--N", type=int, nargs="+", default=[40, 80, 160, 320, 640, 1280])
    ap.add_argument("--M", type=int, default=5)
    ap.add_argument("--threads", type=int, default=default_threads())
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--variants", nargs="+", default=[v for v in VARIANTS if not v.endswith("-jit")],
                    choices=VARIANTS, help="default: the interpreted ones (a -jit variant compiles for minutes per N)")
    ap.add_argument("--max-casadi-seconds", type=float, default=60.0,
                    help="skip a CasADi variant at larger N once one of its solves took longer than this")
    ap.add_argument("--equal-accuracy-max-N", type=int, default=320,
                    help="run the equal-accuracy umdms rows (up to 16 × M) only up to this N")
    ap.add_argument("--radau-M", type=int, default=1,
                    help="also umdms with Radau IIA at this many steps per interval (0: not)")
    ap.add_argument("--interleaved", type=int, default=0,
                    help="then, per N, this many rounds of umdms (both integrators) and the fastest CasADi "
                         "variant in turn (0: not)")
    ap.add_argument("--json")
    args = ap.parse_args()
    _import_casadi()

    problem = cart_three_arms_problem()
    f, yfun = relative_model(cart_three_arms_data())
    d = check_models(f, problem.model)
    print(f"relative CasADi model vs umdms absolute-coordinate model, 0.3 s from the same state: "
          f"max |Δq_rel| = {d[0]:.1e} (h = 1e-4), {d[1]:.1e} (h = 5e-5): ratio {d[0] / d[1]:.1f}")
    print(f"cart_three_arms, M = {args.M}, tol = 1e-6, {args.threads} threads, medians of {args.repeats} solves; "
          f"CasADi {ca.__version__}; umdms core build {umdms.core_build}")
    print(f"{'N':>5s} {'method':24s} {'solve [s]':>10s} {'iter':>5s} {'status':8s} {'dense err [m]':>13s} "
          f"{'umdms speed-up':>15s}")
    rows, slow = [], set()
    umdms.solve_dms(problem, N=20, M=args.M, threads=args.threads, progress=False)
    for N in args.N:
        sol, t_umdms, err = time_umdms(problem, f, yfun, N, args.M, args.threads, args.repeats)
        print(f"{N:5d} {'umdms DMS (gen.-alpha)':24s} {t_umdms:10.3f} {sol.iterations:5d} "
              f"{'ok' if sol.success else 'FAILED':8s} {err:13.2e} {'':>15s}", flush=True)
        rows.append({"N": N, "method": "umdms", "seconds": t_umdms, "iterations": sol.iterations,
                     "success": bool(sol.success), "dense_error": err})
        if args.radau_M:
            sol_r, t_r, err_r = time_umdms(problem, f, yfun, N, args.radau_M, args.threads, args.repeats, "radau-iia")
            print(f"{N:5d} {f'umdms Radau IIA, M = {args.radau_M}':24s} {t_r:10.3f} {sol_r.iterations:5d} "
                  f"{'ok' if sol_r.success else 'FAILED':8s} {err_r:13.2e} {'':>15s}", flush=True)
            rows.append({"N": N, "method": f"umdms radau-iia M={args.radau_M}", "seconds": t_r,
                         "iterations": sol_r.iterations, "success": bool(sol_r.success), "dense_error": err_r})
        for variant in args.variants:
            if variant in slow:
                print(f"{N:5d} {'casadi ' + variant:24s} {'skipped (slower than --max-casadi-seconds)':>40s}")
                continue
            stats, t_ca, t_max, err = time_casadi(variant, problem, f, yfun, N, args.M, args.threads, args.repeats,
                                                  args.max_casadi_seconds)
            ok = stats["success"]
            print(f"{N:5d} {'casadi ' + variant:24s} {t_ca:10.3f} {stats['iter_count']:5d} "
                  f"{'ok' if ok else 'FAILED':8s} {err:13.2e} {t_ca / t_umdms:14.1f}x"
                  f"  (setup {stats['setup_seconds']:.1f} s)", flush=True)
            rows.append({"N": N, "method": "casadi " + variant, "seconds": t_ca, "iterations": stats["iter_count"],
                         "success": bool(ok), "dense_error": err, "umdms_speedup": t_ca / t_umdms,
                         "setup_seconds": stats["setup_seconds"]})
            if t_max > args.max_casadi_seconds:
                slow.add(variant)
        # Equal accuracy: RK4 is fourth order, generalized-α second order, so at the same h CasADi's
        # solution is the more accurate one. umdms with more steps per interval until it is as accurate.
        casadi_rows = [r for r in rows if r["N"] == N and r["method"].startswith("casadi") and r["success"]]
        if casadi_rows and N <= args.equal_accuracy_max_N:
            target = min(r["dense_error"] for r in casadi_rows)
            fastest = min(r["seconds"] for r in casadi_rows)
            for k in (2, 3, 4, 6, 8, 12, 16):
                sol, t_eq, err = time_umdms(problem, f, yfun, N, k * args.M, args.threads, args.repeats)
                if err <= target or k == 16:
                    break
            print(f"{N:5d} {f'umdms M = {k * args.M} (same accuracy)':24s} {t_eq:10.3f} {sol.iterations:5d} "
                  f"{'ok' if sol.success else 'FAILED':8s} {err:13.2e} {fastest / t_eq:14.1f}x "
                  f"(fastest CasADi / this)", flush=True)
            rows.append({"N": N, "method": f"umdms M={k * args.M}", "seconds": t_eq, "iterations": sol.iterations,
                         "success": bool(sol.success), "dense_error": err, "fastest_casadi_over_this": fastest / t_eq})
            # The other way round: the fastest CasADi variant with fewer RK4 steps per interval, the
            # fewest that is as accurate as umdms at M.
            fastest_variant = min(casadi_rows, key=lambda r: r["seconds"])["method"].split(" ", 1)[1]
            umdms_row = next(r for r in rows if r["N"] == N and r["method"] == "umdms")
            for mc in range(1, args.M):
                stats, t_ca, _, err = time_casadi(fastest_variant, problem, f, yfun, N, mc, args.threads, args.repeats)
                if stats["success"] and err <= umdms_row["dense_error"]:
                    print(f"{N:5d} {f'casadi {fastest_variant} M = {mc}':24s} {t_ca:10.3f} {stats['iter_count']:5d} "
                          f"{'ok':8s} {err:13.2e} {t_ca / t_umdms:14.1f}x (this / umdms at M = {args.M})", flush=True)
                    rows.append({"N": N, "method": f"casadi {fastest_variant} M={mc}", "seconds": t_ca,
                                 "iterations": stats["iter_count"], "success": True, "dense_error": err,
                                 "umdms_speedup": t_ca / t_umdms})
                    break
        if args.interleaved and args.variants:
            fastest = min((r for r in rows if r["N"] == N and r["method"].startswith("casadi") and r["success"]),
                          key=lambda r: r["seconds"], default=None)
            if fastest:
                interleaved(problem, f, yfun, N, args.M, args.radau_M or 1, fastest["method"].split(" ", 1)[1],
                            args.threads, args.interleaved)
    if args.json:
        from umdms._io import atomic_write

        text = json.dumps({"M": args.M, "threads": args.threads, "casadi": ca.__version__, "rows": rows}, indent=1)
        atomic_write(args.json, lambda fh: fh.write(text.encode()))
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
