// The material-point driver: kinematics of the modes (docs/theory.md, "Cell, strains and modes"),
// the volumetric / deviatoric decomposition, the anisotropy against closed forms and an independent
// RK4, reversal, symmetry, the jamming limit, and the CSV output.
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "demcal/constitutive/driver.hpp"
#include "demcal/constitutive/forms.hpp"
#include "demcal/constitutive/laws.hpp"
#include "demcal/constitutive/parameters.hpp"
#include "rk4.hpp"

namespace dc = demcal::constitutive;

namespace {

dc::Prediction drive(const std::vector<dc::StrainSegment>& path, double nu0 = 0.75,
                     const dc::ModelParameters& mp = {}, double increment = 1e-3) {
  dc::DriverOptions opt;
  opt.nu0 = nu0;
  opt.max_strain_increment = increment;
  return dc::predict(mp, path, opt);
}

}  // namespace

TEST(Driver, ModeVectorsAndInvariants) {
  EXPECT_EQ(dc::mode_direction(dc::Mode::kIso), (dc::Vector3{1, 1, 1}));
  EXPECT_EQ(dc::mode_direction(dc::Mode::kUni), (dc::Vector3{0, 0, 1}));
  EXPECT_EQ(dc::mode_direction(dc::Mode::kD2), (dc::Vector3{-1, 0, 1}));
  EXPECT_EQ(dc::mode_direction(dc::Mode::kD3), (dc::Vector3{-0.5, -0.5, 1}));
  // docs/theory.md, "Cell, strains and modes": eps_dev = 0, e, sqrt(3) e, 3/2 e for magnitude e.
  EXPECT_EQ(dc::deviatoric_norm(dc::mode_direction(dc::Mode::kIso)), 0.0);
  EXPECT_DOUBLE_EQ(dc::deviatoric_norm(dc::mode_direction(dc::Mode::kUni)), 1.0);
  EXPECT_DOUBLE_EQ(dc::deviatoric_norm(dc::mode_direction(dc::Mode::kD2)), std::sqrt(3.0));
  EXPECT_DOUBLE_EQ(dc::deviatoric_norm(dc::mode_direction(dc::Mode::kD3)), 1.5);
  EXPECT_EQ(dc::volumetric_rate(dc::mode_direction(dc::Mode::kIso)), -3.0);
  EXPECT_EQ(dc::volumetric_rate(dc::mode_direction(dc::Mode::kD2)), 0.0);
  EXPECT_EQ(dc::parse_mode("UNI"), dc::Mode::kUni);
  EXPECT_EQ(dc::parse_mode("d3"), dc::Mode::kD3);
  EXPECT_FALSE(dc::parse_mode("d4").has_value());
}

TEST(Driver, IsoHasNoAnisotropyAndFollowsExpOfStrain) {
  const auto pred = drive({{dc::mode_direction(dc::Mode::kIso), 0.05, "iso"}}, 0.673);
  ASSERT_EQ(pred.samples.size(), 51u);
  const dc::ModelParameters mp;
  const auto m = mp.coefficients();
  for (const auto& p : pred.samples) {
    EXPECT_EQ(p.s, 0.0);
    EXPECT_EQ(p.F_d, 0.0);
    EXPECT_EQ(p.sigma_dev_star, 0.0);
    EXPECT_NEAR(p.eps_dev, 0.0, 1e-15);
    EXPECT_DOUBLE_EQ(p.eps[0], p.eps[2]);
    EXPECT_NEAR(p.nu, 0.673 * std::exp(-p.eps_v), 1e-15);
    EXPECT_DOUBLE_EQ(p.p_star, dc::pressure(p.nu, m.iso));
    EXPECT_DOUBLE_EQ(p.C_star, dc::corrected_coordination(p.nu, m.iso));
  }
  // Python: 0.673*math.exp(3*0.05)
  EXPECT_NEAR(pred.samples.back().nu, 0.7819144453561345, 1e-14);
  EXPECT_NEAR(pred.samples.back().eps_v, -0.15, 1e-14);
}

TEST(Driver, D2AndD3ConserveVolume) {
  for (const auto mode : {dc::Mode::kD2, dc::Mode::kD3}) {
    const auto pred =
        drive({{dc::mode_direction(mode), 0.2, ""}, {dc::mode_direction(mode), -0.3, ""}});
    for (const auto& p : pred.samples) {
      EXPECT_EQ(p.nu, 0.75);
      EXPECT_EQ(p.eps_v, 0.0);
    }
  }
}

