// The manifest of a LAMMPS export (run/lammps_manifest.hpp): what write_manifest() writes,
// read_manifest() reads back, and every value of another type, name or format is refused naming
// the file and the key.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "demcal/run/config_error.hpp"
#include "demcal/run/lammps_manifest.hpp"
#include "helpers.hpp"

namespace demcal::run::lammps {
namespace {

using run::testing::Scratch;
namespace fs = std::filesystem;

Manifest two_tests() {
  Manifest m;
  m.particles = 250;
  m.dt = 1.0 / 3.0 * 1e-6;
  m.sample_thinning = 2;
  TestEntry prepare{"prepare", "in.prepare.lammps", "log.prepare.lammps", "gas.data", {}};
  prepare.stages.push_back({"strain", "prepare.stage1.dump", 12345, 500, {"nu0.700"}, {6789}});
  prepare.stages.push_back({"relax", "prepare.stage2.dump", 5000, 500, {}, {}});
  prepare.stages.push_back({"snapshot", "prepared.snap.dump", 0, 0, {}, {}});
  TestEntry iso{"iso", "in.iso.lammps", "log.iso.lammps", "prepared.data", {}};
  iso.stages.push_back({"strain", "iso.stage1.dump", 99, 1, {}, {}});
  m.tests = {prepare, iso};
  return m;
}

std::string read(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

TEST(LammpsManifest, ReadsBackWhatIsWritten) {
  const Scratch scratch;
  const fs::path dir = scratch.path("");
  const Manifest m = two_tests();
  write_manifest(m, dir);
  const Manifest r = read_manifest(dir);
  EXPECT_EQ(r.path, (dir / kManifestFile).string());
  EXPECT_EQ(r.particles, 250);
  EXPECT_EQ(r.dt, m.dt);  // bitwise: toml++ writes doubles to round-trip
  EXPECT_EQ(r.config, kConfigCopy);
  EXPECT_EQ(r.sample_thinning, 2);
  ASSERT_EQ(r.tests.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const TestEntry& a = m.tests[i];
    const TestEntry& b = r.tests[i];
    EXPECT_EQ(b.name, a.name);
    EXPECT_EQ(b.input, a.input);
    EXPECT_EQ(b.log, a.log);
    EXPECT_EQ(b.start_data, a.start_data);
    ASSERT_EQ(b.stages.size(), a.stages.size());
    for (std::size_t k = 0; k < a.stages.size(); ++k) {
      EXPECT_EQ(b.stages[k].kind, a.stages[k].kind);
      EXPECT_EQ(b.stages[k].dump, a.stages[k].dump);
      EXPECT_EQ(b.stages[k].steps, a.stages[k].steps);
      EXPECT_EQ(b.stages[k].every, a.stages[k].every);
      EXPECT_EQ(b.stages[k].snapshots, a.stages[k].snapshots);
      EXPECT_EQ(b.stages[k].snapshot_steps, a.stages[k].snapshot_steps);
    }
  }
}

// The error of reading the manifest after replacing `from` by `to` in the written one.
std::string error_after(const std::string& from, const std::string& to) {
  const Scratch scratch;
  const fs::path dir = scratch.path("");
  write_manifest(two_tests(), dir);
  std::string text = read(dir / kManifestFile);
  const auto at = text.find(from);
  if (at == std::string::npos) {
    return "the manifest has no '" + from + "'";
  }
  text.replace(at, from.size(), to);
  std::ofstream(dir / kManifestFile, std::ios::binary) << text;
  try {
    static_cast<void>(read_manifest(dir));
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "accepted";
}

TEST(LammpsManifest, RefusesEachBadValueNamingFileAndKey) {
  struct Case {
    std::string from, to, expected;
  };
  const std::vector<Case> cases = {
      {"version = 1", "version = 7", "manifest.toml: expected format = \"demcal-lammps-export\""},
      {"particles = 250", "particles = \"many\"", "manifest.toml: particles: expected an integer"},
      {"dt = ", "dt = \"x\" #", "manifest.toml: dt: expected a number"},
      {"input = \"in.iso.lammps\"", "input = \"../in.iso.lammps\"",
       "test[1].input: expected a plain file name"},
      {"dump = \"iso.stage1.dump\"", "dump = \"/etc/passwd\"", "test[1].stage[0].dump: expected"},
      {"name = \"iso\"", "name = \"i$o\"", "test[1].name: expected a test or snapshot name"},
      {"steps = 99", "steps = 0", "test[1].stage[0]: expected steps >= 1 and every >= 1"},
      {"snapshot_steps = [ 6789 ]", "snapshot_steps = []", "expected arrays snapshots and"},
      {"particles = 250", "particles = 250\n[broken", "not valid TOML"},
  };
  for (const Case& c : cases) {
    const std::string e = error_after(c.from, c.to);
    EXPECT_NE(e.find(c.expected), std::string::npos) << c.to << ": " << e;
  }
}

TEST(LammpsManifest, RefusesAFolderWithoutOne) {
  const Scratch scratch;
  try {
    static_cast<void>(read_manifest(scratch.path("")));
    ADD_FAILURE() << "accepted a folder without a manifest";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("manifest.toml: missing"), std::string::npos) << e.what();
  }
  try {
    static_cast<void>(read_manifest(scratch.path("no_such_export")));
    ADD_FAILURE() << "accepted a missing folder";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_export: not a directory"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace demcal::run::lammps
