// Clustering (eq. 10): components of R-hat > epsilon, with labels stable over time.
#include "dsp/clustering.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

namespace bodyschema::dsp {
namespace {

struct OwnedClustering {
  explicit OwnedClustering(std::size_t n, std::size_t events = 0, bool two_link = false,
                           std::uint16_t persistence = 0xFFFF, bool hysteresis = false)
      : storage(Clustering::required_bytes(n, events, two_link, hysteresis) + 64) {
    auto* p = storage.data();
    const auto offset =
        (kArenaAlignment - reinterpret_cast<std::uintptr_t>(p) % kArenaAlignment) % kArenaAlignment;
    const std::size_t bytes = Clustering::required_bytes(n, events, two_link, hysteresis);
    Arena arena({p + offset, bytes});
    ok = c.init(n, arena, events, two_link, persistence, hysteresis) && !arena.failed() &&
         arena.used() == bytes;
  }
  std::vector<std::byte> storage;
  Clustering c;
  bool ok = false;
};

std::vector<float> blocks(std::size_t n, const std::vector<int>& group, float inside, float across) {
  std::vector<float> s(n * n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j)
      s[i * n + j] = i == j ? 1.0f : (group[i] == group[j] ? inside : across);
  return s;
}

TEST(Clustering, ThresholdAndConnectedComponents) {
  OwnedClustering o(6);
  ASSERT_TRUE(o.ok);
  EXPECT_EQ(o.c.cluster_count(), 6U);  // no evidence yet: every sensor alone
  EXPECT_EQ(o.c.update(blocks(6, {0, 0, 0, 1, 1, 1}, 0.5f, 0.05f), 0.1f), 2U);
  EXPECT_EQ(o.c.update(blocks(6, {0, 0, 0, 0, 0, 0}, 0.5f, 0.05f), 0.1f), 1U);
  // Strictly greater than epsilon (eq. 10).
  EXPECT_EQ(o.c.update(blocks(6, {0, 0, 0, 0, 0, 0}, 0.1f, 0.1f), 0.1f), 6U);
}

// Two-link merges: two groups of `n / 2`, linked inside, and the given extra links.
std::vector<float> two_groups(std::size_t n, std::initializer_list<std::pair<std::size_t, std::size_t>> links) {
  std::vector<int> group(n);
  for (std::size_t k = 0; k < n; ++k) group[k] = k < n / 2 ? 0 : 1;
  std::vector<float> s = blocks(n, group, 0.5f, 0.0f);
  for (const auto& [i, j] : links) s[i * n + j] = s[j * n + i] = 0.5f;
  return s;
}

// n x n similarities: `value` on the given links (both ways), 0 elsewhere.
std::vector<float> linked(std::size_t n, std::initializer_list<std::pair<std::size_t, std::size_t>> links,
                          float value = 0.3f) {
  std::vector<float> s(n * n, 0.0f);
  for (const auto& [i, j] : links) s[i * n + j] = s[j * n + i] = value;
  return s;
}

// The chain 0-1-...-(n-1).
std::vector<float> chain_of(std::size_t n) {
  std::vector<float> s(n * n, 0.0f);
  for (std::size_t i = 0; i + 1 < n; ++i) s[i * n + i + 1] = s[(i + 1) * n + i] = 0.3f;
  return s;
}

TEST(Clustering, TwoLinkMergesIgnoreOneLinkBetweenClustersAndTakeTwo) {
  for (const std::size_t n : {8, 12, 24, 64}) {
    OwnedClustering two(n, 4, true);
    OwnedClustering single(n, 4, false);
    ASSERT_TRUE(two.ok && single.ok);
    EXPECT_EQ(two.c.update(two_groups(n, {}), 0.1f), 2U);
    EXPECT_EQ(single.c.update(two_groups(n, {}), 0.1f), 2U);
    // One pair of the two flickers over epsilon: single linkage merges, two-link does not.
    EXPECT_EQ(single.c.update(two_groups(n, {{1, n - 1}}), 0.1f), 1U) << n;
    EXPECT_EQ(two.c.update(two_groups(n, {{1, n - 1}}), 0.1f), 2U) << n;
    EXPECT_EQ(two.c.event_count(), 0U);
    // Two links, 1-(n-1) and 1-(n-2), close a cycle with the second group's own links:
    // neither is a bridge (no single link's loss would part the two): merge.
    EXPECT_EQ(two.c.update(two_groups(n, {{1, n - 1}, {1, n - 2}}), 0.1f), 1U) << n;
    EXPECT_EQ(two.c.event_count(), 1U);
    // Merged, the one link is inside a cluster now and holds it together.
    EXPECT_EQ(two.c.update(two_groups(n, {{0, n / 2}}), 0.1f), 1U) << n;
    // Gone: a split, at once.
    EXPECT_EQ(two.c.update(two_groups(n, {}), 0.1f), 2U) << n;
  }
}

TEST(Clustering, TwoLinkMergesKeepChainsAndLoneSensors) {
  // A chain 0-1-2-3-4-5 found piece by piece: the pieces of the first update stay apart
  // while only lone links join them; once one cluster, a chain stays one.
  const std::size_t n = 6;
  const std::vector<float> chain = chain_of(n);
  OwnedClustering grow(n, 0, true);
  ASSERT_TRUE(grow.ok);
  // 0-1 and 2-3 and 4-5 first, then the chain: 0-1 | 2-3 | 4-5 are joined by the
  // bridges 1-2 and 3-4, with 2 sensors on each side: held apart.
  const std::vector<float> pairs = linked(n, {{0, 1}, {2, 3}, {4, 5}});
  EXPECT_EQ(grow.c.update(pairs, 0.1f), 3U);
  EXPECT_EQ(grow.c.update(chain, 0.1f), 3U);
  // With a cycle closing it (5-0), no link is a bridge: one cluster.
  std::vector<float> ring = chain;
  ring[5 * n + 0] = ring[0 * n + 5] = 0.3f;
  EXPECT_EQ(grow.c.update(ring, 0.1f), 1U);
  EXPECT_EQ(grow.c.update(chain, 0.1f), 1U);  // a chain inside one cluster stays one
  // A lone sensor joining by one link (a side of 1) merges at once.
  OwnedClustering lone(n, 0, true);
  ASSERT_TRUE(lone.ok);
  std::vector<float> five(n * n, 0.0f);
  for (std::size_t i = 0; i < 5; ++i)
    for (std::size_t j = 0; j < 5; ++j) five[i * n + j] = 0.5f;
  EXPECT_EQ(lone.c.update(five, 0.1f), 2U);
  five[4 * n + 5] = five[5 * n + 4] = 0.5f;
  EXPECT_EQ(lone.c.update(five, 0.1f), 1U);
}

TEST(Clustering, TwoLinkMergesTakeTheFirstPartitionAsItIs) {
  // The first update replaces "no evidence yet": a body whose graph is a chain is one
  // cluster from it, as with single linkage.
  const std::size_t n = 12;
  const std::vector<float> chain = chain_of(n);
  OwnedClustering o(n, 0, true);
  ASSERT_TRUE(o.ok);
  EXPECT_EQ(o.c.update(chain, 0.1f), 1U);
  EXPECT_EQ(o.c.update(chain, 0.1f), 1U);
}

TEST(Clustering, TwoLinkMergesKeepABridgeWhoseSidesShareAnOldCluster) {
  // Old clusters A = {0, 1, 2}, B = {3, 4, 5}. Sensor 2 now hangs off A by the one link
  // 1-2 and links to 3 and 4: the bridge 1-2 has A on both sides, so it is not a merge
  // of parts that were apart, and it counts (A and B merge through sensor 2). A sensor
  // that was alone, linked once to A and once to B, is held apart from both.
  const std::size_t n = 6;
  OwnedClustering o(n, 0, true);
  ASSERT_TRUE(o.ok);
  EXPECT_EQ(o.c.update(two_groups(n, {}), 0.1f), 2U);
  EXPECT_EQ(o.c.update(linked(n, {{0, 1}, {1, 2}, {2, 3}, {2, 4}, {3, 4}, {3, 5}, {4, 5}}, 0.5f), 0.1f), 1U);
  const std::size_t m = 7;
  OwnedClustering lone(m, 0, true);
  ASSERT_TRUE(lone.ok);
  EXPECT_EQ(lone.c.update(linked(m, {{0, 1}, {0, 2}, {1, 2}, {3, 4}, {3, 5}, {4, 5}}, 0.5f), 0.1f),
            3U);  // {0,1,2}, {3,4,5}, {6}
  EXPECT_EQ(lone.c.update(linked(m, {{0, 1}, {0, 2}, {1, 2}, {3, 4}, {3, 5}, {4, 5}, {2, 6}, {6, 3}}, 0.5f), 0.1f),
            3U);  // 2-6 and 6-3 are both bridges
  EXPECT_NE(lone.c.labels()[6], lone.c.labels()[2]);
  EXPECT_NE(lone.c.labels()[6], lone.c.labels()[3]);
}

// The rule restated by brute force: an edge is a bridge if its ends are not connected
// without it; it is dropped when both sides hold >= kMinBridgeSide sensors, share no old
// label, and it has lasted fewer than `persistence` updates (never at the first update).
std::vector<int> brute_force_two_link(const std::vector<std::vector<bool>>& link, const std::vector<int>& old,
                                      const std::vector<int>& age, int persistence, bool first) {
  const std::size_t n = link.size();
  const auto reach = [&](std::size_t from, std::size_t ban_i, std::size_t ban_j,
                         const std::vector<std::vector<bool>>& g) {
    std::vector<bool> seen(n, false);
    std::vector<std::size_t> todo{from};
    seen[from] = true;
    while (!todo.empty()) {
      const std::size_t v = todo.back();
      todo.pop_back();
      for (std::size_t u = 0; u < n; ++u) {
        if (!g[v][u] || seen[u] || (v == ban_i && u == ban_j) || (v == ban_j && u == ban_i)) continue;
        seen[u] = true;
        todo.push_back(u);
      }
    }
    return seen;
  };
  std::vector<std::vector<bool>> kept = link;
  for (std::size_t i = 0; i < n && !first; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      if (!link[i][j]) continue;
      const std::vector<bool> side_i = reach(i, i, j, link);
      if (side_i[j]) continue;  // not a bridge
      const std::vector<bool> side_j = reach(j, i, j, link);
      std::size_t size_i = 0, size_j = 0;
      std::uint64_t labels_i = 0, labels_j = 0;
      for (std::size_t k = 0; k < n; ++k) {
        if (side_i[k]) ++size_i, labels_i |= std::uint64_t{1} << old[k];
        if (side_j[k]) ++size_j, labels_j |= std::uint64_t{1} << old[k];
      }
      if (size_i >= Clustering::kMinBridgeSide && size_j >= Clustering::kMinBridgeSide &&
          age[j * (j - 1) / 2 + i] < persistence && (labels_i & labels_j) == 0U) {
        kept[i][j] = kept[j][i] = false;
      }
    }
  }
  std::vector<int> component(n, -1);
  for (std::size_t k = 0; k < n; ++k) {
    if (component[k] >= 0) continue;
    const std::vector<bool> c = reach(k, n, n, kept);
    for (std::size_t m = 0; m < n; ++m) {
      if (c[m]) component[m] = static_cast<int>(k);
    }
  }
  return component;
}

TEST(Clustering, TwoLinkMergesMatchTheRuleByBruteForce) {
  // Two bodies (even and odd sensors), each densely linked inside with gaps, and at each
  // update none, one or two random links across: the lone ones are the flicker the rule
  // is for. Checked against the brute-force rule at every update.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (const std::size_t n : {6, 9, 16, 33, 64}) {
    int differs = 0;  // updates where the rule changes the partition single linkage gives
    const int persistence = 4;
    OwnedClustering o(n, 0, true, persistence);
    ASSERT_TRUE(o.ok);
    std::vector<int> age(n * (n - 1) / 2, 0);
    std::uniform_int_distribution<std::size_t> pick(0, n / 2 - 1);
    for (int step = 0; step < 150; ++step) {
      std::vector<std::vector<bool>> link(n, std::vector<bool>(n, false));
      for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t j = i + 1; j < n; ++j) {
          if (i % 2 == j % 2) link[i][j] = link[j][i] = u(rng) < 0.5;
        }
      }
      const double draw = u(rng);
      const int across = step == 0 ? 0 : (draw < 0.5 ? 1 : (draw < 0.75 ? 2 : 0));
      for (int k = 0; k < across; ++k) {
        const std::size_t even = 2 * pick(rng);
        const std::size_t odd = 2 * pick(rng) + 1;
        link[even][odd] = link[odd][even] = true;
      }
      std::vector<float> s(n * n, 0.05f);
      for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t j = i + 1; j < n; ++j) {
          s[i * n + j] = s[j * n + i] = link[i][j] ? 0.5f : 0.05f;
          int& a = age[j * (j - 1) / 2 + i];
          a = link[i][j] ? a + 1 : 0;
        }
      }
      std::vector<int> old(o.c.labels().begin(), o.c.labels().end());
      const std::vector<int> expect = brute_force_two_link(link, old, age, persistence, step == 0);
      const std::vector<int> single = brute_force_two_link(link, old, age, persistence, true);
      o.c.update(s, 0.1f);
      bool same_as_single = true;
      for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t j = 0; j < n; ++j) {
          ASSERT_EQ(expect[i] == expect[j], o.c.labels()[i] == o.c.labels()[j])
              << "n " << n << " step " << step << " sensors " << i << ", " << j;
          same_as_single = same_as_single && (single[i] == single[j]) == (expect[i] == expect[j]);
        }
      }
      differs += same_as_single ? 0 : 1;
    }
    EXPECT_GT(differs, 5) << "n " << n << ": the cases should exercise the rule";
  }
}

