// demcal: calibrate continuum models of granular materials from DEM element tests.
#include <exception>
#include <iostream>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "demcal/version.hpp"
#include "simulate.hpp"
#include "toml_reader.hpp"

int main(int argc, char** argv) {
  CLI::App app{"demcal: calibrate continuum models of granular materials from DEM element tests"};
  app.set_version_flag("--version", std::string("demcal ") + demcal::kVersion);
  app.require_subcommand(1);

  demcal::cli::add_smoke_command(app);
  demcal::cli::add_predict_command(app);
  demcal::cli::add_simulate_command(app);
  demcal::cli::add_fit_command(app);
  demcal::cli::add_report_command(app);
  demcal::cli::add_run_command(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {
    // A subcommand finished with a non-zero status after reporting its own messages.
    return e.get_exit_code();
  } catch (const CLI::ParseError& e) {
    // CLI11 uses exit code 0 for --help and --version; usage errors get 2.
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  } catch (const demcal::cli::ConfigError& e) {
    // Usage and config errors: the message names the file, line and key.
    std::cerr << "demcal: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "demcal: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
