// The HDF5 reader and writer of run records (layout: docs/data-format.md).
#include "demcal/records/hdf5_io.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <new>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "demcal/common/memory.hpp"
#include "demcal/common/printable.hpp"
#include "demcal/records/names.hpp"
#include "h5.hpp"

namespace demcal::records {

namespace {

namespace fs = std::filesystem;
using h5::Loc;

// The particle arrays of a snapshot, in file order.
struct ArrayField {
  const char* name;
  std::vector<double> Snapshot::*member;
};
constexpr std::array<ArrayField, 10> kSnapshotArrays{{{"x", &Snapshot::x},
                                                      {"y", &Snapshot::y},
                                                      {"z", &Snapshot::z},
                                                      {"vx", &Snapshot::vx},
                                                      {"vy", &Snapshot::vy},
                                                      {"vz", &Snapshot::vz},
                                                      {"fx", &Snapshot::fx},
                                                      {"fy", &Snapshot::fy},
                                                      {"fz", &Snapshot::fz},
                                                      {"radius", &Snapshot::radius}}};
// The rotational arrays of a frictional run's snapshot: all or none.
constexpr std::array<ArrayField, 6> kRotationArrays{{{"wx", &Snapshot::wx},
                                                     {"wy", &Snapshot::wy},
                                                     {"wz", &Snapshot::wz},
                                                     {"tx", &Snapshot::tx},
                                                     {"ty", &Snapshot::ty},
                                                     {"tz", &Snapshot::tz}}};

// "" when the rotational arrays and the contact history of s have consistent sizes (n particles),
// else what is wrong.
std::string frictional_state_error(const Snapshot& s) {
  const std::size_t n = s.x.size();
  const bool rotates = !s.wx.empty();
  for (const ArrayField& f : kRotationArrays) {
    const std::size_t m = (s.*f.member).size();
    if (m != (rotates ? n : 0)) {
      return std::string("array ") + f.name + " has " + std::to_string(m) + " values, expected " +
             (rotates ? std::to_string(n) + " (one per particle, as wx)" : "0 (as wx)");
    }
  }
  const std::size_t pairs = s.contact_i.size();
  if (s.contact_j.size() != pairs || s.contact_history.size() != pairs * s.history_width) {
    return "contact history of " + std::to_string(pairs) + " pairs (contact_i) has " +
           std::to_string(s.contact_j.size()) + " partners (contact_j) and " +
           std::to_string(s.contact_history.size()) + " values, expected " + std::to_string(pairs) +
           " and " + std::to_string(pairs) + " x " + std::to_string(s.history_width);
  }
  for (std::size_t q = 0; q < pairs; ++q) {
    if (!(s.contact_i[q] < s.contact_j[q] && s.contact_j[q] < n)) {
      return "contact pair " + std::to_string(q) + " (" + std::to_string(s.contact_i[q]) + ", " +
             std::to_string(s.contact_j[q]) + ") is not i < j < " + std::to_string(n);
    }
  }
  return "";
}

// The contact indices stored as doubles (exact below 2^53): each a whole number in [0, 2^32).
std::vector<std::uint32_t> read_indices(const Loc& g, const std::string& name) {
  const std::vector<double> v = h5::read_doubles(g, name);
  std::vector<std::uint32_t> out(v.size());
  for (std::size_t q = 0; q < v.size(); ++q) {
    if (!(v[q] >= 0.0 && v[q] < 4294967296.0 && std::floor(v[q]) == v[q])) {
      h5::fail("dataset " + g.child(name) + " value " + std::to_string(q) + " is " +
               std::to_string(v[q]) + ", expected a particle index");
    }
    out[q] = static_cast<std::uint32_t>(v[q]);
  }
  return out;
}

// ---- validation before writing ----

// ---- names, modes and units (docs/data-format.md, "Names") ----

// "" when `name` is a record name (names.hpp), else "<what> '<name>' <why>; names are ...".
// Names reach gnuplot scripts, TOML, CSV and shell commands, so the reader and the writer both
// hold them to the one character set.
std::string name_error(const std::string& what, const std::string& name) {
  const std::string why = name_problem(name);
  if (why.empty()) {
    return "";
  }
  return what + " '" + common::printable(name) + "' " + why + "; names are 1 to " +
         std::to_string(kMaxNameLength) +
         " characters from A-Z a-z 0-9 _ . + -, the first a letter, digit or _";
}

// Units are free text for labels ("Pa", "1/s", "kg/m^3", "µm"), but one line and short.
inline constexpr std::size_t kMaxUnitLength = 64;

// "" when `text` is a short single-line text of at most `max_bytes` bytes without control
// characters, else "<kind> '<text>' <why>".
std::string short_text_error(const std::string& kind, const std::string& text,
                             std::size_t max_bytes) {
  std::string why;
  if (text.size() > max_bytes) {
    why =
        "is " + std::to_string(text.size()) + " bytes long, more than " + std::to_string(max_bytes);
  }
  for (std::size_t i = 0; i < text.size() && why.empty(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    // C0 controls and DEL, and the C1 controls U+0080-U+009F in UTF-8 (0xC2 0x80-0x9F).
    const bool c1 = c == 0xC2 && i + 1 < text.size() &&
                    static_cast<unsigned char>(text[i + 1]) >= 0x80 &&
                    static_cast<unsigned char>(text[i + 1]) <= 0x9F;
    if (c < 0x20 || c == 0x7F || c1) {
      why = "contains the control character " +
            common::printable(std::string_view(text).substr(i, c1 ? 2 : 1));
    }
  }
  if (why.empty()) {
    return "";
  }
  return kind + " '" + common::printable(text) + "' " + why;
}

// "" when `unit` is a valid unit, else "unit '<unit>' <why>".
std::string unit_error(const std::string& unit) {
  return short_text_error("unit", unit, kMaxUnitLength);
}

// The run's own texts: the version, host and times are short lines (they reach the parameter
// file's provenance and the report); the config text is TOML within its size limit.
inline constexpr std::size_t kMaxHeaderTextLength = 256;
inline constexpr std::size_t kMaxConfigTextBytes = std::size_t{8} << 20;

// The root attributes of the quasi-static thresholds, by name (all three or none in a file).
std::array<std::pair<const char*, double>, 3> quasi_static_fields(const QuasiStaticThresholds& q) {
  return {{{"quasi_static_max_inertial_number", q.max_inertial_number},
           {"quasi_static_max_kinetic_ratio", q.max_kinetic_ratio},
           {"quasi_static_min_p_star", q.min_p_star}}};
}

std::string header_error(const RunHeader& run) {
  const std::pair<const char*, const std::string*> fields[] = {
      {"demcal_version", &run.demcal_version},
      {"host", &run.host},
      {"start_time", &run.start_time},
      {"end_time", &run.end_time}};
  for (const auto& [name, text] : fields) {
    std::string e =
        short_text_error(std::string("attribute '") + name + "' of /", *text, kMaxHeaderTextLength);
    if (!e.empty()) {
      return e;
    }
  }
  if (run.config_text.size() > kMaxConfigTextBytes) {
    return "attribute 'config_text' of / is " + std::to_string(run.config_text.size()) +
           " bytes long, more than " + std::to_string(kMaxConfigTextBytes);
  }
  if (run.quasi_static) {
    for (const auto& [name, v] : quasi_static_fields(*run.quasi_static)) {
      if (!(v >= 0.0) || !std::isfinite(v)) {
        return "attribute '" + std::string(name) + "' of / is " + std::to_string(v) +
               ", expected a finite number >= 0";
      }
    }
  }
  return "";
}

// Throws std::invalid_argument(context + problem) when `problem` is not empty.
void refuse_if(const std::string& context, const std::string& problem) {
  if (!problem.empty()) {
    throw std::invalid_argument(context + problem);
  }
}

void check_text(const std::string& what, const std::string& text) {
  if (text.find('\0') != std::string::npos) {
    throw std::invalid_argument(what + " contains a NUL character");
  }
}

void check_attr_names(const std::string& what, const auto& map) {
  for (const auto& [key, value] : map) {
    if (key.empty()) {
      throw std::invalid_argument(what + " has an entry with an empty name");
    }
    check_text(what + " entry name '" + common::printable(key) + "'", key);
  }
}

// `what`: "test" or "checkpoint".
void check_test(const std::string& what, const TestRecord& t) {
  refuse_if("", name_error(what + " name", t.name));
  const std::string in = what + " '" + t.name + "': ";
  const std::string of = " of " + what + " '" + t.name + "'";
  // Only a cast can make a Mode outside the enum, which has no name to write.
  if (static_cast<std::size_t>(t.mode) >= kModes.size()) {
    throw std::invalid_argument(in + "mode " + std::to_string(static_cast<int>(t.mode)) +
                                " is not one of the " + std::to_string(kModes.size()) +
                                " modes of the schema");
  }
  if (!t.start_state.empty()) {
    refuse_if(in, name_error("start_state", t.start_state));
  }
  check_attr_names("numbers" + of, t.numbers);
  check_attr_names("strings" + of, t.strings);
  for (const auto& [key, value] : t.strings) {
    check_text("string '" + common::printable(key) + "'" + of, value);
  }
  const std::size_t rows = t.series.rows();
  for (const Series& s : t.series.columns()) {
    refuse_if(in, name_error("series column name", s.name));
    refuse_if(in + "series column '" + s.name + "': ", unit_error(s.unit));
    if (s.values.size() != rows) {
      throw std::invalid_argument("series column '" + s.name + "'" + of + " has " +
                                  std::to_string(s.values.size()) + " rows, expected " +
                                  std::to_string(rows));
    }
  }
  std::set<std::string> names;
  for (const Snapshot& s : t.snapshots) {
    refuse_if(in, name_error("snapshot name", s.name));
    if (!names.insert(s.name).second) {
      throw std::invalid_argument("duplicate snapshot name '" + s.name + "'" + of);
    }
    const std::size_t n = s.x.size();
    for (const ArrayField& f : kSnapshotArrays) {
      if ((s.*f.member).size() != n) {
        throw std::invalid_argument("snapshot '" + s.name + "'" + of + ": array " + f.name +
                                    " has " + std::to_string((s.*f.member).size()) +
                                    " values, x has " + std::to_string(n));
      }
    }
    refuse_if("snapshot '" + s.name + "'" + of + ": ", frictional_state_error(s));
  }
}

void check_run(const RunRecord& run) {
  if (run.schema_version != kSchemaVersion) {
    throw std::invalid_argument(
        "the record has schema_version " + std::to_string(run.schema_version) +
        ", this build writes schema version " + std::to_string(kSchemaVersion) + " only");
  }
  check_text("config_text", run.config_text);
  refuse_if("", header_error(run));
  check_attr_names("parameters", run.parameters);
  std::set<std::string> names;
  for (const TestRecord& t : run.tests) {
    check_test("test", t);
    if (!names.insert(t.name).second) {
      throw std::invalid_argument("duplicate test name '" + t.name + "'");
    }
  }
  if (run.checkpoint) {
    check_test("checkpoint", *run.checkpoint);
  }
}

// ---- writing ----

void write_test(const Loc& g, const TestRecord& t, bool compress) {
  h5::write_attr(g, "mode", std::string(to_string(t.mode)));
  h5::write_attr(g, "direction", t.direction);
  h5::write_attr(g, "start_state", t.start_state);
  h5::write_attr_int32(g, "complete", t.complete ? 1 : 0);
  {
    const h5::Group numbers = h5::create_group(g, "numbers", false);
    const Loc loc{numbers.get(), g.child("numbers")};
    for (const auto& [key, value] : t.numbers) {
      h5::write_attr(loc, key, value);
    }
  }
  {
    const h5::Group strings = h5::create_group(g, "strings", false);
    const Loc loc{strings.get(), g.child("strings")};
    for (const auto& [key, value] : t.strings) {
      h5::write_attr(loc, key, value);
    }
  }
  {
    const h5::Group series = h5::create_group(g, "series", true);
    const Loc loc{series.get(), g.child("series")};
    std::vector<std::string> names;
    for (const Series& s : t.series.columns()) {
      names.push_back(s.name);
    }
    if (!names.empty()) {
      h5::write_attr(loc, "columns", names);
    }
    for (const Series& s : t.series.columns()) {
      const h5::Dataset d = h5::write_doubles(loc, s.name, s.values, compress);
      h5::write_attr(Loc{d.get(), loc.child(s.name)}, "unit", s.unit);
    }
  }
  const h5::Group snapshots = h5::create_group(g, "snapshots", true);
  const Loc loc{snapshots.get(), g.child("snapshots")};
  std::vector<std::string> names;
  for (const Snapshot& s : t.snapshots) {
    names.push_back(s.name);
  }
  if (!names.empty()) {
    h5::write_attr(loc, "order", names);
  }
  for (const Snapshot& s : t.snapshots) {
    const h5::Group sg = h5::create_group(loc, s.name, false);
    const Loc sl{sg.get(), loc.child(s.name)};
    h5::write_attr(sl, "time", s.time);
    h5::write_attr_int64(sl, "step", s.step);
    h5::write_attr(sl, "lengths", s.lengths);
    h5::write_attr(sl, "reference_lengths", s.reference_lengths);
    h5::write_attr(sl, "density", s.density);
    for (const ArrayField& f : kSnapshotArrays) {
      h5::write_doubles(sl, f.name, s.*f.member, compress);
    }
    for (const ArrayField& f : kRotationArrays) {
      if (!s.wx.empty()) {
        h5::write_doubles(sl, f.name, s.*f.member, compress);
      }
    }
    if (!s.contact_i.empty()) {
      h5::write_attr_int64(sl, "history_width", static_cast<std::int64_t>(s.history_width));
      h5::write_doubles(sl, "contact_i",
                        std::vector<double>(s.contact_i.begin(), s.contact_i.end()), compress);
      h5::write_doubles(sl, "contact_j",
                        std::vector<double>(s.contact_j.begin(), s.contact_j.end()), compress);
      h5::write_doubles(sl, "contact_history", s.contact_history, compress);
    }
  }
}

void write_contents(hid_t file, const RunRecord& run, bool compress) {
  const Loc root{file, "/"};
  h5::write_attr_int32(root, "schema_version", kSchemaVersion);
  h5::write_attr(root, "demcal_version", run.demcal_version);
  h5::write_attr(root, "config_text", run.config_text);
  h5::write_attr_uint64(root, "seed", run.seed);
  h5::write_attr(root, "start_time", run.start_time);
  h5::write_attr(root, "end_time", run.end_time);
  h5::write_attr(root, "host", run.host);
  if (run.quasi_static) {
    for (const auto& [name, v] : quasi_static_fields(*run.quasi_static)) {
      h5::write_attr(root, name, v);
    }
  }
  {
    const h5::Group p = h5::create_group(root, "parameters", false);
    const Loc loc{p.get(), "/parameters"};
    for (const auto& [key, value] : run.parameters) {
      h5::write_attr(loc, key, value);
    }
  }
  {
    const h5::Group tests = h5::create_group(root, "tests", true);
    const Loc loc{tests.get(), "/tests"};
    std::vector<std::string> names;
    for (const TestRecord& t : run.tests) {
      names.push_back(t.name);
    }
    if (!names.empty()) {
      h5::write_attr(loc, "order", names);
    }
    for (const TestRecord& t : run.tests) {
      const h5::Group g = h5::create_group(loc, t.name, false);
      write_test(Loc{g.get(), loc.child(t.name)}, t, compress);
    }
  }
  if (run.checkpoint) {
    const h5::Group g = h5::create_group(root, "checkpoint", false);
    const Loc loc{g.get(), "/checkpoint"};
    h5::write_attr(loc, "name", run.checkpoint->name);
    write_test(loc, *run.checkpoint, compress);
  }
}

// Flushes a closed file's data to the disk.
void sync_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    throw std::runtime_error("cannot reopen " + path + ": " + std::strerror(err));
  }
  const int r = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (r != 0) {
    throw std::runtime_error("cannot fsync " + path + ": " + std::strerror(err));
  }
}

// Makes a rename durable; best effort (not every file system can sync a directory).
void sync_directory(const fs::path& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) {
    return;
  }
  static_cast<void>(::fsync(fd));
  ::close(fd);
}

