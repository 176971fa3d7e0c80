#include "record_convert.hpp"

#include <unistd.h>

#include <ctime>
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
  if (gethostname(buf, sizeof buf - 1) != 0) {
    return "unknown";
  }
  return buf;
}

records::RunRecord run_header(const SimulationConfig& config) {
  if (!(config.system.dt > 0.0)) {
    throw std::logic_error("run_header: the config's time step is not resolved");
  }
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
      {"integration.dt", config.system.dt},
      {"integration.skin_fraction", config.system.skin_fraction},
      {"contact_time_smallest_pair", limits.contact_time_smallest},
  };
  return header;
}

namespace {

// The value of a standard column (records/schema.hpp) for a sample. No default: a column added
// to the schema without a value here fails to compile (-Wswitch, an error in CI).
double column_value(records::Column column, const dem::Sample& s) {
  using C = records::Column;
  const dem::Measurements& m = s.m;
  switch (column) {
    case C::kTime:
      return m.time;
    case C::kStep:
      return static_cast<double>(m.step);
    case C::kStage:
      return static_cast<double>(s.stage);
    case C::kNu:
      return m.nu;
    case C::kLx:
      return m.lengths.x();
    case C::kLy:
      return m.lengths.y();
    case C::kLz:
      return m.lengths.z();
    case C::kEpsXx:
      return m.strain.x();
    case C::kEpsYy:
      return m.strain.y();
    case C::kEpsZz:
      return m.strain.z();
    case C::kEpsV:
      return m.eps_v;
    case C::kEpsDev:
      return m.eps_dev;
    case C::kSigmaCXx:
      return m.stress.contact(0, 0);
    case C::kSigmaCYy:
      return m.stress.contact(1, 1);
    case C::kSigmaCZz:
      return m.stress.contact(2, 2);
    case C::kSigmaCXy:
      return m.stress.contact(0, 1);
    case C::kSigmaCYz:
      return m.stress.contact(1, 2);
    case C::kSigmaCZx:
      return m.stress.contact(2, 0);
    case C::kSigmaKXx:
      return m.stress.kinetic(0, 0);
    case C::kSigmaKYy:
      return m.stress.kinetic(1, 1);
    case C::kSigmaKZz:
      return m.stress.kinetic(2, 2);
    case C::kSigmaKXy:
      return m.stress.kinetic(0, 1);
    case C::kSigmaKYz:
      return m.stress.kinetic(1, 2);
    case C::kSigmaKZx:
      return m.stress.kinetic(2, 0);
    case C::kFXx:
      return m.fabric(0, 0);
    case C::kFYy:
      return m.fabric(1, 1);
    case C::kFZz:
      return m.fabric(2, 2);
    case C::kFXy:
      return m.fabric(0, 1);
    case C::kFYz:
      return m.fabric(1, 2);
    case C::kFZx:
      return m.fabric(2, 0);
    case C::kP:
      return m.pressure;
    case C::kPStar:
      return m.p_star;
    case C::kSigmaDev:
      return m.sigma_dev;
    case C::kS:
      return m.stress_ratio;
    case C::kSSigned:
      return s.s_signed;
    case C::kContacts:
      return static_cast<double>(m.contacts);
    case C::kCoordination:
      return m.coordination;
    case C::kN4:
      return static_cast<double>(m.N4);
    case C::kM4:
      return static_cast<double>(m.M4);
    case C::kCStar:
      return m.C_star;
    case C::kPhiR:
      return m.phi_r;
    case C::kC:
      return m.C;
    case C::kPhiRRecursive:
      return m.phi_r_recursive;
    case C::kFTrace:
      return m.fabric_trace;
    case C::kFDev:
      return m.fabric_dev;
    case C::kFRatio:
      return m.fabric_ratio;
    case C::kFSigned:
      return s.fabric_signed;
    case C::kEKin:
      return m.kinetic_energy;
    case C::kEEl:
      return m.elastic_energy;
    case C::kOverlapMean:
      return m.mean_overlap;
    case C::kOverlapMax:
      return m.max_overlap;
    case C::kStrainRate:
      return s.strain_rate;
    case C::kInertialNumber:
      return s.inertial_number;
    case C::kKineticRatio:
      return s.kinetic_ratio;
  }
  throw std::logic_error("column_value: not a records::Column");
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
  // The engine's mode string as the schema's (std::invalid_argument if the schema lacks it).
  rec.mode = std::string(records::to_string(records::parse_mode(plan.mode)));
  for (int k = 0; k < 3; ++k) {
    rec.direction[static_cast<std::size_t>(k)] = plan.direction[k];
  }
  rec.start_state = plan.start;
  std::string stages;
  for (const dem::Stage& st : plan.stages) {
    stages += (stages.empty() ? "" : "; ") + dem::stage_label(st);
  }
  rec.strings["stages"] = stages;
  add_standard_columns(rec.series);
  return rec;
}

void add_standard_columns(records::SeriesTable& table) {
  for (const records::ColumnSpec& c : records::kStandardColumns) {
    table.add_column(c.column);
  }
}

std::vector<double> standard_row(const dem::Sample& s) {
  std::vector<double> row;
  row.reserve(records::kStandardColumns.size());
  for (const records::ColumnSpec& c : records::kStandardColumns) {
    row.push_back(column_value(c.column, s));
  }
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
  if (s.density != options.material.density) {
    throw std::runtime_error("snapshot '" + s.name + "' was made with density " +
                             std::to_string(s.density) + ", the config has " +
                             std::to_string(options.material.density));
  }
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
    if (it == n.end()) {
      throw std::runtime_error("interrupted test '" + test + "' has no '" + key +
                               "' in its numbers; cannot resume it");
    }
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
