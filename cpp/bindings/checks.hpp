// Argument checks shared by the binding files: wrong sizes and non-finite values become ValueError
// (std::invalid_argument) that names the argument, before any C++ numerics run.
#pragma once

#include <Eigen/Core>
#include <stdexcept>
#include <string>

namespace umdms::bind {

template <class Derived>
void check_vector(const Eigen::MatrixBase<Derived>& x, Eigen::Index n, const char* name) {
  if (x.size() != n)
    throw std::invalid_argument(std::string(name) + " must have length " + std::to_string(n) + ", got " +
                                std::to_string(x.size()));
  if (!x.allFinite()) throw std::invalid_argument(std::string(name) + " contains NaN or inf");
}

inline void check_finite(double x, const char* name) {
  if (!std::isfinite(x)) throw std::invalid_argument(std::string(name) + " must be finite");
}

}  // namespace umdms::bind
