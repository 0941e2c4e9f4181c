// A sparse direct solve (Eigen's SparseLU, COLAMD ordering) for the Newton iterations of the
// boundary value problems solved in Python (stable inversion): triplets in, solution out.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include <Eigen/SparseCore>
#include <Eigen/SparseLU>
#include <vector>

#include "checks.hpp"

namespace py = pybind11;
using namespace pybind11::literals;
using Vec = Eigen::VectorXd;
using IntVec = Eigen::Matrix<int, Eigen::Dynamic, 1>;

void bind_sparse(py::module_& m) {
  m.def(
      "sparse_solve",
      [](int n, const Eigen::Ref<const IntVec>& rows, const Eigen::Ref<const IntVec>& cols,
         const Eigen::Ref<const Vec>& values, const Eigen::Ref<const Vec>& rhs) {
        if (n < 1) throw std::invalid_argument("n must be >= 1");
        if (rows.size() != cols.size() || rows.size() != values.size())
          throw std::invalid_argument("rows, cols and values must have the same length");
        umdms::bind::check_vector(rhs, n, "rhs");
        if (!values.allFinite()) throw std::invalid_argument("values contain NaN or inf");
        for (Eigen::Index k = 0; k < rows.size(); ++k)
          if (rows[k] < 0 || rows[k] >= n || cols[k] < 0 || cols[k] >= n)
            throw std::invalid_argument("a triplet index lies outside the n x n matrix");
        Vec x;
        std::string error;
        {
          py::gil_scoped_release release;
          std::vector<Eigen::Triplet<double>> t;
          t.reserve(rows.size());
          for (Eigen::Index k = 0; k < rows.size(); ++k) t.emplace_back(rows[k], cols[k], values[k]);
          Eigen::SparseMatrix<double> A(n, n);
          A.setFromTriplets(t.begin(), t.end());  // duplicates are summed
          Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
          lu.analyzePattern(A);
          lu.factorize(A);
          if (lu.info() != Eigen::Success) error = "sparse LU failed: " + lu.lastErrorMessage();
          else x = lu.solve(rhs);
        }
        if (!error.empty()) throw std::invalid_argument(error);
        return x;
      },
      "n"_a, "rows"_a, "cols"_a, "values"_a, "rhs"_a,
      "Solve A x = rhs for the n x n sparse A given by triplets (duplicates summed); ValueError if singular.");
}
