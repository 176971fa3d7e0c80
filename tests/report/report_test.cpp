// Tests of the report module: every figure a valid PNG and SVG of the requested size, the page
// referencing every figure, the CSV of figure 3 equal to the records, clear errors (and no
// index.html) when gnuplot is missing or fails, the extra tables of a calibrated parameter file;
// and `demcal report` end to end on a tiny run of the DEM programme.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "demcal/common/printable.hpp"
#include "demcal/constitutive/laws.hpp"
#include "demcal/constitutive/parameters.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/records/record.hpp"
#include "demcal/report/report.hpp"
#include "scratch_dir.hpp"
#include "util.hpp"

namespace {

namespace fs = std::filesystem;
namespace dc = demcal::constitutive;
namespace rp = demcal::report;
using demcal::records::Mode;
using demcal::records::RunRecord;
using demcal::records::TestRecord;

// `name` in the folder of this process (test_support::process_scratch), removed at its end.
fs::path scratch(const std::string& name) {
  return demcal::test_support::process_scratch("demcal_report_tests") / name;
}

std::string read_file(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// ---- a synthetic run: the model's own curves with a little deterministic scatter -----------

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Row {
  double time, stage, nu, eps_dev, p_star, C_star, s, F, inertial, kinetic;
};

TestRecord make_test(const std::string& name, Mode mode, std::array<double, 3> direction,
                     const std::string& start, const std::vector<Row>& rows) {
  TestRecord t;
  t.name = name;
  t.mode = mode;
  t.direction = direction;
  t.start_state = start;
  t.complete = true;
  for (const auto& [c, unit] :
       std::vector<std::pair<std::string, std::string>>{{"time", "s"},
                                                        {"stage", "1"},
                                                        {"nu", "1"},
                                                        {"eps_dev", "1"},
                                                        {"p_star", "1"},
                                                        {"C_star", "1"},
                                                        {"s", "1"},
                                                        {"s_signed", "1"},
                                                        {"F_ratio", "1"},
                                                        {"F_signed", "1"},
                                                        {"inertial_number", "1"},
                                                        {"kinetic_ratio", "1"}}) {
    t.series.add_column(c, unit);
  }
  for (const Row& r : rows) {
    t.series.append_row({r.time, r.stage, r.nu, r.eps_dev, r.p_star, r.C_star, std::abs(r.s), r.s,
                         std::abs(r.F), r.F, r.inertial, r.kinetic});
  }
  t.numbers["groups.dt_over_tc"] = 0.02;
  t.numbers["groups.rate_times_tc"] = 1e-5;
  t.numbers["groups.restitution_mean"] = 0.02;
  t.numbers["steps"] = 1000.0 * static_cast<double>(rows.size());
  t.numbers["wall_time_s"] = 0.5;
  t.numbers["particle_steps_per_s"] = 2.0e7;
  t.strings["stages"] = "compress\ndecompress";
  return t;
}

RunRecord synthetic_run() {
  const auto c = dc::ModelParameters().coefficients();
  auto iso_row = [&c](double time, double stage, double nu, double eps, int k) {
    const double jitter = 1.0 + 0.02 * std::sin(1.7 * k);
    const bool jammed = nu > c.iso.nu_c;
    return Row{time,
               stage,
               nu,
               eps,
               jammed ? dc::pressure(nu, c.iso) * jitter : 0.0,
               jammed ? dc::corrected_coordination(nu, c.iso) * jitter : 0.0,
               0.0,
               0.0,
               1e-4,
               1e-3};
  };
  RunRecord run;
  run.demcal_version = "test-synthetic";
  run.config_text =
      "# synthetic\n[quasi_static]\nmax_inertial_number = 1e-3\nmax_kinetic_ratio = 1e-2\n"
      "min_p_star = 1e-4\n";
  run.quasi_static = demcal::records::QuasiStaticThresholds{1e-3, 1e-2, 1e-4};
  run.seed = 7;
  run.host = "testhost";
  run.start_time = "2024-05-01T12:00:00Z";
  run.end_time = "2024-05-01T12:05:00Z";
  run.parameters["particles.count"] = 250.0;

  std::vector<Row> prep;
  for (int k = 0; k <= 10; ++k) prep.push_back(iso_row(0.01 * k, 0, 0.3 + 0.0373 * k, 0.0, k));
  run.tests.push_back(make_test("prepare", Mode::kPrepare, {1, 1, 1}, "", prep));

  std::vector<Row> iso;
  double time = 0.1;
  for (int k = 0; k <= 20; ++k) iso.push_back(iso_row(time += 0.01, 0, 0.673 + 0.0045 * k, 0.0, k));
  for (int k = 1; k <= 30; ++k) iso.push_back(iso_row(time += 0.01, 1, 0.763 - 0.0041 * k, 0.0, k));
  TestRecord iso_test = make_test("iso", Mode::kIso, {1, 1, 1}, "prepared", iso);
  // The start state of the deviatoric tests: eight spheres at nu = 0.700.
  demcal::records::Snapshot snap;
  snap.name = "iso_nu0.700";
  snap.time = 0.4;
  snap.radius.assign(8, 0.5e-3);
  const double vp = 8.0 * 4.0 / 3.0 * std::numbers::pi * std::pow(0.5e-3, 3);
  const double l = std::cbrt(vp / 0.7);
  snap.lengths = {l, l, l};
  snap.reference_lengths = snap.lengths;
  for (auto* v :
       {&snap.x, &snap.y, &snap.z, &snap.vx, &snap.vy, &snap.vz, &snap.fx, &snap.fy, &snap.fz}) {
    v->assign(8, 0.0);
  }
  snap.density = 2000.0;
  iso_test.snapshots.push_back(snap);
  run.tests.push_back(iso_test);

  std::vector<Row> uni;
  time = 0.1;
  for (int k = 0; k <= 20; ++k) {
    Row r = iso_row(time += 0.01, 0, 0.673 * std::exp(0.0055 * k), 0.0055 * k, k);
    r.s = dc::saturation_closed_form(r.eps_dev, 0.0, 15.0, 0.25);
    uni.push_back(r);
  }
  for (int k = 1; k <= 20; ++k) {
    Row r = iso_row(time += 0.01, 1, 0.673 * std::exp(0.0055 * (20 - k)), 0.0055 * (20 - k), k);
    r.s = 0.25 - 0.02 * k;
    uni.push_back(r);
  }
  TestRecord uni_test = make_test("uni", Mode::kUni, {0, 0, 1}, "prepared", uni);
  uni_test.strings["warnings"] =
      "inertial number above 0.001 (max 0.002) for nu 0.68 to 0.69 in stage 1, samples 1-3\n";
  run.tests.push_back(uni_test);

  for (const auto& [mode, dir] : std::vector<std::pair<Mode, std::array<double, 3>>>{
           {Mode::kD2, {-1, 0, 1}}, {Mode::kD3, {-0.5, -0.5, 1}}}) {
    std::vector<Row> rows;
    time = 0.4;
    for (int k = 0; k < 3; ++k) rows.push_back(iso_row(time += 0.01, 0, 0.7, 0.0, k));
    for (int k = 0; k <= 25; ++k) {
      Row r = iso_row(time += 0.01, 1, 0.7, 0.004 * k, k);
      r.s = dc::saturation_closed_form(r.eps_dev, 0.01, 15.0, 0.25) + 0.005 * std::sin(3.0 * k);
      r.F = dc::saturation_closed_form(r.eps_dev, 0.0, 10.0, 0.05) + 0.001 * std::cos(2.0 * k);
      rows.push_back(r);
    }
    run.tests.push_back(make_test(std::string(demcal::records::to_string(mode)) + "_nu0.700", mode,
                                  dir, "iso_nu0.700", rows));
  }
  // An interrupted test: left out of the report.
  TestRecord cut = run.tests.back();
  cut.name = "d2_nu0.740";
  cut.mode = Mode::kD2;
  cut.complete = false;
  run.tests.push_back(cut);
  return run;
}

// ---- file checks -------------------------------------------------------------------------

std::uint32_t big_endian32(const std::string& b, std::size_t at) {
  return (static_cast<std::uint32_t>(static_cast<unsigned char>(b[at])) << 24) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 1])) << 16) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 2])) << 8) |
         static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 3]));
}

