#include "figures.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include <fmt/format.h>

#include "demcal/common/printable.hpp"
#include "demcal/constitutive/driver.hpp"
#include "demcal/constitutive/forms.hpp"
#include "demcal/constitutive/laws.hpp"
#include "util.hpp"

namespace demcal::report::detail {

namespace {

namespace dc = demcal::constitutive;
using records::Mode;
using records::TestRecord;
// The records' standard columns (records/schema.hpp).
using RC = records::Column;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Colours for series of one kind (one per test or per volume fraction).
constexpr std::array<const char*, 10> kPalette = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e",
                                                  "#9467bd", "#8c564b", "#e377c2", "#17becf",
                                                  "#bcbd22", "#7f7f7f"};
constexpr const char* kIsoColour = "#1f77b4";
constexpr const char* kUniColour = "#2ca02c";
constexpr const char* kD2Colour = "#d62728";
constexpr const char* kD3Colour = "#ff7f0e";
constexpr const char* kPrepareColour = "#7f7f7f";
constexpr const char* kCustomColour = "#9467bd";
constexpr const char* kPaperColour = "#888888";

const std::vector<double>* col(const TestRecord& t, RC column) {
  return t.series.has(column) ? &t.series.at(column).values : nullptr;
}

double at(const std::vector<double>* c, std::size_t k) {
  return c && k < c->size() ? (*c)[k] : kNaN;
}

std::string nu_label(double nu) {
  return fmt::format("ν = {:.3f}", nu);
}

// Colour and legend title of a test's mode.
struct ModeStyle {
  const char* colour;
  const char* title;
};
ModeStyle style_of(Mode mode) {
  switch (mode) {
    case Mode::kPrepare:
      return {kPrepareColour, "preparation"};
    case Mode::kIso:
      return {kIsoColour, "ISO"};
    case Mode::kUni:
      return {kUniColour, "UNI"};
    case Mode::kD2:
      return {kD2Colour, "D2"};
    case Mode::kD3:
      return {kD3Colour, "D3"};
    case Mode::kCustom:
      break;
  }
  return {kCustomColour, "custom"};
}

// The name of a state set of figures 2 and 3: the mode's name and a suffix ("iso_load").
std::string set_name(Mode mode, std::string_view suffix) {
  return std::string(records::to_string(mode)).append(suffix);
}

// Rows of the shear stage of a deviatoric test: stage >= 1 when a stage column says so, else all.
std::vector<std::size_t> shear_rows(const TestRecord& t) {
  std::vector<std::size_t> rows;
  const auto* stage = col(t, RC::kStage);
  const std::size_t n = t.series.rows();
  bool staged = false;
  if (stage) {
    for (const double s : *stage) {
      staged = staged || s >= 1.0;
    }
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (!staged || (*stage)[k] >= 1.0) {
      rows.push_back(k);
    }
  }
  return rows;
}

// Loading (true) or unloading rows of ISO and UNI: stage 0 loads; without a stage column the
// rows up to the largest volume fraction load.
std::vector<bool> loading_flags(const TestRecord& t) {
  const std::size_t n = t.series.rows();
  std::vector<bool> loading(n, true);
  if (const auto* stage = col(t, RC::kStage)) {
    for (std::size_t k = 0; k < n; ++k) {
      loading[k] = (*stage)[k] < 0.5;
    }
  } else if (const auto* nu = col(t, RC::kNu); nu && !nu->empty()) {
    const auto top =
        static_cast<std::size_t>(std::max_element(nu->begin(), nu->end()) - nu->begin());
    for (std::size_t k = top + 1; k < n; ++k) {
      loading[k] = false;
    }
  }
  return loading;
}

// The scalar stress ratio and fabric anisotropy columns, signed where available.
const std::vector<double>* stress_ratio(const TestRecord& t) {
  if (const auto* c = col(t, RC::kSSigned)) {
    return c;
  }
  return col(t, RC::kS);
}
const std::vector<double>* fabric_column(const TestRecord& t) {
  if (const auto* c = col(t, RC::kFSigned)) {
    return c;
  }
  return col(t, RC::kFRatio);
}

// The gnuplot script of one figure: a preamble that renders every format of `formats`, the
// body (settings and plot commands), and the end of the loop.
class Script {
 public:
  Script(const FigureInfo& info, const ReportOptions& o) {
    head_ << "# " << info.title << "\n";
    std::istringstream cap(info.caption);
    for (std::string line; std::getline(cap, line);) {
      head_ << "# " << line << "\n";
    }
    head_ << "#\n# Written by demcal report. Re-render in this folder with\n"
          << "#   gnuplot " << info.script << "\n"
          << "# which writes " << info.id << ".png and " << info.id << ".svg; variables change"
          << " that, e.g.\n"
          << "#   gnuplot -e \"formats='svg'\" " << info.script << "\n"
          << "#   gnuplot -e \"pngterm='png'\" " << info.script
          << "    (libgd PNG where pngcairo is missing)\n"
          << "# Data: " <<
        [&info] {
          std::string s;
          for (const auto& c : info.csv) {
            s += c + " ";
          }
          return s;
        }()
          << "\n\n";
    head_ << "if (!exists('outbase')) outbase = " << quote(info.id) << "\n"
          << "if (!exists('formats')) formats = 'png svg'\n"
          << "if (!exists('pngterm')) pngterm = 'pngcairo'\n"
          << "do for [fmt in formats] {\n"
          << "  if (fmt eq 'png') {\n"
          << "    eval sprintf('set terminal %s size " << info.width << "," << info.height
          << " enhanced font ''DejaVu Sans," << o.effective_font_size()
          << "'' linewidth 1.5', pngterm)\n"
          << "  } else {\n"
          << "    set terminal svg size " << info.width << "," << info.height
          << " enhanced font 'DejaVu Sans," << o.effective_font_size()
          << "' linewidth 1.5 background rgb 'white'\n"
          << "  }\n"
          << "  set output outbase.'.'.fmt\n"
          << "  reset\n"
          << "  set encoding utf8\n"
          << "  set datafile separator comma\n"
          << "  set datafile columnheaders\n"
          << "  set grid lc rgb '#e0e0e0'\n"
          << "  set border lw 1\n"
          << "  set key box opaque samplen 2 spacing 1.1\n";
  }
  Script& operator<<(std::string_view line) {
    body_ << "  " << line << "\n";
    return *this;
  }
  // `plot` with the clauses, one per line.
  Script& plot(const std::vector<std::string>& clauses) {
    body_ << "  plot ";
    for (std::size_t i = 0; i < clauses.size(); ++i) {
      if (i) {
        body_ << ", \\\n       ";
      }
      body_ << clauses[i];
    }
    body_ << "\n";
    return *this;
  }
  // The axis labels (gnuplot enhanced text of the report's own) and the key's placement, then,
  // when x_top is given, the x range [0:x_top] (to 1 where x_top is not positive).
  Script& axes(std::string_view xlabel, std::string_view ylabel, std::string_view key,
               std::optional<double> x_top = std::nullopt) {
    *this << "set xlabel '" + std::string(xlabel) + "'";
    *this << "set ylabel '" + std::string(ylabel) + "'";
    *this << "set key " + std::string(key);
    if (x_top) {
      *this << "set xrange [0:" + script_num(*x_top > 0.0 ? *x_top : 1.0) + "]";
    }
    return *this;
  }
  std::string text() const { return head_.str() + body_.str() + "  unset output\n}\n"; }

