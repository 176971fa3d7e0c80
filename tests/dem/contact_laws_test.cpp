// The frictional contact laws (contact_laws.hpp), their options and time-step limit
// (contact_model.hpp) and the per-contact history store (contact_history.hpp), against hand
// computations, conservation laws, the exchange symmetry of a pair, brute-force references and the
// analytic periods of two spheres in contact.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "demcal/dem/cell.hpp"
#include "demcal/dem/contact_history.hpp"
#include "demcal/dem/contact_laws.hpp"
#include "demcal/dem/contact_model.hpp"
#include "demcal/dem/material.hpp"
#include "demcal/dem/neighbor_list.hpp"
#include "demcal/dem/particles.hpp"

namespace demcal::dem {
namespace {

using FullLaw =
    FrictionalContactLaw<LinearNormal, LinearHistoryTangential, SdsRolling, SdsTwisting>;
using TangentialOnly = FrictionalContactLaw<LinearNormal, LinearHistoryTangential, NoLaw, NoLaw>;

Material material(double damping = 1.0) {
  Material m;
  m.stiffness = 1e5;
  m.damping = damping;
  return m;
}

ContactModel full_model() {
  ContactModel c;
  c.tangential = TangentialLaw::kLinearHistory;
  c.friction = 0.5;
  c.rolling = RollingLaw::kSds;
  c.rolling_stiffness = 2e4;
  c.rolling_damping = 0.3;
  c.rolling_friction = 0.1;
  c.twisting = TwistingLaw::kSds;
  c.twisting_stiffness = 1e-3;
  c.twisting_damping = 1e-6;
  c.twisting_friction = 1e-4;
  return c;
}

FullLaw full_law(const Material& m, const ContactModel& c) {
  return FullLaw{LinearNormal(m), LinearHistoryTangential(m, c), SdsRolling(c), SdsTwisting(c)};
}

// A contact along the x axis: i at +x of j.
ContactGeometry along_x(double ai, double aj, double delta) {
  ContactGeometry g;
  g.n = Vec3(1.0, 0.0, 0.0);
  g.overlap = delta;
  g.v_rel = Vec3::Zero();
  g.omega_i = Vec3::Zero();
  g.omega_j = Vec3::Zero();
  g.radius_i = ai;
  g.radius_j = aj;
  return g;
}

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> z;
  Vec3 v(z(rng), z(rng), z(rng));
  return v.normalized();
}

// A random contact state of 1 mm spheres with velocities and spins of a dense shear flow.
ContactGeometry random_geometry(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> z;
  ContactGeometry g;
  g.n = random_unit(rng);
  g.radius_i = 1e-3 * (0.5 + u(rng));
  g.radius_j = 1e-3 * (0.5 + u(rng));
  g.overlap = 1e-5 * u(rng);
  g.v_rel = 1e-2 * Vec3(z(rng), z(rng), z(rng));
  g.omega_i = 10.0 * Vec3(z(rng), z(rng), z(rng));
  g.omega_j = 10.0 * Vec3(z(rng), z(rng), z(rng));
  return g;
}

// A random history of the full law: springs of the order of their Coulomb limits, tilted out of
// the tangent plane a little.
std::vector<double> random_history(std::mt19937_64& rng, double scale = 1.0) {
  std::normal_distribution<double> z;
  std::vector<double> h(FullLaw::kHistory);
  for (int s = 0; s < 3; ++s) h[s] = scale * 2e-7 * z(rng);
  for (int s = 3; s < 6; ++s) h[s] = scale * 2e-8 * z(rng);
  h[6] = scale * 0.05 * z(rng);
  return h;
}

// The pair seen from the other particle: n, v_rel and the history's odd slots change sign.
ContactGeometry swapped(const ContactGeometry& g) {
  ContactGeometry s = g;
  s.n = -g.n;
  s.v_rel = -g.v_rel;
  std::swap(s.omega_i, s.omega_j);
  std::swap(s.radius_i, s.radius_j);
  return s;
}

double scale_of(const Vec3& a, const Vec3& b) {
  return std::max({a.norm(), b.norm(), 1e-300});
}

// ---- Options.

// Every value's name parses back to it.
template <class Law>
void round_trip(std::initializer_list<Law> laws) {
  for (Law law : laws) {
    Law parsed = *std::prev(laws.end()) == law ? *laws.begin() : *std::prev(laws.end());
    ASSERT_TRUE(parse_law(law_name(law), &parsed, nullptr));
    EXPECT_EQ(parsed, law);
  }
}

TEST(ContactModel, NamesRoundTripAndUnknownNamesAreRefusedWithTheKnownOnes) {
  round_trip({NormalLaw::kLinear, NormalLaw::kHertz});
  round_trip({TangentialLaw::kNone, TangentialLaw::kLinearHistory});
  round_trip({RollingLaw::kNone, RollingLaw::kSds});
  round_trip({TwistingLaw::kNone, TwistingLaw::kSds});
  EXPECT_EQ(law_name(NormalLaw::kHertz), "hertz");
  EXPECT_EQ(law_name(TangentialLaw::kLinearHistory), "linear_history");
  EXPECT_EQ(law_name(RollingLaw::kSds), "sds");

  std::string error;
  NormalLaw normal = NormalLaw::kHertz;
  EXPECT_FALSE(parse_law("hooke", &normal, &error));
  EXPECT_EQ(normal, NormalLaw::kHertz);  // untouched
  EXPECT_EQ(error, "unknown normal law 'hooke': expected one of linear, hertz");
  TangentialLaw tangential = TangentialLaw::kNone;
  EXPECT_FALSE(parse_law("mindlin", &tangential, &error));
  EXPECT_EQ(error, "unknown tangential law 'mindlin': expected one of none, linear_history");
  TwistingLaw twisting = TwistingLaw::kNone;
  EXPECT_FALSE(parse_law("marshall", &twisting, &error));
  EXPECT_EQ(error, "unknown twisting law 'marshall': expected one of none, sds");
}

TEST(ContactModel, IsValidNamesTheKeyAndRotationIsNeededByFrictionOnly) {
  std::string error;
  ContactModel c;
  EXPECT_TRUE(c.is_valid(&error));
  EXPECT_FALSE(c.needs_rotation());
  c.normal = NormalLaw::kHertz;  // without a modulus
  EXPECT_FALSE(c.is_valid(&error));
  EXPECT_NE(error.find("contact.hertz_modulus = 0: expected a finite value > 0"), std::string::npos)
      << error;
  c = full_model();
  EXPECT_TRUE(c.is_valid(&error)) << error;
  EXPECT_TRUE(c.needs_rotation());
  c.friction = -1.0;
  EXPECT_FALSE(c.is_valid(&error));
  EXPECT_NE(error.find("contact.friction = -1"), std::string::npos) << error;
  c = full_model();
  c.rolling_stiffness = 0.0;  // the Coulomb reset divides by it
  EXPECT_FALSE(c.is_valid(&error));
  EXPECT_NE(error.find("contact.rolling_stiffness"), std::string::npos) << error;
  c = full_model();
  c.twisting_damping = std::nan("");
  EXPECT_FALSE(c.is_valid(&error));
  EXPECT_NE(error.find("contact.twisting_damping"), std::string::npos) << error;
  // A law that is off is not checked.
  c = ContactModel{};
  c.rolling_stiffness = -5.0;
  EXPECT_TRUE(c.is_valid(&error));
  c.twisting = TwistingLaw::kSds;
  c.twisting_stiffness = 1.0;
  EXPECT_TRUE(c.needs_rotation());
}

TEST(ContactModel, LammpsCoefficientsAndDescription) {
  // Numbers in their shortest round-trip form (std::to_chars), which LAMMPS reads back exactly.
  Material m = material(2.0);
  ContactModel c = full_model();
  c.tangential_stiffness_ratio = 0.25;  // k_t = 25000 exactly
  c.tangential_damping_ratio = 0.5;
  c.twisting_stiffness = 0.001;
  EXPECT_EQ(lammps_pair_coeff(m, c),
            "hooke 1e+05 2 damping velocity tangential linear_history 25000 0.5 0.5 rolling sds "
            "20000 0.3 0.1 twisting sds 0.001 1e-06 1e-04");
  m.clip_attraction = true;
  EXPECT_EQ(lammps_pair_coeff(m, ContactModel{}),
            "hooke 1e+05 2 damping velocity tangential linear_nohistory 0 0 limit_damping");
  ContactModel h;
  h.normal = NormalLaw::kHertz;
  h.hertz_modulus = 4e9;
  EXPECT_EQ(lammps_pair_coeff(material(), h),
            "hertz 4e+09 1 damping velocity tangential linear_nohistory 0 0");
  EXPECT_EQ(describe(c),
            "normal=linear tangential=linear_history(k_t/k=0.25,gamma_t/gamma=0.5,mu=0.5) "
            "rolling=sds(k_r=20000,gamma_r=0.3,mu_r=0.1) "
            "twisting=sds(k_tw=0.001,gamma_tw=1e-06,mu_tw=1e-04)");
  // (4/3) E / (2 (1 - nu^2)) for one material.
  EXPECT_NEAR(hertz_modulus(7e10, 0.25), 4.0 / 3.0 * 7e10 / (2.0 * (1.0 - 0.0625)), 1e-4);
}

// ---- Normal laws.

TEST(ContactLaws, LinearNormalIsTheSpringDashpotAndHertzTheFormula) {
  Material m = material(3.0);
  const LinearNormal lin(m);
  EXPECT_EQ(lin.force(2e-6, -0.01, 5e-4), 1e5 * 2e-6 + 3.0 * -0.01);
  EXPECT_LT(lin.force(1e-7, -0.01, 5e-4), 0.0);  // the dashpot pulls
  m.clip_attraction = true;
  EXPECT_EQ(LinearNormal(m).force(1e-7, -0.01, 5e-4), 0.0);

  ContactModel c;
  c.normal = NormalLaw::kHertz;
  c.hertz_modulus = 9e8;
  const HertzNormal hertz(material(3.0), c);
  const double a = 0.7e-3 * 1.3e-3 / 2e-3;  // a_ij of radii 0.7 mm and 1.3 mm
  for (double delta : {1e-8, 3e-6, 2e-5}) {
    const double expect = 9e8 * std::sqrt(a) * std::pow(delta, 1.5) + 3.0 * 0.02;
    EXPECT_NEAR(hertz.force(delta, 0.02, a) / expect, 1.0, 1e-14);
    // energy' = elastic force
    const double h = 1e-4 * delta;
    const double de = (hertz.energy(delta + h, a) - hertz.energy(delta - h, a)) / (2 * h);
    EXPECT_NEAR(de / hertz.elastic(delta, a), 1.0, 1e-7);
  }
  // Through the full evaluator: a head-on approach along n.
  using Hertz = FrictionalContactLaw<HertzNormal, NoLaw, NoLaw, NoLaw>;
  static_assert(Hertz::kHistory == 0 && !Hertz::kTorques);
  const Hertz law{hertz, {}, {}, {}};
  ContactGeometry g = along_x(0.7e-3, 1.3e-3, 3e-6);
  g.v_rel = Vec3(-0.02, 0.0, 0.0);  // approaching: d(delta)/dt = +0.02
  const ContactOutput out = law(g, nullptr, 1e-6);
  EXPECT_NEAR(out.force.x() / (9e8 * std::sqrt(a) * std::pow(3e-6, 1.5) + 3.0 * 0.02), 1.0, 1e-14);
  EXPECT_EQ(out.force.y(), 0.0);
  EXPECT_EQ(out.torque_i, Vec3::Zero());
  EXPECT_NEAR(out.dashpot_power, 3.0 * 0.02 * 0.02, 1e-15);
}

// ---- Tangential law.

TEST(ContactLaws, CoulombTruncationKeepsTheDirectionAndResetsTheSpring) {
  const Material m = material(2.0);
  ContactModel c = full_model();
  c.friction = 0.3;
  c.tangential_damping_ratio = 0.7;
  const TangentialOnly law{LinearNormal(m), LinearHistoryTangential(m, c), {}, {}};
  const double kt = 2.0 / 7.0 * 1e5, gt = 0.7 * 2.0, dt = 1e-6;
  ContactGeometry g = along_x(1e-3, 1e-3, 1e-5);
  g.v_rel = Vec3(0.0, 0.3, 0.1);
  const Vec3 xi0(0.0, 1e-5, -2e-6);
  double h[3] = {xi0.x(), xi0.y(), xi0.z()};
  const ContactOutput out = law(g, h, dt);
  const double fn = 1e5 * 1e-5;
  EXPECT_EQ(out.normal_force, fn);
  ASSERT_TRUE(out.sliding);
  const Vec3 ft = out.force - fn * g.n;
  EXPECT_NEAR(ft.norm(), 0.3 * fn, 1e-15);
  // Along the trial force -k_t (xi0 + v_t dt) - gamma_t v_t.
  const Vec3 vt = g.v_rel;  // tangent already, no spin
  const Vec3 trial = -kt * (xi0 + vt * dt) - gt * vt;
  EXPECT_NEAR(ft.normalized().dot(trial.normalized()), 1.0, 1e-15);
  // The spring reset: -k_t xi - gamma_t v_t is the truncated force.
  const Vec3 xi(h[0], h[1], h[2]);
  EXPECT_NEAR((-kt * xi - gt * vt - ft).norm(), 0.0, 1e-15 * fn);
  EXPECT_NEAR(xi.x(), 0.0, 1e-20);
  EXPECT_NEAR(out.slip_energy, 0.5 * kt * ((xi0 + vt * dt).squaredNorm() - xi.squaredNorm()),
              1e-18);

  // Below the limit the force is the trial force and nothing slides.
  double small[3] = {0.0, 1e-9, 0.0};
  ContactGeometry still = along_x(1e-3, 1e-3, 1e-5);
  const ContactOutput stick = law(still, small, dt);
  EXPECT_FALSE(stick.sliding);
  EXPECT_DOUBLE_EQ(stick.force.y(), -kt * 1e-9);
  EXPECT_EQ(stick.slip_energy, 0.0);
}

TEST(ContactLaws, ProjectionMakesTheSpringTangentAndKeepsItsLength) {
  const Material m = material(0.0);
  const TangentialOnly law{LinearNormal(m), LinearHistoryTangential(m, full_model()), {}, {}};
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 100; ++trial) {
    ContactGeometry g = along_x(1e-3, 1e-3, 1e-5);
    g.n = random_unit(rng);
    const Vec3 xi0 = 1e-8 * random_unit(rng);  // well below the Coulomb limit
    double h[3] = {xi0.x(), xi0.y(), xi0.z()};
    const ContactOutput out = law(g, h, 1e-6);  // no relative motion: only the projection
    const Vec3 xi(h[0], h[1], h[2]);
    EXPECT_FALSE(out.sliding);
    EXPECT_NEAR(xi.dot(g.n), 0.0, 1e-14 * xi0.norm());
    EXPECT_NEAR(xi.norm() / xi0.norm(), 1.0, 1e-14);
    // ... in the plane of n and xi0, on xi0's side.
    EXPECT_NEAR(xi.cross(g.n).dot(xi0), 0.0, 1e-15 * xi0.squaredNorm());
    EXPECT_GT(xi.dot(xi0), 0.0);
  }
}

