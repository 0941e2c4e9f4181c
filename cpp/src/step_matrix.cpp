#include "umdms/step_matrix.hpp"

#include <cmath>
#include <limits>
#include <vector>

namespace umdms {

namespace {

using Triplet = Eigen::Triplet<double>;

SparseStepMatrix::SpMat from_pattern(const Mat& sums, Index n) {
  std::vector<Triplet> t;
  for (Index j = 0; j < sums.cols(); ++j)
    for (Index i = 0; i < sums.rows(); ++i)
      if (sums(i, j) != 0.0) t.emplace_back(i, j, 1.0);
  SparseStepMatrix::SpMat out(n, n);
  out.setFromTriplets(t.begin(), t.end());
  return out;
}

}  // namespace

SparseStepMatrix::SparseStepMatrix(const Model& model)
    : lu_(std::make_unique<Eigen::SparseLU<SpMat, Eigen::COLAMDOrdering<int>>>()) {
  // Below kMinSize "auto" stays dense whatever the density: the pattern waits for an explicit "sparse"
  // (build()), so the many small workspaces of a long shooting grid cost no evaluations here.
  if (model.nq() + model.n_constraints() >= kMinSize) {
    build(model);
    preferred_ = density_ <= kMaxDensity;
  }
}

void SparseStepMatrix::build(const Model& model) {
  const Index r = model.nq(), m = model.n_constraints(), n = r + m;
  ModelData sums(model);
  structural_sums(model, 0.0, sums);
  Mat S = Mat::Zero(n, n);
  S.topLeftCorner(r, r) = sums.M + sums.Ct + sums.Kt;
  S.topRightCorner(r, m) = sums.B.transpose();
  S.bottomLeftCorner(m, r) = sums.B;
  S.diagonal().array() += 1.0;  // pivoting may need any diagonal entry
  S_ = from_pattern(S, n);
  M_ = from_pattern(sums.M, r);
  Ct_ = from_pattern(sums.Ct, r);
  row_sums_ = Vec::Zero(n);
  residual_ = Mat::Zero(n, 2 * r + 2 * model.n_inputs());  // the widest right side: a step's sensitivity
  density_ = n > 0 ? static_cast<double>(S_.nonZeros()) / static_cast<double>(n * n) : 1.0;
  if (n > 0) lu_->analyzePattern(S_);
  built_ = true;
}

bool SparseStepMatrix::copy(const Mat& dense, SpMat& sparse) {
  // The pattern's entries, and a check that every entry outside it is zero (one pass over the dense
  // matrix, O((r + m)²) against the O((r + m)³) of the dense LU this replaces).
  for (Index j = 0; j < dense.cols(); ++j) {
    SpMat::InnerIterator it(sparse, j);
    for (Index i = 0; i < dense.rows(); ++i) {
      if (it && it.row() == i) {
        it.valueRef() = dense(i, j);
        ++it;
      } else if (dense(i, j) != 0.0) {
        return false;
      }
    }
  }
  return true;
}

bool SparseStepMatrix::factorize(const Mat& S) {
  factored_ = false;
  if (!built_) return false;
  if (S_.rows() == 0) return factored_ = true;
  if (!copy(S, S_)) return false;
  row_sums_.setZero();
  for (Index j = 0; j < S_.outerSize(); ++j)
    for (SpMat::InnerIterator it(S_, j); it; ++it) row_sums_[it.row()] += std::abs(it.value());
  norm_S_ = row_sums_.maxCoeff();  // ‖S‖∞, for the backward error of solve()
  if (!std::isfinite(norm_S_)) return false;
  lu_->factorize(S_);
  factored_ = lu_->info() == Eigen::Success;
  return factored_;
}

std::size_t SparseStepMatrix::heap_bytes() const {
  auto bytes = [](const SpMat& x) {
    return static_cast<std::size_t>(x.nonZeros()) * (sizeof(double) + sizeof(int)) +
           static_cast<std::size_t>(x.outerSize() + 1) * sizeof(int);
  };
  const std::size_t factor = factored_ ? static_cast<std::size_t>(lu_->nnzL() + lu_->nnzU()) * (sizeof(double) + sizeof(int)) : 0;
  return bytes(S_) + bytes(M_) + bytes(Ct_) + factor +
         static_cast<std::size_t>(residual_.size() + row_sums_.size()) * sizeof(double);
}

bool SparseStepMatrix::load_mass_damping(const Mat& M, const Mat& Ct) { return copy(M, M_) && copy(Ct, Ct_); }

bool use_sparse(const Model& model, SparseStepMatrix& sparse, LinearAlgebra choice) {
  if (choice == LinearAlgebra::kSparse && !sparse.built()) sparse.build(model);
  return choice == LinearAlgebra::kSparse || (choice == LinearAlgebra::kAutomatic && sparse.preferred());
}

}  // namespace umdms
