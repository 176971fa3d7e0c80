// `demcal predict`: integrate the constitutive model along a strain path with the material-point
// driver and write the series the DEM records as CSV. docs/user-guide.md, "demcal predict".
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "demcal/common/number_format.hpp"
#include "demcal/constitutive/driver.hpp"
#include "demcal/constitutive/parameters.hpp"
#include "option_parsing.hpp"
#include "output_lock.hpp"

namespace demcal::cli {

namespace {

namespace dc = demcal::constitutive;

struct PredictOptions {
  std::string params;
  std::string output;
  std::string write_defaults;
  std::string path;
  std::string direction;
  std::optional<double> nu_max;
  std::optional<double> eps_dev;
  std::optional<double> strain;
  bool reverse = false;
  std::optional<double> reverse_to;
  std::vector<std::string> segments;
  std::string reference_direction;
  double nu0 = 0.673;
  double s0 = 0.0;
  double F0 = 0.0;
  std::optional<double> nu_c0;
  double max_increment = 1e-3;
};

// "iso", "uni", "d2", "d3" or "a,b,c" (positive = compression).
dc::Vector3 parse_direction(std::string_view text, const std::string& option) {
  if (const auto mode = dc::parse_mode(text)) {
    return dc::mode_direction(*mode);
  }
  dc::Vector3 d{};
  std::size_t start = 0;
  for (int i = 0; i < 3; ++i) {
    const std::size_t comma = text.find(',', start);
    if ((i < 2) != (comma != std::string_view::npos)) {
      fail_option(
          option,
          "expected iso, uni, d2, d3 or three comma-separated numbers \"dx,dy,dz\", got \"" +
              std::string(text) + "\"");
    }
    const std::string_view part = text.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    d[i] = parse_number(part, option);
    start = comma + 1;
  }
  if (d == dc::Vector3{0.0, 0.0, 0.0}) {
    fail_option(option, "the direction must not be zero");
  }
  return d;
}

bool changes_volume(const dc::Vector3& d) {
  return std::abs(d[0] + d[1] + d[2]) > 1e-12 * std::max(1.0, dc::deviatoric_norm(d));
}

double volume_fraction_after(const dc::StrainSegment& s, double nu) {
  return nu * std::exp(-dc::volumetric_rate(s.direction) * s.magnitude);
}

void check_volume_fraction(double nu, const std::string& option) {
  if (!(nu > 0.0 && nu < 1.0)) {
    fail_option(option, common::shortest_number(nu) + " must lie in (0, 1)");
  }
}

// --segment MODE:AMOUNT with AMOUNT a signed strain magnitude e, "nu=V" (to volume fraction V) or
// "dev=E" (signed deviatoric strain E).
dc::StrainSegment parse_segment(const std::string& spec, double nu_now, int index) {
  const std::string option = "--segment " + std::to_string(index + 1) + " (\"" + spec + "\")";
  const auto colon = spec.rfind(':');
  if (colon == std::string::npos) {
    fail_option(option, "expected DIRECTION:AMOUNT, e.g. uni:nu=0.82, d2:dev=0.3 or -1,0,1:0.1");
  }
  const dc::Vector3 d = parse_direction(std::string_view(spec).substr(0, colon), option);
  const std::string amount = spec.substr(colon + 1);
  try {
    if (amount.rfind("nu=", 0) == 0) {
      const double target = parse_number(std::string_view(amount).substr(3), option);
      check_volume_fraction(target, option);
      return dc::segment_to_volume_fraction(d, nu_now, target, spec);
    }
    if (amount.rfind("dev=", 0) == 0) {
      return dc::segment_by_deviatoric_strain(
          d, parse_number(std::string_view(amount).substr(4), option), spec);
    }
  } catch (const std::invalid_argument& e) {
    fail_option(option, e.what());
  }
  return dc::StrainSegment{d, parse_number(amount, option), spec};
}

// The loading segment of --path/--direction and its optional reversal.
std::vector<dc::StrainSegment> preset_path(const PredictOptions& o) {
  const bool by_mode = !o.path.empty();
  const std::string dir_option = by_mode ? "--path" : "--direction";
  const dc::Vector3 d = parse_direction(by_mode ? o.path : o.direction, dir_option);
  if (by_mode && !dc::parse_mode(o.path)) {
    fail_option("--path", "expected iso, uni, d2 or d3");
  }
  const bool volumetric = changes_volume(d);
  const int given = (o.nu_max ? 1 : 0) + (o.eps_dev ? 1 : 0) + (o.strain ? 1 : 0);
  if (given > 1) {
    fail_option("--nu-max/--eps-dev/--strain", "give at most one of them");
  }

  std::vector<dc::StrainSegment> path;
  try {
    if (o.strain) {
      path.push_back({d, *o.strain, "load"});
    } else if (o.eps_dev) {
      if (dc::deviatoric_norm(d) <= 1e-12) {
        fail_option("--eps-dev", "the direction has no deviatoric part; use --nu-max or --strain");
      }
      path.push_back(dc::segment_by_deviatoric_strain(d, *o.eps_dev, "load"));
    } else if (volumetric) {
      const double target = o.nu_max.value_or(0.82);
      check_volume_fraction(target, "--nu-max");
      path.push_back(dc::segment_to_volume_fraction(d, o.nu0, target, "load"));
    } else {
      if (o.nu_max) {
        fail_option("--nu-max", "the direction conserves volume; use --eps-dev or --strain");
      }
      path.push_back(dc::segment_by_deviatoric_strain(d, 0.5, "load"));
    }
  } catch (const std::invalid_argument& e) {
    fail_option(dir_option, e.what());
  }

  if (o.reverse) {
    const dc::StrainSegment& load = path.front();
    if (volumetric) {
      const double nu_end = volume_fraction_after(load, o.nu0);
      const double target = o.reverse_to.value_or(o.nu0);
      check_volume_fraction(target, "--reverse-to");
      try {
        path.push_back(dc::segment_to_volume_fraction(d, nu_end, target, "reverse"));
      } catch (const std::invalid_argument& e) {
        fail_option("--reverse-to", e.what());
      }
      if (path.back().magnitude * load.magnitude > 0.0) {
        fail_option("--reverse-to",
                    "volume fraction " + common::shortest_number(target) +
                        " lies beyond the end of loading, not back toward the start");
      }
    } else {
      const double loaded = load.magnitude * dc::deviatoric_norm(d);  // signed eps_dev reached
      const double target = o.reverse_to.value_or(-loaded);
      if ((target - loaded) * loaded >= 0.0) {
        fail_option("--reverse-to", "deviatoric strain " + common::shortest_number(target) +
                                        " does not lie back toward the start from " +
                                        common::shortest_number(loaded));
      }
      path.push_back(dc::segment_by_deviatoric_strain(d, target - loaded, "reverse"));
    }
  } else if (o.reverse_to) {
    fail_option("--reverse-to", "needs --reverse");
  }
  return path;
}

// A failure to write is an output error (exit code 1), not a usage error.
void write_atomically(const std::filesystem::path& out, const dc::Prediction& pred) {
  const std::filesystem::path tmp = out.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) {
      throw std::runtime_error("cannot open " + tmp.string() + " for writing");
    }
    dc::write_csv(f, pred);
    f.flush();
    if (!f) {
      throw std::runtime_error("write to " + tmp.string() + " failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, out, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error("cannot rename " + tmp.string() + " to " + out.string());
  }
}

// --write-defaults (written first), then the checks of PARAMS, --output and --nu0 before anything
// is read. False when the defaults were all that was asked for.
bool write_defaults_and_check(const PredictOptions& o) {
  if (!o.write_defaults.empty()) {
    dc::write_parameter_file(dc::ModelParameters{}, o.write_defaults);
    std::cout << "wrote the default parameters to " << o.write_defaults << "\n";
    if (o.params.empty()) {
      return false;
    }
  }
  if (o.params.empty()) {
    fail_option("PARAMS", "a parameter file is required (or --write-defaults FILE)");
  }
  if (o.output.empty()) {
    fail_option("--output", "required");
  }
  const std::string ext = std::filesystem::path(o.output).extension().string();
  if (ext == ".h5" || ext == ".hdf5") {
    fail_option("--output",
                "predict writes CSV only (HDF5 records hold DEM runs, not model paths); give a "
                ".csv file");
  }
  check_volume_fraction(o.nu0, "--nu0");
  return true;
}

// The strain path: the --segment list (each from the volume fraction where the one before ends),
// or the preset of --path/--direction; mixing the two is a usage error.
std::vector<dc::StrainSegment> strain_path(const PredictOptions& o) {
  if (o.segments.empty()) {
    if (o.path.empty() == o.direction.empty()) {
      fail_option("--path", "give exactly one of --path, --direction or --segment");
    }
    return preset_path(o);
  }
  if (!o.path.empty() || !o.direction.empty()) {
    fail_option("--segment", "cannot be combined with --path or --direction");
  }
  if (o.nu_max || o.eps_dev || o.strain || o.reverse || o.reverse_to) {
    fail_option("--segment", "cannot be combined with --nu-max, --eps-dev, --strain or --reverse");
  }
  std::vector<dc::StrainSegment> path;
  double nu = o.nu0;
  for (std::size_t i = 0; i < o.segments.size(); ++i) {
    path.push_back(parse_segment(o.segments[i], nu, static_cast<int>(i)));
    nu = volume_fraction_after(path.back(), nu);
  }
  return path;
}

// The driver's options from the command line, checked (DriverOptions::is_valid): an invalid one
// is a usage error naming the command-line option it came from.
dc::DriverOptions driver_options(const PredictOptions& o) {
  dc::DriverOptions opt;
  opt.nu0 = o.nu0;
  opt.max_strain_increment = o.max_increment;
  opt.s0 = o.s0;
  opt.F0 = o.F0;
  if (o.nu_c0) {
    check_volume_fraction(*o.nu_c0, "--nu-c0");
    opt.nu_c0 = o.nu_c0;
  }
  if (!o.reference_direction.empty()) {
    opt.reference_direction = parse_direction(o.reference_direction, "--reference-direction");
  }
  std::string error;
  if (!opt.is_valid(&error)) {
    if (error.rfind("max_strain_increment", 0) == 0) {
      fail_option("--max-increment", error);
    }
    if (error.rfind("reference_direction", 0) == 0) {
      fail_option("--reference-direction", error);
    }
    fail_option("options", error);
  }
  return opt;
}

// Integrates the model along the path of `o` and writes the CSV (docs/user-guide.md, "demcal
// predict"); usage errors are ConfigError, a failed write a runtime_error.
void run_predict(const PredictOptions& o) {
  if (!write_defaults_and_check(o)) {
    return;
  }
  const std::filesystem::path out(o.output);
  const OutputLock lock(o.output);
  const dc::ModelParameters params = dc::read_parameter_file(o.params);
  const std::vector<dc::StrainSegment> path = strain_path(o);
  const dc::Prediction pred = dc::predict(params, path, driver_options(o));
  if (pred.max_off_axis_fraction > 1e-9) {
    std::cerr << "demcal: warning: the path is not coaxial with the reference loading direction "
                 "(largest off-axis fraction "
              << pred.max_off_axis_fraction
              << "); the scalar anisotropy model uses only the projection on it\n";
  }
  write_atomically(out, pred);
  const dc::PointSample& last = pred.samples.back();
  std::cout << "wrote " << pred.samples.size() << " rows to " << out.string() << " (" << path.size()
            << " segment" << (path.size() == 1 ? "" : "s") << "; final nu = " << last.nu
            << ", p* = " << last.p_star << ", s = " << last.s << ", C* = " << last.C_star
            << ", nu_c = " << last.nu_c << ")\n";
}

}  // namespace

void add_predict_command(CLI::App& app) {
  auto opts = std::make_shared<PredictOptions>();
  CLI::App* cmd = app.add_subcommand(
      "predict",
      "Integrate the constitutive model along a strain path (material-point driver); write CSV");
  cmd->add_option("PARAMS", opts->params, "Parameter file (TOML; docs/user-guide.md)");
  cmd->add_option("-o,--output", opts->output, "Output file (.csv), written atomically");
  cmd->add_option("--write-defaults", opts->write_defaults,
                  "Write the default parameter file (paper values) to this path");
  cmd->add_option("--path", opts->path, "Deformation mode: iso, uni, d2 or d3");
  cmd->add_option("--direction", opts->direction,
                  "Any diagonal direction \"dx,dy,dz\" (positive = compression)");
  cmd->add_option("--nu0", opts->nu0, "Volume fraction at the start")->capture_default_str();
  cmd->add_option("--nu-max", opts->nu_max,
                  "Target volume fraction of the loading (volume-changing paths; default 0.82)");
  cmd->add_option("--eps-dev", opts->eps_dev,
                  "Target deviatoric strain (eq. 7) of the loading (default 0.5 for d2, d3)");
  cmd->add_option("--strain", opts->strain, "Signed strain magnitude e of the loading instead");
  cmd->add_flag("--reverse", opts->reverse, "Add a reversal after the loading");
  cmd->add_option("--reverse-to", opts->reverse_to,
                  "End of the reversal: a volume fraction (volume-changing paths, default nu0) "
                  "or a signed deviatoric strain (isochoric paths, default minus the loading)");
  cmd->add_option("--segment", opts->segments,
                  "A path segment DIRECTION:AMOUNT (repeatable, in order), DIRECTION = iso, uni, "
                  "d2, d3 or dx,dy,dz; AMOUNT = signed strain e, nu=V or dev=E")
      ->allow_extra_args(false);
  cmd->add_option("--reference-direction", opts->reference_direction,
                  "Loading direction along which s and F_d count positive (default: the first "
                  "deviatoric segment)");
  cmd->add_option("--s0", opts->s0, "Initial stress ratio")->capture_default_str();
  cmd->add_option("--F0", opts->F0, "Initial fabric anisotropy")->capture_default_str();
  cmd->add_option("--nu-c0", opts->nu_c0,
                  "Jamming density at the start (default: nu_c of the parameter file; e.g. "
                  "nu_c.decompression of [jamming.branches] for a state of the decompression)");
  cmd->add_option("--max-increment", opts->max_increment,
                  "Largest strain increment |d eps_ii| of one step")
      ->capture_default_str();
  cmd->callback([opts] { run_predict(*opts); });
}

}  // namespace demcal::cli
