// One filter, one figure: the config's [quasi_static] thresholds travel in the records and are the
// default of `demcal fit` and `demcal report`; the config's [fit] takes the options of
// `demcal fit` (same names, same checks, one-line errors naming the key), so that `demcal run`
// calibrates as `fit` does; and fit and report show one error figure for one state set.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "cli_helpers.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "synthetic.hpp"

namespace {

using namespace demcal::cli_test;
using demcal::records::RunRecord;

// Synthetic records of known parameters whose ISO rows 5, 15, 25, ... have an inertial number of
// 5e-3: above a threshold of 1e-3, below the 1e-2 of records without thresholds.
RunRecord RunWithFastRows(bool with_thresholds) {
  RunRecord run = synthetic::make_run(1e-3, 1e-3, 3);
  for (auto& t : run.tests) {
    if (t.mode != demcal::records::Mode::kIso) continue;
    demcal::records::SeriesTable table;
    for (const auto& c : t.series.columns()) {
      demcal::records::Series s = c;
      if (s.name == "inertial_number") {
        for (std::size_t i = 5; i < s.values.size(); i += 10) s.values[i] = 5e-3;
      }
      table.add_series(std::move(s));
    }
    t.series = std::move(table);
  }
  if (with_thresholds) run.quasi_static = demcal::records::QuasiStaticThresholds{1e-3, 1e-2, 1e-4};
  return run;
}

std::string RecordsFile(const std::string& name, const RunRecord& run) {
  const std::string path = scratch(name).string();
  demcal::records::write_run(run, path);
  return path;
}

// The rest of the line that starts with `head` (after leading blanks), at or after `from`.
std::string LineAfter(const std::string& text, const std::string& head, std::size_t from = 0) {
  for (std::size_t at = from; at < text.size();) {
    const std::size_t end = std::min(text.find('\n', at), text.size());
    const std::size_t first = text.find_first_not_of(" \t", at);
    if (first < end && text.compare(first, head.size(), head) == 0) {
      return text.substr(first + head.size(), end - first - head.size());
    }
    at = end + 1;
  }
  return "";
}

// The value of `key = ...` in the [calibration.selection] part of a parameter file (no
// std::regex: GCC 12 warns inside it under the sanitizers).
std::string SelectionValue(const std::string& params, const std::string& key) {
  const std::size_t sel = params.find("[calibration.selection]");
  if (sel == std::string::npos) return "";
  return LineAfter(params, key + " = ", sel);
}

// The line "isotropic iso p_star fit: N, rms, max_relative_error, R^2" of an output.
std::string IsoPStarLine(const std::string& output) {
  const std::string head = "isotropic iso p_star fit: ";
  const std::string rest = LineAfter(output, head);
  return rest.empty() ? "" : head + rest;
}

TEST(FitThresholds, RecordsThresholdsAreTheDefaultAndTheCommandLineOverrides) {
  const std::string with = RecordsFile("thresholds.h5", RunWithFastRows(true));
  const std::string params = scratch("thresholds.toml").string();
  Result r = run_demcal("fit " + with + " -o " + params + " --overwrite -q --no-anisotropy");
  ASSERT_EQ(r.code, 0) << r.output;
  std::string text = read_file(params);
  EXPECT_EQ(SelectionValue(text, "max_inertial_number"), "0.001");
  EXPECT_EQ(SelectionValue(text, "max_inertial_number_source"), "\"records\"");
  EXPECT_EQ(SelectionValue(text, "max_kinetic_ratio_source"), "\"records\"");
  // The fast rows (5, 15, ..., 115 of ISO) above jamming are dropped, and only they.
  const int dropped = std::stoi("0" + SelectionValue(text, "dropped_quasi_static"));
  const int fitted = std::stoi("0" + SelectionValue(text, "states_fitted"));
  EXPECT_GE(dropped, 9);
  EXPECT_LE(dropped, 12);

  r = run_demcal("fit " + with + " -o " + params +
                 " --overwrite -q --no-anisotropy --max-inertial-number 0.01");
  ASSERT_EQ(r.code, 0) << r.output;
  text = read_file(params);
  EXPECT_EQ(SelectionValue(text, "max_inertial_number"), "0.01");
  EXPECT_EQ(SelectionValue(text, "max_inertial_number_source"), "\"command line\"");
  EXPECT_EQ(SelectionValue(text, "max_kinetic_ratio_source"), "\"records\"");
  EXPECT_EQ(SelectionValue(text, "dropped_quasi_static"), "0");
  EXPECT_EQ(std::stoi("0" + SelectionValue(text, "states_fitted")), fitted + dropped);

  // Records written before the thresholds travelled: the former defaults, 1e-2 and 1e-2.
  const std::string without = RecordsFile("no_thresholds.h5", RunWithFastRows(false));
  r = run_demcal("fit " + without + " -o " + params + " --overwrite -q --no-anisotropy");
  ASSERT_EQ(r.code, 0) << r.output;
  text = read_file(params);
  EXPECT_EQ(SelectionValue(text, "max_inertial_number"), "0.01");
  EXPECT_EQ(SelectionValue(text, "max_inertial_number_source"),
            "\"default (the records carry no thresholds)\"");
  EXPECT_EQ(SelectionValue(text, "dropped_quasi_static"), "0");
}

// `demcal fit` prints the quality line of p* on ISO; `demcal report` prints the same line, read
// from the parameter file, and its page shows the same figure.
TEST(FitAndReport, ShowOneFigureForOneStateSet) {
  const std::string records = RecordsFile("one_figure.h5", RunWithFastRows(true));
  const std::string params = scratch("one_figure.toml").string();
  Result r = run_demcal("fit " + records + " -o " + params + " --overwrite --no-anisotropy");
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string fit_line = IsoPStarLine(r.output);
  ASSERT_FALSE(fit_line.empty()) << r.output;
  // The states of the fit: the ISO rows that pass the records' threshold.
  EXPECT_NE(fit_line.find("fit: " + SelectionValue(read_file(params), "states_fitted") + ","),
            std::string::npos)
      << fit_line;
  const std::string dir = scratch("one_figure_report").string();
  r = run_demcal("report " + records + " " + params + " -o " + dir + " --no-png");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(IsoPStarLine(r.output), fit_line) << r.output;
  const std::string html = read_file(fs::path(dir) / "index.html");
  EXPECT_NE(html.find("<th>max_relative_error</th>"), std::string::npos);
  // The page's diagnostics name the records' thresholds.
  EXPECT_NE(html.find("I &le; 0.001 (records)"), std::string::npos);
}

// Each bad key of [fit] is refused with one line naming the config, the line and the key, by
// `simulate` (which does not fit) and by `run` before it simulates anything.
TEST(FitConfig, BadKeysAreRefusedWithOneLineNamingThem) {
  struct Case {
    std::string entry;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"max_inertial_numbr = 1e-3",
       "fit.max_inertial_numbr: unknown fit option (the keys are the options of demcal fit, with "
       "_ for -); did you mean 'fit.max_inertial_number'?"},
      {"weighting = \"loud\"", "fit.weighting: expected relative or absolute, got \"loud\""},
      {"nu_margin = \"wide\"", "fit.nu_margin: "},
      {"nu_margin = 0.7", "fit.nu_margin: selection.nu_margin must lie in [0, 0.5), is 0.7"},
      {"no_anisotropy = \"yes\"", "fit.no_anisotropy: got \"yes\", expected true or false"},
      {"branch = [\"compression\", \"decompression\"]",
       "fit.branch: got an array, expected a single value"},
      {"fix = [\"C0=6\", \"Q\"]", "fit.fix: no parameter named 'Q'"},
      {"quantities = \"C_star,pressure\"", "fit.quantities: unknown quantity \"pressure\""},
      {"output = \"p.toml\"", "fit.output: unknown fit option"},
      {"loss = { name = \"huber\" }", "fit.loss: got a table"},
  };
  const int line =
      1 + static_cast<int>(std::count(tiny_config().begin(), tiny_config().end(), '\n')) + 1;
  for (const Case& c : cases) {
    const std::string cfg = write_file("bad_fit.toml", tiny_config() + "[fit]\n" + c.entry + "\n");
    const std::string where = cfg + ":" + std::to_string(line) + ": ";
    Result r = run_demcal("simulate " + cfg + " --dry-run");
    EXPECT_EQ(r.code, 2) << c.entry << "\n" << r.output;
    EXPECT_NE(r.errors.find("demcal: error: " + where + c.message), std::string::npos)
        << c.entry << "\n"
        << r.errors;
    EXPECT_EQ(std::count(r.errors.begin(), r.errors.end(), '\n'), 1) << r.errors;
    const fs::path out = scratch("bad_fit_run");
    fs::remove_all(out);
    r = run_demcal("run " + cfg + " -o " + out.string() + " -q");
    EXPECT_EQ(r.code, 2) << c.entry << "\n" << r.output;
    EXPECT_NE(r.errors.find(where + c.message), std::string::npos) << c.entry << "\n" << r.errors;
    EXPECT_FALSE(fs::exists(out / "records.h5")) << c.entry;
  }
}

