// Test support: an optional module of the estimator (a bool of EstimatorConfig that the
// robust method sets) is held only when asked, for exactly its bytes.
#pragma once

#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "dsp/body_schema_estimator.hpp"
#include "support/arena.hpp"

namespace bodyschema::test {

/// For n = 3, 12 and 64 (w 40, T 20, robust): `flag` is set by the robust method and
/// not by the paper's; turning it off saves exactly `module_bytes(n)`; and
/// `held(estimator)` is true exactly when the flag is.
template <typename ModuleBytes, typename Held>
void expect_optional_module(bool dsp::EstimatorConfig::*flag, ModuleBytes module_bytes, Held held) {
  for (const std::uint16_t n : {3, 12, 64}) {
    dsp::EstimatorConfig c;
    c.sensor_count = n;
    c.window = 40;
    c.max_lag = 20;
    dsp::apply_method(c, dsp::Method::robust);
    EXPECT_TRUE(c.*flag);
    dsp::EstimatorConfig off = c;
    off.*flag = false;
    EXPECT_EQ(dsp::BodySchemaEstimator::required_bytes(c) - dsp::BodySchemaEstimator::required_bytes(off),
              module_bytes(n))
        << "n " << n;
    for (const dsp::EstimatorConfig& config : {c, off}) {
      const std::size_t bytes = dsp::BodySchemaEstimator::required_bytes(config);
      std::vector<std::byte> mem = storage_for(bytes);
      dsp::BodySchemaEstimator est;
      ASSERT_EQ(est.init(config, aligned_arena(mem, bytes)), dsp::Status::ok);
      EXPECT_EQ(held(est), config.*flag) << "n " << n;
    }
  }
  dsp::EstimatorConfig paper;
  dsp::apply_method(paper, dsp::Method::paper);
  EXPECT_FALSE(paper.*flag);
}

/// The small estimator the map-input wiring tests run: 8 sensors, w 40, T 20, lambda 0.01,
/// the smoothed curves with a fixed epsilon, 3 stress steps and the similarity blend.
inline dsp::EstimatorConfig small_blend_config() {
  dsp::EstimatorConfig c;
  c.sensor_count = 8;
  c.window = 40;
  c.max_lag = 20;
  c.learning_rate = 0.01f;
  c.similarity = dsp::Similarity::smoothed_curve;
  c.auto_epsilon = false;
  c.stress_iterations = 3;
  c.similarity_distances = true;
  return c;
}

}  // namespace bodyschema::test
