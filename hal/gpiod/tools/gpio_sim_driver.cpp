// bodyschema-gpio-sim-driver: plays light sensors onto gpio-sim lines. Reads a stream
// (a host_sim scenario, or a recorded CSV), thresholds each sensor as a comparator
// module would (gpio_sim_logic.hpp: code >= --threshold -> 1), and flips each line's
// simulated pull (sysfs sim_gpioK/pull: pull-up / pull-down) in real time, at absolute
// deadlines (clock_nanosleep TIMER_ABSTIME) every sample period / --speed. Instant 0's
// levels are set before the clock starts (no edges), so a consumer opened before the
// first change reads them as initial levels.
//
//   bodyschema-gpio-sim-driver --scenario ia_avoid --steps 2000 --sysfs DIR --speed 4
//       [--lines 0,1,...] [--threshold 2048] [--invert] [--thresholded-csv th.csv]
//       [--start-delay-ms 500] [--summary FILE]
//   bodyschema-gpio-sim-driver --csv stream.csv --thresholded-csv th.csv   # no sysfs: only the CSV
//
// Sensor k drives sim_gpio<lines[k]> (default k). --invert writes pull-down for level 1
// (for consumers that request the lines active-low). The thresholded stream (codes 0 /
// 4095, the stream's own t_us) is what the lines carried: replaying it
// (bodyschema-gpio --replay) is the reference a run on the lines is compared with.
// --summary: instants, writes, first_change (the first instant with a change: its
// edges are the first a consumer sees), late_instants (written more than half a period
// late), max_lateness_us, period_us (the played period).
#include <CLI/CLI.hpp>

#include <csignal>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gpio_sim_logic.hpp"
#include "hal/replay/csv_replay_source.hpp"
#include "host_sim/scenario.hpp"
#include "host_sim/simulated_source.hpp"
#include "sysfs_line.hpp"

using namespace bodyschema;

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

std::int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