// ---- reading ----

// Members of an ordered group, in the order its attribute `attr` lists them. The list must name
// every member exactly once, each a record name (`what`: "test name", ...); an empty group may
// omit it.
std::vector<std::string> ordered_members(const Loc& g, const std::string& attr,
                                         const std::string& kind, const std::string& what) {
  const std::vector<std::string> members = h5::link_names(g);
  if (!h5::has_attr(g, attr)) {
    if (members.empty()) {
      return {};
    }
    h5::fail("missing attribute '" + attr + "' of " + g.path + " (lists its " + kind +
             "s in order)");
  }
  std::vector<std::string> order = h5::read_attr_strings(g, attr);
  std::set<std::string> seen;
  for (const std::string& name : order) {
    const std::string bad = name_error(what, name);
    if (!bad.empty()) {
      h5::fail("attribute '" + attr + "' of " + g.path + ": " + bad);
    }
    if (!seen.insert(name).second) {
      h5::fail("attribute '" + attr + "' of " + g.path + " lists '" + name + "' twice");
    }
    if (!h5::has_link(g, name)) {
      h5::fail("missing " + kind + " " + g.child(name) + " (listed in attribute '" + attr +
               "' of " + g.path + ")");
    }
  }
  for (const std::string& m : members) {
    if (seen.count(m) == 0) {
      h5::fail(g.child(m) + " is not listed in attribute '" + attr + "' of " + g.path);
    }
  }
  return order;
}

