// Geometry of the simulated world: the solids that cast shadows (paper Fig. 2) and the
// footprints robots bump into and feel with their proximity rays.
//
// Frames: world z is up, the floor is z = 0, the arena is the square |x|, |y| <= size/2
// centred on the origin. A heading or yaw is measured counter-clockwise from +x.
//
// Every test here is closed-form and branch-light: O(1) per call, no allocation, no
// state, safe from any context. Touching counts as hitting.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>

namespace bodyschema::host_sim {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kNoHit = std::numeric_limits<double>::infinity();

[[nodiscard]] constexpr double deg_to_rad(double deg) { return deg * (kPi / 180.0); }
[[nodiscard]] constexpr double rad_to_deg(double rad) { return rad * (180.0 / kPi); }

/// Wraps an angle to (-pi, pi].
[[nodiscard]] double wrap_angle(double rad);

/// A planar pose: position on the floor and heading.
struct Pose2 {
  double x_m = 0.0;
  double y_m = 0.0;
  double heading_rad = 0.0;

  [[nodiscard]] Vec2 position() const { return {x_m, y_m}; }
  [[nodiscard]] Vec2 forward() const { return {std::cos(heading_rad), std::sin(heading_rad)}; }
  /// A point given in this pose's frame, in world coordinates.
  [[nodiscard]] Vec2 to_world(const Vec2& local) const {
    const double c = std::cos(heading_rad);
    const double s = std::sin(heading_rad);
    return {x_m + c * local.x() - s * local.y(), y_m + s * local.x() + c * local.y()};
  }
};

/// An upright box: a rectangle of the floor plane (rotated by yaw about its centre)
/// extruded from z_min to z_max. Obstacles and the quadruped's torso.
struct UprightBox {
  Vec2 centre_m = Vec2::Zero();
  Vec2 half_size_m = Vec2::Zero();
  double z_min_m = 0.0;
  double z_max_m = 0.0;
  double cos_yaw = 1.0;
  double sin_yaw = 0.0;

  [[nodiscard]] static UprightBox make(const Vec2& centre_m, const Vec2& size_m, double yaw_rad,
                                       double z_min_m, double z_max_m) {
    return {centre_m, 0.5 * size_m, z_min_m, z_max_m, std::cos(yaw_rad), std::sin(yaw_rad)};
  }
  /// A world point in the box frame (origin at the centre, axes along its sides).
  [[nodiscard]] Vec2 to_local(const Vec2& world) const {
    const Vec2 d = world - centre_m;
    return {cos_yaw * d.x() + sin_yaw * d.y(), -sin_yaw * d.x() + cos_yaw * d.y()};
  }
  [[nodiscard]] Vec2 direction_to_local(const Vec2& world_dir) const {
    return {cos_yaw * world_dir.x() + sin_yaw * world_dir.y(),
            -sin_yaw * world_dir.x() + cos_yaw * world_dir.y()};
  }
};

/// An upright cylinder standing from z_min to z_max: a Khepera's body.
struct UprightCylinder {
  Vec2 centre_m = Vec2::Zero();
  double radius_m = 0.0;
  double z_min_m = 0.0;
  double z_max_m = 0.0;
};

/// A ball: the quadruped's head.
struct Ball {
  Vec3 centre_m = Vec3::Zero();
  double radius_m = 0.0;
};

// --- Shadow tests: does the segment a -> b (closed) meet the solid? -----------------
[[nodiscard]] bool segment_hits(const UprightBox& box, const Vec3& a, const Vec3& b);
[[nodiscard]] bool segment_hits(const UprightCylinder& cylinder, const Vec3& a, const Vec3& b);
[[nodiscard]] bool segment_hits(const Ball& ball, const Vec3& a, const Vec3& b);

// --- Floor-plane tests for collisions and proximity rays ---------------------------
/// Does a disc overlap the box's footprint?
[[nodiscard]] bool disc_overlaps(const UprightBox& box, const Vec2& centre_m, double radius_m);
/// Does a disc stay inside the square arena |x|, |y| <= half_size?
[[nodiscard]] bool disc_inside_arena(double arena_half_size_m, const Vec2& centre_m,
                                     double radius_m);

/// Distance along a ray (unit direction) to a footprint, kNoHit beyond max_range_m.
/// A ray starting inside the solid reports 0.
[[nodiscard]] double ray_distance(const UprightBox& box, const Vec2& origin_m,
                                  const Vec2& direction, double max_range_m);
[[nodiscard]] double ray_distance_to_disc(const Vec2& centre_m, double radius_m,
                                          const Vec2& origin_m, const Vec2& direction,
                                          double max_range_m);
/// Distance from a point inside the arena to its wall along the ray.
[[nodiscard]] double ray_distance_to_arena_wall(double arena_half_size_m, const Vec2& origin_m,
                                                const Vec2& direction, double max_range_m);

}  // namespace bodyschema::host_sim
