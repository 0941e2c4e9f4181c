// Core-count scaling of the DMS evaluation (issue #6): (a) one full NLP evaluation, every interval
// integrated with its sensitivities, for N = 40 … 1280 and 1 … max threads, static and dynamic
// schedule, at the rigid-motion guess ("even": similar Newton work per interval) and at a guess whose
// first quarter of intervals starts fast ("uneven": those need more Newton iterations); (b) one
// generalized-α step with and without sensitivities; (c) on the most threads T, the speed-up against
// what the machine allows: T serial evaluations at once against one alone (see machine_bound). Serial
// baseline first, then speed-up and parallel efficiency; medians of repeated runs; a table on stdout
// and the same numbers as JSON.
//
//     python bench/write_case.py --out build/bench/cart_three_arms.case
//     build/bench/bench/bench_shooting build/bench/cart_three_arms.case [--N 40 80 …] [--M 5]
//         [--threads 1 2 4 …] [--repeats 7] [--json out.json]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "case.hpp"
#include "umdms/integrator.hpp"

using namespace umdms;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

template <class F>
double median_time(F&& run, int repeats) {
  run();  // warm up caches and first-touch pages
  std::vector<double> samples;
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    run();
    samples.push_back(seconds_since(t0));
  }
  std::nth_element(samples.begin(), samples.begin() + samples.size() / 2, samples.end());
  return samples[samples.size() / 2];
}

int max_threads() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}

struct Args {
  std::string case_path, json_path;
  std::vector<int> N{40, 80, 160, 320, 640, 1280}, threads;
  int M = 5, repeats = 7;
};

Args parse(int argc, char** argv) {
  Args a;
  std::vector<int>* list = nullptr;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(s + " needs a value");
      return argv[++i];
    };
    if (s == "--N") {
      a.N.clear(), list = &a.N;
    } else if (s == "--threads") {
      a.threads.clear(), list = &a.threads;
    } else if (s == "--M") {
      a.M = std::stoi(value()), list = nullptr;
    } else if (s == "--repeats") {
      a.repeats = std::stoi(value()), list = nullptr;
    } else if (s == "--json") {
      a.json_path = value(), list = nullptr;
    } else if (s.rfind("--", 0) == 0) {
      throw std::invalid_argument("unknown option " + s);
    } else if (list) {
      list->push_back(std::stoi(s));
    } else if (a.case_path.empty()) {
      a.case_path = s;
    } else {
      throw std::invalid_argument("unexpected argument " + s);
    }
  }
  if (a.case_path.empty()) throw std::invalid_argument("usage: bench_shooting CASE [--N …] [--M 5] [--threads …]");
  if (a.threads.empty()) {
    for (int t = 1; t < max_threads(); t *= 2) a.threads.push_back(t);
    a.threads.push_back(max_threads());
  }
  if (a.threads.front() != 1) a.threads.insert(a.threads.begin(), 1);
  return a;
}

// The "uneven" point: the first quarter of the nodes starts with every velocity raised by 2 (units/s),
// so those intervals iterate more per step. Contiguous, so a static schedule gives it to few threads.
Vec uneven(const Vec& x, int N, Index r, Index nx) {
  Vec y = x;
  for (int k = 0; k < (N + 3) / 4; ++k) y.segment(k * nx + r, r).array() += 2.0;
  return y;
}

struct Evaluation {
  double seconds;
  int newton_iterations;
  Vec c;
};

Evaluation time_evaluation(const bench::Case& cs, int N, int M, int threads, bool dynamic, bool even, int repeats) {
  bench::ShootingCase sc = bench::shooting_case(cs, N, M, threads, dynamic);
  ShootingNLP& nlp = *sc.nlp;
  const Index r = cs.model->nq(), nx = 2 * r + cs.model->n_inputs();
  const Vec x = even ? sc.x : uneven(sc.x, N, r, nx);
  Vec c(nlp.n_constraints()), jac(nlp.n_nonzeros()), grad(nlp.n_variables());
  double f = 0.0;
  ShootingReport rep;
  const double t = median_time([&] { rep = nlp.evaluate(x, c, jac, f, grad, true); }, repeats);
  if (!rep.ok) throw std::runtime_error("evaluation failed: " + rep.message);
  return {t, rep.newton_iterations, c};
}

// (c) What the machine allows: per round, one serial evaluation alone, then T serial evaluations of
// their own NLPs at the same time on T std::threads, then one evaluation on T OpenMP threads. On T
// independent cores the T concurrent evaluations take as long as one alone; where the cores share
// anything (a hyperthread sibling, the cache or the memory bus, a host that runs other guests) they
// take longer, and T·t_alone / t_concurrent bounds the speed-up any parallel evaluation can reach.
// Rounds interleave the three, and the medians are of per-round ratios, so the machine's drift falls
// on all three alike.
struct Bound {
  double alone, concurrent, parallel, speedup, bound;
};

