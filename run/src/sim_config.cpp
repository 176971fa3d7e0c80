#include "demcal/run/sim_config.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <set>
#include <string_view>

#include "demcal/common/number_format.hpp"
#include "demcal/records/names.hpp"
#include "demcal/run/config_reader.hpp"

namespace demcal::run {

namespace {

constexpr double kBig = std::numeric_limits<double>::max();

// The slowest rate accepted, as rate times t_c: a strain of 1 at 1e-12 t_c^-1 takes 5e13 steps
// of t_c/50, beyond any run; slower rates only overflow the step counts of the stages.
constexpr double kMinRateTimesTc = 1e-12;

// A rate given as `key` (1/time) or `key_tc` (rate * t_c); not both. `tc`: t_c of the smallest
// pair, for the lower bound.
dem::Rate read_rate(TableReader& t, const std::string& key, dem::Rate fallback, double tc) {
  const auto direct = t.optional_positive(key);
  const auto scaled = t.optional_positive(key + "_tc");
  if (direct && scaled) {
    t.fail(key + "_tc", "give either " + t.path(key) + " (1/time) or " + t.path(key + "_tc") +
                            " (rate times t_c), not both");
  }
  if (scaled && *scaled < kMinRateTimesTc) {
    t.fail(key + "_tc", "value " + format_number(*scaled) + " is below the slowest rate, " +
                            format_number(kMinRateTimesTc) + " (rate times t_c)");
  }
  if (direct && *direct * tc < kMinRateTimesTc) {
    t.fail(key, "value " + format_number(*direct) + " is below the slowest rate, " +
                    format_number(kMinRateTimesTc / tc) + " (" + format_number(kMinRateTimesTc) +
                    " / t_c)");
  }
  if (direct) {
    return dem::Rate{*direct, 0.0};
  }
  if (scaled) {
    return dem::Rate{0.0, *scaled};
  }
  return fallback;
}

dem::RelaxStage read_relax(TableReader& t, const dem::RelaxStage& fallback) {
  dem::RelaxStage r = fallback;
  r.tolerance = t.number("relax_tolerance", r.tolerance, 1e-16, 1.0);
  r.max_steps = t.integer("relax_max_steps", r.max_steps, 1, std::int64_t{1} << 50);
  r.check_every = t.integer("relax_check_every", r.check_every, 1, std::int64_t{1} << 40);
  return r;
}

// Snapshot names each plan produces, to check that every test's start exists.
std::set<std::string> produced_snapshots(const dem::TestPlan& plan) {
  std::set<std::string> out;
  for (const dem::Stage& st : plan.stages) {
    if (const auto* s = std::get_if<dem::SnapshotStage>(&st)) {
      out.insert(s->name);
    }
    if (const auto* s = std::get_if<dem::StrainStage>(&st)) {
      for (double nu : s->snapshot_at_nu) {
        out.insert(dem::snapshot_name(s->snapshot_prefix, nu));
      }
    }
  }
  return out;
}

// The plan of one replica (the programme from the gas of `seed`): its test and every snapshot it
// makes or starts from are prefixed "s<seed>.", so replicas share one records file.
dem::TestPlan replica_plan(dem::TestPlan p, std::uint64_t seed) {
  std::string prefix = "s";
  prefix += std::to_string(seed);
  prefix += '.';
  // insert(0, ...) rather than prefix + name: GCC 12 warns falsely (-Wrestrict) on the latter.
  p.seed = seed;
  p.name.insert(0, prefix);
  if (!p.start.empty()) {
    p.start.insert(0, prefix);
  }
  for (dem::Stage& st : p.stages) {
    if (auto* s = std::get_if<dem::StrainStage>(&st)) {
      if (!s->snapshot_at_nu.empty()) {
        s->snapshot_prefix.insert(0, prefix);
      }
    } else if (auto* snap = std::get_if<dem::SnapshotStage>(&st)) {
      snap->name.insert(0, prefix);
    }
  }
  return p;
}

// A test or snapshot name of the config must be a record name (records/names.hpp): names reach
// gnuplot scripts, HTML, TOML, shell scripts and LAMMPS decks.
void check_config_name(const TableReader& t, const std::string& key, const std::string& name) {
  try {
    records::check_name("name", name);
  } catch (const std::invalid_argument& e) {
    t.fail(key, e.what());
  }
}

// Every name the records of a plan will hold: its test, the snapshots it makes or starts from,
// and those the run adds (test_execution.cpp: "<test>.end", "<test>.checkpoint" and
// "<test>.stage<k>.<label>" at the end of a stage that no snapshot stage follows).
std::vector<std::string> record_names(const dem::TestPlan& p) {
  std::vector<std::string> names = {p.name, p.name + ".end", p.name + ".checkpoint"};
  const auto made = produced_snapshots(p);
  names.insert(names.end(), made.begin(), made.end());
  for (std::size_t k = 0; k < p.stages.size(); ++k) {
    if (std::holds_alternative<dem::SnapshotStage>(p.stages[k])) {
      continue;
    }
    names.push_back(p.name + ".stage" + std::to_string(k + 1) + "." +
                    dem::stage_label(p.stages[k]));
  }
  return names;
}

void check_plan_names(const dem::TestPlan& p, const std::string& source) {
  try {
    records::check_name("test name", p.name);
    const std::vector<std::string> names = record_names(p);
    for (std::size_t i = 1; i < names.size(); ++i) {
      records::check_name("test '" + p.name + "' makes the snapshot", names[i]);
    }
  } catch (const std::invalid_argument& e) {
    throw ConfigError(source + ": " + e.what());
  }
}

void check_starts(const std::vector<dem::TestPlan>& plans, const std::string& source) {
  std::set<std::string> available, names;
  for (const dem::TestPlan& p : plans) {
    check_plan_names(p, source);
    if (!names.insert(p.name).second) {
      throw ConfigError(source + ": test name '" + p.name + "' is used twice");
    }
    if (!p.start.empty() && !available.count(p.start)) {
      std::string known;
      for (const auto& a : available) {
        known += (known.empty() ? "" : ", ") + a;
      }
      throw ConfigError(source + ": test '" + p.name + "' starts from '" + p.start +
                        "', which no earlier test produces (available: " + known + ")");
    }
    const auto made = produced_snapshots(p);
    available.insert(made.begin(), made.end());
  }
}

// The neighbour list needs 2 r_max + skin < L / 2 on every axis at every moment (minimum image).
// The smallest box side of the programme is known from the config: the cube at iso.nu_max, the
// z side of UNI at uni.nu_max, and the compressed side of each D2/D3 test at its eps_dev (custom
// tests are checked when they run). With the expected solid volume N 4/3 pi <r^3>, a programme
// that is too small for its N is refused here, with the N it needs, rather than failing after
// the preparation. A 2 % margin on the length leaves the borderline cases to the run-time check,
// which sees the drawn radii.
void check_box_size(const SimulationConfig& c) {
  const dem::RadiusDistribution& rd = c.gas.radii;
  const double a = rd.r_min(), b = rd.r_max();
  // <r^3> of radii uniform in [a, b].
  const double r3 = b > a ? (b * b * b * b - a * a * a * a) / (4.0 * (b - a)) : a * a * a;
  const double solid = static_cast<double>(c.gas.count) * 4.0 / 3.0 * M_PI * r3;
  const auto side = [&](double nu) { return std::cbrt(solid / nu); };
  const double cutoff = 2.0 * b + c.system.skin_fraction * rd.mean;
  const dem::ProgrammeOptions& p = c.programme;
  struct Case {
    double length;
    std::string where;
  };
  std::vector<Case> cases{{side(p.prepare.nu_0), "prepare.nu_0"}};
  if (p.iso.enabled) {
    cases.push_back({side(p.iso.nu_max), "iso.nu_max"});
  }
  if (p.uni.enabled) {
    cases.push_back({side(p.prepare.nu_0) * p.prepare.nu_0 / p.uni.nu_max, "uni.nu_max (z side)"});
  }
  if (p.iso.enabled) {
    for (const std::string& m : p.deviatoric.modes) {
      const dem::Vec3 d = m == "d2" ? dem::modes::d2() : dem::modes::d3();
      const double scale = p.deviatoric.eps_dev / dem::deviatoric_invariant_diagonal(d);
      for (double nu : p.iso.snapshots) {
        cases.push_back(
            {side(nu) * std::exp(-d.maxCoeff() * scale),
             m + " from iso.snapshots " + format_number(nu) + " at deviatoric.eps_dev"});
      }
    }
  }
  const Case& k = *std::min_element(
      cases.begin(), cases.end(), [](const Case& x, const Case& y) { return x.length < y.length; });
  // A radius whose cube underflows or overflows double precision gives no box at all.
  if (!(k.length > 0.0) || !std::isfinite(k.length) || !std::isfinite(cutoff)) {
    throw ConfigError(c.source + ": particles.mean_radius = " + format_number(rd.mean) +
                      " gives a box side of " + format_number(k.length) + " at " + k.where +
                      ", outside double precision; give the radii in units where <r> is "
                      "within a few orders of magnitude of 1");
  }
  if (cutoff < 0.5 * k.length * 1.02) {
    return;
  }
  const double need = static_cast<double>(c.gas.count) * std::pow(2.0 * cutoff / k.length, 3.0);
  const std::string how_many =
      need < 1e15
          ? "at least about " + std::to_string(static_cast<long long>(std::ceil(need * 1.05)))
          : "far more";
  throw ConfigError(c.source + ": particles.count = " + std::to_string(c.gas.count) +
                    " is too small for this programme: at " + k.where + " the box side is " +
                    format_number(k.length) +
                    ", but the neighbour list needs it above 2 (2 r_max + skin) = " +
                    format_number(2.0 * cutoff) + "; use " + how_many +
                    " particles, or a smaller width_ratio or skin_fraction");
}

// A scalar of [fit] as command-line text: a string as it is, a number in the shortest form that
// reads back to the same double, a boolean as true / false. nullopt for anything else.
std::optional<std::string> fit_word(const toml::node& n) {
  if (const auto* s = n.as_string()) {
    return s->get();
  }
  if (const auto* i = n.as_integer()) {
    return std::to_string(i->get());
  }
  if (const auto* b = n.as_boolean()) {
    return std::string(b->get() ? "true" : "false");
  }
  if (const auto* f = n.as_floating_point()) {
    return common::shortest_number(f->get());
  }
  return std::nullopt;
}

// The keys of [fit] with their values as text; which keys and values are valid is the business
// of the fit options (cli/src/fit_options.hpp), not of this reader.
void read_fit_settings(TableReader& root, const toml::table& root_table, const std::string& source,
                       std::vector<FitSetting>& out) {
  const TableReader t = root.table("fit");  // a table or absent
  if (!t.present()) {
    return;
  }
  for (const auto& [k, v] : *root_table["fit"].as_table()) {
    FitSetting s;
    s.key = std::string(k.str());
    s.location = source;
    if (v.source().begin.line > 0) {
      s.location += ':';
      s.location += std::to_string(v.source().begin.line);
    }
    const std::string expected =
        "expected a string, a number, true or false, or an array of strings or numbers";
    if (const auto* a = v.as_array()) {
      s.is_array = true;
      for (const toml::node& e : *a) {
        const auto w = e.is_boolean() ? std::nullopt : fit_word(e);
        if (!w) {
          const char* what = e.is_table() ? "a table" : e.is_array() ? "an array" : "a boolean";
          t.fail(s.key, std::string("got an array holding ") + what + ", " + expected);
        }
        s.values.push_back(*w);
      }
    } else {
      const auto w = fit_word(v);
      if (!w) {
        t.fail(s.key, "got a table, " + expected);
      }
      s.is_boolean = v.is_boolean();
      s.values.push_back(*w);
    }
    out.push_back(std::move(s));
  }
}

// particles.seed or particles.seeds (replicas: distinct, at least one) into c.seeds and
// c.gas.seed (the first).
void read_seeds(TableReader& t, SimulationConfig& c) {
  constexpr std::int64_t kMaxSeed = std::numeric_limits<std::int64_t>::max();
  c.gas.seed = static_cast<std::uint64_t>(t.integer("seed", 1, 0, kMaxSeed));
  if (!t.has("seeds")) {
    c.seeds = {c.gas.seed};
    return;
  }
  if (t.has("seed")) {
    t.fail("seeds", "give either seed or seeds (replicas), not both");
  }
  const std::vector<std::int64_t> seeds = t.integers("seeds", 0, kMaxSeed);
  if (seeds.empty()) {
    t.fail("seeds", "expected at least one seed");
  }
  c.seeds.clear();
  for (std::size_t i = 0; i < seeds.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (seeds[j] == seeds[i]) {
        t.fail("seeds", "seed " + std::to_string(seeds[i]) +
                            " is listed twice; replicas need different seeds");
      }
    }
    c.seeds.push_back(static_cast<std::uint64_t>(seeds[i]));
  }
  c.gas.seed = c.seeds.front();
}

// [particles]: the gas (count, radii, density, seeds, starting volume fraction).
void read_particles(TableReader& root, SimulationConfig& c) {
  TableReader t = root.table("particles");
  c.gas.count = static_cast<std::size_t>(t.integer("count", 1000, 8, 100000000));
  c.gas.radii.mean = t.positive("mean_radius", c.gas.radii.mean);
  c.gas.radii.width_ratio = t.number("width_ratio", c.gas.radii.width_ratio, 1.0, 20.0);
  c.gas.density = t.positive("density", c.gas.density);
  read_seeds(t, c);
  c.gas.volume_fraction = t.number("nu_init", 0.3, 1e-3, 0.45);
  t.finish();
}

// [material]: the contact law; the density is the particles'.
void read_material(TableReader& root, SimulationConfig& c) {
  TableReader t = root.table("material");
  dem::Material& m = c.system.material;
  m.density = c.gas.density;
  m.stiffness = t.positive("stiffness", m.stiffness);
  m.damping = t.number("damping", m.damping, 0.0, kBig, "a finite number >= 0");
  m.background_damping =
      t.number("background_damping", m.background_damping, 0.0, kBig, "a finite number >= 0");
  m.clip_attraction = t.boolean("clip_attraction", m.clip_attraction);
  t.finish();
}

// The law named by `key` (the fallback's name when absent); an unknown name is refused with the
// list of the known ones (dem::parse_law).
template <class Law>
Law read_law(TableReader& t, const std::string& key, Law fallback) {
  const std::string name = t.string(key, std::string(dem::law_name(fallback)));
  Law law = fallback;
  std::string error;
  if (!dem::parse_law(name, &law, &error)) {
    t.fail(key, error);
  }
  return law;
}

// The parameters of a law that is not chosen are likely mistakes (a friction given without a
// tangential law would be ignored without a word): the first one present is refused, naming the
// law that would use it.
void refuse_unused(const TableReader& t, const std::string& law_key, std::string_view chosen,
                   std::string_view user, const std::vector<std::string>& keys) {
  for (const std::string& key : keys) {
    if (!t.has(key)) {
      continue;
    }
    std::string what = "given, but ";
    what.append(t.path(law_key)).append(" is \"").append(chosen).append("\", which has no ");
    what.append(key).append("; set ").append(t.path(law_key)).append(" = \"").append(user);
    what.append("\" or remove it");
    t.fail(key, what);
  }
}

// A stiffness without a default: it must be given, finite and > 0.
double required_positive(TableReader& t, const std::string& key, const std::string& what) {
  t.require(key, what);
  return t.positive(key, 0.0);
}

// A spring-dashpot-slider law (rolling, twisting) by name, into `law`, and its parameters:
// "<law>_stiffness" and "<law>_friction" must be given (no value of either is a sensible
// default), "<law>_damping" defaults to 0. With "none", each of them is refused.
template <class Law>
void read_sds(TableReader& t, const std::string& law_key, Law& law, double& stiffness,
              double& damping, double& friction, const char* stiffness_unit,
              const char* friction_meaning) {
  law = read_law(t, law_key, law);
  const std::string k = law_key + "_stiffness", g = law_key + "_damping",
                    mu = law_key + "_friction";
  if (law == Law::kNone) {
    refuse_unused(t, law_key, "none", "sds", {k, g, mu});
    return;
  }
  const std::string sds = std::string(" for ") + law_key + " = \"sds\"";
  stiffness =
      required_positive(t, k, std::string("a stiffness > 0 (") + stiffness_unit + ")" + sds);
  damping = t.number(g, 0.0, 0.0, kBig, "a finite number >= 0");
  t.require(mu, std::string(friction_meaning) + " >= 0" + sds);
  friction = t.number(mu, 0.0, 0.0, kBig, "a finite number >= 0");
}

// [contact]: the normal, tangential, rolling and twisting laws and their parameters
// (docs/config.md, "[contact]"). Absent: the frictionless linear model of the material.
void read_contact(TableReader& root, SimulationConfig& c) {
  TableReader t = root.table("contact");
  dem::ContactModel& m = c.system.contact;
  m.normal = read_law(t, "normal", m.normal);
  if (m.normal == dem::NormalLaw::kHertz) {
    const std::string hertz = " for normal = \"hertz\"";
    const double e = required_positive(
        t, "youngs_modulus", std::string("Young's modulus E > 0 (force / length^2)") + hertz);
    t.require("poisson_ratio", std::string("Poisson's ratio in [0, 0.5]") + hertz);
    const double nu = t.number("poisson_ratio", 0.0, 0.0, 0.5);
    m.hertz_modulus = dem::hertz_modulus(e, nu);
    m.hertz_overlap_limit =
        t.number("hertz_overlap_limit", m.hertz_overlap_limit, 0.0, 1.0, "a number in (0, 1]");
    if (!(m.hertz_overlap_limit > 0.0)) {
      t.fail("hertz_overlap_limit", "value 0 is out of range, expected a number in (0, 1]");
    }
  } else {
    refuse_unused(t, "normal", "linear", "hertz",
                  {"youngs_modulus", "poisson_ratio", "hertz_overlap_limit"});
  }
  m.tangential = read_law(t, "tangential", m.tangential);
  if (m.tangential == dem::TangentialLaw::kLinearHistory) {
    m.tangential_stiffness_ratio =
        t.positive("tangential_stiffness_ratio", m.tangential_stiffness_ratio);
    m.tangential_damping_ratio = t.number("tangential_damping_ratio", m.tangential_damping_ratio,
                                          0.0, kBig, "a finite number >= 0");
    m.friction = t.number("friction", m.friction, 0.0, kBig, "a finite number >= 0");
  } else {
    refuse_unused(t, "tangential", "none", "linear_history",
                  {"tangential_stiffness_ratio", "tangential_damping_ratio", "friction"});
  }
  read_sds(t, "rolling", m.rolling, m.rolling_stiffness, m.rolling_damping, m.rolling_friction,
           "force / length", "mu_r");
  read_sds(t, "twisting", m.twisting, m.twisting_stiffness, m.twisting_damping, m.twisting_friction,
           "torque / radian", "mu_tw (a length)");
  t.finish();
  std::string error;
  if (!m.is_valid(&error)) {  // the reads above enforce the same ranges; a guard against drift
    throw ConfigError(c.source + ": " + error);
  }
}

// The time step of a frictional model (SystemOptions::frictional(); the frictionless linear one
// keeps the material's step, bitwise that of a config without [contact]): its fastest mode
// (dem::contact_time_step) over the pairs the radius distribution allows sets the default,
// (pi / omega_max) / 50, and the limits a given step is checked against. A step above the
// damping limit is refused with the fastest mode's Verlet limit too, so that the message always
// names the fastest mode.
void resolve_contact_time_step(const TableReader& t, SimulationConfig& c) {
  const dem::RadiusDistribution& rd = c.gas.radii;
  const dem::ContactTimeStep ts =
      dem::contact_time_step(c.system.material, c.system.contact, rd.r_min(), rd.r_max());
  if (!(c.system.dt > 0.0)) {
    c.system.dt = ts.default_dt;
    return;
  }
  std::string error;
  if (!dem::check_contact_time_step(c.system.material, c.system.contact, rd.r_min(), rd.r_max(),
                                    c.system.dt, &error)) {
    if (c.system.dt > ts.damping_limit) {
      error.append("; the fastest (").append(ts.fastest_mode).append(") mode's Verlet limit is ");
      error.append(format_number(ts.stability_limit));
    }
    t.fail("dt", error);
  }
}

// [integration]: the time step (checked against the damping and stability limits of the
// smallest pair, or t_c/50 of it; for a frictional model those of its fastest mode) and the
// neighbour-list skin. Needs the material, the contact model and the radii.
void read_integration(TableReader& root, SimulationConfig& c) {
  TableReader t = root.table("integration");
  c.system.dt = t.number("dt", 0.0, 0.0, kBig, "0 (t_c/50 of the smallest pair) or a step > 0");
  c.system.skin_fraction = t.number("skin_fraction", c.system.skin_fraction, 0.01, 2.0);
  t.finish();
  if (c.system.frictional()) {
    resolve_contact_time_step(t, c);
  } else if (c.system.dt > 0.0) {
    std::string error;
    if (!dem::check_time_step(c.system.material, c.gas.radii.r_min(), c.system.dt, &error)) {
      t.fail("dt", error);
    }
  } else {
    // t_c/50 of the smallest pair the radius distribution allows (2 r_min), fixed here rather
    // than by each gas's drawn radii: the header, the plan, every replica and an export to
    // LAMMPS share one step.
    c.system.dt = dem::time_step_limits(c.system.material, c.gas.radii.r_min()).default_dt;
  }
}

// [sampling], [safety] and [quasi_static]: what is recorded, the run's abort limits and the
// thresholds stored for fit and report.
void read_sampling(TableReader& root, SimulationConfig& c) {
  {
    TableReader t = root.table("sampling");
    c.sampling.every_steps = t.integer("every_steps", c.sampling.every_steps, 1, 1000000000);
    c.sampling.every_strain = t.number("every_strain", 0.0, 0.0, 1.0);
    c.sampling.checkpoint_every_samples =
        t.integer("checkpoint_every_samples", c.sampling.checkpoint_every_samples, 0, 1000000000);
    t.finish();
  }
  {
    TableReader t = root.table("safety");
    c.sampling.max_overlap = t.number("max_overlap", c.sampling.max_overlap, 1e-6, 2.0);
    c.sampling.max_kinetic_energy =
        t.number("max_kinetic_energy", c.sampling.max_kinetic_energy, 1e-12, 1e6);
    t.finish();
  }
  TableReader t = root.table("quasi_static");
  auto& q = c.quasi_static;
  q.max_inertial_number = t.positive("max_inertial_number", q.max_inertial_number);
  q.max_kinetic_ratio = t.positive("max_kinetic_ratio", q.max_kinetic_ratio);
  q.min_p_star = t.number("min_p_star", q.min_p_star, 0.0, 1.0);
  t.finish();
}

// [prepare], [iso], [uni] and [deviatoric]: the standard programme; `tc` (t_c of the smallest
// pair) bounds the rates.
void read_programme(TableReader& root, double tc, dem::ProgrammeOptions& p) {
  {
    TableReader t = root.table("prepare");
    p.prepare.nu_0 = t.number("nu_0", p.prepare.nu_0, 0.01, 0.99);
    p.prepare.volumetric_rate = read_rate(t, "volumetric_rate", p.prepare.volumetric_rate, tc);
    p.prepare.relax = read_relax(t, p.prepare.relax);
    t.finish();
  }
  {
    TableReader t = root.table("iso");
    p.iso.enabled = t.boolean("enabled", p.iso.enabled);
    p.iso.nu_max = t.number("nu_max", p.iso.nu_max, 0.01, 0.99);
    p.iso.nu_min = t.number("nu_min", p.iso.nu_min, 0.01, 0.99);
    p.iso.volumetric_rate = read_rate(t, "volumetric_rate", p.iso.volumetric_rate, tc);
    p.iso.snapshots = t.numbers("snapshots", p.iso.snapshots, 0.01, 0.99);
    t.finish();
  }
  {
    TableReader t = root.table("uni");
    p.uni.enabled = t.boolean("enabled", p.uni.enabled);
    p.uni.nu_max = t.number("nu_max", p.uni.nu_max, 0.01, 0.99);
    p.uni.rate = read_rate(t, "rate", p.uni.rate, tc);
    t.finish();
  }
  TableReader t = root.table("deviatoric");
  p.deviatoric.modes = t.strings("modes", p.deviatoric.modes, {"d2", "d3"});
  p.deviatoric.eps_dev = t.number("eps_dev", p.deviatoric.eps_dev, 1e-6, 2.0);
  p.deviatoric.deviatoric_rate = read_rate(t, "deviatoric_rate", p.deviatoric.deviatoric_rate, tc);
  p.deviatoric.relax = read_relax(t, p.deviatoric.relax);
  t.finish();
}

// One [[custom]] test: a name (and start) that are record names, a direction of three numbers,
// a rate, and exactly one stop condition (strain, eps_dev or nu).
dem::CustomTest read_custom(TableReader& t, double tc) {
  dem::CustomTest ct;
  ct.name = t.string("name", "");
  if (ct.name.empty()) {
    t.fail("name", "every custom test needs a name");
  }
  check_config_name(t, "name", ct.name);
  ct.start = t.string("start", ct.start);
  if (!ct.start.empty()) {
    check_config_name(t, "start", ct.start);
  }
  const std::vector<double> d = t.numbers("direction", {}, -1e6, 1e6);
  if (d.size() != 3) {
    t.fail("direction", "expected three numbers [x, y, z], positive = compression");
  }
  ct.direction = dem::Vec3(d[0], d[1], d[2]);
  ct.rate = read_rate(t, "rate", dem::Rate{}, tc);
  if (!ct.rate.is_set()) {
    t.fail("rate", "a custom test needs rate or rate_tc");
  }
  const auto strain = t.optional_positive("strain");
  const auto eps_dev = t.optional_positive("eps_dev");
  const auto nu = t.optional_positive("nu");
  if ((strain ? 1 : 0) + (eps_dev ? 1 : 0) + (nu ? 1 : 0) != 1) {
    t.fail("strain", "give exactly one stop condition: strain, eps_dev or nu");
  }
  if (strain) {
    ct.stop = dem::StopKind::kStrain;
    ct.target = *strain;
  } else if (eps_dev) {
    ct.stop = dem::StopKind::kDeviatoricStrain;
    ct.target = *eps_dev;
  } else {
    ct.stop = dem::StopKind::kVolumeFraction;
    ct.target = *nu;
  }
  ct.relax_first = t.boolean("relax_first", false);
  t.finish();
  return ct;
}

}  // namespace

