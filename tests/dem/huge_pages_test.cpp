// The 2 MB page hint of the engine's large arrays (dem/src/huge_pages.hpp): the data stay as they
// were, small arrays are left alone, and where the kernel reports a collapse its own accounting
// (AnonHugePages of /proc/self/smaps_rollup) shows the 2 MB pages.
#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "huge_pages.hpp"

namespace demcal::dem::detail {
namespace {

// This process's anonymous memory in 2 MB pages, in kB; -1 where the kernel does not say.
long anon_huge_kb() {
  std::ifstream in("/proc/self/smaps_rollup");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("AnonHugePages:", 0) == 0) return std::stol(line.substr(14));
  return -1;
}

TEST(HugePages, LeavesTheDataAndSmallArraysAlone) {
  std::vector<double> small(1000, 1.5);
  EXPECT_EQ(advise_huge_pages(small), 0u);
  EXPECT_EQ(advise_huge_pages(nullptr, std::size_t{64} << 20), 0u);
  std::vector<std::uint64_t> big((std::size_t{24} << 20) / sizeof(std::uint64_t));
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = i * 0x9e3779b97f4a7c15ull;
  const std::size_t collapsed = advise_huge_pages(big);
  EXPECT_LE(collapsed, big.size() * sizeof(std::uint64_t));
  EXPECT_EQ(collapsed % (std::size_t{1} << 21), 0u);
  for (std::size_t i = 0; i < big.size(); ++i)
    ASSERT_EQ(big[i], i * 0x9e3779b97f4a7c15ull) << "element " << i << " changed";
}

TEST(HugePages, ACollapseShowsInTheKernelsAccounting) {
  std::vector<double> big((std::size_t{32} << 20) / sizeof(double), 0.25);
  const long before = anon_huge_kb();
  const std::size_t collapsed = advise_huge_pages(big);
  if (collapsed == 0 || before < 0)
    GTEST_SKIP() << "no transparent huge pages here (or the kernel refused the collapse)";
  // 32 MB hold at least 15 aligned 2 MB pages, all of them touched.
  EXPECT_GE(collapsed, std::size_t{15} << 21);
  EXPECT_GE(anon_huge_kb() - before, static_cast<long>(collapsed >> 10));
  for (const double v : big) ASSERT_EQ(v, 0.25);
}

}  // namespace
}  // namespace demcal::dem::detail