 private:
  std::ostringstream head_, body_;
};

// `(column('test_index') == k ? column('y') : NaN)`: the column y on the rows of the test with
// index k (tests are selected by number, so that no test name is written into a script).
std::string where_test(std::size_t index, std::string_view y) {
  return "(column('test_index') == " + std::to_string(index) + " ? column(" + quote(y) + ") : NaN)";
}

// `(strcol('key') eq 'value' ? column('y') : NaN)`: the column y on the rows of one set; `value`
// is one of the report's own set names (iso_load, d2_end, ...).
std::string where_set(std::string_view key, std::string_view value, std::string_view y) {
  return "(strcol(" + quote(key) + ") eq " + quote(value) + " ? column(" + quote(y) + ") : NaN)";
}

// `column('y')`.
std::string column(std::string_view y) {
  return "(column(" + quote(y) + "))";
}

// `'file' using 'x':yexpr with STYLE lc rgb 'colour'` and its key entry: `notitle` for an empty
// title, else the title, as plain text when `plain` (no enhanced-text markup).
std::string plot_clause(std::string_view file, std::string_view x, std::string_view yexpr,
                        std::string_view style, std::string_view colour, std::string_view title,
                        bool plain) {
  std::ostringstream s;
  s << quote(file) << " using " << quote(x) << ":" << yexpr << " with " << style << " lc rgb "
    << quote(colour);
  if (title.empty()) {
    s << " notitle";
  } else {
    s << " title " << quote(title) << (plain ? " noenhanced" : "");
  }
  return s.str();
}

// Points of point type pt and size ps, titled in plain text.
std::string points(std::string_view file, std::string_view x, std::string_view yexpr,
                   std::string_view colour, int pt, double ps, std::string_view title) {
  std::ostringstream style;
  style << "points pt " << pt << " ps " << ps;
  return plot_clause(file, x, yexpr, style.str(), colour, title, true);
}

// A line of width lw and dash type dt.
std::string line(std::string_view file, std::string_view x, std::string_view yexpr,
                 std::string_view colour, double lw, int dt, std::string_view title) {
  std::ostringstream style;
  style << "lines lw " << lw << " dt " << dt;
  return plot_clause(file, x, yexpr, style.str(), colour, title, false);
}

FigureInfo make_info(const ReportOptions& o, const std::string& id, std::string title,
                     std::string caption, std::vector<std::string> csv) {
  FigureInfo f;
  f.id = id;
  f.title = std::move(title);
  f.caption = std::move(caption);
  f.script = id + ".gp";
  f.csv = std::move(csv);
  if (o.png) {
    f.png = id + ".png";
  }
  if (o.svg) {
    f.svg = id + ".svg";
  }
  f.width = o.width;
  f.height = o.height;
  return f;
}

struct Agreement {
  int n = 0;
  double sum_abs2 = 0.0;
  void add_absolute(double model, double data) {
    if (!std::isfinite(model) || !std::isfinite(data)) {
      return;
    }
    ++n;
    sum_abs2 += (model - data) * (model - data);
  }
  AgreementFigures figures(std::string set, std::string quantity) const {
    AgreementFigures a;
    a.set = std::move(set);
    a.quantity = std::move(quantity);
    a.points = n;
    a.rms_absolute = n ? std::sqrt(sum_abs2 / n) : kNaN;
    return a;
  }
};

// A test's series in a figure of one series per test: the test's index in the records (by which
// the script selects its rows), its colour and its legend title ("" for none).
struct TestStyle {
  std::size_t index;
  std::string colour;
  std::string title;
};

// The clauses of figures 4, 5 and 7: per test, the points of column y of `data` and the line of
// column y_model of `model` against column x, in the test's colour; then one black key entry,
// 'model (lines)', for all the lines.
std::vector<std::string> points_and_model_lines(const Csv& data, const Csv& model,
                                                std::string_view x, std::string_view y,
                                                std::string_view y_model,
                                                const std::vector<TestStyle>& styles) {
  std::vector<std::string> clauses;
  for (const TestStyle& st : styles) {
    clauses.push_back(points(data.file(), x, where_test(st.index, y), st.colour, 7, 0.5, st.title));
    clauses.push_back(line(model.file(), x, where_test(st.index, y_model), st.colour, 2.0, 1, ""));
  }
  clauses.push_back("NaN with lines lw 2 lc rgb '#000000' title 'model (lines)'");
  return clauses;
}

// The volume fraction of a saved state: the volume of its spheres over that of its box; NaN for a
// box without volume.
double snapshot_nu(const records::Snapshot& snap) {
  double vp = 0.0;
  for (const double r : snap.radius) {
    vp += 4.0 / 3.0 * std::numbers::pi * r * r * r;
  }
  const double vol = snap.lengths[0] * snap.lengths[1] * snap.lengths[2];
  return vol > 0.0 ? vp / vol : kNaN;
}

// "a, b, c".
std::string comma_list(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) {
    s += (i ? ", " : "") + v[i];
  }
  return s;
}

// The parameters figure 6's band may propagate: the isotropic ones and, with an evolving jamming
// law, the jamming law's (named with their prefix, "jamming.beta_v").
std::vector<std::string> band_parameter_names(const dc::ModelParameters& params) {
  std::vector<std::string> names;
  for (const std::string_view n : dc::isotropic_parameter_names()) {
    names.emplace_back(n);
  }
  if (params.jamming_law() == dc::JammingLaw::kEvolving) {
    for (const std::string_view n : dc::jamming_parameter_names()) {
      names.push_back(std::string(dc::ModelParameters::kJammingPrefix) + std::string(n));
    }
  }
  return names;
}

// dp*/d(parameter `name`) at each of the n_samples samples of the prediction of `path`, by central
// differences with step h, the calibration bounds set aside (they bound the fit, not the law);
// nothing when the driver refuses a step or gives another number of samples.
std::optional<std::vector<double>> p_star_derivative(const dc::ModelParameters& params,
                                                     const std::string& name, double h,
                                                     const std::vector<dc::StrainSegment>& path,
                                                     const dc::DriverOptions& opt,
                                                     std::size_t n_samples) {
  std::array<std::vector<double>, 2> side;
  for (int k = 0; k < 2; ++k) {
    dc::ModelParameters q = params;
    dc::Parameter& qp = q.at(name);
    qp.lower.reset();
    qp.upper.reset();
    qp.value = params.at(name).value + (k == 0 ? h : -h);
    try {
      const dc::Prediction pred = dc::predict(q, path, opt);
      if (pred.samples.size() != n_samples) {
        return std::nullopt;
      }
      for (const auto& smp : pred.samples) {
        side[k].push_back(smp.p_star);
      }
    } catch (const std::invalid_argument&) {
      return std::nullopt;
    }
  }
  std::vector<double> d(n_samples);
  for (std::size_t i = 0; i < n_samples; ++i) {
    d[i] = (side[0][i] - side[1][i]) / (2.0 * h);
  }
  return d;
}

// The first-order sensitivities of figure 6's p*: each parameter of band_parameter_names that is
// free and has a positive finite standard error, with its Jacobian row (step 1e-2 standard
// errors); those whose step the driver refused are in `failed`.
struct Sensitivities {
  std::vector<std::string> used, failed;
  std::vector<double> sigma;             // standard error of each used parameter
  std::vector<std::vector<double>> jac;  // per used parameter, dp*/dtheta at every sample
};
Sensitivities sensitivities(const dc::ModelParameters& params,
                            const std::vector<dc::StrainSegment>& path,
                            const dc::DriverOptions& opt, std::size_t n_samples) {
  Sensitivities s;
  for (const std::string& name : band_parameter_names(params)) {
    const dc::Parameter& p = params.at(name);
    if (p.fixed || !p.std_error || !std::isfinite(*p.std_error) || !(*p.std_error > 0.0)) {
      continue;
    }
    auto d = p_star_derivative(params, name, 1e-2 * *p.std_error, path, opt, n_samples);
    if (!d) {
      s.failed.push_back(name);
      continue;
    }
    s.jac.push_back(std::move(*d));
    s.used.push_back(name);
    s.sigma.push_back(*p.std_error);
  }
  return s;
}

// The correlation matrix rho of the parameters `used`, from the file's (corr; nullptr: none): 1
// on the diagonal, the file's finite entries off it, 0 elsewhere. A parameter the file does not
// name, or names with a NaN entry towards another used one, goes to *uncorrelated.
std::vector<std::vector<double>> correlation_of(const std::vector<std::string>& used,
                                                const ParameterCorrelation* corr,
                                                std::vector<std::string>* uncorrelated) {
  const std::size_t m = used.size();
  std::vector<std::vector<double>> rho(m, std::vector<double>(m, 0.0));
  std::vector<int> at(m, -1);  // row of used[a] in the file's matrix
  for (std::size_t a = 0; a < m; ++a) {
    rho[a][a] = 1.0;
    if (corr) {
      const auto it = std::find(corr->names.begin(), corr->names.end(), used[a]);
      if (it != corr->names.end()) {
        at[a] = static_cast<int>(it - corr->names.begin());
      }
    }
  }
  for (std::size_t a = 0; a < m; ++a) {
    bool covered = at[a] >= 0;
    for (std::size_t b = 0; b < m && covered; ++b) {
      if (b == a) {
        continue;
      }
      const double r =
          at[b] >= 0
              ? corr->matrix[static_cast<std::size_t>(at[a])][static_cast<std::size_t>(at[b])]
              : kNaN;
      if (at[b] >= 0 && !std::isfinite(r)) {
        covered = false;
      }
      if (std::isfinite(r)) {
        rho[a][b] = r;
      }
    }
    if (!covered) {
      uncorrelated->push_back(used[a]);
    }
  }
  return rho;
}

// sqrt(J C J') at each of n_samples samples, C_ab = rho_ab sigma_a sigma_b (a negative variance
// from rounding counts as 0).
std::vector<double> propagated_sigma(const Sensitivities& s,
                                     const std::vector<std::vector<double>>& rho,
                                     std::size_t n_samples) {
  const std::size_t m = s.used.size();
  std::vector<double> out(n_samples, 0.0);
  for (std::size_t i = 0; i < n_samples; ++i) {
    double var = 0.0;
    for (std::size_t a = 0; a < m; ++a) {
      for (std::size_t b = 0; b < m; ++b) {
        var += s.jac[a][i] * rho[a][b] * s.sigma[a] * s.sigma[b] * s.jac[b][i];
      }
    }
    out[i] = std::sqrt(std::max(var, 0.0));
  }
  return out;
}

