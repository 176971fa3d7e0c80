// lammps_names_input(): names for the [[custom]] tests of a small config, through the config
// reader and `demcal export lammps`.
//
// The input: a flags byte, then fields separated by NUL bytes, in pairs: the name of a custom
// test and its start ("" for none: the default, `prepared`), up to kMaxCustom pairs. Each field
// goes into the config as it is, between the double quotes of a TOML basic string: the fuzzer
// writes the escapes (\n, \u0024, \") itself, and a quote of its own ends the string early
// (the rest of the field is then TOML of its own, or a syntax error). Flags:
//   bits 0-1: replicas: none, seeds = [1, 2], seeds = [4, 9223372036854775807] (the longest
//             prefix "s<seed>."), seeds = [0];
//   bit 2:    [iso] with snapshots = [0.70] and a D2 test from it (`iso_nu0.700`, `d2_nu0.700`);
//             otherwise only [prepare] and the custom tests;
//   bit 3:    relax_first for every custom test;
//   bits 4-5: the stop condition of the custom tests: strain, eps_dev, nu (compressing), strain;
//   bit 6:    checkpoints (checkpoint_every_samples = 2: the records hold `<test>.checkpoint`).
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <set>
#include <stdexcept>
#include <streambuf>
#include <string>
#include <variant>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "demcal/dem/generate.hpp"
#include "demcal/dem/programme.hpp"
#include "demcal/dem/protocol.hpp"
#include "demcal/dem/system.hpp"
#include "demcal/records/names.hpp"
#include "demcal/run/config_error.hpp"
#include "demcal/run/sim_config.hpp"
#include "entry_points.hpp"
#include "fuzz_util.hpp"

