#pragma once
// Shared set-up for the DEM tests: small packings made with the engine's own public API.
#include <cmath>
#include <set>
#include <utility>

#include "demcal/dem/contact_loop.hpp"
#include "demcal/dem/contact_model.hpp"
#include "demcal/dem/generate.hpp"
#include "demcal/dem/measure.hpp"
#include "demcal/dem/system.hpp"

namespace demcal::dem::testing {

// Isotropic compression at volumetric rate rate_tc / t_c(smallest pair) until nu >= target.
inline void compress_to(System& s, double nu_target, double rate_tc) {
  const double tc = time_step_limits(s.material(), s.r_min()).contact_time_smallest;
  s.mutable_cell().set_strain_rates(Vec3::Constant(-rate_tc / tc / 3.0));
  const double solid = solid_volume(s.particles());  // once: volume_fraction() sorts the radii
  while (solid / s.cell().volume() < nu_target) s.step();
  s.mutable_cell().set_strain_rates(Vec3::Zero());
}

// A packing of n particles compressed from a gas to nu (default material, seeded).
inline System packing(std::size_t n, double nu, std::uint64_t seed, double width_ratio = 3.0,
                      double rate_tc = 1e-3) {
  GasOptions g;
  g.count = n;
  g.seed = seed;
  g.radii.width_ratio = width_ratio;
  Gas gas = random_gas(g);
  System s(std::move(gas.particles), gas.cell, SystemOptions{});
  compress_to(s, nu, rate_tc);
  return s;
}

// Coulomb friction mu (k_t = 2/7 k) with rolling resistance (sds: k_r = 0.2 k, gamma_r = 0.1 gamma,
// mu_r = 0.05), the frictional model of the engine's tests.
inline ContactModel friction_and_rolling(double mu) {
  const Material m;
  ContactModel c;
  c.tangential = TangentialLaw::kLinearHistory;
  c.friction = mu;
  c.rolling = RollingLaw::kSds;
  c.rolling_stiffness = 0.2 * m.stiffness;
  c.rolling_damping = 0.1 * m.damping;
  c.rolling_friction = 0.05;
  return c;
}

// friction_and_rolling(0.3) with a rolling spring of 4 k: for the engine's radii the smallest
// pair's fastest mode is then the rolling one, faster than the normal mode by more than 1.2.
inline ContactModel rolling_dominated() {
  ContactModel c = friction_and_rolling(0.3);
  c.rolling_stiffness = 4.0 * Material{}.stiffness;
  return c;
}

using PairSet = std::set<std::pair<std::uint32_t, std::uint32_t>>;

// Contacts found by the engine's contact loop.
inline PairSet engine_contacts(const System& s) {
  PairSet out;
  for_each_contact(s.particles(), s.cell(), s.neighbor_list(),
                   [&](const Contact& c) { out.emplace(std::min(c.i, c.j), std::max(c.i, c.j)); });
  return out;
}

// Contacts by brute force over all pairs with the minimum image, independent of the lists.
inline PairSet brute_force_contacts(const Particles& p, const PeriodicCell& cell) {
  PairSet out;
  for (std::uint32_t i = 0; i < p.size(); ++i)
    for (std::uint32_t j = i + 1; j < p.size(); ++j) {
      const Vec3 d = cell.minimum_image(Vec3(p.x[i] - p.x[j], p.y[i] - p.y[j], p.z[i] - p.z[j]));
      const double reach = p.radius[i] + p.radius[j];
      if (d.squaredNorm() < reach * reach) out.emplace(i, j);
    }
  return out;
}

}  // namespace demcal::dem::testing
