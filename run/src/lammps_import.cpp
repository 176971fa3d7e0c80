#include "demcal/run/lammps_import.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "demcal/common/printable.hpp"
#include "demcal/dem/contact_model.hpp"
#include "demcal/dem/measure.hpp"
#include "demcal/dem/protocol.hpp"
#include "demcal/dem/system.hpp"
#include "demcal/records/names.hpp"
#include "demcal/records/schema.hpp"
#include "demcal/run/config_error.hpp"
#include "demcal/run/config_reader.hpp"
#include "demcal/run/lammps_io.hpp"
#include "demcal/run/lammps_manifest.hpp"
#include "demcal/run/record_convert.hpp"
#include "demcal/run/sim_config.hpp"
#include "demcal/version.hpp"

namespace demcal::run::lammps {

namespace {

namespace fs = std::filesystem;

// The first line of a LAMMPS log ("LAMMPS (29 Sep 2021 - Update 2)"), or "" when there is none.
std::string lammps_version(const fs::path& log) {
  std::ifstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("LAMMPS (", 0) == 0) {
      return line;
    }
  }
  return "";
}

// The manifest's stage kind of a plan's stage.
const char* stage_kind(const dem::Stage& stage) {
  return std::holds_alternative<dem::StrainStage>(stage)  ? "strain"
         : std::holds_alternative<dem::RelaxStage>(stage) ? "relax"
                                                          : "snapshot";
}

// How the box of a strain or relax stage moves: d ln L / dt = rates (zero when relaxing), the
// frames' boxes L_start exp(rates step dt) to round-off, L_start the previous stage's end box or,
// for a test's first stage, its first frame's.
struct StageMotion {
  const dem::StrainStage* strain = nullptr;  // null: a relaxation
  double lambda = 0.0;                       // the stage's strain-rate scale
  dem::Vec3 rates = dem::Vec3::Zero();
  std::optional<dem::Vec3> start_box;
  double dt = 0.0;

  void check_box(const DumpFrame& f, const std::string& where) {
    const dem::Vec3 box = f.hi - f.lo;
    if (!start_box) {
      start_box = box;
    }
    for (int a = 0; a < 3; ++a) {
      const double expected =
          (*start_box)[a] * std::exp(rates[a] * static_cast<double>(f.step) * dt);
      if (!(std::abs(box[a] / expected - 1.0) < 1e-9)) {
        std::ostringstream os;
        os.precision(12);
        os << where << ": frame at step " << f.step << " has L_"
           << "xyz"[a] << " = " << box[a] << ", expected " << expected
           << " on the stage's box path (a dump of another export or config?)";
        throw ConfigError(os.str());
      }
    }
  }
};

// The sample points of a stage's dump: multiples of `every` before the stage's end, then the end.
struct SamplePoints {
  std::int64_t next = 0;       // the next regular sample point
  std::int64_t previous = -1;  // the step of the frame taken before
  std::size_t index = 0;       // frames taken, this one included

  // Refuses a frame off the points: a regular frame not at `next`; a last frame not at a strain
  // stage's exact end, outside a relaxation's 1..cap, or after a missing regular frame.
  void check(const DumpFrame& f, bool is_last, const StageEntry& e, bool strain,
             const std::string& file) const {
    if (!is_last && f.step != next) {
      throw ConfigError(file + ": frame " + std::to_string(index) + " at step " +
                        std::to_string(f.step) + ", expected step " + std::to_string(next));
    }
    if (is_last && strain && f.step != e.steps) {
      throw ConfigError(file + ": last frame at step " + std::to_string(f.step) + ", expected " +
                        std::to_string(e.steps) + " (the stage's end; truncated dump?)");
    }
    if (is_last && !strain && (f.step < 1 || f.step > e.steps)) {
      throw ConfigError(file + ": last frame at step " + std::to_string(f.step) +
                        ", expected the relaxation's end in 1.." + std::to_string(e.steps));
    }
    if (is_last && (f.step > next || f.step <= previous)) {
      throw ConfigError(file + ": last frame at step " + std::to_string(f.step) +
                        ", expected a frame at step " + std::to_string(next) +
                        " before it (frames missing?)");
    }
  }
};

