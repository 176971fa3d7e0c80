#pragma once
// The element-test records: the one contract between the DEM side and the calibration side.
// A run holds tests; a test holds named time series (columns of equal length, each with a
// unit), attributes, and particle snapshots. Data from another DEM code converted into this
// model (and its HDF5 schema, docs/data-format.md) calibrates the same way.
//
// Plain standard-library types only, so that readers and writers in other modules need no
// Eigen or HDF5 headers.
#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "demcal/records/schema.hpp"

namespace demcal::records {

// Version of the HDF5 layout written by this build. Readers refuse other major versions.
inline constexpr int kSchemaVersion = 1;

struct Series {
  std::string name;
  std::string unit;  // "1" for dimensionless
  std::vector<double> values;
};

// Columns of equal length. Column order is the order of add_column().
class SeriesTable {
 public:
  // Adds an empty column; throws std::invalid_argument if the name exists or rows were added.
  void add_column(const std::string& name, const std::string& unit);
  // A standard column (schema.hpp) with its name and unit.
  void add_column(Column column);
  // Appends one row; values in column order; throws std::invalid_argument if the size differs
  // from the column count or the table has no columns.
  void append_row(const std::vector<double>& row);
  // Adds a complete column (reader side); throws std::invalid_argument if the name exists or its
  // length differs from existing columns.
  void add_series(Series s);

  [[nodiscard]] std::size_t rows() const;
  [[nodiscard]] const std::vector<Series>& columns() const { return columns_; }
  [[nodiscard]] bool has(const std::string& name) const;
  [[nodiscard]] bool has(Column column) const;
  // The column by name; throws std::out_of_range naming the missing column.
  [[nodiscard]] const Series& at(const std::string& name) const;
  [[nodiscard]] const Series& at(Column column) const;
  // Drops rows from index n on (used when resuming from a checkpoint); n >= rows() does nothing.
  void truncate(std::size_t n);

 private:
  std::vector<Series> columns_;
};

// Full particle state, enough to restart the engine bitwise (forces included: velocity Verlet
// starts each step from the forces of the previous one).
struct Snapshot {
  std::string name;
  double time = 0.0;
  std::int64_t step = 0;
  std::array<double, 3> lengths{};
  std::array<double, 3> reference_lengths{};
  std::vector<double> x, y, z, vx, vy, vz, fx, fy, fz, radius;
  // Density of the material (masses are density * 4/3 pi r^3).
  double density = 0.0;
  // A frictional run's rotational state: angular velocities and the torques of the last step
  // (each empty, or one value per particle, all six alike). Empty for a frictionless run.
  std::vector<double> wx, wy, wz, tx, ty, tz;
  // Its per-contact history (dem::SavedContactHistory): pair q is particles (contact_i[q],
  // contact_j[q]), i < j in list order, holding contact_history[q * history_width ..]. Empty
  // without pairs that hold some history.
  std::size_t history_width = 0;
  std::vector<std::uint32_t> contact_i, contact_j;
  std::vector<double> contact_history;
};

struct TestRecord {
  std::string name;  // e.g. "iso", "uni", "d2_nu0.700"
  // The test's mode; in the file its name (schema.hpp's kModes), which the reader maps back.
  Mode mode = Mode::kCustom;
  std::array<double, 3> direction{};  // strain-rate direction, positive = compression
  std::string start_state;            // name of the snapshot the test starts from ("" = gas)
  bool complete = false;
  std::map<std::string, double> numbers;       // dimensionless groups, rates, thresholds
  std::map<std::string, std::string> strings;  // stage list, warnings, free text
  SeriesTable series;
  std::vector<Snapshot> snapshots;  // states saved during and at the end of the test

  // Whether the test is of mode m (mode == m).
  [[nodiscard]] bool has_mode(Mode m) const { return mode == m; }
};

// The quasi-static thresholds of the run's config ([quasi_static], docs/config.md): samples with a
// larger inertial number or E_kin / E_el are not quasi-static (states with p* below min_p_star,
// unjammed, are not checked). Defaults as in docs/config.md.
struct QuasiStaticThresholds {
  double max_inertial_number = 1e-3;
  double max_kinetic_ratio = 1e-2;
  double min_p_star = 1e-5;
};

// What `demcal fit` and `demcal report` apply to records without thresholds (written before they
// were stored, or by another code): the fit's defaults of that time, I <= 1e-2, E_kin/E_el <= 1e-2.
inline constexpr double kMaxInertialNumberWithoutThresholds = 1e-2;
inline constexpr double kMaxKineticRatioWithoutThresholds = 1e-2;

// What describes the whole run, apart from its tests: assigning a RunRecord to a RunHeader copies
// exactly these (a run made of some of another run's tests starts from its header).
struct RunHeader {
  int schema_version = kSchemaVersion;
  std::string demcal_version;
  std::string config_text;  // the full config as given
  std::uint64_t seed = 0;
  std::string start_time, end_time;  // ISO 8601, UTC
  std::string host;
  std::map<std::string, double> parameters;  // material and particle parameters
  // The config's thresholds, the default of `demcal fit` and `demcal report`; absent in records
  // written before they were stored (and by codes that have none).
  std::optional<QuasiStaticThresholds> quasi_static;
};

struct RunRecord : RunHeader {
  std::vector<TestRecord> tests;
  // State of an interrupted test, for --resume: the test so far and the state to continue from.
  std::optional<TestRecord> checkpoint;

  // Test by name; nullptr when absent. The checkpoint is not searched.
  [[nodiscard]] const TestRecord* find_test(const std::string& name) const;
  // Snapshot by name among all tests, first match in test order; nullptr when absent. The
  // checkpoint's snapshots are not searched (use checkpoint->snapshots).
  [[nodiscard]] const Snapshot* find_snapshot(const std::string& name) const;
};

}  // namespace demcal::records
