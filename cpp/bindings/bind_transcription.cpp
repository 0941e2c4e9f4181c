// The direct transcription NLP: structure and one evaluation.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "checks.hpp"
#include "umdms/transcription.hpp"

namespace py = pybind11;
using namespace umdms;
using namespace pybind11::literals;
using IntVec = Eigen::Matrix<int, Eigen::Dynamic, 1>;

void bind_transcription(py::module_& m) {
  py::class_<TranscriptionNLP>(m, "TranscriptionNLP", "Direct transcription NLP: generalized-alpha formulas and "
                                                      "eqs. (1-3) at every step as constraints.")
      .def(py::init([](std::shared_ptr<Model> model, int K, double t0, double tf, double rho_inf, const Mat& y_d,
                       const py::list& terms) {
             if (!y_d.allFinite()) throw std::invalid_argument("y_d contains NaN or inf");
             std::vector<ObjectiveTerm> obj;
             for (const auto& item : terms) {
               auto t = item.cast<py::tuple>();
               obj.push_back(ObjectiveTerm{t[0].cast<Vec>(), t[1].cast<Vec>(), t[2].cast<double>(), t[3].cast<bool>()});
             }
             return std::make_unique<TranscriptionNLP>(model, K, t0, tf, rho_inf, y_d, std::move(obj));
           }),
           "model"_a.none(false), "K"_a, "t0"_a, "tf"_a, "rho_inf"_a, "y_d"_a, "objective"_a,
           "y_d: (K+1, n_y) outputs at the step times; objective: list of (a (2r+s), b (K+1), weight, terminal).")
      .def_property_readonly("n_variables", &TranscriptionNLP::n_variables)
      .def_property_readonly("n_constraints", &TranscriptionNLP::n_constraints)
      .def_property_readonly("n_nonzeros", &TranscriptionNLP::n_nonzeros)
      .def_property_readonly("step", &TranscriptionNLP::step)
      .def_property_readonly("step_size", &TranscriptionNLP::step_size, "variables per step: 4r + m + s")
      .def("jacobian_structure",
           [](const TranscriptionNLP& p) {
             return py::make_tuple(Eigen::Map<const IntVec>(p.jacobian_rows().data(), p.n_nonzeros()),
                                   Eigen::Map<const IntVec>(p.jacobian_cols().data(), p.n_nonzeros()));
           })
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
      .def(
          "objective",
          [](const TranscriptionNLP& p, const Eigen::Ref<const Vec>& x) {
            bind::check_vector(x, p.n_variables(), "x");
            Vec grad = Vec::Zero(p.n_variables());
            const double f = p.objective(x, grad);
            return py::make_tuple(f, grad);
          },
          "x"_a);
}
