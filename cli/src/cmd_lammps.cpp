// `demcal export lammps CONFIG -o DIR/` and `demcal import lammps DIR/ -o RUN.h5`: the programme
// of a config as LAMMPS input decks, and their dumps measured back into standard records
// (docs/scale-out.md).
//
// The export walks the config's test plans. The box of a strain stage moves independently of the
// particles (dem::strain_stage_path()), so every strain stage becomes an exact number of steps of
// `fix deform ... trate` and every snapshot crossing an exact step; relaxations become `fix halt`
// on demcal's criterion. Every test is its own input deck that starts from the data file of its
// start snapshot. The decks dump id, radius, x, v at demcal's sample points; the import rebuilds
// each dumped state as a dem::System and samples it with dem::make_sample(), the code run_test()
// samples with, so every standard column is measured by demcal.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "commands.hpp"
#include "demcal/common/printable.hpp"
#include "demcal/common/toml_guard.hpp"
#include "demcal/dem/generate.hpp"
#include "demcal/dem/measure.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/records/names.hpp"
#include "demcal/run/record_convert.hpp"
#include "demcal/version.hpp"
#include "embedded_configs.hpp"
#include "errors.hpp"
#include "lammps_io.hpp"
#include "option_parsing.hpp"
#include "output_lock.hpp"
#include "sim_config.hpp"
#include "toml_reader.hpp"

