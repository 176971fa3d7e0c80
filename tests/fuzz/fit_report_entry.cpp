// fit_report_input(): a seed record edited by the input, then `demcal fit` and `demcal report`
// on it, in process (entry_points.hpp).
//
// The input: a head byte, then an edit script of at most kMaxEdits edits, each an opcode byte and
// its operands (bytes past the end read as 0). Head byte:
//   bit 0:    the seed record: tests/fuzz/corpus/records/run.h5 (a real run: ISO, one D2 test),
//             or a synthetic run (tests/calibration/synthetic.hpp: ISO, UNI, three D2/D3 tests);
//   bit 1:    direct: the edited record straight into report::write_report (no file, no fit);
//   bits 2-4: the calibration options (kOptionSets: the defaults of `demcal fit`, the global
//             stage off, other modes, NaN policy, weighting, loss, criterion).
// The edits reach the values and the names: a value or a whole column set to NaN, an infinity,
// a huge, tiny or raw value; tests, columns and snapshots renamed (hostile names: backticks,
// $( ), quotes, newlines, commas, control bytes, ..., long names, names of the report's files);
// hostile names also in disguise: a valid placeholder of the same length through write_run (which
// refuses invalid names), then replaced in the file's bytes, so that read_run meets them;
// units, modes (a name of no mode only in the file: records::Mode holds none), start states,
// numbers and strings of tests and of the run (its config text too: 50,000-level dotted keys and
// table headers) set; rows truncated; columns dropped, copied or added; tests dropped, duplicated,
// made incomplete or the checkpoint.
#include <hdf5.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "demcal/calibration/calibrate.hpp"
#include "demcal/calibration/sha256.hpp"
#include "demcal/constitutive/parameters.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/records/names.hpp"
#include "demcal/records/record.hpp"
#include "demcal/report/report.hpp"
#include "entry_points.hpp"
#include "fuzz_util.hpp"
#include "synthetic.hpp"

