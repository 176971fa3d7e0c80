#pragma once
// The pieces of calibrate() shared by its translation units (calibration/src only): helpers of
// every block, and the blocks themselves (isotropic.cpp, anisotropy.cpp, replicas.cpp).
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "demcal/calibration/calibrate.hpp"

namespace demcal::calibration::detail {

// A number in six significant digits, for messages.
std::string num(double v);
bool contains(const std::vector<std::string>& v, const std::string& s);

// Inverse scales of the residuals of a set of values under a weighting (calibrate.hpp).
std::vector<double> inverse_scales(const std::vector<double>& y, Weighting w, double floor);
// RMS, max relative error (floor as in inverse_scales) and R^2 of a model against data.
QualityFigures quality(const std::vector<double>& model, const std::vector<double>& y,
                       double floor);
// A parameter of the model as a least-squares parameter, with default bounds where it has none.
ParameterSpec spec_from(const constitutive::Parameter& p, double lower, double upper);
// The warnings a fit earns, each naming where: a rank-deficient or failed covariance (parameters
// the data do not determine), free parameters that ended on a bound, no convergence.
void add_fit_warnings(const std::string& where, const FitResult& f,
                      std::vector<std::string>& warnings);

// The isotropic block: C*, phi_r and p* of the selected states (isotropic.cpp).
void fit_isotropic(const SelectedData& data, const CalibrationOptions& o,
                   constitutive::ModelParameters& params, CalibrationReport& rep);
// The anisotropy block: saturation law per shear curve, then the forms (anisotropy.cpp).
void fit_anisotropy(const SelectedData& data, const CalibrationOptions& o,
                    constitutive::ModelParameters& params, CalibrationReport& rep);

// One calibration on every test of `run` (calibrate.cpp).
CalibrationResult calibrate_once(const records::RunRecord& run, const CalibrationOptions& options,
                                 const constitutive::ModelParameters& initial);
// The replica of each test: its "seed" number (tests without one belong to no replica).
std::map<std::uint64_t, std::vector<std::size_t>> replicas(const records::RunRecord& run);
// Each replica fitted alone; the spread around the pooled fit, counted as ReplicaSpread says.
ReplicaSpread fit_replicas(const records::RunRecord& run,
                           const std::map<std::uint64_t, std::vector<std::size_t>>& replicas,
                           const CalibrationOptions& options,
                           const constitutive::ModelParameters& initial,
                           const CalibrationResult& pooled);
// The warnings of the pooled fit about its replicas: failed replica fits, too few replicas,
// parameters counted from fewer than all replicas, and how many warnings the replicas' own fits
// have (their text is in spread.warnings).
void add_replica_warnings(const ReplicaSpread& spread, std::vector<std::string>& warnings);

}  // namespace demcal::calibration::detail
