#pragma once
// The records schema as types: the test modes, the standard series columns and the frictional
// ones, each in one table. Writers and readers of records name a mode or a column by its enumerator
// (Mode::kIso, Column::kPStar), so renaming one in code fails to compile rather than at run time;
// the strings of the tables are the bytes in the files (docs/data-format.md, whose mode list and
// column tables tests/records/schema_test.cpp and tests/run/contact_config_test.cpp check against
// them).
//
// The strings are the schema of version kSchemaVersion (record.hpp): changing one changes the
// file format.
#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace demcal::records {

// ---------------------------------------------------------------------------------------------
// Test modes

// The mode of a test, in programme order (docs/data-format.md, "Modes").
enum class Mode { kPrepare, kIso, kUni, kD2, kD3, kCustom };

struct ModeName {
  Mode mode;
  std::string_view name;  // the attribute `mode` of a test in the file
};

// The one name table of the modes, in the order of the enum.
inline constexpr std::array<ModeName, 6> kModes = {{
    {Mode::kPrepare, "prepare"},
    {Mode::kIso, "iso"},
    {Mode::kUni, "uni"},
    {Mode::kD2, "d2"},
    {Mode::kD3, "d3"},
    {Mode::kCustom, "custom"},
}};

[[nodiscard]] constexpr std::string_view to_string(Mode mode) {
  return kModes[static_cast<std::size_t>(mode)].name;
}

// The mode named `name` (case counts: "D2" is none), or nullopt.
[[nodiscard]] std::optional<Mode> find_mode(std::string_view name);
[[nodiscard]] bool is_mode(std::string_view name);
// "" when `name` names a mode, else "mode '<name>' is not one of prepare, iso, ... or custom"
// (the name quoted with common::printable()).
[[nodiscard]] std::string mode_problem(std::string_view name);
// The mode named `name`; throws std::invalid_argument(mode_problem(name)) for any other string.
[[nodiscard]] Mode parse_mode(std::string_view name);
// "prepare, iso, uni, d2, d3 or custom", for messages.
[[nodiscard]] std::string mode_list();

// ---------------------------------------------------------------------------------------------
// Standard series columns

// The columns `demcal simulate` and `demcal import lammps` write for every test, in file order
// (docs/data-format.md, "Standard series columns"; definitions in docs/theory.md, "DEM
// measurements"). A file of another code may hold other columns and lack some of these.
enum class Column {
  kTime,
  kStep,
  kStage,
  kNu,
  kLx,
  kLy,
  kLz,
  kEpsXx,
  kEpsYy,
  kEpsZz,
  kEpsV,
  kEpsDev,
  kSigmaCXx,
  kSigmaCYy,
  kSigmaCZz,
  kSigmaCXy,
  kSigmaCYz,
  kSigmaCZx,
  kSigmaKXx,
  kSigmaKYy,
  kSigmaKZz,
  kSigmaKXy,
  kSigmaKYz,
  kSigmaKZx,
  kFXx,
  kFYy,
  kFZz,
  kFXy,
  kFYz,
  kFZx,
  kP,
  kPStar,
  kSigmaDev,
  kS,
  kSSigned,
  kContacts,
  kCoordination,
  kN4,
  kM4,
  kCStar,
  kPhiR,
  kC,
  kPhiRRecursive,
  kFTrace,
  kFDev,
  kFRatio,
  kFSigned,
  kEKin,
  kEEl,
  kOverlapMean,
  kOverlapMax,
  kStrainRate,
  kInertialNumber,
  kKineticRatio,
  // The frictional columns (kFrictionalColumns below), after the standard ones.
  kSlidingFraction,
  kERot,
  kSigmaAYz,
  kSigmaAZx,
  kSigmaAXy,
};

struct ColumnSpec {
  Column column;
  std::string_view name;     // the dataset name under /tests/<test>/series
  std::string_view unit;     // its attribute `unit` ("1": dimensionless), SI for SI configs
  std::string_view meaning;  // one line, for docs/data-format.md
};

