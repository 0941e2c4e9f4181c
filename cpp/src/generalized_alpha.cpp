#include "umdms/generalized_alpha.hpp"

#include "format.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace umdms {

using detail::sci;

GeneralizedAlpha::GeneralizedAlpha(double rho) : rho_inf(rho) {
  if (!(rho >= 0.0 && rho <= 1.0)) throw std::invalid_argument("rho_inf must lie in [0, 1]");
  alpha_m = (2.0 * rho - 1.0) / (rho + 1.0);
  alpha_f = rho / (rho + 1.0);
  gamma = 0.5 + alpha_f - alpha_m;
  beta = 0.25 * (gamma + 0.5) * (gamma + 0.5);
}

GeneralizedAlphaWorkspace::GeneralizedAlphaWorkspace(const Model& model)
    : data(model),
      S(Mat::Zero(model.nq() + model.n_constraints(), model.nq() + model.n_constraints())),
      lu(model.nq() + model.n_constraints()),
      rhs(Vec::Zero(model.nq() + model.n_constraints())),
      sol(Vec::Zero(model.nq() + model.n_constraints())),
      q_prev(Vec::Zero(model.nq())),
      v_prev(Vec::Zero(model.nq())),
      vdot_prev(Vec::Zero(model.nq())),
      a_prev(Vec::Zero(model.nq())),
      lambda_prev(Vec::Zero(model.n_constraints())),
      zero_r(Vec::Zero(model.nq())),
      u_shifted(Vec::Zero(model.n_inputs())),
      sparse(model) {
  shifted.q = shifted.v = shifted.vdot = shifted.a = zero_r;
  shifted.lambda = Vec::Zero(model.n_constraints());
}

GeneralizedAlpha GeneralizedAlpha::newmark(double gamma, double beta) {
  GeneralizedAlpha p(1.0);
  p.rho_inf = -1.0;  // not a member of the ρ∞ family
  p.alpha_m = p.alpha_f = 0.0;
  p.gamma = gamma;
  p.beta = beta;
  return p;
}

bool regular(const Eigen::PartialPivLU<Mat>& lu) {
  if (lu.rows() == 0) return true;
  const auto pivots = lu.matrixLU().diagonal().cwiseAbs();
  return pivots.allFinite() && pivots.minCoeff() > 1e-12 * pivots.maxCoeff();
}

namespace {

inline double inf_norm(const Vec& x) { return x.size() ? x.lpNorm<Eigen::Infinity>() : 0.0; }

// A sparse solve of a Newton step is taken when its backward error is below this; otherwise the dense
// LU solves the step (a near-singular S, where SparseLU's threshold pivoting loses more than partial pivoting).
constexpr double kSparseBackwardError = 1e-12;

// [M Bᵀ; B 0] into ws.S from ws.data and factorize; false when (numerically) singular.
bool factorize_kkt(GeneralizedAlphaWorkspace& ws, Index r, Index m) {
  ws.S.topLeftCorner(r, r) = ws.data.M;
  ws.S.topRightCorner(r, m) = ws.data.B.transpose();
  ws.S.bottomLeftCorner(m, r) = ws.data.B;
  ws.S.bottomRightCorner(m, m).setZero();
  ws.lu.compute(ws.S);
  return regular(ws.lu);
}

}  // namespace

bool start(const Model& model, GeneralizedAlphaWorkspace& ws, const Eigen::Ref<const Vec>& u, StepState& s) {
  const Index r = model.nq(), m = model.n_constraints();
  ModelData& d = ws.data;
  evaluate(model, d, s.q, s.v, ws.zero_r, s.lambda, s.t, kMass | kForces | kConstraints | kConstraintRate);
  if (!factorize_kkt(ws, r, m)) return false;
  ws.rhs.head(r).noalias() = model.input_matrix() * u;
  ws.rhs.head(r) -= d.g;
  ws.rhs.tail(m).noalias() = -d.dBv_dq * s.v;
  ws.sol = ws.lu.solve(ws.rhs);
  if (!ws.sol.allFinite()) return false;
  s.vdot = ws.sol.head(r);
  s.lambda = ws.sol.tail(m);
  s.a = s.vdot;
  return true;
}