// The tables in the order of their dependencies (the time step needs the material, the contact
// model and the radii, the rates t_c), each read by its function above; then unknown keys, the
// programme, the gas and the box size are checked.
SimulationConfig parse_simulation_config(const std::string& text, const std::string& source) {
  const toml::table root_table = parse_toml(text, source);
  TableReader root(&root_table, "", source);
  SimulationConfig c;
  c.source = source;
  c.text = text;
  read_particles(root, c);
  read_material(root, c);
  read_contact(root, c);
  read_integration(root, c);
  read_sampling(root, c);
  dem::ProgrammeOptions& p = c.programme;
  const double tc = contact_time(c);
  read_programme(root, tc, p);
  for (TableReader& t : root.tables("custom")) {
    p.custom.push_back(read_custom(t, tc));
  }
  read_fit_settings(root, root_table, source, c.fit);
  root.finish();

  std::string error;
  if (!p.is_valid(c.gas.volume_fraction, &error)) {
    throw ConfigError(source + ": " + error);
  }
  if (!c.gas.is_valid(&error)) {
    throw ConfigError(source + ": " + error);
  }
  check_box_size(c);
  return c;
}

double contact_time(const SimulationConfig& config) {
  return dem::contact_time_step(config.system.material, config.system.contact,
                                config.gas.radii.r_min(), config.gas.radii.r_max())
      .contact_time;
}

std::vector<dem::TestPlan> build_test_plans(const SimulationConfig& config) {
  const double tc = contact_time(config);
  const std::vector<dem::TestPlan> programme = dem::build_programme(config.programme, tc);
  std::vector<dem::TestPlan> plans;
  if (config.seeds.size() == 1) {
    plans = programme;
    for (dem::TestPlan& p : plans) {
      p.seed = config.seeds.front();
    }
  } else {
    for (const std::uint64_t seed : config.seeds) {
      for (const dem::TestPlan& p : programme) {
        plans.push_back(replica_plan(p, seed));
      }
    }
  }
  check_starts(plans, config.source);
  return plans;
}

SimulationConfig load_simulation_config(const std::string& path) {
  return parse_simulation_config(read_text_file(path, "config file"), path);
}

}  // namespace demcal::run
