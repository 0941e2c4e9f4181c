#include "umdms/shooting.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace umdms {

namespace {
int radau_stages(const ShootingSettings& s) { return s.method == Method::kRadauIIA ? s.stages : 0; }
}  // namespace

void check_objective(const Model& model, const std::vector<ObjectiveTerm>& terms, int last) {
  const Index nx = 2 * model.nq() + model.n_inputs();
  const int n_beams = static_cast<int>(model.description().items<Beam>().size());
  for (std::size_t i = 0; i < terms.size(); ++i) {
    const ObjectiveTerm& t = terms[i];
    const std::string term = "objective term " + std::to_string(i) + ": ";
    if (!std::isfinite(t.weight)) throw std::invalid_argument(term + "weight must be finite");
    if (!t.is_energy()) {
      if (t.a.size() != nx || t.b.size() != last + 1)
        throw std::invalid_argument(term + "a must have length 2r + s = " + std::to_string(nx) + " and b length " +
                                    std::to_string(last + 1) + " (the number of nodes)");
      continue;
    }
    if (t.a.size() != 0 || t.b.size() != 0)
      throw std::invalid_argument(term + "a strain-energy term (beams given) takes no a and b (give them empty)");
    std::vector<bool> seen(static_cast<std::size_t>(n_beams), false);
    for (int k : t.beams) {
      if (k < 0 || k >= n_beams)
        throw std::invalid_argument(term + "beam index " + std::to_string(k) + " is not a beam of the model (it has " +
                                    std::to_string(n_beams) + ")");
      if (seen[k]) throw std::invalid_argument(term + "beam index " + std::to_string(k) + " is given twice");
      seen[k] = true;
    }
  }
}

double evaluate_objective(const Model& model, const std::vector<ObjectiveTerm>& terms, const NodeLayout& layout,
                          double h, const Eigen::Ref<const Vec>& x, Eigen::Ref<Vec> grad) {
  const Index r = model.nq(), s = model.n_inputs();
  const int n = layout.last;
  double f = 0.0;
  for (const ObjectiveTerm& term : terms) {
    for (int k = 0; k <= n; ++k) {
      const double w = term.weight * (term.terminal ? (k == n ? 1.0 : 0.0) : (k == 0 || k == n ? 0.5 * h : h));
      if (w == 0.0) continue;
      const Index oq = k * layout.stride + layout.q;
      if (term.is_energy()) {
        f += w * beam_strain_energy(model, term.beams, x.segment(oq, r), w, grad.segment(oq, r));
        continue;
      }
      const Index ov = k * layout.stride + layout.v, ou = k * layout.stride + layout.u;
      const double e = term.a.head(r).dot(x.segment(oq, r)) + term.a.segment(r, r).dot(x.segment(ov, r)) +
                       term.a.tail(s).dot(x.segment(ou, s)) - term.b[k];
      f += w * e * e;
      grad.segment(oq, r) += (2.0 * w * e) * term.a.head(r);
      grad.segment(ov, r) += (2.0 * w * e) * term.a.segment(r, r);
      grad.segment(ou, s) += (2.0 * w * e) * term.a.tail(s);
    }
  }
  return f;
}

void objective_hessian(const Model& model, const std::vector<ObjectiveTerm>& terms, const NodeLayout& layout,
                       double h, const Eigen::Ref<const Vec>& x, Eigen::Ref<Mat> blocks) {
  const Index r = model.nq(), s = model.n_inputs(), nx = 2 * r + s;
  const int n = layout.last;
  blocks.setZero();
  for (const ObjectiveTerm& term : terms) {
    for (int k = 0; k <= n; ++k) {
      const double w = term.weight * (term.terminal ? (k == n ? 1.0 : 0.0) : (k == 0 || k == n ? 0.5 * h : h));
      if (w == 0.0) continue;
      auto block = blocks.middleRows(k * nx, nx);
      const Index oq = k * layout.stride + layout.q;
      if (term.is_energy()) {
        beam_strain_energy_hessian(model, term.beams, x.segment(oq, r), w, block.topLeftCorner(r, r));
        continue;
      }
      // a is ordered (q, v, u) as the block is
      block.noalias() += (2.0 * w) * term.a * term.a.transpose();
    }
  }
}

