#pragma once
// Each subcommand of the demcal executable registers itself on the CLI11 application through one
// of these functions; main.cpp calls them all. Only cli/ parses command-line options.
#include <string>

#include <CLI/CLI.hpp>

namespace demcal::calibration {
struct CalibrationResult;
}  // namespace demcal::calibration

namespace demcal::cli {

// `demcal smoke`: a short DEM run (gas, isotropic compression, relaxation) that prints the
// measurements and the throughput: a quick check of the engine on a new machine.
void add_smoke_command(CLI::App& app);

// `demcal predict`: integrate the constitutive model along a strain path (material-point driver)
// and write the series the DEM records as CSV.
void add_predict_command(CLI::App& app);

// `demcal simulate CONFIG -o RUN.h5`: the DEM programme into HDF5 records.
void add_simulate_command(CLI::App& app);

// `demcal fit RUN.h5 -o PARAMS.toml`: calibrate the constitutive model on DEM records.
void add_fit_command(CLI::App& app);

// `demcal report RUN.h5 PARAMS.toml -o OUTDIR/`: figures and the HTML report page.
void add_report_command(CLI::App& app);

// `demcal run [CONFIG] -o OUTDIR/`: simulate, fit and report in one go.
void add_run_command(CLI::App& app);

// `demcal pack RUN.h5 -o OUT.h5`: a compact copy for sharing (start snapshots, compressed).
void add_pack_command(CLI::App& app);

// `demcal export lammps CONFIG -o DIR/`: LAMMPS input decks, data file, run.sh and manifest
// that run the programme of CONFIG (docs/scale-out.md).
void add_export_command(CLI::App& app);

// `demcal import lammps DIR/ -o RUN.h5`: the dumps of such a LAMMPS run, measured by demcal,
// as records in the standard schema.
void add_import_command(CLI::App& app);

// Prints every warning of a fit on stderr ("demcal: warning: fit: ...") and that they are kept in
// the parameter file at `params_path`; nothing when the fit has none.
void print_fit_warnings(const calibration::CalibrationResult& result,
                        const std::string& params_path);

}  // namespace demcal::cli
