// World: the static scene shared by the motion models and the shadow tests - the
// square arena and the box obstacles. Built once from the Scenario.
#pragma once

#include <vector>

#include "host_sim/geometry.hpp"
#include "host_sim/scenario.hpp"

namespace bodyschema::host_sim {

struct World {
  double half_size_m = 0.5;
  std::vector<UprightBox> boxes;

  static World from(const Scenario& scenario) {
    World world;
    world.half_size_m = 0.5 * scenario.arena_size_m;
    for (const BoxObstacle& o : scenario.obstacles) {
      world.boxes.push_back(UprightBox::make(o.centre_m, o.size_m, o.yaw_rad, 0.0, o.height_m));
    }
    return world;
  }

  /// Does a disc on the floor fit: inside the walls and clear of every box?
  [[nodiscard]] bool disc_clear(const Vec2& centre_m, double radius_m) const {
    if (!disc_inside_arena(half_size_m, centre_m, radius_m)) return false;
    for (const UprightBox& box : boxes) {
      if (disc_overlaps(box, centre_m, radius_m)) return false;
    }
    return true;
  }

  /// Distance along a floor ray to the nearest wall or box, kNoHit beyond max_range_m.
  [[nodiscard]] double ray_distance(const Vec2& origin_m, const Vec2& direction,
                                    double max_range_m) const {
    double nearest = ray_distance_to_arena_wall(half_size_m, origin_m, direction, max_range_m);
    for (const UprightBox& box : boxes) {
      const double d = host_sim::ray_distance(box, origin_m, direction, max_range_m);
      if (d < nearest) nearest = d;
    }
    return nearest;
  }
};

}  // namespace bodyschema::host_sim
