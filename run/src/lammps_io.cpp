#include "demcal/run/lammps_io.hpp"

#include <charconv>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include "demcal/common/printable.hpp"

namespace demcal::run::lammps {

void write_data(const dem::Particles& p, const dem::Vec3& lengths, double density,
                const std::string& title, const std::string& path) {
  std::ofstream out(path);
  if (!out) {
    throw std::runtime_error("cannot write " + path);
  }
  out.precision(17);
  out << title << "\n\n"
      << p.size() << " atoms\n1 atom types\n\n"
      << "0 " << lengths.x() << " xlo xhi\n0 " << lengths.y() << " ylo yhi\n0 " << lengths.z()
      << " zlo zhi\n\n"
      << "Atoms # sphere\n\n";
  for (std::size_t i = 0; i < p.size(); ++i) {
    out << i + 1 << " 1 " << 2.0 * p.radius[i] << ' ' << density << ' ' << p.x[i] << ' ' << p.y[i]
        << ' ' << p.z[i] << '\n';
  }
  out << "\nVelocities\n\n";
  for (std::size_t i = 0; i < p.size(); ++i) {
    out << i + 1 << ' ' << p.vx[i] << ' ' << p.vy[i] << ' ' << p.vz[i];
    if (p.rotates()) {
      out << ' ' << p.wx[i] << ' ' << p.wy[i] << ' ' << p.wz[i] << '\n';
    } else {
      out << " 0 0 0\n";
    }
  }
  out.close();
  if (!out) {
    throw std::runtime_error("cannot write " + path);
  }
}

std::string exact_number(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

std::string model_commands(const dem::Material& m, double skin, double dt,
                           const dem::ContactModel& contact) {
  std::ostringstream out;
  out.precision(17);
  out << "pair_style granular\n"
      << "pair_coeff * * " << dem::lammps_pair_coeff(m, contact) << '\n'
      << "neighbor " << skin << " bin\n"
      << "neigh_modify delay 0 every 1 check yes\n"
      << "fix integrate all nve/sphere\n"
      << "fix background all viscous " << m.background_damping << '\n'
      << "timestep " << dt << '\n';
  return out.str();
}

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) {
    s.remove_prefix(1);
  }
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

// Splits on blanks.
std::vector<std::string_view> fields(std::string_view s) {
  std::vector<std::string_view> f;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r')) {
      ++i;
    }
    const std::size_t b = i;
    while (i < s.size() && s[i] != ' ' && s[i] != '\t' && s[i] != '\r') {
      ++i;
    }
    if (i > b) {
      f.push_back(s.substr(b, i - b));
    }
  }
  return f;
}

template <class T>
bool parse(std::string_view s, T& v) {
  const auto res = std::from_chars(s.data(), s.data() + s.size(), v);
  if constexpr (std::is_floating_point_v<T>) {
    if (res.ec == std::errc() && !std::isfinite(v)) {
      return false;
    }
  }
  return res.ec == std::errc() && res.ptr == s.data() + s.size();
}

std::string quote(std::string_view s) {
  constexpr std::size_t kMax = 60;
  std::string q(1, '"');
  q.append(s.substr(0, kMax));
  q.append(s.size() > kMax ? "...\"" : "\"");
  return q;
}

}  // namespace

DumpReader::DumpReader(const std::string& path) : path_(path), in_(path) {
  if (!in_) {
    throw std::runtime_error(path + ": cannot open the dump file");
  }
}

void DumpReader::fail(const std::string& expected, const std::string& found) const {
  throw std::runtime_error(path_ + ":" + std::to_string(line_no_) + ": expected " + expected +
                           ", found " + found);
}

bool DumpReader::getline(std::string& line) {
  if (!std::getline(in_, line)) {
    return false;
  }
  ++line_no_;
  return true;
}

void DumpReader::expect_item(const std::string& item) {
  std::string line;
  if (!getline(line)) {
    fail("\"ITEM: " + item + "\"", "the end of the file (truncated dump)");
  }
  if (trim(line).rfind("ITEM: " + item, 0) != 0) {
    fail("\"ITEM: " + item + "\"", quote(line));
  }
}

