#pragma once
// The one contact loop of the engine. Forces, stress, fabric, contact counts and energies all
// visit contacts through for_each_contact(), so a contact is defined in exactly one place:
// a listed pair with minimum-image distance below r_i + r_j.
#include <cmath>
#include <cstdint>
#include <utility>

#include "demcal/dem/cell.hpp"
#include "demcal/dem/contact_history.hpp"
#include "demcal/dem/contact_laws.hpp"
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

// Calls visit(const Contact&) for every contact, grouped by i (the contacts of i with j > i come
// together, i ascending, j ascending). A visitor may also have begin(i) and end(i), called around
// the contacts of each i, e.g. to accumulate the force on i in registers. The relative velocity of
// a contact is v_i - v_j + rate (*) d, rate the cell's strain-rate diagonal.
// The contacts of particles i in [i_begin, i_end) with their listed partners j > i.
template <class Visitor>
inline void for_each_contact(const Particles& p, const PeriodicCell& cell, const NeighborList& nl,
                             std::uint32_t i_begin, std::uint32_t i_end, Visitor&& visit) {
  const Vec3& L = cell.lengths();
  const Vec3 rate = cell.strain_rates();
  const double lx = L.x(), ly = L.y(), lz = L.z();
  const double hx = 0.5 * lx, hy = 0.5 * ly, hz = 0.5 * lz;
  const double* x = p.x.data();
  const double* y = p.y.data();
  const double* z = p.z.data();
  const double* vx = p.vx.data();
  const double* vy = p.vy.data();
  const double* vz = p.vz.data();
  const double* r = p.radius.data();
  const auto& off = nl.offsets();
  const auto& nb = nl.neighbors();
  for (std::uint32_t i = i_begin; i < i_end; ++i) {
    const double xi = x[i], yi = y[i], zi = z[i], ri = r[i];
    const double vxi = vx[i], vyi = vy[i], vzi = vz[i];
    if constexpr (requires { visit.begin(i); }) {
      visit.begin(i);
    }
    for (std::uint32_t k = off[i]; k < off[i + 1]; ++k) {
      const std::uint32_t j = nb[k];
      // Positions are wrapped into the box, so each component differs by less than L.
      const double dx = minimum_image_1d(xi - x[j], lx, hx);
      const double dy = minimum_image_1d(yi - y[j], ly, hy);
      const double dz = minimum_image_1d(zi - z[j], lz, hz);
      const double d2 = dx * dx + dy * dy + dz * dz;
      const double rsum = ri + r[j];
      if (d2 >= rsum * rsum) {
        continue;
      }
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
      const double rvx = vxi - vx[j] + rate.x() * dx;
      const double rvy = vyi - vy[j] + rate.y() * dy;
      const double rvz = vzi - vz[j] + rate.z() * dz;
      c.overlap_rate = -(rvx * c.nx + rvy * c.ny + rvz * c.nz);
      visit(c);
    }
    if constexpr (requires { visit.end(i); }) {
      visit.end(i);
    }
  }
}

template <class Visitor>
inline void for_each_contact(const Particles& p, const PeriodicCell& cell, const NeighborList& nl,
                             Visitor&& visit) {
  for_each_contact(p, cell, nl, 0, static_cast<std::uint32_t>(p.size()),
                   std::forward<Visitor>(visit));
}

// The serial contact loop of a law with history and torques (FrictionalContactLaw of
// contact_laws.hpp): for every listed pair k, a touching pair gets law(geometry, history of k,
// dt) added, its force to i and the opposite to j, its torques to i and j; a listed pair out of
// contact forgets its history. The history is aligned with the list (ContactHistory::reset(),
// rebuild() or permute_rebuild() after each build); the particles rotate (enable_rotation()). The
// relative velocity includes the affine part rate (*) d, as for_each_contact()'s overlap rate.
template <class Law>
void add_frictional_contacts(Particles& p, const PeriodicCell& cell, const NeighborList& nl,
                             const Law& law, ContactHistory& history, double dt) {
  const Vec3& L = cell.lengths();
  const Vec3 rate = cell.strain_rates();
  const auto& off = nl.offsets();
  const auto& nb = nl.neighbors();
  for (std::uint32_t i = 0; i + 1 < off.size(); ++i) {
    for (std::uint32_t k = off[i]; k < off[i + 1]; ++k) {
      const std::uint32_t j = nb[k];
      const double dx = minimum_image_1d(p.x[i] - p.x[j], L.x(), 0.5 * L.x());
      const double dy = minimum_image_1d(p.y[i] - p.y[j], L.y(), 0.5 * L.y());
      const double dz = minimum_image_1d(p.z[i] - p.z[j], L.z(), 0.5 * L.z());
      const double d2 = dx * dx + dy * dy + dz * dz;
      const double rsum = p.radius[i] + p.radius[j];
      if (d2 >= rsum * rsum) {
        if constexpr (Law::kHistory > 0) {
          history.clear(k);
        }
        continue;
      }
      const double dist = std::sqrt(d2);
      ContactGeometry g;
      g.n = Vec3(dx, dy, dz) / dist;
      g.overlap = rsum - dist;
      g.v_rel = Vec3(p.vx[i] - p.vx[j] + rate.x() * dx, p.vy[i] - p.vy[j] + rate.y() * dy,
                     p.vz[i] - p.vz[j] + rate.z() * dz);
      g.omega_i = Vec3(p.wx[i], p.wy[i], p.wz[i]);
      g.omega_j = Vec3(p.wx[j], p.wy[j], p.wz[j]);
      g.radius_i = p.radius[i];
      g.radius_j = p.radius[j];
      const ContactOutput c = law(g, Law::kHistory > 0 ? history.pair(k) : nullptr, dt);
      p.fx[i] += c.force.x();
      p.fy[i] += c.force.y();
      p.fz[i] += c.force.z();
      p.fx[j] -= c.force.x();
      p.fy[j] -= c.force.y();
      p.fz[j] -= c.force.z();
      if constexpr (Law::kTorques) {
        p.tx[i] += c.torque_i.x();
        p.ty[i] += c.torque_i.y();
        p.tz[i] += c.torque_i.z();
        p.tx[j] += c.torque_j.x();
        p.ty[j] += c.torque_j.y();
        p.tz[j] += c.torque_j.z();
      }
    }
  }
}

}  // namespace demcal::dem