std::map<std::string, double> read_number_attrs(const Loc& g) {
  std::map<std::string, double> out;
  for (const std::string& key : h5::attr_names(g)) {
    out[key] = h5::read_attr_double(g, key);
  }
  return out;
}

Snapshot read_snapshot(const Loc& g, const std::string& name) {
  Snapshot s;
  s.name = name;
  s.time = h5::read_attr_double(g, "time");
  s.step = h5::read_attr_int64(g, "step");
  s.lengths = h5::read_attr_double3(g, "lengths");
  s.reference_lengths = h5::read_attr_double3(g, "reference_lengths");
  s.density = h5::read_attr_double(g, "density");
  for (const ArrayField& f : kSnapshotArrays) {
    s.*f.member = h5::read_doubles(g, f.name);
    if ((s.*f.member).size() != s.x.size()) {
      h5::fail("dataset " + g.child(f.name) + " has " + std::to_string((s.*f.member).size()) +
               " values, " + g.child("x") + " has " + std::to_string(s.x.size()));
    }
  }
  // A frictional run's state; absent in frictionless snapshots and older files.
  if (h5::has_link(g, "wx")) {
    for (const ArrayField& f : kRotationArrays) {
      s.*f.member = h5::read_doubles(g, f.name);
    }
  }
  if (h5::has_link(g, "contact_i")) {
    const std::int64_t width = h5::read_attr_int64(g, "history_width");
    if (width < 1 || width > 64) {
      h5::fail("attribute history_width of " + g.path + " is " + std::to_string(width) +
               ", expected 1 to 64");
    }
    s.history_width = static_cast<std::size_t>(width);
    s.contact_i = read_indices(g, "contact_i");
    s.contact_j = read_indices(g, "contact_j");
    s.contact_history = h5::read_doubles(g, "contact_history");
  }
  const std::string bad = frictional_state_error(s);
  if (!bad.empty()) {
    h5::fail("snapshot " + g.path + ": " + bad);
  }
  return s;
}

