#pragma once
// LAMMPS files for demcal's model: the data file of a state, the input commands of the contact
// model and their reading back, and a reader of the text dumps the exported decks write. Used by
// `demcal export lammps`, `demcal import lammps` and bench/compare-lammps (bench_lammps_state).
//
// The model in LAMMPS (GRANULAR package, units si, which for LAMMPS is any consistent system):
//   pair_style granular with the `pair_coeff * *` of dem::lammps_pair_coeff(): normal model
//   hooke k gamma (or hertz k_h gamma) with "damping velocity" (force gamma v_n, not scaled by the
//   mass), tangential linear_nohistory 0 0 (no friction) or linear_history k_t x_gamma_t mu,
//   rolling and twisting sds when the model has them, limit_damping when the material clips the
//   attractive total normal force; fix viscous gamma_b (-gamma_b v on each particle); velocity
//   Verlet with spins (fix nve/sphere); the same time step, the same Verlet skin, a list checked
//   every step. Masses are density * 4/3 pi r^3 in both codes.
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "demcal/dem/contact_model.hpp"
#include "demcal/dem/material.hpp"
#include "demcal/dem/particles.hpp"
#include "demcal/dem/types.hpp"

namespace demcal::run::lammps {

// Writes particles (positions in [0, L), fluctuation velocities) in the box [0, L) as a LAMMPS
// data file for atom_style sphere (diameter, density), with every number to round-trip
// precision. The Velocities lines are "id vx vy vz wx wy wz": the angular velocities of rotating
// particles (Particles::rotates()), zero spins otherwise. Throws std::runtime_error naming the file
// when it cannot be written.
void write_data(const dem::Particles& p, const dem::Vec3& lengths, double density,
                const std::string& title, const std::string& path);

// `v` with 17 significant digits, which a double reads back exactly.
std::string exact_number(double v);

// The commands after read_data that set up demcal's contact model (`pair_style granular`,
// `pair_coeff * *` of dem::lammps_pair_coeff()), the background damping, the integrator
// (nve/sphere, which integrates the spins a frictional model needs), the time step and the
// neighbour list (skin in length units). The decks declare `atom_style sphere` and `comm_modify
// vel yes`, which every granular model needs.
std::string model_commands(const dem::Material& m, double skin, double dt,
                           const dem::ContactModel& contact = {});

// What model_commands() says of the model, read back from the text of its commands:
// `pair_style granular` and the `pair_coeff * *` arguments that dem::lammps_pair_coeff() writes.
// Sets *model's laws and their parameters (the tangential stiffness as k_t / material.stiffness;
// hertz_overlap_limit, which LAMMPS does not take, is kept) and material->stiffness (hooke),
// damping and clip_attraction (limit_damping); the rest of both is kept; *pair_coeff (if given)
// receives the arguments as written, one blank between words. Returns "" or what is wrong,
// naming the line and the word: another pair style, a normal, damping, tangential, rolling or
// twisting model that demcal does not run, a number missing or not finite.
std::string read_model_commands(const std::string& text, dem::Material* material,
                                dem::ContactModel* model, std::string* pair_coeff = nullptr);

// The per-atom columns of the exported decks' dumps, in order.
inline constexpr const char* kDumpColumns = "id radius x y z vx vy vz";

// One frame of a text dump ("dump custom ... id radius x y z vx vy vz").
struct DumpFrame {
  std::int64_t step = 0;
  dem::Vec3 lo = dem::Vec3::Zero(), hi = dem::Vec3::Zero();
  std::vector<std::int64_t> id;
  std::vector<double> radius, x, y, z, vx, vy, vz;
  [[nodiscard]] std::size_t size() const { return id.size(); }
};

// Reads the frames of a text dump one at a time. Every malformed or truncated part is a
// std::runtime_error "FILE:LINE: expected WHAT, found ...".
class DumpReader {
 public:
  // Throws when the file cannot be opened.
  explicit DumpReader(const std::string& path);
  // The next frame; false at the end of the file.
  bool next(DumpFrame& frame);
  [[nodiscard]] const std::string& path() const { return path_; }

 private:
  [[noreturn]] void fail(const std::string& expected, const std::string& found) const;
  bool getline(std::string& line);
  void expect_item(const std::string& item);

  std::string path_;
  std::ifstream in_;
  std::int64_t line_no_ = 0;
};

}  // namespace demcal::run::lammps