StepReport shift_start(const Model& model, GeneralizedAlphaWorkspace& ws, const GeneralizedAlpha& p, double h,
                       const Eigen::Ref<const Vec>& u, const Eigen::Ref<const Vec>& u_rate,
                       const NewtonSettings& newton, StepState& s, bool tangent_at_solution) {
  const double delta = (p.alpha_m - p.alpha_f) * h;
  if (delta == 0.0) {
    StepReport rep;
    rep.converged = true;
    return rep;
  }
  StepState& z = ws.shifted;
  z.t = s.t;
  z.q = s.q;
  z.v = s.v;
  z.vdot = s.vdot;
  z.a = s.vdot;
  z.lambda = s.lambda;
  ws.u_shifted = u + delta * u_rate;
  const StepReport rep =
      step(model, ws, kStartStep, delta, ws.u_shifted, newton, z, tangent_at_solution);
  if (rep.converged) s.a = z.vdot;
  return rep;
}

namespace {

// The step equations at s.q, s.lambda (the previous state in ws.*_prev): sets s.a, s.v, s.vdot from q
// exactly (no accumulated increments), evaluates ws.data (M, g, Φ, B, K_t, C_t) and writes the scaled
// residual (βh² r, Φ) to ws.rhs. Returns its size in length units: the dynamic rows divided by the
// largest diagonal entry of the dynamic block of S.
double step_residual(const Model& model, GeneralizedAlphaWorkspace& ws, const GeneralizedAlpha& p, double h,
                     const Eigen::Ref<const Vec>& u_next, StepState& s) {
  const Index r = model.nq(), m = model.n_constraints();
  ModelData& d = ws.data;
  const double bh2 = p.beta * h * h;
  const double c_m = (1.0 - p.alpha_m) / (1.0 - p.alpha_f);
  const double c_c = p.gamma * h;
  s.a = (s.q - ws.q_prev - h * ws.v_prev - (h * h * (0.5 - p.beta)) * ws.a_prev) / bh2;
  s.v = ws.v_prev + (h * (1.0 - p.gamma)) * ws.a_prev + (h * p.gamma) * s.a;
  s.vdot = ((1.0 - p.alpha_m) * s.a + p.alpha_m * ws.a_prev - p.alpha_f * ws.vdot_prev) / (1.0 - p.alpha_f);
  evaluate(model, d, s.q, s.v, s.vdot, s.lambda, s.t, kMass | kForces | kConstraints | kTangent);
  ws.rhs.head(r).noalias() = d.M * s.vdot;
  ws.rhs.head(r) += d.g;
  ws.rhs.head(r).noalias() += d.B.transpose() * s.lambda;
  ws.rhs.head(r).noalias() -= model.input_matrix() * u_next;
  ws.rhs.head(r) *= bh2;
  ws.rhs.tail(m) = d.Phi;
  const double sscale = std::max(
      (c_m * d.M.diagonal() + c_c * d.Ct.diagonal() + bh2 * d.Kt.diagonal()).cwiseAbs().maxCoeff(), 1e-300);
  return std::max(inf_norm(ws.rhs.head(r)) / sscale, inf_norm(ws.rhs.tail(m)));
}

// Newton on the step equations from s.q, s.lambda (the predictor), whose step_residual is `residual`
// when that is finite (ws holds its evaluation) and is computed here otherwise. Adds its iterations
// to rep; rep.converged stays false where it fails.
void newton(const Model& model, GeneralizedAlphaWorkspace& ws, const GeneralizedAlpha& p, double h,
            const Eigen::Ref<const Vec>& u_next, const NewtonSettings& opt, StepState& s, bool tangent_at_solution,
            double residual, StepReport& rep) {
  const Index r = model.nq(), m = model.n_constraints();
  ModelData& d = ws.data;
  const double bh2 = p.beta * h * h;
  const double c_m = (1.0 - p.alpha_m) / (1.0 - p.alpha_f);  // βh² β′
  const double c_c = p.gamma * h;                             // βh² γ′
  // Newton's steps are halved (up to 10 times each) while they raise the residual: on a stiff element
  // far from the solution a full step can land at another root of the step equations (rotations 0.5
  // rad off after one step of an NLP iterate with a strained beam) or where Newton does not converge.
  double last_residual = std::numeric_limits<double>::infinity();
  int halvings = 0;
  for (int it = 0;; ++it, ++rep.iterations) {
    rep.residual = (it == 0 && std::isfinite(residual)) ? residual : step_residual(model, ws, p, h, u_next, s);
    if (it > 0 && !(rep.residual <= last_residual) && halvings < 10 && it < opt.max_iter) {
      ws.sol *= 0.5;  // back to the midpoint of the last step
      s.q += ws.sol.head(r);
      s.lambda += ws.sol.tail(m) / bh2;
      ++halvings;
      continue;
    }
    if (!std::isfinite(rep.residual)) return;
    halvings = 0;
    last_residual = rep.residual;
    // The predictor is never accepted as the solution: the residual is in length units (βh² r), so
    // at small h a predictor within tol can still be off by tol/(βh²) in acceleration, and those
    // steps add up (h = 2.5e-5 s: 6.7e-6 rad after 0.3 s instead of 4.8e-8). One Newton correction
    // from the predictor makes the residual quadratically small.
    const bool converged = rep.residual <= opt.tol && it > 0;
    if (converged && !tangent_at_solution) break;
    if (!converged && it >= opt.max_iter) return;

    ws.S.topLeftCorner(r, r) = c_m * d.M + c_c * d.Ct + bh2 * d.Kt;
    if (converged) break;  // the dynamic block at the solution stays for the sensitivity step
    ws.S.topRightCorner(r, m) = d.B.transpose();
    ws.S.bottomLeftCorner(m, r) = d.B;
    ws.S.bottomRightCorner(m, m).setZero();
    if (!(ws.sparse_step && ws.sparse.factorize(ws.S) && ws.sparse.solve(ws.rhs, ws.sol) < kSparseBackwardError)) {
      ws.lu.compute(ws.S);  // dense, or where the sparse factorization failed (then it decides)
      ws.sol = ws.lu.solve(ws.rhs);
    }
    if (!ws.sol.allFinite()) return;  // singular iteration matrix: report, do not iterate on NaN
    s.q -= ws.sol.head(r);
    s.lambda -= ws.sol.tail(m) / bh2;  // the unknown is λ̃ = βh² λ
  }
  rep.converged = true;
}

}  // namespace

