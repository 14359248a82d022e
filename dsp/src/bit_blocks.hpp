// BlockBits: a bit set of lags filled 8 lags at a time, as the AVX2 kernels produce them
// (one movemask per block), kept a word at a time in a register: one store per 64 lags
// instead of a read-modify-write per block (a store-to-load chain).
#pragma once

#include <cstddef>
#include <cstdint>

namespace bodyschema::dsp::detail {

class BlockBits {
 public:
  /// `words` zeroed by the caller, large enough for every index added.
  explicit BlockBits(std::uint64_t* words) : words_(words) {}

  /// The 8 bits of indices [at, at + 8); blocks in increasing order, 8 apart, from any
  /// start (a block may straddle two words).
  void add(std::size_t at, std::uint64_t mask8) {
    const std::size_t shift = at % 64;
    word_ |= mask8 << shift;
    if (shift >= 56) {  // this word is complete; what spills starts the next
      words_[at / 64] |= word_;
      word_ = mask8 >> (64 - shift);
    }
  }

  /// Stores the word in progress; `end` is the index after the last block added.
  void finish(std::size_t end) {
    if (word_ != 0) words_[end / 64] |= word_;  // (nothing pending: end may be past the set)
  }

 private:
  std::uint64_t* words_;
  std::uint64_t word_ = 0;
};

}  // namespace bodyschema::dsp::detail