TEST(Clustering, TwoLinkMergesLetALoneLinkThatLastsMerge) {
  // Pieces joined only by a chain of links (a limb with sensors in a line) merge once
  // each lone link has lasted `persistence` updates in a row; a link that drops out
  // starts again.
  const std::size_t n = 6;
  const std::vector<float> pairs = linked(n, {{0, 1}, {2, 3}, {4, 5}});
  const std::vector<float> chain = chain_of(n);
  OwnedClustering o(n, 4, true, 5);
  ASSERT_TRUE(o.ok);
  EXPECT_EQ(o.c.update(pairs, 0.1f), 3U);
  for (int k = 1; k < 5; ++k) EXPECT_EQ(o.c.update(chain, 0.1f), 3U) << "update " << k;
  EXPECT_EQ(o.c.update(pairs, 0.1f), 3U);  // the lone links drop out: their ages restart
  for (int k = 1; k < 5; ++k) EXPECT_EQ(o.c.update(chain, 0.1f), 3U) << "update " << k;
  EXPECT_EQ(o.c.update(chain, 0.1f), 1U);  // the fifth update in a row
  EXPECT_EQ(o.c.event_count(), 1U);        // one merge of three clusters
  const MorphologyEvent e = o.c.event_ring()[0];
  EXPECT_EQ(e.kind, MorphologyEvent::Kind::merge);
  EXPECT_EQ(e.parts, 3U);
  // 64 sensors, the bridge at sensor 63: held apart, then merged once it has lasted.
  OwnedClustering big(64, 0, true, 3);
  ASSERT_TRUE(big.ok);
  EXPECT_EQ(big.c.update(two_groups(64, {}), 0.1f), 2U);
  EXPECT_EQ(big.c.update(two_groups(64, {{0, 63}}), 0.1f), 2U);
  EXPECT_EQ(big.c.update(two_groups(64, {{0, 63}}), 0.1f), 2U);
  EXPECT_EQ(big.c.update(two_groups(64, {{0, 63}}), 0.1f), 1U);
}

