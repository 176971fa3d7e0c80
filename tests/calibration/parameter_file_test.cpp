// The calibrated parameter file: it reads back into constitutive/ (so `demcal predict` works
// with it) and carries the standard errors, bounds, correlation matrix, quality, selection
// options and provenance.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <toml++/toml.h>

#include "demcal/calibration/calibrate.hpp"
#include "demcal/calibration/sha256.hpp"
#include "demcal/common/printable.hpp"
#include "demcal/constitutive/parameters.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "scratch_dir.hpp"
#include "synthetic.hpp"

namespace dcal = demcal::calibration;
namespace dc = demcal::constitutive;
namespace fs = std::filesystem;

TEST(ParameterFile, ReadsBackWithEveryTable) {
  const demcal::test_support::ScratchDir scratch("demcal_calibration_test");
  const fs::path& dir = scratch.path();
  const fs::path records = dir / "run.h5";
  const fs::path params = dir / "params.toml";
  demcal::records::write_run(synthetic::make_run(1e-3, 1e-3, 3), records.string());

  dcal::CalibrationOptions o;
  o.selection.branch = "decompression";
  const auto r = dcal::calibrate_file(records, o);
  dcal::write_parameter_file(r, o, params);

  // Back into constitutive/.
  const dc::ModelParameters back = dc::read_parameter_file(params);
  EXPECT_EQ(back, r.parameters);
  for (const char* name : {"C1", "alpha", "nu_c", "phi_c", "phi_v", "p0", "gamma_p"}) {
    EXPECT_TRUE(back.at(name).std_error.has_value()) << name;
    EXPECT_TRUE(back.at(name).lower && back.at(name).upper) << name;
    EXPECT_LT(*back.at(name).upper, 1e300);
  }
  EXPECT_TRUE(back.at("C0").fixed);
  EXPECT_LT(*back.at("nu_c").upper, 0.7);  // capped at the lowest selected state

  // The report.
  const toml::table doc = toml::parse_file(params.string());
  const auto cal = doc["calibration"];
  EXPECT_EQ(cal["provenance"]["records_sha256"].value_or(std::string()),
            dcal::sha256_file(records));
  EXPECT_EQ(cal["provenance"]["records_sha256"].value_or(std::string()).size(), 64u);
  EXPECT_EQ(cal["provenance"]["seed"].value_or(0), 42);
  EXPECT_EQ(cal["provenance"]["records_demcal_version"].value_or(std::string()), "synthetic");
  EXPECT_FALSE(cal["provenance"]["demcal_version"].value_or(std::string()).empty());
  EXPECT_EQ(cal["provenance"]["date"].value_or(std::string()).size(), 20u);
  EXPECT_EQ(cal["selection"]["branch"].value_or(std::string()), "decompression");
  EXPECT_EQ(cal["selection"]["modes"][0].value_or(std::string()), "iso");
  EXPECT_TRUE(cal["selection"]["max_inertial_number"].is_floating_point());
  EXPECT_EQ(cal["isotropic"]["weighting"].value_or(std::string()), "relative");
  EXPECT_TRUE(cal["isotropic"]["global_cost"].is_floating_point());
  EXPECT_TRUE(cal["isotropic"]["final_cost"].is_floating_point());
  const toml::array* names = cal["isotropic"]["correlation"]["names"].as_array();
  const toml::array* matrix = cal["isotropic"]["correlation"]["matrix"].as_array();
  ASSERT_TRUE(names && matrix);
  ASSERT_EQ(names->size(), 7u);
  ASSERT_EQ(matrix->size(), 7u);
  for (std::size_t i = 0; i < 7; ++i) {
    EXPECT_NEAR((*matrix)[i].as_array()->at(i).value_or(0.0), 1.0, 1e-9);
  }
  const toml::array* quality = cal["quality"].as_array();
  ASSERT_TRUE(quality);
  bool uni_prediction = false;
  for (const auto& q : *quality) {
    const auto& t = *q.as_table();
    uni_prediction = uni_prediction || (t["mode"].value_or(std::string()) == "uni" &&
                                        t["role"].value_or(std::string()) == "prediction");
  }
  EXPECT_TRUE(uni_prediction);
  EXPECT_GE(cal["anisotropy"]["forms_tried"].as_array()->size(), 12u);
  EXPECT_EQ(cal["anisotropy"]["tests"].as_array()->size(), 12u);
}

