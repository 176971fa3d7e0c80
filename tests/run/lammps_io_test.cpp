// The LAMMPS file formats of run/lammps_io.hpp: the dump reader (frames in order, every
// malformed part named with file and line), the exact numbers, the data file, and the contact
// model of the commands written and read back.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "demcal/run/lammps_io.hpp"
#include "helpers.hpp"
#include "lammps_helpers.hpp"

namespace demcal::run::lammps {
namespace {

using run::testing::Scratch;
using testing::frame;

// The dump reader on its own: frames in order, and every malformed part named with file and
// line.
TEST(DumpReader, ReadsFramesAndNamesEveryMalformedPart) {
  const Scratch scratch;
  auto write_file = [&](const std::string& name, const std::string& text) {
    const std::string p = scratch.path(name);
    std::ofstream(p, std::ios::binary) << text;
    return p;
  };
  const std::string path = write_file("reader.dump", frame(0, 3) + "\n" + frame(500, 3));
  DumpReader reader(path);
  DumpFrame f;
  ASSERT_TRUE(reader.next(f));
  EXPECT_EQ(f.step, 0);
  EXPECT_EQ(f.size(), 3u);
  EXPECT_EQ(f.id[2], 3);
  EXPECT_DOUBLE_EQ(f.radius[1], 0.001);
  EXPECT_DOUBLE_EQ(f.hi.z(), 0.02);
  ASSERT_TRUE(reader.next(f));
  EXPECT_EQ(f.step, 500);
  EXPECT_FALSE(reader.next(f));

  auto error_of = [&](const std::string& text) {
    const std::string p = write_file("bad.dump", text);
    try {
      DumpReader r(p);
      DumpFrame g;
      while (r.next(g)) {
      }
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string f3 = frame(7, 3);
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = f3;
    t.replace(t.rfind(from), from.size(), to);  // the last: the last atom line
    return t;
  };
  struct Case {
    std::string text, line, expected;
  };
  const std::vector<Case> cases = {
      {"garbage\n", ":1:", "expected \"ITEM: TIMESTEP\""},
      {"ITEM: TIMESTEP\nseven\n", ":2:", "expected a time step"},
      {replaced("ITEM: NUMBER OF ATOMS\n3", "ITEM: NUMBER OF ATOMS\n-3"),
       ":4:", "expected the number of atoms"},
      {replaced("0 0.02\n0 0.02\n0 0.02", "0 0.02\n0.02 0\n0 0.02"), ":7:", "lo < hi"},
      {replaced("id radius x y z vx vy vz", "id type x y z"), ":9:", "ITEM: ATOMS id radius"},
      {replaced(" 0 0 0\n", " nan 0 0\n"), ":12:", "expected 8 numbers"},
      {replaced(" 0 0 0\n", "\n"), ":12:", "expected 8 numbers"},
      {f3.substr(0, f3.size() - 10), ":12:", "truncated dump"},
      {f3.substr(0, f3.rfind("\n3 0.001") + 1), ":11:", "expected 3 atom lines (2 read)"},
      {f3.substr(0, f3.find("ITEM: BOX")), ":4:", "truncated dump"},
  };
  for (const Case& c : cases) {
    const std::string e = error_of(c.text);
    EXPECT_NE(e.find("bad.dump" + c.line), std::string::npos) << e;
    EXPECT_NE(e.find(c.expected), std::string::npos) << e;
  }
}

// 17 significant digits read back as the same double, for values a shorter form would round.
TEST(ExactNumber, ReadsBackBitwise) {
  for (const double v :
       {0.1, 1.0 / 3.0, -2.0 / 7.0 * 1e5, 6.02214076e23, 2.2250738585072014e-308, 1e308}) {
    EXPECT_EQ(std::stod(exact_number(v)), v) << exact_number(v);
  }
}

// The data file of two particles: LAMMPS's atom_style sphere line "id type diameter density x y
// z" and the velocities, read back by hand.
TEST(DataFile, HoldsDiameterDensityPositionsAndVelocitiesExactly) {
  const Scratch scratch;
  dem::Particles p;
  p.add(0.1, 0.2, 1.0 / 3.0, 0.05, 2500.0);
  p.add(0.7, 0.8, 0.9, 1.0 / 7.0, 2500.0);
  p.vx[1] = -1.0 / 11.0;
  const std::string path = scratch.path("state.data");
  write_data(p, dem::Vec3(1.0, 2.0, 3.0), 2500.0, "title", path);
  std::ifstream in(path);
  std::string line;
  std::vector<std::string> lines;
  while (std::getline(in, line)) {
    lines.push_back(line);
  }
  ASSERT_GE(lines.size(), 18u);
  EXPECT_EQ(lines[0], "title");
  EXPECT_EQ(lines[2], "2 atoms");
  EXPECT_EQ(lines[6], "0 2 ylo yhi");
  EXPECT_EQ(lines[9], "Atoms # sphere");
  std::istringstream atom(lines[12]);
  int id = 0, type = 0;
  double diameter = 0, density = 0, x = 0, y = 0, z = 0;
  atom >> id >> type >> diameter >> density >> x >> y >> z;
  EXPECT_EQ(id, 2);
  EXPECT_EQ(type, 1);
  EXPECT_EQ(diameter, 2.0 / 7.0);
  EXPECT_EQ(density, 2500.0);
  EXPECT_EQ(z, 0.9);
  std::istringstream velocity(lines[17]);
  double vx = 0;
  velocity >> id >> vx;
  EXPECT_EQ(id, 2);
  EXPECT_EQ(vx, -1.0 / 11.0);
}

// Models with every law of dem::ContactModel, their parameters all distinct.
std::vector<std::pair<dem::Material, dem::ContactModel>> models() {
  dem::Material m;
  m.stiffness = 1.25e5;
  m.damping = 0.75;
  m.background_damping = 0.125;
  dem::ContactModel linear;
  dem::ContactModel friction;
  friction.tangential = dem::TangentialLaw::kLinearHistory;
  friction.tangential_stiffness_ratio = 2.0 / 7.0;
  friction.tangential_damping_ratio = 0.3;
  friction.friction = 0.45;
  dem::ContactModel all = friction;
  all.normal = dem::NormalLaw::kHertz;
  all.hertz_modulus = 3.5e7;
  all.rolling = dem::RollingLaw::kSds;
  all.rolling_stiffness = 2.5e4;
  all.rolling_damping = 0.01;
  all.rolling_friction = 0.1;
  all.twisting = dem::TwistingLaw::kSds;
  all.twisting_stiffness = 1.5e-3;
  all.twisting_damping = 2e-4;
  all.twisting_friction = 0.05;
  dem::Material clipped = m;
  clipped.clip_attraction = true;
  return {{m, linear}, {m, friction}, {m, all}, {clipped, all}};
}

// What model_commands() writes, read_model_commands() reads back as the same material and model.
TEST(ModelCommands, ReadBackTheContactModelTheyWrite) {
  for (const auto& [m, c] : models()) {
    const std::string text = model_commands(m, 1e-4, 1e-6, c);
    dem::Material rm;  // other k, gamma, clipping than m
    rm.stiffness = 1.0;
    rm.damping = 0.0;
    rm.clip_attraction = !m.clip_attraction;
    dem::ContactModel rc;
    rc.hertz_overlap_limit = 0.02;  // not in the commands: kept
    std::string args;
    ASSERT_EQ(read_model_commands(text, &rm, &rc, &args), "") << text;
    EXPECT_EQ(args, dem::lammps_pair_coeff(m, c));
    EXPECT_EQ(rm.damping, m.damping);
    EXPECT_EQ(rm.clip_attraction, m.clip_attraction);
    EXPECT_EQ(rc.normal, c.normal);
    if (c.normal == dem::NormalLaw::kHertz) {
      EXPECT_EQ(rc.hertz_modulus, c.hertz_modulus);
      rm.stiffness = m.stiffness;  // hertz gives no k; k_t / k needs the config's
      ASSERT_EQ(read_model_commands(text, &rm, &rc), "");
    } else {
      EXPECT_EQ(rm.stiffness, m.stiffness);
    }
    EXPECT_EQ(rc.hertz_overlap_limit, 0.02);
    EXPECT_EQ(rc.tangential, c.tangential);
    EXPECT_EQ(rc.rolling, c.rolling);
    EXPECT_EQ(rc.twisting, c.twisting);
    if (c.tangential != dem::TangentialLaw::kNone) {
      EXPECT_NEAR(rc.tangential_stiffness_ratio, c.tangential_stiffness_ratio, 1e-15);
      EXPECT_EQ(rc.tangential_damping_ratio, c.tangential_damping_ratio);
      EXPECT_EQ(rc.friction, c.friction);
    }
    if (c.rolling != dem::RollingLaw::kNone) {
      EXPECT_EQ(rc.rolling_stiffness, c.rolling_stiffness);
      EXPECT_EQ(rc.rolling_damping, c.rolling_damping);
      EXPECT_EQ(rc.rolling_friction, c.rolling_friction);
    }
    if (c.twisting != dem::TwistingLaw::kNone) {
      EXPECT_EQ(rc.twisting_stiffness, c.twisting_stiffness);
      EXPECT_EQ(rc.twisting_damping, c.twisting_damping);
      EXPECT_EQ(rc.twisting_friction, c.twisting_friction);
    }
  }
}

// A pair style or a model demcal does not run is named, with its line; nothing is changed.
TEST(ModelCommands, RefuseWhatDemcalDoesNotRun) {
  const auto cases_of = models();
  const auto& [m, c] = cases_of[1];  // linear with friction
  const std::string text = model_commands(m, 1e-4, 1e-6, c);
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const auto at = t.find(from);
    if (at == std::string::npos) {
      return "no '" + from + "' in the commands";
    }
    t.replace(at, from.size(), to);
    dem::Material rm = m;
    dem::ContactModel rc;
    const std::string e = read_model_commands(t, &rm, &rc);
    EXPECT_EQ(rc.tangential, dem::TangentialLaw::kNone) << "changed by a refused text";
    return e;
  };
  struct Case {
    std::string from, to, expected;
  };
  const std::vector<Case> cases = {
      {"pair_style granular", "pair_style gran/hooke/history",
       "line 1: 'pair_style gran/hooke/history' is not a pair style demcal runs"},
      {"pair_style granular", "pair_style granular extra", "is not a pair style demcal runs"},
      {"* * hooke", "* * jkr", "line 2: normal model 'jkr' is not one demcal runs (hooke, hertz)"},
      {"damping velocity", "damping tsuji", "damping model 'tsuji' is not one demcal runs"},
      {"tangential linear_history", "tangential mindlin",
       "tangential model 'mindlin' is not one demcal runs"},
      {"damping velocity", "damping velocity rolling marshall", "rolling model 'marshall'"},
      {"damping velocity", "damping velocity synchronized_verlet", "keyword 'synchronized_verlet'"},
      {"damping velocity", "", "expected 'damping velocity'"},
      {" 0.45", " fast", "expected mu (a number), found 'fast'"},
      {" 0.45", "", "expected mu, found the end of the line"},
      {"pair_coeff * *", "pair_coeff 1 1", "expected 'pair_coeff * * ...'"},
      {"pair_coeff", "#pair_coeff", "expected the lines 'pair_style granular' and"},
  };
  for (const Case& k : cases) {
    const std::string e = replaced(k.from, k.to);
    EXPECT_NE(e.find(k.expected), std::string::npos) << k.to << ": " << e;
  }
}

}  // namespace
}  // namespace demcal::run::lammps
