#include "demcal/common/toml_reader.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <utility>

#include "demcal/common/printable.hpp"
#include "demcal/common/toml_guard.hpp"

namespace demcal::common {

namespace {

std::string compose(const std::string& source, std::size_t line, std::size_t column,
                    const std::string& key, const std::string& detail) {
  std::string s = source;
  if (line > 0) {
    s.append(":").append(std::to_string(line));
  }
  if (line > 0 && column > 0) {
    s.append(":").append(std::to_string(column));
  }
  for (const std::string* part : {&key, &detail}) {
    if (part->empty()) {
      continue;
    }
    if (!s.empty()) {
      s += ": ";
    }
    s += *part;
  }
  return one_line(s);
}

std::optional<double> number_of(const toml::node& n) {
  // An integer that a double cannot hold exactly (above 2^53) means the nearest double.
  if (const auto* i = n.as_integer()) {
    return static_cast<double>(i->get());
  }
  if (const auto* f = n.as_floating_point()) {
    return f->get();
  }
  return std::nullopt;
}

}  // namespace

TomlError::TomlError(std::string source, std::size_t line, std::string key, std::string detail,
                     std::size_t column)
    : std::runtime_error(compose(source, line, column, key, detail)),
      source_(std::move(source)),
      line_(line),
      column_(column),
      key_(std::move(key)),
      detail_(std::move(detail)) {}

void raise_toml_error(const TomlError& error, TomlRaise raise) {
  if (raise != nullptr) {
    raise(error);
  }
  throw error;
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) {
    prev[j] = j;
  }
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1])});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string nearest_key(std::string_view key, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = 4;  // suggest only near misses
  for (const std::string& cand : candidates) {
    const std::size_t d = edit_distance(key, cand);
    if (d < best_d) {
      best_d = d;
      best = cand;
    }
  }
  return best;
}

std::string quoted_list(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) {
    s += (s.empty() ? "\"" : ", \"") + x + "\"";
  }
  return s;
}

std::string show_value(const toml::node& n) {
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

TableReader::TableReader(const toml::table* table, std::string prefix, std::string source,
                         toml::source_region region, TomlRaise raise)
    : table_(table),
      prefix_(std::move(prefix)),
      source_(std::move(source)),
      region_(std::move(region)),
      raise_(raise) {
  if (table_) {
    region_ = table_->source();
  }
}

std::string TableReader::path(const std::string& key) const {
  return prefix_.empty() ? key : prefix_ + "." + key;
}

std::size_t TableReader::line_of(const std::string& key) const {
  const toml::node* n = table_ ? table_->get(key) : nullptr;
  return (n ? n->source() : region_).begin.line;
}

bool TableReader::has(const std::string& key) const {
  return table_ && table_->get(key) != nullptr;
}

const toml::node* TableReader::get(const std::string& key) {
  known_.insert(key);
  return table_ ? table_->get(key) : nullptr;
}

void TableReader::fail(const std::string& key, const std::string& what) const {
  raise_toml_error(TomlError(source_, line_of(key), path(key), what), raise_);
}

void TableReader::require(const std::string& key, const std::string& what) const {
  if (!has(key)) {
    fail(key, "missing, expected " + what);
  }
}

void TableReader::accept(const std::vector<std::string>& keys) {
  known_.insert(keys.begin(), keys.end());
}

const toml::node* TableReader::node(const std::string& key) {
  return get(key);
}

std::vector<std::string> TableReader::keys() {
  std::vector<std::string> out;
  if (!table_) {
    return out;
  }
  for (const auto& [k, v] : *table_) {
    out.emplace_back(k.str());
  }
  accept(out);
  return out;
}

double TableReader::number(const std::string& key, double fallback, double lo, double hi,
                           const char* expected) {
  const toml::node* n = get(key);
  if (!n) {
    return fallback;
  }
  const std::optional<double> v = number_of(*n);
  const std::string allowed =
      expected ? std::string(expected)
               : "a number in [" + format_number(lo) + ", " + format_number(hi) + "]";
  if (!v) {
    fail(key, "got " + show_value(*n) + ", expected " + allowed);
  }
  if (!std::isfinite(*v) || *v < lo || *v > hi) {
    fail(key, "value " + show_value(*n) + " is out of range, expected " + allowed);
  }
  return *v;
}

double TableReader::positive(const std::string& key, double fallback) {
  const toml::node* n = get(key);
  if (!n) {
    return fallback;
  }
  const double v = number(key, fallback, -std::numeric_limits<double>::max(),
                          std::numeric_limits<double>::max(), "a finite number > 0");
  if (!(v > 0.0)) {
    fail(key, "value " + show_value(*n) + " is out of range, expected a finite number > 0");
  }
  return v;
}

std::optional<double> TableReader::optional_positive(const std::string& key) {
  if (!has(key)) {
    known_.insert(key);
    return std::nullopt;
  }
  return positive(key, 0.0);
}

std::optional<double> TableReader::optional_number(const std::string& key) {
  const toml::node* n = get(key);
  if (!n) {
    return std::nullopt;
  }
  const std::optional<double> v = number_of(*n);
  if (!v) {
    fail(key, "got " + show_value(*n) + ", expected a number");
  }
  return v;
}

std::int64_t TableReader::integer(const std::string& key, std::int64_t fallback, std::int64_t lo,
                                  std::int64_t hi, const char* expected) {
  const toml::node* n = get(key);
  if (!n) {
    return fallback;
  }
  const std::string allowed =
      expected ? std::string(expected)
               : "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (!n->is_integer()) {
    fail(key, "got " + show_value(*n) + ", expected " + allowed);
  }
  const std::int64_t v = n->as_integer()->get();
  if (v < lo || v > hi) {
    fail(key, "value " + show_value(*n) + " is out of range, expected " + allowed);
  }
  return v;
}