namespace demcal::cli {

namespace {

namespace fs = std::filesystem;

constexpr const char* kManifest = "manifest.toml";
constexpr const char* kManifestFormat = "demcal-lammps-export";
constexpr int kManifestVersion = 1;
constexpr const char* kConfigCopy = "config.toml";
constexpr const char* kModelFile = "model.lammps";
constexpr const char* kHostFile = "lammps-host.txt";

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

// TOML written by toml++ with basic strings only (every special character escaped).
constexpr toml::format_flags kTomlFlags = toml::format_flags::indentation;

std::string num(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

std::string dump_command(const std::string& file, bool append) {
  return "all custom " + file + " " + lammps::kDumpColumns + " modify " +
         (append ? "append yes " : "") + "format float %.17g sort id";
}

// ---------------------------------------------------------------------------------------------
// Export

struct ExportOptions {
  std::string config;
  std::string output;
  std::int64_t thin = 1;
  bool overwrite = false;
};

// What the manifest says about one stage.
struct StageEntry {
  std::string kind;        // "strain", "relax", "snapshot"
  std::string dump;        // strain, relax: the stage's dump; snapshot: the snapshot's dump
  std::int64_t steps = 0;  // strain: exact; relax: the cap
  std::int64_t every = 0;  // dump period in steps
  std::vector<std::string> snapshots;  // strain: the snapshots at volume-fraction crossings
  std::vector<std::int64_t> snapshot_steps;
};

struct TestEntry {
  std::string name;
  std::string input, log, start_data;
  std::vector<StageEntry> stages;
};

class DeckWriter {
 public:
  DeckWriter(const SimulationConfig& config, const ExportOptions& o)
      : config_(config), o_(o), dir_(o.output) {}

  void write() {
    const std::vector<dem::TestPlan> plans = build_test_plans(config_);
    dem::Gas gas = dem::random_gas(config_.gas);
    const dem::System sys(gas.particles, gas.cell, config_.system);
    dt_ = sys.dt();
    solid_ = dem::solid_volume(sys.particles());
    energy_floor_ = static_cast<double>(sys.particles().size()) * 0.5 *
                    config_.system.material.stiffness * std::pow(1e-4 * sys.r_mean(), 2);
    prepare_directory();
    std::ofstream(dir_ / kConfigCopy, std::ios::binary) << config_.text;
    lammps::write_data(
        sys.particles(), sys.cell().lengths(), config_.system.material.density,
        "demcal random gas, seed " + std::to_string(config_.gas.seed) + " (demcal export lammps)",
        (dir_ / "gas.data").string());
    write_model(sys);
    lengths_[""] = sys.cell().lengths();
    std::vector<TestEntry> tests;
    for (const dem::TestPlan& p : plans) {
      tests.push_back(write_test(p));
    }
    write_run_script(plans);
    write_manifest(tests, sys.particles().size());  // last: an export without it is incomplete
    std::cout << "export lammps: " << tests.size() << " tests, N = " << sys.particles().size()
              << ", dt = " << dt_ << " -> " << dir_.string() << "/ (run "
              << (dir_ / "run.sh").string() << ", then demcal import lammps " << dir_.string()
              << " -o RUN.h5)\n";
  }

 private:
  void prepare_directory() {
    std::error_code ec;
    if (fs::exists(dir_) && !fs::is_directory(dir_)) {
      FailOption("-o", dir_.string() + " exists and is not a directory");
    }
    if (fs::exists(dir_) && !fs::is_empty(dir_) && !o_.overwrite) {
      FailOption("-o", dir_.string() + " is not empty (use --overwrite)");
    }
    if (fs::exists(dir_ / kManifest)) {
      fs::remove(dir_ / kManifest);
    }
    fs::create_directories(dir_, ec);
    if (ec) {
      FailOption("-o", "cannot create " + dir_.string() + ": " + ec.message());
    }
  }

  void write_model(const dem::System& sys) {
    std::ofstream out(dir_ / kModelFile);
    out << "# demcal's contact model and integrator (demcal export lammps; docs/scale-out.md).\n"
        << lammps::model_commands(config_.system.material, sys.neighbor_list().skin(), dt_)
        << "# Relaxation criterion: E_kin < tol * max(E_el, floor), E_el from the pair forces\n"
        << "# (sum |f_n|^2 / 2k over contacts: demcal's sum k delta^2 / 2 once the dashpot is "
           "calm).\n"
        << "compute demcal_ke all ke\n"
        << "compute demcal_fn all pair/local force\n"
        << "compute demcal_fn2 all reduce sumsq c_demcal_fn\n"
        << "variable demcal_eel equal c_demcal_fn2/(2*" << num(config_.system.material.stiffness)
        << ")\n"
        << "variable demcal_eref equal \"(v_demcal_eel>" << num(energy_floor_)
        << ")*v_demcal_eel+(v_demcal_eel<=" << num(energy_floor_) << ")*" << num(energy_floor_)
        << "\"\n"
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
      StageEntry e;
      out << "\n# stage " << k + 1 << ": " << dem::stage_label(plan.stages[k]) << "\n";
      if (const auto* s = std::get_if<dem::StrainStage>(&plan.stages[k])) {
        const dem::StrainStagePath path = dem::strain_stage_path(*s, L, solid_, dt_);
        const double lambda = s->scale();
        e.kind = "strain";
        e.dump = stem + ".dump";
        e.steps = path.steps;
        e.every = dem::strain_sample_every(config_.sampling, lambda, dt_) * o_.thin;
        e.snapshots = path.snapshot_names;
        e.snapshot_steps = path.snapshot_steps;
        std::string deform;
        for (int a = 0; a < 3; ++a) {
          if (s->direction[a] != 0.0) {
            deform += std::string(" ") + "xyz"[a] + " trate " + num(-lambda * s->direction[a]);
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
        cell.set_strain_rates(-lambda * s->direction);
        std::int64_t step = 0;
        for (std::size_t m = 0; m < path.snapshot_steps.size(); ++m) {
          for (; step < path.snapshot_steps[m]; ++step) {
            cell.advance(dt_);
          }
          lengths_[path.snapshot_names[m]] = cell.lengths();
        }
        L = path.end_lengths;
      } else if (const auto* r = std::get_if<dem::RelaxStage>(&plan.stages[k])) {
        e.kind = "relax";
        e.dump = stem + ".dump";
        e.steps = r->max_steps;
        e.every = config_.sampling.every_steps * o_.thin;
        out << "# fixed box until E_kin < " << num(r->tolerance) << " * max(E_el, "
            << num(energy_floor_) << "), checked every " << r->check_every << " steps, at most "
            << r->max_steps << " steps\n";
        begin_stage(out, e);
        out << "variable demcal_calm equal \"c_demcal_ke<" << num(r->tolerance)
            << "*v_demcal_eref\"\n"
            << "fix demcal_halt all halt " << r->check_every
            << " v_demcal_calm > 0.5 error continue\n"
            << "run " << r->max_steps << "\nunfix demcal_halt\n";
        end_stage(out, e);
      } else {
        const auto& snap = std::get<dem::SnapshotStage>(plan.stages[k]);
        e.kind = "snapshot";
        e.dump = snap.name + ".snap.dump";
        write_snapshot(out, snap.name);
        lengths_[snap.name] = L;
      }
      t.stages.push_back(std::move(e));
    }
    if (!out) {
      throw std::runtime_error("cannot write " + (dir_ / t.input).string());
    }
    return t;
  }

  void begin_stage(std::ostream& out, const StageEntry& e) {
    out << "reset_timestep 0\n"
        << "dump demcal_stage all custom " << e.every << ' ' << e.dump << ' '
        << lammps::kDumpColumns << "\n"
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

  void write_manifest(const std::vector<TestEntry>& tests, std::size_t n) {
    const fs::path path = dir_ / kManifest;
    toml::table root{{"format", kManifestFormat},
                     {"version", kManifestVersion},
                     {"demcal_version", std::string(kVersion)},
                     {"config", kConfigCopy},
                     {"particles", static_cast<std::int64_t>(n)},
                     {"dt", dt_},
                     {"sample_thinning", o_.thin}};
    toml::array test_array;
    for (const TestEntry& t : tests) {
      toml::array stages;
      for (const StageEntry& e : t.stages) {
        toml::array names, steps;
        for (const std::string& name : e.snapshots) {
          names.push_back(name);
        }
        for (const std::int64_t step : e.snapshot_steps) {
          steps.push_back(step);
        }
        stages.push_back(toml::table{{"kind", e.kind},
                                     {"dump", e.dump},
                                     {"steps", e.steps},
                                     {"every", e.every},
                                     {"snapshots", std::move(names)},
                                     {"snapshot_steps", std::move(steps)}});
      }
      test_array.push_back(toml::table{{"name", t.name},
                                       {"input", t.input},
                                       {"log", t.log},
                                       {"start_data", t.start_data},
                                       {"stage", std::move(stages)}});
    }
    root.insert("test", std::move(test_array));
    std::ofstream out(path);
    out << "# Written by demcal export lammps; read by demcal import lammps.\n"
        << toml::toml_formatter(root, kTomlFlags) << "\n";
    out.close();
    if (!out) {
      throw std::runtime_error("cannot write " + path.string());
    }
  }

  const SimulationConfig& config_;
  const ExportOptions& o_;
  fs::path dir_;
  double dt_ = 0.0, solid_ = 0.0, energy_floor_ = 0.0;
  std::map<std::string, dem::Vec3> lengths_;  // box lengths of each snapshot ("" = the gas)
};

// ---------------------------------------------------------------------------------------------
// Import

struct ImportOptions {
  std::string input;
  std::string output;
  bool overwrite = false;
};

class Manifest {
 public:
  explicit Manifest(const fs::path& dir) : path_((dir / kManifest).string()) {
    if (!fs::is_directory(dir)) {
      throw ConfigError(dir.string() +
                        ": not a directory (expected the folder of a LAMMPS export)");
    }
    if (!fs::exists(path_)) {
      throw ConfigError(path_ +
                        ": missing (expected the manifest that demcal export lammps writes "
                        "last; is the export complete?)");
    }
    try {
      const std::string text = read_text_file(path_, "manifest");
      common::check_toml_text(text, path_);
      table_ = toml::parse(text, path_);
    } catch (const common::TomlLimitError& e) {
      throw ConfigError(e.what());
    } catch (const toml::parse_error& e) {
      throw ConfigError(path_ + ":" + std::to_string(e.source().begin.line) +
                        ": not valid TOML: " + common::printable(e.description(), 300));
    }
    if (str(table_, "format", "") != kManifestFormat ||
        integer(table_, "version", "") != kManifestVersion) {
      fail("", "format = \"" + std::string(kManifestFormat) +
                   "\" and version = " + std::to_string(kManifestVersion));
    }
    particles = integer(table_, "particles", "");
    dt = number(table_, "dt", "");
    config = file_name(str(table_, "config", ""), "config");
    sample_thinning = integer(table_, "sample_thinning", "");
    const toml::array* arr = table_["test"].as_array();
    if (!arr) {
      fail("test", "an array of [[test]] tables");
    }
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const toml::table* t = (*arr)[i].as_table();
      const std::string where = "test[" + std::to_string(i) + "]";
      if (!t) {
        fail(where, "a table");
      }
      TestEntry e;
      e.name = name(str(*t, "name", where), where + ".name");
      e.input = file_name(str(*t, "input", where), where + ".input");
      e.log = file_name(str(*t, "log", where), where + ".log");
      e.start_data = file_name(str(*t, "start_data", where), where + ".start_data");
      const toml::array* st = (*t)["stage"].as_array();
      if (!st) {
        fail(where + ".stage", "an array of [[test.stage]] tables");
      }
      for (std::size_t k = 0; k < st->size(); ++k) {
        const std::string w = where + ".stage[" + std::to_string(k) + "]";
        const toml::table* s = (*st)[k].as_table();
        if (!s) {
          fail(w, "a table");
        }
        StageEntry se;
        se.kind = str(*s, "kind", w);
        se.dump = file_name(str(*s, "dump", w), w + ".dump");
        se.steps = integer(*s, "steps", w);
        se.every = integer(*s, "every", w);
        const toml::array* names = (*s)["snapshots"].as_array();
        const toml::array* steps = (*s)["snapshot_steps"].as_array();
        if (!names || !steps || names->size() != steps->size()) {
          fail(w, "arrays snapshots and snapshot_steps of equal length");
        }
        for (std::size_t m = 0; m < names->size(); ++m) {
          const auto n = (*names)[m].value<std::string>();
          const auto v = (*steps)[m].value<std::int64_t>();
          if (!n || !v) {
            fail(w + ".snapshots", "names and integer steps");
          }
          se.snapshots.push_back(name(*n, w + ".snapshots"));
          se.snapshot_steps.push_back(*v);
        }
        if ((se.kind == "strain" || se.kind == "relax") && (se.steps < 1 || se.every < 1)) {
          fail(w, "steps >= 1 and every >= 1");
        }
        e.stages.push_back(std::move(se));
      }
      tests.push_back(std::move(e));
    }
  }

  [[noreturn]] void fail(const std::string& key, const std::string& expected) const {
    throw ConfigError(path_ + ": " + (key.empty() ? "" : key + ": ") + "expected " + expected);
  }
  [[nodiscard]] const std::string& path() const { return path_; }

  std::int64_t particles = 0, sample_thinning = 1;
  double dt = 0.0;
  std::string config;
  std::vector<TestEntry> tests;

 private:
  std::string str(const toml::table& t, const char* key, const std::string& where) const {
    const auto v = t[key].value<std::string>();
    if (!v) {
      fail(where.empty() ? key : where + "." + key, "a string");
    }
    return *v;
  }
  // A test or snapshot name of the export: a record name (records/names.hpp).
  std::string name(const std::string& v, const std::string& key) const {
    const std::string why = records::name_problem(v);
    if (!why.empty()) {
      fail(key, "a test or snapshot name, found '" + common::printable(v) + "', which " + why);
    }
    return v;
  }
  // A file of the export: a plain name inside the export folder, of the record-name characters
  // (so no '/', no leading '.', no "..").
  std::string file_name(const std::string& v, const std::string& key) const {
    const std::string why = records::name_problem(v, 255);
    if (!why.empty()) {
      fail(key, "a plain file name inside the export folder, found '" + common::printable(v) +
                    "', which " + why);
    }
    return v;
  }
  std::int64_t integer(const toml::table& t, const char* key, const std::string& where) const {
    const auto v = t[key].value<std::int64_t>();
    if (!v) {
      fail(where.empty() ? key : where + "." + key, "an integer");
    }
    return *v;
  }
  double number(const toml::table& t, const char* key, const std::string& where) const {
    const auto v = t[key].value<double>();
    if (!v || !std::isfinite(*v)) {
      fail(where.empty() ? key : where + "." + key, "a number");
    }
    return *v;
  }

  std::string path_;
  toml::table table_;
};

// The first line of a LAMMPS log ("LAMMPS (29 Sep 2021 - Update 2)"), or "" when there is none.
std::string lammps_version(const fs::path& log) {
  std::ifstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("LAMMPS (", 0) == 0) {
      return line;
    }
  }
  return "";
}

class Importer {
 public:
  Importer(const ImportOptions& o) : dir_(o.input), manifest_(dir_) {}

