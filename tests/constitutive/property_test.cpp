// Property tests over random valid parameter sets (fixed seed): no NaN or Inf anywhere in the
// valid domain, below jamming included, for the laws, their Jet derivatives, the forms and the
// driver; physical ranges of every output.
#include <algorithm>
#include <cmath>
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

double U(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

// A random form valid on x in [0, x_max] for a rate (strictly positive) or a maximum (>= 0).
void RandomForm(std::mt19937_64& rng, dc::ModelParameters& mp, dc::AnisotropyQuantity q, bool rate,
                double x_max) {
  const int kind = std::uniform_int_distribution<int>(0, 2)(rng);
  const double a = rate ? U(rng, 0.5, 50.0) : U(rng, 0.0, 0.5);
  if (kind == 0) {
    mp.SetForm(q, dc::FormKind::kConstant, std::vector{a});
  } else if (kind == 1) {
    const double b = U(rng, -a / x_max, 3.0 * a);  // a + b x_max >= 0
    mp.SetForm(q, dc::FormKind::kLinear, std::vector{a, b});
  } else {
    const double b = U(rng, -1.0, 1.5);
    const double x0 =
        b < 0.0 ? U(rng, 1e-3, 0.1) : (U(rng, 0.0, 1.0) < 0.5 ? 0.0 : U(rng, 0.0, 0.1));
    mp.SetForm(q, dc::FormKind::kPower, std::vector{a, b, x0});
  }
}

dc::ModelParameters RandomParameters(std::mt19937_64& rng) {
  dc::ModelParameters mp;
  mp.set_value("C0", U(rng, 4.0, 7.0));
  mp.set_value("C1", U(rng, 0.0, 15.0));
  mp.set_value("alpha", U(rng, 0.2, 1.5));
  const double nu_c = U(rng, 0.55, 0.70);
  mp.set_value("nu_c", nu_c);
  mp.set_value("phi_c", U(rng, 0.0, 0.3));
  mp.set_value("phi_v", U(rng, 0.0, 40.0));
  mp.set_value("p0", U(rng, 0.005, 0.2));
  mp.set_value("gamma_p", U(rng, -0.5, 0.9 / std::log(1.0 / nu_c)));
  const double x_max = 1.0 / nu_c - 1.0;
  RandomForm(rng, mp, dc::AnisotropyQuantity::kBetaS, true, x_max);
  RandomForm(rng, mp, dc::AnisotropyQuantity::kSMax, false, x_max);
  RandomForm(rng, mp, dc::AnisotropyQuantity::kBetaF, true, x_max);
  RandomForm(rng, mp, dc::AnisotropyQuantity::kFMax, false, x_max);
  return mp;
}

// Volume fractions covering the whole domain, with the neighbourhood of jamming.
std::vector<double> SampleNu(std::mt19937_64& rng, double nu_c) {
  std::vector<double> nu = {1e-3,
                            nu_c,
                            std::nextafter(nu_c, 0.0),
                            std::nextafter(nu_c, 1.0),
                            nu_c * (1 + 1e-14),
                            nu_c * (1 - 1e-14),
                            0.999999};
  for (int i = 0; i < 60; ++i) nu.push_back(U(rng, 0.01, 0.9999));
  return nu;
}

constexpr int kTrials = 200;

}  // namespace

TEST(Properties, RandomParametersAreValid) {
  std::mt19937_64 rng(20240601);
  for (int t = 0; t < kTrials; ++t) {
    const auto mp = RandomParameters(rng);
    std::string error;
    EXPECT_TRUE(mp.IsValid(&error)) << "trial " << t << ": " << error;
  }
}

TEST(Properties, LawsFiniteAndInRangeEverywhere) {
  std::mt19937_64 rng(1);
  for (int t = 0; t < kTrials; ++t) {
    const auto mp = RandomParameters(rng);
    const auto m = mp.Coefficients();
    const double x_max = 1.0 / m.iso.nu_c - 1.0;
    for (const double nu : SampleNu(rng, m.iso.nu_c)) {
      const auto s = dc::EvaluateIsotropic(nu, m.iso);
      ASSERT_TRUE(std::isfinite(s.C_star) && std::isfinite(s.phi_r) && std::isfinite(s.C) &&
                  std::isfinite(s.p_star))
          << "trial " << t << " nu " << nu;
      EXPECT_GE(s.C_star, 0.0);
      EXPECT_GE(s.phi_r, 0.0);
      EXPECT_LE(s.phi_r, 1.0);
      EXPECT_GE(s.C, 0.0);
      EXPECT_GE(s.p_star, 0.0) << "trial " << t << " nu " << nu;
      const double x = dc::ReducedVolumeFraction(nu, m.iso.nu_c);
      if (x > 0.0) {
        EXPECT_GE(s.C_star, m.iso.C0);
      }
      for (const auto* f : {&m.aniso.beta_s, &m.aniso.s_max, &m.aniso.beta_F, &m.aniso.F_max}) {
        const double v = dc::EvaluateForm(*f, std::min(x, x_max));
        ASSERT_TRUE(std::isfinite(v)) << "trial " << t << " x " << x;
        EXPECT_GE(v, 0.0) << "trial " << t << " x " << x;
      }
    }
  }
}

