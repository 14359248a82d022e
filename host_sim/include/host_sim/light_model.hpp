// Light-sensor model of the simulated experiments (paper section 3.1.1).
//
//   direct  = max(0, n . l),  l = (light - sensor) / |light - sensor|
//             "the inner product of the directional vector of light and of the light
//             sensor", with a constant intensity whatever the distance to the light;
//             0 when the segment sensor -> light is blocked (a shadow, paper Fig. 2).
//   floor   = reflectance * max(0, n . l'),  l' = unit(mirror - sensor)
//             light reflected by a glossy floor, by the image-source method: the floor
//             z = 0 mirrors the light to (x, y, -z), and a sensor facing down sees that
//             image when the paths sensor -> floor point -> light are both clear. An
//             extension of the paper, off when reflectance = 0 (I-a, II). In I-b the light
//             is 1.7 m above the head, so without it every sensor facing below the
//             horizon would read ambient + noise all the time; with it they see the
//             lamp's reflection, and the sensor under the jaw sees it almost squarely
//             and almost constantly: "it detected fewer changes" (paper 3.4).
//   code    = clamp(round(ambient + gain * (direct + floor) + sigma * N(0, 1)), 0, 4095)
//             a 12-bit ADC; ambient is the dark level, so a shadowed sensor reads
//             ambient + noise.
//
// Cost: one sqrt per call. No state, no allocation.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "host_sim/geometry.hpp"

namespace bodyschema::host_sim {

inline constexpr std::uint8_t kAdcBits = 12;
inline constexpr std::uint16_t kAdcMaxCode = (1U << kAdcBits) - 1U;  // 4095

/// max(0, n . unit(light - sensor)); `unit_normal` must have unit length.
[[nodiscard]] inline double direct_input(const Vec3& sensor_m, const Vec3& unit_normal,
                                         const Vec3& light_m) {
  const Vec3 to_light = light_m - sensor_m;
  const double distance = to_light.norm();
  if (distance <= 0.0) return 0.0;
  return std::max(0.0, unit_normal.dot(to_light) / distance);
}

/// The light's mirror image in the floor z = 0.
[[nodiscard]] inline Vec3 mirror_in_floor(const Vec3& light_m) {
  return {light_m.x(), light_m.y(), -light_m.z()};
}

/// The point where the reflected ray sensor -> mirror image meets the floor; the
/// sensor must be above the floor.
[[nodiscard]] inline Vec3 floor_reflection_point(const Vec3& sensor_m, const Vec3& light_m) {
  const Vec3 mirror = mirror_in_floor(light_m);
  const double t = sensor_m.z() / (sensor_m.z() + light_m.z());
  return sensor_m + t * (mirror - sensor_m);
}

/// reflectance * max(0, n . unit(mirror - sensor)), before the shadow test; 0 when
/// reflectance is 0 or the sensor is not above the floor.
[[nodiscard]] inline double reflected_input(const Vec3& sensor_m, const Vec3& unit_normal,
                                            const Vec3& light_m, double reflectance) {
  if (reflectance <= 0.0 || sensor_m.z() <= 0.0) return 0.0;
  return reflectance * direct_input(sensor_m, unit_normal, mirror_in_floor(light_m));
}

/// An analog level, in codes, to a 12-bit ADC code: rounded to nearest, clamped.
[[nodiscard]] inline std::uint16_t to_code(double analog_codes) {
  if (!(analog_codes > 0.0)) return 0;  // also catches NaN
  if (analog_codes >= static_cast<double>(kAdcMaxCode)) return kAdcMaxCode;
  return static_cast<std::uint16_t>(std::floor(analog_codes + 0.5));
}

}  // namespace bodyschema::host_sim
