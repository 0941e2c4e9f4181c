// EqualityKKT against dense linear algebra on a time-ordered sparse J (the shape of the shooting and
// transcription NLPs): the KKT solve by either factorization, the least-squares multipliers, J x and Jᵀ y,
// the same bits for any thread count, and the refusals its contract promises.
#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "check.hpp"
#include "umdms/equality_kkt.hpp"

using umdms::EqualityKKT;
using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;

namespace {

struct Sparse {
  EqualityKKT::Index m = 0, n = 0;
  std::vector<int> rows, cols;
  std::vector<double> values;
  Mat dense() const {
    Mat J = Mat::Zero(m, n);
    for (std::size_t k = 0; k < rows.size(); ++k) J(rows[k], cols[k]) += values[k];
    return J;
  }
};

// K nodes of nv variables; node k has nc constraints on its own variables and those of node k + 1,
// and a −I coupling to one variable of node k + 1 (a column with one entry in its group, as in a
// continuity condition). The last node's constraints see its own variables only.
Sparse time_ordered(int K, int nv, int nc, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Sparse J;
  J.m = K * nc;
  J.n = K * nv;
  for (int k = 0; k < K; ++k)
    for (int i = 0; i < nc; ++i) {
      const int row = k * nc + i;
      for (int j = 0; j < nv; ++j) {
        J.rows.push_back(row), J.cols.push_back(k * nv + j), J.values.push_back(u(gen));
        if (k + 1 < K && j < nv - 1)
          J.rows.push_back(row), J.cols.push_back((k + 1) * nv + j), J.values.push_back(u(gen));
      }
      if (k + 1 < K && i == 0) J.rows.push_back(row), J.cols.push_back((k + 1) * nv + nv - 1), J.values.push_back(-1.0);
    }
  return J;
}

double rel(const Mat& a, const Mat& b) { return (a - b).norm() / b.norm(); }

void kkt_solve_matches_dense_lu(EqualityKKT::Factorization mode) {
  const Sparse J = time_ordered(40, 5, 3, 1);
  const Mat Jd = J.dense();
  std::mt19937 gen(2);
  std::normal_distribution<double> nd;
  const int k = 4, p = 3;
  Mat W(J.n, k), R1(J.n, p), R2(J.m, p);
  for (auto* X : {&W, &R1, &R2})
    for (Eigen::Index i = 0; i < X->size(); ++i) X->data()[i] = nd(gen);
  // Columns of W of unit length on average and C = I: W C Wᵀ has eigenvalues near 1 < σ, so that
  // B = σ I − W C Wᵀ is positive definite, as the L-BFGS matrices are, with a low-rank part that matters.
  W /= std::sqrt(static_cast<double>(J.n));
  const Mat C_inv = Mat::Identity(k, k);
  const double sigma = 2.5;

  EqualityKKT kkt(J.m, J.n, J.rows, J.cols, 1);
  kkt.set_factorization(mode);
  UMDMS_CHECK(kkt.n_nonzeros() == static_cast<EqualityKKT::Index>(J.rows.size()), "nnz %ld", (long)kkt.n_nonzeros());
  UMDMS_CHECK(kkt.factorize(J.values.data()), "factorize failed");
  UMDMS_CHECK(kkt.orthogonal() == (mode == EqualityKKT::Factorization::kQR), "the factorization asked for");
  UMDMS_CHECK(kkt.set_hessian(sigma, W, C_inv), "set_hessian failed");
  Mat A, Bm;
  const double err = kkt.solve(R1, R2, A, Bm, 5);

  const Mat B = sigma * Mat::Identity(J.n, J.n) - W * C_inv.inverse() * W.transpose();
  Mat K = Mat::Zero(J.n + J.m, J.n + J.m);
  K.topLeftCorner(J.n, J.n) = B;
  K.topRightCorner(J.n, J.m) = Jd.transpose();
  K.bottomLeftCorner(J.m, J.n) = Jd;
  Mat R(J.n + J.m, p);
  R << R1, R2;
  const Mat X = K.fullPivLu().solve(R);
  UMDMS_CHECK(err < 1e-13, "backward error %.3g", err);
  UMDMS_CHECK(rel(A, X.topRows(J.n)) < 1e-10, "primal part off by %.3g", rel(A, X.topRows(J.n)));
  UMDMS_CHECK(rel(Bm, X.bottomRows(J.m)) < 1e-10, "dual part off by %.3g", rel(Bm, X.bottomRows(J.m)));

  const double lowest = Eigen::SelfAdjointEigenSolver<Mat>(B).eigenvalues().minCoeff();
  UMDMS_CHECK(lowest > 0.5, "B is not safely positive definite: lowest eigenvalue %.3g", lowest);

  // No low-rank part: the σ I system alone.
  UMDMS_CHECK(kkt.set_hessian(sigma, Mat(J.n, 0), Mat(0, 0)), "set_hessian without W failed");
  const double err0 = kkt.solve(R1, R2, A, Bm, 5);
  UMDMS_CHECK(err0 < 1e-13, "sigma-only backward error %.3g", err0);
  K.topLeftCorner(J.n, J.n) = sigma * Mat::Identity(J.n, J.n);
  const Mat X0 = K.fullPivLu().solve(R);
  UMDMS_CHECK(rel(A, X0.topRows(J.n)) < 1e-10, "sigma-only primal off by %.3g", rel(A, X0.topRows(J.n)));
}

void least_squares_multipliers_and_products_match_dense() {
  const Sparse J = time_ordered(30, 4, 2, 3);
  const Mat Jd = J.dense();
  EqualityKKT kkt(J.m, J.n, J.rows, J.cols, 1);
  UMDMS_CHECK(kkt.factorize(J.values.data()), "factorize failed");
  std::mt19937 gen(4);
  std::normal_distribution<double> nd;
  Vec g(J.n), x(J.n), y(J.m);
  for (auto* v : {&g, &x}) for (auto& e : *v) e = nd(gen);
  for (auto& e : y) e = nd(gen);
  const Vec lam = kkt.least_squares_multipliers(g, 5);
  const Vec ref = Jd.transpose().colPivHouseholderQr().solve(-g);
  UMDMS_CHECK(rel(lam, ref) < 1e-10, "multipliers off by %.3g", rel(lam, ref));
  UMDMS_CHECK(rel(kkt.multiply(x), Jd * x) < 1e-15, "J x");
  UMDMS_CHECK(rel(kkt.multiply_transpose(y), Jd.transpose() * y) < 1e-15, "J^T y");
}

void any_thread_count_gives_the_same_bits(EqualityKKT::Factorization mode) {
  const Sparse J = time_ordered(64, 5, 3, 5);
  std::mt19937 gen(6);
  std::normal_distribution<double> nd;
  Mat W(J.n, 2), R1(J.n, 2), R2(J.m, 2);
  for (auto* X : {&W, &R1, &R2})
    for (Eigen::Index i = 0; i < X->size(); ++i) X->data()[i] = nd(gen);
  Mat A[3], Bm[3];
  const int threads[3] = {1, 2, 4};
  for (int i = 0; i < 3; ++i) {
    EqualityKKT kkt(J.m, J.n, J.rows, J.cols, threads[i]);
    kkt.set_factorization(mode);
    UMDMS_CHECK(kkt.factorize(J.values.data()), "factorize failed with %d threads", threads[i]);
    UMDMS_CHECK(kkt.set_hessian(3.0, W / std::sqrt(static_cast<double>(J.n)), Mat::Identity(2, 2)), "set_hessian");
    const double err = kkt.solve(R1, R2, A[i], Bm[i], 3);
    UMDMS_CHECK(err < 1e-13, "%d threads: backward error %.3g", threads[i], err);
  }
  for (int i = 1; i < 3; ++i)
    UMDMS_CHECK(A[i] == A[0] && Bm[i] == Bm[0], "%d threads differ from 1", threads[i]);
}

void refusals() {
  Sparse J = time_ordered(10, 3, 2, 7);
  {
    EqualityKKT kkt(J.m, J.n, J.rows, J.cols, 1);
    std::vector<double> v = J.values;
    for (std::size_t k = 0; k < v.size(); ++k)
      if (J.rows[k] == 5) v[k] = 0.0;
    UMDMS_CHECK(!kkt.factorize(v.data()), "a zero row of J must be refused");
  }
  bool threw = false;
  try {
    std::vector<int> rows = J.rows, cols = J.cols;
    cols[0] = static_cast<int>(J.n);  // outside m × n
    EqualityKKT bad(J.m, J.n, rows, cols, 1);
  } catch (const std::invalid_argument&) {
    threw = true;
  }
  UMDMS_CHECK(threw, "a column index outside J must throw std::invalid_argument");
  threw = false;
  try {
    EqualityKKT bad(J.m, J.n, J.rows, J.cols, 0);
  } catch (const std::invalid_argument&) {
    threw = true;
  }
  UMDMS_CHECK(threw, "threads < 1 must throw std::invalid_argument");
}

}  // namespace

int main() {
  for (auto mode : {EqualityKKT::Factorization::kCholesky, EqualityKKT::Factorization::kQR}) {
    kkt_solve_matches_dense_lu(mode);
    any_thread_count_gives_the_same_bits(mode);
  }
  least_squares_multipliers_and_products_match_dense();
  refusals();
  UMDMS_TEST_MAIN_END();
}