bool TableReader::boolean(const std::string& key, bool fallback) {
  const toml::node* n = get(key);
  if (!n) {
    return fallback;
  }
  if (!n->is_boolean()) {
    fail(key, "got " + show_value(*n) + ", expected true or false");
  }
  return n->as_boolean()->get();
}

std::string TableReader::string(const std::string& key, const std::string& fallback,
                                const std::vector<std::string>& allowed) {
  const toml::node* n = get(key);
  if (!n) {
    return fallback;
  }
  if (!n->is_string()) {
    fail(key, "got " + show_value(*n) + ", expected a string");
  }
  std::string v = n->as_string()->get();
  if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), v) == allowed.end()) {
    fail(key, "value \"" + v + "\" is not allowed, expected one of " + quoted_list(allowed));
  }
  return v;
}

std::vector<double> TableReader::numbers(const std::string& key,
                                         const std::vector<double>& fallback, double lo,
                                         double hi) {
  const toml::node* n = get(key);
  if (!n) {
    return fallback;
  }
  const toml::array* a = n->as_array();
  if (!a) {
    fail(key, "got " + show_value(*n) + ", expected an array of numbers");
  }
  std::vector<double> out;
  for (const toml::node& e : *a) {
    const std::optional<double> v = number_of(e);
    if (!v || !std::isfinite(*v) || *v < lo || *v > hi) {
      fail(key, "entry " + show_value(e) + " is not allowed, expected numbers in [" +
                    format_number(lo) + ", " + format_number(hi) + "]");
    }
    out.push_back(*v);
  }
  return out;
}

std::vector<std::int64_t> TableReader::integers(const std::string& key, std::int64_t lo,
                                                std::int64_t hi) {
  const toml::node* n = get(key);
  if (!n) {
    return {};
  }
  const toml::array* a = n->as_array();
  const std::string allowed =
      "integers in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (!a) {
    fail(key, "got " + show_value(*n) + ", expected an array of " + allowed);
  }
  std::vector<std::int64_t> out;
  for (const toml::node& e : *a) {
    if (!e.is_integer() || e.as_integer()->get() < lo || e.as_integer()->get() > hi) {
      fail(key, "entry " + show_value(e) + " is not allowed, expected " + allowed);
    }
    out.push_back(e.as_integer()->get());
  }
  return out;
}

