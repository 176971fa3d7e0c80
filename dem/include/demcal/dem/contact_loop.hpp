#pragma once
// The one contact loop of the engine. Forces, stress, fabric, contact counts and energies all
// visit contacts through for_each_contact(), so a contact is defined in exactly one place:
// a listed pair with minimum-image distance below r_i + r_j.
#include <cmath>
#include <cstdint>

#include "demcal/dem/cell.hpp"
#include "demcal/dem/neighbor_list.hpp"
#include "demcal/dem/particles.hpp"

namespace demcal::dem {

struct Contact {
  std::uint32_t i, j;
  double nx, ny, nz;    // unit normal from j to i
  double distance;      // |x_i - x_j| (minimum image)
  double overlap;       // delta = r_i + r_j - distance > 0
  double overlap_rate;  // d(delta)/dt including the affine flow of the cell
};

// Calls visit(const Contact&) for every contact. rates: the cell's strain-rate diagonal, so that
// the relative velocity of a contact is v_i - v_j + rate (*) d.
template <class Visitor>
inline void for_each_contact(const Particles& p, const PeriodicCell& cell, const NeighborList& nl,
                             Visitor&& visit) {
  const Vec3 L = cell.lengths();
  const Vec3 rate = cell.strain_rates();
  const double lx = L.x(), ly = L.y(), lz = L.z();
  const double ilx = 1.0 / lx, ily = 1.0 / ly, ilz = 1.0 / lz;
  const double* x = p.x.data();
  const double* y = p.y.data();
  const double* z = p.z.data();
  const double* vx = p.vx.data();
  const double* vy = p.vy.data();
  const double* vz = p.vz.data();
  const double* r = p.radius.data();
  const auto& off = nl.offsets();
  const auto& nb = nl.neighbors();
  const std::uint32_t n = static_cast<std::uint32_t>(p.size());
  for (std::uint32_t i = 0; i < n; ++i) {
    const double xi = x[i], yi = y[i], zi = z[i], ri = r[i];
    for (std::uint32_t k = off[i]; k < off[i + 1]; ++k) {
      const std::uint32_t j = nb[k];
      double dx = xi - x[j];
      double dy = yi - y[j];
      double dz = zi - z[j];
      dx -= lx * std::nearbyint(dx * ilx);
      dy -= ly * std::nearbyint(dy * ily);
      dz -= lz * std::nearbyint(dz * ilz);
      const double d2 = dx * dx + dy * dy + dz * dz;
      const double rsum = ri + r[j];
      if (d2 >= rsum * rsum) continue;
      const double dist = std::sqrt(d2);
      const double inv = 1.0 / dist;
      Contact c;
      c.i = i;
      c.j = j;
      c.nx = dx * inv;
      c.ny = dy * inv;
      c.nz = dz * inv;
      c.distance = dist;
      c.overlap = rsum - dist;
      // d(delta)/dt = -n . (v_i - v_j + rate (*) d)
      const double rvx = vx[i] - vx[j] + rate.x() * dx;
      const double rvy = vy[i] - vy[j] + rate.y() * dy;
      const double rvz = vz[i] - vz[j] + rate.z() * dz;
      c.overlap_rate = -(rvx * c.nx + rvy * c.ny + rvz * c.nz);
      visit(c);
    }
  }
}

}  // namespace demcal::dem
