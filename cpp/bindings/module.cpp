// umdms._core: one binding file per concept; this file only ties them together.
#include <pybind11/pybind11.h>

namespace py = pybind11;

void bind_model(py::module_& m);
void bind_statics(py::module_& m);
void bind_integrator(py::module_& m);
void bind_shooting(py::module_& m);
void bind_transcription(py::module_& m);
void bind_sparse(py::module_& m);
void bind_equality_kkt(py::module_& m);

PYBIND11_MODULE(_core, m) {
  m.doc() = "C++ core of umdms: planar multibody model in absolute coordinates and its solvers.";
  bind_model(m);
  bind_statics(m);
  bind_integrator(m);
  bind_shooting(m);
  bind_transcription(m);
  bind_sparse(m);
  bind_equality_kkt(m);
}
