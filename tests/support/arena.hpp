// Test support: caller-owned arenas on the heap of a test, aligned as dsp/ requires.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "dsp/arena.hpp"

namespace bodyschema::test {

/// `bytes` of `storage` from its first kArenaAlignment-aligned byte; `storage` must
/// hold bytes + kArenaAlignment (see storage_for()).
inline std::span<std::byte> aligned_arena(std::vector<std::byte>& storage, std::size_t bytes) {
  auto* p = storage.data();
  const auto offset = (dsp::kArenaAlignment - reinterpret_cast<std::uintptr_t>(p) % dsp::kArenaAlignment) %
                      dsp::kArenaAlignment;
  return {p + offset, bytes};
}

/// Storage for an arena of `bytes`, with room to align it.
inline std::vector<std::byte> storage_for(std::size_t bytes) {
  return std::vector<std::byte>(bytes + dsp::kArenaAlignment);
}

}  // namespace bodyschema::test