TEST(Driver, D2MatchesClosedFormAndIndependentValues) {
  const auto pred = drive({{dc::mode_direction(dc::Mode::kD2), 0.1, "d2"}});
  ASSERT_EQ(pred.samples.size(), 101u);
  const auto& last = pred.samples.back();
  // D2 (-1,0,1), compression positive: eps = (+e, 0, -e).
  EXPECT_NEAR(last.eps[0], 0.1, 1e-15);
  EXPECT_EQ(last.eps[1], 0.0);
  EXPECT_NEAR(last.eps[2], -0.1, 1e-15);
  // Python: math.sqrt(3)*0.1, 0.25*(1-math.exp(-15*ed)), 0.05*(1-math.exp(-10*ed))
  EXPECT_NEAR(last.eps_dev, 0.17320508075688773, 1e-14);
  EXPECT_NEAR(last.eps_dev_signed, 0.17320508075688773, 1e-14);
  EXPECT_NEAR(last.s, 0.23139584939727414, 1e-13);
  EXPECT_NEAR(last.F_d, 0.041153939684111795, 1e-13);
  EXPECT_NEAR(last.sigma_dev_star, last.s * last.p_star, 1e-16);
  for (const auto& p : pred.samples) {
    EXPECT_NEAR(p.s, dc::saturation_closed_form(p.eps_dev, 0.0, 15.0, 0.25), 1e-13);
  }
}

TEST(Driver, D3AndD2GiveTheSameStressRatioAtEqualDeviatoricStrain) {
  const auto d2 = drive({dc::segment_by_deviatoric_strain(dc::mode_direction(dc::Mode::kD2), 0.3)});
  const auto d3 = drive({dc::segment_by_deviatoric_strain(dc::mode_direction(dc::Mode::kD3), 0.3)});
  EXPECT_NEAR(d2.samples.back().eps_dev, 0.3, 1e-14);
  EXPECT_NEAR(d3.samples.back().eps_dev, 0.3, 1e-14);
  EXPECT_NEAR(d2.samples.back().s, d3.samples.back().s, 1e-13);
}

TEST(Driver, UniFollowsExpOfStrainAndMatchesRk4WithNuDependentForms) {
  dc::ModelParameters mp;
  mp.set_form(dc::AnisotropyQuantity::kBetaS, dc::FormKind::kLinear, std::vector{25.0, -30.0});
  mp.set_form(dc::AnisotropyQuantity::kSMax, dc::FormKind::kPower, std::vector{0.2, -0.3, 0.02});
  const double nu0 = 0.673;
  const auto seg = dc::segment_to_volume_fraction(dc::mode_direction(dc::Mode::kUni), nu0, 0.82);
  // Python: math.log(0.82/0.673)
  EXPECT_NEAR(seg.magnitude, 0.1975590106135709, 1e-15);
  const auto pred = drive({seg}, nu0, mp, 1e-4);
  for (const auto& p : pred.samples) {
    EXPECT_EQ(p.eps[0], 0.0);
    EXPECT_EQ(p.eps[1], 0.0);
    const double e = -p.eps[2];  // compression along z shortens z
    EXPECT_NEAR(p.nu, nu0 * std::exp(e), 1e-14);
    EXPECT_NEAR(p.eps_dev, e, 1e-14);
  }
  EXPECT_NEAR(pred.samples.back().nu, 0.82, 1e-12);

  // Independent RK4 of ds/de = beta_s(x(e)) (s_max(x(e)) - s), x(e) = nu0 exp(e) / nu_c - 1.
  const double nu_c = 0.665;
  const auto beta = [&](double e) { return 25.0 - 30.0 * (nu0 * std::exp(e) / nu_c - 1.0); };
  const auto smax = [&](double e) {
    return 0.2 * std::pow(nu0 * std::exp(e) / nu_c - 1.0 + 0.02, -0.3);
  };
  const auto g = [&](double e, double s) { return beta(e) * (smax(e) - s); };
  const int steps = static_cast<int>(pred.samples.size()) - 1;  // driver steps
  const int sub = 10;                                           // RK4 steps per driver step
  const double h = seg.magnitude / (steps * sub);
  double s = 0.0;
  for (int i = 0; i < steps * sub; ++i) {
    const double e = i * h;
    s = rk4_step(g, e, s, h);
    if ((i + 1) % sub == 0) {
      const auto& p = pred.samples[static_cast<std::size_t>((i + 1) / sub)];
      ASSERT_NEAR(-p.eps[2], e + h, 1e-12);
      EXPECT_NEAR(p.s, s, 2e-7) << "e = " << e + h;
    }
  }
  EXPECT_GT(pred.samples.back().s, 0.1);
}

