#pragma once
// Deformation protocols: element tests as sequences of stages run on a System.
//
// Sign convention of directions: the paper's mode vectors, positive entries = compression. A
// strain stage with direction d and scale lambda drives the cell at d(ln L_k)/dt = -lambda d_k.
// The scale is given by a named rate so that it means the same for every direction:
//   kVolumetric:  |d eps_v / dt|   = lambda |d_x + d_y + d_z|
//   kDeviatoric:  d eps_dev / dt   = lambda sqrt(3 J2)(d)   (eq. 7)
//   kScale:       lambda itself
// Each stage ends on an explicit stop condition; stages, tests and their progress are plain
// values, so a test can be checkpointed and resumed bitwise.
#include <cstdint>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

#include "demcal/dem/measure.hpp"
#include "demcal/dem/system.hpp"

namespace demcal::dem {

// The mode vectors of docs/theory.md, "Cell, strains and modes" (positive = compression).
namespace modes {
inline Vec3 iso() {
  return Vec3(1.0, 1.0, 1.0);
}
inline Vec3 uni() {
  return Vec3(0.0, 0.0, 1.0);
}
inline Vec3 d2() {
  return Vec3(-1.0, 0.0, 1.0);
}
inline Vec3 d3() {
  return Vec3(-0.5, -0.5, 1.0);
}
}  // namespace modes

enum class RateMeasure { kVolumetric, kDeviatoric, kScale };

enum class StopKind {
  kVolumeFraction,    // until nu reaches target (from below when compressing, above otherwise)
  kDeviatoricStrain,  // until eps_dev of the strain accumulated in the stage reaches target
  kStrain,            // until lambda * t_stage reaches target (magnitude along the direction)
};

struct StrainStage {
  std::string label;  // e.g. "compress", "decompress", "shear"
  Vec3 direction = modes::iso();
  RateMeasure measure = RateMeasure::kVolumetric;
  double rate = 0.0;  // value of the named measure, 1/time, > 0; sign comes from direction
  StopKind stop = StopKind::kVolumeFraction;
  double target = 0.0;
  // Snapshots taken when nu crosses each of these values during the stage (names
  // snapshot_name(snapshot_prefix, value)).
  std::vector<double> snapshot_at_nu;
  std::string snapshot_prefix;

