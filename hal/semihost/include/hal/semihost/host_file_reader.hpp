// HostFileReader: a file on the semihosting host (QEMU's working machine, or the PC
// running openocd) as a ByteReader, so CsvStreamSource can replay a recording stored
// there. Arm targets only (semihosting.hpp).
//
// Each read() is one SYS_READ trap, so give the parser a read buffer of a few hundred
// bytes rather than reading byte by byte. Memory: one handle. Not interrupt-safe.
#pragma once

#include <cstdint>
#include <span>

#include "hal/semihost/byte_reader.hpp"
#include "hal/semihost/semihosting.hpp"

namespace bodyschema::hal::semihost {

class HostFileReader final : public ByteReader {
 public:
  HostFileReader() = default;
  ~HostFileReader() { close(); }

  /// Opens `path` (absolute, or relative to the host's working directory) for reading.
  /// false: it does not exist or cannot be read (error_number() has the host's errno).
  bool open(const char* path) {
    close();
    handle_ = semihost::open(path, OpenMode::read_binary);
    return handle_ >= 0;
  }
  void close() {
    if (handle_ >= 0) (void)semihost::close(handle_);
    handle_ = -1;
  }
  [[nodiscard]] bool is_open() const { return handle_ >= 0; }

  std::int32_t read(std::span<std::byte> buffer) override {
    return handle_ < 0 ? -1 : semihost::read(handle_, buffer);
  }
  bool seek(std::uint32_t offset) override {
    return handle_ >= 0 && semihost::seek(handle_, offset) == 0;
  }

 private:
  int handle_ = -1;
};

}  // namespace bodyschema::hal::semihost