// The one table of the standard columns: every enumerator once, in the order of the enum, which
// is the order of the columns in the file.
inline constexpr std::array<ColumnSpec, 54> kStandardColumns = {{
    {Column::kTime, "time", "s", "simulated time"},
    {Column::kStep, "step", "1", "time step count"},
    {Column::kStage, "stage", "1",
     "0-based index of the test's stage (e.g. iso: 0 compress, 1 decompress; d2/d3: 0 relax, 1 "
     "shear)"},
    {Column::kNu, "nu", "1", "volume fraction"},
    {Column::kLx, "L_x", "m", "box length along x"},
    {Column::kLy, "L_y", "m", "box length along y"},
    {Column::kLz, "L_z", "m", "box length along z"},
    {Column::kEpsXx, "eps_xx", "1",
     "log strain ln(L_x/L_ref) from the test's start, extension positive"},
    {Column::kEpsYy, "eps_yy", "1",
     "log strain ln(L_y/L_ref) from the test's start, extension positive"},
    {Column::kEpsZz, "eps_zz", "1",
     "log strain ln(L_z/L_ref) from the test's start, extension positive"},
    {Column::kEpsV, "eps_v", "1", "ln(V/V_ref), negative in compression"},
    {Column::kEpsDev, "eps_dev", "1", "deviatoric strain, eq. 7"},
    {Column::kSigmaCXx, "sigma_c_xx", "Pa", "contact stress xx, compression positive"},
    {Column::kSigmaCYy, "sigma_c_yy", "Pa", "contact stress yy, compression positive"},
    {Column::kSigmaCZz, "sigma_c_zz", "Pa", "contact stress zz, compression positive"},
    {Column::kSigmaCXy, "sigma_c_xy", "Pa", "contact stress xy, compression positive"},
    {Column::kSigmaCYz, "sigma_c_yz", "Pa", "contact stress yz, compression positive"},
    {Column::kSigmaCZx, "sigma_c_zx", "Pa", "contact stress zx, compression positive"},
    {Column::kSigmaKXx, "sigma_k_xx", "Pa", "kinetic stress xx, (1/V) sum m v v"},
    {Column::kSigmaKYy, "sigma_k_yy", "Pa", "kinetic stress yy, (1/V) sum m v v"},
    {Column::kSigmaKZz, "sigma_k_zz", "Pa", "kinetic stress zz, (1/V) sum m v v"},
    {Column::kSigmaKXy, "sigma_k_xy", "Pa", "kinetic stress xy, (1/V) sum m v v"},
    {Column::kSigmaKYz, "sigma_k_yz", "Pa", "kinetic stress yz, (1/V) sum m v v"},
    {Column::kSigmaKZx, "sigma_k_zx", "Pa", "kinetic stress zx, (1/V) sum m v v"},
    {Column::kFXx, "F_xx", "1", "fabric tensor xx, (1/V) sum_p V_p sum_c n n"},
    {Column::kFYy, "F_yy", "1", "fabric tensor yy, (1/V) sum_p V_p sum_c n n"},
    {Column::kFZz, "F_zz", "1", "fabric tensor zz, (1/V) sum_p V_p sum_c n n"},
    {Column::kFXy, "F_xy", "1", "fabric tensor xy, (1/V) sum_p V_p sum_c n n"},
    {Column::kFYz, "F_yz", "1", "fabric tensor yz, (1/V) sum_p V_p sum_c n n"},
    {Column::kFZx, "F_zx", "1", "fabric tensor zx, (1/V) sum_p V_p sum_c n n"},
    {Column::kP, "P", "Pa", "tr(sigma)/3, total stress"},
    {Column::kPStar, "p_star", "1", "2<r>/(3k) tr(sigma), eq. 3"},
    {Column::kSigmaDev, "sigma_dev", "Pa", "sqrt(3 J2) of sigma, eq. 6"},
    {Column::kS, "s", "1", "sigma_dev / P (0 when P <= 0)"},
    {Column::kSSigned, "s_signed", "1", "s with the sign of dev(sigma) : dev(direction)"},
    {Column::kContacts, "contacts", "1", "number of contacts"},
    {Column::kCoordination, "coordination", "1", "M/N"},
    {Column::kN4, "N4", "1", "particles with >= 4 contacts"},
    {Column::kM4, "M4", "1", "contacts of the particles with >= 4 contacts"},
    {Column::kCStar, "C_star", "1", "M4/N4"},
    {Column::kPhiR, "phi_r", "1", "(N - N4)/N, single pass"},
    {Column::kC, "C", "1", "M4/N"},
    {Column::kPhiRRecursive, "phi_r_recursive", "1", "rattler fraction after recursive removal"},
    {Column::kFTrace, "F_trace", "1", "tr F"},
    {Column::kFDev, "F_dev", "1", "sqrt(3 J2) of F"},
    {Column::kFRatio, "F_ratio", "1", "F_dev / tr F"},
    {Column::kFSigned, "F_signed", "1", "F_ratio with the sign of dev(F) : dev(direction)"},
    {Column::kEKin, "E_kin", "J", "kinetic (fluctuation) energy"},
    {Column::kEEl, "E_el", "J", "elastic energy"},
    {Column::kOverlapMean, "overlap_mean", "1", "mean overlap / <r>"},
    {Column::kOverlapMax, "overlap_max", "1", "max overlap / <r>"},
    {Column::kStrainRate, "strain_rate", "1/s",
     "scale lambda of the current stage (0 when relaxing)"},
    {Column::kInertialNumber, "inertial_number", "1", "rate 2<r> sqrt(rho/P) (0 when relaxing)"},
    {Column::kKineticRatio, "kinetic_ratio", "1", "(E_kin + E_rot) / E_el"},
}};