namespace demcal::fuzz {

namespace {

namespace fs = std::filesystem;
namespace dcal = demcal::calibration;
namespace dc = demcal::constitutive;
using records::RunRecord;
using records::Series;
using records::TestRecord;

constexpr std::size_t kMaxEdits = 32;

// The bytes of the script; past the end, zeros.
class Script {
 public:
  Script(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  [[nodiscard]] bool more() const { return at_ < size_; }
  std::uint8_t byte() { return at_ < size_ ? data_[at_++] : 0; }
  std::size_t index(std::size_t count) { return count == 0 ? 0 : byte() % count; }
  std::size_t wide_index(std::size_t count) {
    const std::size_t v = byte() | (static_cast<std::size_t>(byte()) << 8);
    return count == 0 ? 0 : v % count;
  }
  double raw_double() {
    std::uint64_t bits = 0;
    for (int k = 0; k < 8; ++k) bits |= static_cast<std::uint64_t>(byte()) << (8 * k);
    double v = 0.0;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }
  std::string raw_string(std::size_t max) {
    const std::size_t n = byte() % (max + 1);
    std::string s;
    for (std::size_t k = 0; k < n; ++k) s += static_cast<char>(byte());
    return s;
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t at_ = 0;
};

// Names and strings that try to escape into a gnuplot script, a shell, CSV, HTML or TOML, and
// some that are merely odd or collide with names of the report.
std::vector<std::string> hostile_strings() {
  const std::string m = detail::marker().string();
  return {"`touch " + m + "`",
          "$(touch " + m + ")",
          "\"; system(\"touch " + m + "\"); \"",
          "'.system(\"touch " + m + "\").'",
          "x\nsystem \"touch " + m + "\"\n",
          "x\r\n! touch " + m,
          "a,b",
          "a b",
          "\"",
          "'",
          "\\",
          "#x",
          "<script>alert(1)</script>&amp;",
          "../escape",
          "/tmp/abs",
          ".",
          "..",
          "",
          "-x",
          std::string(65, 'a'),
          std::string(64, 'b'),
          "iso",
          "d2_nu0.700",
          "\xc3\xa9t\xc3\xa9",
          "\xff\xfe",
          std::string("a\0b", 3),
          "${HOME}",
          "%s%n%x",
          "\t",
          "prepared",
          "]]\n[isotropic]\nC0 = 1",
          "\"\"\"\n[x]",
          "a\x1b[31mred",
          "set output '" + m + "'",
          "fig3_pstar_nu",
          "index.html",
          "x\xe2\x80\xa8y",
          "x;touch " + m,
          "@x",
          "x|touch " + m};
}

const std::vector<std::string>& hostile() {
  static const std::vector<std::string> h = hostile_strings();
  return h;
}

// A name or string: a hostile one, raw bytes, or a plain name (possibly one the record has).
std::string pick_string(Script& s) {
  const std::size_t k = s.byte();
  const auto& h = hostile();
  if (k < h.size()) return h[k];
  if (k < 200) return s.raw_string(80);
  return "t" + std::to_string(k - 200);
}

double pick_value(Script& s, double current) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  switch (s.byte() % 20) {
    case 0:
      return std::numeric_limits<double>::quiet_NaN();
    case 1:
      return -std::numeric_limits<double>::quiet_NaN();
    case 2:
      return kInf;
    case 3:
      return -kInf;
    case 4:
      return 0.0;
    case 5:
      return -0.0;
    case 6:
      return std::numeric_limits<double>::max();
    case 7:
      return -std::numeric_limits<double>::max();
    case 8:
      return std::numeric_limits<double>::min();
    case 9:
      return std::numeric_limits<double>::denorm_min();
    case 10:
      return 1e-300;
    case 11:
      return -1.0;
    case 12:
      return 1.0;
    case 13:
      return current * -1.0;
    case 14:
      return current * 1e10;
    case 15:
      return current * (1.0 + 1e-3 * (s.byte() - 128));
    case 16:
      return 1e300;
    case 17:
      return 0.7;
    case 18:
      return static_cast<double>(s.byte());
    default:
      return s.raw_double();
  }
}

// The columns of a test, edited and put back; an edit the table refuses (two columns of one
// name) leaves the test as it was.
template <class Edit>
void edit_columns(TestRecord& t, Edit edit) {
  std::vector<Series> cols = t.series.columns();
  edit(cols);
  records::SeriesTable table;
  try {
    for (Series& c : cols) table.add_series(std::move(c));
  } catch (const std::invalid_argument&) {
    return;
  }
  t.series = std::move(table);
}

// A mode's name in the file that names no records::Mode (the record in memory can hold none):
// the attribute `mode` of test number `test` (at the end of the script) becomes `name` after
// write_run, so that read_run meets it.
struct ModePatch {
  std::size_t test = 0;
  std::string name;
};

// A mode of the schema for t, or (nullopt) a name of none: empty, in capitals, "d4" or any.
std::optional<records::Mode> pick_mode(Script& s, std::string* name) {
  static const std::array<const char*, 3> kUnknown = {"", "ISO", "d4"};
  const std::size_t k = s.byte() % (records::kModes.size() + kUnknown.size() + 1);
  if (k < records::kModes.size()) return records::kModes[k].mode;
  const std::size_t u = k - records::kModes.size();
  *name = u < kUnknown.size() ? std::string(kUnknown[u]) : pick_string(s);
  return std::nullopt;
}

std::string deep_toml(bool header, std::size_t levels) {
  std::string key;
  key.reserve(2 * levels);
  for (std::size_t k = 0; k < levels; ++k) key += k == 0 ? "a" : ".a";
  return header ? "[" + key + "]\nx = 1\n" : key + " = 1\n";
}

// A name the file takes in disguise: `placeholder` (a valid name of the same length) goes through
// records::write_run, which refuses invalid names itself, and is then replaced by `hostile` in
// the bytes of the file, so that read_run meets the hostile name where the layout keeps it.
struct Patch {
  std::string placeholder, hostile;
};

// A placeholder for `hostile`, or "" when it is too short to be told apart from other bytes of
// the file (or too long to be a name).
std::string placeholder_for(const std::string& hostile, std::size_t serial) {
  std::string p = "Pq" + std::to_string(serial) + "Z";
  if (hostile.size() < 6 || hostile.size() > records::kMaxNameLength || p.size() > hostile.size())
    return "";
  p.resize(hostile.size(), 'x');
  return p;
}

void apply_edit(Script& s, RunRecord& run, std::vector<Patch>& patches,
                std::vector<ModePatch>& modes) {
  const std::uint8_t op = s.byte() % 25;
  auto& tests = run.tests;
  // Run-level edits need no test.
  switch (op) {
    case 17: {
      std::string* field[] = {&run.config_text, &run.demcal_version, &run.host, &run.start_time,
                              &run.end_time};
      std::string& f = *field[s.index(5)];
      switch (s.byte() % 4) {
        case 0:
          f = deep_toml(false, 50000);
          break;
        case 1:
          f = deep_toml(true, 50000);
          break;
        case 2:
          f = pick_string(s);
          break;
        default:
          f += pick_string(s);
          break;
      }
      return;
    }
    case 18: {
      std::string key = pick_string(s);
      const bool existing = s.byte() % 2 == 0;
      if (existing && !run.parameters.empty()) {
        auto it = run.parameters.begin();
        std::advance(it, s.index(run.parameters.size()));
        key = it->first;
      }
      run.parameters[key] = pick_value(s, run.parameters.count(key) ? run.parameters[key] : 1.0);
      return;
    }
    case 21: {
      const double bits = s.raw_double();
      std::memcpy(&run.seed, &bits, sizeof run.seed);
      return;
    }
    default:
      break;
  }
  if (tests.empty()) return;
  TestRecord& t = tests[s.index(tests.size())];
  const std::size_t ncols = t.series.columns().size();
  switch (op) {
    case 0:  // one value
      edit_columns(t, [&](std::vector<Series>& cols) {
        if (cols.empty()) return;
        Series& c = cols[s.index(cols.size())];
        if (c.values.empty()) return;
        double& v = c.values[s.wide_index(c.values.size())];
        v = pick_value(s, v);
      });
      break;
    case 1:  // a whole column
      edit_columns(t, [&](std::vector<Series>& cols) {
        if (cols.empty()) return;
        Series& c = cols[s.index(cols.size())];
        const double v = pick_value(s, 1.0);
        for (double& x : c.values) x = v;
      });
      break;
    case 2:  // a column scaled
      edit_columns(t, [&](std::vector<Series>& cols) {
        if (cols.empty()) return;
        Series& c = cols[s.index(cols.size())];
        const double f = pick_value(s, 1.0);
        for (double& x : c.values) x *= f;
      });
      break;
    case 3:
      t.name = pick_string(s);
      break;
    case 4:
      edit_columns(t, [&](std::vector<Series>& cols) {
        if (!cols.empty()) cols[s.index(cols.size())].name = pick_string(s);
      });
      break;
    case 5:
      edit_columns(t, [&](std::vector<Series>& cols) {
        if (!cols.empty()) cols[s.index(cols.size())].unit = pick_string(s);
      });
      break;
    case 6:
      t.series.truncate(s.wide_index(t.series.rows() + 1));
      break;
    case 7:
      edit_columns(t, [&](std::vector<Series>& cols) {
        if (!cols.empty()) cols.erase(cols.begin() + static_cast<long>(s.index(cols.size())));
      });
      break;
    case 8: {
      std::string unknown;
      if (const std::optional<records::Mode> m = pick_mode(s, &unknown)) {
        t.mode = *m;
      } else {
        modes.push_back({static_cast<std::size_t>(&t - tests.data()), unknown});
      }
      break;
    }
    case 9:
      t.complete = !t.complete;
      break;
    case 10:
      tests.erase(tests.begin() + (&t - tests.data()));
      break;
    case 11: {
      TestRecord copy = t;
      copy.name = s.byte() % 2 ? pick_string(s) : t.name + "_copy";
      tests.push_back(std::move(copy));
      break;
    }
    case 12: {
      std::string key = s.byte() % 2 ? "seed" : pick_string(s);
      const bool existing = s.byte() % 2 == 0;
      if (existing && !t.numbers.empty()) {
        auto it = t.numbers.begin();
        std::advance(it, s.index(t.numbers.size()));
        key = it->first;
      }
      t.numbers[key] = pick_value(s, t.numbers.count(key) ? t.numbers[key] : 3.0);
      break;
    }
    case 13:
      t.strings[pick_string(s)] = pick_string(s);
      break;
    case 14: {
      const TestRecord& other = tests[s.index(tests.size())];
      const bool existing = s.byte() % 2 != 0;
      t.start_state = existing && !other.snapshots.empty()
                          ? other.snapshots[s.index(other.snapshots.size())].name
                          : pick_string(s);
      break;
    }
    case 15:
      if (!t.snapshots.empty()) t.snapshots[s.index(t.snapshots.size())].name = pick_string(s);
      break;
    case 16: {
      double& d = t.direction[s.index(3)];
      d = pick_value(s, d);
      break;
    }
    case 19:
      if (s.byte() % 2) {
        run.checkpoint = t;
        run.checkpoint->complete = false;
      } else {
        run.checkpoint.reset();
      }
      break;
    case 20:  // a column copied over another
      edit_columns(t, [&](std::vector<Series>& cols) {
        if (cols.size() < 2) return;
        const std::size_t a = s.index(cols.size()), b = s.index(cols.size());
        cols[a].values = cols[b].values;
      });
      break;
    case 22:  // a column added
      edit_columns(t, [&](std::vector<Series>& cols) {
        Series c;
        c.name = pick_string(s);
        c.unit = "1";
        c.values.assign(t.series.rows(), pick_value(s, 0.0));
        cols.push_back(std::move(c));
      });
      break;
    case 24: {  // a test, column, snapshot or start renamed in the file's bytes
      const std::string hostile_name = pick_string(s);
      const std::string p = placeholder_for(hostile_name, patches.size());
      const std::size_t which = s.index(4);
      if (p.empty()) break;
      bool done = true;
      if (which == 0) {
        t.name = p;
      } else if (which == 1) {
        t.start_state = p;
      } else if (which == 2 && !t.snapshots.empty()) {
        t.snapshots[s.index(t.snapshots.size())].name = p;
      } else if (which == 3 && ncols > 0) {
        edit_columns(t, [&](std::vector<Series>& cols) { cols[s.index(cols.size())].name = p; });
      } else {
        done = false;
      }
      if (done) patches.push_back({p, hostile_name});
      break;
    }
    default:  // a value of a snapshot's arrays
      if (!t.snapshots.empty()) {
        records::Snapshot& snap = t.snapshots[s.index(t.snapshots.size())];
        std::vector<double>* arrays[] = {&snap.x,  &snap.y,  &snap.z,  &snap.vx, &snap.vy,
                                         &snap.vz, &snap.fx, &snap.fy, &snap.fz, &snap.radius};
        std::vector<double>& a = *arrays[s.index(10)];
        if (!a.empty()) {
          double& v = a[s.wide_index(a.size())];
          v = pick_value(s, v);
        }
      }
      break;
  }
}

// The patches in memory, for the direct way: every name equal to a placeholder becomes its
// hostile name.
void unpatch(RunRecord& run, const std::vector<Patch>& patches) {
  auto swap_in = [&patches](std::string& name) {
    for (const Patch& p : patches)
      if (name == p.placeholder) name = p.hostile;
  };
  for (TestRecord& t : run.tests) {
    swap_in(t.name);
    swap_in(t.start_state);
    for (records::Snapshot& snap : t.snapshots) swap_in(snap.name);
    edit_columns(t, [&](std::vector<Series>& cols) {
      for (Series& c : cols) swap_in(c.name);
    });
  }
}

// The patches in the bytes of the written file (every occurrence).
void patch_file(const std::string& path, const std::vector<Patch>& patches) {
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  for (const Patch& p : patches)
    for (std::size_t at = bytes.find(p.placeholder); at != std::string::npos;
         at = bytes.find(p.placeholder, at + p.hostile.size()))
      bytes.replace(at, p.placeholder.size(), p.hostile);
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

// The mode patches in the file: each attribute `mode` rewritten as a variable-length string.
void patch_modes(const std::string& path, const RunRecord& run,
                 const std::vector<ModePatch>& modes) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (f < 0) throw std::logic_error("cannot open " + path + " to patch a mode");
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, H5T_VARIABLE);
  const hid_t space = H5Screate(H5S_SCALAR);
  for (const ModePatch& m : modes) {
    if (m.test >= run.tests.size()) continue;
    const std::string obj = "/tests/" + run.tests[m.test].name;
    const char* value = m.name.c_str();
    hid_t a = -1;
    if (H5Adelete_by_name(f, obj.c_str(), "mode", H5P_DEFAULT) < 0 ||
        (a = H5Acreate_by_name(f, obj.c_str(), "mode", type, space, H5P_DEFAULT, H5P_DEFAULT,
                               H5P_DEFAULT)) < 0 ||
        H5Awrite(a, type, &value) < 0)
      throw std::logic_error("cannot patch the mode of " + obj);
    H5Aclose(a);
  }
  H5Sclose(space);
  H5Tclose(type);
  H5Fclose(f);
}

// The small synthetic run: ISO (fit), UNI (prediction), D2 and D3 curves at three volume
// fractions.
RunRecord synthetic_run() {
  synthetic::Generator g(0.01, 0.002, 7);
  const synthetic::Truth truth;
  RunRecord run;
  run.seed = 42;
  run.demcal_version = "synthetic";
  run.tests.push_back(g.volumetric(truth, records::Mode::kIso, 0.655, 0.80, 0.64, 16));
  run.tests.push_back(g.volumetric(truth, records::Mode::kUni, 0.672, 0.78, 0.67, 8));
  run.tests.push_back(g.shear(truth, records::Mode::kD2, 0.70, 0.3, 10));
  run.tests.push_back(g.shear(truth, records::Mode::kD2, 0.74, 0.3, 10));
  run.tests.push_back(g.shear(truth, records::Mode::kD3, 0.72, 0.3, 10));
  return run;
}

const RunRecord& seed_record(bool synthetic) {
  static const RunRecord real =
      records::read_run(std::string(DEMCAL_FUZZ_DIR) + "/corpus/records/run.h5");
  static const RunRecord made = synthetic_run();
  return synthetic ? made : real;
}

dcal::CalibrationOptions options_for(int set) {
  dcal::CalibrationOptions o;
  auto no_global = [&o] {
    o.isotropic.solver.global.enabled = false;
    o.anisotropy.solver.global.enabled = false;
  };
  switch (set) {
    case 1:
      no_global();
      break;
    case 2:
      no_global();
      o.selection.modes = {"iso", "uni"};
      o.selection.nan_policy = "skip";
      break;
    case 3:
      no_global();
      o.anisotropy.enabled = false;
      o.selection.modes = {"iso", "uni", "d2", "d3"};
      break;
    case 4:
      no_global();
      o.selection.branch = "compression";
      o.selection.relaxed_only = true;
      o.selection.nan_policy = "skip";
      break;
    case 5:
      no_global();
      o.isotropic.weighting = dcal::Weighting::kAbsolute;
      o.anisotropy.criterion = dcal::Criterion::kAic;
      o.isotropic.solver.loss = dcal::LossKind::kHuber;
      o.anisotropy.solver.loss = dcal::LossKind::kCauchy;
      break;
    case 6:
      no_global();
      o.selection.anisotropy_modes = {"d2", "d3", "custom"};
      o.selection.max_inertial_number = 0.0;
      o.selection.max_kinetic_ratio = 0.0;
      break;
    default:
      break;  // 0 and 7: the defaults of `demcal fit`
  }
  return o;
}

// report::write_report into `dir`/report, SVG only, one gnuplot at a time; then the checks on
// what it left. Returns the refusal ("" when written).
std::string report_into(const fs::path& dir, const RunRecord& run, const std::string& run_path,
                        const dc::ModelParameters& params, const std::string& params_text) {
  report::ReportOptions ro;
  ro.output_dir = (dir / "report").string();
  ro.png = false;
  ro.svg = true;
  ro.width = 400;
  ro.height = 300;
  ro.jobs = 1;
  std::string refused;
  std::set<std::string> allowed = {"index.html"};
  try {
    const report::ReportSummary summary =
        report::write_report(run, run_path, params, params_text, ro, "fuzz_params.toml");
    for (const report::FigureInfo& f : summary.figures) {
      allowed.insert(f.script);
      allowed.insert(f.svg);
      allowed.insert(f.csv.begin(), f.csv.end());
    }
  } catch (const report::ReportError& e) {
    refused = e.what();
    detail::refuse("write_report", refused, nullptr);
  }
  const fs::path out = dir / "report";
  if (!refused.empty() && fs::exists(out))
    throw std::logic_error("write_report refused (" + detail::shown(refused) +
                           ") and left its output folder");
  for (const std::string& name : detail::entries(out))
    if (!allowed.count(name))
      throw std::logic_error("the report holds a file its summary does not list: '" +
                             detail::shown(name) + "'");
  return refused;
}

}  // namespace

Verdict fit_report_input(const std::uint8_t* data, std::size_t size, std::string* message) {
  Script s(data, size);
  const std::uint8_t head = s.byte();
  const bool direct = (head & 2) != 0;
  RunRecord run = seed_record((head & 1) != 0);
  std::vector<Patch> patches;
  std::vector<ModePatch> modes;  // the file way only: a Mode in memory always has a name
  for (std::size_t k = 0; k < kMaxEdits && s.more(); ++k) apply_edit(s, run, patches, modes);
  if (direct) unpatch(run, patches);

  detail::clear_marker();
  const detail::InputDir input("fit_report");
  const fs::path& dir = input.path();
  const std::string path = (dir / "run.h5").string();
  std::string refused, stage;
  std::set<std::string> expected = {"report"};
  if (direct) {
    refused = report_into(dir, run, "<edited record>", dc::ModelParameters{}, "");
    stage = "write_report";
  } else {
    std::optional<RunRecord> read;
    try {
      records::write_run(run, path);
      expected.insert("run.h5");
      // The modes first: the file still holds the placeholders, the names of run's tests.
      if (!modes.empty()) patch_modes(path, run, modes);
      if (!patches.empty()) patch_file(path, patches);
      read = records::read_run(path);
    } catch (const records::ReadError& e) {
      refused = e.what();
      stage = "read_run";
    } catch (const std::runtime_error& e) {
      if (expected.count("run.h5")) throw;  // written but not read: read_run's error escaped
      refused = e.what();                   // write_run: a record its layout cannot hold
      stage = "write_run";
    }
    if (read) {
      // `demcal fit`: the parameter file it writes...
      const dcal::CalibrationOptions options = options_for((head >> 2) & 7);
      dc::ModelParameters params;
      std::string text;
      try {
        dcal::CalibrationResult result = dcal::calibrate(*read, options);
        result.report.provenance.records_path = path;
        result.report.provenance.records_sha256 = dcal::sha256_file(path);
        text = dcal::parameter_file_text(result, options);
      } catch (const dcal::DataError& e) {
        refused = e.what();
        stage = "Calibrate";
      }
      // ...is what `demcal report` reads.
      if (!text.empty()) {
        try {
          params = report::parse_parameter_text(text, "fuzz_params.toml");
        } catch (const dc::ParameterError& e) {
          throw std::logic_error(
              "report::parse_parameter_text refuses the parameter file of the "
              "fit: " +
              detail::shown(e.what()));
        }
      }
      const std::string report_refused = report_into(dir, *read, path, params, text);
      if (refused.empty() && !report_refused.empty()) {
        refused = report_refused;
        stage = "write_report";
      }
    }
  }
  detail::check_marker("fit_report");
  for (const std::string& name : detail::entries(dir))
    if (!expected.count(name))
      throw std::logic_error("fit and report left '" + detail::shown(name) +
                             "' beside the report folder");
  const std::set<std::string> outside = detail::leftovers(dir);
  if (!outside.empty())
    throw std::logic_error("fit and report wrote outside their folder: '" +
                           detail::shown(*outside.begin()) + "'");
  if (!refused.empty()) return detail::refuse(stage, refused, message);
  return Verdict::kAccepted;
}

}  // namespace demcal::fuzz
