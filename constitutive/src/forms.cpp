#include "demcal/constitutive/forms.hpp"

namespace demcal::constitutive {

namespace {

constexpr std::array<std::string_view, 1> kConstantNames = {"a"};
constexpr std::array<std::string_view, 2> kLinearNames = {"a", "b"};
constexpr std::array<std::string_view, 3> kPowerNames = {"a", "b", "x0"};

}  // namespace

std::string_view form_name(FormKind kind) {
  switch (kind) {
    case FormKind::kConstant:
      return "constant";
    case FormKind::kLinear:
      return "linear";
    case FormKind::kPower:
      return "power";
    case FormKind::kExponential:
      return "exponential";
  }
  return "constant";
}

std::optional<FormKind> parse_form_kind(std::string_view name) {
  if (name == "constant") {
    return FormKind::kConstant;
  }
  if (name == "linear") {
    return FormKind::kLinear;
  }
  if (name == "power") {
    return FormKind::kPower;
  }
  if (name == "exponential") {
    return FormKind::kExponential;
  }
  return std::nullopt;
}

int form_coefficient_count(FormKind kind) {
  return static_cast<int>(form_coefficient_names(kind).size());
}

std::span<const std::string_view> form_coefficient_names(FormKind kind) {
  switch (kind) {
    case FormKind::kConstant:
      return kConstantNames;
    case FormKind::kLinear:
      return kLinearNames;
    case FormKind::kPower:
      return kPowerNames;
    case FormKind::kExponential:
      return kLinearNames;  // a, b
  }
  return kConstantNames;
}

}  // namespace demcal::constitutive