// The caption's sentence on figure 6's band: what was propagated, with which correlations, what
// was left out, and its widest 2 sigma / p* (`widest`) where p* > min_p_star.
std::string band_note(const Sensitivities& s, const std::vector<std::string>& uncorrelated,
                      bool has_correlation, double widest, double min_p_star) {
  std::string note =
      "Grey band: model p* +- 2 sigma, sigma propagated to first order from the standard "
      "errors of " +
      comma_list(s.used) + " (Jacobian by central differences of the driver, var = J C J')";
  if (!has_correlation) {
    note +=
        "; the parameter file has no correlation matrix "
        "([calibration.isotropic.correlation]): the covariance is diagonal";
  } else if (!uncorrelated.empty()) {
    note += "; the correlation matrix of the file does not cover " + comma_list(uncorrelated) +
            ": they are taken as uncorrelated (diagonal only)";
  } else {
    note += " with the correlation matrix of the file";
  }
  if (!s.failed.empty()) {
    note += "; left out, the driver refused a step of " + comma_list(s.failed);
  }
  note += ". Where p* > " + fmt(min_p_star, 3) + ", 2 sigma is at most " + fmt(100.0 * widest, 3) +
          " % of p*.";
  return note;
}

class Builder {
 public:
  explicit Builder(const FigureContext& ctx)
      : ctx_(ctx),
        o_(*ctx.options),
        model_(ctx.params->coefficients()),
        paper_(dc::ModelParameters().coefficients()) {
    for (const TestRecord* t : ctx.tests) {
      if (t->has_mode(Mode::kIso)) {
        iso_.push_back(t);
      }
      if (t->has_mode(Mode::kUni)) {
        uni_.push_back(t);
      }
      if (t->has_mode(Mode::kD2)) {
        d2_.push_back(t);
      }
      if (t->has_mode(Mode::kD3)) {
        d3_.push_back(t);
      }
    }
    auto by_nu = [](const TestRecord* a, const TestRecord* b) {
      return shear_start_nu(*a) < shear_start_nu(*b);
    };
    std::stable_sort(d2_.begin(), d2_.end(), by_nu);
    std::stable_sort(d3_.begin(), d3_.end(), by_nu);
  }

  FigureSet build() {
    nu_time();
    coordination_figure();
    pressure_figure();
    anisotropy(Mode::kD2, d2_, false, "4a");
    anisotropy(Mode::kD3, d3_, false, "4b");
    anisotropy(Mode::kD2, d2_, true, "5a");
    anisotropy(Mode::kD3, d3_, true, "5b");
    uni_prediction();
    jamming_density_figure();
    return std::move(out_);
  }

 private:
  // The test's position in the records (the CSV column test_index, by which scripts select it).
  std::size_t index(const TestRecord* t) const { return ctx_.sources.at(t).index; }
  // The records' row of row k of the test as the figures see it (the CSV column row).
  std::size_t row_of(const TestRecord* t, std::size_t k) const {
    const TestSource& source = ctx_.sources.at(t);
    return source.original == t ? k : source.rows.at(k);
  }
  // The test in the records, with its snapshots.
  const TestRecord* original(const TestRecord* t) const { return ctx_.sources.at(t).original; }

  // Starts a row of csv for row k of test t with the columns test, test_index, mode and row.
  void test_row(Csv& csv, const TestRecord* t, std::size_t k) const {
    csv.row(t->name).cell(t->name).cell(index(t)).cell(records::to_string(t->mode));
    csv.cell(row_of(t, k));
  }

  // The styles of one series per test coloured by mode, the mode's title at its first test (one
  // key entry per mode).
  std::vector<TestStyle> styles_by_mode(const std::vector<const TestRecord*>& tests) const {
    std::vector<TestStyle> styles;
    std::set<Mode> titled;
    for (const TestRecord* t : tests) {
      const ModeStyle m = style_of(t->mode);
      styles.push_back({index(t), m.colour, titled.insert(t->mode).second ? m.title : ""});
    }
    return styles;
  }

  // Adds figure `id` with its data files `csvs` (listed in this order), and a script of Script's
  // preamble and what `draw` writes.
  void add_figure(const std::string& id, std::string title, std::string caption,
                  const std::vector<const Csv*>& csvs, const std::function<void(Script&)>& draw) {
    FigureData fig;
    std::vector<std::string> files;
    for (const Csv* c : csvs) {
      files.push_back(c->file());
      fig.csv.emplace_back(c->file(), c->text());
    }
    fig.info = make_info(o_, id, std::move(title), std::move(caption), std::move(files));
    Script s(fig.info, o_);
    draw(s);
    fig.script = s.text();
    out_.figures.push_back(std::move(fig));
  }

  static double shear_start_nu(const TestRecord& t) {
    const auto rows = shear_rows(t);
    return rows.empty() ? kNaN : at(col(t, RC::kNu), rows.front());
  }

  double model_c_star(double nu, const dc::IsotropicCoefficients<double>& c) const {
    return dc::reduced_volume_fraction(nu, c.nu_c) > 0.0 ? dc::corrected_coordination(nu, c) : kNaN;
  }
  double model_p_star(double nu, const dc::IsotropicCoefficients<double>& c) const {
    return dc::reduced_volume_fraction(nu, c.nu_c) >= 0.0 ? dc::pressure(nu, c) : kNaN;
  }

  bool jammed(double nu, double p_star) const {
    return std::isfinite(p_star) && p_star > o_.min_p_star && nu > model_.iso.nu_c;
  }

  // The ISO/UNI sets (loading, unloading) and the deviatoric end states, for figures 2 and 3.
  struct StatePoint {
    std::string set;
    const TestRecord* test;
    std::size_t row;
  };
  std::vector<StatePoint> states() const {
    std::vector<StatePoint> pts;
    for (const auto& [mode, tests] :
         {std::pair<Mode, const std::vector<const TestRecord*>*>{Mode::kIso, &iso_},
          {Mode::kUni, &uni_}}) {
      for (const TestRecord* t : *tests) {
        const auto loading = loading_flags(*t);
        for (std::size_t k = 0; k < t->series.rows(); ++k) {
          pts.push_back({set_name(mode, loading[k] ? "_load" : "_unload"), t, k});
        }
      }
    }
    for (const auto& [mode, tests] :
         {std::pair<Mode, const std::vector<const TestRecord*>*>{Mode::kD2, &d2_},
          {Mode::kD3, &d3_}}) {
      for (const TestRecord* t : *tests) {
        if (t->series.rows() > 0) {
          pts.push_back({set_name(mode, "_end"), t, t->series.rows() - 1});
        }
      }
    }
    return pts;
  }

  static std::vector<std::pair<std::string, std::string>> state_sets() {
    return {{set_name(Mode::kIso, "_load"), "ISO loading"},
            {set_name(Mode::kIso, "_unload"), "ISO unloading"},
            {set_name(Mode::kUni, "_load"), "UNI loading"},
            {set_name(Mode::kUni, "_unload"), "UNI unloading"},
            {set_name(Mode::kD2, "_end"), "D2 end states"},
            {set_name(Mode::kD3, "_end"), "D3 end states"}};
  }
  static void set_style(const std::string& set, std::string* colour, int* pt, double* ps) {
    *ps = 0.7;
    if (set.starts_with(records::to_string(Mode::kIso))) {
      *colour = kIsoColour;
    }
    if (set.starts_with(records::to_string(Mode::kUni))) {
      *colour = kUniColour;
    }
    *pt = set.ends_with("_unload") ? 6 : 7;
    if (set == set_name(Mode::kD2, "_end")) {
      *colour = kD2Colour;
      *pt = 9;
      *ps = 1.8;
    }
    if (set == set_name(Mode::kD3, "_end")) {
      *colour = kD3Colour;
      *pt = 5;
      *ps = 1.4;
    }
  }

  // Model curves of eqs. 2 and 4 (calibrated and the paper's) on a grid of nu.
  Csv isotropic_model_csv(const std::string& file, double nu_hi, bool pressure) const {
    Csv csv(file, pressure ? std::vector<std::string>{"nu", "p_star_model", "p_star_paper"}
                           : std::vector<std::string>{"nu", "C_star_model", "C_star_paper"});
    const double lo = std::min(model_.iso.nu_c, paper_.iso.nu_c);
    const double hi = std::max(nu_hi, lo + 0.01);
    constexpr int kPoints = 400;
    for (int i = 0; i <= kPoints; ++i) {
      // Denser near jamming, where C* rises steeply.
      const double u = static_cast<double>(i) / kPoints;
      const double nu = lo + (hi - lo) * u * u;
      csv.row().cell(nu);
      if (pressure) {
        csv.cell(model_p_star(nu, model_.iso)).cell(model_p_star(nu, paper_.iso));
      } else {
        csv.cell(model_c_star(nu, model_.iso)).cell(model_c_star(nu, paper_.iso));
      }
    }
    return csv;
  }

