#include "umdms/equality_kkt.hpp"
#include "twisted.hpp"

#include <algorithm>
#include <cmath>
#include <array>
#include <stdexcept>

namespace umdms {

std::size_t EqualityKKT::factor_bytes(Index groups, Index rows, Index dense_columns, Index panel_rows) {
  const std::size_t g = static_cast<std::size_t>(std::max<Index>(groups, 0));
  const std::size_t r = static_cast<std::size_t>(std::max<Index>(rows, 0));
  const std::size_t c = static_cast<std::size_t>(std::max<Index>(dense_columns, 0));
  const std::size_t p = static_cast<std::size_t>(std::max<Index>(panel_rows, 0));
  const std::size_t cholesky = 2 * r * r;     // A and off of one BlockFactor
  const std::size_t qr = p * r + r * r + r;  // the panel, R to the neighbour, the Householder scalars
  return g * (r * c + cholesky + qr) * sizeof(double);
}

EqualityKKT::EqualityKKT(Index m, Index n, const std::vector<int>& rows, const std::vector<int>& cols, int threads)
    : m_(m), n_(n), nnz_(static_cast<Index>(rows.size())), threads_(threads) {
  if (m < 1 || n < 1 || m > n) throw std::invalid_argument("EqualityKKT needs 1 <= m <= n");
  if (threads < 1) throw std::invalid_argument("threads must be >= 1");
  if (rows.size() != cols.size()) throw std::invalid_argument("rows and cols must have the same length");
  std::vector<Index> rmax(n, -1), reach(m, -1);
  // The triplets by row, as one array with row offsets (a counting sort; a vector per row spent most
  // of the constructor in its reallocations).
  std::vector<Index> row_start(static_cast<std::size_t>(m) + 1, 0);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    if (rows[k] < 0 || rows[k] >= m || cols[k] < 0 || cols[k] >= n)
      throw std::invalid_argument("a Jacobian triplet lies outside the m x n matrix");
    rmax[cols[k]] = std::max<Index>(rmax[cols[k]], rows[k]);
    ++row_start[rows[k] + 1];
  }
  for (Index i = 0; i < m; ++i) row_start[i + 1] += row_start[i];
  std::vector<int> by_row(rows.size());
  {
    std::vector<Index> next(row_start.begin(), row_start.end() - 1);
    for (std::size_t k = 0; k < rows.size(); ++k) by_row[next[rows[k]]++] = static_cast<int>(k);
  }
  auto of_row = [&](Index i) {  // the triplet indices of row i
    return std::pair<const int*, const int*>(by_row.data() + row_start[i], by_row.data() + row_start[i + 1]);
  };
  for (Index i = 0; i < m; ++i) {
    const auto [b, e] = of_row(i);
    if (b == e) throw std::invalid_argument("the Jacobian has a row without entries (rank-deficient)");
    for (const int* k = b; k != e; ++k) reach[i] = std::max(reach[i], rmax[cols[*k]]);
  }
  // Groups: the next one ends after the last row that couples with anything before it.
  std::vector<std::array<Index, 3>> entries;  // (column, local row, triplet) of one group
  for (Index begin = 0, end = 1, furthest = -1; begin < m;) {
    for (Index i = begin; i < end; ++i) furthest = std::max(furthest, reach[i]);
    Group& g = groups_.emplace_back();
    g.row0 = begin;
    g.rows = end - begin;
    // The group's entries by column (a counting sort: rows stay in order within a column).
    Index c0 = n, c1 = -1;
    const int* first = by_row.data() + row_start[begin];
    const int* last = by_row.data() + row_start[end];
    for (const int* k = first; k != last; ++k) {
      c0 = std::min<Index>(c0, cols[*k]);
      c1 = std::max<Index>(c1, cols[*k]);
    }
    std::vector<Index> start(static_cast<std::size_t>(c1 - c0 + 2), 0);
    for (const int* k = first; k != last; ++k) ++start[cols[*k] - c0 + 1];
    for (std::size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
    entries.resize(static_cast<std::size_t>(start.back()));
    g.to_dense.reserve(entries.size());
    for (Index i = begin; i < end; ++i) {
      const auto [b, e] = of_row(i);
      for (const int* k = b; k != e; ++k) entries[start[cols[*k] - c0]++] = {cols[*k], i - begin, *k};
    }
    for (std::size_t a = 0; a < entries.size();) {  // one column at a time
      std::size_t b = a;
      bool several_rows = false;
      while (b < entries.size() && entries[b][0] == entries[a][0]) several_rows |= entries[b++][1] != entries[a][1];
      const Index c = entries[a][0];
      if (several_rows) {
        const Index p = static_cast<Index>(g.dense_cols.size());
        g.dense_cols.push_back(c);
        for (std::size_t e = a; e < b; ++e)
          g.to_dense.emplace_back(static_cast<int>(entries[e][2]), entries[e][1] + p * g.rows);
      } else {
        const Index p = static_cast<Index>(g.singles.size());
        g.singles.push_back({entries[a][1], c, 0.0});
        for (std::size_t e = a; e < b; ++e) g.to_single.emplace_back(static_cast<int>(entries[e][2]), p);
      }
      a = b;
    }
    g.D = Mat::Zero(g.rows, static_cast<Index>(g.dense_cols.size()));
    begin = end;
    end = std::min(m, std::max(furthest + 1, begin + 1));
  }
  // The columns each group shares with the next, by kind: merge the two sorted column lists.
  std::vector<std::pair<Index, Index>> g_cols, h_cols;  // (column, position; singles as −1 − index)
  auto columns = [](const Group& g, std::vector<std::pair<Index, Index>>& out) {
    out.clear();
    for (std::size_t p = 0; p < g.dense_cols.size(); ++p) out.emplace_back(g.dense_cols[p], static_cast<Index>(p));
    for (std::size_t p = 0; p < g.singles.size(); ++p) out.emplace_back(g.singles[p].col, -1 - static_cast<Index>(p));
    std::sort(out.begin(), out.end());
  };
  for (std::size_t j = 0; j + 1 < groups_.size(); ++j) {
    Group& g = groups_[j];
    columns(g, g_cols);
    columns(groups_[j + 1], h_cols);
    for (std::size_t a = 0, b = 0; a < g_cols.size() && b < h_cols.size();) {
      if (g_cols[a].first < h_cols[b].first) { ++a; continue; }
      if (h_cols[b].first < g_cols[a].first) { ++b; continue; }
      const Index p = g_cols[a++].second, q = h_cols[b++].second;
      if (p >= 0 && q >= 0) {
        g.dd_g.push_back(p);
        g.dd_h.push_back(q);
      } else if (p >= 0) {
        g.ds.emplace_back(p, -1 - q);
      } else if (q >= 0) {
        g.sd.emplace_back(-1 - p, q);
      } else {
        g.ss.emplace_back(-1 - p, -1 - q);
      }
    }
  }
  d_.setOnes(m);
  build_panels();
}

std::vector<EqualityKKT::Index> EqualityKKT::group_sizes() const {
  std::vector<Index> s;
  for (const Group& g : groups_) s.push_back(g.rows);
  return s;
}

EqualityKKT::Index EqualityKKT::max_dense_columns() const {
  Index w = 0;
  for (const Group& g : groups_) w = std::max(w, g.D.cols());
  return w;
}

// Per group, independent of the others (parallel): D (J's rows scaled to unit norm) and d.
bool EqualityKKT::assemble(const double* values) {
  const Index n_groups = static_cast<Index>(groups_.size());
  bool ok = true;
#if defined(UMDMS_HAVE_OPENMP)
#pragma omp parallel for num_threads(threads_) schedule(static) reduction(&& : ok)
#endif
  for (Index j = 0; j < n_groups; ++j) {
    Group& g = groups_[j];
    g.D.setZero();
    for (Single& s : g.singles) s.value = 0.0;
    double* D = g.D.data();
    for (const auto& [k, offset] : g.to_dense) D[offset] += values[k];
    for (const auto& [k, p] : g.to_single) g.singles[p].value += values[k];
    Vec norm2 = g.D.rowwise().squaredNorm();
    for (const Single& s : g.singles) norm2[s.row] += s.value * s.value;
    if (!(norm2.minCoeff() > 0.0) || !norm2.allFinite()) {
      ok = false;
      continue;
    }
    const Vec scale = norm2.cwiseSqrt().cwiseInverse();
    d_.segment(g.row0, g.rows) = scale;
    g.D = scale.asDiagonal() * g.D;
    for (Single& s : g.singles) s.value *= scale[s.row];
  }
  return ok;
}

bool EqualityKKT::factor_cholesky(double min_allowed) {
  auto& F = factor_;
  F.resize(groups_.size());
  const Index n_groups = static_cast<Index>(groups_.size());
  // S's blocks, per group independent of the others (parallel).
#if defined(UMDMS_HAVE_OPENMP)
#pragma omp parallel for num_threads(threads_) schedule(static)
#endif
  for (Index j = 0; j < n_groups; ++j) {
    const Group& g = groups_[j];
    BlockFactor& f = F[j];
    const Mat& D = g.D;
    f.A.setZero(g.rows, g.rows);
    f.A.template selfadjointView<Eigen::Lower>().rankUpdate(D);
    for (const Single& s : g.singles) f.A(s.row, s.row) += s.value * s.value;
    if (j + 1 == n_groups) continue;
    const Group& h = groups_[j + 1];
    const Mat& Dh = h.D;
    f.off.setZero(h.rows, g.rows);
    if (!g.dd_g.empty()) f.off.noalias() += Dh(Eigen::all, g.dd_h) * D(Eigen::all, g.dd_g).transpose();
    for (const auto& [p, q] : g.sd) f.off.col(g.singles[p].row) += g.singles[p].value * Dh.col(q);
    for (const auto& [p, q] : g.ds) f.off.row(h.singles[q].row) += h.singles[q].value * D.col(p).transpose();
    for (const auto& [p, q] : g.ss) f.off(h.singles[q].row, g.singles[p].row) += h.singles[q].value * g.singles[p].value;
  }
  // The twisted block Cholesky (see the header): the chain above mid top-down, the one below it
  // bottom-up, one thread each, then mid. Each chain keeps its own smallest pivot.
  const Index mid = n_groups / 2;
  bool ok_upper = true, ok_lower = true;
  double pivot_upper = 1.0, pivot_lower = 1.0;
  auto pivot = [&](BlockFactor& f, double& p) {  // A's lower triangle becomes L, in place
    Eigen::LLT<Eigen::Ref<Mat>> llt(f.A);
    if (llt.info() != Eigen::Success) return false;
    p = std::min(p, static_cast<double>(f.A.diagonal().minCoeff()));
    return p > min_allowed;
  };
  twisted::towards_middle(n_groups, mid, threads_, [&](Index j, Index step) {
    if (step > 0 && ok_upper) {  // off_j becomes off_j L_j⁻ᵀ
      if (j > 0) F[j].A.template selfadjointView<Eigen::Lower>().rankUpdate(F[j - 1].off, -1.0);
      if ((ok_upper = pivot(F[j], pivot_upper)))
        F[j].A.template triangularView<Eigen::Lower>().adjoint().template solveInPlace<Eigen::OnTheRight>(F[j].off);
    } else if (step < 0 && ok_lower) {  // off_{j−1} becomes L_j⁻¹ off_{j−1}
      if (j + 1 < n_groups)
        F[j].A.template selfadjointView<Eigen::Lower>().rankUpdate(F[j].off.transpose(), -1.0);
      if ((ok_lower = pivot(F[j], pivot_lower))) F[j].A.template triangularView<Eigen::Lower>().solveInPlace(F[j - 1].off);
    }
  });  // the middle group below, once both chains succeeded
  min_pivot_ = std::min(pivot_upper, pivot_lower);
  if (!ok_upper || !ok_lower) return false;
  BlockFactor& f = F[mid];
  if (mid > 0) f.A.template selfadjointView<Eigen::Lower>().rankUpdate(F[mid - 1].off, -1.0);
  if (mid + 1 < n_groups) f.A.template selfadjointView<Eigen::Lower>().rankUpdate(f.off.transpose(), -1.0);
  const bool ok = pivot(f, min_pivot_);
  return ok;
}

bool EqualityKKT::factorize(const double* values) {
  factored_ = false;
  min_pivot_ = 0.0;
  if (!assemble(values)) return false;
  // S has a unit diagonal, so a pivot p means cond(S) ≥ 1/p², and a refinement step on its Cholesky
  // gains about −log10(ε/p²) digits. Alone, the Cholesky is refused at p = 1e-8 (cond 1e16: no digit
  // left); with the QR beside it, at p = 1e-6, where refinement would need four steps or more to reach
  // 1e-12 and each costs about what the QR costs beyond the Cholesky. Above that, whether the Cholesky
  // suffices is for the refinement of solve() to find out (upgrade_to_qr). The QR is refused at
  // |R_ii| < kQRFloor.
  const bool cholesky = mode_ == Factorization::kCholesky || (mode_ == Factorization::kAutomatic && !prefer_qr_);
  orthogonal_ = false;
  if (!cholesky || !factor_cholesky(mode_ == Factorization::kCholesky ? 1e-8 : 1e-6)) {
    if (mode_ == Factorization::kCholesky) return false;
    orthogonal_ = prefer_qr_ = true;  // the next J (little changed) would be refused alike
    if (!factor_qr(kQRFloor)) return false;
  }
  factored_ = true;
  W_.resize(n_, 0);
  C_inv_.resize(0, 0);
  sigma_ = 1.0;
  return true;
}

bool EqualityKKT::upgrade_to_qr() {
  if (orthogonal_ || mode_ != Factorization::kAutomatic) return false;
  const double pivot = min_pivot_;
  if (!factor_qr(kQRFloor)) {  // keep the Cholesky factor
    min_pivot_ = pivot;
    return false;
  }
  orthogonal_ = prefer_qr_ = true;
  woodbury();  // K0⁻¹ [W; 0] again, with the new factor
  return true;
}

// f(j) for every group, in parallel: for loops where group j writes only its own rows.
template <class F>
void EqualityKKT::for_each_group(F&& f) const {
  const Index n_groups = static_cast<Index>(groups_.size());
#if defined(UMDMS_HAVE_OPENMP)
#pragma omp parallel for num_threads(threads_) schedule(static) if (n_groups >= 8)
#endif
  for (Index j = 0; j < n_groups; ++j) f(j);
}

// f(j) for the even groups, then for the odd ones, each half in parallel: for loops that add into
// J's columns. A column lies in at most two consecutive groups, so groups of one parity share none;
// each column gets its two terms in the same order for any thread count.
template <class F>
void EqualityKKT::for_each_group_by_parity(F&& f) const {
  const Index n_groups = static_cast<Index>(groups_.size());
  for (Index parity = 0; parity < 2; ++parity) {
#if defined(UMDMS_HAVE_OPENMP)
#pragma omp parallel for num_threads(threads_) schedule(static) if (n_groups >= 16)
#endif
    for (Index j = parity; j < n_groups; j += 2) f(j);
  }
}

EqualityKKT::Mat EqualityKKT::scaled_times(const Mat& X) const {
  Mat out(m_, X.cols());
  for_each_group([&](Index j) {
    const Group& g = groups_[j];
    auto o = out.middleRows(g.row0, g.rows);
    o.noalias() = g.D * X(g.dense_cols, Eigen::all);
    for (const Single& s : g.singles) o.row(s.row) += s.value * X.row(s.col);
  });
  return out;
}

EqualityKKT::Mat EqualityKKT::scaled_transpose_times(const Mat& Y) const {
  Mat out = Mat::Zero(n_, Y.cols());
  for_each_group_by_parity([&](Index j) {
    const Group& g = groups_[j];
    const auto y = Y.middleRows(g.row0, g.rows);
    const Mat t = g.D.transpose() * y;
    for (std::size_t p = 0; p < g.dense_cols.size(); ++p) out.row(g.dense_cols[p]) += t.row(static_cast<Index>(p));
    for (const Single& s : g.singles) out.row(s.col) += s.value * y.row(s.row);
  });
  return out;
}

void EqualityKKT::solve_normal(Mat& X) const {
  // One right side (the SQP step, the multipliers, each refinement step) as a vector: Eigen then takes
  // its vector kernels for the triangular solves and products, without the matrix kernels' blocking
  // and packing, which cost more than the arithmetic on blocks of 35 rows.
  if (X.cols() == 1) {
    Vec x = X.col(0);
    sweep(x);
    X.col(0) = x;
  } else {
    sweep(X);
  }
}

template <class X>
void EqualityKKT::sweep(X& x) const {
  const auto& F = factor_;
  const Index n_groups = static_cast<Index>(groups_.size()), mid = n_groups / 2;
  auto rows = [&](Index j) { return x.middleRows(groups_[j].row0, groups_[j].rows); };
  auto L = [&](Index j) { return F[j].A.template triangularView<Eigen::Lower>(); };
  // L y = x: the two chains towards mid, then mid.
  twisted::towards_middle(n_groups, mid, threads_, [&](Index j, Index step) {
    if (step > 0 && j > 0) rows(j).noalias() -= F[j - 1].off * rows(j - 1);
    if (step < 0 && j + 1 < n_groups) rows(j).noalias() -= F[j].off.transpose() * rows(j + 1);
    if (step == 0) {
      if (mid > 0) rows(mid).noalias() -= F[mid - 1].off * rows(mid - 1);
      if (mid + 1 < n_groups) rows(mid).noalias() -= F[mid].off.transpose() * rows(mid + 1);
    }
    L(j).solveInPlace(rows(j));
  });
  // Lᵀ x = y: mid, then the two chains away from it.
  twisted::from_middle(n_groups, mid, threads_, [&](Index j, Index step) {
    if (step > 0) rows(j).noalias() -= F[j].off.transpose() * rows(j + 1);
    if (step < 0) rows(j).noalias() -= F[j - 1].off * rows(j - 1);
    L(j).adjoint().solveInPlace(rows(j));
  });
}

// [σI Jᵀ; J 0][a; b] = [r1; r2]: with b = D b̃, S b̃ = D J r1 − σ D r2 and a = (r1 − Jᵀ b)/σ.
void EqualityKKT::solve_sigma(double sigma, const Mat& R1, const Mat& R2, Mat& A, Mat& Bm) const {
  if (orthogonal_) return solve_sigma_qr(sigma, R1, R2, A, Bm);
  Mat bs = scaled_times(R1) - sigma * (d_.asDiagonal() * R2);
  solve_normal(bs);
  A = (R1 - scaled_transpose_times(bs)) / sigma;
  Bm = d_.asDiagonal() * bs;
}

void EqualityKKT::solve_low_rank(const Mat& R1, const Mat& R2, Mat& A, Mat& Bm) const {
  solve_sigma(sigma_, R1, R2, A, Bm);
  if (W_.cols() == 0) return;
  const Mat z = cap_.solve(W_.transpose() * A);
  A.noalias() += Wa_ * z;
  Bm.noalias() += Wb_ * z;
}

void EqualityKKT::apply(double sigma, bool low_rank, const Mat& A, const Mat& Bm, Mat& Y1, Mat& Y2) const {
  const Vec d_inv = d_.cwiseInverse();
  Y1 = sigma * A + scaled_transpose_times(d_inv.asDiagonal() * Bm);
  if (low_rank && W_.cols() > 0) Y1.noalias() -= W_ * c_inv_lu_.solve(W_.transpose() * A);
  Y2 = d_inv.asDiagonal() * scaled_times(A);
}

EqualityKKT::Vec EqualityKKT::multiply(const Vec& x) const {
  if (x.size() != n_) throw std::invalid_argument("x must have length n");
  return d_.cwiseInverse().asDiagonal() * scaled_times(x);
}

EqualityKKT::Vec EqualityKKT::multiply_transpose(const Vec& y) const {
  if (y.size() != m_) throw std::invalid_argument("y must have length m");
  return scaled_transpose_times(d_.cwiseInverse().asDiagonal() * y);
}

bool EqualityKKT::set_hessian(double sigma, const Mat& W, const Mat& C_inv) {
  if (!factored_) throw std::logic_error("EqualityKKT::set_hessian before a successful factorize");
  if (!(sigma > 0.0) || !std::isfinite(sigma)) throw std::invalid_argument("sigma must be positive and finite");
  if (W.rows() != n_ || C_inv.rows() != W.cols() || C_inv.cols() != W.cols())
    throw std::invalid_argument("W must be n x k and C_inv k x k");
  sigma_ = sigma;
  W_ = W;
  C_inv_ = C_inv;
  return woodbury();
}

bool EqualityKKT::woodbury() {
  if (W_.cols() == 0) return true;
  solve_sigma(sigma_, W_, Mat::Zero(m_, W_.cols()), Wa_, Wb_);
  // K = K0 − U C Uᵀ with U = [W; 0]: K⁻¹ = K0⁻¹ + K0⁻¹U (C⁻¹ − Uᵀ K0⁻¹ U)⁻¹ Uᵀ K0⁻¹.
  const Mat cap = C_inv_ - W_.transpose() * Wa_;
  cap_.compute(cap);
  c_inv_lu_.compute(C_inv_);
  // Singular when its pivots span more than 14 decades (scale-free: the capacitance shrinks like ‖s‖²).
  const Vec pivots = cap_.matrixLU().diagonal().cwiseAbs();
  return pivots.allFinite() && pivots.minCoeff() > 1e-14 * pivots.maxCoeff();
}

double EqualityKKT::backward_error(const Mat& R1, const Mat& R2, const Mat& A, const Mat& Bm, const Mat& E1,
                                   const Mat& E2) const {
  // T1 = σ|A| + |J|ᵀ|Bm| (+ |low-rank A|), T2 = D |J| |A|.
  // |K||x| with |J| from the scaled blocks (|J| = D⁻¹|D J|); the low-rank term by its computed size.
  const Vec d_inv = d_.cwiseInverse();
  Mat T1 = sigma_ * A.cwiseAbs(), T2 = Mat::Zero(m_, A.cols());
  const Mat Bu = d_inv.asDiagonal() * Bm.cwiseAbs();
  for_each_group_by_parity([&](Index j) {
    const Group& g = groups_[j];
    auto t2 = T2.middleRows(g.row0, g.rows);
    const Mat abs_D = g.D.cwiseAbs();
    t2.noalias() = abs_D * A(g.dense_cols, Eigen::all).cwiseAbs();
    for (const Single& s : g.singles) t2.row(s.row) += std::abs(s.value) * A.row(s.col).cwiseAbs();
    const Mat t = abs_D.transpose() * Bu.middleRows(g.row0, g.rows);
    for (std::size_t p = 0; p < g.dense_cols.size(); ++p) T1.row(g.dense_cols[p]) += t.row(static_cast<Index>(p));
    for (const Single& s : g.singles) T1.row(s.col) += std::abs(s.value) * Bu.row(g.row0 + s.row);
  });
  if (W_.cols() > 0) T1 += (W_ * c_inv_lu_.solve(W_.transpose() * A)).cwiseAbs();
  // Normwise per block row; the constraint rows in the scaling of S (unit row norms, T2 already so).
  const double s1 = (T1 + R1.cwiseAbs()).maxCoeff();
  const double s2 = (T2 + d_.asDiagonal() * R2.cwiseAbs()).maxCoeff();
  if (!E1.allFinite() || !E2.allFinite() || !A.allFinite() || !Bm.allFinite()) return INFINITY;
  const double e1 = E1.cwiseAbs().maxCoeff(), e2 = (d_.asDiagonal() * E2).cwiseAbs().maxCoeff();
  return std::max(e1 > 0.0 ? e1 / s1 : 0.0, e2 > 0.0 ? e2 / s2 : 0.0);
}

double EqualityKKT::solve(const Mat& R1, const Mat& R2, Mat& A, Mat& Bm, int refine) {
  if (!factored_) throw std::logic_error("EqualityKKT::solve before a successful factorize");
  if (R1.rows() != n_ || R2.rows() != m_ || R1.cols() != R2.cols())
    throw std::invalid_argument("EqualityKKT::solve: R1 must be n x p and R2 m x p");
  if (R1.cols() == 0) {  // nothing to solve (the backward error's norms need entries)
    A.resize(n_, 0);
    Bm.resize(m_, 0);
    return 0.0;
  }
  solve_low_rank(R1, R2, A, Bm);
  double error = refine_solution(R1, R2, A, Bm, refine);
  // Refinement stalled above what the SQP accepts: the Cholesky factor has too few digits for this J.
  // Start again on the QR (the iterate is too far off for refinement to gain on).
  if (error > 1e-10 && upgrade_to_qr()) {
    solve_low_rank(R1, R2, A, Bm);
    error = refine_solution(R1, R2, A, Bm, refine);
  }
  return error;
}

double EqualityKKT::refine_solution(const Mat& R1, const Mat& R2, Mat& A, Mat& Bm, int refine) const {
  double error = INFINITY;
  Mat Y1, Y2, dA, dB, best_A, best_B;
  for (int it = 0;; ++it) {
    apply(sigma_, true, A, Bm, Y1, Y2);
    Y1 = R1 - Y1;
    Y2 = R2 - Y2;
    const double e = backward_error(R1, R2, A, Bm, Y1, Y2);
    if (it > 0 && !(e < 0.9 * error)) {  // refinement stopped gaining: keep the better iterate
      if (!(e <= error)) {
        A = best_A;
        Bm = best_B;
      } else {
        error = e;
      }
      break;
    }
    error = e;
    // The QR's solve is backward stable normwise already, but not row by row where J's columns differ
    // in scale by orders of magnitude (the Gauss–Newton SQP's metric scales them by 1e3 … 3e-4 on the
    // flexible benchmark): one refinement step against the unfactored system makes it so (the flexible
    // Radau IIA solve took 5 SQP iterations without it, 3 with it, as on the Cholesky).
    if (it == refine || (error < 1e-12 && (it > 0 || !orthogonal_))) break;
    best_A = A;
    best_B = Bm;
    solve_low_rank(Y1, Y2, dA, dB);
    A += dA;
    Bm += dB;
  }
  return error;
}

EqualityKKT::Vec EqualityKKT::least_squares_multipliers(const Vec& g, int refine) const {
  if (!factored_) throw std::logic_error("EqualityKKT::least_squares_multipliers before a successful factorize");
  // [I Jᵀ; J 0][a; b] = [−g; 0] gives a = −(g + Jᵀb) orthogonal to J's rows: b is the least-squares λ.
  const Mat R1 = -g, R2 = Mat::Zero(m_, 1);
  Mat A, Bm, Y1, Y2, dA, dB;
  solve_sigma(1.0, R1, R2, A, Bm);
  double previous = INFINITY;
  for (int it = 0; it < refine; ++it) {  // until the corrections stop shrinking or reach rounding level
    apply(1.0, false, A, Bm, Y1, Y2);
    solve_sigma(1.0, R1 - Y1, R2 - Y2, dA, dB);
    const double size = dB.cwiseAbs().maxCoeff();
    if (size > 0.5 * previous) break;
    A += dA;
    Bm += dB;
    previous = size;
    if (size <= 1e-12 * Bm.cwiseAbs().maxCoeff()) break;
  }
  return Bm.col(0);
}

}  // namespace umdms
