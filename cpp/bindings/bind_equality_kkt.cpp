// The SQP step's KKT solver (equality constraints, limited-memory Hessian) for the Python SQP driver.
// The calls keep the GIL (milliseconds each): an object holds its factor, so it is not to be shared.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>

#include "checks.hpp"
#include "umdms/equality_kkt.hpp"

namespace py = pybind11;
using namespace pybind11::literals;
using umdms::EqualityKKT;
using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;
using IntVec = Eigen::Matrix<int, Eigen::Dynamic, 1>;

void bind_equality_kkt(py::module_& m) {
  py::class_<EqualityKKT>(m, "EqualityKKT",
                          "KKT system [B J^T; J 0] of an equality-constrained SQP step, B = sigma I - W C W^T "
                          "(compact L-BFGS); block-tridiagonal Cholesky of the row-scaled J J^T or block QR of J^T, "
                          "Woodbury, refinement.")
      .def(py::init([](Eigen::Index m, Eigen::Index n, const Eigen::Ref<const IntVec>& rows,
                       const Eigen::Ref<const IntVec>& cols, int threads) {
             if (rows.size() != cols.size()) throw std::invalid_argument("rows and cols must have the same length");
             return std::make_unique<EqualityKKT>(m, n, std::vector<int>(rows.data(), rows.data() + rows.size()),
                                                  std::vector<int>(cols.data(), cols.data() + cols.size()), threads);
           }),
           "m"_a, "n"_a, "rows"_a, "cols"_a, "threads"_a = 1,
           "J's sparsity: m x n, triplet rows/cols (nnz); threads for the block products of factorize.")
      .def_static("factor_bytes", &EqualityKKT::factor_bytes, "groups"_a, "rows"_a, "dense_columns"_a, "panel_rows"_a,
                  "Heap bytes of the factor for groups of at most `rows` rows and `dense_columns` dense columns "
                  "and QR panels of at most `panel_rows` rows (the Cholesky of J J^T and the QR of J^T).")
      .def_property_readonly("n_variables", &EqualityKKT::n_variables)
      .def_property_readonly("n_constraints", &EqualityKKT::n_constraints)
      .def_property_readonly("n_nonzeros", &EqualityKKT::n_nonzeros)
      .def_property_readonly("group_sizes", &EqualityKKT::group_sizes, "Rows per block of the block-tridiagonal J J^T.")
      .def_property_readonly("orthogonal", &EqualityKKT::orthogonal,
                             "Whether the last factorization is the QR of the scaled J^T (not the Cholesky of J J^T).")
      .def_property(
          "factorization",
          [](const EqualityKKT& k) {
            switch (k.factorization()) {
              case EqualityKKT::Factorization::kCholesky: return std::string("cholesky");
              case EqualityKKT::Factorization::kQR: return std::string("qr");
              default: return std::string("automatic");
            }
          },
          [](EqualityKKT& k, const std::string& f) {
            if (f == "automatic") k.set_factorization(EqualityKKT::Factorization::kAutomatic);
            else if (f == "cholesky") k.set_factorization(EqualityKKT::Factorization::kCholesky);
            else if (f == "qr") k.set_factorization(EqualityKKT::Factorization::kQR);
            else throw std::invalid_argument("factorization must be 'automatic', 'cholesky' or 'qr', not '" + f + "'");
          },
          "How factorize() factors: 'automatic' (the Cholesky of J J^T, the QR of J^T where it falls short), "
          "'cholesky' or 'qr' alone.")
      .def_property_readonly("min_pivot", &EqualityKKT::min_pivot,
                             "Smallest pivot of the last factorization (Cholesky of the unit-diagonal S, or |R_ii|).")
      .def_property_readonly("panel_rows", &EqualityKKT::panel_rows,
                             "Rows (variables) of each group's panel in the QR of J^T.")
      .def_property_readonly("max_dense_columns", &EqualityKKT::max_dense_columns, "Most dense columns of a row group.")
      .def(
          "factorize",
          [](EqualityKKT& k, const Eigen::Ref<const Vec>& values) {
            umdms::bind::check_vector(values, k.n_nonzeros(), "values");
            return k.factorize(values.data());  // holds the GIL: one object is not safe to share
          },
          "values"_a, "Factor for J with these values (n_nonzeros, triplet order); False when J is rank-deficient.")
      .def(
          "set_hessian",
          [](EqualityKKT& k, double sigma, const Mat& W, const Mat& C_inv) { return k.set_hessian(sigma, W, C_inv); },
          "sigma"_a, "W"_a, "C_inv"_a, "B = sigma I - W C W^T for the next solves (W n x k, C_inv k x k); "
          "False when the Woodbury capacitance is singular.")
      .def(
          "solve",
          [](EqualityKKT& k, const Mat& R1, const Mat& R2, int refine) {
            if (R1.rows() != k.n_variables() || R2.rows() != k.n_constraints() || R1.cols() != R2.cols())
              throw std::invalid_argument("r1 must be n x p and r2 m x p");
            if (!R1.allFinite() || !R2.allFinite()) throw std::invalid_argument("right side contains NaN or inf");
            Mat A, B;
            const double res = k.solve(R1, R2, A, B, refine);
            return py::make_tuple(A, B, res);
          },
          "r1"_a, "r2"_a, "refine"_a = 2, "(a (n x p), b (m x p), relative residual) of [B J^T; J 0][a; b] = [r1; r2].")
      .def(
          "least_squares_multipliers",
          [](const EqualityKKT& k, const Eigen::Ref<const Vec>& g, int refine) {
            umdms::bind::check_vector(g, k.n_variables(), "g");
            return k.least_squares_multipliers(g, refine);
          },
          "g"_a, "refine"_a = 2, "lambda (m) minimizing |g + J^T lambda|_2.")
      .def("multiply", &EqualityKKT::multiply, "x"_a, "J x (m).")
      .def_static(
          "transpose_times",
          [](const Eigen::Ref<const IntVec>& rows, const Eigen::Ref<const IntVec>& cols,
             const Eigen::Ref<const Vec>& values, const Eigen::Ref<const Vec>& y, Eigen::Index n) {
            if (rows.size() != cols.size() || rows.size() != values.size())
              throw std::invalid_argument("rows, cols and values must have the same length");
            Vec out = Vec::Zero(n);
            for (Eigen::Index k = 0; k < rows.size(); ++k) {
              if (rows[k] < 0 || rows[k] >= y.size() || cols[k] < 0 || cols[k] >= n)
                throw std::invalid_argument("a triplet lies outside the matrix");
              out[cols[k]] += values[k] * y[rows[k]];
            }
            return out;
          },
          "rows"_a, "cols"_a, "values"_a, "y"_a, "n"_a, "J^T y (n) for the triplets (rows, cols, values) of J.")
      .def("multiply_transpose", &EqualityKKT::multiply_transpose, "y"_a, "J^T y (n).");
}
