#include "toml_reader.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "demcal/common/printable.hpp"
#include "demcal/common/toml_guard.hpp"

namespace demcal::cli {

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1])});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

namespace {
std::string show(const toml::node& n) {
  std::ostringstream os;
  if (n.is_string()) {
    os << '"' << n.value_or(std::string{}) << '"';
  } else if (n.is_table()) {
    os << "a table";
  } else if (n.is_array()) {
    os << "an array";
  } else {
    n.visit([&os](const auto& v) { os << v; });
  }
  return os.str();
}

}  // namespace

std::string format_number(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

TableReader::TableReader(const toml::table* table, std::string prefix, std::string source,
                         toml::source_region region)
    : table_(table), prefix_(std::move(prefix)), source_(std::move(source)), region_(region) {
  if (table_) region_ = table_->source();
}

std::string TableReader::path(const std::string& key) const {
  return prefix_.empty() ? key : prefix_ + "." + key;
}

std::string TableReader::location(const toml::source_region& r) const {
  std::ostringstream os;
  os << source_;
  if (r.begin.line > 0) os << ":" << r.begin.line;
  return os.str();
}

bool TableReader::has(const std::string& key) const {
  return table_ && table_->get(key) != nullptr;
}

const toml::node* TableReader::get(const std::string& key) {
  known_.insert(key);
  return table_ ? table_->get(key) : nullptr;
}

void TableReader::fail(const std::string& key, const std::string& what) const {
  const toml::node* n = table_ ? table_->get(key) : nullptr;
  const toml::source_region r = n ? n->source() : region_;
  // Keys and string values of the config may hold control characters: one line whatever they hold.
  throw ConfigError(common::one_line(location(r) + ": " + path(key) + ": " + what));
}

double TableReader::number(const std::string& key, double fallback, double lo, double hi,
                           const char* expected) {
  const toml::node* n = get(key);
  if (!n) return fallback;
  std::optional<double> v;
  if (n->is_floating_point()) v = n->as_floating_point()->get();
  if (n->is_integer()) v = static_cast<double>(n->as_integer()->get());
  const std::string allowed =
      expected ? std::string(expected)
               : "a number in [" + format_number(lo) + ", " + format_number(hi) + "]";
  if (!v) fail(key, "got " + show(*n) + ", expected " + allowed);
  if (!std::isfinite(*v) || *v < lo || *v > hi)
    fail(key, "value " + show(*n) + " is out of range, expected " + allowed);
  return *v;
}

double TableReader::positive(const std::string& key, double fallback) {
  const toml::node* n = get(key);
  if (!n) return fallback;
  const double v = number(key, fallback, -std::numeric_limits<double>::max(),
                          std::numeric_limits<double>::max(), "a finite number > 0");
  if (!(v > 0.0)) fail(key, "value " + show(*n) + " is out of range, expected a finite number > 0");
  return v;
}

std::optional<double> TableReader::optional_positive(const std::string& key) {
  if (!has(key)) {
    known_.insert(key);
    return std::nullopt;
  }
  return positive(key, 0.0);
}

std::int64_t TableReader::integer(const std::string& key, std::int64_t fallback, std::int64_t lo,
                                  std::int64_t hi) {
  const toml::node* n = get(key);
  if (!n) return fallback;
  const std::string allowed =
      "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (!n->is_integer()) fail(key, "got " + show(*n) + ", expected " + allowed);
  const std::int64_t v = n->as_integer()->get();
  if (v < lo || v > hi) fail(key, "value " + show(*n) + " is out of range, expected " + allowed);
  return v;
}

bool TableReader::boolean(const std::string& key, bool fallback) {
  const toml::node* n = get(key);
  if (!n) return fallback;
  if (!n->is_boolean()) fail(key, "got " + show(*n) + ", expected true or false");
  return n->as_boolean()->get();
}

namespace {
std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "\"" : ", \"") + x + "\"";
  return s;
}
}  // namespace

std::string TableReader::string(const std::string& key, const std::string& fallback,
                                const std::vector<std::string>& allowed) {
  const toml::node* n = get(key);
  if (!n) return fallback;
  if (!n->is_string()) fail(key, "got " + show(*n) + ", expected a string");
  std::string v = n->as_string()->get();
  if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), v) == allowed.end())
    fail(key, "value \"" + v + "\" is not allowed, expected one of " + join(allowed));
  return v;
}

