// The two walks of EqualityKKT's twisted factorizations (the Cholesky of S and the QR of Jᵀ): the row
// groups above a middle one and those below it form two chains, one thread each, whose order does not
// depend on the thread count. f(j, step) is called for group j; step is +1 in the chain above the
// middle, −1 in the one below, 0 for the middle group itself. A chain's calls come in its own order, so
// a call may use what the chain's previous call left.
#pragma once

#include <Eigen/Core>
#include <algorithm>

namespace umdms::twisted {

// above() and below() at once, a thread each (where OpenMP is there and threads > 1).
template <class A, class B>
void two_chains(int threads, A&& above, B&& below) {
#if defined(UMDMS_HAVE_OPENMP)
#pragma omp parallel sections num_threads(std::min(threads, 2))
#endif
  {
#if defined(UMDMS_HAVE_OPENMP)
#pragma omp section
#endif
    above();
#if defined(UMDMS_HAVE_OPENMP)
#pragma omp section
#endif
    below();
  }
}

// Both chains from their ends towards the middle, then the middle.
template <class F>
void towards_middle(Eigen::Index n_groups, Eigen::Index mid, int threads, F&& f) {
  two_chains(
      threads, [&] { for (Eigen::Index j = 0; j < mid; ++j) f(j, Eigen::Index(1)); },
      [&] { for (Eigen::Index j = n_groups - 1; j > mid; --j) f(j, Eigen::Index(-1)); });
  f(mid, Eigen::Index(0));
}

// The middle, then both chains from it outwards.
template <class F>
void from_middle(Eigen::Index n_groups, Eigen::Index mid, int threads, F&& f) {
  f(mid, Eigen::Index(0));
  two_chains(
      threads, [&] { for (Eigen::Index j = mid - 1; j >= 0; --j) f(j, Eigen::Index(1)); },
      [&] { for (Eigen::Index j = mid + 1; j < n_groups; ++j) f(j, Eigen::Index(-1)); });
}

}  // namespace umdms::twisted
