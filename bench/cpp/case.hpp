// A benchmark case written by bench/write_case.py: model text, desired outputs at the nodes of the
// finest grid, objective terms. Header-only; used by the benchmark programs only.
#pragma once

#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "umdms/model_io.hpp"
#include "umdms/shooting.hpp"
#include "umdms/statics.hpp"

namespace umdms::bench {

struct Case {
  std::string name;
  double t0 = 0.0, tf = 1.0, rho_inf = 0.8;
  Vec q_guess;
  Vec t;         // K node times of the finest grid
  Mat Y, Ydot;   // K × n_y
  std::vector<ObjectiveTerm> terms;  // b over the K nodes
  std::shared_ptr<const Model> model;
  int n_max() const { return static_cast<int>(t.size()) - 1; }
};

inline Case read_case(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open case file " + path);
  auto expect = [&](const std::string& key) {
    std::string word;
    if (!(in >> word) || word != key) throw std::runtime_error(path + ": expected '" + key + "'");
  };
  auto vec = [&](Index n) {
    Vec v(n);
    for (Index i = 0; i < n; ++i)
      if (!(in >> v[i])) throw std::runtime_error(path + ": truncated");
    return v;
  };
  Case c;
  std::string version;
  expect("umdms-bench-case");
  if (!(in >> version) || version != "1") throw std::runtime_error(path + ": not a version 1 case file");
  c.model = std::make_shared<Model>(read_model(in));
  const Index r = c.model->nq(), ny = c.model->n_outputs(), nx = 2 * r + c.model->n_inputs();
  expect("name");
  in >> c.name;
  expect("t0");
  in >> c.t0;
  expect("tf");
  in >> c.tf;
  expect("rho_inf");
  in >> c.rho_inf;
  expect("q_guess");
  c.q_guess = vec(r);
  int K = 0, ny_file = 0;
  expect("nodes");
  in >> K >> ny_file;
  if (K < 2 || ny_file != ny) throw std::runtime_error(path + ": bad 'nodes' line");
  c.t.resize(K);
  c.Y.resize(K, ny);
  c.Ydot.resize(K, ny);
  for (int k = 0; k < K; ++k) {
    c.t[k] = vec(1)[0];
    c.Y.row(k) = vec(ny).transpose();
    c.Ydot.row(k) = vec(ny).transpose();
  }
  int n_terms = 0;
  expect("terms");
  in >> n_terms;
  for (int i = 0; i < n_terms; ++i) {
    ObjectiveTerm term;
    int terminal = 0;
    in >> term.weight >> terminal;
    term.terminal = terminal != 0;
    term.a = vec(nx);
    term.b = vec(K);
    c.terms.push_back(term);
  }
  return c;
}

// The shooting NLP of the case on N intervals (N must divide n_max) and its rigid-motion guess x.
struct ShootingCase {
  std::unique_ptr<ShootingNLP> nlp;
  Vec x;
};

inline ShootingCase shooting_case(const Case& c, int N, int M, int threads, bool dynamic) {
  if (N < 1 || c.n_max() % N != 0)
    throw std::invalid_argument("N = " + std::to_string(N) + " does not divide the case's " +
                                std::to_string(c.n_max()) + " intervals");
  const int stride = c.n_max() / N;
  Vec t(N + 1);
  Mat Y(N + 1, c.Y.cols()), Yd(N + 1, c.Y.cols());
  for (int k = 0; k <= N; ++k) {
    t[k] = c.t[k * stride];
    Y.row(k) = c.Y.row(k * stride);
    Yd.row(k) = c.Ydot.row(k * stride);
  }
  ModelData data(*c.model);
  const RigidMotion rigid = rigid_motion(*c.model, data, t, Y, Yd, c.q_guess);
  if (!rigid.ok) throw std::runtime_error("rigid motion: " + rigid.message);
  std::vector<ObjectiveTerm> terms;
  for (const auto& term : c.terms) {
    ObjectiveTerm sub = term;
    sub.b.resize(N + 1);
    for (int k = 0; k <= N; ++k) sub.b[k] = term.b[k * stride];
    terms.push_back(sub);
  }
  ShootingSettings set;
  set.N = N, set.M = M, set.t0 = c.t0, set.tf = c.tf, set.rho_inf = c.rho_inf;
  set.newton.tol = 1e-12;  // as solve_dms
  set.threads = threads;
  set.dynamic_schedule = dynamic;
  ShootingCase out;
  out.nlp = std::make_unique<ShootingNLP>(c.model, set, Y, terms);
  const Index r = c.model->nq(), s = c.model->n_inputs(), nx = 2 * r + s;
  out.x.resize((N + 1) * nx);
  for (int k = 0; k <= N; ++k) {
    out.x.segment(k * nx, r) = rigid.q.row(k).transpose();
    out.x.segment(k * nx + r, r) = rigid.v.row(k).transpose();
    out.x.segment(k * nx + 2 * r, s) = rigid.u.row(k).transpose();
  }
  return out;
}

}  // namespace umdms::bench
