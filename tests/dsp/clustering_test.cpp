// Clustering (eq. 10): components of R-hat > epsilon, with labels stable over time.
#include "dsp/clustering.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace bodyschema::dsp {
namespace {

struct OwnedClustering {
  explicit OwnedClustering(std::size_t n) : storage(Clustering::required_bytes(n) + 64) {
    auto* p = storage.data();
    const auto offset =
        (kArenaAlignment - reinterpret_cast<std::uintptr_t>(p) % kArenaAlignment) % kArenaAlignment;
    Arena arena({p + offset, Clustering::required_bytes(n)});
    ok = c.init(n, arena);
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

}  // namespace
}  // namespace bodyschema::dsp