TEST(Clustering, TwoLinkMergesNeedTheirScratchAndNothingElseChanges) {
  EXPECT_EQ(Clustering::required_bytes(12, 8, true) - Clustering::required_bytes(12, 8, false),
            arena_bytes<std::uint64_t>(24) + arena_bytes<std::uint8_t>(84) + arena_bytes<std::uint16_t>(66));
  // Without a link between clusters, both rules give the same labels on a sequence of
  // block partitions.
  const std::size_t n = 10;
  OwnedClustering two(n, 0, true);
  OwnedClustering single(n, 0, false);
  for (const auto& g : std::vector<std::vector<int>>{{0, 0, 0, 0, 0, 0, 0, 0, 0, 0},
                                                      {0, 0, 0, 1, 1, 1, 1, 2, 2, 2},
                                                      {0, 0, 0, 0, 0, 0, 0, 2, 2, 2},
                                                      {3, 3, 0, 0, 0, 0, 0, 2, 2, 2}}) {
    EXPECT_EQ(two.c.update(blocks(n, g, 0.5f, 0.0f), 0.1f), single.c.update(blocks(n, g, 0.5f, 0.0f), 0.1f));
    for (std::size_t k = 0; k < n; ++k) EXPECT_EQ(two.c.labels()[k], single.c.labels()[k]);
  }
}

