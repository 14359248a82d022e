// Arena: carves the caller's buffer into the estimator's arrays at init().
//
// The core never allocates. Every component states its memory as a constexpr
// function of the configuration (required_bytes) and takes its arrays from an
// Arena in the same order at init(). Each array starts on a kArenaAlignment boundary
// so SIMD loads of a pair's lag sums never straddle a cache line.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace bodyschema::dsp {

inline constexpr std::size_t kArenaAlignment = 32;

[[nodiscard]] constexpr std::size_t align_up(std::size_t bytes, std::size_t alignment) {
  return (bytes + alignment - 1) / alignment * alignment;
}

/// Bytes one array of `count` T takes in an arena, padding included.
template <typename T>
[[nodiscard]] constexpr std::size_t arena_bytes(std::size_t count) {
  return align_up(count * sizeof(T), kArenaAlignment);
}

class Arena {
 public:
  Arena() = default;
  explicit Arena(std::span<std::byte> buffer) : buffer_(buffer) {}

  /// `count` zero-initialised T, or an empty span (and failed() == true) when the
  /// buffer is exhausted. T must be an implicit-lifetime type (integers, floats).
  template <typename T>
  std::span<T> take(std::size_t count) {
    const std::size_t bytes = arena_bytes<T>(count);
    if (failed_ || buffer_.size() - used_ < bytes) {
      failed_ = true;
      return {};
    }
    std::byte* start = buffer_.data() + used_;
    used_ += bytes;
    for (std::size_t k = 0; k < bytes; ++k) {
      start[k] = std::byte{0};
    }
    return {reinterpret_cast<T*>(start), count};
  }

  [[nodiscard]] bool failed() const { return failed_; }
  [[nodiscard]] std::size_t used() const { return used_; }

  [[nodiscard]] static bool aligned(std::span<std::byte> buffer) {
    return reinterpret_cast<std::uintptr_t>(buffer.data()) % kArenaAlignment == 0;
  }

 private:
  std::span<std::byte> buffer_{};
  std::size_t used_ = 0;
  bool failed_ = false;
};

}  // namespace bodyschema::dsp
