// Property tests over random valid parameter sets (fixed seed): no NaN or Inf anywhere in the
// valid domain, below jamming included, for the laws, their Jet derivatives, the forms and the
// driver; and properties that do not hold by the form of one formula: monotonicity in nu, the
// limits at jamming, the exactness of the validity rule for p*, the jamming density inverting
// the laws, Jet derivatives against finite differences, and the driver against the laws and
// the closed form of the saturation law.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "demcal/constitutive/driver.hpp"
#include "demcal/constitutive/forms.hpp"
#include "demcal/constitutive/laws.hpp"
#include "demcal/constitutive/parameters.hpp"

namespace dc = demcal::constitutive;

namespace {

double u(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

// A random form valid on x in [0, x_max] for a rate (strictly positive) or a maximum (>= 0).
void random_form(std::mt19937_64& rng, dc::ModelParameters& mp, dc::AnisotropyQuantity q, bool rate,
                 double x_max) {
  const int kind = std::uniform_int_distribution<int>(0, 2)(rng);
  const double a = rate ? u(rng, 0.5, 50.0) : u(rng, 0.0, 0.5);
  if (kind == 0) {
    mp.set_form(q, dc::FormKind::kConstant, std::vector{a});
  } else if (kind == 1) {
    const double b = u(rng, -a / x_max, 3.0 * a);  // a + b x_max >= 0
    mp.set_form(q, dc::FormKind::kLinear, std::vector{a, b});
  } else {
    const double b = u(rng, -1.0, 1.5);
    const double x0 =
        b < 0.0 ? u(rng, 1e-3, 0.1) : (u(rng, 0.0, 1.0) < 0.5 ? 0.0 : u(rng, 0.0, 0.1));
    mp.set_form(q, dc::FormKind::kPower, std::vector{a, b, x0});
  }
}

dc::ModelParameters random_parameters(std::mt19937_64& rng) {
  dc::ModelParameters mp;
  mp.set_value("C0", u(rng, 4.0, 7.0));
  mp.set_value("C1", u(rng, 0.0, 15.0));
  mp.set_value("alpha", u(rng, 0.2, 1.5));
  const double nu_c = u(rng, 0.55, 0.70);
  mp.set_value("nu_c", nu_c);
  mp.set_value("phi_c", u(rng, 0.0, 0.3));
  mp.set_value("phi_v", u(rng, 0.0, 40.0));
  mp.set_value("p0", u(rng, 0.005, 0.2));
  mp.set_value("gamma_p", u(rng, -0.5, 0.9 / std::log(1.0 / nu_c)));
  const double x_max = 1.0 / nu_c - 1.0;
  random_form(rng, mp, dc::AnisotropyQuantity::kBetaS, true, x_max);
  random_form(rng, mp, dc::AnisotropyQuantity::kSMax, false, x_max);
  random_form(rng, mp, dc::AnisotropyQuantity::kBetaF, true, x_max);
  random_form(rng, mp, dc::AnisotropyQuantity::kFMax, false, x_max);
  return mp;
}

// Volume fractions covering the whole domain, with the neighbourhood of jamming.
std::vector<double> sample_nu(std::mt19937_64& rng, double nu_c) {
  std::vector<double> nu = {1e-3,
                            nu_c,
                            std::nextafter(nu_c, 0.0),
                            std::nextafter(nu_c, 1.0),
                            nu_c * (1 + 1e-14),
                            nu_c * (1 - 1e-14),
                            0.999999};
  for (int i = 0; i < 60; ++i) nu.push_back(u(rng, 0.01, 0.9999));
  return nu;
}

constexpr int kTrials = 200;

}  // namespace

TEST(Properties, RandomParametersAreValid) {
  std::mt19937_64 rng(20240601);
  for (int t = 0; t < kTrials; ++t) {
    const auto mp = random_parameters(rng);
    std::string error;
    EXPECT_TRUE(mp.is_valid(&error)) << "trial " << t << ": " << error;
  }
}

// The laws are finite on the whole domain, below and at jamming included (pow, log and exp of
// extreme coefficients could overflow). The ranges that hold by the form of the laws
// (phi_r = phi_c exp(..) >= 0, C = C* (1 - phi_r) >= 0, C* >= C0 above jamming) are not tested
// here; the tests below check what does not follow from reading a formula.
TEST(Properties, LawsFiniteEverywhere) {
  std::mt19937_64 rng(1);
  for (int t = 0; t < kTrials; ++t) {
    const auto mp = random_parameters(rng);
    const auto m = mp.coefficients();
    const double x_max = 1.0 / m.iso.nu_c - 1.0;
    for (const double nu : sample_nu(rng, m.iso.nu_c)) {
      const auto s = dc::evaluate_isotropic(nu, m.iso);
      ASSERT_TRUE(std::isfinite(s.C_star) && std::isfinite(s.phi_r) && std::isfinite(s.C) &&
                  std::isfinite(s.p_star))
          << "trial " << t << " nu " << nu;
      const double x = dc::reduced_volume_fraction(nu, m.iso.nu_c);
      for (const auto* f : {&m.aniso.beta_s, &m.aniso.s_max, &m.aniso.beta_F, &m.aniso.F_max})
        ASSERT_TRUE(std::isfinite(dc::evaluate_form(*f, std::min(x, x_max))))
            << "trial " << t << " x " << x;
    }
  }
}

// Above jamming, denser is stiffer: C* and C do not fall and phi_r does not rise with nu, and p*
// rises strictly wherever gamma_p (-eps_v) < 1/2 (each factor of eq. 4 rises there: nu, C, and
// e (1 - gamma_p e), whose maximum is at e = 1 / (2 gamma_p)).
TEST(Properties, LawsMonotoneInNuAboveJamming) {
  std::mt19937_64 rng(4);
  for (int t = 0; t < kTrials; ++t) {
    const auto m = random_parameters(rng).coefficients();
    std::vector<double> nu;
    for (int i = 0; i < 40; ++i) nu.push_back(u(rng, m.iso.nu_c * (1 + 1e-9), 0.9999));
    std::sort(nu.begin(), nu.end());
    for (std::size_t i = 1; i < nu.size(); ++i) {
      if (!(nu[i] > nu[i - 1] + 1e-9)) continue;
      const auto a = dc::evaluate_isotropic(nu[i - 1], m.iso);
      const auto b = dc::evaluate_isotropic(nu[i], m.iso);
      EXPECT_GE(b.C_star, a.C_star) << "trial " << t << " nu " << nu[i];
      EXPECT_LE(b.phi_r, a.phi_r) << "trial " << t << " nu " << nu[i];
      EXPECT_GE(b.C, a.C) << "trial " << t << " nu " << nu[i];
      const double e = dc::compressive_volumetric_strain(nu[i], m.iso.nu_c);
      if (m.iso.gamma_p * e < 0.5) {
        EXPECT_GT(b.p_star, a.p_star) << "trial " << t << " nu " << nu[i];
      }
    }
  }
}

// At jamming every law takes its limit from above (docs/theory.md, "Limits at and below
// jamming"): the value at nu_c is approached as nu -> nu_c+ (the distance falls with the
// distance from jamming, to within round-off at 1e-12), and p* is continuous across jamming (0
// just below, -> 0 just above) while C* jumps from 0 to C0.
TEST(Properties, LawsTakeTheirLimitFromAboveAtJamming) {
  std::mt19937_64 rng(5);
  for (int t = 0; t < kTrials; ++t) {
    const auto m = random_parameters(rng).coefficients();
    const double nu_c = m.iso.nu_c;
    const auto at = dc::evaluate_isotropic(nu_c, m.iso);
    std::array<double, 4> gap_c{}, gap_phi{}, gap_p{};
    const std::array<double, 4> deltas = {1e-3, 1e-6, 1e-9, 1e-12};
    for (std::size_t k = 0; k < deltas.size(); ++k) {
      const auto above = dc::evaluate_isotropic(nu_c * (1 + deltas[k]), m.iso);
      gap_c[k] = std::abs(above.C_star - at.C_star);
      gap_phi[k] = std::abs(above.phi_r - at.phi_r);
      gap_p[k] = std::abs(above.p_star - at.p_star);
    }
    for (std::size_t k = 1; k < deltas.size(); ++k) {
      EXPECT_LE(gap_c[k], gap_c[k - 1]) << "trial " << t;
      EXPECT_LE(gap_phi[k], gap_phi[k - 1]) << "trial " << t;
      EXPECT_LE(gap_p[k], gap_p[k - 1]) << "trial " << t;
    }
    // x^alpha at x = 1e-12 with alpha >= 0.2: within 4e-3 C1 of C0; phi_r and p* linear in x.
    EXPECT_LE(gap_c.back(), 4e-3 * m.iso.C1 + 1e-12) << "trial " << t;
    EXPECT_LE(gap_phi.back(), 1e-10) << "trial " << t;
    EXPECT_LE(gap_p.back(), 1e-10) << "trial " << t;
    EXPECT_EQ(at.p_star, 0.0);
    EXPECT_EQ(dc::evaluate_isotropic(nu_c * (1 - 1e-12), m.iso).p_star, 0.0);
  }
}

// The validity rule gamma_p ln(1/nu_c) < 1 (ModelParameters::is_valid) is exactly the condition
// for p* > 0 up to nu = 1: valid sets give positive pressure everywhere above jamming, and sets
// refused for gamma_p give p* <= 0 at nu = 1.
TEST(Properties, ThePressureRuleOfIsValidIsExact) {
  std::mt19937_64 rng(6);
  int refused = 0;
  for (int t = 0; t < kTrials; ++t) {
    auto mp = random_parameters(rng);
    const double nu_c = mp.coefficients().iso.nu_c;
    mp.set_value("gamma_p", u(rng, 0.0, 2.0 / std::log(1.0 / nu_c)));
    const auto m = mp.coefficients();
    std::string error;
    if (mp.is_valid(&error)) {
      for (const double nu : {nu_c * (1 + 1e-9), 0.5 * (nu_c + 1.0), 0.999999, 1.0})
        EXPECT_GT(dc::pressure(nu, m.iso), 0.0) << "trial " << t << " nu " << nu;
    } else {
      ++refused;
      EXPECT_NE(error.find("gamma_p"), std::string::npos) << "trial " << t << ": " << error;
      EXPECT_LE(dc::pressure(1.0, m.iso), 0.0) << "trial " << t;
    }
  }
  EXPECT_GT(refused, kTrials / 4);
}

// The jamming density of a state (docs/theory.md) inverts the laws: the closed form from C* and
// the bisection from p* give back the nu_c of the parameters for a state on their curve (the
// bisection's bracket needs gamma_p (-eps_v) <= 1/2).
TEST(Properties, JammingDensityOfAStateOnTheCurveIsTheParametersNuC) {
  std::mt19937_64 rng(7);
  for (int t = 0; t < kTrials; ++t) {
    const auto m = random_parameters(rng).coefficients();
    for (int i = 0; i < 10; ++i) {
      const double nu = u(rng, m.iso.nu_c * 1.001, 0.999);
      const auto s = dc::evaluate_isotropic(nu, m.iso);
      if (m.iso.C1 > 1e-3) {
        const auto from_c = dc::jamming_density_from_coordination(nu, s.C_star, m.iso);
        ASSERT_TRUE(from_c.has_value()) << "trial " << t << " nu " << nu;
        EXPECT_NEAR(*from_c, m.iso.nu_c, 1e-9) << "trial " << t << " nu " << nu;
      }
      if (m.iso.gamma_p * dc::compressive_volumetric_strain(nu, m.iso.nu_c) < 0.5) {
        const auto from_p = dc::jamming_density_from_pressure(nu, s.p_star, m.iso);
        ASSERT_TRUE(from_p.has_value()) << "trial " << t << " nu " << nu;
        EXPECT_NEAR(*from_p, m.iso.nu_c, 1e-12) << "trial " << t << " nu " << nu;
      }
    }
  }
}

// Jet derivatives are finite everywhere, and above jamming they are the derivatives of the
// values: central differences of p* in nu and in each coefficient agree to 1e-5 (relative) and
// the round-off of the difference.
TEST(Properties, JetDerivativesFiniteEverywhereAndEqualFiniteDifferences) {
  using J = ceres::Jet<double, 9>;
  std::mt19937_64 rng(2);
  for (int t = 0; t < kTrials / 4; ++t) {
    const auto mp = random_parameters(rng);
    const auto v = mp.values();
    auto p_star = [&v](double nu, int moved, double by) {
      std::array<double, 8> w;
      std::copy(v.begin(), v.begin() + 8, w.begin());
      if (moved > 0) w[static_cast<std::size_t>(moved - 1)] += by;
      const dc::IsotropicCoefficients<double> c{w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7]};
      return dc::pressure(moved == 0 ? nu + by : nu, c);
    };
    for (const double nu : sample_nu(rng, v[3])) {
      std::array<J, 9> a;
      a[0] = J(nu, 0);
      for (int i = 0; i < 8; ++i) a[i + 1] = J(v[i], i + 1);
      const dc::IsotropicCoefficients<J> c{a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8]};
      const auto s = dc::evaluate_isotropic(a[0], c);
      for (const J& q : {s.C_star, s.phi_r, s.C, s.p_star}) {
        ASSERT_TRUE(ceres::isfinite(q)) << "trial " << t << " nu " << nu;
      }
      // Away from jamming (x > 1e-3) and below nu = 1 - 1e-3 the laws are smooth.
      if (!(nu > v[3] * 1.001 && nu < 0.999)) continue;
      for (int i = 0; i < 9; ++i) {
        const double x = i == 0 ? nu : v[static_cast<std::size_t>(i - 1)];
        const double h = 1e-6 * std::max(std::abs(x), 1e-2);
        const double fd = (p_star(nu, i, h) - p_star(nu, i, -h)) / (2 * h);
        // Truncation error O(h^2) relative, round-off about eps |p*| / h.
        const double round_off = 10.0 * std::numeric_limits<double>::epsilon() * s.p_star.a / h;
        EXPECT_NEAR(s.p_star.v[i], fd, 1e-5 * std::abs(fd) + round_off)
            << "trial " << t << " nu " << nu << " variable " << i;
      }
    }
  }
}

