#pragma once
// The code paths the fuzz targets drive, shared with the regression test that replays the corpus
// and every input a fuzzer once crashed on (regression_test.cpp) under the normal build.
//
// Each function returns normally when demcal accepts the input or refuses it with its documented
// one-line error (exit code 2 at the command line); any other exception escapes, and a crash is a
// crash: both are bugs the fuzzer reports. A refusal whose message is not one line of text (a
// line break or another control character in it) escapes as a std::logic_error too: the message
// reaches a terminal or a log, and the input chose part of it.
#include <cstddef>
#include <cstdint>
#include <string>

namespace demcal::fuzz {

// What happened to one input.
enum class Verdict { kAccepted, kRefused };

// Config text as `demcal simulate CONFIG` reads it: parse, validate every key, build the test
// plans. Refused means a cli::ConfigError; `message` (if given) receives its text.
Verdict config_input(const std::uint8_t* data, std::size_t size, std::string* message = nullptr);

// A records file as `demcal fit` and `demcal report` read it: the bytes are written to a temporary
// file and read with records::read_run. Refused means a records::ReadError. An accepted record
// must round-trip: records::write_run writes it to another file, which read_run reads back to
// the same record, every number bit for bit (or a std::logic_error escapes).
Verdict records_input(const std::uint8_t* data, std::size_t size, std::string* message = nullptr);

// A parameter file as `demcal predict PARAMS` (constitutive::ModelParameters::from_toml) and
// `demcal report RUN PARAMS` (report::parse_parameter_text) read it, named "fuzz_params.toml".
// Refused means a constitutive::ParameterError from from_toml. parse_parameter_text sets aside the
// tables the model does not know, so it may accept what from_toml refuses, but must accept all
// that from_toml accepts, with the same parameters; the to_toml() of what either read must read
// back to it exactly.
Verdict params_input(const std::uint8_t* data, std::size_t size, std::string* message = nullptr);

// A small record edited by the input, then what `demcal fit` and `demcal report` do with it, in
// process (fit_report_entry.cpp describes the edit script). The first byte picks the seed record
// (tests/fuzz/corpus/records/run.h5 or a synthetic run, synthetic.hpp), the calibration options
// and whether the record takes the way through a file:
//   file:   records::write_run, records::read_run (refused: records::ReadError; write_run's own
//           refusal of what its layout cannot hold also counts), calibration::Calibrate (refused:
//           calibration::DataError), the parameter file it writes (parameter_file_text) read back
//           with report::parse_parameter_text (must be accepted), report::write_report with those
//           parameters and that text (the defaults and no text when the fit refused; refused:
//           report::ReportError);
//   direct: the edited record straight into report::write_report (its own check of names).
// The report is SVG only, one gnuplot at a time, in a folder of its own that is removed after.
// Hostile names and strings try to create a marker file; the marker, any file outside that
// folder, a file in the report that its summary does not list, or a failed report that leaves
// its output or staging folder behind escapes as a std::logic_error. Refused: any stage refused;
// `message` gets the first refusal.
Verdict fit_report_input(const std::uint8_t* data, std::size_t size,
                         std::string* message = nullptr);

// Names for the [[custom]] tests of a small config, and what `demcal export lammps` does with
// it (lammps_entry.cpp describes the input): cli::parse_simulation_config and
// cli::build_test_plans (refused: cli::ConfigError), then every name the plans give a test or a
// snapshot, and every name the records of a run of them hold (`<test>.end`, `<test>.stage<k>.
// <label>`, `<test>.checkpoint` with checkpoints on), must pass records::name_problem (or a
// std::logic_error escapes: `demcal simulate` would run the test, then fail to write its
// records, and `demcal import lammps` likewise); then the deck writer itself
// (the export subcommand of cli/src/cmd_lammps.cpp) into a folder of its own, whose files must
// all have record-name file names, and nothing may appear outside it. The deck writer may
// refuse with cli::ConfigError or a one-line std::runtime_error (a stage target the start state
// cannot reach). Refused: either refusal.
Verdict lammps_names_input(const std::uint8_t* data, std::size_t size,
                           std::string* message = nullptr);

}  // namespace demcal::fuzz