TEST(ContactLaws, TorqueSignsOfAHandComputedCase) {
  // i at +x of j, a tangential spring of i relative to j along +y: f_t = -k_t xi along -y, at
  // i's contact point r_i - a_i' n. tau_i = (-a_i' e_x) x (-c e_y) = a_i' c e_z, and j's force
  // +c e_y at r_j + a_j' e_x gives tau_j = a_j' c e_z; a' = a - delta/2.
  const Material m = material(0.0);
  const TangentialOnly law{LinearNormal(m), LinearHistoryTangential(m, full_model()), {}, {}};
  const double ai = 1e-3, aj = 2e-3, delta = 1e-5, kt = 2.0 / 7.0 * 1e5;
  double h[3] = {0.0, 1e-9, 0.0};
  const ContactOutput out = law(along_x(ai, aj, delta), h, 1e-6);
  const double c = kt * 1e-9;
  EXPECT_DOUBLE_EQ(out.force.x(), 1e5 * delta);
  EXPECT_DOUBLE_EQ(out.force.y(), -c);
  EXPECT_EQ(out.force.z(), 0.0);
  EXPECT_EQ(out.torque_i.x(), 0.0);
  EXPECT_EQ(out.torque_i.y(), 0.0);
  EXPECT_DOUBLE_EQ(out.torque_i.z(), (ai - delta / 2) * c);
  EXPECT_DOUBLE_EQ(out.torque_j.z(), (aj - delta / 2) * c);
  EXPECT_NEAR(out.spring_energy, 0.5 * 1e5 * delta * delta + 0.5 * kt * 1e-18, 1e-24);

  // Spin of i about +z slides its contact point (at -a_i e_x) along -y: v_c = -a_i w e_y, so
  // the spring grows along -y and pushes i along +y.
  ContactGeometry g = along_x(ai, aj, delta);
  g.omega_i = Vec3(0.0, 0.0, 2.0);
  double fresh[3] = {0.0, 0.0, 0.0};
  const ContactOutput spun = law(g, fresh, 1e-6);
  EXPECT_DOUBLE_EQ(fresh[1], -ai * 2.0 * 1e-6);
  EXPECT_GT(spun.force.y(), 0.0);
  EXPECT_LT(spun.torque_i.z(), 0.0);  // the friction brakes the spin
}