// Along random paths the driver stays finite, |s| and |F_d| stay within the largest saturated
// value on the jammed domain (the exact update moves them toward +-y_max, never past), the
// volume fraction is nu0 exp(-eps_v), the isotropic quantities are the laws at that nu (the
// jamming density is held under the constant law), and below jamming there is no anisotropy.
TEST(Properties, DriverFiniteAndBoundedOnRandomPaths) {
  std::mt19937_64 rng(3);
  const std::array<dc::Mode, 4> modes = {dc::Mode::kIso, dc::Mode::kUni, dc::Mode::kD2,
                                         dc::Mode::kD3};
  for (int t = 0; t < 60; ++t) {
    const auto mp = random_parameters(rng);
    const auto m = mp.coefficients();
    const double x_max = 1.0 / m.iso.nu_c - 1.0;
    // |s| never exceeds the largest s_max on the jammed domain (forms are monotonic in x, so the
    // extremes are at the ends), and likewise for F_d.
    const double s_bound =
        std::max(dc::evaluate_form(m.aniso.s_max, 0.0), dc::evaluate_form(m.aniso.s_max, x_max));
    const double f_bound =
        std::max(dc::evaluate_form(m.aniso.F_max, 0.0), dc::evaluate_form(m.aniso.F_max, x_max));
    std::vector<dc::StrainSegment> path;
    const double nu0 = u(rng, 0.5, 0.85);
    double nu = nu0;
    for (int k = 0; k < 5; ++k) {
      dc::Vector3 d;
      if (u(rng, 0.0, 1.0) < 0.7) {
        d = dc::mode_direction(modes[std::uniform_int_distribution<int>(0, 3)(rng)]);
      } else {
        d = {u(rng, -1.0, 1.0), u(rng, -1.0, 1.0), u(rng, -1.0, 1.0)};
      }
      // Keep the path inside the domain of the laws, nu < 1: reverse a segment that would leave
      // [0.4, 0.95].
      double e = u(rng, -0.08, 0.08);
      if (const double after = nu * std::exp(-dc::volumetric_rate(d) * e);
          after > 0.95 || after < 0.4) {
        e = -e;
      }
      nu *= std::exp(-dc::volumetric_rate(d) * e);
      path.push_back({d, e, ""});
    }
    dc::DriverOptions opt;
    opt.nu0 = nu0;
    opt.max_strain_increment = 2e-3;
    const auto pred = dc::predict(mp, path, opt);
    ASSERT_FALSE(pred.samples.empty());
    for (const auto& p : pred.samples) {
      for (const double q :
           {p.nu, p.eps[0], p.eps[1], p.eps[2], p.eps_v, p.eps_dev, p.eps_dev_signed, p.p_star,
            p.sigma_dev_star, p.s, p.C_star, p.phi_r, p.C, p.F_d}) {
        ASSERT_TRUE(std::isfinite(q)) << "trial " << t << " step " << p.step;
      }
      EXPECT_LE(std::abs(p.s), s_bound * (1 + 1e-12) + 1e-15) << "trial " << t;
      EXPECT_LE(std::abs(p.F_d), f_bound * (1 + 1e-12) + 1e-15) << "trial " << t;
      EXPECT_NEAR(p.nu, nu0 * std::exp(-p.eps_v), 1e-12) << "trial " << t << " step " << p.step;
      EXPECT_EQ(p.nu_c, m.iso.nu_c) << "trial " << t << " step " << p.step;
      const auto law = dc::evaluate_isotropic(p.nu, m.iso);
      EXPECT_NEAR(p.p_star, law.p_star, 1e-14 + 1e-12 * law.p_star) << "trial " << t;
      EXPECT_NEAR(p.C_star, law.C_star, 1e-12 * law.C_star) << "trial " << t;
      EXPECT_NEAR(p.phi_r, law.phi_r, 1e-15) << "trial " << t;
      if (!(dc::reduced_volume_fraction(p.nu, m.iso.nu_c) > 0.0)) {
        EXPECT_EQ(p.s, 0.0);
        EXPECT_EQ(p.F_d, 0.0);
      }
    }
  }
}

