// `demcal export lammps CONFIG -o DIR/` and `demcal import lammps DIR/ -o RUN.h5`: the options of
// the two subcommands, the output folder and file, and the calls of run/'s deck writer
// (demcal/run/lammps_deck.hpp) and importer (demcal/run/lammps_import.hpp); docs/scale-out.md.
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "commands.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/run/lammps_deck.hpp"
#include "demcal/run/lammps_import.hpp"
#include "demcal/run/lammps_manifest.hpp"
#include "demcal/run/sim_config.hpp"
#include "embedded_configs.hpp"
#include "option_parsing.hpp"
#include "output_lock.hpp"

namespace demcal::cli {

namespace {

namespace fs = std::filesystem;

struct ExportOptions {
  std::string config;
  std::string output;
  std::int64_t thin = 1;
  bool overwrite = false;
};

struct ImportOptions {
  std::string input;
  std::string output;
  bool overwrite = false;
};

// The folder of -o: created, or empty, or (--overwrite) any folder, whose old manifest goes
// first so that a failed export is never taken for a complete one.
void prepare_export_directory(const fs::path& dir, bool overwrite) {
  std::error_code ec;
  if (fs::exists(dir) && !fs::is_directory(dir)) {
    fail_option("-o", dir.string() + " exists and is not a directory");
  }
  if (fs::exists(dir) && !fs::is_empty(dir) && !overwrite) {
    fail_option("-o", dir.string() + " is not empty (use --overwrite)");
  }
  if (fs::exists(dir / run::lammps::kManifestFile)) {
    fs::remove(dir / run::lammps::kManifestFile);
  }
  fs::create_directories(dir, ec);
  if (ec) {
    fail_option("-o", "cannot create " + dir.string() + ": " + ec.message());
  }
}

void run_export(const ExportOptions& o) {
  const run::SimulationConfig config = load_config_or_quick(o.config);
  const OutputLock lock(o.output);
  const fs::path dir(o.output);
  prepare_export_directory(dir, o.overwrite);
  const run::lammps::ExportSummary s = run::lammps::write_export(config, dir, o.thin);
  std::cout << "export lammps: " << s.tests << " tests, N = " << s.particles << ", dt = " << s.dt
            << " -> " << dir.string() << "/ (run " << (dir / "run.sh").string()
            << ", then demcal import lammps " << dir.string() << " -o RUN.h5)\n";
}

void run_import(const ImportOptions& o) {
  if (fs::exists(o.output) && !o.overwrite) {
    fail_option("-o", o.output + " exists (use --overwrite)");
  }
  const OutputLock lock(o.output);
  const records::RunRecord run = run::lammps::import_export(o.input);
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
  c->callback([o] { run_export(*o); });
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
