// CanFrame: one CAN 2.0 or CAN FD frame, independent of any driver's struct, so the
// protocol code builds for the MCU (bxCAN/FDCAN drivers) and for Linux (SocketCAN,
// candump logs) alike.
//
// Memory: 72 bytes. Plain data: safe to copy from an interrupt into a queue.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace bodyschema::hal::can {

inline constexpr std::size_t kClassicMaxLen = 8;
inline constexpr std::size_t kFdMaxLen = 64;
inline constexpr std::uint32_t kStandardIdMask = 0x7FFU;
inline constexpr std::uint32_t kExtendedIdMask = 0x1FFFFFFFU;
/// A receive time that is not known.
inline constexpr std::uint64_t kNoTime = ~std::uint64_t{0};

/// CanFrame::flags bits.
enum FrameFlag : std::uint8_t {
  kExtended = 1U << 0,  ///< 29-bit identifier
  kFd = 1U << 1,        ///< CAN FD frame (up to 64 bytes)
  kBrs = 1U << 2,       ///< FD: bit rate switch (candump flag 1)
  kEsi = 1U << 3,       ///< FD: error state indicator (candump flag 2)
  kRemote = 1U << 4,    ///< remote transmission request (classic only)
  kError = 1U << 5,     ///< SocketCAN error frame: id holds the error class bits
};

struct CanFrame {
  std::uint32_t id = 0;       ///< identifier without flag bits (error class for kError)
  std::uint8_t len = 0;       ///< payload bytes: 0-8 classic, an FD length for kFd
  std::uint8_t flags = 0;     ///< FrameFlag bits
  std::uint8_t len8_dlc = 0;  ///< classic len 8 only: a raw DLC 9-15 sent on the wire, else 0
  std::array<std::uint8_t, kFdMaxLen> data{};

  [[nodiscard]] constexpr bool extended() const { return (flags & kExtended) != 0; }
  [[nodiscard]] constexpr bool fd() const { return (flags & kFd) != 0; }
  [[nodiscard]] constexpr bool remote() const { return (flags & kRemote) != 0; }
  [[nodiscard]] constexpr bool error() const { return (flags & kError) != 0; }
};

/// True for the payload lengths a CAN FD frame can have: 0-8, 12, 16, 20, 24, 32, 48, 64.
[[nodiscard]] constexpr bool is_fd_length(std::size_t len) {
  return len <= 8 || len == 12 || len == 16 || len == 20 || len == 24 || len == 32 ||
         len == 48 || len == 64;
}

/// The smallest CAN FD payload length that holds `len` bytes (len <= 64).
[[nodiscard]] constexpr std::uint8_t fd_length_for(std::size_t len) {
  constexpr std::uint8_t kSteps[] = {8, 12, 16, 20, 24, 32, 48, 64};
  if (len <= 8) return static_cast<std::uint8_t>(len);
  for (const std::uint8_t s : kSteps) {
    if (len <= s) return s;
  }
  return 64;
}

/// DLC code (0-15) of a payload length; FD lengths map to 9-15.
[[nodiscard]] constexpr std::uint8_t dlc_for_length(std::size_t len) {
  constexpr std::uint8_t kLen[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  for (std::uint8_t d = 0; d < 16; ++d) {
    if (kLen[d] >= len) return d;
  }
  return 15;
}

}  // namespace bodyschema::hal::can
