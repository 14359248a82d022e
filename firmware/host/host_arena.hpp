// HostArena: the estimator's caller-owned memory on a host, allocated once at start-up
// and aligned as dsp/ requires (the host programs bodyschema, bodyschema-can and
// bodyschema-gpio; targets use a static buffer instead).
#pragma once

#include <cstddef>
#include <memory>
#include <span>
#include <vector>

#include "dsp/arena.hpp"

namespace bodyschema::firmware {

struct HostArena {
  std::vector<std::byte> storage;
  /// `bytes` zeroed bytes at kArenaAlignment; valid until the next call.
  std::span<std::byte> span(std::size_t bytes) {
    storage.assign(bytes + dsp::kArenaAlignment, std::byte{0});
    void* p = storage.data();
    std::size_t space = storage.size();
    std::align(dsp::kArenaAlignment, bytes, p, space);
    return {static_cast<std::byte*>(p), bytes};
  }
};

}  // namespace bodyschema::firmware
