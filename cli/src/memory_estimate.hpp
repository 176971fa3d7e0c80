#pragma once
// What `demcal simulate` will hold in memory, estimated from the config before anything is
// allocated, so that a config with far too many particles is refused at once with both figures
// instead of growing until the machine swaps or the kernel kills it.
#include <cstdint>
#include <string>
#include <vector>

#include "demcal/dem/protocol.hpp"
#include "demcal/run/sim_config.hpp"

namespace demcal::cli {

struct MemoryEstimate {
  std::uint64_t bytes = 0;
  std::string breakdown;  // "particles.count = 1000: 2 engines at once, 9 snapshots kept"
};

// An upper estimate, per particle: an engine per test slot (its state, neighbour list and
// working copies) and its checkpoint snapshot, plus every snapshot the programme keeps, each held
// about three times over (store, written copy, the running test's record). docs/config.md,
// "Memory".
[[nodiscard]] MemoryEstimate estimate_simulation_memory(const run::SimulationConfig& config,
                                                        const std::vector<dem::TestPlan>& plans,
                                                        int slots);

// Throws ConfigError ("<source>: the run needs about ...") when `estimate` exceeds the memory
// available to the process, unless `force` (then a warning on stderr). Nothing when the
// available memory cannot be read.
void check_simulation_memory(const MemoryEstimate& estimate, const std::string& source, bool force);

}  // namespace demcal::cli
