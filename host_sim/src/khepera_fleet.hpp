// KheperaFleet: the motion of the Khepera-like robots of experiments I-a and II.
//
// Kinematics: differential drive, forward speed v and turn rate omega per step
// (omega = (v_right - v_left) / wheel_base), integrated at the mid-step heading. A move
// that would overlap a wall, a box or the other robot is cut back to the translation
// alone, then to the rotation alone, then to nothing, and the controller is told it
// bumped.
//
// Controllers (MotionMode):
//   rotate  constant omega, v = 0: spinning in place.
//   random  both wheel speeds drawn uniformly in [min, max], held for a random time;
//           redrawn at once after a bump.
//   avoid   Braitenberg-like conditional reflexes on eight proximity rays at the
//           Khepera's IR angles (+-10, +-45, +-90 deg front, +-165 rear): an obstacle on
//           one side turns the robot the other way in proportion to its proximity, a near
//           obstacle ahead slows and then backs the robot; with nothing near, a random
//           wander turn (held for a random time) keeps the paths from repeating.
//   The leader runs the scenario's controller. In experiment II the follower K2 either
//   rides rigidly behind K1 (the pair moves as one vehicle about its midpoint, rays from
//   both bodies), runs its own copy of the controller (free), or is drawn by the virtual
//   spring toward its rest point behind K1 (spring).
//
// Cost per step: O(robots x (8 rays + 3 moves) x boxes). Allocates nothing after
// construction.
#pragma once

#include <array>
#include <cstdint>

#include "host_sim/geometry.hpp"
#include "host_sim/random_stream.hpp"
#include "host_sim/scenario.hpp"
#include "world.hpp"

namespace bodyschema::host_sim {

struct DriveCommand {
  double forward_mps = 0.0;
  double turn_rad_s = 0.0;
};

inline constexpr std::size_t kProximityRays = 8;
/// Ray azimuths in the robot frame: 0-5 front (left to right), 6-7 rear.
inline constexpr std::array<double, kProximityRays> kProximityAngles_deg{
    90.0, 45.0, 10.0, -10.0, -45.0, -90.0, -165.0, 165.0};

/// Proximity in [0, 1] per ray: 1 touching, 0 nothing within range.
using Proximity = std::array<double, kProximityRays>;

class KheperaController {
 public:
  KheperaController(const MotionParameters& motion, const KheperaParameters& robot, double dt_s,
                    std::uint64_t seed);
  DriveCommand next(const Proximity& proximity, bool bumped);

 private:
  DriveCommand next_random(bool bumped);
  DriveCommand next_avoid(const Proximity& proximity, bool bumped);
  std::uint64_t hold_steps(double min_s, double max_s);

  MotionParameters motion_;
  double wheel_base_m_;
  double dt_s_;
  RandomStream rng_;
  std::uint64_t hold_left_ = 0;
  double left_mps_ = 0.0;
  double right_mps_ = 0.0;
  double wander_rad_s_ = 0.0;
  double preferred_turn_ = 1.0;
  std::uint64_t escape_left_ = 0;
};

class KheperaFleet {
 public:
  /// Places the robots at motion.start (K2 behind K1 at the joint distance).
  KheperaFleet(const Scenario& scenario, const World& world, std::uint64_t seed);

  [[nodiscard]] std::size_t robot_count() const { return robot_count_; }
  [[nodiscard]] const Pose2& robot_pose(std::size_t robot) const { return robots_[robot]; }
  [[nodiscard]] Coupling coupling() const { return coupling_; }

  /// Moves every robot from step `step` to step + 1.
  void advance(std::uint64_t step);

 private:
  struct Disc {
    Vec2 offset_m;      // in the vehicle frame
    std::size_t robot;  // which robot this disc is
  };
  // One thing that drives: a single robot, or the rigid pair.
  struct Vehicle {
    Pose2 pose;
    std::array<Disc, 2> discs{};
    std::size_t disc_count = 1;
    bool bumped = false;
  };

  void set_coupling(Coupling coupling);
  void sync_robots(const Vehicle& vehicle);
  [[nodiscard]] bool fits(const Vehicle& vehicle, const Pose2& pose) const;
  [[nodiscard]] Proximity sense(const Vehicle& vehicle) const;
  void move(Vehicle& vehicle, const DriveCommand& command);
  [[nodiscard]] DriveCommand follow_spring() const;

  const World* world_;
  double dt_s_;
  double radius_m_;
  double proximity_range_m_;
  PairParameters pair_;
  std::size_t robot_count_;
  std::array<Pose2, 2> robots_{};
  Coupling coupling_ = Coupling::rigid;
  std::size_t next_phase_ = 0;
  Vehicle leader_;    // K1, or the rigid pair
  Vehicle follower_;  // K2 when not rigid
  KheperaController leader_control_;
  KheperaController follower_control_;
};

}  // namespace bodyschema::host_sim
