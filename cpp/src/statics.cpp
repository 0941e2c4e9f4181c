#include "umdms/statics.hpp"

#include "format.hpp"
#include "umdms/generalized_alpha.hpp"  // regular()

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>

namespace umdms {

using detail::sci;
namespace {

// Matrix (27) is tested as the integrator's iteration matrix is, by the pivot ratio of its partial-
// pivoting LU (regular()): the rcond() estimate would cost a fifth of the rigid-motion guess.

double inf_norm(const Vec& x) { return x.size() ? x.lpNorm<Eigen::Infinity>() : 0.0; }

// Orthonormal basis of ker(J), J with full column count r.
Mat null_space(const Mat& J, Index* rank_out) {
  if (J.rows() == 0 || J.cols() == 0) {  // Eigen's SVD aborts on an empty matrix
    if (rank_out) *rank_out = 0;
    return Mat::Identity(J.cols(), J.cols());
  }
  Eigen::JacobiSVD<Mat> svd(J, Eigen::ComputeFullV);
  const auto& sv = svd.singularValues();
  const double tol = std::max(J.rows(), J.cols()) * 1e-12 * (sv.size() ? sv[0] : 0.0);
  Index rank = 0;
  for (Index i = 0; i < sv.size(); ++i) rank += sv[i] > tol;
  if (rank_out) *rank_out = rank;
  return svd.matrixV().rightCols(J.cols() - rank);
}

// x minimizing ‖A x − b‖ (the least-norm one); empty where A has no columns (no multipliers and no
// inputs: Eigen's decomposition aborts on an empty matrix).
Vec least_squares(const Mat& A, const Vec& b) {
  if (A.cols() == 0 || A.rows() == 0) return Vec::Zero(A.cols());
  return A.completeOrthogonalDecomposition().solve(b);
}

// Residual of (Φ, y − y_d) at q; leaves B and D in data.
void kinematic_residual(const Model& model, ModelData& d, const Eigen::Ref<const Vec>& q,
                        const Eigen::Ref<const Vec>& y_d, Vec& res, Mat& J) {
  const Index m = model.n_constraints(), ny = model.n_outputs();
  const Vec zr = Vec::Zero(model.nq()), zm = Vec::Zero(m);
  evaluate(model, d, q, zr, zr, zm, 0.0, kConstraints | kOutputs);
  res.head(m) = d.Phi;
  res.tail(ny) = d.y - y_d;
  J.topRows(m) = d.B;
  J.bottomRows(ny) = d.D;
}

}  // namespace

KinematicsResult solve_kinematics(const Model& model, ModelData& d, const Eigen::Ref<const Vec>& y_d,
                                  const Eigen::Ref<const Vec>& q_guess, const NewtonSettings& s) {
  const Index r = model.nq(), k = model.n_constraints() + model.n_outputs();
  KinematicsResult out;
  out.q = q_guess;
  Vec res(k), res_try(k);
  Mat J(k, r), J_try(k, r);
  kinematic_residual(model, d, out.q, y_d, res, J);
  double mu = 1e-10;  // Levenberg–Marquardt damping: tiny near a regular solution, grows at a stall
  for (out.iterations = 0; out.iterations < s.max_iter; ++out.iterations) {
    out.residual = inf_norm(res);
    if (!std::isfinite(out.residual)) break;
    if (out.residual <= s.tol) {
      out.converged = true;
      return out;
    }
    const Mat JJt = J * J.transpose();
    bool accepted = false;
    while (mu < 1e8 && !accepted) {
      Mat Jm = JJt;
      Jm.diagonal().array() += mu * (1.0 + JJt.diagonal().maxCoeff());
      const Vec dq = -J.transpose() * Jm.ldlt().solve(res);
      const Vec q_try = out.q + dq;
      kinematic_residual(model, d, q_try, y_d, res_try, J_try);
      if (res_try.allFinite() && res_try.norm() < res.norm()) {
        out.q = q_try;
        res.swap(res_try);
        J.swap(J_try);
        mu = std::max(mu / 10.0, 1e-14);
        accepted = true;
      } else {
        mu *= 10.0;
      }
    }
    if (!accepted) break;  // no descent at any damping: the nearest reachable point is not a solution
  }
  out.residual = inf_norm(res);
  out.converged = out.residual <= s.tol;
  if (!out.converged)
    out.message = "kinematics did not converge: |(Phi, y - y_d)| = " + sci(out.residual) +
                  " after " + std::to_string(out.iterations) +
                  " iterations (target out of reach, or a singular configuration)";
  return out;
}

namespace {

// Matrix (27) [K_t Bᵀ −A; B 0 0; D 0 0] from data evaluated with kTangent | kConstraints | kOutputs, its
// force rows divided by their largest entries (written to force_scale, r): a stiff element (a beam's
// EA/L of 1e8 N/m) would otherwise set the scale of every pivot, and the O(1) pivots of the rigid
// coordinates would read as singular. The rows of Φ and y are left alone, so a right-hand side that is
// zero in the force rows (the rate (30)) is solved with the factor as it is.
void assemble_equilibrium_jacobian(const Model& model, const ModelData& d, Mat& S, Vec& force_scale) {
  const Index r = model.nq(), m = model.n_constraints(), nu = model.n_inputs(), ny = model.n_outputs();
  S.setZero(r + m + nu, r + m + nu);
  S.topLeftCorner(r, r) = d.Kt;
  S.block(0, r, r, m) = d.B.transpose();
  S.block(0, r + m, r, nu) = -model.input_matrix();
  S.block(r, 0, m, r) = d.B;
  S.block(r + m, 0, ny, r) = d.D;
  force_scale.resize(r);
  for (Index i = 0; i < r; ++i) {
    const double big = S.row(i).cwiseAbs().maxCoeff();
    force_scale[i] = big > 0.0 ? 1.0 / big : 1.0;
  }
  S.topRows(r) = force_scale.asDiagonal() * S.topRows(r);
}

// Newton on (27) for (q, λ, u) from out.q, lam, u; fills out (with the factorized (27) once converged).
void newton_equilibrium(const Model& model, ModelData& d, const Eigen::Ref<const Vec>& y_d, double t, Vec lam,
                        Vec u, const NewtonSettings& s, EquilibriumResult& out) {
  const Index r = model.nq(), m = model.n_constraints(), nu = model.n_inputs(), ny = model.n_outputs();
  const Mat& A = model.input_matrix();
  const Index n = r + m + nu;
  const Vec zr = Vec::Zero(r);
  Vec F(n);
  Mat S = Mat::Zero(n, n);
  auto assemble = [&](const Vec& q, const Vec& l, const Vec& uu) {
    evaluate(model, d, q, zr, zr, l, t, kForces | kConstraints | kOutputs | kTangent);
    F.head(r) = d.g + d.B.transpose() * l - A * uu;
    F.segment(r, m) = d.Phi;
    F.tail(ny) = d.y - y_d;
    const double force_scale = 1.0 + std::max(inf_norm(d.g), inf_norm(A * uu));
    return std::max(inf_norm(F.head(r)) / force_scale, inf_norm(F.tail(m + ny)));
  };
  Vec force_scale(r);
  auto jacobian = [&]() -> const Mat& {  // at the state of the last assemble(), force rows scaled
    assemble_equilibrium_jacobian(model, d, S, force_scale);
    return S;
  };
  double res = assemble(out.q, lam, u);
  bool at_floor = false;  // the last full step moved q by less than tol: what is left is round-off
  for (int it = 0; it < s.max_iter; ++it, ++out.iterations) {
    out.residual = res;
    if (!std::isfinite(res)) break;
    if (res <= s.tol) break;
    const Eigen::PartialPivLU<Mat> lu_S(jacobian());
    if (!regular(lu_S)) {
      out.message = "matrix (27) [K_t B^T -A; B 0 0; D 0 0] is singular at this configuration";
      break;
    }
    Vec scaled_F = F;
    scaled_F.head(r).array() *= force_scale.array();
    const Vec step = -lu_S.solve(scaled_F);
    // A stiff element (a beam's EA/L of 1e8 N/m) turns the rounding of q into force residuals of
    // 1e-8 N, above tol however well q is solved: a correction below tol in length ends the iteration.
    if (inf_norm(step.head(r)) <= s.tol * (1.0 + inf_norm(out.q))) {
      out.q += step.head(r);
      lam += step.segment(r, m);
      u += step.tail(nu);
      res = assemble(out.q, lam, u);
      at_floor = std::isfinite(res);
      ++out.iterations;
      break;
    }
    // Backtracking keeps Newton from leaving the basin on the first, largest steps. It measures the
    // force rows as the step does, divided by their largest Jacobian entries (lengths): in newtons, a
    // stiff element's forces would outweigh the outputs and reject the steps that bring them home.
    const auto merit = [&]() {
      return std::max((F.head(r).array() * force_scale.array()).abs().maxCoeff(), inf_norm(F.tail(m + ny)));
    };
    const double merit0 = merit();
    double alpha = 1.0, res_try = res;
    Vec q_try, l_try, u_try;
    for (int ls = 0; ls < 30; ++ls, alpha *= 0.5) {
      q_try = out.q + alpha * step.head(r);
      l_try = lam + alpha * step.segment(r, m);
      u_try = u + alpha * step.tail(nu);
      res_try = assemble(q_try, l_try, u_try);
      if (std::isfinite(res_try) && merit() < merit0) break;
    }
    out.q = q_try;
    lam = l_try;
    u = u_try;
    res = res_try;
  }
  out.lambda = lam;
  out.u = u;
  out.residual = res;
  out.converged = std::isfinite(res) && (res <= s.tol || at_floor);
  // A residual already within tol leaves Newton no step to find a singular (27): a configuration where
  // the inputs are not determined (an output that no input moves) must not pass as an equilibrium.
  if (out.converged) out.jacobian_lu.compute(jacobian());
  if (out.converged && !regular(out.jacobian_lu)) {
    out.converged = false;
    out.message = "matrix (27) [K_t B^T -A; B 0 0; D 0 0] is singular at the equilibrium: the inputs are not "
                  "determined there (an output that no input moves, or a redundant one)";
  }
  if (!out.converged && out.message.empty())
    out.message = "static equilibrium did not converge: scaled residual " + sci(res) + " after " +
                  std::to_string(out.iterations) + " iterations";
}

bool square_io(const Model& model, EquilibriumResult& out) {
  if (model.n_outputs() == model.n_inputs()) return true;
  out.message = "static equilibrium needs as many outputs as inputs (n_outputs = " +
                std::to_string(model.n_outputs()) + ", n_inputs = " + std::to_string(model.n_inputs()) + ")";
  return false;
}

}  // namespace

EquilibriumResult solve_static_equilibrium(const Model& model, ModelData& d, const Eigen::Ref<const Vec>& y_d,
                                           double t, const Eigen::Ref<const Vec>& q_guess,
                                           const NewtonSettings& s) {
  EquilibriumResult out;
  if (!square_io(model, out)) return out;
  const KinematicsResult kin = solve_kinematics(model, d, y_d, q_guess, s);
  out.q = kin.q;
  out.iterations = kin.iterations;
  if (!kin.converged) {
    out.message = kin.message;
    out.residual = kin.residual;
    return out;
  }
  // Multipliers and inputs at the kinematic solution by least squares, then Newton on (q, λ, u).
  const Vec zr = Vec::Zero(model.nq());
  evaluate(model, d, out.q, zr, zr, Vec::Zero(model.n_constraints()), t, kForces | kConstraints);
  Mat BA(model.nq(), model.n_constraints() + model.n_inputs());
  BA << d.B.transpose(), -model.input_matrix();
  const Vec lu = least_squares(BA, -d.g);
  newton_equilibrium(model, d, y_d, t, lu.head(model.n_constraints()), lu.tail(model.n_inputs()), s, out);
  return out;
}

EquilibriumResult solve_static_equilibrium_near(const Model& model, ModelData& d, const Eigen::Ref<const Vec>& y_d,
                                                double t, const Eigen::Ref<const Vec>& q,
                                                const Eigen::Ref<const Vec>& lambda, const Eigen::Ref<const Vec>& u,
                                                const NewtonSettings& s) {
  EquilibriumResult out;
  if (!square_io(model, out)) return out;
  if (q.size() != model.nq() || lambda.size() != model.n_constraints() || u.size() != model.n_inputs()) {
    out.message = "the guess of (q, lambda, u) has the wrong sizes";
    return out;
  }
  out.q = q;
  newton_equilibrium(model, d, y_d, t, lambda, u, s, out);
  return out;
}

EquilibriumRate equilibrium_rate(const Model& model, ModelData& d, const Eigen::Ref<const Vec>& q,
                                 const Eigen::Ref<const Vec>& lambda, const Eigen::Ref<const Vec>& y_d_dot,
                                 double t) {
  const Index r = model.nq(), nu = model.n_inputs(), ny = model.n_outputs();
  EquilibriumRate out;
  if (ny != nu) {
    out.message = "equilibrium rate needs as many outputs as inputs";
    return out;
  }
  const Vec zr = Vec::Zero(r);
  evaluate(model, d, q, zr, zr, lambda, t, kTangent | kConstraints | kOutputs);
  Mat S;
  Vec force_scale;
  assemble_equilibrium_jacobian(model, d, S, force_scale);
  return equilibrium_rate(model, Eigen::PartialPivLU<Mat>(S), y_d_dot);
}

EquilibriumRate equilibrium_rate(const Model& model, const Eigen::PartialPivLU<Mat>& jacobian_lu,
                                 const Eigen::Ref<const Vec>& y_d_dot) {
  const Index r = model.nq(), m = model.n_constraints(), nu = model.n_inputs(), ny = model.n_outputs();
  EquilibriumRate out;
  if (ny != nu) {
    out.message = "equilibrium rate needs as many outputs as inputs";
    return out;
  }
  if (jacobian_lu.rows() != r + m + nu) {  // e.g. the factor of an equilibrium that did not converge
    out.message = "matrix (27) is not factorized for this model";
    return out;
  }
  if (!regular(jacobian_lu)) {
    out.message = "matrix (27) is singular at this configuration";
    return out;
  }
  Vec rhs = Vec::Zero(r + m + nu);  // g has no explicit time dependence: g_t = 0 in (30)
  rhs.tail(ny) = y_d_dot;
  const Vec x = jacobian_lu.solve(rhs);
  out.q_dot = x.head(r);
  out.lambda_dot = x.segment(r, m);
  out.u_dot = x.tail(nu);
  out.ok = true;
  return out;
}

RigidMotion rigid_motion(const Model& model, ModelData& d, const Eigen::Ref<const Vec>& t, const Mat& Y,
                         const Mat& Ydot, const Eigen::Ref<const Vec>& q_guess, const NewtonSettings& s) {
  const Index K = t.size();
  RigidMotion out;
  out.q = Mat::Zero(K, model.nq());
  out.v = Mat::Zero(K, model.nq());
  out.u = Mat::Zero(K, model.n_inputs());
  out.lambda = Mat::Zero(K, model.n_constraints());
  Vec guess = q_guess, lambda_guess, u_guess;
  for (Index k = 0; k < K; ++k) {
    // From the second node on, Newton starts at the Taylor step of (q, λ, u); the kinematics and the
    // least-squares multipliers (a third of the work per node) only where that does not converge.
    EquilibriumResult eq;
    if (k > 0) eq = solve_static_equilibrium_near(model, d, Y.row(k).transpose(), t[k], guess, lambda_guess, u_guess, s);
    if (!eq.converged) eq = solve_static_equilibrium(model, d, Y.row(k).transpose(), t[k], guess, s);
    if (!eq.converged) {
      out.failed_index = static_cast<int>(k);
      out.message = "at t = " + std::to_string(t[k]) + ": " + eq.message;
      return out;
    }
    const EquilibriumRate rate = equilibrium_rate(model, eq.jacobian_lu, Ydot.row(k).transpose());
    if (!rate.ok) {
      out.failed_index = static_cast<int>(k);
      out.message = "at t = " + std::to_string(t[k]) + ": " + rate.message;
      return out;
    }
    out.q.row(k) = eq.q.transpose();
    out.v.row(k) = rate.q_dot.transpose();
    out.u.row(k) = eq.u.transpose();
    out.lambda.row(k) = eq.lambda.transpose();
    // The next node starts from the first-order Taylor step along the equilibrium motion: its error is
    // O(Δt²) instead of O(Δt), a Newton iteration less at most nodes.
    if (k + 1 < K) {
      const double dt = t[k + 1] - t[k];
      guess = eq.q + dt * rate.q_dot;
      lambda_guess = eq.lambda + dt * rate.lambda_dot;
      u_guess = eq.u + dt * rate.u_dot;
    }
  }
  out.ok = true;
  return out;
}

ZeroDynamics zero_dynamics(const Model& model, ModelData& d, const Eigen::Ref<const Vec>& q, double t,
                           double rest_tol) {
  const Index r = model.nq(), m = model.n_constraints(), nu = model.n_inputs(), ny = model.n_outputs();
  const Mat& A = model.input_matrix();
  ZeroDynamics z;
  const Vec zr = Vec::Zero(r);
  evaluate(model, d, q, zr, zr, Vec::Zero(m), t, kForces | kConstraints | kOutputs);
  if (inf_norm(d.Phi) > rest_tol) {
    z.message = "q violates the constraints: |Phi| = " + sci(inf_norm(d.Phi));
    return z;
  }
  Mat BA(r, m + nu);
  BA << d.B.transpose(), -A;
  const Vec lu = least_squares(BA, -d.g);
  const double rest_res = inf_norm(BA * lu + d.g);
  // The forces of a stiff element carry the rounding of q times its stiffness (1e-8 N on a beam of
  // EA/L = 1e8 N/m): a residual at that floor is rest, whatever rest_tol asks.
  evaluate(model, d, q, zr, zr, lu.head(m), t, kTangent);
  const double floor = 16.0 * std::numeric_limits<double>::epsilon() * d.Kt.cwiseAbs().maxCoeff() * (1.0 + inf_norm(q));
  if (rest_res > rest_tol * (1.0 + inf_norm(d.g)) + floor) {
    z.message = "q is not a rest configuration: no (lambda, u) balances g (residual " + sci(rest_res) + ")";
    return z;
  }
  z.lambda = lu.head(m);
  z.u = lu.tail(nu);
  Mat BD(m + ny, r), BAt(m + nu, r);
  BD << d.B, d.D;
  BAt << d.B, A.transpose();
  Index rank_BD = 0, rank_BA = 0;
  z.N = null_space(BD, &rank_BD);
  z.W = null_space(BAt, &rank_BA);
  if (z.N.cols() != z.W.cols()) {
    z.message = "zero dynamics not square: dim ker[B; D] = " + std::to_string(z.N.cols()) +
                ", dim ker[B; A^T] = " + std::to_string(z.W.cols());
    return z;
  }
  evaluate(model, d, q, zr, zr, z.lambda, t, kMass | kTangent);
  z.Mz = z.W.transpose() * d.M * z.N;
  z.Cz = z.W.transpose() * d.Ct * z.N;
  z.Kz = z.W.transpose() * d.Kt * z.N;
  const Index nz = z.N.cols();
  Mat L = Mat::Zero(2 * nz, 2 * nz), R = Mat::Zero(2 * nz, 2 * nz);
  L.topRightCorner(nz, nz).setIdentity();
  L.bottomLeftCorner(nz, nz) = -z.Kz;
  L.bottomRightCorner(nz, nz) = -z.Cz;
  R.topLeftCorner(nz, nz).setIdentity();
  R.bottomRightCorner(nz, nz) = z.Mz;
  std::vector<std::complex<double>> poles;
  if (nz > 0) {
    Eigen::GeneralizedEigenSolver<Mat> ges(L, R, false);
    const double scale = R.norm();
    for (Index i = 0; i < 2 * nz; ++i) {
      const double beta = ges.betas()[i];
      if (std::abs(beta) > 1e-12 * scale) poles.push_back(ges.alphas()[i] / beta);  // skip infinite roots
    }
  }
  std::sort(poles.begin(), poles.end(), [](auto a, auto b) {
    return a.real() < b.real() || (a.real() == b.real() && a.imag() < b.imag());
  });
  z.poles = Eigen::Map<Eigen::VectorXcd>(poles.data(), static_cast<Index>(poles.size()));
  z.ok = true;
  return z;
}

}  // namespace umdms
