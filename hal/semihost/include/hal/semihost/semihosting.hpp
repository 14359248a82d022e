// Arm semihosting: console output, host files, the command line and the exit status,
// through the debugger or QEMU (Arm "Semihosting for AArch32 and AArch64", v2.0).
// Any Cortex-M: QEMU's mps2-an386 (-semihosting-config enable=on), or a board under
// openocd ("arm semihosting enable"). Builds for Arm targets only (BKPT 0xAB).
//
// Each call is one BKPT 0xAB trap; the host does the work while the guest is stopped, so
// a call costs microseconds of host time but almost nothing in guest instructions (one
// instruction plus the argument set-up under -icount). No heap, no state, no buffering.
// Not interrupt-safe in general (the host may interleave output), and only usable with a
// semihosting host attached: on bare hardware without a debugger BKPT faults.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace bodyschema::hal::semihost {

/// Operation numbers (semihosting spec, section 6).
enum class Operation : std::uint32_t {
  open = 0x01,
  close = 0x02,
  write_char = 0x03,
  write0 = 0x04,
  write = 0x05,
  read = 0x06,
  seek = 0x0A,
  flen = 0x0C,
  clock = 0x10,
  error_number = 0x13,
  get_cmdline = 0x15,
  exit = 0x18,
  exit_extended = 0x20,
};

/// SYS_OPEN modes: the index of the ISO C fopen() mode string.
enum class OpenMode : std::uint32_t {
  read = 0,          ///< "r"
  read_binary = 1,   ///< "rb"
  write = 4,         ///< "w"
  write_binary = 5,  ///< "wb"
  append = 8,        ///< "a"
};

/// Exit reasons (ADP_Stopped_*).
inline constexpr std::uint32_t kApplicationExit = 0x20026;
inline constexpr std::uint32_t kRunTimeErrorUnknown = 0x20023;

/// Raw call: r0 = operation, r1 = argument (a value or the address of a parameter
/// block); returns r0.
std::int32_t call(Operation operation, std::uintptr_t argument);

/// Writes a NUL-terminated string to the host console (SYS_WRITE0).
void write0(const char* text);
/// Writes `text` (no terminator needed) to the host console.
void write(std::string_view text);
/// Writes `text` and a newline.
void write_line(std::string_view text);

/// Opens a host file; returns a handle >= 0, or -1 (see error_number()). The special
/// path ":tt" is the console. Relative paths are relative to the host's working
/// directory, so pass absolute ones.
[[nodiscard]] int open(const char* path, OpenMode mode);
/// Returns 0, or -1 on error.
int close(int handle);
/// Returns the bytes written (less than data.size() on error).
std::size_t write(int handle, std::span<const std::byte> data);
/// Returns the bytes read, 0 at end of file, or -1 on error.
[[nodiscard]] std::int32_t read(int handle, std::span<std::byte> buffer);
/// Moves the file position to `offset` bytes from the start; returns 0, or -1.
int seek(int handle, std::uint32_t offset);
/// Length of an open file in bytes, or -1.
[[nodiscard]] std::int32_t file_length(int handle);

/// The host's errno after the last failed call (SYS_ERRNO).
[[nodiscard]] int error_number();
/// Centiseconds since the program started, host time (SYS_CLOCK); -1 if unsupported.
[[nodiscard]] std::int32_t clock_centiseconds();

/// Copies the command line (arguments separated by spaces, NUL-terminated) into
/// `buffer`; returns its length, or -1 if it does not fit or the host has none.
/// qemu-run.sh passes the image name first, then the arguments after "--".
[[nodiscard]] std::int32_t command_line(std::span<char> buffer);

/// Ends the program with `code` as the host's exit status (SYS_EXIT_EXTENDED,
/// ADP_Stopped_ApplicationExit). A host without the extended call only learns
/// success (code 0) or failure. Never returns.
[[noreturn]] void exit(int code);

/// An open host file, closed when it goes out of scope.
class File {
 public:
  File(const char* path, OpenMode mode) : handle_(open(path, mode)) {}
  ~File() {
    if (is_open()) close(handle_);
  }
  File(const File&) = delete;
  File& operator=(const File&) = delete;

  [[nodiscard]] bool is_open() const { return handle_ >= 0; }
  [[nodiscard]] int handle() const { return handle_; }
  [[nodiscard]] std::int32_t length() const { return file_length(handle_); }
  [[nodiscard]] std::int32_t read(std::span<std::byte> buffer) const {
    return semihost::read(handle_, buffer);
  }
  std::size_t write(std::span<const std::byte> data) const {
    return semihost::write(handle_, data);
  }
  [[nodiscard]] bool seek(std::uint32_t offset) const { return semihost::seek(handle_, offset) == 0; }

 private:
  int handle_;
};

}  // namespace bodyschema::hal::semihost