StepReport step(const Model& model, GeneralizedAlphaWorkspace& ws, const GeneralizedAlpha& p, double h,
                const Eigen::Ref<const Vec>& u_next, const NewtonSettings& opt, StepState& s,
                bool tangent_at_solution) {
  ws.q_prev = s.q;
  ws.v_prev = s.v;
  ws.vdot_prev = s.vdot;
  ws.a_prev = s.a;
  ws.lambda_prev = s.lambda;
  ws.sparse_step = use_sparse(model, ws.sparse, opt.linear_algebra);
  s.t += h;

  // Predictor: unchanged true acceleration, the closest on smooth motion. A state off the slow
  // manifold of a stiff element (an NLP iterate with a strained beam) has a v̇ of 1e7 rad/s² in the
  // beam's rotations, and that predictor puts them radians off, where Newton may converge to another
  // root (a node turned by 2π: the shear and axial strains are periodic in θ). So a predictor whose
  // residual exceeds kPredictorCheck (length units; smooth motion stays orders below) is compared
  // with q_n, and Newton starts from the one with the smaller residual.
  constexpr double kPredictorCheck = 1e-4;
  const double bh2 = p.beta * h * h;
  s.a = (ws.vdot_prev - p.alpha_m * ws.a_prev) / (1.0 - p.alpha_m);
  s.q = ws.q_prev + h * ws.v_prev + (h * h * (0.5 - p.beta)) * ws.a_prev + bh2 * s.a;
  double residual = step_residual(model, ws, p, h, u_next, s);
  if (!(residual <= kPredictorCheck * (1.0 + inf_norm(ws.q_prev)))) {
    ws.sol.head(model.nq()) = s.q;  // the extrapolated predictor, kept in scratch
    s.q = ws.q_prev;
    const double at_prev = step_residual(model, ws, p, h, u_next, s);
    if (at_prev <= residual || !std::isfinite(residual)) {
      residual = at_prev;
    } else {
      s.q = ws.sol.head(model.nq());
      residual = step_residual(model, ws, p, h, u_next, s);
    }
  }
  StepReport rep;
  newton(model, ws, p, h, u_next, opt, s, tangent_at_solution, residual, rep);
  if (rep.converged) return rep;
  // A state off the slow manifold of a stiff element (an NLP iterate with a strained beam) has a v̇
  // of 1e7 rad/s² in the beam's rotations, and the scheme's v of such an unresolved mode grows to
  // h v̇ for a few steps: extrapolated, either starts Newton 10–100 rad away, where it does not
  // converge. Then Newton starts again from q_n, where the stiff modes sit near their quasi-static
  // values and the slow ones are h v off.
  s.q = ws.q_prev;
  s.lambda = ws.lambda_prev;
  ++rep.iterations;
  newton(model, ws, p, h, u_next, opt, s, tangent_at_solution, std::nan(""), rep);
  return rep;
}

