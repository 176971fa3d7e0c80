// Replicas: each seed's tests fitted alone, and the spread of the values (docs/calibration.md,
// "Replicas"; the counting rules are those of ReplicaSpread in calibrate.hpp).
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "fit_blocks.hpp"

namespace demcal::calibration::detail {

namespace dc = demcal::constitutive;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string seed_text(std::uint64_t seed) {
  std::string s = "seed ";  // not "seed " + ...: GCC 12 warns falsely (-Wrestrict)
  s += std::to_string(seed);
  return s;
}

// The anisotropy quantity of a form coefficient "<quantity>.<coefficient>", or nullopt for an
// isotropic parameter.
std::optional<dc::AnisotropyQuantity> quantity_of(const std::string& name) {
  const std::string q = name.substr(0, name.find('.'));
  for (int i = 0; i < dc::kAnisotropyQuantityCount; ++i) {
    const auto aq = static_cast<dc::AnisotropyQuantity>(i);
    if (name.find('.') != std::string::npos && dc::quantity_name(aq) == q) {
      return aq;
    }
  }
  return std::nullopt;
}

// The form fit a calibration chose for quantity q, or null when it kept the starting form.
const FormFit* chosen_form(const CalibrationReport& r, dc::AnisotropyQuantity q) {
  for (const auto& f : r.forms) {
    if (f.chosen && f.quantity == dc::quantity_name(q)) {
      return &f;
    }
  }
  return nullptr;
}

// Why replica fit `r` does not count for parameter `name` of the pooled fit, or "" when it does.
std::string why_not_counted(const std::string& name, const CalibrationResult& pooled,
                            const CalibrationResult& r) {
  const std::string coefficient = name.substr(name.find('.') + 1);
  const FitResult* fit = &r.report.isotropic;
  std::string fit_name = name;
  if (const auto q = quantity_of(name)) {
    const std::string qn(dc::quantity_name(*q));
    const FormFit* chosen = chosen_form(r.report, *q);
    if (chosen == nullptr) {
      const bool tried = std::any_of(r.report.forms.begin(), r.report.forms.end(),
                                     [&](const FormFit& f) { return f.quantity == qn; });
      return std::string(tried ? "no admissible form for " : "no shear fit determines ") + qn +
             ": starting value kept";
    }
    const dc::FormKind kind = pooled.parameters.form(*q);
    if (chosen->kind != kind) {
      return "chose the " + std::string(dc::form_name(chosen->kind)) + " form of " + qn +
             ", the pooled fit the " + std::string(dc::form_name(kind)) + " form";
    }
    fit = &chosen->fit;
    fit_name = coefficient;
  }
  const int k = r.parameters.index(name);
  if (k < 0) {
    return "has no parameter " + name;
  }
  if (r.parameters.parameters()[static_cast<std::size_t>(k)].fixed) {
    return "held fixed";
  }
  if (contains(fit->unidentifiable, fit_name)) {
    return "not identifiable";
  }
  if (contains(fit->at_bounds, fit_name)) {
    return "on a bound";
  }
  return "";
}

// Each replica's tests fitted alone (a run record of the run's header and those tests; copying
// the run would copy every snapshot for each replica): the fits, in the order of spread.seeds,
// with each fit's warnings in spread.warnings and each failure in spread.failed.
std::vector<CalibrationResult> fit_each_replica(
    const records::RunRecord& run,
    const std::map<std::uint64_t, std::vector<std::size_t>>& replicas,
    const CalibrationOptions& options, const dc::ModelParameters& initial, ReplicaSpread& spread) {
  std::vector<CalibrationResult> fits;
  for (const auto& [seed, tests] : replicas) {
    records::RunRecord one;
    static_cast<records::RunHeader&>(one) = run;
    for (const std::size_t i : tests) {
      one.tests.push_back(run.tests[i]);
    }
    try {
      fits.push_back(calibrate_once(one, options, initial));
      spread.seeds.push_back(seed);
    } catch (const std::exception& e) {
      spread.failed.push_back(seed_text(seed) + ": " + e.what());
    }
  }
  for (std::size_t k = 0; k < fits.size(); ++k) {
    for (const auto& w : fits[k].report.warnings) {
      spread.warnings.push_back(seed_text(spread.seeds[k]) + ": " + w);
    }
  }
  return fits;
}

// The free parameters of the pooled fit that have a spread: a form coefficient when the pooled
// fit chose its form; another parameter when every replica has it (the jamming branch of one
// replica's own test has no spread).
std::vector<std::string> spread_parameters(const CalibrationResult& pooled,
                                           const std::vector<CalibrationResult>& fits) {
  std::vector<std::string> names;
  for (const auto& p : pooled.parameters.parameters()) {
    const auto q = quantity_of(p.name);
    const bool shared = q ? chosen_form(pooled.report, *q) != nullptr
                          : std::all_of(fits.begin(), fits.end(), [&](const CalibrationResult& f) {
                              return f.parameters.index(p.name) >= 0;
                            });
    if (!p.fixed && shared) {
      names.push_back(p.name);
    }
  }
  return names;
}

// Parameter j of the spread over the replica fits that count for it (why_not_counted): their
// values, n, the mean and (n > 1) the sample standard deviation; the others in left_out[j].
void count_parameter(std::size_t j, const CalibrationResult& pooled,
                     const std::vector<CalibrationResult>& fits, ReplicaSpread& spread) {
  const std::string& name = spread.parameters[j];
  double sum = 0.0;
  for (std::size_t k = 0; k < fits.size(); ++k) {
    const std::string why = why_not_counted(name, pooled, fits[k]);
    if (!why.empty()) {
      spread.left_out[j].push_back(seed_text(spread.seeds[k]) + ": " + why);
      continue;
    }
    spread.values[k][j] = fits[k].parameters.value(name);
    sum += spread.values[k][j];
    ++spread.n[j];
  }
  const int n = spread.n[j];
  if (n == 0) {
    return;
  }
  const double mean = sum / n;
  double ss = 0.0;
  for (const auto& v : spread.values) {
    if (!std::isnan(v[j])) {
      ss += (v[j] - mean) * (v[j] - mean);
    }
  }
  spread.mean[j] = mean;
  if (n > 1) {
    spread.std_dev[j] = std::sqrt(ss / (n - 1));
  }
}

}  // namespace

