// ByteReader: a readable, seekable byte stream, so that the recorded-stream parser
// (csv_stream_source.hpp) does not care where the bytes come from: a host file through
// semihosting on the MCU (HostFileReader, host_file_reader.hpp), a memory buffer in
// tests or a stream linked into flash (MemoryReader, below).
//
// No heap; not interrupt-safe (the parser calls it from the main loop).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>

namespace bodyschema::hal::semihost {

class ByteReader {
 public:
  ByteReader(const ByteReader&) = delete;
  ByteReader& operator=(const ByteReader&) = delete;

  /// Reads up to buffer.size() bytes; returns how many, 0 at end of stream, -1 on error.
  [[nodiscard]] virtual std::int32_t read(std::span<std::byte> buffer) = 0;
  /// Moves to `offset` bytes from the start; false on error.
  [[nodiscard]] virtual bool seek(std::uint32_t offset) = 0;

 protected:
  ByteReader() = default;
  // Non-virtual: readers are never deleted through this interface (no operator delete
  // in the heap-free images).
  ~ByteReader() = default;
};

/// Bytes in memory. `chunk` limits each read() (tests use it to split lines across
/// reads); 0 means no limit.
class MemoryReader final : public ByteReader {
 public:
  explicit MemoryReader(std::span<const std::byte> data, std::size_t chunk = 0)
      : data_(data), chunk_(chunk) {}

  std::int32_t read(std::span<std::byte> buffer) override {
    std::size_t n = std::min(buffer.size(), data_.size() - position_);
    if (chunk_ != 0) n = std::min(n, chunk_);
    std::copy_n(data_.data() + position_, n, buffer.data());
    position_ += n;
    return static_cast<std::int32_t>(n);
  }
  bool seek(std::uint32_t offset) override {
    if (offset > data_.size()) return false;
    position_ = offset;
    return true;
  }

 private:
  std::span<const std::byte> data_;
  std::size_t chunk_;
  std::size_t position_ = 0;
};

}  // namespace bodyschema::hal::semihost
