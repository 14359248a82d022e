#include "host_sim/geometry.hpp"

#include <algorithm>
#include <cmath>

namespace bodyschema::host_sim {

namespace {

// Below this a direction component counts as zero (the segment is parallel to a slab).
constexpr double kParallel = 1e-15;

// Clips the parameter interval [t0, t1] of p(t) = a + t d to lo <= p <= hi.
bool clip_slab(double a, double d, double lo, double hi, double& t0, double& t1) {
  if (std::abs(d) < kParallel) return a >= lo && a <= hi;
  double ta = (lo - a) / d;
  double tb = (hi - a) / d;
  if (ta > tb) std::swap(ta, tb);
  t0 = std::max(t0, ta);
  t1 = std::min(t1, tb);
  return t0 <= t1;
}

// Clips [t0, t1] to the t where |o + t d| <= r (o, d planar, o relative to the centre).
bool clip_disc(const Vec2& o, const Vec2& d, double r, double& t0, double& t1) {
  const double dd = d.squaredNorm();
  const double oo = o.squaredNorm() - r * r;
  if (dd < kParallel) return oo <= 0.0;
  const double od = o.dot(d);
  const double disc = od * od - dd * oo;
  if (disc < 0.0) return false;
  const double root = std::sqrt(disc);
  t0 = std::max(t0, (-od - root) / dd);
  t1 = std::min(t1, (-od + root) / dd);
  return t0 <= t1;
}

}  // namespace

double wrap_angle(double rad) {
  double wrapped = std::remainder(rad, 2.0 * kPi);
  if (wrapped <= -kPi) wrapped += 2.0 * kPi;
  return wrapped;
}

bool segment_hits(const UprightBox& box, const Vec3& a, const Vec3& b) {
  const Vec2 a_local = box.to_local(a.head<2>());
  const Vec2 d_local = box.direction_to_local((b - a).head<2>());
  double t0 = 0.0;
  double t1 = 1.0;
  return clip_slab(a_local.x(), d_local.x(), -box.half_size_m.x(), box.half_size_m.x(), t0, t1) &&
         clip_slab(a_local.y(), d_local.y(), -box.half_size_m.y(), box.half_size_m.y(), t0, t1) &&
         clip_slab(a.z(), b.z() - a.z(), box.z_min_m, box.z_max_m, t0, t1);
}

bool segment_hits(const UprightCylinder& cylinder, const Vec3& a, const Vec3& b) {
  double t0 = 0.0;
  double t1 = 1.0;
  return clip_slab(a.z(), b.z() - a.z(), cylinder.z_min_m, cylinder.z_max_m, t0, t1) &&
         clip_disc(a.head<2>() - cylinder.centre_m, (b - a).head<2>(), cylinder.radius_m, t0, t1);
}

bool segment_hits(const Ball& ball, const Vec3& a, const Vec3& b) {
  const Vec3 o = a - ball.centre_m;
  const Vec3 d = b - a;
  const double dd = d.squaredNorm();
  const double oo = o.squaredNorm() - ball.radius_m * ball.radius_m;
  if (dd < kParallel) return oo <= 0.0;
  const double od = o.dot(d);
  const double disc = od * od - dd * oo;
  if (disc < 0.0) return false;
  const double root = std::sqrt(disc);
  const double t0 = std::max(0.0, (-od - root) / dd);
  const double t1 = std::min(1.0, (-od + root) / dd);
  return t0 <= t1;
}

bool disc_overlaps(const UprightBox& box, const Vec2& centre_m, double radius_m) {
  const Vec2 p = box.to_local(centre_m);
  const Vec2 nearest{std::clamp(p.x(), -box.half_size_m.x(), box.half_size_m.x()),
                     std::clamp(p.y(), -box.half_size_m.y(), box.half_size_m.y())};
  return (p - nearest).squaredNorm() < radius_m * radius_m;
}

bool disc_inside_arena(double arena_half_size_m, const Vec2& centre_m, double radius_m) {
  const double limit = arena_half_size_m - radius_m;
  return std::abs(centre_m.x()) <= limit && std::abs(centre_m.y()) <= limit;
}

double ray_distance(const UprightBox& box, const Vec2& origin_m, const Vec2& direction,
                    double max_range_m) {
  const Vec2 o = box.to_local(origin_m);
  const Vec2 d = box.direction_to_local(direction);
  double t0 = 0.0;
  double t1 = max_range_m;
  if (!clip_slab(o.x(), d.x(), -box.half_size_m.x(), box.half_size_m.x(), t0, t1)) return kNoHit;
  if (!clip_slab(o.y(), d.y(), -box.half_size_m.y(), box.half_size_m.y(), t0, t1)) return kNoHit;
  return t0;
}

double ray_distance_to_disc(const Vec2& centre_m, double radius_m, const Vec2& origin_m,
                            const Vec2& direction, double max_range_m) {
  double t0 = 0.0;
  double t1 = max_range_m;
  if (!clip_disc(origin_m - centre_m, direction, radius_m, t0, t1)) return kNoHit;
  return t0;
}

double ray_distance_to_arena_wall(double arena_half_size_m, const Vec2& origin_m,
                                  const Vec2& direction, double max_range_m) {
  double distance = kNoHit;
  for (int axis = 0; axis < 2; ++axis) {
    const double d = direction[axis];
    if (std::abs(d) < kParallel) continue;
    const double wall = d > 0.0 ? arena_half_size_m : -arena_half_size_m;
    distance = std::min(distance, std::max(0.0, (wall - origin_m[axis]) / d));
  }
  return distance <= max_range_m ? distance : kNoHit;
}

}  // namespace bodyschema::host_sim