Bound machine_bound(const bench::Case& cs, int N, int M, int threads, int rounds) {
  std::vector<bench::ShootingCase> serial;
  for (int i = 0; i < threads; ++i) serial.push_back(bench::shooting_case(cs, N, M, 1, true));
  bench::ShootingCase par = bench::shooting_case(cs, N, M, threads, true);
  struct Out {
    Vec c, jac, grad;
    double f = 0.0;
  };
  std::vector<Out> out(threads + 1);
  for (Out& o : out) {
    o.c.resize(par.nlp->n_constraints());
    o.jac.resize(par.nlp->n_nonzeros());
    o.grad.resize(par.nlp->n_variables());
  }
  auto eval = [&](bench::ShootingCase& sc, Out& o) {
    const ShootingReport rep = sc.nlp->evaluate(sc.x, o.c, o.jac, o.f, o.grad, true);
    if (!rep.ok) throw std::runtime_error("evaluation failed: " + rep.message);
  };
  auto timed = [](auto&& run) {
    const auto t0 = std::chrono::steady_clock::now();
    run();
    return seconds_since(t0);
  };
  std::vector<double> alone, concurrent, parallel, speedup, bound;
  eval(serial[0], out[0]);
  eval(par, out[threads]);
  for (int round = 0; round < rounds; ++round) {
    alone.push_back(timed([&] { eval(serial[0], out[0]); }));
    concurrent.push_back(timed([&] {
      std::vector<std::thread> team;
      for (int i = 0; i < threads; ++i) team.emplace_back([&, i] { eval(serial[i], out[i]); });
      for (std::thread& t : team) t.join();
    }));
    parallel.push_back(timed([&] { eval(par, out[threads]); }));
    speedup.push_back(alone.back() / parallel.back());
    bound.push_back(threads * alone.back() / concurrent.back());
  }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  return {median(alone), median(concurrent), median(parallel), median(speedup), median(bound)};
}

}  // namespace

