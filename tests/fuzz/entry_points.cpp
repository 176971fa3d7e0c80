#include "entry_points.hpp"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <string>

#include "demcal/constitutive/parameters.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/report/report.hpp"
#include "demcal/run/config_error.hpp"
#include "demcal/run/sim_config.hpp"
#include "fuzz_util.hpp"

namespace demcal::fuzz {

Verdict config_input(const std::uint8_t* data, std::size_t size, std::string* message) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const run::SimulationConfig config = run::parse_simulation_config(text, "fuzz.toml");
    static_cast<void>(run::build_test_plans(config));
  } catch (const run::ConfigError& e) {
    return detail::refuse("config", e.what(), message);
  }
  return Verdict::kAccepted;
}

Verdict records_input(const std::uint8_t* data, std::size_t size, std::string* message) {
  namespace fs = std::filesystem;
  // A new folder for every input: HDF5 must not find a file it still holds open from an earlier
  // one.
  const detail::InputDir input("records");
  const fs::path& dir = input.path();
  const fs::path path = dir / "demcal_fuzz_run.h5";
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  records::RunRecord run;
  try {
    run = records::read_run(path.string());
  } catch (const records::ReadError& e) {
    return detail::refuse("read_run", e.what(), message);
  }
  // What read_run accepts, write_run writes and read_run reads back to the same record, every
  // number bit for bit.
  const fs::path again = dir / "demcal_fuzz_again.h5";
  try {
    records::write_run(run, again.string());
  } catch (const std::exception& e) {
    throw std::logic_error("write_run refused a record that read_run accepted: " +
                           detail::shown(e.what()));
  }
  records::RunRecord back;
  try {
    back = records::read_run(again.string());
  } catch (const records::ReadError& e) {
    throw std::logic_error("read_run refused what write_run wrote of an accepted record: " +
                           detail::shown(e.what()));
  }
  if (const std::string d = detail::record_difference(run, back); !d.empty())
    throw std::logic_error("write_run and read_run of an accepted record change its " + d);
  return Verdict::kAccepted;
}

namespace {

bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}
bool same_bits(const std::optional<double>& a, const std::optional<double>& b) {
  return a.has_value() == b.has_value() && (!a || same_bits(*a, *b));
}

// Equal parameters, every number bit for bit (operator== has NaN != NaN and 0.0 == -0.0).
bool same(const constitutive::ModelParameters& a, const constitutive::ModelParameters& b) {
  if (a.size() != b.size() || a.metadata() != b.metadata()) return false;
  if (a.jamming_law() != b.jamming_law()) return false;
  for (const auto v :
       {constitutive::AnisotropyVariable::kStress, constitutive::AnisotropyVariable::kFabric})
    if (a.overshoot(v) != b.overshoot(v)) return false;
  for (int q = 0; q < constitutive::kAllAnisotropyQuantityCount; ++q) {
    const auto aq = static_cast<constitutive::AnisotropyQuantity>(q);
    if (a.form(aq) != b.form(aq)) return false;
  }
  for (int i = 0; i < a.size(); ++i) {
    const constitutive::Parameter& p = a.parameters()[static_cast<std::size_t>(i)];
    const constitutive::Parameter& r = b.parameters()[static_cast<std::size_t>(i)];
    if (p.name != r.name || p.fixed != r.fixed || !same_bits(p.value, r.value) ||
        !same_bits(p.lower, r.lower) || !same_bits(p.upper, r.upper) ||
        !same_bits(p.std_error, r.std_error))
      return false;
  }
  return true;
}

}  // namespace

// Throws std::logic_error when what to_toml() writes of `p` does not read back to `p` exactly.
void check_round_trip(const constitutive::ModelParameters& p) {
  constitutive::ModelParameters again;
  try {
    again = constitutive::ModelParameters::from_toml(p.to_toml(), "<to_toml>");
  } catch (const constitutive::ParameterError& e) {
    throw std::logic_error("the parameters' own to_toml() does not read back: " +
                           detail::shown(e.what()));
  }
  if (!same(again, p)) throw std::logic_error("to_toml() read back gives other parameters");
}

Verdict params_input(const std::uint8_t* data, std::size_t size, std::string* message) {
  namespace dc = demcal::constitutive;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  constexpr const char* kSource = "fuzz_params.toml";
  // `demcal predict PARAMS`: the model's own reader.
  std::optional<dc::ModelParameters> direct;
  std::string refused;
  try {
    direct = dc::ModelParameters::from_toml(text, kSource);
  } catch (const dc::ParameterError& e) {
    refused = e.what();
    detail::refuse("ModelParameters::from_toml", refused, nullptr);
  }
  // `demcal report RUN PARAMS`: the tables the model does not know set aside first (the
  // calibration's, by design any other too), so it may accept what from_toml refuses, never the
  // other way round.
  std::optional<dc::ModelParameters> via_report;
  try {
    via_report = report::parse_parameter_text(text, kSource);
  } catch (const dc::ParameterError& e) {
    detail::refuse("report::parse_parameter_text", e.what(), nullptr);
    if (direct)
      throw std::logic_error("report::parse_parameter_text refused what from_toml accepted: " +
                             detail::shown(e.what()));
  }
  if (direct && via_report && !same(*direct, *via_report))
    throw std::logic_error("from_toml and report::parse_parameter_text read different parameters");
  // What demcal writes of them reads back to the same parameters, bit for bit.
  if (direct) check_round_trip(*direct);
  if (via_report) check_round_trip(*via_report);
  if (!direct) return detail::refuse("ModelParameters::from_toml", refused, message);
  return Verdict::kAccepted;
}

}  // namespace demcal::fuzz
