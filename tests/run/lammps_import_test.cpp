// The importer of `demcal import lammps` (run/lammps_import.hpp) on the export of a small
// programme with dumps written here as a LAMMPS run writes them (frames at the sample points, on
// each stage's box path L(n) = L_0 exp(rate n dt), snapshots at the crossings), of atoms at rest
// on a grid: the records hold every frame once, with the volume fraction and log strains of the
// dumped boxes computed here from the atoms' radius; and a dump off the path is refused.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include "demcal/dem/contact_model.hpp"
#include "demcal/dem/generate.hpp"
#include "demcal/records/schema.hpp"
#include "demcal/run/config_error.hpp"
#include "demcal/run/lammps_deck.hpp"
#include "demcal/run/lammps_import.hpp"
#include "demcal/run/lammps_manifest.hpp"
#include "demcal/run/record_convert.hpp"
#include "demcal/run/sim_config.hpp"
#include "helpers.hpp"
#include "lammps_helpers.hpp"

namespace demcal::run::lammps {
namespace {

using run::testing::Scratch;
using testing::frame;
namespace fs = std::filesystem;

constexpr int kAtoms = 250;  // tiny.toml's particles.count

// One frame the fake run wrote, as the importer should take it.
struct Written {
  std::int64_t step;
  dem::Vec3 box;
};

class LammpsImport : public ::testing::Test {
 protected:
  void SetUp() override { set_up(""); }
  void set_up(const std::string& contact) {
    config_ = parse_simulation_config(testing::small_programme(contact), "small.toml");
    plans_ = build_test_plans(config_);
    write_export(config_, dir_, 1);
    manifest_ = read_manifest(dir_);
  }

  // The dumps of a run of every deck; returns per test the frames the importer takes.
  std::map<std::string, std::vector<Written>> write_dumps() const {
    std::map<std::string, dem::Vec3> lengths = {{"", dem::random_gas(config_.gas).cell.lengths()}};
    std::map<std::string, std::vector<Written>> taken;
    for (std::size_t i = 0; i < plans_.size(); ++i) {
      const dem::TestPlan& plan = plans_[i];
      dem::Vec3 L = lengths.at(plan.start);
      for (std::size_t k = 0; k < plan.stages.size(); ++k) {
        const StageEntry& e = manifest_.tests[i].stages[k];
        if (const auto* snap = std::get_if<dem::SnapshotStage>(&plan.stages[k])) {
          write(e.dump, {0}, L, dem::Vec3::Zero());
          lengths[snap->name] = L;
          continue;
        }
        const auto* strain = std::get_if<dem::StrainStage>(&plan.stages[k]);
        const dem::Vec3 rates =
            strain ? dem::Vec3(-strain->scale() * strain->direction) : dem::Vec3::Zero();
        // Step 0 (which the importer takes only at a test's start), the multiples of `every`,
        // the end: a relaxation that runs to its cap.
        std::vector<std::int64_t> steps;
        for (std::int64_t n = 0; n < e.steps; n += e.every) {
          steps.push_back(n);
        }
        steps.push_back(e.steps);
        write(e.dump, steps, L, rates);
        for (const std::int64_t n : steps) {
          if (k == 0 || n > 0) {
            taken[plan.name].push_back({n, box(L, rates, n)});
          }
        }
        for (std::size_t m = 0; m < e.snapshots.size(); ++m) {
          write(e.snapshots[m] + ".snap.dump", {e.snapshot_steps[m]}, L, rates);
          lengths[e.snapshots[m]] = box(L, rates, e.snapshot_steps[m]);
        }
        L = box(L, rates, e.steps);
      }
    }
    write_files();
    return taken;
  }

  dem::Vec3 box(const dem::Vec3& start, const dem::Vec3& rates, std::int64_t n) const {
    const double t = static_cast<double>(n) * manifest_.dt;
    return dem::Vec3(start.x() * std::exp(rates.x() * t), start.y() * std::exp(rates.y() * t),
                     start.z() * std::exp(rates.z() * t));
  }

  // The frames of `file` at `steps` on the box path from `start`, written by write_files().
  void write(const std::string& file, const std::vector<std::int64_t>& steps,
             const dem::Vec3& start, const dem::Vec3& rates) const {
    for (const std::int64_t n : steps) {
      files_[file].push_back({n, box(start, rates, n)});
    }
  }

  // Every file, with atoms of a radius that keeps them apart in the smallest box (grid spacing
  // L/7 per axis).
  void write_files() const {
    double smallest = std::numeric_limits<double>::infinity();
    for (const auto& [file, frames] : files_) {
      for (const Written& w : frames) {
        smallest = std::min(smallest, w.box.minCoeff());
      }
    }
    radius_ = 0.3 * smallest / 7.0;
    for (const auto& [file, frames] : files_) {
      std::ofstream out(dir_ / file, std::ios::binary);
      for (const Written& w : frames) {
        out << frame(w.step, kAtoms, w.box.x(), w.box.y(), w.box.z(), radius_);
      }
    }
  }

