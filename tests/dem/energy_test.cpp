// Energy conservation of the integrator with all damping switched off.
//
// Bound: velocity Verlet is symplectic; on a harmonic contact of frequency omega its energy error
// oscillates with relative amplitude about (omega dt)^2 / 4 and does not drift. With dt = t_c/50
// of the smallest pair, omega0 dt = pi/50 for that pair; a particle pressed by Z contacts
// oscillates up to about sqrt(Z) faster, so with Z <= 10 the amplitude stays below
// 10 (pi/50)^2 / 4 = 1e-2 of the oscillating (elastic) energy. Contacts that open and close add
// a random, not systematic, error. We require the total energy to stay within 1e-2 of its initial
// value over 1e5 steps and its mean over the last tenth to differ from the mean over the first
// tenth by less than 2e-3 (no drift).
#include <gtest/gtest.h>

#include <cmath>

#include "demcal/dem/generate.hpp"
#include "demcal/dem/measure.hpp"
#include "helpers.hpp"

namespace demcal::dem {
namespace {

TEST(Energy, ConservedWithoutDampingOver1e5Steps) {
  System packed = testing::packing(120, 0.68, 3);
  SystemOptions o;
  o.material.damping = 0.0;
  o.material.background_damping = 0.0;
  System s(packed.particles(), packed.cell(), o);
  // Random fluctuation velocities with kinetic energy comparable to the elastic energy.
  Random rng(11);
  Particles& p = s.mutable_particles();
  const double e_el = measure(s).elastic_energy;
  ASSERT_GT(e_el, 0.0);
  double e_kin = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.vx[i] = rng.uniform(-1, 1);
    p.vy[i] = rng.uniform(-1, 1);
    p.vz[i] = rng.uniform(-1, 1);
    e_kin += 0.5 * p.mass[i] * (p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i] + p.vz[i] * p.vz[i]);
  }
  const double scale = std::sqrt(e_el / e_kin);
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.vx[i] *= scale;
    p.vy[i] *= scale;
    p.vz[i] *= scale;
  }
  s.refresh();
  auto total = [&] {
    const Measurements m = measure(s);
    return m.kinetic_energy + m.elastic_energy;
  };
  const double e0 = total();
  const int steps = 100000, every = 100, samples = steps / every;
  double worst = 0.0, first = 0.0, last = 0.0;
  for (int k = 0; k < samples; ++k) {
    s.run(every);
    const double e = total();
    worst = std::max(worst, std::abs(e - e0) / e0);
    if (k < samples / 10) first += e / (samples / 10);
    if (k >= samples - samples / 10) last += e / (samples / 10);
  }
  EXPECT_LT(worst, 1e-2);
  EXPECT_LT(std::abs(last - first) / e0, 2e-3);
  // The bound is not vacuous: the state changed a lot (contacts broke and formed).
  EXPECT_GT(s.neighbor_list().builds(), 2u);
}

TEST(Energy, DampingDissipates) {
  System s = testing::packing(120, 0.68, 3);
  Particles& p = s.mutable_particles();
  for (std::size_t i = 0; i < p.size(); ++i) p.vx[i] = (i % 2 ? 4.0 : -4.0);
  s.refresh();
  const Measurements m0 = measure(s);
  const double e0 = m0.kinetic_energy + m0.elastic_energy;
  double e_prev = e0;
  for (int k = 0; k < 20; ++k) {
    s.run(200);
    const Measurements m = measure(s);
    const double e = m.kinetic_energy + m.elastic_energy;
    // Allow the integrator's O((omega dt)^2) oscillation of the measured energy.
    EXPECT_LE(e, e_prev * (1 + 2e-3));
    e_prev = e;
  }
  // A jammed packing at fixed volume keeps most of its elastic energy; the injected kinetic
  // energy is what the dashpots and the background damping remove.
  EXPECT_LT(e_prev, e0 - 0.5 * m0.kinetic_energy);
  EXPECT_GT(m0.kinetic_energy, 0.1 * m0.elastic_energy);
}

}  // namespace
}  // namespace demcal::dem
