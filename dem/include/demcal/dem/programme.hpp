#pragma once
// The paper's programme of element tests (docs/config.md, the [prepare] to [deviatoric] sections)
// as test plans:
//
//   prepare   gas at nu_init -> isotropic compression to nu_0 -> relax   => snapshot "prepared"
//   iso       from "prepared": compress to nu_max, decompress to nu_min, snapshots "iso_nu<v>"
//             at each listed nu on the decompression branch
//   uni       from "prepared": uniaxial (0,0,1) compression to nu_max, decompression to nu_0
//   d2_nu<v>, d3_nu<v>
//             from "iso_nu<v>": relax, then the volume-conserving mode to eps_dev
//   custom    any diagonal direction from any snapshot
//
// Every test starts from a saved state, so tests are independent once their start exists and
// can run in any order or in parallel.
#include <string>
#include <vector>

#include "demcal/dem/protocol.hpp"

namespace demcal::dem {

// A rate given either in 1/time or as rate * t_c (t_c of the smallest pair); exactly one is > 0.
struct Rate {
  double per_time = 0.0;
  double times_tc = 0.0;
  [[nodiscard]] double resolve(double tc) const {
    return per_time > 0.0 ? per_time : times_tc / tc;
  }
  [[nodiscard]] bool is_set() const { return per_time > 0.0 || times_tc > 0.0; }
};

struct PrepareOptions {
  double nu_0 = 0.673;
  Rate volumetric_rate{20.0, 0.0};
  RelaxStage relax;
};

struct IsoOptions {
  bool enabled = true;
  double nu_max = 0.82;
  double nu_min = 0.64;
  Rate volumetric_rate{4.0, 0.0};
  std::vector<double> snapshots;  // on the decompression branch, each in (nu_min, nu_max)
};

struct UniOptions {
  bool enabled = true;
  double nu_max = 0.82;
  Rate rate{4.0, 0.0};  // |d eps_zz / dt| = |d eps_v / dt|
};

struct DeviatoricOptions {
  std::vector<std::string> modes{"d2", "d3"};  // each "d2" or "d3"
  double eps_dev = 0.3;
  Rate deviatoric_rate{4.0, 0.0};
  RelaxStage relax;
};

struct CustomTest {
  std::string name;
  std::string start = "prepared";  // a snapshot of another test
  Vec3 direction = Vec3::Zero();   // positive = compression
  Rate rate;                       // the scale lambda of -lambda * direction
  StopKind stop = StopKind::kStrain;
  double target = 0.0;
  bool relax_first = false;
};

struct ProgrammeOptions {
  PrepareOptions prepare;
  IsoOptions iso;
  UniOptions uni;
  DeviatoricOptions deviatoric;
  std::vector<CustomTest> custom;

  // Consistency of the whole programme; the error names the key ("iso.nu_max", ...).
  bool is_valid(double nu_init, std::string* error) const;
};

// The plans, in an order where every test comes after the test that makes its start state.
// tc: contact time of the smallest pair, for rates given as rate * t_c.
[[nodiscard]] std::vector<TestPlan> build_programme(const ProgrammeOptions& o, double tc);

}  // namespace demcal::dem
