// DmaFrameRing: the bookkeeping between a circular DMA buffer of ADC scans and the main
// loop, without any register: the host tests drive it with a simulated DMA
// (tests/target/adc_dma_bookkeeping_test.cpp), AdcDmaSource drives it from the DMA
// interrupts on the STM32F4.
//
// The buffer holds two halves of F frames of n codes each. The DMA fills it circularly
// and interrupts at half transfer and at transfer complete; each interrupt calls
// on_half_complete(), which only increments a counter. The main loop then reads frame
// f (in half g = f / F) while the DMA writes the other half:
//
//   completed halves c:  g >= c      the half is not written yet        -> no_data_yet
//                        g == c - 1  the DMA is in the other half       -> copy it
//                        g <= c - 2  the DMA has come round and is       -> lost
//                                    overwriting (or has overwritten) it
//
// and checks again after copying (a seqlock: the copy may have been torn by a DMA that
// came round during it). A lost frame is never replaced by stale or torn codes: it is
// delivered in its place with every sensor marked missing (SampleSource contract),
// counted in stats().overruns (frames) and stats().gaps (runs of lost frames). Frame
// times are f x period: the timer that triggers the ADC is the clock.
//
// Memory: the caller's buffer (2 F n codes, e.g. 2 x 8 x 12 x 2 = 384 bytes) plus 64
// bytes. Cost: read() O(n); on_half_complete() one atomic increment.
// Interrupt safety: on_half_complete() from one interrupt; everything else from the
// main loop. Single core, no data cache (Cortex-M4): the DMA's writes are visible once
// the counter says so; compiler barriers keep the copy between the two checks.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>

#include "hal/sample_source.hpp"

namespace bodyschema::hal::stm32f4 {

class DmaFrameRing {
 public:
  enum class FrameState : std::uint8_t { pending, ready, lost };

  /// Where frame `frame` stands when `completed_halves` halves are done (F = frames_per_half).
  [[nodiscard]] static constexpr FrameState classify(std::uint64_t frame, std::uint64_t completed_halves,
                                                     std::size_t frames_per_half) {
    const std::uint64_t half = frame / frames_per_half;
    if (half >= completed_halves) return FrameState::pending;
    return half + 1 == completed_halves ? FrameState::ready : FrameState::lost;
  }

  /// Codes the buffer must hold: two halves of frames_per_half frames of `sensors` codes.
  [[nodiscard]] static constexpr std::size_t buffer_codes(std::size_t frames_per_half, std::size_t sensors) {
    return 2 * frames_per_half * sensors;
  }

  DmaFrameRing() = default;

  /// Uses `buffer` (buffer_codes(F, n) codes; what the DMA writes). Codes are masked to
  /// `adc_bits`. false if a size is zero, n > kMaxSensors or the buffer is too small.
  bool init(std::span<const std::uint16_t> buffer, std::size_t frames_per_half, std::size_t sensors,
            std::uint32_t period_us, std::uint8_t adc_bits = 12);

  /// From the DMA interrupt: one more half is complete (half transfer, then transfer
  /// complete, alternately).
  void on_half_complete() { completed_.fetch_add(1, std::memory_order_release); }

  /// The next frame in order (see the class comment); no_data_yet when it is not written.
  ReadStatus read(SampleFrame& out);

  [[nodiscard]] const SourceStats& stats() const { return stats_; }
  [[nodiscard]] std::uint64_t next_frame() const { return next_frame_; }
  [[nodiscard]] std::uint32_t completed_halves() const {
    return completed_.load(std::memory_order_acquire);
  }

 private:
  ReadStatus deliver_lost(SampleFrame& out);

  std::span<const std::uint16_t> buffer_{};
  std::size_t frames_per_half_ = 0;
  std::size_t sensors_ = 0;
  std::uint32_t period_us_ = 0;
  std::uint16_t code_mask_ = 0x0FFF;
  std::atomic<std::uint32_t> completed_{0};
  std::uint64_t next_frame_ = 0;
  bool in_loss_ = false;
  SourceStats stats_{};
};

}  // namespace bodyschema::hal::stm32f4
