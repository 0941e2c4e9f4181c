// The direct transcription NLP: structure and one evaluation.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "checks.hpp"
#include "nlp_common.hpp"
#include "umdms/transcription.hpp"

namespace py = pybind11;
using namespace umdms;
using namespace pybind11::literals;

void bind_transcription(py::module_& m) {
  py::class_<TranscriptionNLP> cls(m, "TranscriptionNLP", "Direct transcription NLP: the generalized-alpha formulas "
                                                      "(or Radau IIA's stage equations) and eqs. (1-3) at every "
                                                      "step as constraints.");
  bind::bind_nlp_common(cls);
  cls.def(py::init([](std::shared_ptr<Model> model, const TranscriptionSettings& settings, const Mat& y_d,
                       const py::list& terms, const std::optional<Vec>& ydot_d0) {
             if (!y_d.allFinite()) throw std::invalid_argument("y_d contains NaN or inf");
             if (ydot_d0 && !ydot_d0->allFinite()) throw std::invalid_argument("ydot_d0 contains NaN or inf");
             return std::make_unique<TranscriptionNLP>(model, settings, y_d, bind::objective_terms(terms),
                                                       ydot_d0 ? *ydot_d0 : Vec());
           }),
           "model"_a.none(false), "settings"_a, "y_d"_a, "objective"_a, "ydot_d0"_a = py::none(),
           "y_d: (K+1, n_y) outputs at the step times; objective: list of (a (2r+s), b (K+1), weight, "
           "terminal[, beams]) (non-empty beams: the strain energy of those beam elements, a and b empty); "
           "ydot_d0: (n_y,) output rate at t0, a condition D(q0) v0 = ydot_d0 (None: no such row).")
      .def(
          "evaluate",
          [](TranscriptionNLP& p, const Eigen::Ref<const Vec>& x, bool with_jacobian) {
            bind::check_vector(x, p.n_variables(), "x");
            Vec c = Vec::Zero(p.n_constraints()), grad = Vec::Zero(p.n_variables());
            Vec jac = Vec::Zero(with_jacobian ? p.n_nonzeros() : 0);
            double f = 0.0;
            {
              py::gil_scoped_release release;
              p.evaluate(x, c, jac, f, grad, with_jacobian);
            }
            const bool ok = c.allFinite() && (!with_jacobian || jac.allFinite());
            py::dict out("ok"_a = ok, "message"_a = ok ? "" : "non-finite constraint or Jacobian values");
            out["c"] = c;
            out["f"] = f;
            out["grad"] = grad;
            if (with_jacobian) out["jac"] = jac;
            return out;
          },
          "x"_a, "with_jacobian"_a = true)
      .def_static(
          "jacobian_nonzeros",
          [](std::shared_ptr<Model> model, int K, const TranscriptionSettings& scheme) {
            if (K < 1) throw std::invalid_argument("the number of steps must be >= 1");
            return TranscriptionNLP::jacobian_nonzeros(model, K, scheme);
          },
          "model"_a.none(false), "K"_a, "scheme"_a = TranscriptionSettings(),
          "The Jacobian entries of the NLP of K steps (with the output rate row at t0) of scheme's method.")
      .def_static(
          "memory_bytes",
          [](std::shared_ptr<Model> model, const TranscriptionSettings& settings) {
            if (settings.K < 1) throw std::invalid_argument("the number of steps must be >= 1");
            return TranscriptionNLP::memory_bytes(model, settings);
          },
          "model"_a.none(false), "settings"_a, "Heap bytes that constructing this NLP allocates.")
      .def_property_readonly("variables_per_step", &TranscriptionNLP::variables_per_step, "variables per step: 4r + m + s (Radau IIA: (stages + 1) r + stages m + s)");
}