// A PNG: the 8-byte signature, then the IHDR chunk with the width and height.
::testing::AssertionResult is_png(const fs::path& p, int width, int height) {
  const std::string b = read_file(p);
  if (b.size() < 24) return ::testing::AssertionFailure() << p << ": too short for a PNG";
  if (b.compare(0, 8, std::string("\x89PNG\r\n\x1a\n", 8)) != 0) {
    return ::testing::AssertionFailure() << p << ": no PNG signature";
  }
  if (b.compare(12, 4, "IHDR") != 0) return ::testing::AssertionFailure() << p << ": no IHDR";
  const auto w = big_endian32(b, 16), h = big_endian32(b, 20);
  if (w != static_cast<std::uint32_t>(width) || h != static_cast<std::uint32_t>(height)) {
    return ::testing::AssertionFailure()
           << p << ": " << w << "x" << h << ", expected " << width << "x" << height;
  }
  return ::testing::AssertionSuccess();
}

// An SVG document whose root element carries the width and height.
::testing::AssertionResult is_svg(const fs::path& p, int width, int height) {
  const std::string b = read_file(p);
  const std::size_t open = b.find("<svg");
  if (open == std::string::npos) return ::testing::AssertionFailure() << p << ": no <svg";
  const std::size_t close = b.find('>', open);
  if (close == std::string::npos || b.find("</svg>") == std::string::npos) {
    return ::testing::AssertionFailure() << p << ": unterminated svg";
  }
  const std::string tag = b.substr(open, close - open);
  // The integer value of attribute `name` of the tag, or -1.
  auto attr = [&tag](const std::string& name) {
    const std::size_t at = tag.find(" " + name + "=\"");
    if (at == std::string::npos) {
      const std::size_t nl = tag.find("\n" + name + "=\"");
      if (nl == std::string::npos) return -1;
      return std::atoi(tag.c_str() + nl + name.size() + 3);
    }
    return std::atoi(tag.c_str() + at + name.size() + 3);
  };
  const int w = attr("width"), h = attr("height");
  if (w != width || h != height) {
    return ::testing::AssertionFailure()
           << p << ": svg " << w << "x" << h << ", expected " << width << "x" << height;
  }
  return ::testing::AssertionSuccess();
}

struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  int col(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) return static_cast<int>(i);
    }
    return -1;
  }
};

CsvTable read_csv(const fs::path& p) {
  CsvTable t;
  std::istringstream in(read_file(p));
  std::string line;
  auto split = [](const std::string& s) {
    std::vector<std::string> cells;
    std::stringstream ss(s);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    if (!s.empty() && s.back() == ',') cells.emplace_back();
    return cells;
  };
  if (std::getline(in, line)) t.header = split(line);
  while (std::getline(in, line)) {
    if (!line.empty()) t.rows.push_back(split(line));
  }
  return t;
}

bool same_number(double a, double b) {
  return (std::isnan(a) && std::isnan(b)) || a == b;
}

// ---- the synthetic report, written once per test process ---------------------------------

constexpr int kWidth = 640;
constexpr int kHeight = 480;

class SyntheticReport : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    run_ = new RunRecord(synthetic_run());
    params_ = new dc::ModelParameters();
    params_->at("alpha").std_error = 0.0123;
    params_->at("C1").std_error = 0.25;
    text_ = new std::string(params_->to_toml() +
                            "\n[calibration.provenance]\nrecords_sha256 = \"abc123\"\n"
                            "seed = 7\n\n[[calibration.quality]]\nblock = \"isotropic\"\n"
                            "mode = \"uni\"\nquantity = \"C_star\"\nrole = \"prediction\"\n"
                            "points = 40\nrms = 0.0125\nmax_relative_error = 0.0375\n"
                            "r_squared = 0.98\n\n[[calibration.quality]]\n"
                            "block = \"isotropic\"\nmode = \"iso\"\nquantity = \"p_star\"\n"
                            "role = \"fit\"\npoints = 141\nrms = 0.004\n"
                            "max_relative_error = 0.325\nr_squared = 0.998\n\n"
                            "[calibration.replicas.parameters.C1]\nvalues = [8.0, 8.5]\n"
                            "mean = 8.25\nstd_dev = 0.353553\nn = 2\n\n"
                            "[calibration.correlation]\nnames = [\"C1\", \"alpha\"]\n"
                            "matrix = [[1.0, -0.75], [-0.75, 1.0]]\n");
    rp::ReportOptions o;
    o.output_dir = scratch("synthetic").string();
    o.width = kWidth;
    o.height = kHeight;
    o.font_size = 10;
    summary_ = new rp::ReportSummary(
        rp::write_report(*run_, "synthetic.h5", *params_, *text_, o, "params.toml"));
    dir_ = o.output_dir;
  }
  static void TearDownTestSuite() {
    delete run_;
    delete params_;
    delete text_;
    delete summary_;
  }
  static std::string page_html() { return read_file(fs::path(dir_) / "index.html"); }

  static RunRecord* run_;
  static dc::ModelParameters* params_;
  static std::string* text_;
  static rp::ReportSummary* summary_;
  static std::string dir_;
};
RunRecord* SyntheticReport::run_ = nullptr;
dc::ModelParameters* SyntheticReport::params_ = nullptr;
std::string* SyntheticReport::text_ = nullptr;
rp::ReportSummary* SyntheticReport::summary_ = nullptr;
std::string SyntheticReport::dir_;

TEST_F(SyntheticReport, WritesEveryFigureWithItsDataAndScript) {
  std::vector<std::string> ids;
  for (const auto& f : summary_->figures) ids.push_back(f.id);
  const std::vector<std::string> expected = {
      "fig1_nu_time", "fig2_cstar_nu", "fig3_pstar_nu",       "fig4a_s_d2",          "fig4b_s_d3",
      "fig5a_F_d2",   "fig5b_F_d3",    "fig6_uni_prediction", "fig7_jamming_density"};
  EXPECT_EQ(ids, expected);
  EXPECT_TRUE(summary_->skipped_figures.empty());
  for (const auto& f : summary_->figures) {
    EXPECT_TRUE(fs::is_regular_file(fs::path(dir_) / f.script)) << f.script;
    EXPECT_NE(read_file(fs::path(dir_) / f.script).find("set output"), std::string::npos);
    ASSERT_FALSE(f.csv.empty()) << f.id;
    for (const auto& c : f.csv) EXPECT_GT(fs::file_size(fs::path(dir_) / c), 10u) << c;
  }
  EXPECT_TRUE(fs::is_regular_file(summary_->index_html));
  // Nothing temporary is left behind.
  for (const auto& e : fs::directory_iterator(dir_)) {
    EXPECT_FALSE(e.path().filename().string().starts_with(".tmp.")) << e.path();
  }
}

TEST_F(SyntheticReport, EveryFigureIsAValidPngAndSvgOfTheRequestedSize) {
  ASSERT_EQ(summary_->figures.size(), 9u);
  for (const auto& f : summary_->figures) {
    EXPECT_EQ(f.width, kWidth);
    EXPECT_EQ(f.height, kHeight);
    EXPECT_TRUE(is_png(fs::path(dir_) / f.png, kWidth, kHeight));
    EXPECT_TRUE(is_svg(fs::path(dir_) / f.svg, kWidth, kHeight));
  }
}

