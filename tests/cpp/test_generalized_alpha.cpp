// One generalized-α step and its start, on models read from the model text: a constant acceleration is
// integrated exactly, a linear oscillator converges at second order to its exact solution, and a
// pendulum's steps keep Φ(q) = 0 to the Newton tolerance.
#include <cmath>
#include <string>

#include "check.hpp"
#include "models.hpp"
#include "umdms/generalized_alpha.hpp"
#include "umdms/model_io.hpp"

using namespace umdms;
using umdms::test::initial;
using umdms::test::model_of;

namespace {

// Integrates n steps of h from s (started consistently, pseudo-acceleration at second order).
bool integrate(const Model& model, double rho_inf, double h, int n, StepState& s, double* max_phi = nullptr) {
  GeneralizedAlphaWorkspace ws(model);
  const GeneralizedAlpha p(rho_inf);
  const Vec u = Vec::Zero(model.n_inputs());
  NewtonSettings opt;
  if (!start(model, ws, u, s) || !shift_start(model, ws, p, h, u, u, opt, s, false).converged) return false;
  for (int k = 0; k < n; ++k) {
    if (!step(model, ws, p, h, u, opt, s, false).converged) return false;
    if (max_phi) {
      evaluate(model, ws.data, s.q, s.v, s.a, s.lambda, s.t, kConstraints);
      *max_phi = std::max(*max_phi, ws.data.Phi.cwiseAbs().maxCoeff());
    }
  }
  return true;
}

void constant_acceleration_is_exact() {
  const Model model = model_of("nq 2\ngravity 0.5 -9.81\npoint_mass q0 q1 1.5\n");
  for (double rho : {0.0, 0.8, 1.0}) {
    StepState s = initial(model, Vec2(0.3, 1.0), Vec2(2.0, -1.0));
    const double h = 0.01;
    const int n = 50;
    UMDMS_CHECK(integrate(model, rho, h, n, s), "rho_inf %.1f: a step failed", rho);
    const double t = n * h;
    const Vec2 g(0.5, -9.81), q = Vec2(0.3, 1.0) + t * Vec2(2.0, -1.0) + 0.5 * t * t * g;
    const Vec2 v = Vec2(2.0, -1.0) + t * g;
    UMDMS_CHECK((s.q - q).cwiseAbs().maxCoeff() < 1e-12, "rho_inf %.1f: q off by %.3g", rho, (s.q - q).norm());
    UMDMS_CHECK((s.v - v).cwiseAbs().maxCoeff() < 1e-12, "rho_inf %.1f: v off by %.3g", rho, (s.v - v).norm());
    UMDMS_CHECK(std::abs(s.t - t) < 1e-12, "time %.17g", s.t);
  }
}

void linear_oscillator_converges_at_second_order() {
  // θ̈ = −(k / J) θ = −4 θ: θ(t) = θ0 cos 2t.
  const Model model = model_of("nq 1\ngravity 0 0\nrigid_body =0 =0 q0 1 0 0 2\nrotational_spring =0 q0 8 0 0\n");
  for (double rho : {0.0, 0.8}) {
    double err[3];
    for (int i = 0; i < 3; ++i) {
      const int n = 50 << i;
      StepState s = initial(model, Vec::Constant(1, 0.1), Vec::Zero(1));
      UMDMS_CHECK(integrate(model, rho, 1.0 / n, n, s), "rho_inf %.1f, n %d: a step failed", rho, n);
      err[i] = std::abs(s.q[0] - 0.1 * std::cos(2.0));
    }
    for (int i = 0; i < 2; ++i) {
      const double ratio = err[i] / err[i + 1];
      UMDMS_CHECK(ratio > 3.6 && ratio < 4.4, "rho_inf %.1f: error ratio %.3f per halving of h (errors %.3g, %.3g)",
                  rho, ratio, err[i], err[i + 1]);
    }
  }
}

void pendulum_steps_stay_on_the_constraint() {
  const Model model = model_of(
      "nq 3\ngravity 0 -9.81\nrigid_body q0 q1 q2 1 0.5 0 0.0833333333333333\nhinge =0 =0 q0 q1\n");
  StepState s = initial(model, Vec::Zero(3), Vec::Zero(3));
  double max_phi = 0.0;
  UMDMS_CHECK(integrate(model, 0.8, 0.005, 200, s, &max_phi), "a step failed");
  UMDMS_CHECK(max_phi < 1e-9, "|Phi| reached %.3g", max_phi);
  UMDMS_CHECK(s.q[2] < -0.5, "the pendulum did not fall: theta %.3f", s.q[2]);
}

}  // namespace

int main() {
  constant_acceleration_is_exact();
  linear_oscillator_converges_at_second_order();
  pendulum_steps_stay_on_the_constraint();
  UMDMS_TEST_MAIN_END();
}
