// Protocol stages: stop conditions, volume conservation, snapshots, checkpoints and resume.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>

#include "demcal/dem/protocol.hpp"
#include "helpers.hpp"

namespace demcal::dem {
namespace {

struct Recorder : TestObserver {
  std::vector<Sample> samples;
  std::map<std::string, double> snapshot_nu;
  struct Checkpoint {
    Particles particles;
    PeriodicCell cell;
    double time;
    std::int64_t steps;
    Cursor cursor;
    std::size_t samples;
  };
  std::vector<Checkpoint> checkpoints;
  std::vector<std::string> warnings;
  int stop_after_checkpoints = -1;

  void on_sample(const Sample& s) override { samples.push_back(s); }
  void on_snapshot(const std::string& name, const System& sys) override {
    snapshot_nu[name] = volume_fraction(sys.particles(), sys.cell());
  }
  void on_checkpoint(const System& sys, const Cursor& c) override {
    checkpoints.push_back(
        {sys.particles(), sys.cell(), sys.time(), sys.steps(), c, samples.size()});
  }
  void on_warning(const std::string& w) override { warnings.push_back(w); }
  bool should_stop() override {
    return stop_after_checkpoints >= 0 &&
           static_cast<int>(checkpoints.size()) >= stop_after_checkpoints;
  }
};

double tc(const System& s) {
  return time_step_limits(s.material(), s.r_min()).contact_time_smallest;
}

StrainStage shear(const Vec3& dir, double rate, double eps_dev) {
  StrainStage st;
  st.label = "shear";
  st.direction = dir;
  st.measure = RateMeasure::kDeviatoric;
  st.rate = rate;
  st.stop = StopKind::kDeviatoricStrain;
  st.target = eps_dev;
  return st;
}

TEST(Protocol, DeviatoricModesConserveVolumeAndReachTheirStrain) {
  const System base = testing::packing(300, 0.70, 2);
  for (const Vec3& dir : {modes::d2(), modes::d3()}) {
    System s = base;
    const double V0 = s.cell().volume();
    const Vec3 L0 = s.cell().lengths();
    TestPlan plan{"dev", "d2", dir, "", {shear(dir, 2e-3 / tc(s), 0.05)}};
    Recorder rec;
    SamplingOptions so;
    so.every_steps = 200;
    ASSERT_TRUE(run_test(plan, s, so, rec));
    EXPECT_NEAR(s.cell().volume() / V0, 1.0, 1e-12);
    const Vec3 e = (s.cell().lengths().array() / L0.array()).log();
    EXPECT_NEAR(deviatoric_invariant_diagonal(e), 0.05, 2e-3 * 0.05 + 1e-5);
    // Compression (positive entries) along z: z shrinks, x grows.
    EXPECT_LT(e.z(), 0.0);
    EXPECT_GT(e.x(), 0.0);
    // D2 keeps y fixed; D3 moves x and y alike.
    if (dir == modes::d2()) {
      EXPECT_EQ(s.cell().lengths().y(), L0.y());
    } else {
      EXPECT_NEAR(e.x(), e.y(), 1e-12);
    }
    // The stress ratio grows from its isotropic start and is positive along the loading.
    ASSERT_GE(rec.samples.size(), 3u);
    EXPECT_GT(rec.samples.back().s_signed, rec.samples.front().s_signed + 0.05);
    EXPECT_GT(rec.samples.back().fabric_signed, 0.0);
    // Strains are measured from the test's start state; the volume is conserved to round-off.
    for (const Sample& smp : rec.samples) EXPECT_NEAR(smp.m.eps_v, 0.0, 1e-11);
    EXPECT_EQ(rec.samples.front().m.eps_dev, 0.0);
  }
}

// The box path of a strain stage, computed without particles, is the path run_test() takes:
// the same step count for every stop kind and the same steps of the snapshots at nu crossings;
// and a sample is make_sample() of the state.
TEST(Protocol, StrainStagePathPredictsTheStepsOfRunTest) {
  const System base = testing::packing(200, 0.68, 4);
  StrainStage down;
  down.label = "decompress";
  down.direction = -modes::iso();
  down.rate = 5e-3 / tc(base);
  down.target = 0.655;
  down.snapshot_at_nu = {0.67, 0.665};
  down.snapshot_prefix = "iso";
  StrainStage dev = shear(modes::d3(), 5e-3 / tc(base), 0.02);
  StrainStage strain = shear(modes::d2(), 5e-3 / tc(base), 0.0);
  strain.label = "strain";
  strain.measure = RateMeasure::kScale;
  strain.stop = StopKind::kStrain;
  strain.target = 0.013;
  struct StepRecorder : Recorder {
    std::map<std::string, std::int64_t> snapshot_step;
    void on_snapshot(const std::string& name, const System& sys) override {
      snapshot_step[name] = sys.steps();
    }
  };
  for (const StrainStage& st : {down, dev, strain}) {
    System s = base;
    const std::int64_t start = s.steps();
    const Vec3 L0 = s.cell().lengths();
    const StrainStagePath path = strain_stage_path(st, L0, solid_volume(s.particles()), s.dt());
    TestPlan plan{"t", "custom", st.direction, "", {st}};
    StepRecorder rec;
    ASSERT_TRUE(run_test(plan, s, SamplingOptions{}, rec));
    EXPECT_EQ(s.steps() - start, path.steps) << st.label;
    EXPECT_GT(path.steps, 100) << st.label;
    for (int k = 0; k < 3; ++k) EXPECT_EQ(s.cell().lengths()[k], path.end_lengths[k]) << st.label;
    ASSERT_EQ(path.snapshot_names.size(), st.snapshot_at_nu.size());
    for (std::size_t m = 0; m < path.snapshot_names.size(); ++m)
      EXPECT_EQ(rec.snapshot_step.at(path.snapshot_names[m]) - start, path.snapshot_steps[m]);
    // The last sample is make_sample() of the final state at the stage's rate (run_test() stops
    // the cell when it ends).
    s.mutable_cell().set_strain_rates(-st.scale() * st.direction);
    const Sample again = make_sample(s, plan, 0, st.scale());
    EXPECT_EQ(again.m.p_star, rec.samples.back().m.p_star);
    EXPECT_EQ(again.s_signed, rec.samples.back().s_signed);
    EXPECT_EQ(again.inertial_number, rec.samples.back().inertial_number);
  }
  // Sorted in crossing order: 0.67 before 0.665 on the way down.
  const StrainStagePath p =
      strain_stage_path(down, base.cell().lengths(), solid_volume(base.particles()), base.dt());
  EXPECT_EQ(p.snapshot_names, (std::vector<std::string>{"iso_nu0.670", "iso_nu0.665"}));
  EXPECT_LT(p.snapshot_steps[0], p.snapshot_steps[1]);
  // A target behind the start is refused as run_test() refuses it.
  StrainStage wrong = down;
  wrong.target = 0.70;
  EXPECT_THROW((void)strain_stage_path(wrong, base.cell().lengths(), solid_volume(base.particles()),
                                       base.dt()),
               std::runtime_error);
}

TEST(Protocol, UniaxialChangesOnlyLzAndIsoDecompressionTakesSnapshots) {
  System s = testing::packing(300, 0.68, 3);
  const Vec3 L0 = s.cell().lengths();
  StrainStage up;
  up.label = "compress";
  up.direction = modes::uni();
  up.rate = 2e-3 / tc(s);
  up.target = 0.72;
  StrainStage down = up;
  down.label = "decompress";
  down.direction = -modes::uni();
  down.target = 0.69;
  down.snapshot_at_nu = {0.70, 0.71};
  down.snapshot_prefix = "uni";
  TestPlan plan{"uni", "uni", modes::uni(), "", {up, down, SnapshotStage{"end"}}};
  Recorder rec;
  ASSERT_TRUE(run_test(plan, s, SamplingOptions{}, rec));
  EXPECT_EQ(s.cell().lengths().x(), L0.x());
  EXPECT_EQ(s.cell().lengths().y(), L0.y());
  EXPECT_NEAR(volume_fraction(s.particles(), s.cell()), 0.69, 1e-4);
  ASSERT_EQ(rec.snapshot_nu.size(), 3u);
  EXPECT_NEAR(rec.snapshot_nu.at("uni_nu0.710"), 0.71, 1e-4);
  EXPECT_NEAR(rec.snapshot_nu.at("uni_nu0.700"), 0.70, 1e-4);
  EXPECT_TRUE(rec.snapshot_nu.count("end"));
  // The maximum nu of the series is the compression target.
  double nu_max = 0.0;
  for (const Sample& smp : rec.samples) nu_max = std::max(nu_max, smp.m.nu);
  EXPECT_NEAR(nu_max, 0.72, 1e-4);
}

TEST(Protocol, InconsistentTargetIsAClearError) {
  System s = testing::packing(200, 0.68, 4);
  StrainStage up;
  up.label = "compress";
  up.direction = modes::iso();
  up.rate = 1.0;
  up.target = 0.60;  // below the start
  TestPlan plan{"bad", "iso", modes::iso(), "", {up}};
  Recorder rec;
  try {
    run_test(plan, s, SamplingOptions{}, rec);
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("test 'bad', stage 1 'compress'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("already at or above its target 0.6"), std::string::npos) << msg;
  }
}

TEST(Protocol, RelaxReducesKineticEnergyBelowTolerance) {
  System s = testing::packing(300, 0.70, 5, 3.0, 3e-3);
  RelaxStage r;
  r.tolerance = 1e-4;
  r.max_steps = 400000;
  TestPlan plan{"relax", "iso", modes::iso(), "", {r}};
  Recorder rec;
  ASSERT_TRUE(run_test(plan, s, SamplingOptions{}, rec));
  EXPECT_TRUE(rec.warnings.empty());
  const Measurements m = measure(s);
  EXPECT_LT(m.kinetic_energy, 1e-4 * m.elastic_energy);
  // A cap too small to converge gives a warning naming the stage.
  System s2 = testing::packing(300, 0.70, 5, 3.0, 3e-3);
  r.max_steps = 10;
  r.tolerance = 1e-12;
  TestPlan plan2{"relax", "iso", modes::iso(), "", {r}};
  Recorder rec2;
  ASSERT_TRUE(run_test(plan2, s2, SamplingOptions{}, rec2));
  ASSERT_EQ(rec2.warnings.size(), 1u);
  EXPECT_NE(rec2.warnings[0].find("max_steps = 10"), std::string::npos);
}

// Stopping at a checkpoint and continuing from the saved state reproduces the uninterrupted run
// bit for bit: the same samples and the same final particles.
TEST(Protocol, ResumeFromCheckpointIsBitwiseIdentical) {
  const System base = testing::packing(250, 0.69, 6);
  StrainStage up;
  up.label = "compress";
  up.direction = modes::iso();
  up.rate = 3e-3 / tc(base);
  up.target = 0.71;
  RelaxStage r;
  r.tolerance = 1e-3;
  r.max_steps = 3000;
  TestPlan plan{"t", "iso", modes::iso(), "", {up, r, shear(modes::d2(), 3e-3 / tc(base), 0.02)}};
  SamplingOptions so;
  so.every_steps = 100;
  so.checkpoint_every_samples = 7;

  System full = base;
  Recorder whole;
  ASSERT_TRUE(run_test(plan, full, so, whole));
  ASSERT_GE(whole.checkpoints.size(), 4u);

  for (int stop_at : {1, 3}) {
    System part = base;
    Recorder first;
    first.stop_after_checkpoints = stop_at;
    ASSERT_FALSE(run_test(plan, part, so, first));
    const Recorder::Checkpoint& ck = first.checkpoints.back();
    System resumed = System::restore(ck.particles, ck.cell, SystemOptions{}, ck.time, ck.steps);
    Recorder second;
    second.samples.assign(first.samples.begin(), first.samples.begin() + ck.samples);
    ASSERT_TRUE(run_test(plan, resumed, so, second, ck.cursor));
    ASSERT_EQ(second.samples.size(), whole.samples.size()) << "stop at " << stop_at;
    for (std::size_t k = 0; k < whole.samples.size(); ++k) {
      EXPECT_EQ(second.samples[k].m.p_star, whole.samples[k].m.p_star) << k;
      EXPECT_EQ(second.samples[k].m.step, whole.samples[k].m.step) << k;
    }
    EXPECT_EQ(resumed.particles().x, full.particles().x);
    EXPECT_EQ(resumed.particles().vz, full.particles().vz);
    EXPECT_EQ(resumed.cell().lengths(), full.cell().lengths());
  }
}

TEST(Protocol, NumericalFailureStopsTheTestWithADiagnostic) {
  // An overlap limit far below the packing's overlaps.
  System s = testing::packing(200, 0.70, 7);
  RelaxStage r;
  TestPlan plan{"blow", "iso", modes::iso(), "", {r}};
  SamplingOptions so;
  so.max_overlap = 1e-6;
  Recorder rec;
  try {
    run_test(plan, s, so, rec);
    FAIL() << "expected a numerical failure";
  } catch (const NumericalFailure& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("test 'blow', stage 1 'relax', step"), std::string::npos) << msg;
    EXPECT_NE(msg.find("exceeds the limit 1e-06 <r>"), std::string::npos) << msg;
    EXPECT_NE(msg.find("between particles"), std::string::npos) << msg;
  }
  // A non-finite velocity.
  System t = testing::packing(200, 0.70, 7);
  t.mutable_particles().vx[17] = std::numeric_limits<double>::quiet_NaN();
  Recorder rec2;
  try {
    run_test(plan, t, SamplingOptions{}, rec2);
    FAIL() << "expected a numerical failure";
  } catch (const NumericalFailure& e) {
    EXPECT_NE(std::string(e.what()).find("non-finite position, velocity or force"),
              std::string::npos)
        << e.what();
  }
}

// Particle 42 of the 200 of s kicked to 10 N 1/2 k <r>^2 of kinetic energy, as an unstable
// integration makes, and a relax stage of `plan`: the message of the NumericalFailure it raises
// ("" if none).
std::string kicked_failure(System& s, const TestPlan& plan) {
  Particles& p = s.mutable_particles();
  const double scale = 200 * 0.5 * s.material().stiffness * s.r_mean() * s.r_mean();
  const double mass = 1.0 / p.inv_mass[42];
  p.vx[42] = std::sqrt(2.0 * 10.0 * scale / mass);
  Recorder rec;
  try {
    run_test(plan, s, SamplingOptions{}, rec);
  } catch (const NumericalFailure& e) {
    return e.what();
  }
  return "";
}

TEST(Protocol, KineticEnergyBlowUpStopsTheTestNamingTheFastestParticle) {
  // The default limit (1 N 1/2 k <r>^2) stops the test at its first sample.
  System s = testing::packing(200, 0.70, 7);
  RelaxStage r;
  r.max_steps = 2000;
  TestPlan plan{"kick", "iso", modes::iso(), "", {r}};
  const std::string msg = kicked_failure(s, plan);
  EXPECT_NE(msg.find("test 'kick', stage 1 'relax', step "), std::string::npos) << msg;
  EXPECT_NE(msg.find(": kinetic energy "), std::string::npos) << msg;
  EXPECT_NE(msg.find("exceeds the limit 1 N 1/2 k <r>^2; fastest particle 42 at |v| ="),
            std::string::npos)
      << msg;
  EXPECT_NE(msg.find("likely cause: an unstable time step (dt / t_c = 0.02"), std::string::npos)
      << msg;
  // The same packing without the kick relaxes: the check does not fire on a quasi-static state.
  System calm = testing::packing(200, 0.70, 7);
  Recorder rec2;
  EXPECT_TRUE(run_test(plan, calm, SamplingOptions{}, rec2));
  SamplingOptions bad;
  bad.max_kinetic_energy = 0.0;
  std::string error;
  EXPECT_FALSE(bad.is_valid(&error));
  EXPECT_NE(error.find("max_kinetic_energy"), std::string::npos) << error;
}

// The diagnostics use the model's t_c: with a rolling spring whose mode is faster than the normal
// one (by more than 1.2 here), t_c is the rolling mode's, of which the default dt is t_c / 50, so
// the message reports dt / t_c = 0.02 as for the frictionless law (below 0.017 with the linear
// law's t_c).
TEST(Protocol, DiagnosticsUseTheContactTimeOfTheModel) {
  const System packed = testing::packing(200, 0.70, 7);
  SystemOptions o;
  o.contact = testing::rolling_dominated();
  System s(packed.particles(), packed.cell(), o);
  const ContactTimeStep t = contact_time_step(o.material, o.contact, s.r_min(), s.r_max());
  ASSERT_EQ(t.fastest_mode, "rolling");
  EXPECT_GT(tc(s) / t.contact_time, 1.2);
  RelaxStage r;
  r.max_steps = 2000;
  const std::string msg = kicked_failure(s, TestPlan{"kick", "iso", modes::iso(), "", {r}});
  EXPECT_NE(msg.find("fastest particle 42"), std::string::npos) << msg;
  EXPECT_NE(msg.find("likely cause: an unstable time step (dt / t_c = 0.02,"), std::string::npos)
      << msg;
}

TEST(Protocol, RateMeasuresScaleTheDirection) {
  StrainStage s;
  s.direction = modes::iso();
  s.rate = 6.0;
  EXPECT_DOUBLE_EQ(s.scale(), 2.0);  // |d eps_v/dt| = 2 * 3
  s.direction = modes::d2();
  s.measure = RateMeasure::kDeviatoric;
  EXPECT_DOUBLE_EQ(s.scale(), 6.0 / std::sqrt(3.0));
  s.direction = modes::d3();
  EXPECT_DOUBLE_EQ(s.scale(), 4.0);
  s.measure = RateMeasure::kVolumetric;
  s.target = 0.7;
  std::string error;
  EXPECT_FALSE(s.is_valid(&error));
  EXPECT_NE(error.find("volume-conserving"), std::string::npos) << error;
}

}  // namespace
}  // namespace demcal::dem
