// Per-sample cost of the incremental estimator beside the paper's way (recompute every
// window of every pair each K = 10 samples), in the same run, plus MDS time.
//
//   ./dsp_bench                      (Google Benchmark flags work as usual)
//   ./dsp_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// BM_Incremental/<shape>/<cache>/<method>: cache 1 turns on EstimatorConfig::window_cache
// (more memory, identical results); method 0 is the paper's, 1 the host programs' robust
// default, 2 the paper's with confident TDOAs, 3 the robust default with the smoothed
// curves at every 4th lag (EstimatorConfig::similarity_lag_step). The closing table needs BM_BatchEveryTen
// in the run (it is the ratios' denominator). The closing table divides the batch
// per-sample CPU time by the incremental ones (medians when repetitions are asked for).
#include <benchmark/benchmark.h>

#include <array>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "dsp/body_schema_estimator.hpp"
#include "../../dsp/src/lag_kernels.hpp"
#include "reference/batch_reference.hpp"
#include "support/arena.hpp"
#include "support/signals.hpp"

namespace {

using bodyschema::dsp::BodySchemaEstimator;
using bodyschema::dsp::EstimatorConfig;

struct Shape {
  std::uint16_t n, w, t;
};
constexpr Shape kShapes[] = {{12, 60, 90}, {12, 80, 200}, {20, 80, 120}, {32, 60, 90}, {64, 60, 90}};

std::vector<std::vector<std::uint16_t>> make_frames(std::size_t n, std::size_t count) {
  const auto base = bodyschema::test::band_limited_noise(count + 4 * n + 8, 0.9, 1);
  std::vector<std::vector<std::uint16_t>> frames(count, std::vector<std::uint16_t>(n));
  for (std::size_t s = 0; s < count; ++s)
    for (std::size_t k = 0; k < n; ++k)
      frames[s][k] = bodyschema::test::to_code(2048.0 + 700.0 * base[s + 4 * k]);
  return frames;
}

// method 0: the paper's (eq. 7 TDOAs, eq. 8 similarity: what issue 2's goals are about);
// 1: the host programs' robust default (confident TDOAs, smoothed-curve similarity and
// its null pairs); 2: the paper's similarity with confident TDOAs (what the TDOA rule
// alone costs); 3: the robust default with similarity_lag_step = 4.
EstimatorConfig config_of(const Shape& s, bool window_cache = false, int method = 0) {
  EstimatorConfig c;
  c.sensor_count = s.n;
  c.window = s.w;
  c.max_lag = s.t;
  c.window_cache = window_cache;
  bodyschema::dsp::apply_method(
      c, method == 1 || method == 3 ? bodyschema::dsp::Method::robust
                                    : bodyschema::dsp::Method::paper);
  if (method == 2) c.tdoa = bodyschema::dsp::TdoaRule::confident;
  if (method == 3) c.similarity_lag_step = 4;
  return c;
}

// Whole per-sample cost: push, the amortised pair evaluations, F-hat/R-hat updates,
// and the MDS + clustering update once per K samples.
void BM_Incremental(benchmark::State& state) {
  const Shape s = kShapes[state.range(0)];
  const EstimatorConfig c = config_of(s, state.range(1) != 0, static_cast<int>(state.range(2)));
  const std::size_t bytes = BodySchemaEstimator::required_bytes(c);
  std::vector<std::byte> mem(bytes + 64);
  void* p = mem.data();
  std::size_t space = mem.size();
  std::align(bodyschema::dsp::kArenaAlignment, bytes, p, space);
  BodySchemaEstimator est;
  if (est.init(c, {static_cast<std::byte*>(p), bytes}) != bodyschema::dsp::Status::ok) {
    state.SkipWithError("init failed");
    return;
  }
  const auto frames = make_frames(s.n, 4096);
  std::size_t k = 0;
  for (std::size_t warm = 0; warm < c.window + 2U * c.max_lag + 20U; ++warm) est.push(frames[k++ % frames.size()]);
  for (auto _ : state) {
    est.push(frames[k++ % frames.size()]);
  }
  benchmark::DoNotOptimize(est.distances().data());
  state.counters["state_KiB"] = static_cast<double>(bytes) / 1024.0;
  state.SetLabel(std::string("n=") + std::to_string(s.n) + " w=" + std::to_string(s.w) +
                 " T=" + std::to_string(s.t) + (c.window_cache ? " cache" : "") +
                 (state.range(2) == 1   ? " robust"
                  : state.range(2) == 2 ? " paper+confident"
                  : state.range(2) == 3 ? " robust lag-step=4"
                                        : " paper") +
                 " kernel=" + bodyschema::dsp::detail::lag_kernel_name());
}

// The paper's way: every K = 10 samples, recompute every window of every pair at every
// lag from the raw history (O(pairs x lags x w)). Timed per evaluation, reported per sample.
void BM_BatchEveryTen(benchmark::State& state) {
  const Shape s = kShapes[state.range(0)];
  bodyschema::reference::BatchReference ref(s.n, s.w, s.t, 12);
  const auto frames = make_frames(s.n, s.w + 2U * s.t + 16U);
  for (const auto& f : frames) ref.push(f);
  std::vector<bodyschema::reference::BatchReference::PairResult> out(ref.pair_count());
  ref.evaluate_all(out);
  for (auto _ : state) {
    ref.evaluate_all(out);
    benchmark::DoNotOptimize(out.data());
  }
  // Seconds per sample: one evaluation covers 10 samples.
  state.counters["per_sample"] = benchmark::Counter(
      10, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.SetLabel(std::string("n=") + std::to_string(s.n) + " w=" + std::to_string(s.w) +
                 " T=" + std::to_string(s.t) + " (one evaluation = 10 samples)");
}

void BM_MdsUpdate(benchmark::State& state) {
  EstimatorConfig c;
  c.sensor_count = static_cast<std::uint16_t>(state.range(0));
  c.dims = 3;
  const std::size_t n = c.sensor_count;
  std::vector<std::byte> mem(bodyschema::dsp::PowerIterationMds::required_bytes(n) + 64);
  void* p = mem.data();
  std::size_t space = mem.size();
  std::align(bodyschema::dsp::kArenaAlignment, bodyschema::dsp::PowerIterationMds::required_bytes(n), p, space);
  bodyschema::dsp::Arena arena({static_cast<std::byte*>(p), space});
  bodyschema::dsp::PowerIterationMds mds;
  mds.init(n, 3, arena);
  std::vector<float> d(n * n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j)
      d[i * n + j] = static_cast<float>(i > j ? i - j : j - i) + 0.01f * static_cast<float>((i * j) % 7);
  mds.solve(d, 500, 1e-6f);
  for (auto _ : state) {
    mds.update(d, c.mds_iterations);
    benchmark::DoNotOptimize(mds.positions().data());
  }
  state.SetLabel("n=" + std::to_string(n) + " dims=3 iterations/vector=" + std::to_string(c.mds_iterations));
}

// The robust method's stress refinement of each classical map (kStressSteps Guttman
// steps; once per K samples, so a tenth of this per sample at K = 10).
void BM_StressRefine(benchmark::State& state) {
  const std::size_t n = static_cast<std::size_t>(state.range(0));
  const std::size_t dims = 3;
  const std::size_t bytes = bodyschema::dsp::StressRefinement::required_bytes(n);
  std::vector<std::byte> mem = bodyschema::test::storage_for(bytes);
  bodyschema::dsp::Arena arena(bodyschema::test::aligned_arena(mem, bytes));
  bodyschema::dsp::StressRefinement refinement;
  refinement.init(n, dims, arena);
  std::vector<float> d(n * n), start(n * dims);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j)
      d[i * n + j] = static_cast<float>(i > j ? i - j : j - i) + 0.01f * static_cast<float>((i * j) % 7);
    for (std::size_t k = 0; k < dims; ++k) start[i * dims + k] = static_cast<float>((i * (k + 3)) % 11);
  }
  refinement.begin(d, ~std::uint64_t{0});
  for (auto _ : state) {
    refinement.refine(start, bodyschema::dsp::kStressSteps);
    benchmark::DoNotOptimize(refinement.positions().data());
  }
  state.SetLabel("n=" + std::to_string(n) + " dims=3 steps=" + std::to_string(bodyschema::dsp::kStressSteps));
}

