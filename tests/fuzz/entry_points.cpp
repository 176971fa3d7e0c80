#include "entry_points.hpp"

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <string>

#include "demcal/records/hdf5_io.hpp"
#include "sim_config.hpp"
#include "toml_reader.hpp"

namespace demcal::fuzz {

Verdict config_input(const std::uint8_t* data, std::size_t size, std::string* message) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const cli::SimulationConfig config = cli::parse_simulation_config(text, "fuzz.toml");
    static_cast<void>(cli::build_test_plans(config));
  } catch (const cli::ConfigError& e) {
    if (message != nullptr) *message = e.what();
    return Verdict::kRefused;
  }
  return Verdict::kAccepted;
}

Verdict records_input(const std::uint8_t* data, std::size_t size, std::string* message) {
  namespace fs = std::filesystem;
  // A new name for every input: HDF5 must not find a file it still holds open from an earlier one.
  static std::atomic<unsigned long> serial{0};
  const fs::path path = fs::temp_directory_path() / ("demcal_fuzz_" + std::to_string(getpid()) +
                                                     "_" + std::to_string(serial++) + ".h5");
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  Verdict v = Verdict::kAccepted;
  try {
    static_cast<void>(records::read_run(path.string()));
  } catch (const records::ReadError& e) {
    if (message != nullptr) *message = e.what();
    v = Verdict::kRefused;
  }
  std::error_code ec;
  fs::remove(path, ec);
  return v;
}

}  // namespace demcal::fuzz