// The columns `demcal simulate` adds, after the standard ones, for a run whose contact model is
// frictional (dem::SystemOptions::frictional(): any but the frictionless linear one); a
// frictionless run, and records written before they existed, have none of them (docs/
// data-format.md, "Frictional series columns"). In the order of the enum, from kSlidingFraction.
inline constexpr std::array<ColumnSpec, 5> kFrictionalColumns = {{
    {Column::kSlidingFraction, "sliding_fraction", "1",
     "fraction of the contacts whose tangential force is at the Coulomb limit mu f_n"},
    {Column::kERot, "E_rot", "J", "rotational kinetic energy, sum 1/2 I w^2"},
    {Column::kSigmaAYz, "sigma_a_yz", "Pa",
     "antisymmetric part of the contact stress, (sigma_c_yz - sigma_c_zy) / 2"},
    {Column::kSigmaAZx, "sigma_a_zx", "Pa",
     "antisymmetric part of the contact stress, (sigma_c_zx - sigma_c_xz) / 2"},
    {Column::kSigmaAXy, "sigma_a_xy", "Pa",
     "antisymmetric part of the contact stress, (sigma_c_xy - sigma_c_yx) / 2"},
}};

// Every column of the schema: the standard and the frictional ones.
inline constexpr std::size_t kColumnCount = kStandardColumns.size() + kFrictionalColumns.size();

namespace detail {
// Whether table[i].*id is enumerator first + i for every i: the table lists the enum in order.
template <class Table, class Entry, class Enum>
constexpr bool in_enum_order(const Table& table, Enum Entry::*id, std::size_t first = 0) {
  for (std::size_t i = 0; i < table.size(); ++i) {
    if (static_cast<std::size_t>(table[i].*id) != first + i) {
      return false;
    }
  }
  return true;
}
}  // namespace detail

static_assert(detail::in_enum_order(kModes, &ModeName::mode) &&
                  static_cast<std::size_t>(Mode::kCustom) + 1 == kModes.size(),
              "kModes lists every Mode once, in the order of the enum");
static_assert(detail::in_enum_order(kStandardColumns, &ColumnSpec::column) &&
                  static_cast<std::size_t>(Column::kKineticRatio) + 1 == kStandardColumns.size(),
              "kStandardColumns lists the standard Columns once, in the order of the enum");
static_assert(detail::in_enum_order(kFrictionalColumns, &ColumnSpec::column,
                                    kStandardColumns.size()) &&
                  static_cast<std::size_t>(Column::kSigmaAXy) + 1 == kColumnCount,
              "kFrictionalColumns lists the Columns after the standard ones, in order");

[[nodiscard]] constexpr const ColumnSpec& spec(Column column) {
  const auto k = static_cast<std::size_t>(column);
  return k < kStandardColumns.size() ? kStandardColumns[k]
                                     : kFrictionalColumns[k - kStandardColumns.size()];
}
[[nodiscard]] constexpr std::string_view column_name(Column column) {
  return spec(column).name;
}
[[nodiscard]] constexpr std::string_view column_unit(Column column) {
  return spec(column).unit;
}

// The column of the schema (standard or frictional) named `name`, or nullopt.
[[nodiscard]] std::optional<Column> find_column(std::string_view name);

}  // namespace demcal::records
