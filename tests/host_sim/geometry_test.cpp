// Geometry: the shadow and collision primitives against hand-worked cases.
#include "host_sim/geometry.hpp"

#include <gtest/gtest.h>

namespace bodyschema::host_sim {
namespace {

const UprightBox kUnitBox = UprightBox::make({0.0, 0.0}, {1.0, 1.0}, 0.0, 0.0, 1.0);

TEST(WrapAngle, MapsIntoHalfOpenPiInterval) {
  EXPECT_NEAR(wrap_angle(0.0), 0.0, 1e-12);
  EXPECT_NEAR(wrap_angle(3.0 * kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(-kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(-0.5 * kPi - 4.0 * kPi), -0.5 * kPi, 1e-12);
}

TEST(Pose2, ToWorldRotatesThenTranslates) {
  const Pose2 pose{1.0, 2.0, 0.5 * kPi};
  const Vec2 p = pose.to_world({1.0, 0.0});
  EXPECT_NEAR(p.x(), 1.0, 1e-12);
  EXPECT_NEAR(p.y(), 3.0, 1e-12);
}

TEST(SegmentHitsBox, ThroughMissAboveMissBesideAndTouching) {
  EXPECT_TRUE(segment_hits(kUnitBox, {-2.0, 0.0, 0.5}, {2.0, 0.0, 0.5}));
  EXPECT_FALSE(segment_hits(kUnitBox, {-2.0, 0.0, 1.5}, {2.0, 0.0, 1.5}));
  EXPECT_FALSE(segment_hits(kUnitBox, {-2.0, 0.8, 0.5}, {2.0, 0.8, 0.5}));
  EXPECT_TRUE(segment_hits(kUnitBox, {-2.0, 0.5, 0.5}, {2.0, 0.5, 0.5}));  // grazes a face
  // Stops short of the box.
  EXPECT_FALSE(segment_hits(kUnitBox, {-2.0, 0.0, 0.5}, {-0.6, 0.0, 0.5}));
  // Rises over it: enters the x-slab above the top.
  EXPECT_FALSE(segment_hits(kUnitBox, {-0.6, 0.0, 0.9}, {0.0, 0.0, 3.0}));
}

TEST(SegmentHitsBox, YawTurnsTheFootprint) {
  // Turned 45 degrees the unit box is the diamond |x| + |y| <= 0.707.
  const UprightBox turned = UprightBox::make({0.0, 0.0}, {1.0, 1.0}, kPi / 4.0, 0.0, 1.0);
  EXPECT_TRUE(segment_hits(turned, {0.6, -1.0, 0.5}, {0.6, 1.0, 0.5}));
  EXPECT_FALSE(segment_hits(kUnitBox, {0.6, -1.0, 0.5}, {0.6, 1.0, 0.5}));
  EXPECT_FALSE(segment_hits(turned, {0.45, 0.45, 0.5}, {0.46, 0.46, 0.5}));
  EXPECT_TRUE(segment_hits(kUnitBox, {0.45, 0.45, 0.5}, {0.46, 0.46, 0.5}));
}

TEST(SegmentHitsCylinder, BodyBlocksButTopRimDoesNot) {
  const UprightCylinder body{{0.0, 0.0}, 0.0275, 0.0, 0.03};
  EXPECT_TRUE(segment_hits(body, {-0.1, 0.0, 0.01}, {0.1, 0.0, 0.01}));
  EXPECT_FALSE(segment_hits(body, {-0.1, 0.0, 0.05}, {0.1, 0.0, 0.05}));
  EXPECT_FALSE(segment_hits(body, {-0.1, 0.03, 0.01}, {0.1, 0.03, 0.01}));
  // A sensor on the top rim looking at a light across the robot: the ray rises over it.
  EXPECT_FALSE(segment_hits(body, {0.0276, 0.0, 0.0301}, {-0.2, 0.0, 0.5}));
  // The same sensor 1 cm lower on the side wall is shadowed by its own body.
  EXPECT_TRUE(segment_hits(body, {0.0276, 0.0, 0.02}, {-0.2, 0.0, 0.5}));
  // Facing the light, it is clear.
  EXPECT_FALSE(segment_hits(body, {0.0276, 0.0, 0.02}, {0.3, 0.0, 0.5}));
}

TEST(SegmentHitsBall, ThroughMissAndStartingOutsideGoingAway) {
  const Ball head{{0.0, 0.0, 1.0}, 0.1};
  EXPECT_TRUE(segment_hits(head, {-1.0, 0.0, 1.0}, {1.0, 0.0, 1.0}));
  EXPECT_FALSE(segment_hits(head, {-1.0, 0.2, 1.0}, {1.0, 0.2, 1.0}));
  EXPECT_FALSE(segment_hits(head, {0.1001, 0.0, 1.0}, {2.0, 0.0, 1.5}));
  EXPECT_TRUE(segment_hits(head, {0.1001, 0.0, 1.0}, {-2.0, 0.0, 1.5}));
}

TEST(Footprints, DiscOverlapAndArenaContainment) {
  EXPECT_TRUE(disc_overlaps(kUnitBox, {0.55, 0.0}, 0.06));
  EXPECT_FALSE(disc_overlaps(kUnitBox, {0.57, 0.0}, 0.06));
  EXPECT_FALSE(disc_overlaps(kUnitBox, {0.54, 0.54}, 0.05));  // corner: distance 0.057
  EXPECT_TRUE(disc_inside_arena(0.5, {0.47, 0.0}, 0.03));
  EXPECT_FALSE(disc_inside_arena(0.5, {0.0, -0.48}, 0.03));
}

TEST(Rays, DistancesToBoxDiscAndWall) {
  EXPECT_NEAR(ray_distance(kUnitBox, {-2.0, 0.0}, {1.0, 0.0}, 5.0), 1.5, 1e-12);
  EXPECT_EQ(ray_distance(kUnitBox, {-2.0, 0.0}, {1.0, 0.0}, 1.0), kNoHit);
  EXPECT_EQ(ray_distance(kUnitBox, {-2.0, 0.0}, {-1.0, 0.0}, 5.0), kNoHit);
  EXPECT_NEAR(ray_distance(kUnitBox, {0.0, 0.0}, {1.0, 0.0}, 5.0), 0.0, 1e-12);
  EXPECT_NEAR(ray_distance_to_disc({1.0, 0.0}, 0.25, {0.0, 0.0}, {1.0, 0.0}, 2.0), 0.75, 1e-12);
  EXPECT_EQ(ray_distance_to_disc({1.0, 1.0}, 0.25, {0.0, 0.0}, {1.0, 0.0}, 2.0), kNoHit);
  const Vec2 diagonal = Vec2{1.0, 1.0}.normalized();
  EXPECT_NEAR(ray_distance_to_arena_wall(0.5, {0.0, 0.0}, {1.0, 0.0}, 1.0), 0.5, 1e-12);
  EXPECT_NEAR(ray_distance_to_arena_wall(0.5, {0.0, 0.0}, diagonal, 1.0), 0.5 * std::sqrt(2.0), 1e-12);
  EXPECT_EQ(ray_distance_to_arena_wall(0.5, {0.0, 0.0}, {1.0, 0.0}, 0.4), kNoHit);
}

}  // namespace
}  // namespace bodyschema::host_sim