ShootingNLP::ShootingNLP(std::shared_ptr<const Model> model, const ShootingSettings& settings, const Mat& y_d,
                         std::vector<ObjectiveTerm> objective)
    : model_(std::move(model)),
      set_(settings),
      y_d_(y_d),
      objective_(std::move(objective)),
      r_(model_->nq()),
      m_(model_->n_constraints()),
      s_(model_->n_inputs()),
      ny_(model_->n_outputs()),
      n_x_(2 * r_ + s_),
      data_(*model_) {
  if (set_.N < 1) throw std::invalid_argument("N must be >= 1");
  if (set_.M < 1) throw std::invalid_argument("M must be >= 1");
  if (set_.threads < 1) throw std::invalid_argument("threads must be >= 1");
  if (set_.method == Method::kRadauIIA && (set_.stages < 1 || set_.stages > 3))
    throw std::invalid_argument("stages must be 1, 2 or 3 (Radau IIA)");
  if (!std::isfinite(set_.t0) || !std::isfinite(set_.tf) || !(set_.tf > set_.t0))
    throw std::invalid_argument("t0 < tf must be finite");
  check_newton(set_.newton);
  if (y_d_.rows() != set_.N + 1 || y_d_.cols() != ny_)
    throw std::invalid_argument("y_d must have shape (N + 1, n_outputs)");
  check_objective(*model_, objective_, set_.N);
  h_s_ = (set_.tf - set_.t0) / set_.N;
  h_ = h_s_ / set_.M;
  integ_.h = h_;
  integ_.scheme = GeneralizedAlpha(set_.rho_inf);
  integ_.newton = set_.newton;
  integ_.method = set_.method;
  integ_.stages = set_.stages;
  n_c_ = 2 * m_ + (set_.N + 1) * ny_ + set_.N * 2 * r_;
  ws_.reserve(set_.N);
  for (int k = 0; k < set_.N; ++k) ws_.emplace_back(*model_, radau_stages(set_));
  q_end_.assign(set_.N, Vec::Zero(r_));
  v_end_.assign(set_.N, Vec::Zero(r_));
  jac_.assign(set_.N, Mat::Zero(2 * r_, 2 * r_ + 2 * s_));
  reports_.resize(set_.N);
  steps_.reserve(set_.N);
  for (int k = 0; k < set_.N; ++k) steps_.emplace_back(*model_, set_.M);
  build_structure();
}

Index ShootingNLP::jacobian_nonzeros(const Model& model, int N) {
  const Index r = model.nq(), m = model.n_constraints(), s = model.n_inputs(), ny = model.n_outputs();
  const Index nx = 2 * r + s, n = N;  // in Index before any product: N may be near 2^31
  return m * r + m * 2 * r + (n + 1) * ny * r + n * (2 * r * nx + 2 * r + 2 * r * s);
}

std::size_t ShootingNLP::memory_bytes(const Model& model, const ShootingSettings& settings) {
  if (settings.method == Method::kRadauIIA && (settings.stages < 1 || settings.stages > 3))
    throw std::invalid_argument("stages must be 1, 2 or 3 (Radau IIA)");
  const std::size_t N = static_cast<std::size_t>(std::max(settings.N, 0));
  const std::size_t r = model.nq(), s = model.n_inputs(), d = sizeof(double);
  const IntegratorWorkspace one(model, radau_stages(settings));
  const std::size_t per_interval = sizeof(IntegratorWorkspace) + heap_bytes(one) + 2 * r * d  // q_end, v_end
                                   + 2 * r * (2 * r + 2 * s) * d + sizeof(IntegrationReport)  // jac_, reports_
                                   + sizeof(StepStates) + step_states_bytes(model, settings.M);  // steps_
  const std::size_t structure = 2 * sizeof(int) * static_cast<std::size_t>(jacobian_nonzeros(model, settings.N));
  return N * per_interval + structure + (N + 1) * model.n_outputs() * d;  // y_d_
}

