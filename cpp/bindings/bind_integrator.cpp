// Generalized-α: parameters, a stepper object, simulation, the shooting-interval map, projection.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <functional>
#include <limits>
#include <memory>

#include "checks.hpp"
#include "umdms/integrator.hpp"

namespace py = pybind11;
using namespace umdms;
using namespace pybind11::literals;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

namespace {

// What the C++ integrator assumes of its settings, checked before it runs.
const IntegrationSettings& checked(const IntegrationSettings& s) {
  if (!(s.h > 0.0) || !std::isfinite(s.h)) throw std::invalid_argument("settings.h must be a positive finite step");
  if (s.method == Method::kRadauIIA && (s.stages < 1 || s.stages > 3))
    throw std::invalid_argument("settings.stages must be 1, 2 or 3 (Radau IIA)");
  check_newton(s.newton, "settings.newton");
  return s;
}

py::dict report_dict(const IntegrationReport& r) {
  return py::dict("ok"_a = r.ok, "failed_step"_a = r.failed_step, "newton_iterations"_a = r.newton_iterations,
                  "max_step_iterations"_a = r.max_step_iterations, "residual"_a = r.residual,
                  "message"_a = r.message);
}

py::dict trajectory_dict(const StepStates& t) {
  return py::dict("q"_a = RowMat(t.q.transpose()), "v"_a = RowMat(t.v.transpose()),
                  "vdot"_a = RowMat(t.vdot.transpose()), "lam"_a = RowMat(t.lambda.transpose()));
}

// keep_going for a long integration run with the GIL released: Ctrl-C reaches Python's handler at
// once but the handler runs only with the GIL, so take it every kCheckEvery steps and run pending
// handlers; `signalled` says afterwards whether one raised (its exception is then set).
std::function<bool()> signal_check(bool& signalled) {
  return [&signalled] {
    py::gil_scoped_acquire acquire;
    signalled = PyErr_CheckSignals() != 0;
    return !signalled;
  };
}

// Stepper with its own workspace: one object per thread.
struct Stepper {
  std::shared_ptr<Model> model;
  IntegrationSettings set;
  GeneralizedAlphaWorkspace ws;
  Stepper(std::shared_ptr<Model> m, const IntegrationSettings& settings)
      : model(std::move(m)), set(checked(settings)), ws(*model) {
    if (set.method != Method::kGeneralizedAlpha)
      throw std::invalid_argument("settings.method: a Stepper takes generalized-alpha steps only (simulate and "
                                  "shooting_interval run Radau IIA)");
  }
};

}  // namespace