std::map<std::uint64_t, std::vector<std::size_t>> replicas(const records::RunRecord& run) {
  std::map<std::uint64_t, std::vector<std::size_t>> out;
  for (std::size_t i = 0; i < run.tests.size(); ++i) {
    const auto it = run.tests[i].numbers.find("seed");
    // A seed is an unsigned 64-bit integer; any other number belongs to no replica.
    if (it != run.tests[i].numbers.end() && it->second >= 0.0 && it->second < 0x1p64 &&
        std::floor(it->second) == it->second) {
      out[static_cast<std::uint64_t>(it->second)].push_back(i);
    }
  }
  return out;
}

ReplicaSpread fit_replicas(const records::RunRecord& run,
                           const std::map<std::uint64_t, std::vector<std::size_t>>& replicas,
                           const CalibrationOptions& options, const dc::ModelParameters& initial,
                           const CalibrationResult& pooled) {
  ReplicaSpread spread;
  const std::vector<CalibrationResult> fits =
      fit_each_replica(run, replicas, options, initial, spread);
  spread.parameters = spread_parameters(pooled, fits);
  const std::size_t m = spread.parameters.size();
  spread.values.assign(fits.size(), std::vector<double>(m, kNaN));
  spread.n.assign(m, 0);
  spread.mean.assign(m, kNaN);
  spread.std_dev.assign(m, kNaN);
  spread.left_out.assign(m, {});
  for (std::size_t j = 0; j < m; ++j) {
    count_parameter(j, pooled, fits, spread);
  }
  return spread;
}

void add_replica_warnings(const ReplicaSpread& spread, std::vector<std::string>& warnings) {
  for (const auto& f : spread.failed) {
    warnings.push_back("replica fit failed: " + f);
  }
  if (spread.seeds.size() < 2) {
    warnings.push_back("fewer than two replicas could be fitted alone: no sample-to-sample spread");
  }
  std::string partial;
  for (std::size_t j = 0; j < spread.parameters.size(); ++j) {
    if (!spread.left_out[j].empty()) {
      if (!partial.empty()) {
        partial += ", ";
      }
      partial += spread.parameters[j];
      partial += " (n = " + std::to_string(spread.n[j]) + ")";
    }
  }
  if (!partial.empty()) {
    warnings.push_back("replica spread from fewer than the " + std::to_string(spread.seeds.size()) +
                       " replicas fitted alone: " + partial +
                       "; [calibration.replicas.parameters] left_out says why");
  }
  if (!spread.warnings.empty()) {
    warnings.push_back("the replicas' own fits have " + std::to_string(spread.warnings.size()) +
                       " warning(s), in [calibration.replicas] warnings");
  }
}

}  // namespace demcal::calibration::detail