  records::RunRecord run() {
    const fs::path config_path = dir_ / manifest_.config;
    if (!fs::exists(config_path)) {
      throw ConfigError(config_path.string() + ": missing (expected the config the export copied)");
    }
    config_ = load_simulation_config(config_path.string());
    plans_ = build_test_plans(config_);
    check_manifest();
    records::RunRecord run = run::run_header(config_);
    std::string host;
    std::ifstream(dir_ / kHostFile) >> host;
    if (!records::name_problem(host, 128).empty()) {
      host.clear();  // a host name, or unknown
    }
    std::string version;
    for (const TestEntry& t : manifest_.tests) {
      if (version.empty()) {
        version = lammps_version(dir_ / t.log);
      }
    }
    engine_ = (version.empty() ? std::string("LAMMPS") : version) + ", imported by demcal " +
              kVersion + " from " + dir_.string();
    run.host = (host.empty() ? std::string("unknown") : host) + " (LAMMPS; imported on " +
               run::host_name() + ")";
    run.parameters["engine.lammps"] = 1.0;
    run.parameters["integration.dt"] = manifest_.dt;  // the step the decks ran with
    run.parameters["export.sample_thinning"] = static_cast<double>(manifest_.sample_thinning);
    for (std::size_t i = 0; i < plans_.size(); ++i) {
      run.tests.push_back(import_test(plans_[i], manifest_.tests[i]));
    }
    run.end_time = run::utc_now();
    return run;
  }

