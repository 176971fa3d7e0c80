// The shipped paper-scale data (data/, docs/reproduction.md): refitting the records with the
// default options must give the shipped parameter file back. The tolerance of each parameter is a
// tenth of its shipped standard error: a change to selection, weighting or fitting that moves a
// result by a noticeable fraction of its uncertainty fails here, while round-off between
// machines does not. Beside it, a held-out check that does not compare the fit with itself: the
// UNI test, which the default fit does not use, predicted by the shipped parameters.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "demcal/constitutive/driver.hpp"
#include "demcal/constitutive/parameters.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "scratch_dir.hpp"

namespace {

namespace fs = std::filesystem;
using demcal::constitutive::ModelParameters;
using demcal::constitutive::read_parameter_file;

const fs::path kData = DEMCAL_SHIPPED_DATA_DIR;

TEST(ShippedData, RefitReproducesTheShippedParameterFile) {
  const fs::path records = kData / "paper.h5";
  const fs::path shipped = kData / "paper-parameters.toml";
  ASSERT_TRUE(fs::exists(records)) << records;
  ASSERT_TRUE(fs::exists(shipped)) << shipped;
  const demcal::test_support::ScratchDir dir("demcal_refit");
  const fs::path out = dir / "refit.toml";
  const std::string cmd = std::string(DEMCAL_EXE) + " fit " + records.string() + " -o " +
                          out.string() + " > /dev/null 2>&1";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << cmd;

  const ModelParameters a = read_parameter_file(shipped);
  const ModelParameters b = read_parameter_file(out);
  ASSERT_EQ(a.size(), b.size());
  int compared = 0;
  for (std::size_t i = 0; i < a.parameters().size(); ++i) {
    const auto& p = a.parameters()[i];
    const auto& q = b.parameters()[i];
    ASSERT_EQ(p.name, q.name);
    EXPECT_EQ(p.fixed, q.fixed) << p.name;
    if (p.fixed) {
      EXPECT_EQ(p.value, q.value) << p.name;
      continue;
    }
    ASSERT_TRUE(p.std_error.has_value()) << p.name << " has no standard error in " << shipped;
    const double tol = std::max(0.1 * *p.std_error, 1e-9 * std::abs(p.value));
    EXPECT_NEAR(q.value, p.value, tol) << p.name;
    ++compared;
  }
  EXPECT_GE(compared, 7);  // C1, alpha, nu_c, phi_c, phi_v, p0, gamma_p at least
}

// The shipped parameters along the UNI path of the run (from its first state to its largest
// volume fraction and back, as `demcal predict --path uni --reverse`), against the DEM UNI p* over
// nu > 0.68 (above the states nearest jamming, where p* is small), RMS relative error on loading
// and unloading apart. The default fit uses the ISO test (and D2/D3 for the jamming law), never
// UNI, so this is a prediction; the bar is the 2 % RMS. The DEM itself collapses (UNI
// loading against ISO compression: 0.33 % RMS, docs/reproduction.md).
TEST(ShippedData, ShippedParametersPredictTheHeldOutUniTest) {
  namespace dc = demcal::constitutive;
  const demcal::records::RunRecord run = demcal::records::read_run((kData / "paper.h5").string());
  const auto uni = std::find_if(run.tests.begin(), run.tests.end(), [](const auto& t) {
    return t.mode == demcal::records::Mode::kUni;
  });
  ASSERT_NE(uni, run.tests.end());
  const auto& nu = uni->series.at("nu").values;
  const auto& stage = uni->series.at("stage").values;
  const auto& p = uni->series.at("p_star").values;
  double nu_top = 0.0;
  for (std::size_t i = 0; i < nu.size(); ++i) {
    if (stage[i] == 0.0) {
      nu_top = std::max(nu_top, nu[i]);
    }
  }
  const ModelParameters params = read_parameter_file(kData / "paper-parameters.toml");
  const dc::Vector3 dir = dc::mode_direction(dc::Mode::kUni);
  const std::vector<dc::StrainSegment> path = {
      dc::segment_to_volume_fraction(dir, nu.front(), nu_top, "load"),
      dc::segment_to_volume_fraction(dir, nu_top, nu.front(), "unload")};
  dc::DriverOptions opt;
  opt.nu0 = nu.front();
  opt.reference_direction = dir;
  opt.max_strain_increment = 1e-4;
  const dc::Prediction pred = dc::predict(params, path, opt);
  std::array<std::vector<std::pair<double, double>>, 2> model;  // per segment: (nu, p*)
  for (const auto& smp : pred.samples) {
    model[smp.segment <= 0 ? 0 : 1].emplace_back(smp.nu, smp.p_star);
  }
  for (int branch = 0; branch < 2; ++branch) {
    auto& m = model[static_cast<std::size_t>(branch)];
    std::sort(m.begin(), m.end());
    double sum2 = 0.0;
    int n = 0;
    for (std::size_t i = 0; i < nu.size(); ++i) {
      if (stage[i] != branch || !(nu[i] > 0.68) || nu[i] > nu_top) {
        continue;
      }
      const auto hi = std::lower_bound(m.begin(), m.end(), std::make_pair(nu[i], -1e300));
      ASSERT_TRUE(hi != m.begin() && hi != m.end()) << "nu " << nu[i] << " outside the model path";
      const auto lo = hi - 1;
      const double w = (nu[i] - lo->first) / (hi->first - lo->first);
      const double e = (lo->second + w * (hi->second - lo->second)) / p[i] - 1.0;
      sum2 += e * e;
      ++n;
    }
    ASSERT_GT(n, 30) << (branch == 0 ? "loading" : "unloading");
    EXPECT_LT(std::sqrt(sum2 / n), 0.02)
        << (branch == 0 ? "loading" : "unloading") << ", " << n << " states";
  }
}

}  // namespace