TEST(Driver, UniIsIsoPlusD3LikeDeviatoricPart) {
  // UNI(e) = ISO(e/3) + D3(2e/3): same strains, same nu, and with constant forms the same s.
  const double e = 0.15;
  const auto uni = drive({{dc::mode_direction(dc::Mode::kUni), e, ""}}, 0.673);
  const auto split = drive({{dc::mode_direction(dc::Mode::kIso), e / 3, ""},
                            {dc::mode_direction(dc::Mode::kD3), 2 * e / 3, ""}},
                           0.673);
  const auto& a = uni.samples.back();
  const auto& b = split.samples.back();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(a.eps[i], b.eps[i], 1e-14);
  EXPECT_NEAR(a.nu, b.nu, 1e-14);
  EXPECT_NEAR(a.eps_dev, b.eps_dev, 1e-14);
  EXPECT_NEAR(a.s, b.s, 1e-12);
  EXPECT_NEAR(a.p_star, b.p_star, 1e-14);
  // UNI's deviatoric part is coaxial with D3.
  EXPECT_LT(uni.max_off_axis_fraction, 1e-14);
  EXPECT_LT(split.max_off_axis_fraction, 1e-14);
  EXPECT_LT(drive({{dc::mode_direction(dc::Mode::kD3), -0.2, ""}}).max_off_axis_fraction, 1e-14);
  // D2 after D3 is 30 degrees off axis in the deviatoric plane: sin(30 deg) = 0.5.
  const auto mixed = drive(
      {{dc::mode_direction(dc::Mode::kD3), 0.1, ""}, {dc::mode_direction(dc::Mode::kD2), 0.1, ""}});
  EXPECT_NEAR(mixed.max_off_axis_fraction, 0.5, 1e-12);
}

TEST(Driver, ReversalDrivesTowardMinusSMax) {
  const auto d = dc::mode_direction(dc::Mode::kD2);
  const auto pred =
      drive({dc::segment_by_deviatoric_strain(d, 0.3), dc::segment_by_deviatoric_strain(d, -0.6)});
  const auto& turn = pred.samples[static_cast<std::size_t>(std::ceil(0.3 / std::sqrt(3.0) / 1e-3))];
  const double s1 = dc::saturation_closed_form(0.3, 0.0, 15.0, 0.25);
  EXPECT_NEAR(turn.s, s1, 1e-12);
  const auto& last = pred.samples.back();
  EXPECT_NEAR(last.eps_dev_signed, -0.3, 1e-12);
  EXPECT_NEAR(last.eps_dev, 0.3, 1e-12);  // eq. 7 of the total strain is unsigned
  EXPECT_NEAR(last.s, -0.25 + (s1 + 0.25) * std::exp(-15.0 * 0.6), 1e-12);
  EXPECT_LT(last.s, -0.24);
  // s decreases monotonically after the turn and crosses zero.
  for (std::size_t i = turn.step + 1; i < pred.samples.size(); ++i) {
    EXPECT_LT(pred.samples[i].s, pred.samples[i - 1].s);
  }
  EXPECT_GT(last.sigma_dev_star, 0.0);  // eq. 6 is unsigned
}

TEST(Driver, SignFlippedD2GivesMinusS) {
  dc::DriverOptions opt;
  opt.nu0 = 0.75;
  opt.reference_direction = dc::mode_direction(dc::Mode::kD2);
  const dc::ModelParameters mp;
  const auto d = dc::mode_direction(dc::Mode::kD2);
  const std::vector<dc::StrainSegment> plus = {{d, 0.1, ""}, {d, -0.05, ""}};
  const std::vector<dc::StrainSegment> minus = {{d, -0.1, ""}, {d, 0.05, ""}};
  const auto a = dc::predict(mp, plus, opt);
  const auto b = dc::predict(mp, minus, opt);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t i = 0; i < a.samples.size(); ++i) {
    EXPECT_EQ(a.samples[i].s, -b.samples[i].s);
    EXPECT_EQ(a.samples[i].F_d, -b.samples[i].F_d);
    EXPECT_EQ(a.samples[i].eps_dev_signed, -b.samples[i].eps_dev_signed);
    EXPECT_EQ(a.samples[i].p_star, b.samples[i].p_star);
  }
  EXPECT_GT(a.samples[100].s, 0.0);
  // Without a reference direction the first deviatoric loading defines it: s > 0 either way.
  const auto c = drive(minus);
  EXPECT_NEAR(c.samples[100].s, a.samples[100].s, 1e-15);
  const dc::Vector3 flipped = {1.0, 0.0, -1.0};
  const auto f = drive({{flipped, 0.1, ""}});
  EXPECT_NEAR(f.samples.back().s, a.samples[100].s, 1e-15);
}

