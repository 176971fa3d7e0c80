#pragma once
// Material-point driver: integrates the constitutive model along a strain path given the way the
// DEM protocols give it (docs/theory.md, "Cell, strains and modes"), and returns the series the DEM
// records, so model and DEM curves can be laid over each other one to one.
//
// Strain path. A path is a sequence of segments; each has a diagonal direction vector d (the
// paper's mode vectors, positive entries = compression) and a signed strain magnitude e (negative
// = the opposite direction: decompression, or a reversal of shear). Over a segment the true strains
// change by  d eps_ii = -d_i de  (compression makes eps_ii decrease), so the volumetric strain
// changes by d eps_v = -(d_x + d_y + d_z) de and the volume fraction follows
//   nu = nu0 exp(-(eps_v - eps_v0))      (eps_v = ln(V / V_ref), negative in compression).
//
// Decomposition. The volumetric part sets nu; the isotropic laws give p*, C*, phi_r, C at that nu.
// The deviatoric part drives the stress ratio s and the fabric anisotropy F_d through the
// saturation law of laws.hpp (or its overshoot law, whose target softens with the deviatoric
// strain w accumulated since the path jammed, sum |de_dev|), with the signed deviatoric increment
//   de_dev = < -d eps, n_ref >_dev,   <a, b>_dev = (3/2) dev(a) . dev(b),
// the projection of the compression-positive strain increment on the unit reference loading
// direction n_ref (|n_ref|_dev = 1; |a|_dev is the invariant of paper eq. 7). The reference
// direction is the deviatoric part of the first segment that has one, times the sign of its
// magnitude, unless DriverOptions::reference_direction sets it. Each step updates s and F_d
// exactly for coefficients frozen at the step's mid-point volume fraction (the law is linear in s
// at fixed nu). The component of an increment orthogonal to n_ref does not enter the scalar
// model; Prediction::max_off_axis_fraction reports how large it was.
//
// Jamming density. nu_c is a state variable: each step first moves it by the exact update of
// jamming_step (laws.hpp) over the step's volumetric increment and deviatoric magnitude, with the
// targets at the mid-point volume fraction; then p*, C*, phi_r, C and the anisotropy forms use the
// new nu_c. Under the constant law of the parameters it never moves.
//
// Below jamming (x = nu/nu_c - 1 <= 0) there is no contact network and no stress: s, F_d and w
// are reset to 0 and restart from 0 when the path jams again.
#include <array>
#include <iosfwd>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "demcal/constitutive/parameters.hpp"

namespace demcal::constitutive {

using Vector3 = std::array<double, 3>;

// The paper's deformation modes (docs/theory.md, "Cell, strains and modes"), positive =
// compression.
enum class Mode { kIso, kUni, kD2, kD3 };

// ISO (1,1,1), UNI (0,0,1), D2 (-1,0,1), D3 (-1/2,-1/2,1).
Vector3 mode_direction(Mode mode);
// "iso", "uni", "d2", "d3" (case-insensitive), or nullopt.
std::optional<Mode> parse_mode(std::string_view name);
std::string_view mode_name(Mode mode);

// Rate of eps_v per unit magnitude along d: -(d_x + d_y + d_z).
double volumetric_rate(const Vector3& d);
// Invariant of paper eq. 7 applied to d: sqrt(((dx-dy)^2 + (dy-dz)^2 + (dz-dx)^2) / 2).
double deviatoric_norm(const Vector3& d);

// One segment of a strain path.
struct StrainSegment {
  Vector3 direction{0.0, 0.0, 0.0};  // positive = compression
  double magnitude = 0.0;            // signed strain magnitude e; negative = reverse direction
  std::string label;                 // optional, for output
};

// The segment along d that takes the volume fraction from nu_from to nu_to:
// e = ln(nu_to / nu_from) / (d_x + d_y + d_z). Throws std::invalid_argument when d conserves
// volume or either volume fraction is not in (0, 1).
StrainSegment segment_to_volume_fraction(const Vector3& d, double nu_from, double nu_to,
                                         std::string label = {});
// The segment along d with deviatoric strain eps_dev (signed: negative reverses):
// e = eps_dev / deviatoric_norm(d). Throws std::invalid_argument when d has no deviatoric part.
StrainSegment segment_by_deviatoric_strain(const Vector3& d, double eps_dev,
                                           std::string label = {});

struct DriverOptions {
  double nu0 = 0.673;                  // volume fraction at the start of the path
  double max_strain_increment = 1e-3;  // largest |d eps_ii| of one step
  // Reference loading direction (positive = compression); all zeros: taken from the path.
  Vector3 reference_direction{0.0, 0.0, 0.0};
  double s0 = 0.0;  // initial stress ratio (used if the start is jammed)
  double F0 = 0.0;  // initial fabric anisotropy (used if the start is jammed)
  // Jamming density at the start (a state on another branch, e.g. a D2 test from a snapshot of
  // the ISO decompression); unset: the parameters' nu_c.
  std::optional<double> nu_c0;

  bool is_valid(std::string* error) const;
};

// One output row: the quantities the DEM records, for the model.
struct PointSample {
  int step = 0;      // 0 is the initial state
  int segment = -1;  // index of the segment the step belongs to (-1 for the initial state)
  double nu = 0.0;
  Vector3 eps{0.0, 0.0, 0.0};   // true strains eps_xx, eps_yy, eps_zz from the start of the path
  double eps_v = 0.0;           // eps_xx + eps_yy + eps_zz = ln(V / V0), negative in compression
  double eps_dev = 0.0;         // invariant of paper eq. 7 of the total strain (>= 0)
  double eps_dev_signed = 0.0;  // accumulated signed deviatoric increment (the model's variable)
  double p_star = 0.0;          // non-dimensional pressure (eq. 3, 4)
  double sigma_dev_star = 0.0;  // |s| p*: sigma_dev of eq. 6 in the units of p* (2<r>/k sigma)
  double s = 0.0;               // signed stress ratio sigma_dev / P
  double C_star = 0.0;          // corrected coordination number (eq. 2)
  double phi_r = 0.0;           // rattler fraction
  double C = 0.0;               // coordination number C* (1 - phi_r)
  double F_d = 0.0;             // signed fabric anisotropy F_dev / tr F
  double nu_c = 0.0;            // jamming density of the state (docs/theory.md)
};

struct Prediction {
  std::vector<PointSample> samples;
  std::vector<std::string> segment_labels;
  Vector3 reference_direction{0.0, 0.0, 1.0};  // unit n_ref actually used (|n|_dev = 1)
  // Largest |orthogonal part| / |increment| (deviatoric norms) of any step: 0 for coaxial paths.
  double max_off_axis_fraction = 0.0;
};

// Integrate the model along the path. Throws std::invalid_argument with a message naming the
// parameter, option or segment when one is invalid.
Prediction predict(const ModelParameters& params, std::span<const StrainSegment> path,
                   const DriverOptions& options);

// Column names of write_csv, in order.
std::span<const std::string_view> csv_columns();
// One header line, then one line per sample (full double precision, shortest round-trip form).
void write_csv(std::ostream& out, const Prediction& prediction);

}  // namespace demcal::constitutive