void ShootingNLP::build_structure() {
  auto dense = [this](Index row0, Index col0, Index nr, Index nc) {  // column-major block
    for (Index j = 0; j < nc; ++j)
      for (Index i = 0; i < nr; ++i) {
        rows_.push_back(static_cast<int>(row0 + i));
        cols_.push_back(static_cast<int>(col0 + j));
      }
  };
  dense(0, 0, m_, r_);       // ∂Φ/∂q⁰
  dense(m_, 0, m_, 2 * r_);  // ∂(B v)/∂(q⁰, v⁰)
  for (int k = 0; k <= set_.N; ++k) {
    const Index row0 = 2 * m_ + k * (ny_ + 2 * r_), col0 = k * n_x_;
    dense(row0, col0, ny_, r_);  // D on qᵏ
    if (k == set_.N) break;
    const Index rc = row0 + ny_;
    dense(rc, col0, 2 * r_, n_x_);  // ∂(q_end, v_end)/∂xᵏ
    for (Index i = 0; i < 2 * r_; ++i) {  // −I on (qᵏ⁺¹, vᵏ⁺¹)
      rows_.push_back(static_cast<int>(rc + i));
      cols_.push_back(static_cast<int>(col0 + n_x_ + i));
    }
    dense(rc, col0 + n_x_ + 2 * r_, 2 * r_, s_);  // ∂(q_end, v_end)/∂uᵏ⁺¹
  }
}

ShootingReport ShootingNLP::integrate_all(const Eigen::Ref<const Vec>& x, bool with_jacobian,
                                          std::vector<StepStates>* steps) {
  const int N = set_.N;
#pragma omp parallel for num_threads(set_.threads) schedule(runtime)
  for (int k = 0; k < N; ++k) {
    const Index o = k * n_x_, o1 = o + n_x_;
    reports_[k] = shooting_interval(*model_, ws_[k], integ_, set_.M, node_time(k), x.segment(o, r_),
                                    x.segment(o + r_, r_), x.segment(o + 2 * r_, s_), x.segment(o1 + 2 * r_, s_),
                                    q_end_[k], v_end_[k], with_jacobian ? &jac_[k] : nullptr,
                                    steps ? &(*steps)[k] : nullptr);
  }
  return summary();
}

ShootingReport ShootingNLP::summary() const {
  const int N = set_.N;
  ShootingReport rep;
  for (int k = 0; k < N; ++k) {
    rep.newton_iterations += reports_[k].newton_iterations;
    if (!reports_[k].ok && rep.failed_interval < 0) {
      rep.failed_interval = k;
      rep.integration = reports_[k];
      rep.message = "interval " + std::to_string(k) + ": " + reports_[k].message;
    }
  }
  rep.ok = rep.failed_interval < 0;
  if (rep.ok) rep.integration = reports_[0];
  return rep;
}

