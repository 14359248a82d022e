// Stack high-water mark by painting: the reset handler fills the whole stack with
// kStackPaintWord before anything runs on it; the deepest word no longer holding the
// pattern marks the most stack ever used.
//
// The stack is the .stack section of mps2_an386.ld (default 64 KB, at the bottom of
// RAM). A value that happens to equal the pattern makes the mark at most that word too
// low, which is why the pattern is not a small number. Exceptions use the same (main)
// stack, so their frames are included. Cost: O(stack size) reads; call it rarely.
#pragma once

#include <cstddef>
#include <cstdint>

namespace bodyschema::hal::mps2_an386 {

inline constexpr std::uint32_t kStackPaintWord = 0xA5C3'5AC3;

/// Size of the stack region in bytes.
[[nodiscard]] std::size_t stack_size_bytes();
/// Most stack used since reset, in bytes (a multiple of 4).
[[nodiscard]] std::size_t stack_high_water_bytes();

}  // namespace bodyschema::hal::mps2_an386
