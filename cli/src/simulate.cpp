#include "simulate.hpp"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>

#include "commands.hpp"
#include "demcal/common/memory.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/run/checkpoint_store.hpp"
#include "demcal/run/config_error.hpp"
#include "demcal/run/mpi_executor.hpp"
#include "demcal/run/mpi_world.hpp"
#include "demcal/run/progress.hpp"
#include "demcal/run/record_convert.hpp"
#include "demcal/run/scheduler.hpp"
#include "demcal/run/stop_signal.hpp"
#include "demcal/run/test_execution.hpp"
#include "embedded_configs.hpp"
#include "fit_options.hpp"
#include "memory_estimate.hpp"
#include "option_parsing.hpp"
#include "output_lock.hpp"

namespace demcal::cli {

namespace {

using Clock = std::chrono::steady_clock;
namespace mpi = run::mpi;

// What the run starts from, set up by rank 0 before any test runs: the store (with the tests a
// resumed run completed) and the interrupted tests to continue.
struct Setup {
  std::optional<run::RunStore> store;
  std::map<std::string, records::TestRecord> partial;
  std::size_t kept = 0;
};

// Checks the memory and the output, and opens the store: a new run, or the run in the output
// to resume (same config). Throws ConfigError and records::ReadError for bad input.
void open_store(const run::SimulationConfig& config, const SimulateOptions& options,
                const std::vector<dem::TestPlan>& plans, const MemoryEstimate& memory,
                Setup& setup) {
  namespace fs = std::filesystem;
  check_simulation_memory(memory, config.source, options.force);
  const bool exists = fs::exists(options.output);
  if (exists && !options.resume && !options.overwrite) {
    throw run::ConfigError(
        options.output + " exists; use --resume to continue that run or --overwrite to replace it");
  }
  run::ResumedRun resumed;
  if (options.resume && exists) {
    resumed = run::split_resumed(
        records::read_run(options.output, record_read_options(options.max_memory)));
    if (resumed.header.config_text != config.text) {
      throw run::ConfigError(options.output + " was made with a different config than " +
                             config.source + "; resume needs the same config (or use --overwrite)");
    }
    resumed.header.quasi_static = config.quasi_static;  // also when the records predate it
  } else {
    resumed.header = run::run_header(config);
  }
  resumed.header.end_time.clear();
  std::vector<std::string> order;
  for (const auto& p : plans) {
    order.push_back(p.name);
  }
  setup.store.emplace(std::move(resumed.header), order, options.output);
  for (const auto& p : plans) {
    setup.kept += resumed.done.count(p.name);
  }
  for (auto& [name, test] : resumed.done) {
    setup.store->preload_done(std::move(test));
  }
  setup.partial = std::move(resumed.partial);
  setup.store->flush();  // fail early on an unwritable output path
}

std::vector<run::ScheduledTest> scheduled(const std::vector<dem::TestPlan>& plans) {
  std::vector<run::ScheduledTest> tests;
  for (const auto& p : plans) {
    tests.push_back({p.name, p.start});
  }
  return tests;
}

// A rank other than 0: serve jobs on each slot until rank 0 says stop; returns the run's exit code.
int serve_remote(const run::SimulationConfig& config, const SimulateOptions& options) {
  const int status = mpi::broadcast(0);  // rank 0's setup: -1 proceed, else its exit code
  if (status >= 0) {
    return status;
  }
  const std::vector<dem::TestPlan> plans = run::build_test_plans(config);
  const run::SlotLayout layout{mpi::all_gather(run::slots_of_this_rank(options.threads))};
  run::Printer printer(options.quiet);
  run::clear_stop();
  {
    const run::SignalScope signals;
    run::serve_slots(layout, plans.size(),
                     [&](std::size_t i, const run::TestJob& job, run::CheckpointSink& sink) {
                       return run::execute_test(plans[i], job, sink, printer, config,
                                                options.progress_seconds);
                     });
  }
  return mpi::broadcast(0);  // rank 0's exit code
}

// Rank 0's setup (memory check, output lock, store), its outcome broadcast to the other ranks
// (-1: go on; else the exit code: 2 for bad input, 1 otherwise). False for a dry run, which
// prints the plan and its memory estimate instead.
bool prepare(const run::SimulationConfig& config, const SimulateOptions& options,
             const std::vector<dem::TestPlan>& plans, Setup& setup,
             std::optional<OutputLock>& output_lock) {
  try {
    const MemoryEstimate memory =
        estimate_simulation_memory(config, plans, run::slots_of_this_rank(options.threads));
    if (options.dry_run) {
      run::print_plan(plans, config, config.system.dt);
      std::printf("memory about %s (%s)\n", common::format_bytes(memory.bytes).c_str(),
                  memory.breakdown.c_str());
      (void)mpi::broadcast(0);
      return false;
    }
    output_lock.emplace(options.output);
    open_store(config, options, plans, memory, setup);
  } catch (const run::ConfigError&) {
    (void)mpi::broadcast(2);
    throw;
  } catch (const records::ReadError&) {
    (void)mpi::broadcast(2);
    throw;
  } catch (...) {
    (void)mpi::broadcast(1);
    throw;
  }
  (void)mpi::broadcast(-1);
  return true;
}

// The first line of a run: tests, particles, time step, ranks and slots, tests kept, output.
std::string banner(const run::SimulationConfig& config, std::size_t tests,
                   const run::SlotLayout& layout, std::size_t kept, const std::string& output) {
  const double tc = run::contact_time(config);
  const double dt = config.system.dt;  // resolved by run::parse_simulation_config (default t_c/50)
  char buf[256];
  std::snprintf(buf, sizeof buf, "demcal simulate: %zu tests, N = %zu, dt = %.4g (t_c/%.1f)", tests,
                config.gas.count, dt, tc / dt);
  std::string line = buf;
  if (mpi::size() > 1) {
    line += ", " + std::to_string(mpi::size()) + " MPI ranks with " +
            std::to_string(layout.total()) + " test slots";
  }
  if (kept > 0) {
    line += ", " + std::to_string(kept) + " already complete";
  }
  return line + " -> " + output;
}

// Runs the programme with the store on this process (the serial run, or rank 0 under MPI).
int run_root(const run::SimulationConfig& config, const SimulateOptions& options) {
  const auto t_start = Clock::now();
  run::Printer printer(options.quiet);
  const std::vector<dem::TestPlan> plans = run::build_test_plans(config);
  Setup setup;
  std::optional<OutputLock> output_lock;
  if (!prepare(config, options, plans, setup, output_lock)) {
    return 0;
  }
  run::RunStore& store = *setup.store;
  const run::SlotLayout layout{mpi::all_gather(run::slots_of_this_rank(options.threads))};
  printer.always(banner(config, plans.size(), layout, setup.kept, options.output));

  const std::vector<run::ScheduledTest> tests = scheduled(plans);
  run::Scheduler scheduler(tests, store, std::move(setup.partial));
  std::vector<run::Executor> slots(
      static_cast<std::size_t>(layout.slots[0]), [&](std::size_t i, const run::TestJob& job) {
        return run::execute_test(plans[i], job, store, printer, config, options.progress_seconds);
      });
  for (const auto& [g, r] : layout.remote_slots()) {
    slots.push_back(run::remote_executor(g, r, store));
  }
  run::clear_stop();
  // The testing aid counts the checkpoints of the whole run, from every rank.
  int checkpoints_left = options.stop_after_checkpoints;
  store.on_checkpoint([&checkpoints_left] {
    if (checkpoints_left > 0 && --checkpoints_left == 0) {
      run::request_stop();
    }
  });
  {
    const run::SignalScope signals;
    run::HaltRelay relay(layout);
    scheduler.run(slots);
    relay.close();
  }
  store.finish(run::utc_now());

  const double wall = std::chrono::duration<double>(Clock::now() - t_start).count();
  printer.always(
      run::summary_text(tests, scheduler.states(), scheduler.outcomes(), wall, options.output));
  const run::EndReport end =
      run::end_report(run::run_end(scheduler.states(), run::stop_requested()), scheduler.states(),
                      scheduler.outcomes(), options.output, options.resume_hint, kExitInterrupted);
  std::cerr << end.message;
  return mpi::broadcast(end.code);
}

}  // namespace

int run_simulation(const run::SimulationConfig& config, const SimulateOptions& options) {
  if (mpi::size() > 1 && mpi::rank() != 0) {
    return serve_remote(config, options);
  }
  return run_root(config, options);
}

void add_simulate_command(CLI::App& app) {
  auto opts = std::make_shared<SimulateOptions>();
  auto config = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "simulate",
      "Run the DEM programme of CONFIG (default: the embedded examples/quick.toml) "
      "into the records file");
  cmd->add_option("config", *config, "simulation config (TOML); see docs/config.md");
  auto* out = cmd->add_option("-o,--output", opts->output, "records file (HDF5)");
  cmd->add_flag("--dry-run", opts->dry_run,
                "validate the config, print the tests and their estimated steps, run nothing");
  cmd->add_option("--threads", opts->threads, "tests run at once (0: all hardware threads)")
      ->check(CLI::Range(0, 1024));
  cmd->add_flag("--resume", opts->resume, "continue the run in OUTPUT from its checkpoints");
  cmd->add_flag("--overwrite", opts->overwrite, "replace an existing OUTPUT");
  cmd->add_option("--max-memory", opts->max_memory, kMaxMemoryHelp);
  cmd->add_flag("--force", opts->force,
                "run even when the memory estimate exceeds the free memory");
  cmd->add_flag("-q,--quiet", opts->quiet, "no progress lines");
  cmd->add_option("--progress-seconds", opts->progress_seconds, "seconds between progress lines")
      ->check(CLI::Range(0.0, 86400.0));
  cmd->add_option("--stop-after-checkpoints", opts->stop_after_checkpoints,
                  "testing aid: act as if interrupted after N checkpoints")
      ->group("Testing");
  cmd->callback([opts, config, out] {
    if (!opts->dry_run && out->count() == 0) {
      throw CLI::ValidationError("--output", "the records file is required (or use --dry-run)");
    }
    opts->resume_hint = mpi::launch_prefix() + "demcal simulate " +
                        (config->empty() ? "" : *config + " ") + "-o " + opts->output + " --resume";
    const run::SimulationConfig c = load_config_or_quick(*config);
    // simulate does not fit, but a [fit] that `demcal run` would refuse is refused here too.
    static_cast<void>(config_fit(c));
    const int code = run_simulation(c, *opts);
    if (code != 0) {
      throw CLI::RuntimeError(code);
    }
  });
}

}  // namespace demcal::cli
