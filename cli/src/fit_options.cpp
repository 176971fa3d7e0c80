#include "fit_options.hpp"

#include <algorithm>
#include <array>
#include <map>
#include <string_view>

#include "demcal/common/toml_reader.hpp"
#include "demcal/run/config_error.hpp"
#include "option_parsing.hpp"

namespace demcal::cli {

namespace {

namespace dcal = demcal::calibration;
namespace dc = demcal::constitutive;

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = text.find(',', start);
    const std::string part =
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (!part.empty()) {
      out.push_back(part);
    }
    if (comma == std::string::npos) {
      break;
    }
    start = comma + 1;
  }
  return out;
}

// Options whose value is a comma list: a [fit] array gives its elements. --fix and --free may
// also be repeated on the command line (one element each).
constexpr std::array<std::string_view, 5> kListOptions = {"--modes", "--anisotropy-modes",
                                                          "--quantities", "--fix", "--free"};

bool is_list_option(const std::string& name) {
  return std::find(kListOptions.begin(), kListOptions.end(), name) != kListOptions.end();
}

// "max_inertial_number" -> "--max-inertial-number".
std::string option_name(const std::string& key) {
  std::string name = "--";
  for (const char ch : key) {
    name += ch == '_' ? '-' : ch;
  }
  return name;
}

// "--max-inertial-number" -> "max_inertial_number".
std::string key_name(const std::string& option) {
  std::string key;
  for (const char ch : option.substr(2)) {
    key += ch == '-' ? '_' : ch;
  }
  return key;
}

}  // namespace

void add_fit_options(CLI::App& cmd, FitCliOptions& o) {
  cmd.add_option("--initial", o.initial,
                 "starting values, fixed flags and bounds (a parameter file)");
  cmd.add_option("--modes", o.modes, "modes of the isotropic fit, e.g. iso,uni")
      ->capture_default_str();
  cmd.add_option("--anisotropy-modes", o.anisotropy_modes, "modes whose shear curves are fitted")
      ->capture_default_str();
  cmd.add_option("--fix", o.fix, "hold NAME (or NAME=VALUE) fixed, e.g. C0=6");
  cmd.add_option("--free", o.free, "let NAME vary, e.g. C0");
  cmd.add_option("--global", o.global, "NLopt global start: on or off")->capture_default_str();
  cmd.add_option("--global-algorithm", o.global_algorithm, "crs2 or mlsl")->capture_default_str();
  cmd.add_option("--global-evaluations", o.global_evaluations,
                 "objective evaluations of the global stage (0: the default)");
  cmd.add_option("--seed", o.seed, "random seed of the global stage")->capture_default_str();
  cmd.add_option("--branch", o.branch, "both, compression or decompression")->capture_default_str();
  cmd.add_option("--nu-margin", o.nu_margin, "states need nu > nu_c_guess + margin")
      ->capture_default_str();
  cmd.add_option("--nu-c-guess", o.nu_c_guess, "jamming estimate (0: from the data)");
  cmd.add_option("--jammed-p-star", o.jammed_p_star,
                 "p* above which a state counts as jammed (for the estimate)")
      ->capture_default_str();
  cmd.add_option("--max-inertial-number", o.max_inertial_number,
                 "quasi-static filter (<= 0: off); default: the records' [quasi_static] "
                 "threshold, 1e-2 for records without one");
  cmd.add_option("--max-kinetic-ratio", o.max_kinetic_ratio,
                 "quasi-static filter on E_kin / E_el (<= 0: off); default: the records' "
                 "[quasi_static] threshold, 1e-2 for records without one");
  cmd.add_flag("--relaxed-only", o.relaxed_only, "only relaxed states (end of relaxations)");
  cmd.add_option("--nan-policy", o.nan_policy, "error or skip")->capture_default_str();
  cmd.add_option("--stress-column", o.stress_column, "stress ratio column")->capture_default_str();
  cmd.add_option("--fabric-column", o.fabric_column, "fabric anisotropy column")
      ->capture_default_str();
  cmd.add_option("--quantities", o.quantities, "isotropic quantities fitted")
      ->capture_default_str();
  cmd.add_option("--weighting", o.weighting, "isotropic residuals: relative or absolute")
      ->capture_default_str();
  cmd.add_option("--anisotropy-weighting", o.anisotropy_weighting,
                 "shear-curve residuals: relative or absolute")
      ->capture_default_str();
  cmd.add_option("--loss", o.loss, "robust loss: none, huber or cauchy")->capture_default_str();
  cmd.add_option("--loss-scale", o.loss_scale, "scale of the robust loss")->capture_default_str();
  cmd.add_option("--criterion", o.criterion, "form selection: aic or bic")->capture_default_str();
  cmd.add_option("--power-x0", o.power_x0,
                 "offset x0 of the power form a (x + x0)^b: X >= 0 held (X > 0 lets it fall), "
                 "or fit")
      ->capture_default_str();
  cmd.add_flag("--no-anisotropy", o.no_anisotropy, "skip the anisotropy block");
}

