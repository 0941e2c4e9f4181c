// The settings of every Newton iteration of the core: the integrator's steps and the projection
// (generalized_alpha.hpp), kinematics and statics (statics.hpp). Each iteration scales its residual so
// that `tol` bounds a length; where it is used says how.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>

namespace umdms {

// The LU of the integrator's step iteration (step_matrix.hpp); the other iterations are dense.
enum class LinearAlgebra { kAutomatic, kDense, kSparse };

struct NewtonSettings {
  double tol = 1e-10;
  int max_iter = 25;
  LinearAlgebra linear_algebra = LinearAlgebra::kAutomatic;
};

// What every iteration assumes of its settings; throws std::invalid_argument naming them as `name`
// (e.g. "settings.newton") otherwise.
inline void check_newton(const NewtonSettings& s, const std::string& name = "newton") {
  if (!(s.tol > 0.0) || !std::isfinite(s.tol)) throw std::invalid_argument(name + ".tol must be a positive finite number");
  if (s.max_iter < 1) throw std::invalid_argument(name + ".max_iter must be >= 1");
}

}  // namespace umdms