TEST_F(SyntheticReport, PageReferencesEveryFigureAndItsFiles) {
  const std::string html = page_html();
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_NE(html.find("</html>"), std::string::npos);
  for (const auto& f : summary_->figures) {
    EXPECT_NE(html.find("src=\"" + f.png + "\""), std::string::npos) << f.png;
    EXPECT_NE(html.find("href=\"" + f.svg + "\""), std::string::npos) << f.svg;
    EXPECT_NE(html.find("href=\"" + f.script + "\""), std::string::npos) << f.script;
    for (const auto& c : f.csv) EXPECT_NE(html.find("href=\"" + c + "\""), std::string::npos) << c;
  }
  // Self-contained: no resource from the network.
  EXPECT_EQ(html.find("http://"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
}

TEST_F(SyntheticReport, PageShowsConfigGroupsWarningsAndParametersWithErrors) {
  const std::string html = page_html();
  EXPECT_NE(html.find("max_inertial_number = 1e-3"), std::string::npos);  // config text
  EXPECT_NE(html.find("dt_over_tc"), std::string::npos);                  // groups
  EXPECT_NE(html.find("class=\"warnbox\" id=\"test-uni\""), std::string::npos);
  EXPECT_NE(html.find("inertial number above 0.001 (max 0.002)"), std::string::npos);
  EXPECT_NE(html.find("<tr class=\"warn\"><td><a href=\"#test-uni\">"), std::string::npos);
  EXPECT_NE(html.find("0.0123"), std::string::npos);  // std error of alpha
  EXPECT_NE(html.find("8.164"), std::string::npos);   // paper's C1
  EXPECT_NE(html.find("0.665"), std::string::npos);   // paper's nu_c
  // The incomplete test is named as left out and appears in no figure data.
  EXPECT_NE(html.find("<b>d2_nu0.740</b> is incomplete"), std::string::npos);
  ASSERT_EQ(summary_->skipped_tests, std::vector<std::string>{"d2_nu0.740"});
  EXPECT_EQ(read_file(fs::path(dir_) / "fig4a_s_d2.csv").find("d2_nu0.740"), std::string::npos);
}

TEST_F(SyntheticReport, PageShowsTheCalibrationTablesOfTheParameterFile) {
  const std::string html = page_html();
  EXPECT_NE(html.find("id=\"calibration\""), std::string::npos);
  EXPECT_NE(html.find("records_sha256"), std::string::npos);
  EXPECT_NE(html.find("abc123"), std::string::npos);
  EXPECT_NE(html.find("[[calibration.quality]]"), std::string::npos);
  EXPECT_NE(html.find("prediction"), std::string::npos);
  EXPECT_NE(html.find("0.0125"), std::string::npos);
  EXPECT_NE(html.find("class=\"matrix\""), std::string::npos);
  EXPECT_NE(html.find("-0.75"), std::string::npos);
}

TEST_F(SyntheticReport, Figure3CsvMatchesTheRecords) {
  const CsvTable t = read_csv(fs::path(dir_) / "fig3_pstar_nu.csv");
  const int set = t.col("set"), test = t.col("test"), row = t.col("row"), nu = t.col("nu"),
            ps = t.col("p_star");
  ASSERT_GE(set, 0);
  ASSERT_GE(test, 0);
  ASSERT_GE(row, 0);
  ASSERT_GE(nu, 0);
  ASSERT_GE(ps, 0);
  std::map<std::string, std::size_t> per_test;
  for (const auto& r : t.rows) {
    ASSERT_EQ(r.size(), t.header.size());
    const TestRecord* rec = run_->find_test(r[test]);
    ASSERT_NE(rec, nullptr) << r[test];
    const std::size_t k = std::stoul(r[row]);
    ASSERT_LT(k, rec->series.rows());
    EXPECT_TRUE(same_number(std::strtod(r[nu].c_str(), nullptr), rec->series.at("nu").values[k]))
        << r[test] << " row " << k;
    EXPECT_TRUE(
        same_number(std::strtod(r[ps].c_str(), nullptr), rec->series.at("p_star").values[k]))
        << r[test] << " row " << k;
    ++per_test[r[test]];
    if (r[set] == "d2_end" || r[set] == "d3_end") {
      EXPECT_EQ(k + 1, rec->series.rows());
    }
  }
  // Every ISO and UNI state, and one end state per complete deviatoric test.
  EXPECT_EQ(per_test["iso"], run_->find_test("iso")->series.rows());
  EXPECT_EQ(per_test["uni"], run_->find_test("uni")->series.rows());
  EXPECT_EQ(per_test["d2_nu0.700"], 1u);
  EXPECT_EQ(per_test["d3_nu0.700"], 1u);
  EXPECT_EQ(per_test.count("d2_nu0.740"), 0u);
  EXPECT_EQ(per_test.count("prepare"), 0u);
}

// A parameter file far from the defaults that made the data (every isotropic coefficient moved,
// a linear s_max, other rates): the model curves of figures 2, 3 and 4a and the agreement
// figures are those of the file, not of the defaults (a report that ignored its parameters and
// drew the defaults, which equal the paper's curves, would pass with the default parameters).
TEST_F(SyntheticReport, ModelCurvesAndAgreementFollowTheParameters) {
  const std::string text =
      "schema_version = 1\n[isotropic]\nC0 = { value = 6.0, fixed = true }\nC1 = 7.0\n"
      "alpha = 0.62\nnu_c = 0.658\nphi_c = 0.2\nphi_v = 10.0\np0 = 0.05\ngamma_p = 0.05\n"
      "[anisotropy.beta_s]\nform = \"constant\"\na = 25.0\n"
      "[anisotropy.s_max]\nform = \"linear\"\na = 0.3\nb = 0.5\n"
      "[anisotropy.beta_F]\nform = \"constant\"\na = 20.0\n"
      "[anisotropy.F_max]\nform = \"constant\"\na = 0.08\n"
      "[calibration.provenance]\nrecords_sha256 = \"abc123\"\n";
  const dc::ModelParameters file = rp::parse_parameter_text(text, "other.toml");
  const auto c = file.coefficients();
  const auto defaults = dc::ModelParameters().coefficients();
  ASSERT_NE(c.iso.nu_c, defaults.iso.nu_c);
  rp::ReportOptions o;
  o.output_dir = scratch("other_parameters").string();
  o.width = kWidth;
  o.height = kHeight;
  o.png = false;
  const rp::ReportSummary sum =
      rp::write_report(*run_, "synthetic.h5", file, text, o, "other.toml");
  const fs::path dir = o.output_dir;
  // Figures 2 and 3: the file's laws at every nu of the model curve, where the paper's differ.
  for (const auto& [csv, q] : std::vector<std::pair<std::string, std::string>>{
           {"fig2_cstar_nu_model.csv", "C_star"}, {"fig3_pstar_nu_model.csv", "p_star"}}) {
    const CsvTable m = read_csv(dir / csv);
    const int nu = m.col("nu"), model = m.col(q + "_model"), paper = m.col(q + "_paper");
    ASSERT_GE(nu, 0) << csv;
    ASSERT_GE(model, 0) << csv;
    ASSERT_GE(paper, 0) << csv;
    int checked = 0, apart = 0;
    for (const auto& r : m.rows) {
      const double v = std::strtod(r[nu].c_str(), nullptr);
      const double y = std::strtod(r[model].c_str(), nullptr);
      if (!std::isfinite(y)) continue;
      const auto st = dc::evaluate_isotropic(v, c.iso);
      EXPECT_DOUBLE_EQ(y, q == "p_star" ? st.p_star : st.C_star) << csv << " nu " << v;
      const double p = std::strtod(r[paper].c_str(), nullptr);
      if (std::abs(y - p) > 0.01 * std::abs(p)) ++apart;
      ++checked;
    }
    EXPECT_GT(checked, 100) << csv;
    EXPECT_GT(apart, checked / 2) << csv << ": the file's curve should differ from the paper's";
  }
  // Figure 4a (D2): the driver's curve from the first shear state is the closed form of the
  // saturation law with the file's beta_s and s_max at that nu (exact at constant volume), and the
  // agreement figure is the rms distance of the data from that closed form.
  const CsvTable data = read_csv(dir / "fig4a_s_d2.csv");
  const CsvTable model = read_csv(dir / "fig4a_s_d2_model.csv");
  const int dt = data.col("test"), dnu = data.col("nu"), de = data.col("eps_dev"),
            dy = data.col("s_signed");
  const int mt = model.col("test"), me = model.col("eps_dev"), my = model.col("s_signed_model");
  ASSERT_TRUE(dt >= 0 && dnu >= 0 && de >= 0 && dy >= 0 && mt >= 0 && me >= 0 && my >= 0);
  std::vector<std::vector<std::string>> rows;
  for (const auto& r : data.rows)
    if (r[dt] == "d2_nu0.700") rows.push_back(r);
  ASSERT_GT(rows.size(), 10u);
  const double nu0 = std::strtod(rows.front()[dnu].c_str(), nullptr);
  const double e0 = std::strtod(rows.front()[de].c_str(), nullptr);
  const double y0 = std::strtod(rows.front()[dy].c_str(), nullptr);
  const double x = dc::reduced_volume_fraction(nu0, c.iso.nu_c);
  const double beta = dc::evaluate_form(c.aniso.beta_s, x);
  const double s_max = dc::evaluate_form(c.aniso.s_max, x);
  EXPECT_NEAR(beta, 25.0, 0.0);
  EXPECT_NEAR(s_max, 0.3 + 0.5 * x, 1e-15);
  auto law = [&](double e) { return dc::saturation_closed_form(e - e0, y0, beta, s_max); };
  int on_curve = 0;
  for (const auto& r : model.rows) {
    if (r[mt] != "d2_nu0.700") continue;
    const double e = std::strtod(r[me].c_str(), nullptr);
    EXPECT_NEAR(std::strtod(r[my].c_str(), nullptr), law(e), 1e-9) << "eps_dev " << e;
    ++on_curve;
  }
  EXPECT_GT(on_curve, 10);
  double sum2 = 0.0;
  for (const auto& r : rows) {
    const double d = law(std::strtod(r[de].c_str(), nullptr)) - std::strtod(r[dy].c_str(), nullptr);
    sum2 += d * d;
  }
  const double rms = std::sqrt(sum2 / static_cast<double>(rows.size()));
  bool saw_d2 = false;
  for (const auto& a : sum.agreement) {
    EXPECT_TRUE(a.quantity == "s" || a.quantity == "F") << a.quantity;  // no second p* figure
    if (a.quantity != "s" || a.set != "d2_nu0.700") continue;
    saw_d2 = true;
    EXPECT_EQ(a.points, static_cast<int>(rows.size()));
    EXPECT_NEAR(a.rms_absolute, rms, 1e-12 * rms);
  }
  EXPECT_TRUE(saw_d2);
  // The data follow the defaults (s_max = 0.25, beta_s = 15, 0.005 of scatter): the fixture's
  // report, with the defaults, agrees to 0.02; the file's s_max is 0.3 + 0.5 x, above by more.
  for (const auto& a : summary_->agreement) {
    if (a.quantity == "s" && a.set == "d2_nu0.700") {
      EXPECT_LT(a.rms_absolute, 0.02);
    }
  }
  EXPECT_GT(rms, 0.04);
}

// The error figures of C*, phi_r and p* are the calibration's, read from the parameter file's
// quality table, with its names; `demcal fit` prints the same line.
TEST_F(SyntheticReport, QualityFiguresAreThoseOfTheParameterFile) {
  ASSERT_EQ(summary_->quality.size(), 2u);
  const rp::QualityRow& iso = summary_->quality[1];
  EXPECT_EQ(iso.block, "isotropic");
  EXPECT_EQ(iso.mode, "iso");
  EXPECT_EQ(iso.quantity, "p_star");
  EXPECT_EQ(iso.role, "fit");
  EXPECT_EQ(iso.points, 141);
  EXPECT_EQ(iso.max_relative_error, 0.325);
  EXPECT_EQ(summary_->quality[0].max_relative_error, 0.0375);
  const std::string text = summary_->full_report();
  EXPECT_NE(text.find("isotropic iso p_star fit: 141, 0.004, 0.325, 0.998"), std::string::npos)
      << text;
  EXPECT_EQ(text.find("uni C_star"), std::string::npos) << text;  // p* lines only
  const std::string html = page_html();
  EXPECT_NE(html.find("<th>max_relative_error</th>"), std::string::npos);
  EXPECT_NE(html.find(">0.325<"), std::string::npos);
}

// The replica spread of the parameter file stands next to the standard errors.
TEST_F(SyntheticReport, ParameterTableShowsTheReplicaSpread) {
  const std::string html = page_html();
  EXPECT_NE(html.find("<th>replica mean</th><th>replica std. dev.</th><th>n</th>"),
            std::string::npos);
  const std::size_t row = html.find("<tr><td><code>C1</code>");
  ASSERT_NE(row, std::string::npos);
  const std::string line = html.substr(row, html.find("</tr>", row) - row);
  EXPECT_NE(line.find(">0.25<"), std::string::npos) << line;   // std. error
  EXPECT_NE(line.find(">8.25<"), std::string::npos) << line;   // replica mean
  EXPECT_NE(line.find(">0.354<"), std::string::npos) << line;  // replica std. dev.
  EXPECT_NE(line.find(">2</td>"), std::string::npos) << line;  // n
}

// The diagnostics table marks values above the records' thresholds; --max-inertial-number and
// --max-kinetic-ratio override them; records without thresholds get those of `demcal fit`.
TEST(ReportThresholds, RecordsThresholdsAreTheDefault) {
  auto report = [](const RunRecord& run, const rp::ReportOptions& base, const char* name) {
    rp::ReportOptions o = base;
    o.output_dir = scratch(name).string();
    o.png = false;
    const rp::ReportSummary s = rp::write_report(run, "run.h5", dc::ModelParameters(), "", o);
    return std::pair{s, read_file(fs::path(o.output_dir) / "index.html")};
  };
  RunRecord run = synthetic_run();  // inertial numbers 1e-4, E_kin/E_el 1e-3
  run.quasi_static = demcal::records::QuasiStaticThresholds{5e-5, 1e-2, 1e-4};
  const rp::ReportOptions none;
  auto [recorded, html] = report(run, none, "thresholds_records");
  EXPECT_EQ(recorded.thresholds.max_inertial_number, 5e-5);
  EXPECT_EQ(recorded.thresholds.max_inertial_number_source, "records");
  EXPECT_EQ(recorded.thresholds.max_kinetic_ratio, 1e-2);
  EXPECT_NE(html.find("<td class=\"num bad\">"), std::string::npos);

  rp::ReportOptions given;
  given.max_inertial_number = 1e-3;
  auto [overridden, html2] = report(run, given, "thresholds_given");
  EXPECT_EQ(overridden.thresholds.max_inertial_number, 1e-3);
  EXPECT_EQ(overridden.thresholds.max_inertial_number_source, "command line");
  EXPECT_EQ(html2.find("<td class=\"num bad\">"), std::string::npos);

  run.quasi_static.reset();
  run.quasi_static = std::nullopt;
  auto [older, html3] = report(run, none, "thresholds_older");
  EXPECT_EQ(older.thresholds.max_inertial_number, 1e-2);
  EXPECT_EQ(older.thresholds.max_kinetic_ratio, 1e-2);
  EXPECT_EQ(older.thresholds.max_inertial_number_source,
            "default (the records carry no thresholds)");
  EXPECT_EQ(older.quality.size(), 0u);
  EXPECT_NE(html3.find("has no quality table"), std::string::npos);
}

// A parameter file fitted on other records (its provenance's SHA-256) is warned about.
TEST(ReportProvenance, QualityOfOtherRecordsIsWarnedAbout) {
  const std::string text =
      dc::ModelParameters().to_toml() + "\n[calibration.provenance]\nrecords_sha256 = \"abc123\"\n";
  for (const std::string sha : {"abc123", "def456"}) {
    rp::ReportOptions o;
    o.output_dir = scratch("provenance_" + sha).string();
    o.png = false;
    o.records_sha256 = sha;
    const rp::ReportSummary s =
        rp::write_report(synthetic_run(), "run.h5", dc::ModelParameters(), text, o);
    const bool warned = std::any_of(s.warnings.begin(), s.warnings.end(), [](const auto& w) {
      return w.find("fitted on other records (SHA-256 abc123") != std::string::npos;
    });
    EXPECT_EQ(warned, sha != "abc123") << sha;
  }
}

// ---- failures ----------------------------------------------------------------------------

TEST(ReportErrors, MissingGnuplotIsAClearErrorAndWritesNoPage) {
  const RunRecord run = synthetic_run();
  rp::ReportOptions o;
  o.output_dir = scratch("no_gnuplot").string();
  o.gnuplot = "/nonexistent/bin/gnuplot";
  try {
    rp::write_report(run, "run.h5", dc::ModelParameters(), "", o);
    FAIL() << "no error";
  } catch (const rp::ReportError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("gnuplot not found"), std::string::npos) << what;
    EXPECT_NE(what.find("/nonexistent/bin/gnuplot"), std::string::npos) << what;
  }
  // Nothing is written, not even the folder.
  EXPECT_FALSE(fs::exists(o.output_dir));

  o.gnuplot = "no-such-gnuplot-demcal";
  o.output_dir = scratch("no_gnuplot_on_path").string();
  try {
    rp::write_report(run, "run.h5", dc::ModelParameters(), "", o);
    FAIL() << "no error";
  } catch (const rp::ReportError& e) {
    EXPECT_NE(std::string(e.what()).find("no executable 'no-such-gnuplot-demcal' on PATH"),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(o.output_dir));
}

TEST(ReportErrors, InvalidOptionsAreRefused) {
  rp::ReportOptions o;
  std::string error;
  EXPECT_FALSE(o.is_valid(&error));  // no output folder
  o.output_dir = "x";
  EXPECT_TRUE(o.is_valid(&error)) << error;
  o.width = 10;
  EXPECT_FALSE(o.is_valid(&error));
  EXPECT_NE(error.find("width"), std::string::npos);
  o.width = 800;
  o.png = o.svg = false;
  EXPECT_FALSE(o.is_valid(&error));
  EXPECT_THROW(rp::write_report(synthetic_run(), "r", dc::ModelParameters(), "", o),
               std::invalid_argument);
}

TEST(ParameterText, ExtraTablesAreSetAsideAndModelErrorsStillReported) {
  dc::ModelParameters p;
  p.set_value("alpha", 0.61);
  const std::string text = p.to_toml() + "\n[calibration]\nfitted_modes = [\"iso\"]\n";
  EXPECT_EQ(rp::parse_parameter_text(text, "p.toml").value("alpha"), 0.61);
  EXPECT_EQ(rp::parse_parameter_text(p.to_toml()).value("alpha"), 0.61);
  EXPECT_THROW(rp::parse_parameter_text("[calibration]\nx = 1\n"), dc::ParameterError);
  EXPECT_THROW(rp::parse_parameter_text("not = [toml"), dc::ParameterError);
  EXPECT_DOUBLE_EQ(rp::paper_value("C1"), 8.164);
  EXPECT_TRUE(std::isnan(rp::paper_value("phi_c")));
}

TEST(ReportData, FiguresWithoutDataAreSkippedWithAReason) {
  RunRecord run = synthetic_run();
  std::erase_if(run.tests,
                [](const TestRecord& t) { return t.mode == Mode::kD3 || t.mode == Mode::kUni; });
  rp::ReportOptions o;
  o.output_dir = scratch("no_d3").string();
  o.width = 400;
  o.height = 300;
  o.svg = false;
  const rp::ReportSummary s = rp::write_report(run, "run.h5", dc::ModelParameters(), "", o);
  EXPECT_EQ(s.figures.size(), 6u);
  ASSERT_EQ(s.skipped_figures.size(), 3u);
  EXPECT_NE(s.skipped_figures[0].find("figure 4b"), std::string::npos) << s.skipped_figures[0];
  EXPECT_NE(s.skipped_figures[2].find("figure 6"), std::string::npos) << s.skipped_figures[2];
  for (const auto& f : s.figures) {
    EXPECT_TRUE(f.svg.empty());
    EXPECT_FALSE(fs::exists(fs::path(o.output_dir) / (f.id + ".svg")));
    EXPECT_TRUE(is_png(fs::path(o.output_dir) / f.png, 400, 300));
  }
  EXPECT_NE(read_file(s.index_html).find("Not drawn: figure 4b"), std::string::npos);
}

// ---- records as untrusted input, the all-or-nothing folder, non-finite data ---------------

// A gnuplot that answers the probe (two arguments: -e and the probe) with the real one and runs
// the shell commands `on_script` for a script (arguments -e SETTINGS SCRIPT).
fs::path fake_gnuplot(const std::string& name, const std::string& on_script) {
  const fs::path fake = scratch(name + ".sh");
  {
    std::ofstream f(fake);
    f << "#!/bin/sh\nif [ $# -eq 2 ]; then exec gnuplot \"$@\"; fi\n" << on_script << "\n";
  }
  fs::permissions(fake, fs::perms::owner_all);
  return fake;
}

// The names in folder `dir`, sorted ("." entries included).
std::vector<std::string> listing(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// The staging folders of report folder `dir` in its parent (".NAME.tmp-...").
std::vector<std::string> staging_folders(const fs::path& dir) {
  std::vector<std::string> found;
  const std::string prefix = "." + dir.filename().string() + ".tmp-";
  for (const auto& name : listing(dir.parent_path())) {
    if (name.starts_with(prefix)) found.push_back(name);
  }
  return found;
}

// The tests of synthetic_run() up to ISO: figures 1 to 3 only, for quick reports.
RunRecord small_run() {
  RunRecord run = synthetic_run();
  std::erase_if(run.tests, [](const TestRecord& t) {
    return t.mode != Mode::kPrepare && t.mode != Mode::kIso;
  });
  return run;
}

rp::ReportOptions quick_options(const fs::path& dir) {
  rp::ReportOptions o;
  o.output_dir = dir.string();
  o.width = 400;
  o.height = 300;
  o.png = false;
  return o;
}

TestRecord& test_named(RunRecord& run, const std::string& name) {
  for (auto& t : run.tests) {
    if (t.name == name) return t;
  }
  throw std::runtime_error("no test " + name);
}

// The text of every gnuplot script in `dir`.
std::string all_scripts(const fs::path& dir) {
  std::string all;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() == ".gp") all += read_file(e.path());
  }
  return all;
}

// Figure 7: records whose p* is eq. 4 at a known nu_c path give that path back as the measured
// jamming density, and the evolving law's closed form (docs/theory.md, "Evolution of the jamming
// density") as the model: ISO compresses from nu_c toward nu_c_compression at rate beta_v per
// unit |eps_v|, D2 shears at constant volume from its start value toward the shear target at
// rate beta_d per unit eps_dev.
TEST(ReportJamming, Figure7GivesBackTheJammingDensityPathOfTheRecords) {
  dc::ModelParameters params;
  // nu_c_compression, nu_c_decompression, beta_v, beta_d, nu_c_shear, delta_shear, k_shear
  params.set_jamming_law(dc::JammingLaw::kEvolving,
                         std::vector<double>{0.655, 0.668, 12.0, 9.0, 0.662, 0.008, 20.0});
  // The law survives the report's reading of a calibrated file (extra tables set aside).
  EXPECT_EQ(rp::parse_parameter_text(params.to_toml() + "\n[calibration]\nstatus = \"ok\"\n")
                .jamming_law(),
            dc::JammingLaw::kEvolving);
  const auto c = params.coefficients();
  auto p_star = [&c](double nu, double nu_c) {
    dc::IsotropicCoefficients<double> k = c.iso;
    k.nu_c = nu_c;
    return dc::pressure(nu, k);
  };
  std::map<std::pair<std::string, int>, double> truth;  // (test, row) -> nu_c
  std::map<std::pair<std::string, int>, double> path_truth;
  RunRecord run = synthetic_run();
  std::erase_if(run.tests, [](const TestRecord& t) { return t.mode != Mode::kPrepare; });
  std::vector<Row> iso;
  const double nu_first = 0.675;
  for (int k = 0; k <= 20; ++k) {
    const double nu = nu_first * std::exp(0.005 * k);
    const double e = std::log(nu / nu_first);  // |eps_v| from the start
    const double nu_c = c.jamming.nu_c_compression +
                        (c.iso.nu_c - c.jamming.nu_c_compression) * std::exp(-12.0 * e);
    truth[{"iso", k}] = nu_c;
    path_truth[{"iso", k}] = e;
    iso.push_back({0.1 + 0.01 * k, 0, nu, 0.0, p_star(nu, nu_c), 6.5, 0, 0, 1e-4, 1e-3});
  }
  run.tests.push_back(make_test("iso", Mode::kIso, {1, 1, 1}, "", iso));
  std::vector<Row> d2;
  const double nu0 = 0.70, start = 0.664;
  const double target = dc::jamming_shear_target(nu0, c.jamming);
  for (int k = 0; k <= 25; ++k) {
    const double e = 0.004 * k;
    const double nu_c = target + (start - target) * std::exp(-9.0 * e);
    truth[{"d2", k}] = nu_c;
    path_truth[{"d2", k}] = e;
    d2.push_back({0.4 + 0.01 * k, 1, nu0, e, p_star(nu0, nu_c), 6.5, 0, 0, 1e-4, 1e-3});
  }
  run.tests.push_back(make_test("d2", Mode::kD2, {-1, 0, 1}, "", d2));
  rp::ReportOptions o = quick_options(scratch("jamming"));
  const rp::ReportSummary s = rp::write_report(run, "run.h5", params, "", o);
  EXPECT_NE(std::find_if(s.figures.begin(), s.figures.end(),
                         [](const rp::FigureInfo& f) { return f.id == "fig7_jamming_density"; }),
            s.figures.end());
  EXPECT_NE(read_file(s.index_html).find("fig7_jamming_density.svg"), std::string::npos);
  for (const std::string file : {"fig7_jamming_density.csv", "fig7_jamming_density_model.csv"}) {
    const CsvTable t = read_csv(fs::path(o.output_dir) / file);
    const int test = t.col("test"), row = t.col("row"), path = t.col("strain_path");
    const int nu_c = t.col(file.find("model") != std::string::npos ? "nu_c_model" : "nu_c");
    ASSERT_GE(test, 0);
    ASSERT_GE(row, 0);
    ASSERT_GE(path, 0);
    ASSERT_GE(nu_c, 0);
    std::set<std::pair<std::string, int>> seen;
    for (const auto& r : t.rows) {
      const std::pair<std::string, int> key{r[test], std::atoi(r[row].c_str())};
      ASSERT_EQ(truth.count(key), 1u) << file << ": " << key.first << " " << key.second;
      EXPECT_NEAR(std::strtod(r[nu_c].c_str(), nullptr), truth[key], 1e-12) << file;
      EXPECT_NEAR(std::strtod(r[path].c_str(), nullptr), path_truth[key], 1e-12) << file;
      seen.insert(key);
    }
    EXPECT_EQ(seen.size(), truth.size()) << file;
  }
  // Without an evolving law the model is nu_c throughout.
  o.output_dir = scratch("jamming_constant").string();
  rp::write_report(run, "run.h5", dc::ModelParameters(), "", o);
  const CsvTable m = read_csv(fs::path(o.output_dir) / "fig7_jamming_density_model.csv");
  ASSERT_FALSE(m.rows.empty());
  for (const auto& r : m.rows) {
    EXPECT_EQ(std::strtod(r[m.col("nu_c_model")].c_str(), nullptr), c.iso.nu_c);
  }
}

// Figure 6's band: the propagated standard deviation of p* against the closed form of eq. 4
// (docs/theory.md) at one state, with free C1, alpha (correlated in the file) and p0 (not in the
// file's correlation matrix: uncorrelated), and with no correlation matrix at all (diagonal).
TEST(ReportBand, Figure6BandIsThePropagatedStandardErrorOfPStar) {
  dc::ModelParameters params;
  for (const std::string_view n : dc::isotropic_parameter_names()) params.at(n).fixed = true;
  const std::map<std::string, double> se = {{"C1", 0.2}, {"alpha", 0.01}, {"p0", 0.001}};
  for (const auto& [n, s] : se) {
    params.at(n).fixed = false;
    params.at(n).std_error = s;
  }
  const double rho = -0.75;
  const std::string corr =
      "\n[calibration.isotropic.correlation]\nnames = [\"C1\", \"alpha\"]\n"
      "matrix = [[1.0, -0.75], [-0.75, 1.0]]\n";
  const auto c = params.coefficients().iso;
  // Eq. 4 with C = C*(1 - phi_r) and its derivatives in C1, alpha and p0.
  struct Eq4 {
    double p, d_C1, d_alpha, d_p0;
  };
  auto eq4 = [&c](double nu) {
    const double x = nu / c.nu_c - 1.0, e = std::log(nu / c.nu_c);
    const double phi_r = c.phi_c * std::exp(-c.phi_v * x);
    const double g = c.p0 * nu / c.nu_c * e * (1.0 - c.gamma_p * e) * (1.0 - phi_r);
    const double xa = std::pow(x, c.alpha);
    const double p = g * (c.C0 + c.C1 * xa);
    return Eq4{p, g * xa, g * c.C1 * xa * std::log(x), p / c.p0};
  };
  const RunRecord run = synthetic_run();
  for (const bool with_corr : {true, false}) {
    rp::ReportOptions o = quick_options(scratch(with_corr ? "band" : "band_diagonal"));
    const rp::ReportSummary s =
        rp::write_report(run, "run.h5", params, params.to_toml() + (with_corr ? corr : ""), o);
    const auto fig = std::find_if(s.figures.begin(), s.figures.end(), [](const rp::FigureInfo& f) {
      return f.id == "fig6_uni_prediction";
    });
    ASSERT_NE(fig, s.figures.end());
    if (with_corr) {
      EXPECT_NE(fig->caption.find("does not cover p0"), std::string::npos) << fig->caption;
    } else {
      EXPECT_NE(fig->caption.find("no correlation matrix"), std::string::npos) << fig->caption;
    }
    const CsvTable m = read_csv(fs::path(o.output_dir) / "fig6_uni_prediction_model.csv");
    const int nu_col = m.col("nu"), p_col = m.col("p_star"), lo = m.col("p_star_lo"),
              hi = m.col("p_star_hi"), seg = m.col("segment");
    ASSERT_TRUE(nu_col >= 0 && p_col >= 0 && lo >= 0 && hi >= 0 && seg >= 0);
    // The loading state nearest nu = 0.72.
    const std::vector<std::string>* row = nullptr;
    for (const auto& r : m.rows) {
      if (r[seg] != "load") continue;
      const double v = std::strtod(r[nu_col].c_str(), nullptr);
      if (!row ||
          std::abs(v - 0.72) < std::abs(std::strtod((*row)[nu_col].c_str(), nullptr) - 0.72)) {
        row = &r;
      }
    }
    ASSERT_NE(row, nullptr);
    const double nu = std::strtod((*row)[nu_col].c_str(), nullptr);
    ASSERT_NEAR(nu, 0.72, 0.01);
    const Eq4 q = eq4(nu);
    EXPECT_NEAR(std::strtod((*row)[p_col].c_str(), nullptr), q.p, 1e-12 * q.p);
    const double s1 = se.at("C1") * q.d_C1, s2 = se.at("alpha") * q.d_alpha,
                 s3 = se.at("p0") * q.d_p0;
    const double sigma =
        std::sqrt(s1 * s1 + s2 * s2 + s3 * s3 + (with_corr ? 2.0 * rho * s1 * s2 : 0.0));
    const double half =
        0.5 * (std::strtod((*row)[hi].c_str(), nullptr) - std::strtod((*row)[lo].c_str(), nullptr));
    EXPECT_NEAR(half, 2.0 * sigma, 1e-6 * sigma) << (with_corr ? "correlated" : "diagonal");
  }
}

TEST(ReportRecords, HostileNamesAreRefusedBeforeAnythingRuns) {
  const fs::path marker = scratch("hostile_marker");
  fs::remove(marker);
  const std::string m = marker.string();
  // Each would have run `touch` in a double-quoted gnuplot string, broken a CSV row or a line.
  const std::vector<std::string> hostile = {"iso`touch " + m + "`",
                                            "iso\")\nsystem(\"touch " + m + "\")\n#",
                                            "iso$(touch " + m + ")",
                                            "it's",
                                            "say \"hi\"",
                                            "two\nlines",
                                            "a,b",
                                            "@macro",
                                            "",
                                            "-leading-dash"};
  const fs::path out = scratch("hostile_report");
  for (const auto& bad : hostile) {
    const std::string shown = demcal::common::printable(bad);
    // (A test's mode is a records::Mode: no string of the record can misspell it.)
    for (const std::string where : {"name", "start_state", "snapshot"}) {
      RunRecord run = small_run();
      TestRecord& iso = test_named(run, "iso");
      std::string expected;
      if (where == "name") {
        iso.name = bad;
        expected = "records: the test name '" + shown + "'";
      } else if (where == "start_state") {
        if (bad.empty()) continue;  // no start state: the test starts from a gas
        iso.start_state = bad;
        expected = "records: test 'iso': the start state name '" + shown + "'";
      } else {
        iso.snapshots.at(0).name = bad;
        expected = "records: test 'iso': the snapshot name '" + shown + "'";
      }
      try {
        rp::write_report(run, "run.h5", dc::ModelParameters(), "", quick_options(out));
        ADD_FAILURE() << where << " '" << shown << "': no error";
      } catch (const rp::ReportError& e) {
        EXPECT_NE(std::string(e.what()).find(expected), std::string::npos)
            << where << ": " << e.what();
      }
      EXPECT_FALSE(fs::exists(out)) << where << " '" << shown << "'";
    }
  }
  EXPECT_FALSE(fs::exists(marker));
}

TEST(ReportRecords, ScriptStringsAreSingleQuotedAndRefuseUnsafeCharacters) {
  namespace d = demcal::report::detail;
  EXPECT_EQ(d::quote("fig1_nu_time.csv"), "'fig1_nu_time.csv'");
  EXPECT_EQ(d::quote("ν = 0.700"), "'ν = 0.700'");
  for (const std::string bad : {"`touch x`", "a'b", "a\"b", "$(x)", "@m", "a\\b", "a;b", "a\nb"}) {
    EXPECT_THROW(d::quote(bad), std::logic_error) << demcal::common::printable(bad);
  }
  EXPECT_EQ(d::script_num(0.25), "0.25");
  EXPECT_THROW(d::script_num(kNaN), std::logic_error);
  EXPECT_THROW(d::script_num(-std::numeric_limits<double>::infinity()), std::logic_error);
  // The premise: gnuplot substitutes no backtick command inside single quotes (it does inside
  // double quotes), so a report's script could hold no command even if a string slipped through.
  const fs::path marker = scratch("single_quote_marker");
  fs::remove(marker);
  const std::string cmd = "gnuplot -e \"x = '\\`touch " + marker.string() + "\\`'\" 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_FALSE(fs::exists(marker));
}

TEST(ReportRecords, CsvCellErrorsNameTheFileAndTheTest) {
  demcal::report::detail::Csv csv("fig1_nu_time.csv", {"test", "row"});
  csv.row("iso").cell("iso").cell(0LL);
  try {
    csv.row("a,b").cell("a,b");
    FAIL() << "no error";
  } catch (const rp::ReportError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("fig1_nu_time.csv"), std::string::npos) << what;
    EXPECT_NE(what.find("line 3"), std::string::npos) << what;
    EXPECT_NE(what.find("(test 'a,b')"), std::string::npos) << what;
    EXPECT_NE(what.find("column test"), std::string::npos) << what;
  }
}

