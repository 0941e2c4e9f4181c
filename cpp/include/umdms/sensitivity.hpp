// Direct differentiation of the discrete generalized-α scheme (docs/theory.md §3).
//
// Columns are the parameters of one shooting interval, p = (q0, v0, uᵏ, uᵏ⁺¹): np = 2r + 2s, with
// u(t) = w0(t) uᵏ + w1(t) uᵏ⁺¹ linear over the interval (eq. 19). Each step differentiates the
// converged step equations: X = dq_{n+1}/dp solves, for all np columns at once,
//
//     [ K̂  Bᵀ ] [ X  ]   [ βh² (A du − M dv̇⁰ − C_t dv⁰) ]      K̂ = (1−α_m)/(1−α_f) M + γh C_t + βh² K_t
//     [ B   0 ] [ dλ̃ ] = [ 0                            ]      at the converged state,
//
// with dv̇⁰, dv⁰ the parts of dv̇_{n+1}, dv_{n+1} fixed by the history. This is the iteration matrix S of
// the step. Dense, we solve it in the null space of B (X = N Y, (Nᵀ K̂ N) Y = Nᵀ rhs), the same solution at a
// third of the cost of the full (r + m) system when m is close to r; where the step solved with the
// sparse S (step_matrix.hpp: meshed beams), the full system is factored in sparse storage, O(nnz · np)
// against the null space's O(r² np). dλ is not propagated: no later step and no objective depends on it.
#pragma once

#include <Eigen/QR>

#include "umdms/generalized_alpha.hpp"

namespace umdms {

struct Sensitivity {
  explicit Sensitivity(const Model& model);  // np = 2r + 2s columns
  Mat dq, dv, dvdot, da;  // r × np: derivatives of the state at the current step
  // scratch, sized once
  Mat hist, dvdot0, dv0;  // r × np
  Mat dvdot_start;        // r × np: dv̇ at t0, kept across the derivative of shift_start()
  Mat rhs, sol;           // (r + m) × np, the start system
  Mat dBvdot_dq;          // m × r: ∂(Bv̇)/∂q, then G = ∂(Bv̇)/∂q + ∂H/∂q
  Eigen::HouseholderQR<Mat> qr;  // of Bᵀ (r × m)
  Vec qr_work;            // r
  Mat N;                  // r × n_z, orthonormal basis of ker B
  Mat NtK, NtM, NtC;      // n_z × r
  Mat NtA;                // n_z × s
  Mat Kz;                 // n_z × n_z
  Eigen::PartialPivLU<Mat> lu_z;
  Mat rhs_z, y;           // n_z × np
};

// Derivative of start() at t0 (w0 = 1, w1 = 0): seeds dq = [I 0 0 0], dv = [0 I 0 0] and solves the
// differentiated start system with its factorization. Call right after a successful start().
// Returns false if the result is not finite.
bool start_sensitivity(const Model& model, GeneralizedAlphaWorkspace& ws, const StepState& s, Sensitivity& ds);

// Derivative of shift_start(..., tangent_at_solution = true): call start_sensitivity() before
// shift_start(), then this right after it. Differentiates the step kStartStep to t0 + δ (a step of the
// scheme, step_sensitivity) and writes da = its dv̇; dq, dv, dvdot stay those of t0. w1_rate =
// dw1/dt of the input weights (1/(M h) on a shooting interval): u(t0 + δ) = (1 − δ w1_rate) uᵏ + δ w1_rate uᵏ⁺¹.
bool shift_start_sensitivity(const Model& model, GeneralizedAlphaWorkspace& ws, const GeneralizedAlpha& p, double h,
                             double w1_rate, Sensitivity& ds);

// Derivative of one converged step(..., tangent_at_solution = true); w0, w1: input weights at t_{n+1}.
// Returns false when B is rank deficient or Nᵀ K̂ N singular (redundant constraints, or a direction
// without mass or stiffness): the derivative does not exist there.
bool step_sensitivity(const Model& model, GeneralizedAlphaWorkspace& ws, const GeneralizedAlpha& p, double h,
                      double w0, double w1, Sensitivity& ds);

}  // namespace umdms