TEST(Clustering, IndirectLinksJoinAChain) {
  // Section 4.3: sensors with weak direct similarity still join through others.
  const std::size_t n = 4;
  std::vector<float> s(n * n, 0.0f);
  for (std::size_t i = 0; i + 1 < n; ++i) s[i * n + i + 1] = s[(i + 1) * n + i] = 0.3f;
  OwnedClustering o(n);
  EXPECT_EQ(o.c.update(s, 0.1f), 1U);
}

TEST(Clustering, LabelsAreStableAcrossSplitAndMerge) {
  const std::size_t n = 8;
  OwnedClustering o(n);
  o.c.update(blocks(n, {0, 0, 0, 0, 0, 0, 0, 0}, 0.5f, 0.5f), 0.1f);
  const std::uint8_t whole = o.c.labels()[0];
  for (auto l : o.c.labels()) EXPECT_EQ(l, whole);
  // Split: sensors 0-2 leave; the larger part (3-7) keeps the old label.
  o.c.update(blocks(n, {1, 1, 1, 0, 0, 0, 0, 0}, 0.5f, 0.0f), 0.1f);
  EXPECT_EQ(o.c.cluster_count(), 2U);
  for (std::size_t i = 3; i < n; ++i) EXPECT_EQ(o.c.labels()[i], whole);
  const std::uint8_t split = o.c.labels()[0];
  EXPECT_NE(split, whole);
  EXPECT_EQ(o.c.labels()[1], split);
  // Same partition again: no label changes.
  o.c.update(blocks(n, {1, 1, 1, 0, 0, 0, 0, 0}, 0.6f, 0.0f), 0.1f);
  EXPECT_EQ(o.c.labels()[0], split);
  EXPECT_EQ(o.c.labels()[7], whole);
  // Merge: the majority's label wins.
  o.c.update(blocks(n, {0, 0, 0, 0, 0, 0, 0, 0}, 0.5f, 0.5f), 0.1f);
  for (auto l : o.c.labels()) EXPECT_EQ(l, whole);
}