int main(int argc, char** argv) try {
  const Args args = parse(argc, argv);
  const bench::Case cs = bench::read_case(args.case_path);
  const Index r = cs.model->nq(), s = cs.model->n_inputs(), nx = 2 * r + s;
  std::ostringstream json;
  json.precision(6);
  std::printf("umdms C++ benchmark: %s, r = %d, m = %d, s = %d; M = %d, rho_inf = %g; %d hardware threads, "
              "OpenMP max %d; medians of %d runs\n",
              cs.name.c_str(), cs.model->nq(), cs.model->n_constraints(), cs.model->n_inputs(), args.M, cs.rho_inf,
              static_cast<int>(std::thread::hardware_concurrency()), max_threads(), args.repeats);
  json << "{\"case\": \"" << cs.name << "\", \"M\": " << args.M << ", \"max_threads\": " << max_threads()
       << ", \"hardware_threads\": " << std::thread::hardware_concurrency() << ", \"repeats\": " << args.repeats;

  // (b) one step, nominal and with the 2r + 2s sensitivity directions: every interval of N = 80 serially.
  {
    const int N = cs.n_max() % 80 == 0 ? 80 : cs.n_max();
    bench::ShootingCase sc = bench::shooting_case(cs, N, args.M, 1, true);
    IntegratorWorkspace ws(*cs.model);
    IntegrationSettings set;
    set.h = sc.nlp->step();
    set.scheme = GeneralizedAlpha(cs.rho_inf);
    set.newton.tol = 1e-12;
    Vec q_end(r), v_end(r);
    Mat jac(2 * r, 2 * r + 2 * s);
    int iterations = 0;
    auto sweep = [&](bool with_jac) {
      iterations = 0;
      for (int k = 0; k < N; ++k) {
        const auto xk = sc.x.segment(k * nx, nx), xn = sc.x.segment((k + 1) * nx, nx);
        const IntegrationReport rep =
            shooting_interval(*cs.model, ws, set, args.M, sc.nlp->node_time(k), xk.head(r), xk.segment(r, r),
                              xk.tail(s), xn.tail(s), q_end, v_end, with_jac ? &jac : nullptr, nullptr);
        if (!rep.ok) throw std::runtime_error("interval " + std::to_string(k) + ": " + rep.message);
        iterations += rep.newton_iterations;
      }
    };
    const int steps = N * args.M;
    const double nominal = median_time([&] { sweep(false); }, 3 * args.repeats) / steps;
    const double sens = median_time([&] { sweep(true); }, 3 * args.repeats) / steps;
    std::printf("\n(b) one generalized-alpha step (%d steps, %.2f Newton iterations per step)\n", steps,
                static_cast<double>(iterations) / steps);
    std::printf("    nominal %8.2f us   with %d sensitivity directions %8.2f us   ratio %.2f\n", nominal * 1e6,
                static_cast<int>(2 * r + 2 * s), sens * 1e6, sens / nominal);
    json << ", \"step\": {\"nominal_us\": " << nominal * 1e6 << ", \"sensitivity_us\": " << sens * 1e6
         << ", \"newton_per_step\": " << static_cast<double>(iterations) / steps << "}";
  }

  // (a) one NLP evaluation.
  std::printf("\n(a) one NLP evaluation (all intervals with sensitivities)\n");
  std::printf("%6s %-7s %-8s %4s %11s %8s %7s %8s %s\n", "N", "point", "schedule", "thr", "time [ms]", "speed-up",
              "effic.", "Newton", "same as serial");
  json << ", \"evaluation\": [";
  bool first = true;
  for (int N : args.N) {
    for (bool even : {true, false}) {
      const Evaluation serial = time_evaluation(cs, N, args.M, 1, false, even, args.repeats);
      const char* point = even ? "even" : "uneven";
      std::printf("%6d %-7s %-8s %4d %11.3f %8s %7s %8d\n", N, point, "-", 1, serial.seconds * 1e3, "1.00", "100%",
                  serial.newton_iterations);
      auto record = [&](const char* schedule, int threads, const Evaluation& e) {
        json << (first ? "" : ", ") << "{\"N\": " << N << ", \"point\": \"" << point << "\", \"schedule\": \""
             << schedule << "\", \"threads\": " << threads << ", \"ms\": " << e.seconds * 1e3
             << ", \"speedup\": " << serial.seconds / e.seconds
             << ", \"efficiency\": " << serial.seconds / e.seconds / threads
             << ", \"newton_iterations\": " << e.newton_iterations << "}";
        first = false;
      };
      record("serial", 1, serial);
      for (int threads : args.threads) {
        if (threads == 1) continue;
        for (bool dynamic : {false, true}) {
          const Evaluation e = time_evaluation(cs, N, args.M, threads, dynamic, even, args.repeats);
          const bool same = (e.c - serial.c).cwiseAbs().maxCoeff() == 0.0;
          const char* schedule = dynamic ? "dynamic" : "static";
          std::printf("%6d %-7s %-8s %4d %11.3f %8.2f %6.0f%% %8d %s\n", N, point, schedule, threads, e.seconds * 1e3,
                      serial.seconds / e.seconds, 100.0 * serial.seconds / e.seconds / threads, e.newton_iterations,
                      same ? "yes" : "NO");
          record(schedule, threads, e);
        }
      }
    }
    std::fflush(stdout);
  }
  json << "]";

  const int T = args.threads.back();
  if (T > 1) {
    std::printf("\n(c) what the machine allows on %d threads: %d serial evaluations at once against one alone\n", T, T);
    std::printf("%6s %11s %15s %14s %9s %8s %13s\n", "N", "alone [ms]", "concurrent [ms]", "parallel [ms]",
                "speed-up", "bound", "speed-up/bound");
    json << ", \"machine_bound\": [";
    bool first_bound = true;
    for (int N : args.N) {
      const Bound b = machine_bound(cs, N, args.M, T, 3 * args.repeats);
      std::printf("%6d %11.3f %15.3f %14.3f %9.2f %8.2f %12.0f%%\n", N, b.alone * 1e3, b.concurrent * 1e3,
                  b.parallel * 1e3, b.speedup, b.bound, 100.0 * b.speedup / b.bound);
      std::fflush(stdout);
      json << (first_bound ? "" : ", ") << "{\"N\": " << N << ", \"threads\": " << T << ", \"alone_ms\": "
           << b.alone * 1e3 << ", \"concurrent_ms\": " << b.concurrent * 1e3 << ", \"parallel_ms\": "
           << b.parallel * 1e3 << ", \"speedup\": " << b.speedup << ", \"bound\": " << b.bound << "}";
      first_bound = false;
    }
    json << "]";
  }
  json << "}\n";
  if (!args.json_path.empty()) {
    const std::string tmp = args.json_path + ".tmp";
    {
      std::ofstream out(tmp);
      out << json.str();
      if (!out) throw std::runtime_error("cannot write " + tmp);
    }
    if (std::rename(tmp.c_str(), args.json_path.c_str()) != 0) throw std::runtime_error("cannot write " + args.json_path);
    std::printf("\nwrote %s\n", args.json_path.c_str());
  } else {
    std::printf("\n%s", json.str().c_str());
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "bench_shooting: %s\n", e.what());
  return 1;
}
