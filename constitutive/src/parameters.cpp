#include "demcal/constitutive/parameters.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <sstream>
#include <utility>

#include <toml++/toml.h>

#include "demcal/common/number_format.hpp"
#include "demcal/common/printable.hpp"
#include "demcal/common/toml_reader.hpp"
#include "demcal/common/toml_string.hpp"

namespace demcal::constitutive {

namespace {

constexpr std::array<std::string_view, 8> kIsotropicNames = {"C0",    "C1",    "alpha", "nu_c",
                                                             "phi_c", "phi_v", "p0",    "gamma_p"};
constexpr std::array<std::string_view, kAllAnisotropyQuantityCount> kQuantityNames = {
    "beta_s",      "s_max",       "beta_F",      "F_max",
    "s_overshoot", "s_softening", "F_overshoot", "F_softening"};
constexpr std::array<std::string_view, 7> kJammingNames = {
    "nu_c_compression", "nu_c_decompression", "beta_v", "beta_d",
    "nu_c_shear",       "delta_shear",        "k_shear"};
constexpr int kSchemaVersion = 1;

// Every number of a parameter file, and of its messages, as a TOML float that reads back to the
// same double.
using common::toml_float;

bool is_rate_quantity(int q) {
  return q == static_cast<int>(AnisotropyQuantity::kBetaS) ||
         q == static_cast<int>(AnisotropyQuantity::kBetaF) ||
         q == static_cast<int>(AnisotropyQuantity::kSSoftening) ||
         q == static_cast<int>(AnisotropyQuantity::kFSoftening);
}

// Validation result: the offending parameter name and the message, or nothing.
struct Violation {
  std::string name;
  std::string message;
};

std::string describe(const Parameter& p) {
  return "parameter '" + p.name + "' = " + toml_float(p.value);
}

Violation make_violation(const Parameter& p, const std::string& requirement) {
  return Violation{p.name, describe(p) + ": " + requirement};
}

// Every value finite, within its bounds (which must be ordered and not NaN); std_error finite
// and >= 0.
std::optional<Violation> check_values_and_bounds(const ModelParameters& mp) {
  for (const Parameter& p : mp.parameters()) {
    if (!std::isfinite(p.value)) {
      return make_violation(p, "must be a finite number");
    }
    if (p.lower && std::isnan(*p.lower)) {
      return make_violation(p, "lower bound is NaN");
    }
    if (p.upper && std::isnan(*p.upper)) {
      return make_violation(p, "upper bound is NaN");
    }
    if (p.lower && p.upper && *p.lower > *p.upper) {
      return make_violation(p, "lower bound " + toml_float(*p.lower) + " exceeds upper bound " +
                                   toml_float(*p.upper));
    }
    if (p.lower && p.value < *p.lower) {
      return make_violation(p, "below its lower bound " + toml_float(*p.lower));
    }
    if (p.upper && p.value > *p.upper) {
      return make_violation(p, "above its upper bound " + toml_float(*p.upper));
    }
    if (p.std_error && !(std::isfinite(*p.std_error) && *p.std_error >= 0.0)) {
      return make_violation(p, "std_error must be finite and >= 0, is " + toml_float(*p.std_error));
    }
  }
  return std::nullopt;
}

// The domains of the isotropic laws (eqs. 2 to 4) and of the branch jamming densities.
std::optional<Violation> check_isotropic(const ModelParameters& mp) {
  const Parameter& C0 = mp.at("C0");
  const Parameter& C1 = mp.at("C1");
  const Parameter& alpha = mp.at("alpha");
  const Parameter& nu_c = mp.at("nu_c");
  const Parameter& phi_c = mp.at("phi_c");
  const Parameter& phi_v = mp.at("phi_v");
  const Parameter& p0 = mp.at("p0");
  const Parameter& gamma_p = mp.at("gamma_p");
  if (!(C0.value > 0.0)) {
    return make_violation(C0, "must be > 0 (isostatic coordination number, eq. 2)");
  }
  if (!(C1.value >= 0.0)) {
    return make_violation(C1, "must be >= 0 (prefactor of eq. 2)");
  }
  if (!(alpha.value > 0.0)) {
    return make_violation(alpha, "must be > 0 (exponent of eq. 2)");
  }
  if (!(nu_c.value > 0.0 && nu_c.value < 1.0)) {
    return make_violation(nu_c, "must lie in (0, 1) (jamming volume fraction)");
  }
  if (!(phi_c.value >= 0.0 && phi_c.value <= 1.0)) {
    return make_violation(phi_c, "must lie in [0, 1] (rattler fraction at jamming)");
  }
  if (!(phi_v.value >= 0.0)) {
    return make_violation(phi_v,
                          "must be >= 0 (the rattler fraction cannot grow with compression)");
  }
  if (!(p0.value > 0.0)) {
    return make_violation(p0, "must be > 0 (prefactor of eq. 4)");
  }
  const double max_strain = std::log(1.0 / nu_c.value);  // -eps_v at nu = 1
  if (!(gamma_p.value * max_strain < 1.0)) {
    return make_violation(gamma_p, "must be < 1/ln(1/nu_c) = " + toml_float(1.0 / max_strain) +
                                       " so that p* of eq. 4 stays positive up to nu = 1");
  }
  for (const Parameter* b : mp.branch_nu_c()) {
    if (!(b->value > 0.0 && b->value < 1.0)) {
      return make_violation(*b, "must lie in (0, 1) (jamming volume fraction of a branch)");
    }
  }
  return std::nullopt;
}

// The evolving law keeps nu_c between its start and its targets (each step is a convex
// combination of them): all in (0, 1) keeps it there. Lowers *lowest_nu_c to the lowest target.
std::optional<Violation> check_jamming_law(const ModelParameters& mp, double* lowest_nu_c) {
  if (mp.jamming_law() != JammingLaw::kEvolving) {
    return std::nullopt;
  }
  auto jp = [&mp](std::string_view n) -> const Parameter& {
    return mp.at(std::string(ModelParameters::kJammingPrefix) + std::string(n));
  };
  for (const char* n : {"nu_c_compression", "nu_c_decompression", "nu_c_shear"}) {
    if (!(jp(n).value > 0.0 && jp(n).value < 1.0)) {
      return make_violation(jp(n), "must lie in (0, 1) (a target of the jamming density)");
    }
    *lowest_nu_c = std::min(*lowest_nu_c, jp(n).value);
  }
  for (const char* n : {"beta_v", "beta_d", "k_shear"}) {
    if (!(jp(n).value >= 0.0)) {
      return make_violation(jp(n), "must be >= 0 (a rate of the evolution law of nu_c)");
    }
  }
  const double at_jamming = jp("nu_c_shear").value - jp("delta_shear").value;
  if (!(at_jamming > 0.0 && at_jamming < 1.0)) {
    return make_violation(jp("delta_shear"),
                          "nu_c_shear - delta_shear = " + toml_float(at_jamming) +
                              " must lie in (0, 1) (the shear target at jamming)");
  }
  *lowest_nu_c = std::min(*lowest_nu_c, at_jamming);
  return std::nullopt;
}

// The form f of quantity q over the whole jammed domain x in [0, x_max]: a rate > 0, a
// saturated anisotropy >= 0, finite everywhere.
std::optional<Violation> check_form(const ModelParameters& mp, int q, const Form<double>& f,
                                    double x_max) {
  const std::string qn(kQuantityNames[q]);
  const bool rate = is_rate_quantity(q);
  auto coef = [&](std::string_view c) -> const Parameter& {
    return mp.at(qn + "." + std::string(c));
  };
  const std::string what = rate ? " (a rate of the evolution law)" : " (a saturated anisotropy)";
  const std::string sign = rate ? "must be > 0" : "must be >= 0";
  switch (f.kind) {
    case FormKind::kConstant:
    case FormKind::kExponential:  // a exp(b x) has the sign of a at every nu
      if (rate ? !(f.c[0] > 0.0) : !(f.c[0] >= 0.0)) {
        return make_violation(coef("a"), sign + what);
      }
      break;
    case FormKind::kLinear: {
      const double end = f.c[0] + f.c[1] * x_max;
      if (!(f.c[0] >= 0.0)) {
        return make_violation(coef("a"), qn + "(nu_c) = a must be >= 0" + what);
      }
      if (!(end >= 0.0)) {
        return make_violation(
            coef("b"), qn + " = a + b x must stay >= 0 up to nu = 1, but a + b (1/nu_c - 1) = " +
                           toml_float(end));
      }
      if (rate && !(f.c[0] + end > 0.0)) {
        return make_violation(coef("a"), qn + " = a + b x must not vanish everywhere" + what);
      }
      break;
    }
    case FormKind::kPower: {
      if (!(f.c[2] >= 0.0)) {
        return make_violation(coef("x0"), "must be >= 0 (offset of the power form)");
      }
      if (f.c[2] == 0.0 && !(f.c[1] >= 0.0)) {
        return make_violation(coef("b"), "must be >= 0 when x0 = 0, otherwise " + qn +
                                             " = a x^b is infinite at jamming (set x0 > 0)");
      }
      if (rate ? !(f.c[0] > 0.0) : !(f.c[0] >= 0.0)) {
        return make_violation(coef("a"), sign + what);
      }
      // Monotone in x, so finite on the domain when finite at both ends (a falling power law
      // with a tiny x0 overflows at jamming).
      const double at_jamming = evaluate_form(f, 0.0);
      const double at_one = evaluate_form(f, x_max);
      if (!(std::isfinite(at_jamming) && std::isfinite(at_one))) {
        return make_violation(coef("b"),
                              qn + " = a (x + x0)^b must be finite for nu in [nu_c, 1], is " +
                                  toml_float(at_jamming) + " at jamming and " + toml_float(at_one) +
                                  " at nu = 1");
      }
      break;
    }
  }
  return std::nullopt;
}

std::optional<Violation> validate(const ModelParameters& mp) {
  if (auto v = check_values_and_bounds(mp)) {
    return v;
  }
  if (auto v = check_isotropic(mp)) {
    return v;
  }
  double lowest_nu_c = mp.at("nu_c").value;
  if (auto v = check_jamming_law(mp, &lowest_nu_c)) {
    return v;
  }
  // The anisotropy forms over the whole jammed domain x in [0, 1/nu_c - 1], nu_c as low as the
  // evolving law lets it go.
  const double x_max = 1.0 / lowest_nu_c - 1.0;
  const ModelCoefficients<double> m = mp.coefficients();
  const std::array<const Form<double>*, kAllAnisotropyQuantityCount> forms = {
      &m.aniso.beta_s,      &m.aniso.s_max,       &m.aniso.beta_F,      &m.aniso.F_max,
      &m.aniso.s_overshoot, &m.aniso.s_softening, &m.aniso.F_overshoot, &m.aniso.F_softening};
  for (int q = 0; q < kAllAnisotropyQuantityCount; ++q) {
    if (!mp.has_quantity(static_cast<AnisotropyQuantity>(q))) {
      continue;
    }
    if (auto v = check_form(mp, q, *forms[q], x_max)) {
      return v;
    }
  }
  return std::nullopt;
}

// Dotted TOML key of a parameter name.
std::string key_of(std::string_view name) {
  if (name.starts_with(ModelParameters::kJammingPrefix)) {
    return std::string(name);
  }
  if (name.starts_with(ModelParameters::kBranchPrefix)) {
    return "jamming.branches." + std::string(name.substr(ModelParameters::kBranchPrefix.size()));
  }
  for (const auto n : kIsotropicNames) {
    if (n == name) {
      return "isotropic." + std::string(name);
    }
  }
  return "anisotropy." + std::string(name);
}

std::string_view last_component(std::string_view name) {
  const auto dot = name.rfind('.');
  return dot == std::string_view::npos ? name : name.substr(dot + 1);
}

std::vector<std::string> strings(std::span<const std::string_view> names) {
  return {names.begin(), names.end()};
}

// The errors of the shared reader (demcal/common/toml_reader.hpp) as ParameterError, in the
// reader's form: "FILE:LINE: KEY: DETAIL" for a key (the line of its value, or of its table
// when the key is absent; DETAIL gives the value and what was expected), as the config layer
// reads; limits, syntax and the file as the reader writes them.
[[noreturn]] void raise_parameter_error(const common::TomlError& e) {
  throw ParameterError(e.key(), e.what());
}

// A parameter `entry` of table `t`: a plain number, or a table {value, fixed, lower, upper,
// std_error}. Any TOML number is taken (nan and inf too): validate() judges the values. Returns
// the line of the entry, for the errors of validate().
std::size_t read_parameter(common::TableReader& t, const std::string& entry, Parameter& p) {
  static const std::string kExpected = "a number or a table {value = ...}";
  const toml::node* n = t.node(entry);
  if (n == nullptr) {
    t.fail(entry, "missing, expected " + kExpected);
  }
  p.fixed = false;
  p.lower.reset();
  p.upper.reset();
  p.std_error.reset();
  if (n->is_number()) {
    p.value = *t.optional_number(entry);
    return t.line_of(entry);
  }
  if (!n->is_table()) {
    t.fail(entry, "got " + common::show_value(*n) + ", expected " + kExpected);
  }
  common::TableReader pt = t.table(entry);
  pt.accept({"value", "fixed", "lower", "upper", "std_error"});
  pt.finish();
  pt.require("value", "a number");
  p.value = *pt.optional_number("value");
  p.fixed = pt.boolean("fixed", false);
  p.lower = pt.optional_number("lower");
  p.upper = pt.optional_number("upper");
  p.std_error = pt.optional_number("std_error");
  return t.line_of(entry);
}

}  // namespace

ParameterError::ParameterError(std::string key, const std::string& what)
    : std::runtime_error(common::one_line(what)), key_(std::move(key)) {}

std::string_view quantity_name(AnisotropyQuantity q) {
  return kQuantityNames[static_cast<int>(q)];
}

std::span<const std::string_view> isotropic_parameter_names() {
  return kIsotropicNames;
}

std::string_view jamming_law_name(JammingLaw law) {
  return law == JammingLaw::kEvolving ? "evolving" : "constant";
}

std::optional<JammingLaw> parse_jamming_law(std::string_view name) {
  if (name == "constant") {
    return JammingLaw::kConstant;
  }
  if (name == "evolving") {
    return JammingLaw::kEvolving;
  }
  return std::nullopt;
}

std::span<const std::string_view> jamming_parameter_names() {
  return kJammingNames;
}

ModelParameters::ModelParameters() {
  auto add = [this](std::string_view name, double value, bool fixed = false) {
    Parameter p;
    p.name = std::string(name);
    p.value = value;
    p.fixed = fixed;
    parameters_.push_back(std::move(p));
  };
  add("C0", 6.0, true);
  add("C1", 8.164);
  add("alpha", 0.57);
  add("nu_c", 0.665);
  add("phi_c", 0.13);
  add("phi_v", 15.0);
  add("p0", 0.039);
  add("gamma_p", 0.011);
  const std::array<double, kAnisotropyQuantityCount> defaults = {15.0, 0.25, 10.0, 0.05};
  for (int q = 0; q < kAnisotropyQuantityCount; ++q) {
    forms_[q] = FormKind::kConstant;
    add(std::string(kQuantityNames[q]) + ".a", defaults[q]);
  }
  rebuild_index();
}

void ModelParameters::rebuild_index() {
  for (std::size_t k = 0; k < kJammingNames.size(); ++k) {
    jamming_index_[k] = jamming_law_ == JammingLaw::kEvolving
                            ? index(std::string(kJammingPrefix) + std::string(kJammingNames[k]))
                            : -1;
  }
  for (auto& row : form_index_) {
    row.fill(-1);
  }
  for (int q = 0; q < kAllAnisotropyQuantityCount; ++q) {
    if (!has_quantity(static_cast<AnisotropyQuantity>(q))) {
      continue;
    }
    const auto names = form_coefficient_names(forms_[q]);
    for (int k = 0; k < static_cast<int>(names.size()); ++k) {
      form_index_[q][k] = index(std::string(kQuantityNames[q]) + "." + std::string(names[k]));
    }
  }
}

int ModelParameters::index(std::string_view name) const {
  for (int i = 0; i < size(); ++i) {
    if (parameters_[i].name == name) {
      return i;
    }
  }
  return -1;
}

const Parameter& ModelParameters::at(std::string_view name) const {
  const int i = index(name);
  if (i < 0) {
    throw std::out_of_range("no model parameter named '" + std::string(name) + "'");
  }
  return parameters_[i];
}

Parameter& ModelParameters::at(std::string_view name) {
  return const_cast<Parameter&>(std::as_const(*this).at(name));
}

std::vector<double> ModelParameters::values() const {
  std::vector<double> v;
  v.reserve(parameters_.size());
  for (const auto& p : parameters_) {
    v.push_back(p.value);
  }
  return v;
}

void ModelParameters::set_values(std::span<const double> values) {
  if (values.size() != parameters_.size()) {
    throw std::invalid_argument("set_values: expected " + std::to_string(parameters_.size()) +
                                " values, got " + std::to_string(values.size()));
  }
  for (std::size_t i = 0; i < values.size(); ++i) {
    parameters_[i].value = values[i];
  }
}

void ModelParameters::set_form(AnisotropyQuantity q, FormKind kind,
                               std::span<const double> coefficients) {
  const int qi = static_cast<int>(q);
  if (!has_quantity(q)) {
    throw std::invalid_argument("set_form: " + std::string(kQuantityNames[qi]) +
                                " belongs to the overshoot law, which is not set (set_overshoot)");
  }
  const auto names = form_coefficient_names(kind);
  if (coefficients.size() != names.size()) {
    throw std::invalid_argument("set_form: the " + std::string(form_name(kind)) + " form of " +
                                std::string(kQuantityNames[qi]) + " takes " +
                                std::to_string(names.size()) + " coefficients, got " +
                                std::to_string(coefficients.size()));
  }
  const std::string prefix = std::string(kQuantityNames[qi]) + ".";
  // Remove the old coefficients, then insert the new ones where the quantity's block belongs:
  // after every isotropic parameter and every coefficient of an earlier quantity.
  std::erase_if(parameters_, [&](const Parameter& p) { return p.name.starts_with(prefix); });
  auto pos = parameters_.begin() + static_cast<std::ptrdiff_t>(kIsotropicNames.size());
  for (int earlier = 0; earlier < qi; ++earlier) {
    if (has_quantity(static_cast<AnisotropyQuantity>(earlier))) {
      pos += form_coefficient_count(forms_[earlier]);
    }
  }
  std::vector<Parameter> block;
  for (std::size_t k = 0; k < names.size(); ++k) {
    Parameter p;
    p.name = prefix + std::string(names[k]);
    p.value = coefficients[k];
    p.fixed = names[k] == "x0";
    block.push_back(std::move(p));
  }
  parameters_.insert(pos, block.begin(), block.end());
  forms_[qi] = kind;
  rebuild_index();
}

bool ModelParameters::has_quantity(AnisotropyQuantity q) const {
  const int qi = static_cast<int>(q);
  return qi < kAnisotropyQuantityCount || overshoot_[(qi - kAnisotropyQuantityCount) / 2];
}

void ModelParameters::set_overshoot(AnisotropyVariable v, bool on) {
  const int vi = static_cast<int>(v);
  if (overshoot_[vi] == on) {
    return;
  }
  const int first = kAnisotropyQuantityCount + 2 * vi;  // the overshoot, then the softening rate
  if (on) {
    overshoot_[vi] = true;
    forms_[first] = FormKind::kConstant;
    forms_[first + 1] = FormKind::kConstant;
    // Placeholders until set_form: the block goes in before the later quantities' coefficients.
    const std::array<double, 2> defaults = {0.0, 10.0};
    for (int k = 0; k < 2; ++k) {
      const std::string name = std::string(kQuantityNames[first + k]) + ".a";
      auto pos = parameters_.begin() + static_cast<std::ptrdiff_t>(kIsotropicNames.size());
      for (int earlier = 0; earlier < first + k; ++earlier) {
        if (has_quantity(static_cast<AnisotropyQuantity>(earlier))) {
          pos += form_coefficient_count(forms_[earlier]);
        }
      }
      Parameter p;
      p.name = name;
      p.value = defaults[k];
      parameters_.insert(pos, p);
    }
  } else {
    for (int k = 0; k < 2; ++k) {
      const std::string prefix = std::string(kQuantityNames[first + k]) + ".";
      std::erase_if(parameters_, [&](const Parameter& p) { return p.name.starts_with(prefix); });
      forms_[first + k] = FormKind::kConstant;
    }
    overshoot_[vi] = false;
  }
  rebuild_index();
}

void ModelParameters::set_jamming_law(JammingLaw law, std::span<const double> values) {
  const std::size_t want = law == JammingLaw::kEvolving ? kJammingNames.size() : 0;
  if (values.size() != want) {
    throw std::invalid_argument("set_jamming_law: the " + std::string(jamming_law_name(law)) +
                                " law takes " + std::to_string(want) + " values, got " +
                                std::to_string(values.size()));
  }
  std::erase_if(parameters_, [](const Parameter& p) { return p.name.starts_with(kJammingPrefix); });
  // After the anisotropy coefficients, before the branch values.
  auto pos = std::find_if(parameters_.begin(), parameters_.end(),
                          [](const Parameter& p) { return p.name.starts_with(kBranchPrefix); });
  std::vector<Parameter> block;
  for (std::size_t k = 0; k < want; ++k) {
    Parameter p;
    p.name = std::string(kJammingPrefix) + std::string(kJammingNames[k]);
    p.value = values[k];
    block.push_back(std::move(p));
  }
  parameters_.insert(pos, block.begin(), block.end());
  jamming_law_ = law;
  rebuild_index();
}

void ModelParameters::set_branch_nu_c(std::string_view branch, const Parameter& p) {
  if (branch.empty() || common::printable(std::string(branch), 200) != branch) {
    throw std::invalid_argument("set_branch_nu_c: a branch name must be non-empty printable text");
  }
  const std::string name = std::string(kBranchPrefix) + std::string(branch);
  Parameter q = p;
  q.name = name;
  const int i = index(name);
  if (i >= 0) {
    parameters_[i] = std::move(q);
    return;
  }
  // In the order of their names (the order a TOML table reads back in), after everything else.
  auto pos = std::find_if(parameters_.begin(), parameters_.end(), [&name](const Parameter& other) {
    return other.name.starts_with(kBranchPrefix) && other.name > name;
  });
  parameters_.insert(pos, std::move(q));
}

std::vector<const Parameter*> ModelParameters::branch_nu_c() const {
  std::vector<const Parameter*> out;
  for (const auto& p : parameters_) {
    if (p.name.starts_with(kBranchPrefix)) {
      out.push_back(&p);
    }
  }
  return out;
}

void ModelParameters::clear_branch_nu_c() {
  std::erase_if(parameters_, [](const Parameter& p) { return p.name.starts_with(kBranchPrefix); });
  rebuild_index();
}

ModelCoefficients<double> ModelParameters::coefficients() const {
  const std::vector<double> v = values();
  return unpack(v.data());
}

bool ModelParameters::is_valid(std::string* error) const {
  const auto violation = validate(*this);
  if (violation && error != nullptr) {
    *error = violation->message;
  }
  return !violation;
}

std::string ModelParameters::to_toml() const {
  std::ostringstream os;
  auto write_param_as = [&os](std::string_view key, const Parameter& p) {
    os << key << " = ";
    if (!p.fixed && !p.lower && !p.upper && !p.std_error) {
      os << toml_float(p.value) << "\n";
      return;
    }
    os << "{ value = " << toml_float(p.value);
    if (p.fixed) {
      os << ", fixed = true";
    }
    if (p.lower) {
      os << ", lower = " << toml_float(*p.lower);
    }
    if (p.upper) {
      os << ", upper = " << toml_float(*p.upper);
    }
    if (p.std_error) {
      os << ", std_error = " << toml_float(*p.std_error);
    }
    os << " }\n";
  };
  auto write_param = [&](const Parameter& p) { write_param_as(last_component(p.name), p); };
  os << "# demcal constitutive model parameters (format: docs/user-guide.md, \"Parameter file\";\n"
     << "# laws: docs/theory.md, \"Constitutive laws\").\n"
     << "schema_version = " << kSchemaVersion << "\n\n"
     << "[isotropic]\n";
  for (const auto name : kIsotropicNames) {
    write_param(at(name));
  }
  for (int q = 0; q < kAllAnisotropyQuantityCount; ++q) {
    if (!has_quantity(static_cast<AnisotropyQuantity>(q))) {
      continue;
    }
    const std::string qn(kQuantityNames[q]);
    os << "\n[anisotropy." << qn << "]\n"
       << "form = " << common::toml_basic_string(form_name(forms_[q])) << "\n";
    for (const auto c : form_coefficient_names(forms_[q])) {
      write_param(at(qn + "." + std::string(c)));
    }
  }
  if (jamming_law_ == JammingLaw::kEvolving) {
    os << "\n[jamming]\nlaw = " << common::toml_basic_string(jamming_law_name(jamming_law_))
       << "\n";
    for (const auto n : kJammingNames) {
      write_param(at(std::string(kJammingPrefix) + std::string(n)));
    }
  }
  const auto branches = branch_nu_c();
  if (!branches.empty()) {
    os << "\n[jamming.branches]\n";
    for (const Parameter* b : branches) {
      // Under its branch name as a quoted key (a test name may hold dots or anything else).
      write_param_as(common::toml_basic_string(b->name.substr(kBranchPrefix.size())), *b);
    }
  }
  if (!metadata_.empty()) {
    os << "\n[metadata]\n";
    for (const auto& [k, v] : metadata_) {
      os << common::toml_basic_string(k) << " = " << common::toml_basic_string(v) << "\n";
    }
  }
  return os.str();
}

namespace {

// Parameter name -> line of its entry, for validate()'s errors.
using EntryLines = std::map<std::string, std::size_t>;

// [isotropic]: the eight parameters, no other key.
void read_isotropic(common::TableReader& root, ModelParameters& mp, EntryLines& lines) {
  root.require("isotropic", "a table [isotropic]");
  common::TableReader iso = root.table("isotropic");
  iso.accept(strings(kIsotropicNames));
  iso.finish();
  for (const auto name : kIsotropicNames) {
    lines[std::string(name)] = read_parameter(iso, std::string(name), mp.at(name));
  }
}

// [anisotropy]: a table per quantity with its form and the form's coefficients. The overshoot
// law of a variable is on when either of its tables is there; both are then required.
void read_anisotropy(common::TableReader& root, ModelParameters& mp, EntryLines& lines) {
  root.require("anisotropy", "a table [anisotropy]");
  common::TableReader an = root.table("anisotropy");
  an.accept(strings(kQuantityNames));
  an.finish();
  for (int v = 0; v < 2; ++v) {
    const int first = kAnisotropyQuantityCount + 2 * v;
    if (an.has(std::string(kQuantityNames[first])) ||
        an.has(std::string(kQuantityNames[first + 1]))) {
      mp.set_overshoot(static_cast<AnisotropyVariable>(v), true);
    }
  }
  std::vector<std::string> form_names;
  for (const FormKind k :
       {FormKind::kConstant, FormKind::kLinear, FormKind::kPower, FormKind::kExponential}) {
    form_names.emplace_back(form_name(k));
  }
  for (int q = 0; q < kAllAnisotropyQuantityCount; ++q) {
    if (!mp.has_quantity(static_cast<AnisotropyQuantity>(q))) {
      continue;
    }
    const std::string qn(kQuantityNames[q]);
    an.require(qn, "a table [anisotropy." + qn + "]");
    common::TableReader qt = an.table(qn);
    qt.require("form", "one of " + common::quoted_list(form_names));
    const auto kind = parse_form_kind(qt.string("form", "", form_names));
    const auto names = form_coefficient_names(*kind);
    qt.accept(strings(names));
    qt.finish();
    const std::vector<double> zeros(names.size(), 0.0);
    mp.set_form(static_cast<AnisotropyQuantity>(q), *kind, zeros);
    for (const auto c : names) {
      const std::string name = qn + "." + std::string(c);
      lines[name] = read_parameter(qt, std::string(c), mp.at(name));
    }
  }
}

// [jamming], optional (files written before the jamming branches hold no branch values): the
// law with its parameters, and [jamming.branches].
void read_jamming(common::TableReader& root, ModelParameters& mp, EntryLines& lines) {
  if (!root.has("jamming")) {
    return;
  }
  common::TableReader jam = root.table("jamming");
  const auto law = *parse_jamming_law(jam.string("law", "constant", {"constant", "evolving"}));
  jam.accept({"branches"});
  if (law == JammingLaw::kEvolving) {
    jam.accept(strings(kJammingNames));
  }
  jam.finish();
  if (law == JammingLaw::kEvolving) {
    const std::vector<double> zeros(kJammingNames.size(), 0.0);
    mp.set_jamming_law(law, zeros);
    for (const auto n : kJammingNames) {
      const std::string name = std::string(ModelParameters::kJammingPrefix) + std::string(n);
      lines[name] = read_parameter(jam, std::string(n), mp.at(name));
    }
  }
  if (!jam.has("branches")) {
    return;
  }
  common::TableReader branches = jam.table("branches");
  for (const std::string& branch : branches.keys()) {
    if (branch.empty() || common::printable(branch, 200) != branch) {
      jam.fail("branches", "a branch name must be non-empty printable text, found \"" +
                               common::printable(branch, 60) + "\"");
    }
    Parameter p;
    const std::size_t line = read_parameter(branches, branch, p);
    mp.set_branch_nu_c(branch, p);
    lines[std::string(ModelParameters::kBranchPrefix) + branch] = line;
  }
}

}  // namespace

ModelParameters ModelParameters::from_toml(std::string_view text, std::string_view source) {
  const std::string src(source);
  // The limits of common::check_toml_text() first: toml++ recurses once per level of the document
  // without a limit (docs/parameter-file.md, "Limits").
  const toml::table doc = common::parse_toml(text, src, &raise_parameter_error);
  common::TableReader root(&doc, "", src, {}, &raise_parameter_error);
  // Unknown keys of each table are refused before its values are read. [calibration] belongs to
  // the calibration module (its report: docs/parameter-file.md); it is accepted here and not read.
  root.accept({"schema_version", "isotropic", "anisotropy", "jamming", "metadata", "calibration"});
  root.finish();
  const std::string schema = std::to_string(kSchemaVersion);
  (void)root.integer("schema_version", kSchemaVersion, kSchemaVersion, kSchemaVersion,
                     schema.c_str());

  ModelParameters mp;
  EntryLines lines;
  read_isotropic(root, mp, lines);
  read_anisotropy(root, mp, lines);
  read_jamming(root, mp, lines);
  if (root.has("metadata")) {
    common::TableReader md = root.table("metadata");
    for (const std::string& key : md.keys()) {
      mp.metadata_[key] = md.string(key, "");
    }
  }
  if (const auto violation = validate(mp)) {
    const auto it = lines.find(violation->name);
    raise_parameter_error(common::TomlError(src, it == lines.end() ? 0 : it->second,
                                            key_of(violation->name), violation->message));
  }
  return mp;
}

ModelParameters read_parameter_file(const std::filesystem::path& path) {
  const std::string text =
      common::read_text_file(path.string(), "parameter file", &raise_parameter_error);
  return ModelParameters::from_toml(text, path.string());
}

namespace {

// "FILE: WHAT: the system's reason", one line.
[[noreturn]] void throw_system_error(const std::string& file, const std::string& what, int err) {
  throw std::runtime_error(file + ": " + what + ": " + std::strerror(err));
}

// PATH.tmp while it is written: closed and removed on every way out (an error, an exception)
// unless commit() renamed it over the final name.
class TemporaryFile {
 public:
  explicit TemporaryFile(std::string path) : path_(std::move(path)) {
    // No symbolic link followed: PATH.tmp planted as a link would make the write land elsewhere.
    fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0666);
    if (fd_ < 0) {
      throw_system_error(path_, "cannot open for writing", errno);  // nothing created to remove
    }
  }
  TemporaryFile(const TemporaryFile&) = delete;
  TemporaryFile& operator=(const TemporaryFile&) = delete;
  ~TemporaryFile() {
    if (fd_ >= 0) {
      ::close(fd_);
    }
    if (!committed_) {
      ::unlink(path_.c_str());
    }
  }

