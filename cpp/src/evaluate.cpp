// Assembly of M, g, K_t, C_t, Φ, B, ∂(Bq̇)/∂q, y, D from element kernels written on local
// coordinates. A local coordinate that is fixed to ground contributes its constant value and no
// row or column: that is the whole treatment of grounded nodes.
//
// Each kind of the registry (model.hpp) has one `contribute` overload here (an input kind one
// `add_column`); evaluate() and assemble_input_matrix() call them kind by kind in registry order.
#include <array>
#include <cmath>
#include <random>

#include "umdms/model.hpp"

namespace umdms {
namespace {

using Mat2 = Eigen::Matrix2d;

template <int N>
using LVec = Eigen::Matrix<double, N, 1>;
template <int R, int N>
using LMat = Eigen::Matrix<double, R, N>;

template <int N>
struct Local {
  std::array<Coord, N> c;
  LVec<N> q, v, a;

  Local(std::array<Coord, N> cs, const Eigen::Ref<const Vec>& gq, const Eigen::Ref<const Vec>& gv,
        const Eigen::Ref<const Vec>& ga)
      : c(cs) {
    for (int i = 0; i < N; ++i) {
      const bool f = c[i].is_free();
      q[i] = f ? gq[c[i].index] : c[i].value;
      v[i] = f ? gv[c[i].index] : 0.0;
      a[i] = f ? ga[c[i].index] : 0.0;
    }
  }
  void add_vec(Vec& G, const LVec<N>& l) const {
    for (int i = 0; i < N; ++i)
      if (c[i].is_free()) G[c[i].index] += l[i];
  }
  void add_mat(Mat& K, const LMat<N, N>& l) const {
    for (int j = 0; j < N; ++j) {
      if (!c[j].is_free()) continue;
      for (int i = 0; i < N; ++i)
        if (c[i].is_free()) K(c[i].index, c[j].index) += l(i, j);
    }
  }
  template <int R>
  void add_rows(Mat& B, int row, const LMat<R, N>& l) const {
    for (int j = 0; j < N; ++j)
      if (c[j].is_free()) B.template block<R, 1>(row, c[j].index) += l.col(j);
  }
};

inline Mat2 rotation(double th) {
  const double cs = std::cos(th), sn = std::sin(th);
  Mat2 R;
  R << cs, -sn, sn, cs;
  return R;
}
inline Vec2 perp(const Vec2& x) { return Vec2(-x.y(), x.x()); }  // S x, S = rotation by +90°

// The point of evaluation, shared by every contribution.
struct State {
  const Eigen::Ref<const Vec>& q;
  const Eigen::Ref<const Vec>& v;
  const Eigen::Ref<const Vec>& a;
  const Eigen::Ref<const Vec>& lam;
  const Vec2& gravity;
};

// ---------------------------------------------------------------- elements
void contribute(const RigidBody& e, const State& s, ModelData& d, unsigned req) {
  const Vec2& grav = s.gravity;
  const Local<3> L({e.x, e.y, e.theta}, s.q, s.v, s.a);
  const double m = e.mass, th = L.q[2], thd = L.v[2];
  const Vec2 Rc = rotation(th) * e.com;  // centre of mass offset in the global frame
  const Vec2 w = perp(Rc);               // ∂(R c)/∂θ
  if (req & kMass) {
    LMat<3, 3> Me = LMat<3, 3>::Zero();
    Me(0, 0) = Me(1, 1) = m;
    Me.block<2, 1>(0, 2) = Me.block<1, 2>(2, 0).transpose() = m * w;
    Me(2, 2) = e.inertia + m * e.com.squaredNorm();
    L.add_mat(d.M, Me);
  }
  if (req & kForces) {
    LVec<3> ge;
    ge.head<2>() = -m * thd * thd * Rc - m * grav;
    ge[2] = -m * grav.dot(w);
    L.add_vec(d.g, ge);
  }
  if (req & kTangent) {
    LMat<3, 3> Ke = LMat<3, 3>::Zero(), Ce = LMat<3, 3>::Zero();
    Ke.block<2, 1>(0, 2) = -m * Rc * L.a[2] - m * thd * thd * w;
    Ke(2, 2) = -m * Rc.dot(L.a.head<2>()) + m * grav.dot(Rc);
    Ce.block<2, 1>(0, 2) = -2.0 * m * thd * Rc;
    L.add_mat(d.Kt, Ke);
    L.add_mat(d.Ct, Ce);
  }
}

void contribute(const PointMass& e, const State& s, ModelData& d, unsigned req) {
  const Local<2> L({e.x, e.y}, s.q, s.v, s.a);
  if (req & kMass) L.add_mat(d.M, e.mass * LMat<2, 2>::Identity());
  if (req & kForces) L.add_vec(d.g, -e.mass * s.gravity);
}

void contribute(const RotationalSpring& e, const State& s, ModelData& d, unsigned req) {
  const Local<2> L({e.a, e.b}, s.q, s.v, s.a);
  const LVec<2> sign(-1.0, 1.0);
  if (req & kForces) {
    const double tau = e.stiffness * (L.q[1] - L.q[0] - e.rest_angle) + e.damping * (L.v[1] - L.v[0]);
    L.add_vec(d.g, tau * sign);
  }
  if (req & kTangent) {
    const LMat<2, 2> P = sign * sign.transpose();
    L.add_mat(d.Kt, e.stiffness * P);
    L.add_mat(d.Ct, e.damping * P);
  }
}

void contribute(const TranslationalSpring& e, const State& s, ModelData& d, unsigned req) {
  if (!(req & (kForces | kTangent))) return;
  const Local<6> L({e.a.x, e.a.y, e.a.theta, e.b.x, e.b.y, e.b.theta}, s.q, s.v, s.a);
  const Vec2 Rca = rotation(L.q[2]) * e.a.offset, Rcb = rotation(L.q[5]) * e.b.offset;
  LMat<2, 6> G;  // ∂(p_b − p_a)/∂q_local
  G << -Mat2::Identity(), -perp(Rca), Mat2::Identity(), perp(Rcb);
  const Vec2 dist = L.q.segment<2>(3) + Rcb - L.q.head<2>() - Rca;
  const Vec2 ddot = G * L.v;
  const double l = dist.norm();
  const Vec2 n = dist / l;
  const double ldot = n.dot(ddot);
  const double f = e.stiffness * (l - e.rest_length) + e.damping * ldot;
  const LVec<6> Gn = G.transpose() * n;
  if (req & kForces) L.add_vec(d.g, f * Gn);
  if (req & kTangent) {
    const Mat2 Pn = (Mat2::Identity() - n * n.transpose()) / l;  // ∂n/∂dist
    LMat<6, 6> dGn = G.transpose() * Pn * G;                     // ∂(Gᵀn)/∂q
    dGn(2, 2) += Rca.dot(n);
    dGn(5, 5) -= Rcb.dot(n);
    LVec<6> dldot = G.transpose() * (Pn * ddot);  // ∂l̇/∂q
    dldot[2] += n.dot(Rca) * L.v[2];
    dldot[5] -= n.dot(Rcb) * L.v[5];
    const LMat<6, 6> Ke = f * dGn + Gn * (e.stiffness * Gn + e.damping * dldot).transpose();
    L.add_mat(d.Kt, Ke);
    L.add_mat(d.Ct, e.damping * Gn * Gn.transpose());
  }
}


// The beam's strains e = (ε, γ, κ) at its midpoint and their derivatives in the local coordinates
// (xa, ya, θa, xb, yb, θb): G = ∂e/∂q (3 × 6) and the Hessians of ε and γ (κ is linear).
struct BeamStrains {
  LVec<3> e;
  LMat<3, 6> G;
  LMat<6, 6> H_eps, H_gam;