// (E_kin + E_rot) / E_el of a state (the kinetic_ratio column's definition), E_el floored as in
// the decks' relaxation criterion.
double kinetic_ratio(const dem::System& s, double stiffness) {
  const double floor =
      static_cast<double>(s.particles().size()) * 0.5 * stiffness * std::pow(1e-4 * s.r_mean(), 2);
  const dem::Measurements m = dem::measure(s);
  return m.total_kinetic_energy() / std::max(m.elastic_energy, floor);
}

class Importer {
 public:
  explicit Importer(fs::path dir) : dir_(std::move(dir)), manifest_(read_manifest(dir_)) {}

  records::RunRecord run() {
    const fs::path config_path = dir_ / manifest_.config;
    if (!fs::exists(config_path)) {
      throw ConfigError(config_path.string() + ": missing (expected the config the export copied)");
    }
    config_ = load_simulation_config(config_path.string());
    plans_ = build_test_plans(config_);
    check_manifest();
    records::RunRecord run = run_header(config_);
    store_contact_model(read_model(), run.parameters);
    std::string host;
    std::ifstream(dir_ / kHostFile) >> host;
    if (!records::name_problem(host, 128).empty()) {
      host.clear();  // a host name, or unknown
    }
    std::string version;
    for (const TestEntry& t : manifest_.tests) {
      if (version.empty()) {
        version = lammps_version(dir_ / t.log);
      }
    }
    engine_ = (version.empty() ? std::string("LAMMPS") : version) + ", imported by demcal " +
              kVersion + " from " + dir_.string();
    run.host = (host.empty() ? std::string("unknown") : host) + " (LAMMPS; imported on " +
               host_name() + ")";
    run.parameters["engine.lammps"] = 1.0;
    run.parameters["integration.dt"] = manifest_.dt;  // the step the decks ran with
    run.parameters["export.sample_thinning"] = static_cast<double>(manifest_.sample_thinning);
    for (std::size_t i = 0; i < plans_.size(); ++i) {
      run.tests.push_back(import_test(plans_[i], manifest_.tests[i]));
    }
    run.end_time = utc_now();
    return run;
  }

 private:
  // The record of one test being imported, carried from stage to stage.
  struct TestImport {
    TestImport(const dem::TestPlan& p, records::TestRecord r) : plan(p), rec(std::move(r)) {}
    const dem::TestPlan& plan;
    records::TestRecord rec;
    std::int64_t first_step = 0;      // absolute step of the test's start
    std::int64_t offset = 0;          // absolute step of the current stage's start
    std::optional<dem::Vec3> ref;     // the box at the test's start: strains are measured from it
    std::optional<dem::System> last;  // the last state taken
    std::vector<std::string> warnings;
    double max_rate = 0.0;
  };

  void check_manifest() const {
    const std::string& mp = manifest_.path;
    if (manifest_.particles != static_cast<std::int64_t>(config_.gas.count)) {
      throw ConfigError(mp + ": particles = " + std::to_string(manifest_.particles) +
                        ", expected " + std::to_string(config_.gas.count) + " from the config");
    }
    dem::Gas gas = dem::random_gas(config_.gas);
    const dem::System probe(gas.particles, gas.cell, config_.system);
    if (std::abs(manifest_.dt - probe.dt()) > 1e-12 * probe.dt()) {
      throw ConfigError(mp + ": dt = " + exact_number(manifest_.dt) + ", expected " +
                        exact_number(probe.dt()) + " from the config");
    }
    if (manifest_.tests.size() != plans_.size()) {
      throw ConfigError(mp + ": " + std::to_string(manifest_.tests.size()) + " tests, expected " +
                        std::to_string(plans_.size()) + " from the config");
    }
    for (std::size_t i = 0; i < plans_.size(); ++i) {
      const TestEntry& t = manifest_.tests[i];
      const dem::TestPlan& p = plans_[i];
      if (t.name != p.name) {
        throw ConfigError(mp + ": test " + std::to_string(i + 1) + " is '" + t.name +
                          "', expected '" + p.name + "' from the config");
      }
      if (t.stages.size() != p.stages.size()) {
        throw ConfigError(mp + ": test '" + t.name + "' has " + std::to_string(t.stages.size()) +
                          " stages, expected " + std::to_string(p.stages.size()));
      }
      for (std::size_t k = 0; k < p.stages.size(); ++k) {
        const char* kind = stage_kind(p.stages[k]);
        if (t.stages[k].kind != kind) {
          throw ConfigError(mp + ": test '" + t.name + "' stage " + std::to_string(k + 1) +
                            " is '" + t.stages[k].kind + "', expected '" + kind + "'");
        }
      }
    }
  }

