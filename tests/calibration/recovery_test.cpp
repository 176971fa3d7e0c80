// Recovery of known parameters from synthetic records: the covariance of the isotropic block
// against one recomputed from a finite-difference Jacobian, the form the data support, and the
// cross-validation of the ISO fit on UNI and the deviatoric end states. The coverage of the
// standard errors over many noise seeds is coverage_test.cpp.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <utility>

#include <gtest/gtest.h>
#include <toml++/toml.h>
#include <Eigen/Dense>

#include "demcal/calibration/calibrate.hpp"
#include "synthetic.hpp"

namespace dcal = demcal::calibration;
namespace dc = demcal::constitutive;

namespace {

dcal::CalibrationOptions options() {
  dcal::CalibrationOptions o;
  o.selection.modes = {"iso"};
  return o;
}

const dcal::CalibrationResult& fit(double rel, double abs) {
  static std::map<std::pair<double, double>, dcal::CalibrationResult> cache;
  auto it = cache.find({rel, abs});
  if (it == cache.end()) {
    it = cache
             .emplace(std::pair{rel, abs},
                      dcal::calibrate(synthetic::make_run(rel, abs, 7), options()))
             .first;
  }
  return it->second;
}

const dcal::QualityFigures* find_quality(const dcal::CalibrationReport& r, const std::string& block,
                                         const std::string& mode, const std::string& q) {
  for (const auto& f : r.quality) {
    if (f.block == block && f.mode == mode && f.quantity == q) {
      return &f;
    }
  }
  return nullptr;
}

}  // namespace