// ---- Symmetries and conservation.

TEST(ContactLaws, ThePairSeenFromJGivesOppositeForcesAndTheSameTorques) {
  const Material m = material(1.5);
  const FullLaw law = full_law(m, full_model());
  std::mt19937_64 rng(11);
  int slid = 0, rolled = 0, twisted = 0;
  for (int trial = 0; trial < 500; ++trial) {
    const ContactGeometry g = random_geometry(rng);
    std::vector<double> h = random_history(rng, trial % 2 ? 1.0 : 20.0);
    std::vector<double> hs(h.size());
    for (std::size_t s = 0; s < h.size(); ++s) hs[s] = FullLaw::kSwapSigns[s] * h[s];
    const ContactOutput a = law(g, h.data(), 1e-6);
    const ContactOutput b = law(swapped(g), hs.data(), 1e-6);
    const double fs = scale_of(a.force, b.force), ts = scale_of(a.torque_i, a.torque_j);
    EXPECT_LE((a.force + b.force).norm(), 1e-13 * fs);
    EXPECT_LE((a.torque_i - b.torque_j).norm(), 1e-13 * ts);
    EXPECT_LE((a.torque_j - b.torque_i).norm(), 1e-13 * ts);
    for (std::size_t s = 0; s < h.size(); ++s)
      EXPECT_NEAR(hs[s], FullLaw::kSwapSigns[s] * h[s], 1e-12 * std::abs(h[s]) + 1e-300);
    EXPECT_EQ(a.sliding, b.sliding);
    EXPECT_NEAR(a.spring_energy, b.spring_energy, 1e-12 * a.spring_energy);
    slid += a.sliding;
    rolled += a.rolling_slips;
    twisted += a.twisting_slips;
  }
  // Both branches of each slider were visited.
  EXPECT_GT(slid, 50);
  EXPECT_LT(slid, 450);
  EXPECT_GT(rolled, 25);
  EXPECT_LT(rolled, 450);
  EXPECT_GT(twisted, 50);
  EXPECT_LT(twisted, 450);
}

