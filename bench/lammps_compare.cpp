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

#include "packings.hpp"

namespace {

using demcal::dem::System;

void write_lammps_state(const System& s, const std::string& path) {
  const auto& p = s.particles();
  const auto L = s.cell().lengths();
  std::ofstream out(path);
  out.precision(17);
  out << "demcal jammed packing (nu = 0.70), atom_style sphere\n\n"
      << p.size() << " atoms\n1 atom types\n\n"
      << "0 " << L.x() << " xlo xhi\n0 " << L.y() << " ylo yhi\n0 " << L.z() << " zlo zhi\n\n"
      << "Atoms # sphere\n\n";
  const double density = s.material().density;
  for (std::size_t i = 0; i < p.size(); ++i)
    out << i + 1 << " 1 " << 2.0 * p.radius[i] << ' ' << density << ' ' << p.x[i] << ' ' << p.y[i]
        << ' ' << p.z[i] << '\n';
  out << "\nVelocities\n\n";
  for (std::size_t i = 0; i < p.size(); ++i)
    out << i + 1 << ' ' << p.vx[i] << ' ' << p.vy[i] << ' ' << p.vz[i] << " 0 0 0\n";
  if (!out) throw std::runtime_error("cannot write " + path);
}

// The same model in LAMMPS: Hooke normal spring k, normal dashpot gamma on the normal relative
// velocity ("damping velocity": force gamma * v_n, not scaled by the mass), no friction, viscous
// background damping -gamma_b v, velocity Verlet (nve/sphere), the same dt and skin.
void write_lammps_input(const System& s, const std::string& path) {
  const auto& m = s.material();
  std::ofstream out(path);
  out.precision(17);
  out << "# Written by bench_lammps_state for bench/compare-lammps.\n"
      << "units si\natom_style sphere\nboundary p p p\ncomm_modify vel yes\n"
      << "read_data state.data\n"
      << "pair_style granular\n"
      << "pair_coeff * * hooke " << m.stiffness << ' ' << m.damping
      << " tangential linear_nohistory 0.0 0.0 damping velocity\n"
      << "neighbor " << s.neighbor_list().skin() << " bin\n"
      << "neigh_modify delay 0 every 1 check yes\n"
      << "fix integrate all nve/sphere\n"
      << "fix background all viscous " << m.background_damping << '\n'
      << "timestep " << s.dt() << '\n'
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
  write_lammps_state(*state, dir + "/state.data");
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