 private:
  void check_manifest() {
    const std::string& mp = manifest_.path();
    if (manifest_.particles != static_cast<std::int64_t>(config_.gas.count)) {
      throw ConfigError(mp + ": particles = " + std::to_string(manifest_.particles) +
                        ", expected " + std::to_string(config_.gas.count) + " from the config");
    }
    dem::Gas gas = dem::random_gas(config_.gas);
    const dem::System probe(gas.particles, gas.cell, config_.system);
    if (std::abs(manifest_.dt - probe.dt()) > 1e-12 * probe.dt()) {
      throw ConfigError(mp + ": dt = " + num(manifest_.dt) + ", expected " + num(probe.dt()) +
                        " from the config");
    }
    if (manifest_.tests.size() != plans_.size()) {
      throw ConfigError(mp + ": " + std::to_string(manifest_.tests.size()) + " tests, expected " +
                        std::to_string(plans_.size()) + " from the config");
    }
    for (std::size_t i = 0; i < plans_.size(); ++i) {
      const TestEntry& t = manifest_.tests[i];
      const dem::TestPlan& p = plans_[i];
      if (t.name != p.name) {
        throw ConfigError(mp + ": test " + std::to_string(i + 1) + " is '" + t.name +
                          "', expected '" + p.name + "' from the config");
      }
      if (t.stages.size() != p.stages.size()) {
        throw ConfigError(mp + ": test '" + t.name + "' has " + std::to_string(t.stages.size()) +
                          " stages, expected " + std::to_string(p.stages.size()));
      }
      for (std::size_t k = 0; k < p.stages.size(); ++k) {
        const char* kind = std::holds_alternative<dem::StrainStage>(p.stages[k])  ? "strain"
                           : std::holds_alternative<dem::RelaxStage>(p.stages[k]) ? "relax"
                                                                                  : "snapshot";
        if (t.stages[k].kind != kind) {
          throw ConfigError(mp + ": test '" + t.name + "' stage " + std::to_string(k + 1) +
                            " is '" + t.stages[k].kind + "', expected '" + kind + "'");
        }
      }
    }
  }