TEST(ReportRecords, UnusualValidNamesAreDrawnAndStayOutOfTheScripts) {
  RunRecord run = synthetic_run();
  const std::map<std::string, std::string> renamed = {
      {"iso", "a+b-c.d_1"}, {"uni", "_u.2"}, {"d2_nu0.700", "D2-x+y"}, {"d3_nu0.700", "9.d3"}};
  for (auto& t : run.tests) {
    if (const auto it = renamed.find(t.name); it != renamed.end()) t.name = it->second;
    if (t.start_state == "iso_nu0.700") t.start_state = "s.1+2";
    for (auto& snap : t.snapshots) {
      if (snap.name == "iso_nu0.700") snap.name = "s.1+2";
    }
  }
  const fs::path out = scratch("unusual_names");
  const rp::ReportSummary s =
      rp::write_report(run, "run.h5", dc::ModelParameters(), "", quick_options(out));
  EXPECT_EQ(s.figures.size(), 9u);
  const std::string scripts = all_scripts(out);
  ASSERT_FALSE(scripts.empty());
  const std::string marks = read_file(out / "fig1_nu_time_marks.csv");
  const std::string fig1 = read_file(out / "fig1_nu_time.svg");
  const std::string html = read_file(out / "index.html");
  for (const auto& [from, name] : renamed) {
    EXPECT_EQ(scripts.find(name), std::string::npos) << name;
    EXPECT_NE(marks.find("test_label," + name + ","), std::string::npos) << name;
    EXPECT_NE(fig1.find(">" + name + "<"), std::string::npos) << name;  // the label, drawn
    EXPECT_NE(html.find(name), std::string::npos) << name;
  }
  EXPECT_NE(marks.find("start_state,s.1+2,a+b-c.d_1,"), std::string::npos) << marks;
  // Tests are selected by their position in the records.
  EXPECT_NE(scripts.find("column('test_index') == 3"), std::string::npos);
  const CsvTable t = read_csv(out / "fig4a_s_d2.csv");
  ASSERT_GE(t.col("test_index"), 0);
  ASSERT_FALSE(t.rows.empty());
  EXPECT_EQ(t.rows[0][static_cast<std::size_t>(t.col("test"))], "D2-x+y");
  EXPECT_EQ(t.rows[0][static_cast<std::size_t>(t.col("test_index"))], "3");
}

