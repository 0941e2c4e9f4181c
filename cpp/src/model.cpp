#include "umdms/model.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace umdms {
namespace {

// "rigid body" for rigid_body: the kind as written in messages.
std::string words(const char* name) {
  std::string s(name);
  for (char& c : s)
    if (c == '_') c = ' ';
  return s;
}

// Checks the fields of item #k of one kind (Check in model.hpp); collects its free coordinates to
// refuse one used twice. A slider's normal is normalized here, so the visitor takes the item mutably.
class FieldCheck {
 public:
  FieldCheck(int nq, const char* kind, std::size_t k) : nq_(nq), kind_(kind), k_(k) {}

  void operator()(const char* name, Coord& c, Check check = Check::finite) { coord("", name, c, check); }
  void operator()(const char* name, Point& p, Check = Check::finite) {
    coord(name, ".x", p.x, Check::finite);
    coord(name, ".y", p.y, Check::finite);
    coord(name, ".theta", p.theta, Check::finite);
    if (!p.offset.allFinite()) fail(std::string(name) + ".offset must be finite");
  }
  void operator()(const char* name, double& x, Check check = Check::finite) {
    if (check == Check::nonnegative) {
      if (!std::isfinite(x) || x < 0.0) fail(std::string(name) + " must be finite and >= 0");
    } else if (check == Check::positive) {
      if (!std::isfinite(x) || x <= 0.0) fail(std::string(name) + " must be finite and > 0");
    } else if (!std::isfinite(x)) {
      fail(std::string(name) + " must be finite");
    }
  }
  void operator()(const char* name, Vec2& x, Check check = Check::finite) {
    if (check == Check::direction) {
      if (!x.allFinite() || x.norm() == 0.0) fail(std::string(name) + " must be finite and non-zero");
      // Normalizing an already unit vector again would change its last bits (and a model read back
      // from text would differ from the one written).
      if (std::abs(x.norm() - 1.0) > 4 * std::numeric_limits<double>::epsilon()) x.normalize();
    } else if (!x.allFinite()) {
      fail(std::string(name) + " must be finite");
    }
  }
  void operator()(const char* name, int& i, Check check = Check::index) {
    if (check == Check::index_or_ground && i == -1) return;
    if (i < 0 || i >= nq_) fail(std::string(name) + ": coordinate index " + std::to_string(i) + " is not a free coordinate");
    once(name, i);
  }
  void operator()(const char* index_name, std::vector<int>& index, const char* weight_name,
                  std::vector<double>& weight) {
    if (index.empty() || index.size() != weight.size())
      fail(std::string("needs as many ") + weight_name + " as " + index_name + " entries, at least one");
    for (std::size_t i = 0; i < index.size(); ++i) {
      (*this)(index_name, index[i], Check::index);
      if (!std::isfinite(weight[i])) fail(std::string(weight_name) + " must be finite");
    }
  }

 private:
  [[noreturn]] void fail(const std::string& why) const {
    throw std::invalid_argument(words(kind_) + " #" + std::to_string(k_) + ": " + why);
  }
  void coord(const std::string& prefix, const char* name, const Coord& c, Check check) {
    const std::string field = prefix + name;
    if (c.is_free()) {
      if (c.index >= nq_)
        fail(field + ": coordinate index " + std::to_string(c.index) + " outside q (r = " + std::to_string(nq_) + ")");
      once(field, c.index);
    } else if (check == Check::free) {
      fail(field + ": the coordinate is not free (not in q)");
    } else if (c.index != -1) {
      fail(field + ": negative coordinate index " + std::to_string(c.index));
    } else if (!std::isfinite(c.value)) {
      fail(field + ": fixed coordinate value is not finite");
    }
  }
  void once(const std::string& field, int i) {
    for (int j : seen_)
      if (j == i) fail(field + ": coordinate index " + std::to_string(i) + " used twice");
    seen_.push_back(i);
  }

  int nq_;
  const char* kind_;
  std::size_t k_;
  std::vector<int> seen_;
};

void check_size(int n, const char* what) {
  if (n > kMaxCoordinates)
    throw std::invalid_argument(std::to_string(n) + " " + what + " exceed the limit of " +
                                std::to_string(kMaxCoordinates));
}

}  // namespace

void check_coordinate_count(long long nq) {
  if (nq < 1)
    throw std::invalid_argument("a model needs at least one free coordinate (nq >= 1), got nq = " +
                                std::to_string(nq));
  if (nq > kMaxCoordinates)
    throw std::invalid_argument("nq = " + std::to_string(nq) + " exceeds the limit of " +
                                std::to_string(kMaxCoordinates) + " free coordinates (dense r × r matrices)");
}

ModelDescription::ModelDescription(int nq_) : nq(nq_) { check_coordinate_count(nq_); }

Model::Model(ModelDescription d) : d_(std::move(d)) {
  const int nq = d_.nq;
  check_coordinate_count(nq);
  if (!d_.gravity.allFinite()) throw std::invalid_argument("gravity must be finite");
  for_each_kind([&](auto tag) {
    using K = typename decltype(tag)::type;
    auto& items = d_.items<K>();
    for (std::size_t k = 0; k < items.size(); ++k) {
      FieldCheck check(nq, K::name, k);
      K::fields(check, items[k]);
    }
  });
  if (d_.n_constraints > nq)
    throw std::invalid_argument("more constraint rows (" + std::to_string(d_.n_constraints) +
                                ") than free coordinates (" + std::to_string(nq) +
                                "): the constraints are redundant or contradictory");
  check_size(d_.n_inputs, "inputs");
  check_size(d_.n_outputs, "output rows");
  A_ = Mat::Zero(nq, d_.n_inputs);
  assemble_input_matrix(d_, A_);
}

ModelData::ModelData(const Model& model) {
  const Index r = model.nq(), m = model.n_constraints(), ny = model.n_outputs();
  M = Mat::Zero(r, r);
  g = Vec::Zero(r);
  Kt = Mat::Zero(r, r);
  Ct = Mat::Zero(r, r);
  Phi = Vec::Zero(m);
  B = Mat::Zero(m, r);
  dBv_dq = Mat::Zero(m, r);
  dHv_dq = Mat::Zero(m, r);
  y = Vec::Zero(ny);
  D = Mat::Zero(ny, r);
  dDv_dq = Mat::Zero(ny, r);
}

}  // namespace umdms
