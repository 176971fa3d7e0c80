#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "demcal/common/toml_reader.hpp"
#include "fit_blocks.hpp"

namespace demcal::calibration::detail {

std::string num(double v) {
  return common::format_number(v);
}

bool contains(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

std::vector<double> inverse_scales(const std::vector<double>& y, Weighting w, double floor) {
  std::vector<double> inv(y.size(), 1.0);
  if (y.empty()) {
    return inv;
  }
  double max_abs = 0.0, sum2 = 0.0;
  for (const double v : y) {
    max_abs = std::max(max_abs, std::abs(v));
    sum2 += v * v;
  }
  const double rms = std::sqrt(sum2 / static_cast<double>(y.size()));
  for (std::size_t i = 0; i < y.size(); ++i) {
    double scale = 1.0;
    if (w == Weighting::kRelative) {
      scale = std::max(std::abs(y[i]), floor * max_abs);
    } else {
      scale = rms;
    }
    inv[i] = scale > 0.0 ? 1.0 / scale : 1.0;
  }
  return inv;
}

QualityFigures quality(const std::vector<double>& model, const std::vector<double>& y,
                       double floor) {
  QualityFigures q;
  q.points = static_cast<int>(y.size());
  if (y.empty()) {
    q.rms = q.max_relative_error = q.r_squared = std::numeric_limits<double>::quiet_NaN();
    return q;
  }
  double mean = 0.0, max_abs = 0.0;
  for (const double v : y) {
    mean += v;
    max_abs = std::max(max_abs, std::abs(v));
  }
  mean /= static_cast<double>(y.size());
  double ss_res = 0.0, ss_tot = 0.0, max_rel = 0.0;
  for (std::size_t i = 0; i < y.size(); ++i) {
    const double d = model[i] - y[i];
    ss_res += d * d;
    ss_tot += (y[i] - mean) * (y[i] - mean);
    const double den = std::max(std::abs(y[i]), floor * max_abs);
    if (den > 0.0) {
      max_rel = std::max(max_rel, std::abs(d) / den);
    }
  }
  q.rms = std::sqrt(ss_res / static_cast<double>(y.size()));
  q.max_relative_error = max_rel;
  q.r_squared = ss_tot > 0.0 ? 1.0 - ss_res / ss_tot : std::numeric_limits<double>::quiet_NaN();
  return q;
}

ParameterSpec spec_from(const constitutive::Parameter& p, double lower, double upper) {
  ParameterSpec s;
  s.name = p.name;
  s.fixed = p.fixed;
  s.lower = p.lower ? *p.lower : lower;
  s.upper = p.upper ? *p.upper : upper;
  if (*s.lower > *s.upper) {
    throw std::invalid_argument("parameter '" + p.name + "': the bounds [" + num(*s.lower) + ", " +
                                num(*s.upper) + "] are empty");
  }
  s.value = p.fixed ? p.value : std::clamp(p.value, *s.lower, *s.upper);
  return s;
}

void add_fit_warnings(const std::string& where, const FitResult& f,
                      std::vector<std::string>& warnings) {
  if (!f.rank_message.empty()) {
    warnings.push_back(where + ": " + f.rank_message);
  }
  for (const auto& b : f.at_bounds) {
    warnings.push_back(where + ": '" + b + "' ended on a bound");
  }
  if (!f.converged) {
    warnings.push_back(where + ": Ceres did not converge: " + f.termination);
  }
  if (!f.reweighting_converged) {
    warnings.push_back(where + ": the residual groups' sigmas still changed after " +
                       std::to_string(f.reweighting_iterations) +
                       " reweighted polishes; the standard errors are approximate");
  }
}

}  // namespace demcal::calibration::detail
