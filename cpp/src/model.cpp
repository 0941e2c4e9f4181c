#include "umdms/model.hpp"

#include <cmath>
#include <initializer_list>
#include <limits>
#include <stdexcept>
#include <string>

namespace umdms {

void ModelDescription::add(const RigidOffset& c) {
  rigid_offsets.push_back(c);
  rigid_offsets.back().row = n_constraints;
  n_constraints += 2;
}
void ModelDescription::add(const Hinge& c) {
  hinges.push_back(c);
  hinges.back().row = n_constraints;
  n_constraints += 2;
}
void ModelDescription::add(const FixedCoordinate& c) {
  fixed_coordinates.push_back(c);
  fixed_coordinates.back().row = n_constraints;
  n_constraints += 1;
}
void ModelDescription::add(const Slider& c) {
  sliders.push_back(c);
  sliders.back().row = n_constraints;
  n_constraints += 1;
}
void ModelDescription::add(const ForceInput& u) {
  force_inputs.push_back(u);
  force_inputs.back().column = n_inputs++;
}
void ModelDescription::add(const TorqueInput& u) {
  torque_inputs.push_back(u);
  torque_inputs.back().column = n_inputs++;
}
void ModelDescription::add(const CoordinateOutput& o) {
  coordinate_outputs.push_back(o);
  coordinate_outputs.back().row = n_outputs;
  n_outputs += 1;
}
void ModelDescription::add(const PointOutput& o) {
  point_outputs.push_back(o);
  point_outputs.back().row = n_outputs;
  n_outputs += 2;
}

void ModelDescription::add(const LinearOutput& o) {
  linear_outputs.push_back(o);
  linear_outputs.back().row = n_outputs;
  n_outputs += 1;
}

namespace {

[[noreturn]] void fail(const std::string& what, std::size_t k, const std::string& why) {
  throw std::invalid_argument(what + " #" + std::to_string(k) + ": " + why);
}

// Checks indices are in range, fixed values finite, and no free coordinate appears twice.
void check_coords(std::initializer_list<Coord> cs, int nq, const std::string& what, std::size_t k) {
  int seen[16];
  int n = 0;
  for (const Coord& c : cs) {
    if (c.is_free()) {
      if (c.index >= nq)
        fail(what, k, "coordinate index " + std::to_string(c.index) + " outside q (r = " +
                          std::to_string(nq) + ")");
      for (int j = 0; j < n; ++j)
        if (seen[j] == c.index)
          fail(what, k, "coordinate index " + std::to_string(c.index) + " used twice");
      seen[n++] = c.index;
    } else if (c.index != -1) {
      fail(what, k, "negative coordinate index " + std::to_string(c.index));
    } else if (!std::isfinite(c.value)) {
      fail(what, k, "fixed coordinate value is not finite");
    }
  }
}

void check_nonneg(double x, const std::string& name, const std::string& what, std::size_t k) {
  if (!std::isfinite(x) || x < 0.0) fail(what, k, name + " must be finite and >= 0");
}
void check_finite(const Vec2& x, const std::string& name, const std::string& what, std::size_t k) {
  if (!x.allFinite()) fail(what, k, name + " must be finite");
}
void check_index(int i, int nq, const std::string& what, std::size_t k) {
  if (i < 0 || i >= nq) fail(what, k, "coordinate index " + std::to_string(i) + " is not a free coordinate");
}

}  // namespace

Model::Model(ModelDescription d) : d_(std::move(d)) {
  const int nq = d_.nq;
  if (nq < 1) throw std::invalid_argument("a model needs at least one free coordinate (nq >= 1), got nq = " +
                                          std::to_string(nq));
  if (!d_.gravity.allFinite()) throw std::invalid_argument("gravity must be finite");

  for (std::size_t k = 0; k < d_.rigid_bodies.size(); ++k) {
    const auto& e = d_.rigid_bodies[k];
    check_coords({e.x, e.y, e.theta}, nq, "rigid body", k);
    check_nonneg(e.mass, "mass", "rigid body", k);
    check_nonneg(e.inertia, "inertia", "rigid body", k);
    check_finite(e.com, "com", "rigid body", k);
  }
  for (std::size_t k = 0; k < d_.point_masses.size(); ++k) {
    const auto& e = d_.point_masses[k];
    check_coords({e.x, e.y}, nq, "point mass", k);
    check_nonneg(e.mass, "mass", "point mass", k);
  }
  for (std::size_t k = 0; k < d_.rotational_springs.size(); ++k) {
    const auto& e = d_.rotational_springs[k];
    check_coords({e.a, e.b}, nq, "rotational spring", k);
    check_nonneg(e.stiffness, "stiffness", "rotational spring", k);
    check_nonneg(e.damping, "damping", "rotational spring", k);
    if (!std::isfinite(e.rest_angle)) fail("rotational spring", k, "rest angle must be finite");
  }
  for (std::size_t k = 0; k < d_.translational_springs.size(); ++k) {
    const auto& e = d_.translational_springs[k];
    check_coords({e.a.x, e.a.y, e.a.theta, e.b.x, e.b.y, e.b.theta}, nq, "translational spring", k);
    check_nonneg(e.stiffness, "stiffness", "translational spring", k);
    check_nonneg(e.damping, "damping", "translational spring", k);
    check_nonneg(e.rest_length, "rest length", "translational spring", k);
    check_finite(e.a.offset, "offset a", "translational spring", k);
    check_finite(e.b.offset, "offset b", "translational spring", k);
  }
  for (std::size_t k = 0; k < d_.rigid_offsets.size(); ++k) {
    const auto& c = d_.rigid_offsets[k];
    check_coords({c.tx, c.ty, c.rx, c.ry, c.rtheta}, nq, "rigid offset", k);
    check_finite(c.offset, "offset", "rigid offset", k);
  }
  for (std::size_t k = 0; k < d_.hinges.size(); ++k) {
    const auto& c = d_.hinges[k];
    check_coords({c.ax, c.ay, c.bx, c.by}, nq, "hinge", k);
  }
  for (std::size_t k = 0; k < d_.fixed_coordinates.size(); ++k) {
    const auto& c = d_.fixed_coordinates[k];
    if (!c.c.is_free()) fail("fixed coordinate", k, "the coordinate is not free (not in q)");
    check_coords({c.c}, nq, "fixed coordinate", k);
    if (!std::isfinite(c.value)) fail("fixed coordinate", k, "value must be finite");
  }
  for (std::size_t k = 0; k < d_.sliders.size(); ++k) {
    auto& c = d_.sliders[k];
    check_coords({c.x, c.y}, nq, "slider", k);
    check_finite(c.origin, "origin", "slider", k);
    if (!c.normal.allFinite() || c.normal.norm() == 0.0) fail("slider", k, "normal must be finite and non-zero");
    // Normalizing an already unit normal again would change its last bits (and a model read back
    // from text would differ from the one written).
    if (std::abs(c.normal.norm() - 1.0) > 4 * std::numeric_limits<double>::epsilon()) c.normal.normalize();
  }
  for (std::size_t k = 0; k < d_.force_inputs.size(); ++k) check_index(d_.force_inputs[k].index, nq, "force input", k);
  for (std::size_t k = 0; k < d_.torque_inputs.size(); ++k) {
    const auto& u = d_.torque_inputs[k];
    check_index(u.driven, nq, "torque input", k);
    if (u.reaction != -1) check_index(u.reaction, nq, "torque input", k);
    if (u.reaction == u.driven) fail("torque input", k, "driven and reaction coordinate are the same");
  }
  for (std::size_t k = 0; k < d_.coordinate_outputs.size(); ++k)
    check_coords({d_.coordinate_outputs[k].c}, nq, "coordinate output", k);
  for (std::size_t k = 0; k < d_.point_outputs.size(); ++k) {
    const auto& p = d_.point_outputs[k].p;
    check_coords({p.x, p.y, p.theta}, nq, "point output", k);
    check_finite(p.offset, "offset", "point output", k);
  }

  for (std::size_t k = 0; k < d_.linear_outputs.size(); ++k) {
    const auto& o = d_.linear_outputs[k];
    if (o.index.empty() || o.index.size() != o.weight.size())
      fail("linear output", k, "needs as many weights as coordinates, at least one");
    for (std::size_t i = 0; i < o.index.size(); ++i) {
      check_index(o.index[i], nq, "linear output", k);
      if (!std::isfinite(o.weight[i])) fail("linear output", k, "weights must be finite");
      for (std::size_t j = 0; j < i; ++j)
        if (o.index[j] == o.index[i]) fail("linear output", k, "coordinate index " + std::to_string(o.index[i]) + " used twice");
    }
  }
  if (d_.n_constraints > nq)
    throw std::invalid_argument("more constraint rows (" + std::to_string(d_.n_constraints) + ") than free coordinates (" +
                                std::to_string(nq) + "): the constraints are redundant or contradictory");
  A_ = Mat::Zero(nq, d_.n_inputs);
  for (const auto& u : d_.force_inputs) A_(u.index, u.column) = 1.0;
  for (const auto& u : d_.torque_inputs) {
    A_(u.driven, u.column) = 1.0;
    if (u.reaction >= 0) A_(u.reaction, u.column) = -1.0;
  }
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
