// The [contact] section of the simulation config (docs/config.md, "[contact]"): every refusal
// with its message, the accepted configs' ContactModel and time step against values computed
// here by hand, a System built from them, and the model's provenance in the records
// (docs/data-format.md, "/parameters"), read back from a written file; records without it read as
// frictionless, broken ones are refused naming the parameter; the frictional series columns.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "demcal/common/number_format.hpp"
#include "demcal/dem/generate.hpp"
#include "demcal/dem/measure.hpp"
#include "demcal/dem/system.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/records/schema.hpp"
#include "demcal/run/config_error.hpp"
#include "demcal/run/record_convert.hpp"
#include "demcal/run/sim_config.hpp"
#include "helpers.hpp"

namespace demcal::run {
namespace {

using dem::ContactModel;

// The defaults of every other table, N = 1000 (docs/config.md), and `contact` as [contact].
SimulationConfig parse_contact(const std::string& contact, const std::string& before = "") {
  return parse_simulation_config(before + "[contact]\n" + contact, "c.toml");
}

// The one-line message of the refusal of `contact`.
std::string refusal(const std::string& contact, const std::string& before = "") {
  try {
    static_cast<void>(parse_contact(contact, before));
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "accepted:\n" << contact;
  return "";
}

TEST(ContactConfig, RefusesEachMistakeWithFileLineKeyAndWhatIsAllowed) {
  struct Case {
    std::string contact, message;
  };
  const Case cases[] = {
      // Unknown keys, with the nearest one.
      {"tangential = \"linear_history\"\nfrction = 0.3\n",
       "c.toml:3: contact.frction: unknown key; did you mean 'contact.friction'?"},
      // Unknown law names, with the list of known ones.
      {"tangential = \"coulomb\"\n",
       "c.toml:2: contact.tangential: unknown tangential law 'coulomb': expected one of none, "
       "linear_history"},
      {"normal = \"Hertz\"\n",
       "c.toml:2: contact.normal: unknown normal law 'Hertz': expected one of linear, hertz"},
      {"rolling = \"sd\"\n",
       "c.toml:2: contact.rolling: unknown rolling law 'sd': expected one of none, sds"},
      {"twisting = 1\n", "c.toml:2: contact.twisting: got 1, expected a string"},
      // Wrong types, NaN, negative values.
      {"tangential = \"linear_history\"\nfriction = \"high\"\n",
       "c.toml:3: contact.friction: got \"high\", expected a finite number >= 0"},
      {"tangential = \"linear_history\"\nfriction = nan\n",
       "c.toml:3: contact.friction: value nan is out of range, expected a finite number >= 0"},
      {"tangential = \"linear_history\"\nfriction = -0.5\n",
       "c.toml:3: contact.friction: value -0.5 is out of range, expected a finite number >= 0"},
      {"tangential = \"linear_history\"\ntangential_stiffness_ratio = 0\n",
       "c.toml:3: contact.tangential_stiffness_ratio: value 0 is out of range, expected a finite "
       "number > 0"},
      {"tangential = \"linear_history\"\ntangential_damping_ratio = inf\n",
       "c.toml:3: contact.tangential_damping_ratio: value inf is out of range, expected a finite "
       "number >= 0"},
      {"rolling = \"sds\"\nrolling_stiffness = 1e4\nrolling_friction = 0.1\n"
       "rolling_damping = -1\n",
       "c.toml:5: contact.rolling_damping: value -1 is out of range, expected a finite number "
       ">= 0"},
      {"twisting = \"sds\"\ntwisting_stiffness = -1\ntwisting_friction = 0.1\n",
       "c.toml:3: contact.twisting_stiffness: value -1 is out of range, expected a finite "
       "number > 0"},
      {"normal = \"hertz\"\nyoungs_modulus = 1e7\npoisson_ratio = 0.75\n",
       "c.toml:4: contact.poisson_ratio: value 0.75 is out of range, expected a number in [0, "
       "0.5]"},
      {"normal = \"hertz\"\nyoungs_modulus = 1e7\npoisson_ratio = 0.3\n"
       "hertz_overlap_limit = 0\n",
       "c.toml:5: contact.hertz_overlap_limit: value 0 is out of range, expected a number in "
       "(0, 1]"},
      // Parameters of a law that is not chosen.
      {"friction = 0.3\n",
       "c.toml:2: contact.friction: given, but contact.tangential is \"none\", which has no "
       "friction; set contact.tangential = \"linear_history\" or remove it"},
      {"rolling_stiffness = 1e4\n",
       "c.toml:2: contact.rolling_stiffness: given, but contact.rolling is \"none\", which has "
       "no rolling_stiffness; set contact.rolling = \"sds\" or remove it"},
      {"twisting = \"none\"\ntwisting_damping = 0\n",
       "c.toml:3: contact.twisting_damping: given, but contact.twisting is \"none\", which has "
       "no twisting_damping; set contact.twisting = \"sds\" or remove it"},
      {"poisson_ratio = 0.3\n",
       "c.toml:2: contact.poisson_ratio: given, but contact.normal is \"linear\", which has no "
       "poisson_ratio; set contact.normal = \"hertz\" or remove it"},
      // Parameters without a default.
      {"normal = \"hertz\"\npoisson_ratio = 0.3\n",
       "c.toml:1: contact.youngs_modulus: missing, expected Young's modulus E > 0 (force / "
       "length^2) for normal = \"hertz\""},
      {"rolling = \"sds\"\nrolling_friction = 0.1\n",
       "c.toml:1: contact.rolling_stiffness: missing, expected a stiffness > 0 (force / "
       "length) for rolling = \"sds\""},
      {"twisting = \"sds\"\ntwisting_stiffness = 1\n",
       "c.toml:1: contact.twisting_friction: missing, expected mu_tw (a length) >= 0 for "
       "twisting = \"sds\""},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(refusal(c.contact), c.message) << c.contact;
  }
  // [contact] must be a table.
  try {
    static_cast<void>(parse_simulation_config("contact = 1\n", "c.toml"));
    ADD_FAILURE() << "contact = 1 accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("c.toml:1: contact:"), std::string::npos) << e.what();
  }
}

TEST(ContactConfig, WithoutTheTableTheModelAndTimeStepAreTheFrictionlessOnes) {
  const SimulationConfig none = parse_simulation_config("", "c.toml");
  const SimulationConfig empty = parse_simulation_config("[contact]\n", "c.toml");
  const SimulationConfig named = parse_contact(
      "normal = \"linear\"\ntangential = \"none\"\nrolling = \"none\"\ntwisting = \"none\"\n");
  for (const SimulationConfig* c : {&none, &empty, &named}) {
    EXPECT_EQ(describe(c->system.contact), describe(ContactModel{}));
    EXPECT_FALSE(c->system.contact.needs_rotation());
    // Bitwise the material's policy, t_c/50 of the smallest pair...
    const double r_min = c->gas.radii.r_min();
    EXPECT_EQ(c->system.dt, dem::time_step_limits(c->system.material, r_min).default_dt);
    // ... which is pi sqrt(m_red / k) / 50 for two spheres of r_min (defaults: rho 2000, k 1e5,
    // <r> 1e-3, w 3, so r_min = 5e-4).
    const double m = 2000.0 * 4.0 / 3.0 * std::numbers::pi * std::pow(5e-4, 3);
    EXPECT_NEAR(c->system.dt, std::numbers::pi * std::sqrt(0.5 * m / 1e5) / 50.0, 1e-15 * 1e-5);
  }
}

TEST(ContactConfig, AFrictionalModelReadsIntoTheContactModel) {
  const SimulationConfig c = parse_contact(
      "normal = \"hertz\"\nyoungs_modulus = 7e7\npoisson_ratio = 0.25\n"
      "hertz_overlap_limit = 0.02\n"
      "tangential = \"linear_history\"\ntangential_stiffness_ratio = 0.5\n"
      "tangential_damping_ratio = 0.25\nfriction = 0.4\n"
      "rolling = \"sds\"\nrolling_stiffness = 2e4\nrolling_damping = 0.01\n"
      "rolling_friction = 0.05\n"
      "twisting = \"sds\"\ntwisting_stiffness = 3e-3\ntwisting_friction = 1e-4\n");
  const ContactModel& m = c.system.contact;
  EXPECT_EQ(m.normal, dem::NormalLaw::kHertz);
  // k_h = (4/3) E_eff, E_eff = E / (2 (1 - nu^2)) for two spheres of one material.
  EXPECT_NEAR(m.hertz_modulus, 4.0 / 3.0 * 7e7 / (2.0 * (1.0 - 0.0625)), 1e-15 * 5e7);
  EXPECT_EQ(m.hertz_overlap_limit, 0.02);
  EXPECT_EQ(m.tangential, dem::TangentialLaw::kLinearHistory);
  EXPECT_EQ(m.tangential_stiffness_ratio, 0.5);
  EXPECT_EQ(m.tangential_damping_ratio, 0.25);
  EXPECT_EQ(m.friction, 0.4);
  EXPECT_EQ(m.rolling, dem::RollingLaw::kSds);
  EXPECT_EQ(m.rolling_stiffness, 2e4);
  EXPECT_EQ(m.rolling_damping, 0.01);
  EXPECT_EQ(m.rolling_friction, 0.05);
  EXPECT_EQ(m.twisting, dem::TwistingLaw::kSds);
  EXPECT_EQ(m.twisting_stiffness, 3e-3);
  EXPECT_EQ(m.twisting_damping, 0.0);  // the default of sds damping
  EXPECT_EQ(m.twisting_friction, 1e-4);
  // The tangential law alone keeps the defaults of docs/config.md.
  const ContactModel t = parse_contact("tangential = \"linear_history\"\n").system.contact;
  EXPECT_EQ(t.tangential_stiffness_ratio, 2.0 / 7.0);
  EXPECT_EQ(t.tangential_damping_ratio, 0.5);
  EXPECT_EQ(t.friction, 0.5);
  EXPECT_EQ(t.normal, dem::NormalLaw::kLinear);
  EXPECT_EQ(t.rolling, dem::RollingLaw::kNone);
}

// Equal spheres (width_ratio = 1: every radius is <r> = 1e-3) of mass m: the sliding mode has
// omega^2 = k_t (1/m_i + 1/m_j + a_i^2/I_i + a_j^2/I_j) = 7 k_t / m (I = (2/5) m a^2), the normal
// one 2 k / m, the rolling one k_r a_ij^2 (2 / I) = (5/4) k_r / m (a_ij = a/2); no coupling.
constexpr const char* kEqualSpheres = "[particles]\nwidth_ratio = 1\n";
double equal_sphere_mass() {
  return 2000.0 * 4.0 / 3.0 * std::numbers::pi * 1e-9;
}

TEST(ContactConfig, TheFastestModeOfAFrictionalModelSetsTheTimeStep) {
  const double m = equal_sphere_mass(), k = 1e5;
  // k_t = k: sliding (7 k / m) is faster than the normal mode (2 k / m).
  const SimulationConfig sliding = parse_contact(
      "tangential = \"linear_history\"\ntangential_stiffness_ratio = 1\n", kEqualSpheres);
  const double omega_t = std::sqrt(7.0 * k / m);
  EXPECT_NEAR(sliding.system.dt, std::numbers::pi / omega_t / 50.0, 1e-12 * sliding.system.dt);
  // k_r = 10 k: rolling (12.5 k / m) is faster still.
  const SimulationConfig rolling = parse_contact(
      "tangential = \"linear_history\"\ntangential_stiffness_ratio = 1\nrolling = \"sds\"\n"
      "rolling_stiffness = 1e6\nrolling_friction = 0.1\n",
      kEqualSpheres);
  const double omega_r = std::sqrt(1.25 * 1e6 / m);
  EXPECT_NEAR(rolling.system.dt, std::numbers::pi / omega_r / 50.0, 1e-12 * rolling.system.dt);
  // A given dt up to the Verlet limit 2 / omega of the fastest mode is kept as given.
  const double dt = 0.99 * 2.0 / omega_r;
  const SimulationConfig given = parse_contact(
      "rolling = \"sds\"\nrolling_stiffness = 1e6\nrolling_friction = 0.1\n",
      std::string(kEqualSpheres) + "[integration]\ndt = " + common::shortest_number(dt) + "\n");
  EXPECT_EQ(given.system.dt, dt);
}

// The limits of the same equal spheres, each in the message with ostream's 6 digits.
std::string six_digits(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

TEST(ContactConfig, AStepAboveTheFastestModesLimitIsRefusedNamingItAndTheMode) {
  const double m = equal_sphere_mass();
  // Rolling (k_r = 1e6) is the fastest mode; dt = 6e-6 is above its Verlet
  // limit 2 / omega_r (5.2e-6), below the damping limit m / gamma (8.4e-6).
  const double omega_r = std::sqrt(1.25 * 1e6 / m);
  EXPECT_EQ(refusal("rolling = \"sds\"\nrolling_stiffness = 1e6\nrolling_friction = 0.1\n",
                    std::string(kEqualSpheres) + "[integration]\ndt = 6e-6\n"),
            "c.toml:4: integration.dt: time step dt = 6e-06 is above the Verlet stability limit 2 "
            "/ omega = " +
                six_digits(2.0 / omega_r) + " of the fastest (rolling) mode (default " +
                six_digits(std::numbers::pi / omega_r / 50.0) + ")");
  // gamma = 10: the sliding dashpot's rate (gamma_t / gamma) gamma 7 / m = 35 / m is the largest
  // (the normal one is 2 gamma / m = 20 / m); dt = 1e-6 is above 2 / rate but below the Verlet
  // limit of the fastest (sliding, k_t = k: 7 k / m) mode.
  const double omega_t = std::sqrt(7.0 * 1e5 / m);
  EXPECT_EQ(refusal("tangential = \"linear_history\"\ntangential_stiffness_ratio = 1\n",
                    std::string(kEqualSpheres) + "[material]\ndamping = 10\n[integration]\n"
                                                 "dt = 1e-6\n"),
            "c.toml:6: integration.dt: time step dt = 1e-06 is above the explicit-damping limit " +
                six_digits(2.0 * m / 35.0) + " of the contact model (default " +
                six_digits(std::numbers::pi / omega_t / 50.0) +
                "); the fastest (tangential) mode's Verlet limit is " + six_digits(2.0 / omega_t));
}

// examples/friction.toml (docs/config.md, "[contact]") reads into the model it states.
TEST(ContactConfig, TheFrictionalExampleReads) {
  const SimulationConfig c =
      load_simulation_config(DEMCAL_TEST_DATA_DIR "/../../examples/friction.toml");
  const ContactModel& m = c.system.contact;
  EXPECT_EQ(m.normal, dem::NormalLaw::kLinear);
  EXPECT_EQ(m.tangential, dem::TangentialLaw::kLinearHistory);
  EXPECT_EQ(m.tangential_stiffness_ratio, 2.0 / 7.0);
  EXPECT_EQ(m.friction, 0.5);
  EXPECT_EQ(m.rolling, dem::RollingLaw::kSds);
  EXPECT_EQ(m.rolling_stiffness, 2.5e4);
  EXPECT_EQ(m.twisting, dem::TwistingLaw::kNone);
  EXPECT_TRUE(c.system.frictional());
  EXPECT_EQ(c.system.dt,
            dem::contact_time_step(c.system.material, m, c.gas.radii.r_min(), c.gas.radii.r_max())
                .default_dt);
}

// The engine takes the config's options as they are: a frictional System with the config's step.
TEST(ContactConfig, TheEngineRunsTheOptionsOfAFrictionalConfig) {
  const SimulationConfig c = parse_contact(
      "tangential = \"linear_history\"\nrolling = \"sds\"\nrolling_stiffness = 2e4\n"
      "rolling_friction = 0.1\n",
      "[particles]\ncount = 64\n[iso]\nenabled = false\n[uni]\nenabled = false\n");
  std::string error;
  ASSERT_TRUE(c.system.is_valid(&error)) << error;
  ASSERT_TRUE(c.system.frictional());
  dem::Gas gas = dem::random_gas(c.gas);
  dem::System sys(std::move(gas.particles), gas.cell, c.system);
  EXPECT_EQ(sys.dt(), c.system.dt);
  EXPECT_EQ(describe(sys.contact_model()), describe(c.system.contact));
  sys.run(10);
  EXPECT_EQ(sys.steps(), 10);
}

// Friction and rolling resistance on 200 spheres (the config's options and step), compressed by
// 10 % in length from a gas at nu = 0.45 (positive rates extend) until the gas touches; the cell
// keeps compressing.
constexpr const char* kFrictionAndRolling =
    "tangential = \"linear_history\"\nrolling = \"sds\"\nrolling_stiffness = 2e4\n"
    "rolling_friction = 0.1\n";
dem::System compressed(const SimulationConfig& c) {
  dem::Gas gas = dem::random_gas(c.gas);
  dem::System sys(std::move(gas.particles), gas.cell, c.system);
  sys.mutable_cell().set_strain_rates(dem::Vec3::Constant(-0.1 / (1000 * sys.dt())));
  sys.run(1000);
  return sys;
}
constexpr const char* kTwoHundred = "[particles]\ncount = 200\nnu_init = 0.45\n";

// A snapshot of a frictional run (to_snapshot) carries spins, torques and springs: the engine
// restored from it (from_snapshot) continues bitwise, and one without the springs departs.
TEST(ContactConfig, AFrictionalSnapshotContinuesBitwise) {
  const SimulationConfig c = parse_contact(kFrictionAndRolling, kTwoHundred);
  dem::System whole = compressed(c);
  const records::Snapshot snap = to_snapshot("half", whole);
  ASSERT_EQ(snap.wx.size(), snap.x.size());
  ASSERT_GT(snap.contact_i.size(), 0U);
  dem::System resumed = from_snapshot(snap, c.system);
  resumed.mutable_cell().set_strain_rates(whole.cell().strain_rates());
  records::Snapshot forgetful = snap;
  forgetful.contact_i.clear();
  forgetful.contact_j.clear();
  forgetful.contact_history.clear();
  dem::System departs = from_snapshot(forgetful, c.system);
  departs.mutable_cell().set_strain_rates(whole.cell().strain_rates());
  whole.run(200);
  resumed.run(200);
  departs.run(200);
  const dem::Particles &a = whole.particles(), &b = resumed.particles();
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.vx, b.vx);
  EXPECT_EQ(a.wz, b.wz);
  EXPECT_EQ(a.tz, b.tz);
  EXPECT_NE(a.wz, departs.particles().wz);
}

// Every law and parameter of two models alike (describe() names them all, shortest round trip).
void expect_same_model(const ContactModel& a, const ContactModel& b) {
  EXPECT_EQ(describe(a), describe(b));
  EXPECT_EQ(a.normal, b.normal);
  EXPECT_EQ(a.hertz_modulus, b.hertz_modulus);
  EXPECT_EQ(a.hertz_overlap_limit, b.hertz_overlap_limit);
  EXPECT_EQ(a.tangential, b.tangential);
  EXPECT_EQ(a.tangential_stiffness_ratio, b.tangential_stiffness_ratio);
  EXPECT_EQ(a.tangential_damping_ratio, b.tangential_damping_ratio);
  EXPECT_EQ(a.friction, b.friction);
  EXPECT_EQ(a.rolling, b.rolling);
  EXPECT_EQ(a.rolling_stiffness, b.rolling_stiffness);
  EXPECT_EQ(a.rolling_damping, b.rolling_damping);
  EXPECT_EQ(a.rolling_friction, b.rolling_friction);
  EXPECT_EQ(a.twisting, b.twisting);
  EXPECT_EQ(a.twisting_stiffness, b.twisting_stiffness);
  EXPECT_EQ(a.twisting_damping, b.twisting_damping);
  EXPECT_EQ(a.twisting_friction, b.twisting_friction);
}

TEST(ContactProvenance, ARecordWrittenWithAFrictionalModelReadsBackItsModel) {
  const testing::Scratch dir;
  const SimulationConfig c = parse_contact(
      "normal = \"hertz\"\nyoungs_modulus = 7e7\npoisson_ratio = 0.25\n"
      "tangential = \"linear_history\"\nfriction = 0.3\n"
      "rolling = \"sds\"\nrolling_stiffness = 2e4\nrolling_damping = 0.01\n"
      "rolling_friction = 0.05\n"
      "twisting = \"sds\"\ntwisting_stiffness = 3e-3\ntwisting_friction = 1e-4\n");
  const records::RunRecord header = run_header(c);
  // The laws as the indices of docs/data-format.md: hertz 1, linear_history 1, sds 1, sds 1.
  EXPECT_EQ(header.parameters.at("contact.normal"), 1.0);
  EXPECT_EQ(header.parameters.at("contact.tangential"), 1.0);
  EXPECT_EQ(header.parameters.at("contact.rolling"), 1.0);
  EXPECT_EQ(header.parameters.at("contact.twisting"), 1.0);
  EXPECT_EQ(header.parameters.at("contact.friction"), 0.3);
  const std::string path = dir.path("run.h5");
  records::write_run(header, path);
  const records::RunRecord back = records::read_run(path);
  expect_same_model(load_contact_model(back.parameters), c.system.contact);
  // A frictionless run names its laws, and only them.
  const records::RunRecord plain = run_header(parse_simulation_config("", "c.toml"));
  std::size_t contact_keys = 0;
  for (const auto& [key, value] : plain.parameters) {
    contact_keys += key.rfind("contact.", 0) == 0 ? 1 : 0;
  }
  EXPECT_EQ(contact_keys, 4U);
  EXPECT_EQ(plain.parameters.at("contact.normal"), 0.0);
  EXPECT_EQ(plain.parameters.at("contact.twisting"), 0.0);
  expect_same_model(load_contact_model(plain.parameters), ContactModel{});
}

TEST(ContactProvenance, RecordsWithoutTheModelReadAsFrictionless) {
  // The shipped records were written before the model was stored.
  const records::RunRecord old = records::read_run(DEMCAL_TEST_DATA_DIR "/../../data/paper.h5");
  ASSERT_FALSE(old.parameters.empty());
  EXPECT_EQ(old.parameters.count("contact.normal"), 0U);
  expect_same_model(load_contact_model(old.parameters), ContactModel{});
  expect_same_model(load_contact_model({}), ContactModel{});
}

TEST(ContactProvenance, ABrokenModelInTheRecordsIsRefusedNamingTheParameter) {
  const std::map<std::string, double> good =
      run_header(parse_contact(
                     "tangential = \"linear_history\"\nrolling = \"sds\"\nrolling_stiffness = 2e4\n"
                     "rolling_friction = 0.05\n"))
          .parameters;
  ASSERT_NO_THROW(static_cast<void>(load_contact_model(good)));
  struct Case {
    std::string key;
    double value;  // NaN: the parameter removed
    std::string message;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Case cases[] = {
      {"contact.rolling", 2.0,
       "records parameter contact.rolling = 2: expected 0 (none) or 1 (sds)"},
      {"contact.tangential", 0.5,
       "records parameter contact.tangential = 0.5: expected 0 (none) or 1 (linear_history)"},
      {"contact.normal", -1.0,
       "records parameter contact.normal = -1: expected 0 (linear) or 1 (hertz)"},
      {"contact.twisting", nan,
       "records parameter contact.twisting is missing (records with contact.* parameters name "
       "all four laws)"},
      {"contact.friction", nan,
       "records parameter contact.friction is missing: contact.tangential = 1 (linear_history) "
       "needs it"},
      {"contact.friction", -1.0,
       "records parameter contact.friction = -1: expected a finite value >= 0"},
      {"contact.rolling_stiffness", 0.0,
       "records parameter contact.rolling_stiffness = 0: expected a finite value > 0"},
  };
  for (const Case& c : cases) {
    std::map<std::string, double> p = good;
    if (std::isnan(c.value)) {
      p.erase(c.key);
    } else {
      p[c.key] = c.value;
    }
    try {
      static_cast<void>(load_contact_model(p));
      ADD_FAILURE() << c.key << " = " << c.value << " accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()), c.message);
    }
  }
  // NaN as a law or a parameter.
  std::map<std::string, double> p = good;
  p["contact.normal"] = nan;
  EXPECT_THROW(static_cast<void>(load_contact_model(p)), std::runtime_error);
  p = good;
  p["contact.rolling_damping"] = nan;
  EXPECT_THROW(static_cast<void>(load_contact_model(p)), std::runtime_error);
}

// The frictional columns: after the standard ones only for a frictional run, with the values of
// the sample's measurements.
TEST(FrictionalColumns, AFrictionalRecordHoldsThemAfterTheStandardColumns) {
  const dem::TestPlan plan{"iso", "iso", dem::Vec3(1.0, 1.0, 1.0), "prepared", {}, 0};
  const records::TestRecord plain = empty_record(plan);
  ASSERT_EQ(plain.series.columns().size(), records::kStandardColumns.size());
  for (const records::ColumnSpec& c : records::kFrictionalColumns) {
    EXPECT_FALSE(plain.series.has(c.column)) << c.name;
  }
  const records::TestRecord rec = empty_record(plan, true);
  const std::vector<records::Series>& cols = rec.series.columns();
  ASSERT_EQ(cols.size(), records::kColumnCount);
  for (std::size_t i = 0; i < records::kFrictionalColumns.size(); ++i) {
    const records::ColumnSpec& c = records::kFrictionalColumns[i];
    EXPECT_EQ(cols[records::kStandardColumns.size() + i].name, c.name);
    EXPECT_EQ(cols[records::kStandardColumns.size() + i].unit, c.unit);
    EXPECT_EQ(records::find_column(c.name), c.column);
    EXPECT_EQ(records::column_name(c.column), c.name);
  }
  // A contact stress with the antisymmetric part A_yz = 1, A_zx = -2, A_xy = 3 on a symmetric one.
  dem::Sample s;
  s.m.sliding_fraction = 0.25;
  s.m.rotational_kinetic_energy = 7.5;
  s.m.stress.contact << 10.0, 4.0 + 3.0, 6.0 - (-2.0), 4.0 - 3.0, 20.0, 5.0 + 1.0, 6.0 + (-2.0),
      5.0 - 1.0, 30.0;
  const std::vector<double> row = standard_row(s, true);
  ASSERT_EQ(row.size(), records::kColumnCount);
  EXPECT_EQ(standard_row(s).size(), records::kStandardColumns.size());
  records::TestRecord filled = rec;
  filled.series.append_row(row);
  EXPECT_EQ(filled.series.at(records::Column::kSlidingFraction).values.front(), 0.25);
  EXPECT_EQ(filled.series.at(records::Column::kERot).values.front(), 7.5);
  EXPECT_EQ(filled.series.at(records::Column::kSigmaAYz).values.front(), 1.0);
  EXPECT_EQ(filled.series.at(records::Column::kSigmaAZx).values.front(), -2.0);
  EXPECT_EQ(filled.series.at(records::Column::kSigmaAXy).values.front(), 3.0);
  // The standard columns keep their meaning: sigma_c_xy is the (x, y) element.
  EXPECT_EQ(filled.series.at(records::Column::kSigmaCXy).values.front(), 7.0);
}

// The columns of a measured frictional state: E_rot is sum 1/2 (2/5 m r^2) w^2 of the particles,
// the antisymmetric components are those of the measured contact stress.
TEST(FrictionalColumns, AMeasuredFrictionalStateFillsThem) {
  const dem::System sys = compressed(parse_contact(kFrictionAndRolling, kTwoHundred));
  dem::Sample s;
  s.m = dem::measure(sys);
  const std::vector<double> row = standard_row(s, true);
  records::TestRecord rec = empty_record({"iso", "iso", dem::Vec3::Ones(), "", {}, 0}, true);
  rec.series.append_row(row);
  const auto value = [&](records::Column col) { return rec.series.at(col).values.front(); };
  const dem::Particles& p = sys.particles();
  double e_rot = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double mass = 2000.0 * 4.0 / 3.0 * std::numbers::pi * std::pow(p.radius[i], 3);
    const double inertia = 0.4 * mass * p.radius[i] * p.radius[i];
    e_rot += 0.5 * inertia * (p.wx[i] * p.wx[i] + p.wy[i] * p.wy[i] + p.wz[i] * p.wz[i]);
  }
  ASSERT_GT(e_rot, 0.0);  // the collisions set the spheres spinning
  EXPECT_NEAR(value(records::Column::kERot), e_rot, 1e-12 * e_rot);
  const double sliding = value(records::Column::kSlidingFraction);
  EXPECT_GE(sliding, 0.0);
  EXPECT_LE(sliding, 1.0);
  const dem::Mat3& sc = s.m.stress.contact;
  EXPECT_EQ(value(records::Column::kSigmaAYz), 0.5 * (sc(1, 2) - sc(2, 1)));
  EXPECT_EQ(value(records::Column::kSigmaAZx), 0.5 * (sc(2, 0) - sc(0, 2)));
  EXPECT_EQ(value(records::Column::kSigmaAXy), 0.5 * (sc(0, 1) - sc(1, 0)));
}

// docs/data-format.md, "Frictional series columns", is records::kFrictionalColumns row for row.
TEST(FrictionalColumns, DocsTableIsTheSchemas) {
  std::ifstream in(DEMCAL_TEST_DATA_DIR "/../../docs/data-format.md");
  ASSERT_TRUE(in);
  const std::string docs((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string table = "| frictional column | unit | meaning |\n|---|---|---|\n";
  for (const records::ColumnSpec& c : records::kFrictionalColumns) {
    table.append("| ").append(c.name).append(" | ").append(c.unit).append(" | ");
    table.append(c.meaning).append(" |\n");
  }
  // The whole table, ended by a blank line: no row more, none less.
  EXPECT_NE(docs.find(table + "\n"), std::string::npos)
      << "docs/data-format.md should hold the table of records::kFrictionalColumns:\n"
      << table;
}

}  // namespace
}  // namespace demcal::run
