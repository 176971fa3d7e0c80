#pragma once
// The parameter set of the constitutive model, shared by the material-point driver and by
// calibration: every scalar parameter by name with its value, whether it is held fixed, optional
// bounds and an optional standard error (filled in by calibration), plus the chosen form of each
// nu-dependent anisotropy coefficient. Validation follows the Ceres convention
// (is_valid(std::string* error)); the TOML file format is described in docs/parameter-file.md
// (every table, [jamming] and the overshoot tables included) and docs/user-guide.md ("Parameter
// file": the required keys, with the defaults).
//
// Parameter names: the isotropic laws use "C0", "C1", "alpha", "nu_c", "phi_c", "phi_v", "p0",
// "gamma_p"; the anisotropy forms use "<quantity>.<coefficient>", e.g. "beta_s.a", "s_max.b",
// "F_max.x0", where the coefficients are those of the chosen form (see forms.hpp). The order of
// parameters() is fixed: the eight isotropic parameters, then the coefficients of beta_s, s_max,
// beta_F, F_max in that order, then those of s_overshoot, s_softening (with the overshoot law of
// s) and F_overshoot, F_softening (with that of F), then the parameters of the evolving jamming
// law "jamming.<name>"
// (if any), then the jamming-branch values "nu_c.<branch>" (if any). unpack()
// maps a full value vector in that order (double or ceres::Jet) to the coefficient structs the laws
// take.
#include <array>
#include <filesystem>
#include <map>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "demcal/constitutive/forms.hpp"
#include "demcal/constitutive/laws.hpp"

namespace demcal::constitutive {

// One scalar model parameter.
struct Parameter {
  std::string name;
  double value = 0.0;
  bool fixed = false;           // held at `value` by calibration
  std::optional<double> lower;  // bounds used by calibration (inclusive)
  std::optional<double> upper;
  std::optional<double> std_error;  // standard error from calibration, if any

  bool operator==(const Parameter&) const = default;
};

// The anisotropy quantities, in parameter order: the four of the saturation law, present in
// every parameter set (kAnisotropyQuantityCount), then the two of the overshoot law of s and the
// two of that of F, present only with that law (docs/theory.md, "Overshoot near jamming").
enum class AnisotropyQuantity {
  kBetaS = 0,
  kSMax = 1,
  kBetaF = 2,
  kFMax = 3,
  kSOvershoot = 4,
  kSSoftening = 5,
  kFOvershoot = 6,
  kFSoftening = 7
};
inline constexpr int kAnisotropyQuantityCount = 4;
inline constexpr int kAllAnisotropyQuantityCount = 8;

// "beta_s", "s_max", "beta_F", "F_max", "s_overshoot", "s_softening", "F_overshoot",
// "F_softening".
std::string_view quantity_name(AnisotropyQuantity q);

// The two anisotropy variables: the stress ratio s and the fabric anisotropy F_d.
enum class AnisotropyVariable { kStress = 0, kFabric = 1 };

// Names of the isotropic parameters in order: C0, C1, alpha, nu_c, phi_c, phi_v, p0, gamma_p.
std::span<const std::string_view> isotropic_parameter_names();

// How nu_c behaves along a path (docs/theory.md, "Evolution of the jamming density"):
// kConstant, nu_c = isotropic nu_c throughout (every file without a [jamming] law); kEvolving, a
// state variable under the evolution law of laws.hpp, with the parameters
// jamming_parameter_names() named "jamming.<name>".
enum class JammingLaw { kConstant, kEvolving };
// "constant", "evolving".
std::string_view jamming_law_name(JammingLaw law);
std::optional<JammingLaw> parse_jamming_law(std::string_view name);
// nu_c_compression, nu_c_decompression, beta_v, beta_d, nu_c_shear, delta_shear, k_shear: the
// fields of JammingCoefficients after nu_c0, in order.
std::span<const std::string_view> jamming_parameter_names();

// Coefficients of the whole model for the laws of laws.hpp and forms.hpp.
template <typename T>
struct ModelCoefficients {
  IsotropicCoefficients<T> iso;
  AnisotropyCoefficients<T> aniso;
  // nu_c0 = iso.nu_c; with the constant law every target is iso.nu_c and both rates are 0, so
  // jamming_step leaves nu_c where it is.
  JammingCoefficients<T> jamming;
};

// A parameter file or string that cannot be read: the message names the key (e.g.
// "isotropic.alpha") and what was expected.
class ParameterError : public std::runtime_error {
 public:
  ParameterError(std::string key, const std::string& what);
  // Dotted key path of the offending entry ("" when the whole document is at fault).
  const std::string& key() const { return key_; }