std::vector<std::string> TableReader::strings(const std::string& key,
                                              const std::vector<std::string>& fallback,
                                              const std::vector<std::string>& allowed) {
  const toml::node* n = get(key);
  if (!n) {
    return fallback;
  }
  const toml::array* a = n->as_array();
  if (!a) {
    fail(key, "got " + show_value(*n) + ", expected an array of strings");
  }
  std::vector<std::string> out;
  for (const toml::node& e : *a) {
    if (!e.is_string()) {
      fail(key, "entry " + show_value(e) + " is not a string");
    }
    const std::string v = e.as_string()->get();
    if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), v) == allowed.end()) {
      fail(key, "entry \"" + v + "\" is not allowed, expected one of " + quoted_list(allowed));
    }
    out.push_back(v);
  }
  return out;
}

TableReader TableReader::table(const std::string& key) {
  const toml::node* n = get(key);
  if (n && !n->is_table()) {
    fail(key, "got " + show_value(*n) + ", expected a table [" + path(key) + "]");
  }
  return TableReader(n ? n->as_table() : nullptr, path(key), source_, region_, raise_);
}

std::vector<TableReader> TableReader::tables(const std::string& key) {
  const toml::node* n = get(key);
  std::vector<TableReader> out;
  if (!n) {
    return out;
  }
  const toml::array* a = n->as_array();
  if (!a || !a->is_array_of_tables()) {
    fail(key, "expected an array of tables [[" + path(key) + "]]");
  }
  std::size_t k = 0;
  for (const toml::node& e : *a) {
    out.emplace_back(e.as_table(), path(key) + "[" + std::to_string(k++) + "]", source_, region_,
                     raise_);
  }
  return out;
}

void TableReader::finish() const {
  if (!table_) {
    return;
  }
  for (const auto& [k, node] : *table_) {
    const std::string key(k.str());
    if (known_.count(key)) {
      continue;
    }
    const std::vector<std::string> known(known_.begin(), known_.end());
    const std::string best = nearest_key(key, known);
    std::string msg = "unknown key";
    if (!best.empty()) {
      msg += "; did you mean '" + path(best) + "'?";
    } else if (!known.empty()) {
      msg += "; expected one of: ";
      for (std::size_t i = 0; i < known.size(); ++i) {
        msg += (i ? ", " : "") + known[i];
      }
    }
    raise_toml_error(TomlError(source_, node.source().begin.line, path(key), msg), raise_);
  }
}

toml::table parse_toml(std::string_view text, const std::string& source, TomlRaise raise) {
  try {
    check_toml_text(text, source);
  } catch (const TomlLimitError& e) {
    raise_toml_error(TomlError(source, e.line(), "", e.detail()), raise);
  }
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    raise_toml_error(
        TomlError(source, e.source().begin.line, "",
                  "TOML syntax error: " + printable(e.description(), 300), e.source().begin.column),
        raise);
  }
}

std::string read_text_file(const std::string& path, const char* what, TomlRaise raise) {
  const auto fail = [&](const std::string& detail) {
    raise_toml_error(TomlError("", 0, "", detail), raise);
  };
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    fail("cannot open " + std::string(what) + " '" + path + "'");
  }
  // Read in chunks up to the size limit of TOML text: a larger file (or /dev/zero) is refused
  // without being read whole.
  const std::size_t max = TomlLimits{}.max_bytes;
  std::string text;
  std::vector<char> chunk(std::size_t{64} * 1024);
  while (f.read(chunk.data(), static_cast<std::streamsize>(chunk.size())) || f.gcount() > 0) {
    text.append(chunk.data(), static_cast<std::size_t>(f.gcount()));
    if (text.size() > max) {
      fail(std::string(what) + " '" + path + "' is larger than the limit of " +
           std::to_string(max) + " bytes of TOML text");
    }
  }
  if (f.bad()) {
    fail("cannot read " + std::string(what) + " '" + path + "'");
  }
  return text;
}

}  // namespace demcal::common
