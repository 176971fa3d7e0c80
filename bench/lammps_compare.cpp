// bench_lammps_state [--model M] DIR [steps] [rounds] [LAMMPS_1 LAMMPS_2]: the demcal half of
// bench/compare-lammps.
//
// Builds the benchmark's jammed packing (N = 9261, nu = 0.70; or $DEMCAL_BENCH_N particles) and
// runs it with the contact model M:
//   frictionless  the linear spring-dashpot of the material (default)
//   friction      + tangential linear_history, k_t = 2/7 k, gamma_t = gamma / 2, mu = 0.5
//   rolling       + rolling sds, k_r = k_t, gamma_r = gamma_t, mu_r = 0.1
// It writes the state for LAMMPS (DIR/state.data; DIR/in.lammps with the same contact law
// (lammps_pair_coeff()), damping, time step and skin, for the timed runs; DIR/in_forces.lammps,
// which dumps LAMMPS' forces and torques before the first step, after it and after step 200),
// demcal's forces at the same steps (DIR/demcal_forces0.txt, 1.txt, 200.txt: id fx fy fz, and
// tx ty tz when the particles rotate), then times both codes from that state for `steps` steps
// (default 2000), `rounds` times (default 3). Each round runs, one after the other: demcal on 1
// thread, the shell command LAMMPS_1 (LAMMPS on one core), demcal on 2 threads, LAMMPS_2 (LAMMPS on
// two ranks); a frictional model runs on one thread only while the engine refuses more (the refusal
// is printed). Each LAMMPS command runs in DIR with "-var steps S -log lammps<T>_r<k>.log"
// appended; its throughput is read from the log's "Loop time" line, which leaves out LAMMPS's
// start-up as demcal's timing leaves out its own. Interleaving the codes round by round puts the
// machine's drift into both sides of each ratio. Without the two commands only demcal runs.
//
// The state's forces are those LAMMPS computes in its set-up, before the first step: the
// contact springs at zero and not advanced (demcal's own forces of a present state advance a
// copy of the springs by v_t dt, contact_loop.hpp), so both codes' first steps start from the
// same forces, and the forces after one step compare the advanced springs as well.
// Prints one line per run:
//   demcal round=K threads=T steps=S seconds=X particle_steps_per_s=Y pressure=P contacts=C
//   lammps round=K ranks=T steps=S seconds=X particle_steps_per_s=Y
// with P the contact (virial) pressure and C the number of contacts after the run, then per
// thread count the median over the rounds of the ratio demcal/LAMMPS (bench::median()), with its
// range:
//   ratio threads=T median=M min=A max=B
// and the memory of the first one-thread run's end: the engine's bytes per particle, the list's,
// and those of the contact history per listed pair (ContactHistory::bytes(), scratch included).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "demcal/dem/contact_loop.hpp"
#include "demcal/run/lammps_io.hpp"
#include "packings.hpp"
#include "rounds.hpp"

