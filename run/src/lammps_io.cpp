#include "demcal/run/lammps_io.hpp"

#include <charconv>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string_view>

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
    out << i + 1 << ' ' << p.vx[i] << ' ' << p.vy[i] << ' ' << p.vz[i] << " 0 0 0\n";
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

std::string model_commands(const dem::Material& m, double skin, double dt) {
  std::ostringstream out;
  out.precision(17);
  out << "pair_style granular\n"
      << "pair_coeff * * hooke " << m.stiffness << ' ' << m.damping
      << " tangential linear_nohistory 0.0 0.0 damping velocity"
      << (m.clip_attraction ? " limit_damping" : "") << '\n'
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

}  // namespace demcal::run::lammps