  BeamStrains(const Beam& b, const LVec<6>& q, bool hessians) {
    const double Linv = 1.0 / b.length, th = 0.5 * (q[2] + q[5]);
    const Vec2 d = (q.segment<2>(3) - q.head<2>()) * Linv;
    const Vec2 t(std::cos(th), std::sin(th)), n = perp(t);
    e << t.dot(d) - 1.0, n.dot(d), (q[5] - q[2]) * Linv;
    // ∂ε/∂θ̄ = n·d = γ, ∂γ/∂θ̄ = −t·d = −(1 + ε); d enters with ∓1/L, θ̄ with ½ per node.
    G.row(0) << -Linv * t.transpose(), 0.5 * e[1], Linv * t.transpose(), 0.5 * e[1];
    G.row(1) << -Linv * n.transpose(), -0.5 * (1.0 + e[0]), Linv * n.transpose(), -0.5 * (1.0 + e[0]);
    G.row(2) << 0.0, 0.0, -Linv, 0.0, 0.0, Linv;
    if (!hessians) return;
    // ε: ∂²/∂d∂θ̄ = n, ∂²/∂θ̄² = −(1 + ε); γ: ∂²/∂d∂θ̄ = −t, ∂²/∂θ̄² = −γ.
    LMat<6, 1> Pn, Pt;  // (∂d/∂q)ᵀ n and (∂d/∂q)ᵀ t, times ½ for ∂θ̄/∂θ
    Pn << -Linv * n, 0.0, Linv * n, 0.0;
    Pt << -Linv * t, 0.0, Linv * t, 0.0;
    LMat<6, 1> w = LMat<6, 1>::Zero();
    w[2] = w[5] = 0.5;
    H_eps = Pn * w.transpose() + w * Pn.transpose() - (1.0 + e[0]) * w * w.transpose();
    H_gam = -(Pt * w.transpose() + w * Pt.transpose()) - e[1] * w * w.transpose();
  }
};

inline LVec<3> beam_stiffness(const Beam& b) { return LVec<3>(b.EA, b.GA, b.EI); }

void contribute(const Beam& b, const State& s, ModelData& d, unsigned req) {
  const Local<6> L(b.coords(), s.q, s.v, s.a);
  if (req & kMass) {  // consistent: (L/6)[2 1; 1 2] per coordinate pair, with ρA for x, y and ρI for θ
    LMat<6, 6> Me = LMat<6, 6>::Zero();
    for (int i = 0; i < 3; ++i) {
      const double mu = (i == 2 ? b.rhoI : b.rhoA) * b.length / 6.0;
      Me(i, i) = Me(i + 3, i + 3) = 2.0 * mu;
      Me(i, i + 3) = Me(i + 3, i) = mu;
    }
    L.add_mat(d.M, Me);
  }
  if (!(req & (kForces | kTangent))) return;
  const BeamStrains st(b, L.q, (req & kTangent) != 0);
  const LVec<3> C = beam_stiffness(b);
  const LVec<3> edot = st.G * L.v;
  const LVec<3> sigma = C.cwiseProduct(st.e + b.damping * edot);  // stress resultants N, Q, M
  if (req & kForces) {
    LVec<6> ge = b.length * st.G.transpose() * sigma;
    const Vec2 w = -0.5 * b.rhoA * b.length * s.gravity;
    ge.head<2>() += w;
    ge.segment<2>(3) += w;
    L.add_vec(d.g, ge);
  }
  if (req & kTangent) {
    LMat<3, 6> dedot;  // ∂ė/∂q = ∂(G v)/∂q
    dedot.row(0) = (st.H_eps * L.v).transpose();
    dedot.row(1) = (st.H_gam * L.v).transpose();
    dedot.row(2).setZero();
    const LMat<3, 6> CG = C.asDiagonal() * st.G;
    const LMat<6, 6> Ke =
        b.length * (CG.transpose() * (st.G + b.damping * dedot) + sigma[0] * st.H_eps + sigma[1] * st.H_gam);
    L.add_mat(d.Kt, Ke);
    if (b.damping > 0.0) L.add_mat(d.Ct, b.length * b.damping * CG.transpose() * st.G);
  }
}

// ---------------------------------------------------------------- constraints
void contribute(const RigidOffset& c, const State& s, ModelData& d, unsigned req) {
  const Local<5> L({c.tx, c.ty, c.rx, c.ry, c.rtheta}, s.q, s.v, s.v);
  const Vec2 Rc = rotation(L.q[4]) * c.offset;
  if (req & kConstraints) {
    d.Phi.segment<2>(c.row) = L.q.head<2>() - L.q.segment<2>(2) - Rc;
    LMat<2, 5> Bl;
    Bl << Mat2::Identity(), -Mat2::Identity(), -perp(Rc);
    L.add_rows<2>(d.B, c.row, Bl);
  }
  if (req & kConstraintRate) {
    LMat<2, 5> Hl = LMat<2, 5>::Zero();
    Hl.col(4) = Rc * L.v[4];
    L.add_rows<2>(d.dBv_dq, c.row, Hl);
    Hl.col(4) = perp(Rc) * (L.v[4] * L.v[4]);  // H = R c θ̇²
    L.add_rows<2>(d.dHv_dq, c.row, Hl);
  }
  if (req & kTangent) {
    LMat<5, 5> Kl = LMat<5, 5>::Zero();
    Kl(4, 4) = Rc.dot(s.lam.segment<2>(c.row));
    L.add_mat(d.Kt, Kl);
  }
}

void contribute(const Weld& c, const State& s, ModelData& d, unsigned req) {
  // The translation rows are those of a rigid offset with b on a; the last row is θb − θa − angle.
  const Local<6> L(c.coords(), s.q, s.v, s.v);
  const Vec2 Rc = rotation(L.q[2]) * c.offset;
  if (req & kConstraints) {
    d.Phi.segment<2>(c.row) = L.q.segment<2>(3) - L.q.head<2>() - Rc;
    d.Phi[c.row + 2] = L.q[5] - L.q[2] - c.angle;
    LMat<3, 6> Bl = LMat<3, 6>::Zero();
    Bl.block<2, 2>(0, 0) = -Mat2::Identity();
    Bl.block<2, 1>(0, 2) = -perp(Rc);
    Bl.block<2, 2>(0, 3) = Mat2::Identity();
    Bl(2, 2) = -1.0;
    Bl(2, 5) = 1.0;
    L.add_rows<3>(d.B, c.row, Bl);
  }
  if (req & kConstraintRate) {
    LMat<3, 6> Hl = LMat<3, 6>::Zero();
    Hl.block<2, 1>(0, 2) = Rc * L.v[2];
    L.add_rows<3>(d.dBv_dq, c.row, Hl);
    Hl.block<2, 1>(0, 2) = perp(Rc) * (L.v[2] * L.v[2]);
    L.add_rows<3>(d.dHv_dq, c.row, Hl);
  }
  if (req & kTangent) {
    LMat<6, 6> Kl = LMat<6, 6>::Zero();
    Kl(2, 2) = Rc.dot(s.lam.segment<2>(c.row));
    L.add_mat(d.Kt, Kl);
  }
}

void contribute(const Hinge& c, const State& s, ModelData& d, unsigned req) {
  if (!(req & kConstraints)) return;
  const Local<4> L({c.ax, c.ay, c.bx, c.by}, s.q, s.q, s.q);
  d.Phi.segment<2>(c.row) = L.q.tail<2>() - L.q.head<2>();
  LMat<2, 4> Bl;
  Bl << -Mat2::Identity(), Mat2::Identity();
  L.add_rows<2>(d.B, c.row, Bl);
}

void contribute(const FixedCoordinate& c, const State& s, ModelData& d, unsigned req) {
  if (!(req & kConstraints)) return;
  d.Phi[c.row] = s.q[c.c.index] - c.value;
  d.B(c.row, c.c.index) += 1.0;
}

void contribute(const Slider& c, const State& s, ModelData& d, unsigned req) {
  if (!(req & kConstraints)) return;
  const Local<2> L({c.x, c.y}, s.q, s.q, s.q);
  d.Phi[c.row] = c.normal.dot(L.q - c.origin);
  L.add_rows<1>(d.B, c.row, c.normal.transpose());
}

// ---------------------------------------------------------------- inputs (columns of A)
void add_column(const ForceInput& u, Mat& A) { A(u.index, u.column) = 1.0; }
void add_column(const TorqueInput& u, Mat& A) {
  A(u.driven, u.column) = 1.0;
  if (u.reaction >= 0) A(u.reaction, u.column) = -1.0;
}

// ---------------------------------------------------------------- outputs
// D of coordinate and linear outputs is constant: they leave ∂(D v)/∂q zero.
void contribute(const CoordinateOutput& o, const State& s, ModelData& d, unsigned req) {
  if (!(req & kOutputs)) return;
  d.y[o.row] = o.c.is_free() ? s.q[o.c.index] : o.c.value;
  if (o.c.is_free()) d.D(o.row, o.c.index) = 1.0;
}

void contribute(const PointOutput& o, const State& s, ModelData& d, unsigned req) {
  if (!(req & kOutputs)) return;
  const Point& p = o.p;
  const int row = o.row;
  const Local<3> L({p.x, p.y, p.theta}, s.q, s.v, s.q);
  const Vec2 Rc = rotation(L.q[2]) * p.offset;
  d.y.segment<2>(row) = L.q.head<2>() + Rc;
  LMat<2, 3> Dl;
  Dl << Mat2::Identity(), perp(Rc);
  L.add_rows<2>(d.D, row, Dl);
  LMat<2, 3> dDv = LMat<2, 3>::Zero();  // D v = ṗ + S R c θ̇, so only θ enters: ∂/∂θ = S S R c θ̇ = −R c θ̇
  dDv.col(2) = -Rc * L.v[2];
  L.add_rows<2>(d.dDv_dq, row, dDv);
}

void contribute(const LinearOutput& o, const State& s, ModelData& d, unsigned req) {
  if (!(req & kOutputs)) return;
  for (std::size_t i = 0; i < o.index.size(); ++i) {
    d.y[o.row] += o.weight[i] * s.q[o.index[i]];
    d.D(o.row, o.index[i]) += o.weight[i];
  }
}

}  // namespace

void evaluate(const Model& model, ModelData& d, const Eigen::Ref<const Vec>& q,
              const Eigen::Ref<const Vec>& v, const Eigen::Ref<const Vec>& a,
              const Eigen::Ref<const Vec>& lam, double /*t: no element depends on time yet*/,
              unsigned req) {
  const ModelDescription& md = model.description();
  if (req & kMass) d.M.setZero();
  if (req & kForces) d.g.setZero();
  if (req & kTangent) {
    d.Kt.setZero();
    d.Ct.setZero();
  }
  if (req & kConstraints) {
    d.Phi.setZero();
    d.B.setZero();
  }
  if (req & kConstraintRate) {
    d.dBv_dq.setZero();
    d.dHv_dq.setZero();
  }
  if (req & kOutputs) {
    d.y.setZero();
    d.D.setZero();
    d.dDv_dq.setZero();
  }

  const State s{q, v, a, lam, md.gravity};
  for_each_kind([&](auto tag) {
    using K = typename decltype(tag)::type;
    if constexpr (K::role != Role::input)
      for (const K& item : md.items<K>()) contribute(item, s, d, req);
  });
}

double beam_strain_energy(const Model& model, const std::vector<int>& beams, const Eigen::Ref<const Vec>& q,
                          double scale, Eigen::Ref<Vec> grad) {
  const auto& items = model.description().items<Beam>();
  double U = 0.0;
  for (int k : beams) {
    const Beam& b = items[k];
    const Local<6> L(b.coords(), q, q, q);
    const BeamStrains st(b, L.q, false);
    const LVec<3> Ce = beam_stiffness(b).cwiseProduct(st.e);
    U += 0.5 * b.length * st.e.dot(Ce);
    const LVec<6> ge = (scale * b.length) * (st.G.transpose() * Ce);
    for (int i = 0; i < 6; ++i)
      if (L.c[i].is_free()) grad[L.c[i].index] += ge[i];
  }
  return U;
}

void beam_strain_energy_hessian(const Model& model, const std::vector<int>& beams, const Eigen::Ref<const Vec>& q,
                                double scale, Eigen::Ref<Mat> hessian) {
  const auto& items = model.description().items<Beam>();
  for (int k : beams) {
    const Beam& b = items[k];
    const Local<6> L(b.coords(), q, q, q);
    const BeamStrains st(b, L.q, false);
    const LMat<6, 6> He = (scale * b.length) * (st.G.transpose() * beam_stiffness(b).asDiagonal() * st.G);
    for (int i = 0; i < 6; ++i) {
      if (!L.c[i].is_free()) continue;
      for (int j = 0; j < 6; ++j)
        if (L.c[j].is_free()) hessian(L.c[i].index, L.c[j].index) += He(i, j);
    }
  }
}

void structural_sums(const Model& model, double t, ModelData& sums) {
  const Index r = model.nq(), m = model.n_constraints();
  ModelData d(model);
  for (Mat* x : {&sums.M, &sums.Kt, &sums.Ct, &sums.B, &sums.dBv_dq, &sums.dHv_dq, &sums.D, &sums.dDv_dq})
    x->setZero();
  std::mt19937 gen(12345);
  std::normal_distribution<double> nd;
  for (int trial = 0; trial < 3; ++trial) {
    Vec q(r), v(r), a(r), l(m);
    for (Vec* x : {&q, &v, &a}) for (Index i = 0; i < r; ++i) (*x)[i] = nd(gen);
    for (Index i = 0; i < m; ++i) l[i] = nd(gen);
    evaluate(model, d, q, v, a, l, t, kAll);
    sums.M += d.M.cwiseAbs();
    sums.Kt += d.Kt.cwiseAbs();
    sums.Ct += d.Ct.cwiseAbs();
    sums.B += d.B.cwiseAbs();
    sums.dBv_dq += d.dBv_dq.cwiseAbs();
    sums.dHv_dq += d.dHv_dq.cwiseAbs();
    sums.D += d.D.cwiseAbs();
    sums.dDv_dq += d.dDv_dq.cwiseAbs();
  }
}

void assemble_input_matrix(const ModelDescription& md, Mat& A) {
  for_each_kind([&](auto tag) {
    using K = typename decltype(tag)::type;
    if constexpr (K::role == Role::input)
      for (const K& item : md.items<K>()) add_column(item, A);
  });
}

}  // namespace umdms
