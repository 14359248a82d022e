#include "hal/mps2_an386/stack_usage.hpp"

// Bounds of the .stack section (mps2_an386.ld).
extern "C" std::uint32_t __stack_start[];
extern "C" std::uint32_t __stack_end[];

// The reset handler paints the stack in assembly before anything uses it and reads the
// pattern from here, so both sides use the same value.
extern "C" const std::uint32_t bodyschema_stack_paint_word =
    bodyschema::hal::mps2_an386::kStackPaintWord;

namespace bodyschema::hal::mps2_an386 {

std::size_t stack_size_bytes() {
  return static_cast<std::size_t>(__stack_end - __stack_start) * sizeof(std::uint32_t);
}

std::size_t stack_high_water_bytes() {
  // The stack grows down from __stack_end: the first word from the bottom that lost its
  // paint is the deepest one ever written.
  const volatile std::uint32_t* word = __stack_start;
  while (word < __stack_end && *word == kStackPaintWord) ++word;
  return static_cast<std::size_t>(__stack_end - word) * sizeof(std::uint32_t);
}

}  // namespace bodyschema::hal::mps2_an386
