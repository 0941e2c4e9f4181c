// The iteration matrix of a generalized-α step, S = [K̂ Bᵀ; B 0] ((r + m)², K̂ = c_m M + c_c C_t + βh² K_t),
// in sparse storage, for models whose elements couple few coordinates each (a beam meshed into n
// elements couples only neighbouring nodes: S has O(r) entries, and its dense LU, O(r³), is most of
// a step with sensitivities from r ≈ 40 on; docs/flexible.md §7).
//
// The pattern is found once per workspace, from the model's structural_sums (model.hpp, as for the
// transcription's Jacobian): the union of the patterns of M, C_t, K_t, B and the full diagonal. Each
// factorization checks that the dense S it copies from has no entry outside that pattern, and says
// so (returns false: the caller falls back to the dense LU) rather than drop one. The ordering
// (COLAMD) is computed once; each factorization is Eigen's supernodal SparseLU with partial pivoting.
#pragma once

#include <Eigen/SparseCore>
#include <Eigen/SparseLU>
#include <cstddef>
#include <limits>
#include <memory>

#include "umdms/model.hpp"
#include "umdms/newton.hpp"

namespace umdms {

class SparseStepMatrix {
 public:
  using SpMat = Eigen::SparseMatrix<double>;

  // Finds the pattern where kAutomatic may use it (r + m ≥ kMinSize); elsewhere build() does, on demand.
  explicit SparseStepMatrix(const Model& model);
  void build(const Model& model);
  bool built() const { return built_; }

  // Entries of the pattern over (r + m)² (1 before build()).
  double density() const { return density_; }
  // Whether LinearAlgebra::kAutomatic uses this matrix for `model`: r + m ≥ kMinSize and density ≤ kMaxDensity.
  bool preferred() const { return preferred_; }
  static constexpr Index kMinSize = 64;
  static constexpr double kMaxDensity = 0.25;

  // Copies the pattern's entries of the dense S ((r + m)²) and factorizes. Returns false, keeping no
  // usable factor, when S has an entry outside the pattern or the factorization fails (singular).
  bool factorize(const Mat& S);
  // X = S⁻¹ R for the last factorization (R: (r + m) × p). Returns the backward error
  // ‖S X − R‖∞ / (‖S‖∞ ‖X‖∞ + ‖R‖∞) of the result (∞ when it is not finite).
  template <class Rhs, class Out>
  double solve(const Rhs& R, Out& X) {
    constexpr double kInf = std::numeric_limits<double>::infinity();
    if (!factored_) return kInf;
    if (S_.rows() == 0) return 0.0;
    X = lu_->solve(R);
    if (!X.allFinite()) return kInf;
    if (R.cols() > residual_.cols()) residual_.resize(residual_.rows(), R.cols());
    auto residual = residual_.leftCols(R.cols());  // sized by build() for a sensitivity step: no allocation
    residual.noalias() = S_ * X;
    residual -= R;
    const double denom = norm_S_ * X.cwiseAbs().maxCoeff() + R.cwiseAbs().maxCoeff();
    return denom > 0.0 ? residual.cwiseAbs().maxCoeff() / denom : 0.0;
  }

  // M and C_t in sparse storage (their patterns), copied from the dense ones; for the products of
  // the sensitivity's right side. False when one has an entry outside its pattern.
  bool load_mass_damping(const Mat& M, const Mat& Ct);
  const SpMat& M() const { return M_; }
  const SpMat& Ct() const { return Ct_; }

  // Heap bytes of the patterns and of the current factor (its fill is known once factorized).
  std::size_t heap_bytes() const;

 private:
  static bool copy(const Mat& dense, SpMat& sparse);
  SpMat S_, M_, Ct_;
  // Behind a pointer: SparseLU can be neither copied nor moved, and workspaces live in vectors.
  std::unique_ptr<Eigen::SparseLU<SpMat, Eigen::COLAMDOrdering<int>>> lu_;
  Vec row_sums_;   // r + m
  Mat residual_;   // (r + m) × (2r + 2s), S X − R of solve()
  double density_ = 1.0, norm_S_ = 0.0;
  bool preferred_ = false, factored_ = false, built_ = false;
};

// Which LU the step iteration uses (NewtonSettings::linear_algebra): dense, sparse, or sparse where
// SparseStepMatrix::preferred(). Builds the pattern of `sparse` on the first explicit kSparse.
bool use_sparse(const Model& model, SparseStepMatrix& sparse, LinearAlgebra choice);

}  // namespace umdms
