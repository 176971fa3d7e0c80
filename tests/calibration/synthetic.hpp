#pragma once
// Synthetic run records generated from known parameters of the constitutive laws, with seeded
// Gaussian noise: the isotropic laws along ISO and UNI (compression then decompression, through
// jamming) and the saturation laws along D2/D3 shear curves, with the standard column names of
// `demcal simulate`.
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "demcal/constitutive/laws.hpp"
#include "demcal/records/record.hpp"

namespace synthetic {

using demcal::records::Mode;

namespace dc = demcal::constitutive;

struct Truth {
  dc::IsotropicCoefficients<double> iso{6.0, 8.164, 0.57, 0.665, 0.13, 15.0, 0.039, 0.011};
  // beta_s = 60 - 100 x (linear, positive up to nu = 1), s_max = 0.3 (constant), beta_F = 20, F_max
  // = 0.05 + 0.2 x.
  double beta_s(double x) const { return 60.0 - 100.0 * x; }
  double s_max(double) const { return 0.3; }
  double beta_f(double) const { return 20.0; }
  double f_max(double x) const { return 0.05 + 0.2 * x; }
};

inline const std::vector<std::string>& columns() {
  static const std::vector<std::string> kC = {
      "stage",    "nu",       "eps_dev",         "C_star",        "phi_r",      "p_star",
      "s_signed", "F_signed", "inertial_number", "kinetic_ratio", "strain_rate"};
  return kC;
}

inline demcal::records::TestRecord make_test(const std::string& name, Mode mode) {
  demcal::records::TestRecord t;
  t.name = name;
  t.mode = mode;
  t.complete = true;
  for (const auto& c : columns()) {
    t.series.add_column(c, "1");
  }
  return t;
}

// Standard deviations of the noise: relative on each isotropic quantity (y (1 + sd n)), absolute
// on the stress ratio and the fabric anisotropy.
struct Noise {
  double C_star = 0.0;
  double phi_r = 0.0;
  double p_star = 0.0;
  double shear = 0.0;
};

class Generator {
 public:
  Generator(double rel_noise, double abs_noise, unsigned seed)
      : Generator(Noise{rel_noise, rel_noise, rel_noise, abs_noise}, seed) {}
  Generator(const Noise& noise, unsigned seed) : noise_(noise), rng_(seed) {}

  double rel(double y, double sd) { return y * (1.0 + sd * n_(rng_)); }
  double abs(double y) { return y + noise_.shear * n_(rng_); }

  // A row of an isotropic-like state at nu (noise relative on C*, phi_r, p*).
  std::vector<double> state_row(const Truth& t, int stage, double nu, double eps_dev, double s,
                                double F, double rate) {
    const auto st = dc::evaluate_isotropic(nu, t.iso);
    const bool jammed = nu > t.iso.nu_c;
    return {static_cast<double>(stage),
            nu,
            eps_dev,
            jammed ? rel(st.C_star, noise_.C_star) : 0.0,
            jammed ? rel(st.phi_r, noise_.phi_r) : 1.0,
            jammed ? rel(st.p_star, noise_.p_star) : 0.0,
            s,
            F,
            1e-4,
            1e-4,
            rate};
  }

  // ISO or UNI: compress from nu_lo to nu_hi (stage 0), decompress to nu_end (stage 1).
  demcal::records::TestRecord volumetric(const Truth& t, Mode mode, double nu_lo, double nu_hi,
                                         double nu_end, int rows) {
    auto test = make_test(std::string(demcal::records::to_string(mode)), mode);
    for (int i = 0; i < rows; ++i) {
      const double nu = nu_lo + (nu_hi - nu_lo) * i / (rows - 1);
      test.series.append_row(state_row(t, 0, nu, 0.0, 0.0, 0.0, 1.0));
    }
    for (int i = 1; i < rows; ++i) {
      const double nu = nu_hi + (nu_end - nu_hi) * i / (rows - 1);
      test.series.append_row(state_row(t, 1, nu, 0.0, 0.0, 0.0, 1.0));
    }
    return test;
  }

  // D2 or D3 at nu: two relaxation rows (stage 0), then shear to eps_dev_max (stage 1).
  demcal::records::TestRecord shear(const Truth& t, Mode mode, double nu, double eps_dev_max,
                                    int rows) {
    char name[32];
    std::snprintf(name, sizeof name, "%s_nu%.3f",
                  std::string(demcal::records::to_string(mode)).c_str(), nu);
    auto test = make_test(name, mode);
    const double x = nu / t.iso.nu_c - 1.0;
    const double s0 = 0.01, F0 = -0.005;
    for (int i = 0; i < 2; ++i) {
      test.series.append_row(state_row(t, 0, nu, 0.0, abs(s0), abs(F0), 0.0));
    }
    for (int i = 1; i <= rows; ++i) {
      const double e = eps_dev_max * i / rows;
      const double s = dc::saturation_closed_form(e, s0, t.beta_s(x), t.s_max(x));
      const double F = dc::saturation_closed_form(e, F0, t.beta_f(x), t.f_max(x));
      test.series.append_row(state_row(t, 1, nu, e, abs(s), abs(F), 1.0));
    }
    return test;
  }

 private:
  Noise noise_;
  std::mt19937 rng_;
  std::normal_distribution<double> n_{0.0, 1.0};
};

// ISO (fit), UNI (prediction) and D2/D3 at six volume fractions.
inline demcal::records::RunRecord make_run(const Noise& noise, unsigned seed,
                                           const Truth& t = Truth{}) {
  Generator g(noise, seed);
  demcal::records::RunRecord run;
  run.seed = 42;
  run.demcal_version = "synthetic";
  run.tests.push_back(g.volumetric(t, Mode::kIso, 0.655, 0.82, 0.64, 60));
  run.tests.push_back(g.volumetric(t, Mode::kUni, 0.672, 0.80, 0.67, 30));
  for (const double nu : {0.68, 0.70, 0.72, 0.74, 0.76, 0.78}) {
    run.tests.push_back(g.shear(t, Mode::kD2, nu, 0.3, 30));
    run.tests.push_back(g.shear(t, Mode::kD3, nu, 0.3, 30));
  }
  return run;
}

inline demcal::records::RunRecord make_run(double rel_noise, double abs_noise, unsigned seed,
                                           const Truth& t = Truth{}) {
  return make_run(Noise{rel_noise, rel_noise, rel_noise, abs_noise}, seed, t);
}

}  // namespace synthetic
