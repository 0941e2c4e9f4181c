#include "umdms/transcription.hpp"

#include "umdms/integrator.hpp"

#include <cmath>
#include <stdexcept>

namespace umdms {

TranscriptionNLP::TranscriptionNLP(std::shared_ptr<const Model> model, const TranscriptionSettings& settings,
                                   const Mat& y_d, std::vector<ObjectiveTerm> objective, const Vec& ydot_d0)
    : model_(std::move(model)),
      K_(settings.K),
      t0_(settings.t0),
      p_(settings.rho_inf),
      y_d_(y_d),
      ydot_d0_(ydot_d0),
      objective_(std::move(objective)),
      r_(model_->nq()),
      m_(model_->n_constraints()),
      s_(model_->n_inputs()),
      ny_(model_->n_outputs()),
      nz_(4 * r_ + m_ + s_),
      data_(*model_),
      data2_(*model_) {
  const int K = settings.K;
  if (settings.method == Method::kRadauIIA) {
    if (settings.stages < 1 || settings.stages > 3) throw std::invalid_argument("stages must be 1, 2 or 3 (Radau IIA)");
    radau_ = true;
    tableau_ = RadauIIA(settings.stages);
    nz_ = (settings.stages + 1) * r_ + settings.stages * m_ + s_;
  }
  const double t0 = settings.t0, tf = settings.tf;
  if (K < 1) throw std::invalid_argument("the number of steps must be >= 1");
  if (!std::isfinite(t0) || !std::isfinite(tf) || !(tf > t0)) throw std::invalid_argument("t0 < tf must be finite");
  if (y_d_.rows() != K + 1 || y_d_.cols() != ny_) throw std::invalid_argument("y_d must have shape (K + 1, n_outputs)");
  if (ydot_d0_.size() != 0 && ydot_d0_.size() != ny_)
    throw std::invalid_argument("ydot_d0 must have length n_outputs (or be empty)");
  check_objective(*model_, objective_, K);
  h_ = (tf - t0) / K;
  n_c_ = 3 * m_ + 2 * r_ + ny_ + ydot_d0_.size() + K * (4 * r_ + m_ + ny_);
  if (radau_) {
    const Index st = settings.stages, stage_block = (st - 1) * r_ + st * m_;
    n_c_ = 2 * m_ + ny_ + ydot_d0_.size() + K * (st * r_ + (st - 1) * m_ + r_ + m_ + ny_) + stage_block;
  }
  find_patterns();
  build_structure();
}

Index TranscriptionNLP::jacobian_nonzeros(std::shared_ptr<const Model> model, int K,
                                          const TranscriptionSettings& scheme) {
  const Index ny = model->n_outputs();
  auto count = [&](int steps) {
    TranscriptionSettings s = scheme;
    s.K = steps;
    return TranscriptionNLP(model, s, Mat::Zero(steps + 1, ny), {}, Vec::Zero(ny)).n_nonzeros();
  };
  const Index one = count(1), two = count(2);
  return one + static_cast<Index>(K - 1) * (two - one);
}

std::size_t TranscriptionNLP::memory_bytes(std::shared_ptr<const Model> model, const TranscriptionSettings& settings) {
  const std::size_t nnz = static_cast<std::size_t>(jacobian_nonzeros(model, settings.K, settings));
  const std::size_t y_d = (static_cast<std::size_t>(settings.K) + 1) * (model->n_outputs() + 1) * sizeof(double);
  return 2 * sizeof(int) * nnz + y_d + 2 * heap_bytes(ModelData(*model));
}

void TranscriptionNLP::find_patterns() {
  ModelData sums(*model_);
  structural_sums(*model_, t0_, sums);
  auto pattern = [](const Mat& x, Block& b) {
    for (Index j = 0; j < x.cols(); ++j)
      for (Index i = 0; i < x.rows(); ++i)
        if (x(i, j) != 0.0) b.nz.emplace_back(static_cast<int>(i), static_cast<int>(j));
  };
  pattern(sums.M, M_);
  pattern(sums.Kt, Kt_);
  pattern(sums.Ct, Ct_);
  pattern(sums.B, B_);
  pattern(sums.D, D_);
  pattern(sums.dDv_dq, dDv_);
  pattern(sums.dBv_dq, dBv_);
  pattern(sums.dHv_dq + sums.dBv_dq, acc_q_);
  pattern(model_->input_matrix(), A_);
  pattern(sums.M + sums.Ct, MC_);
  pattern(sums.M + sums.Ct + sums.Kt, MCK_);
}

void TranscriptionNLP::build_structure() {
  // One pass of evaluate() with rows_ empty records the triplets: the values are later written by the
  // same code in the same order, so structure and values cannot drift apart.
  rows_.clear();
  cols_.clear();
  Vec x = Vec::Zero(n_variables()), c = Vec::Zero(n_c_), grad = Vec::Zero(n_variables()), none(0);
  double f = 0.0;
  evaluate(x, c, none, f, grad, false);
}

template <class Emit, class BlockFn>
void TranscriptionNLP::evaluate_radau(const Eigen::Ref<const Vec>& x, Eigen::Ref<Vec> c, Emit& emit, BlockFn& block) {
  const RadauIIA& p = tableau_;
  const int st = p.stages;
  const Index oq = 0, ov = r_, ou = 2 * r_, oQ = 2 * r_ + s_, oL = oQ + (st - 1) * r_;
  const double ds = dyn_scale_, h = h_;
  const Mat& A = model_->input_matrix();
  const Vec zm = Vec::Zero(m_), zr = Vec::Zero(r_);
  auto z = [&](int n, Index off, Index len) { return x.segment(n * nz_ + off, len); };
  auto identity = [&](Index row0, Index col0, Index len, double value) {
    for (Index i = 0; i < len; ++i) emit(row0 + i, col0 + i, value);
  };
  // n = 0: the kinematic conditions and the outputs (the rate row as generalized-α's)
  umdms::evaluate(*model_, data_, z(0, oq, r_), z(0, ov, r_), zr, zm, t0_, kConstraints | kConstraintRate | kOutputs);
  c.segment(0, m_) = data_.Phi;
  block(B_, 0, oq, data_.B, 1.0, false);
  c.segment(m_, m_) = data_.B * z(0, ov, r_);
  block(dBv_, m_, oq, data_.dBv_dq, 1.0, false);
  block(B_, m_, ov, data_.B, 1.0, false);
  Index R = 2 * m_;
  c.segment(R, ny_) = data_.y - y_d_.row(0).transpose();
  block(D_, R, oq, data_.D, 1.0, false);
  R += ny_;
  if (ydot_d0_.size() != 0) {
    c.segment(R, ny_) = data_.D * z(0, ov, r_) - ydot_d0_;
    block(dDv_, R, oq, data_.dDv_dq, 1.0, false);
    block(D_, R, ov, data_.D, 1.0, false);
    R += ny_;
  }
  Mat Q(r_, st), V(r_, st), W(r_, st), M_ij(r_, r_);
  for (int n = 0; n < K_; ++n) {
    const Index cn = n * nz_, c1 = (n + 1) * nz_;
    auto stage_col = [&](int j) { return j < st - 1 ? cn + oQ + j * r_ : c1 + oq; };  // columns of Q_j
    for (int j = 0; j < st - 1; ++j) Q.col(j) = z(n, oQ + j * r_, r_);
    Q.col(st - 1) = z(n + 1, oq, r_);
    const Vec q0 = z(n, oq, r_), v0 = z(n, ov, r_), u0 = z(n, ou, s_), u1 = z(n + 1, ou, s_);
    V = ((Q.colwise() - q0) * p.A_inv.transpose()) / h;
    W = ((V.colwise() - v0) * p.A_inv.transpose()) / h;
    for (int i = 0; i < st; ++i) {
      const auto Li = z(n, oL + i * m_, m_);
      umdms::evaluate(*model_, data_, Q.col(i), V.col(i), W.col(i), Li, t0_ + (n + p.c[i]) * h,
                      kMass | kForces | kTangent | kConstraints);
      const Vec ui = (1.0 - p.c[i]) * u0 + p.c[i] * u1;
      c.segment(R, r_) = ds * (data_.M * W.col(i) + data_.g + data_.B.transpose() * Li - A * ui);
      for (int j = 0; j < st; ++j) {  // ∂/∂Q_j = (A⁻²)_ij M/h² + (A⁻¹)_ij C/h + δ_ij K
        M_ij = (p.A_inv2(i, j) / (h * h)) * data_.M + (p.A_inv(i, j) / h) * data_.Ct;
        if (i == j) M_ij += data_.Kt;
        block(i == j ? MCK_ : MC_, R, stage_col(j), M_ij, ds, false);
      }
      M_ij = (-p.e2[i] / (h * h)) * data_.M - (p.e[i] / h) * data_.Ct;
      block(MC_, R, cn + oq, M_ij, ds, false);
      block(M_, R, cn + ov, data_.M, -ds * p.e[i] / h, false);
      block(B_, R, cn + oL + i * m_, data_.B, ds, true);
      block(A_, R, cn + ou, A, -ds * (1.0 - p.c[i]), false);
      block(A_, R, c1 + ou, A, -ds * p.c[i], false);
      R += r_;
      if (i < st - 1) {
        c.segment(R, m_) = data_.Phi;
        block(B_, R, stage_col(i), data_.B, 1.0, false);
        R += m_;
      }
    }
    // v_{n+1} = V_s = Σ_j (A⁻¹)_sj (Q_j − q_n) / h
    c.segment(R, r_) = z(n + 1, ov, r_) - V.col(st - 1);
    identity(R, c1 + ov, r_, 1.0);
    for (int j = 0; j < st; ++j) identity(R, stage_col(j), r_, -p.A_inv(st - 1, j) / h);
    identity(R, cn + oq, r_, p.e[st - 1] / h);
    R += r_;
    umdms::evaluate(*model_, data_, Q.col(st - 1), zr, zr, zm, t0_ + (n + 1) * h, kConstraints | kOutputs);
    c.segment(R, m_) = data_.Phi;
    block(B_, R, c1 + oq, data_.B, 1.0, false);
    R += m_;
    c.segment(R, ny_) = data_.y - y_d_.row(n + 1).transpose();
    block(D_, R, c1 + oq, data_.D, 1.0, false);
    R += ny_;
  }
  const Index stage_block = (st - 1) * r_ + st * m_;  // step K's, fixed to zero
  c.segment(R, stage_block) = z(K_, oQ, stage_block);
  identity(R, K_ * nz_ + oQ, stage_block, 1.0);
  if (R + stage_block != n_c_) throw std::logic_error("Radau transcription: the rows written differ from n_c");
}

void TranscriptionNLP::evaluate(const Eigen::Ref<const Vec>& x, Eigen::Ref<Vec> c, Eigen::Ref<Vec> jac, double& f,
                                Eigen::Ref<Vec> grad, bool with_jacobian) {
  std::lock_guard<std::mutex> lock(busy_);
  const bool structure = rows_.empty();
  Index p = 0;  // next Jacobian value
  auto emit = [&](Index row, Index col, double value) {
    if (structure) {
      rows_.push_back(static_cast<int>(row));
      cols_.push_back(static_cast<int>(col));
    } else if (with_jacobian) {
      jac[p++] = value;
    }
  };
  auto block = [&](const Block& b, Index row0, Index col0, const Mat& values, double scale, bool transpose) {
    for (const auto& ij : b.nz) {
      const int i = transpose ? ij.second : ij.first, j = transpose ? ij.first : ij.second;
      emit(row0 + i, col0 + j, scale * values(ij.first, ij.second));
    }
  };
  auto diagonal = [&](Index row0, Index col0, double value) {
    for (Index i = 0; i < r_; ++i) emit(row0 + i, col0 + i, value);
  };
  const Index oq = 0, ov = r_, ovd = 2 * r_, oa = 3 * r_, ol = 4 * r_, ou = 4 * r_ + m_;
  const double bh2 = p_.beta * h_ * h_;
  const double ds = dyn_scale_;  // scale of the dynamic rows
  const Mat& A = model_->input_matrix();
  auto z = [&](int n, Index off, Index len) { return x.segment(n * nz_ + off, len); };

  f = objective(x, grad);
  if (radau_) {
    evaluate_radau(x, c, emit, block);
    return;
  }

  // n = 0
  {
    const Vec q0 = z(0, oq, r_), v0 = z(0, ov, r_), vd0 = z(0, ovd, r_);
    umdms::evaluate(*model_, data2_, q0, vd0, z(0, oa, r_), z(0, ol, m_), t0_, kConstraintRate);  // ∂(B v̇0)/∂q
    umdms::evaluate(*model_, data_, q0, v0, vd0, z(0, ol, m_), t0_, kAll);
    c.segment(0, m_) = data_.Phi;
    block(B_, 0, oq, data_.B, 1.0, false);
    c.segment(m_, m_) = data_.B * v0;
    block(dBv_, m_, oq, data_.dBv_dq, 1.0, false);
    block(B_, m_, ov, data_.B, 1.0, false);
    c.segment(2 * m_, m_) = data_.B * vd0 + data_.dBv_dq * v0;
    const Mat acc_q = data2_.dBv_dq + data_.dHv_dq;
    block(acc_q_, 2 * m_, oq, acc_q, 1.0, false);
    block(dBv_, 2 * m_, ov, data_.dBv_dq, 2.0, false);
    block(B_, 2 * m_, ovd, data_.B, 1.0, false);
    const Index rd = 3 * m_;
    c.segment(rd, r_) = ds * (data_.M * vd0 + data_.g + data_.B.transpose() * z(0, ol, m_) - A * z(0, ou, s_));
    block(Kt_, rd, oq, data_.Kt, ds, false);
    block(Ct_, rd, ov, data_.Ct, ds, false);
    block(M_, rd, ovd, data_.M, ds, false);
    block(B_, rd, ol, data_.B, ds, true);
    block(A_, rd, ou, A, -ds, false);
    const Index ra = rd + r_;
    c.segment(ra, r_) = z(0, oa, r_) - vd0;
    diagonal(ra, oa, 1.0);
    diagonal(ra, ovd, -1.0);
    const Index ry = ra + r_;
    c.segment(ry, ny_) = data_.y - y_d_.row(0).transpose();
    block(D_, ry, oq, data_.D, 1.0, false);
    if (ydot_d0_.size() != 0) {
      const Index ryd = ry + ny_;
      c.segment(ryd, ny_) = data_.D * v0 - ydot_d0_;
      block(dDv_, ryd, oq, data_.dDv_dq, 1.0, false);
      block(D_, ryd, ov, data_.D, 1.0, false);
    }
  }
  const Index n0 = 3 * m_ + 2 * r_ + ny_ + ydot_d0_.size();
  for (int n = 1; n <= K_; ++n) {
    const Index R = n0 + (n - 1) * (4 * r_ + m_ + ny_), cn = n * nz_, cp = (n - 1) * nz_;
    c.segment(R, r_) = z(n, oq, r_) - z(n - 1, oq, r_) - h_ * z(n - 1, ov, r_) -
                       (h_ * h_ * (0.5 - p_.beta)) * z(n - 1, oa, r_) - bh2 * z(n, oa, r_);
    diagonal(R, cp + oq, -1.0);
    diagonal(R, cp + ov, -h_);
    diagonal(R, cp + oa, -h_ * h_ * (0.5 - p_.beta));
    diagonal(R, cn + oq, 1.0);
    diagonal(R, cn + oa, -bh2);
    const Index Rv = R + r_;
    c.segment(Rv, r_) = z(n, ov, r_) - z(n - 1, ov, r_) - (h_ * (1.0 - p_.gamma)) * z(n - 1, oa, r_) -
                        (h_ * p_.gamma) * z(n, oa, r_);
    diagonal(Rv, cp + ov, -1.0);
    diagonal(Rv, cp + oa, -h_ * (1.0 - p_.gamma));
    diagonal(Rv, cn + ov, 1.0);
    diagonal(Rv, cn + oa, -h_ * p_.gamma);
    const Index Ra = Rv + r_;
    c.segment(Ra, r_) = (1.0 - p_.alpha_m) * z(n, oa, r_) + p_.alpha_m * z(n - 1, oa, r_) -
                        (1.0 - p_.alpha_f) * z(n, ovd, r_) - p_.alpha_f * z(n - 1, ovd, r_);
    diagonal(Ra, cp + ovd, -p_.alpha_f);
    diagonal(Ra, cp + oa, p_.alpha_m);
    diagonal(Ra, cn + ovd, -(1.0 - p_.alpha_f));
    diagonal(Ra, cn + oa, 1.0 - p_.alpha_m);
    const Index Rd = Ra + r_;
    umdms::evaluate(*model_, data_, z(n, oq, r_), z(n, ov, r_), z(n, ovd, r_), z(n, ol, m_), t0_ + n * h_,
             kMass | kForces | kTangent | kConstraints | kOutputs);
    c.segment(Rd, r_) = ds * (data_.M * z(n, ovd, r_) + data_.g + data_.B.transpose() * z(n, ol, m_) -
                               A * z(n, ou, s_));
    block(Kt_, Rd, cn + oq, data_.Kt, ds, false);
    block(Ct_, Rd, cn + ov, data_.Ct, ds, false);
    block(M_, Rd, cn + ovd, data_.M, ds, false);
    block(B_, Rd, cn + ol, data_.B, ds, true);
    block(A_, Rd, cn + ou, A, -ds, false);
    const Index Rp = Rd + r_;
    c.segment(Rp, m_) = data_.Phi;
    block(B_, Rp, cn + oq, data_.B, 1.0, false);
    const Index Ry = Rp + m_;
    c.segment(Ry, ny_) = data_.y - y_d_.row(n).transpose();
    block(D_, Ry, cn + oq, data_.D, 1.0, false);
  }
}

double TranscriptionNLP::objective(const Eigen::Ref<const Vec>& x, Eigen::Ref<Vec> grad) const {
  grad.setZero();
  const Index ou = radau_ ? 2 * r_ : 4 * r_ + m_;
  return evaluate_objective(*model_, objective_, NodeLayout{nz_, 0, r_, ou, K_}, h_, x, grad);
}

}  // namespace umdms
