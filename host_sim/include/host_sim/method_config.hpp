// The estimator configuration a scenario's [method] table describes, for every host
// program that takes a scenario's parameters (bodyschema, bodyschema-can, bodyschema-gpio).
#pragma once

#include <cstdint>

#include "dsp/estimator_config.hpp"
#include "host_sim/scenario.hpp"

namespace bodyschema::host_sim {

[[nodiscard]] inline dsp::EstimatorConfig estimator_config(const MethodParameters& m,
                                                           std::uint16_t sensors) {
  dsp::EstimatorConfig c;
  c.sensor_count = sensors;
  c.window = m.window;
  c.max_lag = m.max_lag;
  c.every = m.every;
  c.learning_rate = static_cast<float>(m.learning_rate);
  c.epsilon = static_cast<float>(m.epsilon);
  c.dims = m.dims;
  dsp::apply_method(c, m.variant == MethodVariant::paper ? dsp::Method::paper : dsp::Method::robust);
  if (m.tdoa == TdoaVariant::paper) c.tdoa = dsp::TdoaRule::paper_argmax;
  if (m.tdoa == TdoaVariant::confident) c.tdoa = dsp::TdoaRule::confident;
  c.similarity_rate = static_cast<float>(m.similarity_rate);
  if (m.stress_iterations >= 0) c.stress_iterations = static_cast<std::uint8_t>(m.stress_iterations);
  if (m.similarity_distances >= 0) c.similarity_distances = m.similarity_distances == 1;
  if (m.two_link_merges >= 0) c.two_link_merges = m.two_link_merges == 1;
  if (m.zero_lag_distances >= 0) c.zero_lag_distances = m.zero_lag_distances == 1;
  if (m.split_margin >= 0.0) c.split_margin = static_cast<float>(m.split_margin);
  c.similarity_lag_step = m.similarity_lag_step;
  return c;
}

}  // namespace bodyschema::host_sim