  // The state of a frame as a System in a cell with the given reference lengths and strain rates.
  dem::System state(const lammps::DumpFrame& f, const std::string& file, const dem::Vec3& ref,
                    const dem::Vec3& rates) const {
    if (f.size() != config_.gas.count) {
      throw ConfigError(file + ": frame at step " + std::to_string(f.step) + " has " +
                        std::to_string(f.size()) + " atoms, expected " +
                        std::to_string(config_.gas.count));
    }
    dem::PeriodicCell cell(f.hi - f.lo);
    cell.set_reference_lengths(ref);
    cell.set_strain_rates(rates);
    dem::Particles p;
    const double density = config_.system.material.density;
    for (std::size_t i = 0; i < f.size(); ++i) {
      p.add(cell.wrap(f.x[i] - f.lo.x(), 0), cell.wrap(f.y[i] - f.lo.y(), 1),
            cell.wrap(f.z[i] - f.lo.z(), 2), f.radius[i], density);
      p.vx[i] = f.vx[i];
      p.vy[i] = f.vy[i];
      p.vz[i] = f.vz[i];
    }
    try {
      return dem::System(std::move(p), cell, config_.system);
    } catch (const std::exception& e) {
      throw ConfigError(file + ": frame at step " + std::to_string(f.step) +
                        " is not a valid state: " + e.what());
    }
  }

