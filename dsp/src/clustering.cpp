#include "dsp/clustering.hpp"

namespace bodyschema::dsp {

namespace {
constexpr std::uint8_t kNone = 0xFF;
}

bool Clustering::init(std::size_t sensors, Arena& arena) {
  parent_ = arena.take<std::uint8_t>(sensors);
  labels_ = arena.take<std::uint8_t>(sensors);
  root_label_ = arena.take<std::uint8_t>(sensors);
  label_taken_ = arena.take<std::uint8_t>(sensors);
  votes_ = arena.take<std::uint16_t>(sensors);
  majority_ = arena.take<std::uint8_t>(sensors);
  majority_votes_ = arena.take<std::uint16_t>(sensors);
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

std::size_t Clustering::update(std::span<const float> similarity, float epsilon) {
  for (std::size_t i = 0; i < n_; ++i) {
    parent_[i] = static_cast<std::uint8_t>(i);
    root_label_[i] = kNone;
    label_taken_[i] = 0;
  }
  for (std::size_t j = 1; j < n_; ++j) {
    for (std::size_t i = 0; i < j; ++i) {
      if (similarity[i * n_ + j] > epsilon) {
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
      }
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
  for (std::size_t i = 0; i < n_; ++i) {
    labels_[i] = root_label_[find(static_cast<std::uint8_t>(i))];
  }
  return count_;
}

}  // namespace bodyschema::dsp
