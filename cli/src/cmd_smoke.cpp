// `demcal smoke`: a short DEM run from a random gas through isotropic compression and relaxation,
// printing the measurements and the dimensionless groups. It exercises the whole engine in a few
// seconds: a check of the engine and its throughput on a new machine.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>

#include "commands.hpp"
#include "demcal/dem/generate.hpp"
#include "demcal/dem/measure.hpp"
#include "demcal/dem/system.hpp"

namespace demcal::cli {

namespace {

struct SmokeOptions {
  std::size_t count = 1000;
  double nu_target = 0.70;
  double rate_tc = 2e-4;  // volumetric strain rate times t_c of the smallest pair
  std::uint64_t seed = 1;
};

void print_state(const char* stage, const dem::Measurements& m) {
  std::printf(
      "%-10s step %9lld  nu %.4f  p* %.3e  C* %.3f  phi_r %.3f  M/N %.3f  s %.3f  "
      "Ek/Ee %.2e\n",
      stage, static_cast<long long>(m.step), m.nu, m.p_star, m.C_star, m.phi_r, m.coordination,
      m.stress_ratio, m.elastic_energy > 0 ? m.kinetic_energy / m.elastic_energy : 0.0);
}

void run_smoke(const SmokeOptions& o) {
  dem::GasOptions gas;
  gas.count = o.count;
  gas.seed = o.seed;
  dem::Gas g = dem::random_gas(gas);
  dem::SystemOptions so;
  dem::System sys(std::move(g.particles), g.cell, so);

  const dem::DimensionlessGroups groups = dem::dimensionless_groups(
      so.material, sys.r_min(), sys.r_mean(), sys.r_max(), sys.dt(), 0.0, 0.0);
  std::printf(
      "N = %zu, dt = %.3e (dt/t_c = %.4f), restitution smallest/mean/largest pair "
      "%.3f/%.3f/%.3f, damping ratio of the smallest pair %.3f\n",
      o.count, sys.dt(), groups.dt_over_tc, groups.smallest.restitution, groups.mean.restitution,
      groups.largest.restitution, groups.smallest.damping_ratio);

  const auto t0 = std::chrono::steady_clock::now();
  const double rate = o.rate_tc / groups.smallest.contact_time;  // volumetric, compression
  sys.mutable_cell().set_strain_rates(dem::Vec3::Constant(-rate / 3.0));
  print_state("gas", dem::measure(sys));
  while (dem::volume_fraction(sys.particles(), sys.cell()) < o.nu_target) {
    sys.run(100);
  }
  print_state("compressed", dem::measure(sys));
  sys.mutable_cell().set_strain_rates(dem::Vec3::Zero());
  for (int k = 0; k < 200; ++k) {
    sys.run(500);
    const dem::Measurements m = dem::measure(sys);
    if (m.kinetic_energy < 1e-6 * m.elastic_energy) {
      break;
    }
  }
  const dem::Measurements m = dem::measure(sys);
  print_state("relaxed", m);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("stress diagonal (Pa): %.4e %.4e %.4e\n", m.stress.total()(0, 0),
              m.stress.total()(1, 1), m.stress.total()(2, 2));
  std::printf("%lld steps in %.2f s: %.3e particle-steps/s\n", static_cast<long long>(m.step), wall,
              static_cast<double>(m.step) * static_cast<double>(o.count) / wall);
}

}  // namespace

void add_smoke_command(CLI::App& app) {
  auto opts = std::make_shared<SmokeOptions>();
  CLI::App* cmd = app.add_subcommand(
      "smoke", "Short DEM run: random gas, isotropic compression to nu, relaxation");
  cmd->add_option("-n,--particles", opts->count, "number of particles")
      ->check(CLI::Range(std::size_t{8}, std::size_t{10000000}));
  cmd->add_option("--nu", opts->nu_target, "target volume fraction")->check(CLI::Range(0.31, 0.9));
  cmd->add_option("--rate-tc", opts->rate_tc, "volumetric strain rate times t_c")
      ->check(CLI::Range(1e-9, 1e-2));
  cmd->add_option("--seed", opts->seed, "random seed");
  cmd->callback([opts] { run_smoke(*opts); });
}

}  // namespace demcal::cli
