#include "demcal/run/lammps_deck.hpp"

#include <cmath>
#include <fstream>
#include <map>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "demcal/common/printable.hpp"
#include "demcal/dem/generate.hpp"
#include "demcal/dem/measure.hpp"
#include "demcal/records/names.hpp"
#include "demcal/run/lammps_io.hpp"
#include "demcal/run/lammps_manifest.hpp"

namespace demcal::run::lammps {

namespace {

namespace fs = std::filesystem;

// A name that goes into a LAMMPS deck, the run script or a file name: LAMMPS has no quoting that
// stops `$` substitution, `#` comments or a newline starting a command, so a name is used only
// when it is a record name (records/names.hpp; the config reader has refused others already).
const std::string& deck_name(const std::string& name) {
  const std::string why = records::name_problem(name);
  if (!why.empty()) {
    throw std::logic_error("name '" + common::printable(name) + "' " + why +
                           " reached the LAMMPS export");
  }
  return name;
}

// `s` as one POSIX shell word: single quotes, in which the shell expands nothing.
std::string shell_word(const std::string& s) {
  std::string out = "'";
  for (const char c : s) {
    out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  }
  return out + "'";
}

std::string dump_command(const std::string& file, bool append) {
  return "all custom " + file + " " + kDumpColumns + " modify " + (append ? "append yes " : "") +
         "format float %.17g sort id";
}

class DeckWriter {
 public:
  DeckWriter(const SimulationConfig& config, fs::path dir, std::int64_t thin)
      : config_(config), dir_(std::move(dir)), thin_(thin) {}

  ExportSummary write() {
    const std::vector<dem::TestPlan> plans = build_test_plans(config_);
    dem::Gas gas = dem::random_gas(config_.gas);
    const dem::System sys(gas.particles, gas.cell, config_.system);
    dt_ = sys.dt();
    solid_ = dem::solid_volume(sys.particles());
    energy_floor_ = static_cast<double>(sys.particles().size()) * 0.5 *
                    config_.system.material.stiffness * std::pow(1e-4 * sys.r_mean(), 2);
    std::ofstream(dir_ / kConfigCopy, std::ios::binary) << config_.text;
    write_data(
        sys.particles(), sys.cell().lengths(), config_.system.material.density,
        "demcal random gas, seed " + std::to_string(config_.gas.seed) + " (demcal export lammps)",
        (dir_ / "gas.data").string());
    write_model(sys);
    lengths_[""] = sys.cell().lengths();
    Manifest manifest;
    manifest.particles = static_cast<std::int64_t>(sys.particles().size());
    manifest.dt = dt_;
    manifest.sample_thinning = thin_;
    for (const dem::TestPlan& p : plans) {
      manifest.tests.push_back(write_test(p));
    }
    write_run_script(plans);
    write_manifest(manifest, dir_);  // last: an export without it is incomplete
    return ExportSummary{manifest.tests.size(), sys.particles().size(), dt_};
  }

 private:
  void write_model(const dem::System& sys) {
    std::ofstream out(dir_ / kModelFile);
    const std::string k = exact_number(config_.system.material.stiffness);
    const std::string floor = exact_number(energy_floor_);
    out << "# demcal's contact model and integrator (demcal export lammps; docs/scale-out.md).\n"
        << model_commands(config_.system.material, sys.neighbor_list().skin(), dt_,
                          config_.system.contact)
        << "# Relaxation criterion: E_kin < tol * max(E_el, floor), E_el from the pair forces\n"
        << "# (sum |f_n|^2 / 2k over contacts: demcal's sum k delta^2 / 2 once the dashpot is "
           "calm).\n"
        << "compute demcal_ke all ke\n"
        << "compute demcal_fn all pair/local force\n"
        << "compute demcal_fn2 all reduce sumsq c_demcal_fn\n"
        << "variable demcal_eel equal c_demcal_fn2/(2*" << k << ")\n"
        << "variable demcal_eref equal \"(v_demcal_eel>" << floor
        << ")*v_demcal_eel+(v_demcal_eel<=" << floor << ")*" << floor << "\"\n"
        << "thermo_style custom step time lx ly lz c_demcal_ke v_demcal_eel\n"
        << "thermo_modify norm no\n";
    if (!out) {
      throw std::runtime_error("cannot write " + (dir_ / kModelFile).string());
    }
  }