TestRecord read_test(const Loc& g, const std::string& name) {
  TestRecord t;
  t.name = name;
  // The file's one string form of the mode: a name of kModes, case and all.
  const std::string mode = h5::read_attr_string(g, "mode");
  const std::optional<Mode> known = find_mode(mode);
  if (!known) {
    h5::fail("attribute 'mode' of " + g.path + ": " + mode_problem(mode));
  }
  t.mode = *known;
  t.direction = h5::read_attr_double3(g, "direction");
  t.start_state = h5::read_attr_string(g, "start_state");
  if (!t.start_state.empty()) {
    const std::string bad = name_error("snapshot name", t.start_state);
    if (!bad.empty()) {
      h5::fail("attribute 'start_state' of " + g.path + ": " + bad);
    }
  }
  t.complete = h5::read_attr_bool(g, "complete");
  if (h5::has_link(g, "numbers")) {
    const h5::Group numbers = h5::open_group(g, "numbers");
    t.numbers = read_number_attrs(Loc{numbers.get(), g.child("numbers")});
  }
  if (h5::has_link(g, "strings")) {
    const h5::Group strings = h5::open_group(g, "strings");
    const Loc loc{strings.get(), g.child("strings")};
    for (const std::string& key : h5::attr_names(loc)) {
      t.strings[key] = h5::read_attr_string(loc, key);
    }
  }
  {
    const h5::Group series = h5::open_group(g, "series");
    const Loc loc{series.get(), g.child("series")};
    std::string first;
    for (const std::string& col : ordered_members(loc, "columns", "dataset", "column name")) {
      Series s;
      s.name = col;
      s.values = h5::read_doubles(loc, col);
      const h5::Dataset d = h5::open_dataset(loc, col);
      s.unit = h5::read_attr_string(Loc{d.get(), loc.child(col)}, "unit");
      const std::string bad = unit_error(s.unit);
      if (!bad.empty()) {
        h5::fail("attribute 'unit' of " + loc.child(col) + ": " + bad);
      }
      if (first.empty()) {
        first = col;
      } else if (s.values.size() != t.series.rows()) {
        h5::fail("dataset " + loc.child(col) + " has " + std::to_string(s.values.size()) +
                 " rows, " + loc.child(first) + " has " + std::to_string(t.series.rows()));
      }
      t.series.add_series(std::move(s));
    }
  }
  if (h5::has_link(g, "snapshots")) {
    const h5::Group snapshots = h5::open_group(g, "snapshots");
    const Loc loc{snapshots.get(), g.child("snapshots")};
    for (const std::string& s : ordered_members(loc, "order", "group", "snapshot name")) {
      const h5::Group sg = h5::open_group(loc, s);
      t.snapshots.push_back(read_snapshot(Loc{sg.get(), loc.child(s)}, s));
    }
  }
  return t;
}