// The covariance of the isotropic block recomputed from the residuals written here: central
// differences of the laws give the Jacobian J of the weighted residuals
//   r_i = (law_q(nu_i) - y_i) / scale_i * weight_q,   scale_i = max(|y_i|, floor max_j |y_j|),
// at the fitted values, and cov = s^2 (J'J)^-1 with s^2 = sum r_i^2 / (N - p); each group's sigma
// is sqrt(RSS_q / (n_q - sum_q h_ii)) of the unweighted residuals, h the hat-matrix diagonal.
// One jamming branch (compression) so that every state shares one nu_c.
TEST(Recovery, CovarianceMatchesAFiniteDifferenceJacobian) {
  dcal::CalibrationOptions o = options();
  o.selection.branch = "compression";
  const demcal::records::RunRecord run =
      synthetic::make_run(synthetic::Noise{0.003, 0.03, 0.01, 0.002}, 11);
  const dcal::CalibrationResult r = dcal::calibrate(run, o);
  const dcal::FitResult& f = r.report.isotropic;
  ASSERT_TRUE(f.converged) << f.report;
  ASSERT_TRUE(f.reweighting_converged);
  ASSERT_TRUE(f.unidentifiable.empty()) << f.rank_message;
  ASSERT_TRUE(f.at_bounds.empty());
  EXPECT_TRUE(f.global_used);
  EXPECT_LE(f.final_cost, f.initial_cost);  // both unweighted

  // The states of the fit: the selection's ISO states.
  std::vector<dcal::StateSample> states;
  for (const auto& st : dcal::select_data(run, o.selection).states) {
    if (st.mode == "iso") {
      states.push_back(st);
    }
  }
  ASSERT_EQ(static_cast<int>(states.size()), r.report.isotropic_states);
  const std::array<const char*, 3> quantities = {"C_star", "phi_r", "p_star"};
  auto value = [](const dcal::StateSample& st, int q) {
    return q == 0 ? st.C_star : q == 1 ? st.phi_r : st.p_star;
  };
  std::array<double, 3> weight{}, sigma{};
  ASSERT_EQ(f.groups.size(), 3U);
  for (int q = 0; q < 3; ++q) {
    EXPECT_EQ(f.groups[q].name, quantities[q]);
    EXPECT_EQ(f.groups[q].residuals, static_cast<int>(states.size()));
    ASSERT_TRUE(f.groups[q].estimated);
    weight[q] = f.groups[q].weight;
    sigma[q] = f.groups[q].sigma;
    EXPECT_NEAR(sigma[q] * weight[q], 1.0, 1e-3) << quantities[q];
  }
  std::array<double, 3> floor{};
  for (int q = 0; q < 3; ++q) {
    for (const auto& st : states) {
      floor[q] = std::max(floor[q], o.isotropic.relative_floor * std::abs(value(st, q)));
    }
  }
  // Parameters: all of the fit, the free ones perturbed; every name starting with nu_c is the
  // (one) jamming density.
  const std::size_t p = f.free_names.size();
  auto residuals = [&](const std::vector<double>& values, bool weighted) {
    dc::IsotropicCoefficients<double> c{};
    for (std::size_t i = 0; i < f.names.size(); ++i) {
      const std::string& n = f.names[i];
      double* slot = n == "C0"                             ? &c.C0
                     : n == "C1"                           ? &c.C1
                     : n == "alpha"                        ? &c.alpha
                     : n.find("nu_c") != std::string::npos ? &c.nu_c
                     : n == "phi_c"                        ? &c.phi_c
                     : n == "phi_v"                        ? &c.phi_v
                     : n == "p0"                           ? &c.p0
                                                           : &c.gamma_p;
      *slot = values[i];
    }
    Eigen::VectorXd res(3 * static_cast<Eigen::Index>(states.size()));
    Eigen::Index k = 0;
    for (int q = 0; q < 3; ++q) {
      for (const auto& st : states) {
        const double y = value(st, q);
        const double model = q == 0   ? dc::corrected_coordination(st.nu, c)
                             : q == 1 ? dc::rattler_fraction(st.nu, c)
                                      : dc::pressure(st.nu, c);
        res(k++) = (model - y) / std::max(std::abs(y), floor[q]) * (weighted ? weight[q] : 1.0);
      }
    }
    return res;
  };
  std::vector<std::size_t> free_index;
  for (const auto& n : f.free_names) {
    free_index.push_back(static_cast<std::size_t>(f.index(n)));
  }
  const Eigen::VectorXd r0 = residuals(f.values, true);
  const Eigen::Index m = r0.size();
  Eigen::MatrixXd J(m, static_cast<Eigen::Index>(p));
  for (std::size_t j = 0; j < p; ++j) {
    std::vector<double> plus = f.values, minus = f.values;
    const double h = 1e-6 * std::max(std::abs(f.values[free_index[j]]), 1e-2);
    plus[free_index[j]] += h;
    minus[free_index[j]] -= h;
    J.col(static_cast<Eigen::Index>(j)) =
        (residuals(plus, true) - residuals(minus, true)) / (2 * h);
  }
  const double s2 = r0.squaredNorm() / static_cast<double>(m - static_cast<Eigen::Index>(p));
  EXPECT_NEAR(s2, f.residual_variance, 1e-9 * s2);
  EXPECT_NEAR(s2, 1.0, 0.01);  // residuals weighted to unit variance
  EXPECT_NEAR(0.5 * r0.squaredNorm(), f.weighted_cost, 1e-9 * f.weighted_cost);
  EXPECT_NEAR(0.5 * residuals(f.values, false).squaredNorm(), f.final_cost, 1e-9 * f.final_cost);
  const Eigen::MatrixXd cov = s2 * (J.transpose() * J).inverse();
  ASSERT_EQ(f.covariance.rows(), static_cast<Eigen::Index>(p));
  for (Eigen::Index a = 0; a < cov.rows(); ++a) {
    for (Eigen::Index b = 0; b < cov.cols(); ++b) {
      const double scale = std::sqrt(cov(a, a) * cov(b, b));
      EXPECT_NEAR(f.covariance(a, b), cov(a, b), 1e-4 * scale)
          << f.free_names[a] << ", " << f.free_names[b];
      EXPECT_NEAR(f.correlation(a, b), cov(a, b) / scale, 1e-4)
          << f.free_names[a] << ", " << f.free_names[b];
    }
    EXPECT_NEAR(*r.parameters.at(f.free_names[a]).std_error, std::sqrt(cov(a, a)),
                1e-4 * std::sqrt(cov(a, a)));
  }
  // Each group's sigma: its unweighted RSS over its degrees of freedom.
  const Eigen::MatrixXd H = J * (J.transpose() * J).inverse() * J.transpose();
  const Eigen::VectorXd u = residuals(f.values, false);
  const Eigen::Index n = static_cast<Eigen::Index>(states.size());
  double leverage = 0.0;
  for (int q = 0; q < 3; ++q) {
    const double rss = u.segment(q * n, n).squaredNorm();
    const double h = H.diagonal().segment(q * n, n).sum();
    leverage += h;
    EXPECT_NEAR(f.groups[q].degrees_of_freedom, static_cast<double>(n) - h, 1e-6) << quantities[q];
    EXPECT_NEAR(f.groups[q].sigma, std::sqrt(rss / (static_cast<double>(n) - h)),
                1e-6 * f.groups[q].sigma)
        << quantities[q];
  }
  EXPECT_NEAR(leverage, static_cast<double>(p), 1e-6);
  // The three noises (relative 0.3 %, 3 %, 1 %) come back as the groups' sigmas, to within the
  // sampling error of about 60 residuals each (about 10 %).
  EXPECT_NEAR(sigma[0] / 0.003, 1.0, 0.3);
  EXPECT_NEAR(sigma[1] / 0.03, 1.0, 0.3);
  EXPECT_NEAR(sigma[2] / 0.01, 1.0, 0.3);
  // C1 and alpha trade off along C* = C0 + C1 x^alpha (x < 1: a larger alpha lowers x^alpha, a
  // larger C1 makes up for it): their estimates are positively correlated.
  auto at = [&](const char* name) {
    return static_cast<Eigen::Index>(std::find(f.free_names.begin(), f.free_names.end(), name) -
                                     f.free_names.begin());
  };
  const Eigen::Index c1 = at("C1"), al = at("alpha");
  ASSERT_LT(std::max(c1, al), static_cast<Eigen::Index>(p));
  EXPECT_GT(cov(c1, al) / std::sqrt(cov(c1, c1) * cov(al, al)), 0.5);
}