// At constant volume (D2, D3) the coefficients of the anisotropy laws are fixed, and the driver's
// stepwise exact updates give the closed form of the saturation law from any start (s0, F0),
// whatever the step size.
TEST(Properties, DriverAtConstantVolumeIsTheClosedForm) {
  std::mt19937_64 rng(8);
  for (int t = 0; t < 60; ++t) {
    const auto mp = random_parameters(rng);
    const auto m = mp.coefficients();
    dc::DriverOptions opt;
    opt.nu0 = u(rng, m.iso.nu_c * 1.01, 0.95);
    const double x = dc::reduced_volume_fraction(opt.nu0, m.iso.nu_c);
    const double beta_s = dc::evaluate_form(m.aniso.beta_s, x);
    const double s_max = dc::evaluate_form(m.aniso.s_max, x);
    const double beta_f = dc::evaluate_form(m.aniso.beta_F, x);
    const double f_max = dc::evaluate_form(m.aniso.F_max, x);
    opt.s0 = u(rng, -1.0, 1.0) * s_max;
    opt.F0 = u(rng, -1.0, 1.0) * f_max;
    opt.max_strain_increment = u(rng, 1e-4, 5e-3);
    const dc::Mode mode = u(rng, 0.0, 1.0) < 0.5 ? dc::Mode::kD2 : dc::Mode::kD3;
    const std::vector<dc::StrainSegment> path = {
        dc::segment_by_deviatoric_strain(dc::mode_direction(mode), u(rng, 0.01, 0.3))};
    const auto pred = dc::predict(mp, path, opt);
    ASSERT_GT(pred.samples.size(), 2u);
    for (const auto& p : pred.samples) {
      const double e = p.eps_dev_signed;
      EXPECT_NEAR(p.nu, opt.nu0, 1e-14) << "trial " << t;
      EXPECT_NEAR(p.s, dc::saturation_closed_form(e, opt.s0, beta_s, s_max), 1e-12)
          << "trial " << t << " eps_dev " << e;
      EXPECT_NEAR(p.F_d, dc::saturation_closed_form(e, opt.F0, beta_f, f_max), 1e-12)
          << "trial " << t << " eps_dev " << e;
    }
    EXPECT_NEAR(pred.samples.back().eps_dev_signed,
                path[0].magnitude * dc::deviatoric_norm(path[0].direction), 1e-12)
        << "trial " << t;
  }
}