TEST(ReportFolder, AFailedRenderLeavesAnExistingFolderUntouched) {
  const fs::path cwd_log = scratch("failing_cwd.log");
  const fs::path fake =
      fake_gnuplot("failing_gnuplot", "pwd > " + cwd_log.string() +
                                          "\necho 'line 3: boom from fake gnuplot' >&2\nexit 1");
  const fs::path out = scratch("failing_existing");
  fs::create_directories(out);
  std::ofstream(out / "index.html") << "the old page\n";
  std::ofstream(out / "fig1_nu_time.csv") << "old data\n";
  const auto before = listing(out);
  rp::ReportOptions o = quick_options(out);
  o.gnuplot = fake.string();
  o.jobs = 1;
  try {
    rp::write_report(small_run(), "run.h5", dc::ModelParameters(), "", o);
    FAIL() << "no error";
  } catch (const rp::ReportError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("gnuplot failed on " + (out / "fig1_nu_time.gp").string()),
              std::string::npos)
        << what;
    EXPECT_NE(what.find("boom from fake gnuplot"), std::string::npos) << what;
    EXPECT_NE(what.find("the report folder " + out.string() + " is left as it was"),
              std::string::npos)
        << what;
  }
  EXPECT_EQ(listing(out), before);
  EXPECT_EQ(read_file(out / "index.html"), "the old page\n");
  EXPECT_EQ(read_file(out / "fig1_nu_time.csv"), "old data\n");
  EXPECT_TRUE(staging_folders(out).empty());
  // gnuplot ran in the staging folder beside the report folder.
  std::string cwd = read_file(cwd_log);
  while (!cwd.empty() && cwd.back() == '\n') cwd.pop_back();
  EXPECT_EQ(fs::path(cwd).parent_path(), fs::canonical(out.parent_path()));
  EXPECT_EQ(fs::path(cwd).filename().string(), ".failing_existing.tmp-" + std::to_string(getpid()));

  // Without a folder before, none after.
  const fs::path fresh = scratch("failing_fresh");
  o.output_dir = fresh.string();
  try {
    rp::write_report(small_run(), "run.h5", dc::ModelParameters(), "", o);
    FAIL() << "no error";
  } catch (const rp::ReportError& e) {
    EXPECT_NE(std::string(e.what()).find("no report folder " + fresh.string() + " was created"),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(fresh));
  EXPECT_TRUE(staging_folders(fresh).empty());
}

