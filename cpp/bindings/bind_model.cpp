// Model description, immutable model, workspace and evaluate().
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "checks.hpp"
#include "umdms/model.hpp"
#include "umdms/model_io.hpp"

namespace py = pybind11;
using namespace umdms;
using namespace pybind11::literals;

void bind_model(py::module_& m) {
  py::class_<Coord>(m, "Coord", "A nodal coordinate: free (index into q) or fixed to ground at a value.")
      .def_static("free", &Coord::free, "index"_a)
      .def_static("fixed", &Coord::fixed, "value"_a)
      .def_readonly("index", &Coord::index)
      .def_readonly("value", &Coord::value)
      .def_property_readonly("is_free", &Coord::is_free)
      .def("__repr__", [](const Coord& c) {
        return c.is_free() ? "Coord.free(" + std::to_string(c.index) + ")"
                           : "Coord.fixed(" + std::to_string(c.value) + ")";
      });

  py::class_<Point>(m, "Point", "Material point of a node: (x, y) + R(theta) offset.")
      .def(py::init([](Coord x, Coord y, Coord th, Vec2 off) { return Point{x, y, th, off}; }), "x"_a, "y"_a,
           "theta"_a, "offset"_a);

  py::class_<RigidBody>(m, "RigidBody")
      .def(py::init([](Coord x, Coord y, Coord th, double mass, Vec2 com, double inertia) {
             return RigidBody{x, y, th, mass, com, inertia};
           }),
           "x"_a, "y"_a, "theta"_a, "mass"_a, "com"_a, "inertia"_a);
  py::class_<PointMass>(m, "PointMass")
      .def(py::init([](Coord x, Coord y, double mass) { return PointMass{x, y, mass}; }), "x"_a, "y"_a, "mass"_a);
  py::class_<RotationalSpring>(m, "RotationalSpring")
      .def(py::init([](Coord a, Coord b, double k, double d, double rest) { return RotationalSpring{a, b, k, d, rest}; }),
           "a"_a, "b"_a, "stiffness"_a, "damping"_a, "rest_angle"_a);
  py::class_<TranslationalSpring>(m, "TranslationalSpring")
      .def(py::init([](Point a, Point b, double k, double d, double l0) { return TranslationalSpring{a, b, k, d, l0}; }),
           "a"_a, "b"_a, "stiffness"_a, "damping"_a, "rest_length"_a);
  py::class_<RigidOffset>(m, "RigidOffset")
      .def(py::init([](Coord tx, Coord ty, Coord rx, Coord ry, Coord rth, Vec2 off) {
             return RigidOffset{tx, ty, rx, ry, rth, off};
           }),
           "tx"_a, "ty"_a, "rx"_a, "ry"_a, "rtheta"_a, "offset"_a);
  py::class_<Hinge>(m, "Hinge")
      .def(py::init([](Coord ax, Coord ay, Coord bx, Coord by) { return Hinge{ax, ay, bx, by}; }), "ax"_a, "ay"_a,
           "bx"_a, "by"_a);
  py::class_<FixedCoordinate>(m, "FixedCoordinate")
      .def(py::init([](Coord c, double v) { return FixedCoordinate{c, v}; }), "c"_a, "value"_a);
  py::class_<Slider>(m, "Slider")
      .def(py::init([](Coord x, Coord y, Vec2 o, Vec2 n) { return Slider{x, y, o, n}; }), "x"_a, "y"_a, "origin"_a,
           "normal"_a);
  py::class_<ForceInput>(m, "ForceInput").def(py::init([](int i) { return ForceInput{i}; }), "index"_a);
  py::class_<TorqueInput>(m, "TorqueInput")
      .def(py::init([](int d, int r) { return TorqueInput{d, r}; }), "driven"_a, "reaction"_a = -1);
  py::class_<CoordinateOutput>(m, "CoordinateOutput").def(py::init([](Coord c) { return CoordinateOutput{c}; }), "c"_a);
  py::class_<PointOutput>(m, "PointOutput").def(py::init([](Point p) { return PointOutput{p}; }), "p"_a);
  py::class_<LinearOutput>(m, "LinearOutput")
      .def(py::init([](std::vector<int> idx, std::vector<double> w) { return LinearOutput{idx, w}; }), "index"_a,
           "weight"_a);

  py::class_<ModelDescription> desc(m, "ModelDescription", "Plain data that defines a model; rows in call order.");
  desc.def(py::init<int>(), "nq"_a)
      .def_readwrite("gravity", &ModelDescription::gravity)
      .def_readonly("nq", &ModelDescription::nq)
      .def_readonly("n_constraints", &ModelDescription::n_constraints)
      .def_readonly("n_inputs", &ModelDescription::n_inputs)
      .def_readonly("n_outputs", &ModelDescription::n_outputs);
  desc.def("add", py::overload_cast<const RigidBody&>(&ModelDescription::add))
      .def("add", py::overload_cast<const PointMass&>(&ModelDescription::add))
      .def("add", py::overload_cast<const RotationalSpring&>(&ModelDescription::add))
      .def("add", py::overload_cast<const TranslationalSpring&>(&ModelDescription::add))
      .def("add", py::overload_cast<const RigidOffset&>(&ModelDescription::add))
      .def("add", py::overload_cast<const Hinge&>(&ModelDescription::add))
      .def("add", py::overload_cast<const FixedCoordinate&>(&ModelDescription::add))
      .def("add", py::overload_cast<const Slider&>(&ModelDescription::add))
      .def("add", py::overload_cast<const ForceInput&>(&ModelDescription::add))
      .def("add", py::overload_cast<const TorqueInput&>(&ModelDescription::add))
      .def("add", py::overload_cast<const CoordinateOutput&>(&ModelDescription::add))
      .def("add", py::overload_cast<const PointOutput&>(&ModelDescription::add))
      .def("add", py::overload_cast<const LinearOutput&>(&ModelDescription::add));

  py::class_<Model, std::shared_ptr<Model>>(m, "Model", "Immutable multibody model (validated on construction).")
      .def(py::init<ModelDescription>(), "description"_a)
      .def_property_readonly("nq", &Model::nq)
      .def_property_readonly("n_constraints", &Model::n_constraints)
      .def_property_readonly("n_inputs", &Model::n_inputs)
      .def_property_readonly("n_outputs", &Model::n_outputs)
      .def_property_readonly("input_matrix", [](const Model& mo) { return Mat(mo.input_matrix()); },
                             "A (r × s), constant.")
      .def("to_text", [](const Model& mo) { return model_to_text(mo.description()); },
           "The description as text (model_io.hpp), read back exactly by model_from_text.");
  m.def(
      "model_from_text", [](const std::string& text) { return std::make_shared<Model>(model_from_text(text)); },
      "text"_a, "The Model of a text written by Model.to_text(); ValueError names the bad line.");

  m.attr("MASS") = static_cast<unsigned>(kMass);
  m.attr("FORCES") = static_cast<unsigned>(kForces);
  m.attr("TANGENT") = static_cast<unsigned>(kTangent);
  m.attr("CONSTRAINTS") = static_cast<unsigned>(kConstraints);
  m.attr("CONSTRAINT_RATE") = static_cast<unsigned>(kConstraintRate);
  m.attr("OUTPUTS") = static_cast<unsigned>(kOutputs);
  m.attr("ALL") = static_cast<unsigned>(kAll);

  // Properties return copies: the workspace stays owned by C++ and is overwritten by evaluate().
  py::class_<ModelData>(m, "ModelData", "Workspace of one caller; evaluate() overwrites what it is asked for.")
      .def(py::init<const Model&>(), "model"_a)
      .def_property_readonly("M", [](const ModelData& d) { return Mat(d.M); })
      .def_property_readonly("g", [](const ModelData& d) { return Vec(d.g); })
      .def_property_readonly("Kt", [](const ModelData& d) { return Mat(d.Kt); })
      .def_property_readonly("Ct", [](const ModelData& d) { return Mat(d.Ct); })
      .def_property_readonly("Phi", [](const ModelData& d) { return Vec(d.Phi); })
      .def_property_readonly("B", [](const ModelData& d) { return Mat(d.B); })
      .def_property_readonly("dBv_dq", [](const ModelData& d) { return Mat(d.dBv_dq); })
      .def_property_readonly("dHv_dq", [](const ModelData& d) { return Mat(d.dHv_dq); })
      .def_property_readonly("y", [](const ModelData& d) { return Vec(d.y); })
      .def_property_readonly("D", [](const ModelData& d) { return Mat(d.D); })
      .def_property_readonly("dDv_dq", [](const ModelData& d) { return Mat(d.dDv_dq); });

  m.def(
      "evaluate",
      [](const Model& mo, ModelData& d, const Eigen::Ref<const Vec>& q, const Eigen::Ref<const Vec>& v,
         const Eigen::Ref<const Vec>& a, const Eigen::Ref<const Vec>& lam, double t, unsigned request) {
        const Index r = mo.nq(), nc = mo.n_constraints();
        if (d.M.rows() != r || d.Phi.size() != nc || d.y.size() != mo.n_outputs())
          throw std::invalid_argument("data was made for another model");
        if (request & ~static_cast<unsigned>(kAll)) throw std::invalid_argument("unknown request bits");
        bind::check_vector(q, r, "q");
        bind::check_vector(v, r, "v");
        bind::check_vector(a, r, "a");
        bind::check_vector(lam, nc, "lam");
        bind::check_finite(t, "t");
        py::gil_scoped_release release;
        evaluate(mo, d, q, v, a, lam, t, request);
      },
      "model"_a, "data"_a, "q"_a, "v"_a, "a"_a, "lam"_a, "t"_a, "request"_a,
      "Fill the requested quantities of data at (q (r), v (r), a (r), lam (m), t).");

  using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  m.def(
      "outputs",
      [](const Model& mo, const Eigen::Ref<const RowMat>& Q) {
        if (Q.cols() != mo.nq()) throw std::invalid_argument("Q must have shape (K, r)");
        if (!Q.allFinite()) throw std::invalid_argument("Q contains NaN or inf");
        RowMat Y(Q.rows(), mo.n_outputs());
        {
          py::gil_scoped_release release;
          ModelData d(mo);
          const Vec zr = Vec::Zero(mo.nq()), zm = Vec::Zero(mo.n_constraints());
          for (Index k = 0; k < Q.rows(); ++k) {
            evaluate(mo, d, Q.row(k).transpose(), zr, zr, zm, 0.0, kOutputs);
            Y.row(k) = d.y.transpose();
          }
        }
        return Y;
      },
      "model"_a, "Q"_a, "Outputs y(q) for each row of Q (K, r): (K, n_y).");
}