bool DumpReader::next(DumpFrame& f) {
  std::string line;
  // Blank lines between frames are allowed; anything else must start a frame.
  for (;;) {
    if (!getline(line)) {
      return false;
    }
    if (!trim(line).empty()) {
      break;
    }
  }
  if (trim(line) != "ITEM: TIMESTEP") {
    fail("\"ITEM: TIMESTEP\"", quote(line));
  }
  if (!getline(line)) {
    fail("a time step", "the end of the file (truncated dump)");
  }
  if (!parse(trim(line), f.step)) {
    fail("a time step", quote(line));
  }
  expect_item("NUMBER OF ATOMS");
  if (!getline(line)) {
    fail("the number of atoms", "the end of the file (truncated dump)");
  }
  std::int64_t n = 0;
  if (!parse(trim(line), n) || n < 0) {
    fail("the number of atoms", quote(line));
  }
  expect_item("BOX BOUNDS");
  for (int k = 0; k < 3; ++k) {
    if (!getline(line)) {
      fail("box bounds (lo hi)", "the end of the file (truncated dump)");
    }
    const auto b = fields(line);
    if (b.size() != 2 || !parse(b[0], f.lo[k]) || !parse(b[1], f.hi[k]) || !(f.hi[k] > f.lo[k])) {
      fail("an orthogonal box's bounds \"lo hi\" with lo < hi", quote(line));
    }
  }
  if (!getline(line)) {
    fail("\"ITEM: ATOMS ...\"", "the end of the file (truncated dump)");
  }
  const std::string header = std::string("ITEM: ATOMS ") + kDumpColumns;
  if (trim(line) != header) {
    fail(quote(header), quote(line));
  }
  const auto count = static_cast<std::size_t>(n);
  for (auto* v : {&f.radius, &f.x, &f.y, &f.z, &f.vx, &f.vy, &f.vz}) {
    v->resize(count);
  }
  f.id.resize(count);
  for (std::size_t i = 0; i < count; ++i) {
    if (!getline(line)) {
      fail(std::to_string(n) + " atom lines (" + std::to_string(i) + " read)",
           "the end of the file (truncated dump)");
    }
    const auto a = fields(line);
    bool ok = a.size() == 8 && parse(a[0], f.id[i]);
    double* dst[7] = {&f.radius[i], &f.x[i], &f.y[i], &f.z[i], &f.vx[i], &f.vy[i], &f.vz[i]};
    for (std::size_t c = 0; ok && c < 7; ++c) {
      ok = parse(a[c + 1], *dst[c]);
    }
    if (!ok) {
      fail("8 numbers (" + std::string(kDumpColumns) + ")",
           quote(line) + (in_.eof() ? " at the end of the file (truncated dump)" : ""));
    }
  }
  return true;
}

namespace {

// The words of a `pair_coeff * *` line after the two types, read in order.
class PairCoeffWords {
 public:
  PairCoeffWords(std::vector<std::string_view> words, std::string where)
      : words_(std::move(words)), where_(std::move(where)) {}

  [[nodiscard]] bool done() const { return at_ >= words_.size(); }
  std::string_view word(const char* what) {
    if (done()) {
      fail(std::string("expected ") + what + ", found the end of the line");
    }
    return words_[at_++];
  }
  double number(const char* what) {
    const std::string_view w = word(what);
    double v = 0.0;
    const auto r = std::from_chars(w.data(), w.data() + w.size(), v);
    if (r.ec != std::errc() || r.ptr != w.data() + w.size() || !std::isfinite(v)) {
      fail(std::string("expected ") + what + " (a number), found '" + common::printable(w, 60) +
           "'");
    }
    return v;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw std::invalid_argument(where_ + ": " + what);
  }
  // "MODEL 'name' is not one demcal runs (known: ...)".
  [[noreturn]] void unknown(const char* model, std::string_view name, const char* known) const {
    fail(std::string(model) + " model '" + common::printable(name, 60) +
         "' is not one demcal runs (" + known + ")");
  }

