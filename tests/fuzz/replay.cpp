// fuzz_replay TARGET FILE...: each file through the entry point of a fuzz target (config, records,
// params, fit_report, lammps_names), printing the verdict and the refusal; for looking at an input
// without the fuzz build. Exit status 1 when an input escapes (the exception is printed).
#include <cstdio>
#include <exception>
#include <fstream>
#include <iterator>
#include <map>
#include <string>

#include "entry_points.hpp"

int main(int argc, char** argv) {
  using Entry = demcal::fuzz::Verdict (*)(const std::uint8_t*, std::size_t, std::string*);
  const std::map<std::string, Entry> targets = {{"config", demcal::fuzz::config_input},
                                                {"records", demcal::fuzz::records_input},
                                                {"params", demcal::fuzz::params_input},
                                                {"fit_report", demcal::fuzz::fit_report_input},
                                                {"lammps_names", demcal::fuzz::lammps_names_input}};
  const auto it = argc >= 2 ? targets.find(argv[1]) : targets.end();
  if (it == targets.end()) {
    std::fprintf(stderr,
                 "usage: fuzz_replay config|records|params|fit_report|lammps_names FILE...\n");
    return 2;
  }
  int status = 0;
  for (int i = 2; i < argc; ++i) {
    std::ifstream f(argv[i], std::ios::binary);
    const std::string b{std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
    std::string message;
    try {
      const auto v =
          it->second(reinterpret_cast<const std::uint8_t*>(b.data()), b.size(), &message);
      std::printf("%s: %s%s%s\n", argv[i],
                  v == demcal::fuzz::Verdict::kAccepted ? "accepted" : "refused: ", message.c_str(),
                  "");
    } catch (const std::exception& e) {
      std::printf("%s: ESCAPED: %s\n", argv[i], e.what());
      status = 1;
    }
  }
  return status;
}