  // Calls visit(frame) for each frame of a dump in file order, one frame in memory at a time; a
  // frame with the step of the one before it is dropped (a stage's end, written twice when it
  // falls on a sample point). Returns the number of frames visited.
  template <class Visit>
  std::size_t for_each_frame(const std::string& name, Visit&& visit) const {
    const std::string path = (dir_ / name).string();
    if (!fs::exists(path)) {
      throw ConfigError(path + ": missing (expected the dump of the LAMMPS run; run run.sh first)");
    }
    try {
      lammps::DumpReader reader(path);
      lammps::DumpFrame f;
      std::size_t n = 0;
      std::int64_t prev = -1;
      while (reader.next(f)) {
        if (n > 0 && f.step == prev) {
          continue;
        }
        prev = f.step;
        ++n;
        visit(f);
      }
      if (n == 0) {
        throw ConfigError(path + ": expected at least one frame, found none");
      }
      return n;
    } catch (const ConfigError&) {
      throw;
    } catch (const std::exception& e) {
      throw ConfigError(e.what());
    }
  }

  // The one frame of a snapshot's dump.
  lammps::DumpFrame single_frame(const std::string& name) const {
    lammps::DumpFrame one;
    const std::size_t n = for_each_frame(name, [&](const lammps::DumpFrame& f) { one = f; });
    if (n != 1) {
      throw ConfigError((dir_ / name).string() + ": expected one frame, found " +
                        std::to_string(n));
    }
    return one;
  }

