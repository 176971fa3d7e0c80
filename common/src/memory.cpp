#include "demcal/common/memory.hpp"

#include <algorithm>
#include <array>
#include <fstream>

#include <fmt/format.h>

namespace demcal::common {

namespace {

std::optional<std::uint64_t> meminfo_available() {
  std::ifstream in("/proc/meminfo");
  std::string key;
  std::uint64_t kb = 0;
  std::string unit;
  while (in >> key >> kb) {
    std::getline(in, unit);
    if (key == "MemAvailable:") {
      return kb * 1024;
    }
  }
  return std::nullopt;
}

// The number in a cgroup file; nullopt for "max", for v1's "no limit" (about 2^63) and for a file
// that cannot be read.
std::optional<std::uint64_t> cgroup_value(const std::string& path) {
  std::ifstream in(path);
  std::string text;
  if (!(in >> text) || text == "max") {
    return std::nullopt;
  }
  try {
    const std::uint64_t v = std::stoull(text);
    if (v >= (std::uint64_t{1} << 62)) {
      return std::nullopt;
    }
    return v;
  } catch (...) {
    return std::nullopt;
  }
}

// The room left under a limit: `limit` minus `usage` in the process's cgroup directory, looked
// up under `mount` at the path /proc/self/cgroup gives, else at the mount's root (a container
// sees its own cgroup there).
std::optional<std::uint64_t> room_under(const std::string& mount, const std::string& path,
                                        const char* limit, const char* usage) {
  for (const std::string& dir : {mount + path, mount}) {
    const auto l = cgroup_value(dir + "/" + limit);
    if (!l) {
      continue;
    }
    const std::uint64_t u = cgroup_value(dir + "/" + usage).value_or(0);
    return *l > u ? *l - u : 0;
  }
  return std::nullopt;
}

// The room left under this process's cgroup memory limit: v2 (memory.max) or v1
// (memory.limit_in_bytes).
std::optional<std::uint64_t> cgroup_room() {
  std::ifstream self("/proc/self/cgroup");
  std::string line;
  std::optional<std::uint64_t> room;
  while (std::getline(self, line)) {
    const std::size_t colon = line.find(':');
    const std::size_t second = line.find(':', colon + 1);
    if (colon == std::string::npos || second == std::string::npos) {
      continue;
    }
    const std::string controllers = line.substr(colon + 1, second - colon - 1);
    const std::string path = line.substr(second + 1);
    std::optional<std::uint64_t> r;
    if (controllers.empty()) {
      r = room_under("/sys/fs/cgroup", path, "memory.max", "memory.current");
    } else if (("," + controllers + ",").find(",memory,") != std::string::npos) {
      r = room_under("/sys/fs/cgroup/memory", path, "memory.limit_in_bytes",
                     "memory.usage_in_bytes");
    }
    if (r && (!room || *r < *room)) {
      room = r;
    }
  }
  return room;
}

}  // namespace

std::optional<std::uint64_t> available_memory() {
  const auto mem = meminfo_available();
  const auto room = cgroup_room();
  if (mem && room) {
    return std::min(*mem, *room);
  }
  return mem ? mem : room;
}

std::string format_bytes(std::uint64_t bytes) {
  static constexpr std::array<const char*, 6> kUnits = {"B", "kB", "MB", "GB", "TB", "PB"};
  auto v = static_cast<double>(bytes);
  std::size_t u = 0;
  while (v >= 1000.0 && u + 1 < kUnits.size()) {
    v /= 1000.0;
    ++u;
  }
  return fmt::format("{:.{}f} {}", v, u != 0 && v < 10.0 ? 1 : 0, kUnits[u]);
}

}  // namespace demcal::common