void mark_command_line_sources(const CLI::App& cmd, FitCliOptions& o) {
  if (cmd.count("--max-inertial-number") > 0) {
    o.max_inertial_number_source = "command line";
  }
  if (cmd.count("--max-kinetic-ratio") > 0) {
    o.max_kinetic_ratio_source = "command line";
  }
}

void apply_fit_settings(const std::vector<run::FitSetting>& settings,
                        const std::string& config_source, FitCliOptions& o) {
  std::map<std::string, std::string> where;  // option -> "CONFIG:LINE: fit.KEY"
  for (const run::FitSetting& s : settings) {
    const std::string label = s.location + ": fit." + s.key;
    auto fail = [&label](const std::string& what) { throw run::ConfigError(label + ": " + what); };
    // The option table itself, on an application of its own, bound to `o`.
    CLI::App app;
    add_fit_options(app, o);
    const std::string name = option_name(s.key);
    const CLI::Option* opt =
        s.key.find('-') == std::string::npos ? app.get_option_no_throw(name) : nullptr;
    if (opt == nullptr) {
      std::vector<std::string> keys;
      for (const CLI::Option* cand : app.get_options()) {
        if (!cand->get_lnames().empty()) {
          keys.push_back(key_name(std::string("--") + cand->get_lnames().front()));
        }
      }
      const std::string best = common::nearest_key(s.key, keys);
      fail("unknown fit option (the keys are the options of demcal fit, with _ for -" +
           (best.empty() ? std::string(")") : std::string("); did you mean 'fit.") + best + "'?"));
    }
    std::vector<std::string> args;       // the command line of this one option
    if (opt->get_expected_max() == 0) {  // a flag
      if (!s.is_boolean) {
        fail(std::string("got \"") + s.values.front() + "\", expected true or false");
      }
      if (s.values.front() == "true") {
        args.push_back(name);
      }
    } else {
      if (s.is_boolean) {
        fail(std::string("got ") + s.values.front() + ", expected " + opt->get_description());
      }
      if (s.is_array && !is_list_option(name)) {
        fail("got an array, expected a single value");
      }
      if (s.is_array && s.values.empty()) {
        fail("got an empty array, expected at least one value");
      }
      std::string joined;
      for (const std::string& v : s.values) {
        if (!joined.empty()) {
          joined += ',';
        }
        joined += v;
      }
      args = {name, joined};
    }
    try {
      std::reverse(args.begin(), args.end());  // CLI11 takes the words last first
      app.parse(args);
    } catch (const CLI::ParseError& e) {
      fail(e.what());
    }
    where[name] = label;
    if (name == "--max-inertial-number") {
      o.max_inertial_number_source = config_source + " [fit]";
    }
    if (name == "--max-kinetic-ratio") {
      o.max_kinetic_ratio_source = config_source + " [fit]";
    }
  }
  o.context = config_source + ": fit";
  o.name_of = [where, config_source](const std::string& option) {
    const auto it = where.find(option);
    return it != where.end() ? it->second : config_source + ": fit." + key_name(option);
  };
}