  records::TestRecord import_test(const dem::TestPlan& plan, const TestEntry& entry) {
    records::TestRecord rec = run::empty_record(plan);
    rec.strings["engine"] = engine_;

    std::int64_t offset = 0;  // absolute step of the stage's start
    if (!plan.start.empty()) {
      const auto it = snapshot_steps_.find(plan.start);
      if (it == snapshot_steps_.end()) {
        throw ConfigError(manifest_.path() + ": test '" + plan.name + "' starts from '" +
                          plan.start + "', which no earlier test made");
      }
      offset = it->second;
    }
    const std::int64_t first_step = offset;
    std::optional<dem::Vec3> ref;
    std::optional<dem::System> last;
    std::vector<std::string> warnings;
    double max_rate = 0.0;
    const double dt = manifest_.dt;
    for (std::size_t k = 0; k < plan.stages.size(); ++k) {
      const StageEntry& e = entry.stages[k];
      const std::string file = (dir_ / e.dump).string();
      if (const auto* snap = std::get_if<dem::SnapshotStage>(&plan.stages[k])) {
        if (!last) {
          throw ConfigError(file + ": a snapshot before any stage ran");
        }
        dem::System s = state(single_frame(e.dump), file, *ref, dem::Vec3::Zero());
        s.set_time(last->time(), last->steps());
        rec.snapshots.push_back(run::to_snapshot(snap->name, s));
        snapshot_steps_[snap->name] = last->steps();
        continue;
      }
      const auto* strain = std::get_if<dem::StrainStage>(&plan.stages[k]);
      const double lambda = strain ? strain->scale() : 0.0;
      const dem::Vec3 rates = strain ? dem::Vec3(-lambda * strain->direction) : dem::Vec3::Zero();
      if (strain) {
        max_rate = std::max(
            max_rate, lambda * std::max(std::abs(strain->direction.sum()),
                                        dem::deviatoric_invariant_diagonal(strain->direction)));
      }
      // The sample points: the test's start (stage 0 only), multiples of `every` before the
      // stage's end, then the end. A frame is checked and measured once the next one shows
      // whether it is the last; later stages drop the copy of the previous stage's end that
      // LAMMPS dumps when a run starts.
      std::optional<lammps::DumpFrame> pending;
      // The box follows the stage's path exactly: L_start exp(rate step dt), to round-off.
      std::optional<dem::Vec3> stage_box;
      if (last) {
        stage_box = last->cell().lengths();
      }
      auto check_box = [&](const lammps::DumpFrame& f, const std::string& where) {
        const dem::Vec3 box = f.hi - f.lo;
        if (!stage_box) {
          stage_box = box;
        }
        for (int a = 0; a < 3; ++a) {
          const double expected =
              (*stage_box)[a] * std::exp(rates[a] * static_cast<double>(f.step) * dt);
          if (!(std::abs(box[a] / expected - 1.0) < 1e-9)) {
            std::ostringstream os;
            os.precision(12);
            os << where << ": frame at step " << f.step << " has L_"
               << "xyz"[a] << " = " << box[a] << ", expected " << expected
               << " on the stage's box path (a dump of another export or config?)";
            throw ConfigError(os.str());
          }
        }
      };
      std::int64_t next = k == 0 ? 0 : e.every;  // the next regular sample point
      std::int64_t previous = -1;
      std::size_t index = 0;
      auto take = [&](const lammps::DumpFrame& f, bool is_last) {
        ++index;
        if (!is_last && f.step != next) {
          throw ConfigError(file + ": frame " + std::to_string(index) + " at step " +
                            std::to_string(f.step) + ", expected step " + std::to_string(next));
        }
        if (is_last && strain && f.step != e.steps) {
          throw ConfigError(file + ": last frame at step " + std::to_string(f.step) +
                            ", expected " + std::to_string(e.steps) +
                            " (the stage's end; truncated dump?)");
        }
        if (is_last && !strain && (f.step < 1 || f.step > e.steps)) {
          throw ConfigError(file + ": last frame at step " + std::to_string(f.step) +
                            ", expected the relaxation's end in 1.." + std::to_string(e.steps));
        }
        if (is_last && (f.step > next || f.step <= previous)) {
          throw ConfigError(file + ": last frame at step " + std::to_string(f.step) +
                            ", expected a frame at step " + std::to_string(next) +
                            " before it (frames missing?)");
        }
        check_box(f, file);
        if (!ref) {
          ref = f.hi - f.lo;  // strains are measured from the test's start
        }
        const bool first = k == 0 && f.step == 0;
        dem::System s = state(f, file, *ref, first ? dem::Vec3::Zero() : rates);
        const std::int64_t step = offset + f.step;
        s.set_time(static_cast<double>(step) * dt, step);
        rec.series.append_row(
            run::standard_row(dem::make_sample(s, plan, k, first ? 0.0 : lambda)));
        previous = f.step;
        next = f.step + e.every;
        last.emplace(std::move(s));
      };
      for_each_frame(e.dump, [&](const lammps::DumpFrame& f) {
        if (k > 0 && f.step == 0 && !pending && index == 0) {
          return;
        }
        if (pending) {
          take(*pending, false);
        }
        pending = f;
      });
      if (!pending) {
        throw ConfigError(file + ": expected frames after step 0, found none (truncated dump?)");
      }
      take(*pending, true);
      const std::int64_t end = pending->step;
      // Snapshots at volume-fraction crossings.
      for (std::size_t m = 0; m < e.snapshots.size(); ++m) {
        const std::string name = e.snapshots[m] + ".snap.dump";
        const lammps::DumpFrame f = single_frame(name);
        if (f.step != e.snapshot_steps[m]) {
          throw ConfigError((dir_ / name).string() + ": frame at step " + std::to_string(f.step) +
                            ", expected step " + std::to_string(e.snapshot_steps[m]));
        }
        check_box(f, (dir_ / name).string());
        dem::System s = state(f, (dir_ / name).string(), *ref, rates);
        const std::int64_t step = offset + f.step;
        s.set_time(static_cast<double>(step) * dt, step);
        rec.snapshots.push_back(run::to_snapshot(e.snapshots[m], s));
        snapshot_steps_[e.snapshots[m]] = step;
      }
      if (const auto* r = std::get_if<dem::RelaxStage>(&plan.stages[k]); r && end >= r->max_steps) {
        const double floor = static_cast<double>(last->particles().size()) * 0.5 *
                             config_.system.material.stiffness * std::pow(1e-4 * last->r_mean(), 2);
        const double ratio =
            dem::kinetic_energy(last->particles()) / std::max(dem::elastic_energy(*last), floor);
        if (!(ratio < r->tolerance)) {
          std::ostringstream os;
          os << "test '" << plan.name << "', stage " << k + 1 << " '" << r->label
             << "': E_kin / E_el = " << ratio << " still above the tolerance " << r->tolerance
             << " after max_steps = " << r->max_steps << " (LAMMPS run)";
          warnings.push_back(os.str());
        }
      }
      offset += end;
      // A snapshot stage right after this one stores the same state under its own name.
      const bool named_next = k + 1 < plan.stages.size() &&
                              std::holds_alternative<dem::SnapshotStage>(plan.stages[k + 1]);
      if (!named_next) {
        rec.snapshots.push_back(run::to_snapshot(
            plan.name + ".stage" + std::to_string(k + 1) + "." + dem::stage_label(plan.stages[k]),
            *last));
      }
    }
    if (!last) {
      throw ConfigError(manifest_.path() + ": test '" + plan.name + "' has no stages");
    }
    rec.snapshots.push_back(run::to_snapshot(plan.name + ".end", *last));
    rec.complete = true;
    const double pressure =
        rec.series.rows() ? rec.series.at(records::Column::kP).values.back() : 0.0;
    run::store_groups(
        dem::dimensionless_groups(config_.system.material, last->r_min(), last->r_mean(),
                                  last->r_max(), dt, max_rate, pressure),
        rec.numbers);
    rec.numbers["max_strain_rate"] = max_rate;
    rec.numbers["steps"] = static_cast<double>(offset);
    rec.numbers["test_steps"] = static_cast<double>(offset - first_step);
    std::string all;
    for (const std::string& w : warnings) {
      std::cerr << "demcal: warning: " << w << "\n";
      all += (all.empty() ? "" : "\n") + w;
    }
    if (!all.empty()) {
      rec.strings["warnings"] = all;
    }
    std::cout << "import lammps: " << plan.name << ": " << rec.series.rows() << " samples, "
              << offset - first_step << " steps\n";
    return rec;
  }