// The parameter file carries each residual group of the isotropic fit with its sigma.
TEST(Recovery, TheParameterFileCarriesEachGroupsSigma) {
  const dcal::CalibrationResult& r = fit(1e-2, 1e-3);
  const toml::table file = toml::parse(dcal::parameter_file_text(r, options()));
  const toml::array* groups = file["calibration"]["isotropic"]["groups"].as_array();
  ASSERT_NE(groups, nullptr);
  ASSERT_EQ(groups->size(), 3U);
  for (std::size_t g = 0; g < 3; ++g) {
    const toml::table& t = *groups->at(g).as_table();
    const dcal::ResidualGroup& want = r.report.isotropic.groups[g];
    EXPECT_EQ(t["name"].value<std::string>(), want.name);
    EXPECT_EQ(t["residuals"].value<std::int64_t>(), want.residuals);
    EXPECT_EQ(t["sigma"].value<double>(), want.sigma);
    EXPECT_EQ(t["weight"].value<double>(), want.weight);
    EXPECT_EQ(t["estimated"].value<bool>(), true);
    // Relative noise of 1 % on every quantity.
    EXPECT_NEAR(want.sigma / 0.01, 1.0, 0.3) << want.name;
  }
  EXPECT_EQ(file["calibration"]["isotropic"]["reweighting_converged"].value<bool>(), true);
}

TEST(Recovery, QualityAndCrossValidation) {
  const auto& r = fit(1e-3, 1e-4);
  for (const char* q : {"C_star", "phi_r", "p_star"}) {
    const auto* iso = find_quality(r.report, "isotropic", "iso", q);
    ASSERT_NE(iso, nullptr) << q;
    EXPECT_EQ(iso->role, "fit");
    EXPECT_GT(iso->r_squared, 0.999) << q;
    // UNI and the deviatoric end states lie on the same laws (synthetic truth): the ISO fit
    // predicts them to about the noise.
    for (const char* mode : {"uni", "d2_end", "d3_end"}) {
      const auto* pred = find_quality(r.report, "isotropic", mode, q);
      ASSERT_NE(pred, nullptr) << mode;
      EXPECT_EQ(pred->role, "prediction");
      EXPECT_LT(pred->max_relative_error, 0.01) << mode << " " << q;
    }
  }
  const auto* d2 = find_quality(r.report, "isotropic", "d2_end", "p_star");
  EXPECT_EQ(d2->points, 6);
  const auto* s = find_quality(r.report, "anisotropy", "d2", "s");
  ASSERT_NE(s, nullptr);
  EXPECT_GT(s->r_squared, 0.99);
}