  void write(std::string_view text) {
    while (!text.empty()) {
      const ssize_t n = ::write(fd_, text.data(), text.size());
      if (n < 0 && errno == EINTR) {
        continue;
      }
      if (n <= 0) {  // 0 cannot happen for a regular file; treat it as no space
        throw_system_error(path_, "cannot write", n < 0 ? errno : ENOSPC);
      }
      text.remove_prefix(static_cast<std::size_t>(n));
    }
  }

  // Data on the disk before the rename, so that a crash leaves the old file or the new one, never
  // a renamed file with nothing in it; close() reports late write errors (NFS, quotas).
  void commit(const std::string& final_path) {
    if (::fsync(fd_) != 0) {
      throw_system_error(path_, "cannot write (fsync)", errno);
    }
    const int fd = std::exchange(fd_, -1);
    if (::close(fd) != 0) {
      throw_system_error(path_, "cannot write (close)", errno);
    }
    if (::rename(path_.c_str(), final_path.c_str()) != 0) {
      throw_system_error(final_path, "cannot rename " + path_ + " to it", errno);
    }
    committed_ = true;
  }

 private:
  std::string path_;
  int fd_ = -1;
  bool committed_ = false;
};

}  // namespace

void write_text_file_atomically(const std::filesystem::path& path, const std::string& text) {
  TemporaryFile tmp(path.string() + ".tmp");
  tmp.write(text);
  tmp.commit(path.string());
  // The rename itself on the disk: best effort, the new file is in place either way.
  const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : ".";
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

void write_parameter_file(const ModelParameters& params, const std::filesystem::path& path) {
  write_text_file_atomically(path, params.to_toml());
}

}  // namespace demcal::constitutive
