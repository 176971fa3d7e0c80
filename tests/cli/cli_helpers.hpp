#pragma once
// Shared by the end-to-end tests: run the demcal executable, a scratch folder per test process,
// files written and read whole, the tiny programme.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "scratch_dir.hpp"

namespace demcal::cli_test {

namespace fs = std::filesystem;

// `name` in the folder of this process (test_support::process_scratch), removed at its end.
inline fs::path scratch(const std::string& name) {
  return test_support::process_scratch("demcal_cli_tests") / name;
}

inline std::string read_file(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

inline std::string write_file(const std::string& name, const std::string& text) {
  const fs::path p = scratch(name);
  std::ofstream(p, std::ios::binary) << text;
  return p.string();
}

struct Result {
  int code;
  std::string output;  // stdout and stderr together
  std::string errors;  // stderr alone
};

// Runs the demcal executable with arguments; returns its exit code, its output and its stderr.
inline Result run_demcal(const std::string& args) {
  const std::string out = scratch("demcal.out").string();
  const std::string err = scratch("demcal.err").string();
  const std::string cmd = std::string(DEMCAL_EXE) + " " + args + " > " + out + " 2> " + err;
  const int status = std::system(cmd.c_str());
  const std::string e = read_file(err);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, read_file(out) + e, e};
}

// The tiny programme shared by the end-to-end tests (N = 250, fast rates; a few seconds).
inline const std::string& tiny_config() {
  static const std::string text = read_file(DEMCAL_TEST_DATA_DIR "/tiny.toml");
  return text;
}

}  // namespace demcal::cli_test