// `file_size`: the bytes of the file (or image), which its datasets must lie within;
// `max_bytes`: the memory budget of ReadOptions.
RunRecord read_contents(hid_t file, std::uint64_t file_size, std::uint64_t max_bytes) {
  const Loc root{file, "/"};
  if (!h5::has_attr(root, "schema_version")) {
    h5::fail("missing root attribute 'schema_version' (expected schema version " +
             std::to_string(kSchemaVersion) + "); not a demcal records file?");
  }
  const std::int64_t version = h5::read_attr_int64(root, "schema_version");
  if (version != kSchemaVersion) {
    h5::fail("records schema version " + std::to_string(version) +
             " is not supported: this build of demcal reads schema version " +
             std::to_string(kSchemaVersion));
  }
  // Before any value: links, storage and claimed sizes of the whole file.
  const h5::TreeSummary claimed = h5::check_tree(file, file_size);
  if (claimed.values > max_bytes / sizeof(double)) {
    const std::uint64_t bytes =
        claimed.values > UINT64_MAX / sizeof(double) ? UINT64_MAX : claimed.values * sizeof(double);
    h5::fail("the datasets claim " + common::format_bytes(bytes) + " (largest " +
             claimed.largest_path + ", " + std::to_string(claimed.largest_values) +
             " values), more than the memory budget of " + common::format_bytes(max_bytes) +
             " (--max-memory)");
  }
  RunRecord run;
  run.schema_version = kSchemaVersion;
  run.demcal_version = h5::read_attr_string(root, "demcal_version");
  run.config_text = h5::read_attr_string(root, "config_text");
  run.seed = h5::read_attr_uint64(root, "seed");
  run.start_time = h5::read_attr_string(root, "start_time");
  run.end_time = h5::read_attr_string(root, "end_time");
  run.host = h5::read_attr_string(root, "host");
  {
    // All three thresholds, or none (records written before they were stored).
    const auto names = quasi_static_fields(QuasiStaticThresholds{});
    int present = 0;
    for (const auto& [name, v] : names) {
      present += h5::has_attr(root, name) ? 1 : 0;
    }
    if (present == 3) {
      run.quasi_static = QuasiStaticThresholds{h5::read_attr_double(root, names[0].first),
                                               h5::read_attr_double(root, names[1].first),
                                               h5::read_attr_double(root, names[2].first)};
    } else if (present > 0) {
      h5::fail(std::string("the root attributes ") + names[0].first + ", " + names[1].first +
               " and " + names[2].first + " come together; this file has " +
               std::to_string(present) + " of them");
    }
  }
  if (const std::string e = header_error(run); !e.empty()) {
    h5::fail(e);
  }
  {
    const h5::Group p = h5::open_group(root, "parameters");
    run.parameters = read_number_attrs(Loc{p.get(), "/parameters"});
  }
  {
    const h5::Group tests = h5::open_group(root, "tests");
    const Loc loc{tests.get(), "/tests"};
    for (const std::string& name : ordered_members(loc, "order", "group", "test name")) {
      const h5::Group g = h5::open_group(loc, name);
      run.tests.push_back(read_test(Loc{g.get(), loc.child(name)}, name));
    }
  }
  if (h5::has_link(root, "checkpoint")) {
    const h5::Group g = h5::open_group(root, "checkpoint");
    const Loc loc{g.get(), "/checkpoint"};
    const std::string name = h5::read_attr_string(loc, "name");
    const std::string bad = name_error("test name", name);
    if (!bad.empty()) {
      h5::fail("attribute 'name' of /checkpoint: " + bad);
    }
    run.checkpoint = read_test(loc, name);
  }
  return run;
}

