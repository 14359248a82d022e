// SampleSource: where frames of light-sensor ADC codes come from.
//
// One interface, one folder per backend (hal/<backend>/): the host simulator
// (host_sim/), recorded streams (hal/replay/), SocketCAN (hal/socketcan/), libgpiod
// (hal/gpiod/), the STM32F4 ADC+DMA driver (hal/stm32f4/) and QEMU semihosting
// (hal/semihost/). A program picks a backend by linking it; the firmware main loop
// only sees this interface.
//
// Contract for every backend:
//   - read() fills one frame per sample instant, in time order, and never allocates.
//   - A sample that did not arrive (lost CAN frame, dropped event) is marked in
//     SampleFrame::missing; it is never silently replaced by its neighbour.
//   - Malformed input is counted in stats() and skipped; what was already received
//     is kept. last_error() names the problem and the fix.
// Memory: a frame is 144 bytes. Not interrupt-safe: call from the main loop.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace bodyschema::hal {

/// Largest body the whole stack supports (dsp/ accepts up to the same number).
inline constexpr std::size_t kMaxSensors = 64;

/// One sample instant: an ADC code per sensor.
struct SampleFrame {
  std::uint64_t t_us = 0;      ///< sample instant, microseconds on the source's clock
  std::uint64_t missing = 0;   ///< bit k set: sensor k has no sample at this instant
  std::uint16_t sensor_count = 0;
  std::array<std::uint16_t, kMaxSensors> codes{};  ///< valid for sensor_count entries

  [[nodiscard]] bool is_missing(std::size_t sensor) const {
    return ((missing >> sensor) & 1U) != 0U;
  }
};

enum class ReadStatus : std::uint8_t {
  ok,             ///< a frame was written
  no_data_yet,    ///< nothing is ready now (non-blocking backends); try again
  end_of_stream,  ///< a finite source (simulation, recording) is exhausted
  error,          ///< the source cannot continue; see last_error()
};

/// Counters every backend keeps. Monotonic; never reset behind the caller's back.
struct SourceStats {
  std::uint64_t frames = 0;            ///< frames delivered through read()
  std::uint64_t samples_missing = 0;   ///< sensor samples marked missing
  std::uint64_t gaps = 0;              ///< discontinuities (lost frames, time jumps)
  std::uint64_t malformed = 0;         ///< inputs rejected as malformed
  std::uint64_t overruns = 0;          ///< inputs dropped because a queue was full
  /// Timestamp jitter (recorded streams): samples taken into their slot of the sample
  /// grid although their time was off it by less than half a period, and the largest
  /// such deviation.
  std::uint64_t off_grid = 0;
  std::uint64_t max_jitter_us = 0;
};

class SampleSource {
 public:
  SampleSource(const SampleSource&) = delete;
  SampleSource& operator=(const SampleSource&) = delete;

  [[nodiscard]] virtual std::uint16_t sensor_count() const = 0;
  [[nodiscard]] virtual std::uint32_t sample_period_us() const = 0;
  [[nodiscard]] virtual std::uint8_t adc_bits() const = 0;

  /// Fill `out` with the next sample instant.
  virtual ReadStatus read(SampleFrame& out) = 0;

  [[nodiscard]] virtual const SourceStats& stats() const = 0;
  /// Human-readable description of the last error, "" when there is none.
  [[nodiscard]] virtual const char* last_error() const = 0;

 protected:
  SampleSource() = default;
  // Non-virtual and protected: nobody deletes a source through this interface, and a
  // virtual destructor would pull operator delete into heap-free firmware images.
  ~SampleSource() = default;
};

}  // namespace bodyschema::hal
