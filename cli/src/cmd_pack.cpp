// `demcal pack RUN.h5 -o OUT.h5`: a compact copy of a records file for sharing (the data shipped
// in data/): only the snapshots that start a test are kept, and the datasets are compressed.
#include <filesystem>
#include <iostream>
#include <set>
#include <string>

#include "commands.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "option_parsing.hpp"
#include "output_lock.hpp"

namespace demcal::cli {

namespace {

struct PackOptions {
  std::string input;
  std::string output;
  bool all_snapshots = false;
  bool overwrite = false;
  std::string max_memory;  // --max-memory, "" for the default budget
};

void run_pack(const PackOptions& o) {
  namespace fs = std::filesystem;
  if (fs::exists(o.output) && !o.overwrite) {
    fail_option("-o", o.output + " exists (use --overwrite)");
  }
  std::error_code same;
  if (fs::equivalent(o.input, o.output, same)) {
    fail_option("-o", "the output must not be the input file " + o.input);
  }
  const OutputLock lock(o.output);
  records::RunRecord run = records::read_run(o.input, record_read_options(o.max_memory));
  std::size_t dropped = 0, kept = 0;
  if (!o.all_snapshots) {
    std::set<std::string> starts;
    for (const auto& t : run.tests) {
      if (!t.start_state.empty()) {
        starts.insert(t.start_state);
      }
    }
    for (auto& t : run.tests) {
      const auto before = t.snapshots.size();
      std::erase_if(t.snapshots,
                    [&](const records::Snapshot& s) { return !starts.contains(s.name); });
      dropped += before - t.snapshots.size();
      kept += t.snapshots.size();
    }
    run.checkpoint.reset();
  }
  records::WriteOptions w;
  w.compress = true;
  records::write_run(run, o.output, w);
  std::cout << "pack: " << o.input << " -> " << o.output << " (" << fs::file_size(o.input) << " -> "
            << fs::file_size(o.output) << " bytes";
  if (!o.all_snapshots) {
    std::cout << "; kept " << kept << " start snapshots, dropped " << dropped;
  }
  std::cout << ")\n";
}

}  // namespace

void add_pack_command(CLI::App& app) {
  auto o = std::make_shared<PackOptions>();
  CLI::App* c = app.add_subcommand(
      "pack", "A compact copy of a records file: start snapshots only, compressed datasets");
  c->add_option("records", o->input, "records file (HDF5)")->required()->check(CLI::ExistingFile);
  c->add_option("-o,--output", o->output, "the packed records file to write")->required();
  c->add_flag("--all-snapshots", o->all_snapshots,
              "keep every snapshot, not only those that start a test");
  c->add_flag("--overwrite", o->overwrite, "replace an existing OUTPUT");
  c->add_option("--max-memory", o->max_memory, kMaxMemoryHelp);
  c->callback([o] { run_pack(*o); });
}

}  // namespace demcal::cli
