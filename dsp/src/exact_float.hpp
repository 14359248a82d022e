// float of an exact int64, rounded once to nearest even: the same value as
// static_cast<float>(v), without the library call a core with no double unit makes.
//
// The 32 most significant bits of |v| go through the FPU's 32-bit conversion, with a
// sticky bit OR-ed into bit 0 for whatever was below them (so that a tie is a tie only
// when everything below the rounding point is zero); the result is then scaled by an
// exact power of two. Cost: about 15 instructions on a Cortex-M4, the same for every v.
#pragma once

#include <bit>
#include <cstdint>

namespace bodyschema::dsp::detail {

[[nodiscard]] inline float exact_float(std::int64_t v) {
  const bool negative = v < 0;
  const std::uint64_t magnitude =
      negative ? 0U - static_cast<std::uint64_t>(v) : static_cast<std::uint64_t>(v);
  const auto high = static_cast<std::uint32_t>(magnitude >> 32U);
  const auto low = static_cast<std::uint32_t>(magnitude);
  float f;
  if (high == 0) {
    f = static_cast<float>(low);  // one correctly rounded conversion
  } else {
    const auto shift = static_cast<unsigned>(std::countl_zero(high));  // 0 .. 31
    const std::uint32_t top = (high << shift) | (shift == 0 ? 0U : low >> (32U - shift));
    const std::uint32_t sticky = (low << shift) != 0 ? 1U : 0U;
    // 2^(32 - shift): exact, and the product of a float and a power of two is exact.
    const float scale = std::bit_cast<float>((127U + 32U - shift) << 23U);
    f = static_cast<float>(top | sticky) * scale;
  }
  return negative ? -f : f;
}

}  // namespace bodyschema::dsp::detail
