// Direct differentiation of the discrete generalized-α scheme (design.md §3).
//
// Columns are the parameters of one shooting interval, p = (q0, v0, uᵏ, uᵏ⁺¹): np = 2r + 2s, with
// u(t) = w0(t) uᵏ + w1(t) uᵏ⁺¹ linear over the interval (eq. 19). Each step differentiates the
// converged step equations: the unknown d q_{n+1}/dp solves one multi-column system with the
// iteration matrix S factorized at the converged state, the history terms on the right-hand side.
#pragma once

#include "umdms/generalized_alpha.hpp"

namespace umdms {

struct Sensitivity {
  explicit Sensitivity(const Model& model);  // np = 2r + 2s columns
  Mat dq, dv, dvdot, da;  // r × np
  Mat dlambda;            // m × np
  // scratch, sized once
  Mat hist, dvdot0, dv0;  // r × np
  Mat rhs, sol;           // (r + m) × np
  Mat dBvdot_dq;          // m × r
};

// Derivative of start() at t0 (w0 = 1, w1 = 0): seeds dq = [I 0 0 0], dv = [0 I 0 0] and solves the
// differentiated start system with its factorization. Call right after a successful start().
void start_sensitivity(const Model& model, GeneralizedAlphaWorkspace& ws, const StepState& s, Sensitivity& ds);

// Derivative of one converged step(..., factorize_at_solution = true); w0, w1: input weights at t_{n+1}.
void step_sensitivity(const Model& model, GeneralizedAlphaWorkspace& ws, const GeneralizedAlpha& p, double h,
                      double w0, double w1, Sensitivity& ds);

}  // namespace umdms
