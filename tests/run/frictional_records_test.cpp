// The records of a frictional `demcal simulate` test (execute_test): the frictional columns of
// records::kFrictionalColumns after the standard ones, measured along a tiny sheared packing;
// and the spins of a rotating state in the LAMMPS data file.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "demcal/dem/particles.hpp"
#include "demcal/records/schema.hpp"
#include "demcal/run/lammps_io.hpp"
#include "demcal/run/sim_config.hpp"
#include "demcal/run/test_execution.hpp"
#include "helpers.hpp"

namespace demcal::run {
namespace {

using records::Column;
using testing::Scratch;

// Keeps nothing: the test reads the outcome's record.
class NoCheckpoints : public CheckpointSink {
 public:
  void checkpoint(records::TestRecord) override {}
};

// A tiny frictional programme: 60 particles with Coulomb friction compressed to nu_0 and
// relaxed (`prepared`), then one constant-volume shear (D2) from it; no iso or uni tests.
std::string tiny_config(bool frictional) {
  std::string c =
      "[particles]\ncount = 60\nmean_radius = 1e-3\nwidth_ratio = 2.0\ndensity = 2000.0\n"
      "seed = 5\n[material]\nstiffness = 1e5\ndamping = 1.0\nbackground_damping = 0.1\n";
  if (frictional) {
    c += "[contact]\nnormal = \"linear\"\ntangential = \"linear_history\"\n"
         "tangential_stiffness_ratio = 0.2857142857142857\ntangential_damping_ratio = 0.5\n"
         "friction = 0.5\n";
  }
  c += "[sampling]\nevery_steps = 200\ncheckpoint_every_samples = 1000\n"
       "[prepare]\nnu_0 = 0.66\nvolumetric_rate_tc = 3e-3\nrelax_tolerance = 1e-2\n"
       "relax_max_steps = 2000\n[iso]\nenabled = false\n[uni]\nenabled = false\n"
       "[[custom]]\nname = \"shear\"\nstart = \"prepared\"\ndirection = [-1.0, 0.0, 1.0]\n"
       "rate_tc = 3e-3\neps_dev = 0.05\n";
  return c;
}

// Runs the programme's tests in order, each from the snapshot an earlier one made.
std::vector<records::TestRecord> run_programme(const SimulationConfig& config) {
  NoCheckpoints sink;
  Printer printer(true);
  std::vector<records::TestRecord> out;
  for (const dem::TestPlan& plan : build_test_plans(config)) {
    TestJob job;
    if (!plan.start.empty()) {
      for (const records::TestRecord& r : out) {
        for (const records::Snapshot& s : r.snapshots) {
          if (s.name == plan.start) {
            job.start = s;
          }
        }
      }
      EXPECT_TRUE(job.start.has_value()) << plan.name << " starts from " << plan.start;
    }
    Outcome o = execute_test(plan, job, sink, printer, config, 1e9);
    EXPECT_TRUE(o.ok) << plan.name << ": " << o.error;
    out.push_back(std::move(o.record));
  }
  return out;
}

// A frictionless run keeps its records as before: the standard columns only.
TEST(FrictionalRecords, FrictionlessRunHasNoFrictionalColumns) {
  const SimulationConfig config = parse_simulation_config(tiny_config(false), "tiny.toml");
  ASSERT_FALSE(config.system.frictional());
  for (const records::TestRecord& r : run_programme(config)) {
    EXPECT_EQ(r.series.columns().size(), records::kStandardColumns.size()) << r.name;
    for (const records::ColumnSpec& c : records::kFrictionalColumns) {
      EXPECT_FALSE(r.series.has(c.column)) << r.name << " " << c.name;
    }
  }
}

// The frictional columns of a sheared frictional packing (docs/theory.md, "Measured series with
// friction"): E_rot = sum 1/2 I w^2 > 0 once shearing spins the particles; the sliding fraction
// is a fraction of the contacts, in [0, 1], and some contacts slide under shear; the
// antisymmetric part A of the contact stress obeys eps_kab A_ab = (1/V) sum_i tau_i, checked
// at the test's end against the contact torques of its end snapshot, and is small against P
// (it vanishes in static equilibrium only, so a sheared packing has it above round-off).
TEST(FrictionalRecords, ShearedRunRecordsSpinsSlidingAndAntisymmetricStress) {
  const SimulationConfig config = parse_simulation_config(tiny_config(true), "tiny.toml");
  ASSERT_TRUE(config.system.frictional());
  const std::vector<records::TestRecord> recs = run_programme(config);
  ASSERT_EQ(recs.size(), 2u);
  const records::TestRecord& shear = recs.back();
  ASSERT_EQ(shear.name, "shear");
  for (const records::TestRecord& r : recs) {
    EXPECT_EQ(r.series.columns().size(),
              records::kStandardColumns.size() + records::kFrictionalColumns.size());
    for (const records::ColumnSpec& c : records::kFrictionalColumns) {
      ASSERT_TRUE(r.series.has(c.column)) << r.name << " " << c.name;
    }
  }
  const auto& t = shear.series;
  ASSERT_GE(t.rows(), 3u);
  const auto& e_rot = t.at(Column::kERot).values;
  const auto& sliding = t.at(Column::kSlidingFraction).values;
  const auto& p = t.at(Column::kP).values;
  double max_sliding = 0.0;
  for (std::size_t k = 0; k < t.rows(); ++k) {
    EXPECT_GE(sliding[k], 0.0) << k;
    EXPECT_LE(sliding[k], 1.0) << k;
    max_sliding = std::max(max_sliding, sliding[k]);
  }
  EXPECT_GT(e_rot.back(), 0.0);
  EXPECT_GT(max_sliding, 0.0);
  const std::size_t last = t.rows() - 1;
  ASSERT_GT(p[last], 0.0);
  const double a[3] = {t.at(Column::kSigmaAYz).values[last], t.at(Column::kSigmaAZx).values[last],
                       t.at(Column::kSigmaAXy).values[last]};
  const records::Snapshot& end = shear.snapshots.back();
  ASSERT_EQ(end.tx.size(), end.x.size());
  const double volume = end.lengths[0] * end.lengths[1] * end.lengths[2];
  double torque[3] = {0.0, 0.0, 0.0};
  for (std::size_t i = 0; i < end.x.size(); ++i) {
    torque[0] += end.tx[i];
    torque[1] += end.ty[i];
    torque[2] += end.tz[i];
  }
  // The end snapshot's torques are those of the engine's last force computation, the sample's A
  // that of the measurement at the same state (dt = 0, the springs as stored, the velocities of
  // the completed step): both obey the contract, and differ by the dashpots' share of the
  // torques, so they agree in sign and magnitude, not to round-off. A shear this slow keeps the
  // particles near torque balance: |A| is a small fraction of P, not of round-off size.
  for (int k = 0; k < 3; ++k) {
    const double expected = torque[k] / (2.0 * volume);  // eps_kab A_ab = 2 A_(k+1,k+2)
    EXPECT_GT(a[k] * expected, 0.0) << k;
    EXPECT_NEAR(a[k], expected, 0.25 * std::abs(expected)) << k;
    EXPECT_LT(std::abs(a[k]), 1e-3 * p[last]) << k;
  }
}

// The Velocities section of a rotating state: "id vx vy vz wx wy wz" with the angular
// velocities, read back exactly; a state without rotation writes zero spins.
TEST(FrictionalRecords, DataFileHoldsTheSpinsExactly) {
  const Scratch scratch;
  dem::Particles p;
  p.add(0.1, 0.2, 0.3, 0.05, 2500.0);
  p.add(0.7, 0.8, 0.9, 1.0 / 7.0, 2500.0);
  const std::string still = scratch.path("still.data");
  lammps::write_data(p, dem::Vec3(1.0, 1.0, 1.0), 2500.0, "still", still);
  p.enable_rotation();
  p.vy[0] = 1.0 / 3.0;
  p.wx = {-1.0 / 3.0, 2.0 / 7.0};
  p.wy = {1e-17 / 3.0, -0.0};
  p.wz = {6.02214076e23 / 7.0, 5.0 / 11.0};
  const std::string spinning = scratch.path("spin.data");
  lammps::write_data(p, dem::Vec3(1.0, 1.0, 1.0), 2500.0, "spin", spinning);
  // The lines after the "Velocities" header and its blank line, one per atom.
  const auto velocities = [](const std::string& path) {
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line) && line != "Velocities") {
    }
    std::getline(in, line);
    std::vector<std::vector<double>> rows;
    while (std::getline(in, line) && !line.empty()) {
      std::istringstream is(line);
      std::vector<double> row;
      double v = 0.0;
      while (is >> v) {
        row.push_back(v);
      }
      rows.push_back(row);
    }
    return rows;
  };
  const auto zero = velocities(still);
  ASSERT_EQ(zero.size(), 2u);
  for (const auto& row : zero) {
    ASSERT_EQ(row.size(), 7u);
    EXPECT_EQ(row[4], 0.0);
    EXPECT_EQ(row[5], 0.0);
    EXPECT_EQ(row[6], 0.0);
  }
  const auto rows = velocities(spinning);
  ASSERT_EQ(rows.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    ASSERT_EQ(rows[i].size(), 7u) << i;
    EXPECT_EQ(rows[i][0], static_cast<double>(i + 1));
    EXPECT_EQ(rows[i][1], p.vx[i]);
    EXPECT_EQ(rows[i][2], p.vy[i]);
    EXPECT_EQ(rows[i][3], p.vz[i]);
    EXPECT_EQ(rows[i][4], p.wx[i]);
    EXPECT_EQ(rows[i][5], p.wy[i]);
    EXPECT_EQ(rows[i][6], p.wz[i]);
  }
}

}  // namespace
}  // namespace demcal::run
