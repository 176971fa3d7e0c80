// The shipped paper-scale data (data/, docs/reproduction.md): refitting the records with the
// default options must give the shipped parameter file back. The tolerance of each parameter is a
// tenth of its shipped standard error: a change to selection, weighting or fitting that moves a
// result by a noticeable fraction of its uncertainty fails here, while round-off between
// machines does not.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "demcal/constitutive/parameters.hpp"

namespace {

namespace fs = std::filesystem;
using demcal::constitutive::ModelParameters;
using demcal::constitutive::ReadParameterFile;

const fs::path kData = DEMCAL_SHIPPED_DATA_DIR;

TEST(ShippedData, RefitReproducesTheShippedParameterFile) {
  const fs::path records = kData / "paper.h5";
  const fs::path shipped = kData / "paper-parameters.toml";
  ASSERT_TRUE(fs::exists(records)) << records;
  ASSERT_TRUE(fs::exists(shipped)) << shipped;
  const fs::path out =
      fs::temp_directory_path() / ("demcal_refit_" + std::to_string(getpid()) + ".toml");
  const std::string cmd = std::string(DEMCAL_EXE) + " fit " + records.string() + " -o " +
                          out.string() + " > /dev/null 2>&1";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << cmd;

  const ModelParameters a = ReadParameterFile(shipped);
  const ModelParameters b = ReadParameterFile(out);
  fs::remove(out);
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

}  // namespace