  // The contact model of the decks (model.lammps), read back from their commands. It must be
  // the config's, since the importer measures the dumped states with the config's model; the
  // records' provenance then names the model LAMMPS ran.
  dem::ContactModel read_model() const {
    const std::string path = (dir_ / kModelFile).string();
    if (!fs::exists(path)) {
      throw ConfigError(path + ": missing (expected the model's commands the export wrote)");
    }
    dem::Material material = config_.system.material;
    dem::ContactModel model = config_.system.contact;
    std::string ran;
    const std::string problem =
        read_model_commands(read_text_file(path, "model commands"), &material, &model, &ran);
    if (!problem.empty()) {
      throw ConfigError(path + ": " + problem);
    }
    const std::string expected =
        dem::lammps_pair_coeff(config_.system.material, config_.system.contact);
    if (ran != expected) {
      throw ConfigError(path + ": pair_coeff * * " + common::printable(ran, 300) +
                        ": expected the model of the config, pair_coeff * * " + expected);
    }
    return model;
  }

  // The state of a frame as a System in a cell with the given reference lengths and strain rates.
  dem::System state(const DumpFrame& f, const std::string& file, const dem::Vec3& ref,
                    const dem::Vec3& rates) const {
    if (f.size() != config_.gas.count) {
      throw ConfigError(file + ": frame at step " + std::to_string(f.step) + " has " +
                        std::to_string(f.size()) + " atoms, expected " +
                        std::to_string(config_.gas.count));
    }
    dem::PeriodicCell cell(f.hi - f.lo);
    cell.set_reference_lengths(ref);
    cell.set_strain_rates(rates);
    dem::Particles p;
    const double density = config_.system.material.density;
    for (std::size_t i = 0; i < f.size(); ++i) {
      p.add(cell.wrap(f.x[i] - f.lo.x(), 0), cell.wrap(f.y[i] - f.lo.y(), 1),
            cell.wrap(f.z[i] - f.lo.z(), 2), f.radius[i], density);
      p.vx[i] = f.vx[i];
      p.vy[i] = f.vy[i];
      p.vz[i] = f.vz[i];
    }
    try {
      return dem::System(std::move(p), cell, config_.system);
    } catch (const std::exception& e) {
      throw ConfigError(file + ": frame at step " + std::to_string(f.step) +
                        " is not a valid state: " + e.what());
    }
  }

  // Calls visit(frame) for each frame of a dump in file order, one frame in memory at a time; a
  // frame with the step of the one before it is dropped (a stage's end, written twice when it
  // falls on a sample point). Returns the number of frames visited.
  template <class Visit>
  std::size_t for_each_frame(const std::string& name, Visit&& visit) const {
    const std::string path = (dir_ / name).string();
    if (!fs::exists(path)) {
      throw ConfigError(path + ": missing (expected the dump of the LAMMPS run; run run.sh first)");
    }
    try {
      DumpReader reader(path);
      DumpFrame f;
      std::size_t n = 0;
      std::int64_t prev = -1;
      while (reader.next(f)) {
        if (n > 0 && f.step == prev) {
          continue;
        }
        prev = f.step;
        ++n;
        visit(f);
      }
      if (n == 0) {
        throw ConfigError(path + ": expected at least one frame, found none");
      }
      return n;
    } catch (const ConfigError&) {
      throw;
    } catch (const std::exception& e) {
      throw ConfigError(e.what());
    }
  }

  // The one frame of a snapshot's dump.
  DumpFrame single_frame(const std::string& name) const {
    DumpFrame one;
    const std::size_t n = for_each_frame(name, [&](const DumpFrame& f) { one = f; });
    if (n != 1) {
      throw ConfigError((dir_ / name).string() + ": expected one frame, found " +
                        std::to_string(n));
    }
    return one;
  }

