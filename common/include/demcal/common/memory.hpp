#pragma once
// How much memory this process may still use: the figure that the records reader's budget and
// `demcal simulate`'s estimate are held against.
#include <cstdint>
#include <optional>
#include <string>

namespace demcal::common {

// The memory available to this process in bytes: MemAvailable of /proc/meminfo, lowered to the
// room left under the cgroup's memory limit (a Slurm job's or a container's allocation; cgroup v2
// memory.max or v1 memory.limit_in_bytes) when there is one; nullopt when neither can be read.
[[nodiscard]] std::optional<std::uint64_t> available_memory();

// "1.5 GB", "640 MB", "12 kB": bytes for people (powers of 1000, two or three digits).
[[nodiscard]] std::string format_bytes(std::uint64_t bytes);

}  // namespace demcal::common