namespace {

using demcal::dem::ContactModel;
using demcal::dem::Particles;
using demcal::dem::System;

// The later step at which the forces are compared as well: the spins and springs have grown by
// then, and the two trajectories have not yet parted beyond round-off.
constexpr int kLaterStep = 200;

// The models of the comparison, by name; false for an unknown name.
bool contact_model(const std::string& name, const demcal::dem::Material& m, ContactModel* c) {
  *c = ContactModel{};
  if (name == "frictionless") return true;
  if (name != "friction" && name != "rolling") return false;
  c->tangential = demcal::dem::TangentialLaw::kLinearHistory;
  c->friction = 0.5;
  if (name == "rolling") {
    c->rolling = demcal::dem::RollingLaw::kSds;
    c->rolling_stiffness = c->tangential_stiffness_ratio * m.stiffness;
    c->rolling_damping = c->tangential_damping_ratio * m.damping;
    c->rolling_friction = 0.1;
  }
  return true;
}

// demcal's model commands (lammps_io's model_commands(), the same commands `demcal export lammps`
// writes) with the pair_coeff of the run's contact model.
std::string model_commands(const System& s) {
  std::istringstream in(
      demcal::run::lammps::model_commands(s.material(), s.neighbor_list().skin(), s.dt()));
  std::string out, line;
  while (std::getline(in, line)) {
    if (line.rfind("pair_coeff ", 0) == 0) {
      line = "pair_coeff * * " + demcal::dem::lammps_pair_coeff(s.material(), s.contact_model());
    }
    out += line;
    out += '\n';
  }
  return out;
}

// The inputs of bench/compare-lammps: the timed run (in.lammps) and the forces and torques before
// the first step, after it and after kLaterStep steps (in_forces.lammps).
void write_lammps_inputs(const System& s, const std::string& dir) {
  const std::string head = std::string("units si\natom_style sphere\nboundary p p p\n") +
                           "comm_modify vel yes\nread_data state.data\n" + model_commands(s);
  const std::string columns = s.particles().rotates() ? "id fx fy fz tqx tqy tqz" : "id fx fy fz";
  // One run from the state (a second run's set-up would recompute the forces at the full-step
  // velocities), dumped after the first and the kLaterStep-th step; the stride never runs out.
  std::ofstream forces(dir + "/in_forces.lammps");
  forces << "# Written by bench_lammps_state for bench/compare-lammps.\n"
         << head << "run 0\nwrite_dump all custom lammps_forces0.txt " << columns
         << " modify sort id format float %.17g\n"
         << "variable dumps equal stride(1,1000000000," << kLaterStep - 1 << ")\n"
         << "dump forces all custom 1 lammps_forces*.txt " << columns << "\n"
         << "dump_modify forces every v_dumps sort id format float %.17g\n"
         << "run " << kLaterStep << "\n";
  std::ofstream timed(dir + "/in.lammps");
  timed << "# Written by bench_lammps_state for bench/compare-lammps.\n"
        << head << "compute pv all pressure NULL virial\n"
        << "compute cn all contact/atom\n"
        << "compute cs all reduce sum c_cn\n"
        << "variable contacts equal c_cs/2\n"
        << "thermo_style custom step c_pv v_contacts\n"
        << "thermo_modify format float %.10g\n"
        << "run 0\n"
        << "thermo ${steps}\n"
        << "run ${steps}\n";
  if (!forces || !timed) throw std::runtime_error("cannot write the LAMMPS inputs in " + dir);
}

void write_forces(const Particles& p, const std::string& path) {
  std::ofstream f(path);
  f.precision(17);
  for (std::size_t i = 0; i < p.size(); ++i) {
    f << i + 1 << ' ' << p.fx[i] << ' ' << p.fy[i] << ' ' << p.fz[i];
    if (p.rotates()) f << ' ' << p.tx[i] << ' ' << p.ty[i] << ' ' << p.tz[i];
    f << '\n';
  }
  if (!f) throw std::runtime_error("cannot write " + path);
}

// The forces and torques of LAMMPS' set-up: background damping and the contacts with every
// spring at zero, not advanced (the law over dt = 0 adds no v_t dt).
void set_up_forces(const System& s, Particles& p) {
  const double damping = s.material().background_damping;
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.fx[i] = -damping * p.vx[i];
    p.fy[i] = -damping * p.vy[i];
    p.fz[i] = -damping * p.vz[i];
  }
  if (p.rotates()) {
    for (auto* t : {&p.tx, &p.ty, &p.tz}) std::fill(t->begin(), t->end(), 0.0);
  }
  demcal::dem::with_contact_law(s.material(), s.contact_model(), [&](const auto& law) {
    using Law = std::decay_t<decltype(law)>;
    demcal::dem::ContactHistory zero(Law::kHistory);
    zero.reset(s.neighbor_list());
    demcal::dem::add_frictional_contacts(p, s.cell(), s.neighbor_list(), law, zero, 0.0);
  });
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

void print_memory(const System& s) {
  const auto n = static_cast<double>(s.particles().size());
  const auto& h = s.contact_history();
  std::printf("memory engine_B_per_particle=%.1f list_B_per_particle=%.1f",
              static_cast<double>(s.state_bytes()) / n, static_cast<double>(s.list_bytes()) / n);
  if (h.width() > 0) {
    std::printf(" history_width=%zu listed_pairs=%zu history_B_per_pair=%.1f nominal=%zu",
                h.width(), h.pair_count(),
                static_cast<double>(h.bytes()) / static_cast<double>(h.pair_count()),
                h.bytes_per_pair());
  }
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) try {
  std::vector<std::string> args(argv + 1, argv + argc);
  std::string model_name = "frictionless";
  if (args.size() >= 2 && args[0] == "--model") {
    model_name = args[1];
    args.erase(args.begin(), args.begin() + 2);
  }
  if (args.empty() || args.size() > 5 || args.size() == 4) {
    std::cerr << "usage: bench_lammps_state [--model frictionless|friction|rolling] DIR [steps] "
                 "[rounds] [LAMMPS_1 LAMMPS_2]\n";
    return 2;
  }
  const std::string dir = args[0];
  const long steps = args.size() > 1 ? std::atol(args[1].c_str()) : 2000;
  const int rounds = args.size() > 2 ? std::atoi(args[2].c_str()) : 3;
  if (steps < 1 || rounds < 1) {
    std::cerr << "bench_lammps_state: steps and rounds must be positive integers\n";
    return 2;
  }
  const std::vector<std::string> lammps =
      args.size() == 5 ? std::vector<std::string>{args[3], args[4]} : std::vector<std::string>{};
  const char* env_n = std::getenv("DEMCAL_BENCH_N");
  const std::size_t n = env_n ? std::strtoul(env_n, nullptr, 10) : 9261;

  demcal::dem::SystemOptions options;
  if (!contact_model(model_name, options.material, &options.contact)) {
    std::cerr << "bench_lammps_state: --model " << model_name
              << ": expected frictionless, friction or rolling\n";
    return 2;
  }
  // The thread counts the engine takes with this model; the refusal of the others is printed.
  std::vector<int> threads;
  for (int t : {1, 2}) {
    options.threads = t;
    std::string error;
    if (options.is_valid(&error)) {
      threads.push_back(t);
    } else {
      std::printf("refused threads=%d: %s\n", t, error.c_str());
    }
  }

  const auto jammed = demcal::bench::make_jammed(n);
  // The forces of a time step's end use the half-step velocities; LAMMPS computes the forces of
  // the data file's state from its velocities. A fresh System does the same.
  options.threads = 1;
  const auto state = std::make_unique<System>(jammed->particles(), jammed->cell(), options);
  Particles start = state->particles();
  if (options.frictional()) set_up_forces(*state, start);
  demcal::run::lammps::write_data(start, state->cell().lengths(), state->material().density,
                                  "demcal jammed packing (nu = 0.70), atom_style sphere",
                                  dir + "/state.data");
  write_lammps_inputs(*state, dir);
  write_forces(start, dir + "/demcal_forces0.txt");
  {
    System s = System::restore(start, state->cell(), options, 0.0, 0);
    s.step();
    write_forces(s.particles(), dir + "/demcal_forces1.txt");
    s.run(kLaterStep - 1);
    write_forces(s.particles(), dir + "/demcal_forces" + std::to_string(kLaterStep) + ".txt");
  }
  std::vector<std::vector<double>> ratios(threads.size());
  for (int round = 1; round <= rounds; ++round) {
    for (std::size_t k = 0; k < threads.size(); ++k) {
      demcal::dem::SystemOptions o = options;
      o.threads = threads[k];
      System s = System::restore(start, state->cell(), o, 0.0, 0);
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
      if (round == 1 && k == 0) print_memory(s);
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