 private:
  std::string key_;
};

class ModelParameters {
 public:
  // The defaults: the paper's values for the isotropic laws (C0 = 6 fixed, C1 = 8.164,
  // alpha = 0.57, nu_c = 0.665, p0 = 0.039, gamma_p = 0.011), phi_c = 0.13 and phi_v = 15 for the
  // rattler fraction (values of the paper's ref. [2], not given in the paper itself), and constant
  // placeholder forms for the anisotropy (beta_s = 15, s_max = 0.25, beta_F = 10, F_max = 0.05)
  // until calibration. docs/theory.md gives the reasons.
  ModelParameters();

  // All parameters in the fixed order described above.
  const std::vector<Parameter>& parameters() const { return parameters_; }
  int size() const { return static_cast<int>(parameters_.size()); }

  // Index of the parameter of that name in parameters(), or -1.
  int index(std::string_view name) const;
  // The parameter of that name; throws std::out_of_range naming it when there is none.
  const Parameter& at(std::string_view name) const;
  Parameter& at(std::string_view name);
  double value(std::string_view name) const { return at(name).value; }
  void set_value(std::string_view name, double v) { at(name).value = v; }

  // All values in parameter order, and their replacement (size must be size()).
  std::vector<double> values() const;
  void set_values(std::span<const double> values);

  // The form of an anisotropy quantity; set_form replaces its coefficients by new free parameters
  // (values given in the form's coefficient order; the power form's x0 starts fixed).
  // set_form of an overshoot quantity needs that law (std::invalid_argument otherwise).
  FormKind form(AnisotropyQuantity q) const { return forms_[static_cast<int>(q)]; }
  void set_form(AnisotropyQuantity q, FormKind kind, std::span<const double> coefficients);
  // Whether the quantity is part of the parameter set (the four saturation quantities always).
  bool has_quantity(AnisotropyQuantity q) const;

  // The law of a variable: the saturation law (false, the default and every file without the
  // overshoot tables) or the overshoot law (true). set_overshoot(v, true) adds its two quantities
  // with constant forms, overshoot 0 (the saturation law's prediction) and softening rate 10,
  // unless present; set_overshoot(v, false) removes them.
  bool overshoot(AnisotropyVariable v) const { return overshoot_[static_cast<int>(v)]; }
  void set_overshoot(AnisotropyVariable v, bool on);

  // The evolution law of nu_c. set_jamming_law(kEvolving, values) adds (or replaces) the seven
  // free parameters "jamming.<name>" with the values in jamming_parameter_names() order, after the
  // anisotropy coefficients; set_jamming_law(kConstant) removes them. std::invalid_argument for a
  // wrong number of values.
  JammingLaw jamming_law() const { return jamming_law_; }
  void set_jamming_law(JammingLaw law, std::span<const double> values = {});
  static constexpr std::string_view kJammingPrefix = "jamming.";

  // Jamming density of each branch of a joint isotropic fit (docs/theory.md, "Jamming density
  // as a state variable"; docs/parameter-file.md, "[jamming.branches]"): parameters named
  // "nu_c.<branch>" ("nu_c.compression", "nu_c.decompression", "nu_c.<test>..."), kept after
  // every other parameter in the byte order of their names. They record what the data say and are
  // not read by the laws: the model starts a path at "nu_c". set_branch_nu_c adds the branch or
  // replaces its value, flags, bounds and error (p.name is ignored); a branch name must be a
  // non-empty printable string (std::invalid_argument otherwise).
  void set_branch_nu_c(std::string_view branch, const Parameter& p);
  // The branch parameters in order (names "nu_c.<branch>").
  std::vector<const Parameter*> branch_nu_c() const;
  void clear_branch_nu_c();
  static constexpr std::string_view kBranchPrefix = "nu_c.";

  // Free-form string metadata carried through the file (e.g. the dataset a calibration used).
  std::map<std::string, std::string>& metadata() { return metadata_; }
  const std::map<std::string, std::string>& metadata() const { return metadata_; }

  // The coefficients from a full value vector in parameter order (size() entries).
  template <typename T>
  ModelCoefficients<T> unpack(const T* v) const;
  // The coefficients of the stored values.
  ModelCoefficients<double> coefficients() const;

  // True when every value is finite, within its bounds and within the physical domain of its law;
  // otherwise false with *error (if not null) naming the parameter and the requirement.
  bool is_valid(std::string* error) const;