ShootingReport ShootingNLP::evaluate(const Eigen::Ref<const Vec>& x, Eigen::Ref<Vec> c, Eigen::Ref<Vec> jac,
                                     double& f, Eigen::Ref<Vec> grad, bool with_jacobian) {
  std::lock_guard<std::mutex> lock(busy_);
  // The OpenMP schedule is set per call: dynamic balances intervals whose Newton work differs.
#ifdef _OPENMP
  omp_set_schedule(set_.dynamic_schedule ? omp_sched_dynamic : omp_sched_static, set_.dynamic_schedule ? 1 : 0);
#endif
  steps_x_.resize(0);
  ShootingReport rep = integrate_all(x, with_jacobian, &steps_);
  f = objective(x, grad);
  if (!rep.ok) return rep;
  steps_x_ = x;

  const Vec zr = Vec::Zero(r_), zm = Vec::Zero(m_);
  const Index nn = ny_ * r_ + 2 * r_ * n_x_ + 2 * r_ + 2 * r_ * s_;  // Jacobian entries per node k < N
  // c_kin
  {
    umdms::evaluate(*model_, data_, x.head(r_), x.segment(r_, r_), zr, zm, set_.t0, kConstraints | kConstraintRate);
    c.head(m_) = data_.Phi;
    c.segment(m_, m_).noalias() = data_.B * x.segment(r_, r_);
    if (with_jacobian) {
      Eigen::Map<Mat>(jac.data(), m_, r_) = data_.B;
      Eigen::Map<Mat> bv(jac.data() + m_ * r_, m_, 2 * r_);
      bv.leftCols(r_) = data_.dBv_dq;
      bv.rightCols(r_) = data_.B;
    }
  }
  const Index off0 = 3 * m_ * r_;
  for (int k = 0; k <= set_.N; ++k) {
    const Index row0 = 2 * m_ + k * (ny_ + 2 * r_), o = k * n_x_, vo = off0 + k * nn;
    umdms::evaluate(*model_, data_, x.segment(o, r_), zr, zr, zm, node_time(k), kOutputs);
    c.segment(row0, ny_) = data_.y - y_d_.row(k).transpose();
    if (with_jacobian) Eigen::Map<Mat>(jac.data() + vo, ny_, r_) = data_.D;
    if (k == set_.N) break;
    const Index rc = row0 + ny_;
    c.segment(rc, r_) = q_end_[k] - x.segment(o + n_x_, r_);
    c.segment(rc + r_, r_) = v_end_[k] - x.segment(o + n_x_ + r_, r_);
    if (with_jacobian) {
      Index p = vo + ny_ * r_;
      Eigen::Map<Mat>(jac.data() + p, 2 * r_, n_x_) = jac_[k].leftCols(n_x_);
      p += 2 * r_ * n_x_;
      jac.segment(p, 2 * r_).setConstant(-1.0);
      p += 2 * r_;
      Eigen::Map<Mat>(jac.data() + p, 2 * r_, s_) = jac_[k].rightCols(s_);
    }
  }
  return rep;
}

double ShootingNLP::objective(const Eigen::Ref<const Vec>& x, Eigen::Ref<Vec> grad) const {
  grad.setZero();
  return evaluate_objective(*model_, objective_, NodeLayout{n_x_, 0, r_, 2 * r_, set_.N}, h_s_, x, grad);
}

void ShootingNLP::objective_hessian(const Eigen::Ref<const Vec>& x, Eigen::Ref<Mat> blocks) const {
  umdms::objective_hessian(*model_, objective_, NodeLayout{n_x_, 0, r_, 2 * r_, set_.N}, h_s_, x, blocks);
}

ShootingReport ShootingNLP::dense(const Eigen::Ref<const Vec>& x, StepStates& traj) {
  std::lock_guard<std::mutex> lock(busy_);
  const int N = set_.N, M = set_.M;
  ShootingReport rep;
  if (steps_x_.size() == x.size() && steps_x_ == x) {
    rep = summary();  // of that evaluation, which succeeded
  } else {
    steps_x_.resize(0);
#ifdef _OPENMP
    omp_set_schedule(omp_sched_dynamic, 1);
#endif
    rep = integrate_all(x, false, &steps_);
    if (rep.ok) steps_x_ = x;
  }
  const std::vector<StepStates>& steps = steps_;
  traj = StepStates(*model_, N * M);
  for (int k = 0; k < N; ++k) {
    const int cols = (k == N - 1) ? M + 1 : M;  // interior joins take the next node's value
    traj.q.middleCols(k * M, cols) = steps[k].q.leftCols(cols);
    traj.v.middleCols(k * M, cols) = steps[k].v.leftCols(cols);
    traj.vdot.middleCols(k * M, cols) = steps[k].vdot.leftCols(cols);
    traj.lambda.middleCols(k * M, cols) = steps[k].lambda.leftCols(cols);
  }
  return rep;
}

}  // namespace umdms