std::vector<double> TableReader::numbers(const std::string& key,
                                         const std::vector<double>& fallback, double lo,
                                         double hi) {
  const toml::node* n = get(key);
  if (!n) return fallback;
  const toml::array* a = n->as_array();
  if (!a) fail(key, "got " + show(*n) + ", expected an array of numbers");
  std::vector<double> out;
  for (const toml::node& e : *a) {
    std::optional<double> v;
    if (e.is_floating_point()) v = e.as_floating_point()->get();
    if (e.is_integer()) v = static_cast<double>(e.as_integer()->get());
    if (!v || !std::isfinite(*v) || *v < lo || *v > hi)
      fail(key, "entry " + show(e) + " is not allowed, expected numbers in [" + format_number(lo) +
                    ", " + format_number(hi) + "]");
    out.push_back(*v);
  }
  return out;
}

std::vector<std::int64_t> TableReader::integers(const std::string& key, std::int64_t lo,
                                                std::int64_t hi) {
  const toml::node* n = get(key);
  if (!n) return {};
  const toml::array* a = n->as_array();
  const std::string allowed =
      "integers in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (!a) fail(key, "got " + show(*n) + ", expected an array of " + allowed);
  std::vector<std::int64_t> out;
  for (const toml::node& e : *a) {
    if (!e.is_integer() || e.as_integer()->get() < lo || e.as_integer()->get() > hi)
      fail(key, "entry " + show(e) + " is not allowed, expected " + allowed);
    out.push_back(e.as_integer()->get());
  }
  return out;
}

std::vector<std::string> TableReader::strings(const std::string& key,
                                              const std::vector<std::string>& fallback,
                                              const std::vector<std::string>& allowed) {
  const toml::node* n = get(key);
  if (!n) return fallback;
  const toml::array* a = n->as_array();
  if (!a) fail(key, "got " + show(*n) + ", expected an array of strings");
  std::vector<std::string> out;
  for (const toml::node& e : *a) {
    if (!e.is_string()) fail(key, "entry " + show(e) + " is not a string");
    const std::string v = e.as_string()->get();
    if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), v) == allowed.end())
      fail(key, "entry \"" + v + "\" is not allowed, expected one of " + join(allowed));
    out.push_back(v);
  }
  return out;
}

TableReader TableReader::table(const std::string& key) {
  const toml::node* n = get(key);
  if (n && !n->is_table()) fail(key, "got " + show(*n) + ", expected a table [" + path(key) + "]");
  return TableReader(n ? n->as_table() : nullptr, path(key), source_, region_);
}

std::vector<TableReader> TableReader::tables(const std::string& key) {
  const toml::node* n = get(key);
  std::vector<TableReader> out;
  if (!n) return out;
  const toml::array* a = n->as_array();
  if (!a || !a->is_array_of_tables())
    fail(key, "expected an array of tables [[" + path(key) + "]]");
  std::size_t k = 0;
  for (const toml::node& e : *a)
    out.emplace_back(e.as_table(), path(key) + "[" + std::to_string(k++) + "]", source_, region_);
  return out;
}

void TableReader::finish() const {
  if (!table_) return;
  for (const auto& [k, node] : *table_) {
    const std::string key(k.str());
    if (known_.count(key)) continue;
    std::string best;
    std::size_t best_d = 4;  // suggest only near misses
    for (const std::string& cand : known_) {
      const std::size_t d = edit_distance(key, cand);
      if (d < best_d) {
        best_d = d;
        best = cand;
      }
    }
    std::string msg = "unknown key";
    if (!best.empty()) msg += "; did you mean '" + path(best) + "'?";
    throw ConfigError(common::one_line(location(node.source()) + ": " + path(key) + ": " + msg));
  }
}

toml::table parse_toml(const std::string& text, const std::string& source) {
  try {
    common::check_toml_text(text, source);
  } catch (const common::TomlLimitError& e) {
    throw ConfigError(e.what());  // "SOURCE:LINE: what was exceeded and the limit"
  }
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << source << ":" << e.source().begin.line << ":" << e.source().begin.column
       << ": TOML syntax error: " << common::printable(e.description(), 300);
    throw ConfigError(os.str());
  }
}

std::string read_text_file(const std::string& path, const char* what) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw ConfigError("cannot open " + std::string(what) + " '" + path + "'");
  // Read in chunks up to the size limit of TOML text: a larger file (or /dev/zero) is refused
  // without being read whole.
  const std::size_t max = common::TomlLimits{}.max_bytes;
  std::string text;
  std::vector<char> chunk(64 * 1024);
  while (f.read(chunk.data(), static_cast<std::streamsize>(chunk.size())) || f.gcount() > 0) {
    text.append(chunk.data(), static_cast<std::size_t>(f.gcount()));
    if (text.size() > max)
      throw ConfigError(std::string(what) + " '" + path + "' is larger than the limit of " +
                        std::to_string(max) + " bytes of TOML text");
  }
  if (f.bad()) throw ConfigError("cannot read " + std::string(what) + " '" + path + "'");
  return text;
}

}  // namespace demcal::cli