  // The smallest (at most 1) and largest (at least 0) finite nu of the tests, preparation aside.
  std::pair<double, double> nu_bounds() const {
    double lo = 1.0, hi = 0.0;
    for (const TestRecord* t : ctx_.tests) {
      if (t->has_mode(Mode::kPrepare)) {
        continue;
      }
      if (const auto* nu = col(*t, RC::kNu)) {
        for (const double v : *nu) {
          if (std::isfinite(v)) {
            lo = std::min(lo, v);
            hi = std::max(hi, v);
          }
        }
      }
    }
    return {lo, hi};
  }
  // The nu axis of figures 2 and 3: the data's range with a margin, 0.6 to 0.83 without data.
  double max_nu() const {
    const double hi = nu_bounds().second;
    return hi > 0.0 ? hi + 0.005 : 0.83;
  }
  double min_nu() const {
    const double lo = nu_bounds().first;
    return lo < 1.0 ? lo - 0.005 : 0.6;
  }

  // A tick step of 1, 2 or 5 times a power of ten giving about `ticks` ticks over `range`.
  static double nice_step(double range, int ticks) {
    if (!(range > 0.0) || !std::isfinite(range)) {
      return 1.0;
    }
    const double raw = range / ticks;
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    if (!(mag > 0.0) || !std::isfinite(mag)) {
      return 1.0;  // below or above double's range
    }
    for (const double m : {1.0, 2.0, 5.0}) {
      if (m * mag >= raw) {
        return m * mag;
      }
    }
    return 10.0 * mag;
  }

  // The tests of figure 1 laid end to end in programme time, each starting where the previous
  // ended.
  struct Timeline {
    std::map<const TestRecord*, double> offset_of;  // programme time minus the test's own
    std::vector<double> bounds;                     // programme time of each test's start
    double end = 0.0;                               // programme time at the end of the last test
  };

  // Figure 1: nu against time, all tests end to end.
  void nu_time() {
    std::vector<const TestRecord*> tests;
    for (const TestRecord* t : ctx_.tests) {
      if (col(*t, RC::kTime) && col(*t, RC::kNu) && t->series.rows() > 0) {
        tests.push_back(t);
      }
    }
    if (tests.empty()) {
      out_.skipped.push_back("figure 1 (nu against time): no test with time and nu columns");
      return;
    }
    const std::string id = "fig1_nu_time";
    Csv data(id + ".csv", {"test", "test_index", "mode", "row", "time", "t_programme", "nu"});
    Csv marks(id + "_marks.csv", {"kind", "label", "test", "t_programme", "nu"});
    const Timeline timeline = programme_timeline(tests, data, marks);
    if (!std::isfinite(timeline.end)) {
      out_.skipped.push_back("figure 1 (nu against time): the programme time is not finite");
      return;
    }
    start_marks(tests, timeline, marks);
    add_figure(
        id, "Figure 1: volume fraction through the programme",
        "The volume fraction nu of every test against programme time: the tests of the run laid "
        "end to end in run order (dotted lines separate them), each starting where the previous "
        "ended. Diamonds: the states saved as starting points of the deviatoric tests, where "
        "they were taken; circles: the start of each deviatoric test.",
        {&data, &marks}, [&](Script& s) { nu_time_script(s, data, marks, tests, timeline); });
  }

  // Lays `tests` end to end: their rows into `data` (own and programme time) and a label mark
  // at the start of each into `marks`.
  Timeline programme_timeline(const std::vector<const TestRecord*>& tests, Csv& data,
                              Csv& marks) const {
    Timeline tl;
    for (const TestRecord* t : tests) {
      const auto& time = *col(*t, RC::kTime);
      const auto& nu = *col(*t, RC::kNu);
      const double t0 = time.front();
      tl.offset_of[t] = tl.end - t0;
      tl.bounds.push_back(tl.end);
      marks.row(t->name).cell("test_label").cell(t->name).cell(t->name).cell(tl.end).cell(nu[0]);
      for (std::size_t k = 0; k < time.size(); ++k) {
        test_row(data, t, k);
        data.cell(time[k]).cell(tl.end + time[k] - t0).cell(nu[k]);
      }
      tl.end += std::max(time.back() - t0, 0.0);
    }
    return tl;
  }

  // The marks of the deviatoric tests: the start of each, and each start state (once) where the
  // test that saved it took it.
  void start_marks(const std::vector<const TestRecord*>& tests, const Timeline& tl,
                   Csv& marks) const {
    std::set<std::string> marked;
    for (const TestRecord* t : tests) {
      if (!t->has_mode(Mode::kD2) && !t->has_mode(Mode::kD3)) {
        continue;
      }
      marks.row(t->name).cell("test_start").cell(t->name).cell(t->name);
      marks.cell(tl.offset_of.at(t) + col(*t, RC::kTime)->front()).cell(col(*t, RC::kNu)->front());
      if (t->start_state.empty() || !marked.insert(t->start_state).second) {
        continue;
      }
      for (const TestRecord* owner : tests) {
        for (const auto& snap : original(owner)->snapshots) {
          if (snap.name != t->start_state) {
            continue;
          }
          const double nu = snapshot_nu(snap);
          const double at = tl.offset_of.at(owner) + snap.time;
          if (!std::isfinite(nu) || !std::isfinite(at)) {
            continue;
          }
          marks.row(owner->name).cell("start_state").cell(snap.name).cell(owner->name);
          marks.cell(at).cell(nu);
        }
      }
    }
  }

  // The body of figure 1's script: a dotted line at each test's start, nu per test in its mode's
  // colour, the start marks, and the test names at the top (labels on the y2 axis).
  void nu_time_script(Script& s, const Csv& data, const Csv& marks,
                      const std::vector<const TestRecord*>& tests, const Timeline& tl) const {
    s.axes("programme time t (s), tests end to end", "volume fraction ν", "bottom right", tl.end);
    s << "set tmargin 6";
    s << "set y2range [0:1]";
    s << "unset y2tics";
    for (const double t0 : tl.bounds) {
      if (t0 > 0.0) {
        s << "set arrow from " + script_num(t0) + ", graph 0 to " + script_num(t0) +
                 ", graph 1 nohead dt 3 lc rgb '#999999'";
      }
    }
    std::vector<std::string> clauses;
    for (const TestStyle& st : styles_by_mode(tests)) {
      clauses.push_back(line(data.file(), "t_programme", where_test(st.index, "nu"), st.colour, 1.5,
                             1, st.title));
    }
    clauses.push_back(points(marks.file(), "t_programme", where_set("kind", "start_state", "nu"),
                             "#000000", 13, 1.6, "deviatoric start states"));
    clauses.push_back(points(marks.file(), "t_programme", where_set("kind", "test_start", "nu"),
                             "#000000", 6, 1.2, "start of each D2/D3 test"));
    clauses.push_back(quote(marks.file()) + " using " + column("t_programme") + ":" +
                      "(strcol('kind') eq 'test_label' ? 1 : NaN):" + "(strcol('label'))" +
                      " axes x1y2 with labels rotate by 60 left offset character 0.3,0.4" +
                      " font ',9' noenhanced notitle");
    s.plot(clauses);
  }

  // Starts a row of csv for state p with the columns set, test and row.
  void state_row(Csv& csv, const StatePoint& p) const {
    csv.row(p.test->name).cell(p.set).cell(p.test->name).cell(row_of(p.test, p.row));
  }

  // Figure 2: C* against nu.
  void coordination_figure() {
    const std::string id = "fig2_cstar_nu";
    Csv data(id + ".csv", {"set", "test", "row", "nu", "C_star", "p_star"});
    for (const auto& p : states()) {
      const auto* cs = col(*p.test, RC::kCStar);
      const double nu = at(col(*p.test, RC::kNu), p.row);
      const double ps = at(col(*p.test, RC::kPStar), p.row);
      const double c = at(cs, p.row);
      if (!cs || !jammed(nu, ps) || !std::isfinite(c)) {
        continue;
      }
      state_row(data, p);
      data.cell(nu).cell(c).cell(ps);
    }
    if (data.rows() == 0) {
      out_.skipped.push_back(
          "figure 2 (C* against nu): no jammed ISO, UNI or deviatoric state "
          "with a C_star column");
      return;
    }
    const Csv model = isotropic_model_csv(id + "_model.csv", max_nu(), false);
    add_figure(id, "Figure 2: corrected coordination number against volume fraction",
               "C* = M4/N4 of the jammed states (p* > " + fmt(o_.min_p_star, 3) +
                   ") of the ISO and UNI tests (filled: loading, open: unloading) and the last "
                   "state of every deviatoric test, with eq. 2 for the calibrated parameters "
                   "(line) and the paper's (dashed).",
               {&data, &model}, [&](Script& s) {
                 s.axes("volume fraction ν", "corrected coordination number C^* = M_4/N_4",
                        "bottom right");
                 s.plot(state_clauses(data.file(), "C_star", model.file(), "C_star"));
               });
  }

