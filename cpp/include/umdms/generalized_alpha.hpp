// Generalized-α for the index-3 DAE (Arnold & Brüls 2007), constant step, scaled Newton
// (docs/theory.md §2). State per step: q, v = q̇, v̇ = q̈ (true acceleration), a (pseudo-acceleration), λ.
//
//   (1 − α_m) a_{n+1} + α_m a_n = (1 − α_f) v̇_{n+1} + α_f v̇_n
//   v_{n+1} = v_n + h (1 − γ) a_n + h γ a_{n+1}
//   q_{n+1} = q_n + h v_n + h² (½ − β) a_n + h² β a_{n+1}
//   M v̇ + g + Bᵀλ − A u = 0,  Φ(q) = 0   at t_{n+1}
//
// Newton iterates on q_{n+1}; the dynamic rows are multiplied by βh² and λ̃ = βh² λ is the unknown,
// so the iteration matrix S = [ (1−α_m)/(1−α_f) M + γh C_t + βh² K_t, Bᵀ ; B, 0 ] is O(1). Newton stops
// when |Φ|∞ and |βh² r|∞ / max_i |S_ii| (both lengths) are below NewtonSettings::tol.
#pragma once

#include <Eigen/LU>
#include <string>

#include "umdms/model.hpp"
#include "umdms/newton.hpp"
#include "umdms/step_matrix.hpp"

namespace umdms {

// Chung–Hulbert parameters from the spectral radius at infinite frequency ρ∞ ∈ [0, 1].
struct GeneralizedAlpha {
  double rho_inf, alpha_m, alpha_f, gamma, beta;
  explicit GeneralizedAlpha(double rho_inf);  // throws std::invalid_argument outside [0, 1]
  // Newmark's scheme as a special case: α_m = α_f = 0 (so a = v̇), the given γ and β.
  static GeneralizedAlpha newmark(double gamma, double beta);
};

// The step of shift_start(): Newmark with γ = 1, β = ½, first order (a_{n+1} = v̇(t_{n+1}) + O(h²)).
// With β = ½, q_{n+1} = q_n + h v_n + h²/2 a_{n+1} holds no a_n: the step's a does not depend on the
// start's v̇0, and a stiff mode's a lands at its quasi-static value in that one step.
inline const GeneralizedAlpha kStartStep = GeneralizedAlpha::newmark(1.0, 0.5);

struct StepState {
  Vec q, v, vdot, a, lambda;  // r, r, r, r, m
  double t = 0.0;
};

// Per-caller storage: sized once, reused by every start/step call.
struct GeneralizedAlphaWorkspace {
  explicit GeneralizedAlphaWorkspace(const Model& model);
  ModelData data;
  Mat S;                         // (r + m)², iteration matrix (or the start matrix [M Bᵀ; B 0])
  Eigen::PartialPivLU<Mat> lu;   // factorization of S (of the start matrix after start())
  Vec rhs, sol;                  // r + m
  Vec q_prev, v_prev, vdot_prev, a_prev, lambda_prev;
  Vec zero_r;
  StepState shifted;             // the state at t0 + δ of shift_start()
  Vec u_shifted;                 // s
  SparseStepMatrix sparse;       // S in sparse storage (NewtonSettings::linear_algebra)
  bool sparse_step = false;      // whether the last step() solved with `sparse` (so does its sensitivity)
};

// Whether a partial-pivoting LU is numerically regular: its smallest pivot above 1e-12 of the largest.
// It stands in for rcond() > 1e-13, which costs half a factorization more on the 28 × 28 start matrix
// (5 % of a shooting evaluation); on the test models the pivot ratio is 1–10× the reciprocal
// condition number, and a direction without mass leaves an exactly zero pivot. A 0 × 0 LU is regular.
bool regular(const Eigen::PartialPivLU<Mat>& lu);

struct StepReport {
  bool converged = false;
  int iterations = 0;
  double residual = 0.0;  // the larger of the scaled dynamic residual and |Φ|∞ at exit
};

// Consistent start at s.t from s.q, s.v and u(t0) = u: solves [M Bᵀ; B 0](v̇, λ) = (A u − g, −(∂(Bv)/∂q) v),
// sets a = v̇. Returns false (and leaves s unchanged but for vdot/a/lambda) if [M Bᵀ; B 0] is singular.
// On success ws.lu holds the factorization of the start matrix (reused by the sensitivity start).
bool start(const Model& model, GeneralizedAlphaWorkspace& ws, const Eigen::Ref<const Vec>& u, StepState& s);

// Second-order start of the pseudo-acceleration; call right after a successful start(). The scheme's
// a_n approximates v̇(t_n + δ), δ = (α_m − α_f) h, not v̇(t_n) (Arnold & Brüls 2007), so a = v̇0 is
// O(h) off for ρ∞ < 1. Once per horizon that costs an O(h²) error; in multiple shooting every interval
// starts afresh and the N errors add up to a first-order term in the inputs (at M = 5 the benchmark's
// output error fell 3.1× and 2.7× instead of 4× per halving of h). Sets s.a = v̇ at t0 + δ from one
// implicit step kStartStep of length δ (< 0) with u + δ u_rate: a0 = v̇(t0 + δ) + O(h²). Implicit,
// because an explicit Taylor state (q0 + δ v0 + δ²/2 v̇0) strains a stiff element by δ²/2 times the
// spread of the nodal accelerations, and its forces, O((ω δ)²) too large, wreck a0 wherever ω δ > 1
// (docs/theory.md §2.4); the implicit step keeps stiff modes at their quasi-static values. s.vdot and s.lambda stay
// those of t0; ws.shifted holds the state at t0 + δ and, with `tangent_at_solution`, ws.S and ws.data
// its converged step (for shift_start_sensitivity). δ = 0 (ρ∞ = 1) leaves s as it is. Returns false if
// the step's Newton iteration fails.
StepReport shift_start(const Model& model, GeneralizedAlphaWorkspace& ws, const GeneralizedAlpha& p, double h,
                       const Eigen::Ref<const Vec>& u, const Eigen::Ref<const Vec>& u_rate,
                       const NewtonSettings& newton, StepState& s, bool tangent_at_solution);

// One step t → t + h with u(t + h) = u_next, in place. With `tangent_at_solution`, on success
// ws.S.topLeftCorner(r, r) holds the dynamic block (1−α_m)/(1−α_f) M + γh C_t + βh² K_t and ws.data
// holds M, C_t, B at the converged state, ready for the sensitivity step. The previous state is
// kept in ws.*_prev. opt.linear_algebra picks the LU of S (dense, or sparse: the same iterates to
// rounding); ws.sparse_step records the choice for the sensitivity step.
StepReport step(const Model& model, GeneralizedAlphaWorkspace& ws, const GeneralizedAlpha& p, double h,
                const Eigen::Ref<const Vec>& u_next, const NewtonSettings& opt, StepState& s,
                bool tangent_at_solution);

struct ProjectionReport {
  bool converged = false;
  int iterations = 0;
  double residual = 0.0;
  std::string message;
};

// Mass-orthogonal projection of (q, v) onto Φ = 0, B v = 0 (in place): q minimizes ½ΔqᵀMΔq with
// Φ(q) = 0, then v minimizes ½ΔvᵀMΔv with B v = 0, M at the given q.
ProjectionReport project(const Model& model, GeneralizedAlphaWorkspace& ws, Vec& q, Vec& v,
                         const NewtonSettings& opt);

}  // namespace umdms