TEST(ReportFolder, MissingOrIncompleteFiguresAreNamedWithTheCause) {
  // gnuplot exits 0 but writes nothing: the message says what it printed.
  rp::ReportOptions o = quick_options(scratch("no_figure"));
  o.gnuplot =
      fake_gnuplot("silent_gnuplot", "echo 'cannot open file; output not changed'").string();
  try {
    rp::write_report(small_run(), "run.h5", dc::ModelParameters(), "", o);
    FAIL() << "no error";
  } catch (const rp::ReportError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("gnuplot wrote no fig"), std::string::npos) << what;
    EXPECT_NE(what.find("gnuplot printed: cannot open file; output not changed"), std::string::npos)
        << what;
  }
  EXPECT_FALSE(fs::exists(o.output_dir));
  // A truncated SVG, as a full disk leaves it.
  o.gnuplot =
      fake_gnuplot("truncating_gnuplot", "s=$3; printf '<svg width' > \"${s%.gp}.svg\"").string();
  try {
    rp::write_report(small_run(), "run.h5", dc::ModelParameters(), "", o);
    FAIL() << "no error";
  } catch (const rp::ReportError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("gnuplot wrote an incomplete fig"), std::string::npos) << what;
    EXPECT_NE(what.find(".svg (10 bytes, without the end of an SVG document)"), std::string::npos)
        << what;
  }
  EXPECT_FALSE(fs::exists(o.output_dir));
}