TEST(Recovery, ShearCurvesAndTheFormTheDataSupport) {
  const synthetic::Truth t;
  const auto& r = fit(1e-3, 1e-3);
  ASSERT_EQ(r.report.shear_fits.size(), 12u);
  for (const auto& sf : r.report.shear_fits) {
    const double x = sf.nu / t.iso.nu_c - 1.0;
    const double beta = sf.stress.value("beta");
    const double se = *sf.stress.std_errors[2];
    EXPECT_LE(std::abs(beta - t.beta_s(x)), 3.0 * se) << sf.test;
    EXPECT_LE(std::abs(sf.stress.value("y_max") - t.s_max(x)), 3.0 * *sf.stress.std_errors[0])
        << sf.test;
  }
  // beta_s falls linearly with x: linear beats constant, the (rising, x0 = 0) power law and the
  // exponential.
  EXPECT_EQ(r.parameters.form(dc::AnisotropyQuantity::kBetaS), dc::FormKind::kLinear);
  const auto& a = r.parameters.at("beta_s.a");
  const auto& b = r.parameters.at("beta_s.b");
  ASSERT_TRUE(a.std_error && b.std_error);
  EXPECT_LE(std::abs(a.value - 60.0), 3.0 * *a.std_error);
  EXPECT_LE(std::abs(b.value + 100.0), 3.0 * *b.std_error);
  int tried = 0;
  for (const auto& f : r.report.forms) {
    if (f.quantity == "beta_s") {
      ++tried;
      EXPECT_TRUE(f.fitted) << f.note;
    }
  }
  EXPECT_EQ(tried, 4);  // the other forms are kept in the report
}

// A shear curve whose fabric never moves determines neither beta_F nor F_max: it stays out of the
// form fits of both (named in left_out), and the others still give back the truth. The form fits
// weight each test by its standard error.
TEST(Recovery, UndeterminedShearFitsStayOutOfTheForms) {
  const synthetic::Truth t;
  demcal::records::RunRecord run = synthetic::make_run(1e-3, 1e-3, 7);
  const std::string flat = run.tests[2].name;  // d2 at nu = 0.68
  demcal::records::SeriesTable table;
  for (demcal::records::Series s : run.tests[2].series.columns()) {
    if (s.name == "F_signed") {
      std::fill(s.values.begin(), s.values.end(), 0.02);
    }
    table.add_series(std::move(s));
  }
  run.tests[2].series = std::move(table);
  const dcal::CalibrationResult r = dcal::calibrate(run, options());
  for (const std::string q : {"beta_F", "F_max"}) {
    bool seen = false;
    for (const auto& f : r.report.forms) {
      if (f.quantity == q) {
        seen = true;
        ASSERT_EQ(f.left_out.size(), 1U) << q << " " << dc::form_name(f.kind);
        EXPECT_EQ(f.left_out[0].rfind(flat + ": ", 0), 0U) << f.left_out[0];
        EXPECT_EQ(f.n, 11);
      }
    }
    EXPECT_TRUE(seen) << q;
  }
  for (const auto& f : r.report.forms) {
    if (f.quantity == "s_max") {
      EXPECT_TRUE(f.left_out.empty()) << "the stress of that test is fine";
    }
  }
  // F_max = 0.05 + 0.2 x: the chosen form within 3 % of it over the tested range.
  const auto m = r.parameters.coefficients();
  for (const double nu : {0.68, 0.73, 0.78}) {
    const double x = nu / t.iso.nu_c - 1.0;
    EXPECT_NEAR(dc::evaluate_form(m.aniso.F_max, x), t.f_max(x), 0.03 * t.f_max(x)) << nu;
  }
}