// A fit stopped before convergence is never written as a good one: the warning names the block
// and Ceres' termination, the file says status = "warnings" and lists it in its header comment.
TEST(ParameterFile, NonConvergenceIsAWarningInTheFile) {
  dcal::CalibrationOptions o;
  o.anisotropy.enabled = false;
  o.isotropic.solver.global.enabled = false;
  o.isotropic.solver.max_iterations = 1;
  const auto r = dcal::calibrate(synthetic::make_run(1e-3, 1e-3, 3), o);
  EXPECT_FALSE(r.report.isotropic.converged);
  std::string warning;
  for (const auto& w : r.report.warnings) {
    if (w.rfind("isotropic block: Ceres did not converge: ", 0) == 0) warning = w;
  }
  ASSERT_FALSE(warning.empty()) << "warnings: " << r.report.warnings.size();
  const std::string text = dcal::parameter_file_text(r, o);
  EXPECT_EQ(text.rfind("# WARNING: this fit has ", 0), 0u) << text.substr(0, 200);
  const toml::table doc = toml::parse(text);
  EXPECT_EQ(doc["calibration"]["status"].value_or(std::string()), "warnings");
  EXPECT_FALSE(doc["calibration"]["isotropic"]["converged"].value_or(true));
  bool listed = false;
  for (const auto& w : *doc["calibration"]["warnings"].as_array()) {
    listed = listed || w.value_or(std::string()) == warning;
  }
  EXPECT_TRUE(listed) << warning;
  // The model part still reads back (the file is usable, with its warnings).
  EXPECT_NO_THROW(static_cast<void>(dc::ModelParameters::from_toml(text, "params.toml")));
}

// Hostile strings in every string field of the parameter file: a name with ''' once ended the
// literal string toml++ wrote it in, giving invalid TOML or an extra table of the writer's choice.
namespace {

// Valid UTF-8 strings, so that each reads back as the same bytes.
std::vector<std::string> hostile_strings() {
  return {"a'''b",
          "x'''\n[evil]\nkey = '''",
          "x\"\"\"\n[evil]\nkey = \"\"\"",
          "'''",
          "\"\"\"",
          "line\nbreak",
          "cr\rreturn",
          "crlf\r\n",
          "tab\there",
          std::string("ctl\x01\x1f\x7f", 6),
          std::string("nul\0x", 5),
          "back\\slash\\",
          "[evil]",
          "[[evil]]\nx = 1",
          "q\"uote",
          "# comment",
          "k.e.y",
          "\xc3\xa9t\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80 \xe2\x80\xae",
          "\x1b[31mred"};
}

// Every field filled from s (cycling; index i of each vector-valued field a different string), so
// that the same call with benign strings gives a file of the same shape.
dcal::CalibrationResult filled(const std::vector<std::string>& s,
                               dcal::CalibrationOptions* options) {
  std::size_t k = 0;
  const auto next = [&] { return s[k++ % s.size()]; };
  const auto several = [&] { return std::vector<std::string>{next(), next(), next()}; };
  const auto fit = [&](std::size_t n) {
    dcal::FitResult f;
    for (std::size_t i = 0; i < n; ++i) {
      f.names.push_back(next());
      f.values.push_back(0.5 + static_cast<double>(i));
      f.fixed.push_back(false);
      f.std_errors.emplace_back(0.1);
    }
    f.free_names = f.names;
    f.correlation = Eigen::MatrixXd::Identity(static_cast<int>(n), static_cast<int>(n));
    f.global_used = true;
    f.global_status = next();
    f.polished_from = next();
    f.covariance_method = next();
    f.termination = next();
    f.unidentifiable = several();
    f.rank_message = next();
    f.at_bounds = several();
    return f;
  };
  dcal::SelectionOptions& so = options->selection;
  so.modes = several();
  so.branch = next();
  so.nan_policy = next();
  so.anisotropy_modes = several();
  so.stress_column = next();
  so.fabric_column = next();

  dcal::CalibrationResult r;
  for (int i = 0; i < 3; ++i) {
    r.parameters.metadata()[next()] = next();
  }
  dcal::CalibrationReport& rep = r.report;
  rep.provenance.records_path = next();
  rep.provenance.records_sha256 = next();
  rep.provenance.records_demcal_version = next();
  rep.provenance.demcal_version = next();
  rep.provenance.date = next();
  rep.selection.skipped_tests = several();
  rep.isotropic = fit(3);
  dcal::ShearFit sf;
  sf.test = next();
  sf.mode = next();
  sf.stress = fit(3);
  sf.fabric = fit(3);
  rep.shear_fits.push_back(sf);
  dcal::FormFit ff;
  ff.quantity = next();
  ff.note = next();
  ff.left_out = several();
  ff.fitted = true;
  ff.fit = fit(2);
  rep.forms.push_back(ff);
  dcal::QualityFigures q;
  q.block = next();
  q.mode = next();
  q.quantity = next();
  q.role = next();
  rep.quality.push_back(q);
  dcal::ReplicaSpread rs;
  rs.seeds = {1, 2};
  rs.parameters = several();
  rs.values = {{1, 2, 3}, {4, 5, 6}};
  rs.mean = {1, 2, 3};
  rs.std_dev = {0.1, 0.2, 0.3};
  rs.n = {2, 2, 2};
  rs.left_out = {several(), {}, several()};
  rs.failed = several();
  rs.warnings = several();
  rep.replicas = rs;
  rep.warnings = several();
  return r;
}

// Every key and string value of a document, and the number of its nodes.
void collect(const toml::node& n, std::multiset<std::string>* strings, std::size_t* nodes) {
  ++*nodes;
  if (const toml::table* t = n.as_table()) {
    for (const auto& [key, v] : *t) {
      strings->insert(std::string(key.str()));
      collect(v, strings, nodes);
    }
  } else if (const toml::array* a = n.as_array()) {
    for (const auto& v : *a) {
      collect(v, strings, nodes);
    }
  } else if (n.is_string()) {
    strings->insert(n.as_string()->get());
  }
}

// `text` (hostile) parses, and has exactly the nodes of `benign_text` with each benign string
// "b<i>" replaced by hostile[i]: every string read back, no key or table added or lost.
void expect_same_shape(const std::string& text, const std::string& benign_text,
                       const std::vector<std::string>& hostile,
                       const std::vector<std::string>& benign) {
  toml::table doc;
  try {
    doc = toml::parse(text);
  } catch (const toml::parse_error& e) {
    FAIL() << "invalid TOML: " << e.what() << "\n" << text;
  }
  const toml::table benign_doc = toml::parse(benign_text);
  std::multiset<std::string> got, expected, benign_strings;
  std::size_t nodes = 0, benign_nodes = 0;
  collect(doc, &got, &nodes);
  collect(benign_doc, &benign_strings, &benign_nodes);
  for (const std::string& b : benign_strings) {
    // The report prefixes unidentifiable fabric parameters with "F:".
    const std::string prefix = b.rfind("F:", 0) == 0 ? "F:" : "";
    const auto it = std::find(benign.begin(), benign.end(), b.substr(prefix.size()));
    expected.insert(
        it == benign.end() ? b : prefix + hostile[static_cast<std::size_t>(it - benign.begin())]);
  }
  EXPECT_EQ(nodes, benign_nodes) << text;
  std::vector<std::string> missing, extra;
  std::set_difference(expected.begin(), expected.end(), got.begin(), got.end(),
                      std::back_inserter(missing));
  std::set_difference(got.begin(), got.end(), expected.begin(), expected.end(),
                      std::back_inserter(extra));
  for (const std::string& m : missing) {
    ADD_FAILURE() << "missing: " << demcal::common::printable(m);
  }
  for (const std::string& x : extra) {
    ADD_FAILURE() << "extra: " << demcal::common::printable(x);
  }
  for (const std::string& h : hostile) {
    EXPECT_GT(got.count(h), 0u) << "not read back: " << demcal::common::printable(h);
  }
}

std::vector<std::string> benign_strings(std::size_t n) {
  std::vector<std::string> b;
  for (std::size_t i = 0; i < n; ++i) {
    b.push_back(std::string("b").append(std::to_string(i)));
  }
  return b;
}

}  // namespace

