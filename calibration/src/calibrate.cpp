#include "demcal/calibration/calibrate.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "demcal/calibration/sha256.hpp"
#include "demcal/common/printable.hpp"
#include "demcal/constitutive/laws.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/version.hpp"
#include "enum_names.hpp"
#include "fit_blocks.hpp"

namespace demcal::calibration {

namespace dc = demcal::constitutive;

using detail::Num;

namespace {

std::string UtcNow() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::array<char, 32> buf{};
  std::strftime(buf.data(), buf.size(), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf.data();
}

constexpr detail::EnumNames<Weighting, 2> kWeightings{
    {{Weighting::kRelative, "relative"}, {Weighting::kAbsolute, "absolute"}}};
constexpr detail::EnumNames<Criterion, 2> kCriteria{
    {{Criterion::kAic, "aic"}, {Criterion::kBic, "bic"}}};
}  // namespace

std::string_view WeightingName(Weighting w) {
  return detail::NameOf(kWeightings, w);
}

std::optional<Weighting> ParseWeighting(std::string_view name) {
  return detail::ValueOf(kWeightings, name);
}

std::string_view CriterionName(Criterion c) {
  return detail::NameOf(kCriteria, c);
}

std::optional<Criterion> ParseCriterion(std::string_view name) {
  return detail::ValueOf(kCriteria, name);
}

SolverOptions IsotropicOptions::DefaultSolver() {
  SolverOptions s;
  s.global.enabled = true;
  s.global.max_evaluations = 6000;
  return s;
}

SolverOptions AnisotropyOptions::DefaultSolver() {
  SolverOptions s;
  s.global.enabled = true;
  s.global.max_evaluations = 1500;
  return s;
}

bool IsotropicOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& m) {
    if (error != nullptr) {
      *error = m;
    }
    return false;
  };
  if (!fit_C_star && !fit_phi_r && !fit_p_star) {
    return fail("isotropic: fit at least one of C_star, phi_r, p_star");
  }
  if (!(relative_floor > 0.0 && relative_floor <= 1.0)) {
    return fail("isotropic.relative_floor must lie in (0, 1], is " + Num(relative_floor));
  }
  std::string e;
  if (!solver.IsValid(&e)) {
    return fail("isotropic." + e);
  }
  return true;
}

bool AnisotropyOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& m) {
    if (error != nullptr) {
      *error = m;
    }
    return false;
  };
  if (forms.empty()) {
    return fail("anisotropy.forms: give at least one form");
  }
  if (!(relative_floor > 0.0 && relative_floor <= 1.0)) {
    return fail("anisotropy.relative_floor must lie in (0, 1], is " + Num(relative_floor));
  }
  if (!(power_x0 >= 0.0 && std::isfinite(power_x0))) {
    return fail("anisotropy.power_x0 must be finite and >= 0, is " + Num(power_x0));
  }
  std::string e;
  if (!solver.IsValid(&e)) {
    return fail("anisotropy." + e);
  }
  return true;
}

bool CalibrationOptions::IsValid(std::string* error) const {
  return selection.IsValid(error) && isotropic.IsValid(error) && anisotropy.IsValid(error);
}

CalibrationResult detail::CalibrateOnce(const records::RunRecord& run,
                                        const CalibrationOptions& options,
                                        const dc::ModelParameters& initial) {
  CalibrationResult result;
  result.parameters = initial;
  CalibrationReport& rep = result.report;
  rep.provenance.seed = run.seed;
  rep.provenance.records_demcal_version = run.demcal_version;
  rep.provenance.demcal_version = kVersion;
  rep.provenance.date = UtcNow();
  rep.fitted_modes = options.selection.modes;

  const SelectedData data = SelectData(run, options.selection);
  rep.selection = data.summary;
  detail::FitIsotropic(data, options, result.parameters, rep);
  if (options.anisotropy.enabled) {
    detail::FitAnisotropy(data, options, result.parameters, rep);
  }
  std::string why;
  if (!result.parameters.IsValid(&why)) {
    rep.warnings.push_back("the calibrated parameters fail validation: " + why);
  }
  return result;
}

