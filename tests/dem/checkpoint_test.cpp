// Checkpoint and bitwise resume of the frictional engine: the particles' rotational state and the
// per-contact history go through the records' HDF5 checkpoint (records::Snapshot, by run/'s
// to_snapshot() and from_snapshot(), the conversion `demcal simulate` uses) and System::restore(),
// and the resumed run is bitwise the uninterrupted one.
#include <gtest/gtest.h>

#include <unistd.h>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "demcal/dem/system.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/records/record.hpp"
#include "demcal/run/record_convert.hpp"
#include "helpers.hpp"

namespace demcal::dem {
namespace {

// Coulomb friction with rolling resistance.
SystemOptions frictional_options() {
  SystemOptions o;
  o.contact = testing::friction_and_rolling(0.5);
  o.sort_every = 300;
  return o;
}

// The snapshot through an HDF5 file and back.
records::Snapshot round_trip(const records::Snapshot& s) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("demcal_checkpoint_test_" + std::to_string(::getpid()) + ".h5"))
                               .string();
  records::RunRecord run;
  records::TestRecord t;
  t.name = "t";
  t.mode = records::Mode::kIso;
  t.snapshots.push_back(s);
  run.checkpoint = t;
  records::write_run(run, path);
  records::RunRecord back = records::read_run(path);
  std::filesystem::remove(path);
  return back.checkpoint.value().snapshots.at(0);
}

void expect_bitwise(const std::vector<double>& a, const std::vector<double>& b, const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    differ += a[i] != b[i];
  }
  EXPECT_EQ(differ, 0u) << what;
}

const Vec3 kRates(-3e-3, 1.5e-3, 1.5e-3);

// 2n steps against n, a checkpoint through the file, and n: positions, velocities, angular
// velocities, forces and torques bitwise equal. The interval holds list rebuilds and a sort (at
// step 600).
TEST(FrictionalCheckpoint, ResumeThroughTheFileIsBitwiseTheUninterruptedRun) {
  System packed = testing::packing(300, 0.66, 21);
  const SystemOptions o = frictional_options();
  const std::int64_t n = 400;
  System whole(packed.particles(), packed.cell(), o);
  whole.mutable_cell().set_strain_rates(kRates / (30 * whole.dt()));
  System half = whole;
  whole.run(2 * n);
  half.run(n);
  const records::Snapshot snap = round_trip(run::to_snapshot("ck", half));
  ASSERT_GT(snap.contact_i.size(), 100u);  // the springs of the contacts are in the checkpoint
  System resumed = run::from_snapshot(snap, o);
  resumed.mutable_cell().set_strain_rates(half.cell().strain_rates());
  const std::size_t builds = resumed.neighbor_list().builds();
  resumed.run(n);
  EXPECT_GT(resumed.neighbor_list().builds(), builds + 1);  // the sort and some rebuild
  const Particles &a = whole.particles(), &b = resumed.particles();
  expect_bitwise(a.x, b.x, "x");
  expect_bitwise(a.y, b.y, "y");
  expect_bitwise(a.z, b.z, "z");
  expect_bitwise(a.vx, b.vx, "vx");
  expect_bitwise(a.vy, b.vy, "vy");
  expect_bitwise(a.vz, b.vz, "vz");
  expect_bitwise(a.wx, b.wx, "wx");
  expect_bitwise(a.wy, b.wy, "wy");
  expect_bitwise(a.wz, b.wz, "wz");
  expect_bitwise(a.fx, b.fx, "fx");
  expect_bitwise(a.fy, b.fy, "fy");
  expect_bitwise(a.fz, b.fz, "fz");
  expect_bitwise(a.tx, b.tx, "tx");
  expect_bitwise(a.ty, b.ty, "ty");
  expect_bitwise(a.tz, b.tz, "tz");
  EXPECT_EQ(whole.time(), resumed.time());
  EXPECT_EQ(whole.cell().lengths(), resumed.cell().lengths());
  // Not vacuous: a resume that forgets the springs departs from the run.
  records::Snapshot forgetful = snap;
  forgetful.contact_i.clear();
  forgetful.contact_j.clear();
  forgetful.contact_history.clear();
  System lost = run::from_snapshot(forgetful, o);
  lost.mutable_cell().set_strain_rates(half.cell().strain_rates());
  lost.run(n);
  EXPECT_NE(lost.particles().x, a.x);
}

// A frictionless checkpoint holds no rotational state or history (as the files written before
// these fields) and still resumes a frictionless run; a frictional run refuses it.
TEST(FrictionalCheckpoint, FrictionlessCheckpointsLoadAndFrictionalRunsRefuseThem) {
  System packed = testing::packing(80, 0.62, 4);
  const records::Snapshot snap = round_trip(run::to_snapshot("ck", packed));
  EXPECT_TRUE(snap.wx.empty());
  EXPECT_TRUE(snap.contact_i.empty());
  System again = run::from_snapshot(snap, SystemOptions{});
  EXPECT_EQ(again.contact_history().bytes(), 0u);  // a frictionless engine holds no history
  packed.run(50);
  again.run(50);
  expect_bitwise(packed.particles().x, again.particles().x, "x");
  try {
    (void)run::from_snapshot(snap, frictional_options());
    ADD_FAILURE() << "a frictional restore without angular velocities";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("angular velocities"), std::string::npos) << e.what();
  }
}

// Sizes that do not match are refused with the array named: at writing, and in the engine.
TEST(FrictionalCheckpoint, MismatchedSizesAreRefused) {
  System packed = testing::packing(80, 0.62, 4);
  const SystemOptions o = frictional_options();
  System s(packed.particles(), packed.cell(), o);
  s.run(200);
  const records::Snapshot good = run::to_snapshot("ck", s);
  ASSERT_FALSE(good.contact_i.empty());
  auto refused_at_writing = [](const records::Snapshot& bad, const std::string& says) {
    try {
      (void)round_trip(bad);
      ADD_FAILURE() << "written: " << says;
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  };
  records::Snapshot bad = good;
  bad.tz.pop_back();
  refused_at_writing(bad, "array tz has 79 values, expected 80");
  bad = good;
  bad.contact_history.pop_back();
  refused_at_writing(bad, "contact history of");
  bad = good;
  bad.contact_j.back() = 80;
  refused_at_writing(bad, "is not i < j < 80");
  // A history of another width (a model without the rolling law) is refused by the engine.
  SystemOptions tangential_only = o;
  tangential_only.contact.rolling = RollingLaw::kNone;
  try {
    (void)run::from_snapshot(good, tangential_only);
    ADD_FAILURE() << "a history of width 6 restored into a model of width 3";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("saved with 6 values per pair"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace demcal::dem
