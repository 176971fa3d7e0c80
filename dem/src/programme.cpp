#include "demcal/dem/programme.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

namespace demcal::dem {

namespace {

bool fail(std::string* error, const std::string& msg) {
  if (error) {
    *error = msg;
  }
  return false;
}

std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

StrainStage volumetric(const std::string& label, const Vec3& dir, double rate, double nu) {
  StrainStage s;
  s.label = label;
  s.direction = dir;
  s.measure = RateMeasure::kVolumetric;
  s.rate = rate;
  s.stop = StopKind::kVolumeFraction;
  s.target = nu;
  return s;
}

}  // namespace

bool ProgrammeOptions::is_valid(double nu_init, std::string* error) const {
  const auto& p = prepare;
  if (!(p.nu_0 > nu_init && p.nu_0 < 1.0)) {
    return fail(error, "prepare.nu_0 = " + num(p.nu_0) +
                           ": expected a value in (nu_init = " + num(nu_init) + ", 1)");
  }
  if (!p.volumetric_rate.is_set()) {
    return fail(error, "prepare.volumetric_rate must be > 0");
  }
  std::string e;
  if (!p.relax.is_valid(&e)) {
    return fail(error, "prepare." + e);
  }
  if (iso.enabled) {
    if (!(iso.nu_max > p.nu_0 && iso.nu_max < 1.0)) {
      return fail(error, "iso.nu_max = " + num(iso.nu_max) +
                             ": expected a value in (prepare.nu_0 = " + num(p.nu_0) + ", 1)");
    }
    if (!(iso.nu_min > 0.0 && iso.nu_min < iso.nu_max)) {
      return fail(error, "iso.nu_min = " + num(iso.nu_min) +
                             ": expected a value in (0, iso.nu_max = " + num(iso.nu_max) + ")");
    }
    if (!iso.volumetric_rate.is_set()) {
      return fail(error, "iso.volumetric_rate must be > 0");
    }
    std::set<std::string> names;
    for (double v : iso.snapshots) {
      if (!(v > iso.nu_min && v <= iso.nu_max)) {
        return fail(error, "iso.snapshots: " + num(v) + " is outside (iso.nu_min = " +
                               num(iso.nu_min) + ", iso.nu_max = " + num(iso.nu_max) + ")");
      }
      if (!names.insert(snapshot_name("iso", v)).second) {
        return fail(error, "iso.snapshots: " + num(v) +
                               " repeats another entry to 3 decimals (snapshot names use 3)");
      }
    }
  } else if (!iso.snapshots.empty() && !deviatoric.modes.empty()) {
    return fail(error, "deviatoric tests start from iso.snapshots, but iso.enabled = false");
  }
  if (uni.enabled) {
    if (!(uni.nu_max > p.nu_0 && uni.nu_max < 1.0)) {
      return fail(error, "uni.nu_max = " + num(uni.nu_max) +
                             ": expected a value in (prepare.nu_0 = " + num(p.nu_0) + ", 1)");
    }
    if (!uni.rate.is_set()) {
      return fail(error, "uni.rate must be > 0");
    }
  }
  for (const std::string& m : deviatoric.modes) {
    if (m != "d2" && m != "d3") {
      return fail(error, "deviatoric.modes: '" + m + "' is not a mode; expected \"d2\" or \"d3\"");
    }
  }
  if (!deviatoric.modes.empty()) {
    if (!(deviatoric.eps_dev > 0.0 && deviatoric.eps_dev <= 2.0)) {
      return fail(error, "deviatoric.eps_dev = " + num(deviatoric.eps_dev) + ": expected (0, 2]");
    }
    if (!deviatoric.deviatoric_rate.is_set()) {
      return fail(error, "deviatoric.deviatoric_rate must be > 0");
    }
    if (!deviatoric.relax.is_valid(&e)) {
      return fail(error, "deviatoric." + e);
    }
  }
  std::set<std::string> custom_names;
  for (const CustomTest& c : custom) {
    const std::string where = "custom test '" + c.name + "': ";
    if (c.name.empty() || c.name.find('/') != std::string::npos) {
      return fail(error, "custom test: name must be non-empty and contain no '/'");
    }
    if (!custom_names.insert(c.name).second) {
      return fail(error, where + "name used twice");
    }
    if (!c.direction.allFinite() || c.direction.isZero()) {
      return fail(error, where + "direction must be three finite numbers, not all zero");
    }
    if (!c.rate.is_set()) {
      return fail(error, where + "rate must be > 0");
    }
    if (!(c.target > 0.0)) {
      return fail(error, where + "target must be > 0");
    }
  }
  return true;
}

std::vector<TestPlan> build_programme(const ProgrammeOptions& o, double tc) {
  std::vector<TestPlan> plans;
  {
    TestPlan t{"prepare", "prepare", modes::iso(), "", {}};
    t.stages.push_back(volumetric("compress", modes::iso(), o.prepare.volumetric_rate.resolve(tc),
                                  o.prepare.nu_0));
    t.stages.push_back(o.prepare.relax);
    t.stages.push_back(SnapshotStage{"prepared"});
    plans.push_back(std::move(t));
  }
  if (o.iso.enabled) {
    TestPlan t{"iso", "iso", modes::iso(), "prepared", {}};
    const double rate = o.iso.volumetric_rate.resolve(tc);
    t.stages.push_back(volumetric("compress", modes::iso(), rate, o.iso.nu_max));
    StrainStage down = volumetric("decompress", -modes::iso(), rate, o.iso.nu_min);
    down.snapshot_at_nu = o.iso.snapshots;
    down.snapshot_prefix = "iso";
    t.stages.push_back(down);
    plans.push_back(std::move(t));
  }
  if (o.uni.enabled) {
    TestPlan t{"uni", "uni", modes::uni(), "prepared", {}};
    const double rate = o.uni.rate.resolve(tc);
    t.stages.push_back(volumetric("compress", modes::uni(), rate, o.uni.nu_max));
    t.stages.push_back(volumetric("decompress", -modes::uni(), rate, o.prepare.nu_0));
    plans.push_back(std::move(t));
  }
  if (o.iso.enabled) {
    std::vector<double> nus = o.iso.snapshots;
    std::sort(nus.begin(), nus.end());
    for (const std::string& mode : o.deviatoric.modes) {
      const Vec3 dir = mode == "d2" ? modes::d2() : modes::d3();
      for (double nu : nus) {
        TestPlan t{snapshot_name(mode, nu), mode, dir, snapshot_name("iso", nu), {}};
        t.stages.push_back(o.deviatoric.relax);
        StrainStage s;
        s.label = "shear";
        s.direction = dir;
        s.measure = RateMeasure::kDeviatoric;
        s.rate = o.deviatoric.deviatoric_rate.resolve(tc);
        s.stop = StopKind::kDeviatoricStrain;
        s.target = o.deviatoric.eps_dev;
        t.stages.push_back(s);
        plans.push_back(std::move(t));
      }
    }
  }
  for (const CustomTest& c : o.custom) {
    TestPlan t{c.name, "custom", c.direction, c.start, {}};
    if (c.relax_first) {
      t.stages.push_back(o.deviatoric.relax);
    }
    StrainStage s;
    s.label = "strain";
    s.direction = c.direction;
    s.measure = RateMeasure::kScale;
    s.rate = c.rate.resolve(tc);
    s.stop = c.stop;
    s.target = c.target;
    t.stages.push_back(s);
    t.stages.push_back(SnapshotStage{c.name + "_end"});
    plans.push_back(std::move(t));
  }
  return plans;
}

}  // namespace demcal::dem