// The robust method's blend of F-hat with the correlation distance before each MDS
// update (SimilarityDistance::blend; once per K samples).
void BM_SimilarityBlend(benchmark::State& state) {
  const std::size_t n = static_cast<std::size_t>(state.range(0));
  const std::size_t bytes = bodyschema::dsp::SimilarityDistance::required_bytes(n);
  std::vector<std::byte> mem = bodyschema::test::storage_for(bytes);
  bodyschema::dsp::Arena arena(bodyschema::test::aligned_arena(mem, bytes));
  bodyschema::dsp::SimilarityDistance blend;
  blend.init(n, arena);
  std::vector<float> d(n * n), sim(n * n);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      const float gap = static_cast<float>(i > j ? i - j : j - i);
      d[i * n + j] = gap + 0.01f * static_cast<float>((i * j) % 7);
      sim[i * n + j] = 1.0f - gap * gap / static_cast<float>(n * n) - 0.001f * static_cast<float>((i + j) % 5);
    }
  }
  for (auto _ : state) {
    benchmark::DoNotOptimize(blend.blend(d, sim, ~std::uint64_t{0}).data());
  }
  state.SetLabel("n=" + std::to_string(n) + " weight=" + std::to_string(blend.weight()));
}

// The robust method's zero-lag cue before each MDS update (ZeroLagDistance::select:
// five candidate weights, once per K samples), warm as in the estimator: n sensors on a
// ring, noisy distances and a faithful cue, so the blend is taken.
void BM_ZeroLagSelect(benchmark::State& state) {
  const std::size_t n = static_cast<std::size_t>(state.range(0));
  const std::size_t bytes = bodyschema::dsp::ZeroLagDistance::required_bytes(n);
  std::vector<std::byte> mem = bodyschema::test::storage_for(bytes);
  bodyschema::dsp::Arena arena(bodyschema::test::aligned_arena(mem, bytes));
  bodyschema::dsp::ZeroLagDistance zero_lag;
  zero_lag.init(n, 2, arena);
  std::vector<float> d(n * n), s0(n * n);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      const double a = 6.283185307 * static_cast<double>(i > j ? i - j : j - i) / static_cast<double>(n);
      const float chord = static_cast<float>(std::sqrt(2.0 - 2.0 * std::cos(a)));
      d[i * n + j] = i == j ? 0.0f : 5.0f + 30.0f * chord * (1.0f + 0.3f * (static_cast<float>((i + j) % 7) - 3.0f) / 3.0f);
      s0[i * n + j] = 1.0f - 0.125f * chord * chord;
    }
  }
  (void)zero_lag.select(d, s0, ~std::uint64_t{0}, false);  // the cold round
  for (auto _ : state) {
    benchmark::DoNotOptimize(zero_lag.select(d, s0, ~std::uint64_t{0}, false).data());
  }
  state.SetLabel("n=" + std::to_string(n) + " weight=" + std::to_string(zero_lag.weight()));
}

