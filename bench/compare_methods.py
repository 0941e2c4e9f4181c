"""DMS and DT against the stable inversion reference on the benchmark (paper Figs. 6, 12, 13, section 2).

1. ρ∞ = 0.0 and 0.8: DMS (N = 40, M = 3) and DT (120 steps) against stable inversion on the same
   grid: max deviations of β, β̇ and T1 (relative to the reference's peak), phase diagrams and T1.
2. DMS N = 120, M = 3 against stable inversion with 360 steps (Fig. 6); with --dt360 also DT with
   360 steps against that DMS (slow: DT's KKT factorization dominates).
3. Pre/post-actuation phases of 0.1, 0.2, 0.4 s: the DMS deviation from stable inversion.

Writes compare_methods.json and PNGs into --out.

    python bench/compare_methods.py [--out compare-out] [--dt360]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import umdms
from umdms.examples import cart_three_arms_problem

T1 = 1
TIGHT = {"tol": 1e-9, "constr_viol_tol": 1e-6}  # the optimum is flat in the internal state at t0


def deviations(sol, ref):
    peak = lambda a: np.max(np.abs(a))
    return {"beta": float(peak(sol.internal - ref.internal) / peak(ref.internal)),
            "beta_dot": float(peak(sol.internal_rate - ref.internal_rate) / peak(ref.internal_rate)),
            "T1": float(peak(sol.u[:, T1] - ref.u[:, T1]) / peak(ref.u[:, T1]))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="compare-out")
    ap.add_argument("--threads", type=int, default=umdms.shooting.default_threads())
    ap.add_argument("--dt360", action="store_true", help="also DT with 360 steps (minutes)")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    problem = cart_three_arms_problem()
    report: dict = {"rho_inf": {}, "fig6": {}, "phases": []}

    # 1. influence of rho_inf
    fig = Figure(figsize=(13, 4.2), layout="constrained")
    ax_phase, ax_t1, ax_dev = fig.subplots(1, 3)
    print("1. rho_inf: max deviation from stable inversion (120 steps), relative to its peak")
    print(f"{'method':>18s} {'rho':>4s} {'beta':>9s} {'beta_dot':>9s} {'T1':>9s}")
    for rho in (0.0, 0.8):
        ref = umdms.solve_stable_inversion(problem, N=120, rho_inf=rho, progress=False)
        dms = umdms.solve_dms(problem, N=40, M=3, rho_inf=rho, threads=args.threads, progress=False,
                              ipopt_options=TIGHT)
        dt = umdms.solve_dt(problem, N=120, rho_inf=rho, progress=False, ipopt_options=TIGHT)
        for name, sol in (("DMS N=40 M=3", dms), ("DT 120 steps", dt)):
            dev = deviations(sol, ref)
            report["rho_inf"][f"{name}, rho={rho}"] = {**dev, "success": sol.success}
            print(f"{name:>18s} {rho:4.1f} {dev['beta']:9.2e} {dev['beta_dot']:9.2e} {dev['T1']:9.2e}")
            style = "-" if name.startswith("DMS") else "--"
            ax_phase.plot(sol.internal, sol.internal_rate, style, lw=1, label=f"{name.split()[0]} rho={rho}")
            ax_t1.plot(sol.t, sol.u[:, T1], style, lw=1, label=f"{name.split()[0]} rho={rho}")
            ax_dev.semilogy(sol.t, np.abs(sol.internal - ref.internal) + 1e-16, style, lw=1,
                            label=f"{name.split()[0]} rho={rho}")
        if rho == 0.8:
            ax_phase.plot(ref.internal, ref.internal_rate, "k:", lw=1, label="stable inversion")
            ax_t1.plot(ref.t, ref.u[:, T1], "k:", lw=1, label="stable inversion")
    ax_phase.set(xlabel="beta [rad]", ylabel="dbeta/dt [rad/s]", title="phase diagram (Fig. 12)")
    ax_t1.set(xlabel="t [s]", ylabel="T1 [N m]", title="T1 (Fig. 13)")
    ax_dev.set(xlabel="t [s]", ylabel="|beta - beta_SI| [rad]", title="deviation from stable inversion")
    for ax in (ax_phase, ax_t1, ax_dev):
        ax.legend(fontsize="x-small")
        ax.grid(True, alpha=0.3)
    fig.savefig(out / "rho_inf.png", dpi=120)

    # 2. Fig. 6
    ref = umdms.solve_stable_inversion(problem, N=360, progress=False)
    dms = umdms.solve_dms(problem, N=120, M=3, threads=args.threads, progress=False, ipopt_options=TIGHT)
    report["fig6"]["DMS N=120 M=3 vs SI 360"] = deviations(dms, ref)
    print("2. DMS N=120, M=3 vs stable inversion (360 steps):", report["fig6"]["DMS N=120 M=3 vs SI 360"])
    if args.dt360:
        dt = umdms.solve_dt(problem, N=360, progress=False, ipopt_options=TIGHT)
        report["fig6"]["DT 360 vs DMS N=120 M=3"] = {**deviations(dt, dms), "time_s": dt.timings["total"]}
        print("   DT 360 steps vs DMS N=120, M=3:", report["fig6"]["DT 360 vs DMS N=120 M=3"])

    # 3. phase lengths
    print("3. pre/post-actuation phase [s] -> max |beta_DMS - beta_SI| / max |beta_SI|")
    for phase in (0.1, 0.2, 0.4):
        prob = cart_three_arms_problem(model=problem.model, phase=phase)
        N = int(round((1.5 + 2 * phase) / 0.025))
        d = umdms.solve_dms(prob, N=N, M=3, threads=args.threads, progress=False, ipopt_options=TIGHT)
        s = umdms.solve_stable_inversion(prob, N=3 * N, progress=False)
        dev = deviations(d, s)
        report["phases"].append({"phase_s": phase, **dev})
        print(f"   {phase:4.1f}: beta {dev['beta']:.2e}, T1 {dev['T1']:.2e}")
    (out / "compare_methods.json").write_text(json.dumps(report, indent=2))
    print(f"wrote {out / 'compare_methods.json'}, {out / 'rho_inf.png'}")


if __name__ == "__main__":
    main()