void bind_integrator(py::module_& m) {
  m.def(
      "step_matrix_pattern",
      [](std::shared_ptr<Model> model) {
        SparseStepMatrix s(*model);
        if (!s.built()) s.build(*model);
        return py::make_tuple(s.density(), s.preferred());
      },
      "model"_a.none(false),
      "(density, preferred): the share of nonzeros in the step's iteration matrix [K Bᵀ; B 0] and whether "
      "linear_algebra='auto' factors it sparse.");
  m.def(
      "step_states_bytes",
      [](std::shared_ptr<Model> model, int steps) { return step_states_bytes(*model, steps); },
      "model"_a.none(false), "steps"_a, "Heap bytes of the states (q, v, vdot, lambda) of steps + 1 step times.");
  py::class_<RadauIIA>(m, "RadauIIA", "The Butcher tableau of the s-stage Radau IIA method, s = 1, 2 or 3.")
      .def(py::init<int>(), "stages"_a)
      .def_readonly("stages", &RadauIIA::stages)
      .def_readonly("A", &RadauIIA::A)
      .def_readonly("c", &RadauIIA::c);
  py::class_<GeneralizedAlpha>(m, "GeneralizedAlpha", "Chung-Hulbert parameters from rho_inf in [0, 1].")
      .def(py::init<double>(), "rho_inf"_a)
      .def_readonly("rho_inf", &GeneralizedAlpha::rho_inf)
      .def_readonly("alpha_m", &GeneralizedAlpha::alpha_m)
      .def_readonly("alpha_f", &GeneralizedAlpha::alpha_f)
      .def_readonly("gamma", &GeneralizedAlpha::gamma)
      .def_readonly("beta", &GeneralizedAlpha::beta);

  py::class_<StepState>(m, "StepState", "Integrator state: q, v, vdot (true acceleration), a (pseudo), lam, t.")
      .def_readwrite("q", &StepState::q)
      .def_readwrite("v", &StepState::v)
      .def_readwrite("vdot", &StepState::vdot)
      .def_readwrite("a", &StepState::a)
      .def_readwrite("lam", &StepState::lambda)
      .def_readwrite("t", &StepState::t);
  py::class_<StepReport>(m, "StepReport")
      .def_readonly("converged", &StepReport::converged)
      .def_readonly("iterations", &StepReport::iterations)
      .def_readonly("residual", &StepReport::residual);

  py::class_<Stepper>(m, "Stepper", "Generalized-alpha stepper holding one workspace (not shared between threads).")
      .def(py::init<std::shared_ptr<Model>, const IntegrationSettings&>(), "model"_a.none(false), "settings"_a)
      .def(
          "start",
          [](Stepper& st, const Eigen::Ref<const Vec>& q, const Eigen::Ref<const Vec>& v, double t,
             const Eigen::Ref<const Vec>& u) {
            bind::check_vector(q, st.model->nq(), "q");
            bind::check_vector(v, st.model->nq(), "v");
            bind::check_vector(u, st.model->n_inputs(), "u");
            StepState s;
            s.q = q;
            s.v = v;
            s.t = t;
            s.lambda = Vec::Zero(st.model->n_constraints());
            if (!start(*st.model, st.ws, u, s)) throw std::invalid_argument("[M B^T; B 0] is singular at q");
            return s;
          },
          "q"_a, "v"_a, "t"_a, "u"_a,
          "Consistent start: vdot, lam from (q, v, u(t)); a = vdot (first order for rho_inf < 1: see shift_start).")
      .def(
          "shift_start",
          [](Stepper& st, StepState& s, const Eigen::Ref<const Vec>& u, const Eigen::Ref<const Vec>& u_rate) {
            bind::check_vector(u, st.model->n_inputs(), "u");
            bind::check_vector(u_rate, st.model->n_inputs(), "u_rate");
            bind::check_vector(s.q, st.model->nq(), "state.q");
            bind::check_vector(s.v, st.model->nq(), "state.v");
            bind::check_vector(s.vdot, st.model->nq(), "state.vdot");
            bind::check_vector(s.lambda, st.model->n_constraints(), "state.lam");
            bind::check_finite(s.t, "state.t");
            const StepReport rep = shift_start(*st.model, st.ws, st.set.scheme, st.set.h, u, u_rate, st.set.newton, s, false);
            if (!rep.converged)
              throw std::invalid_argument("second-order start: the step to t + (alpha_m - alpha_f) h did "
                                          "not converge (residual " + std::to_string(rep.residual) + ")");
          },
          "state"_a, "u"_a, "u_rate"_a,
          "After start(): a = vdot at t + (alpha_m - alpha_f) h, what the scheme's a approximates (second-order "
          "start, as simulate and the shooting intervals use); u_rate = du/dt at t.")
      .def(
          "step",
          [](Stepper& st, StepState& s, const Eigen::Ref<const Vec>& u_next) {
            const Index r = st.model->nq();
            bind::check_vector(u_next, st.model->n_inputs(), "u_next");
            bind::check_vector(s.q, r, "state.q");
            bind::check_vector(s.v, r, "state.v");
            bind::check_vector(s.vdot, r, "state.vdot");
            bind::check_vector(s.a, r, "state.a");
            bind::check_vector(s.lambda, st.model->n_constraints(), "state.lam");
            bind::check_finite(s.t, "state.t");
            return step(*st.model, st.ws, st.set.scheme, st.set.h, u_next, st.set.newton, s, false);
          },
          "state"_a, "u_next"_a,
          "Advance state by h in place with u(t + h) = u_next; on failure the state is left at the last Newton iterate.");

  m.def(
      "simulate",
      [](std::shared_ptr<Model> mo, const Eigen::Ref<const Vec>& q0, const Eigen::Ref<const Vec>& v0, double t0,
         const Eigen::Ref<const RowMat>& U, const IntegrationSettings& settings) {
        bind::check_vector(q0, mo->nq(), "q0");
        bind::check_vector(v0, mo->nq(), "v0");
        bind::check_finite(t0, "t0");
        if (U.rows() < 2 || U.cols() != mo->n_inputs())
          throw std::invalid_argument("inputs must have shape (n_steps + 1, s) with n_steps >= 1");
        if (U.rows() > std::numeric_limits<int>::max())  // the step count is an int below
          throw std::invalid_argument("inputs: more than 2^31 - 1 rows");
        if (!U.allFinite()) throw std::invalid_argument("inputs contain NaN or inf");
        const IntegrationSettings& set = checked(settings);
        const Mat Ut = U.transpose();
        StepStates traj(*mo, static_cast<int>(U.rows()) - 1);
        IntegrationReport rep;
        bool signalled = false;
        {
          py::gil_scoped_release release;
          IntegratorWorkspace ws(*mo, set.method == Method::kRadauIIA ? set.stages : 0);
          rep = simulate(*mo, ws, set, t0, q0, v0, Ut, traj, signal_check(signalled));
        }
        if (signalled) throw py::error_already_set();  // KeyboardInterrupt, or what the handler raised
        return py::make_tuple(trajectory_dict(traj), report_dict(rep));
      },
      "model"_a.none(false), "q0"_a, "v0"_a, "t0"_a, "inputs"_a, "settings"_a,
      "Integrate with inputs (n_steps + 1, s) at the step times t0 + j settings.h; returns (trajectory dict, report "
      "dict).");

  m.def(
      "shooting_interval",
      [](std::shared_ptr<Model> mo, const Eigen::Ref<const Vec>& q0, const Eigen::Ref<const Vec>& v0,
         const Eigen::Ref<const Vec>& u0, const Eigen::Ref<const Vec>& u1, double t0, int steps,
         const IntegrationSettings& settings, bool sensitivities, bool store_steps) {
        const Index r = mo->nq(), nu = mo->n_inputs();
        bind::check_vector(q0, r, "q0");
        bind::check_vector(v0, r, "v0");
        bind::check_vector(u0, nu, "u0");
        bind::check_vector(u1, nu, "u1");
        bind::check_finite(t0, "t0");
        if (steps < 1) throw std::invalid_argument("steps (M) must be >= 1");
        const IntegrationSettings& set = checked(settings);
        Vec q_end = Vec::Zero(r), v_end = Vec::Zero(r);
        Mat jac = Mat::Zero(2 * r, 2 * r + 2 * nu);
        StepStates traj = store_steps ? StepStates(*mo, steps) : StepStates();
        IntegrationReport rep;
        bool signalled = false;
        {
          py::gil_scoped_release release;
          IntegratorWorkspace ws(*mo, set.method == Method::kRadauIIA ? set.stages : 0);
          rep = shooting_interval(*mo, ws, set, steps, t0, q0, v0, u0, u1, q_end, v_end,
                                  sensitivities ? &jac : nullptr, store_steps ? &traj : nullptr,
                                  signal_check(signalled));
        }
        if (signalled) throw py::error_already_set();
        py::dict out("q_end"_a = q_end, "v_end"_a = v_end, "report"_a = report_dict(rep));
        if (sensitivities) out["jacobian"] = jac;
        if (store_steps) out["steps"] = trajectory_dict(traj);
        return out;
      },
      "model"_a.none(false), "q0"_a, "v0"_a, "u0"_a, "u1"_a, "t0"_a, "steps"_a, "settings"_a, "sensitivities"_a = true,
      "store_steps"_a = false,
      "Shooting interval map; jacobian (2r, 2r + 2s) = d(q_end, v_end)/d(q0, v0, u0, u1).");

  m.def(
      "project_state",
      [](std::shared_ptr<Model> mo, const Eigen::Ref<const Vec>& q, const Eigen::Ref<const Vec>& v,
         const NewtonSettings& newton) {
        bind::check_vector(q, mo->nq(), "q");
        bind::check_vector(v, mo->nq(), "v");
        check_newton(newton);
        Vec qq = q, vv = v;
        ProjectionReport rep;
        {
          py::gil_scoped_release release;
          GeneralizedAlphaWorkspace ws(*mo);
          rep = project(*mo, ws, qq, vv, newton);
        }
        return py::make_tuple(qq, vv, rep.converged, rep.message);
      },
      "model"_a.none(false), "q"_a, "v"_a, "newton"_a = NewtonSettings{1e-12, 50},
      "Mass-orthogonal projection onto Phi = 0 and B v = 0: returns (q, v, converged, message).");
}