  // One point series of column y against nu per state set present (ISO/UNI loading and
  // unloading, D2/D3 end states), in the sets' own styles.
  std::vector<std::string> set_point_clauses(const std::string& file, const std::string& y) const {
    std::vector<std::string> clauses;
    std::set<std::string> present;
    for (const auto& p : states()) {
      present.insert(p.set);
    }
    for (const auto& [set, title] : state_sets()) {
      if (!present.count(set)) {
        continue;
      }
      std::string colour;
      int pt = 7;
      double ps = 0.7;
      set_style(set, &colour, &pt, &ps);
      clauses.push_back(points(file, "nu", where_set("set", set, y), colour, pt, ps, title));
    }
    return clauses;
  }

  std::vector<std::string> state_clauses(const std::string& file, const std::string& y,
                                         const std::string& model_file,
                                         const std::string& model_y) const {
    std::vector<std::string> clauses = set_point_clauses(file, y);
    clauses.push_back(line(model_file, "nu", column(model_y + "_paper"), kPaperColour, 2.5, 2,
                           "law of the paper"));
    clauses.push_back(
        line(model_file, "nu", column(model_y + "_model"), "#000000", 1.5, 1, "calibrated law"));
    return clauses;
  }

  // Figure 3: p* against nu with a residual panel.
  void pressure_figure() {
    const std::string id = "fig3_pstar_nu";
    Csv data(id + ".csv",
             {"set", "test", "row", "nu", "p_star", "p_star_model", "residual_percent"});
    std::vector<double> abs_res;
    for (const auto& p : states()) {
      const auto* pc = col(*p.test, RC::kPStar);
      if (!pc || !col(*p.test, RC::kNu)) {
        continue;
      }
      const double nu = at(col(*p.test, RC::kNu), p.row);
      const double ps = at(pc, p.row);
      const double model = model_p_star(nu, model_.iso);
      double res = kNaN;
      if (jammed(nu, ps) && std::isfinite(model) && model > 0.0) {
        res = 100.0 * (ps - model) / model;
        abs_res.push_back(std::abs(res));
      }
      state_row(data, p);
      data.cell(nu).cell(ps).cell(model).cell(res);
    }
    if (data.rows() == 0) {
      out_.skipped.push_back(
          "figure 3 (p* against nu): no ISO, UNI or deviatoric test with nu "
          "and p_star columns");
      return;
    }
    const double range = residual_range(std::move(abs_res));
    const Csv model = isotropic_model_csv(id + "_model.csv", max_nu(), true);
    add_figure(
        id, "Figure 3: non-dimensional pressure against volume fraction",
        "p* = 2<r> tr(sigma)/(3k) of every ISO and UNI state (filled: loading, open: unloading) "
        "and the last state of every deviatoric test, with eq. 4 for the calibrated parameters "
        "(line) and the paper's (dashed). Lower panel: residual (DEM - model)/model in per "
        "cent, jammed states only (p* > " +
            fmt(o_.min_p_star, 3) + "); its axis is cut at +-" + fmt(range, 3) + " %.",
        {&data, &model}, [&](Script& s) { pressure_script(s, data, model, range); });
  }

  // The half range of figure 3's residual axis (per cent) for the absolute residuals abs_res: 1.2
  // times their 95 % quantile, between 1 and 100 (5 without residuals, 100 for a quantile that is
  // not finite).
  static double residual_range(std::vector<double> abs_res) {
    if (abs_res.empty()) {
      return 5.0;
    }
    std::sort(abs_res.begin(), abs_res.end());
    const double q =
        abs_res[static_cast<std::size_t>(0.95 * static_cast<double>(abs_res.size() - 1))];
    return std::isfinite(q) ? std::clamp(1.2 * q, 1.0, 100.0) : 100.0;
  }

  // The body of figure 3's script: p* with the laws above, the residuals (axis +-range) below.
  void pressure_script(Script& s, const Csv& data, const Csv& model, double range) const {
    s << "set multiplot";
    s << "set lmargin at screen 0.11";
    s << "set rmargin at screen 0.97";
    s << "set tmargin at screen 0.97";
    s << "set bmargin at screen 0.37";
    s << "set format x ''";
    s << "set ylabel 'p^* = 2⟨r⟩ tr(σ) / (3k)'";
    s << "set key top left";
    s << "set xrange [" + script_num(min_nu()) + ":" + script_num(max_nu()) + "]";
    s.plot(state_clauses(data.file(), "p_star", model.file(), "p_star"));
    s << "set tmargin at screen 0.33";
    s << "set bmargin at screen 0.10";
    s << "set format x '%g'";
    s << "set xlabel 'volume fraction ν'";
    s << "set ylabel 'residual (%)'";
    s << "set yrange [" + script_num(-range) + ":" + script_num(range) + "]";
    s << "set ytics autofreq";
    s << "unset key";
    s << "set arrow from graph 0, first 0 to graph 1, first 0 nohead lc rgb '#000000' lw 1";
    s.plot(set_point_clauses(data.file(), "residual_percent"));
    s << "unset multiplot";
  }

  // Figures 4 and 5: s (fabric == false) or F_d (true) against eps_dev for one mode.
  void anisotropy(Mode d_mode, const std::vector<const TestRecord*>& tests, bool fabric,
                  const std::string& number) {
    const std::string mode(records::to_string(d_mode));
    const std::string what = fabric ? "fabric anisotropy" : "stress ratio";
    const std::string mode_up = style_of(d_mode).title;
    const std::string id =
        "fig" + number + (fabric ? "_F_" : "_s_") + mode;  // fig4a_s_d2, fig5b_F_d3
    const std::string ycol = fabric ? "F_signed" : "s_signed";
    std::vector<const TestRecord*> usable;
    for (const TestRecord* t : tests) {
      if (col(*t, RC::kEpsDev) && (fabric ? fabric_column(*t) : stress_ratio(*t)) &&
          col(*t, RC::kNu) && !shear_rows(*t).empty()) {
        usable.push_back(t);
      }
    }
    if (usable.empty()) {
      out_.skipped.push_back("figure " + number + " (" + what + ", " + mode_up + "): no complete " +
                             mode + " test with eps_dev and " + ycol);
      return;
    }
    Csv data(id + ".csv", {"test", "test_index", "nu", "row", "eps_dev", ycol});
    Csv model(id + "_model.csv", {"test", "test_index", "nu", "eps_dev", ycol + "_model"});
    const dc::Vector3 mode_dir =
        dc::mode_direction(d_mode == Mode::kD2 ? dc::Mode::kD2 : dc::Mode::kD3);
    for (const TestRecord* t : usable) {
      anisotropy_test(t, mode_dir, mode, fabric, data, model);
    }
    add_figure(
        id, "Figure " + number + ": " + what + " against deviatoric strain, " + mode_up,
        std::string(fabric ? "Signed fabric anisotropy F_dev/tr F"
                           : "Signed stress ratio sigma_dev/P") +
            " against the deviatoric strain eps_dev (eq. 7, from the start of the test) "
            "during the " +
            mode_up +
            " shear of each relaxed isotropic state, one colour per volume fraction "
            "(points: DEM), with the calibrated saturation law from the first sheared "
            "state (lines).",
        {&data, &model}, [&](Script& s) {
          s.axes("deviatoric strain ε_{dev}",
                 fabric ? "fabric anisotropy F_{dev} / tr F" : "stress ratio σ_{dev} / P",
                 "outside right top Left reverse width -1", shear_strain_top(usable));
          std::vector<TestStyle> styles;
          for (const TestRecord* t : usable) {
            styles.push_back({index(t), kPalette[styles.size() % kPalette.size()],
                              nu_label(shear_start_nu(*t))});
          }
          s.plot(points_and_model_lines(data, model, "eps_dev", ycol, ycol + "_model", styles));
        });
  }

  // The largest finite eps_dev of the shear rows of `tests`, 0 without one.
  static double shear_strain_top(const std::vector<const TestRecord*>& tests) {
    double e_top = 0.0;
    for (const TestRecord* t : tests) {
      for (const std::size_t k : shear_rows(*t)) {
        const double e = col(*t, RC::kEpsDev)->at(k);
        if (std::isfinite(e)) {
          e_top = std::max(e_top, e);
        }
      }
    }
    return e_top;
  }

  // The first shear state of a test of figures 4 and 5, from which the model starts.
  struct ShearStart {
    dc::Vector3 dir;     // the test's own direction, which s_signed and F_signed are signed along
    double nu0 = kNaN;   // volume fraction
    double e0 = 0.0;     // eps_dev
    double y0 = 0.0;     // s or F_d (0 where not finite)
    double e_max = 0.0;  // the largest finite eps_dev - e0 of the shear rows
  };

