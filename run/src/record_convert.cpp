#include "demcal/run/record_convert.hpp"

#include <unistd.h>

#include <array>
#include <cmath>
#include <cstddef>
#include <ctime>
#include <stdexcept>
#include <string_view>

#include "demcal/common/toml_reader.hpp"
#include "demcal/version.hpp"

namespace demcal::run {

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
      {"contact_time_smallest_pair", contact_time(config)},
  };
  store_contact_model(config.system.contact, header.parameters);
  return header;
}

namespace {

// One parameter of a law in the records: its name there and the model's field.
struct ContactParameter {
  const char* key;
  double dem::ContactModel::*field;
};

// A law in the records: "contact.<law>", the index of its name (0 ... last), and the parameters
// it carries when it is not the first of its list ("linear" or "none").
template <class Law, std::size_t N>
struct ContactLaw {
  const char* key;
  Law dem::ContactModel::*field;
  Law last;
  std::array<ContactParameter, N> parameters;
};

using Model = dem::ContactModel;
constexpr ContactLaw<dem::NormalLaw, 2> kNormalLaw{
    "contact.normal",
    &Model::normal,
    dem::NormalLaw::kHertz,
    {{{"contact.hertz_modulus", &Model::hertz_modulus},
      {"contact.hertz_overlap_limit", &Model::hertz_overlap_limit}}}};
constexpr ContactLaw<dem::TangentialLaw, 3> kTangentialLaw{
    "contact.tangential",
    &Model::tangential,
    dem::TangentialLaw::kLinearHistory,
    {{{"contact.tangential_stiffness_ratio", &Model::tangential_stiffness_ratio},
      {"contact.tangential_damping_ratio", &Model::tangential_damping_ratio},
      {"contact.friction", &Model::friction}}}};
constexpr ContactLaw<dem::RollingLaw, 3> kRollingLaw{
    "contact.rolling",
    &Model::rolling,
    dem::RollingLaw::kSds,
    {{{"contact.rolling_stiffness", &Model::rolling_stiffness},
      {"contact.rolling_damping", &Model::rolling_damping},
      {"contact.rolling_friction", &Model::rolling_friction}}}};
constexpr ContactLaw<dem::TwistingLaw, 3> kTwistingLaw{
    "contact.twisting",
    &Model::twisting,
    dem::TwistingLaw::kSds,
    {{{"contact.twisting_stiffness", &Model::twisting_stiffness},
      {"contact.twisting_damping", &Model::twisting_damping},
      {"contact.twisting_friction", &Model::twisting_friction}}}};

template <class Law, std::size_t N>
void store_law(const ContactLaw<Law, N>& law, const Model& m, std::map<std::string, double>& out) {
  const Law chosen = m.*law.field;
  out[law.key] = static_cast<double>(chosen);
  if (static_cast<int>(chosen) != 0) {
    for (const ContactParameter& p : law.parameters) {
      out[p.key] = m.*p.field;
    }
  }
}

// "0 (none) or 1 (sds)": a law's indices and names, for messages.
template <class Law, std::size_t N>
std::string law_indices(const ContactLaw<Law, N>& law) {
  std::string out;
  const int last = static_cast<int>(law.last);
  for (int k = 0; k <= last; ++k) {
    out.append(k == 0 ? "" : k == last ? " or " : ", ").append(std::to_string(k)).append(" (");
    out.append(dem::law_name(static_cast<Law>(k))).append(")");
  }
  return out;
}

template <class Law, std::size_t N>
void load_law(const ContactLaw<Law, N>& law, const std::map<std::string, double>& in, Model& m) {
  const std::string what = std::string("records parameter ") + law.key;
  const auto it = in.find(law.key);
  if (it == in.end()) {
    throw std::runtime_error(what +
                             " is missing (records with contact.* parameters name all "
                             "four laws)");
  }
  const double index = it->second;
  if (!(index >= 0.0 && index <= static_cast<double>(law.last) && index == std::floor(index))) {
    throw std::runtime_error(what + " = " + common::format_number(index) + ": expected " +
                             law_indices(law));
  }
  const Law chosen = static_cast<Law>(static_cast<int>(index));
  m.*law.field = chosen;
  if (static_cast<int>(chosen) == 0) {
    return;
  }
  for (const ContactParameter& p : law.parameters) {
    const auto v = in.find(p.key);
    if (v == in.end()) {
      throw std::runtime_error(std::string("records parameter ") + p.key +
                               " is missing: " + law.key + " = " + common::format_number(index) +
                               " (" + std::string(dem::law_name(chosen)) + ") needs it");
    }
    m.*p.field = v->second;
  }
}

}  // namespace

