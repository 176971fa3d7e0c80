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

using detail::num;

namespace {

std::string utc_now() {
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

std::string_view weighting_name(Weighting w) {
  return detail::name_of(kWeightings, w);
}

std::optional<Weighting> parse_weighting(std::string_view name) {
  return detail::value_of(kWeightings, name);
}

std::string_view criterion_name(Criterion c) {
  return detail::name_of(kCriteria, c);
}

std::optional<Criterion> parse_criterion(std::string_view name) {
  return detail::value_of(kCriteria, name);
}

SolverOptions IsotropicOptions::default_solver() {
  SolverOptions s;
  s.global.enabled = true;
  s.global.max_evaluations = 6000;
  return s;
}

SolverOptions AnisotropyOptions::default_solver() {
  SolverOptions s;
  s.global.enabled = true;
  s.global.max_evaluations = 1500;
  return s;
}

bool IsotropicOptions::is_valid(std::string* error) const {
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
    return fail("isotropic.relative_floor must lie in (0, 1], is " + num(relative_floor));
  }
  std::string e;
  if (!solver.is_valid(&e)) {
    return fail("isotropic." + e);
  }
  return true;
}

bool AnisotropyOptions::is_valid(std::string* error) const {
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
    return fail("anisotropy.relative_floor must lie in (0, 1], is " + num(relative_floor));
  }
  if (!(power_x0 >= 0.0 && std::isfinite(power_x0))) {
    return fail("anisotropy.power_x0 must be finite and >= 0, is " + num(power_x0));
  }
  std::string e;
  if (!solver.is_valid(&e)) {
    return fail("anisotropy." + e);
  }
  return true;
}

bool CalibrationOptions::is_valid(std::string* error) const {
  return selection.is_valid(error) && isotropic.is_valid(error) && anisotropy.is_valid(error);
}

CalibrationResult detail::calibrate_once(const records::RunRecord& run,
                                         const CalibrationOptions& options,
                                         const dc::ModelParameters& initial) {
  CalibrationResult result;
  result.parameters = initial;
  CalibrationReport& rep = result.report;
  rep.provenance.seed = run.seed;
  rep.provenance.records_demcal_version = run.demcal_version;
  rep.provenance.demcal_version = kVersion;
  rep.provenance.date = utc_now();
  rep.fitted_modes = options.selection.modes;

  const SelectedData data = select_data(run, options.selection);
  rep.selection = data.summary;
  detail::fit_isotropic(data, options, result.parameters, rep);
  if (options.anisotropy.enabled) {
    detail::fit_anisotropy(data, options, result.parameters, rep);
  }
  std::string why;
  if (!result.parameters.is_valid(&why)) {
    rep.warnings.push_back("the calibrated parameters fail validation: " + why);
  }
  return result;
}

CalibrationResult calibrate(const records::RunRecord& run, const CalibrationOptions& options,
                            const dc::ModelParameters& initial) {
  std::string error;
  if (!options.is_valid(&error)) {
    throw std::invalid_argument(error);
  }
  CalibrationResult result = detail::calibrate_once(run, options, initial);
  const auto replicas = detail::replicas(run);
  if (replicas.size() >= 2) {
    ReplicaSpread spread = detail::fit_replicas(run, replicas, options, initial, result);
    detail::add_replica_warnings(spread, result.report.warnings);
    result.report.replicas = std::move(spread);
  }
  return result;
}

CalibrationResult calibrate_file(const std::filesystem::path& records_path,
                                 const CalibrationOptions& options,
                                 const dc::ModelParameters& initial,
                                 const records::ReadOptions& read_options) {
  const records::RunRecord run = records::read_run(records_path.string(), read_options);
  CalibrationResult r = calibrate(run, options, initial);
  r.report.provenance.records_path = std::filesystem::absolute(records_path).string();
  r.report.provenance.records_sha256 = sha256_file(records_path);
  return r;
}

std::string parameter_file_text(const CalibrationResult& result,
                                const CalibrationOptions& options) {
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
  return head + result.parameters.to_toml() + "\n" + report_to_toml(result.report, options);
}

void write_parameter_file(const CalibrationResult& result, const CalibrationOptions& options,
                          const std::filesystem::path& path) {
  constitutive::write_text_file_atomically(path, parameter_file_text(result, options));
}

std::string summary_text(const CalibrationResult& result) {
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
      os << "  " << f.quantity << ": " << dc::form_name(f.kind) << " (BIC " << f.bic << ", AIC "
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