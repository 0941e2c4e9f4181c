// Model description, immutable model, workspace and evaluate(). The item classes (RigidBody, Hinge, …)
// and ModelDescription.add are made from the registry of kinds (umdms/model.hpp), one loop.
#include <algorithm>
#include <cctype>
#include <string>
#include <vector>

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "checks.hpp"
#include "umdms/model.hpp"
#include "umdms/model_io.hpp"

namespace py = pybind11;
using namespace umdms;
using namespace pybind11::literals;

namespace {

// "RigidBody" for rigid_body: the Python class of a kind.
std::string class_name(const char* name) {
  std::string s;
  bool upper = true;
  for (const char* c = name; *c; ++c) {
    if (*c == '_') {
      upper = true;
    } else {
      s += upper ? static_cast<char>(std::toupper(static_cast<unsigned char>(*c))) : *c;
      upper = false;
    }
  }
  return s;
}

const char* role_name(Role role) {
  switch (role) {
    case Role::element: return "element";
    case Role::constraint: return "constraint";
    case Role::input: return "input";
    case Role::output: return "output";
  }
  return "";
}

template <class X> const char* type_name();
template <> const char* type_name<Coord>() { return "Coord"; }
template <> const char* type_name<Point>() { return "Point"; }
template <> const char* type_name<double>() { return "float"; }
template <> const char* type_name<Vec2>() { return "a 2-vector of floats"; }
template <> const char* type_name<int>() { return "int"; }
template <> const char* type_name<std::vector<int>>() { return "list[int]"; }
template <> const char* type_name<std::vector<double>>() { return "list[float]"; }

// The constructor's arguments: the fields in record order, by position or by name. Only an
// index_or_ground field may be left out (it stays −1, ground). A missing, repeated, unknown or
// mistyped argument is a TypeError that names it.
class ArgReader {
 public:
  ArgReader(const std::string& cls, const py::args& args, const py::kwargs& kwargs)
      : cls_(cls), args_(args), kwargs_(kwargs) {}

  template <class X>
  void operator()(const char* name, X& x, Check check = Check::finite) {
    names_.emplace_back(name);
    py::object o;
    const bool named = kwargs_.contains(name);
    if (next_ < args_.size()) {
      if (named) throw py::type_error(cls_ + "(): got multiple values for argument '" + name + "'");
      o = args_[next_++];
    } else if (named) {
      o = kwargs_[name];
      ++used_;
    } else if (check == Check::index_or_ground) {
      return;
    } else {
      throw py::type_error(cls_ + "(): missing argument '" + name + "'");
    }
    try {
      x = o.cast<X>();
    } catch (const py::cast_error&) {
      throw py::type_error(cls_ + "(): argument '" + name + "' must be " + type_name<X>() + ", got " +
                           py::str(py::type::of(o).attr("__name__")).cast<std::string>());
    }
  }
  void operator()(const char* index_name, std::vector<int>& index, const char* weight_name,
                  std::vector<double>& weight) {
    (*this)(index_name, index);
    (*this)(weight_name, weight);
  }
  void done() const {
    if (next_ < args_.size())
      throw py::type_error(cls_ + "() takes " + std::to_string(names_.size()) + " arguments, got " +
                           std::to_string(args_.size()));
    if (used_ == kwargs_.size()) return;
    for (const auto& kv : kwargs_) {
      const std::string key = py::str(kv.first);
      if (std::find(names_.begin(), names_.end(), key) == names_.end())
        throw py::type_error(cls_ + "(): unexpected argument '" + key + "'");
    }
  }

 private:
  std::string cls_;
  const py::args& args_;
  const py::kwargs& kwargs_;
  std::size_t next_ = 0, used_ = 0;
  std::vector<std::string> names_;
};

// The constructor's signature, for the docstring and for the class attribute `arguments`.
struct Signature {
  std::vector<std::string> names;
  std::string text;
  template <class X>
  void operator()(const char* name, const X&, Check check = Check::finite) {
    text += (names.empty() ? "" : ", ") + std::string(name) + ": " + type_name<X>() +
            (check == Check::index_or_ground ? " = -1" : "");
    names.emplace_back(name);
  }
  void operator()(const char* index_name, const std::vector<int>& index, const char* weight_name,
                  const std::vector<double>& weight) {
    (*this)(index_name, index);
    (*this)(weight_name, weight);
  }
};

// One Python class per kind of the registry, and its ModelDescription.add overload.
template <class K>
void bind_kind(py::module_& m, py::class_<ModelDescription>& desc) {
  const std::string cls = class_name(K::name);
  Signature sig;
  const K blank{};
  K::fields(sig, blank);
  const std::string doc = cls + "(" + sig.text + ")\n\nThe model item '" + K::name + "' (" + role_name(K::role) +
                          "); see cpp/include/umdms/model.hpp.";
  py::class_<K>(m, cls.c_str(), doc.c_str())
      .def(py::init([cls](const py::args& args, const py::kwargs& kwargs) {
        K item;
        ArgReader reader(cls, args, kwargs);
        K::fields(reader, item);
        reader.done();
        return item;
      }))
      .def_property_readonly_static("kind", [](const py::object&) { return K::name; })
      .def_property_readonly_static("role", [](const py::object&) { return role_name(K::role); })
      .def_property_readonly_static("arguments", [sig](const py::object&) { return py::tuple(py::cast(sig.names)); });
  desc.def("add", [](ModelDescription& d, const K& item) { d.add(item); }, "item"_a);
}

}  // namespace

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

  py::class_<ModelDescription> desc(m, "ModelDescription", "Plain data that defines a model; rows in call order.");
  desc.def(py::init([](long long nq) {
             check_coordinate_count(nq);
             return ModelDescription(static_cast<int>(nq));
           }),
           "nq"_a)
      .def_readwrite("gravity", &ModelDescription::gravity)
      .def_readonly("nq", &ModelDescription::nq)
      .def_readonly("n_constraints", &ModelDescription::n_constraints)
      .def_readonly("n_inputs", &ModelDescription::n_inputs)
      .def_readonly("n_outputs", &ModelDescription::n_outputs);

  py::list kinds;
  for_each_kind([&](auto tag) {
    using K = typename decltype(tag)::type;
    bind_kind<K>(m, desc);
    kinds.append(K::name);
  });
  m.attr("kinds") = py::tuple(kinds);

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

  m.def(
      "beam_strain_energy",
      [](const Model& mo, const std::vector<int>& beams, const Eigen::Ref<const RowMat>& Q) {
        const int n = static_cast<int>(mo.description().items<Beam>().size());
        for (int k : beams)
          if (k < 0 || k >= n)
            throw std::invalid_argument("beams: index " + std::to_string(k) + " is not a beam of the model (it has " +
                                        std::to_string(n) + ")");
        if (Q.cols() != mo.nq()) throw std::invalid_argument("Q must have shape (K, r)");
        if (!Q.allFinite()) throw std::invalid_argument("Q contains NaN or inf");
        Vec U(Q.rows());
        RowMat G = RowMat::Zero(Q.rows(), mo.nq());
        {
          py::gil_scoped_release release;
          for (Index k = 0; k < Q.rows(); ++k) U[k] = beam_strain_energy(mo, beams, Q.row(k).transpose(), 1.0, G.row(k).transpose());
        }
        return py::make_tuple(U, G);
      },
      "model"_a, "beams"_a, "Q"_a,
      "Elastic strain energy of the beam elements `beams` (indices in model order) for each row of Q (K, r):\n"
      "(U (K,), dU/dq (K, r)).");
}
