// Bad input files at the command line: records and parameter files that are missing, not HDF5,
// of another schema version, incomplete, inconsistent or corrupt, or that hold NaN, Inf, missing
// or out-of-range values. Each gives a one-line error naming the file and what is wrong, the exit
// code of docs/troubleshooting.md, no HDF5 error stack, and leaves earlier outputs as they were.
// And fits that are not clean ones: reported in the parameter file and on stderr.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "cli_helpers.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "synthetic.hpp"

namespace {

using namespace demcal::cli_test;
using demcal::records::RunRecord;

// Synthetic records of known parameters (tests/calibration/synthetic.hpp): fast to fit.
RunRecord synthetic_run() {
  return synthetic::make_run(1e-3, 1e-3, 3);
}

std::string records_file(const std::string& name, const RunRecord& run) {
  const std::string path = scratch(name).string();
  demcal::records::write_run(run, path);
  return path;
}

// Opens a records file read-write, applies `edit`, closes it.
void edit_file(const std::string& path, const std::function<void(hid_t)>& edit) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(f, 0) << path;
  edit(f);
  H5Fclose(f);
}

void set_schema_version(hid_t f, int version) {
  ASSERT_GE(H5Adelete(f, "schema_version"), 0);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(f, "schema_version", H5T_STD_I32LE, space, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(a, 0);
  ASSERT_GE(H5Awrite(a, H5T_NATIVE_INT, &version), 0);
  H5Aclose(a);
  H5Sclose(space);
}

// Replaces a series dataset by a shorter one (with its unit, as a fixed-length string).
void shorten_column(hid_t f, const char* path) {
  ASSERT_GE(H5Ldelete(f, path, H5P_DEFAULT), 0);
  const hsize_t n = 3;
  const double v[3] = {1.0, 2.0, 3.0};
  const hid_t space = H5Screate_simple(1, &n, nullptr);
  const hid_t d = H5Dcreate2(f, path, H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(d, 0);
  ASSERT_GE(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v), 0);
  const hid_t str = H5Tcopy(H5T_C_S1);
  H5Tset_size(str, 1);
  const hid_t scalar = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(d, "unit", str, scalar, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(H5Awrite(a, str, "1"), 0);
  H5Aclose(a);
  H5Sclose(scalar);
  H5Tclose(str);
  H5Dclose(d);
  H5Sclose(space);
}

RunRecord with_value(const std::string& column, std::size_t row, double value) {
  RunRecord run = synthetic_run();
  demcal::records::SeriesTable table;
  for (auto s : run.tests[0].series.columns()) {
    if (s.name == column) s.values[row] = value;
    table.add_series(std::move(s));
  }
  run.tests[0].series = std::move(table);
  return run;
}

// The checks every bad input must pass: exit code, the message on stderr, no HDF5 stack, and the
// earlier output file unchanged.
void expect_refused(const Result& r, int code, const std::string& message,
                    const fs::path& earlier_output, const std::string& earlier_text,
                    const std::string& what) {
  EXPECT_EQ(r.code, code) << what << "\n" << r.output;
  EXPECT_NE(r.errors.find(message), std::string::npos)
      << what << ": expected '" << message << "' in:\n"
      << r.errors;
  EXPECT_EQ(r.errors.find("HDF5-DIAG"), std::string::npos) << what << "\n" << r.errors;
  EXPECT_EQ(r.errors.find("#000:"), std::string::npos) << what << "\n" << r.errors;
  EXPECT_EQ(read_file(earlier_output), earlier_text) << what << ": " << earlier_output;
}

// A report folder holding the page of an earlier report ("earlier page"); returns the page.
fs::path earlier_page(const fs::path& dir) {
  fs::create_directories(dir);
  std::ofstream(dir / "index.html") << "earlier page";
  return dir / "index.html";
}

TEST(BadRecords, EachIsRefusedWithItsMessageAndLeavesOutputsAlone) {
  struct Case {
    std::string what;
    std::function<std::string()> make;  // returns the path of the bad file
    int code;
    std::string message;
  };
  const std::string corrupt = DEMCAL_FUZZ_CRASHES_DIR "/records/heap-overread-1.h5";
  const std::vector<Case> cases = {
      {"missing file", [] { return scratch("nope.h5").string(); }, 2, "File does not exist"},
      {"not HDF5", [] { return write_file("text.h5", "schema_version = 1\n"); }, 2,
       "text.h5 is not an HDF5 file"},
      {"other schema version",
       [] {
         const std::string p = records_file("v2.h5", synthetic_run());
         edit_file(p, [](hid_t f) { set_schema_version(f, 2); });
         return p;
       },
       2, "v2.h5: records schema version 2 is not supported"},
      {"missing dataset",
       [] {
         const std::string p = records_file("nods.h5", synthetic_run());
         edit_file(p, [](hid_t f) { H5Ldelete(f, "/tests/iso/series/nu", H5P_DEFAULT); });
         return p;
       },
       2, "nods.h5: missing dataset /tests/iso/series/nu"},
      {"columns of unequal length",
       [] {
         const std::string p = records_file("short.h5", synthetic_run());
         edit_file(p, [](hid_t f) { shorten_column(f, "/tests/iso/series/p_star"); });
         return p;
       },
       2, "dataset /tests/iso/series/p_star has 3 rows"},
      {"corrupt heap that crashes HDF5",
       [&corrupt] {
         const std::string p = scratch("corrupt.h5").string();
         fs::copy_file(corrupt, p, fs::copy_options::overwrite_existing);
         return p;
       },
       2, "corrupt.h5: the HDF5 file is corrupt"},
      {"NaN in a column",
       [] {
         return records_file("nan.h5",
                             with_value("p_star", 5, std::numeric_limits<double>::quiet_NaN()));
       },
       1, "test 'iso', column 'p_star', row 5: value is NaN"},
      {"Inf in a column",
       [] {
         return records_file("inf.h5",
                             with_value("C_star", 7, std::numeric_limits<double>::infinity()));
       },
       1, "test 'iso', column 'C_star', row 7: value is Inf"},
  };
  const std::string params = scratch("defaults.toml").string();
  ASSERT_EQ(run_demcal("predict --write-defaults " + params).code, 0);
  const fs::path earlier = write_file("earlier.toml", "precious parameters\n");
  const fs::path report_dir = scratch("bad_records_report");
  const fs::path page = earlier_page(report_dir);
  for (const Case& c : cases) {
    const std::string bad = c.make();
    Result r = run_demcal("fit " + bad + " -o " + earlier.string() + " --overwrite -q");
    expect_refused(r, c.code, c.message, earlier, "precious parameters\n", "fit, " + c.what);
    if (c.code == 1) continue;  // the calibration's rules; `report` draws such data as they are
    r = run_demcal("report " + bad + " " + params + " -o " + report_dir.string() + " -q");
    expect_refused(r, c.code, c.message, page, "earlier page", "report, " + c.what);
  }
}

// Replaces the line of the defaults that starts with `prefix`.
std::string with_line(const std::string& text, const std::string& prefix, const std::string& line) {
  const std::size_t at = text.find("\n" + prefix);
  EXPECT_NE(at, std::string::npos) << prefix;
  const std::size_t end = text.find('\n', at + 1);
  return text.substr(0, at + 1) + line + text.substr(end);
}

TEST(BadParameterFiles, EachIsRefusedByPredictReportAndFit) {
  const std::string defaults_path = scratch("defaults2.toml").string();
  ASSERT_EQ(run_demcal("predict --write-defaults " + defaults_path).code, 0);
  const std::string defaults = read_file(defaults_path);
  struct Case {
    std::string what, text, message;
  };
  const std::vector<Case> cases = {
      {"missing value", with_line(defaults, "alpha", ""), ": isotropic.alpha: missing"},
      {"value out of range", with_line(defaults, "nu_c", "nu_c = 1.2"), ": isotropic.nu_c: "},
      {"value beyond its bound",
       with_line(defaults, "C1", "C1 = { value = 200.0, lower = 0.0, upper = 100.0 }"),
       "parameter 'C1' = 200.0: above its upper bound 100.0"},
      {"wrong type", with_line(defaults, "alpha", "alpha = \"fast\""), "expected a number"},
      {"not TOML", "[isotropic\n", "syntax"},
  };
  const std::string records = records_file("good.h5", synthetic_run());
  const fs::path csv = write_file("earlier.csv", "earlier prediction\n");
  const fs::path earlier = write_file("earlier2.toml", "precious parameters\n");
  const fs::path report_dir = scratch("bad_params_report");
  const fs::path page = earlier_page(report_dir);
  for (const Case& c : cases) {
    const std::string bad = write_file("bad_params.toml", c.text);
    Result r =
        run_demcal("predict " + bad + " --path iso --nu0 0.68 --nu-max 0.75 -o " + csv.string());
    expect_refused(r, 2, c.message, csv, "earlier prediction\n", "predict, " + c.what);
    EXPECT_NE(r.errors.find("demcal: error: " + bad), std::string::npos) << r.errors;
    r = run_demcal("report " + records + " " + bad + " -o " + report_dir.string() + " -q");
    expect_refused(r, 2, c.message, page, "earlier page", "report, " + c.what);
    r = run_demcal("fit " + records + " --initial " + bad + " -o " + earlier.string() +
                   " --overwrite -q");
    expect_refused(r, 2, c.message, earlier, "precious parameters\n", "fit --initial, " + c.what);
  }
}

// A clean fit says so; a parameter held below its fitted value by a bound, or parameters the data
// cannot determine, are written as warnings into the parameter file and printed on stderr.
TEST(FitWarnings, AreInTheParameterFileAndOnStderr) {
  const std::string records = records_file("fit.h5", synthetic_run());
  const std::string clean = scratch("clean.toml").string();
  Result r = run_demcal("fit " + records + " -o " + clean + " --overwrite -q --no-anisotropy");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.errors.find("warning"), std::string::npos) << r.errors;
  std::string text = read_file(clean);
  EXPECT_NE(text.find("status = \"ok\""), std::string::npos);
  EXPECT_EQ(text.find("# WARNING"), std::string::npos);

  // The synthetic nu_c is 0.665; an upper bound of 0.65 holds it there.
  const std::string initial = write_file(
      "bounded.toml",
      with_line(read_file(clean), "nu_c", "nu_c = { value = 0.64, lower = 0.5, upper = 0.65 }"));
  const std::string bounded = scratch("bounded_out.toml").string();
  r = run_demcal("fit " + records + " --initial " + initial + " -o " + bounded +
                 " --overwrite -q --no-anisotropy");
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string at_bound = "isotropic block: 'nu_c' ended on a bound";
  EXPECT_NE(r.errors.find("demcal: warning: fit: " + at_bound), std::string::npos) << r.errors;
  EXPECT_NE(r.errors.find("warning(s); they are in " + bounded), std::string::npos) << r.errors;
  text = read_file(bounded);
  EXPECT_EQ(text.rfind("# WARNING: this fit has ", 0), 0u) << text.substr(0, 300);
  EXPECT_NE(text.find("status = \"warnings\""), std::string::npos);
  EXPECT_NE(text.find(at_bound, text.find("[calibration]")), std::string::npos);

  // Only C* fitted: the rattler and pressure parameters are not determined.
  const std::string rank = scratch("rank_out.toml").string();
  r = run_demcal("fit " + records + " --quantities C_star -o " + rank +
                 " --overwrite -q --no-anisotropy");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.errors.find("demcal: warning: fit: isotropic block: the Jacobian is rank deficient"),
            std::string::npos)
      << r.errors;
  EXPECT_NE(r.errors.find("phi_c"), std::string::npos) << r.errors;
  text = read_file(rank);
  EXPECT_NE(text.find("status = \"warnings\""), std::string::npos);
  EXPECT_NE(text.find("rank deficient"), std::string::npos);
}

}  // namespace