void store_contact_model(const dem::ContactModel& m, std::map<std::string, double>& parameters) {
  store_law(kNormalLaw, m, parameters);
  store_law(kTangentialLaw, m, parameters);
  store_law(kRollingLaw, m, parameters);
  store_law(kTwistingLaw, m, parameters);
}

dem::ContactModel load_contact_model(const std::map<std::string, double>& parameters) {
  dem::ContactModel m;
  const std::string prefix = "contact.";
  const auto first = parameters.lower_bound(prefix);
  if (first == parameters.end() || first->first.compare(0, prefix.size(), prefix) != 0) {
    return m;  // no "contact.*" parameter: the frictionless linear model
  }
  load_law(kNormalLaw, parameters, m);
  load_law(kTangentialLaw, parameters, m);
  load_law(kRollingLaw, parameters, m);
  load_law(kTwistingLaw, parameters, m);
  std::string error;
  if (!m.is_valid(&error)) {  // "contact.friction = -1: expected a finite value >= 0"
    throw std::runtime_error("records parameter " + error);
  }
  return m;
}

namespace {

// How a sample gives the value of one standard column.
struct ColumnValue {
  records::Column column = records::Column::kTime;
  double (*value)(const dem::Sample&) = nullptr;
};
using S = const dem::Sample&;
using C = records::Column;

// The columns by the step of the measurement that gives them (docs/theory.md, "DEM
// measurements"); kByColumn below checks at compile time that together they give every column
// of records::kStandardColumns exactly once.

// The clock, the box and its log strains.
constexpr std::array<ColumnValue, 12> kBoxColumns = {{
    {C::kTime, [](S s) { return s.m.time; }},
    {C::kStep, [](S s) { return static_cast<double>(s.m.step); }},
    {C::kStage, [](S s) { return static_cast<double>(s.stage); }},
    {C::kNu, [](S s) { return s.m.nu; }},
    {C::kLx, [](S s) { return s.m.lengths.x(); }},
    {C::kLy, [](S s) { return s.m.lengths.y(); }},
    {C::kLz, [](S s) { return s.m.lengths.z(); }},
    {C::kEpsXx, [](S s) { return s.m.strain.x(); }},
    {C::kEpsYy, [](S s) { return s.m.strain.y(); }},
    {C::kEpsZz, [](S s) { return s.m.strain.z(); }},
    {C::kEpsV, [](S s) { return s.m.eps_v; }},
    {C::kEpsDev, [](S s) { return s.m.eps_dev; }},
}};

// The contact and kinetic stress tensors (components xx, yy, zz, xy, yz, zx) and the invariants
// of their sum; s_signed is the protocol's sign of the deviator along the test's direction.
constexpr std::array<ColumnValue, 17> kStressColumns = {{
    {C::kSigmaCXx, [](S s) { return s.m.stress.contact(0, 0); }},
    {C::kSigmaCYy, [](S s) { return s.m.stress.contact(1, 1); }},
    {C::kSigmaCZz, [](S s) { return s.m.stress.contact(2, 2); }},
    {C::kSigmaCXy, [](S s) { return s.m.stress.contact(0, 1); }},
    {C::kSigmaCYz, [](S s) { return s.m.stress.contact(1, 2); }},
    {C::kSigmaCZx, [](S s) { return s.m.stress.contact(2, 0); }},
    {C::kSigmaKXx, [](S s) { return s.m.stress.kinetic(0, 0); }},
    {C::kSigmaKYy, [](S s) { return s.m.stress.kinetic(1, 1); }},
    {C::kSigmaKZz, [](S s) { return s.m.stress.kinetic(2, 2); }},
    {C::kSigmaKXy, [](S s) { return s.m.stress.kinetic(0, 1); }},
    {C::kSigmaKYz, [](S s) { return s.m.stress.kinetic(1, 2); }},
    {C::kSigmaKZx, [](S s) { return s.m.stress.kinetic(2, 0); }},
    {C::kP, [](S s) { return s.m.pressure; }},
    {C::kPStar, [](S s) { return s.m.p_star; }},
    {C::kSigmaDev, [](S s) { return s.m.sigma_dev; }},
    {C::kS, [](S s) { return s.m.stress_ratio; }},
    {C::kSSigned, [](S s) { return s.s_signed; }},
}};

// The contact counts and the rattlers.
constexpr std::array<ColumnValue, 8> kContactColumns = {{
    {C::kContacts, [](S s) { return static_cast<double>(s.m.contacts); }},
    {C::kCoordination, [](S s) { return s.m.coordination; }},
    {C::kN4, [](S s) { return static_cast<double>(s.m.N4); }},
    {C::kM4, [](S s) { return static_cast<double>(s.m.M4); }},
    {C::kCStar, [](S s) { return s.m.C_star; }},
    {C::kPhiR, [](S s) { return s.m.phi_r; }},
    {C::kC, [](S s) { return s.m.C; }},
    {C::kPhiRRecursive, [](S s) { return s.m.phi_r_recursive; }},
}};

// The fabric tensor and its invariants; F_signed as s_signed.
constexpr std::array<ColumnValue, 10> kFabricColumns = {{
    {C::kFXx, [](S s) { return s.m.fabric(0, 0); }},
    {C::kFYy, [](S s) { return s.m.fabric(1, 1); }},
    {C::kFZz, [](S s) { return s.m.fabric(2, 2); }},
    {C::kFXy, [](S s) { return s.m.fabric(0, 1); }},
    {C::kFYz, [](S s) { return s.m.fabric(1, 2); }},
    {C::kFZx, [](S s) { return s.m.fabric(2, 0); }},
    {C::kFTrace, [](S s) { return s.m.fabric_trace; }},
    {C::kFDev, [](S s) { return s.m.fabric_dev; }},
    {C::kFRatio, [](S s) { return s.m.fabric_ratio; }},
    {C::kFSigned, [](S s) { return s.fabric_signed; }},
}};

// The energies and overlaps, and the protocol's rate measures of the stage.
constexpr std::array<ColumnValue, 7> kEnergyAndRateColumns = {{
    {C::kEKin, [](S s) { return s.m.kinetic_energy; }},
    {C::kEEl, [](S s) { return s.m.elastic_energy; }},
    {C::kOverlapMean, [](S s) { return s.m.mean_overlap; }},
    {C::kOverlapMax, [](S s) { return s.m.max_overlap; }},
    {C::kStrainRate, [](S s) { return s.strain_rate; }},
    {C::kInertialNumber, [](S s) { return s.inertial_number; }},
    {C::kKineticRatio, [](S s) { return s.kinetic_ratio; }},
}};

// The frictional columns (records::kFrictionalColumns): the sliding contacts, the energy of the
// spins and the antisymmetric part of the contact stress.
constexpr std::array<ColumnValue, 5> kFrictionalValues = {{
    {C::kSlidingFraction, [](S s) { return s.m.sliding_fraction; }},
    {C::kERot, [](S s) { return s.m.rotational_kinetic_energy; }},
    {C::kSigmaAYz, [](S s) { return s.m.stress.antisymmetric()(1, 2); }},
    {C::kSigmaAZx, [](S s) { return s.m.stress.antisymmetric()(2, 0); }},
    {C::kSigmaAXy, [](S s) { return s.m.stress.antisymmetric()(0, 1); }},
}};

using ValueTable = std::array<double (*)(const dem::Sample&), records::kColumnCount>;

// The getters indexed by column; an empty slot marks a column given twice or given by no step.
template <std::size_t... N>
constexpr ValueTable index_by_column(const std::array<ColumnValue, N>&... steps) {
  ValueTable table{};
  std::array<int, records::kColumnCount> count{};
  const auto place = [&](const auto& step) {
    for (const ColumnValue& c : step) {
      const auto k = static_cast<std::size_t>(c.column);
      table[k] = c.value;
      ++count[k];
    }
  };
  (place(steps), ...);
  for (std::size_t k = 0; k < table.size(); ++k) {
    if (count[k] != 1) {
      table[k] = nullptr;
    }
  }
  return table;
}

constexpr ValueTable kByColumn =
    index_by_column(kBoxColumns, kStressColumns, kContactColumns, kFabricColumns,
                    kEnergyAndRateColumns, kFrictionalValues);

constexpr bool every_column_once(const ValueTable& table) {
  for (auto* value : table) {
    if (value == nullptr) {
      return false;
    }
  }
  return true;
}
static_assert(every_column_once(kByColumn),
              "the measurement steps give every column of the schema exactly once");

double column_value(records::Column column, const dem::Sample& s) {
  return kByColumn[static_cast<std::size_t>(column)](s);
}

}  // namespace