TEST(Clustering, SplitsAndMergesAreMorphologyEventsWithTheirStep) {
  OwnedClustering o(6, 4);
  ASSERT_TRUE(o.ok);
  const std::vector<float> one = blocks(6, {0, 0, 0, 0, 0, 0}, 0.5f, 0.05f);
  const std::vector<float> two = blocks(6, {0, 0, 0, 1, 1, 1}, 0.5f, 0.05f);
  // The first update replaces "no evidence yet" (six singletons): not an event.
  o.c.update(one, 0.1f, 100);
  EXPECT_EQ(o.c.event_count(), 0U);
  o.c.update(one, 0.1f, 110);
  EXPECT_EQ(o.c.event_count(), 0U);
  o.c.update(two, 0.1f, 120);
  ASSERT_EQ(o.c.event_count(), 1U);
  MorphologyEvent e[4];
  ASSERT_EQ(o.c.latest_events(e), 1U);
  EXPECT_EQ(e[0].kind, MorphologyEvent::Kind::split);
  EXPECT_EQ(e[0].sample, 120U);
  EXPECT_EQ(e[0].parts, 2U);
  EXPECT_EQ(e[0].members, 0b111111U);
  EXPECT_EQ(e[0].label, o.c.labels()[0]);  // the kept label
  o.c.update(one, 0.1f, 130);
  ASSERT_EQ(o.c.event_count(), 2U);
  ASSERT_EQ(o.c.latest_events(e), 2U);
  EXPECT_EQ(e[1].kind, MorphologyEvent::Kind::merge);
  EXPECT_EQ(e[1].sample, 130U);
  EXPECT_EQ(e[1].parts, 2U);
  EXPECT_EQ(e[1].members, 0b111111U);
  EXPECT_EQ(e[1].sequence, 2U);
}