TEST(Properties, JetDerivativesFiniteEverywhere) {
  using J = ceres::Jet<double, 9>;
  std::mt19937_64 rng(2);
  for (int t = 0; t < kTrials / 4; ++t) {
    const auto mp = RandomParameters(rng);
    const auto v = mp.Values();
    for (const double nu : SampleNu(rng, v[3])) {
      std::array<J, 9> a;
      a[0] = J(nu, 0);
      for (int i = 0; i < 8; ++i) a[i + 1] = J(v[i], i + 1);
      const dc::IsotropicCoefficients<J> c{a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8]};
      const auto s = dc::EvaluateIsotropic(a[0], c);
      for (const J& q : {s.C_star, s.phi_r, s.C, s.p_star}) {
        ASSERT_TRUE(ceres::isfinite(q)) << "trial " << t << " nu " << nu;
      }
    }
  }
}

TEST(Properties, DriverFiniteAndBoundedOnRandomPaths) {
  std::mt19937_64 rng(3);
  const std::array<dc::Mode, 4> modes = {dc::Mode::kIso, dc::Mode::kUni, dc::Mode::kD2,
                                         dc::Mode::kD3};
  for (int t = 0; t < 60; ++t) {
    const auto mp = RandomParameters(rng);
    const auto m = mp.Coefficients();
    const double x_max = 1.0 / m.iso.nu_c - 1.0;
    // |s| never exceeds the largest s_max on the jammed domain (forms are monotonic in x, so the
    // extremes are at the ends), and likewise for F_d.
    const double s_bound =
        std::max(dc::EvaluateForm(m.aniso.s_max, 0.0), dc::EvaluateForm(m.aniso.s_max, x_max));
    const double f_bound =
        std::max(dc::EvaluateForm(m.aniso.F_max, 0.0), dc::EvaluateForm(m.aniso.F_max, x_max));
    std::vector<dc::StrainSegment> path;
    const double nu0 = U(rng, 0.5, 0.85);
    double nu = nu0;
    for (int k = 0; k < 5; ++k) {
      dc::Vector3 d;
      if (U(rng, 0.0, 1.0) < 0.7) {
        d = dc::ModeDirection(modes[std::uniform_int_distribution<int>(0, 3)(rng)]);
      } else {
        d = {U(rng, -1.0, 1.0), U(rng, -1.0, 1.0), U(rng, -1.0, 1.0)};
      }
      // Keep the path inside the domain of the laws, nu < 1: reverse a segment that would leave
      // [0.4, 0.95].
      double e = U(rng, -0.08, 0.08);
      if (const double after = nu * std::exp(-dc::VolumetricRate(d) * e);
          after > 0.95 || after < 0.4) {
        e = -e;
      }
      nu *= std::exp(-dc::VolumetricRate(d) * e);
      path.push_back({d, e, ""});
    }
    dc::DriverOptions opt;
    opt.nu0 = nu0;
    opt.max_strain_increment = 2e-3;
    const auto pred = dc::Predict(mp, path, opt);
    ASSERT_FALSE(pred.samples.empty());
    for (const auto& p : pred.samples) {
      for (const double q :
           {p.nu, p.eps[0], p.eps[1], p.eps[2], p.eps_v, p.eps_dev, p.eps_dev_signed, p.p_star,
            p.sigma_dev_star, p.s, p.C_star, p.phi_r, p.C, p.F_d}) {
        ASSERT_TRUE(std::isfinite(q)) << "trial " << t << " step " << p.step;
      }
      EXPECT_LE(std::abs(p.s), s_bound * (1 + 1e-12) + 1e-15) << "trial " << t;
      EXPECT_LE(std::abs(p.F_d), f_bound * (1 + 1e-12) + 1e-15) << "trial " << t;
      EXPECT_GE(p.p_star, 0.0);
      EXPECT_GE(p.sigma_dev_star, 0.0);
      if (!(dc::ReducedVolumeFraction(p.nu, m.iso.nu_c) > 0.0)) {
        EXPECT_EQ(p.s, 0.0);
        EXPECT_EQ(p.F_d, 0.0);
        EXPECT_EQ(p.p_star, 0.0);
      }
    }
  }
}