void store_groups(const dem::DimensionlessGroups& g, std::map<std::string, double>& n) {
  n["groups.contact_time"] = g.contact_time;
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

records::TestRecord empty_record(const dem::TestPlan& plan, bool frictional) {
  records::TestRecord rec;
  rec.name = plan.name;
  // The engine's mode string as the schema's (std::invalid_argument if the schema lacks it).
  rec.mode = records::parse_mode(plan.mode);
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
  if (frictional) {
    add_frictional_columns(rec.series);
  }
  return rec;
}

void add_standard_columns(records::SeriesTable& table) {
  for (const records::ColumnSpec& c : records::kStandardColumns) {
    table.add_column(c.column);
  }
}

void add_frictional_columns(records::SeriesTable& table) {
  for (const records::ColumnSpec& c : records::kFrictionalColumns) {
    table.add_column(c.column);
  }
}

std::vector<double> standard_row(const dem::Sample& s, bool frictional) {
  std::vector<double> row;
  row.reserve(records::kColumnCount);
  for (const records::ColumnSpec& c : records::kStandardColumns) {
    row.push_back(column_value(c.column, s));
  }
  if (frictional) {
    for (const records::ColumnSpec& c : records::kFrictionalColumns) {
      row.push_back(column_value(c.column, s));
    }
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
  // A frictional run's spins, torques and springs (all empty for a frictionless one).
  s.wx = p.wx;
  s.wy = p.wy;
  s.wz = p.wz;
  s.tx = p.tx;
  s.ty = p.ty;
  s.tz = p.tz;
  dem::SavedContactHistory h = sys.contact_history().saved();
  s.history_width = h.width;
  s.contact_i = std::move(h.i);
  s.contact_j = std::move(h.j);
  s.contact_history = std::move(h.values);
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
  if (!s.wx.empty()) {  // the records reader checks that all six have one value per particle
    p.enable_rotation();
    p.wx = s.wx;
    p.wy = s.wy;
    p.wz = s.wz;
    p.tx = s.tx;
    p.ty = s.ty;
    p.tz = s.tz;
  }
  dem::PeriodicCell cell(dem::Vec3(s.lengths[0], s.lengths[1], s.lengths[2]));
  cell.set_reference_lengths(
      dem::Vec3(s.reference_lengths[0], s.reference_lengths[1], s.reference_lengths[2]));
  // The engine refuses a frictional restore without spins, or springs of another width
  // (std::invalid_argument).
  return dem::System::restore(std::move(p), cell, options, s.time, s.step,
                              {s.history_width, s.contact_i, s.contact_j, s.contact_history});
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

}  // namespace demcal::run