  // The TOML document (docs/parameter-file.md). Numbers are written in the shortest form that
  // reads back to the same double; strings (the metadata) as basic strings in printable ASCII
  // (common::toml_basic_string: valid UTF-8 reads back as the same bytes).
  std::string to_toml() const;
  // Parse a TOML document with the shared strict reader (common::TableReader); `source` names it
  // in messages. Throws ParameterError "SOURCE:LINE: KEY: DETAIL" (LINE that of the value, or of
  // its table when the key is absent) naming the key for a missing key, a wrong type, an
  // unknown key (with the nearest valid one) or form, or a value that fails
  // is_valid; and with key "" for a syntax error ("SOURCE:LINE:COLUMN: ...") and, before parsing,
  // for a text beyond the limits of common::check_toml_text() ("SOURCE:LINE: ..." naming the
  // limit).
  static ModelParameters from_toml(std::string_view text, std::string_view source = "<string>");

  bool operator==(const ModelParameters&) const = default;

 private:
  void rebuild_index();

  std::vector<Parameter> parameters_;
  std::array<FormKind, kAllAnisotropyQuantityCount> forms_{};
  // Index into parameters_ of each coefficient of each quantity's form (-1 where unused).
  std::array<std::array<int, kMaxFormCoefficients>, kAllAnisotropyQuantityCount> form_index_{};
  std::array<bool, 2> overshoot_{false, false};
  std::map<std::string, std::string> metadata_;
  JammingLaw jamming_law_ = JammingLaw::kConstant;
  // Index into parameters_ of each jamming parameter (-1 with the constant law).
  std::array<int, 7> jamming_index_{-1, -1, -1, -1, -1, -1, -1};
};

// Read a parameter file; errors name the file, the key and what was expected (ParameterError; a
// missing or oversized file: "cannot open parameter file 'PATH'", "parameter file 'PATH' is
// larger than the limit of N bytes of TOML text").
ModelParameters read_parameter_file(const std::filesystem::path& path);

// Writes text to PATH.tmp, flushes it to the disk (fsync) and renames it over PATH, so that a
// crash leaves the old file or the new one under the final name, never a part of either. On any
// failure PATH is untouched, PATH.tmp is removed (PATH.tmp left by a killed process is
// overwritten by the next write; a symbolic link there is refused), and std::runtime_error says
// in one line which file and the system's reason: "params.toml.tmp: cannot write: No space left
// on device", "params.toml: cannot rename params.toml.tmp to it: Is a directory".
void write_text_file_atomically(const std::filesystem::path& path, const std::string& text);

void write_parameter_file(const ModelParameters& params, const std::filesystem::path& path);

template <typename T>
ModelCoefficients<T> ModelParameters::unpack(const T* v) const {
  ModelCoefficients<T> m;
  m.iso.C0 = v[0];
  m.iso.C1 = v[1];
  m.iso.alpha = v[2];
  m.iso.nu_c = v[3];
  m.iso.phi_c = v[4];
  m.iso.phi_v = v[5];
  m.iso.p0 = v[6];
  m.iso.gamma_p = v[7];
  std::array<T*, 7> jam = {&m.jamming.nu_c_compression, &m.jamming.nu_c_decompression,
                           &m.jamming.beta_v,           &m.jamming.beta_d,
                           &m.jamming.nu_c_shear,       &m.jamming.delta_shear,
                           &m.jamming.k_shear};
  m.jamming.nu_c0 = v[3];
  const std::array<T, 7> constant = {v[3], v[3], T(0.0), T(0.0), v[3], T(0.0), T(0.0)};
  for (int k = 0; k < 7; ++k) {
    *jam[k] = jamming_index_[k] >= 0 ? v[jamming_index_[k]] : constant[k];
  }
  std::array<Form<T>*, kAllAnisotropyQuantityCount> out = {
      &m.aniso.beta_s,      &m.aniso.s_max,       &m.aniso.beta_F,      &m.aniso.F_max,
      &m.aniso.s_overshoot, &m.aniso.s_softening, &m.aniso.F_overshoot, &m.aniso.F_softening};
  m.aniso.stress_overshoot = overshoot_[0];
  m.aniso.fabric_overshoot = overshoot_[1];
  for (int q = 0; q < kAllAnisotropyQuantityCount; ++q) {
    out[q]->kind = forms_[q];
    for (int k = 0; k < kMaxFormCoefficients; ++k) {
      const int i = form_index_[q][k];
      out[q]->c[k] = i >= 0 ? v[i] : T(0.0);
    }
  }
  return m;
}

}  // namespace demcal::constitutive