namespace demcal::fuzz {

namespace {

namespace fs = std::filesystem;

constexpr std::size_t kMaxCustom = 6;
constexpr const char* kSource = "fuzz_lammps.toml";
// Inputs whose programme takes more steps than this (the deck writer walks every step of every
// strain stage's box path) or more particles than kMaxParticles are only read, not exported.
// Stages beyond about kUnrepresentableSteps steps are exported all the same: dem's cap on the steps
// of a stage (twice this, in std::int64_t) does not hold them.
constexpr double kMaxSteps = 2e6;
constexpr double kUnrepresentableSteps = 4e18;
constexpr std::size_t kMaxParticles = 512;

std::string config_text(std::uint8_t flags, const std::vector<std::string>& fields) {
  static constexpr std::array<const char*, 4> kSeeds = {
      "seed = 5\n", "seeds = [1, 2]\n", "seeds = [4, 9223372036854775807]\n", "seeds = [0]\n"};
  std::string t =
      std::string("[particles]\ncount = 64\nwidth_ratio = 1.2\n") + kSeeds[flags & 3] +
      "[sampling]\nevery_steps = 2500\ncheckpoint_every_samples = " + (flags & 64 ? "2" : "0") +
      "\n"
      "[prepare]\nvolumetric_rate_tc = 2e-3\nrelax_tolerance = 1e-3\n"
      "relax_max_steps = 1000\n"
      "[uni]\nenabled = false\n";
  if (flags & 4) {
    t += "[iso]\nnu_max = 0.74\nnu_min = 0.66\nvolumetric_rate_tc = 2e-3\nsnapshots = [0.70]\n"
         "[deviatoric]\nmodes = [\"d2\"]\neps_dev = 0.05\ndeviatoric_rate_tc = 2e-3\n"
         "relax_max_steps = 1000\n";
  } else {
    t += "[iso]\nenabled = false\n";
  }
  const int stop = (flags >> 4) & 3;
  for (std::size_t i = 0; i + 1 <= fields.size() && i / 2 < kMaxCustom; i += 2) {
    t += "[[custom]]\nname = \"" + fields[i] + "\"\n";
    if (i + 1 < fields.size() && !fields[i + 1].empty()) t += "start = \"" + fields[i + 1] + "\"\n";
    if (stop == 2)
      t += "direction = [1, 1, 1]\nrate_tc = 2e-3\nnu = 0.68\n";
    else
      t += std::string("direction = [1, -1, 0]\nrate_tc = 1e-3\n") +
           (stop == 1 ? "eps_dev = 1e-3\n" : "strain = 1e-3\n");
    if (flags & 8) t += "relax_first = true\n";
  }
  return t;
}

// Every name the plans give a test or a snapshot, and every name that a run of them stores in
// its records (test_execution.cpp, the import of cmd_lammps.cpp), is a record name: the config
// reader must have refused any config that makes another.
void check_plan_names(const run::SimulationConfig& config,
                      const std::vector<dem::TestPlan>& plans) {
  auto need = [](const std::string& what, const std::string& name) {
    const std::string why = records::name_problem(name);
    if (!why.empty())
      throw std::logic_error("the config reader accepted a programme with " + what + " '" +
                             detail::shown(name) + "', which " + why);
  };
  for (const dem::TestPlan& p : plans) {
    need("test name", p.name);
    if (!p.start.empty()) need("the start of test '" + p.name + "'", p.start);
    for (std::size_t k = 0; k < p.stages.size(); ++k) {
      const dem::Stage& st = p.stages[k];
      if (const auto* snap = std::get_if<dem::SnapshotStage>(&st)) {
        need("snapshot", snap->name);
        continue;
      }
      if (const auto* s = std::get_if<dem::StrainStage>(&st))
        for (const double nu : s->snapshot_at_nu)
          need("snapshot", dem::snapshot_name(s->snapshot_prefix, nu));
      const bool named_next =
          k + 1 < p.stages.size() && std::holds_alternative<dem::SnapshotStage>(p.stages[k + 1]);
      if (!named_next)
        need("the stage-end snapshot",
             p.name + ".stage" + std::to_string(k + 1) + "." + dem::stage_label(st));
    }
    need("the end snapshot", p.name + ".end");
    if (config.sampling.checkpoint_every_samples > 0)
      need("the checkpoint snapshot", p.name + ".checkpoint");
  }
}

// About how many steps the deck writer walks (dem::strain_stage_path, per strain stage: the
// strain it needs over lambda dt, a volume fraction counted as a strain of 7, ln(1/0.001)).
double estimated_steps(const run::SimulationConfig& config,
                       const std::vector<dem::TestPlan>& plans) {
  double dt = 0.0;
  try {
    const dem::Gas gas = dem::random_gas(config.gas);
    dt = dem::System(gas.particles, gas.cell, config.system).dt();
  } catch (const std::exception&) {
    return 0.0;  // the deck writer meets the same error first
  }
  double steps = 0.0;
  for (const dem::TestPlan& p : plans) {
    for (const dem::Stage& st : p.stages) {
      const auto* s = std::get_if<dem::StrainStage>(&st);
      if (s == nullptr) continue;
      const double needed = s->stop == dem::StopKind::kVolumeFraction
                                ? 7.0 / std::abs(s->direction.sum())
                            : s->stop == dem::StopKind::kDeviatoricStrain
                                ? s->target / dem::deviatoric_invariant_diagonal(s->direction)
                                : s->target;
      steps += needed / (s->scale() * dt);
    }
  }
  return std::isnan(steps) ? std::numeric_limits<double>::infinity() : steps;
}

// Discards what the deck writer prints.
class NullBuffer : public std::streambuf {
 protected:
  int overflow(int c) override { return c; }
};

class SilentCout {
 public:
  SilentCout() : old_(std::cout.rdbuf(&null_)) {}
  ~SilentCout() { std::cout.rdbuf(old_); }
  SilentCout(const SilentCout&) = delete;
  SilentCout& operator=(const SilentCout&) = delete;

