// demcal: calibrate continuum models of granular materials from DEM element tests.
#include <cstdio>
#include <exception>
#include <iostream>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "demcal/constitutive/parameters.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/run/config_error.hpp"
#include "demcal/run/mpi_world.hpp"
#include "demcal/version.hpp"
#include "simulate.hpp"

namespace {

// The command line: parses, runs the subcommand and maps its errors to exit codes
// (docs/troubleshooting.md).
int run_demcal(int argc, char** argv) {
  // MPI only when a launcher (mpirun, srun) started this process; see demcal/run/mpi_world.hpp.
  const demcal::run::mpi::Session mpi_session(argc, argv);
  // Input errors are the same on every rank (the same config and files): rank 0 reports them.
  const bool report_input_errors = demcal::run::mpi::rank() == 0;
  CLI::App app{"demcal: calibrate continuum models of granular materials from DEM element tests"};
  app.set_version_flag("--version", std::string("demcal ") + demcal::kVersion);
  app.require_subcommand(1);

  demcal::cli::add_smoke_command(app);
  demcal::cli::add_predict_command(app);
  demcal::cli::add_simulate_command(app);
  demcal::cli::add_fit_command(app);
  demcal::cli::add_report_command(app);
  demcal::cli::add_run_command(app);
  demcal::cli::add_pack_command(app);
  demcal::cli::add_export_command(app);
  demcal::cli::add_import_command(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {
    // A subcommand finished with a non-zero status after reporting its own messages.
    return e.get_exit_code();
  } catch (const CLI::ParseError& e) {
    // CLI11 uses exit code 0 for --help and --version; usage errors get 2.
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  } catch (const demcal::run::ConfigError& e) {
    // Usage, config and input-file errors (exit code 2, docs/troubleshooting.md): the message
    // names the option, or the file, line and key.
    if (report_input_errors) {
      std::cerr << "demcal: error: " << e.what() << "\n";
    }
    return 2;
  } catch (const demcal::records::ReadError& e) {
    if (report_input_errors) {
      std::cerr << "demcal: error: " << e.what() << "\n";
    }
    return 2;
  } catch (const demcal::constitutive::ParameterError& e) {
    if (report_input_errors) {
      std::cerr << "demcal: error: " << e.what() << "\n";
    }
    return 2;
  } catch (const std::exception& e) {
    // The work failed after it started: a test, the calibration, an output, gnuplot.
    std::cerr << "demcal: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace

// What escapes run_demcal (MPI start-up, the set-up of the command line) is reported as an error
// of the work, never as a crash.
int main(int argc, char** argv) {
  try {
    return run_demcal(argc, argv);
  } catch (const std::exception& e) {
    std::fputs("demcal: error: ", stderr);
    std::fputs(e.what(), stderr);
    std::fputs("\n", stderr);
  } catch (...) {
    std::fputs("demcal: error: unknown exception\n", stderr);
  }
  return 1;
}