TEST(Clustering, ASensorChangingBodiesIsASplitAndAMerge) {
  OwnedClustering o(6, 2);
  ASSERT_TRUE(o.ok);
  o.c.update(blocks(6, {0, 0, 0, 1, 1, 1}, 0.5f, 0.05f), 0.1f, 10);
  o.c.update(blocks(6, {0, 0, 1, 1, 1, 1}, 0.5f, 0.05f), 0.1f, 20);
  MorphologyEvent e[2];
  ASSERT_EQ(o.c.latest_events(e), 2U);
  int splits = 0, merges = 0;
  for (const MorphologyEvent& x : e) {
    if (x.kind == MorphologyEvent::Kind::split) {
      ++splits;
      EXPECT_EQ(x.members, 0b000111U);  // the cluster sensor 2 left
    } else {
      ++merges;
      EXPECT_EQ(x.members, 0b111100U);  // the cluster sensor 2 joined
    }
    EXPECT_EQ(x.sample, 20U);
  }
  EXPECT_EQ(splits, 1);
  EXPECT_EQ(merges, 1);
  // The ring keeps the latest two; the count goes on.
  o.c.update(blocks(6, {0, 0, 0, 1, 1, 1}, 0.5f, 0.05f), 0.1f, 30);
  EXPECT_EQ(o.c.event_count(), 4U);
  ASSERT_EQ(o.c.latest_events(e), 2U);
  EXPECT_EQ(e[0].sequence, 3U);
  EXPECT_EQ(e[1].sequence, 4U);
  EXPECT_EQ(o.c.event_ring().size(), 2U);
}

// Split hysteresis: a link that has lasted `persistence` updates is kept down to `keep`;
// a newer one needs epsilon, and so does every merge.
TEST(Clustering, SplitHysteresisKeepsALastingLinkDownToKeep) {
  for (const bool two_link : {false, true}) {
    OwnedClustering o(6, 0, two_link, 3, true);
    ASSERT_TRUE(o.ok);
    const std::vector<int> one = {0, 0, 0, 0, 0, 0};
    // Links at 0.5 for three updates: they have lasted `persistence`.
    for (int k = 0; k < 3; ++k) EXPECT_EQ(o.c.update_with_hysteresis(blocks(6, one, 0.5f, 0.0f), 0.4f, 0.3f, 0), 1U);
    // Every link falls between keep and epsilon: kept, one body.
    EXPECT_EQ(o.c.update_with_hysteresis(blocks(6, one, 0.35f, 0.0f), 0.4f, 0.3f, 0), 1U) << two_link;
    // Without hysteresis (keep = epsilon) the same values split it into lone sensors.
    EXPECT_EQ(o.c.update_with_hysteresis(blocks(6, one, 0.35f, 0.0f), 0.4f, 0.4f, 0), 6U) << two_link;
    // Once cut, a link needs epsilon again: the same 0.35 does not rejoin.
    EXPECT_EQ(o.c.update_with_hysteresis(blocks(6, one, 0.35f, 0.0f), 0.4f, 0.3f, 0), 6U) << two_link;
    // Below keep a lasting link is cut as well.
    for (int k = 0; k < 3; ++k) (void)o.c.update_with_hysteresis(blocks(6, one, 0.5f, 0.0f), 0.4f, 0.3f, 0);
    EXPECT_EQ(o.c.update_with_hysteresis(blocks(6, one, 0.25f, 0.0f), 0.4f, 0.3f, 0), 6U) << two_link;
  }
}