  TestEntry write_test(const dem::TestPlan& plan) {
    TestEntry t;
    t.name = deck_name(plan.name);
    if (!plan.start.empty()) {
      deck_name(plan.start);
    }
    t.input = "in." + plan.name + ".lammps";
    t.log = "log." + plan.name + ".lammps";
    t.start_data = plan.start.empty() ? "gas.data" : plan.start + ".data";
    const auto it = lengths_.find(plan.start);
    if (it == lengths_.end()) {
      throw std::runtime_error("test '" + plan.name + "' starts from '" + plan.start +
                               "', which no earlier test makes");
    }
    dem::Vec3 L = it->second;
    std::ofstream out(dir_ / t.input);
    out << "# demcal export lammps: test '" << plan.name << "' (mode " << plan.mode << "), from "
        << (plan.start.empty() ? "the random gas" : "snapshot '" + plan.start + "'")
        << ".\n# Needs " << t.start_data << (plan.start.empty() ? "" : " (made by an earlier test)")
        << "; run: lmp -in " << t.input << " -log " << t.log << "\n"
        << "units si\natom_style sphere\nboundary p p p\ncomm_modify vel yes\n"
        << "read_data " << t.start_data << "\ninclude " << kModelFile << "\n";
    for (std::size_t k = 0; k < plan.stages.size(); ++k) {
      const std::string stem = plan.name + ".stage" + std::to_string(k + 1);
      out << "\n# stage " << k + 1 << ": " << dem::stage_label(plan.stages[k]) << "\n";
      if (const auto* s = std::get_if<dem::StrainStage>(&plan.stages[k])) {
        t.stages.push_back(write_strain_stage(out, *s, stem, L));
      } else if (const auto* r = std::get_if<dem::RelaxStage>(&plan.stages[k])) {
        t.stages.push_back(write_relax_stage(out, *r, stem));
      } else {
        const auto& snap = std::get<dem::SnapshotStage>(plan.stages[k]);
        StageEntry e;
        e.kind = "snapshot";
        e.dump = snap.name + ".snap.dump";
        write_snapshot(out, snap.name);
        lengths_[snap.name] = L;
        t.stages.push_back(std::move(e));
      }
    }
    if (!out) {
      throw std::runtime_error("cannot write " + (dir_ / t.input).string());
    }
    return t;
  }

  // A strain stage from the box lengths L (updated to the stage's end): `fix deform` runs of
  // exact step counts between the snapshots at the volume-fraction crossings.
  StageEntry write_strain_stage(std::ostream& out, const dem::StrainStage& s,
                                const std::string& stem, dem::Vec3& L) {
    const dem::StrainStagePath path = dem::strain_stage_path(s, L, solid_, dt_);
    const double lambda = s.scale();
    StageEntry e;
    e.kind = "strain";
    e.dump = stem + ".dump";
    e.steps = path.steps;
    e.every = dem::strain_sample_every(config_.sampling, lambda, dt_) * thin_;
    e.snapshots = path.snapshot_names;
    e.snapshot_steps = path.snapshot_steps;
    std::string deform;
    for (int a = 0; a < 3; ++a) {
      if (s.direction[a] != 0.0) {
        deform += std::string(" ") + "xyz"[a] + " trate " + exact_number(-lambda * s.direction[a]);
      }
    }
    out << "# d ln L / dt =" << deform << "; exactly " << path.steps
        << " steps (the stop condition applied to the box path)\n";
    begin_stage(out, e);
    std::int64_t at = 0;
    auto run_to = [&](std::int64_t step) {
      if (step == at) {
        return;
      }
      out << "fix demcal_deform all deform 1" << deform << " remap x\n"
          << "run " << step - at << "\nunfix demcal_deform\n";
      at = step;
    };
    for (std::size_t m = 0; m < path.snapshot_steps.size(); ++m) {
      run_to(path.snapshot_steps[m]);
      write_snapshot(out, path.snapshot_names[m]);
    }
    run_to(path.steps);
    end_stage(out, e);
    // Lengths at each crossing, for tests that start there.
    dem::PeriodicCell cell(L);
    cell.set_strain_rates(-lambda * s.direction);
    std::int64_t step = 0;
    for (std::size_t m = 0; m < path.snapshot_steps.size(); ++m) {
      for (; step < path.snapshot_steps[m]; ++step) {
        cell.advance(dt_);
      }
      lengths_[path.snapshot_names[m]] = cell.lengths();
    }
    L = path.end_lengths;
    return e;
  }

