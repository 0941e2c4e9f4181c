#include "umdms/model_io.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <istream>
#include <limits>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

namespace umdms {
namespace {

// Writes one record per line: record() ends the previous line and starts the next.
struct Writer {
  std::ostream& out;
  bool open = false;
  Writer& record(const char* kind) {
    if (open) out << '\n';
    out << kind;
    open = true;
    return *this;
  }
  Writer& operator<<(double v) {
    out << ' ' << v;
    return *this;
  }
  Writer& operator<<(int v) {
    out << ' ' << v;
    return *this;
  }
  Writer& operator<<(const Coord& c) {
    if (c.is_free())
      out << " q" << c.index;
    else
      out << " =" << c.value;
    return *this;
  }
  Writer& operator<<(const Vec2& v) { return *this << v.x() << v.y(); }
  Writer& operator<<(const Point& p) { return *this << p.x << p.y << p.theta << p.offset; }
};

// Records that take a row (column), written sorted by it so that reading re-adds them in order.
using Ordered = std::vector<std::pair<int, std::function<void()>>>;

void flush(Ordered& records) {
  std::stable_sort(records.begin(), records.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& r : records) r.second();
  records.clear();
}

}  // namespace

void write_model(std::ostream& out, const ModelDescription& d) {
  const auto precision = out.precision(std::numeric_limits<double>::max_digits10);
  Writer w{out};
  w.record("umdms-model") << 1;
  w.record("nq") << d.nq;
  w.record("gravity") << d.gravity;
  for (const auto& e : d.rigid_bodies) w.record("rigid_body") << e.x << e.y << e.theta << e.mass << e.com << e.inertia;
  for (const auto& e : d.point_masses) w.record("point_mass") << e.x << e.y << e.mass;
  for (const auto& e : d.rotational_springs)
    w.record("rotational_spring") << e.a << e.b << e.stiffness << e.damping << e.rest_angle;
  for (const auto& e : d.translational_springs)
    w.record("translational_spring") << e.a << e.b << e.stiffness << e.damping << e.rest_length;

  Ordered rec;
  for (const auto& c : d.rigid_offsets)
    rec.emplace_back(c.row, [&] { w.record("rigid_offset") << c.tx << c.ty << c.rx << c.ry << c.rtheta << c.offset; });
  for (const auto& c : d.hinges) rec.emplace_back(c.row, [&] { w.record("hinge") << c.ax << c.ay << c.bx << c.by; });
  for (const auto& c : d.fixed_coordinates)
    rec.emplace_back(c.row, [&] { w.record("fixed_coordinate") << c.c << c.value; });
  for (const auto& c : d.sliders)
    rec.emplace_back(c.row, [&] { w.record("slider") << c.x << c.y << c.origin << c.normal; });
  flush(rec);
  for (const auto& u : d.force_inputs) rec.emplace_back(u.column, [&] { w.record("force_input") << u.index; });
  for (const auto& u : d.torque_inputs)
    rec.emplace_back(u.column, [&] { w.record("torque_input") << u.driven << u.reaction; });
  flush(rec);
  for (const auto& o : d.coordinate_outputs) rec.emplace_back(o.row, [&] { w.record("coordinate_output") << o.c; });
  for (const auto& o : d.point_outputs) rec.emplace_back(o.row, [&] { w.record("point_output") << o.p; });
  for (const auto& o : d.linear_outputs)
    rec.emplace_back(o.row, [&] {
      w.record("linear_output") << static_cast<int>(o.index.size());
      for (std::size_t i = 0; i < o.index.size(); ++i) w << o.index[i] << o.weight[i];
    });
  flush(rec);
  w.record("end");
  out << '\n';
  out.precision(precision);
}

std::string model_to_text(const ModelDescription& description) {
  std::ostringstream out;
  write_model(out, description);
  return out.str();
}

namespace {

// The whole of s as a double. Unlike std::stod, a subnormal (which the writer's 17 digits can produce)
// is read, not refused as out of range; a finite text beyond the double range is refused.
bool parse_double(const std::string& s, double& v) {
  if (s.empty() || std::isspace(static_cast<unsigned char>(s[0]))) return false;
  errno = 0;
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size()) return false;
  return !(errno == ERANGE && std::isinf(v));
}

class Reader {
 public:
  Reader(std::istringstream& in, int line) : in_(in), line_(line) {}
  [[noreturn]] void fail(const std::string& why) const {
    throw std::invalid_argument("model text, line " + std::to_string(line_) + ": " + why);
  }
  std::string word() {
    std::string s;
    if (!(in_ >> s)) fail("too few fields");
    return s;
  }
  double number() {
    const std::string s = word();
    double v = 0.0;
    if (!parse_double(s, v)) fail("'" + s + "' is not a number");
    return v;
  }
  int integer() {
    const double v = number();
    if (v != static_cast<int>(v)) fail("expected a whole number, got " + std::to_string(v));
    return static_cast<int>(v);
  }
  Coord coord() {
    const std::string s = word();
    try {
      std::size_t used = 0;
      // q<index> with digits only: "q-1" would be Coord::free(-1), which reads as a fixed coordinate.
      if (s.size() > 1 && s[0] == 'q' && s.find_first_not_of("0123456789", 1) == std::string::npos) {
        const int i = std::stoi(s.substr(1), &used);
        if (used + 1 == s.size()) return Coord::free(i);
      } else if (s.size() > 1 && s[0] == '=') {
        double v = 0.0;
        if (parse_double(s.substr(1), v)) return Coord::fixed(v);
      }
    } catch (const std::exception&) {
    }
    fail("'" + s + "' is not a coordinate (q<index> or =<value>)");
  }
  Vec2 vec2() {
    const double x = number();
    return Vec2(x, number());
  }
  Point point() {
    Point p;
    p.x = coord();
    p.y = coord();
    p.theta = coord();
    p.offset = vec2();
    return p;
  }
  void done() {
    std::string extra;
    if (in_ >> extra) fail("unexpected field '" + extra + "'");
  }

