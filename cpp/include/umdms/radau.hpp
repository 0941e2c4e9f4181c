// Radau IIA collocation for the index-3 DAE (Hairer & Wanner, Solving ODEs II, §VII.4), constant step,
// with the direct differentiation of its step (docs/theory.md §2.6). The higher-order option beside
// generalized-α: stiffly accurate and L-stable, so the unresolved stiff modes of a beam are damped to
// their quasi-static values within a step, and no start of an acceleration-like variable is needed
// (a step reads q_n, v_n only: each shooting interval starts exactly from its node).
//
// s stages at t_n + c_i h, stage values Q_i, V_i, W_i = V̇_i, Λ_i (columns i of Q, V, W, L):
//
//     Q_i = q_n + h Σ_j a_ij V_j,   V_i = v_n + h Σ_j a_ij W_j
//     M(Q_i) W_i + g(Q_i, V_i, t_i) + B(Q_i)ᵀ Λ_i − A u(t_i) = 0,   Φ(Q_i) = 0
//     q_{n+1} = Q_s, v_{n+1} = V_s   (c_s = 1)
//
// Newton iterates on (Q_i, λ̃_i = h² Λ_i): V = (Q − q_n 1ᵀ) A⁻ᵀ / h and W = (V − v_n 1ᵀ) A⁻ᵀ / h follow from
// Q, the dynamic rows are multiplied by h², so that the iteration matrix, with blocks
//     ∂(h² r_i)/∂Q_j = (A⁻²)_ij M_i + h (A⁻¹)_ij C_i + δ_ij h² K_i,   ∂(h² r_i)/∂λ̃_i = B_iᵀ,   ∂Φ_i/∂Q_i = B_i,
// is O(1) as generalized-α's is, and Newton stops on the same length-scaled residual (newton.hpp).
#pragma once

#include <Eigen/LU>
#include <vector>

#include "umdms/generalized_alpha.hpp"
#include "umdms/sensitivity.hpp"

namespace umdms {

// The Butcher tableau of the s-stage Radau IIA method, s = 1 (implicit Euler), 2 or 3. Order 2s − 1 on
// ODEs; on index-3 mechanical systems the positions and velocities lose orders to the constraints
// (measured on the benchmarks: docs/validation.md §2.4).
struct RadauIIA {
  int stages = 0;
  Mat A, A_inv, A_inv2;  // s × s: a_ij, its inverse, the inverse squared
  Vec c;                 // s, c_s = 1
  Vec e, e2;             // s: A⁻¹1 and A⁻²1 (how the stage velocities and accelerations depend on q_n)
  RadauIIA() = default;  // no stages: the tableau of a workspace that runs generalized-α
  explicit RadauIIA(int stages);  // throws std::invalid_argument unless 1 <= stages <= 3
};

// Per-caller storage of the Radau step and its sensitivity: sized once, reused by every step.
struct RadauWorkspace {
  RadauWorkspace(const Model& model, int stages);  // stages = 0: an empty workspace (generalized-α runs)
  RadauIIA scheme;
  std::vector<ModelData> data;  // per stage, at the last evaluated stage values
  Mat Q, V, W, L;               // r × s, r × s, r × s, m × s
  Mat U;                        // n_inputs × s: u at the stage times, the caller's to set before step()
  Vec w1;                       // s: the callers' scratch for radau_step_sensitivity's weights
  Vec q0, v0, vdot0, lambda0;   // the step's start
  Mat S;                        // s(r + m)², iteration matrix, unknowns ordered (Q_1, λ̃_1, …, Q_s, λ̃_s)
  Eigen::PartialPivLU<Mat> lu;
  Vec rhs, dz;                  // s(r + m): the residual, the Newton step
  Mat rhs_p, sol_p;             // s(r + m) × np: the sensitivity system's right-hand side and solution
  std::size_t heap_bytes() const;
};

// One step t → t + h of ws.scheme from s (q, v, and vdot, λ as the predictor's), in place: s.q, s.v, s.vdot, s.lambda
// become the last stage's (t + h). ws.U must hold the inputs at t + c_i h. On success ws.data holds
// the stages' M, g, K_t, C_t, Φ, B at the solution (for radau_step_sensitivity). s.a is not used.
StepReport radau_step(const Model& model, RadauWorkspace& ws, double h, const NewtonSettings& opt, StepState& s);

// Derivative of the last successful radau_step: ds.dq, ds.dv (r × np, the derivative of the step's
// start with respect to the interval's parameters p = (q0, v0, uᵏ, uᵏ⁺¹)) become those of its end.
// w1 (s): the weight of uᵏ⁺¹ in u at each stage time (u = (1 − w1_i) uᵏ + w1_i uᵏ⁺¹). Factors the
// iteration matrix at the solution. Returns false where it is singular or the result is not finite.
bool radau_step_sensitivity(const Model& model, RadauWorkspace& ws, double h, const Eigen::Ref<const Vec>& w1,
                            Sensitivity& ds);

}  // namespace umdms
