// The three control laws alone, fed states directly: feed-forward at zero error, signs,
// the boundary layer, the adaptive law, gain validation, and the run-time Controller.
#include "control/anftsmc.hpp"
#include "control/controller.hpp"
#include "control/math.hpp"
#include "control/nftsmc.hpp"
#include "control/smc.hpp"
#include "support/random.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>

namespace amsim::control {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// A nominal model that is not special: full SPD inertia, non-zero bias terms.
NominalDynamics randomNominal(test::Random& rnd) {
  Mat8 A;
  for (int i = 0; i < kDof; ++i)
    for (int j = 0; j < kDof; ++j) A(i, j) = rnd.uniform(-1, 1);
  NominalDynamics n;
  n.M = A * A.transpose() + 0.5 * Mat8::Identity();
  n.C_xidot = rnd.velocities(3.0);
  n.G = rnd.velocities(20.0);
  return n;
}

ReferencePoint randomReference(test::Random& rnd) {
  ReferencePoint ref;
  ref.pos = rnd.positions();
  ref.vel = rnd.velocities();
  ref.acc = rnd.velocities(5.0);
  return ref;
}

// A state anywhere around a random reference, with a random nominal model.
ControlInput randomInput(test::Random& rnd) {
  ControlInput in;
  in.ref = randomReference(rnd);
  in.xi = rnd.positions();
  in.xi_dot = rnd.velocities();
  in.nominal = randomNominal(rnd);
  return in;
}

// An input with e = xi - xi_d and e_dot given, identity inertia and no bias terms, so
// tau is minus the law's "acceleration" command and can be read term by term.
ControlInput plainInput(const Vec8& e, const Vec8& e_dot) {
  ControlInput in;
  // Multiples of 1/4, so xi - xi_d gives back e (to the last bit at the layer edge).
  in.ref.pos = Vec8::LinSpaced(0.25, 2.0);
  in.ref.vel = Vec8::LinSpaced(-1.0, 0.75);
  in.xi = in.ref.pos + e;
  in.xi_dot = in.ref.vel + e_dot;
  return in;
}

double relErr(const Vec8& a, const Vec8& b) { return (a - b).norm() / std::max(b.norm(), 1e-300); }

// -------------------------------------------------------------------- feed-forward

template <class Law>
void expectFeedForwardAtZeroError(const Law& law, unsigned seed) {
  test::Random rnd(seed);
  for (int trial = 0; trial < 20; ++trial) {
    ControlInput in;
    in.ref = randomReference(rnd);
    in.xi = in.ref.pos;
    in.xi_dot = in.ref.vel;
    in.nominal = randomNominal(rnd);
    const ControlOutput out = law.compute(in);
    const Vec8 expected = in.nominal.M * in.ref.acc + in.nominal.C_xidot + in.nominal.G;
    EXPECT_LT(relErr(out.tau, expected), 1e-15) << "trial " << trial;
    EXPECT_EQ(out.s, Vec8::Zero()) << "trial " << trial;
  }
}

TEST(Controllers, ZeroErrorGivesTheFeedForwardTerm) {
  expectFeedForwardAtZeroError(Anftsmc(), 1);
  expectFeedForwardAtZeroError(Nftsmc(), 2);
  expectFeedForwardAtZeroError(Smc(), 3);
}

// The switching term of ANFTSMC vanishes with s = 0 even when its adaptive gains are
// large, so the feed-forward result does not depend on c_hat.
TEST(Controllers, AnftsmcZeroErrorIgnoresTheAdaptiveGains) {
  AnftsmcGains g;
  g.L1 = g.L2 = g.L3 = 1.0;
  Anftsmc law(g);
  law.update(plainInput(Vec8::Constant(0.3), Vec8::Constant(-0.2)), 1.0);
  ASSERT_GT(law.adaptiveGains().minCoeff(), 0.0);
  expectFeedForwardAtZeroError(law, 4);
}

// ------------------------------------------------------------------------ signs

template <class Law>
void expectRestoring(const Law& law, const char* name) {
  for (double magnitude : {1e-3, 0.1, 0.4, 2.0}) {
    for (double sign : {1.0, -1.0}) {
      const Vec8 e = Vec8::Constant(sign * magnitude);
      // Position error alone: the force pushes back toward the reference.
      const ControlOutput pos = law.compute(plainInput(e, Vec8::Zero()));
      // Velocity error alone: the force opposes the velocity error.
      const ControlOutput vel = law.compute(plainInput(Vec8::Zero(), e));
      for (int i = 0; i < kDof; ++i) {
        EXPECT_LT(sign * pos.tau[i], 0.0) << name << " e = " << e[i] << " coordinate " << i;
        EXPECT_GT(sign * pos.s[i], 0.0) << name << " e = " << e[i];
        EXPECT_LT(sign * vel.tau[i], 0.0) << name << " e_dot = " << e[i] << " coordinate " << i;
      }
    }
  }
}

TEST(Controllers, PositiveErrorGivesARestoringForce) {
  expectRestoring(Anftsmc(), "anftsmc");
  expectRestoring(Nftsmc(), "nftsmc");
  expectRestoring(Smc(), "smc");
}

// SMC's law in closed form: tau = M (acc - c e_dot - kappa s - eps sign(s)) + C + G.
TEST(Controllers, SmcMatchesItsLawTermByTerm) {
  SmcGains g;
  g.c = Vec8::LinSpaced(1.0, 8.0);
  g.kappa = Vec8::LinSpaced(3.0, 10.0);
  g.eps = Vec8::LinSpaced(0.0, 7.0);
  const Smc law(g);
  test::Random rnd(5);
  for (int trial = 0; trial < 20; ++trial) {
    const ControlInput in = randomInput(rnd);
    const ControlOutput out = law.compute(in);
    Vec8 v;
    for (int i = 0; i < kDof; ++i) {
      const double e = in.xi[i] - in.ref.pos[i], ed = in.xi_dot[i] - in.ref.vel[i];
      const double s = ed + g.c[i] * e;
      EXPECT_DOUBLE_EQ(out.s[i], s);
      v[i] = in.ref.acc[i] - g.c[i] * ed - g.kappa[i] * s - g.eps[i] * (s > 0 ? 1.0 : -1.0);
    }
    EXPECT_LT(relErr(out.tau, in.nominal.M * v + in.nominal.C_xidot + in.nominal.G), 1e-13);
  }
}

// NFTSMC's law in closed form (model.md), including the terminal term's exponents.
TEST(Controllers, NftsmcMatchesItsLawTermByTerm) {
  const NftsmcGains g;
  const Nftsmc law(g);
  test::Random rnd(6);
  for (int trial = 0; trial < 20; ++trial) {
    const ControlInput in = randomInput(rnd);
    const ControlOutput out = law.compute(in);
    Vec8 v;
    for (int i = 0; i < kDof; ++i) {
      const double e = in.xi[i] - in.ref.pos[i], ed = in.xi_dot[i] - in.ref.vel[i];
      const double pq = g.p[i] / g.q[i];
      const double sg_e = e > 0 ? 1.0 : -1.0, sg_ed = ed > 0 ? 1.0 : -1.0;
      const double s = e + std::pow(std::abs(e), g.gamma[i]) * sg_e / g.alpha[i] +
                       std::pow(std::abs(ed), pq) * sg_ed / g.beta[i];
      EXPECT_NEAR(out.s[i], s, 1e-13 * std::max(1.0, std::abs(s)));
      const double eq = g.beta[i] * (g.q[i] / g.p[i]) * std::pow(std::abs(ed), 2.0 - pq) *
                        (1.0 + g.gamma[i] / g.alpha[i] * std::pow(std::abs(e), g.gamma[i] - 1.0)) *
                        sg_ed;
      const double reach = g.mu1[i] * s + g.mu2[i] * std::pow(std::abs(s), g.kappa[i]) * (s > 0 ? 1.0 : -1.0);
      v[i] = in.ref.acc[i] - eq - reach;
    }
    EXPECT_LT(relErr(out.tau, in.nominal.M * v + in.nominal.C_xidot + in.nominal.G), 1e-12);
  }
}

// ----------------------------------------------------- saturation, boundary layer

TEST(Controllers, SatIsLinearInsideTheLayerAndTheSignOutside) {
  const double l = 0.5;
  EXPECT_EQ(sat(0.0, l), 0.0);
  EXPECT_DOUBLE_EQ(sat(0.25, l), 0.5);
  EXPECT_DOUBLE_EQ(sat(-0.1, l), -0.2);
  EXPECT_EQ(sat(l, l), 1.0);    // the edge belongs to the layer and meets sign()
  EXPECT_EQ(sat(-l, l), -1.0);
  EXPECT_EQ(sat(0.5000001, l), 1.0);
  EXPECT_EQ(sat(-7.0, l), -1.0);
  EXPECT_EQ(sat(1e300, l), 1.0);
  const Vec8 v = Vec8::LinSpaced(-1.0, 1.0), width = Vec8::Constant(0.5);
  const Vec8 out = satVec(v, width);
  for (int i = 0; i < kDof; ++i) EXPECT_EQ(out[i], sat(v[i], 0.5));
  EXPECT_EQ(signum(0.0), 0.0);
  EXPECT_EQ(signum(-3.0), -1.0);
}

// ANFTSMC's switching term is c(xi, xi_dot) sat_l(s): with identity inertia, no bias,
// zero velocity error and a known adaptive gain, tau = -(k s + c sat_l(s)) exactly.
TEST(Controllers, AnftsmcSwitchingTermUsesTheBoundaryLayer) {
  AnftsmcGains g;
  g.L1 = 1.0;
  g.L2 = g.L3 = 0.0;
  Anftsmc law(g);
  // One update with |s| known gives c1 = |s| * dt.
  const ControlInput seed_in = plainInput(Vec8::Constant(0.01), Vec8::Zero());
  const double s_norm = law.compute(seed_in).s.norm();
  law.update(seed_in, 2.0);
  const double c1 = law.adaptiveGains()[0];
  ASSERT_DOUBLE_EQ(c1, 2.0 * s_norm);

  // Small errors keep s inside |s| <= l = 0.5 on some coordinates and outside on others.
  Vec8 e;
  e << 1e-4, -1e-4, 2e-3, -2e-3, 0.05, -0.05, 0.3, -0.3;
  const ControlOutput out = law.compute(plainInput(e, Vec8::Zero()));
  int inside = 0, outside = 0;
  for (int i = 0; i < kDof; ++i) {
    const double s = out.s[i];
    const double expected_sat = std::abs(s) <= g.l[i] ? s / g.l[i] : (s > 0 ? 1.0 : -1.0);
    (std::abs(s) <= g.l[i] ? inside : outside) += 1;
    EXPECT_NEAR(out.tau[i], -(g.k[i] * s + c1 * expected_sat), 1e-12 * (1 + std::abs(out.tau[i])))
        << "coordinate " << i << " s = " << s;
  }
  EXPECT_GE(inside, 2);
  EXPECT_GE(outside, 2);
}

// phi(e) read back from the surface with e_dot = 0: s = alpha e + beta phi(e).
double anftsmcPhi(const Anftsmc& law, double e) {
  const ControlOutput out = law.compute(plainInput(Vec8::Constant(e), Vec8::Zero()));
  const AnftsmcGains& g = law.gains();
  return (out.s[0] - g.alpha[0] * e) / g.beta[0];
}

// phi'(e) read back from tau: with identity inertia, no bias and c_hat = 0,
// tau = -(alpha e_dot + beta phi'(e) e_dot) - k s.
double anftsmcDphi(const Anftsmc& law, double e) {
  const double e_dot = 1e-3;
  const ControlOutput out = law.compute(plainInput(Vec8::Constant(e), Vec8::Constant(e_dot)));
  const AnftsmcGains& g = law.gains();
  return (-out.tau[0] - g.k[0] * out.s[0] - g.alpha[0] * e_dot) / (g.beta[0] * e_dot);
}

TEST(Controllers, AnftsmcPhiIsContinuousAtTheLayerEdgeWithTheExactDerivative) {
  for (double a_over_b : {1.0 / 3.0, 3.0}) {
    AnftsmcGains g;
    g.a = Vec8::Constant(a_over_b > 1 ? 15.0 : 5.0);
    g.b = Vec8::Constant(a_over_b > 1 ? 5.0 : 15.0);
    const Anftsmc law(g);
    const double l = g.l[0], r = a_over_b;
    // phi(e) = |e|^r sat_l(e): |e|^(r+1)/l sign(e) inside, |e|^r sign(e) outside.
    for (double e : {0.01, 0.2, 0.49, 0.5, 0.51, 1.0, 3.0}) {
      const double inside = std::pow(e, r + 1) / l, outside = std::pow(e, r);
      EXPECT_NEAR(anftsmcPhi(law, e), e <= l ? inside : outside, 1e-12) << "r " << r << " e " << e;
      EXPECT_NEAR(anftsmcPhi(law, -e), -(e <= l ? inside : outside), 1e-12);
    }
    // Continuity at |e| = l: both sides meet l^r.
    const double tiny = 1e-9;
    EXPECT_NEAR(anftsmcPhi(law, l - tiny), anftsmcPhi(law, l + tiny), 1e-8);
    EXPECT_NEAR(anftsmcPhi(law, -l - tiny), anftsmcPhi(law, -l + tiny), 1e-8);
    EXPECT_NEAR(anftsmcPhi(law, l), std::pow(l, r), 1e-14);

    // phi' against a central difference of phi, away from the edge, on both sides.
    const double h = 1e-6;
    for (double e : {0.05, 0.3, -0.3, 0.8, -2.0}) {
      const double fd = (anftsmcPhi(law, e + h) - anftsmcPhi(law, e - h)) / (2 * h);
      EXPECT_NEAR(anftsmcDphi(law, e), fd, 1e-5 * std::max(1.0, std::abs(fd))) << "r " << r << " e " << e;
    }
    // At the edge phi' has a kink; the law uses the inside (left) derivative there and the
    // outside one just beyond: check each against its one-sided difference.
    const double left = (anftsmcPhi(law, l) - anftsmcPhi(law, l - h)) / h;
    const double right = (anftsmcPhi(law, l + 2 * h) - anftsmcPhi(law, l + h)) / h;
    EXPECT_NEAR(anftsmcDphi(law, l), left, 1e-4 * std::abs(left));
    EXPECT_NEAR(anftsmcDphi(law, l + 1.5 * h), right, 1e-4 * std::abs(right));
    EXPECT_NEAR(anftsmcDphi(law, l), (r + 1) * std::pow(l, r - 1), 1e-9);
    EXPECT_NEAR(anftsmcDphi(law, l * (1 + 1e-12)), r * std::pow(l, r - 1), 1e-9);
  }
}

// ---------------------------------------------------------------- adaptive law

TEST(Controllers, AnftsmcAdaptiveLawIntegratesTheSlidingNorm) {
  AnftsmcGains g;
  g.L1 = 0.3;
  g.L2 = 0.02;
  g.L3 = 0.5;
  Anftsmc law(g);
  EXPECT_EQ(law.adaptiveGains(), Vec3::Zero());

  test::Random rnd(7);
  Vec3 expected = Vec3::Zero();
  for (int k = 0; k < 5; ++k) {
    const ControlInput in = randomInput(rnd);
    const double dt = 1e-3 * (k + 1);
    const ControlOutput before = law.compute(in);
    const ControlOutput out = law.update(in, dt);
    // update() returns the law at the gains in force before the adaptation step.
    EXPECT_EQ(out.tau, before.tau);
    EXPECT_EQ(out.c_hat, expected);
    const double s = out.s.norm();
    expected[0] += dt * g.L1 * s;
    expected[1] += dt * g.L2 * s * in.xi.norm();
    expected[2] += dt * g.L3 * s * in.xi_dot.squaredNorm();
    EXPECT_LT((law.adaptiveGains() - expected).norm(), 1e-15 * expected.norm()) << "update " << k;
  }
  // compute() never adapts.
  const Vec3 held = law.adaptiveGains();
  law.compute(plainInput(Vec8::Ones(), Vec8::Ones()));
  EXPECT_EQ(law.adaptiveGains(), held);
  law.reset();
  EXPECT_EQ(law.adaptiveGains(), Vec3::Zero());
}

TEST(Controllers, AnftsmcAdaptiveGainsStayZeroOnTheSurface) {
  AnftsmcGains g;
  g.L1 = g.L2 = g.L3 = 10.0;
  Anftsmc law(g);
  test::Random rnd(8);
  for (int k = 0; k < 100; ++k) {
    ControlInput in;
    in.ref = randomReference(rnd);
    in.xi = in.ref.pos;
    in.xi_dot = in.ref.vel;
    law.update(in, 0.01);
  }
  EXPECT_EQ(law.adaptiveGains(), Vec3::Zero());
}

// -------------------------------------------------------------- gain validation

// Each gain of the law's table, set to each bad value on one coordinate (or as the
// scalar), makes the constructor and setGains throw an Error naming that gain.
template <class Law>
void expectEveryGainValidated(const char* law_name) {
  using Gains = typename Law::Gains;
  for (const auto& field : Law::gainTable()) {
    std::vector<double> bad = {kNaN, kInf, -kInf, -1.0};
    if (field.rule == GainRule::kPositive) bad.push_back(0.0);
    for (double value : bad) {
      Gains gains;
      if (field.per_coordinate) (gains.*(field.per_coordinate))[5] = value;
      else gains.*(field.scalar) = value;
      const std::string where = std::string(law_name) + "." + std::string(field.name) + " = " +
                                std::to_string(value);
      try {
        Law law(gains);
        ADD_FAILURE() << where << " was accepted";
      } catch (const Error& e) {
        EXPECT_EQ(e.path(), field.name) << where;
        EXPECT_NE(std::string(e.what()).find("'" + std::string(field.name) + "'"), std::string::npos)
            << where << ": " << e.what();
        if (field.per_coordinate) {
          EXPECT_NE(std::string(e.what()).find("psi"), std::string::npos) << e.what();
        }
      }
      Law law;
      EXPECT_THROW(law.setGains(gains), Error) << where;
    }
    if (field.rule == GainRule::kNonNegative) {
      Gains gains;
      if (field.per_coordinate) (gains.*(field.per_coordinate)).setZero();
      else gains.*(field.scalar) = 0.0;
      EXPECT_NO_THROW(Law{gains}) << law_name << "." << field.name << " = 0 is allowed";
    }
  }
}

TEST(Controllers, EveryGainIsValidated) {
  expectEveryGainValidated<Anftsmc>("anftsmc");
  expectEveryGainValidated<Nftsmc>("nftsmc");
  expectEveryGainValidated<Smc>("smc");
}

void expectNftsmcRejects(const std::function<void(NftsmcGains&)>& change, const std::string& gain) {
  NftsmcGains g;
  change(g);
  try {
    Nftsmc law(g);
    ADD_FAILURE() << "accepted; expected an error naming " << gain;
  } catch (const Error& e) {
    EXPECT_EQ(e.path(), gain) << e.what();
    EXPECT_NE(std::string(e.what()).find("'" + gain + "'"), std::string::npos) << e.what();
  }
}

TEST(Controllers, NftsmcChecksItsExponentRanges) {
  expectNftsmcRejects([](NftsmcGains& g) { g.p[2] = 3.0; }, "p");             // p/q = 1
  expectNftsmcRejects([](NftsmcGains& g) { g.p[2] = 2.0; }, "p");             // p/q < 1
  expectNftsmcRejects([](NftsmcGains& g) { g.p[2] = 6.0; }, "p");             // p/q = 2
  expectNftsmcRejects([](NftsmcGains& g) { g.q[2] = 1.0; }, "p");             // p/q = 5
  expectNftsmcRejects([](NftsmcGains& g) { g.gamma[7] = 1.0; }, "gamma");
  expectNftsmcRejects([](NftsmcGains& g) { g.gamma[7] = 0.5; }, "gamma");
  expectNftsmcRejects([](NftsmcGains& g) { g.kappa[0] = 1.0; }, "kappa");
  expectNftsmcRejects([](NftsmcGains& g) { g.kappa[0] = 1.5; }, "kappa");
  NftsmcGains fine;
  fine.p = Vec8::Constant(7.0);
  fine.q = Vec8::Constant(4.0);
  fine.gamma = Vec8::Constant(1.01);
  fine.kappa = Vec8::Constant(0.99);
  EXPECT_NO_THROW(Nftsmc{fine});
}

TEST(Controllers, RejectedGainsLeaveTheOldOnesInForce) {
  AnftsmcGains g;
  g.k = Vec8::Constant(33.0);
  Anftsmc law(g);
  AnftsmcGains bad = g;
  bad.k[1] = -1.0;
  bad.alpha = Vec8::Constant(99.0);
  EXPECT_THROW(law.setGains(bad), Error);
  EXPECT_EQ(law.gains().k, g.k);
  EXPECT_EQ(law.gains().alpha, g.alpha);
}

// -------------------------------------------------------------- Controller variant

TEST(Controllers, ControllerRunsTheLawItWasBuiltWith) {
  test::Random rnd(9);
  const ControlInput in = randomInput(rnd);
  for (ControllerType type : {ControllerType::kAnftsmc, ControllerType::kNftsmc, ControllerType::kSmc}) {
    Controller controller(defaultGains(type));
    EXPECT_EQ(controller.type(), type);
    EXPECT_EQ(controllerFromName(controllerName(type)), type);
    EXPECT_EQ(gainsType(controller.gains()), type);
    const ControlOutput out = controller.update(in, 1e-3);
    Vec8 direct;
    switch (type) {
      case ControllerType::kAnftsmc: direct = Anftsmc().compute(in).tau; break;
      case ControllerType::kNftsmc: direct = Nftsmc().compute(in).tau; break;
      case ControllerType::kSmc: direct = Smc().compute(in).tau; break;
    }
    EXPECT_EQ(out.tau, direct) << controllerName(type);
  }
  EXPECT_EQ(controllerFromName("pid"), std::nullopt);
}

TEST(Controllers, ControllerRejectsAnotherLawsGainsAndKeepsItsOwn) {
  AnftsmcGains g;
  g.beta = Vec8::Constant(7.0);
  Controller controller(g);
  try {
    controller.setGains(SmcGains{});
    ADD_FAILURE() << "SMC gains accepted by an ANFTSMC controller";
  } catch (const Error&) {
    ADD_FAILURE() << "a law mismatch is not a bad gain value";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("smc"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("anftsmc"), std::string::npos) << e.what();
  }
  EXPECT_THROW(controller.setGains(NftsmcGains{}), std::invalid_argument);
  ASSERT_EQ(controller.type(), ControllerType::kAnftsmc);
  EXPECT_EQ(std::get<AnftsmcGains>(controller.gains()).beta, g.beta);

  AnftsmcGains bad = g;
  bad.l[3] = 0.0;
  bad.beta = Vec8::Constant(1.0);
  EXPECT_THROW(controller.setGains(bad), Error);
  EXPECT_EQ(std::get<AnftsmcGains>(controller.gains()).beta, g.beta);

  AnftsmcGains next = g;
  next.beta = Vec8::Constant(3.0);
  controller.setGains(next);
  EXPECT_EQ(std::get<AnftsmcGains>(controller.gains()).beta, next.beta);

  EXPECT_THROW(Controller{SmcGains{.c = Vec8::Constant(-1.0)}}, Error);
}

TEST(Controllers, ControllerResetClearsTheAdaptiveGains) {
  AnftsmcGains g;
  g.L1 = 1.0;
  Controller controller(g);
  const ControlInput in = plainInput(Vec8::Constant(0.2), Vec8::Zero());
  controller.update(in, 0.1);
  EXPECT_GT(controller.update(in, 0.1).c_hat[0], 0.0);
  controller.reset();
  EXPECT_EQ(controller.update(in, 0.1).c_hat, Vec3::Zero());
}

// ------------------------------------------------------- implicit discretization

// The backward-Euler reaching steps solve x + h R(x) = s, with |x| <= |s| and x's sign s's.
TEST(Controllers, ImplicitReachingStepsSolveTheirEquations) {
  test::Random rnd(31);
  for (int trial = 0; trial < 2000; ++trial) {
    const double s = rnd.uniform(-1, 1) * std::pow(10.0, rnd.uniform(-8, 3));
    const double h = std::pow(10.0, rnd.uniform(-7, -1));
    const double k = rnd.uniform(0, 100), K = std::pow(10.0, rnd.uniform(-3, 6)), l = rnd.uniform(0.01, 2);
    const double x = implicitSatReach(s, h, k, K, l);
    EXPECT_NEAR(x + h * (k * x + K * sat(x, l)), s, 1e-13 * std::abs(s)) << trial;
    EXPECT_LE(std::abs(x), std::abs(s));
    EXPECT_GE(x * s, 0.0);

    const double kappa = rnd.uniform(0, 100), eps = rnd.uniform(0, 50);
    const double y = implicitSignReach(s, h, kappa, eps);
    if (std::abs(s) <= h * eps) {
      EXPECT_EQ(y, 0.0) << trial;  // on the surface: sign's selection s / (h eps) is in [-1, 1]
    } else {
      EXPECT_NE(y, 0.0);
      EXPECT_NEAR(y + h * (kappa * y + eps * signum(y)), s, 1e-13 * std::abs(s)) << trial;
    }
    EXPECT_GE(y * s, 0.0);

    const double mu1 = rnd.uniform(0, 100), mu2 = std::pow(10.0, rnd.uniform(-2, 3));
    const double pw = rnd.uniform(0.05, 0.95);
    const double z = implicitPowerReach(s, h, mu1, mu2, pw);
    EXPECT_NEAR(z + h * (mu1 * z + mu2 * signedPow(z, pw)), s, 1e-12 * std::abs(s))
        << trial << " s " << s << " h " << h << " mu2 " << mu2 << " kappa " << pw;
    EXPECT_LE(std::abs(z), std::abs(s));
    EXPECT_GE(z * s, 0.0);
  }
  EXPECT_EQ(implicitSatReach(0.3, 0.0, 50, 1e5, 0.5), 0.3);  // h = 0: the explicit value
  EXPECT_EQ(implicitSignReach(0.3, 0.0, 20, 10), 0.3);
  EXPECT_EQ(implicitPowerReach(-0.3, 0.0, 50, 10, 0.3), -0.3);
  EXPECT_EQ(implicitPowerReach(0.0, 1e-3, 50, 10, 0.3), 0.0);
}

// The implicit law differs from the explicit one by O(dt) at a fixed state: halving dt
// halves the difference (first order), and it vanishes as dt -> 0. The laws are given
// with the same state (ANFTSMC's adaptive gains seeded by the same update).
template <class Law>
void expectImplicitTendsToExplicit(const Law& expl, const Law& impl, double error_scale, unsigned seed,
                                   const char* name) {
  ASSERT_EQ(expl.discretization(), Discretization::kExplicit);
  ASSERT_EQ(impl.discretization(), Discretization::kImplicit);
  test::Random rnd(seed);
  for (int trial = 0; trial < 20; ++trial) {
    ControlInput in;
    in.ref = randomReference(rnd);
    in.xi = in.ref.pos + error_scale * rnd.positions();
    in.xi_dot = in.ref.vel + error_scale * rnd.velocities();
    in.nominal = randomNominal(rnd);
    const Vec8 tau = expl.compute(in).tau;
    EXPECT_EQ(expl.compute(in, 1e-3).tau, tau) << name << ": the explicit law ignores dt";
    EXPECT_EQ(impl.compute(in).tau, tau) << name << ": compute(in) is the explicit law";
    EXPECT_EQ(impl.compute(in, 1e-4).s, expl.compute(in).s) << name << ": the surface is the same";
    double previous = 0.0;
    for (double h = 1e-4; h >= 1e-7; h /= 2) {
      const double diff = (impl.compute(in, h).tau - tau).norm() / tau.norm();
      EXPECT_GT(diff, 0.0) << name << " h " << h;
      if (previous > 0.0) {
        EXPECT_NEAR(previous / diff, 2.0, 0.05) << name << " trial " << trial << " h " << h;
      }
      previous = diff;
    }
    EXPECT_LT(previous, 1e-5) << name;
  }
}

TEST(Controllers, ImplicitLawsTendToTheExplicitOnesAsDtGoesToZero) {
  AnftsmcGains a;
  a.L1 = a.L2 = a.L3 = 1.0;
  Anftsmc anftsmc_expl(a, Discretization::kExplicit), anftsmc_impl(a, Discretization::kImplicit);
  const ControlInput seed_in = plainInput(Vec8::Constant(0.3), Vec8::Constant(-0.2));
  anftsmc_expl.update(seed_in, 0.01);
  anftsmc_impl.update(seed_in, 0.01);
  ASSERT_EQ(anftsmc_expl.adaptiveGains(), anftsmc_impl.adaptiveGains());
  ASSERT_GT(anftsmc_impl.adaptiveGains()[0], 0.0);
  // Small errors: s inside the boundary layer, where the switching term is K s / l (outside
  // it, |x| > l too and sat_l(x) = sat_l(s): the laws agree exactly).
  expectImplicitTendsToExplicit(anftsmc_expl, anftsmc_impl, 1e-3, 41, "anftsmc");
  expectImplicitTendsToExplicit(Nftsmc(NftsmcGains{}, Discretization::kExplicit),
                                Nftsmc(NftsmcGains{}, Discretization::kImplicit), 1.0, 42, "nftsmc");
}

// SMC's implicit sign term differs from the explicit one only within dt eps of the surface
// (where it puts s on it at the next sample): at a state off the surface the two laws are
// equal once dt < |s| / eps, and on it the implicit law is the equivalent control.
TEST(Controllers, ImplicitSmcEqualsTheExplicitLawAwayFromTheSurface) {
  const SmcGains g;
  const Smc expl(g, Discretization::kExplicit), impl(g, Discretization::kImplicit);
  test::Random rnd(43);
  for (int trial = 0; trial < 20; ++trial) {
    const ControlInput in = randomInput(rnd);
    const ControlOutput out = expl.compute(in);
    const double h = 0.5 * out.s.cwiseAbs().minCoeff() / g.eps.maxCoeff();
    EXPECT_EQ(impl.compute(in, h).tau, out.tau) << trial;
    EXPECT_NE(impl.compute(in, 4.0 * out.s.cwiseAbs().maxCoeff() / g.eps.minCoeff()).tau, out.tau) << trial;
  }
  // On the surface's dt-neighbourhood: tau = M (acc - c e_dot - kappa s - s / dt) + C + G.
  Vec8 e = Vec8::Constant(1e-4), e_dot = Vec8::Constant(-1e-3);
  const ControlInput in = plainInput(e, e_dot);
  const double h = 1e-3;
  const ControlOutput out = impl.compute(in, h);
  for (int i = 0; i < kDof; ++i) {
    ASSERT_LE(std::abs(out.s[i]), h * g.eps[i]);
    EXPECT_NEAR(out.tau[i], -(g.c[i] * e_dot[i] + g.kappa[i] * out.s[i] + out.s[i] / h), 1e-12);
  }
}

// A double integrator per coordinate (identity nominal model, exact: e_ddot = tau), the
// input held over each sample period h and integrated exactly. Returns, per run, the
// largest |s| over t >= t_check, the total variation of u per second over t >= t_check
// and whether s ever changed sign over t >= t_check on any coordinate.
struct DoubleIntegratorRun {
  double max_abs_s = 0.0;
  double tv_per_second = 0.0;
  bool s_changed_sign = false;
  bool finite = true;
};

template <class Law>
DoubleIntegratorRun runDoubleIntegrator(Law& law, const Vec8& e0, double h, double duration, double t_check) {
  DoubleIntegratorRun run;
  ControlInput in;
  in.xi = e0;
  in.xi_dot = Vec8::Zero();
  Vec8 u_prev = Vec8::Zero(), s_prev = Vec8::Zero();
  bool have_prev = false;
  const long steps = std::lround(duration / h);
  for (long k = 0; k <= steps; ++k) {
    const double t = static_cast<double>(k) * h;
    const ControlOutput out = law.update(in, h);
    if (!out.tau.allFinite() || !out.s.allFinite()) {
      run.finite = false;
      break;
    }
    if (t >= t_check) {
      run.max_abs_s = std::max(run.max_abs_s, out.s.cwiseAbs().maxCoeff());
      if (have_prev) {
        run.tv_per_second += (out.tau - u_prev).cwiseAbs().maxCoeff();
        for (int i = 0; i < kDof; ++i) run.s_changed_sign |= out.s[i] * s_prev[i] < 0.0;
      }
      have_prev = true;
      u_prev = out.tau;
      s_prev = out.s;
    }
    in.xi += h * in.xi_dot + 0.5 * h * h * out.tau;
    in.xi_dot += h * out.tau;
  }
  run.tv_per_second /= duration - t_check;
  return run;
}

// SMC's sign term: explicit, s chatters across the surface in a band of about h eps and u
// switches by 2 eps every few samples; implicit, s reaches the surface in finite time (the
// continuous law's reaching time, 0.15 s here) and stays within O(h^2) of it (the held
// input's c h^2 / 2 e_ddot), u smooth.
TEST(Controllers, ImplicitSmcReachesTheSurfaceInFiniteTimeWithoutChattering) {
  const Vec8 e0 = Vec8::LinSpaced(0.2, 1.0);
  const double h = 1e-3;
  Smc expl(SmcGains{}, Discretization::kExplicit), impl(SmcGains{}, Discretization::kImplicit);
  const DoubleIntegratorRun ex = runDoubleIntegrator(expl, e0, h, 2.0, 0.2);
  const DoubleIntegratorRun im = runDoubleIntegrator(impl, e0, h, 2.0, 0.2);
  ASSERT_TRUE(ex.finite && im.finite);
  EXPECT_GT(ex.max_abs_s, 0.5 * h * SmcGains{}.eps[0]);  // the explicit law's band
  EXPECT_TRUE(ex.s_changed_sign);
  EXPECT_GT(ex.tv_per_second, 1e4);    // u switching by 2 eps every few samples
  EXPECT_LT(im.max_abs_s, 200.0 * h * h);  // on the surface by 0.2 s, and kept there
  EXPECT_LT(im.tv_per_second, 1e-3 * ex.tv_per_second);
}

// ANFTSMC with a switching gain K grown far beyond 2 l / h (here K h / l reaches ~20, as
// the c3 |xi_dot|^2 term does on the paper scenario): explicit, s overshoots across the
// surface every sample and u chatters; implicit, s decays to the surface without
// changing sign and u is smooth.
TEST(Controllers, ImplicitAnftsmcStaysStableWithASwitchingGainFarAboveTwoOverDt) {
  AnftsmcGains g;
  g.L1 = 1e5;
  g.L2 = g.L3 = 0.0;
  const Vec8 e0 = Vec8::LinSpaced(0.02, 0.2);
  const double h = 1e-3;
  Anftsmc expl(g, Discretization::kExplicit), impl(g, Discretization::kImplicit);
  const DoubleIntegratorRun ex = runDoubleIntegrator(expl, e0, h, 1.0, 0.1);
  const DoubleIntegratorRun im = runDoubleIntegrator(impl, e0, h, 1.0, 0.1);
  ASSERT_TRUE(im.finite);
  EXPECT_GT(impl.adaptiveGains()[0] * h / g.l[0], 5.0) << "the gain is not in the stiff range";
  EXPECT_TRUE(!ex.finite || ex.s_changed_sign);
  EXPECT_TRUE(!ex.finite || ex.tv_per_second > 100.0 * im.tv_per_second)
      << "explicit " << ex.tv_per_second << " implicit " << im.tv_per_second;
  EXPECT_FALSE(im.s_changed_sign);
  EXPECT_LT(im.max_abs_s, 1e-3);
}

// NFTSMC's power reaching term mu2 |s|^kappa sign(s) (kappa < 1, not Lipschitz at 0):
// explicit, at h = 1e-3 s it chatters across the surface; implicit, s stays three orders
// of magnitude closer to the surface and u's variation is a tenth.
TEST(Controllers, ImplicitNftsmcStaysCloserToTheSurfaceWithoutChattering) {
  const Vec8 e0 = Vec8::LinSpaced(0.2, 1.0);
  const double h = 1e-3;
  Nftsmc expl(NftsmcGains{}, Discretization::kExplicit), impl(NftsmcGains{}, Discretization::kImplicit);
  const DoubleIntegratorRun ex = runDoubleIntegrator(expl, e0, h, 3.0, 1.0);
  const DoubleIntegratorRun im = runDoubleIntegrator(impl, e0, h, 3.0, 1.0);
  ASSERT_TRUE(ex.finite && im.finite);
  EXPECT_TRUE(ex.s_changed_sign);
  EXPECT_LT(im.max_abs_s, 1e-3 * ex.max_abs_s);
  EXPECT_LT(im.tv_per_second, 0.1 * ex.tv_per_second);
}

}  // namespace
}  // namespace amsim::control
