// Light model (paper 3.1.1): inner product with the direction to the light, constant
// intensity, the floor reflection extension, and the 12-bit quantiser.
#include "host_sim/light_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace bodyschema::host_sim {
namespace {

const Vec3 kLight{0.0, 0.0, 0.5};

TEST(DirectInput, FacingTheLightReadsOneFacingAwayReadsZero) {
  const Vec3 sensor{0.0, 0.0, 0.0};
  EXPECT_NEAR(direct_input(sensor, {0.0, 0.0, 1.0}, kLight), 1.0, 1e-12);
  EXPECT_NEAR(direct_input(sensor, {1.0, 0.0, 0.0}, kLight), 0.0, 1e-12);
  EXPECT_EQ(direct_input(sensor, {0.0, 0.0, -1.0}, kLight), 0.0);  // clamped, not -1
}

TEST(DirectInput, IsTheCosineOfTheAngleToTheLight) {
  const Vec3 sensor{0.5, 0.0, 0.0};  // light 45 degrees up, toward -x
  const Vec3 horizontal_toward{-1.0, 0.0, 0.0};
  EXPECT_NEAR(direct_input(sensor, horizontal_toward, kLight), std::sqrt(0.5), 1e-12);
  const Vec3 tilted = Vec3{-std::cos(0.3), 0.0, std::sin(0.3)};
  EXPECT_NEAR(direct_input(sensor, tilted, kLight), std::cos(kPi / 4.0 - 0.3), 1e-12);
}

TEST(DirectInput, ConstantIntensityWhateverTheDistance) {
  const Vec3 normal = Vec3{-1.0, 0.0, 1.0}.normalized();
  const double near = direct_input({0.1, 0.0, 0.4}, normal, kLight);
  const double far = direct_input({1.0, 0.0, -0.5}, normal, kLight);  // same direction, 10x
  EXPECT_NEAR(near, far, 1e-12);
  EXPECT_NEAR(near, 1.0, 1e-12);
}

TEST(ReflectedInput, SeesTheMirrorImageBelowTheFloor) {
  const Vec3 sensor{0.3, 0.0, 0.2};
  EXPECT_EQ(reflected_input(sensor, {0.0, 0.0, -1.0}, kLight, 0.0), 0.0);
  // Facing straight at the image (0, 0, -0.5).
  const Vec3 to_image = (mirror_in_floor(kLight) - sensor).normalized();
  EXPECT_NEAR(reflected_input(sensor, to_image, kLight, 0.4), 0.4, 1e-12);
  EXPECT_EQ(reflected_input(sensor, -to_image, kLight, 0.4), 0.0);
  // The bounce point is on the floor, on the straight line to the image.
  const Vec3 bounce = floor_reflection_point(sensor, kLight);
  EXPECT_NEAR(bounce.z(), 0.0, 1e-12);
  EXPECT_NEAR((bounce - sensor).normalized().dot(to_image), 1.0, 1e-12);
  // Angle of incidence equals angle of reflection.
  const Vec3 in = (bounce - kLight).normalized();
  const Vec3 out = (sensor - bounce).normalized();
  EXPECT_NEAR(in.x(), out.x(), 1e-12);
  EXPECT_NEAR(in.z(), -out.z(), 1e-12);
}

TEST(ToCode, RoundsAndClampsToTwelveBits) {
  EXPECT_EQ(kAdcMaxCode, 4095);
  EXPECT_EQ(to_code(100.4), 100);
  EXPECT_EQ(to_code(100.5), 101);
  EXPECT_EQ(to_code(-30.0), 0);
  EXPECT_EQ(to_code(4095.2), 4095);
  EXPECT_EQ(to_code(1e9), 4095);
  EXPECT_EQ(to_code(std::numeric_limits<double>::quiet_NaN()), 0);
}

}  // namespace
}  // namespace bodyschema::host_sim
