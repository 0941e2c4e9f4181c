// Time integration over a horizon: the shooting-interval map with its exact derivative, and a
// plain simulation with inputs sampled at the step times. Both drive start()/step() of
// generalized_alpha.hpp or radau_step() of radau.hpp and never allocate after the workspace is built.
#pragma once

#include <cstddef>
#include <functional>
#include <string>

#include "umdms/generalized_alpha.hpp"
#include "umdms/radau.hpp"
#include "umdms/sensitivity.hpp"

namespace umdms {

// The scheme of an integration: the paper's generalized-α (second order), or Radau IIA (radau.hpp).
enum class Method { kGeneralizedAlpha, kRadauIIA };

struct IntegrationSettings {
  double h = 1e-3;                   // constant step
  GeneralizedAlpha scheme{0.8};      // from ρ∞ (generalized-α)
  NewtonSettings newton;
  Method method = Method::kGeneralizedAlpha;
  int stages = 3;                    // Radau IIA's, 1 … 3; the workspace must be built with as many
};

struct IntegrationReport {
  bool ok = false;
  int failed_step = -1;              // step index n (0: the consistent start) where it failed
  int newton_iterations = 0;         // total over all steps
  int max_step_iterations = 0;
  double residual = 0.0;             // at failure: the residual that remained
  std::string message;
};

// States at the step times t0 + j h, j = 0 … n: columns.
struct StepStates {
  StepStates() = default;
  StepStates(const Model& model, int steps);
  Mat q, v, vdot, lambda;            // r × (n+1), r × (n+1), r × (n+1), m × (n+1)
};

// Per-caller workspace of an integration (one per thread, one per shooting interval).
struct IntegratorWorkspace {
  // radau_stages: those of the Radau IIA integrations it will run (0: generalized-α only)
  explicit IntegratorWorkspace(const Model& model, int radau_stages = 0);
  GeneralizedAlphaWorkspace ga;
  RadauWorkspace radau;
  StepState state;
  Sensitivity sens;
  Vec u, u_rate;                     // s, s
};

// Heap bytes of what an integration allocates, counted from the objects as they are built (not from a
// copy of their formulas): one workspace, and the states of `steps` steps. ShootingNLP::memory_bytes and
// the Python layer's memory checks are built on them.
std::size_t heap_bytes(const IntegratorWorkspace& ws);
std::size_t heap_bytes(const ModelData& data);
std::size_t step_states_bytes(const Model& model, int steps);

// How often a long integration asks its caller's keep_going whether to go on (steps): false stops
// it (message "interrupted at step n", failed_step n), how a caller lets a user interrupt a long run.
constexpr int kCheckEvery = 1024;

// Shooting interval map (eqs. 5–6, 19): `steps` steps of h from (t0, q0, v0) with u linear from u0 at
// t0 to u1 at t0 + steps·h. Writes q_end, v_end (r). When jac is given (2r × (2r + 2s), preallocated),
// writes d(q_end, v_end)/d(q0, v0, u0, u1). When traj is given (sized for `steps`), stores every step.
// keep_going, if given, is asked every kCheckEvery steps (see above).
IntegrationReport shooting_interval(const Model& model, IntegratorWorkspace& ws, const IntegrationSettings& set,
                                    int steps, double t0, const Eigen::Ref<const Vec>& q0,
                                    const Eigen::Ref<const Vec>& v0, const Eigen::Ref<const Vec>& u0,
                                    const Eigen::Ref<const Vec>& u1, Eigen::Ref<Vec> q_end, Eigen::Ref<Vec> v_end,
                                    Mat* jac, StepStates* traj, const std::function<bool()>& keep_going = {});

// Simulation from (t0, q0, v0) with the inputs at every step time: U is s × (n+1); traj sized for n.
// keep_going, if given, is asked every kCheckEvery steps (see above).
IntegrationReport simulate(const Model& model, IntegratorWorkspace& ws, const IntegrationSettings& set, double t0,
                           const Eigen::Ref<const Vec>& q0, const Eigen::Ref<const Vec>& v0,
                           const Eigen::Ref<const Mat>& U, StepStates& traj,
                           const std::function<bool()>& keep_going = {});

}  // namespace umdms
