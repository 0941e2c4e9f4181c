#include "umdms/sensitivity.hpp"

namespace umdms {

Sensitivity::Sensitivity(const Model& model) {
  const Index r = model.nq(), m = model.n_constraints(), np = 2 * r + 2 * model.n_inputs();
  dq = dv = dvdot = da = hist = dvdot0 = dv0 = Mat::Zero(r, np);
  dlambda = Mat::Zero(m, np);
  rhs = sol = Mat::Zero(r + m, np);
  dBvdot_dq = Mat::Zero(m, r);
}

void start_sensitivity(const Model& model, GeneralizedAlphaWorkspace& ws, const StepState& s, Sensitivity& ds) {
  const Index r = model.nq(), m = model.n_constraints(), nu = model.n_inputs();
  ModelData& d = ws.data;
  // ∂(B v̇0)/∂q: the constraint-rate kernel evaluated with v̇0 in the place of v.
  evaluate(model, d, s.q, s.vdot, ws.zero_r, s.lambda, s.t, kConstraintRate);
  ds.dBvdot_dq = d.dBv_dq;
  evaluate(model, d, s.q, s.v, s.vdot, s.lambda, s.t, kTangent | kConstraintRate);

  ds.dq.setZero();
  ds.dv.setZero();
  ds.dq.leftCols(r).setIdentity();
  ds.dv.middleCols(r, r).setIdentity();
  // M dv̇ + Bᵀ dλ = A du − K_t dq − C_t dv;  B dv̇ = −(∂(Bv̇)/∂q + ∂H/∂q) dq − 2 ∂(Bv)/∂q dv
  ds.rhs.setZero();
  ds.rhs.block(0, 0, r, r) = -d.Kt;
  ds.rhs.block(0, r, r, r) = -d.Ct;
  ds.rhs.block(0, 2 * r, r, nu) = model.input_matrix();
  ds.rhs.block(r, 0, m, r) = -(ds.dBvdot_dq + d.dHv_dq);
  ds.rhs.block(r, r, m, r) = -2.0 * d.dBv_dq;
  ds.sol = ws.lu.solve(ds.rhs);
  ds.dvdot = ds.sol.topRows(r);
  ds.dlambda = ds.sol.bottomRows(m);
  ds.da = ds.dvdot;
}

void step_sensitivity(const Model& model, GeneralizedAlphaWorkspace& ws, const GeneralizedAlpha& p, double h,
                      double w0, double w1, Sensitivity& ds) {
  const Index r = model.nq(), m = model.n_constraints(), nu = model.n_inputs();
  const ModelData& d = ws.data;  // M, C_t at the converged state of this step
  const double bh2 = p.beta * h * h;
  // Parts of dv̇_{n+1}, dv_{n+1} that do not depend on dq_{n+1}.
  ds.hist = ds.dq + h * ds.dv + (h * h * (0.5 - p.beta)) * ds.da;
  ds.dvdot0 = (-(1.0 - p.alpha_m) / bh2 * ds.hist + p.alpha_m * ds.da - p.alpha_f * ds.dvdot) / (1.0 - p.alpha_f);
  ds.dv0 = ds.dv + (h * (1.0 - p.gamma)) * ds.da - (p.gamma / (h * p.beta)) * ds.hist;

  auto top = ds.rhs.topRows(r);
  top.noalias() = d.M * ds.dvdot0;
  top.noalias() += d.Ct * ds.dv0;
  top *= -bh2;
  top.middleCols(2 * r, nu) += (bh2 * w0) * model.input_matrix();
  top.middleCols(2 * r + nu, nu) += (bh2 * w1) * model.input_matrix();
  ds.rhs.bottomRows(m).setZero();
  ds.sol = ws.lu.solve(ds.rhs);

  ds.dq = ds.sol.topRows(r);
  ds.dlambda = ds.sol.bottomRows(m) / bh2;
  ds.da = (ds.dq - ds.hist) / bh2;
  ds.dv = ds.dv0 + (p.gamma / (h * p.beta)) * ds.dq;
  ds.dvdot = ds.dvdot0 + ((1.0 - p.alpha_m) / ((1.0 - p.alpha_f) * bh2)) * ds.dq;
}

}  // namespace umdms
