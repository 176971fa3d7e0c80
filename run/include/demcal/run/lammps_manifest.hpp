#pragma once
// The manifest of a LAMMPS export (manifest.toml, docs/scale-out.md): what `demcal export lammps`
// wrote for each test and stage (decks, logs, dumps, step counts, dump periods, the snapshots at
// volume-fraction crossings), written last so that a folder without it is an incomplete export,
// and read back by `demcal import lammps`, which trusts nothing in it: every value is typed and
// every file a plain name inside the export folder.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace demcal::run::lammps {

// The files of an export folder besides the decks, logs, data files and dumps.
inline constexpr const char* kManifestFile = "manifest.toml";
inline constexpr const char* kConfigCopy = "config.toml";    // the config, as given
inline constexpr const char* kModelFile = "model.lammps";    // the model's commands
inline constexpr const char* kHostFile = "lammps-host.txt";  // written by run.sh
inline constexpr const char* kManifestFormat = "demcal-lammps-export";
inline constexpr int kManifestVersion = 1;

// One stage of an exported test.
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

struct Manifest {
  std::string path;  // read_manifest(): the file read, for messages
  std::int64_t particles = 0;
  double dt = 0.0;  // the step the decks run with
  std::string config = kConfigCopy;
  std::int64_t sample_thinning = 1;
  std::vector<TestEntry> tests;
};

// Writes DIR/manifest.toml (format, version, demcal's version and `m`); std::runtime_error naming
// the file when it cannot be written.
void write_manifest(const Manifest& m, const std::filesystem::path& dir);

// Reads DIR/manifest.toml. A folder that is not one, a missing or malformed manifest, another
// format or version, a value of the wrong type, a name that is not a record name or a file name
// that leaves the folder: ConfigError "FILE: KEY: expected ...".
Manifest read_manifest(const std::filesystem::path& dir);

}  // namespace demcal::run::lammps
