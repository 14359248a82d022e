// libFuzzer target: the candump -l line parser. Any input must parse or be refused
// without a crash or a sanitizer report, and what parses must format and parse back to
// the same record (an oracle, not just "no crash").
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string_view>

#include "hal/candump/candump_line.hpp"

using namespace bodyschema::hal;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  candump::Record r;
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  if (candump::parse_line(line, r) != candump::LineStatus::ok) return 0;
  char buf[candump::kMaxFormattedLine + 1];
  const std::size_t n = candump::format_line(r, buf, sizeof buf);
  if (n == 0 || n > candump::kMaxFormattedLine) std::abort();
  candump::Record back;
  if (candump::parse_line(std::string_view(buf, n), back) != candump::LineStatus::ok) std::abort();
  const bool same = back.frame.id == r.frame.id && back.frame.flags == r.frame.flags &&
                    back.frame.len == r.frame.len && back.frame.len8_dlc == r.frame.len8_dlc &&
                    std::memcmp(back.frame.data.data(), r.frame.data.data(), r.frame.len) == 0 &&
                    std::strcmp(back.iface, r.iface) == 0 && back.t_us == r.t_us;
  if (!same) std::abort();
  return 0;
}