  fs::path dir_;
  Manifest manifest_;
  SimulationConfig config_;
  std::vector<dem::TestPlan> plans_;
  std::string engine_;
  std::map<std::string, std::int64_t> snapshot_steps_;  // absolute step of each snapshot
};

void run_import(const ImportOptions& o) {
  if (fs::exists(o.output) && !o.overwrite) {
    FailOption("-o", o.output + " exists (use --overwrite)");
  }
  const OutputLock lock(o.output);
  Importer importer(o);
  const records::RunRecord run = importer.run();
  records::write_run(run, o.output);  // atomic: nothing at o.output unless complete
  std::cout << "import lammps: " << run.tests.size() << " tests -> " << o.output << "\n";
}

}  // namespace

void add_export_command(CLI::App& app) {
  CLI::App* exp =
      app.add_subcommand("export", "Write the programme of a config for another engine");
  exp->require_subcommand(1);
  auto o = std::make_shared<ExportOptions>();
  CLI::App* c = exp->add_subcommand(
      "lammps",
      "LAMMPS input decks, data file, run.sh and manifest that run the programme of CONFIG "
      "(default: the embedded examples/quick.toml); see docs/scale-out.md");
  c->add_option("config", o->config, "simulation config (TOML); see docs/config.md");
  c->add_option("-o,--output", o->output, "folder to write (created)")->required();
  c->add_option("--sample-every", o->thin,
                "dump every K-th of demcal's sample points only (smaller dumps for large N)")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1000000}));
  c->add_flag("--overwrite", o->overwrite, "write into a folder that is not empty");
  c->callback([o] {
    const SimulationConfig config =
        o->config.empty()
            ? parse_simulation_config(embedded_quick_config(), "<embedded examples/quick.toml>")
            : load_simulation_config(o->config);
    const OutputLock lock(o->output);
    DeckWriter(config, *o).write();
  });
}

void add_import_command(CLI::App& app) {
  CLI::App* imp = app.add_subcommand("import", "Measure another engine's run into records");
  imp->require_subcommand(1);
  auto o = std::make_shared<ImportOptions>();
  CLI::App* c = imp->add_subcommand(
      "lammps",
      "Records (standard schema) from the dumps of a run of `demcal export lammps` decks, "
      "measured by demcal; see docs/scale-out.md");
  c->add_option("dir", o->input, "the export folder, after run.sh")->required();
  c->add_option("-o,--output", o->output, "records file (HDF5) to write")->required();
  c->add_flag("--overwrite", o->overwrite, "replace an existing OUTPUT");
  c->callback([o] { run_import(*o); });
}

}  // namespace demcal::cli
