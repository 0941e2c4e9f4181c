#include "umdms/integrator.hpp"

#include "format.hpp"

#include <algorithm>

namespace umdms {

using detail::sci;

StepStates::StepStates(const Model& model, int steps)
    : q(Mat::Zero(model.nq(), steps + 1)),
      v(Mat::Zero(model.nq(), steps + 1)),
      vdot(Mat::Zero(model.nq(), steps + 1)),
      lambda(Mat::Zero(model.n_constraints(), steps + 1)) {}

IntegratorWorkspace::IntegratorWorkspace(const Model& model, int radau_stages)
    : ga(model), radau(model, radau_stages), sens(model), u(Vec::Zero(model.n_inputs())), u_rate(Vec::Zero(model.n_inputs())) {
  state.q = state.v = state.vdot = state.a = Vec::Zero(model.nq());
  state.lambda = Vec::Zero(model.n_constraints());
}

namespace {

template <class Derived>
std::size_t bytes(const Eigen::PlainObjectBase<Derived>& x) {
  return static_cast<std::size_t>(x.size()) * sizeof(typename Derived::Scalar);
}
template <class M>
std::size_t bytes(const Eigen::PartialPivLU<M>& lu) {
  return bytes(lu.matrixLU()) + static_cast<std::size_t>(lu.permutationP().size()) * sizeof(int) * 2;
}
template <class M>
std::size_t bytes(const Eigen::HouseholderQR<M>& qr) {
  return bytes(qr.matrixQR()) + bytes(qr.hCoeffs());
}
template <class... T>
std::size_t sum(const T&... x) {
  return (bytes(x) + ... + std::size_t{0});
}
std::size_t bytes(const StepState& s) { return sum(s.q, s.v, s.vdot, s.a, s.lambda); }

}  // namespace

std::size_t heap_bytes(const ModelData& d) {
  return sum(d.M, d.g, d.Kt, d.Ct, d.Phi, d.B, d.dBv_dq, d.dHv_dq, d.y, d.D, d.dDv_dq);
}

std::size_t heap_bytes(const IntegratorWorkspace& ws) {
  const GeneralizedAlphaWorkspace& g = ws.ga;
  const Sensitivity& d = ws.sens;
  return heap_bytes(g.data) + sum(g.S, g.lu, g.rhs, g.sol, g.q_prev, g.v_prev, g.vdot_prev, g.a_prev, g.lambda_prev, g.zero_r, g.u_shifted) +
         g.sparse.heap_bytes() + ws.radau.heap_bytes() + bytes(g.shifted) + bytes(ws.state) + sum(ws.u, ws.u_rate) +
         sum(d.dq, d.dv, d.dvdot, d.da, d.hist, d.dvdot0, d.dv0, d.dvdot_start, d.rhs, d.sol, d.dBvdot_dq, d.qr,
             d.qr_work, d.N, d.NtK, d.NtM, d.NtC, d.NtA, d.Kz, d.lu_z, d.rhs_z, d.y);
}

std::size_t step_states_bytes(const Model& model, int steps) {
  const std::size_t cols = static_cast<std::size_t>(steps) + 1;
  return cols * (3 * static_cast<std::size_t>(model.nq()) + model.n_constraints()) * sizeof(double);
}

namespace {

void store(const StepState& s, StepStates* traj, int j) {
  if (!traj) return;
  traj->q.col(j) = s.q;
  traj->v.col(j) = s.v;
  traj->vdot.col(j) = s.vdot;
  traj->lambda.col(j) = s.lambda;
}

bool begin(const Model& model, IntegratorWorkspace& ws, double t0, const Eigen::Ref<const Vec>& q0,
           const Eigen::Ref<const Vec>& v0, IntegrationReport& rep) {
  ws.state.t = t0;
  ws.state.q = q0;
  ws.state.v = v0;
  ws.state.lambda.setZero();
  if (!start(model, ws.ga, ws.u, ws.state)) {
    rep.failed_step = 0;
    const ModelData& d = ws.ga.data;
    rep.message = (d.M.allFinite() && d.g.allFinite() && d.B.allFinite())
                      ? "consistent start failed: [M B^T; B 0] is singular at q0 (a free direction without "
                        "mass, or redundant constraints)"
                      : "consistent start failed: non-finite M, g or B at (q0, v0) (a translational spring of "
                        "zero length?)";
    return false;
  }
  return true;
}

// a0 to second order (shift_start), with u(t) = ws.u + (t − t0) ws.u_rate near t0.
bool shift(const Model& model, IntegratorWorkspace& ws, const IntegrationSettings& set, bool tangent,
           IntegrationReport& rep) {
  const StepReport sr = shift_start(model, ws.ga, set.scheme, set.h, ws.u, ws.u_rate, set.newton, ws.state, tangent);
  rep.newton_iterations += sr.iterations;
  if (sr.converged) return true;
  rep.failed_step = 0;
  rep.residual = sr.residual;
  rep.message = "second-order start failed: Newton did not converge in the step to t0 + "
                "(alpha_m - alpha_f) h: residual " + sci(sr.residual) + " after " + std::to_string(sr.iterations) +
                " iterations";
  return false;
}

// t_end: the time the failed step was to reach
bool accepted(const StepReport& sr, double t_end, int n, IntegrationReport& rep) {
  rep.newton_iterations += sr.iterations;
  rep.max_step_iterations = std::max(rep.max_step_iterations, sr.iterations);
  if (sr.converged) return true;
  rep.failed_step = n;
  rep.residual = sr.residual;
  rep.message = "Newton did not converge in step " + std::to_string(n) + " (t = " + std::to_string(t_end) +
                "): residual " + sci(sr.residual) + " after " + std::to_string(sr.iterations) + " iterations";
  return false;
}

bool advance(const Model& model, IntegratorWorkspace& ws, const IntegrationSettings& set, int n, bool tangent,
             IntegrationReport& rep) {
  const StepReport sr = step(model, ws.ga, set.scheme, set.h, ws.u, set.newton, ws.state, tangent);
  return accepted(sr, ws.state.t, n, rep);  // step() has advanced the time, converged or not
}

// A Radau IIA step with u linear from u_a at its start to u_b at its end.
bool radau_advance(const Model& model, IntegratorWorkspace& ws, const IntegrationSettings& set, int n,
                   const Eigen::Ref<const Vec>& u_a, const Eigen::Ref<const Vec>& u_b, IntegrationReport& rep) {
  RadauWorkspace& rw = ws.radau;
  for (int i = 0; i < rw.scheme.stages; ++i) rw.U.col(i) = (1.0 - rw.scheme.c[i]) * u_a + rw.scheme.c[i] * u_b;
  const double t_end = ws.state.t + set.h;  // radau_step advances the state only where it converges
  return accepted(radau_step(model, rw, set.h, set.newton, ws.state), t_end, n, rep);
}

// Whether the workspace holds the Radau IIA stages the settings ask for.
bool radau_ready(const IntegratorWorkspace& ws, const IntegrationSettings& set, IntegrationReport& rep) {
  if (set.method != Method::kRadauIIA) return true;
  if (set.stages < 1 || set.stages > 3) {
    rep.message = "Radau IIA stages must be 1, 2 or 3, not " + std::to_string(set.stages);
    return false;
  }
  if (ws.radau.scheme.stages == set.stages) return true;
  rep.message = "the integrator workspace holds " + std::to_string(ws.radau.scheme.stages) +
                " Radau IIA stages, the settings ask for " + std::to_string(set.stages);
  return false;
}

IntegrationReport singular_sensitivity(IntegrationReport& rep, int n) {
  rep.failed_step = n;
  rep.message = "sensitivities do not exist at step " + std::to_string(n) +
                ": the iteration matrix is singular on the constraint manifold (redundant constraints, or a "
                "free direction without mass or stiffness)";
  return rep;
}

IntegrationReport& interrupted(IntegrationReport& rep, int n) {
  rep.failed_step = n;
  rep.message = "interrupted at step " + std::to_string(n);
  return rep;
}

// The end of a successful interval: its end state and, when asked for, its derivative.
IntegrationReport& finish(const IntegratorWorkspace& ws, Eigen::Ref<Vec> q_end, Eigen::Ref<Vec> v_end, Mat* jac,
                          IntegrationReport& rep) {
  const Index r = ws.state.q.size();
  q_end = ws.state.q;
  v_end = ws.state.v;
  if (jac) {
    jac->topRows(r) = ws.sens.dq;
    jac->bottomRows(r) = ws.sens.dv;
  }
  rep.ok = true;
  return rep;
}

// The Radau IIA interval from the consistent start in ws.state: no shift of the start (a step reads
// q_n, v_n only; v̇, λ at t0 are the predictor's and the stored state's), so the derivative starts from
// the identity on (q0, v0).
IntegrationReport radau_interval(const Model& model, IntegratorWorkspace& ws, const IntegrationSettings& set,
                                 int steps, const Eigen::Ref<const Vec>& u0, const Eigen::Ref<const Vec>& u1,
                                 Eigen::Ref<Vec> q_end, Eigen::Ref<Vec> v_end, Mat* jac, StepStates* traj,
                                 const std::function<bool()>& keep_going, IntegrationReport& rep) {
  const Index r = model.nq();
  RadauWorkspace& rw = ws.radau;
  if (jac) {
    ws.sens.dq.setZero();
    ws.sens.dv.setZero();
    ws.sens.dq.leftCols(r).setIdentity();
    ws.sens.dv.middleCols(r, r).setIdentity();
  }
  store(ws.state, traj, 0);
  for (int n = 1; n <= steps; ++n) {
    if (keep_going && n % kCheckEvery == 0 && !keep_going()) return interrupted(rep, n);
    const double wa = static_cast<double>(n - 1) / steps, wb = static_cast<double>(n) / steps;
    ws.u = (1.0 - wa) * u0 + wa * u1;  // u at the step's ends; ws.u_rate is scratch here
    ws.u_rate = (1.0 - wb) * u0 + wb * u1;
    if (!radau_advance(model, ws, set, n, ws.u, ws.u_rate, rep)) return rep;
    if (jac) {
      for (int i = 0; i < rw.scheme.stages; ++i) rw.w1[i] = wa + rw.scheme.c[i] / steps;
      if (!radau_step_sensitivity(model, rw, set.h, rw.w1, ws.sens)) return singular_sensitivity(rep, n);
    }
    store(ws.state, traj, n);
  }
  return finish(ws, q_end, v_end, jac, rep);
}

}  // namespace

IntegrationReport shooting_interval(const Model& model, IntegratorWorkspace& ws, const IntegrationSettings& set,
                                    int steps, double t0, const Eigen::Ref<const Vec>& q0,
                                    const Eigen::Ref<const Vec>& v0, const Eigen::Ref<const Vec>& u0,
                                    const Eigen::Ref<const Vec>& u1, Eigen::Ref<Vec> q_end, Eigen::Ref<Vec> v_end,
                                    Mat* jac, StepStates* traj, const std::function<bool()>& keep_going) {
  IntegrationReport rep;
  if (steps < 1) {
    rep.message = "a shooting interval needs steps >= 1";
    return rep;
  }
  if (!radau_ready(ws, set, rep)) return rep;
  ws.u = u0;
  if (!begin(model, ws, t0, q0, v0, rep)) return rep;
  if (set.method == Method::kRadauIIA) return radau_interval(model, ws, set, steps, u0, u1, q_end, v_end, jac, traj,
                                                             keep_going, rep);
  if (jac && !start_sensitivity(model, ws.ga, ws.state, ws.sens)) return singular_sensitivity(rep, 0);
  const double length = steps * set.h;
  ws.u_rate = (u1 - u0) / length;
  if (!shift(model, ws, set, jac != nullptr, rep)) return rep;
  if (jac && !shift_start_sensitivity(model, ws.ga, set.scheme, set.h, 1.0 / length, ws.sens))
    return singular_sensitivity(rep, 0);
  store(ws.state, traj, 0);
  for (int n = 1; n <= steps; ++n) {
    if (keep_going && n % kCheckEvery == 0 && !keep_going()) return interrupted(rep, n);
    const double w1 = static_cast<double>(n) / steps, w0 = 1.0 - w1;  // eq. (19) at t_n
    ws.u = w0 * u0 + w1 * u1;
    if (!advance(model, ws, set, n, jac != nullptr, rep)) return rep;
    if (jac && !step_sensitivity(model, ws.ga, set.scheme, set.h, w0, w1, ws.sens)) return singular_sensitivity(rep, n);
    store(ws.state, traj, n);
  }
  return finish(ws, q_end, v_end, jac, rep);
}

IntegrationReport simulate(const Model& model, IntegratorWorkspace& ws, const IntegrationSettings& set, double t0,
                           const Eigen::Ref<const Vec>& q0, const Eigen::Ref<const Vec>& v0,
                           const Eigen::Ref<const Mat>& U, StepStates& traj,
                           const std::function<bool()>& keep_going) {
  IntegrationReport rep;
  if (!radau_ready(ws, set, rep)) return rep;
  ws.u = U.col(0);
  if (!begin(model, ws, t0, q0, v0, rep)) return rep;
  if (set.method == Method::kRadauIIA) {
    store(ws.state, &traj, 0);
    for (int n = 1; n < U.cols(); ++n) {
      if (keep_going && n % kCheckEvery == 0 && !keep_going()) return interrupted(rep, n);
      if (!radau_advance(model, ws, set, n, U.col(n - 1), U.col(n), rep)) return rep;
      store(ws.state, &traj, n);
    }
    rep.ok = true;
    return rep;
  }
  if (U.cols() > 1) ws.u_rate = (U.col(1) - U.col(0)) / set.h;
  else ws.u_rate.setZero();
  if (!shift(model, ws, set, false, rep)) return rep;
  store(ws.state, &traj, 0);
  for (int n = 1; n < U.cols(); ++n) {
    if (keep_going && n % kCheckEvery == 0 && !keep_going()) return interrupted(rep, n);
    ws.u = U.col(n);
    if (!advance(model, ws, set, n, false, rep)) return rep;
    store(ws.state, &traj, n);
  }
  rep.ok = true;
  return rep;
}

}  // namespace umdms