TEST(Clustering, SplitHysteresisHoldsOnlyLinksThatHaveLasted) {
  OwnedClustering o(6, 0, false, 3, true);
  ASSERT_TRUE(o.ok);
  const std::vector<int> halves = {0, 0, 0, 1, 1, 1};
  const std::vector<int> one = {0, 0, 0, 0, 0, 0};
  for (int k = 0; k < 5; ++k) EXPECT_EQ(o.c.update_with_hysteresis(blocks(6, halves, 0.5f, 0.0f), 0.4f, 0.3f, 0), 2U);
  // A fresh merge (the cross links above epsilon for two updates, fewer than
  // `persistence`) is undone as soon as they fall below epsilon, though above keep.
  EXPECT_EQ(o.c.update_with_hysteresis(blocks(6, one, 0.5f, 0.0f), 0.4f, 0.3f, 0), 1U);
  EXPECT_EQ(o.c.update_with_hysteresis(blocks(6, one, 0.5f, 0.0f), 0.4f, 0.3f, 0), 1U);
  EXPECT_EQ(o.c.update_with_hysteresis(blocks(6, halves, 0.5f, 0.35f), 0.4f, 0.3f, 0), 2U);
  // A merge between keep and epsilon never happens, however long it lasts.
  for (int k = 0; k < 10; ++k) EXPECT_EQ(o.c.update_with_hysteresis(blocks(6, halves, 0.5f, 0.35f), 0.4f, 0.3f, 0), 2U);
}

// Two-link merges with split hysteresis: a lone bridge merges once it has lasted, and
// is then held down to keep like any lasting link.
TEST(Clustering, SplitHysteresisHoldsALoneBridgeThatHasLastedAndMerged) {
  OwnedClustering o(8, 0, true, 3, true);
  ASSERT_TRUE(o.ok);
  const auto with_bridge = [](float v) {
    std::vector<float> s = two_groups(8, {});
    s[3 * 8 + 4] = s[4 * 8 + 3] = v;
    return s;
  };
  EXPECT_EQ(o.c.update_with_hysteresis(two_groups(8, {}), 0.4f, 0.3f, 0), 2U);
  EXPECT_EQ(o.c.update_with_hysteresis(with_bridge(0.5f), 0.4f, 0.3f, 0), 2U);  // age 1
  EXPECT_EQ(o.c.update_with_hysteresis(with_bridge(0.5f), 0.4f, 0.3f, 0), 2U);  // age 2
  EXPECT_EQ(o.c.update_with_hysteresis(with_bridge(0.5f), 0.4f, 0.3f, 0), 1U);  // lasted: merges
  EXPECT_EQ(o.c.update_with_hysteresis(with_bridge(0.35f), 0.4f, 0.3f, 0), 1U);  // held
  EXPECT_EQ(o.c.update_with_hysteresis(with_bridge(0.25f), 0.4f, 0.3f, 0), 2U);  // cut
}

TEST(Clustering, SplitHysteresisNeedsOnlyTheLinkAgesAndOffIsThePlainRule) {
  EXPECT_EQ(Clustering::required_bytes(12, 8, false, true) - Clustering::required_bytes(12, 8),
            arena_bytes<std::uint16_t>(66));
  EXPECT_EQ(Clustering::required_bytes(12, 8, true, true), Clustering::required_bytes(12, 8, true));
  // Random similarities: with keep = epsilon the clustering with link ages gives the
  // same partitions as the one without.
  OwnedClustering plain(8, 0, false);
  OwnedClustering aged(8, 0, false, 2, true);
  ASSERT_TRUE(plain.ok && aged.ok);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int k = 0; k < 200; ++k) {
    std::vector<float> s(64, 1.0f);
    for (std::size_t i = 0; i < 8; ++i)
      for (std::size_t j = i + 1; j < 8; ++j) s[i * 8 + j] = s[j * 8 + i] = u(rng) * u(rng);
    ASSERT_EQ(plain.c.update(s, 0.5f), aged.c.update_with_hysteresis(s, 0.5f, 0.5f, 0)) << k;
    for (std::size_t i = 0; i < 8; ++i) ASSERT_EQ(plain.c.labels()[i], aged.c.labels()[i]) << k;
  }
}

}  // namespace
}  // namespace bodyschema::dsp