  // A relaxation: a fixed box until demcal's criterion holds (`fix halt`), at most max_steps.
  StageEntry write_relax_stage(std::ostream& out, const dem::RelaxStage& r,
                               const std::string& stem) {
    StageEntry e;
    e.kind = "relax";
    e.dump = stem + ".dump";
    e.steps = r.max_steps;
    e.every = config_.sampling.every_steps * thin_;
    out << "# fixed box until E_kin < " << exact_number(r.tolerance) << " * max(E_el, "
        << exact_number(energy_floor_) << "), checked every " << r.check_every << " steps, at most "
        << r.max_steps << " steps\n";
    begin_stage(out, e);
    out << "variable demcal_calm equal \"c_demcal_ke<" << exact_number(r.tolerance)
        << "*v_demcal_eref\"\n"
        << "fix demcal_halt all halt " << r.check_every << " v_demcal_calm > 0.5 error continue\n"
        << "run " << r.max_steps << "\nunfix demcal_halt\n";
    end_stage(out, e);
    return e;
  }

  void begin_stage(std::ostream& out, const StageEntry& e) {
    out << "reset_timestep 0\n"
        << "dump demcal_stage all custom " << e.every << ' ' << e.dump << ' ' << kDumpColumns
        << "\n"
        << "dump_modify demcal_stage format float %.17g sort id\n"
        << "thermo " << 10 * e.every << "\n";
  }
  // The stage's last state is always a sample: appended unless the dump already has it (the
  // importer drops a repeated step).
  void end_stage(std::ostream& out, const StageEntry& e) {
    out << "undump demcal_stage\nwrite_dump " << dump_command(e.dump, true) << "\n";
  }
  void write_snapshot(std::ostream& out, const std::string& name) {
    deck_name(name);
    out << "write_data " << name << ".data nocoeff\n"
        << "write_dump " << dump_command(name + ".snap.dump", false) << "\n";
  }

  void write_run_script(const std::vector<dem::TestPlan>& plans) {
    const fs::path path = dir_ / "run.sh";
    std::ofstream out(path);
    out << "#!/bin/sh\n"
        << "# Runs the exported tests in dependency order (each test reads the data file of its\n"
        << "# start snapshot, which an earlier test writes). LMP: the LAMMPS executable (default\n"
        << "# lmp); MPIRUN: a launcher prefix, e.g. MPIRUN=\"mpirun -np 8\" (default none).\n"
        << "# Then: demcal import lammps DIR -o RUN.h5 (docs/scale-out.md).\n"
        << "set -eu\ncd \"$(dirname \"$0\")\"\n"
        << ": \"${LMP:=lmp}\"\n: \"${MPIRUN:=}\"\n"
        << "hostname > " << kHostFile << " 2>/dev/null || true\n"
        << "run_test() {\n"
        << "  echo \"run.sh: test $1\"\n"
        << "  $MPIRUN $LMP -in \"in.$1.lammps\" -log \"log.$1.lammps\" -screen none\n"
        << "}\n";
    for (const dem::TestPlan& p : plans) {
      out << "run_test " << shell_word(deck_name(p.name)) << "  # after "
          << (p.start.empty() ? "nothing" : "the test that makes " + p.start) << "\n";
    }
    out << "echo \"run.sh: done\"\n";
    out.close();
    if (!out) {
      throw std::runtime_error("cannot write " + path.string());
    }
    fs::permissions(path, fs::perms::owner_exec | fs::perms::group_exec | fs::perms::others_exec,
                    fs::perm_options::add);
  }

  const SimulationConfig& config_;
  fs::path dir_;
  std::int64_t thin_ = 1;
  double dt_ = 0.0, solid_ = 0.0, energy_floor_ = 0.0;
  std::map<std::string, dem::Vec3> lengths_;  // box lengths of each snapshot ("" = the gas)
};

}  // namespace

ExportSummary write_export(const SimulationConfig& config, const fs::path& dir, std::int64_t thin) {
  return DeckWriter(config, dir, thin).write();
}

}  // namespace demcal::run::lammps