 private:
  std::vector<std::string_view> words_;
  std::string where_;
  std::size_t at_ = 0;
};

// "sds k gamma mu" after the keyword `which` (rolling or twisting).
template <class Law>
void read_sds(PairCoeffWords& w, const char* which, Law* law, double* k, double* gamma,
              double* mu) {
  const std::string_view model = w.word("the model");
  if (model != "sds") {
    w.unknown(which, model, "sds");
  }
  *law = Law::kSds;
  *k = w.number("the stiffness");
  *gamma = w.number("the damping");
  *mu = w.number("the friction");
}

// The arguments after "pair_coeff * *", as dem::lammps_pair_coeff() writes them.
void read_pair_coeff(PairCoeffWords& w, dem::Material& m, dem::ContactModel& c) {
  const std::string_view normal = w.word("the normal model");
  if (normal == "hooke") {
    c.normal = dem::NormalLaw::kLinear;
    m.stiffness = w.number("k");
  } else if (normal == "hertz") {
    c.normal = dem::NormalLaw::kHertz;
    c.hertz_modulus = w.number("k_h");
  } else {
    w.unknown("normal", normal, "hooke, hertz");
  }
  m.damping = w.number("the normal damping");
  c.tangential = dem::TangentialLaw::kNone;
  c.rolling = dem::RollingLaw::kNone;
  c.twisting = dem::TwistingLaw::kNone;
  m.clip_attraction = false;
  bool damping = false, tangential = false;
  while (!w.done()) {
    const std::string_view key = w.word("a keyword");
    if (key == "damping") {
      const std::string_view model = w.word("the damping model");
      if (model != "velocity") {
        w.unknown("damping", model, "velocity");
      }
      damping = true;
    } else if (key == "tangential") {
      const std::string_view model = w.word("the tangential model");
      if (model == "linear_nohistory") {
        if (w.number("x_gamma_t") != 0.0 || w.number("mu") != 0.0) {
          w.fail("tangential linear_nohistory with friction is not a model demcal runs (0 0)");
        }
      } else if (model == "linear_history") {
        c.tangential = dem::TangentialLaw::kLinearHistory;
        c.tangential_stiffness_ratio = w.number("k_t") / m.stiffness;
        c.tangential_damping_ratio = w.number("x_gamma_t");
        c.friction = w.number("mu");
      } else {
        w.unknown("tangential", model, "linear_nohistory 0 0, linear_history");
      }
      tangential = true;
    } else if (key == "rolling") {
      read_sds(w, "rolling", &c.rolling, &c.rolling_stiffness, &c.rolling_damping,
               &c.rolling_friction);
    } else if (key == "twisting") {
      read_sds(w, "twisting", &c.twisting, &c.twisting_stiffness, &c.twisting_damping,
               &c.twisting_friction);
    } else if (key == "limit_damping") {
      m.clip_attraction = true;
    } else {
      w.fail("keyword '" + common::printable(key, 60) +
             "' is not one demcal writes (damping, tangential, rolling, twisting, limit_damping)");
    }
  }
  if (!damping || !tangential) {
    w.fail("expected 'damping velocity' and a tangential model (LAMMPS requires one)");
  }
}

}  // namespace

std::string read_model_commands(const std::string& text, dem::Material* material,
                                dem::ContactModel* model, std::string* pair_coeff) {
  std::istringstream in(text);
  std::string line;
  int line_no = 0, style_line = 0, coeff_line = 0;
  std::string args;
  dem::Material m = *material;
  dem::ContactModel c = *model;
  try {
    while (std::getline(in, line)) {
      ++line_no;
      const std::vector<std::string_view> f = fields(line);
      const std::string where = "line " + std::to_string(line_no);
      if (f.empty() || (f[0] != "pair_style" && f[0] != "pair_coeff")) {
        continue;
      }
      if (f[0] == "pair_style") {
        if (f.size() != 2 || f[1] != "granular") {
          return where + ": '" + common::printable(line, 200) +
                 "' is not a pair style demcal runs (pair_style granular)";
        }
        style_line = line_no;
        continue;
      }
      if (f.size() < 3 || f[1] != "*" || f[2] != "*") {
        return where + ": expected 'pair_coeff * * ...' (one model for every pair)";
      }
      PairCoeffWords words({f.begin() + 3, f.end()}, where);
      read_pair_coeff(words, m, c);
      coeff_line = line_no;
      args.clear();
      for (std::size_t i = 3; i < f.size(); ++i) {
        args.append(i > 3 ? " " : "").append(f[i]);
      }
    }
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  if (style_line == 0 || coeff_line == 0) {
    return "expected the lines 'pair_style granular' and 'pair_coeff * * ...'";
  }
  *material = m;
  *model = c;
  if (pair_coeff) {
    *pair_coeff = args;
  }
  return "";
}

}  // namespace demcal::run::lammps
