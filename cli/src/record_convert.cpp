#include "record_convert.hpp"

#include <unistd.h>

#include <ctime>
#include <functional>
#include <stdexcept>

#include "demcal/version.hpp"

namespace demcal::cli {

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string host_name() {
  char buf[256] = {0};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

records::RunRecord run_header(const SimulationConfig& config) {
  const double r_min = config.gas.radii.r_min();
  const dem::TimeStepLimits limits = dem::time_step_limits(config.system.material, r_min);
  const dem::Material& m = config.system.material;
  records::RunRecord header;
  header.demcal_version = kVersion;
  header.config_text = config.text;
  header.seed = config.gas.seed;
  header.start_time = utc_now();
  header.host = host_name();
  header.quasi_static = config.quasi_static;
  header.parameters = {
      {"particles.count", static_cast<double>(config.gas.count)},
      {"particles.mean_radius", config.gas.radii.mean},
      {"particles.width_ratio", config.gas.radii.width_ratio},
      {"particles.r_min", r_min},
      {"particles.r_max", config.gas.radii.r_max()},
      {"particles.nu_init", config.gas.volume_fraction},
      {"material.density", m.density},
      {"material.stiffness", m.stiffness},
      {"material.damping", m.damping},
      {"material.background_damping", m.background_damping},
      {"material.clip_attraction", m.clip_attraction ? 1.0 : 0.0},
      {"integration.dt", config.system.dt > 0 ? config.system.dt : limits.default_dt},
      {"integration.skin_fraction", config.system.skin_fraction},
      {"contact_time_smallest_pair", limits.contact_time_smallest},
  };
  return header;
}

namespace {

struct Column {
  std::string name;
  std::string unit;
  std::function<double(const dem::Sample&)> get;
};

const std::vector<Column>& columns() {
  using S = dem::Sample;
  static const std::vector<Column> cols = [] {
    std::vector<Column> c = {
        {"time", "s", [](const S& s) { return s.m.time; }},
        {"step", "1", [](const S& s) { return static_cast<double>(s.m.step); }},
        {"stage", "1", [](const S& s) { return static_cast<double>(s.stage); }},
        {"nu", "1", [](const S& s) { return s.m.nu; }},
        {"L_x", "m", [](const S& s) { return s.m.lengths.x(); }},
        {"L_y", "m", [](const S& s) { return s.m.lengths.y(); }},
        {"L_z", "m", [](const S& s) { return s.m.lengths.z(); }},
        {"eps_xx", "1", [](const S& s) { return s.m.strain.x(); }},
        {"eps_yy", "1", [](const S& s) { return s.m.strain.y(); }},
        {"eps_zz", "1", [](const S& s) { return s.m.strain.z(); }},
        {"eps_v", "1", [](const S& s) { return s.m.eps_v; }},
        {"eps_dev", "1", [](const S& s) { return s.m.eps_dev; }},
    };
    const char* comp[6] = {"xx", "yy", "zz", "xy", "yz", "zx"};
    const int ia[6] = {0, 1, 2, 0, 1, 2}, ib[6] = {0, 1, 2, 1, 2, 0};
    for (int part = 0; part < 3; ++part)
      for (int k = 0; k < 6; ++k) {
        const char* pre = part == 0 ? "sigma_c_" : part == 1 ? "sigma_k_" : "F_";
        const int a = ia[k], b = ib[k];
        std::function<double(const S&)> f;
        if (part == 0) f = [a, b](const S& s) { return s.m.stress.contact(a, b); };
        if (part == 1) f = [a, b](const S& s) { return s.m.stress.kinetic(a, b); };
        if (part == 2) f = [a, b](const S& s) { return s.m.fabric(a, b); };
        c.push_back({std::string(pre) + comp[k], part == 2 ? "1" : "Pa", f});
      }
    const std::vector<Column> rest = {
        {"P", "Pa", [](const S& s) { return s.m.pressure; }},
        {"p_star", "1", [](const S& s) { return s.m.p_star; }},
        {"sigma_dev", "Pa", [](const S& s) { return s.m.sigma_dev; }},
        {"s", "1", [](const S& s) { return s.m.stress_ratio; }},
        {"s_signed", "1", [](const S& s) { return s.s_signed; }},
        {"contacts", "1", [](const S& s) { return static_cast<double>(s.m.contacts); }},
        {"coordination", "1", [](const S& s) { return s.m.coordination; }},
        {"N4", "1", [](const S& s) { return static_cast<double>(s.m.N4); }},
        {"M4", "1", [](const S& s) { return static_cast<double>(s.m.M4); }},
        {"C_star", "1", [](const S& s) { return s.m.C_star; }},
        {"phi_r", "1", [](const S& s) { return s.m.phi_r; }},
        {"C", "1", [](const S& s) { return s.m.C; }},
        {"phi_r_recursive", "1", [](const S& s) { return s.m.phi_r_recursive; }},
        {"F_trace", "1", [](const S& s) { return s.m.fabric_trace; }},
        {"F_dev", "1", [](const S& s) { return s.m.fabric_dev; }},
        {"F_ratio", "1", [](const S& s) { return s.m.fabric_ratio; }},
        {"F_signed", "1", [](const S& s) { return s.fabric_signed; }},
        {"E_kin", "J", [](const S& s) { return s.m.kinetic_energy; }},
        {"E_el", "J", [](const S& s) { return s.m.elastic_energy; }},
        {"overlap_mean", "1", [](const S& s) { return s.m.mean_overlap; }},
        {"overlap_max", "1", [](const S& s) { return s.m.max_overlap; }},
        {"strain_rate", "1/s", [](const S& s) { return s.strain_rate; }},
        {"inertial_number", "1", [](const S& s) { return s.inertial_number; }},
        {"kinetic_ratio", "1", [](const S& s) { return s.kinetic_ratio; }},
    };
    c.insert(c.end(), rest.begin(), rest.end());
    return c;
  }();
  return cols;
}

}  // namespace

void store_groups(const dem::DimensionlessGroups& g, std::map<std::string, double>& n) {
  n["groups.contact_time_smallest"] = g.smallest.contact_time;
  n["groups.contact_time_mean"] = g.mean.contact_time;
  n["groups.contact_time_largest"] = g.largest.contact_time;
  n["groups.restitution_smallest"] = g.smallest.restitution;
  n["groups.restitution_mean"] = g.mean.restitution;
  n["groups.restitution_largest"] = g.largest.restitution;
  n["groups.damping_ratio_smallest"] = g.smallest.damping_ratio;
  n["groups.damping_ratio_mean"] = g.mean.damping_ratio;
  n["groups.damping_ratio_largest"] = g.largest.damping_ratio;
  n["groups.background_relaxation_over_tc"] = g.background_relaxation_over_tc;
  n["groups.dt_over_tc"] = g.dt_over_tc;
  n["groups.rate_times_tc"] = g.rate_times_tc;
  n["groups.inertial_number_at_end"] = g.inertial_number;
}

records::TestRecord empty_record(const dem::TestPlan& plan) {
  records::TestRecord rec;
  rec.name = plan.name;
  rec.mode = plan.mode;
  for (int k = 0; k < 3; ++k) rec.direction[static_cast<std::size_t>(k)] = plan.direction[k];
  rec.start_state = plan.start;
  std::string stages;
  for (const dem::Stage& st : plan.stages)
    stages += (stages.empty() ? "" : "; ") + dem::stage_label(st);
  rec.strings["stages"] = stages;
  add_standard_columns(rec.series);
  return rec;
}

void add_standard_columns(records::SeriesTable& table) {
  for (const Column& c : columns()) table.add_column(c.name, c.unit);
}

std::vector<double> standard_row(const dem::Sample& s) {
  std::vector<double> row;
  row.reserve(columns().size());
  for (const Column& c : columns()) row.push_back(c.get(s));
  return row;
}

records::Snapshot to_snapshot(const std::string& name, const dem::System& sys) {
  records::Snapshot s;
  s.name = name;
  s.time = sys.time();
  s.step = sys.steps();
  for (int k = 0; k < 3; ++k) {
    s.lengths[static_cast<std::size_t>(k)] = sys.cell().lengths()[k];
    s.reference_lengths[static_cast<std::size_t>(k)] = sys.cell().reference_lengths()[k];
  }
  const dem::Particles& p = sys.particles();
  s.x = p.x;
  s.y = p.y;
  s.z = p.z;
  s.vx = p.vx;
  s.vy = p.vy;
  s.vz = p.vz;
  s.fx = p.fx;
  s.fy = p.fy;
  s.fz = p.fz;
  s.radius = p.radius;
  s.density = sys.material().density;
  return s;
}

dem::System from_snapshot(const records::Snapshot& s, const dem::SystemOptions& options) {
  if (s.density != options.material.density)
    throw std::runtime_error("snapshot '" + s.name + "' was made with density " +
                             std::to_string(s.density) + ", the config has " +
                             std::to_string(options.material.density));
  dem::Particles p;
  for (std::size_t i = 0; i < s.radius.size(); ++i) {
    p.add(s.x[i], s.y[i], s.z[i], s.radius[i], s.density);
    p.vx[i] = s.vx[i];
    p.vy[i] = s.vy[i];
    p.vz[i] = s.vz[i];
    p.fx[i] = s.fx[i];
    p.fy[i] = s.fy[i];
    p.fz[i] = s.fz[i];
  }
  dem::PeriodicCell cell(dem::Vec3(s.lengths[0], s.lengths[1], s.lengths[2]));
  cell.set_reference_lengths(
      dem::Vec3(s.reference_lengths[0], s.reference_lengths[1], s.reference_lengths[2]));
  return dem::System::restore(std::move(p), cell, options, s.time, s.step);
}

void store_cursor(const dem::Cursor& c, std::map<std::string, double>& n) {
  n["cursor.stage"] = static_cast<double>(c.stage);
  n["cursor.stage_start_step"] = static_cast<double>(c.stage_start_step);
  n["cursor.stage_start_L_x"] = c.stage_start_lengths.x();
  n["cursor.stage_start_L_y"] = c.stage_start_lengths.y();
  n["cursor.stage_start_L_z"] = c.stage_start_lengths.z();
  n["cursor.snapshots_taken"] = static_cast<double>(c.snapshots_taken);
  n["cursor.started"] = c.started ? 1.0 : 0.0;
}

dem::Cursor load_cursor(const std::map<std::string, double>& n, const std::string& test) {
  auto get = [&](const char* key) {
    const auto it = n.find(key);
    if (it == n.end())
      throw std::runtime_error("interrupted test '" + test + "' has no '" + key +
                               "' in its numbers; cannot resume it");
    return it->second;
  };
  dem::Cursor c;
  c.stage = static_cast<std::size_t>(get("cursor.stage"));
  c.stage_start_step = static_cast<std::int64_t>(get("cursor.stage_start_step"));
  c.stage_start_lengths = dem::Vec3(get("cursor.stage_start_L_x"), get("cursor.stage_start_L_y"),
                                    get("cursor.stage_start_L_z"));
  c.snapshots_taken = static_cast<std::size_t>(get("cursor.snapshots_taken"));
  c.started = get("cursor.started") != 0.0;
  return c;
}

}  // namespace demcal::cli
