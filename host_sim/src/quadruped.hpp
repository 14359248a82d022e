// Quadruped: the Aibo-like walker of experiment I-b.
//
// Body: the torso is an upright box that blocks the head's lower-rear sensors from the
// light, or from its reflection in the floor, when the light is behind (it stays
// upright through the gait's few degrees of roll and pitch, which move only the head);
// the head is a ball on a neck pivot at the torso's front top.
// Legs are not modelled: they are below the head and cannot shadow it from a light
// above.
//
// Motion, per step:
//   path   walks forward at walk_speed; the turn rate is drawn with a magnitude in
//          [min, max] and either sign and held for a random time, except when the point
//          wall_margin ahead leaves the arena or nears a box: then it turns at the
//          maximum rate toward the arena centre (a wall) or away from the box, keeps
//          that sense until the point is clear, and keeps it for its next held turn.
//   gait   a trot, phase advancing at gait_hz: the body heaves (bob_amplitude) and
//          pitches twice per stride, sways in yaw and rolls once per stride (the
//          diagonal leg pairs alternate); the head rides on the body. Such small
//          oscillations change all head sensors in phase: they carry no TDOA.
//   head   looks around in sweeps: each new yaw (pitch) target lies across the middle
//          of its range from the last one, at least halfway to the far end; yaw and
//          pitch slew there at head_slew; a new target every [head_hold_min,
//          head_hold_max] s. These large, non-periodic turns carry most of the signal;
//          the gait's fast periodic terms are kept small because a period under 2T
//          samples makes the cross-correlation ambiguous (two peaks in [-T, T]).
//
// Frames: head frame = origin at the head centre, x forward, z up, at zero head yaw
// and pitch. Pitch > 0 is nose down. Sensor k sits at head_radius * d_k, facing d_k.
// Cost per step: O(sensors). Allocates nothing after construction.
#pragma once

#include <cstdint>
#include <span>

#include "host_sim/geometry.hpp"
#include "host_sim/random_stream.hpp"
#include "host_sim/scenario.hpp"
#include "world.hpp"

namespace bodyschema::host_sim {

class Quadruped {
 public:
  Quadruped(const Scenario& scenario, const World& world, std::uint64_t seed);

  /// Moves from one step to the next.
  void advance();

  [[nodiscard]] const Pose2& pose() const { return pose_; }
  [[nodiscard]] UprightBox torso() const;
  [[nodiscard]] Ball head() const;
  /// World positions and unit normals of the head sensors now; both spans hold
  /// sensor_directions.size() entries.
  void sensors(std::span<Vec3> positions_m, std::span<Vec3> normals) const;

 private:
  struct Frame {
    Eigen::Matrix3d rotation;
    Vec3 origin_m;
  };
  [[nodiscard]] Frame head_frame() const;
  [[nodiscard]] double body_yaw() const;
  /// Turn sense (+1 left, -1 right) to avoid what lies at the look-ahead point, 0 if clear.
  [[nodiscard]] double avoid_sign(const Vec2& point_m) const;
  std::uint64_t hold_steps(double min_s, double max_s);

  QuadrupedParameters body_;
  WalkMotion walk_;
  const World* world_;
  double dt_s_;
  RandomStream rng_;
  Pose2 pose_;
  double turn_rad_s_ = 0.0;
  std::uint64_t turn_hold_left_ = 0;
  double turn_sign_ = 1.0;
  bool avoiding_ = false;
  double gait_phase_rad_ = 0.0;
  double head_yaw_rad_ = 0.0;
  double head_pitch_rad_ = 0.0;
  double target_yaw_rad_ = 0.0;
  double target_pitch_rad_ = 0.0;
  std::uint64_t head_hold_left_ = 0;
};

}  // namespace bodyschema::host_sim
