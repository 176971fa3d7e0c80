#pragma once
// Synthetic records whose anisotropy coefficients follow any given functions of
// x = nu / nu_c - 1 (synthetic.hpp fixes them): the ISO and UNI tests of synthetic::make_run and
// D2/D3 shear curves of the saturation law at the given volume fractions.
#include <array>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "synthetic.hpp"

namespace shear_laws {

struct Laws {
  std::function<double(double)> beta_s = [](double x) { return 60.0 - 100.0 * x; };
  std::function<double(double)> s_max = [](double) { return 0.3; };
  std::function<double(double)> beta_F = [](double) { return 20.0; };
  std::function<double(double)> F_max = [](double x) { return 0.05 + 0.2 * x; };
};

// A D2 or D3 curve at nu: two relaxation rows, then `rows` rows of shear up to eps_dev = 0.3.
inline demcal::records::TestRecord curve(synthetic::Generator& g, const synthetic::Truth& t,
                                         const Laws& laws, synthetic::Mode mode, double nu,
                                         int rows) {
  std::array<char, 32> name{};
  std::snprintf(name.data(), name.size(), "%s_nu%.3f",
                std::string(demcal::records::to_string(mode)).c_str(), nu);
  demcal::records::TestRecord test = synthetic::make_test(name.data(), mode);
  const double x = nu / t.iso.nu_c - 1.0;
  const double s0 = 0.01;
  const double F0 = -0.005;
  test.series.append_row(g.state_row(t, 0, nu, 0.0, g.abs(s0), g.abs(F0), 0.0));
  test.series.append_row(g.state_row(t, 0, nu, 0.0, g.abs(s0), g.abs(F0), 0.0));
  for (int i = 1; i <= rows; ++i) {
    const double e = 0.3 * i / rows;
    const double s = synthetic::dc::saturation_closed_form(e, s0, laws.beta_s(x), laws.s_max(x));
    const double F = synthetic::dc::saturation_closed_form(e, F0, laws.beta_F(x), laws.F_max(x));
    test.series.append_row(g.state_row(t, 1, nu, e, g.abs(s), g.abs(F), 1.0));
  }
  return test;
}

// ISO (fit) and UNI (prediction) as synthetic::make_run, D2 and D3 at each of `nus`.
inline demcal::records::RunRecord make_run(double rel_noise, double abs_noise, unsigned seed,
                                           const Laws& laws, const std::vector<double>& nus,
                                           const synthetic::Truth& t = synthetic::Truth{}) {
  synthetic::Generator g(rel_noise, abs_noise, seed);
  demcal::records::RunRecord run;
  run.seed = 42;
  run.demcal_version = "synthetic";
  run.tests.push_back(g.volumetric(t, synthetic::Mode::kIso, 0.655, 0.82, 0.64, 60));
  run.tests.push_back(g.volumetric(t, synthetic::Mode::kUni, 0.672, 0.80, 0.67, 30));
  for (const double nu : nus) {
    run.tests.push_back(curve(g, t, laws, synthetic::Mode::kD2, nu, 30));
    run.tests.push_back(curve(g, t, laws, synthetic::Mode::kD3, nu, 30));
  }
  return run;
}

}  // namespace shear_laws