  // The scale lambda of the strain-rate vector -lambda * direction.
  [[nodiscard]] double scale() const;
  bool is_valid(std::string* error) const;
};

// Fixed box until E_kin < tolerance * max(E_el, E_floor), checked every check_every steps, at most
// max_steps. E_kin is Measurements::total_kinetic_energy() (rotation included), E_el every spring
// of the law. E_floor = N * 1/2 k (1e-4 <r>)^2 stands in for E_el below jamming.
struct RelaxStage {
  std::string label = "relax";
  double tolerance = 1e-5;
  std::int64_t max_steps = 200000;
  std::int64_t check_every = 500;
  bool is_valid(std::string* error) const;
};

struct SnapshotStage {
  std::string name;
};

using Stage = std::variant<StrainStage, RelaxStage, SnapshotStage>;

[[nodiscard]] std::string stage_label(const Stage& s);

struct TestPlan {
  std::string name;
  std::string mode;               // "prepare", "iso", "uni", "d2", "d3", "custom"
  Vec3 direction = Vec3::Zero();  // of the test's main deformation, positive = compression
  std::string start;              // snapshot the test starts from; "" = the random gas
  std::vector<Stage> stages;
  std::uint64_t seed = 0;  // seed of the random gas of the replica the test belongs to
};

struct SamplingOptions {
  std::int64_t every_steps = 1000;  // sampling period in steps (relax stages always use this)
  double every_strain = 0.0;        // > 0: strain stages sample every this much lambda * t
  std::int64_t checkpoint_every_samples = 50;  // a checkpoint every this many samples (0: none)
  // Numerical failure: at every sample, a non-finite position, velocity or force, a maximum
  // overlap above this fraction of <r>, or a kinetic energy above max_kinetic_energy times
  // N 1/2 k <r>^2 stops the test with a NumericalFailure. The energy scale is that of a contact
  // compressed by <r>: a mean particle at that energy would, stopped by one contact, overlap it by
  // sqrt(max_kinetic_energy) <r>. Quasi-static runs stay below 1e-3 of it, a stable run even at
  // rate * t_c = 1 near 0.1; an unstable integration grows through it exponentially.
  double max_overlap = 1.0;
  double max_kinetic_energy = 1.0;
  bool is_valid(std::string* error) const;
};

// A test stopped because its state is no longer physical (see SamplingOptions::max_overlap and
// max_kinetic_energy); the message names the test, stage, step, particle and the likely cause.
class NumericalFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Where a test is: enough to continue it bitwise from a saved state.
struct Cursor {
  std::size_t stage = 0;
  std::int64_t stage_start_step = 0;
  Vec3 stage_start_lengths = Vec3::Zero();
  std::size_t snapshots_taken = 0;  // of the current stage's snapshot_at_nu list
  bool started = false;             // false: the stage has not begun (start values unset)
};

// One sampled state with the derived quantities the quasi-static checks need.
struct Sample {
  Measurements m;
  std::size_t stage = 0;
  double strain_rate = 0.0;      // lambda of the current stage (0 when relaxing)
  double inertial_number = 0.0;  // lambda_dev-based I = |rate| 2<r> sqrt(rho / P); 0 when relaxing
  double kinetic_ratio = 0.0;    // kinetic_ratio(m): (E_kin + E_rot) / E_el (0 when E_el = 0)
  double s_signed = 0.0;         // stress ratio with the sign of dev(sigma) : dev(direction)
  double fabric_signed = 0.0;    // F_dev / tr F with the sign of dev(F) : dev(direction)
};

struct Progress {
  std::size_t stage = 0;
  std::string label;
  double fraction = 0.0;  // of the current stage, in [0, 1]
  Measurements m;
};

// What a running test reports. All callbacks run on the thread that runs the test.
struct TestObserver {
  virtual ~TestObserver() = default;
  virtual void on_sample(const Sample& s) = 0;
  virtual void on_snapshot(const std::string& name, const System& sys) = 0;
  // After strain or relax stage `stage` (0-based) has finished, before the next begins.
  virtual void on_stage_end(std::size_t /*stage*/, const System& /*sys*/) {}
  // Called after the sample at checkpoint points; cursor continues the test from sys.
  virtual void on_checkpoint(const System& sys, const Cursor& cursor) = 0;
  virtual void on_progress(const Progress&) {}
  // A condition worth telling the user that does not stop the test (e.g. relaxation capped).
  virtual void on_warning(const std::string&) {}
  // Polled at sample points: returning true checkpoints and stops the test (interrupt).
  virtual bool should_stop() { return false; }
};

// The sampling period of a strain stage with scale lambda (sampling.every_strain converted to
// steps, at least 1), or sampling.every_steps.
[[nodiscard]] std::int64_t strain_sample_every(const SamplingOptions& sampling, double lambda,
                                               double dt);

// The box of a strain stage moves independently of the particles, so its length in steps and the
// steps of its snapshots follow from the start lengths alone. This is the stage's own stop test
// (run_test() uses the same one), applied to the cell as System::step() advances it: a run of
// the stage from these lengths takes exactly `steps` steps, and snapshot k (in crossing order) is
// taken after step snapshot_steps[k] of the stage. Throws std::runtime_error like run_test() when
// the target cannot be reached from the start.
struct StrainStagePath {
  std::int64_t steps = 0;
  std::vector<std::string> snapshot_names;
  std::vector<std::int64_t> snapshot_steps;
  Vec3 end_lengths = Vec3::Zero();
};
[[nodiscard]] StrainStagePath strain_stage_path(const StrainStage& s, const Vec3& start_lengths,
                                                double solid_volume, double dt);

// The sample of `sys` in stage `stage` of `plan`, strained at scale lambda (0 when relaxing and
// at a test's first sample): measure() plus the derived quantities of Sample. run_test() samples
// through this; so do importers of other engines' states.
[[nodiscard]] Sample make_sample(const System& sys, const TestPlan& plan, std::size_t stage,
                                 double lambda);

// Runs plan from cursor (default: its beginning). At the beginning the cell's strain reference
// is reset to the current lengths, so a test's strains are measured from its start state. Throws
// std::runtime_error with the test name and stage when a stage cannot proceed (e.g. a compression
// whose target is below the start). Returns true when the test completed, false when the observer
// asked to stop.
bool run_test(const TestPlan& plan, System& sys, const SamplingOptions& sampling,
              TestObserver& observer, Cursor cursor = {});

// The name of the snapshot of the state at volume fraction nu: "<prefix>_nu<nu with 3 decimals>"
// ("iso_nu0.700").
[[nodiscard]] std::string snapshot_name(const std::string& prefix, double nu);

// Sign of the projection of the deviator of a onto the deviator of the direction d (+1 when d is
// isotropic).
[[nodiscard]] double deviatoric_sign(const Mat3& a, const Vec3& d);

}  // namespace demcal::dem
