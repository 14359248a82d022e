#include "hal/gpiod/monotonic_clock.hpp"

#include <ctime>

namespace bodyschema::hal::gpiod {

namespace {

class SystemClock final : public MonotonicClock {
 public:
  std::int64_t now_ns() override {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
  }
  void sleep_until_ns(std::int64_t t_ns) override {
    constexpr std::int64_t kSpinNs = 200'000;
    if (t_ns - now_ns() >= kSpinNs) {
      const timespec ts{static_cast<time_t>(t_ns / 1000000000), static_cast<long>(t_ns % 1000000000)};
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
      return;
    }
    while (now_ns() < t_ns) {
    }
  }
};

}  // namespace

MonotonicClock& MonotonicClock::system() {
  static SystemClock clock;
  return clock;
}

}  // namespace bodyschema::hal::gpiod