  // One test of figure 4 or 5 (mode `mode`, direction mode_dir unless the test has its own): its
  // shear rows into `data`, the model from its first shear state into `model`, and the agreement
  // of the model with its data (of no point where the model cannot start: no strain, or nu0
  // outside (0, 1)).
  void anisotropy_test(const TestRecord* t, const dc::Vector3& mode_dir, const std::string& mode,
                       bool fabric, Csv& data, Csv& model) {
    const auto rows = shear_rows(*t);
    const auto& eps = *col(*t, RC::kEpsDev);
    const auto& y = fabric ? *fabric_column(*t) : *stress_ratio(*t);
    ShearStart st;
    st.dir = dc::deviatoric_norm(t->direction) > 0.0 ? t->direction : mode_dir;
    st.nu0 = shear_start_nu(*t);
    st.e0 = eps[rows.front()];
    for (const std::size_t k : rows) {
      data.row(t->name).cell(t->name).cell(index(t)).cell(st.nu0).cell(row_of(t, k));
      data.cell(eps[k]).cell(y[k]);
      if (std::isfinite(eps[k])) {
        st.e_max = std::max(st.e_max, eps[k] - st.e0);
      }
    }
    st.y0 = std::isfinite(y[rows.front()]) ? y[rows.front()] : 0.0;
    Agreement a;
    if (st.e_max > 0.0 && std::isfinite(st.nu0) && st.nu0 > 0.0 && st.nu0 < 1.0) {
      anisotropy_model(t, st, mode, fabric, model);
      // Agreement at the data points, by the closed form (exact at constant volume).
      const auto& an = model_.aniso;
      const double x = dc::reduced_volume_fraction(st.nu0, model_.iso.nu_c);
      const double beta = dc::evaluate_form(fabric ? an.beta_F : an.beta_s, x);
      const double ymax = dc::evaluate_form(fabric ? an.F_max : an.s_max, x);
      for (const std::size_t k : rows) {
        const double m =
            x > 0.0 ? dc::saturation_closed_form(eps[k] - st.e0, st.y0, beta, ymax) : 0.0;
        a.add_absolute(m, y[k]);
      }
    }
    out_.agreement.push_back(a.figures(t->name, fabric ? "F" : "s"));
  }

  // The calibrated law along test t's shear from st (through the material-point driver), into
  // `model`; nothing (with a note) where the driver refuses.
  void anisotropy_model(const TestRecord* t, const ShearStart& st, const std::string& mode,
                        bool fabric, Csv& model) {
    dc::DriverOptions opt;
    opt.nu0 = st.nu0;
    opt.reference_direction = st.dir;
    opt.max_strain_increment = std::max(1e-5, std::min(1e-3, st.e_max / 300.0));
    if (fabric) {
      opt.F0 = st.y0;
    } else {
      opt.s0 = st.y0;
    }
    const std::vector<dc::StrainSegment> path = {
        dc::segment_by_deviatoric_strain(st.dir, st.e_max, mode)};
    const std::optional<dc::Prediction> pred =
        try_predict(path, opt, "the model along test '" + t->name + "'");
    for (const auto& smp : pred ? pred->samples : std::vector<dc::PointSample>{}) {
      model.row(t->name).cell(t->name).cell(index(t)).cell(st.nu0).cell(st.e0 + smp.eps_dev);
      model.cell(fabric ? smp.F_d : smp.s);
    }
  }

  // Linear interpolation of (xs, ys) at x; xs sorted ascending; NaN outside.
  static double interp(const std::vector<std::pair<double, double>>& xy, double x) {
    if (xy.empty() || !std::isfinite(x) || x < xy.front().first || x > xy.back().first) {
      return kNaN;
    }
    auto it = std::lower_bound(xy.begin(), xy.end(), std::make_pair(x, -1e300));
    if (it == xy.begin()) {
      return it->second;
    }
    const auto& [x1, y1] = *it;
    const auto& [x0, y0] = *(it - 1);
    return x1 > x0 ? y0 + (y1 - y0) * (x - x0) / (x1 - x0) : y1;
  }

  // The model along `path`, or nothing (and a note naming `what`) when the driver refuses the
  // parameters or the path: a report of a fit that failed validation still shows the data.
  std::optional<dc::Prediction> try_predict(const std::vector<dc::StrainSegment>& path,
                                            const dc::DriverOptions& opt, const std::string& what) {
    try {
      return dc::predict(*ctx_.params, path, opt);
    } catch (const std::invalid_argument& e) {
      out_.skipped.push_back(what + ": the model is not drawn: " + std::string(e.what()));
      return std::nullopt;
    }
  }

  // Standard deviation of the model's p* at every sample of `base` (the prediction of `path`
  // under the file's parameters), by first-order propagation: var = J C J' with J the Jacobian of
  // p* in the free isotropic parameters and, with an evolving law, the jamming law's (those with
  // a standard error), by central differences of dc::predict with a step of 1e-2 standard errors
  // (the calibration bounds set aside: they bound the fit, not the law), and
  // C_ij = rho_ij sigma_i sigma_j, rho from the file's correlation matrix; a parameter that it
  // does not cover (or covers with NaN) is taken as uncorrelated. Empty when no parameter has a
  // standard error. *note says what was propagated, for the caption.
  std::vector<double> p_star_sigma(const std::vector<dc::StrainSegment>& path,
                                   const dc::DriverOptions& opt, const dc::Prediction& base,
                                   std::string* note) const {
    const std::size_t n_samples = base.samples.size();
    const Sensitivities sens = sensitivities(*ctx_.params, path, opt, n_samples);
    if (sens.used.empty()) {
      *note =
          "No band: the parameter file gives no standard error of a free isotropic or "
          "jamming-law parameter.";
      return {};
    }
    std::vector<std::string> uncorrelated;
    const auto rho = correlation_of(sens.used, ctx_.correlation, &uncorrelated);
    std::vector<double> out = propagated_sigma(sens, rho, n_samples);
    double widest = 0.0;  // largest 2 sigma / p* over the jammed samples
    for (std::size_t i = 0; i < n_samples; ++i) {
      if (base.samples[i].p_star > o_.min_p_star) {
        widest = std::max(widest, 2.0 * out[i] / base.samples[i].p_star);
      }
    }
    *note = band_note(sens, uncorrelated, ctx_.correlation != nullptr, widest, o_.min_p_star);
    return out;
  }

  // Figure 6: the model along the UNI path against the UNI data.
  // The uni test that figure 6 predicts: the first with nu, p*, eps_dev and s and two rows.
  const TestRecord* uni_prediction_test() const {
    for (const TestRecord* u : uni_) {
      if (col(*u, RC::kNu) && col(*u, RC::kPStar) && col(*u, RC::kEpsDev) && stress_ratio(*u) &&
          u->series.rows() > 1) {
        return u;
      }
    }
    return nullptr;
  }

  // The UNI path of test t: from its first state up to nu_top, then down to its last state (a
  // segment only where nu moves that way); empty, with a note, when a volume fraction leaves
  // (0, 1).
  std::vector<dc::StrainSegment> uni_path(const TestRecord& t, const std::vector<double>& nu,
                                          double nu_top) {
    const double nu_start = nu.front();
    const double nu_end = nu.back();
    const dc::Vector3 dir = dc::mode_direction(dc::Mode::kUni);
    const auto inside = [](double v) { return v > 0.0 && v < 1.0; };
    std::vector<dc::StrainSegment> path;
    if (!inside(nu_start) || !inside(nu_top) || !inside(nu_end)) {
      out_.skipped.push_back(
          "figure 6 (prediction of UNI): the model is not drawn: the volume "
          "fractions of test '" +
          t.name + "' leave (0, 1)");
      return path;
    }
    if (nu_top > nu_start) {
      path.push_back(dc::segment_to_volume_fraction(dir, nu_start, nu_top, "load"));
    }
    if (nu_end < nu_top) {
      path.push_back(dc::segment_to_volume_fraction(dir, nu_top, nu_end, "unload"));
    }
    return path;
  }

  // The model along the UNI path from nu_start into `model` (with the p* band when one could be
  // estimated: returns whether), and s against nu per segment (sorted) into s_of_nu.
  bool uni_model(const std::vector<dc::StrainSegment>& path, double nu_start, Csv& model,
                 std::array<std::vector<std::pair<double, double>>, 2>& s_of_nu,
                 std::string* band_note) {
    if (path.empty()) {
      return false;
    }
    dc::DriverOptions opt;
    opt.nu0 = nu_start;
    opt.reference_direction = dc::mode_direction(dc::Mode::kUni);
    opt.s0 = 0.0;
    opt.max_strain_increment = 2e-4;
    const std::optional<dc::Prediction> pred =
        try_predict(path, opt, "figure 6 (prediction of UNI)");
    const std::vector<double> sigma =
        pred ? p_star_sigma(path, opt, *pred, band_note) : std::vector<double>{};
    const bool band = !sigma.empty();
    for (std::size_t i = 0; pred && i < pred->samples.size(); ++i) {
      const dc::PointSample& smp = pred->samples[i];
      const int seg = std::max(smp.segment, 0);
      // The first sample (segment -1) starts the loading segment.
      model.row().cell(seg == 0 ? "load" : "unload").cell(smp.nu).cell(smp.eps_dev);
      model.cell(smp.p_star).cell(smp.s);
      const double sd = band ? sigma[i] : kNaN;
      model.cell(sd).cell(smp.p_star - 2.0 * sd).cell(smp.p_star + 2.0 * sd);
      if (seg < 2) {
        s_of_nu[static_cast<std::size_t>(seg)].emplace_back(smp.nu, smp.s);
      }
    }
    for (auto& v : s_of_nu) {
      std::sort(v.begin(), v.end());
    }
    return band;
  }