// Opens `name` with the access properties that make_fapl() returns, reads and validates the whole
// record and closes it; every failure is a ReadError "<what>: ...".
template <typename MakeFapl>
RunRecord read_opened(const std::string& name, const std::string& what, std::uint64_t file_size,
                      std::uint64_t max_bytes, MakeFapl make_fapl, const char* unopenable) {
  try {
    const h5::Plist fapl = make_fapl();
    h5::File file(H5Fopen(name.c_str(), H5F_ACC_RDONLY, fapl.get()));
    if (!file) {
      h5::fail(unopenable);
    }
    RunRecord run = read_contents(file.get(), file_size, max_bytes);
    if (file.close() < 0) {
      h5::fail("cannot close the file");
    }
    return run;
  } catch (const std::bad_alloc&) {
    throw ReadError(what + ": out of memory (corrupt dataset sizes?)");
  } catch (const std::length_error&) {
    throw ReadError(what + ": dataset too large (corrupt dataset sizes?)");
  } catch (const std::exception& e) {
    throw ReadError(what + ": " + e.what());
  }
}

// Reads and validates the whole file; throws ReadError naming it.
RunRecord read_file(const std::string& path, const ReadOptions& options) {
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) {
    throw ReadError("cannot open records file " + path + ": " + ec.message());
  }
  return read_opened(
      path, path, size, options.max_bytes,
      [] {
        h5::Plist fapl(H5Pcreate(H5P_FILE_ACCESS));
        if (!fapl || H5Pset_fclose_degree(fapl.get(), H5F_CLOSE_SEMI) < 0) {
          h5::fail("cannot make file access properties");
        }
        return fapl;
      },
      "the HDF5 file is corrupt or truncated");
}

// The child's side of read_in_child(): reads and validates the file, writes read_file()'s error
// (nothing when it read the file) to `fd` and ends with status 1 on an error, 0 otherwise.
[[noreturn]] void read_as_child(int fd, const std::string& path, const ReadOptions& options) {
  // A crash here must end only this process, not run the parent's crash handlers.
  for (const int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT}) {
    std::signal(sig, SIG_DFL);
  }
  int code = 0;
  std::string msg;
  try {
    static_cast<void>(read_file(path, options));
  } catch (const std::exception& e) {
    msg = e.what();
    code = 1;
  }
  for (std::size_t done = 0; done < msg.size();) {
    const ssize_t n = ::write(fd, msg.data() + done, msg.size() - done);
    if (n <= 0) {
      break;
    }
    done += static_cast<std::size_t>(n);
  }
  ::_exit(code);
}

