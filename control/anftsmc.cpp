#include "control/anftsmc.hpp"

#include "control/math.hpp"

#include <cmath>

namespace amsim::control {

const std::array<GainField<Anftsmc::Gains>, 9>& Anftsmc::gainTable() {
  using G = Gains;
  static const std::array<GainField<G>, 9> table = {{
      {"alpha", "α", "linear term of the sliding surface", GainRule::kPositive, &G::alpha},
      {"beta", "β", "terminal term of the sliding surface", GainRule::kPositive, &G::beta},
      {"a", "a", "terminal exponent numerator (r = a/b)", GainRule::kPositive, &G::a},
      {"b", "b", "terminal exponent denominator (r = a/b)", GainRule::kPositive, &G::b},
      {"k", "k", "proportional reaching gain", GainRule::kPositive, &G::k},
      {"l", "l", "boundary-layer width of sat_l", GainRule::kPositive, &G::l},
      {"L1", "L₁", "adaptation rate of c1", GainRule::kNonNegative, nullptr, &G::L1},
      {"L2", "L₂", "adaptation rate of c2", GainRule::kNonNegative, nullptr, &G::L2},
      {"L3", "L₃", "adaptation rate of c3", GainRule::kNonNegative, nullptr, &G::L3},
  }};
  return table;
}

Anftsmc::Anftsmc(const Gains& gains, Discretization discretization)
    : discretization_(discretization) {
  setGains(gains);
}

void Anftsmc::setGains(const Gains& gains) {
  validateGainTable(gains, gainTable());
  gains_ = gains;
  r_ = gains_.a.cwiseQuotient(gains_.b);
}

ControlOutput Anftsmc::compute(const ControlInput& in) const { return evaluate(in, 0.0, false); }

ControlOutput Anftsmc::compute(const ControlInput& in, double dt) const {
  return evaluate(in, dt, discretization_ == Discretization::kImplicit);
}

ControlOutput Anftsmc::evaluate(const ControlInput& in, double dt, bool implicit) const {
  return in.xi.size() == kDof ? evaluateAt<kDof>(in, dt, implicit) : evaluateAt<Eigen::Dynamic>(in, dt, implicit);
}

template <int N>
ControlOutput Anftsmc::evaluateAt(const ControlInput& in, double dt, bool implicit) const {
  using V = CoordVector<N>;
  const Gains& g = gains_;
  const int n = static_cast<int>(in.xi.size());
  const auto alpha = viewAs<N>(g.alpha), beta = viewAs<N>(g.beta), k = viewAs<N>(g.k);
  const V l = viewAs<N>(g.l);
  const auto r = viewAs<N>(r_);
  const V e = viewAs<N>(in.xi) - viewAs<N>(in.ref.pos);
  const V e_dot = viewAs<N>(in.xi_dot) - viewAs<N>(in.ref.vel);

  // phi(e) = |e|^r sat_l(e) and its exact derivative, continuous at |e| = l.
  V phi, dphi;
  phi.resize(n);
  dphi.resize(n);
  for (int i = 0; i < n; ++i) {
    const double ae = std::abs(e[i]);
    const double pw = std::pow(ae, r[i]);
    phi[i] = pw * sat(e[i], l[i]);
    dphi[i] = ae <= l[i] ? (r[i] + 1.0) * pw / l[i] : r[i] * pw / ae;
  }

  ControlOutput out;
  const V s = e_dot + alpha.cwiseProduct(e) + beta.cwiseProduct(phi);
  const double switching_gain = c_hat_[0] + c_hat_[1] * viewAs<N>(in.xi).norm() + c_hat_[2] * viewAs<N>(in.xi_dot).squaredNorm();
  const V surface_dynamics = alpha.cwiseProduct(e_dot) + beta.cwiseProduct(dphi).cwiseProduct(e_dot);
  // The reaching law s_dot = -(k s + K sat_l(s)), K the switching gain: explicit, at this
  // sample. Implicit: the switching term, whose gain inside the layer K / l reaches 4e5 1/s
  // on the paper scenario (dt K / l of 40 at dt = 1e-4 s), at the backward-Euler solution
  // x + dt K sat_l(x) = s (K frozen at this sample); the linear term k s stays at this
  // sample (dt k << 1).
  V reaching;
  reaching.resize(n);
  if (!implicit) {
    reaching = k.cwiseProduct(s) + switching_gain * satVec<N>(s, l);
  } else {
    for (int i = 0; i < n; ++i) {
      const double x = implicitSatReach(s[i], dt, 0.0, switching_gain, l[i]);
      reaching[i] = k[i] * s[i] + switching_gain * sat(x, l[i]);
    }
  }
  const NominalDynamics& nominal = in.nominal;
  const Eigen::Map<const Eigen::Matrix<double, N, N, 0, (N == Eigen::Dynamic ? kMaxCoordinates : N),
                                      (N == Eigen::Dynamic ? kMaxCoordinates : N)>>
      M(nominal.M.data(), n, n);
  out.s = s;
  out.tau = M * (viewAs<N>(in.ref.acc) - surface_dynamics - reaching) + viewAs<N>(nominal.C_xidot) + viewAs<N>(nominal.G);
  out.c_hat = c_hat_;
  return out;
}

ControlOutput Anftsmc::update(const ControlInput& in, double dt) {
  ControlOutput out = compute(in, dt);
  // The adaptive law stays forward Euler in |s| at this sample: its rates L are small, it
  // is not the stiff part (docs/model.md measures the alternatives).
  const double s_norm = normOf(out.s);
  c_hat_[0] += dt * gains_.L1 * s_norm;
  c_hat_[1] += dt * gains_.L2 * s_norm * normOf(in.xi);
  c_hat_[2] += dt * gains_.L3 * s_norm * squaredNormOf(in.xi_dot);
  return out;
}

}  // namespace amsim::control