TEST(ContactLaws, AngularMomentumIsConservedAboutTheContact) {
  // tau_i + tau_j + (r_i - r_j) x f_i = 0 with r_i - r_j = (a_i + a_j - delta) n: the tangential
  // lever arms a - delta/2 meet at the contact point, rolling and twisting torques are couples.
  const FullLaw law = full_law(material(1.5), full_model());
  std::mt19937_64 rng(13);
  for (int trial = 0; trial < 500; ++trial) {
    const ContactGeometry g = random_geometry(rng);
    std::vector<double> h = random_history(rng, trial % 2 ? 1.0 : 20.0);
    const ContactOutput out = law(g, h.data(), 1e-6);
    const Vec3 d = (g.radius_i + g.radius_j - g.overlap) * g.n;
    const Vec3 total = out.torque_i + out.torque_j + d.cross(out.force);
    EXPECT_LE(total.norm(),
              1e-14 * (out.torque_i.norm() + out.torque_j.norm() + d.norm() * out.force.norm()));
  }
}

TEST(ContactLaws, StaticSpringsHoldHalfKXiSquared) {
  const Material m = material(0.0);
  const ContactModel c = full_model();
  const FullLaw law = full_law(m, c);
  const double delta = 1e-5, kt = 2.0 / 7.0 * 1e5;
  double h[7] = {0.0, 3e-7, -4e-7, 0.0, 2e-8, 0.0, 0.05};  // all tangent, below the limits
  const ContactOutput out = law(along_x(1e-3, 1e-3, delta), h, 1e-6);
  EXPECT_FALSE(out.sliding || out.rolling_slips || out.twisting_slips);
  EXPECT_NEAR(
      out.spring_energy,
      0.5 * 1e5 * delta * delta + 0.5 * kt * 25e-14 + 0.5 * 2e4 * 4e-16 + 0.5 * 1e-3 * 0.0025,
      1e-15 * out.spring_energy);
  EXPECT_EQ(out.dashpot_power, 0.0);
}

TEST(ContactLaws, RollingAndTwistingStopAtTheirLimits) {
  const Material m = material(0.0);
  const ContactModel c = full_model();
  using RollTwist = FrictionalContactLaw<LinearNormal, NoLaw, SdsRolling, SdsTwisting>;
  const RollTwist law{LinearNormal(m), {}, SdsRolling(c), SdsTwisting(c)};
  const double ai = 1e-3, aj = 3e-3, delta = 1e-5, fn = 1e5 * delta;
  const double a = ai * aj / (ai + aj);
  ContactGeometry g = along_x(ai, aj, delta);
  g.omega_i = Vec3(-30.0, 0.0, 0.0);    // twisting about n, negative rate
  double h[4] = {0.0, 1e-4, 0.0, 1.0};  // rolling spring far beyond mu_r f_n / k_r, twist too
  const ContactOutput out = law(g, h, 1e-6);
  ASSERT_TRUE(out.rolling_slips);
  ASSERT_TRUE(out.twisting_slips);
  // Rolling: torque a_ij n x f_r with |f_r| = mu_r f_n, f_r along -y (against the spring), so
  // tau_i = a_ij e_x x (-mu_r f_n e_y) = -a_ij mu_r f_n e_z; twisting: M n with |M| = mu_tw f_n,
  // against the (negative) twist rate.
  EXPECT_NEAR(out.torque_i.z(), -a * 0.1 * fn, 1e-15 * a * fn);
  EXPECT_NEAR(out.torque_i.x(), 1e-4 * fn, 1e-18 * fn);
  EXPECT_EQ(out.torque_i.y(), 0.0);
  EXPECT_EQ(out.torque_j, -out.torque_i);
  EXPECT_EQ(out.force, Vec3(fn, 0.0, 0.0));
  // The springs are reset to the limits: -k_r xi_r = f_r (no rolling rate), -k_tw psi -
  // gamma_tw psi' = M.
  EXPECT_NEAR(2e4 * h[1], 0.1 * fn, 1e-15 * fn);
  EXPECT_NEAR(-1e-3 * h[3] - 1e-6 * -30.0, 1e-4 * fn, 1e-18 * fn);
}

// ---- Dynamics: two spheres held at a fixed overlap (the small-amplitude limit: n and delta do
// not move, the normal load is balanced by the confinement), integrated by leapfrog with the
// evaluator's spring update as the drift. Each mode oscillates with its analytic period.

struct Sphere {
  double a, m, inertia;
  Vec3 v = Vec3::Zero(), w = Vec3::Zero();
};

Sphere sphere(double a, double density) {
  Sphere s;
  s.a = a;
  s.m = density * sphere_volume(a);
  s.inertia = 0.4 * s.m * a * a;
  return s;
}

// A normal off every axis, so that each component of the evaluators' vector arithmetic matters,
// and two tangents: t2 = n x t1.
const Vec3 kTiltedNormal = Vec3(1.0, 2.0, -0.5).normalized();
const Vec3 kTangent1 = kTiltedNormal.cross(Vec3::UnitZ()).normalized();
const Vec3 kTangent2 = kTiltedNormal.cross(kTangent1);

