// The deck writer of `demcal export lammps` (run/lammps_deck.hpp) on a small programme: the files
// the manifest names, the run script's order, and each stage's commands against the manifest and
// against the box path that LAMMPS's `fix deform trate` follows, L(n) = L_0 exp(trate n dt).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "demcal/dem/contact_model.hpp"
#include "demcal/run/lammps_deck.hpp"
#include "demcal/run/lammps_io.hpp"
#include "demcal/run/lammps_manifest.hpp"
#include "demcal/run/sim_config.hpp"
#include "helpers.hpp"
#include "lammps_helpers.hpp"

namespace demcal::run::lammps {
namespace {

using run::testing::Scratch;
namespace fs = std::filesystem;

std::string read(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    out.push_back(line);
  }
  return out;
}

// The deck's text of stage k (1-based), from its "# stage k:" line to the next stage's.
std::string stage_text(const std::string& deck, std::size_t k) {
  const std::string head = "\n# stage " + std::to_string(k) + ": ";
  const auto at = deck.find(head);
  if (at == std::string::npos) {
    return "";
  }
  const auto end = deck.find("\n# stage " + std::to_string(k + 1) + ": ", at + 1);
  return deck.substr(at, end == std::string::npos ? std::string::npos : end - at);
}

// The sum of the "run N" commands of a stage.
std::int64_t run_steps(const std::string& stage) {
  std::int64_t n = 0;
  for (const std::string& line : lines_of(stage)) {
    if (line.rfind("run ", 0) == 0) {
      n += std::stoll(line.substr(4));
    }
  }
  return n;
}

class LammpsDeck : public ::testing::Test {
 protected:
  void SetUp() override {
    config_ = parse_simulation_config(testing::small_programme(), "small.toml");
    summary_ = write_export(config_, dir_, 1);
    manifest_ = read_manifest(dir_);
  }
  Scratch scratch_;
  fs::path dir_ = scratch_.path("");
  SimulationConfig config_;
  ExportSummary summary_;
  Manifest manifest_;
};

TEST_F(LammpsDeck, WritesEveryFileOfTheManifestAndRunsTheTestsInOrder) {
  const std::vector<dem::TestPlan> plans = build_test_plans(config_);
  ASSERT_EQ(manifest_.tests.size(), plans.size());
  EXPECT_EQ(summary_.tests, plans.size());
  EXPECT_EQ(summary_.particles, 250u);
  EXPECT_EQ(manifest_.dt, summary_.dt);
  for (const char* f : {kConfigCopy, kModelFile, "gas.data", "run.sh"}) {
    EXPECT_TRUE(fs::exists(dir_ / f)) << f;
  }
  EXPECT_EQ(read(dir_ / kConfigCopy), config_.text);
  const std::string script = read(dir_ / "run.sh");
  std::size_t at = 0;
  for (std::size_t i = 0; i < plans.size(); ++i) {
    EXPECT_EQ(manifest_.tests[i].name, plans[i].name);
    EXPECT_TRUE(fs::exists(dir_ / manifest_.tests[i].input)) << manifest_.tests[i].input;
    const auto found = script.find("run_test '" + plans[i].name + "'", at);
    ASSERT_NE(found, std::string::npos) << plans[i].name << " not in order in run.sh";
    at = found;
  }
}

// Each stage of each deck: the dump of the manifest with its period, and as many steps as the
// manifest says (a strain stage exactly, a relaxation at most).
TEST_F(LammpsDeck, StagesRunTheManifestsStepsAndDumps) {
  for (const TestEntry& t : manifest_.tests) {
    const std::string deck = read(dir_ / t.input);
    EXPECT_NE(deck.find("read_data " + t.start_data + "\n"), std::string::npos) << t.name;
    for (std::size_t k = 0; k < t.stages.size(); ++k) {
      const StageEntry& e = t.stages[k];
      const std::string text = stage_text(deck, k + 1);
      ASSERT_FALSE(text.empty()) << t.name << " stage " << k + 1;
      if (e.kind == "snapshot") {
        EXPECT_NE(text.find("write_dump all custom " + e.dump), std::string::npos) << text;
        continue;
      }
      EXPECT_NE(text.find("dump demcal_stage all custom " + std::to_string(e.every) + " " + e.dump),
                std::string::npos)
          << text;
      EXPECT_EQ(run_steps(text), e.steps) << t.name << " stage " << k + 1;
      for (const std::string& snap : e.snapshots) {
        EXPECT_NE(text.find("write_dump all custom " + snap + ".snap.dump"), std::string::npos);
      }
    }
  }
}

// The preparation's compression: its trate and step count reach nu_0 on LAMMPS's box path from
// the gas's data file, and one step fewer does not.
TEST_F(LammpsDeck, TheCompressionsStepsReachTheTargetOnTheBoxPath) {
  const std::vector<std::string> data = lines_of(read(dir_ / "gas.data"));
  double solid = 0.0;
  double volume = 1.0;
  for (std::size_t i = 0; i < data.size(); ++i) {
    const std::string& line = data[i];
    const bool box_line = line.find(" xlo xhi") != std::string::npos ||
                          line.find(" ylo yhi") != std::string::npos ||
                          line.find(" zlo zhi") != std::string::npos;
    if (box_line) {
      std::istringstream box(data[i]);
      double lo = 0, hi = 0;
      box >> lo >> hi;
      volume *= hi - lo;
    }
    if (data[i] == "Atoms # sphere") {
      for (std::size_t j = i + 2; j < data.size() && !data[j].empty(); ++j) {
        std::istringstream atom(data[j]);
        double id = 0, type = 0, d = 0;
        atom >> id >> type >> d;
        solid += std::numbers::pi / 6.0 * d * d * d;
      }
    }
  }
  const StageEntry& e = manifest_.tests.at(0).stages.at(0);
  ASSERT_EQ(e.kind, "strain");
  const std::string text = stage_text(read(dir_ / manifest_.tests[0].input), 1);
  const auto at = text.find("x trate ");
  ASSERT_NE(at, std::string::npos) << text;
  const double trate = std::stod(text.substr(at + 8));
  ASSERT_LT(trate, 0.0);      // a compression
  const double nu_0 = 0.673;  // tiny.toml's [prepare] nu_0
  // All three axes at the same rate: V(n) = V_0 exp(3 trate n dt).
  auto nu = [&](std::int64_t n) {
    return solid / (volume * std::exp(3.0 * trate * static_cast<double>(n) * manifest_.dt));
  };
  EXPECT_GE(nu(e.steps), nu_0);
  EXPECT_LT(nu(e.steps - 1), nu_0);
}

// The round trip of the contact model: a frictional config's model.lammps holds its
// pair_coeff, which reads back as the config's model.
TEST(LammpsDeckContact, AFrictionalConfigsPairCoeffReadsBackAsItsModel) {
  const Scratch scratch;
  const fs::path dir = scratch.path("");
  const SimulationConfig config =
      parse_simulation_config(testing::small_programme(testing::kFrictionalContact), "f.toml");
  const dem::ContactModel& c = config.system.contact;
  ASSERT_EQ(c.tangential, dem::TangentialLaw::kLinearHistory);  // the table was read
  write_export(config, dir, 1);
  const std::string text = read(dir / kModelFile);
  EXPECT_NE(text.find("pair_coeff * * " + dem::lammps_pair_coeff(config.system.material, c) + "\n"),
            std::string::npos)
      << text;
  // The spins a frictional model needs: sphere atoms, their velocities communicated, nve/sphere.
  EXPECT_NE(text.find("fix integrate all nve/sphere\n"), std::string::npos) << text;
  const std::string deck = read(dir / "in.prepare.lammps");
  EXPECT_NE(deck.find("atom_style sphere\n"), std::string::npos);
  EXPECT_NE(deck.find("comm_modify vel yes\n"), std::string::npos);

  dem::Material m;
  m.stiffness = config.system.material.stiffness;  // the tangential k_t is given as k_t / k
  dem::ContactModel r;
  ASSERT_EQ(read_model_commands(text, &m, &r), "");
  EXPECT_EQ(m.damping, config.system.material.damping);
  EXPECT_EQ(m.clip_attraction, config.system.material.clip_attraction);
  EXPECT_EQ(r.normal, c.normal);
  EXPECT_EQ(r.tangential, c.tangential);
  EXPECT_NEAR(r.tangential_stiffness_ratio, c.tangential_stiffness_ratio, 1e-15);
  EXPECT_EQ(r.tangential_damping_ratio, 0.25);
  EXPECT_EQ(r.friction, 0.3);
  EXPECT_EQ(r.rolling, dem::RollingLaw::kSds);
  EXPECT_EQ(r.rolling_stiffness, 2.0);
  EXPECT_EQ(r.rolling_damping, c.rolling_damping);
  EXPECT_EQ(r.rolling_friction, 0.05);
  EXPECT_EQ(r.twisting, dem::TwistingLaw::kSds);
  EXPECT_EQ(r.twisting_stiffness, 1e-6);
  EXPECT_EQ(r.twisting_damping, c.twisting_damping);
  EXPECT_EQ(r.twisting_friction, 1e-4);
}

}  // namespace
}  // namespace demcal::run::lammps