 private:
  std::istringstream& in_;
  int line_;
};

}  // namespace

ModelDescription read_model(std::istream& in) {
  std::string text;
  int line_no = 0;
  auto next = [&](std::string& out) {
    while (std::getline(in, out)) {
      ++line_no;
      if (out.find_first_not_of(" \t\r") != std::string::npos) return true;
    }
    return false;
  };
  std::string header, version, extra;
  if (next(text)) {
    std::istringstream h(text);
    h >> header >> version;
    h >> extra;
  }
  if (header != "umdms-model" || version != "1" || !extra.empty())
    throw std::invalid_argument("model text, line 1: expected the header 'umdms-model 1'");
  ModelDescription d;
  bool have_nq = false, ended = false;
  while (!ended && next(text)) {
    std::istringstream fields(text);
    Reader r(fields, line_no);
    const std::string kind = r.word();
    if (kind == "end") {
      ended = true;
    } else if (kind == "nq") {
      const int nq = r.integer();
      if (have_nq || nq < 1) r.fail("nq must come once, before everything else, and be ≥ 1");
      d = ModelDescription(nq);
      have_nq = true;
    } else if (!have_nq) {
      r.fail("'" + kind + "' before nq");
    } else if (kind == "gravity") {
      d.gravity = r.vec2();
    } else if (kind == "rigid_body") {
      RigidBody e;
      e.x = r.coord(), e.y = r.coord(), e.theta = r.coord(), e.mass = r.number(), e.com = r.vec2(),
      e.inertia = r.number();
      d.add(e);
    } else if (kind == "point_mass") {
      PointMass e;
      e.x = r.coord(), e.y = r.coord(), e.mass = r.number();
      d.add(e);
    } else if (kind == "rotational_spring") {
      RotationalSpring e;
      e.a = r.coord(), e.b = r.coord(), e.stiffness = r.number(), e.damping = r.number(), e.rest_angle = r.number();
      d.add(e);
    } else if (kind == "translational_spring") {
      TranslationalSpring e;
      e.a = r.point(), e.b = r.point(), e.stiffness = r.number(), e.damping = r.number(),
      e.rest_length = r.number();
      d.add(e);
    } else if (kind == "rigid_offset") {
      RigidOffset c;
      c.tx = r.coord(), c.ty = r.coord(), c.rx = r.coord(), c.ry = r.coord(), c.rtheta = r.coord(),
      c.offset = r.vec2();
      d.add(c);
    } else if (kind == "hinge") {
      Hinge c;
      c.ax = r.coord(), c.ay = r.coord(), c.bx = r.coord(), c.by = r.coord();
      d.add(c);
    } else if (kind == "fixed_coordinate") {
      FixedCoordinate c;
      c.c = r.coord(), c.value = r.number();
      d.add(c);
    } else if (kind == "slider") {
      Slider c;
      c.x = r.coord(), c.y = r.coord(), c.origin = r.vec2(), c.normal = r.vec2();
      d.add(c);
    } else if (kind == "force_input") {
      ForceInput u;
      u.index = r.integer();
      d.add(u);
    } else if (kind == "torque_input") {
      TorqueInput u;
      u.driven = r.integer(), u.reaction = r.integer();
      d.add(u);
    } else if (kind == "coordinate_output") {
      CoordinateOutput o;
      o.c = r.coord();
      d.add(o);
    } else if (kind == "point_output") {
      PointOutput o;
      o.p = r.point();
      d.add(o);
    } else if (kind == "linear_output") {
      LinearOutput o;
      const int n = r.integer();
      if (n < 0) r.fail("negative term count");
      for (int i = 0; i < n; ++i) {
        o.index.push_back(r.integer());
        o.weight.push_back(r.number());
      }
      d.add(o);
    } else {
      r.fail("unknown record '" + kind + "'");
    }
    r.done();
  }
  if (!ended) throw std::invalid_argument("model text: missing 'end' (truncated?)");
  if (!have_nq) throw std::invalid_argument("model text: no 'nq' line (the number of free coordinates)");
  return d;
}

ModelDescription model_from_text(const std::string& text) {
  std::istringstream in(text);
  return read_model(in);
}

}  // namespace umdms
