// Direct transcription (Bastos, Seifried & Brüls 2013; paper section 9): the generalized-α formulas
// (23–25) and eqs. (1–3) at every time step are equality constraints of one sparse NLP.
//
// K steps of h = (tf − t0)/K. Variables per step n = 0 … K, in this order:
//     z_n = (q_n, v_n, v̇_n, a_n, λ_n, u_n)            4r + m + s values
// Constraints, step by step:
//   n = 0:  Φ(q0) (m), B v0 (m), B v̇0 + (∂(B v)/∂q) v0 (m), r0 (r), a0 − v̇0 (r), y(q0) − y_d(t0) (n_y),
//           and, when ẏ_d(t0) is given, D(q0) v0 − ẏ_d(t0) (n_y)
//   n ≥ 1:  q_n − q_{n−1} − h v_{n−1} − h²(½ − β) a_{n−1} − h²β a_n           (r)   (24)
//           v_n − v_{n−1} − h(1 − γ) a_{n−1} − hγ a_n                          (r)   (23)
//           (1 − α_m) a_n + α_m a_{n−1} − (1 − α_f) v̇_n − α_f v̇_{n−1}          (r)   (25)
//           r_n = M v̇ + g + Bᵀλ − A u                                          (r)   (1)
//           Φ(q_n) (m), y(q_n) − y_d(t_n) (n_y)                                        (2, 3)
// The output rate at t0 is the one output condition that no later step implies: without it the start's
// output velocity is free, and DT finds optima whose output leaves the rest position at 8 mm/s with
// input spikes over the first three steps to absorb it (benchmark, 360 steps, ρ∞ = 0).
// The dynamic rows are forces, unscaled: with the integrator's factor βh² the rows would differ by 1e5
// in scale and MUMPS (run without scaling, see umdms.shooting.DEFAULT_IPOPT_OPTIONS) needs 7 instead of
// 5 iterations at 240 steps.
// The objective is that of the shooting NLP (objective terms on (q, v, u), evaluate_objective in
// shooting.hpp), integrated over the steps by the trapezoidal rule. The Jacobian pattern of the model blocks is found once by evaluating the
// model at random states (a structural zero stays zero at every state).
#pragma once

#include <cstddef>
#include <memory>
#include <mutex>
#include <vector>

#include "umdms/generalized_alpha.hpp"
#include "umdms/radau.hpp"
#include "umdms/shooting.hpp"

namespace umdms {

struct TranscriptionSettings {
  int K = 240;                 // steps of h = (tf − t0) / K
  double t0 = 0.0, tf = 1.0;
  double rho_inf = 0.8;
  Method method = Method::kGeneralizedAlpha;  // or Radau IIA (the layout below the class)
  int stages = 3;
};

// With Method::kRadauIIA the steps are Radau IIA collocation steps (radau.hpp) and, per step n,
//     z_n = (q_n, v_n, u_n, Q_1 … Q_{s−1}, Λ_1 … Λ_s)          (s + 1) r + s m + s_in values,
// the stage values of the step from t_n to t_{n+1} (Q_s = q_{n+1}, Λ_s = λ_{n+1}); the stage block of
// step K belongs to no step and is fixed to zero. Constraints: at n = 0 Φ(q0), B v0, y(q0) − y_d(t0)
// and the output rate row; per step, stage by stage, the dynamic rows (forces at the stage, W and V
// from the stage positions by the collocation conditions) and Φ(Q_i) (i < s), then v_{n+1} − V_s,
// Φ(q_{n+1}), y(q_{n+1}) − y_d(t_{n+1}); last, the zero stage block of step K.

class TranscriptionNLP {
 public:
  // y_d: (K + 1) × n_y; objective terms with b of length K + 1 (or energy terms); ydot_d0: ẏ_d(t0) (n_y) for the output
  // rate condition at t0, or empty for none. Throws std::invalid_argument on bad settings or sizes.
  TranscriptionNLP(std::shared_ptr<const Model> model, const TranscriptionSettings& settings, const Mat& y_d,
                   std::vector<ObjectiveTerm> objective, const Vec& ydot_d0 = Vec());

  // The Jacobian entries of the NLP of K steps (with the output rate row at t0, as solve_dt builds it),
  // from the structure that NLPs of 1 and 2 steps build: every step adds the same blocks.
  static Index jacobian_nonzeros(std::shared_ptr<const Model> model, int K,
                                 const TranscriptionSettings& scheme = TranscriptionSettings());  // its method
  // Heap bytes that constructing the NLP of these settings allocates (the Jacobian structure, y_d and
  // its two evaluation workspaces): what a caller checks against the memory it has.
  static std::size_t memory_bytes(std::shared_ptr<const Model> model, const TranscriptionSettings& settings);

  Index n_variables() const { return nz_ * (K_ + 1); }
  Index n_constraints() const { return n_c_; }
  Index n_nonzeros() const { return static_cast<Index>(rows_.size()); }
  Index variables_per_step() const { return nz_; }  // 4r + m + s (Radau IIA: (s + 1) r + s m + s_in)
  const std::vector<int>& jacobian_rows() const { return rows_; }
  const std::vector<int>& jacobian_cols() const { return cols_; }
  double step() const { return h_; }

  // Constraints c, Jacobian values jac (nnz, when with_jacobian), objective f and gradient at x.
  void evaluate(const Eigen::Ref<const Vec>& x, Eigen::Ref<Vec> c, Eigen::Ref<Vec> jac, double& f,
                Eigen::Ref<Vec> grad, bool with_jacobian);
  double objective(const Eigen::Ref<const Vec>& x, Eigen::Ref<Vec> grad) const;

 private:
  struct Block {  // a model matrix block: its structural nonzeros (i, j)
    std::vector<std::pair<int, int>> nz;
  };
  void find_patterns();
  void build_structure();
  // The Radau IIA constraints (the layout above), with the evaluate() helpers passed in.
  template <class Emit, class BlockFn>
  void evaluate_radau(const Eigen::Ref<const Vec>& x, Eigen::Ref<Vec> c, Emit& emit, BlockFn& block);

  std::shared_ptr<const Model> model_;
  int K_;
  double t0_, h_;
  double dyn_scale_ = 1.0;  // factor of the dynamic rows (see the header comment)
  GeneralizedAlpha p_;
  Mat y_d_;
  Vec ydot_d0_;  // empty: no output rate condition at t0
  std::vector<ObjectiveTerm> objective_;
  Index r_, m_, s_, ny_, nz_, n_c_;
  Block M_, Kt_, Ct_, B_, D_, A_, dBv_, acc_q_, dDv_;  // patterns
  Block MC_, MCK_;        // of M + C_t and M + C_t + K_t (Radau's stage blocks)
  bool radau_ = false;
  RadauIIA tableau_;
  std::vector<int> rows_, cols_;
  ModelData data_, data2_;
  std::mutex busy_;
};

}  // namespace umdms
