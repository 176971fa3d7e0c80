#pragma once
// Particle store: structure of arrays so the hot loops stream through flat, contiguous memory.
#include <array>
#include <cstddef>
#include <vector>

namespace demcal::dem {

struct Particles {
  // Positions in the lab frame, wrapped into the periodic cell [0, L_k).
  std::vector<double> x, y, z;
  // Velocities: fluctuations about the affine flow of the cell (the affine part is not stored).
  std::vector<double> vx, vy, vz;
  // Forces of the current step (contact and background damping).
  std::vector<double> fx, fy, fz;
  std::vector<double> radius, mass, inv_mass;

  [[nodiscard]] std::size_t size() const { return radius.size(); }

  // Every per-particle array, for code that treats them all alike (reordering, memory).
  [[nodiscard]] std::array<std::vector<double>*, 12> arrays() {
    return {&x, &y, &z, &vx, &vy, &vz, &fx, &fy, &fz, &radius, &mass, &inv_mass};
  }
  [[nodiscard]] std::array<const std::vector<double>*, 12> arrays() const {
    return {&x, &y, &z, &vx, &vy, &vz, &fx, &fy, &fz, &radius, &mass, &inv_mass};
  }

  // Appends a particle at rest with the given radius; its mass is density * 4/3 pi r^3.
  void add(double px, double py, double pz, double r, double density);

  // Sets every force to zero.
  void clear_forces();

  // Reorders all arrays so that new index k holds old particle order[k].
  void permute(const std::vector<std::size_t>& order);
};

// Volume of a sphere of radius r.
[[nodiscard]] double sphere_volume(double r);

}  // namespace demcal::dem
