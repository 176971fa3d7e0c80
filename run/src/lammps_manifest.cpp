#include "demcal/run/lammps_manifest.hpp"

#include <cmath>
#include <fstream>
#include <stdexcept>

#include <toml++/toml.h>

#include "demcal/common/printable.hpp"
#include "demcal/common/toml_guard.hpp"
#include "demcal/records/names.hpp"
#include "demcal/run/config_reader.hpp"
#include "demcal/version.hpp"

namespace demcal::run::lammps {

namespace fs = std::filesystem;

void write_manifest(const Manifest& m, const fs::path& dir) {
  const fs::path path = dir / kManifestFile;
  toml::table root{{"format", kManifestFormat},
                   {"version", kManifestVersion},
                   {"demcal_version", std::string(kVersion)},
                   {"config", m.config},
                   {"particles", m.particles},
                   {"dt", m.dt},
                   {"sample_thinning", m.sample_thinning}};
  toml::array test_array;
  for (const TestEntry& t : m.tests) {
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
  // Basic strings only (toml++ escapes every special character in them).
  out << "# Written by demcal export lammps; read by demcal import lammps.\n"
      << toml::toml_formatter(root, toml::format_flags::indentation) << "\n";
  out.close();
  if (!out) {
    throw std::runtime_error("cannot write " + path.string());
  }
}

namespace {

// The reader of one manifest: typed values, names checked, errors "FILE: KEY: expected ...".
class ManifestReader {
 public:
  explicit ManifestReader(std::string path) : path_(std::move(path)) {}

  Manifest read(const toml::table& root) const {
    if (str(root, "format", "") != kManifestFormat ||
        integer(root, "version", "") != kManifestVersion) {
      fail("", "format = \"" + std::string(kManifestFormat) +
                   "\" and version = " + std::to_string(kManifestVersion));
    }
    Manifest m;
    m.path = path_;
    m.particles = integer(root, "particles", "");
    m.dt = number(root, "dt", "");
    m.config = file_name(str(root, "config", ""), "config");
    m.sample_thinning = integer(root, "sample_thinning", "");
    const toml::array* arr = root["test"].as_array();
    if (!arr) {
      fail("test", "an array of [[test]] tables");
    }
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const toml::table* t = (*arr)[i].as_table();
      const std::string where = "test[" + std::to_string(i) + "]";
      if (!t) {
        fail(where, "a table");
      }
      m.tests.push_back(test(*t, where));
    }
    return m;
  }

  [[noreturn]] void fail(const std::string& key, const std::string& expected) const {
    throw ConfigError(path_ + ": " + (key.empty() ? "" : key + ": ") + "expected " + expected);
  }

 private:
  TestEntry test(const toml::table& t, const std::string& where) const {
    TestEntry e;
    e.name = name(str(t, "name", where), where + ".name");
    e.input = file_name(str(t, "input", where), where + ".input");
    e.log = file_name(str(t, "log", where), where + ".log");
    e.start_data = file_name(str(t, "start_data", where), where + ".start_data");
    const toml::array* st = t["stage"].as_array();
    if (!st) {
      fail(where + ".stage", "an array of [[test.stage]] tables");
    }
    for (std::size_t k = 0; k < st->size(); ++k) {
      const std::string w = where + ".stage[" + std::to_string(k) + "]";
      const toml::table* s = (*st)[k].as_table();
      if (!s) {
        fail(w, "a table");
      }
      e.stages.push_back(stage(*s, w));
    }
    return e;
  }

  StageEntry stage(const toml::table& s, const std::string& w) const {
    StageEntry se;
    se.kind = str(s, "kind", w);
    se.dump = file_name(str(s, "dump", w), w + ".dump");
    se.steps = integer(s, "steps", w);
    se.every = integer(s, "every", w);
    const toml::array* names = s["snapshots"].as_array();
    const toml::array* steps = s["snapshot_steps"].as_array();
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
    return se;
  }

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
};

}  // namespace

Manifest read_manifest(const fs::path& dir) {
  const std::string path = (dir / kManifestFile).string();
  if (!fs::is_directory(dir)) {
    throw ConfigError(dir.string() + ": not a directory (expected the folder of a LAMMPS export)");
  }
  if (!fs::exists(path)) {
    throw ConfigError(path +
                      ": missing (expected the manifest that demcal export lammps writes "
                      "last; is the export complete?)");
  }
  toml::table root;
  try {
    const std::string text = read_text_file(path, "manifest");
    common::check_toml_text(text, path);
    root = toml::parse(text, path);
  } catch (const common::TomlLimitError& e) {
    throw ConfigError(e.what());
  } catch (const toml::parse_error& e) {
    throw ConfigError(path + ":" + std::to_string(e.source().begin.line) +
                      ": not valid TOML: " + common::printable(e.description(), 300));
  }
  return ManifestReader(path).read(root);
}

}  // namespace demcal::run::lammps
