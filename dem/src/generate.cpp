#include "demcal/dem/generate.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <sstream>
#include <stdexcept>

namespace demcal::dem {

namespace {
std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
std::uint64_t rotl(std::uint64_t x, int k) {
  return (x << k) | (x >> (64 - k));
}
}  // namespace

Random::Random(std::uint64_t seed) {
  for (auto& s : s_) {
    s = splitmix64(seed);
  }
}

std::uint64_t Random::next() {
  const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

double Random::uniform() {
  return static_cast<double>(next() >> 11) * 0x1.0p-53;
}

bool RadiusDistribution::is_valid(std::string* error) const {
  if (!(std::isfinite(mean) && mean > 0.0)) {
    if (error) {
      *error = "radii.mean must be finite and > 0";
    }
    return false;
  }
  if (!(std::isfinite(width_ratio) && width_ratio >= 1.0)) {
    if (error) {
      *error = "radii.width_ratio (r_max / r_min) must be finite and >= 1";
    }
    return false;
  }
  return true;
}

bool GasOptions::is_valid(std::string* error) const {
  if (!radii.is_valid(error)) {
    return false;
  }
  auto fail = [error](const std::string& msg) {
    if (error) {
      *error = msg;
    }
    return false;
  };
  if (count < 2) {
    return fail("gas.count must be at least 2");
  }
  if (!(volume_fraction > 0.0 && volume_fraction <= 0.45)) {
    return fail("gas.volume_fraction must be in (0, 0.45] (random insertion jams above)");
  }
  if (!(density > 0.0 && std::isfinite(density))) {
    return fail("gas.density must be > 0");
  }
  for (int k = 0; k < 3; ++k) {
    if (!(aspect[k] > 0.0 && std::isfinite(aspect[k]))) {
      return fail("gas.aspect entries must be finite and > 0");
    }
  }
  if (max_attempts_per_particle < 1) {
    return fail("gas.max_attempts_per_particle must be >= 1");
  }
  return true;
}

Gas random_gas(const GasOptions& o) {
  std::string error;
  if (!o.is_valid(&error)) {
    throw std::invalid_argument(error);
  }
  Random rng(o.seed);
  const double r_min = o.radii.r_min(), r_max = o.radii.r_max();
  std::vector<double> radii(o.count);
  double solid = 0.0;
  for (double& r : radii) {
    r = rng.uniform(r_min, r_max);
    solid += sphere_volume(r);
  }
  // Largest first: the big spheres are the hard ones to place.
  std::sort(radii.begin(), radii.end(), std::greater<>());

  const double box_volume = solid / o.volume_fraction;
  const double scale = std::cbrt(box_volume / o.aspect.prod());
  const Vec3 L = o.aspect * scale;
  PeriodicCell cell(L);

  // Insertion grid with cells no smaller than the largest contact distance 2 r_max.
  std::array<int, 3> nc{};
  for (int k = 0; k < 3; ++k) {
    nc[static_cast<std::size_t>(k)] = std::max(1, static_cast<int>(L[k] / (2.0 * r_max)));
  }
  std::vector<std::vector<std::uint32_t>> grid(static_cast<std::size_t>(nc[0]) * nc[1] * nc[2]);
  auto cell_of = [&](const Vec3& x, int k) {
    const int c = static_cast<int>(x[k] / L[k] * nc[static_cast<std::size_t>(k)]);
    return std::clamp(c, 0, nc[static_cast<std::size_t>(k)] - 1);
  };
  // Index in grid of the cell (x, y, z), each in [0, nc), computed in std::size_t.
  auto grid_index = [&nc](int x, int y, int z) {
    return (static_cast<std::size_t>(z) * static_cast<std::size_t>(nc[1]) +
            static_cast<std::size_t>(y)) *
               static_cast<std::size_t>(nc[0]) +
           static_cast<std::size_t>(x);
  };

  Particles p;
  for (std::size_t n = 0; n < radii.size(); ++n) {
    const double r = radii[n];
    bool placed = false;
    for (int attempt = 0; attempt < o.max_attempts_per_particle && !placed; ++attempt) {
      const Vec3 x(rng.uniform() * L.x(), rng.uniform() * L.y(), rng.uniform() * L.z());
      const int cx = cell_of(x, 0), cy = cell_of(x, 1), cz = cell_of(x, 2);
      bool overlap = false;
      for (int a = -1; a <= 1 && !overlap; ++a) {
        for (int b = -1; b <= 1 && !overlap; ++b) {
          for (int c = -1; c <= 1 && !overlap; ++c) {
            const int zz = ((cz + a) % nc[2] + nc[2]) % nc[2];
            const int yy = ((cy + b) % nc[1] + nc[1]) % nc[1];
            const int xx = ((cx + c) % nc[0] + nc[0]) % nc[0];
            for (std::uint32_t j : grid[grid_index(xx, yy, zz)]) {
              const Vec3 d = cell.minimum_image(x - Vec3(p.x[j], p.y[j], p.z[j]));
              const double reach = r + p.radius[j];
              if (d.squaredNorm() < reach * reach) {
                overlap = true;
                break;
              }
            }
          }
        }
      }
      if (!overlap) {
        grid[grid_index(cx, cy, cz)].push_back(static_cast<std::uint32_t>(p.size()));
        p.add(x.x(), x.y(), x.z(), r, o.density);
        placed = true;
      }
    }
    if (!placed) {
      std::ostringstream os;
      os << "random gas: could not place particle " << n << " of " << o.count << " (radius " << r
         << ") in " << o.max_attempts_per_particle << " attempts; lower gas.volume_fraction (now "
         << o.volume_fraction << ")";
      throw std::runtime_error(os.str());
    }
  }
  return Gas{std::move(p), cell};
}

}  // namespace demcal::dem
