// bench_lammps_state DIR [steps] [rounds] [LAMMPS_1 LAMMPS_2]: the demcal half of
// bench/compare-lammps.
//
// Builds the benchmark's jammed packing (N = 9261, nu = 0.70; or $DEMCAL_BENCH_N particles),
// writes it for LAMMPS (DIR/state.data, DIR/in.lammps with the same contact law, damping, time
// step and skin), writes demcal's forces on that state (DIR/demcal_forces.txt: id fx fy fz), then
// times both codes from that state for `steps` steps (default 2000), `rounds` times (default 3).
// Each round runs, one after the other: demcal on 1 thread, the shell command LAMMPS_1 (LAMMPS on
// one core), demcal on 2 threads, LAMMPS_2 (LAMMPS on two ranks). Each LAMMPS command runs in DIR
// with "-var steps S -log lammps<T>_r<k>.log" appended; its throughput is read from the log's
// "Loop time" line, which leaves out LAMMPS's start-up as demcal's timing leaves out its own.
// Interleaving the codes round by round puts the machine's drift into both sides of each ratio.
// Without the two commands only demcal runs. Prints one line per run:
//   demcal round=K threads=T steps=S seconds=X particle_steps_per_s=Y pressure=P contacts=C
//   lammps round=K ranks=T steps=S seconds=X particle_steps_per_s=Y
// with P the contact (virial) pressure and C the number of contacts after the run, then per
// thread count the median over the rounds of the ratio demcal/LAMMPS (bench::median()), with its
// range:
//   ratio threads=T median=M min=A max=B
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "demcal/run/lammps_io.hpp"
#include "packings.hpp"
#include "rounds.hpp"

namespace {

using demcal::dem::System;

// The input of bench/compare-lammps: demcal's model (lammps_io's model_commands(), the same
// commands `demcal export lammps` writes), then the first-step forces and a timed run.
void write_lammps_input(const System& s, const std::string& path) {
  std::ofstream out(path);
  out << "# Written by bench_lammps_state for bench/compare-lammps.\n"
      << "units si\natom_style sphere\nboundary p p p\ncomm_modify vel yes\n"
      << "read_data state.data\n"
      << demcal::run::lammps::model_commands(s.material(), s.neighbor_list().skin(), s.dt())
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

// Runs `command` in `dir` for one LAMMPS timing and returns its particle-steps per second, from
// the log's "Loop time of T on P procs for S steps with N atoms".
double run_lammps(const std::string& dir, const std::string& command, long steps, int ranks,
                  int round) {
  const std::string log = "lammps" + std::to_string(ranks) + "_r" + std::to_string(round) + ".log";
  const std::string line = "cd '" + dir + "' && " + command + " -var steps " +
                           std::to_string(steps) + " -log " + log + " -screen none";
  if (std::system(line.c_str()) != 0) throw std::runtime_error("LAMMPS failed: " + line);
  std::ifstream in(dir + "/" + log);
  std::string text;
  while (std::getline(in, text)) {
    if (text.rfind("Loop time of ", 0) != 0) continue;
    std::istringstream words(text);
    std::string w;
    double seconds = 0.0, atoms = 0.0;
    long loop_steps = 0;
    // Loop time of T on P procs for S steps with N atoms
    words >> w >> w >> w >> seconds >> w >> w >> w >> w >> loop_steps >> w >> w >> atoms;
    if (loop_steps == steps && seconds > 0.0) {
      const double rate = static_cast<double>(steps) * atoms / seconds;
      std::printf("lammps round=%d ranks=%d steps=%ld seconds=%.4f particle_steps_per_s=%.4g\n",
                  round, ranks, steps, seconds, rate);
      std::fflush(stdout);
      return rate;
    }
  }
  throw std::runtime_error("no 'Loop time' line for " + std::to_string(steps) + " steps in " + dir +
                           "/" + log);
}

}  // namespace

int main(int argc, char** argv) try {
  if (argc < 2 || argc > 6 || argc == 5) {
    std::cerr << "usage: bench_lammps_state DIR [steps] [rounds] [LAMMPS_1 LAMMPS_2]\n";
    return 2;
  }
  const std::string dir = argv[1];
  const long steps = argc > 2 ? std::atol(argv[2]) : 2000;
  const int rounds = argc > 3 ? std::atoi(argv[3]) : 3;
  if (steps < 1 || rounds < 1) {
    std::cerr << "bench_lammps_state: steps and rounds must be positive integers\n";
    return 2;
  }
  const std::vector<std::string> lammps =
      argc == 6 ? std::vector<std::string>{argv[4], argv[5]} : std::vector<std::string>{};
  const std::vector<int> threads = {1, 2};
  const char* env_n = std::getenv("DEMCAL_BENCH_N");
  const std::size_t n = env_n ? std::strtoul(env_n, nullptr, 10) : 9261;

  const auto jammed = demcal::bench::make_jammed(n);
  // The forces of a time step's end use the half-step velocities; LAMMPS computes the forces of
  // the data file's state from its velocities. A fresh System does the same.
  const auto state =
      std::make_unique<System>(jammed->particles(), jammed->cell(), demcal::dem::SystemOptions{});
  demcal::run::lammps::write_data(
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
  std::vector<std::vector<double>> ratios(threads.size());
  for (int round = 1; round <= rounds; ++round) {
    for (std::size_t k = 0; k < threads.size(); ++k) {
      demcal::dem::SystemOptions o;
      o.threads = threads[k];
      System s = System::restore(state->particles(), state->cell(), o, 0.0, 0);
      const auto t0 = std::chrono::steady_clock::now();
      s.run(steps);
      const double sec =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const auto m = demcal::dem::measure(s);
      const double rate = static_cast<double>(steps) * static_cast<double>(n) / sec;
      std::printf(
          "demcal round=%d threads=%d steps=%ld seconds=%.4f particle_steps_per_s=%.4g "
          "pressure=%.10g contacts=%zu\n",
          round, threads[k], steps, sec, rate, m.stress.contact.trace() / 3.0, m.contacts);
      std::fflush(stdout);
      if (!lammps.empty())
        ratios[k].push_back(rate / run_lammps(dir, lammps[k], steps, threads[k], round));
    }
  }
  for (std::size_t k = 0; k < threads.size() && !lammps.empty(); ++k) {
    const auto [lo, hi] = std::minmax_element(ratios[k].begin(), ratios[k].end());
    std::printf("ratio threads=%d median=%.3g min=%.3g max=%.3g\n", threads[k],
                demcal::bench::median(ratios[k]), *lo, *hi);
  }
  return 0;
} catch (const std::exception& e) {
  std::cerr << "bench_lammps_state: " << e.what() << '\n';
  return 1;
}
