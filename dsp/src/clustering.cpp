#include "dsp/clustering.hpp"

namespace bodyschema::dsp {

namespace {
constexpr std::uint8_t kNone = 0xFF;
}

bool Clustering::init(std::size_t sensors, Arena& arena, std::size_t event_capacity,
                      bool two_link_merges, std::uint16_t bridge_persistence,
                      bool split_hysteresis) {
  parent_ = arena.take<std::uint8_t>(sensors);
  labels_ = arena.take<std::uint8_t>(sensors);
  root_label_ = arena.take<std::uint8_t>(sensors);
  label_taken_ = arena.take<std::uint8_t>(sensors);
  votes_ = arena.take<std::uint16_t>(sensors);
  majority_ = arena.take<std::uint8_t>(sensors);
  majority_votes_ = arena.take<std::uint16_t>(sensors);
  events_ = event_capacity != 0 ? arena.take<MorphologyEvent>(event_capacity) : std::span<MorphologyEvent>{};
  link_words_ = {};
  link_bytes_ = {};
  link_age_ = {};
  bridge_persistence_ = bridge_persistence == 0 ? std::uint16_t{1} : bridge_persistence;
  if (two_link_merges) {
    link_words_ = arena.take<std::uint64_t>(2 * sensors);
    link_bytes_ = arena.take<std::uint8_t>(7 * sensors);
  }
  if (two_link_merges || split_hysteresis) {
    link_age_ = arena.take<std::uint16_t>(sensors * (sensors - 1) / 2);
    for (std::uint16_t& age : link_age_) age = 0;
  }
  events_total_ = 0;
  updated_ = false;
  if (arena.failed()) {
    return false;
  }
  n_ = sensors;
  for (std::size_t i = 0; i < n_; ++i) {
    labels_[i] = static_cast<std::uint8_t>(i);  // before any evidence: every sensor alone
  }
  count_ = n_;
  return true;
}

std::uint8_t Clustering::majority_label(std::uint8_t root, bool untaken_only,
                                        std::uint16_t& votes) {
  for (std::size_t l = 0; l < n_; ++l) {
    votes_[l] = 0;
  }
  for (std::size_t i = root; i < n_; ++i) {
    if (find(static_cast<std::uint8_t>(i)) == root) {
      ++votes_[labels_[i]];
    }
  }
  std::uint8_t best = kNone;
  votes = 0;
  for (std::size_t l = 0; l < n_; ++l) {
    if ((!untaken_only || label_taken_[l] == 0) && votes_[l] > votes) {
      votes = votes_[l];
      best = static_cast<std::uint8_t>(l);
    }
  }
  return best;
}

std::uint8_t Clustering::find(std::uint8_t x) {
  while (parent_[x] != x) {
    parent_[x] = parent_[parent_[x]];
    x = parent_[x];
  }
  return x;
}

bool Clustering::link(float s, std::size_t i, std::size_t j, float epsilon, float keep) {
  std::uint16_t& age = link_age_[j * (j - 1) / 2 + i];
  const bool on = s > epsilon || (age >= bridge_persistence_ && s > keep);
  age = !on ? std::uint16_t{0} : age == 0xFFFF ? age : static_cast<std::uint16_t>(age + 1U);
  return on;
}

void Clustering::build_links(std::span<const float> similarity, float epsilon, float keep) {
  const std::size_t n = n_;
  std::uint64_t* const adjacency = link_words_.data();
  std::uint64_t* const unvisited = adjacency + n;    // DFS: neighbours not yet looked at
  std::uint8_t* const discovered = link_bytes_.data();  // DFS discovery time, 0 = not yet
  std::uint8_t* const low = discovered + n;          // lowest discovery time reachable
  std::uint8_t* const tree_parent = low + n;         // DFS tree parent (kNone at a root)
  std::uint8_t* const dfs_stack = tree_parent + n;
  std::uint8_t* const subtree = dfs_stack + n;       // sensors in the DFS subtree
  std::uint8_t* const order = subtree + n;           // sensors in discovery order
  std::uint8_t* const cut = order + n;               // 1: the link to tree_parent is dropped
  for (std::size_t i = 0; i < n; ++i) {
    adjacency[i] = 0;
    discovered[i] = 0;
    cut[i] = 0;
  }
  for (std::size_t j = 1; j < n; ++j) {
    for (std::size_t i = 0; i < j; ++i) {
      if (link(similarity[i * n + j], i, j, epsilon, keep)) {
        adjacency[i] |= std::uint64_t{1} << j;
        adjacency[j] |= std::uint64_t{1} << i;
      }
    }
  }
  // Bridges (Tarjan): tree edge parent-v is one iff no back edge from v's subtree
  // reaches above v (low(v) > disc(parent)). Discovery times fit a byte: n <= 64.
  std::uint8_t time = 1;
  for (std::size_t root = 0; root < n; ++root) {
    if (discovered[root] != 0) continue;
    std::size_t top = 0;
    std::size_t members = 0;
    const auto visit = [&](std::size_t v, std::uint8_t parent) {
      discovered[v] = low[v] = time++;
      unvisited[v] = adjacency[v];
      tree_parent[v] = parent;
      subtree[v] = 1;
      dfs_stack[top++] = static_cast<std::uint8_t>(v);
      order[members++] = static_cast<std::uint8_t>(v);
    };
    visit(root, kNone);
    while (top > 0) {
      const std::uint8_t v = dfs_stack[top - 1];
      if (unvisited[v] != 0) {
        const auto u = static_cast<std::uint8_t>(__builtin_ctzll(unvisited[v]));
        unvisited[v] &= unvisited[v] - 1U;
        if (u == tree_parent[v]) continue;  // the tree edge itself (no parallel edges)
        if (discovered[u] == 0) {
          visit(u, v);
        } else if (discovered[u] < low[v]) {
          low[v] = discovered[u];
        }
      } else {
        --top;
        const std::uint8_t p = tree_parent[v];
        if (p != kNone) {
          if (low[v] < low[p]) low[p] = low[v];
          subtree[p] = static_cast<std::uint8_t>(subtree[p] + subtree[v]);
        }
      }
    }
    // A bridge p-v is dropped when it is all that joins sensors that were apart: its two
    // sides (v's subtree, contiguous in discovery order, and the rest of the component)
    // share no old label, each holds at least kMinBridgeSide sensors, and it has not
    // lasted bridge_persistence_ updates. The first update replaces "no evidence yet"
    // and drops nothing.
    if (!updated_) continue;
    const std::size_t first = discovered[order[0]];
    for (std::size_t k = 1; k < members; ++k) {
      const std::uint8_t v = order[k];
      const std::uint8_t p = tree_parent[v];
      if (low[v] <= discovered[p]) continue;  // not a bridge
      const std::size_t below = subtree[v];
      if (below < kMinBridgeSide || members - below < kMinBridgeSide) continue;
      const std::size_t hi = v > p ? v : p;
      const std::size_t lo = v > p ? p : v;
      if (link_age_[hi * (hi - 1) / 2 + lo] >= bridge_persistence_) continue;  // it has lasted
      const std::size_t from = discovered[v] - first;
      std::uint64_t inside = 0;
      std::uint64_t outside = 0;
      for (std::size_t m = 0; m < members; ++m) {
        const std::uint64_t bit = std::uint64_t{1} << labels_[order[m]];
        if (m >= from && m < from + below) {
          inside |= bit;
        } else {
          outside |= bit;
        }
      }
      if ((inside & outside) == 0U) cut[v] = 1;
    }
  }
  for (std::size_t v = 0; v < n; ++v) {
    if (cut[v] != 0) {
      adjacency[v] &= ~(std::uint64_t{1} << tree_parent[v]);
      adjacency[tree_parent[v]] &= ~(std::uint64_t{1} << v);
    }
  }
}

std::size_t Clustering::update_with_hysteresis(std::span<const float> similarity, float epsilon,
                                               float keep, std::uint64_t sample) {
  for (std::size_t i = 0; i < n_; ++i) {
    parent_[i] = static_cast<std::uint8_t>(i);
    root_label_[i] = kNone;
    label_taken_[i] = 0;
  }
  const auto join = [this](std::size_t i, std::size_t j) {
    const std::uint8_t a = find(static_cast<std::uint8_t>(i));
    const std::uint8_t b = find(static_cast<std::uint8_t>(j));
    if (a != b) {
      // The smaller index becomes the root, so roots are each component's first member.
      if (a < b) {
        parent_[b] = a;
      } else {
        parent_[a] = b;
      }
    }
  };
  if (link_age_.empty()) {  // the plain rule (the paper method): no ages to keep
    for (std::size_t j = 1; j < n_; ++j) {
      for (std::size_t i = 0; i < j; ++i) {
        if (similarity[i * n_ + j] > epsilon) join(i, j);
      }
    }
  } else if (link_words_.empty()) {  // split hysteresis alone
    for (std::size_t j = 1; j < n_; ++j) {
      for (std::size_t i = 0; i < j; ++i) {
        if (link(similarity[i * n_ + j], i, j, epsilon, keep)) join(i, j);
      }
    }
  } else {
    build_links(similarity, epsilon, keep);
    for (std::size_t j = 1; j < n_; ++j) {
      for (std::size_t i = 0; i < j; ++i) {
        if (((link_words_[i] >> j) & 1U) != 0U) join(i, j);
      }
    }
  }

  // An unchanged partition (the common case): every component's members share one old
  // label and no two components share one. Then each component's majority is that label
  // with no rival, every claim below succeeds, and the labels stay as they are. Roots are
  // each component's first member, so a root is met before its members.
  {
    std::uint64_t used = 0;
    std::size_t roots = 0;
    bool same = true;
    for (std::size_t i = 0; i < n_ && same; ++i) {
      const std::uint8_t r = find(static_cast<std::uint8_t>(i));
      if (r == i) {
        const std::uint64_t bit = std::uint64_t{1} << labels_[i];
        same = (used & bit) == 0;
        used |= bit;
        ++roots;
      } else {
        same = labels_[i] == labels_[r];
      }
    }
    if (same) {
      count_ = roots;
      updated_ = true;
      return count_;
    }
  }

  // Each component's majority old label (ties to the smaller label).
  count_ = 0;
  for (std::size_t r = 0; r < n_; ++r) {
    if (find(static_cast<std::uint8_t>(r)) != r) {
      continue;
    }
    ++count_;
    majority_[r] = majority_label(static_cast<std::uint8_t>(r), false, majority_votes_[r]);
  }
  // Components claim labels in order of how many members vote for their majority
  // label, so after a split the larger part keeps the old label.
  for (std::size_t round = 0; round < count_; ++round) {
    std::size_t pick = n_;
    for (std::size_t r = 0; r < n_; ++r) {
      if (parent_[r] == r && root_label_[r] == kNone &&
          (pick == n_ || majority_votes_[r] > majority_votes_[pick])) {
        pick = r;
      }
    }
    std::uint8_t chosen = majority_[pick];
    if (label_taken_[chosen] != 0) {
      std::uint16_t votes = 0;
      chosen = majority_label(static_cast<std::uint8_t>(pick), true, votes);
    }
    if (chosen == kNone) {
      for (std::size_t l = 0; l < n_; ++l) {
        if (label_taken_[l] == 0) {
          chosen = static_cast<std::uint8_t>(l);
          break;
        }
      }
    }
    label_taken_[chosen] = 1;
    root_label_[pick] = chosen;
  }
  // The new labels; an unchanged partition (the common case) has no events to look for:
  // every old cluster keeps one new label and every new cluster one old label. (votes_,
  // majority_label's scratch, holds them meanwhile.)
  bool changed = false;
  for (std::size_t i = 0; i < n_; ++i) {
    votes_[i] = root_label_[find(static_cast<std::uint8_t>(i))];
    changed = changed || votes_[i] != labels_[i];
  }
  if (updated_ && changed) {
    record_events(sample);
  }
  updated_ = true;
  for (std::size_t i = 0; i < n_; ++i) {
    labels_[i] = static_cast<std::uint8_t>(votes_[i]);
  }
  return count_;
}

void Clustering::push_event(MorphologyEvent::Kind kind, std::uint8_t label, std::uint8_t parts,
                            std::uint64_t members, std::uint64_t sample) {
  ++events_total_;
  if (events_.empty()) {
    return;
  }
  MorphologyEvent& e = events_[static_cast<std::size_t>((events_total_ - 1) % events_.size())];
  e.sequence = events_total_;
  e.sample = sample;
  e.members = members;
  e.label = label;
  e.parts = parts;
  e.kind = kind;
}

void Clustering::record_events(std::uint64_t sample) {
  // Old partition: labels_. New: root_label_[find(i)]. O(n^2), n <= 64.
  for (std::size_t i = 0; i < n_; ++i) {
    // Split: the first member of each old cluster looks at the new labels of its cluster.
    bool first_old = true;
    for (std::size_t k = 0; k < i; ++k) first_old = first_old && labels_[k] != labels_[i];
    if (first_old) {
      std::uint64_t members = 0;
      std::uint64_t new_labels = 0;
      for (std::size_t k = 0; k < n_; ++k) {
        if (labels_[k] == labels_[i]) {
          members |= std::uint64_t{1} << k;
          new_labels |= std::uint64_t{1} << root_label_[find(static_cast<std::uint8_t>(k))];
        }
      }
      const auto parts = static_cast<std::uint8_t>(__builtin_popcountll(new_labels));
      if (parts > 1) {
        push_event(MorphologyEvent::Kind::split, labels_[i], parts, members, sample);
      }
    }
    // Merge: the root of each new cluster looks at the old labels of its members.
    if (find(static_cast<std::uint8_t>(i)) == i) {
      std::uint64_t members = 0;
      std::uint64_t old_labels = 0;
      for (std::size_t k = 0; k < n_; ++k) {
        if (find(static_cast<std::uint8_t>(k)) == i) {
          members |= std::uint64_t{1} << k;
          old_labels |= std::uint64_t{1} << labels_[k];
        }
      }
      const auto parts = static_cast<std::uint8_t>(__builtin_popcountll(old_labels));
      if (parts > 1) {
        push_event(MorphologyEvent::Kind::merge, root_label_[i], parts, members, sample);
      }
    }
  }
}

std::size_t Clustering::latest_events(std::span<MorphologyEvent> out) const {
  if (events_.empty()) {
    return 0;
  }
  const std::uint64_t kept = events_total_ < events_.size() ? events_total_ : events_.size();
  std::size_t written = 0;
  for (std::uint64_t s = events_total_ - kept + 1; s <= events_total_ && written < out.size(); ++s) {
    out[written++] = events_[static_cast<std::size_t>((s - 1) % events_.size())];
  }
  return written;
}

}  // namespace bodyschema::dsp
