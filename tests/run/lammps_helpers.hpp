#pragma once
// For the tests of the LAMMPS export and import: text dump frames as the exported decks write
// them (demcal/run/lammps_io.hpp) and a small programme to export.
#include <cstdint>
#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>
#include <string>

#include "demcal/run/lammps_io.hpp"

namespace demcal::run::lammps::testing {

// A valid dump frame of n <= 343 atoms of `radius` at rest at `step` in the box [0, L) (default
// 0.02 per side, the size of the tiny programme's: a far larger box would give the importer's
// neighbour list millions of cells), with every number to 17 digits. The atoms sit on a grid of
// 7^3 sites: no contacts while 2 radius < L / 7.
inline std::string frame(std::int64_t step, int n, double lx = 0.02, double ly = 0.02,
                         double lz = 0.02, double radius = 0.001) {
  std::ostringstream os;
  os.precision(17);
  os << "ITEM: TIMESTEP\n"
     << step << "\nITEM: NUMBER OF ATOMS\n"
     << n << "\nITEM: BOX BOUNDS pp pp pp\n0 " << lx << "\n0 " << ly << "\n0 " << lz
     << "\nITEM: ATOMS " << kDumpColumns << "\n";
  for (int i = 0; i < n; ++i) {
    os << i + 1 << ' ' << radius << ' ' << lx * (i % 7 + 0.5) / 7 << ' '
       << ly * (i / 7 % 7 + 0.5) / 7 << ' ' << lz * (i / 49 % 7 + 0.5) / 7 << " 0 0 0\n";
  }
  return os.str();
}

// tests/data/tiny.toml (N = 250) without the uniaxial test and with one snapshot on the
// decompression (so: prepare, iso, d2_nu0.700, d3_nu0.700), plus `extra` at the end.
inline std::string small_programme(const std::string& extra = "") {
  std::ifstream in(DEMCAL_TEST_DATA_DIR "/tiny.toml", std::ios::binary);
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto replace = [&](const std::string& from, const std::string& to) {
    const auto at = s.find(from);
    if (at == std::string::npos) {
      throw std::runtime_error("tiny.toml has no '" + from + "'");
    }
    s.replace(at, from.size(), to);
  };
  replace("[uni]\n", "[uni]\nenabled = false\n");
  replace("snapshots = [0.70, 0.74]", "snapshots = [0.70]");
  return s + extra;
}

// A [contact] table with every law but Hertz's, its parameters distinct.
inline constexpr const char* kFrictionalContact =
    "[contact]\ntangential = \"linear_history\"\nfriction = 0.3\n"
    "tangential_damping_ratio = 0.25\nrolling = \"sds\"\nrolling_stiffness = 2.0\n"
    "rolling_friction = 0.05\ntwisting = \"sds\"\ntwisting_stiffness = 1e-6\n"
    "twisting_friction = 1e-4\n";

}  // namespace demcal::run::lammps::testing
