// Planar multibody model in absolute nodal coordinates (docs/theory.md):
//
//     M(q) q̈ + g(q, q̇, t) + B(q)ᵀ λ − A u = 0      (r equations)
//     Φ(q) = 0                                       (m constraints)
//     y(q)                                           (n_y outputs)
//
// The model is immutable once built; everything that changes per evaluation lives in ModelData.
//
// Item kinds (elements, constraints, inputs, outputs) are described once each, below: a struct with
// its record name, its role, its fields (visited by fields()) and, for constraints and outputs, its
// row count. The registry `Kinds` lists them; validation (model.cpp), the model text (model_io.cpp)
// and the Python classes (bind_model.cpp) iterate it, and evaluate.cpp holds each kind's physics.
// docs/elements.md says what a new kind touches.
#pragma once

#include <Eigen/Core>
#include <array>
#include <tuple>
#include <utility>
#include <vector>

namespace umdms {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using Vec2 = Eigen::Vector2d;
using Index = Eigen::Index;

// The largest r (and m, s, n_y) a model may have: the model's dense r × r matrices then take 2 GiB
// each, so a size beyond it is a mistake, refused before anything is allocated for it.
inline constexpr int kMaxCoordinates = 1 << 14;

// Throws std::invalid_argument unless 1 <= nq <= kMaxCoordinates.
void check_coordinate_count(long long nq);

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

// What a field must satisfy; the Model constructor checks it (model.cpp). Every free coordinate of
// an item (Coord, Point, int index and term fields) must be in q and appear once in the item.
enum class Check {
  finite,           // double, Vec2; a Coord's fixed value and a Point's offset are always checked finite
  nonnegative,      // double: finite and >= 0
  positive,         // double: finite and > 0
  free,             // Coord: a free coordinate (not fixed to ground)
  direction,        // Vec2: finite and non-zero; normalized unless already of unit length
  index,            // int: a free coordinate
  index_or_ground,  // int: a free coordinate, or −1 for ground (the default in the Python class)
};

enum class Role {
  element,     // contributes to M, g and their tangents
  constraint,  // `rows` rows of Φ from `row` on
  input,       // column `column` of A
  output,      // `rows` rows of y from `row` on
};

// Fields are visited in record order: v(name, member[, check]) for a Coord, Point, double, Vec2 or
// int, and v(index_name, indices, weight_name, weights) for weighted terms (vector<int>,
// vector<double> of equal length, written as count then index/weight pairs).
// Rows and columns are assigned by ModelDescription::add in call order, whatever the kind.

// ---- elements (contributions to M, g and their tangents) ----
struct RigidBody {  // on a node with x, y, theta
  static constexpr const char* name = "rigid_body";
  static constexpr Role role = Role::element;
  Coord x, y, theta;
  double mass = 0.0;
  Vec2 com = Vec2::Zero();  // centre of mass in the body frame
  double inertia = 0.0;     // about the centre of mass
  template <class V, class S>
  static void fields(V& v, S& s) {
    v("x", s.x), v("y", s.y), v("theta", s.theta), v("mass", s.mass, Check::nonnegative), v("com", s.com),
        v("inertia", s.inertia, Check::nonnegative);
  }
};
struct PointMass {
  static constexpr const char* name = "point_mass";
  static constexpr Role role = Role::element;
  Coord x, y;
  double mass = 0.0;
  template <class V, class S>
  static void fields(V& v, S& s) {
    v("x", s.x), v("y", s.y), v("mass", s.mass, Check::nonnegative);
  }
};
struct RotationalSpring {  // torque on b: −k (θb − θa − rest) − d (θ̇b − θ̇a), reaction on a
  static constexpr const char* name = "rotational_spring";
  static constexpr Role role = Role::element;
  Coord a, b;
  double stiffness = 0.0, damping = 0.0, rest_angle = 0.0;
  template <class V, class S>
  static void fields(V& v, S& s) {
    v("a", s.a), v("b", s.b), v("stiffness", s.stiffness, Check::nonnegative),
        v("damping", s.damping, Check::nonnegative), v("rest_angle", s.rest_angle);
  }
};
struct TranslationalSpring {  // force along the line a→b: k (l − l0) + d l̇
  static constexpr const char* name = "translational_spring";
  static constexpr Role role = Role::element;
  Point a, b;
  double stiffness = 0.0, damping = 0.0, rest_length = 0.0;
  template <class V, class S>
  static void fields(V& v, S& s) {
    v("a", s.a), v("b", s.b), v("stiffness", s.stiffness, Check::nonnegative),
        v("damping", s.damping, Check::nonnegative), v("rest_length", s.rest_length, Check::nonnegative);
  }
};

// Two nodes with x, y, theta each, a then b: the coordinates of a beam element and of a weld.
struct TwoFrames {
  Coord ax, ay, atheta, bx, by, btheta;
  std::array<Coord, 6> coords() const { return {ax, ay, atheta, bx, by, btheta}; }
  template <class V, class S>
  static void frame_fields(V& v, S& s) {
    v("ax", s.ax), v("ay", s.ay), v("atheta", s.atheta), v("bx", s.bx), v("by", s.by), v("btheta", s.btheta);
  }
};

// Geometrically exact (Reissner/Simo) planar beam between nodes a and b, each with x, y, theta
// (docs/theory.md §1.4). Linear interpolation of positions and rotations, strains at the midpoint
// (one-point reduced integration, free of shear locking): axial ε = t·d − 1, shear γ = n·d and
// curvature κ = (θb − θa)/L, with d = (p_b − p_a)/L, t = (cos θ̄, sin θ̄), n = (−sin θ̄, cos θ̄),
// θ̄ = (θa + θb)/2. Stress resultants C (e + damping ė) with C = diag(EA, GA, EI): damping is the
// stiffness-proportional Rayleigh coefficient [s]. The node rotation is the cross-section's angle,
// so the beam is stress-free when straight with θa = θb = its direction. Consistent, constant mass.
struct Beam : TwoFrames {
  static constexpr const char* name = "beam";
  static constexpr Role role = Role::element;
  double length = 0.0;            // reference (stress-free) length L
  double EA = 0.0, GA = 0.0, EI = 0.0;  // axial, shear (with its correction factor), bending stiffness
  double rhoA = 0.0, rhoI = 0.0;  // mass and rotary inertia per length
  double damping = 0.0;
  template <class V, class S>
  static void fields(V& v, S& s) {
    frame_fields(v, s);
    v("length", s.length, Check::positive), v("EA", s.EA, Check::positive), v("GA", s.GA, Check::positive),
        v("EI", s.EI, Check::positive), v("rhoA", s.rhoA, Check::nonnegative),
        v("rhoI", s.rhoI, Check::nonnegative), v("damping", s.damping, Check::nonnegative);
  }
};

// ---- constraints (rows of Φ) ----
struct RigidOffset {  // translation node t fixed to rotation node r at body-frame offset
  static constexpr const char* name = "rigid_offset";
  static constexpr Role role = Role::constraint;
  static constexpr int rows = 2;
  Coord tx, ty, rx, ry, rtheta;
  Vec2 offset = Vec2::Zero();
  int row = -1;
  template <class V, class S>
  static void fields(V& v, S& s) {
    v("tx", s.tx), v("ty", s.ty), v("rx", s.rx), v("ry", s.ry), v("rtheta", s.rtheta), v("offset", s.offset);
  }
};
struct Weld : TwoFrames {  // node b rigidly fixed to rotation node a: p_b = p_a + R(θa) offset, θb = θa + angle
  static constexpr const char* name = "weld";
  static constexpr Role role = Role::constraint;
  static constexpr int rows = 3;
  Vec2 offset = Vec2::Zero();  // in a's body frame
  double angle = 0.0;
  int row = -1;
  template <class V, class S>
  static void fields(V& v, S& s) {
    frame_fields(v, s);
    v("offset", s.offset), v("angle", s.angle);
  }
};
struct Hinge {  // two nodes share their translation
  static constexpr const char* name = "hinge";
  static constexpr Role role = Role::constraint;
  static constexpr int rows = 2;
  Coord ax, ay, bx, by;
  int row = -1;
  template <class V, class S>
  static void fields(V& v, S& s) {
    v("ax", s.ax), v("ay", s.ay), v("bx", s.bx), v("by", s.by);
  }
};
struct FixedCoordinate {  // q_i − value
  static constexpr const char* name = "fixed_coordinate";
  static constexpr Role role = Role::constraint;
  static constexpr int rows = 1;
  Coord c;
  double value = 0.0;
  int row = -1;
  template <class V, class S>
  static void fields(V& v, S& s) {
    v("c", s.c, Check::free), v("value", s.value);
  }
};
struct Slider {  // translation of a node on a ground line: nᵀ(p − p0) = 0
  static constexpr const char* name = "slider";
  static constexpr Role role = Role::constraint;
  static constexpr int rows = 1;
  Coord x, y;
  Vec2 origin = Vec2::Zero();
  Vec2 normal = Vec2::UnitY();
  int row = -1;
  template <class V, class S>
  static void fields(V& v, S& s) {
    v("x", s.x), v("y", s.y), v("origin", s.origin), v("normal", s.normal, Check::direction);
  }
};

// ---- inputs (columns of A) ----
struct ForceInput {  // force on one free coordinate
  static constexpr const char* name = "force_input";
  static constexpr Role role = Role::input;
  int index = -1;
  int column = -1;
  template <class V, class S>
  static void fields(V& v, S& s) {
    v("index", s.index, Check::index);
  }
};
struct TorqueInput {  // +1 on driven, −1 on reaction (−1: ground)
  static constexpr const char* name = "torque_input";
  static constexpr Role role = Role::input;
  int driven = -1, reaction = -1;
  int column = -1;
  template <class V, class S>
  static void fields(V& v, S& s) {
    v("driven", s.driven, Check::index), v("reaction", s.reaction, Check::index_or_ground);
  }
};

// ---- outputs (rows of y) ----
struct CoordinateOutput {
  static constexpr const char* name = "coordinate_output";
  static constexpr Role role = Role::output;
  static constexpr int rows = 1;
  Coord c;
  int row = -1;
  template <class V, class S>
  static void fields(V& v, S& s) {
    v("c", s.c);
  }
};
struct PointOutput {  // x then y
  static constexpr const char* name = "point_output";
  static constexpr Role role = Role::output;
  static constexpr int rows = 2;
  Point p;
  int row = -1;
  template <class V, class S>
  static void fields(V& v, S& s) {
    v("p", s.p);
  }
};
struct LinearOutput {  // Σ weight_i q_index_i
  static constexpr const char* name = "linear_output";
  static constexpr Role role = Role::output;
  static constexpr int rows = 1;
  std::vector<int> index;
  std::vector<double> weight;
  int row = -1;
  template <class V, class S>
  static void fields(V& v, S& s) {
    v("index", s.index, "weight", s.weight);
  }
};

// ---- the registry ----
template <class... K>
struct KindList {};
template <class K>
struct KindTag {
  using type = K;
};

// Every kind, in the order evaluate() assembles them and the model text writes elements.
using Kinds = KindList<RigidBody, PointMass, RotationalSpring, TranslationalSpring, Beam,  //
                       RigidOffset, Weld, Hinge, FixedCoordinate, Slider,                 //
                       ForceInput, TorqueInput,                                     //
                       CoordinateOutput, PointOutput, LinearOutput>;

// f(KindTag<K>{}) for each kind K of the list, in order.
template <class... K, class F>
void for_each_kind(KindList<K...>, F&& f) {
  (f(KindTag<K>{}), ...);
}
template <class F>
void for_each_kind(F&& f) {
  for_each_kind(Kinds{}, std::forward<F>(f));
}

namespace detail {
template <class L>
struct ItemStore;
template <class... K>
struct ItemStore<KindList<K...>> {
  using type = std::tuple<std::vector<K>...>;
};
}  // namespace detail

// Everything that defines a model, as plain data. Validated by the Model constructor.
// add() assigns rows (columns) of constraints, inputs and outputs in call order.
struct ModelDescription {
  ModelDescription() = default;
  explicit ModelDescription(int nq);  // throws std::invalid_argument unless 1 <= nq <= kMaxCoordinates

