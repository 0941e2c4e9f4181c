// The direct multiple shooting NLP: structure, one evaluation, dense trajectories.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "checks.hpp"
#include "nlp_common.hpp"
#include "umdms/shooting.hpp"

namespace py = pybind11;
using namespace umdms;
using namespace pybind11::literals;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

namespace {

py::dict report_dict(const ShootingReport& r) {
  return py::dict("ok"_a = r.ok, "failed_interval"_a = r.failed_interval,
                  "failed_step"_a = r.integration.failed_step, "residual"_a = r.integration.residual,
                  "newton_iterations"_a = r.newton_iterations, "message"_a = r.message);
}

}  // namespace

void bind_shooting(py::module_& m) {
  py::class_<ShootingNLP> cls(m, "ShootingNLP", "Direct multiple shooting NLP (paper eq. 11-16); one workspace per interval.");
  bind::bind_nlp_common(cls);
  cls.def(py::init([](std::shared_ptr<Model> model, const ShootingSettings& settings, const Mat& y_d,
                       const py::list& terms) {
             if (!y_d.allFinite()) throw std::invalid_argument("y_d contains NaN or inf");
             return std::make_unique<ShootingNLP>(model, settings, y_d, bind::objective_terms(terms));
           }),
           "model"_a.none(false), "settings"_a, "y_d"_a, "objective"_a,
           "y_d: (N+1, n_y) outputs at the nodes; objective: list of (a (2r+s), b (N+1), weight, terminal[, beams]); "
           "non-empty beams: the strain energy of those beam elements (a, b empty).")
      .def_property_readonly("settings", &ShootingNLP::settings)
      .def_static(
          "memory_bytes",
          [](std::shared_ptr<Model> model, const ShootingSettings& settings) {
            return ShootingNLP::memory_bytes(*model, settings);
          },
          "model"_a.none(false), "settings"_a,
          "Heap bytes that constructing this NLP allocates (dense() needs step_states_bytes(model, N M) more).")
      .def_static(
          "jacobian_nonzeros",
          [](std::shared_ptr<Model> model, int N) { return ShootingNLP::jacobian_nonzeros(*model, N); },
          "model"_a.none(false), "N"_a, "The Jacobian entries of the NLP with N intervals.")
      .def(
          "evaluate",
          [](ShootingNLP& p, const Eigen::Ref<const Vec>& x, bool with_jacobian) {
            bind::check_vector(x, p.n_variables(), "x");
            Vec c = Vec::Zero(p.n_constraints()), grad = Vec::Zero(p.n_variables());
            Vec jac = Vec::Zero(with_jacobian ? p.n_nonzeros() : 0);
            double f = 0.0;
            ShootingReport rep;
            {
              py::gil_scoped_release release;
              rep = p.evaluate(x, c, jac, f, grad, with_jacobian);
            }
            py::dict out = report_dict(rep);
            out["c"] = c;
            out["f"] = f;
            out["grad"] = grad;
            if (with_jacobian) out["jac"] = jac;
            return out;
          },
          "x"_a, "with_jacobian"_a = true,
          "Constraints c, Jacobian values jac (nnz), objective f and gradient at x; report fields.")
      .def(
          "objective_hessian",
          [](const ShootingNLP& p, const Eigen::Ref<const Vec>& x) {
            bind::check_vector(x, p.n_variables(), "x");
            const Index nx = p.n_variables() / (p.settings().N + 1);
            Mat blocks(p.n_variables(), nx);
            p.objective_hessian(x, blocks);
            py::array_t<double> out({static_cast<py::ssize_t>(p.settings().N + 1), static_cast<py::ssize_t>(nx),
                                     static_cast<py::ssize_t>(nx)});
            auto o = out.mutable_unchecked<3>();
            for (py::ssize_t k = 0; k <= p.settings().N; ++k)
              for (Index i = 0; i < nx; ++i)
                for (Index j = 0; j < nx; ++j) o(k, i, j) = blocks(k * nx + i, j);
            return out;
          },
          "x"_a,
          "The Gauss-Newton Hessian of the objective at x, node by node: (N+1, 2r+s, 2r+s), exact for squared "
          "linear terms, without the stress term for strain energy (positive semidefinite).")
      .def(
          "dense",
          [](ShootingNLP& p, const Eigen::Ref<const Vec>& x) {
            bind::check_vector(x, p.n_variables(), "x");
            StepStates traj;
            ShootingReport rep;
            {
              py::gil_scoped_release release;
              rep = p.dense(x, traj);
            }
            py::dict out = report_dict(rep);
            out["q"] = RowMat(traj.q.transpose());
            out["v"] = RowMat(traj.v.transpose());
            out["vdot"] = RowMat(traj.vdot.transpose());
            out["lam"] = RowMat(traj.lambda.transpose());
            return out;
          },
          "x"_a, "Every step of every interval from the nodes of x: q, v, vdot (N M + 1, r), lam.");
}
