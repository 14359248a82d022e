// ii_partitions: Experiment II's partitions at every sample, for measuring how long the
// clustering's wrong partitions last (tools/ii_transients.py reads its output; the
// numbers are in docs/REPRODUCTION.md, "Experiment II", "Flicker: a hold measured").
//
//   ii_partitions SEED [--hysteresis MARGIN]
//
// Prints one line per sample at which the estimated or the true partition changes:
// `sample estimated true`, each partition as one letter per sensor (the letter of the
// sensor's cluster's first member: 'A' + index). With --hysteresis the estimated
// partition is recomputed from R-hat and epsilon at every clustering update instead
// (the clustering's phase in the round is taken from the first change of the
// estimator's labels, which only the clustering changes), with edges that switch on
// above epsilon + MARGIN and off at or below epsilon; the estimator's own clustering is
// unchanged. A measuring program, not a test.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "support/arena.hpp"
#include "dsp/body_schema_estimator.hpp"
#include "host_sim/method_config.hpp"
#include "host_sim/scenario.hpp"
#include "host_sim/simulated_source.hpp"

using namespace bodyschema;

namespace {

template <typename Labels>
std::string canonical(const Labels& labels) {
  std::string s(labels.size(), '?');
  for (std::size_t i = 0; i < labels.size(); ++i) {
    std::size_t first = i;
    for (std::size_t k = 0; k < i; ++k) {
      if (labels[k] == labels[i]) {
        first = k;
        break;
      }
    }
    s[i] = static_cast<char>('A' + first);
  }
  return s;
}

std::size_t root(std::vector<std::size_t>& parent, std::size_t x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

}  // namespace

int main(int argc, char** argv) {
  // --hysteresis: the edge rule simulated below (an edge on above epsilon + MARGIN, off
  // at epsilon); --split-margin: the estimator's own split hysteresis, in null sds.
  bool hysteresis = false;
  float margin = 0.0f;
  double split_margin = -1.0;  // the method's
  bool usage_ok = argc >= 2 && argc % 2 == 0;
  for (int a = 2; usage_ok && a + 1 < argc; a += 2) {
    char* end = nullptr;
    const double v = std::strtod(argv[a + 1], &end);
    usage_ok = end != argv[a + 1] && *end == '\0';
    if (std::strcmp(argv[a], "--hysteresis") == 0) {
      hysteresis = true;
      margin = static_cast<float>(v);
    } else if (std::strcmp(argv[a], "--split-margin") == 0) {
      usage_ok = usage_ok && v >= 0.0 && v <= 4.0;
      split_margin = v;
    } else {
      usage_ok = false;
    }
  }
  if (!usage_ok) {
    std::fprintf(stderr, "usage: ii_partitions SEED [--hysteresis MARGIN] [--split-margin M (0-4)]\n");
    return 2;
  }
  const std::uint64_t seed = std::strtoull(argv[1], nullptr, 10);

  host_sim::Scenario scenario = host_sim::load_scenario("ii_two_robots");
  scenario.method.split_margin = split_margin;
  host_sim::SimulatedSource sim(scenario, seed);
  const dsp::EstimatorConfig c = host_sim::estimator_config(scenario.method, sim.sensor_count());
  const std::size_t bytes = dsp::BodySchemaEstimator::required_bytes(c);
  std::vector<std::byte> mem = test::storage_for(bytes);
  dsp::BodySchemaEstimator est;
  if (est.init(c, test::aligned_arena(mem, bytes)) != dsp::Status::ok) return 1;

  const std::size_t n = sim.sensor_count();
  std::vector<char> edge_on(n * n, 0);
  std::vector<std::size_t> parent(n);
  std::string alt = canonical(est.labels());
  std::string previous_labels = canonical(est.labels());
  std::uint64_t phase = 0;
  bool phase_known = false;
  bool first_update = true;
  std::string last_est, last_true;
  hal::SampleFrame frame;
  while (sim.read(frame) == hal::ReadStatus::ok) {
    est.push(std::span<const std::uint16_t>(frame.codes.data(), n));
    const std::uint64_t step = est.counters().samples;
    std::string estimated = canonical(est.labels());
    if (hysteresis) {
      if (!phase_known && estimated != previous_labels) {
        phase = step % c.every;
        phase_known = true;
      }
      const float eps = est.epsilon();
      if (!phase_known) {
        alt = estimated;
      } else if (step % c.every == phase && eps < dsp::NullSimilarity::kUndecidable) {
        const std::span<const float> r = est.similarities();
        for (std::size_t i = 0; i < n; ++i) parent[i] = i;
        for (std::size_t i = 0; i < n; ++i) {
          for (std::size_t j = i + 1; j < n; ++j) {
            const float v = r[i * n + j];
            char& on = edge_on[i * n + j];
            on = first_update ? v > eps : (on != 0 ? v > eps : v > eps + margin);
            if (on != 0) {
              const std::size_t a = root(parent, i), b = root(parent, j);
              if (a != b) parent[std::max(a, b)] = std::min(a, b);
            }
          }
        }
        std::vector<std::size_t> labels(n);
        for (std::size_t i = 0; i < n; ++i) labels[i] = root(parent, i);
        alt = canonical(labels);
        first_update = false;
      }
      estimated = alt;
    }
    const std::string truth = canonical(sim.partition_at(step - 1).labels);
    if (estimated != last_est || truth != last_true) {
      std::printf("%llu %s %s\n", static_cast<unsigned long long>(step), estimated.c_str(), truth.c_str());
      last_est = estimated;
      last_true = truth;
    }
  }
  return 0;
}
