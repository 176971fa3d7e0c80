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
  // Rotational degrees of freedom, only for contact laws with torques (empty until
  // enable_rotation(), so that a frictionless engine holds none): angular velocities, the torques
  // of the current step, and the inverse moments of inertia 1 / (2/5 m r^2) of solid spheres.
  std::vector<double> wx, wy, wz, tx, ty, tz, inv_inertia;

  [[nodiscard]] std::size_t size() const { return radius.size(); }
  [[nodiscard]] bool rotates() const { return rotating_; }
  // Allocates the rotational arrays: every particle at rest, no torque. Idempotent.
  void enable_rotation();

  // Every per-particle array of translation, for code that treats them all alike (reordering,
  // memory), and the rotational ones (empty unless rotates()).
  [[nodiscard]] std::array<std::vector<double>*, 12> arrays() {
    return {&x, &y, &z, &vx, &vy, &vz, &fx, &fy, &fz, &radius, &mass, &inv_mass};
  }
  [[nodiscard]] std::array<const std::vector<double>*, 12> arrays() const {
    return {&x, &y, &z, &vx, &vy, &vz, &fx, &fy, &fz, &radius, &mass, &inv_mass};
  }
  [[nodiscard]] std::array<std::vector<double>*, 7> rotational_arrays() {
    return {&wx, &wy, &wz, &tx, &ty, &tz, &inv_inertia};
  }
  [[nodiscard]] std::array<const std::vector<double>*, 7> rotational_arrays() const {
    return {&wx, &wy, &wz, &tx, &ty, &tz, &inv_inertia};
  }

  // Appends a particle at rest with the given radius; its mass is density * 4/3 pi r^3.
  void add(double px, double py, double pz, double r, double density);

  // Sets every force (and torque) to zero.
  void clear_forces();
  // Half kick of the angular velocities, w += h t / I (h = dt/2); nothing unless rotates().
  void kick_rotation(double h);

  // Reorders all arrays so that new index k holds old particle order[k].
  void permute(const std::vector<std::size_t>& order);

 private:
  bool rotating_ = false;
};

// Volume of a sphere of radius r.
[[nodiscard]] double sphere_volume(double r);
// 1 / I of a solid sphere of mass m and radius r, I = 2/5 m r^2.
[[nodiscard]] double solid_sphere_inverse_inertia(double m, double r);

}  // namespace demcal::dem