void sleep_until_ns(std::int64_t t) {
  const timespec ts{static_cast<time_t>(t / 1000000000), static_cast<long>(t % 1000000000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR && g_stop == 0) {
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"bodyschema-gpio-sim-driver: light sensors thresholded onto gpio-sim lines, in real time"};
  std::string scenario_name, csv_file, sysfs, thresholded_csv, summary;
  std::vector<unsigned> lines;
  std::optional<std::uint64_t> steps, seed;
  std::uint16_t threshold = 2048;
  bool invert = false;
  double speed = 1.0;
  std::uint32_t start_delay_ms = 0;
  auto* src = cli.add_option_group("stream");
  src->add_option("--scenario", scenario_name, "a host_sim scenario (name or TOML file)");
  src->add_option("--csv", csv_file, "a recorded stream (CSV t_us,s0,...)");
  src->require_option(1);
  cli.add_option("--steps", steps, "instants to play (default: the scenario's / the whole file)");
  cli.add_option("--seed", seed, "--scenario: seed");
  cli.add_option("--sysfs", sysfs, "the gpio-sim chip's sysfs directory (.../gpio-sim.N/gpiochipM)");
  cli.add_option("--lines", lines, "sim line of each sensor (default 0, 1, ...)")->delimiter(',');
  cli.add_option("--threshold", threshold, "code >= threshold: line level 1");
  cli.add_flag("--invert", invert, "write pull-down for level 1 (active-low consumers)");
  cli.add_option("--thresholded-csv", thresholded_csv, "write the thresholded stream (codes 0/4095) as CSV");
  cli.add_option("--speed", speed, "1: real time; 4: four times faster; 0: as fast as possible");
  cli.add_option("--start-delay-ms", start_delay_ms, "wait this long after setting instant 0");
  cli.add_option("--summary", summary, "write the counters as key=value lines");
  CLI11_PARSE(cli, argc, argv);

  try {
    std::unique_ptr<host_sim::SimulatedSource> sim;
    hal::CsvReplaySource replay;
    hal::SampleSource* source = nullptr;
    if (!scenario_name.empty()) {
      host_sim::Scenario s = host_sim::load_scenario(scenario_name);
      if (steps) s.steps = *steps;
      sim = std::make_unique<host_sim::SimulatedSource>(s, seed.value_or(s.seed));
      source = sim.get();
    } else {
      if (!replay.open(csv_file)) {
        std::cerr << "bodyschema-gpio-sim-driver: " << replay.last_error() << "\n";
        return 2;
      }
      source = &replay;
    }
    const std::uint16_t n = source->sensor_count();
    if (lines.empty()) {
      for (unsigned k = 0; k < n; ++k) lines.push_back(k);
    }
    if (lines.size() != n) {
      std::cerr << "bodyschema-gpio-sim-driver: --lines gives " << lines.size() << " lines for " << n << " sensors\n";
      return 2;
    }
    std::vector<std::unique_ptr<hal::gpiod::sim::SysfsAttr>> pulls;
    if (!sysfs.empty()) {
      for (unsigned k = 0; k < n; ++k) {
        pulls.push_back(std::make_unique<hal::gpiod::sim::SysfsAttr>());
        if (!pulls.back()->open(sysfs, lines[k], "pull", true)) {
          std::cerr << "bodyschema-gpio-sim-driver: " << pulls.back()->error() << "\n";
          return 2;
        }
      }
    } else if (thresholded_csv.empty()) {
      std::cerr << "bodyschema-gpio-sim-driver: nothing to do: give --sysfs and/or --thresholded-csv\n";
      return 2;
    }
    std::FILE* csv = nullptr;
    if (!thresholded_csv.empty()) {
      csv = std::fopen(thresholded_csv.c_str(), "w");
      if (csv == nullptr) {
        std::cerr << "bodyschema-gpio-sim-driver: cannot write " << thresholded_csv << "\n";
        return 2;
      }
      std::fputs("t_us", csv);
      for (unsigned k = 0; k < n; ++k) std::fprintf(csv, ",s%u", k);
      std::fputc('\n', csv);
    }

    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    hal::gpiod::sim::Thresholder th(threshold, 4095);
    const std::int64_t period_ns =
        speed > 0.0 ? static_cast<std::int64_t>(static_cast<double>(source->sample_period_us()) * 1000.0 / speed) : 0;
    std::uint64_t instants = 0, writes = 0, late = 0, write_errors = 0;
    std::int64_t max_late_ns = 0, d0 = 0;
    std::optional<std::uint64_t> first_change;
    hal::SampleFrame f;
    const std::uint64_t limit = steps.value_or(0);
    while (g_stop == 0 && (limit == 0 || instants < limit) && source->read(f) == hal::ReadStatus::ok) {
      const std::uint64_t changed = th.apply(f);
      if (instants == 1 || (instants > 1 && period_ns > 0)) {
        if (instants == 1) d0 = mono_ns() + std::int64_t{start_delay_ms} * 1000000 - period_ns;
        const std::int64_t deadline = d0 + static_cast<std::int64_t>(instants) * period_ns;
        sleep_until_ns(deadline);
        const std::int64_t lateness = mono_ns() - deadline;
        if (lateness > max_late_ns) max_late_ns = lateness;
        if (period_ns > 0 && lateness > period_ns / 2) ++late;
      }
      if (instants > 0 && changed != 0 && !first_change) first_change = instants;
      for (unsigned k = 0; k < n && !pulls.empty(); ++k) {
        if ((changed >> k) & 1U) {
          ++writes;
          if (!pulls[k]->write(hal::gpiod::sim::pull_for(th.level(k), invert))) ++write_errors;
        }
      }
      if (csv != nullptr) {
        std::fprintf(csv, "%llu", static_cast<unsigned long long>(f.t_us));
        for (unsigned k = 0; k < n; ++k) std::fprintf(csv, ",%u", unsigned{th.code(k)});
        std::fputc('\n', csv);
      }
      ++instants;
    }
    if (csv != nullptr) std::fclose(csv);
    std::FILE* out = summary.empty() ? stderr : std::fopen(summary.c_str(), "w");
    if (out != nullptr) {
      std::fprintf(out, "instants=%llu\nwrites=%llu\nwrite_errors=%llu\nfirst_change=%lld\nlate_instants=%llu\n"
                        "max_lateness_us=%.1f\nperiod_us=%.3f\n",
                   static_cast<unsigned long long>(instants), static_cast<unsigned long long>(writes),
                   static_cast<unsigned long long>(write_errors),
                   first_change ? static_cast<long long>(*first_change) : -1LL, static_cast<unsigned long long>(late),
                   static_cast<double>(max_late_ns) / 1000.0, static_cast<double>(period_ns) / 1000.0);
      if (out != stderr) std::fclose(out);
    }
    if (write_errors != 0) {
      std::cerr << "bodyschema-gpio-sim-driver: " << write_errors << " writes to the pull attributes failed\n";
      return 1;
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "bodyschema-gpio-sim-driver: " << e.what() << "\n";
    return 2;
  }
}
