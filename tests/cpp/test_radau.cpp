// The Radau IIA tableaus and steps of radau.hpp, on models read from the model text: the tableaus meet
// the collocation order conditions, a linear oscillator converges at order 2s − 1, a stiff one is damped
// within a step (L-stability), and a pendulum's swing converges at fifth order.
#include <cmath>
#include <string>

#include "check.hpp"
#include "models.hpp"
#include "umdms/model_io.hpp"
#include "umdms/radau.hpp"

using namespace umdms;
using umdms::test::initial;
using umdms::test::model_of;

namespace {

bool integrate(const Model& model, int stages, double h, int n, StepState& s) {
  RadauWorkspace ws(model, stages);
  ws.U.setZero();
  NewtonSettings opt;
  opt.tol = 1e-13;
  for (int k = 0; k < n; ++k) {
    if (!radau_step(model, ws, h, opt, s).converged) return false;
  }
  return true;
}

// B(2s − 1): Σ b_i c_i^(k−1) = 1/k (b the last row of A), and C(s): Σ_j a_ij c_j^(k−1) = c_i^k / k.
void tableaus_meet_the_order_conditions() {
  for (int s = 1; s <= 3; ++s) {
    const RadauIIA p(s);
    for (int k = 1; k <= 2 * s - 1; ++k) {
      double sum = 0.0;
      for (int i = 0; i < s; ++i) sum += p.A(s - 1, i) * std::pow(p.c[i], k - 1);
      UMDMS_CHECK(std::abs(sum - 1.0 / k) < 1e-14, "s = %d: B(%d) off by %.3g", s, k, sum - 1.0 / k);
    }
    for (int k = 1; k <= s; ++k)
      for (int i = 0; i < s; ++i) {
        double sum = 0.0;
        for (int j = 0; j < s; ++j) sum += p.A(i, j) * std::pow(p.c[j], k - 1);
        UMDMS_CHECK(std::abs(sum - std::pow(p.c[i], k) / k) < 1e-14, "s = %d: C(%d) off in row %d", s, k, i);
      }
    UMDMS_CHECK(std::abs(p.c[s - 1] - 1.0) < 1e-15, "s = %d: c_s = %.17g", s, p.c[s - 1]);
    UMDMS_CHECK(((p.A * p.A_inv) - Mat::Identity(s, s)).cwiseAbs().maxCoeff() < 1e-13, "s = %d: A_inv", s);
  }
}

void linear_oscillator_converges_at_order_2s_minus_1() {
  // θ̈ = −4 θ: θ(t) = θ0 cos 2t; at t = 1 the error of s stages falls 2^(2s−1) per halving of h.
  const Model model = model_of("nq 1\ngravity 0 0\nrigid_body =0 =0 q0 1 0 0 2\nrotational_spring =0 q0 8 0 0\n");
  for (int stages = 1; stages <= 3; ++stages) {
    double err[2];
    for (int i = 0; i < 2; ++i) {
      const int n = 20 << i;
      StepState s = initial(model, Vec::Constant(1, 0.1), Vec::Zero(1));
      UMDMS_CHECK(integrate(model, stages, 1.0 / n, n, s), "s = %d, n %d: a step failed", stages, n);
      err[i] = std::abs(s.q[0] - 0.1 * std::cos(2.0));
    }
    const double order = std::log2(err[0] / err[1]);
    UMDMS_CHECK(std::abs(order - (2 * stages - 1)) < 0.25, "s = %d: observed order %.3f (errors %.3g, %.3g)", stages,
                order, err[0], err[1]);
  }
}

void stiff_oscillator_is_damped_within_a_step() {
  // ω = 1e4 rad/s at h = 0.01 s (ωh = 100): |R(iωh)| ≤ 0.06 for s ≤ 3 (R(∞) = 0), so the amplitude falls
  // at least 15× per step, where generalized-α keeps ρ∞ of it.
  const Model model = model_of("nq 1\ngravity 0 0\nrigid_body =0 =0 q0 1 0 0 1\nrotational_spring =0 q0 1e8 0 0\n");
  for (int stages = 1; stages <= 3; ++stages) {
    StepState s = initial(model, Vec::Constant(1, 0.1), Vec::Zero(1));
    UMDMS_CHECK(integrate(model, stages, 0.01, 3, s), "s = %d: a step failed", stages);
    UMDMS_CHECK(std::abs(s.q[0]) < 0.1 / 3000.0 && std::abs(s.v[0]) < 0.1 * 1e4 / 3000.0,
                "s = %d: not damped after 3 steps: q %.3g, v %.3g", stages, s.q[0], s.v[0]);
  }
}

void pendulum_swing_converges_at_fifth_order() {
  // Hinged at its body node the pendulum's constraints are linear in q: the angle converges like an
  // ODE's, 2^5 per halving at s = 3 (reference: h/8).
  const Model model = model_of(
      "nq 3\ngravity 0 -9.81\nrigid_body q0 q1 q2 1 0.5 0 0.0833333333333333\nhinge =0 =0 q0 q1\n");
  double theta[3];
  const int steps[3] = {20, 40, 160};
  for (int i = 0; i < 3; ++i) {
    StepState s = initial(model, Vec::Zero(3), Vec::Zero(3));
    UMDMS_CHECK(integrate(model, 3, 1.0 / steps[i], steps[i], s), "n %d: a step failed", steps[i]);
    UMDMS_CHECK(std::abs(s.q[0]) < 1e-12 && std::abs(s.q[1]) < 1e-12, "the hinge moved: %.3g %.3g", s.q[0], s.q[1]);
    theta[i] = s.q[2];
  }
  const double order = std::log2(std::abs(theta[0] - theta[2]) / std::abs(theta[1] - theta[2]));
  UMDMS_CHECK(order > 4.5 && order < 5.6, "observed order %.3f (theta %.12f, %.12f, %.12f)", order, theta[0], theta[1],
              theta[2]);
}

}  // namespace

int main() {
  tableaus_meet_the_order_conditions();
  linear_oscillator_converges_at_order_2s_minus_1();
  stiff_oscillator_is_damped_within_a_step();
  pendulum_swing_converges_at_fifth_order();
  UMDMS_TEST_MAIN_END();
}