TEST(ReportFolder, WriteErrorsGiveTheSystemsReason) {
  // A child process whose files may not grow (RLIMIT_FSIZE 0, like a full disk) reports through
  // a pipe: the report's own writes, and the probe write behind "gnuplot wrote no ...", name the
  // system's reason.
  const fs::path out = scratch("fsize_report");
  const fs::path probe_dir = scratch("fsize_probe");
  fs::create_directories(probe_dir);
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    close(fds[0]);
    signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{0, 0};
    setrlimit(RLIMIT_FSIZE, &limit);
    std::string text = demcal::report::detail::why_not_writable(probe_dir) + "\n";
    try {
      rp::write_report(small_run(), "run.h5", dc::ModelParameters(), "", quick_options(out));
      text += "no error";
    } catch (const std::exception& e) {
      text += e.what();
    }
    (void)!write(fds[1], text.data(), text.size());
    _exit(0);
  }
  close(fds[1]);
  std::string text;
  char buf[4096];
  for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) > 0;)
    text.append(buf, static_cast<std::size_t>(n));
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  const std::string probe = text.substr(0, text.find('\n'));
  const std::string report = text.substr(text.find('\n') + 1);
  EXPECT_EQ(probe.rfind("writing in " + probe_dir.string() + " fails: File too large (", 0), 0u)
      << probe;
  EXPECT_NE(probe.find(" free)"), std::string::npos) << probe;
  EXPECT_NE(report.find("cannot write "), std::string::npos) << report;
  EXPECT_NE(report.find(".csv: File too large; no report folder " + out.string() + " was created"),
            std::string::npos)
      << report;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(staging_folders(out).empty());
  EXPECT_TRUE(fs::is_empty(probe_dir));
}

// A process id that no process has: a child's, after it was reaped.
long dead_pid() {
  const pid_t pid = fork();
  if (pid == 0) _exit(0);
  waitpid(pid, nullptr, 0);
  return pid;
}