BENCHMARK(BM_Incremental)->ArgsProduct({{0, 1, 2, 3, 4}, {0, 1}, {0, 1, 2, 3}})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BatchEveryTen)->DenseRange(0, 4)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MdsUpdate)->Arg(12)->Arg(64)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_StressRefine)->Arg(12)->Arg(64)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_SimilarityBlend)->Arg(12)->Arg(64)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ZeroLagSelect)->Arg(12)->Arg(64)->Unit(benchmark::kMicrosecond);

// Console output plus a closing table: per-sample time of both ways and their ratio.
// With repetitions only the medians count (the mean, stddev and cv rows are skipped).
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const auto& r : runs) {
      if (r.run_type == Run::RT_Aggregate && r.aggregate_name != "median") continue;
      const std::string name = r.run_name.function_name;
      const std::string args = r.run_name.args;  // "shape" or "shape/cache/method"
      int shape = 0, cache = 0, method = 0;
      std::sscanf(args.c_str(), "%d/%d/%d", &shape, &cache, &method);
      // CPU time, microseconds per iteration: on a shared machine wall time also counts
      // the time other processes had the core.
      const double us = r.GetAdjustedCPUTime();
      if (name == "BM_Incremental") incremental_[{shape, cache, method}] = us;
      if (name == "BM_BatchEveryTen") batch_[shape] = us / 10.0;
    }
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    std::printf("\nmicroseconds per sample (ratio: batch / incremental)\n");
    std::printf("%-18s %12s %7s %12s %7s %12s %7s %12s %7s %12s %7s %12s\n", "configuration",
                "paper", "ratio", "paper+cache", "ratio", "robust", "ratio", "robust s=4", "ratio",
                "paper+conf.", "ratio", "batch/10");
    for (const auto& [idx, batch] : batch_) {
      const Shape s = kShapes[idx];
      char label[64];
      std::snprintf(label, sizeof label, "n=%u w=%u T=%u", s.n, s.w, s.t);
      std::printf("%-18s", label);
      for (const auto& key :
           {std::array<int, 3>{idx, 0, 0}, {idx, 1, 0}, {idx, 0, 1}, {idx, 0, 3}, {idx, 0, 2}}) {
        const auto it = incremental_.find(key);
        const double us = it == incremental_.end() ? 0.0 : it->second;
        std::printf(" %12.3f %6.0fx", us, us > 0 ? batch / us : 0.0);
      }
      std::printf(" %12.3f\n", batch);
    }
  }

 private:
  std::map<std::array<int, 3>, double> incremental_;
  std::map<int, double> batch_;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
