// The settings structs of the core, bound with named fields (keyword construction, readable repr), so
// that an NLP or an integration is configured by name rather than by a long positional list.
#include <pybind11/pybind11.h>

#include <string>

#include "umdms/integrator.hpp"
#include "umdms/newton.hpp"
#include "umdms/shooting.hpp"
#include "umdms/transcription.hpp"

namespace py = pybind11;
using namespace umdms;
using namespace pybind11::literals;

namespace {

const char* name_of(LinearAlgebra a) {
  return a == LinearAlgebra::kDense ? "dense" : a == LinearAlgebra::kSparse ? "sparse" : "auto";
}

LinearAlgebra linear_algebra_of(const std::string& name) {
  for (LinearAlgebra a : {LinearAlgebra::kAutomatic, LinearAlgebra::kDense, LinearAlgebra::kSparse})
    if (name == name_of(a)) return a;
  throw std::invalid_argument("newton.linear_algebra must be 'auto', 'dense' or 'sparse', not '" + name + "'");
}

const char* name_of(Method a) { return a == Method::kRadauIIA ? "radau-iia" : "generalized-alpha"; }

Method method_of(const std::string& name) {
  for (Method a : {Method::kGeneralizedAlpha, Method::kRadauIIA})
    if (name == name_of(a)) return a;
  throw std::invalid_argument("method must be 'generalized-alpha' or 'radau-iia', not '" + name + "'");
}

py::str repr(const NewtonSettings& s) {
  return py::str("NewtonSettings(tol={!r}, max_iter={}, linear_algebra={!r})").format(s.tol, s.max_iter, name_of(s.linear_algebra));
}

}  // namespace

