// TargetOptions: the command line of a firmware image that has one (QEMU passes it
// through semihosting, SYS_GET_CMDLINE), parsed without heap or libc. The option names
// are those of the host's `bodyschema replay`, so one recording and one set of method
// parameters drive both:
//
//   <image> [run|bench|profile|board|exit N|fault] [options]
//     --stream FILE         recorded stream (CSV t_us,s0,...); default: built into the image
//     --dump FILE           write the schema text there (default: the console)
//     --steps N             stop after N samples (default: the whole stream)
//     --publish-every N     samples between schema publications (default 100; 0: at the end)
//     --period-us P         sample period (default: inferred from the rows' times)
//     --sensors N           n; must match the stream's header (default: the header's)
//     --window W --max-lag T --every K --learning-rate L --epsilon E --dims D
//                           the method (defaults: the paper's I-a, dsp::EstimatorConfig{})
//     --method paper|robust the similarity and TDOA rule (default paper: the smoothed
//                           curves of robust need more RAM than the I-a and I-b images have)
//     --tdoa paper|confident the TDOA rule alone (confident: 1,216 B more arena at I-a;
//                           fits the I-b image's arena, not the I-a image's)
//     --stress-iterations N stress-majorization steps after each MDS map (default 0;
//                           robust 10: dsp/stress_refinement.hpp)
//     --exclude-noisy 0|1   leave far noisier sensors out of the map (default 0; robust 1)
//     --similarity-distances 0|1  blend F-hat with the correlation distance of R-hat
//                           before MDS (default 0; robust 1)
//     --two-link-merges 0|1 two clusters merge only when two links join them (default 0;
//                           robust 1)
//     --zero-lag-distances 0|1  blend in the zero-lag correlation distance where it makes
//                           the distances more like a map (default 0; robust 1; needs the
//                           smoothed curves of --method robust)
//     --split-margin M      split hysteresis of the clustering in null standard
//                           deviations, in [0, 4]: a link that has lasted 1/lambda_s
//                           updates is cut only below epsilon - M sd (default 0; robust
//                           0.5; acts only with the null pairs of --method robust)
//     --similarity-lag-step S  lags between the points of the smoothed curves, in
//                           [1, T] (default 1; dsp::EstimatorConfig::similarity_lag_step)
//                           (--method is applied first, so these override it in any order)
//     --samples N           bench/profile: pushes measured after the history is full (2000)
//
// Floats (L, E, M) are decimals of at most 7 significant digits with an exponent within
// 10 (e.g. 0.001, 2.5e-4), converted exactly as the host's parser does (one correctly
// rounded division), or IEEE bit patterns such as 0x3a83126f; anything else is refused
// rather than rounded differently from the host. Arguments are separated by spaces (no
// quoting: paths cannot contain spaces).
//
// Memory: the caller's buffer holds the command line; the parsed paths point into it.
// Not interrupt-safe.
#pragma once

#include <cstdint>
#include <span>

#include "dsp/estimator_config.hpp"

namespace bodyschema::firmware {

enum class TargetCommand : std::uint8_t {
  run,      ///< replay the stream through firmware::Application, write the schema
  bench,    ///< time each push with SysTick after the history is full
  profile,  ///< like bench, sampling the program counter
  board,    ///< the board bring-up checks
  exit,     ///< return exit_code from main (tests the exit path)
  fault,    ///< execute an undefined instruction (tests the fault handler)
};

struct TargetOptions {
  TargetCommand command = TargetCommand::run;
  const char* stream = nullptr;  ///< null: the image's default
  const char* dump = nullptr;    ///< null: the console
  std::uint64_t steps = 0;       ///< 0: until the stream ends
  std::uint32_t publish_every = 100;
  std::uint32_t period_us = 0;
  std::uint32_t samples = 2000;
  std::uint16_t sensors = 0;     ///< 0: from the stream
  int exit_code = 0;
  dsp::EstimatorConfig config{};  ///< sensor_count is set from the stream
};

/// Parses `command_line` in place: the NUL-terminated string (at most its span) as
/// semihosting returns it, argv[0] first. Separators are overwritten with NULs so the
/// paths in `out` are C strings inside the buffer. Returns false with a message naming
/// the bad argument and the fix in `error` (NUL-terminated, truncated to fit).
bool parse_target_options(std::span<char> command_line, TargetOptions& out,
                          std::span<char> error);

/// "0.001", "2.5e-4", "0x3a83126f" -> float, exactly as a correctly rounding strtof;
/// false for anything outside the exact range documented above.
bool parse_exact_float(const char* text, float& value);

}  // namespace bodyschema::firmware
