#pragma once
// Conversions between the DEM engine's state and samples and the records module's types: the
// standard series columns of a test (records/schema.hpp, docs/data-format.md) and particle
// snapshots.
#include <map>
#include <string>
#include <vector>

#include "demcal/dem/protocol.hpp"
#include "demcal/dem/system.hpp"
#include "demcal/records/record.hpp"
#include "demcal/run/sim_config.hpp"

namespace demcal::run {

// The current time, ISO 8601 UTC ("2026-12-13T22:00:00Z"), and this machine's host name.
std::string utc_now();
std::string host_name();

// The header of a run of `config`: version, config text, seed, start time, host and the
// material, contact model, particle and integration parameters (docs/data-format.md); no tests. The
// time step is the config's, resolved by parse_simulation_config() (std::logic_error if it is not >
// 0).
records::RunRecord run_header(const SimulationConfig& config);

// The contact model as the run's parameters "contact.*" (docs/data-format.md, "/parameters"):
// each law as the index of its name in its list, and the parameters of the laws chosen.
// run_header() writes them.
void store_contact_model(const dem::ContactModel& model, std::map<std::string, double>& parameters);
// The contact model of a run's parameters. Records without any "contact.*" parameter (written
// before the model was stored, or by another code) hold the frictionless linear model. Otherwise
// the four laws must be there, each the index of a name, with the parameters of the laws they
// choose; a missing one, another index or a value the model refuses (ContactModel::is_valid) is a
// std::runtime_error naming the parameter ("records parameter contact.rolling = 2: expected 0
// (none) or 1 (sds)").
dem::ContactModel load_contact_model(const std::map<std::string, double>& parameters);

// The dimensionless groups of a test as its numbers "groups.*".
void store_groups(const dem::DimensionlessGroups& g, std::map<std::string, double>& numbers);

// The record of a test before its first sample: name, mode, direction, start state, the stage
// labels ("stages") and the standard columns, empty; `frictional` (the run's
// SystemOptions::frictional()): the frictional columns after them.
records::TestRecord empty_record(const dem::TestPlan& plan, bool frictional = false);

// Adds the standard columns to an empty table: records::kStandardColumns, in its order.
void add_standard_columns(records::SeriesTable& table);
// Adds the frictional columns after them: records::kFrictionalColumns, in its order.
void add_frictional_columns(records::SeriesTable& table);
// One row for a sample: the standard columns, in the order of records::kStandardColumns, and with
// `frictional` the frictional ones after them (the columns of empty_record(plan, frictional)).
std::vector<double> standard_row(const dem::Sample& s, bool frictional = false);

// The state of the engine, with a frictional run's spins, torques and contact springs.
records::Snapshot to_snapshot(const std::string& name, const dem::System& sys);
// Continues bitwise from a snapshot (forces, torques and springs kept).
dem::System from_snapshot(const records::Snapshot& snap, const dem::SystemOptions& options);

// The cursor of an interrupted test, stored in the test's numbers under "cursor.*".
void store_cursor(const dem::Cursor& c, std::map<std::string, double>& numbers);
dem::Cursor load_cursor(const std::map<std::string, double>& numbers, const std::string& test);

}  // namespace demcal::run
