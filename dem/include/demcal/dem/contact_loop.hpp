#pragma once
// The one contact loop of the engine. Forces, stress, fabric, contact counts and energies all
// visit contacts through for_each_contact(), so a contact is defined in exactly one place:
// a listed pair with minimum-image distance below r_i + r_j.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <utility>

#include "demcal/dem/cell.hpp"
#include "demcal/dem/contact_history.hpp"
#include "demcal/dem/contact_laws.hpp"
#include "demcal/dem/neighbor_list.hpp"
#include "demcal/dem/particles.hpp"

namespace demcal::dem {

struct Contact {
  std::uint32_t i, j;
  std::uint32_t k;       // the pair's index in the list
  double nx, ny, nz;     // unit normal from j to i
  double distance;       // |x_i - x_j| (minimum image)
  double overlap;        // delta = r_i + r_j - distance > 0
  double overlap_rate;   // d(delta)/dt including the affine flow of the cell
  double rvx, rvy, rvz;  // relative velocity v_i - v_j + rate (*) d, the affine part included
};

// Calls visit(const Contact&) for every contact, grouped by i (the contacts of i with j > i come
// together, i ascending, j ascending). A visitor may also have begin(i) and end(i), called around
// the contacts of each i, e.g. to accumulate the force on i in registers, and apart(k), called for
// each listed pair k out of contact. The relative velocity of a contact is v_i - v_j + rate (*) d,
// rate the cell's strain-rate diagonal.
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
        if constexpr (requires { visit.apart(k); }) {
          visit.apart(k);
        }
        continue;
      }
      const double dist = std::sqrt(d2);
      const double inv = 1.0 / dist;
      Contact c;
      c.i = i;
      c.j = j;
      c.k = k;
      c.nx = dx * inv;
      c.ny = dy * inv;
      c.nz = dz * inv;
      c.distance = dist;
      c.overlap = rsum - dist;
      // d(delta)/dt = -n . (v_i - v_j + rate (*) d)
      c.rvx = vxi - vx[j] + rate.x() * dx;
      c.rvy = vyi - vy[j] + rate.y() * dy;
      c.rvz = vzi - vz[j] + rate.z() * dz;
      c.overlap_rate = -(c.rvx * c.nx + c.rvy * c.ny + c.rvz * c.nz);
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

// The geometry of a contact as the frictional laws read it (contact_laws.hpp); the angular
// velocities zero unless the particles rotate.
[[nodiscard]] inline ContactGeometry contact_geometry(const Particles& p, const Contact& c) {
  ContactGeometry g;
  g.n = Vec3(c.nx, c.ny, c.nz);
  g.overlap = c.overlap;
  g.v_rel = Vec3(c.rvx, c.rvy, c.rvz);
  g.omega_i = g.omega_j = Vec3::Zero();
  if (p.rotates()) {
    g.omega_i = Vec3(p.wx[c.i], p.wy[c.i], p.wz[c.i]);
    g.omega_j = Vec3(p.wx[c.j], p.wy[c.j], p.wz[c.j]);
  }
  g.radius_i = p.radius[c.i];
  g.radius_j = p.radius[c.j];
  return g;
}

// Calls visit(const Contact&, const ContactOutput&) for every contact of a law with history and
// torques (FrictionalContactLaw of contact_laws.hpp), the law evaluated with the history of the
// contact's pair k over the step dt. A mutable history (a step) is advanced, and that of a listed
// pair out of contact forgotten; a const one (the forces and measurements of the present state,
// with dt = 0: the springs as they are) is left as it is, each law seeing a copy. The history is
// aligned with the list (ContactHistory::reset(), rebuild() or permute_rebuild() after each
// build); a law with torques needs rotating particles (enable_rotation()).
template <class Law, class History, class Visit>
void for_each_frictional_contact(const Particles& p, const PeriodicCell& cell,
                                 const NeighborList& nl, const Law& law, History& history,
                                 double dt, Visit&& visit) {
  constexpr bool kUpdate = !std::is_const_v<History>;
  struct Visitor {
    const Particles& p;
    const Law& law;
    History& history;
    double dt;
    Visit& visit;
    void apart(std::uint32_t k) const {
      if constexpr (kUpdate && Law::kHistory > 0) {
        history.clear(k);
      }
    }
    void operator()(const Contact& c) const {
      if constexpr (Law::kHistory == 0) {
        visit(c, law(contact_geometry(p, c), nullptr, dt));
      } else if constexpr (kUpdate) {
        visit(c, law(contact_geometry(p, c), history.pair(c.k), dt));
      } else {
        std::array<double, Law::kHistory> copy{};
        std::copy_n(history.pair(c.k), Law::kHistory, copy.begin());
        visit(c, law(contact_geometry(p, c), copy.data(), dt));
      }
    }
  };
  for_each_contact(p, cell, nl, Visitor{p, law, history, dt, visit});
}

// The serial contact loop of a law with history and torques: for every listed pair k, a touching
// pair gets law(geometry, history of k, dt) added, its force to i and the opposite to j, its
// torques to i and j; with a mutable history a listed pair out of contact forgets it, with a const
// one the history stays as it is (for_each_frictional_contact()). also(contact, output), if
// given, sees each contact's law output too (e.g. for an energy ledger). Returns the number of
// contacts whose tangential force the law set to its Coulomb limit (ContactOutput::sliding).
struct NoContactObserver {
  void operator()(const Contact& /*c*/, const ContactOutput& /*out*/) const {}
};
template <class Law, class History, class Also = NoContactObserver>
std::size_t add_frictional_contacts(Particles& p, const PeriodicCell& cell, const NeighborList& nl,
                                    const Law& law, History& history, double dt, Also&& also = {}) {
  std::size_t sliding = 0;
  for_each_frictional_contact(p, cell, nl, law, history, dt,
                              [&p, &sliding, &also](const Contact& ct, const ContactOutput& c) {
                                also(ct, c);
                                sliding += c.sliding ? 1 : 0;
                                const std::uint32_t i = ct.i, j = ct.j;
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
                              });
  return sliding;
}

}  // namespace demcal::dem
