// The orthogonal factorization of EqualityKKT (the header says when and why): (D J)ᵀ = Q [R; 0] by
// Householder reflections, one panel per row group of J, twisted around the middle group as the
// Cholesky of S is. Every function walks the same panels: the chain above the middle group top-down,
// the one below it bottom-up (a thread each, the same order for any thread count), the middle last,
// and the reverse for the operations that run from the middle outwards.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "umdms/equality_kkt.hpp"
#include "twisted.hpp"

namespace umdms {

namespace {

// (D J)ᵀ's entries of one group in one column, as a row of a panel: `at` from Panel (dense column p,
// single −1 − i). Adds into `row`, whose entries are the group's local rows.
template <class Group, class Row>
void put_column(const Group& g, EqualityKKT::Index at, Row&& row) {
  if (at >= 0) row += g.D.col(at).transpose();
  else row[g.singles[static_cast<std::size_t>(-1 - at)].row] += g.singles[static_cast<std::size_t>(-1 - at)].value;
}

}  // namespace

void EqualityKKT::build_panels() {
  const Index n_groups = static_cast<Index>(groups_.size());
  std::vector<Index> first(static_cast<std::size_t>(n_), -1), last(static_cast<std::size_t>(n_), -1);
  for (Index j = 0; j < n_groups; ++j) {
    auto touch = [&](Index c) {
      if (first[c] < 0) first[c] = j;
      last[c] = j;
    };
    for (Index c : groups_[j].dense_cols) touch(c);
    for (const Single& s : groups_[j].singles) touch(s.col);
  }
  // The chains' panel rows do not depend on where they meet: a panel of the top-down chain at group j
  // holds the columns first touched there and what the groups before it leave over, whichever group is
  // the middle. The middle one balances the two chains' work (rows × group rows × the rows of the group
  // and its neighbour, the cost of reflecting a panel); on shooting NLPs the bottom-up panels are the
  // larger ones (the end nodes' states are free where the start's are fixed by c_kin).
  std::vector<Index> fresh_down(groups_.size(), 0), fresh_up(groups_.size(), 0);
  for (Index c = 0; c < n_; ++c)
    if (first[c] >= 0) ++fresh_down[first[c]], ++fresh_up[last[c]];
  std::vector<double> work_down(groups_.size() + 1, 0.0), work_up(groups_.size() + 1, 0.0);
  // A chain's carried rows have entries in the next group's columns only, so beyond that group's row
  // count they are compressed by a QR of their own ("squeeze"): the rows it zeroes are done (they hold
  // components of Qᵀ r1 that no later panel touches, Z2's), and the panels stay bounded where J has more
  // columns than rows group by group (more inputs than outputs), instead of growing with N.
  std::vector<Index> rows_down(groups_.size()), rows_up(groups_.size());
  std::vector<Index> retired_down(groups_.size(), 0), retired_up(groups_.size(), 0);
  for (Index j = 0, carry = 0; j < n_groups; ++j) {
    rows_down[j] = carry + fresh_down[j];
    const Index next = j + 1 < n_groups ? groups_[j + 1].rows : 0;
    carry = std::max<Index>(rows_down[j] - groups_[j].rows, 0);
    retired_down[j] = std::max<Index>(carry - next, 0);
    carry -= retired_down[j];
    work_down[j + 1] = work_down[j] + double(rows_down[j]) * groups_[j].rows * (groups_[j].rows + next);
  }
  for (Index j = n_groups - 1, carry = 0; j >= 0; --j) {
    rows_up[j] = carry + fresh_up[j];
    const Index next = j > 0 ? groups_[j - 1].rows : 0;
    carry = std::max<Index>(rows_up[j] - groups_[j].rows, 0);
    retired_up[j] = std::max<Index>(carry - next, 0);
    carry -= retired_up[j];
    work_up[j] = work_up[j + 1] + double(rows_up[j]) * groups_[j].rows * (groups_[j].rows + next);
  }
  // The middle group that makes the longer chain shortest: the first j where the chain above is no
  // shorter than the one below, or the one before it.
  mid_qr_ = n_groups - 1;
  for (Index j = 0; j < n_groups; ++j)
    if (work_down[j] >= work_up[j + 1]) {
      mid_qr_ = (j > 0 && std::max(work_down[j - 1], work_up[j]) < std::max(work_down[j], work_up[j + 1])) ? j - 1 : j;
      break;
    }
  const Index mid = mid_qr_;
  panels_.assign(groups_.size(), Panel{});
  free_cols_.clear();
  for (Index c = 0; c < n_; ++c) {
    if (first[c] < 0) {
      free_cols_.push_back(c);
      continue;
    }
    if (last[c] > first[c] + 1) throw std::logic_error("EqualityKKT: a column spans more than two row groups");
    const Index j = first[c] < mid ? first[c] : last[c] > mid ? last[c] : mid;
    panels_[j].fresh.push_back(c);
  }
  // Where each fresh column lies in its group and in the neighbour (the next group above the
  // middle, the one before below it), through a column → position map filled per group.
  std::vector<Index> where(static_cast<std::size_t>(n_), kNowhere);
  auto mark = [&](const Group& g, bool on) {
    for (std::size_t p = 0; p < g.dense_cols.size(); ++p) where[g.dense_cols[p]] = on ? static_cast<Index>(p) : kNowhere;
    for (std::size_t i = 0; i < g.singles.size(); ++i) where[g.singles[i].col] = on ? -1 - static_cast<Index>(i) : kNowhere;
  };
  for (Index j = 0; j < n_groups; ++j) {
    Panel& P = panels_[j];
    mark(groups_[j], true);
    for (Index c : P.fresh) P.at.push_back(where[c]);
    mark(groups_[j], false);
    if (j == mid) continue;
    const Index h = j < mid ? j + 1 : j - 1;
    mark(groups_[h], true);
    for (Index c : P.fresh) P.at_next.push_back(where[c]);
    mark(groups_[h], false);
    P.rows = j < mid ? rows_down[j] : rows_up[j];
    P.retired = j < mid ? retired_down[j] : retired_up[j];
  }
  auto carried_out = [&](Index j) { return std::max<Index>(panels_[j].rows - groups_[j].rows, 0) - panels_[j].retired; };
  panels_[mid].rows = (mid > 0 ? carried_out(mid - 1) : 0) + (mid + 1 < n_groups ? carried_out(mid + 1) : 0) +
                      static_cast<Index>(panels_[mid].fresh.size());
  // Z2's rows: each chain panel's retired ones (top chain, then bottom chain), then the middle panel's
  // beyond its R rows.
  z2_rows_ = 0;
  for (Index j = 0; j < n_groups; ++j)
    if (j != mid) panels_[j].retired_at = z2_rows_, z2_rows_ += panels_[j].retired;
  panels_[mid].retired_at = z2_rows_;
  z2_rows_ += std::max<Index>(panels_[mid].rows - groups_[mid].rows, 0);
}

std::vector<EqualityKKT::Index> EqualityKKT::panel_rows() const {
  std::vector<Index> r;
  for (const Panel& P : panels_) r.push_back(P.rows);
  return r;
}

bool EqualityKKT::factor_qr(double min_allowed) {
  const Index n_groups = static_cast<Index>(groups_.size()), mid = mid_qr_;
  // The chains leave in `above` / `below` the rows they carry into the middle panel; a chain stops at a
  // panel with too few rows or a pivot below min_allowed.
  Mat above(0, groups_[mid].rows), below(0, groups_[mid].rows);
  bool ok_above = true, ok_below = true;
  double pivot_above = 1.0, pivot_below = 1.0;
  twisted::towards_middle(n_groups, mid, threads_, [&](Index j, Index step) {
    if (step == 0) return;  // the middle panel, below, once both chains are done
    Mat& carry = step > 0 ? above : below;
    bool& ok = step > 0 ? ok_above : ok_below;
    double& pivot = step > 0 ? pivot_above : pivot_below;
    if (!ok) return;
    Panel& P = panels_[j];
    const Group& g = groups_[j];
    const Group& h = groups_[j + step];
    const Index c = carry.rows(), nf = static_cast<Index>(P.fresh.size()), p = c + nf;
    if (p < g.rows) {  // more constraints than variables left to them
      pivot = 0.0;
      ok = false;
      return;
    }
    Mat A(p, g.rows), X = Mat::Zero(p, h.rows);
    A.topRows(c) = carry;
    A.bottomRows(nf).setZero();
    for (Index i = 0; i < nf; ++i) {
      put_column(g, P.at[i], A.row(c + i));
      if (P.at_next[i] != kNowhere) put_column(h, P.at_next[i], X.row(c + i));
    }
    P.carried = c;
    P.qr.compute(A);
    X.applyOnTheLeft(P.qr.householderQ().adjoint());
    P.off = X.topRows(g.rows);
    carry = X.bottomRows(p - g.rows);
    if (P.retired > 0) {  // rows beyond the next group's count: squeezed to an upper triangle of h.rows
      P.squeeze.compute(carry);
      carry = P.squeeze.matrixQR().topRows(h.rows).template triangularView<Eigen::Upper>();
    }
    pivot = std::min(pivot, P.qr.matrixQR().diagonal().cwiseAbs().minCoeff());
    ok = pivot > min_allowed;
  });
  min_pivot_ = std::min(pivot_above, pivot_below);
  if (!ok_above || !ok_below) return false;
  Panel& P = panels_[mid];
  const Group& g = groups_[mid];
  const Index a = above.rows(), b = below.rows(), nf = static_cast<Index>(P.fresh.size());
  if (a + b + nf < g.rows) return (min_pivot_ = 0.0, false);
  Mat A = Mat::Zero(a + b + nf, g.rows);
  A.topRows(a) = above;
  A.middleRows(a, b) = below;
  for (Index i = 0; i < nf; ++i) put_column(g, P.at[i], A.row(a + b + i));
  P.carried = a;
  P.carried_below = b;
  P.qr.compute(A);
  min_pivot_ = std::min(min_pivot_, P.qr.matrixQR().diagonal().cwiseAbs().minCoeff());
  return min_pivot_ > min_allowed;
}

void EqualityKKT::apply_qt(const Mat& R1, Mat& Z1, Mat& Z2) const {
  const Index n_groups = static_cast<Index>(groups_.size()), k = R1.cols();
  Z1.resize(m_, k);
  Z2.resize(z2_rows_, k);
  Mat carry_above(0, k), carry_below(0, k);
  twisted::towards_middle(n_groups, mid_qr_, threads_, [&](Index j, Index step) {
    const Panel& P = panels_[j];
    const Group& g = groups_[j];
    const Index nf = static_cast<Index>(P.fresh.size());
    if (step == 0) {
      const Index a = carry_above.rows(), b = carry_below.rows();
      Mat v(a + b + nf, k);
      v.topRows(a) = carry_above;
      v.middleRows(a, b) = carry_below;
      v.bottomRows(nf) = R1(P.fresh, Eigen::all);
      v.applyOnTheLeft(P.qr.householderQ().adjoint());
      Z1.middleRows(g.row0, g.rows) = v.topRows(g.rows);
      Z2.bottomRows(v.rows() - g.rows) = v.bottomRows(v.rows() - g.rows);
      return;
    }
    Mat& carry = step > 0 ? carry_above : carry_below;
    Mat v(carry.rows() + nf, k);
    v.topRows(carry.rows()) = carry;
    v.bottomRows(nf) = R1(P.fresh, Eigen::all);
    v.applyOnTheLeft(P.qr.householderQ().adjoint());
    Z1.middleRows(g.row0, g.rows) = v.topRows(g.rows);
    carry = v.bottomRows(v.rows() - g.rows);
    if (P.retired > 0) {
      carry.applyOnTheLeft(P.squeeze.householderQ().adjoint());
      Z2.middleRows(P.retired_at, P.retired) = carry.bottomRows(P.retired);
      carry = Mat(carry.topRows(carry.rows() - P.retired));
    }
  });
}

void EqualityKKT::apply_q(const Mat& Z1, const Mat& Z2, Mat& A) const {
  const Index n_groups = static_cast<Index>(groups_.size()), k = Z1.cols();
  Mat carry_above, carry_below;
  twisted::from_middle(n_groups, mid_qr_, threads_, [&](Index j, Index step) {
    const Panel& P = panels_[j];
    const Group& g = groups_[j];
    const Index nf = static_cast<Index>(P.fresh.size());
    Mat& carry = step > 0 ? carry_above : carry_below;
    if (step != 0 && P.retired > 0) {  // undo the squeeze: the carry with its retired rows, reflected back
      Mat full(carry.rows() + P.retired, k);
      full.topRows(carry.rows()) = carry;
      full.bottomRows(P.retired) = Z2.middleRows(P.retired_at, P.retired);
      full.applyOnTheLeft(P.squeeze.householderQ());
      carry = std::move(full);
    }
    const Index below = step == 0 ? z2_rows_ - P.retired_at : carry.rows();  // the rows beyond R's
    Mat v(g.rows + below, k);
    v.topRows(g.rows) = Z1.middleRows(g.row0, g.rows);
    if (step == 0) v.bottomRows(below) = Z2.bottomRows(below);
    else v.bottomRows(below) = carry;
    v.applyOnTheLeft(P.qr.householderQ());
    if (step == 0) {
      carry_above = v.topRows(P.carried);
      carry_below = v.middleRows(P.carried, P.carried_below);
    } else {
      carry = v.topRows(P.carried);
    }
    A(P.fresh, Eigen::all) = v.bottomRows(nf);
  });
}

// R(j, j): the upper triangle of panel j's QR on the group's rows.
Eigen::TriangularView<const Eigen::Block<const EqualityKKT::Mat>, Eigen::Upper> EqualityKKT::r_block(Index j) const {
  return panels_[j].qr.matrixQR().topLeftCorner(groups_[j].rows, groups_[j].rows).template triangularView<Eigen::Upper>();
}

// Rᵀ w = y towards the middle: a panel's rows of R hold R(j, j) and R(j, neighbour), so row block j
// of Rᵀ w holds R(j, j)ᵀ w_j and R(i, j)ᵀ w_i for the panels i whose neighbour is j.
void EqualityKKT::solve_rt(Mat& Y) const {
  const Index n_groups = static_cast<Index>(groups_.size()), mid = mid_qr_;
  auto rows = [&](Index j) { return Y.middleRows(groups_[j].row0, groups_[j].rows); };
  twisted::towards_middle(n_groups, mid_qr_, threads_, [&](Index j, Index step) {
    if (step == 0) {
      if (mid > 0) rows(j).noalias() -= panels_[j - 1].off.transpose() * rows(j - 1);
      if (mid + 1 < n_groups) rows(j).noalias() -= panels_[j + 1].off.transpose() * rows(j + 1);
    } else if (j - step >= 0 && j - step < n_groups) {  // the panel before j in its chain
      rows(j).noalias() -= panels_[j - step].off.transpose() * rows(j - step);
    }
    r_block(j).adjoint().solveInPlace(rows(j));
  });
}

// R b = y from the middle outwards: b_j = R(j, j)⁻¹ (y_j − R(j, neighbour) b_neighbour).
void EqualityKKT::solve_r(Mat& Y) const {
  const Index n_groups = static_cast<Index>(groups_.size());
  auto rows = [&](Index j) { return Y.middleRows(groups_[j].row0, groups_[j].rows); };
  twisted::from_middle(n_groups, mid_qr_, threads_, [&](Index j, Index step) {
    if (step != 0) rows(j).noalias() -= panels_[j].off * rows(j + step);
    r_block(j).solveInPlace(rows(j));
  });
}

// [σI Jᵀ; J 0][a; b] = [r1; r2] with J̃ = D J = [Rᵀ 0] Qᵀ and b = D b̃: u = Qᵀ a has u₁ = R⁻ᵀ D r2 and
// u₂ = (Qᵀ r1)₂ / σ, and R b̃ = (Qᵀ r1)₁ − σ u₁. Columns without entries in J: a = r1 / σ.
void EqualityKKT::solve_sigma_qr(double sigma, const Mat& R1, const Mat& R2, Mat& A, Mat& Bm) const {
  Mat Z1, Z2;
  apply_qt(R1, Z1, Z2);
  Mat U1 = d_.asDiagonal() * R2;
  solve_rt(U1);
  Mat Y = Z1 - sigma * U1;
  solve_r(Y);
  Bm = d_.asDiagonal() * Y;
  A.resize(n_, R1.cols());
  apply_q(U1, Z2 / sigma, A);
  for (Index c : free_cols_) A.row(c) = R1.row(c) / sigma;
}

}  // namespace umdms
