// The slot layout over the ranks and the tags: remote slots numbered over ranks 1.. in rank
// order, and no two channels on one tag. (The exchange runs end to end in tests/cli/mpi_test.cpp.)
#include <gtest/gtest.h>

#include <set>

#include "demcal/run/mpi_executor.hpp"

namespace demcal::run {
namespace {

TEST(SlotLayout, NumbersRemoteSlotsOverRanksOneOnInRankOrder) {
  const SlotLayout layout{{2, 3, 1, 2}};
  EXPECT_EQ(layout.total(), 8);
  EXPECT_EQ(layout.first_remote(1), 0);
  EXPECT_EQ(layout.first_remote(2), 3);
  EXPECT_EQ(layout.first_remote(3), 4);
  EXPECT_EQ(layout.remote_slots(),
            (std::vector<std::pair<int, int>>{{0, 1}, {1, 1}, {2, 1}, {3, 2}, {4, 3}, {5, 3}}));
}

TEST(SlotLayout, OneRankHasNoRemoteSlots) {
  const SlotLayout layout{{4}};
  EXPECT_EQ(layout.total(), 4);
  EXPECT_TRUE(layout.remote_slots().empty());
}

TEST(Tags, EveryChannelOfEverySlotHasItsOwnTag) {
  std::set<int> tags{kHaltTag};
  for (int g = 0; g < 1000; ++g) {
    EXPECT_TRUE(tags.insert(job_tag(g)).second) << g;
    EXPECT_TRUE(tags.insert(reply_tag(g)).second) << g;
  }
}

TEST(SlotsOfThisRank, ThreadsWhenGivenElseAtLeastOne) {
  EXPECT_EQ(slots_of_this_rank(3), 3);
  EXPECT_GE(slots_of_this_rank(0), 1);
}

}  // namespace
}  // namespace demcal::run
