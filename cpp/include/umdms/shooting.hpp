// Direct multiple shooting NLP (paper sections 3 and 6, docs/theory.md §4).
//
// N intervals of M steps (generalized-α, or Radau IIA: ShootingSettings::method), h = (tf − t0)/(N M). Variables x = (x⁰, …, x^N) with
// xᵏ = (q0ᵏ, v0ᵏ, uᵏ), n = (N + 1)(2r + s). Constraints in the order of eq. (15):
//
//     c_kin  = (Φ(q0⁰), B(q0⁰) v0⁰)                                     2m rows      (13)
//     c_trᵏ  = y(q0ᵏ) − y_d(tᵏ)                     k = 0 … N             n_y rows     (14)
//     c_contᵏ = (q_end(xᵏ, uᵏ⁺¹) − q0ᵏ⁺¹, v_end(xᵏ, uᵏ⁺¹) − v0ᵏ⁺¹)  k < N  2r rows      (12)
//
// laid out as c_kin, then per node k: c_trᵏ followed (k < N) by c_contᵏ. The Jacobian structure is
// fixed at construction (triplets); evaluate() writes values in that order. The objective is a sum
// of terms, each a function of the node variables (a squared linear function, or the strain energy of
// a group of beam elements), integrated over the nodes by the trapezoidal rule, plus terminal terms
// at node N (evaluate_objective, shared with the transcription NLP).
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "umdms/integrator.hpp"

namespace umdms {

// One objective term: weight · Σ_k ω_k φ(xᵏ), ω_k the trapezoidal weights h (½ h at the ends) for a
// running term, ω_n = 1 at the last node and ω_k = 0 otherwise for a terminal term, with
//     φ(xᵏ) = (aᵀ (qᵏ, vᵏ, uᵏ) − b_k)²               a squared linear function (beams empty), or
//     φ(xᵏ) = U(qᵏ) = Σ_{e ∈ beams} U_e(qᵏ)          the elastic strain energy of the beam elements
//                                                    `beams` (beam_strain_energy, model.hpp).
struct ObjectiveTerm {
  Vec a;                   // 2r + s: the linear function of (q, v, u) at a node; empty for an energy term
  Vec b;                   // n + 1: its target value at each node; empty for an energy term
  double weight = 1.0;
  bool terminal = false;
  std::vector<int> beams;  // non-empty: an energy term of these beams (indices into items<Beam>(), distinct)
  bool is_energy() const { return !beams.empty(); }
};

// Where the (q, v, u) of node k lie in the NLP's variables: q at k·stride + q, v at k·stride + v, u at
// k·stride + u; nodes 0 … last.
struct NodeLayout {
  Index stride = 0, q = 0, v = 0, u = 0;
  int last = 0;
};

// Throws std::invalid_argument, naming the term and the reason, unless every term fits `model` and
// nodes 0 … last: a of length 2r + s and b of length last + 1, or, for an energy term, a and b empty and
// beams distinct indices of beam elements of the model.
void check_objective(const Model& model, const std::vector<ObjectiveTerm>& terms, int last);

// Σ_terms weight Σ_k ω_k φ(xᵏ) at x, with node step h (the spacing of the quadrature nodes); adds its
// gradient to grad (the length of x). The one place that evaluates objective terms: both NLPs call it.
double evaluate_objective(const Model& model, const std::vector<ObjectiveTerm>& terms, const NodeLayout& layout,
                          double h, const Eigen::Ref<const Vec>& x, Eigen::Ref<Vec> grad);

// The Gauss–Newton Hessian of the same sum, node by node: blocks (n_x × n_x each, n_x = 2r + s) gets
// weight ω_k (2 a aᵀ) for a squared linear term (exact) and weight ω_k ∂²U/∂q² without the stress
// term (beam_strain_energy_hessian) for an energy term, in node k's block k·n_x … (k+1)·n_x − 1
// (rows); blocks has (last + 1)·n_x rows and n_x columns and is overwritten. The objective couples no
// two nodes, so this is its whole Hessian up to the beams' stress terms.
void objective_hessian(const Model& model, const std::vector<ObjectiveTerm>& terms, const NodeLayout& layout,
                       double h, const Eigen::Ref<const Vec>& x, Eigen::Ref<Mat> blocks);

struct ShootingSettings {
  int N = 80, M = 5;
  double t0 = 0.0, tf = 1.0;
  double rho_inf = 0.8;
  NewtonSettings newton;
  int threads = 1;
  bool dynamic_schedule = true;  // OpenMP schedule of the interval loop
  Method method = Method::kGeneralizedAlpha;  // the steps' scheme (integrator.hpp); rho_inf is generalized-α's
  int stages = 3;                             // Radau IIA's
};

struct ShootingReport {
  bool ok = false;
  int failed_interval = -1;
  IntegrationReport integration;  // of the failed interval, or of interval 0
  int newton_iterations = 0;      // over all intervals and steps
  std::string message;
};

class ShootingNLP {
 public:
  // y_d: (N + 1) × n_y desired outputs at the node times. Throws std::invalid_argument on bad sizes.
  ShootingNLP(std::shared_ptr<const Model> model, const ShootingSettings& settings, const Mat& y_d,
              std::vector<ObjectiveTerm> objective);