  records::TestRecord import_test(const dem::TestPlan& plan, const TestEntry& entry) {
    // The standard columns only, for frictional runs too: the dumps carry no spins and no
    // tangential springs, so the frictional columns (sliding fraction, E_rot, the antisymmetric
    // stress) cannot be measured from them and are left out rather than written as zeros.
    TestImport t(plan, empty_record(plan, /*frictional=*/false));
    t.rec.strings["engine"] = engine_;
    if (!plan.start.empty()) {
      const auto it = snapshot_steps_.find(plan.start);
      if (it == snapshot_steps_.end()) {
        throw ConfigError(manifest_.path + ": test '" + plan.name + "' starts from '" + plan.start +
                          "', which no earlier test made");
      }
      t.offset = it->second;
    }
    t.first_step = t.offset;
    for (std::size_t k = 0; k < plan.stages.size(); ++k) {
      if (const auto* snap = std::get_if<dem::SnapshotStage>(&plan.stages[k])) {
        import_snapshot_stage(t, *snap, entry.stages[k]);
      } else {
        import_run_stage(t, k, entry.stages[k]);
      }
    }
    if (!t.last) {
      throw ConfigError(manifest_.path + ": test '" + plan.name + "' has no stages");
    }
    return finish_test(t);
  }

  // A snapshot stage: the state of its one frame, at the time of the stage before it.
  void import_snapshot_stage(TestImport& t, const dem::SnapshotStage& snap, const StageEntry& e) {
    const std::string file = (dir_ / e.dump).string();
    if (!t.last) {
      throw ConfigError(file + ": a snapshot before any stage ran");
    }
    dem::System s = state(single_frame(e.dump), file, *t.ref, dem::Vec3::Zero());
    s.set_time(t.last->time(), t.last->steps());
    t.rec.snapshots.push_back(to_snapshot(snap.name, s));
    snapshot_steps_[snap.name] = t.last->steps();
  }

  // A strain or relax stage: its samples, the snapshots at its crossings, the relaxation's
  // warning, and the stage's end state unless a snapshot stage names it next.
  void import_run_stage(TestImport& t, std::size_t k, const StageEntry& e) {
    StageMotion motion;
    motion.strain = std::get_if<dem::StrainStage>(&t.plan.stages[k]);
    motion.dt = manifest_.dt;
    if (motion.strain) {
      const dem::StrainStage& s = *motion.strain;
      motion.lambda = s.scale();
      motion.rates = -motion.lambda * s.direction;
      t.max_rate = std::max(
          t.max_rate, motion.lambda * std::max(std::abs(s.direction.sum()),
                                               dem::deviatoric_invariant_diagonal(s.direction)));
    }
    if (t.last) {
      motion.start_box = t.last->cell().lengths();
    }
    const std::int64_t end = import_samples(t, k, e, motion);
    import_crossings(t, e, motion);
    const auto* r = std::get_if<dem::RelaxStage>(&t.plan.stages[k]);
    if (r && end >= r->max_steps) {
      const double ratio = kinetic_ratio(*t.last, config_.system.material.stiffness);
      if (!(ratio < r->tolerance)) {
        std::ostringstream os;
        os << "test '" << t.plan.name << "', stage " << k + 1 << " '" << r->label
           << "': E_kin / E_el = " << ratio << " still above the tolerance " << r->tolerance
           << " after max_steps = " << r->max_steps << " (LAMMPS run)";
        t.warnings.push_back(os.str());
      }
    }
    t.offset += end;
    // A snapshot stage right after this one stores the same state under its own name.
    const bool named_next = k + 1 < t.plan.stages.size() &&
                            std::holds_alternative<dem::SnapshotStage>(t.plan.stages[k + 1]);
    if (!named_next) {
      t.rec.snapshots.push_back(to_snapshot(
          t.plan.name + ".stage" + std::to_string(k + 1) + "." + dem::stage_label(t.plan.stages[k]),
          *t.last));
    }
  }

