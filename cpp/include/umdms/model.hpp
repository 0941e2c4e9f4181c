// Planar multibody model in absolute nodal coordinates (design.md §1):
//
//     M(q) q̈ + g(q, q̇, t) + B(q)ᵀ λ − A u = 0      (r equations)
//     Φ(q) = 0                                       (m constraints)
//     y(q)                                           (n_y outputs)
//
// The model is immutable once built; everything that changes per evaluation lives in ModelData.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace umdms {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using Vec2 = Eigen::Vector2d;
using Index = Eigen::Index;

// One nodal coordinate: either free (an index into q) or fixed to ground at a constant value.
// Fixed coordinates are not in q; they let an element or constraint refer to ground uniformly.
struct Coord {
  int index = -1;
  double value = 0.0;
  static Coord free(int i) { return Coord{i, 0.0}; }
  static Coord fixed(double v) { return Coord{-1, v}; }
  bool is_free() const { return index >= 0; }
};

// A material point of a node: translation (x, y) plus the body-frame offset rotated by theta.
// A node without rotation is given theta = fixed(0) and a zero offset by the builder.
struct Point {
  Coord x, y, theta;
  Vec2 offset = Vec2::Zero();
};

// ---- elements (contributions to M, g and their tangents) ----
struct RigidBody {            // on a node with x, y, theta
  Coord x, y, theta;
  double mass = 0.0;
  Vec2 com = Vec2::Zero();    // centre of mass in the body frame
  double inertia = 0.0;       // about the centre of mass
};
struct PointMass {
  Coord x, y;
  double mass = 0.0;
};
struct RotationalSpring {     // torque on b: −k (θb − θa − rest) − d (θ̇b − θ̇a), reaction on a
  Coord a, b;
  double stiffness = 0.0, damping = 0.0, rest_angle = 0.0;
};
struct TranslationalSpring {  // force along the line a→b: k (l − l0) + d l̇
  Point a, b;
  double stiffness = 0.0, damping = 0.0, rest_length = 0.0;
};

// ---- constraints (rows of Φ) ----
// Each constraint, input and output knows its first row (column) of Φ, A or y: rows follow the
// order in which ModelDescription::add_* was called, whatever the kind.
struct RigidOffset {          // translation node t fixed to rotation node r at body-frame offset: 2 rows
  Coord tx, ty, rx, ry, rtheta;
  Vec2 offset = Vec2::Zero();
  int row = -1;
};
struct Hinge {                // two nodes share their translation: 2 rows
  Coord ax, ay, bx, by;
  int row = -1;
};
struct FixedCoordinate {      // q_i − value: 1 row
  Coord c;
  double value = 0.0;
  int row = -1;
};
struct Slider {               // translation of a node on a ground line: nᵀ(p − p0) = 0, 1 row
  Coord x, y;
  Vec2 origin = Vec2::Zero();
  Vec2 normal = Vec2::UnitY();
  int row = -1;
};

// ---- inputs (columns of A) and outputs (rows of y) ----
struct ForceInput { int index = -1; int column = -1; };        // force on one free coordinate
struct TorqueInput { int driven = -1, reaction = -1, column = -1; };  // +1 driven, −1 reaction (−1: ground)
struct CoordinateOutput { Coord c; int row = -1; };            // 1 output
struct PointOutput { Point p; int row = -1; };                 // 2 outputs: x then y
struct LinearOutput {                                          // 1 output: Σ weight_i q_index_i
  std::vector<int> index;
  std::vector<double> weight;
  int row = -1;
};

// Everything that defines a model, as plain data. Validated by the Model constructor.
// The add_* methods of constraints, inputs and outputs assign rows and columns in call order.
struct ModelDescription {
  explicit ModelDescription(int nq_ = 0) : nq(nq_) {}
  void add(const RigidBody& e) { rigid_bodies.push_back(e); }
  void add(const PointMass& e) { point_masses.push_back(e); }
  void add(const RotationalSpring& e) { rotational_springs.push_back(e); }
  void add(const TranslationalSpring& e) { translational_springs.push_back(e); }
  void add(const RigidOffset& c);
  void add(const Hinge& c);
  void add(const FixedCoordinate& c);
  void add(const Slider& c);
  void add(const ForceInput& u);
  void add(const TorqueInput& u);
  void add(const CoordinateOutput& o);
  void add(const PointOutput& o);
  void add(const LinearOutput& o);

  int nq = 0;
  int n_constraints = 0, n_inputs = 0, n_outputs = 0;
  Vec2 gravity = Vec2::Zero();
  std::vector<RigidBody> rigid_bodies;
  std::vector<PointMass> point_masses;
  std::vector<RotationalSpring> rotational_springs;
  std::vector<TranslationalSpring> translational_springs;
  std::vector<RigidOffset> rigid_offsets;
  std::vector<Hinge> hinges;
  std::vector<FixedCoordinate> fixed_coordinates;
  std::vector<Slider> sliders;
  std::vector<ForceInput> force_inputs;
  std::vector<TorqueInput> torque_inputs;
  std::vector<CoordinateOutput> coordinate_outputs;
  std::vector<PointOutput> point_outputs;
  std::vector<LinearOutput> linear_outputs;
};

// The immutable model.
class Model {
 public:
  explicit Model(ModelDescription description);  // throws std::invalid_argument

  const ModelDescription& description() const { return d_; }
  int nq() const { return d_.nq; }              // r
  int n_constraints() const { return d_.n_constraints; }  // m
  int n_inputs() const { return d_.n_inputs; }            // s
  int n_outputs() const { return d_.n_outputs; }          // n_y
  const Mat& input_matrix() const { return A_; }          // A, r × s, constant

 private:
  ModelDescription d_;
  Mat A_;
};

// What evaluate() computes; bitwise or of these.
enum Request : unsigned {
  kMass = 1u << 0,             // M
  kForces = 1u << 1,           // g
  kTangent = 1u << 2,          // K_t = ∂(M q̈ + g + Bᵀλ)/∂q and C_t = ∂g/∂q̇
  kConstraints = 1u << 3,      // Φ and B = ∂Φ/∂q
  kConstraintRate = 1u << 4,   // ∂(B q̇)/∂q and ∂[(∂(B q̇)/∂q) q̇]/∂q
  kOutputs = 1u << 5,          // y, D = ∂y/∂q and ∂(D q̇)/∂q
  kAll = 0x3fu,
};

// Per-caller workspace: sized once by the constructor, written by evaluate(), never reallocated.
struct ModelData {
  explicit ModelData(const Model& model);
  Mat M;        // r × r
  Vec g;        // r
  Mat Kt;       // r × r
  Mat Ct;       // r × r
  Vec Phi;      // m
  Mat B;        // m × r
  Mat dBv_dq;   // m × r, ∂(B v)/∂q
  Mat dHv_dq;   // m × r, ∂H/∂q with H(q, v) = (∂(B v)/∂q) v (needed to differentiate the start solve)
  Vec y;        // n_y
  Mat D;        // n_y × r
  Mat dDv_dq;   // n_y × r, ∂(D v)/∂q (for the output rate ẏ = D v)
};

// Fill the requested quantities of `data` at (q, v = q̇, a = q̈, λ, t).
// q, v, a: length r; lambda: length m (used only by kTangent). Sizes are the caller's duty
// (the bindings check them); no allocation happens here.
void evaluate(const Model& model, ModelData& data, const Eigen::Ref<const Vec>& q,
              const Eigen::Ref<const Vec>& v, const Eigen::Ref<const Vec>& a,
              const Eigen::Ref<const Vec>& lambda, double t, unsigned request);

}  // namespace umdms
