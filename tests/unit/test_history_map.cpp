// HistoryMap: the contact histories carried across a neighbour rebuild (collect from the old lists,
// entries arriving by migration or from a checkpoint, attach to the new lists), kept as sorted
// arrays. Checked here: a key added twice keeps its first entry, entries arriving after the sorted
// part are merged into it, pair keys are unordered, and release() frees the arrays.
#include <gtest/gtest.h>

#include "dem/contact/history_map.hpp"

using namespace dem;

namespace {

ContactHistory h(double v) {
  ContactHistory c;
  c.Fs = Vec3(v, 0, 0);
  c.Mr = Vec3(0, 0, -v);
  return c;
}

}  // namespace

TEST(HistoryMap, AKeyAddedTwiceKeepsItsFirstEntryAcrossSeals) {
  HistoryMap m;
  m.insert(PairHistoryEntry{1, 2, h(1.0)});
  m.insert(PairHistoryEntry{3, 9, h(2.0)});
  ASSERT_NE(m.find_pair(1, 2), nullptr);  // seals: 2 entries in the sorted part
  // arrivals after the seal, out of order, one a repeat of a sealed key, one repeated among themselves
  m.insert(PairHistoryEntry{2, 1, h(5.0)});  // the same contact as (1, 2), ends swapped
  m.insert(PairHistoryEntry{7, 8, h(3.0)});
  m.insert(PairHistoryEntry{0, 4, h(4.0)});
  m.insert(PairHistoryEntry{7, 8, h(6.0)});
  EXPECT_EQ(m.n_pairs(), 4u);
  EXPECT_EQ(m.find_pair(2, 1)->Fs.x(), 1.0) << "the entry added first wins";
  EXPECT_EQ(m.find_pair(8, 7)->Fs.x(), 3.0) << "the first of two arrivals wins";
  EXPECT_EQ(m.find_pair(0, 4)->Mr.z(), -4.0);
  EXPECT_EQ(m.find_pair(3, 9)->Fs.x(), 2.0);
  EXPECT_EQ(m.find_pair(1, 9), nullptr);
  const auto e = m.pair_entries();
  ASSERT_EQ(e.size(), 4u);
  for (std::size_t k = 1; k < e.size(); ++k)
    EXPECT_TRUE(e[k - 1].lo < e[k].lo || (e[k - 1].lo == e[k].lo && e[k - 1].hi < e[k].hi)) << "sorted by key";
}

TEST(HistoryMap, WallEntriesAreKeyedByParticleAndWall) {
  HistoryMap m;
  m.insert(WallHistoryEntry{5, 3, h(1.0)});
  m.insert(WallHistoryEntry{5, 0, h(2.0)});
  m.insert(WallHistoryEntry{5, 3, h(9.0)});
  EXPECT_EQ(m.n_walls(), 2u);
  EXPECT_EQ(m.find_wall(5, 3)->Fs.x(), 1.0);
  EXPECT_EQ(m.find_wall(5, 0)->Fs.x(), 2.0);
  EXPECT_EQ(m.find_wall(5, 1), nullptr);
  EXPECT_EQ(m.find_wall(4, 3), nullptr);
}

TEST(HistoryMap, ReleaseEmptiesItAndItFillsAgain) {
  HistoryMap m;
  for (int k = 0; k < 1000; ++k) m.insert(PairHistoryEntry{k, k + 1, h(k)});
  EXPECT_EQ(m.n_pairs(), 1000u);
  m.release();
  EXPECT_EQ(m.n_pairs(), 0u);
  EXPECT_EQ(m.find_pair(1, 2), nullptr);
  m.insert(PairHistoryEntry{1, 2, h(7.0)});
  EXPECT_EQ(m.find_pair(1, 2)->Fs.x(), 7.0);
}
