// What the shooting and the transcription NLP bindings share: the objective terms from Python and
// the read-only part of their interface (sizes, Jacobian structure, objective).
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <vector>

#include "checks.hpp"
#include "umdms/shooting.hpp"

namespace umdms::bind {

namespace py = pybind11;

// [(a (2r+s), b (K+1), weight, terminal[, beams]), ...] as built by InverseDynamicsProblem.objective_terms():
// a non-empty beams (indices of beam elements) makes a strain-energy term, with a and b empty. The NLP's
// constructor checks the terms against the model (check_objective, shooting.hpp).
inline std::vector<ObjectiveTerm> objective_terms(const py::list& terms) {
  std::vector<ObjectiveTerm> obj;
  for (const auto& item : terms) {
    auto t = item.cast<py::tuple>();
    if (t.size() != 4 && t.size() != 5)
      throw std::invalid_argument("objective term must be (a, b, weight, terminal) or (a, b, weight, terminal, beams)");
    ObjectiveTerm term{t[0].cast<Vec>(), t[1].cast<Vec>(), t[2].cast<double>(), t[3].cast<bool>(), {}};
    if (t.size() == 5) term.beams = t[4].cast<std::vector<int>>();
    obj.push_back(std::move(term));
  }
  return obj;
}

template <class NLP>
void bind_nlp_common(py::class_<NLP>& cls) {
  using IntVec = Eigen::Matrix<int, Eigen::Dynamic, 1>;
  using namespace pybind11::literals;
  cls.def_property_readonly("n_variables", &NLP::n_variables)
      .def_property_readonly("n_constraints", &NLP::n_constraints)
      .def_property_readonly("n_nonzeros", &NLP::n_nonzeros)
      .def_property_readonly("step", &NLP::step, "the integration step h")
      .def(
          "jacobian_structure",
          [](const NLP& p) {
            return py::make_tuple(Eigen::Map<const IntVec>(p.jacobian_rows().data(), p.n_nonzeros()),
                                  Eigen::Map<const IntVec>(p.jacobian_cols().data(), p.n_nonzeros()));
          },
          "(rows, cols) of the Jacobian triplets, fixed; evaluate() writes values in this order.")
      .def(
          "objective",
          [](const NLP& p, const Eigen::Ref<const Vec>& x) {
            check_vector(x, p.n_variables(), "x");
            Vec grad = Vec::Zero(p.n_variables());
            const double f = p.objective(x, grad);
            return py::make_tuple(f, grad);
          },
          "x"_a, "Objective and its gradient at x (no integration).");
}

}  // namespace umdms::bind