ProjectionReport project(const Model& model, GeneralizedAlphaWorkspace& ws, Vec& q, Vec& v,
                         const NewtonSettings& opt) {
  const Index r = model.nq(), m = model.n_constraints();
  ModelData& d = ws.data;
  ProjectionReport rep;
  ws.q_prev = q;
  evaluate(model, d, q, ws.zero_r, ws.zero_r, Vec::Zero(m), 0.0, kMass | kConstraints);
  const Mat M0 = d.M;
  for (rep.iterations = 0; rep.iterations <= opt.max_iter; ++rep.iterations) {
    rep.residual = inf_norm(d.Phi);
    if (!std::isfinite(rep.residual)) break;
    if (rep.residual <= opt.tol) break;
    if (rep.iterations == opt.max_iter) break;
    d.M = M0;
    if (!factorize_kkt(ws, r, m)) {
      rep.message = "projection: [M B^T; B 0] is singular";
      return rep;
    }
    ws.rhs.head(r).noalias() = -M0 * (q - ws.q_prev);
    ws.rhs.tail(m) = -d.Phi;
    ws.sol = ws.lu.solve(ws.rhs);
    q += ws.sol.head(r);
    evaluate(model, d, q, ws.zero_r, ws.zero_r, Vec::Zero(m), 0.0, kMass | kConstraints);
  }
  if (!(rep.residual <= opt.tol)) {
    rep.message = "projection onto Phi = 0 did not converge: |Phi| = " + sci(rep.residual);
    return rep;
  }
  if (!factorize_kkt(ws, r, m)) {
    rep.message = "projection: [M B^T; B 0] is singular";
    return rep;
  }
  ws.rhs.head(r).noalias() = d.M * v;
  ws.rhs.tail(m).setZero();
  ws.sol = ws.lu.solve(ws.rhs);
  v = ws.sol.head(r);
  rep.converged = true;
  return rep;
}

}  // namespace umdms