TEST(Driver, BelowJammingNoStressNoAnisotropy) {
  // Shear at nu = 0.74, then isotropic decompression through jamming (nu_c = 0.665) to 0.64 and
  // back: s and F_d vanish below jamming and restart from zero.
  const auto iso = dc::mode_direction(dc::Mode::kIso);
  const auto pred = drive({{dc::mode_direction(dc::Mode::kD2), 0.1, ""},
                           dc::segment_to_volume_fraction(iso, 0.74, 0.64),
                           dc::segment_to_volume_fraction(iso, 0.64, 0.70),
                           {dc::mode_direction(dc::Mode::kD2), 0.01, ""}},
                          0.74);
  bool saw_unjammed = false;
  for (const auto& p : pred.samples) {
    if (p.nu <= 0.665) {
      saw_unjammed = true;
      EXPECT_EQ(p.p_star, 0.0);
      EXPECT_EQ(p.C_star, 0.0);
      EXPECT_EQ(p.phi_r, 1.0);
      EXPECT_EQ(p.s, 0.0);
      EXPECT_EQ(p.F_d, 0.0);
    }
  }
  EXPECT_TRUE(saw_unjammed);
  const auto& last = pred.samples.back();
  EXPECT_NEAR(last.nu, 0.70, 1e-12);
  // Restarted from zero: the last D2 segment of eps_dev sqrt(3)*0.01 alone.
  EXPECT_NEAR(last.s, dc::saturation_closed_form(std::sqrt(3.0) * 0.01, 0.0, 15.0, 0.25), 1e-12);
}

TEST(Driver, InitialAnisotropyAndStepCount) {
  dc::DriverOptions opt;
  opt.nu0 = 0.75;
  opt.s0 = 0.1;
  opt.F0 = -0.02;
  const std::vector<dc::StrainSegment> path = {{dc::mode_direction(dc::Mode::kD3), 0.0105, ""}};
  const auto pred = dc::predict(dc::ModelParameters{}, path, opt);
  EXPECT_EQ(pred.samples.size(), 12u);  // ceil(0.0105 / 1e-3) = 11 steps
  EXPECT_EQ(pred.samples.front().s, 0.1);
  EXPECT_EQ(pred.samples.front().F_d, -0.02);
  EXPECT_NEAR(pred.samples.back().s, dc::saturation_closed_form(1.5 * 0.0105, 0.1, 15.0, 0.25),
              1e-14);
}

TEST(Driver, InvalidInputsAreRejectedWithNames) {
  const std::vector<dc::StrainSegment> path = {{dc::mode_direction(dc::Mode::kD2), 0.1, ""}};
  dc::DriverOptions opt;
  std::string error;
  opt.nu0 = 1.2;
  EXPECT_FALSE(opt.is_valid(&error));
  EXPECT_NE(error.find("nu0"), std::string::npos);
  EXPECT_THROW((void)dc::predict(dc::ModelParameters{}, path, opt), std::invalid_argument);
  opt = {};
  opt.max_strain_increment = 0.0;
  EXPECT_FALSE(opt.is_valid(&error));
  EXPECT_NE(error.find("max_strain_increment"), std::string::npos);
  opt = {};
  opt.reference_direction = {1.0, 1.0, 1.0};
  EXPECT_FALSE(opt.is_valid(&error));
  EXPECT_NE(error.find("reference_direction"), std::string::npos);
  dc::ModelParameters bad;
  bad.set_value("alpha", -1.0);
  try {
    (void)dc::predict(bad, path, dc::DriverOptions{});
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("alpha"), std::string::npos);
  }
  EXPECT_THROW((void)dc::segment_to_volume_fraction(dc::mode_direction(dc::Mode::kD2), 0.7, 0.8),
               std::invalid_argument);
  EXPECT_THROW((void)dc::segment_by_deviatoric_strain(dc::mode_direction(dc::Mode::kIso), 0.1),
               std::invalid_argument);
}

