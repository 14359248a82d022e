// Must NOT compile: an invalid configuration fixed at compile time is a static_assert.
#include "dsp/body_schema_estimator.hpp"

namespace {
constexpr bodyschema::dsp::EstimatorConfig kBad{.sensor_count = 12, .window = 0};
bodyschema::dsp::StaticBodySchemaEstimator<kBad> estimator;
}  // namespace

int main() { return estimator.init() == bodyschema::dsp::Status::ok ? 0 : 1; }
