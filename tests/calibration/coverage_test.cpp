// Coverage of the standard errors: synthetic records from known parameters with many noise seeds,
// each calibrated by Calibrate. For every free parameter the pull (fit - truth) / std_error must
// have a spread near 1 and at least 90 % of the fits must lie within two standard errors: the
// errors are neither inflated nor too small, whatever their yardstick (docs/calibration.md,
// "Uncertainties").
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "demcal/calibration/calibrate.hpp"
#include "synthetic.hpp"

namespace dcal = demcal::calibration;
namespace dc = demcal::constitutive;

namespace {

#if defined(__SANITIZE_ADDRESS__)
// The sanitize preset runs the same path on a few seeds for memory and undefined-behaviour errors;
// the statistics need the 400 seeds of the normal build, which would take the sanitizers minutes.
constexpr int kSeeds = 20;
constexpr bool kCheckStatistics = false;
#else
constexpr int kSeeds = 400;
constexpr bool kCheckStatistics = true;
#endif

// The noise of each isotropic quantity differs (the fit estimates one variance per quantity), and
// is relative, as the relative weighting assumes. The floor of the relative weighting is below
// every selected value, so each residual is y's relative error (phi_r falls to 0.004 at nu =
// 0.82: the default floor 0.05 max|phi_r| would weight it as an absolute error, unlike its noise).
const synthetic::Noise kNoise{0.003, 0.03, 0.01, 0.002};

dcal::CalibrationOptions options() {
  dcal::CalibrationOptions o;
  o.selection.modes = {"iso"};
  o.isotropic.relative_floor = 1e-4;
  // The global stage finds the same minimum from the default start on these data and would take
  // most of the run time; the path is otherwise that of `demcal fit`.
  o.isotropic.solver.global.enabled = false;
  o.anisotropy.solver.global.enabled = false;
  // Linear forms only: they contain the true constant forms (b = 0), so that every coefficient
  // has a truth to compare with whatever BIC would have chosen.
  o.anisotropy.forms = {dc::FormKind::kLinear};
  return o;
}

// Truth of every parameter the fit frees; every jamming density (nu_c, per branch) is nu_c.
double truth_of(const std::string& name) {
  const synthetic::Truth t;
  static const std::map<std::string, double> kTruth = {
      {"C1", t.iso.C1},       {"alpha", t.iso.alpha}, {"phi_c", t.iso.phi_c},
      {"phi_v", t.iso.phi_v}, {"p0", t.iso.p0},       {"gamma_p", t.iso.gamma_p},
      {"beta_s.a", 60.0},     {"beta_s.b", -100.0},   {"s_max.a", 0.3},
      {"s_max.b", 0.0},       {"beta_F.a", 20.0},     {"beta_F.b", 0.0},
      {"F_max.a", 0.05},      {"F_max.b", 0.2}};
  if (name.find("nu_c") != std::string::npos) {
    return t.iso.nu_c;
  }
  const auto it = kTruth.find(name);
  return it == kTruth.end() ? std::nan("") : it->second;
}

struct Pulls {
  std::vector<double> values;
  int within_two = 0;
};

}  // namespace

TEST(Coverage, PullsOfEveryFreeParameterHaveUnitSpread) {
  const dcal::CalibrationOptions o = options();
  std::map<std::string, Pulls> pulls;
  std::map<std::string, std::vector<double>> sigmas;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const dcal::CalibrationResult r =
        dcal::calibrate(synthetic::make_run(kNoise, static_cast<unsigned>(seed)), o);
    EXPECT_TRUE(r.report.isotropic.converged) << "seed " << seed;
    EXPECT_TRUE(r.report.isotropic.reweighting_converged) << "seed " << seed;
    for (const auto& g : r.report.isotropic.groups) {
      sigmas[g.name].push_back(g.sigma);
    }
    // The free parameters of the isotropic fit, and the coefficients of the linear forms.
    std::vector<std::tuple<std::string, double, std::optional<double>>> fitted;
    const dcal::FitResult& iso = r.report.isotropic;
    for (std::size_t i = 0; i < iso.names.size(); ++i) {
      if (!iso.fixed[i]) {
        fitted.emplace_back(iso.names[i], iso.values[i], iso.std_errors[i]);
      }
    }
    // (Every linear fit, chosen or not: a falling beta_s whose fitted line turns negative before
    // nu = 1 is inadmissible, and leaving those out would select the estimates.)
    for (const auto& f : r.report.forms) {
      if (f.fitted) {
        for (std::size_t i = 0; i < f.fit.names.size(); ++i) {
          fitted.emplace_back(f.quantity + "." + f.fit.names[i], f.fit.values[i],
                              f.fit.std_errors[i]);
        }
      }
    }
    for (const auto& [name, value, se] : fitted) {
      const double truth = truth_of(name);
      ASSERT_FALSE(std::isnan(truth)) << "no truth for the free parameter " << name;
      ASSERT_TRUE(se.has_value() && *se > 0.0) << name << " (seed " << seed << ")";
      const double pull = (value - truth) / *se;
      pulls[name].values.push_back(pull);
      pulls[name].within_two += std::abs(pull) <= 2.0 ? 1 : 0;
    }
  }
  // Every coefficient of the four linear forms and every isotropic parameter but C0 (fixed).
  EXPECT_GE(pulls.size(), 15U);
  for (const auto& [name, pl] : pulls) {
    ASSERT_EQ(pl.values.size(), static_cast<std::size_t>(kSeeds)) << name;
    double mean = 0.0, sq = 0.0;
    for (const double v : pl.values) {
      mean += v;
      sq += v * v;
    }
    mean /= kSeeds;
    const double rms = std::sqrt(sq / kSeeds);
    const double sd = std::sqrt((sq - kSeeds * mean * mean) / (kSeeds - 1));
    const double within = static_cast<double>(pl.within_two) / kSeeds;
    std::printf("pull %-10s mean %+.3f  sd %.3f  rms %.3f  within 2 SE %.2f\n", name.c_str(), mean,
                sd, rms, within);
    if (kCheckStatistics) {
      EXPECT_GE(rms, 0.8) << name;
      EXPECT_LE(rms, 1.25) << name;
      EXPECT_GE(within, 0.9) << name;
    }
  }
  // Each group's sigma estimates its own noise (relative weighting: the relative sd).
  const std::map<std::string, double> noise = {
      {"C_star", kNoise.C_star}, {"phi_r", kNoise.phi_r}, {"p_star", kNoise.p_star}};
  ASSERT_EQ(sigmas.size(), 3U);
  for (const auto& [name, s] : sigmas) {
    double mean = 0.0;
    for (const double v : s) {
      mean += v / static_cast<double>(s.size());
    }
    if (kCheckStatistics) {
      EXPECT_NEAR(mean / noise.at(name), 1.0, 0.05) << name;
    }
  }
}