TEST(Driver, CsvHasHeaderAndOneRowPerSample) {
  const auto pred = drive({{dc::mode_direction(dc::Mode::kUni), 0.01, ""}});
  std::ostringstream os;
  dc::write_csv(os, pred);
  std::istringstream in(os.str());
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line,
            "step,segment,nu,eps_xx,eps_yy,eps_zz,eps_v,eps_dev,eps_dev_signed,p_star,"
            "sigma_dev_star,s,C_star,phi_r,C,F_d,nu_c");
  std::size_t rows = 0;
  std::string last;
  while (std::getline(in, line)) {
    ++rows;
    last = line;
  }
  EXPECT_EQ(rows, pred.samples.size());
  // The last row parses back to the sample (shortest round-trip formatting).
  std::istringstream row(last);
  std::vector<double> v;
  std::string cell;
  while (std::getline(row, cell, ',')) v.push_back(std::stod(cell));
  ASSERT_EQ(v.size(), 17u);
  EXPECT_EQ(v[2], pred.samples.back().nu);
  EXPECT_EQ(v[5], pred.samples.back().eps[2]);
  EXPECT_EQ(v[11], pred.samples.back().s);
  EXPECT_EQ(v[16], pred.samples.back().nu_c);
}

TEST(Driver, RejectsPathsBeyondFullPacking) {
  try {
    (void)drive({{dc::mode_direction(dc::Mode::kIso), 0.2, "too far"}}, 0.8);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("too far"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(">= 1"), std::string::npos) << e.what();
  }
}

// nu_c as a state variable: with the constant law the driver is the constant-nu_c model; with
// the evolving law an ISO compression follows the closed form of the law, the isotropic laws use
// the moving nu_c, and --nu-c0 (DriverOptions::nu_c0) starts it elsewhere.
TEST(Driver, JammingDensityFollowsItsLaw) {
  dc::ModelParameters constant;
  dc::DriverOptions opt;
  opt.nu0 = 0.673;
  const std::vector<dc::StrainSegment> iso = {
      dc::segment_to_volume_fraction(dc::mode_direction(dc::Mode::kIso), 0.673, 0.80, "load")};
  const dc::Prediction a = dc::predict(constant, iso, opt);
  for (const auto& p : a.samples) {
    EXPECT_EQ(p.nu_c, constant.value("nu_c"));
  }

  dc::ModelParameters evolving;
  const std::vector<double> law = {0.667, 0.6672, 8.0, 11.0, 0.6615, 0.008, 20.0};
  evolving.set_jamming_law(dc::JammingLaw::kEvolving, law);
  ASSERT_TRUE(evolving.is_valid(nullptr));
  const dc::Prediction b = dc::predict(evolving, iso, opt);
  const double n0 = evolving.value("nu_c");
  for (const auto& p : b.samples) {
    const double e = -p.eps_v;  // |eps_v| along the compression
    EXPECT_NEAR(p.nu_c, law[0] + (n0 - law[0]) * std::exp(-law[2] * e), 1e-13) << p.step;
    dc::IsotropicCoefficients<double> c = evolving.coefficients().iso;
    c.nu_c = p.nu_c;
    EXPECT_DOUBLE_EQ(p.p_star, dc::pressure(p.nu, c)) << p.step;
  }
  EXPECT_GT(b.samples.back().nu_c, n0 + 0.7 * (law[0] - n0));

  // D2 at constant volume from a decompression state: towards the shear target, rate beta_d.
  opt.nu0 = 0.70;
  opt.nu_c0 = 0.6642;
  const std::vector<dc::StrainSegment> d2 = {
      dc::segment_by_deviatoric_strain(dc::mode_direction(dc::Mode::kD2), 0.3, "shear")};
  const dc::Prediction s = dc::predict(evolving, d2, opt);
  const double target = dc::jamming_shear_target(0.70, evolving.coefficients().jamming);
  EXPECT_EQ(s.samples.front().nu_c, 0.6642);
  for (const auto& p : s.samples) {
    EXPECT_NEAR(p.nu_c, target + (0.6642 - target) * std::exp(-law[3] * p.eps_dev), 1e-13);
  }
  opt.nu_c0 = 1.5;
  EXPECT_THROW((void)dc::predict(evolving, d2, opt), std::invalid_argument);
}