  template <class K>
  void add(K item) {
    if constexpr (K::role == Role::constraint) {
      item.row = n_constraints;
      n_constraints += K::rows;
    } else if constexpr (K::role == Role::input) {
      item.column = n_inputs++;
    } else if constexpr (K::role == Role::output) {
      item.row = n_outputs;
      n_outputs += K::rows;
    }
    items<K>().push_back(std::move(item));
  }
  template <class K>
  const std::vector<K>& items() const {
    return std::get<std::vector<K>>(items_);
  }
  template <class K>
  std::vector<K>& items() {
    return std::get<std::vector<K>>(items_);
  }

  int nq = 0;
  int n_constraints = 0, n_inputs = 0, n_outputs = 0;
  Vec2 gravity = Vec2::Zero();

 private:
  detail::ItemStore<Kinds>::type items_;
};

// The immutable model.
class Model {
 public:
  explicit Model(ModelDescription description);  // throws std::invalid_argument

  const ModelDescription& description() const { return d_; }
  int nq() const { return d_.nq; }                        // r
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
  kMass = 1u << 0,            // M
  kForces = 1u << 1,          // g
  kTangent = 1u << 2,         // K_t = ∂(M q̈ + g + Bᵀλ)/∂q and C_t = ∂g/∂q̇
  kConstraints = 1u << 3,     // Φ and B = ∂Φ/∂q
  kConstraintRate = 1u << 4,  // ∂(B q̇)/∂q and ∂[(∂(B q̇)/∂q) q̇]/∂q
  kOutputs = 1u << 5,         // y, D = ∂y/∂q and ∂(D q̇)/∂q
  kAll = 0x3fu,
};

// Per-caller workspace: sized once by the constructor, written by evaluate(), never reallocated.
struct ModelData {
  explicit ModelData(const Model& model);
  Mat M;       // r × r
  Vec g;       // r
  Mat Kt;      // r × r
  Mat Ct;      // r × r
  Vec Phi;     // m
  Mat B;       // m × r
  Mat dBv_dq;  // m × r, ∂(B v)/∂q
  Mat dHv_dq;  // m × r, ∂H/∂q with H(q, v) = (∂(B v)/∂q) v (needed to differentiate the start solve)
  Vec y;       // n_y
  Mat D;       // n_y × r
  Mat dDv_dq;  // n_y × r, ∂(D v)/∂q (for the output rate ẏ = D v)
};

// Fill the requested quantities of `data` at (q, v = q̇, a = q̈, λ, t).
// q, v, a: length r; lambda: length m (used only by kTangent). Sizes are the caller's duty
// (the bindings check them); no allocation happens here.
void evaluate(const Model& model, ModelData& data, const Eigen::Ref<const Vec>& q,
              const Eigen::Ref<const Vec>& v, const Eigen::Ref<const Vec>& a,
              const Eigen::Ref<const Vec>& lambda, double t, unsigned request);

// Where each matrix of ModelData can be nonzero: writes to `sums` the entrywise |·| of every matrix of
// an evaluation (kAll), summed over three random states (q, v, a, λ normal, a fixed seed: every caller
// finds the same pattern). The transcription's Jacobian structure and the sparse step
// (step_matrix.hpp) are built from it.
void structural_sums(const Model& model, double t, ModelData& sums);

// Elastic strain energy U = Σ_e (L/2) eᵀ C e of the beams `beams` (indices into items<Beam>()) at q
// (length r); adds scale · ∂U/∂q to grad (length r). Indices are the caller's duty (checked by the
// bindings). No allocation.
double beam_strain_energy(const Model& model, const std::vector<int>& beams, const Eigen::Ref<const Vec>& q,
                          double scale, Eigen::Ref<Vec> grad);

// Adds scale · Σ_e L Gₑᵀ C Gₑ (Gₑ = ∂e/∂q) to hessian (r × r): the Gauss–Newton part of ∂²U/∂q², positive
// semidefinite. The exact Hessian adds Σ_e L (N ∂²ε/∂q² + Q ∂²γ/∂q²), which vanishes with the stress
// resultants: at the strains of a link that stays elastic (1e-5 on the benchmark) it is that much
// smaller. No allocation.
void beam_strain_energy_hessian(const Model& model, const std::vector<int>& beams, const Eigen::Ref<const Vec>& q,
                                double scale, Eigen::Ref<Mat> hessian);

// A (r × s, zero on entry) from the input items of a validated description (evaluate.cpp).
void assemble_input_matrix(const ModelDescription& description, Mat& A);

}  // namespace umdms