// The period of a spring from the sign changes over `periods` expected periods of its component
// along dir (slots slot .. slot + 2), or of slot itself for a zero dir.
template <class Law>
double measured_period(const Law& law, Sphere i, Sphere j, double delta, int slot, const Vec3& dir,
                       double expected_period, int periods) {
  const double dt = expected_period / 1000.0;
  ContactGeometry g = along_x(i.a, j.a, delta);
  g.n = kTiltedNormal;
  double h[7] = {};
  std::vector<double> crossings;
  double prev = 0.0;
  const int steps = periods * 1000 + 10;
  for (int s = 1; s <= steps; ++s) {
    g.v_rel = i.v - j.v;
    g.omega_i = i.w;
    g.omega_j = j.w;
    const ContactOutput out = law(g, h, dt);
    const Vec3 f = out.force - out.normal_force * g.n;  // the confinement holds the normal load
    i.v += f * (dt / i.m);
    j.v -= f * (dt / j.m);
    i.w += out.torque_i * (dt / i.inertia);
    j.w += out.torque_j * (dt / j.inertia);
    const double now =
        dir.isZero() ? h[slot] : h[slot] * dir.x() + h[slot + 1] * dir.y() + h[slot + 2] * dir.z();
    if (s > 1 && (prev < 0.0) != (now < 0.0))
      crossings.push_back((s - 1 + prev / (prev - now)) * dt);
    prev = now;
  }
  EXPECT_GE(crossings.size(), 2u * periods - 1);
  if (crossings.size() < 2) return std::nan("");  // no oscillation (an unstable mode)
  return 2.0 * (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
}

TEST(ContactLaws, TwoSpheresOscillateWithTheAnalyticPeriods) {
  Material m = material(0.0);
  ContactModel c = full_model();
  c.friction = c.rolling_friction = 0.5;
  c.twisting_friction = 1e-3;
  c.rolling_damping = c.twisting_damping = 0.0;
  const FullLaw law = full_law(m, c);
  const TangentialOnly sliding_only{LinearNormal(m), LinearHistoryTangential(m, c), {}, {}};
  const double kt = 2.0 / 7.0 * 1e5;
  for (double ratio : {1.0, 2.0}) {
    const Sphere i = sphere(1e-3, m.density), j = sphere(ratio * 1e-3, m.density);
    const double delta = 1e-7;  // delta / a = 1e-4
    const double mij = i.m * j.m / (i.m + j.m);
    const double di = i.a - delta / 2, dj = j.a - delta / 2;

    // Tangential: 1/m_t = 1/m_i + 1/m_j + a_i a_i'/I_i + a_j a_j'/I_j (the velocity of the
    // contact point uses the radii, the torques the lever arms a'); for equal solid spheres and
    // k_t = 2/7 k the period is the normal one, 2 pi sqrt(m_ij / k).
    Sphere ti = i, tj = j;
    ti.v = 1e-6 * j.m / (i.m + j.m) * kTangent1;
    tj.v = -1e-6 * i.m / (i.m + j.m) * kTangent1;
    const double inv_mt = 1 / i.m + 1 / j.m + i.a * di / i.inertia + j.a * dj / j.inertia;
    const double t_tangential = 2 * std::numbers::pi / std::sqrt(kt * inv_mt);
    EXPECT_NEAR(
        measured_period(sliding_only, ti, tj, delta, 0, kTangent1, t_tangential, 20) / t_tangential,
        1.0, 1e-5)
        << ratio;
    if (ratio == 1.0) {
      EXPECT_NEAR(t_tangential / (2 * std::numbers::pi * std::sqrt(mij / 1e5)), 1.0, 1e-4);
    }

    if (ratio != 1.0) continue;  // rolling couples to sliding for unequal spheres
    // Rolling: opposite spins about t2, v_r = a_ij (w_i - w_j) x n along t1; the period
    // 2 pi / sqrt(k_r a_ij^2 (1/I_i + 1/I_j)).
    const double a = i.a * j.a / (i.a + j.a);
    Sphere ri = i, rj = j;
    ri.w = 1e-3 * kTangent2;
    rj.w = -1e-3 * kTangent2;
    const double t_rolling =
        2 * std::numbers::pi / std::sqrt(2e4 * a * a * (1 / i.inertia + 1 / j.inertia));
    EXPECT_NEAR(measured_period(law, ri, rj, delta, 3, kTangent1, t_rolling, 20) / t_rolling, 1.0,
                1e-5);
    // Twisting: opposite spins about n; the period 2 pi / sqrt(k_tw (1/I_i + 1/I_j)).
    Sphere wi = i, wj = j;
    wi.w = 1e-3 * kTiltedNormal;
    wj.w = -1e-3 * kTiltedNormal;
    const double t_twisting =
        2 * std::numbers::pi / std::sqrt(1e-3 * (1 / i.inertia + 1 / j.inertia));
    EXPECT_NEAR(measured_period(law, wi, wj, delta, 6, Vec3::Zero(), t_twisting, 20) / t_twisting,
                1.0, 1e-5);
  }
}

// ---- The instantiations a model names.

TEST(ContactLaws, WithContactLawPicksTheNamedLaws) {
  const Material m = material();
  int history = -1;
  bool torques = true;
  auto probe = [&](const auto& law) {
    history = std::decay_t<decltype(law)>::kHistory;
    torques = std::decay_t<decltype(law)>::kTorques;
  };
  with_contact_law(m, ContactModel{}, probe);
  EXPECT_EQ(history, 0);
  EXPECT_FALSE(torques);
  with_contact_law(m, full_model(), probe);
  EXPECT_EQ(history, 7);
  EXPECT_TRUE(torques);
  ContactModel c = full_model();
  c.tangential = TangentialLaw::kNone;
  c.twisting = TwistingLaw::kNone;
  with_contact_law(m, c, probe);
  EXPECT_EQ(history, 3);
  static_assert(FullLaw::kSwapSigns == std::array<double, 7>{-1, -1, -1, 1, 1, 1, 1});
}

// ---- Time-step limit.

TEST(ContactTimeStep, FrictionlessLinearIsThePairOscillatorOfTheSmallestPair) {
  Material m = material(0.5);
  const TimeStepLimits ref = time_step_limits(m, 0.4e-3);
  const ContactTimeStep t = contact_time_step(m, ContactModel{}, 0.4e-3, 1.2e-3);
  EXPECT_NEAR(t.contact_time / ref.contact_time_smallest, 1.0, 1e-14);
  EXPECT_NEAR(t.default_dt / ref.default_dt, 1.0, 1e-14);
  EXPECT_NEAR(t.stability_limit / ref.stability_limit, 1.0, 1e-14);
  EXPECT_NEAR(t.damping_limit / ref.damping_limit, 1.0, 1e-14);
  EXPECT_EQ(t.fastest_mode, "normal");
  std::string error;
  EXPECT_TRUE(check_contact_time_step(m, ContactModel{}, 0.4e-3, 1.2e-3, t.default_dt, &error));
  EXPECT_FALSE(
      check_contact_time_step(m, ContactModel{}, 0.4e-3, 1.2e-3, 1.01 * t.damping_limit, &error));
  EXPECT_NE(error.find("explicit-damping limit"), std::string::npos) << error;
  m.damping = 0.0;
  EXPECT_FALSE(
      check_contact_time_step(m, ContactModel{}, 0.4e-3, 1.2e-3, 1.01 * t.stability_limit, &error));
  EXPECT_NE(error.find("Verlet stability limit"), std::string::npos) << error;
  EXPECT_FALSE(check_contact_time_step(m, ContactModel{}, 0.4e-3, 1.2e-3, -1.0, &error));
}

TEST(ContactTimeStep, HandComputedModes) {
  const double r = 1e-3;
  const Material m = material(1.0);
  const double mass = m.density * 4.0 / 3.0 * std::numbers::pi * r * r * r;
  const double inertia = 0.4 * mass * r * r;
  // Equal spheres, k_t = 2/7 k: the tangential mode has the normal frequency, sqrt(2 k / m).
  ContactModel c;
  c.tangential = TangentialLaw::kLinearHistory;
  c.tangential_damping_ratio = 1.0;
  ContactTimeStep t = contact_time_step(m, c, r, r);
  EXPECT_NEAR(t.omega_max / std::sqrt(2 * 1e5 / mass), 1.0, 1e-14);
  // Its dashpot rate gamma_t (1/m_t) = gamma 7/m beats the normal one, gamma 2/m.
  EXPECT_NEAR(t.damping_limit / (2 * mass / (7 * 1.0)), 1.0, 1e-14);
  // A stiff twisting spring: sqrt(k_tw 2 / I).
  c.twisting = TwistingLaw::kSds;
  c.twisting_stiffness = 1.0;
  t = contact_time_step(m, c, r, r);
  EXPECT_EQ(t.fastest_mode, "twisting");
  EXPECT_NEAR(t.omega_max / std::sqrt(1.0 * 2 / inertia), 1.0, 1e-14);
  // Rolling of equal spheres: k_r a_ij^2 2 / I = k_r 5 / (4 m); with a partner of 100 r the
  // pair (r, 100 r) is faster: a_ij = 100 r / 101, 1/I_i + 1/I_j = (1 + 1e-10) / I.
  ContactModel roll;
  roll.rolling = RollingLaw::kSds;
  roll.rolling_stiffness = 1e6;
  t = contact_time_step(m, roll, r, r);
  EXPECT_EQ(t.fastest_mode, "rolling");
  EXPECT_NEAR(t.omega_max / std::sqrt(1e6 * 5 / (4 * mass)), 1.0, 1e-14);
  t = contact_time_step(m, roll, r, 100 * r);
  const double a = 100 * r / 101;
  EXPECT_NEAR(t.omega_max / std::sqrt(1e6 * a * a * (1 + 1e-10) / inertia), 1.0, 1e-13);
  // Hertz: dF/d(delta) = (3/2) k_h a_ij sqrt(fraction), with m_ij = m / 2.
  ContactModel h;
  h.normal = NormalLaw::kHertz;
  h.hertz_modulus = 1e9;
  h.hertz_overlap_limit = 0.04;
  t = contact_time_step(m, h, r, r);
  EXPECT_NEAR(t.omega_max / std::sqrt(1.5 * 1e9 * (r / 2) * 0.2 * 2 / mass), 1.0, 1e-14);
}

// ---- History store.

using Pair = std::pair<std::uint32_t, std::uint32_t>;

struct List {
  std::vector<std::uint32_t> offsets, neighbors;
};

List make_list(std::size_t n, const std::vector<Pair>& pairs) {
  std::vector<Pair> p = pairs;
  std::sort(p.begin(), p.end());
  p.erase(std::unique(p.begin(), p.end()), p.end());
  List l;
  l.offsets.assign(n + 1, 0);
  for (const Pair& q : p) {
    ++l.offsets[q.first + 1];
    l.neighbors.push_back(q.second);
  }
  for (std::size_t i = 0; i < n; ++i) l.offsets[i + 1] += l.offsets[i];
  return l;
}

std::vector<Pair> random_pairs(std::size_t n, std::size_t count, std::mt19937_64& rng) {
  std::uniform_int_distribution<std::uint32_t> pick(0, static_cast<std::uint32_t>(n - 1));
  std::vector<Pair> p;
  while (p.size() < count) {
    const std::uint32_t a = pick(rng), b = pick(rng);
    if (a != b) p.emplace_back(std::min(a, b), std::max(a, b));
  }
  return p;
}

// The history of every pair of the store's list, by pair.
std::map<Pair, std::vector<double>> by_pair(const ContactHistory& h) {
  std::map<Pair, std::vector<double>> out;
  for (std::uint32_t i = 0; i + 1 < h.offsets().size(); ++i)
    for (std::uint32_t k = h.offsets()[i]; k < h.offsets()[i + 1]; ++k)
      out[{i, h.neighbors()[k]}] = std::vector<double>(h.pair(k), h.pair(k) + h.width());
  return out;
}

TEST(ContactHistory, FollowsItsPairAcrossRebuildsAndPermutations) {
  const std::vector<double> signs(FullLaw::kSwapSigns.begin(), FullLaw::kSwapSigns.end());
  std::mt19937_64 rng(17);
  std::normal_distribution<double> z;
  const std::size_t n = 300, width = signs.size();
  for (int round = 0; round < 5; ++round) {
    ContactHistory store(width, signs);
    EXPECT_EQ(store.bytes_per_pair(), 8 * width + 4);
    std::vector<Pair> pairs = random_pairs(n, 1500, rng);
    List a = make_list(n, pairs);
    store.reset(a.offsets, a.neighbors);
    for (double v : store.values()) ASSERT_EQ(v, 0.0);
    // Two thirds of the pairs in contact, with a history.
    std::map<Pair, std::vector<double>> ref;
    for (const auto& [pair, values] : by_pair(store)) {
      if (rng() % 3 == 0) {
        ref[pair] = values;  // zeros
        continue;
      }
      std::vector<double> h(width);
      for (double& v : h) v = z(rng);
      ref[pair] = h;
    }
    for (std::uint32_t i = 0; i < n; ++i)
      for (std::uint32_t k = a.offsets[i]; k < a.offsets[i + 1]; ++k)
        std::copy(ref[{i, a.neighbors[k]}].begin(), ref[{i, a.neighbors[k]}].end(), store.pair(k));

    // (a) Rebuild: half the old pairs stay, new ones join.
    std::vector<Pair> kept;
    for (const Pair& p : pairs)
      if (rng() % 2) kept.push_back(p);
    for (const Pair& p : random_pairs(n, 700, rng)) kept.push_back(p);
    const List b = make_list(n, kept);
    store.rebuild(b.offsets, b.neighbors);
    std::map<Pair, std::vector<double>> after = by_pair(store);
    ASSERT_EQ(after.size(), b.neighbors.size());
    for (const auto& [pair, values] : after) {
      const auto it = ref.find(pair);
      EXPECT_EQ(values, it == ref.end() ? std::vector<double>(width, 0.0) : it->second);
    }

    // (b) Permute (new index k holds old order[k]) and rebuild: the old pairs in new indices,
    // some dropped, some added.
    std::vector<std::size_t> order(n);
    for (std::size_t k = 0; k < n; ++k) order[k] = k;
    std::shuffle(order.begin(), order.end(), rng);
    std::vector<std::uint32_t> inverse(n);
    for (std::size_t k = 0; k < n; ++k) inverse[order[k]] = static_cast<std::uint32_t>(k);
    std::vector<Pair> moved;
    for (const auto& [pair, values] : after)
      if (rng() % 4) {
        const std::uint32_t p = inverse[pair.first], q = inverse[pair.second];
        moved.emplace_back(std::min(p, q), std::max(p, q));
      }
    for (const Pair& p : random_pairs(n, 300, rng)) moved.push_back(p);
    const List c = make_list(n, moved);
    store.permute_rebuild(order, c.offsets, c.neighbors);
    int swaps = 0;
    for (const auto& [pair, values] : by_pair(store)) {
      const std::size_t p = order[pair.first], q = order[pair.second];
      const auto it = after.find(
          {static_cast<std::uint32_t>(std::min(p, q)), static_cast<std::uint32_t>(std::max(p, q))});
      std::vector<double> expect(width, 0.0);
      if (it != after.end()) {
        expect = it->second;
        if (p > q) {
          for (std::size_t s = 0; s < width; ++s) expect[s] *= signs[s];
          ++swaps;
        }
      }
      EXPECT_EQ(values, expect) << pair.first << " " << pair.second;
    }
    EXPECT_GT(swaps, 100);
    EXPECT_GE(store.bytes(), store.pair_count() * store.bytes_per_pair());
  }
}

TEST(ContactHistory, RefusesMismatchedParticles) {
  ContactHistory store(3, {-1.0, -1.0, -1.0});
  const List a = make_list(4, {{0, 1}, {2, 3}});
  store.reset(a.offsets, a.neighbors);
  const List b = make_list(5, {{0, 1}});
  EXPECT_THROW(store.rebuild(b.offsets, b.neighbors), std::invalid_argument);
  const std::vector<std::size_t> not_a_permutation{0, 0, 1, 2};
  EXPECT_THROW(store.permute_rebuild(not_a_permutation, a.offsets, a.neighbors),
               std::invalid_argument);
  EXPECT_THROW(ContactHistory(2, {1.0}), std::invalid_argument);
  // A store without history slots follows the list all the same.
  ContactHistory none;
  none.reset(a.offsets, a.neighbors);
  none.rebuild(a.offsets, a.neighbors);
  EXPECT_EQ(none.pair_count(), 2u);
}

// End to end with the engine's list: histories keyed by the particles' identities (odd and even
// functions of the pair) survive a displacement, a spatial sort (Particles::permute into
// NeighborList::spatial_order) and the rebuild after it.
TEST(ContactHistory, FollowsTheNeighbourListAcrossASpatialSort) {
  const std::vector<double> signs(FullLaw::kSwapSigns.begin(), FullLaw::kSwapSigns.end());
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double L = 12.0;
  Particles p;
  for (int k = 0; k < 400; ++k) p.add(L * u(rng), L * u(rng), L * u(rng), 0.4 + 0.2 * u(rng), 1.0);
  const PeriodicCell cell(Vec3::Constant(L));
  NeighborList nl(0.3);
  nl.build(p, cell);
  std::vector<double> id(p.size());
  for (std::size_t k = 0; k < id.size(); ++k) id[k] = static_cast<double>(k);
  ContactHistory store(signs.size(), signs);
  store.reset(nl);
  std::set<Pair> held;  // old index pairs with a history
  for (std::uint32_t i = 0; i < p.size(); ++i)
    for (std::uint32_t k = nl.offsets()[i]; k < nl.offsets()[i + 1]; ++k) {
      if (k % 5 == 0) continue;  // not touching
      const std::uint32_t j = nl.neighbors()[k];
      double* h = store.pair(k);
      for (int s = 0; s < 3; ++s) h[s] = id[i] - id[j];  // odd, as the tangential spring
      for (int s = 3; s < 7; ++s) h[s] = id[i] + id[j];  // even, as rolling and twisting
      held.emplace(i, j);
    }
  for (auto* x : {&p.x, &p.y, &p.z})
    for (double& v : *x) v = std::fmod(v + 0.2 * (u(rng) - 0.5) + L, L);
  const std::vector<std::size_t> order = nl.spatial_order(p, cell);
  p.permute(order);
  std::vector<double> moved(id.size());
  for (std::size_t k = 0; k < id.size(); ++k) moved[k] = id[order[k]];
  nl.build(p, cell);
  store.permute_rebuild(order, nl);
  int carried = 0, swapped_pairs = 0;
  for (std::uint32_t i = 0; i < p.size(); ++i)
    for (std::uint32_t k = nl.offsets()[i]; k < nl.offsets()[i + 1]; ++k) {
      const std::uint32_t j = nl.neighbors()[k];
      const auto a = static_cast<std::uint32_t>(moved[i]), b = static_cast<std::uint32_t>(moved[j]);
      const bool had = held.count({std::min(a, b), std::max(a, b)}) > 0;
      const double* h = store.pair(k);
      for (int s = 0; s < 7; ++s)
        EXPECT_EQ(h[s], !had ? 0.0 : s < 3 ? moved[i] - moved[j] : moved[i] + moved[j]);
      carried += had;
      swapped_pairs += had && a > b;
    }
  EXPECT_GT(carried, 200);
  EXPECT_GT(swapped_pairs, 50);
}

// ---- LAMMPS `pair_style granular` on the same contact.

bool have_lmp() {
  return std::system("command -v lmp > /dev/null 2>&1") == 0;
}

struct DumpAtom {
  double x[3], v[3], w[3], f[3], t[3];
};

// Two spheres (radii 1 mm and 1.5 mm, spun, overlapping by 5 um) moved by `fix move linear` so
// that the normal turns, the overlap shrinks until the contact opens and every slider slips, run
// for 300 steps by LAMMPS with the model's `pair_coeff`; returns the states and forces dumped at
// each step and the LAMMPS version line.
std::vector<std::array<DumpAtom, 2>> lammps_contact_run(const Material& m, const ContactModel& c,
                                                        const std::string& tag,
                                                        std::string* version) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() /
      ("demcal_contact_laws_" + tag + "_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream in(dir / "in.laws");
  in << "units si\natom_style sphere\nboundary f f f\natom_modify map array\ncomm_modify vel yes\n"
        "region box block -0.02 0.02 -0.02 0.02 -0.02 0.02\ncreate_box 1 box\n"
        "variable d equal 1e-3+1.5e-3-5e-6\nvariable nx equal 1.0/sqrt(1+4+0.25)\n"
        "create_atoms 1 single 0 0 0\n"
        "create_atoms 1 single $(v_d*v_nx:%.17g) $(2*v_d*v_nx:%.17g) $(-0.5*v_d*v_nx:%.17g)\n"
        "set atom 1 diameter 2e-3 density 2000\nset atom 2 diameter 3e-3 density 2000\n"
        "set atom 1 omega 12.0 -30.0 7.5\nset atom 2 omega -5.0 20.0 40.0\n"
        "group a1 id 1\ngroup a2 id 2\nneighbor 1e-3 bin\npair_style granular\n"
     << "pair_coeff * * " << lammps_pair_coeff(m, c) << "\n"
     << "fix m1 a1 move linear 0.01 -0.02 0.005\nfix m2 a2 move linear -0.04 0.03 0.02\n"
        "timestep 1e-6\n"
        "dump 1 all custom 1 dump.txt id x y z vx vy vz omegax omegay omegaz fx fy fz tqx tqy tqz\n"
        "dump_modify 1 format float %.17g sort id\nrun 300\n";
  in.close();
  const std::string cmd =
      "cd '" + dir.string() + "' && lmp -in in.laws -log log.lammps -screen none > /dev/null 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream log(dir / "log.lammps");
  std::getline(log, *version);
  std::vector<std::array<DumpAtom, 2>> steps;
  std::ifstream dump(dir / "dump.txt");
  std::string line;
  while (std::getline(dump, line)) {
    if (line.rfind("ITEM: ATOMS", 0) != 0) continue;
    std::array<DumpAtom, 2> atoms{};
    for (int k = 0; k < 2; ++k) {
      std::getline(dump, line);
      std::istringstream is(line);
      int id = 0;
      is >> id;
      DumpAtom& a = atoms.at(static_cast<std::size_t>(id - 1));
      for (double* p : {a.x, a.v, a.w, a.f, a.t})
        for (int d = 0; d < 3; ++d) is >> p[d];
    }
    steps.push_back(atoms);
  }
  std::filesystem::remove_all(dir);
  return steps;
}

// demcal's evaluators, stepped along LAMMPS' states (geometry from the dumped positions as
// LAMMPS computes it), give LAMMPS' forces and torques. Bitwise for the release the evaluators
// follow (29 Sep 2021, Debian 12's package), to 1e-12 otherwise. The setup step 0 is skipped:
// LAMMPS does not advance the history there.
TEST(ContactLawsLammps, ForcesAndTorquesOfAContactThatSlidesRollsAndTwists) {
  if (!have_lmp()) GTEST_SKIP() << "`lmp` (LAMMPS) is not on PATH";
  Material m = material(0.5);
  for (int variant = 0; variant < 2; ++variant) {
    ContactModel c = full_model();
    c.friction = 0.3;
    if (variant == 1) {
      c.normal = NormalLaw::kHertz;
      c.hertz_modulus = 1e9;
      m.clip_attraction = true;
    }
    std::string version;
    const auto steps = lammps_contact_run(m, c, std::to_string(variant), &version);
    ASSERT_EQ(steps.size(), 301u) << version;
    const bool bitwise = version.find("29 Sep 2021") != std::string::npos;
    const double tol = bitwise ? 0.0 : 1e-12;
    int touching = 0, slid = 0, rolled = 0, twisted = 0;
    with_contact_law(m, c, [&](const auto& law) {
      std::vector<double> h(7, 0.0);
      for (std::size_t s = 1; s < steps.size(); ++s) {
        const DumpAtom &i = steps[s][0], &j = steps[s][1];
        const double ri = 1e-3, rj = 1.5e-3;
        const double dx = i.x[0] - j.x[0], dy = i.x[1] - j.x[1], dz = i.x[2] - j.x[2];
        const double rsq = dx * dx + dy * dy + dz * dz;
        if (!(rsq < (ri + rj) * (ri + rj))) {  // opened: LAMMPS zeroes the history
          std::fill(h.begin(), h.end(), 0.0);
          for (int d = 0; d < 3; ++d) EXPECT_EQ(i.f[d], 0.0);
          continue;
        }
        const double r = std::sqrt(rsq), rinv = 1.0 / r;
        ContactGeometry g;
        g.n = Vec3(dx * rinv, dy * rinv, dz * rinv);
        g.overlap = (ri + rj) - r;
        g.v_rel = Vec3(i.v[0] - j.v[0], i.v[1] - j.v[1], i.v[2] - j.v[2]);
        g.omega_i = Vec3(i.w[0], i.w[1], i.w[2]);
        g.omega_j = Vec3(j.w[0], j.w[1], j.w[2]);
        g.radius_i = ri;
        g.radius_j = rj;
        const ContactOutput out = law(g, h.data(), 1e-6);
        ++touching;
        slid += out.sliding;
        rolled += out.rolling_slips;
        twisted += out.twisting_slips;
        const Vec3 f(i.f[0], i.f[1], i.f[2]), ti(i.t[0], i.t[1], i.t[2]),
            tj(j.t[0], j.t[1], j.t[2]);
        EXPECT_LE((out.force - f).norm(), tol * f.norm()) << "step " << s << " " << version;
        EXPECT_LE((out.torque_i - ti).norm(), tol * ti.norm()) << "step " << s;
        EXPECT_LE((out.torque_j - tj).norm(), tol * tj.norm()) << "step " << s;
      }
    });
    // The contact lasted, opened, and every slider slipped (and, with the linear law, also stuck).
    EXPECT_GT(touching, 200);
    EXPECT_LT(touching, 300);
    for (int n : {slid, rolled, twisted}) {
      EXPECT_GT(n, 10);
      if (variant == 0) {
        EXPECT_LT(n, touching);
      }
    }
  }
}

}  // namespace
}  // namespace demcal::dem
