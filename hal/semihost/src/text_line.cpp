#include "hal/semihost/text_line.hpp"

#include <algorithm>
#include <limits>

namespace bodyschema::hal::semihost {

TextWriter::TextWriter(std::span<char> storage) : storage_(storage) { clear(); }

void TextWriter::clear() {
  size_ = 0;
  truncated_ = false;
  if (!storage_.empty()) storage_[0] = '\0';
}

TextWriter& TextWriter::operator<<(std::string_view text) {
  if (storage_.empty()) {
    truncated_ = truncated_ || !text.empty();
    return *this;
  }
  const std::size_t room = storage_.size() - 1 - size_;
  const std::size_t n = std::min(room, text.size());
  std::copy_n(text.data(), n, storage_.data() + size_);
  size_ += n;
  storage_[size_] = '\0';
  truncated_ = truncated_ || n < text.size();
  return *this;
}

TextWriter& TextWriter::write_unsigned(std::uint64_t value) {
  std::array<char, 20> digits{};  // 2^64 - 1 has 20 decimal digits
  std::size_t n = 0;
  // 64-bit division is a library call on the Cortex-M4; stay in 32 bits when possible.
  while (value > std::numeric_limits<std::uint32_t>::max()) {
    digits[digits.size() - 1 - n++] = static_cast<char>('0' + value % 10U);
    value /= 10U;
  }
  auto low = static_cast<std::uint32_t>(value);
  do {
    digits[digits.size() - 1 - n++] = static_cast<char>('0' + low % 10U);
    low /= 10U;
  } while (low != 0U);
  return *this << std::string_view(digits.data() + digits.size() - n, n);
}

TextWriter& TextWriter::write_signed(std::int64_t value) {
  if (value < 0) {
    *this << '-';
    // Negate in unsigned arithmetic: -INT64_MIN does not fit an int64_t.
    return write_unsigned(0U - static_cast<std::uint64_t>(value));
  }
  return write_unsigned(static_cast<std::uint64_t>(value));
}

TextWriter& TextWriter::operator<<(Hex value) {
  const unsigned digits = std::clamp<unsigned>(value.digits, 1U, 16U);
  std::array<char, 18> text{'0', 'x'};
  for (unsigned i = 0; i < digits; ++i) {
    const auto nibble = static_cast<unsigned>((value.value >> (4U * (digits - 1U - i))) & 0xFU);
    text[2 + i] = "0123456789abcdef"[nibble];
  }
  return *this << std::string_view(text.data(), 2 + digits);
}

TextWriter& TextWriter::operator<<(Fixed value) {
  float x = value.value;
  if (x != x) return *this << "nan";
  if (x < 0.0f) {
    *this << '-';
    x = -x;
  }
  if (x > std::numeric_limits<float>::max()) return *this << "inf";

  const unsigned decimals = std::min<unsigned>(value.decimals, 6U);
  int exponent = 0;
  if (x >= 1e9f) {
    // Scientific: bring the mantissa into [1, 10). Repeated division loses a few ulps,
    // which is fine for a diagnostic print.
    while (x >= 10.0f) {
      x /= 10.0f;
      ++exponent;
    }
  }
  std::uint32_t scale = 1;
  for (unsigned i = 0; i < decimals; ++i) scale *= 10U;
  // x < 1e9 here, so the integer part fits 32 bits (converting a float to 64 bits
  // would pull in double-precision library code).
  auto whole = static_cast<std::uint32_t>(x);
  auto fraction = static_cast<std::uint32_t>(
      (x - static_cast<float>(whole)) * static_cast<float>(scale) + 0.5f);
  if (fraction >= scale) {  // rounded up to the next whole number
    fraction -= scale;
    ++whole;
  }
  write_unsigned(whole);
  if (decimals > 0) {
    std::array<char, 7> text{'.'};
    for (unsigned i = decimals; i > 0; --i) {
      text[i] = static_cast<char>('0' + fraction % 10U);
      fraction /= 10U;
    }
    *this << std::string_view(text.data(), 1 + decimals);
  }
  if (exponent != 0) *this << 'e' << exponent;
  return *this;
}

}  // namespace bodyschema::hal::semihost