// A corrupt file can also send HDF5 into an endless loop: the child gets a generous deadline,
// 60 s plus 1 s per MB of file (a valid file reads at hundreds of MB/s), or
// $DEMCAL_READ_TIMEOUT_S seconds when that is a positive number.
std::chrono::seconds child_time_limit(const std::string& path) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  long seconds = 60 + (ec ? 0 : static_cast<long>(size >> 20));
  if (const char* env = std::getenv("DEMCAL_READ_TIMEOUT_S")) {
    const long v = std::strtol(env, nullptr, 10);
    if (v > 0) {
      seconds = v;
    }
  }
  return std::chrono::seconds(seconds);
}

// Appends what the child writes to `fd` to *msg until it closes its end or `limit` has passed;
// then the child is killed. Returns whether the limit passed.
bool collect_child_output(int fd, pid_t child, std::chrono::seconds limit, std::string* msg) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  char buf[512];
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    pollfd pfd{fd, POLLIN, 0};
    const int ready = ::poll(&pfd, 1, static_cast<int>(std::max<long>(0, left.count())));
    if (ready == 0) {
      ::kill(child, SIGKILL);
      return true;
    }
    if (ready < 0) {
      if (errno == EINTR) {
        continue;
      }
      return false;
    }
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n > 0) {
      msg->append(buf, static_cast<std::size_t>(n));
    } else if (n == 0 || errno != EINTR) {
      return false;
    }
  }
}

// HDF5 (1.10) does not check every reference it follows in a file: a corrupt global heap, where
// variable-length strings live, makes it read out of bounds and crash. So the file is first read in
// a child process (read_as_child); only when the child read it without error is it read here.
// Returns the child's error ("" when it read the file, or when no child could be started), or
// "<path>: the HDF5 file is corrupt (...)" when it crashed or ran past child_time_limit().
std::string read_in_child(const std::string& path, const ReadOptions& options) {
  int fds[2];
  if (::pipe(fds) != 0) {
    return "";  // no isolation possible; read in this process
  }
  std::fflush(nullptr);
  const pid_t child = ::fork();
  if (child < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    return "";
  }
  if (child == 0) {
    ::close(fds[0]);
    read_as_child(fds[1], path, options);
  }
  ::close(fds[1]);
  const std::chrono::seconds limit = child_time_limit(path);
  std::string msg;
  const bool timed_out = collect_child_output(fds[0], child, limit, &msg);
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(child, &status, 0) < 0 && errno == EINTR) {
  }
  if (timed_out) {
    return path + ": the HDF5 file is corrupt (the HDF5 library did not finish reading it in " +
           std::to_string(limit.count()) + " s)";
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
    return "";
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 1 && !msg.empty()) {
    return msg;
  }
  return path + ": the HDF5 file is corrupt (the HDF5 library failed reading it" +
         (WIFSIGNALED(status) ? ", signal " + std::to_string(WTERMSIG(status)) : std::string()) +
         ")";
}

}  // namespace

void write_run(const RunRecord& run, const std::string& path, const WriteOptions& options) {
  const std::lock_guard<std::mutex> lock(h5::library_mutex());
  h5::silence_errors();
  const std::string prefix = "cannot write records file " + path + ": ";
  try {
    check_run(run);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(prefix + e.what());
  }
  const fs::path dir = fs::path(path).parent_path();
  std::error_code ec;
  if (!dir.empty() && !fs::is_directory(dir, ec)) {
    throw std::runtime_error(prefix + dir.string() +
                             (fs::exists(dir, ec) ? " is not a directory" : " does not exist"));
  }

  const std::string tmp = path + ".tmp";
  bool created = false;  // only a temporary this call created is removed on failure
  try {
    {
      const h5::Plist fapl(H5Pcreate(H5P_FILE_ACCESS));
      if (!fapl || H5Pset_fclose_degree(fapl.get(), H5F_CLOSE_SEMI) < 0) {
        h5::fail("cannot make file access properties");
      }
      // Compressed files use the HDF5 1.10 format, whose single-chunk index spares each chunked
      // dataset the B-tree that the 1.8 format needs (a few kB each, more than deflate saves).
      if (options.compress &&
          H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V110, H5F_LIBVER_LATEST) < 0) {
        h5::fail("cannot select the HDF5 1.10 file format");
      }
      h5::File file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()));
      if (!file) {
        h5::fail("cannot create " + tmp);
      }
      created = true;
      write_contents(file.get(), run, options.compress);
      if (file.close() < 0) {
        h5::fail("cannot close " + tmp);
      }
    }
    sync_file(tmp);
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
      const int err = errno;
      throw std::runtime_error("cannot rename " + tmp + " to " + path + ": " + std::strerror(err));
    }
  } catch (const h5::IoError& e) {
    // Disk full, file too large, I/O error: the system's reason and the file it failed on, not
    // the HDF5 call that met it ("cannot create" keeps its own words: nothing was written yet).
    if (created) {
      fs::remove(tmp, ec);
    }
    throw std::runtime_error(prefix + (created ? tmp + ": " + e.system_error() : e.what()));
  } catch (const std::runtime_error& e) {
    if (created) {
      fs::remove(tmp, ec);
    }
    throw std::runtime_error(prefix + e.what());
  } catch (const std::bad_alloc&) {
    if (created) {
      fs::remove(tmp, ec);
    }
    throw std::runtime_error(prefix + "out of memory");
  }
  sync_directory(dir);
}