TEST(ReportFolder, ASuccessfulReportReplacesTheFolderWhole) {
  const fs::path out = scratch("replaced");
  fs::create_directories(out);
  std::ofstream(out / "index.html") << "the old page\n";
  std::ofstream(out / "stale.txt") << "from an older report\n";
  std::ofstream(out / ".tmp.fig1_nu_time.png") << "left by an older version\n";
  // The staging folders of a killed run (removed) and of a live process (kept).
  const fs::path dead = out.parent_path() / (".replaced.tmp-" + std::to_string(dead_pid()));
  const fs::path live = out.parent_path() / ".replaced.tmp-1";
  fs::create_directories(dead);
  fs::create_directories(live);
  std::ofstream(dead / "index.html") << "half a report\n";
  rp::ReportOptions o = quick_options(out);
  o.output_dir = out.string() + "/";  // a trailing slash names the same folder
  const rp::ReportSummary s = rp::write_report(small_run(), "run.h5", dc::ModelParameters(), "", o);
  EXPECT_EQ(fs::path(s.index_html), out / "index.html");
  EXPECT_EQ(read_file(out / "index.html").rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_FALSE(fs::exists(out / "stale.txt"));
  EXPECT_FALSE(fs::exists(out / ".tmp.fig1_nu_time.png"));
  std::vector<std::string> expected = {"index.html"};
  for (const auto& f : s.figures) {
    expected.push_back(f.script);
    expected.push_back(f.svg);
    for (const auto& c : f.csv) expected.push_back(c);
  }
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(listing(out), expected);
  EXPECT_FALSE(fs::exists(dead));
  EXPECT_TRUE(fs::exists(live));
  fs::remove_all(live);
  EXPECT_TRUE(staging_folders(out).empty());
}

TEST(ReportFolder, ALinkedFolderIsReplacedBehindItsLink) {
  const fs::path target = scratch("link_target");
  const fs::path link = scratch("link_to_report");
  fs::create_directories(target);
  std::ofstream(target / "index.html") << "the old page\n";
  fs::remove(link);
  fs::create_directory_symlink(target, link);
  rp::write_report(small_run(), "run.h5", dc::ModelParameters(), "", quick_options(link));
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(fs::read_symlink(link), target);
  EXPECT_EQ(read_file(target / "index.html").rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_TRUE(staging_folders(target).empty());
}

TEST(ReportFolder, FoldersThatCannotBeSwappedAreRefused) {
  auto refused = [](const std::string& dir, const std::string& expected) {
    try {
      rp::write_report(small_run(), "run.h5", dc::ModelParameters(), "", quick_options(dir));
      ADD_FAILURE() << dir << ": no error";
    } catch (const rp::ReportError& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << dir << ": " << e.what();
    }
  };
  const std::string own_name = "the folder must be given by its own name";
  refused(".", own_name);
  refused("./", own_name);
  refused("..", own_name);
  refused("/", own_name);
  refused(scratch("x").string() + "/..", own_name);
  const fs::path file = scratch("a_file");
  std::ofstream(file) << "not a folder\n";
  refused(file.string(), "it exists and is not a folder");
  EXPECT_EQ(read_file(file), "not a folder\n");
  const fs::path dangling = scratch("dangling_link");
  fs::remove(dangling);
  fs::create_directory_symlink(scratch("no_such_folder"), dangling);
  refused(dangling.string(), "symbolic link to a folder that does not exist");
  // The folder holding the current directory would be removed with the old report.
  const fs::path holder = scratch("holds_cwd");
  fs::create_directories(holder / "inner");
  const fs::path cwd = fs::current_path();
  fs::current_path(holder / "inner");
  refused(holder.string(), "it holds the current directory");
  fs::current_path(cwd);
  EXPECT_TRUE(fs::exists(holder / "inner"));
}

TEST(ReportData, NonFiniteRowsAreLeftOutWithOneWarningPerTestAndColumn) {
  RunRecord run = small_run();
  TestRecord& iso = test_named(run, "iso");
  // Columns cannot be written through the table's interface: rebuild it with the bad values.
  demcal::records::SeriesTable table;
  for (auto col : iso.series.columns()) {
    if (col.name == "time") {
      for (const std::size_t k : {17, 18, 40}) col.values[k] = kNaN;
    }
    if (col.name == "p_star") col.values[5] = std::numeric_limits<double>::infinity();
    table.add_series(col);
  }
  iso.series = table;
  const fs::path out = scratch("non_finite");
  const rp::ReportSummary s =
      rp::write_report(run, "run.h5", dc::ModelParameters(), "", quick_options(out));
  const std::vector<std::string> expected = {
      "test 'iso': time is NaN at row 17 and 2 more rows; those rows are left out of the figures",
      "test 'iso': p_star is inf at row 5; that row is left out of the figures"};
  EXPECT_EQ(s.warnings, expected);
  EXPECT_EQ(s.figures.size(), 4u);  // figures 1, 2, 3 and 7
  const std::string html = read_file(out / "index.html");
  EXPECT_NE(html.find("<div class=\"warnbox\">test &#39;iso&#39;: time is NaN at row 17 and 2 "
                      "more rows; those rows are left out of the figures</div>"),
            std::string::npos);
  EXPECT_NE(s.full_report().find("  warning: " + expected[0] + "\n"), std::string::npos);
  // The rows kept carry their records' row numbers.
  const CsvTable t = read_csv(out / "fig1_nu_time.csv");
  std::set<std::string> rows;
  for (const auto& r : t.rows) {
    if (r[static_cast<std::size_t>(t.col("test"))] == "iso") {
      rows.insert(r[static_cast<std::size_t>(t.col("row"))]);
    }
  }
  EXPECT_EQ(rows.size(), iso.series.rows() - 4);
  for (const char* gone : {"5", "17", "18", "40"}) EXPECT_EQ(rows.count(gone), 0u) << gone;
  for (const char* kept : {"16", "19", "41"}) EXPECT_EQ(rows.count(kept), 1u) << kept;
  // No script holds a non-finite number.
  const std::string scripts = all_scripts(out);
  for (const char* word : {"nan", "inf"}) {
    for (std::size_t at = scripts.find(word); at != std::string::npos;
         at = scripts.find(word, at + 1)) {
      const bool inside_word =
          (at > 0 && std::isalpha(static_cast<unsigned char>(scripts[at - 1]))) ||
          std::isalpha(static_cast<unsigned char>(scripts[at + 3]));
      EXPECT_TRUE(inside_word) << "'" << word
                               << "' in a script: " << scripts.substr(at > 40 ? at - 40 : 0, 80);
    }
  }
}

// ---- `demcal report` end to end on a tiny run ----------------------------------------------

struct Result {
  int code;
  std::string output;
};

Result demcal(const std::string& args) {
  const std::string log = scratch("demcal.log").string();
  const std::string cmd = std::string(DEMCAL_EXE) + " " + args + " > " + log + " 2>&1";
  const int status = std::system(cmd.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, read_file(log)};
}

// The tiny programme shared with tests/cli (N = 250, fast rates, a few seconds).
std::string tiny_config() {
  std::ifstream f(DEMCAL_TEST_DATA_DIR "/tiny.toml");
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}
const std::string kTiny = tiny_config();

TEST(ReportCommand, ReportsATinyRunEndToEnd) {
  const fs::path config = scratch("tiny.toml");
  std::ofstream(config) << kTiny;
  const fs::path records = scratch("tiny.h5");
  Result r = demcal("simulate " + config.string() + " -o " + records.string() +
                    " --overwrite -q --threads 2");
  ASSERT_EQ(r.code, 0) << r.output;
  const fs::path params = scratch("params.toml");
  r = demcal("predict --write-defaults " + params.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const fs::path out = scratch("tiny_report");
  r = demcal("report " + records.string() + " " + params.string() + " -o " + out.string() +
             " --width 500 --height 400");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("index.html"), std::string::npos) << r.output;
  const std::string html = read_file(out / "index.html");
  ASSERT_FALSE(html.empty());
  const RunRecord run = demcal::records::read_run(records.string());
  for (const auto& t : run.tests) EXPECT_NE(html.find(t.name), std::string::npos) << t.name;
  for (const char* id : {"fig1_nu_time", "fig2_cstar_nu", "fig3_pstar_nu", "fig4a_s_d2",
                         "fig4b_s_d3", "fig5a_F_d2", "fig5b_F_d3", "fig6_uni_prediction"}) {
    EXPECT_TRUE(is_png(out / (std::string(id) + ".png"), 500, 400)) << id;
    EXPECT_TRUE(is_svg(out / (std::string(id) + ".svg"), 500, 400)) << id;
    EXPECT_NE(html.find(std::string("src=\"") + id + ".png\""), std::string::npos) << id;
  }
  // The CSV of figure 3 holds the records' nu and p* of ISO.
  const CsvTable t = read_csv(out / "fig3_pstar_nu.csv");
  const TestRecord* iso = run.find_test("iso");
  ASSERT_NE(iso, nullptr);
  std::size_t n = 0;
  for (const auto& row : t.rows) {
    if (row[static_cast<std::size_t>(t.col("test"))] != "iso") continue;
    const std::size_t k = std::stoul(row[static_cast<std::size_t>(t.col("row"))]);
    EXPECT_EQ(std::strtod(row[static_cast<std::size_t>(t.col("p_star"))].c_str(), nullptr),
              iso->series.at("p_star").values[k]);
    ++n;
  }
  EXPECT_EQ(n, iso->series.rows());

  // A missing gnuplot: exit status 1, a clear message, no page.
  const fs::path out2 = scratch("tiny_report_no_gnuplot");
  r = demcal("report " + records.string() + " " + params.string() + " -o " + out2.string() +
             " --gnuplot /nonexistent/gnuplot");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("demcal: error: gnuplot not found"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out2 / "index.html"));
}

}  // namespace
