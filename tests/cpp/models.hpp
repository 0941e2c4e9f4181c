// Models from the model text and a state at rest in them, for the integrator unit tests.
#pragma once

#include <string>
#include <utility>

#include "umdms/generalized_alpha.hpp"
#include "umdms/model_io.hpp"

namespace umdms::test {

inline Model model_of(const std::string& body) { return Model(model_from_text("umdms-model 1\n" + body + "end\n")); }

// (q, v) with zero accelerations and multipliers: what start() completes.
inline StepState initial(const Model& model, Vec q, Vec v) {
  StepState s;
  s.q = std::move(q), s.v = std::move(v);
  s.vdot = s.a = Vec::Zero(model.nq());
  s.lambda = Vec::Zero(model.n_constraints());
  return s;
}

}  // namespace umdms::test
