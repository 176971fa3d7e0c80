// Energy conservation of the integrator with all damping switched off, and the energy balance
// of the frictional engine.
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

// The same bookkeeping with friction, rolling resistance and all damping, in a box under strain:
// the total E = E_kin + E_rot + E_el (every spring) changes by the work of the box less what the
// dashpots, the sliders and the background damping took (System::energy_ledger()). The ledger
// sums each step's power from its own force computation, so the balance holds up to the
// integrator's error: velocity Verlet's O((omega dt)^2 / 4) ~ 1e-3 oscillation of the elastic
// energy (as above), and the sliders' O(v dt / xi) per truncation. The books open after 500
// steps: while the springs of the first contact forces load, many sliders are dashpot-dominated
// (gamma |v| above the limit), where the reset spring -(limit f/|f| + gamma v) / k (LAMMPS' rule)
// holds part of the dashpot's share and the step's dissipation is no longer dashpot plus slip to
// O(dt^2). We require the mismatch to stay below 1e-2 of the energy turned over (the box's work
// plus the dissipation) and below 5e-2 of the dissipation, and check that every channel took
// part.
TEST(Energy, WorkOfTheBoxIsTheEnergyGainedPlusTheEnergyDissipatedWithFriction) {
  System packed = testing::packing(150, 0.64, 3);
  SystemOptions o;
  o.contact = testing::friction_and_rolling(0.5);
  o.dt = packed.dt();
  System s(packed.particles(), packed.cell(), o);
  s.mutable_cell().set_strain_rates(Vec3(-2e-3, -1e-3, 0.5e-3) / (1000 * s.dt()));
  s.run(500);  // the springs loaded, the sliding of the first contact forces over
  s.enable_energy_ledger();
  auto total = [&] {
    const Measurements m = measure(s);
    return m.kinetic_energy + m.rotational_kinetic_energy + m.elastic_energy;
  };
  const double e0 = total();
  double worst = 0.0, worst_dissipated = 0.0;
  for (int k = 0; k < 40; ++k) {
    s.run(100);
    const EnergyLedger& l = s.energy_ledger();
    const double dissipated = l.dashpot + l.slip + l.background;
    const double turnover = std::abs(l.box_work) + dissipated;
    const double mismatch = std::abs(total() - e0 - (l.box_work - dissipated));
    worst = std::max(worst, mismatch / turnover);
    worst_dissipated = std::max(worst_dissipated, mismatch / dissipated);
  }
  const EnergyLedger& l = s.energy_ledger();
  EXPECT_LT(worst, 1e-2);
  EXPECT_LT(worst_dissipated, 5e-2);
  EXPECT_GT(l.box_work, 0.0);  // compression
  EXPECT_GT(l.dashpot, 0.0);
  EXPECT_GT(l.slip, 0.0);
  EXPECT_GT(l.background, 0.0);
  EXPECT_GT(measure(s).rotational_kinetic_energy, 0.0);
}

}  // namespace
}  // namespace demcal::dem