namespace {

// The state selection as given: lists split at commas, a nu_c guess of 0 left to the data.
dcal::SelectionOptions selection_options(const FitCliOptions& o) {
  dcal::SelectionOptions s;
  s.modes = split_list(o.modes);
  s.anisotropy_modes = split_list(o.anisotropy_modes);
  s.branch = o.branch;
  s.nu_margin = o.nu_margin;
  if (o.nu_c_guess > 0.0) {
    s.nu_c_guess = o.nu_c_guess;
  }
  s.jammed_p_star = o.jammed_p_star;
  s.max_inertial_number = o.max_inertial_number;
  s.max_kinetic_ratio = o.max_kinetic_ratio;
  s.max_inertial_number_source = o.max_inertial_number_source;
  s.max_kinetic_ratio_source = o.max_kinetic_ratio_source;
  s.relaxed_only = o.relaxed_only;
  s.nan_policy = o.nan_policy;
  s.stress_column = o.stress_column;
  s.fabric_column = o.fabric_column;
  return s;
}

// The options given by name, each checked in this order (the first wrong one is the error,
// naming its option through o.name_of).
struct NamedChoices {
  dcal::Weighting weighting;
  dcal::Weighting anisotropy_weighting;
  dcal::LossKind loss;
  dcal::Criterion criterion;
  dcal::GlobalAlgorithm global_algorithm;
  bool global;
};

NamedChoices named_choices(const FitCliOptions& o) {
  const auto& name = o.name_of;
  const auto w = dcal::parse_weighting(o.weighting);
  if (!w) {
    fail_option(name("--weighting"), "expected relative or absolute, got \"" + o.weighting + "\"");
  }
  const auto aw = dcal::parse_weighting(o.anisotropy_weighting);
  if (!aw) {
    fail_option(name("--anisotropy-weighting"),
                "expected relative or absolute, got \"" + o.anisotropy_weighting + "\"");
  }
  const auto loss = dcal::parse_loss(o.loss);
  if (!loss) {
    fail_option(name("--loss"), "expected none, huber or cauchy, got \"" + o.loss + "\"");
  }
  const auto crit = dcal::parse_criterion(o.criterion);
  if (!crit) {
    fail_option(name("--criterion"), "expected aic or bic, got \"" + o.criterion + "\"");
  }
  const auto alg = dcal::parse_global_algorithm(o.global_algorithm);
  if (!alg) {
    fail_option(name("--global-algorithm"),
                "expected crs2 or mlsl, got \"" + o.global_algorithm + "\"");
  }
  if (o.global != "on" && o.global != "off") {
    fail_option(name("--global"), "expected on or off, got \"" + o.global + "\"");
  }
  return NamedChoices{*w, *aw, *loss, *crit, *alg, o.global == "on"};
}

// --quantities: which of C_star, phi_r and p_star the isotropic block fits; another name is an
// error naming the option.
void set_quantities(const FitCliOptions& o, dcal::IsotropicOptions& iso) {
  const auto q = split_list(o.quantities);
  for (const auto& n : q) {
    if (n != "C_star" && n != "phi_r" && n != "p_star") {
      fail_option(o.name_of("--quantities"),
                  "unknown quantity \"" + n + "\" (expected C_star, phi_r, p_star)");
    }
  }
  auto has = [&q](const char* n) { return std::find(q.begin(), q.end(), n) != q.end(); };
  iso.fit_C_star = has("C_star");
  iso.fit_phi_r = has("phi_r");
  iso.fit_p_star = has("p_star");
}

// CalibrationOptions::is_valid() as a usage error: "selection.nu_margin must lie in [0, 0.5), is
// 0.7" names the option of its field (--nu-margin) where there is one, else o.context.
void check_calibration_options(const dcal::CalibrationOptions& c, const FitCliOptions& o) {
  std::string error;
  if (c.is_valid(&error)) {
    return;
  }
  const std::string field = error.substr(0, error.find_first_of(" :"));
  const std::string option = option_name(field.substr(field.find('.') + 1));
  CLI::App app;
  FitCliOptions table;
  add_fit_options(app, table);
  if (app.get_option_no_throw(option) != nullptr) {
    fail_option(o.name_of(option), error);
  }
  throw run::ConfigError(o.context.empty() ? error : o.context + ": " + error);
}

}  // namespace

dcal::CalibrationOptions build_fit_options(const FitCliOptions& o) {
  dcal::CalibrationOptions c;
  c.selection = selection_options(o);
  const NamedChoices choice = named_choices(o);
  c.isotropic.weighting = choice.weighting;
  c.anisotropy.weighting = choice.anisotropy_weighting;
  c.anisotropy.criterion = choice.criterion;
  if (o.power_x0 == "fit") {
    c.anisotropy.fit_power_x0 = true;
  } else {
    c.anisotropy.power_x0 = parse_number(o.power_x0, o.name_of("--power-x0"));
  }
  c.anisotropy.enabled = !o.no_anisotropy;
  for (auto* solver : {&c.isotropic.solver, &c.anisotropy.solver}) {
    solver->loss = choice.loss;
    solver->loss_scale = o.loss_scale;
    solver->global.enabled = choice.global;
    solver->global.algorithm = choice.global_algorithm;
    solver->global.seed = o.seed;
    if (o.global_evaluations > 0) {
      solver->global.max_evaluations = o.global_evaluations;
    }
  }
  set_quantities(o, c.isotropic);
  check_calibration_options(c, o);
  return c;
}

dc::ModelParameters initial_parameters(const FitCliOptions& o) {
  dc::ModelParameters params;
  if (!o.initial.empty()) {
    params = dc::read_parameter_file(o.initial);
  }
  for (const auto& entry : o.fix) {
    for (const auto& item : split_list(entry)) {
      const auto eq = item.find('=');
      const std::string n = item.substr(0, eq);
      if (params.index(n) < 0) {
        fail_option(o.name_of("--fix"), "no parameter named '" + n + "'");
      }
      dc::Parameter& p = params.at(n);
      if (eq != std::string::npos) {
        p.value = parse_number(std::string_view(item).substr(eq + 1), o.name_of("--fix") + " " + n);
      }
      p.fixed = true;
    }
  }
  for (const auto& entry : o.free) {
    for (const auto& n : split_list(entry)) {
      if (params.index(n) < 0) {
        fail_option(o.name_of("--free"), "no parameter named '" + n + "'");
      }
      params.at(n).fixed = false;
    }
  }
  return params;
}

ConfigFit config_fit(const run::SimulationConfig& config) {
  FitCliOptions o;
  apply_fit_settings(config.fit, config.source, o);
  ConfigFit fit;
  fit.options = build_fit_options(o);
  fit.initial = initial_parameters(o);
  return fit;
}

}  // namespace demcal::cli