  // The samples of a stage's dump: the test's start (stage 0 only), the regular points, then
  // the end. A frame is checked and measured once the next one shows whether it is the last;
  // later stages drop the copy of the previous stage's end that LAMMPS dumps when a run starts.
  // Returns the stage's last step.
  std::int64_t import_samples(TestImport& t, std::size_t k, const StageEntry& e,
                              StageMotion& motion) const {
    const std::string file = (dir_ / e.dump).string();
    SamplePoints points;
    points.next = k == 0 ? 0 : e.every;
    auto take = [&](const DumpFrame& f, bool is_last) {
      ++points.index;
      points.check(f, is_last, e, motion.strain != nullptr, file);
      motion.check_box(f, file);
      if (!t.ref) {
        t.ref = f.hi - f.lo;
      }
      const bool first = k == 0 && f.step == 0;
      dem::System s = state(f, file, *t.ref, first ? dem::Vec3::Zero() : motion.rates);
      const std::int64_t step = t.offset + f.step;
      s.set_time(static_cast<double>(step) * manifest_.dt, step);
      t.rec.series.append_row(
          standard_row(dem::make_sample(s, t.plan, k, first ? 0.0 : motion.lambda),
                       /*frictional=*/false));
      points.previous = f.step;
      points.next = f.step + e.every;
      t.last.emplace(std::move(s));
    };
    std::optional<DumpFrame> pending;
    for_each_frame(e.dump, [&](const DumpFrame& f) {
      if (k > 0 && f.step == 0 && !pending && points.index == 0) {
        return;
      }
      if (pending) {
        take(*pending, false);
      }
      pending = f;
    });
    if (!pending) {
      throw ConfigError(file + ": expected frames after step 0, found none (truncated dump?)");
    }
    take(*pending, true);
    return pending->step;
  }

  // The snapshots of a strain stage at its volume-fraction crossings, one dump each.
  void import_crossings(TestImport& t, const StageEntry& e, StageMotion& motion) {
    for (std::size_t m = 0; m < e.snapshots.size(); ++m) {
      const std::string name = e.snapshots[m] + ".snap.dump";
      const std::string file = (dir_ / name).string();
      const DumpFrame f = single_frame(name);
      if (f.step != e.snapshot_steps[m]) {
        throw ConfigError(file + ": frame at step " + std::to_string(f.step) + ", expected step " +
                          std::to_string(e.snapshot_steps[m]));
      }
      motion.check_box(f, file);
      dem::System s = state(f, file, *t.ref, motion.rates);
      const std::int64_t step = t.offset + f.step;
      s.set_time(static_cast<double>(step) * manifest_.dt, step);
      t.rec.snapshots.push_back(to_snapshot(e.snapshots[m], s));
      snapshot_steps_[e.snapshots[m]] = step;
    }
  }

  // The test's end snapshot, groups, rates, step counts and warnings.
  records::TestRecord finish_test(TestImport& t) const {
    records::TestRecord& rec = t.rec;
    rec.snapshots.push_back(to_snapshot(t.plan.name + ".end", *t.last));
    rec.complete = true;
    const double pressure =
        rec.series.rows() ? rec.series.at(records::Column::kP).values.back() : 0.0;
    store_groups(dem::dimensionless_groups(config_.system.material, config_.system.contact,
                                           t.last->r_min(), t.last->r_mean(), t.last->r_max(),
                                           manifest_.dt, t.max_rate, pressure),
                 rec.numbers);
    rec.numbers["max_strain_rate"] = t.max_rate;
    rec.numbers["steps"] = static_cast<double>(t.offset);
    rec.numbers["test_steps"] = static_cast<double>(t.offset - t.first_step);
    std::string all;
    for (const std::string& w : t.warnings) {
      std::cerr << "demcal: warning: " << w << "\n";
      all += (all.empty() ? "" : "\n") + w;
    }
    if (!all.empty()) {
      rec.strings["warnings"] = all;
    }
    std::cout << "import lammps: " << t.plan.name << ": " << rec.series.rows() << " samples, "
              << t.offset - t.first_step << " steps\n";
    return std::move(rec);
  }

  fs::path dir_;
  Manifest manifest_;
  SimulationConfig config_;
  std::vector<dem::TestPlan> plans_;
  std::string engine_;
  std::map<std::string, std::int64_t> snapshot_steps_;  // absolute step of each snapshot
};

}  // namespace

records::RunRecord import_export(const fs::path& dir) {
  return Importer(dir).run();
}

}  // namespace demcal::run::lammps
