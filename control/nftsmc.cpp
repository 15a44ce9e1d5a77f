#include "control/nftsmc.hpp"

#include "control/math.hpp"

#include <cmath>
#include <string>

namespace amsim::control {

const std::array<GainField<Nftsmc::Gains>, 8>& Nftsmc::gainTable() {
  using G = Gains;
  static const std::array<GainField<G>, 8> table = {{
      {"alpha", "α", "the |e|^γ term of the surface is weighted 1/α", GainRule::kPositive,
       &G::alpha},
      {"beta", "β", "the |ė|^(p/q) term of the surface is weighted 1/β", GainRule::kPositive,
       &G::beta},
      {"gamma", "γ", "fast exponent on e (> 1)", GainRule::kPositive, &G::gamma},
      {"p", "p", "terminal exponent numerator (1 < p/q < 2)", GainRule::kPositive, &G::p},
      {"q", "q", "terminal exponent denominator (1 < p/q < 2)", GainRule::kPositive, &G::q},
      {"mu1", "μ₁", "linear reaching gain", GainRule::kPositive, &G::mu1},
      {"mu2", "μ₂", "power reaching gain", GainRule::kPositive, &G::mu2},
      {"kappa", "κ", "power reaching exponent (0 < κ < 1)", GainRule::kPositive, &G::kappa},
  }};
  return table;
}

Nftsmc::Nftsmc(const Gains& gains, Discretization discretization)
    : discretization_(discretization) {
  setGains(gains);
}

void Nftsmc::setGains(const Gains& gains) {
  validateGainTable(gains, gainTable());
  for (int i = 0; i < static_cast<int>(gains.p.size()); ++i) {
    const std::string coord = coordinateLabel(i);
    const double ratio = gains.p[i] / gains.q[i];
    if (!(ratio > 1.0 && ratio < 2.0))
      throw rangeError("p", "gains 'p' and 'q' for coordinate " + coord +
                               " must satisfy 1 < p/q < 2 (nonsingular terminal surface), got p/q = " +
                               std::to_string(ratio));
    if (!(gains.gamma[i] > 1.0))
      throw rangeError("gamma", "gain 'gamma' for coordinate " + coord + " must be > 1, got " +
                                   std::to_string(gains.gamma[i]));
    if (!(gains.kappa[i] < 1.0))
      throw rangeError("kappa", "gain 'kappa' for coordinate " + coord +
                                   " must be in (0, 1), got " + std::to_string(gains.kappa[i]));
  }
  gains_ = gains;
}

ControlOutput Nftsmc::evaluate(const ControlInput& in, double dt, bool implicit) const {
  const Gains& g = gains_;
  const int n = static_cast<int>(in.xi.size());
  const VecN e = in.xi - in.ref.pos;
  const VecN e_dot = in.xi_dot - in.ref.vel;

  ControlOutput out;
  out.s.resize(n);
  VecN equivalent(n), reaching(n);
  for (int i = 0; i < n; ++i) {
    const double pq = g.p[i] / g.q[i];
    out.s[i] = e[i] + signedPow(e[i], g.gamma[i]) / g.alpha[i] +
               signedPow(e_dot[i], pq) / g.beta[i];
    // Cancels the surface's own dynamics; |e_dot|^(2 - p/q) keeps it finite at e_dot = 0.
    equivalent[i] = g.beta[i] / pq * std::pow(std::abs(e_dot[i]), 2.0 - pq) *
                    (1.0 + g.gamma[i] / g.alpha[i] * std::pow(std::abs(e[i]), g.gamma[i] - 1.0)) *
                    signum(e_dot[i]);
    // The reaching term mu1 s + mu2 |s|^kappa sign(s) enters the surface's dynamics as
    // s_dot = -rho (mu1 s + mu2 |s|^kappa sign(s)), rho = (p / (q beta)) |e_dot|^(p/q - 1).
    // Implicit: the power term, not Lipschitz at s = 0, at the backward-Euler solution
    // x + dt rho mu2 |x|^kappa sign(x) = s (rho frozen at this sample); the linear term stays
    // at this sample (it is not stiff: dt mu1 << 1).
    if (implicit) {
      const double rho = pq / g.beta[i] * std::pow(std::abs(e_dot[i]), pq - 1.0);
      const double x = implicitPowerReach(out.s[i], dt * rho, 0.0, g.mu2[i], g.kappa[i]);
      reaching[i] = g.mu1[i] * out.s[i] + g.mu2[i] * signedPow(x, g.kappa[i]);
    } else {
      reaching[i] = g.mu1[i] * out.s[i] + g.mu2[i] * signedPow(out.s[i], g.kappa[i]);
    }
  }
  const NominalDynamics& nominal = in.nominal;
  out.tau = timesMatrix(nominal.M, in.ref.acc - equivalent - reaching) + nominal.C_xidot + nominal.G;
  return out;
}

}  // namespace amsim::control
