// TextLine<N>: a fixed-capacity line of text built with <<, for printing numbers where
// there is no printf (newlib's float formatting allocates, and the images have no heap).
//
//   TextLine<80> line;
//   line << "ticks " << ticks << ", sum " << fixed(sum, 4) << ", reg " << hex(value);
//   semihost::write_line(line.view());
//
// TextWriter is the capacity-erased view that does the formatting, so the code is not
// instantiated per capacity. Output that does not fit is cut off and truncated() is set.
// Memory: N + 1 bytes plus three words; no heap. Interrupt-safe on distinct objects.
// Cost: O(characters written); floats use single-precision arithmetic only.
// Portable (no Arm code): it builds for the host too, for the tests.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <type_traits>

namespace bodyschema::hal::semihost {

/// Unsigned value printed in hex, "0x" and `digits` digits (1..16).
struct Hex {
  std::uint64_t value;
  std::uint8_t digits;
};
[[nodiscard]] constexpr Hex hex(std::uint32_t value) { return {value, 8}; }

/// Float printed with `decimals` digits after the point (0..6); scientific from 1e9 up.
struct Fixed {
  float value;
  std::uint8_t decimals;
};
[[nodiscard]] constexpr Fixed fixed(float value, std::uint8_t decimals = 3) {
  return {value, decimals};
}

class TextWriter {
 public:
  /// Writes into `storage`, which holds storage.size() - 1 characters and a NUL.
  explicit TextWriter(std::span<char> storage);
  TextWriter(const TextWriter&) = delete;
  TextWriter& operator=(const TextWriter&) = delete;

  TextWriter& operator<<(std::string_view text);
  TextWriter& operator<<(const char* text) { return *this << std::string_view(text); }
  TextWriter& operator<<(char c) { return *this << std::string_view(&c, 1); }
  template <typename Integer>
    requires(std::is_integral_v<Integer> && !std::is_same_v<Integer, bool> &&
             !std::is_same_v<Integer, char>)
  TextWriter& operator<<(Integer value) {
    if constexpr (std::is_signed_v<Integer>) {
      return write_signed(static_cast<std::int64_t>(value));
    } else {
      return write_unsigned(static_cast<std::uint64_t>(value));
    }
  }
  TextWriter& operator<<(Hex value);
  TextWriter& operator<<(Fixed value);

  void clear();
  [[nodiscard]] const char* c_str() const { return storage_.data(); }
  [[nodiscard]] std::string_view view() const { return {storage_.data(), size_}; }
  [[nodiscard]] bool truncated() const { return truncated_; }

 private:
  TextWriter& write_signed(std::int64_t value);
  TextWriter& write_unsigned(std::uint64_t value);

  std::span<char> storage_;
  std::size_t size_ = 0;
  bool truncated_ = false;
};

namespace detail {
// Base-from-member: the storage must exist before TextWriter is given a view of it.
template <std::size_t Capacity>
struct TextStorage {
  std::array<char, Capacity + 1> chars{};  // Capacity characters + NUL
};
}  // namespace detail

template <std::size_t Capacity>
class TextLine : private detail::TextStorage<Capacity>, public TextWriter {
 public:
  static_assert(Capacity > 0, "a TextLine holds at least one character");
  TextLine() : detail::TextStorage<Capacity>{}, TextWriter(this->chars) {}
};

}  // namespace bodyschema::hal::semihost
