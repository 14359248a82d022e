// Bring-up image for QEMU's mps2-an386: proves the start-up code, the FPU, static
// constructors, semihosting (console, host files, command line, exit status), SysTick
// timing and stack painting, then prints "bodyschema mps2-an386: board OK" and returns 0.
// Temporary: the application main loop replaces it once dsp/ runs on the target.
//
// Command line (after "--" in tools/arm/qemu-run.sh), for the exit-path tests:
//   exit N   print a line and return N from main (QEMU must exit with N)
//   fault    execute an undefined instruction (the HardFault handler must report it)
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "hal/mps2_an386/board.hpp"
#include "hal/mps2_an386/semihosting.hpp"
#include "hal/mps2_an386/stack_usage.hpp"
#include "hal/mps2_an386/systick.hpp"
#include "hal/mps2_an386/text_line.hpp"

#ifndef BODYSCHEMA_FW_PROBE_FILE
#error "define BODYSCHEMA_FW_PROBE_FILE as the absolute host path of a file to read"
#endif

namespace {

namespace board = bodyschema::hal::mps2_an386;
namespace semihosting = board::semihosting;
using board::fixed;
using board::hex;

constexpr std::string_view kPrefix = "bodyschema mps2-an386: ";

// volatile: the compiler cannot fold the work below into constants.
volatile std::uint32_t g_term_count = 1000;
volatile std::uint32_t g_square_base = 3;

// A static object with a real constructor: its table is only right if the reset handler
// ran .init_array before main.
class StartupTable {
 public:
  StartupTable() {
    for (std::size_t i = 0; i < squares_.size(); ++i) {
      const std::uint32_t x = g_square_base + static_cast<std::uint32_t>(i);
      squares_[i] = x * x;
    }
  }
  [[nodiscard]] std::uint32_t sum() const {
    std::uint32_t total = 0;
    for (const std::uint32_t square : squares_) total += square;
    return total;
  }

 private:
  std::array<std::uint32_t, 16> squares_{};  // (base + i)^2 for i in [0, 16)
};
StartupTable g_startup_table;

void say(const board::TextWriter& line) {
  semihosting::write(kPrefix);
  semihosting::write_line(line.view());
}

int fail(std::string_view what, int code) {
  board::TextLine<120> line;
  line << "FAIL: " << what;
  say(line);
  return code;
}

// sqrt(6 * sum 1/k^2 for k = 1..n) tends to pi (Basel problem).
float basel_pi(std::uint32_t terms) {
  float sum = 0.0f;
  for (std::uint32_t k = terms; k >= 1; --k) {  // smallest terms first: less rounding
    const auto x = static_cast<float>(k);
    sum += 1.0f / (x * x);
  }
  return std::sqrt(6.0f * sum);
}

int check_fpu() {
  const std::uint32_t cpacr = board::mmio32(board::scb::kCpacr);
  const float pi = basel_pi(g_term_count);
  board::TextLine<120> line;
  line << "FPU: cpacr " << hex(cpacr) << ", pi from " << g_term_count
       << " terms = " << fixed(pi, 5);
  say(line);
  if ((cpacr & (0xFU << 20)) != (0xFU << 20)) return fail("CP10/CP11 not enabled", 2);
  if (std::fabs(pi - 3.14159265f) > 2e-3f) return fail("float result off", 3);
  return 0;
}

int check_static_constructor() {
  // sum of (3 + i)^2 for i in [0, 16) = sum of k^2 for k in [3, 18] = 2109 - 5
  constexpr std::uint32_t kExpected = 2104;
  board::TextLine<80> line;
  line << "static constructor: sum of squares " << g_startup_table.sum();
  say(line);
  return g_startup_table.sum() == kExpected ? 0 : fail("static constructor did not run", 4);
}

int check_host_file() {
  const char* path = BODYSCHEMA_FW_PROBE_FILE;
  const semihosting::File file(path, semihosting::OpenMode::read_binary);
  if (!file.is_open()) return fail("cannot open the probe file on the host", 5);
  const std::int32_t length = file.length();
  std::array<std::byte, 64> chunk{};
  std::int32_t total = 0;
  std::uint32_t lines = 0;
  for (;;) {
    const std::int32_t n = file.read(chunk);
    if (n < 0) return fail("read error on the probe file", 6);
    if (n == 0) break;
    for (std::int32_t i = 0; i < n; ++i) {
      if (chunk[static_cast<std::size_t>(i)] == std::byte{'\n'}) ++lines;
    }
    total += n;
  }
  board::TextLine<200> line;
  line << "host file: " << total << " bytes, " << lines << " lines, flen " << length << ": "
       << path;
  say(line);
  return (total > 0 && total == length) ? 0 : fail("probe file length mismatch", 7);
}

int check_systick() {
  board::systick::start();
  const std::uint64_t before = board::systick::now_ticks();
  const float pi = basel_pi(100 * g_term_count);
  const std::uint64_t ticks = board::systick::now_ticks() - before;
  board::systick::stop();
  board::TextLine<120> line;
  line << "SysTick: " << ticks << " ticks (" << board::systick::ticks_to_ns(ticks) << " ns) for "
       << 100 * g_term_count << " terms, pi = " << fixed(pi, 5);
  say(line);
  return ticks > 0 ? 0 : fail("SysTick did not count", 8);
}

int check_stack() {
  const std::size_t used = board::stack_high_water_bytes();
  const std::size_t size = board::stack_size_bytes();
  board::TextLine<80> line;
  line << "stack: high-water " << used << " of " << size << " bytes";
  say(line);
  return (used > 0 && used < size) ? 0 : fail("stack paint not found", 9);
}

// Runs a command from the semihosting command line; returns true if there was one.
bool run_command(int& exit_code) {
  std::array<char, 128> buffer{};
  const std::int32_t length = semihosting::command_line(buffer);
  if (length <= 0) return false;
  std::string_view args(buffer.data(), static_cast<std::size_t>(length));
  const std::size_t space = args.find(' ');
  if (space == std::string_view::npos) return false;  // only the image name
  args.remove_prefix(space + 1);

  if (args == "fault") {
    board::TextLine<40> line;
    line << "provoking a HardFault";
    say(line);
    __builtin_trap();  // UDF: an UNDEFINSTR UsageFault, escalated to HardFault
  }
  if (args.starts_with("exit ")) {
    args.remove_prefix(5);
    int code = 0;
    for (const char c : args) {
      if (c < '0' || c > '9') break;
      code = code * 10 + (c - '0');
    }
    board::TextLine<40> line;
    line << "main returns " << code;
    say(line);
    exit_code = code;
    return true;
  }
  board::TextLine<160> line;
  line << "unknown command '" << args << "' (expected 'exit N' or 'fault')";
  say(line);
  exit_code = 1;
  return true;
}

}  // namespace

int main() {
  semihosting::write0("bodyschema mps2-an386: hello from the Cortex-M4 (semihosting SYS_WRITE0)\n");

  if (int code = 0; run_command(code)) return code;

  for (int (*check)() :
       {check_static_constructor, check_fpu, check_host_file, check_systick, check_stack}) {
    if (const int code = check(); code != 0) return code;
  }
  semihosting::write_line("bodyschema mps2-an386: board OK");
  return 0;
}
