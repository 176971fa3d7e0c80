// bench_lammps_state DIR [steps] [threads...]: the demcal half of bench/compare-lammps.
//
// Builds the benchmark's jammed packing (N = 9261, nu = 0.70; or $DEMCAL_BENCH_N particles),
// writes it for LAMMPS (DIR/state.data, DIR/in.lammps with the same contact law, damping, time
// step and skin), writes demcal's forces on that state (DIR/demcal_forces.txt: id fx fy fz), then
// runs demcal from the state for `steps` steps (default 2000) on each thread count given (default
// 1 and 2) and prints one line per run:
//   demcal threads=T steps=S seconds=X particle_steps_per_s=Y pressure=P contacts=C
// with P the contact (virial) pressure and C the number of contacts after the run.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "lammps_io.hpp"
#include "packings.hpp"

namespace {

using demcal::dem::System;

// The input of bench/compare-lammps: demcal's model (lammps_io's model_commands(), the same
// commands `demcal export lammps` writes), then the first-step forces and a timed run.
void write_lammps_input(const System& s, const std::string& path) {
  std::ofstream out(path);
  out << "# Written by bench_lammps_state for bench/compare-lammps.\n"
      << "units si\natom_style sphere\nboundary p p p\ncomm_modify vel yes\n"
      << "read_data state.data\n"
      << demcal::cli::lammps::model_commands(s.material(), s.neighbor_list().skin(), s.dt())
      << "compute pv all pressure NULL virial\n"
      << "compute cn all contact/atom\n"
      << "compute cs all reduce sum c_cn\n"
      << "variable contacts equal c_cs/2\n"
      << "thermo_style custom step c_pv v_contacts\n"
      << "thermo_modify format float %.10g\n"
      << "run 0\n"
      << "write_dump all custom lammps_forces.txt id fx fy fz modify sort id format float %.17g\n"
      << "thermo ${steps}\n"
      << "run ${steps}\n";
  if (!out) throw std::runtime_error("cannot write " + path);
}

}  // namespace

int main(int argc, char** argv) try {
  if (argc < 2) {
    std::cerr << "usage: bench_lammps_state DIR [steps] [threads...]\n";
    return 2;
  }
  const std::string dir = argv[1];
  const long steps = argc > 2 ? std::atol(argv[2]) : 2000;
  std::vector<int> threads;
  for (int a = 3; a < argc; ++a) threads.push_back(std::atoi(argv[a]));
  if (threads.empty()) threads = {1, 2};
  const char* env_n = std::getenv("DEMCAL_BENCH_N");
  const std::size_t n = env_n ? std::strtoul(env_n, nullptr, 10) : 9261;

  const auto jammed = demcal::bench::make_jammed(n);
  // The forces of a time step's end use the half-step velocities; LAMMPS computes the forces of
  // the data file's state from its velocities. A fresh System does the same.
  const auto state =
      std::make_unique<System>(jammed->particles(), jammed->cell(), demcal::dem::SystemOptions{});
  demcal::cli::lammps::write_data(
      state->particles(), state->cell().lengths(), state->material().density,
      "demcal jammed packing (nu = 0.70), atom_style sphere", dir + "/state.data");
  write_lammps_input(*state, dir + "/in.lammps");
  {
    std::ofstream f(dir + "/demcal_forces.txt");
    f.precision(17);
    const auto& p = state->particles();
    for (std::size_t i = 0; i < p.size(); ++i)
      f << i + 1 << ' ' << p.fx[i] << ' ' << p.fy[i] << ' ' << p.fz[i] << '\n';
  }
  for (int t : threads) {
    demcal::dem::SystemOptions o;
    o.threads = t;
    System s = System::restore(state->particles(), state->cell(), o, 0.0, 0);
    const auto t0 = std::chrono::steady_clock::now();
    s.run(steps);
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto m = demcal::dem::measure(s);
    std::printf(
        "demcal threads=%d steps=%ld seconds=%.4f particle_steps_per_s=%.4g pressure=%.10g "
        "contacts=%zu\n",
        t, steps, sec, static_cast<double>(steps) * static_cast<double>(n) / sec,
        m.stress.contact.trace() / 3.0, m.contacts);
  }
  return 0;
} catch (const std::exception& e) {
  std::cerr << "bench_lammps_state: " << e.what() << '\n';
  return 1;
}
