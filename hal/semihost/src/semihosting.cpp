#include "hal/semihost/semihosting.hpp"

#include <algorithm>
#include <array>

namespace bodyschema::hal::semihost {

std::int32_t call(Operation operation, std::uintptr_t argument) {
  std::int32_t result;
  // The host reads r0/r1 and the parameter block behind r1, and may write memory
  // (SYS_READ, SYS_GET_CMDLINE): hence the "memory" clobber.
  asm volatile(
      "mov r0, %[op]\n\t"
      "mov r1, %[arg]\n\t"
      "bkpt 0xAB\n\t"
      "mov %[result], r0"
      : [result] "=r"(result)
      : [op] "r"(static_cast<std::uint32_t>(operation)), [arg] "r"(argument)
      : "r0", "r1", "memory");
  return result;
}

namespace {

std::int32_t call_with_block(Operation operation, const void* block) {
  return call(operation, reinterpret_cast<std::uintptr_t>(block));
}

std::uint32_t word(const void* pointer) {
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(pointer));
}

}  // namespace

void write0(const char* text) { call_with_block(Operation::write0, text); }

void write(std::string_view text) {
  // SYS_WRITE0 needs a terminator; copy through a small buffer rather than keep a
  // console handle open.
  std::array<char, 65> chunk{};
  while (!text.empty()) {
    const std::size_t n = std::min(text.size(), chunk.size() - 1);
    std::copy_n(text.data(), n, chunk.data());
    chunk[n] = '\0';
    write0(chunk.data());
    text.remove_prefix(n);
  }
}

void write_line(std::string_view text) {
  write(text);
  write0("\n");
}

int open(const char* path, OpenMode mode) {
  const std::array<std::uint32_t, 3> block = {
      word(path), static_cast<std::uint32_t>(mode),
      static_cast<std::uint32_t>(std::string_view(path).size())};
  return static_cast<int>(call_with_block(Operation::open, block.data()));
}

int close(int handle) {
  const std::array<std::uint32_t, 1> block = {static_cast<std::uint32_t>(handle)};
  return static_cast<int>(call_with_block(Operation::close, block.data()));
}

std::size_t write(int handle, std::span<const std::byte> data) {
  const std::array<std::uint32_t, 3> block = {static_cast<std::uint32_t>(handle), word(data.data()),
                                              static_cast<std::uint32_t>(data.size())};
  // The host returns the number of bytes it did NOT write.
  const auto not_written =
      static_cast<std::uint32_t>(call_with_block(Operation::write, block.data()));
  return not_written > data.size() ? 0 : data.size() - not_written;
}

std::int32_t read(int handle, std::span<std::byte> buffer) {
  const std::array<std::uint32_t, 3> block = {static_cast<std::uint32_t>(handle),
                                              word(buffer.data()),
                                              static_cast<std::uint32_t>(buffer.size())};
  // The host returns the number of bytes it did NOT fill: buffer.size() at end of file.
  const std::int32_t not_read = call_with_block(Operation::read, block.data());
  if (not_read < 0 || static_cast<std::size_t>(not_read) > buffer.size()) return -1;
  return static_cast<std::int32_t>(buffer.size() - static_cast<std::size_t>(not_read));
}

int seek(int handle, std::uint32_t offset) {
  const std::array<std::uint32_t, 2> block = {static_cast<std::uint32_t>(handle), offset};
  // 0 on success, a negative value on error.
  return call_with_block(Operation::seek, block.data()) == 0 ? 0 : -1;
}

std::int32_t file_length(int handle) {
  const std::array<std::uint32_t, 1> block = {static_cast<std::uint32_t>(handle)};
  return call_with_block(Operation::flen, block.data());
}

int error_number() { return static_cast<int>(call(Operation::error_number, 0)); }

std::int32_t clock_centiseconds() { return call(Operation::clock, 0); }

std::int32_t command_line(std::span<char> buffer) {
  if (buffer.empty()) return -1;
  std::array<std::uint32_t, 2> block = {word(buffer.data()),
                                        static_cast<std::uint32_t>(buffer.size())};
  if (call_with_block(Operation::get_cmdline, block.data()) != 0) return -1;
  // The host rewrites block[1] with the length of the string it stored.
  return block[1] < buffer.size() ? static_cast<std::int32_t>(block[1]) : -1;
}

void exit(int code) {
  const std::array<std::uint32_t, 2> block = {kApplicationExit, static_cast<std::uint32_t>(code)};
  call_with_block(Operation::exit_extended, block.data());
  // Only a host without SYS_EXIT_EXTENDED returns: AArch32 SYS_EXIT takes the reason
  // itself and can say no more than success or failure.
  call(Operation::exit, code == 0 ? kApplicationExit : kRunTimeErrorUnknown);
  for (;;) {
    asm volatile("wfi");  // no host at all: stop here
  }
}

}  // namespace bodyschema::hal::semihost