// `demcal run` fits with the config's [fit]: the parameter file shows the options it gave, and the
// records carry the config's [quasi_static] thresholds.
TEST(FitConfig, RunFitsWithTheConfigsFitOptions) {
  const std::string cfg =
      write_file("run_fit.toml",
                 tiny_config().substr(0, tiny_config().find("[quasi_static]")) +
                     "[quasi_static]\nmax_inertial_number = 0.25\nmax_kinetic_ratio = 0.5\n"
                     "min_p_star = 1e-4\n[fit]\nmax_kinetic_ratio = 0.75\nno_anisotropy = true\n"
                     "global = \"off\"\nmodes = [\"iso\", \"uni\"]\nfix = \"C0=6.25\"\n");
  const fs::path out = scratch("run_fit_out");
  fs::remove_all(out);
  const Result r = run_demcal("run " + cfg + " -o " + out.string() + " -q --threads 2");
  ASSERT_EQ(r.code, 0) << r.output;
  const RunRecord run = demcal::records::read_run((out / "records.h5").string());
  ASSERT_TRUE(run.quasi_static.has_value());
  EXPECT_EQ(run.quasi_static->max_inertial_number, 0.25);
  EXPECT_EQ(run.quasi_static->max_kinetic_ratio, 0.5);
  EXPECT_EQ(run.quasi_static->min_p_star, 1e-4);
  const std::string text = read_file(out / "parameters.toml");
  EXPECT_EQ(SelectionValue(text, "max_inertial_number"), "0.25");  // the records'
  EXPECT_EQ(SelectionValue(text, "max_inertial_number_source"), "\"records\"");
  EXPECT_EQ(SelectionValue(text, "max_kinetic_ratio"), "0.75");  // [fit]
  EXPECT_EQ(SelectionValue(text, "max_kinetic_ratio_source"), "\"" + cfg + " [fit]\"");
  EXPECT_EQ(SelectionValue(text, "modes"), "[ \"iso\", \"uni\" ]");
  EXPECT_NE(text.find("C0 = { value = 6.25, fixed = true"), std::string::npos);
  const std::size_t an = text.find("[calibration.anisotropy]");
  ASSERT_NE(an, std::string::npos);
  EXPECT_NE(text.find("enabled = false", an), std::string::npos);
}

}  // namespace