CalibrationResult Calibrate(const records::RunRecord& run, const CalibrationOptions& options,
                            const dc::ModelParameters& initial) {
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument(error);
  }
  CalibrationResult result = detail::CalibrateOnce(run, options, initial);
  const auto replicas = detail::Replicas(run);
  if (replicas.size() >= 2) {
    ReplicaSpread spread = detail::FitReplicas(run, replicas, options, initial, result);
    detail::AddReplicaWarnings(spread, result.report.warnings);
    result.report.replicas = std::move(spread);
  }
  return result;
}

CalibrationResult CalibrateFile(const std::filesystem::path& records_path,
                                const CalibrationOptions& options,
                                const dc::ModelParameters& initial,
                                const records::ReadOptions& read_options) {
  const records::RunRecord run = records::read_run(records_path.string(), read_options);
  CalibrationResult r = Calibrate(run, options, initial);
  r.report.provenance.records_path = std::filesystem::absolute(records_path).string();
  r.report.provenance.records_sha256 = Sha256File(records_path);
  return r;
}

std::string ParameterFileText(const CalibrationResult& result, const CalibrationOptions& options) {
  std::string head;
  const auto& warnings = result.report.warnings;
  if (!warnings.empty()) {
    head = "# WARNING: this fit has " + std::to_string(warnings.size()) +
           " warning(s) (calibration.status = \"warnings\"); check them before using the "
           "parameters:\n";
    for (const auto& w : warnings) {
      head += "#   " + common::printable(w, 2000) + "\n";  // one line, printable
    }
  }
  return head + result.parameters.ToToml() + "\n" + ReportToToml(result.report, options);
}

void WriteParameterFile(const CalibrationResult& result, const CalibrationOptions& options,
                        const std::filesystem::path& path) {
  constitutive::WriteTextFileAtomically(path, ParameterFileText(result, options));
}

std::string SummaryText(const CalibrationResult& result) {
  const CalibrationReport& rep = result.report;
  std::ostringstream os;
  os.precision(6);
  os << "isotropic block: " << rep.isotropic_states << " states, " << rep.isotropic.num_residuals
     << " residuals, " << rep.isotropic.num_free << " free parameters\n";
  os << "  objective (1/2 sum r^2): start " << rep.isotropic.initial_cost;
  if (rep.isotropic.global_used) {
    os << ", global stage " << rep.isotropic.global_cost << " (" << rep.isotropic.global_evaluations
       << " evaluations)";
  }
  os << ", final " << rep.isotropic.final_cost << "\n";
  for (const auto& p : result.parameters.parameters()) {
    os << "  " << p.name << " = " << p.value;
    if (p.std_error) {
      os << " +- " << *p.std_error;
    }
    if (p.fixed) {
      os << " (fixed)";
    }
    os << "\n";
  }
  os << "anisotropy block: " << rep.shear_fits.size() << " shear curves\n";
  for (const auto& f : rep.forms) {
    if (f.chosen) {
      os << "  " << f.quantity << ": " << dc::FormName(f.kind) << " (BIC " << f.bic << ", AIC "
         << f.aic << ")\n";
    }
  }
  os << "quality (block mode quantity role: points, rms, max_relative_error, R^2):\n";
  for (const auto& q : rep.quality) {
    os << "  " << q.block << " " << q.mode << " " << q.quantity << " " << q.role << ": " << q.points
       << ", " << q.rms << ", " << q.max_relative_error << ", " << q.r_squared << "\n";
  }
  if (rep.replicas && !rep.replicas->parameters.empty()) {
    const ReplicaSpread& r = *rep.replicas;
    os << "replicas: " << r.seeds.size() << " fitted alone (seeds";
    for (const auto seed : r.seeds) {
      os << " " << seed;
    }
    os << "); pooled value +- standard error, replica mean +- sample standard deviation:\n";
    for (std::size_t j = 0; j < r.parameters.size(); ++j) {
      const auto& p = result.parameters.at(r.parameters[j]);
      os << "  " << p.name << " = " << p.value;
      if (p.std_error) {
        os << " +- " << *p.std_error;
      }
      os << "; replicas " << r.mean[j] << " +- " << r.std_dev[j] << " (n = " << r.n[j] << ")\n";
    }
  }
  if (!rep.warnings.empty()) {
    os << rep.warnings.size() << " warning(s) (report.warnings, [calibration] warnings)\n";
  }
  return os.str();
}

}  // namespace demcal::calibration