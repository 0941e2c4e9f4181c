#include "umdms/sensitivity.hpp"

namespace umdms {

Sensitivity::Sensitivity(const Model& model)
    : qr(model.nq(), model.n_constraints()), lu_z(model.nq() - model.n_constraints()) {
  const Index r = model.nq(), m = model.n_constraints(), nu = model.n_inputs(), np = 2 * r + 2 * nu;
  const Index nz = r - m;
  dq = dv = dvdot = da = hist = dvdot0 = dv0 = Mat::Zero(r, np);
  dvdot_start = Mat::Zero(r, np);
  rhs = sol = Mat::Zero(r + m, np);
  dBvdot_dq = Mat::Zero(m, r);
  qr_work = Vec::Zero(r);
  N = Mat::Zero(r, nz);
  NtK = NtM = NtC = Mat::Zero(nz, r);
  NtA = Mat::Zero(nz, nu);
  Kz = Mat::Zero(nz, nz);
  rhs_z = y = Mat::Zero(nz, np);
}

namespace {

// dv̇ of the consistent start at t0, whose start matrix ws.lu holds: the differentiated start system
//   M dv̇ + Bᵀ dλ = A du − K_t dq − C_t dv,   B dv̇ = −G dq − 2 D dv,   G = ∂(Bv̇)/∂q + ∂H/∂q, D = ∂(Bv)/∂q,
// with du = duᵏ and the seeds dq = [I 0 0 0], dv = [0 I 0 0], written out by blocks. Writes dvdot.
bool start_derivative(const Model& model, GeneralizedAlphaWorkspace& ws, const StepState& z, Sensitivity& ds,
                      Mat& dvdot) {
  const Index r = model.nq(), m = model.n_constraints(), nu = model.n_inputs();
  ModelData& d = ws.data;
  // ∂(B v̇)/∂q: the constraint-rate kernel evaluated with v̇ in the place of v.
  evaluate(model, d, z.q, z.vdot, ws.zero_r, z.lambda, z.t, kConstraintRate);
  ds.dBvdot_dq = d.dBv_dq;
  evaluate(model, d, z.q, z.v, z.vdot, z.lambda, z.t, kTangent | kConstraintRate);
  ds.dBvdot_dq += d.dHv_dq;  // G
  ds.rhs.setZero();
  ds.rhs.block(0, 0, r, r) = -d.Kt;
  ds.rhs.block(0, r, r, r) = -d.Ct;
  ds.rhs.block(0, 2 * r, r, nu) = model.input_matrix();
  ds.rhs.block(r, 0, m, r) = -ds.dBvdot_dq;
  ds.rhs.block(r, r, m, r) = -2.0 * d.dBv_dq;
  ds.sol = ws.lu.solve(ds.rhs);
  dvdot = ds.sol.topRows(r);
  return dvdot.allFinite();
}

}  // namespace

bool start_sensitivity(const Model& model, GeneralizedAlphaWorkspace& ws, const StepState& s, Sensitivity& ds) {
  const Index r = model.nq();
  ds.dq.setZero();
  ds.dv.setZero();
  ds.dq.leftCols(r).setIdentity();
  ds.dv.middleCols(r, r).setIdentity();
  if (!start_derivative(model, ws, s, ds, ds.dvdot)) return false;
  ds.da = ds.dvdot;
  return true;
}

bool shift_start_sensitivity(const Model& model, GeneralizedAlphaWorkspace& ws, const GeneralizedAlpha& p, double h,
                             double w1_rate, Sensitivity& ds) {
  const double delta = (p.alpha_m - p.alpha_f) * h;
  if (delta == 0.0) return true;
  const Index r = model.nq();
  const double w1 = delta * w1_rate;
  ds.dvdot_start = ds.dvdot;
  if (!step_sensitivity(model, ws, kStartStep, delta, 1.0 - w1, w1, ds)) return false;
  ds.da = ds.dvdot;  // a = v̇ in Newmark's scheme
  ds.dvdot = ds.dvdot_start;
  ds.dq.setZero();
  ds.dv.setZero();
  ds.dq.leftCols(r).setIdentity();
  ds.dv.middleCols(r, r).setIdentity();
  return ds.da.allFinite();
}

namespace {

// X = dq_{n+1} in the null space of B: X = N Y, (Nᵀ K̂ N) Y = Nᵀ rhs, N from the QR in ds.qr (dense).
void null_space_solve(const Model& model, GeneralizedAlphaWorkspace& ws, double bh2, double w0, double w1,
                      Sensitivity& ds) {
  const Index r = model.nq(), nu = model.n_inputs();
  const ModelData& d = ws.data;
  ds.N.setZero();
  ds.N.bottomRows(r - model.n_constraints()).setIdentity();
  ds.qr.householderQ().applyThisOnTheLeft(ds.N, ds.qr_work);
  ds.NtK.noalias() = ds.N.transpose() * ws.S.topLeftCorner(r, r);  // K̂ from step()
  ds.Kz.noalias() = ds.NtK * ds.N;
  ds.lu_z.compute(ds.Kz);
  ds.NtM.noalias() = ds.N.transpose() * d.M;
  ds.NtC.noalias() = ds.N.transpose() * d.Ct;
  ds.NtA.noalias() = ds.N.transpose() * model.input_matrix();
  ds.rhs_z.noalias() = ds.NtM * ds.dvdot0;
  ds.rhs_z.noalias() += ds.NtC * ds.dv0;
  ds.rhs_z *= -bh2;
  ds.rhs_z.middleCols(2 * r, nu) += (bh2 * w0) * ds.NtA;
  ds.rhs_z.middleCols(2 * r + nu, nu) += (bh2 * w1) * ds.NtA;
  ds.y = ds.lu_z.solve(ds.rhs_z);
  ds.dq.noalias() = ds.N * ds.y;
}

// X = dq_{n+1} from the full system [K̂ Bᵀ; B 0] in sparse storage (ws.sparse): O(nnz · np) where
// the null-space products are O(r² np). False where the factorization fails or the solve's backward
// error exceeds 1e-10 (near-singular, or an entry outside the pattern).
bool sparse_kkt_solve(const Model& model, GeneralizedAlphaWorkspace& ws, double bh2, double w0, double w1,
                      Sensitivity& ds) {
  const Index r = model.nq(), m = model.n_constraints(), nu = model.n_inputs();
  const ModelData& d = ws.data;
  ws.S.topRightCorner(r, m) = d.B.transpose();  // B at the converged state (step() leaves its last iterate's)
  ws.S.bottomLeftCorner(m, r) = d.B;
  ws.S.bottomRightCorner(m, m).setZero();
  if (!ws.sparse.factorize(ws.S) || !ws.sparse.load_mass_damping(d.M, d.Ct)) return false;
  auto top = ds.rhs.topRows(r);
  top.noalias() = ws.sparse.M() * ds.dvdot0;
  top.noalias() += ws.sparse.Ct() * ds.dv0;
  top *= -bh2;
  top.middleCols(2 * r, nu) += (bh2 * w0) * model.input_matrix();
  top.middleCols(2 * r + nu, nu) += (bh2 * w1) * model.input_matrix();
  ds.rhs.bottomRows(m).setZero();
  if (!(ws.sparse.solve(ds.rhs, ds.sol) < 1e-10)) return false;
  ds.dq = ds.sol.topRows(r);
  return true;
}

}  // namespace

bool step_sensitivity(const Model& model, GeneralizedAlphaWorkspace& ws, const GeneralizedAlpha& p, double h,
                      double w0, double w1, Sensitivity& ds) {
  const Index m = model.n_constraints();
  const ModelData& d = ws.data;  // M, C_t, B at the converged state of this step
  const double bh2 = p.beta * h * h;

  // The rank of B from the diagonal of R in Bᵀ = Q R: redundant constraints leave a (near) zero. The
  // dense path takes its null-space basis N from the same Q.
  ds.qr.compute(d.B.transpose());
  if (m > 0) {
    const auto R = ds.qr.matrixQR().topLeftCorner(m, m).diagonal().cwiseAbs();
    if (!(R.minCoeff() > 1e-12 * R.maxCoeff())) return false;
  }

  // Parts of dv̇_{n+1}, dv_{n+1} that do not depend on dq_{n+1}.
  ds.hist = ds.dq + h * ds.dv + (h * h * (0.5 - p.beta)) * ds.da;
  ds.dvdot0 = (-(1.0 - p.alpha_m) / bh2 * ds.hist + p.alpha_m * ds.da - p.alpha_f * ds.dvdot) / (1.0 - p.alpha_f);
  ds.dv0 = ds.dv + (h * (1.0 - p.gamma)) * ds.da - (p.gamma / (h * p.beta)) * ds.hist;

  // The sparse solve where the step used it; the dense one decides where it fails (singular or not).
  if (!(ws.sparse_step && sparse_kkt_solve(model, ws, bh2, w0, w1, ds))) {
    null_space_solve(model, ws, bh2, w0, w1, ds);
    if (!regular(ds.lu_z)) return false;
  }
  ds.da = (ds.dq - ds.hist) / bh2;
  ds.dv = ds.dv0 + (p.gamma / (h * p.beta)) * ds.dq;
  ds.dvdot = ds.dvdot0 + ((1.0 - p.alpha_m) / ((1.0 - p.alpha_f) * bh2)) * ds.dq;
  return ds.dq.allFinite() && ds.dv.allFinite();
}

}  // namespace umdms