TEST(ParameterFile, HostileStringsInTheReportReadBackWithNothingAdded) {
  const std::vector<std::string> hostile = hostile_strings();
  const std::vector<std::string> benign = benign_strings(hostile.size());
  dcal::CalibrationOptions ho, bo;
  const dcal::CalibrationResult h = filled(hostile, &ho);
  const dcal::CalibrationResult b = filled(benign, &bo);
  expect_same_shape(dcal::report_to_toml(h.report, ho), dcal::report_to_toml(b.report, bo), hostile,
                    benign);
}

TEST(ParameterFile, HostileStringsInTheWholeFileReadBackWithNothingAdded) {
  const std::vector<std::string> hostile = hostile_strings();
  const std::vector<std::string> benign = benign_strings(hostile.size());
  dcal::CalibrationOptions ho, bo;
  dcal::CalibrationResult h = filled(hostile, &ho);
  dcal::CalibrationResult b = filled(benign, &bo);
  // parameter_file_text() also lists the warnings in the comment at the head of the file, each on
  // one line: a line break there would start a table of its own.
  h.report.warnings = hostile;
  b.report.warnings = benign;
  const std::string text = dcal::parameter_file_text(h, ho);
  expect_same_shape(text, dcal::parameter_file_text(b, bo), hostile, benign);
  // The model part reads back with its metadata, and the file is pure printable ASCII.
  EXPECT_EQ(dc::ModelParameters::from_toml(text, "params.toml").metadata(),
            h.parameters.metadata());
  for (const char c : text) {
    ASSERT_TRUE(c == '\n' || (c >= 0x20 && c < 0x7f)) << static_cast<int>(c);
  }
}

// Bytes that are not UTF-8 cannot be TOML strings: they are written as escapes of their values
// (U+0080..U+00FF) and change nothing else.
TEST(ParameterFile, InvalidUtf8IsEscapedByteByByte) {
  std::vector<std::string> bad = {"\xff'''\n[evil]", "\xc0\x80", "a\x80\"\"\"", "\xed\xa0\x80"};
  const std::vector<std::string> benign = benign_strings(bad.size());
  dcal::CalibrationOptions ho, bo;
  dcal::CalibrationResult h = filled(bad, &ho);
  dcal::CalibrationResult b = filled(benign, &bo);
  h.report.warnings.clear();  // see above
  b.report.warnings.clear();
  std::vector<std::string> as_read = {"\xc3\xbf'''\n[evil]", "\xc3\x80\xc2\x80", "a\xc2\x80\"\"\"",
                                      "\xc3\xad\xc2\xa0\xc2\x80"};
  expect_same_shape(dcal::parameter_file_text(h, ho), dcal::parameter_file_text(b, bo), as_read,
                    benign);
}