void bind_settings(py::module_& m) {
  py::class_<NewtonSettings>(m, "NewtonSettings",
                             "A Newton iteration's stop: tol (a length, see the users) and max_iter; linear_algebra: "
                             "the LU of the integrator's step, 'dense', 'sparse' (O(r) entries, e.g. meshed beams) "
                             "or 'auto' (sparse from r + m >= 64 at a density <= 0.25).")
      .def(py::init([](double tol, int max_iter, const std::string& la) {
             return NewtonSettings{tol, max_iter, linear_algebra_of(la)};
           }),
           py::kw_only(), "tol"_a = NewtonSettings{}.tol, "max_iter"_a = NewtonSettings{}.max_iter,
           "linear_algebra"_a = "auto")
      .def_readwrite("tol", &NewtonSettings::tol)
      .def_readwrite("max_iter", &NewtonSettings::max_iter)
      .def_property(
          "linear_algebra", [](const NewtonSettings& s) { return std::string(name_of(s.linear_algebra)); },
          [](NewtonSettings& s, const std::string& name) { s.linear_algebra = linear_algebra_of(name); })
      .def("__repr__", [](const NewtonSettings& s) { return repr(s); });

  const IntegrationSettings integration_defaults;
  py::class_<IntegrationSettings>(m, "IntegrationSettings",
                                  "Constant step h; method 'generalized-alpha' (from rho_inf) or 'radau-iia' "
                                  "(stages 1, 2 or 3).")
      .def(py::init([](double h, double rho_inf, const NewtonSettings& newton, const std::string& method, int stages) {
             return IntegrationSettings{h, GeneralizedAlpha(rho_inf), newton, method_of(method), stages};
           }),
           py::kw_only(), "h"_a = integration_defaults.h, "rho_inf"_a = integration_defaults.scheme.rho_inf,
           "newton"_a = NewtonSettings{}, "method"_a = "generalized-alpha", "stages"_a = integration_defaults.stages)
      .def_readwrite("h", &IntegrationSettings::h)
      .def_property(
          "rho_inf", [](const IntegrationSettings& s) { return s.scheme.rho_inf; },
          [](IntegrationSettings& s, double rho) { s.scheme = GeneralizedAlpha(rho); })
      .def_readwrite("newton", &IntegrationSettings::newton)
      .def_property(
          "method", [](const IntegrationSettings& s) { return std::string(name_of(s.method)); },
          [](IntegrationSettings& s, const std::string& name) { s.method = method_of(name); })
      .def_readwrite("stages", &IntegrationSettings::stages)
      .def("__repr__", [](const IntegrationSettings& s) {
        return py::str("IntegrationSettings(h={!r}, rho_inf={!r}, newton={}, method={!r}, stages={})")
            .format(s.h, s.scheme.rho_inf, repr(s.newton), name_of(s.method), s.stages);
      });

  const ShootingSettings shooting_defaults;
  py::class_<ShootingSettings>(m, "ShootingSettings",
                               "Direct multiple shooting: N intervals of M steps (method) over [t0, tf].")
      .def(py::init([](int N, int M, double t0, double tf, double rho_inf, const NewtonSettings& newton, int threads,
                       bool dynamic_schedule, const std::string& method, int stages) {
             return ShootingSettings{N, M, t0, tf, rho_inf, newton, threads, dynamic_schedule, method_of(method), stages};
           }),
           py::kw_only(), "N"_a = shooting_defaults.N, "M"_a = shooting_defaults.M, "t0"_a = shooting_defaults.t0,
           "tf"_a = shooting_defaults.tf, "rho_inf"_a = shooting_defaults.rho_inf, "newton"_a = NewtonSettings{},
           "threads"_a = shooting_defaults.threads, "dynamic_schedule"_a = shooting_defaults.dynamic_schedule,
           "method"_a = "generalized-alpha", "stages"_a = shooting_defaults.stages)
      .def_readwrite("N", &ShootingSettings::N)
      .def_readwrite("M", &ShootingSettings::M)
      .def_readwrite("t0", &ShootingSettings::t0)
      .def_readwrite("tf", &ShootingSettings::tf)
      .def_readwrite("rho_inf", &ShootingSettings::rho_inf)
      .def_readwrite("newton", &ShootingSettings::newton)
      .def_readwrite("threads", &ShootingSettings::threads)
      .def_readwrite("dynamic_schedule", &ShootingSettings::dynamic_schedule, "OpenMP schedule of the interval loop")
      .def_property(
          "method", [](const ShootingSettings& s) { return std::string(name_of(s.method)); },
          [](ShootingSettings& s, const std::string& name) { s.method = method_of(name); })
      .def_readwrite("stages", &ShootingSettings::stages)
      .def("__repr__", [](const ShootingSettings& s) {
        return py::str("ShootingSettings(N={}, M={}, t0={!r}, tf={!r}, rho_inf={!r}, newton={}, threads={}, "
                       "dynamic_schedule={}, method={!r}, stages={})")
            .format(s.N, s.M, s.t0, s.tf, s.rho_inf, repr(s.newton), s.threads, s.dynamic_schedule,
                    name_of(s.method), s.stages);
      });

  const TranscriptionSettings dt_defaults;
  py::class_<TranscriptionSettings>(m, "TranscriptionSettings",
                                    "Direct transcription: K steps (method) over [t0, tf].")
      .def(py::init([](int K, double t0, double tf, double rho_inf, const std::string& method, int stages) {
             return TranscriptionSettings{K, t0, tf, rho_inf, method_of(method), stages};
           }),
           py::kw_only(), "K"_a = dt_defaults.K, "t0"_a = dt_defaults.t0, "tf"_a = dt_defaults.tf,
           "rho_inf"_a = dt_defaults.rho_inf, "method"_a = "generalized-alpha", "stages"_a = dt_defaults.stages)
      .def_readwrite("K", &TranscriptionSettings::K)
      .def_readwrite("t0", &TranscriptionSettings::t0)
      .def_readwrite("tf", &TranscriptionSettings::tf)
      .def_readwrite("rho_inf", &TranscriptionSettings::rho_inf)
      .def_property(
          "method", [](const TranscriptionSettings& s) { return std::string(name_of(s.method)); },
          [](TranscriptionSettings& s, const std::string& name) { s.method = method_of(name); })
      .def_readwrite("stages", &TranscriptionSettings::stages)
      .def("__repr__", [](const TranscriptionSettings& s) {
        return py::str("TranscriptionSettings(K={}, t0={!r}, tf={!r}, rho_inf={!r}, method={!r}, stages={})")
            .format(s.K, s.t0, s.tf, s.rho_inf, name_of(s.method), s.stages);
      });
}