  // The body of figure 6's script: (a) p* against nu with the model (and its band), (b) s
  // against eps_dev; the tics spaced for the ranges nu_range and eps_top.
  void uni_prediction_script(Script& s, const std::string& id, bool band, double nu_range,
                             double eps_top) const {
    s << "set multiplot";
    s << "set tmargin at screen 0.93";
    s << "set bmargin at screen 0.12";
    s << "set lmargin at screen 0.10";
    s << "set rmargin at screen 0.47";
    s << "set xtics " + script_num(nice_step(nu_range, 4));
    s << "set title '(a) pressure'";
    s.axes("volume fraction ν", "p^* = 2⟨r⟩ tr(σ) / (3k)", "top left");
    std::vector<std::string> pressure;
    if (band) {
      // The band of each segment between its two columns (below it the points and the line).
      for (const std::string seg : {"load", "unload"}) {
        pressure.push_back(
            quote(id + "_model.csv") + " using " + quote("nu") + ":" +
            where_set("segment", seg, "p_star_lo") + ":" + where_set("segment", seg, "p_star_hi") +
            " with filledcurves fc rgb '#b0b0b0' fs transparent solid 0.5 noborder " +
            (seg == "load" ? "title 'model ± 2σ'" : "notitle"));
      }
    }
    pressure.push_back(points(id + ".csv", "nu", where_set("set", "uni_load", "p_star"), kUniColour,
                              7, 0.6, "UNI loading"));
    pressure.push_back(points(id + ".csv", "nu", where_set("set", "uni_unload", "p_star"),
                              kUniColour, 6, 0.6, "UNI unloading"));
    pressure.push_back(line(id + "_model.csv", "nu", column("p_star"), "#000000", 2.0, 1, "model"));
    s.plot(pressure);
    s << "set lmargin at screen 0.60";
    s << "set rmargin at screen 0.98";
    s << "set xtics " + script_num(nice_step(eps_top, 4));
    s << "set title '(b) stress ratio'";
    s.axes("deviatoric strain ε_{dev}", "stress ratio σ_{dev} / P", "bottom right");
    s.plot({points(id + ".csv", "eps_dev", where_set("set", "uni_load", "s_signed"), kUniColour, 7,
                   0.6, "UNI loading"),
            points(id + ".csv", "eps_dev", where_set("set", "uni_unload", "s_signed"), kUniColour,
                   6, 0.6, "UNI unloading"),
            line(id + "_model.csv", "eps_dev", where_set("segment", "load", "s_signed"), "#000000",
                 2.0, 1, "model, loading"),
            line(id + "_model.csv", "eps_dev", where_set("segment", "unload", "s_signed"),
                 "#000000", 2.0, 2, "model, unloading")});
    s << "unset multiplot";
  }

  void uni_prediction() {
    const TestRecord* t = uni_prediction_test();
    if (!t) {
      out_.skipped.push_back(
          "figure 6 (prediction of UNI): no complete uni test with nu, "
          "p_star, eps_dev and s_signed");
      return;
    }
    const std::string id = "fig6_uni_prediction";
    const auto& nu = *col(*t, RC::kNu);
    const auto& ps = *col(*t, RC::kPStar);
    const auto& eps = *col(*t, RC::kEpsDev);
    const auto& sr = *stress_ratio(*t);
    const auto loading = loading_flags(*t);
    Csv data(id + ".csv", {"set", "row", "nu", "eps_dev", "p_star", "s_signed"});
    double nu_top = nu.front();
    double eps_top = 0.0;
    for (std::size_t k = 0; k < nu.size(); ++k) {
      data.row(t->name).cell(loading[k] ? "uni_load" : "uni_unload").cell(row_of(t, k));
      data.cell(nu[k]).cell(eps[k]).cell(ps[k]).cell(sr[k]);
      if (std::isfinite(nu[k])) {
        nu_top = std::max(nu_top, nu[k]);
      }
      if (std::isfinite(eps[k])) {
        eps_top = std::max(eps_top, eps[k]);
      }
    }
    const std::vector<dc::StrainSegment> path = uni_path(*t, nu, nu_top);
    Csv model(id + "_model.csv", {"segment", "nu", "eps_dev", "p_star", "s_signed", "p_star_sigma",
                                  "p_star_lo", "p_star_hi"});
    std::array<std::vector<std::pair<double, double>>, 2> s_of_nu;  // per segment, nu -> s
    std::string band_note;
    const bool band = uni_model(path, nu.front(), model, s_of_nu, &band_note);
    // Agreement of the stress ratio along the UNI path (jammed states), by branch.
    Agreement a;
    for (std::size_t k = 0; k < nu.size(); ++k) {
      if (!jammed(nu[k], ps[k])) {
        continue;
      }
      a.add_absolute(interp(s_of_nu[loading[k] ? 0 : 1], nu[k]), sr[k]);
    }
    out_.agreement.push_back(a.figures("uni (prediction)", "s"));

    add_figure(
        id, "Figure 6: prediction check, the model against UNI",
        "The calibrated model driven along the UNI path of the run (compression along z from "
        "the test's first state to its largest volume fraction, then back), against the UNI "
        "data it was not necessarily fitted to. Left: p* against nu (the model's p* depends on "
        "nu only: UNI collapses on the isotropic law). Right: stress ratio against deviatoric "
        "strain (UNI = ISO + a D3-like deviatoric part). Filled: loading, open: unloading." +
            (band_note.empty() ? std::string() : " " + band_note),
        {&data, &model},
        [&](Script& s) { uni_prediction_script(s, id, band, nu_top - nu.front(), eps_top); });
  }

  // Figure 7: the jamming density of every ISO, UNI, D2, D3 state against the accumulated strain
  // path, measured (eq. 4 inverted in nu_c with the shared coefficients, docs/theory.md,
  // "Jamming density as a state variable") and the model's (docs/theory.md, "Evolution of the
  // jamming density"). The strain path of row k is the sum over the rows before it of
  // |d eps_v| + |d eps_dev|, d eps_v = ln(nu_prev / nu). The model starts at the test's first
  // state with a measured value: an iso test at nu_c, any other at the mean of the measured
  // values before any strain (the states at the start's strain path), as fit_jamming_law of the
  // calibration does; jamming_step then follows the rows in order (increment d eps_v,
  // |d eps_dev|, targets at sqrt(nu_prev nu)). Without an evolving law the model is nu_c.
  void jamming_density_figure() {
    const std::string id = "fig7_jamming_density";
    const bool evolving = ctx_.params->jamming_law() == dc::JammingLaw::kEvolving;
    Csv data(id + ".csv",
             {"test", "test_index", "mode", "row", "nu", "p_star", "strain_path", "nu_c"});
    Csv model(id + "_model.csv",
              {"test", "test_index", "mode", "row", "strain_path", "nu_c_model"});
    std::vector<const TestRecord*> drawn;
    JammingCounts counts;
    double path_top = 0.0;
    for (const TestRecord* t : ctx_.tests) {
      if ((!t->has_mode(Mode::kIso) && !t->has_mode(Mode::kUni) && !t->has_mode(Mode::kD2) &&
           !t->has_mode(Mode::kD3)) ||
          !col(*t, RC::kNu) || !col(*t, RC::kPStar)) {
        continue;
      }
      const JammingTrack tr = jamming_track(*t, &counts);
      if (tr.start == t->series.rows()) {
        continue;
      }
      drawn.push_back(t);
      for (std::size_t k = tr.start; k < t->series.rows(); ++k) {
        path_top = std::max(path_top, tr.path[k]);
        if (std::isfinite(tr.measured[k])) {
          test_row(data, t, k);
          data.cell(col(*t, RC::kNu)->at(k)).cell(col(*t, RC::kPStar)->at(k));
          data.cell(tr.path[k]).cell(tr.measured[k]);
        }
      }
      jamming_model_rows(t, tr, evolving, model);
    }
    if (drawn.empty()) {
      out_.skipped.push_back(
          "figure 7 (jamming density): no ISO, UNI, D2 or D3 state with a jamming density from "
          "p* (nu and p_star columns, p* > " +
          fmt(o_.min_p_star, 3) + ")");
      return;
    }
    add_figure(id, "Figure 7: jamming density along the strain history of each test",
               jamming_caption(evolving, counts), {&data, &model}, [&](Script& s) {
                 s.axes("accumulated strain path Σ (|dε_v| + |dε_{dev}|)", "jamming density ν_c",
                        "outside right top Left reverse width -1", path_top);
                 s.plot(points_and_model_lines(data, model, "strain_path", "nu_c", "nu_c_model",
                                               styles_by_mode(drawn)));
               });
  }

  // The states of one test in figure 7: the strain path at each row, and the measured nu_c (NaN
  // where unjammed or where eq. 4 has no root), from row `start`, the first with a measured
  // value (rows() when there is none).
  struct JammingTrack {
    std::vector<double> path, measured;
    std::size_t start = 0;
  };
  // Figure 7's states left out: at or below the p* threshold, or without a root of eq. 4.
  struct JammingCounts {
    int unjammed = 0, undefined = 0;
  };