  Scratch scratch_;
  fs::path dir_ = scratch_.path("");
  SimulationConfig config_;
  std::vector<dem::TestPlan> plans_;
  Manifest manifest_;
  mutable std::map<std::string, std::vector<Written>> files_;
  mutable double radius_ = 0.001;
};

TEST_F(LammpsImport, RecordsHoldEachFrameWithTheVolumeFractionAndStrainsOfItsBox) {
  const std::map<std::string, std::vector<Written>> taken = write_dumps();
  const records::RunRecord run = import_export(dir_);
  ASSERT_EQ(run.tests.size(), plans_.size());
  EXPECT_EQ(run.parameters.at("engine.lammps"), 1.0);
  EXPECT_EQ(run.parameters.at("integration.dt"), manifest_.dt);
  const double solid = kAtoms * 4.0 / 3.0 * std::numbers::pi * std::pow(radius_, 3);
  for (const records::TestRecord& t : run.tests) {
    const std::vector<Written>& frames = taken.at(t.name);
    ASSERT_EQ(t.series.rows(), frames.size()) << t.name;
    const auto& nu = t.series.at(records::Column::kNu).values;
    const auto& eps_x = t.series.at(records::Column::kEpsXx).values;
    const auto& eps_z = t.series.at(records::Column::kEpsZz).values;
    const auto& contacts = t.series.at(records::Column::kContacts).values;
    const dem::Vec3 ref = frames.front().box;  // strains from the test's start
    for (std::size_t r = 0; r < frames.size(); ++r) {
      const dem::Vec3& L = frames[r].box;
      EXPECT_NEAR(nu[r], solid / (L.x() * L.y() * L.z()), 1e-12 * nu[r]) << t.name << " " << r;
      EXPECT_NEAR(eps_x[r], std::log(L.x() / ref.x()), 1e-12) << t.name << " " << r;
      EXPECT_NEAR(eps_z[r], std::log(L.z() / ref.z()), 1e-12) << t.name << " " << r;
      EXPECT_EQ(contacts[r], 0.0) << t.name << " " << r;
    }
    EXPECT_TRUE(t.complete);
    ASSERT_FALSE(t.snapshots.empty()) << t.name;
    EXPECT_EQ(t.snapshots.back().name, t.name + ".end");
    EXPECT_EQ(t.strings.count("warnings"), 0u) << t.name;
  }
}

TEST_F(LammpsImport, RefusesAFrameOffTheStagesBoxPath) {
  write_dumps();
  // The compression's second frame with the box of its first.
  const StageEntry& stage = manifest_.tests.at(0).stages.at(0);
  const dem::Vec3 L = dem::random_gas(config_.gas).cell.lengths();
  std::ofstream out(dir_ / stage.dump, std::ios::binary);
  for (const std::int64_t n : {std::int64_t{0}, stage.every, 2 * stage.every}) {
    out << frame(n, kAtoms, L.x(), L.y(), L.z(), radius_);
  }
  out.close();
  try {
    static_cast<void>(import_export(dir_));
    ADD_FAILURE() << "accepted a frame off the box path";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("has L_x = "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("stage's box path"), std::string::npos) << e.what();
  }
}

// The records' provenance holds the model the decks ran (model.lammps), here a frictional one.
TEST_F(LammpsImport, RecordsTheDecksContactModel) {
  set_up(testing::kFrictionalContact);
  write_dumps();
  const records::RunRecord run = import_export(dir_);
  const dem::ContactModel c = load_contact_model(run.parameters);
  EXPECT_EQ(c.tangential, dem::TangentialLaw::kLinearHistory);
  EXPECT_EQ(c.friction, 0.3);
  EXPECT_EQ(c.tangential_damping_ratio, 0.25);
  EXPECT_EQ(c.rolling, dem::RollingLaw::kSds);
  EXPECT_EQ(c.rolling_friction, 0.05);
  EXPECT_EQ(c.twisting, dem::TwistingLaw::kSds);
  EXPECT_EQ(c.twisting_stiffness, 1e-6);
}

// model.lammps naming another pair style, or a model other than the config's, is refused.
TEST_F(LammpsImport, RefusesAModelItDoesNotRun) {
  write_dumps();
  const fs::path model = dir_ / kModelFile;
  std::ifstream in(model, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto error_with = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const auto at = t.find(from);
    if (at == std::string::npos) {
      return "no '" + from + "' in model.lammps";
    }
    t.replace(at, from.size(), to);
    std::ofstream(model, std::ios::binary) << t;
    try {
      static_cast<void>(import_export(dir_));
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const std::string style = error_with("pair_style granular", "pair_style gran/hooke");
  EXPECT_NE(style.find("model.lammps: line 2: 'pair_style gran/hooke' is not a pair style demcal"),
            std::string::npos)
      << style;
  const std::string other = error_with("linear_nohistory 0 0", "linear_history 1 0.5 0.5");
  EXPECT_NE(other.find("model.lammps: pair_coeff * * "), std::string::npos) << other;
  EXPECT_NE(other.find("expected the model of the config"), std::string::npos) << other;
}

}  // namespace
}  // namespace demcal::run::lammps
