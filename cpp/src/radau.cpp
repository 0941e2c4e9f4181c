#include "umdms/radau.hpp"

#include "umdms/integrator.hpp"  // heap_bytes(ModelData)

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace umdms {

RadauIIA::RadauIIA(int s) : stages(s), A(Mat::Zero(s > 0 ? s : 0, s > 0 ? s : 0)), c(Vec::Zero(s > 0 ? s : 0)) {
  if (s < 1 || s > 3) throw std::invalid_argument("Radau IIA stages must be 1, 2 or 3");
  if (s == 1) {
    A << 1.0;
    c << 1.0;
  } else if (s == 2) {
    A << 5.0 / 12.0, -1.0 / 12.0, 3.0 / 4.0, 1.0 / 4.0;
    c << 1.0 / 3.0, 1.0;
  } else {
    const double r6 = std::sqrt(6.0);
    A << (88.0 - 7.0 * r6) / 360.0, (296.0 - 169.0 * r6) / 1800.0, (-2.0 + 3.0 * r6) / 225.0,
        (296.0 + 169.0 * r6) / 1800.0, (88.0 + 7.0 * r6) / 360.0, (-2.0 - 3.0 * r6) / 225.0,
        (16.0 - r6) / 36.0, (16.0 + r6) / 36.0, 1.0 / 9.0;
    c << (4.0 - r6) / 10.0, (4.0 + r6) / 10.0, 1.0;
  }
  A_inv = A.inverse();
  A_inv2 = A_inv * A_inv;
  e = A_inv.rowwise().sum();
  e2 = A_inv * e;
}

RadauWorkspace::RadauWorkspace(const Model& model, int s) {
  const Index r = model.nq(), m = model.n_constraints(), nu = model.n_inputs(), n = s * (r + m);
  if (s <= 0) return;
  scheme = RadauIIA(s);
  data.reserve(s);
  for (int i = 0; i < s; ++i) data.emplace_back(model);
  Q = V = W = Mat::Zero(r, s);
  L = Mat::Zero(m, s);
  U = Mat::Zero(nu, s);
  w1 = Vec::Zero(s);
  q0 = v0 = vdot0 = Vec::Zero(r);
  lambda0 = Vec::Zero(m);
  S = Mat::Zero(n, n);
  lu = Eigen::PartialPivLU<Mat>(n);
  rhs = dz = Vec::Zero(n);
  rhs_p = sol_p = Mat::Zero(n, 2 * r + 2 * nu);
}

std::size_t RadauWorkspace::heap_bytes() const {
  std::size_t b = data.capacity() * sizeof(ModelData);
  for (const ModelData& d : data) b += umdms::heap_bytes(d);
  const std::size_t doubles = scheme.A.size() * 3 + scheme.c.size() * 3 + Q.size() + V.size() + W.size() + L.size() + U.size() + w1.size() + q0.size() + v0.size() +
                              vdot0.size() + lambda0.size() + S.size() + lu.matrixLU().size() + rhs.size() +
                              dz.size() + rhs_p.size() + sol_p.size();
  return b + doubles * sizeof(double) + 2 * static_cast<std::size_t>(lu.permutationP().size()) * sizeof(int);
}

namespace {

inline double inf_norm(const Vec& x) { return x.size() ? x.lpNorm<Eigen::Infinity>() : 0.0; }

// V, W from Q (the collocation conditions solved for them), the stages evaluated, the scaled residual
// (h² r_i, Φ_i) into ws.rhs. Returns its size in length units: the dynamic rows divided by the largest
// diagonal entry of the dynamic blocks of S.
double stage_residual(const Model& model, RadauWorkspace& ws, const RadauIIA& p, double h, double t) {
  const Index r = model.nq(), m = model.n_constraints(), b = r + m;
  const int s = p.stages;
  const double h2 = h * h;
  // V = (Q − q_n 1ᵀ) A⁻ᵀ / h = (Q A⁻ᵀ − q_n eᵀ) / h, and W alike: written without temporaries
  ws.V.noalias() = ws.Q * p.A_inv.transpose();
  ws.V.noalias() -= ws.q0 * p.e.transpose();
  ws.V /= h;
  ws.W.noalias() = ws.V * p.A_inv.transpose();
  ws.W.noalias() -= ws.v0 * p.e.transpose();
  ws.W /= h;
  double scale = 1e-300;
  for (int i = 0; i < s; ++i) {
    ModelData& d = ws.data[i];
    evaluate(model, d, ws.Q.col(i), ws.V.col(i), ws.W.col(i), ws.L.col(i), t + p.c[i] * h,
             kMass | kForces | kConstraints | kTangent);
    auto dyn = ws.rhs.segment(i * b, r);
    dyn.noalias() = d.M * ws.W.col(i);
    dyn += d.g;
    dyn.noalias() += d.B.transpose() * ws.L.col(i);
    dyn.noalias() -= model.input_matrix() * ws.U.col(i);
    dyn *= h2;
    ws.rhs.segment(i * b + r, m) = d.Phi;
    scale = std::max(scale, (p.A_inv2(i, i) * d.M.diagonal() + (h * p.A_inv(i, i)) * d.Ct.diagonal() +
                             h2 * d.Kt.diagonal()).cwiseAbs().maxCoeff());
  }
  double dyn_norm = 0.0, phi_norm = 0.0;
  for (int i = 0; i < s; ++i) {
    dyn_norm = std::max(dyn_norm, inf_norm(ws.rhs.segment(i * b, r)));
    phi_norm = std::max(phi_norm, inf_norm(ws.rhs.segment(i * b + r, m)));
  }
  return std::max(dyn_norm / scale, phi_norm);
}

// The iteration matrix at the stage values of the last stage_residual (the header's blocks).
void assemble(const Model& model, RadauWorkspace& ws, const RadauIIA& p, double h) {
  const Index r = model.nq(), m = model.n_constraints(), b = r + m;
  const int s = p.stages;
  ws.S.setZero();
  for (int i = 0; i < s; ++i) {
    const ModelData& d = ws.data[i];
    for (int j = 0; j < s; ++j) {
      auto blk = ws.S.block(i * b, j * b, r, r);
      blk = p.A_inv2(i, j) * d.M + (h * p.A_inv(i, j)) * d.Ct;
      if (i == j) blk += (h * h) * d.Kt;
    }
    ws.S.block(i * b, i * b + r, r, m) = d.B.transpose();
    ws.S.block(i * b + r, i * b, m, r) = d.B;
  }
}

// Newton from the stage values in ws.Q, ws.L, whose stage_residual is `residual` when that is finite (ws
// holds its evaluation) and is computed here otherwise; adds its iterations to rep. Steps are halved (up to 10
// times each) while they raise the residual, as generalized-α's (generalized_alpha.cpp says why).
void newton(const Model& model, RadauWorkspace& ws, const RadauIIA& p, double h, double t,
            const NewtonSettings& opt, double residual, StepReport& rep) {
  const Index r = model.nq(), m = model.n_constraints(), b = r + m;
  const int s = p.stages;
  const double h2 = h * h;
  double last = std::numeric_limits<double>::infinity();
  int halvings = 0;
  for (int it = 0;; ++it, ++rep.iterations) {
    rep.residual = (it == 0 && std::isfinite(residual)) ? residual : stage_residual(model, ws, p, h, t);
    if (it > 0 && !(rep.residual <= last) && halvings < 10 && it < opt.max_iter) {
      ws.dz *= 0.5;
      for (int i = 0; i < s; ++i) {
        ws.Q.col(i) += ws.dz.segment(i * b, r);
        ws.L.col(i) += ws.dz.segment(i * b + r, m) / h2;
      }
      ++halvings;
      continue;
    }
    if (!std::isfinite(rep.residual)) return;
    halvings = 0;
    last = rep.residual;
    // never the predictor as the solution: the residual is in length units (generalized_alpha.cpp)
    if (rep.residual <= opt.tol && it > 0) break;
    if (it >= opt.max_iter) return;
    assemble(model, ws, p, h);
    ws.lu.compute(ws.S);
    ws.dz = ws.lu.solve(ws.rhs);
    if (!ws.dz.allFinite()) return;
    for (int i = 0; i < s; ++i) {
      ws.Q.col(i) -= ws.dz.segment(i * b, r);
      ws.L.col(i) -= ws.dz.segment(i * b + r, m) / h2;
    }
  }
  rep.converged = true;
}

}  // namespace

StepReport radau_step(const Model& model, RadauWorkspace& ws, double h, const NewtonSettings& opt, StepState& s) {
  const RadauIIA& p = ws.scheme;
  const int st = p.stages;
  ws.q0 = s.q;
  ws.v0 = s.v;
  ws.vdot0 = s.vdot;
  ws.lambda0 = s.lambda;
  // Predictors, tried in turn until Newton converges: the Taylor polynomial of the start's acceleration
  // at the stage times; constant velocity; the start's positions. Off the slow manifold of a stiff
  // element (an NLP iterate with a strained beam) the start's acceleration is 1e4–1e7 and the polynomial
  // lands far away (generalized_alpha.cpp's step says the same of its own), so it is tried only where its
  // residual is below kPredictorCheck. The residual does not rank the other two: on the flexible
  // benchmark the start's positions have the smaller one and Newton diverges from them, where it
  // converges from constant velocity in four iterations.
  constexpr double kPredictorCheck = 1e-4;
  auto predict = [&](double acceleration, double velocity) {
    for (int i = 0; i < st; ++i) {
      const double dt = p.c[i] * h;
      ws.Q.col(i) = ws.q0 + (velocity * dt) * ws.v0 + (acceleration * 0.5 * dt * dt) * ws.vdot0;
    }
    ws.L = ws.lambda0.replicate(1, st);
  };
  StepReport rep;
  predict(1.0, 1.0);
  const double taylor_residual = stage_residual(model, ws, p, h, s.t);
  const int first = taylor_residual <= kPredictorCheck * (1.0 + inf_norm(ws.q0)) ? 0 : 1;
  for (int k = first; k < 3 && !rep.converged; ++k) {
    if (k > 0) predict(0.0, k == 1 ? 1.0 : 0.0);
    if (k > first) ++rep.iterations;  // a restart after a failed Newton counts as an iteration
    newton(model, ws, p, h, s.t, opt, k == 0 ? taylor_residual : std::nan(""), rep);
  }
  if (!rep.converged) return rep;
  s.t += h;
  s.q = ws.Q.col(st - 1);
  s.v = ws.V.col(st - 1);
  s.vdot = ws.W.col(st - 1);
  s.lambda = ws.L.col(st - 1);
  return rep;
}

bool radau_step_sensitivity(const Model& model, RadauWorkspace& ws, double h, const Eigen::Ref<const Vec>& w1,
                            Sensitivity& ds) {
  const RadauIIA& p = ws.scheme;
  const Index r = model.nq(), m = model.n_constraints(), b = r + m, nu = model.n_inputs();
  const int s = p.stages;
  assemble(model, ws, p, h);  // ws.data is at the solution (the last stage_residual)
  ws.lu.compute(ws.S);
  if (!regular(ws.lu)) return false;
  // With the stage values fixed, V_i depends on q_n through −(1/h) e_i q_n and W_i on (q_n, v_n) through
  // −(1/h²) (A⁻¹e)_i q_n − (1/h) e_i v_n, e = A⁻¹1; the inputs enter the dynamic rows as −h² A u_i.
  const Vec& e = p.e;
  const Vec& e2 = p.e2;
  const Mat& A_in = model.input_matrix();
  ws.rhs_p.setZero();
  for (int i = 0; i < s; ++i) {
    const ModelData& d = ws.data[i];
    auto rows = ws.rhs_p.middleRows(i * b, r);  // − ∂(h² r_i)/∂p · dp
    rows.noalias() = e2[i] * d.M * ds.dq;
    rows.noalias() += (h * e[i]) * d.Ct * ds.dq;
    rows.noalias() += (h * e[i]) * d.M * ds.dv;
    rows.middleCols(2 * r, nu) += ((1.0 - w1[i]) * h * h) * A_in;
    rows.middleCols(2 * r + nu, nu) += (w1[i] * h * h) * A_in;
  }
  ws.sol_p.noalias() = ws.lu.solve(ws.rhs_p);  // (dQ_i, dλ̃_i); not in place, which allocates
  if (!ws.sol_p.allFinite()) return false;
  // dV_s = Σ_j (A⁻¹)_sj (dQ_j − dq_n) / h, computed before dq is overwritten
  ds.hist = -e[s - 1] * ds.dq;
  for (int j = 0; j < s; ++j) ds.hist += p.A_inv(s - 1, j) * ws.sol_p.middleRows(j * b, r);
  ds.dv = ds.hist / h;
  ds.dq = ws.sol_p.middleRows((s - 1) * b, r);
  return true;
}

}  // namespace umdms
