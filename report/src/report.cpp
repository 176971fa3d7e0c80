// write_report(): the figures (figures.cpp, rendered by gnuplot.cpp) and the HTML page.
#include "demcal/report/report.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <ctime>
#include <exception>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <system_error>
#include <thread>

#include <toml++/toml.h>

#include "demcal/common/printable.hpp"
#include "demcal/common/toml_guard.hpp"
#include "demcal/records/names.hpp"
#include "figures.hpp"
#include "gnuplot.hpp"
#include "output_dir.hpp"
#include "util.hpp"

namespace demcal::report {

namespace {

namespace fs = std::filesystem;
namespace dc = demcal::constitutive;
using detail::fmt;
using detail::html;
using records::TestRecord;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Top-level tables of the parameter file that ModelParameters reads itself.
bool is_model_key(std::string_view key) {
  return key == "schema_version" || key == "isotropic" || key == "anisotropy" || key == "jamming" ||
         key == "metadata";
}

std::string now_utc() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string meaning(std::string_view name) {
  static const std::map<std::string, std::string, std::less<>> kMeaning = {
      {"C0", "isostatic coordination number (eq. 2)"},
      {"C1", "prefactor of C* (eq. 2)"},
      {"alpha", "exponent of C* (eq. 2)"},
      {"nu_c", "jamming volume fraction (eqs. 2, 4)"},
      {"phi_c", "rattler fraction at jamming"},
      {"phi_v", "decay rate of the rattler fraction"},
      {"p0", "pressure prefactor (eq. 4)"},
      {"gamma_p", "pressure softening (eq. 4)"},
      {"jamming.nu_c_compression", "target of nu_c under compression"},
      {"jamming.nu_c_decompression", "target of nu_c under decompression"},
      {"jamming.beta_v", "rate of nu_c per unit volumetric strain"},
      {"jamming.beta_d", "rate of nu_c per unit deviatoric strain"},
      {"jamming.nu_c_shear", "shear target of nu_c far above jamming"},
      {"jamming.delta_shear", "shear target below nu_c_shear at jamming"},
      {"jamming.k_shear", "decay of that offset with nu / nu_c - 1"},
  };
  if (const auto it = kMeaning.find(name); it != kMeaning.end()) {
    return it->second;
  }
  const std::string_view q = name.substr(0, name.find('.'));
  if (q == "beta_s") {
    return "rate of the stress-ratio law";
  }
  if (q == "s_max") {
    return "saturated stress ratio";
  }
  if (q == "beta_F") {
    return "rate of the fabric law";
  }
  if (q == "F_max") {
    return "saturated fabric anisotropy";
  }
  if (q == "s_overshoot") {
    return "excess of the stress ratio's target at the start of shear";
  }
  if (q == "s_softening") {
    return "softening rate of that overshoot per deviatoric strain";
  }
  if (q == "F_overshoot") {
    return "excess of the fabric's target at the start of shear";
  }
  if (q == "F_softening") {
    return "softening rate of that overshoot per deviatoric strain";
  }
  if (q == "nu_c") {
    return "jamming density of one branch (not read by the model)";
  }
  return "";
}

// ---- generic rendering of TOML tables --------------------------------------------------------

std::string scalar_text(const toml::node& n) {
  if (const auto* s = n.as_string()) {
    return s->get();
  }
  if (const auto* i = n.as_integer()) {
    return std::to_string(i->get());
  }
  if (const auto* f = n.as_floating_point()) {
    return fmt(f->get(), 6);
  }
  if (const auto* b = n.as_boolean()) {
    return b->get() ? "true" : "false";
  }
  std::ostringstream os;
  n.visit([&os](const auto& v) { os << v; });
  return os.str();
}

bool is_scalar(const toml::node& n) {
  return !n.is_table() && !n.is_array();
}

bool is_number_array(const toml::array& a) {
  return std::all_of(a.begin(), a.end(), [](const toml::node& e) { return e.is_number(); });
}

// An array of equally long arrays of numbers.
bool is_matrix(const toml::array& a) {
  if (a.empty()) {
    return false;
  }
  std::size_t cols = 0;
  for (const auto& row : a) {
    const auto* r = row.as_array();
    if (!r || r->empty() || !is_number_array(*r)) {
      return false;
    }
    if (cols == 0) {
      cols = r->size();
    }
    if (r->size() != cols) {
      return false;
    }
  }
  return true;
}

double number_of(const toml::node& n) {
  if (const auto* i = n.as_integer()) {
    return static_cast<double>(i->get());
  }
  if (const auto* f = n.as_floating_point()) {
    return f->get();
  }
  return kNaN;
}

std::string array_text(const toml::array& a) {
  if (std::all_of(a.begin(), a.end(), [](const toml::node& e) { return is_scalar(e); })) {
    std::string s;
    std::size_t i = 0;
    for (const auto& e : a) {
      if (i == 24) {
        s += ", ... (" + std::to_string(a.size()) + " values)";
        break;
      }
      if (i++) {
        s += ", ";
      }
      s += scalar_text(e);
    }
    return "[" + s + "]";
  }
  std::ostringstream os;
  os << a;
  return os.str();
}

std::string cell_text(const toml::node& n) {
  if (const auto* a = n.as_array()) {
    return html(array_text(*a));
  }
  if (n.is_table()) {
    std::ostringstream os;
    os << *n.as_table();
    return "<code>" + html(os.str()) + "</code>";
  }
  return html(scalar_text(n));
}

void render_matrix(const toml::array& m, const std::vector<std::string>& labels, std::ostream& os) {
  const std::size_t cols = m.front().as_array()->size();
  const bool square = cols == m.size();
  bool unit = true;
  for (const auto& row : m) {
    for (const auto& v : *row.as_array()) {
      unit = unit && std::abs(number_of(v)) <= 1.0 + 1e-12;
    }
  }
  const bool labelled = labels.size() == m.size();
  os << "<table class=\"matrix\"><tr><th></th>";
  for (std::size_t j = 0; j < cols; ++j) {
    os << "<th>" << (labelled && square ? html(labels[j]) : std::to_string(j)) << "</th>";
  }
  os << "</tr>\n";
  std::size_t i = 0;
  for (const auto& row : m) {
    os << "<tr><th>" << (labelled ? html(labels[i]) : std::to_string(i)) << "</th>";
    for (const auto& v : *row.as_array()) {
      const double x = number_of(v);
      os << "<td";
      if (unit && std::isfinite(x)) {
        // Shade correlations: red positive, blue negative, by magnitude.
        const int a = static_cast<int>(std::lround(std::abs(x) * 60.0));
        os << " style=\"background: " << (x >= 0 ? "rgba(214,39,40," : "rgba(31,119,180,")
           << fmt(a / 100.0, 3) << ")\"";
      }
      os << ">" << fmt(x, 3) << "</td>";
    }
    os << "</tr>\n";
    ++i;
  }
  os << "</table>\n";
}

// The cells of one table of an array of tables: scalars and arrays by key, nested tables
// flattened to dotted keys ("coefficients.a").
void flatten_cells(const toml::table& t, const std::string& prefix,
                   std::vector<std::pair<std::string, const toml::node*>>* out) {
  for (const auto& [k, v] : t) {
    const std::string key = prefix + std::string(k.str());
    if (const auto* sub = v.as_table()) {
      flatten_cells(*sub, key + ".", out);
    } else {
      out->emplace_back(key, &v);
    }
  }
}

void render_array_of_tables(const toml::array& a, std::ostream& os) {
  std::vector<std::string> cols;
  std::vector<std::vector<std::pair<std::string, const toml::node*>>> rows;
  for (const auto& e : a) {
    rows.emplace_back();
    flatten_cells(*e.as_table(), "", &rows.back());
    for (const auto& [key, v] : rows.back()) {
      if (std::find(cols.begin(), cols.end(), key) == cols.end()) {
        cols.push_back(key);
      }
    }
  }
  os << "<table><tr>";
  for (const auto& c : cols) {
    os << "<th>" << html(c) << "</th>";
  }
  os << "</tr>\n";
  for (const auto& r : rows) {
    os << "<tr>";
    for (const auto& c : cols) {
      const auto it =
          std::find_if(r.begin(), r.end(), [&c](const auto& kv) { return kv.first == c; });
      os << "<td>" << (it != r.end() ? cell_text(*it->second) : "") << "</td>";
    }
    os << "</tr>\n";
  }
  os << "</table>\n";
}

void render_table(const toml::table& t, const std::string& path, int level, std::ostream& os) {
  // Scalars and plain arrays first, as one key/value table.
  bool any = false;
  for (const auto& [k, v] : t) {
    const auto* arr = v.as_array();
    if (v.is_table() || (arr && (arr->is_array_of_tables() || is_matrix(*arr)))) {
      continue;
    }
    if (!any) {
      os << "<table class=\"kv\">\n";
    }
    any = true;
    os << "<tr><th>" << html(k.str()) << "</th><td>" << cell_text(v) << "</td></tr>\n";
  }
  if (any) {
    os << "</table>\n";
  }
  const int h = std::min(level, 5);
  // Sub-sections: quality and cross-validation first, then the rest in key order.
  std::vector<std::pair<std::string_view, const toml::node*>> order;
  for (const std::string_view first : {"quality", "cross_validation", "provenance"}) {
    if (const toml::node* n = t.get(first)) {
      order.emplace_back(first, n);
    }
  }
  for (const auto& [k, v] : t) {
    if (k.str() != "quality" && k.str() != "cross_validation" && k.str() != "provenance") {
      order.emplace_back(k.str(), &v);
    }
  }
  for (const auto& [key_view, node] : order) {
    const toml::key k{key_view};
    const toml::node& v = *node;
    const std::string sub = path.empty() ? std::string(k.str()) : path + "." + std::string(k.str());
    const auto* arr = v.as_array();
    if (arr && !arr->empty() && arr->is_array_of_tables()) {
      os << "<h" << h << "><code>[[" << html(sub) << "]]</code></h" << h << ">\n";
      render_array_of_tables(*arr, os);
    } else if (arr && is_matrix(*arr)) {
      // Row and column labels: a string array of the same length in the same table.
      std::vector<std::string> labels;
      for (const auto& [k2, v2] : t) {
        const auto* a2 = v2.as_array();
        if (!a2 || a2->size() != arr->size() || a2->empty() ||
            !std::all_of(a2->begin(), a2->end(),
                         [](const toml::node& e) { return e.is_string(); })) {
          continue;
        }
        for (const auto& e : *a2) {
          labels.push_back(std::string(e.as_string()->get()));
        }
        break;
      }
      os << "<h" << h << "><code>" << html(sub) << "</code></h" << h << ">\n";
      render_matrix(*arr, labels, os);
    } else if (const auto* tab = v.as_table()) {
      os << "<h" << h << "><code>[" << html(sub) << "]</code></h" << h << ">\n";
      render_table(*tab, sub, level + 1, os);
    }
  }
}

// ---- the page ------------------------------------------------------------------------------

constexpr const char* kCss = R"(
body { font-family: "DejaVu Sans", Helvetica, Arial, sans-serif; margin: 0 auto; max-width: 1100px;
       padding: 1em 2em; color: #222; line-height: 1.4; }
h1 { border-bottom: 2px solid #1f77b4; padding-bottom: .2em; }
h2 { border-bottom: 1px solid #ccc; margin-top: 2em; }
table { border-collapse: collapse; margin: .5em 0 1em 0; font-size: 90%; }
th, td { border: 1px solid #ccc; padding: .2em .5em; text-align: left; vertical-align: top; }
th { background: #f0f4f8; }
td.num { text-align: right; font-family: "DejaVu Sans Mono", monospace; }
table.kv th { width: 16em; }
table.matrix td { text-align: right; font-family: "DejaVu Sans Mono", monospace; }
tr.warn td { background: #fff3cd; }
td.bad { background: #f8d7da; font-weight: bold; }
div.warnbox { background: #fff3cd; border-left: 5px solid #e0a800; padding: .4em .8em; margin: .5em 0; }
div.warnbox pre { white-space: pre-wrap; margin: .2em 0; }
div.note { background: #eef5fb; border-left: 5px solid #1f77b4; padding: .4em .8em; margin: .5em 0; }
pre.config { background: #f7f7f7; border: 1px solid #ddd; padding: .8em; overflow-x: auto; font-size: 85%; }
figure { margin: 1.5em 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: 90%; color: #444; }
.links a { margin-right: 1em; font-size: 85%; }
nav a { margin-right: 1em; }
)";

std::string num_cell(double v, int digits = 4) {
  return "<td class=\"num\">" + (std::isfinite(v) ? fmt(v, digits) : std::string("–")) + "</td>";
}

const std::vector<double>* col(const TestRecord& t, const std::string& name) {
  return t.series.has(name) ? &t.series.at(name).values : nullptr;
}

// Largest finite value of a column over rows where `keep(k)` holds; NaN when none.
template <typename Keep>
double max_of(const std::vector<double>* c, Keep keep) {
  double m = kNaN;
  if (!c) {
    return m;
  }
  for (std::size_t k = 0; k < c->size(); ++k) {
    const double v = (*c)[k];
    if (std::isfinite(v) && keep(k) && !(v <= m)) {
      m = v;
    }
  }
  return m;
}

// The thresholds of the diagnostics table: the options where given, else the records', else
// those `demcal fit` applies to records without thresholds. States at or below the records'
// min_p_star (options.min_p_star for records without one) are not checked.
ThresholdsUsed effective_thresholds(const records::RunRecord& run, const ReportOptions& o) {
  ThresholdsUsed th;
  const auto& q = run.quasi_static;
  const std::string none = "default (the records carry no thresholds)";
  auto pick = [&q, &none](double option, double recorded, double fallback, double& value,
                          std::string& source) {
    if (std::isfinite(option)) {
      value = option;
      source = "command line";
    } else if (q) {
      value = recorded;
      source = "records";
    } else {
      value = fallback;
      source = none;
    }
  };
  pick(o.max_inertial_number, q ? q->max_inertial_number : kNaN,
       records::kMaxInertialNumberWithoutThresholds, th.max_inertial_number,
       th.max_inertial_number_source);
  pick(o.max_kinetic_ratio, q ? q->max_kinetic_ratio : kNaN,
       records::kMaxKineticRatioWithoutThresholds, th.max_kinetic_ratio,
       th.max_kinetic_ratio_source);
  th.min_p_star = q ? q->min_p_star : o.min_p_star;
  return th;
}

// A number of a TOML table, NaN when absent or not a number.
double number_at(const toml::table* t, std::string_view key) {
  if (t == nullptr) {
    return kNaN;
  }
  const toml::node* n = t->get(key);
  if (n == nullptr) {
    return kNaN;
  }
  if (const auto* i = n->as_integer()) {
    return static_cast<double>(i->get());
  }
  if (const auto* f = n->as_floating_point()) {
    return f->get();
  }
  return kNaN;
}

std::string string_at(const toml::table& t, std::string_view key) {
  const toml::node* n = t.get(key);
  return n && n->is_string() ? std::string(n->as_string()->get()) : std::string();
}

// The fit's quality table of the parameter file ([[calibration.quality]]); rows that are not
// tables are skipped.
std::vector<QualityRow> read_quality(const toml::table& extra) {
  std::vector<QualityRow> rows;
  const toml::array* a = extra.at_path("calibration.quality").as_array();
  if (a == nullptr) {
    return rows;
  }
  for (const toml::node& e : *a) {
    const toml::table* t = e.as_table();
    if (t == nullptr) {
      continue;
    }
    QualityRow r;
    r.block = string_at(*t, "block");
    r.mode = string_at(*t, "mode");
    r.quantity = string_at(*t, "quantity");
    r.role = string_at(*t, "role");
    const double points = number_at(t, "points");
    r.points =
        std::isfinite(points) && points >= 0.0 && points < 2e9 ? static_cast<int>(points) : 0;
    r.rms = number_at(t, "rms");
    r.max_relative_error = number_at(t, "max_relative_error");
    r.r_squared = number_at(t, "r_squared");
    rows.push_back(std::move(r));
  }
  return rows;
}

// [calibration.isotropic.correlation]: a square number matrix with one string name per row, or
// nothing (absent or of another shape: the report then propagates the standard errors alone).
std::optional<detail::ParameterCorrelation> read_correlation(const toml::table& extra) {
  const toml::array* names = extra.at_path("calibration.isotropic.correlation.names").as_array();
  const toml::array* m = extra.at_path("calibration.isotropic.correlation.matrix").as_array();
  if (names == nullptr || m == nullptr || names->size() != m->size() || !is_matrix(*m)) {
    return std::nullopt;
  }
  detail::ParameterCorrelation c;
  for (const toml::node& n : *names) {
    const auto v = n.value<std::string>();
    if (!v) {
      return std::nullopt;
    }
    c.names.push_back(*v);
  }
  for (const toml::node& row : *m) {
    const toml::array& r = *row.as_array();
    if (r.size() != names->size()) {
      return std::nullopt;
    }
    std::vector<double>& out = c.matrix.emplace_back();
    for (const toml::node& v : r) {
      out.push_back(number_of(v));
    }
  }
  return c;
}

// The replica spread of one parameter ([calibration.replicas.parameters.NAME]).
struct Spread {
  double mean = kNaN;
  double std_dev = kNaN;
  int n = 0;  // replicas counted
};

std::map<std::string, Spread> read_replica_spread(const toml::table* extra) {
  std::map<std::string, Spread> out;
  if (extra == nullptr) {
    return out;
  }
  const toml::table* params = extra->at_path("calibration.replicas.parameters").as_table();
  if (params == nullptr) {
    return out;
  }
  for (const auto& [k, v] : *params) {
    const toml::table* t = v.as_table();
    if (t == nullptr) {
      continue;
    }
    Spread sp;
    sp.mean = number_at(t, "mean");
    sp.std_dev = number_at(t, "std_dev");
    const double n = number_at(t, "n");
    const toml::array* values = t->get_as<toml::array>("values");
    sp.n = std::isfinite(n) && n >= 0.0 && n < 1e9 ? static_cast<int>(n)
           : values                                ? static_cast<int>(values->size())
                                                   : 0;
    out[std::string(k.str())] = sp;
  }
  return out;
}

void run_section(const records::RunRecord& run, const std::string& run_path,
                 const std::string& params_path, const ReportSummary& summary, std::ostream& os) {
  os << "<table class=\"kv\">\n";
  auto kv = [&os](const std::string& k, const std::string& v) {
    os << "<tr><th>" << html(k) << "</th><td>" << html(v) << "</td></tr>\n";
  };
  kv("records file", run_path);
  if (!params_path.empty()) {
    kv("parameter file", params_path);
  }
  kv("written by", run.demcal_version);
  kv("seed", std::to_string(run.seed));
  kv("host", run.host);
  kv("run started / ended", run.start_time + " / " + run.end_time);
  kv("tests", std::to_string(run.tests.size()) + " (" +
                  std::to_string(run.tests.size() - summary.skipped_tests.size()) + " complete)");
  kv("report written",
     now_utc() + " by gnuplot " + summary.gnuplot_version + " (" + summary.png_terminal + ")");
  os << "</table>\n";
  if (run.checkpoint) {
    os << "<div class=\"warnbox\">The records hold a checkpoint of the interrupted test <b>"
       << html(run.checkpoint->name)
       << "</b>: the run is not finished (resume it with <code>demcal simulate --resume</code>)."
       << "</div>\n";
  }
  for (const auto& s : summary.skipped_tests) {
    os << "<div class=\"warnbox\">Test <b>" << html(s)
       << "</b> is incomplete and is left out of the figures and tables.</div>\n";
  }
  for (const auto& w : summary.warnings) {
    os << "<div class=\"warnbox\">" << html(w) << "</div>\n";
  }
}

// "[lower, upper]" or "" without bounds (built with a stream: GCC 12 misreports the string
// concatenation as an overlapping memcpy, -Wrestrict).
std::string bounds_text(const dc::Parameter& p) {
  if (!p.lower && !p.upper) {
    return "";
  }
  std::ostringstream os;
  os << '[' << (p.lower ? fmt(*p.lower, 4) : "-inf") << ", " << (p.upper ? fmt(*p.upper, 4) : "inf")
     << ']';
  return os.str();
}

void parameter_section(const dc::ModelParameters& params, const toml::table* extra,
                       std::ostream& os) {
  const std::map<std::string, Spread> spread = read_replica_spread(extra);
  const bool replicas = !spread.empty();
  os << "<p>Values of the parameter file with their standard errors (from calibration, where "
        "it gave them), next to the paper's values (Kumar et al.; docs/theory.md, \"Default "
        "parameters\"). "
        "<i>z</i> = (value - paper) / standard error.";
  if (replicas) {
    os << " Replicas: the mean and sample standard deviation of each parameter over the "
          "replicas fitted alone (n of them; [calibration.replicas]), the sample-to-sample "
          "spread beside the pooled fit's standard error.";
  }
  os << "</p>\n";
  os << "<table><tr><th>parameter</th><th>meaning</th><th>value</th><th>std. error</th>"
     << (replicas ? "<th>replica mean</th><th>replica std. dev.</th><th>n</th>" : "")
     << "<th>rel. error</th><th>held</th><th>bounds</th><th>paper</th><th>value / paper - 1</th>"
        "<th>z</th></tr>\n";
  for (const auto& p : params.parameters()) {
    const double paper = paper_value(p.name);
    const double se = p.std_error.value_or(kNaN);
    os << "<tr><td><code>" << html(p.name) << "</code></td><td>" << html(meaning(p.name)) << "</td>"
       << num_cell(p.value, 6) << num_cell(se, 3);
    if (replicas) {
      const auto it = spread.find(p.name);
      const Spread sp = it != spread.end() ? it->second : Spread{};
      os << num_cell(sp.mean, 6) << num_cell(sp.std_dev, 3) << "<td class=\"num\">"
         << (it != spread.end() ? std::to_string(sp.n) : std::string("–")) << "</td>";
    }
    os << "<td class=\"num\">"
       << (std::isfinite(se) && p.value != 0.0 ? fmt(100.0 * se / std::abs(p.value), 3) + " %"
                                               : std::string("–"))
       << "</td><td>" << (p.fixed ? "fixed" : "") << "</td><td>" << bounds_text(p) << "</td>"
       << num_cell(paper, 4) << "<td class=\"num\">"
       << (std::isfinite(paper) ? fmt(100.0 * (p.value / paper - 1.0), 3) + " %" : std::string("–"))
       << "</td>"
       << num_cell(
              std::isfinite(paper) && std::isfinite(se) && se > 0 ? (p.value - paper) / se : kNaN,
              3)
       << "</tr>\n";
  }
  os << "</table>\n<p>Forms of the volume-fraction dependence (x = ν/ν<sub>c</sub> - 1): ";
  for (int q = 0; q < dc::kAnisotropyQuantityCount; ++q) {
    const auto quantity = static_cast<dc::AnisotropyQuantity>(q);
    os << (q ? ", " : "") << "<code>" << dc::quantity_name(quantity) << "</code> "
       << dc::form_name(params.form(quantity));
  }
  os << ".</p>\n";
  if (!params.metadata().empty()) {
    os << "<table class=\"kv\">\n";
    for (const auto& [k, v] : params.metadata()) {
      os << "<tr><th>metadata." << html(k) << "</th><td>" << html(v) << "</td></tr>\n";
    }
    os << "</table>\n";
  }
}

void agreement_section(const ReportSummary& s, std::ostream& os) {
  if (s.quality.empty()) {
    os << "<p>The parameter file has no quality table (<code>[[calibration.quality]]</code>, "
          "written by <code>demcal fit</code>): no error figures of C*, φ<sub>r</sub> and p* "
          "on this page.</p>\n";
  } else {
    os << "<p>The calibration's quality table, as <code>demcal fit</code> computed and printed "
          "it (<code>[[calibration.quality]]</code> of the parameter file; docs/calibration.md, "
          "\"Quality\"): on the states the fit selected, per mode (role <i>fit</i>: a mode of "
          "the fit; <i>prediction</i>: cross-validation), <code>rms</code> = √(mean (model - "
          "y)²), <code>max_relative_error</code> = max |model - y| / max(|y|, relative_floor · "
          "max|y|) and R². The paper reports errors below 1 % for ISO and UNI and 1-2 % for the "
          "deviatoric end states (p*).</p>\n";
    os << "<table><tr><th>block</th><th>mode</th><th>quantity</th><th>role</th><th>points</th>"
          "<th>rms</th><th>max_relative_error</th><th>R²</th></tr>\n";
    for (const auto& q : s.quality) {
      os << "<tr><td>" << html(q.block) << "</td><td>" << html(q.mode) << "</td><td>"
         << html(q.quantity) << "</td><td>" << html(q.role) << "</td><td class=\"num\">" << q.points
         << "</td>" << num_cell(q.rms, 3) << num_cell(q.max_relative_error, 3)
         << num_cell(q.r_squared, 4) << "</tr>\n";
    }
    os << "</table>\n";
  }
  if (s.agreement.empty()) {
    return;
  }
  os << "<p>Computed by the report: the calibrated law followed by the material-point driver "
        "along every shear curve (from its first sheared state) and along UNI, against the DEM "
        "data.</p>\n";
  os << "<table><tr><th>path</th><th>quantity</th><th>points</th><th>RMS error</th></tr>\n";
  for (const auto& a : s.agreement) {
    os << "<tr><td>" << html(a.set) << "</td><td>" << html(a.quantity) << "</td>"
       << "<td class=\"num\">" << a.points << "</td>" << num_cell(a.rms_absolute, 3) << "</tr>\n";
  }
  os << "</table>\n";
}

void figure_section(const ReportSummary& s, std::ostream& os) {
  for (const auto& f : s.figures) {
    os << "<figure id=\"" << html(f.id) << "\">\n<h3>" << html(f.title) << "</h3>\n";
    const std::string& img = !f.png.empty() ? f.png : f.svg;
    os << "<img src=\"" << html(img) << "\" width=\"" << f.width << "\" alt=\"" << html(f.title)
       << "\">\n";
    os << "<figcaption>" << html(f.caption) << "<div class=\"links\">";
    if (!f.png.empty()) {
      os << "<a href=\"" << html(f.png) << "\">PNG</a>";
    }
    if (!f.svg.empty()) {
      os << "<a href=\"" << html(f.svg) << "\">SVG</a>";
    }
    for (const auto& c : f.csv) {
      os << "<a href=\"" << html(c) << "\">" << html(c) << "</a>";
    }
    os << "<a href=\"" << html(f.script) << "\">" << html(f.script) << "</a></div></figcaption>\n"
       << "</figure>\n";
  }
  for (const auto& sk : s.skipped_figures) {
    os << "<div class=\"note\">Not drawn: " << html(sk) << ".</div>\n";
  }
}

void diagnostics_section(const std::vector<const TestRecord*>& tests, const ThresholdsUsed& th,
                         const toml::table* extra, std::ostream& os) {
  const double p_floor = th.min_p_star;
  os << "<p>Per test: the largest inertial number I = rate 2⟨r⟩ √(ρ/P) and kinetic-to-elastic "
        "energy ratio along the test (jammed states only, p* &gt; "
     << fmt(p_floor, 3) << "), against the thresholds I &le; " << fmt(th.max_inertial_number, 3)
     << " (" << html(th.max_inertial_number_source) << ") and E<sub>kin</sub>/E<sub>el</sub> &le; "
     << fmt(th.max_kinetic_ratio, 3) << " (" << html(th.max_kinetic_ratio_source)
     << "; cells above them in red)";
  // The fit's own filter, where the parameter file gives one that differs.
  const toml::table* sel = extra ? extra->at_path("calibration.selection").as_table() : nullptr;
  const double fit_i = number_at(sel, "max_inertial_number");
  const double fit_k = number_at(sel, "max_kinetic_ratio");
  if ((std::isfinite(fit_i) && fit_i != th.max_inertial_number) ||
      (std::isfinite(fit_k) && fit_k != th.max_kinetic_ratio)) {
    os << "; the fit dropped states above I = " << fmt(fit_i, 3)
       << " and E<sub>kin</sub>/E<sub>el</sub> = " << fmt(fit_k, 3)
       << " (the parameter file's <code>calibration.selection</code>)";
  }
  os << ". Rows of tests with quasi-static warnings are highlighted; the warnings follow the "
        "table.</p>\n";
  os << "<table><tr><th>test</th><th>mode</th><th>start state</th><th>samples</th><th>ν first "
        "→ last</th><th>p* last</th><th>max I</th><th>max E<sub>kin</sub>/E<sub>el</sub></th>"
        "<th>steps</th><th>wall time (s)</th><th>particle-steps/s</th><th>warnings</th></tr>\n";
  for (const TestRecord* t : tests) {
    const auto* nu = col(*t, "nu");
    const auto* ps = col(*t, "p_star");
    auto jammed = [ps, p_floor](std::size_t k) {
      return ps && k < ps->size() && (*ps)[k] > p_floor;
    };
    const double max_i = max_of(col(*t, "inertial_number"), jammed);
    const double max_k = max_of(col(*t, "kinetic_ratio"), jammed);
    std::string warnings;
    if (const auto it = t->strings.find("warnings"); it != t->strings.end()) {
      warnings = it->second;
    }
    const auto count = static_cast<long>(std::count(warnings.begin(), warnings.end(), '\n') +
                                         (!warnings.empty() && warnings.back() != '\n' ? 1 : 0));
    auto num = [t](const char* key) {
      const auto it = t->numbers.find(key);
      return it == t->numbers.end() ? kNaN : it->second;
    };
    os << "<tr" << (count ? " class=\"warn\"" : "") << "><td><a href=\"#test-" << html(t->name)
       << "\">" << html(t->name) << "</a></td><td>" << records::to_string(t->mode) << "</td><td>"
       << html(t->start_state.empty() ? "(gas)" : t->start_state) << "</td><td class=\"num\">"
       << t->series.rows() << "</td><td class=\"num\">"
       << (nu && !nu->empty() ? fmt(nu->front(), 4) + " → " + fmt(nu->back(), 4) : std::string("–"))
       << "</td>" << num_cell(ps && !ps->empty() ? ps->back() : kNaN, 3);
    os << (th.max_inertial_number > 0.0 && max_i > th.max_inertial_number
               ? "<td class=\"num bad\">" + fmt(max_i, 3) + "</td>"
               : num_cell(max_i, 3));
    os << (th.max_kinetic_ratio > 0.0 && max_k > th.max_kinetic_ratio
               ? "<td class=\"num bad\">" + fmt(max_k, 3) + "</td>"
               : num_cell(max_k, 3));
    os << num_cell(num("steps"), 8) << num_cell(num("wall_time_s"), 4)
       << num_cell(num("particle_steps_per_s"), 3) << "<td class=\"num\">" << count
       << "</td></tr>\n";
  }
  os << "</table>\n";
  for (const TestRecord* t : tests) {
    const auto it = t->strings.find("warnings");
    if (it == t->strings.end() || it->second.empty()) {
      continue;
    }
    os << "<div class=\"warnbox\" id=\"test-" << html(t->name) << "\"><b>" << html(t->name)
       << "</b>: quasi-static warnings<pre>" << html(it->second) << "</pre></div>\n";
  }
}

void groups_section(const std::vector<const TestRecord*>& tests, std::ostream& os) {
  std::vector<std::string> keys;
  for (const TestRecord* t : tests) {
    for (const auto& [k, v] : t->numbers) {
      if (k.starts_with("groups.") && std::find(keys.begin(), keys.end(), k) == keys.end()) {
        keys.push_back(k);
      }
    }
  }
  if (keys.empty()) {
    os << "<p>The records carry no dimensionless groups (numbers <code>groups.*</code>).</p>\n";
    return;
  }
  std::sort(keys.begin(), keys.end());
  os << "<p>The dimensionless groups of every test (records numbers <code>groups.*</code>, "
        "docs/theory.md): contact durations, restitutions and damping ratios of the smallest, "
        "mean and largest pairs, background relaxation time, time step and strain rate in units "
        "of the contact duration, and the inertial number at the end of the test.</p>\n";
  os << "<table><tr><th>group</th>";
  for (const TestRecord* t : tests) {
    os << "<th>" << html(t->name) << "</th>";
  }
  os << "</tr>\n";
  for (const auto& k : keys) {
    os << "<tr><th>" << html(k.substr(7)) << "</th>";
    for (const TestRecord* t : tests) {
      const auto it = t->numbers.find(k);
      os << num_cell(it == t->numbers.end() ? kNaN : it->second, 4);
    }
    os << "</tr>\n";
  }
  os << "</table>\n";
}

std::string page(const records::RunRecord& run, const std::string& run_path,
                 const std::string& params_path, const dc::ModelParameters& params,
                 const toml::table* extra, const std::vector<const TestRecord*>& tests,
                 const ReportSummary& summary) {
  std::ostringstream os;
  os << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
     << "<title>demcal report: " << html(fs::path(run_path).filename().string())
     << "</title>\n<style>" << kCss << "</style>\n</head>\n<body>\n"
     << "<h1>demcal report: " << html(fs::path(run_path).filename().string()) << "</h1>\n"
     << "<nav><a href=\"#run\">run</a><a href=\"#parameters\">parameters</a>"
     << "<a href=\"#figures\">figures</a><a href=\"#agreement\">model against DEM</a>"
     << (extra ? "<a href=\"#calibration\">calibration</a>" : "")
     << "<a href=\"#diagnostics\">quasi-static diagnostics</a>"
     << "<a href=\"#groups\">dimensionless groups</a><a href=\"#config\">config</a></nav>\n";
  os << "<h2 id=\"run\">Run</h2>\n";
  run_section(run, run_path, params_path, summary, os);
  os << "<h2 id=\"parameters\">Parameters</h2>\n";
  parameter_section(params, extra, os);
  os << "<h2 id=\"figures\">Figures</h2>\n";
  figure_section(summary, os);
  os << "<h2 id=\"agreement\">Model against DEM</h2>\n";
  agreement_section(summary, os);
  if (extra) {
    os << "<h2 id=\"calibration\">Calibration</h2>\n<p>The tables of the parameter file beyond "
          "the model's own, as written by the calibration (quality per block and mode, "
          "cross-validation, correlations, provenance, ...).</p>\n";
    render_table(*extra, "", 3, os);
  }
  os << "<h2 id=\"diagnostics\">Quasi-static diagnostics</h2>\n";
  diagnostics_section(tests, summary.thresholds, extra, os);
  os << "<h2 id=\"groups\">Dimensionless groups</h2>\n";
  groups_section(tests, os);
  os << "<h2 id=\"config\">Config of the run</h2>\n<pre class=\"config\">" << html(run.config_text)
     << "</pre>\n";
  if (!run.parameters.empty()) {
    os << "<h3>Material and particle parameters (records)</h3>\n<table class=\"kv\">\n";
    for (const auto& [k, v] : run.parameters) {
      os << "<tr><th>" << html(k) << "</th>" << num_cell(v, 6) << "</tr>\n";
    }
    os << "</table>\n";
  }
  os << "<p style=\"font-size:80%;color:#777\">Written by demcal report. Every figure has its "
        "gnuplot script and CSV data beside it in this folder; re-render with <code>gnuplot "
        "FIGURE.gp</code>.</p>\n</body>\n</html>\n";
  return os.str();
}

// Record names reach file names, CSV cells and the page (and, before this check existed,
// gnuplot scripts): the records reader refuses invalid ones, and so does the report, which may be
// given a RunRecord built in memory. Throws ReportError naming the test.
void check_record_names(const records::RunRecord& run) {
  const std::string rule = " (names are 1 to " + std::to_string(records::kMaxNameLength) +
                           " characters from A-Z a-z 0-9 _ . + -, the first a letter, a digit "
                           "or _); no report is written";
  auto name = [&rule](const std::string& label, const std::string& n) {
    const std::string why = records::name_problem(n);
    if (!why.empty()) {
      throw ReportError("records: " + label + " '" + common::printable(n) + "' " + why + rule);
    }
  };
  auto test = [&name](const TestRecord& t, const std::string& prefix) {
    name(prefix + "the test name", t.name);
    const std::string label = prefix + "test '" + t.name + "': ";
    if (!t.start_state.empty()) {
      name(label + "the start state name", t.start_state);
    }
    for (const auto& snap : t.snapshots) {
      name(label + "the snapshot name", snap.name);
    }
  };
  for (const auto& t : run.tests) {
    test(t, "");
  }
  if (run.checkpoint) {
    test(*run.checkpoint, "the checkpoint: ");
  }
}

// What is wrong with a figure file gnuplot was to write: "" when it is complete (a PNG ends with
// its IEND chunk, an SVG with its closing tag), else "no FILE" or "an incomplete FILE (N bytes)",
// as a full disk leaves it.
std::string figure_file_problem(const fs::path& dir, const std::string& file) {
  std::error_code ec;
  const auto size = fs::file_size(dir / file, ec);
  if (ec || size == 0 || !fs::is_regular_file(dir / file, ec)) {
    return "no " + file;
  }
  std::ifstream in(dir / file, std::ios::binary);
  const std::size_t tail = std::min<std::size_t>(size, 64);
  in.seekg(static_cast<std::streamoff>(size - tail));
  std::string end(tail, '\0');
  in.read(end.data(), static_cast<std::streamsize>(tail));
  const bool png = file.ends_with(".png");
  const bool complete = in && (png ? end.ends_with(std::string_view("IEND\xae\x42\x60\x82", 8))
                                   : end.find("</svg>") != std::string::npos);
  if (complete) {
    return "";
  }
  return "an incomplete " + file + " (" + std::to_string(size) + " bytes, without the end of " +
         (png ? "a PNG file)" : "an SVG document)");
}

// Why gnuplot, which exited with status 0, left `problem` ("no FILE"): the folder cannot be
// written (the system's reason and the free space), and what gnuplot printed.
std::string no_output_message(const fs::path& dir, const std::string& problem,
                              const std::string& script, const std::string& gnuplot_output) {
  std::string why = detail::why_not_writable(dir);
  const std::string said = detail::output_tail(gnuplot_output, 600);
  if (!said.empty()) {
    why += (why.empty() ? "" : "; ") + std::string("gnuplot printed: ") + said;
  }
  if (why.empty()) {
    why = "gnuplot exited with status 0 and printed nothing";
  }
  return "gnuplot wrote " + problem + " from " + script + ": " + why;
}

// Writes the figures' data and scripts into `dir` and renders them there, up to options.jobs
// gnuplot processes at once; adds the figures to summary->figures. `shown` is the report folder
// as the caller named it, for messages. Throws the first failing figure's ReportError.
void write_outputs(const fs::path& dir, const fs::path& shown, const detail::Gnuplot& gp,
                   const detail::FigureSet& figs, const ReportOptions& options,
                   ReportSummary* summary) {
  for (const auto& f : figs.figures) {
    for (const auto& [name, content] : f.csv) {
      detail::write_file(dir, name, content);
    }
    detail::write_file(dir, f.info.script, f.script);
  }
  std::string formats;
  if (options.png) {
    formats += "png";
  }
  if (options.svg) {
    formats += formats.empty() ? "svg" : " svg";
  }
  const std::string settings = "formats='" + formats + "'; pngterm='" +
                               (gp.png_terminal.empty() ? "png" : gp.png_terminal) + "'";
  struct Job {
    const detail::FigureData* fig;
    std::exception_ptr error;
  };
  std::vector<Job> jobs;
  for (const auto& f : figs.figures) {
    jobs.push_back({&f, nullptr});
  }
  auto render = [&](Job& j) {
    try {
      const FigureInfo& info = j.fig->info;
      const std::string script = (shown / info.script).string();
      const std::string output = detail::run_gnuplot_script(gp, dir, info.script, settings, script);
      for (const std::string* file : {&info.png, &info.svg}) {
        if (file->empty()) {
          continue;
        }
        const std::string problem = figure_file_problem(dir, *file);
        if (!problem.empty()) {
          throw ReportError(no_output_message(dir, problem, script, output));
        }
      }
    } catch (...) {
      j.error = std::current_exception();
    }
  };
  const std::size_t workers = std::min<std::size_t>(
      jobs.size(), options.jobs > 0 ? static_cast<std::size_t>(options.jobs)
                                    : std::max(1u, std::thread::hardware_concurrency()));
  std::atomic<std::size_t> next{0};
  std::vector<std::thread> pool;
  for (std::size_t w = 1; w < workers; ++w) {
    pool.emplace_back([&] {
      for (std::size_t i = next++; i < jobs.size(); i = next++) {
        render(jobs[i]);
      }
    });
  }
  for (std::size_t i = next++; i < jobs.size(); i = next++) {
    render(jobs[i]);
  }
  for (auto& t : pool) {
    t.join();
  }
  for (const auto& j : jobs) {
    if (j.error) {
      std::rethrow_exception(j.error);  // the first failing figure
    }
  }
  for (const auto& j : jobs) {
    summary->figures.push_back(j.fig->info);
  }
}

}  // namespace

bool ReportOptions::is_valid(std::string* error) const {
  auto fail = [error](const std::string& what) {
    if (error) {
      *error = what;
    }
    return false;
  };
  if (output_dir.empty()) {
    return fail("output_dir: must not be empty");
  }
  if (gnuplot.empty()) {
    return fail("gnuplot: must not be empty");
  }
  if (!png && !svg) {
    return fail("png, svg: at least one format must be on");
  }
  if (width < 200 || width > 10000) {
    return fail("width: must be in [200, 10000] pixels");
  }
  if (height < 150 || height > 10000) {
    return fail("height: must be in [150, 10000] pixels");
  }
  if (font_size != 0 && (font_size < 6 || font_size > 48)) {
    return fail("font_size: must be 0 (automatic) or in [6, 48] points");
  }
  if (!std::isfinite(min_p_star) || min_p_star < 0.0) {
    return fail("min_p_star: must be >= 0");
  }
  for (const auto& [name, v] : {std::pair{"max_inertial_number", max_inertial_number},
                                std::pair{"max_kinetic_ratio", max_kinetic_ratio}}) {
    if (!std::isnan(v) && !(v >= 0.0 && std::isfinite(v))) {
      return fail(std::string(name) + ": must be a finite number >= 0 (0: no threshold)");
    }
  }
  if (jobs < 0) {
    return fail("jobs: must be >= 0 (0: one per hardware thread)");
  }
  return true;
}

int ReportOptions::effective_font_size() const {
  if (font_size > 0) {
    return font_size;
  }
  const double scale = std::min(width / 1000.0, height / 700.0);
  return std::clamp(static_cast<int>(std::lround(13.0 * scale)), 7, 48);
}

std::string ReportSummary::full_report() const {
  std::ostringstream os;
  os << "report: " << index_html << " (" << figures.size() << " figures, gnuplot "
     << gnuplot_version << ")\n";
  for (const auto& f : figures) {
    os << "  " << f.id << ": " << (f.png.empty() ? "" : f.png + " ")
       << (f.svg.empty() ? "" : f.svg + " ") << f.script;
    for (const auto& c : f.csv) {
      os << " " << c;
    }
    os << "\n";
  }
  for (const auto& s : skipped_figures) {
    os << "  not drawn: " << s << "\n";
  }
  for (const auto& s : skipped_tests) {
    os << "  left out (incomplete): " << s << "\n";
  }
  for (const auto& w : warnings) {
    os << "  warning: " << w << "\n";
  }
  if (quality.empty()) {
    os << "  the parameter file has no quality table ([[calibration.quality]] of demcal fit)\n";
  } else {
    os << "  quality of the fit (block mode quantity role: points, rms, max_relative_error, R^2; "
          "the parameter file's [[calibration.quality]]):\n";
  }
  for (const auto& q : quality) {
    if (q.quantity != "p_star") {
      continue;
    }
    os << "    " << q.block << " " << q.mode << " " << q.quantity << " " << q.role << ": "
       << q.points << ", " << fmt(q.rms, 6) << ", " << fmt(q.max_relative_error, 6) << ", "
       << fmt(q.r_squared, 6) << "\n";
  }
  return os.str();
}

double paper_value(std::string_view name) {
  if (name == "C0") {
    return 6.0;
  }
  if (name == "C1") {
    return 8.164;
  }
  if (name == "alpha") {
    return 0.57;
  }
  if (name == "nu_c") {
    return 0.665;
  }
  if (name == "p0") {
    return 0.039;
  }
  if (name == "gamma_p") {
    return 0.011;
  }
  return kNaN;
}

dc::ModelParameters parse_parameter_text(std::string_view text, std::string_view source) {
  toml::table doc;
  try {
    common::check_toml_text(text, source);
    doc = toml::parse(text, source);
  } catch (const std::exception&) {                       // a TOML limit or a syntax error
    return dc::ModelParameters::from_toml(text, source);  // its message: line, column, what
  }
  bool extra = false;
  for (const auto& [k, v] : doc) {
    extra = extra || !is_model_key(k.str());
  }
  if (!extra) {
    return dc::ModelParameters::from_toml(text, source);
  }
  toml::table model;
  for (const auto& [k, v] : doc) {
    if (is_model_key(k.str())) {
      model.insert(k, v);
    }
  }
  std::ostringstream os;
  os << model;
  return dc::ModelParameters::from_toml(os.str(), source);
}

namespace {

// The tables of the parameter file's text beyond the model's ([calibration], ...): nullopt for an
// empty text or one without any. Throws ReportError for a text that is not TOML or exceeds a
// TOML limit (common::check_toml_text), naming `params_path` ("<parameters>" when empty).
std::optional<toml::table> extra_tables(const std::string& text, const std::string& params_path) {
  if (text.empty()) {
    return std::nullopt;
  }
  toml::table extra;
  bool has_extra = false;
  try {
    const std::string source = params_path.empty() ? "<parameters>" : params_path;
    common::check_toml_text(text, source);
    const toml::table doc = toml::parse(text, source);
    for (const auto& [k, v] : doc) {
      if (!is_model_key(k.str())) {
        extra.insert(k, v);
        has_extra = true;
      }
    }
  } catch (const common::TomlLimitError& e) {
    throw ReportError(e.what());
  } catch (const toml::parse_error& e) {
    throw ReportError("parameter file text is not TOML: " +
                      common::printable(e.description(), 300));
  }
  return has_extra ? std::optional<toml::table>(std::move(extra)) : std::nullopt;
}

// What the summary knows before any figure is drawn: the output paths and gnuplot, the incomplete
// tests left out (the complete ones, in record order, into `complete`), the test selection's
// warnings (detail::select_tests(ctx)), the thresholds, the parameter file's quality table and a
// warning when its provenance names other records than options.records_sha256.
ReportSummary start_summary(const records::RunRecord& run, const ReportOptions& options,
                            const fs::path& shown, const detail::Gnuplot& gp,
                            const toml::table* extra, detail::FigureContext* ctx,
                            std::vector<const TestRecord*>* complete) {
  ReportSummary summary;
  summary.output_dir = options.output_dir;
  summary.index_html = (shown / "index.html").string();
  summary.gnuplot_version = gp.version;
  summary.png_terminal = options.png ? gp.png_terminal : "none";
  for (const auto& t : run.tests) {
    if (t.complete) {
      complete->push_back(&t);
    } else {
      summary.skipped_tests.push_back(t.name);
    }
  }
  summary.warnings = detail::select_tests(ctx);
  summary.thresholds = effective_thresholds(run, options);
  if (extra == nullptr) {
    return summary;
  }
  summary.quality = read_quality(*extra);
  if (const auto fitted =
          extra->at_path("calibration.provenance.records_sha256").value<std::string>();
      fitted && !options.records_sha256.empty() && *fitted != options.records_sha256) {
    summary.warnings.push_back(
        "the parameter file was fitted on other records (SHA-256 " +
        common::printable(*fitted, 80) + " in its provenance, " + options.records_sha256 +
        " here): its quality figures and replica spread are of those records");
  }
  return summary;
}

}  // namespace

// Checks every input before anything is written (options, record names, the output folder,
// gnuplot, the parameter file's text), builds the figures, then writes figures and page into a
// staging folder that replaces the report folder only when all of it is written.
ReportSummary write_report(const records::RunRecord& run, const std::string& run_path,
                           const dc::ModelParameters& params, const std::string& params_toml_text,
                           const ReportOptions& options, const std::string& params_path) {
  std::string error;
  if (!options.is_valid(&error)) {
    throw std::invalid_argument("report options: " + error);
  }
  check_record_names(run);
  detail::StagedFolder folder(options.output_dir);
  const fs::path shown = options.output_dir;  // as the caller wrote it, for messages
  const detail::Gnuplot gp = detail::probe_gnuplot(options.gnuplot, "/", options.png, options.svg);
  const std::optional<toml::table> extra = extra_tables(params_toml_text, params_path);
  const toml::table* extra_ptr = extra ? &*extra : nullptr;

  detail::FigureContext ctx;
  ctx.run = &run;
  ctx.params = &params;
  ctx.options = &options;
  std::vector<const TestRecord*> complete;  // as recorded, for the page's tables
  ReportSummary summary = start_summary(run, options, shown, gp, extra_ptr, &ctx, &complete);
  const std::optional<detail::ParameterCorrelation> correlation =
      extra ? read_correlation(*extra) : std::nullopt;
  if (correlation) {
    ctx.correlation = &*correlation;
  }
  const detail::FigureSet figs = detail::build_figures(ctx);
  summary.skipped_figures = figs.skipped;
  summary.agreement = figs.agreement;

  try {
    folder.begin();
    write_outputs(folder.staging(), shown, gp, figs, options, &summary);
    const std::string html = page(run, run_path, params_path, params, extra_ptr, complete, summary);
    detail::write_file(folder.staging(), "index.html", html);
    const std::string note = folder.commit();
    if (!note.empty()) {
      summary.warnings.push_back(note);
    }
  } catch (const ReportError& e) {
    // The staging folder is removed by `folder`; say what became of the report folder.
    throw ReportError(std::string(e.what()) + "; " +
                      (folder.existed()
                           ? "the report folder " + shown.string() + " is left as it was"
                           : "no report folder " + shown.string() + " was created"));
  }
  return summary;
}

}  // namespace demcal::report
