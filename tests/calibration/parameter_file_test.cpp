// The calibrated parameter file: it reads back into constitutive/ (so `demcal predict` works
// with it) and carries the standard errors, bounds, correlation matrix, quality, selection
// options and provenance.
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <toml++/toml.h>

#include "demcal/calibration/calibrate.hpp"
#include "demcal/calibration/sha256.hpp"
#include "demcal/constitutive/parameters.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "synthetic.hpp"

namespace dcal = demcal::calibration;
namespace dc = demcal::constitutive;
namespace fs = std::filesystem;

TEST(ParameterFile, ReadsBackWithEveryTable) {
  const fs::path dir = fs::temp_directory_path() / "demcal_calibration_test";
  fs::create_directories(dir);
  const fs::path records = dir / "run.h5";
  const fs::path params = dir / "params.toml";
  demcal::records::write_run(synthetic::MakeRun(1e-3, 1e-3, 3), records.string());

  dcal::CalibrationOptions o;
  o.selection.branch = "decompression";
  const auto r = dcal::CalibrateFile(records, o);
  dcal::WriteParameterFile(r, o, params);

  // Back into constitutive/.
  const dc::ModelParameters back = dc::ReadParameterFile(params);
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
  EXPECT_EQ(cal["provenance"]["records_sha256"].value_or(std::string()), dcal::Sha256File(records));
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
  fs::remove_all(dir);
}

// A fit stopped before convergence is never written as a good one: the warning names the block
// and Ceres' termination, the file says status = "warnings" and lists it in its header comment.
TEST(ParameterFile, NonConvergenceIsAWarningInTheFile) {
  dcal::CalibrationOptions o;
  o.anisotropy.enabled = false;
  o.isotropic.solver.global.enabled = false;
  o.isotropic.solver.max_iterations = 1;
  const auto r = dcal::Calibrate(synthetic::MakeRun(1e-3, 1e-3, 3), o);
  EXPECT_FALSE(r.report.isotropic.converged);
  std::string warning;
  for (const auto& w : r.report.warnings) {
    if (w.rfind("isotropic block: Ceres did not converge: ", 0) == 0) warning = w;
  }
  ASSERT_FALSE(warning.empty()) << "warnings: " << r.report.warnings.size();
  const std::string text = dcal::ParameterFileText(r, o);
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
  EXPECT_NO_THROW(static_cast<void>(dc::ModelParameters::FromToml(text, "params.toml")));
}