  // Heap bytes that constructing this NLP allocates (workspaces, end states and their Jacobians, the
  // stored steps, the Jacobian structure), computed from one workspace built for `model`, before any
  // of the N are: what a caller checks against the memory it has. dense() allocates
  // step_states_bytes(model, N M) more; the NLP solver's own arrays are the caller's.
  static std::size_t memory_bytes(const Model& model, const ShootingSettings& settings);
  static Index jacobian_nonzeros(const Model& model, int N);  // the exact count build_structure() makes

  Index n_variables() const { return n_x_ * (set_.N + 1); }
  Index n_constraints() const { return n_c_; }
  Index n_nonzeros() const { return static_cast<Index>(rows_.size()); }
  const std::vector<int>& jacobian_rows() const { return rows_; }
  const std::vector<int>& jacobian_cols() const { return cols_; }
  const ShootingSettings& settings() const { return set_; }
  double node_time(int k) const { return set_.t0 + k * h_s_; }
  double step() const { return h_; }

  // At x (n): constraints c (n_c), Jacobian values jac (nnz, when with_jacobian), objective f and its
  // gradient grad (n). The N interval integrations run in parallel, each in its own workspace.
  // Calls on one object from several threads are serialized (the workspaces are the object's).
  ShootingReport evaluate(const Eigen::Ref<const Vec>& x, Eigen::Ref<Vec> c, Eigen::Ref<Vec> jac, double& f,
                          Eigen::Ref<Vec> grad, bool with_jacobian);

  // Objective and gradient only (no integration).
  double objective(const Eigen::Ref<const Vec>& x, Eigen::Ref<Vec> grad) const;
  // The objective's node blocks of its Gauss–Newton Hessian at x ((N + 1)·(2r + s) × (2r + s),
  // objective_hessian).
  void objective_hessian(const Eigen::Ref<const Vec>& x, Eigen::Ref<Mat> blocks) const;

  // Every step of every interval from the node values of x: traj gets N·M + 1 columns. At an interior
  // join the column holds the next node's value (the start of the next interval), not the integrated end
  // state of the previous one; the two differ by the continuity defect, zero at a converged solution.
  // At the x of the last successful evaluate() the steps it integrated are reused (the same numbers:
  // the sensitivities do not touch the state), so the NLP solver's final evaluation pays for the replay.
  ShootingReport dense(const Eigen::Ref<const Vec>& x, StepStates& traj);

 private:
  ShootingReport integrate_all(const Eigen::Ref<const Vec>& x, bool with_jacobian, std::vector<StepStates>* steps);
  ShootingReport summary() const;  // of reports_, the last integrate_all's per-interval reports
  void build_structure();

  std::shared_ptr<const Model> model_;
  ShootingSettings set_;
  IntegrationSettings integ_;
  Mat y_d_;
  std::vector<ObjectiveTerm> objective_;
  Index r_, m_, s_, ny_, n_x_, n_c_;
  double h_s_, h_;
  std::vector<int> rows_, cols_;
  // Per interval, allocated once: workspace, end state and its Jacobian, report.
  std::vector<IntegratorWorkspace> ws_;
  std::vector<Vec> q_end_, v_end_;
  std::vector<Mat> jac_;
  std::vector<IntegrationReport> reports_;
  std::vector<StepStates> steps_;  // every step of each interval at steps_x_
  Vec steps_x_;                    // the x steps_ belong to; empty when none
  ModelData data_;  // for c_kin and the last node's c_tr
  std::mutex busy_;
};

}  // namespace umdms