 private:
  NullBuffer null_;
  std::streambuf* old_;
};

// `demcal export lammps CONFIG -o OUT`, through the subcommand's own registration. Returns the
// refusal ("" when the export was written).
std::string export_lammps(const fs::path& config, const fs::path& out) {
  CLI::App app("demcal");
  cli::add_export_command(app);
  const std::string c = config.string(), o = out.string();
  const std::array<const char*, 6> argv = {"demcal",  "export", "lammps",
                                           c.c_str(), "-o",     o.c_str()};
  const SilentCout silent;
  try {
    app.parse(static_cast<int>(argv.size()), argv.data());
  } catch (const CLI::Error& e) {
    throw std::logic_error(std::string("the export's command line was refused: ") + e.what());
  } catch (const run::ConfigError& e) {
    return e.what();
  } catch (const std::runtime_error& e) {
    return e.what();  // e.g. a stage whose target the start state cannot reach
  }
  return "";
}

// The files of a written export, after run.sh ran: exactly these, with record-name file names.
void check_export(const fs::path& out, const std::vector<dem::TestPlan>& plans) {
  std::set<std::string> expected = {"config.toml",   "gas.data", "model.lammps",
                                    "manifest.toml", "run.sh",   "lammps-host.txt"};
  for (const dem::TestPlan& p : plans) expected.insert("in." + p.name + ".lammps");
  for (const std::string& name : detail::entries(out)) {
    if (!expected.count(name))
      throw std::logic_error("the export (and its run.sh) made a file '" + detail::shown(name) +
                             "' that it does not name");
    const std::string why = records::name_problem(name, 255);
    if (!why.empty())
      throw std::logic_error("the export wrote a file '" + detail::shown(name) + "', which " + why);
  }
}

}  // namespace

Verdict lammps_names_input(const std::uint8_t* data, std::size_t size, std::string* message) {
  const std::uint8_t flags = size > 0 ? data[0] : 0;
  std::vector<std::string> fields;
  if (size > 1) {
    fields.emplace_back();
    for (std::size_t i = 1; i < size && fields.size() <= 2 * kMaxCustom; ++i) {
      if (data[i] == 0)
        fields.emplace_back();
      else
        fields.back() += static_cast<char>(data[i]);
    }
  }
  const std::string text = config_text(flags, fields);

  run::SimulationConfig config;
  std::vector<dem::TestPlan> plans;
  try {
    config = run::parse_simulation_config(text, kSource);
    plans = run::build_test_plans(config);
  } catch (const run::ConfigError& e) {
    return detail::refuse("config", e.what(), message);
  }
  check_plan_names(config, plans);
  const double steps = estimated_steps(config, plans);
  if (config.gas.count > kMaxParticles || (steps > kMaxSteps && steps < kUnrepresentableSteps))
    return Verdict::kAccepted;

  detail::clear_marker();
  const detail::InputDir input("lammps_names");
  const fs::path& dir = input.path();
  const fs::path config_path = dir / "config.toml";
  std::ofstream(config_path, std::ios::binary) << text;
  const fs::path out = dir / "export";
  const std::string refused = export_lammps(config_path, out);
  if (refused.empty()) {
    // run.sh with a LAMMPS that does nothing: the shell sees every name the script holds.
    const std::string run =
        "cd '" + out.string() + "' && LMP=true MPIRUN= sh ./run.sh >/dev/null 2>&1";
    const int status = std::system(run.c_str());
    if (status != 0)
      throw std::logic_error("the export's run.sh fails with LMP=true (status " +
                             std::to_string(status) + ")");
    check_export(out, plans);
  }
  detail::check_marker("export lammps");
  const std::set<std::string> outside = detail::leftovers(dir);
  std::set<std::string> in_dir = detail::entries(dir);
  in_dir.erase("config.toml");
  in_dir.erase("export");
  if (!outside.empty() || !in_dir.empty())
    throw std::logic_error("export lammps wrote outside its folder: '" +
                           detail::shown(outside.empty() ? *in_dir.begin() : *outside.begin()) +
                           "'");
  if (!refused.empty()) return detail::refuse("export lammps", refused, message);
  return Verdict::kAccepted;
}

}  // namespace demcal::fuzz