std::vector<unsigned char> encode_run(const RunRecord& run) {
  const std::lock_guard<std::mutex> lock(h5::library_mutex());
  h5::silence_errors();
  try {
    check_run(run);
    const h5::Plist fapl(H5Pcreate(H5P_FILE_ACCESS));
    // The core driver without a backing store: the file lives in memory only.
    if (!fapl || H5Pset_fapl_core(fapl.get(), std::size_t{1} << 20, 0) < 0) {
      h5::fail("cannot make in-memory file access properties");
    }
    h5::File file(H5Fcreate("demcal-image.h5", H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()));
    if (!file) {
      h5::fail("cannot create an in-memory file");
    }
    write_contents(file.get(), run, false);
    if (H5Fflush(file.get(), H5F_SCOPE_LOCAL) < 0) {
      h5::fail("cannot flush the in-memory file");
    }
    const ssize_t size = H5Fget_file_image(file.get(), nullptr, 0);
    if (size <= 0) {
      h5::fail("cannot size the file image");
    }
    std::vector<unsigned char> image(static_cast<std::size_t>(size));
    if (H5Fget_file_image(file.get(), image.data(), image.size()) != size) {
      h5::fail("cannot copy the file image");
    }
    if (file.close() < 0) {
      h5::fail("cannot close the in-memory file");
    }
    return image;
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("cannot encode a run record: ") + e.what());
  }
}

RunRecord decode_run(const std::vector<unsigned char>& image, const std::string& what) {
  const std::lock_guard<std::mutex> lock(h5::library_mutex());
  h5::silence_errors();
  if (image.empty()) {
    throw ReadError(what + ": empty file image");
  }
  return read_opened(
      "demcal-image.h5", what, image.size(), UINT64_MAX,
      [&image] {
        // The core driver without a backing store reads the image in place.
        h5::Plist fapl(H5Pcreate(H5P_FILE_ACCESS));
        if (!fapl || H5Pset_fapl_core(fapl.get(), std::size_t{1} << 20, 0) < 0 ||
            H5Pset_file_image(fapl.get(), const_cast<unsigned char*>(image.data()), image.size()) <
                0) {
          h5::fail("cannot make in-memory file access properties");
        }
        return fapl;
      },
      "not an HDF5 file image");
}

RunRecord read_run(const std::string& path, const ReadOptions& options) {
  const std::lock_guard<std::mutex> lock(h5::library_mutex());
  h5::silence_errors();
  const std::string prefix = "cannot open records file " + path + ": ";
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st)) {
    throw ReadError(prefix + "no such file");
  }
  if (fs::is_directory(st)) {
    throw ReadError(prefix + "is a directory");
  }
  {
    errno = 0;
    const std::ifstream probe(path, std::ios::binary);
    const int err = errno;
    if (!probe) {
      throw ReadError(prefix + (err != 0 ? std::strerror(err) : "unreadable"));
    }
  }
#if H5_VERSION_GE(1, 12, 0)
  const htri_t is_hdf5 = H5Fis_accessible(path.c_str(), H5P_DEFAULT);
#else
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
#endif
  if (is_hdf5 <= 0) {
    h5::reason();  // clear the stack
    throw ReadError(path + " is not an HDF5 file");
  }
  const std::string child_error = read_in_child(path, options);
  if (!child_error.empty()) {
    throw ReadError(child_error);
  }
  return read_file(path, options);
}

std::uint64_t default_max_memory() {
  constexpr std::uint64_t kGiB = std::uint64_t{1} << 30;
  const std::optional<std::uint64_t> available = common::available_memory();
  if (!available) {
    return 4 * kGiB;
  }
  return std::max(*available / 2, kGiB);
}

}  // namespace demcal::records
