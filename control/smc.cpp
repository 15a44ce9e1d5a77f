#include "control/smc.hpp"

#include "control/math.hpp"

namespace amsim::control {

const std::array<GainField<Smc::Gains>, 3>& Smc::gainTable() {
  using G = Gains;
  static const std::array<GainField<G>, 3> table = {{
      {"c", "c", "slope of the surface s = ė + c e", GainRule::kPositive, &G::c},
      {"kappa", "κ", "proportional reaching gain", GainRule::kPositive, &G::kappa},
      {"eps", "ε", "switching gain of sign(s)", GainRule::kNonNegative, &G::eps},
  }};
  return table;
}

Smc::Smc(const Gains& gains, Discretization discretization) : discretization_(discretization) {
  setGains(gains);
}

void Smc::setGains(const Gains& gains) {
  validateGainTable(gains, gainTable());
  gains_ = gains;
}

ControlOutput Smc::compute(const ControlInput& in) const {
  const Gains& g = gains_;
  const VecN e = in.xi - in.ref.pos;
  const VecN e_dot = in.xi_dot - in.ref.vel;
  ControlOutput out;
  out.s = e_dot + g.c.cwiseProduct(e);
  const VecN v = in.ref.acc - g.c.cwiseProduct(e_dot) - g.kappa.cwiseProduct(out.s) -
                 g.eps.cwiseProduct(signVec(out.s));
  const NominalDynamics& nominal = in.nominal;
  out.tau = timesMatrix(nominal.M, v) + nominal.C_xidot + nominal.G;
  return out;
}

// The reaching law s_dot = -(kappa s + eps sign(s)), implicit: the sign term at the
// backward-Euler solution x + dt eps Sign(x) = s (Sign set-valued at 0): eps sign(x) away
// from x = 0, and on the surface (|s| <= dt eps) the selection eps (s / (dt eps)) = s / dt
// that puts s on it at the next sample. The linear term stays at this sample (dt kappa << 1).
ControlOutput Smc::computeImplicit(const ControlInput& in, double dt) const {
  const Gains& g = gains_;
  const int n = static_cast<int>(in.xi.size());
  const VecN e = in.xi - in.ref.pos;
  const VecN e_dot = in.xi_dot - in.ref.vel;
  ControlOutput out;
  out.s = e_dot + g.c.cwiseProduct(e);
  VecN sign_term(n);
  for (int i = 0; i < n; ++i) {
    const double x = implicitSignReach(out.s[i], dt, 0.0, g.eps[i]);
    sign_term[i] = x == 0.0 ? out.s[i] / dt : g.eps[i] * signum(x);
  }
  const VecN v = in.ref.acc - g.c.cwiseProduct(e_dot) - g.kappa.cwiseProduct(out.s) - sign_term;
  const NominalDynamics& nominal = in.nominal;
  out.tau = timesMatrix(nominal.M, v) + nominal.C_xidot + nominal.G;
  return out;
}

}  // namespace amsim::control
