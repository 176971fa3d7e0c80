#pragma once
// Initial states: polydisperse radii and a random non-overlapping gas, reproducible from a seed.
#include <cstdint>
#include <string>
#include <vector>

#include "demcal/dem/cell.hpp"
#include "demcal/dem/particles.hpp"

namespace demcal::dem {

// A small, portable random generator (xoshiro256**, seeded by splitmix64) so that the same seed
// gives the same numbers on every platform and standard library.
class Random {
 public:
  explicit Random(std::uint64_t seed);
  std::uint64_t next();
  // Uniform in [0, 1) with 53 random bits.
  double uniform();
  double uniform(double a, double b) { return a + (b - a) * uniform(); }

 private:
  std::uint64_t s_[4];
};

// Radii uniform in [r_min, r_max] with mean <r> and width ratio w = r_max / r_min (w = 1 is
// monodisperse): r_min = 2 <r> / (1 + w).
struct RadiusDistribution {
  double mean = 1e-3;
  double width_ratio = 3.0;
  [[nodiscard]] double r_min() const { return 2.0 * mean / (1.0 + width_ratio); }
  [[nodiscard]] double r_max() const { return width_ratio * r_min(); }
  bool is_valid(std::string* error) const;
};

struct GasOptions {
  std::size_t count = 1000;
  RadiusDistribution radii;
  double volume_fraction = 0.3;  // nu of the gas; random insertion works up to about 0.35
  Vec3 aspect{1.0, 1.0, 1.0};    // box shape L_x : L_y : L_z
  double density = 2000.0;
  std::uint64_t seed = 1;
  int max_attempts_per_particle = 100000;
  bool is_valid(std::string* error) const;
};

struct Gas {
  Particles particles;
  PeriodicCell cell;
};

// Random sequential insertion, largest radii first, into a cell sized for the target volume
// fraction; particles at rest. Throws std::runtime_error when a particle cannot be placed.
[[nodiscard]] Gas random_gas(const GasOptions& options);

}  // namespace demcal::dem
