#pragma once
// The packings the benchmarks run on: the paper's polydisperse gas at nu = 0.3 and the same gas
// compressed to a jammed packing at nu = 0.70, plus periodic tilings of a packing for the
// N-scaling table. Deterministic (fixed seeds), so separate tools build identical states.
#include <cstddef>
#include <memory>

#include "demcal/dem/generate.hpp"
#include "demcal/dem/measure.hpp"
#include "demcal/dem/system.hpp"

namespace demcal::bench {

inline std::unique_ptr<dem::System> make_gas(std::size_t n,
                                             const dem::SystemOptions& o = dem::SystemOptions{}) {
  dem::GasOptions g;
  g.count = n;
  g.seed = 1;
  dem::Gas gas = dem::random_gas(g);
  return std::make_unique<dem::System>(std::move(gas.particles), gas.cell, o);
}

// Compresses the gas to nu = 0.70 at a strain rate of 2e-3 / t_c, then relaxes it for 5000 steps
// at fixed volume: about 7.2 contacts per particle.
inline std::unique_ptr<dem::System> make_jammed(std::size_t n) {
  auto s = make_gas(n);
  const double tc = dem::time_step_limits(s->material(), s->r_min()).contact_time_smallest;
  s->mutable_cell().set_strain_rates(dem::Vec3::Constant(-2e-3 / tc / 3.0));
  // The solid volume once (volume_fraction() sums it afresh, in sorted order, each time).
  const double solid = dem::solid_volume(s->particles());
  while (solid / s->cell().volume() < 0.70) s->run(10);
  s->mutable_cell().set_strain_rates(dem::Vec3::Zero());
  s->run(5000);
  return s;
}

// The periodic packing repeated k times along each axis: k^3 N particles in a box k times larger,
// each with the same neighbourhood as in the original (so the same work per particle-step).
inline dem::System tile(const dem::System& s, int k, const dem::SystemOptions& o) {
  const dem::Particles& p = s.particles();
  const dem::Vec3 L = s.cell().lengths();
  dem::Particles t;
  for (int a = 0; a < k; ++a)
    for (int b = 0; b < k; ++b)
      for (int c = 0; c < k; ++c)
        for (std::size_t i = 0; i < p.size(); ++i) {
          t.x.push_back(p.x[i] + c * L.x());
          t.y.push_back(p.y[i] + b * L.y());
          t.z.push_back(p.z[i] + a * L.z());
          for (auto [dst, src] : {std::pair{&t.vx, &p.vx},
                                  {&t.vy, &p.vy},
                                  {&t.vz, &p.vz},
                                  {&t.fx, &p.fx},
                                  {&t.fy, &p.fy},
                                  {&t.fz, &p.fz},
                                  {&t.radius, &p.radius},
                                  {&t.mass, &p.mass},
                                  {&t.inv_mass, &p.inv_mass}})
            dst->push_back((*src)[i]);
        }
  dem::PeriodicCell cell(L * static_cast<double>(k));
  // In the engine's spatial order, as after any of its periodic sorts (tile by tile would put
  // the partners across a tile face far apart in memory).
  dem::NeighborList nl(o.skin_fraction * s.r_mean());
  t.permute(nl.spatial_order(t, cell));
  return dem::System::restore(std::move(t), cell, o, s.time(), s.steps());
}

}  // namespace demcal::bench