  // The strain increment of figure 7 from row k-1 to row k: d eps_v = ln(nu_prev / nu) and
  // |d eps_dev|, each 0 where it is not finite (a volume fraction not positive, no eps_dev).
  struct StrainStep {
    double dv, dd;
  };
  static StrainStep strain_step(const std::vector<double>& nu, const std::vector<double>* eps,
                                std::size_t k) {
    const double dv = std::log(nu[k - 1] / nu[k]);
    const double dd = at(eps, k) - at(eps, k - 1);
    return {std::isfinite(dv) ? dv : 0.0, std::isfinite(dd) ? std::abs(dd) : 0.0};
  }

  // The strain path and measured nu_c of test t (with nu and p_star columns); counts the states
  // left out into *counts.
  JammingTrack jamming_track(const TestRecord& t, JammingCounts* counts) const {
    const auto& nu = *col(t, RC::kNu);
    const auto& ps = *col(t, RC::kPStar);
    const std::size_t n = t.series.rows();
    JammingTrack tr{std::vector<double>(n, 0.0), std::vector<double>(n, kNaN), n};
    for (std::size_t k = 0; k < n; ++k) {
      if (k > 0) {
        const StrainStep d = strain_step(nu, col(t, RC::kEpsDev), k);
        tr.path[k] = tr.path[k - 1] + std::abs(d.dv) + d.dd;
      }
      if (!(std::isfinite(ps[k]) && ps[k] > o_.min_p_star)) {
        ++counts->unjammed;
        continue;
      }
      if (const auto v = dc::jamming_density_from_pressure(nu[k], ps[k], model_.iso)) {
        tr.measured[k] = *v;
      } else {
        ++counts->undefined;
      }
    }
    for (std::size_t k = 0; k < n && tr.start == n; ++k) {
      if (std::isfinite(tr.measured[k])) {
        tr.start = k;
      }
    }
    return tr;
  }

  // The model's nu_c of test t from its start on, into `model`: from nu_c (ISO, or without an
  // evolving law) or the mean measured value at the start's strain path, then jamming_step row by
  // row (evolving law only).
  void jamming_model_rows(const TestRecord* t, const JammingTrack& tr, bool evolving,
                          Csv& model) const {
    const auto& nu = *col(*t, RC::kNu);
    const std::size_t n = t->series.rows();
    double nu_c = model_.iso.nu_c;
    if (evolving && !t->has_mode(Mode::kIso)) {
      double sum = 0.0;
      int count = 0;
      for (std::size_t k = tr.start; k < n && tr.path[k] == tr.path[tr.start]; ++k) {
        if (std::isfinite(tr.measured[k])) {
          sum += tr.measured[k];
          ++count;
        }
      }
      nu_c = sum / count;  // count >= 1: the start has a measured value
    }
    for (std::size_t k = tr.start; k < n; ++k) {
      if (evolving && k > tr.start) {
        const StrainStep d = strain_step(nu, col(*t, RC::kEpsDev), k);
        const double mid = std::sqrt(nu[k] * nu[k - 1]);
        nu_c = dc::jamming_step(nu_c, d.dv, d.dd, std::isfinite(mid) ? mid : nu[k], model_.jamming);
      }
      test_row(model, t, k);
      model.cell(tr.path[k]).cell(nu_c);
    }
  }

  // Figure 7's caption, with what its lines are and the counts of the states left out.
  std::string jamming_caption(bool evolving, const JammingCounts& c) const {
    return "The jamming density nu_c of every jammed state (p* > " + fmt(o_.min_p_star, 3) +
           ") of the ISO, UNI, D2 and D3 tests, measured by inverting eq. 4 in nu_c with the "
           "calibrated shared coefficients (points, one colour per mode), against the "
           "accumulated strain path sum |d eps_v| + |d eps_dev| from the start of each test. "
           "Lines: " +
           (evolving ? std::string("the fitted evolution law of nu_c followed row by row from "
                                   "each test's first jammed state (ISO: from nu_c; the others: "
                                   "from the mean measured value before any strain)")
                     : std::string("nu_c = " + fmt(model_.iso.nu_c, 5) +
                                   ", constant (the parameter file has no evolving jamming "
                                   "law)")) +
           ". " + std::to_string(c.undefined) +
           " jammed states where eq. 4 has no root in nu_c are left out" +
           (c.unjammed ? "; " + std::to_string(c.unjammed) +
                             " states at or below the p* threshold are unjammed and not shown"
                       : std::string()) +
           ".";
  }

  const FigureContext& ctx_;
  const ReportOptions& o_;
  dc::ModelCoefficients<double> model_;
  dc::ModelCoefficients<double> paper_;
  std::vector<const TestRecord*> iso_, uni_, d2_, d3_;
  FigureSet out_;
};

// The columns of test t that the figures read, of those it has.
std::vector<RC> figure_columns(const TestRecord& t) {
  std::vector<RC> cols = {RC::kTime, RC::kNu, RC::kStage};
  const bool deviatoric = t.has_mode(Mode::kD2) || t.has_mode(Mode::kD3);
  const bool sheared = t.has_mode(Mode::kUni) || deviatoric;
  if (t.has_mode(Mode::kIso) || sheared) {
    cols.insert(cols.end(), {RC::kPStar, RC::kCStar});
  }
  if (sheared) {
    cols.insert(cols.end(), {RC::kEpsDev, t.series.has(RC::kSSigned) ? RC::kSSigned : RC::kS});
  }
  if (deviatoric) {
    cols.push_back(t.series.has(RC::kFSigned) ? RC::kFSigned : RC::kFRatio);
  }
  std::erase_if(cols, [&t](RC c) { return !t.series.has(c); });
  return cols;
}

const char* non_finite_name(double v) {
  if (std::isnan(v)) {
    return "NaN";
  }
  return v > 0 ? "inf" : "-inf";
}

// The rows of test t to keep: false where a column that the figures read is not finite. One
// warning per such column into *warnings ("test 'iso': time is NaN at row 17 and 2 more rows;
// those rows are left out of the figures").
std::vector<bool> finite_rows(const TestRecord& t, std::vector<std::string>* warnings) {
  const std::size_t n = t.series.rows();
  std::vector<bool> keep(n, true);
  for (const RC c : figure_columns(t)) {
    const auto& v = t.series.at(c).values;
    std::size_t first = 0, count = 0;
    for (std::size_t k = 0; k < n && k < v.size(); ++k) {
      if (std::isfinite(v[k])) {
        continue;
      }
      if (count++ == 0) {
        first = k;
      }
      keep[k] = false;
    }
    if (count == 0) {
      continue;
    }
    std::string w = "test '" + common::printable(t.name) +
                    "': " + std::string(records::column_name(c)) + " is " +
                    non_finite_name(v[first]) + " at row " + std::to_string(first);
    if (count == 1) {
      w += "; that row is left out of the figures";
    } else {
      w += " and " + std::to_string(count - 1) + (count == 2 ? " more row" : " more rows") +
           "; those rows are left out of the figures";
    }
    warnings->push_back(std::move(w));
  }
  return keep;
}

// Adds to ctx a copy of test t (the records' test i) with the rows `keep` only, without the
// snapshots (the figures take those from the records).
void add_copy(FigureContext* ctx, const TestRecord& t, std::size_t i,
              const std::vector<bool>& keep) {
  TestRecord& copy = ctx->copies.emplace_back();
  copy.name = t.name;
  copy.mode = t.mode;
  copy.direction = t.direction;
  copy.start_state = t.start_state;
  copy.complete = t.complete;
  copy.numbers = t.numbers;
  copy.strings = t.strings;
  TestSource source{&t, i, {}};
  for (std::size_t k = 0; k < keep.size(); ++k) {
    if (keep[k]) {
      source.rows.push_back(k);
    }
  }
  for (const auto& col : t.series.columns()) {
    records::Series kept{col.name, col.unit, {}};
    kept.values.reserve(source.rows.size());
    for (const std::size_t k : source.rows) {
      kept.values.push_back(col.values.at(k));
    }
    copy.series.add_series(std::move(kept));
  }
  ctx->tests.push_back(&copy);
  ctx->sources[&copy] = std::move(source);
}

}  // namespace

std::vector<std::string> select_tests(FigureContext* ctx) {
  std::vector<std::string> warnings;
  const auto& tests = ctx->run->tests;
  for (std::size_t i = 0; i < tests.size(); ++i) {
    const TestRecord& t = tests[i];
    if (!t.complete) {
      continue;
    }
    const std::vector<bool> keep = finite_rows(t, &warnings);
    if (std::find(keep.begin(), keep.end(), false) == keep.end()) {
      ctx->tests.push_back(&t);
      ctx->sources[&t] = TestSource{&t, i, {}};
    } else {
      add_copy(ctx, t, i, keep);
    }
  }
  return warnings;
}

FigureSet build_figures(const FigureContext& ctx) {
  return Builder(ctx).build();
}

}  // namespace demcal::report::detail
