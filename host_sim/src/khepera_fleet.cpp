#include "khepera_fleet.hpp"

#include <algorithm>
#include <cmath>

namespace bodyschema::host_sim {

namespace {

Pose2 integrate(const Pose2& pose, const DriveCommand& command, double dt_s) {
  const double mid_heading = pose.heading_rad + 0.5 * command.turn_rad_s * dt_s;
  Pose2 next = pose;
  next.x_m += command.forward_mps * dt_s * std::cos(mid_heading);
  next.y_m += command.forward_mps * dt_s * std::sin(mid_heading);
  next.heading_rad = wrap_angle(pose.heading_rad + command.turn_rad_s * dt_s);
  return next;
}

}  // namespace

// --- KheperaController --------------------------------------------------------------

KheperaController::KheperaController(const MotionParameters& motion,
                                     const KheperaParameters& robot, double dt_s,
                                     std::uint64_t seed)
    : motion_(motion), wheel_base_m_(robot.wheel_base_m), dt_s_(dt_s), rng_(seed) {}

std::uint64_t KheperaController::hold_steps(double min_s, double max_s) {
  const double steps = std::round(rng_.uniform(min_s, max_s) / dt_s_);
  return std::max<std::uint64_t>(1, static_cast<std::uint64_t>(steps));
}

DriveCommand KheperaController::next(const Proximity& proximity, bool bumped) {
  switch (motion_.mode) {
    case MotionMode::rotate: return {0.0, motion_.rotate.angular_speed_rad_s};
    case MotionMode::random: return next_random(bumped);
    case MotionMode::avoid: return next_avoid(proximity, bumped);
    case MotionMode::walk: break;
  }
  return {};
}

DriveCommand KheperaController::next_random(bool bumped) {
  const RandomMotion& r = motion_.random;
  if (hold_left_ == 0 || bumped) {
    left_mps_ = rng_.uniform(r.wheel_speed_min_mps, r.wheel_speed_max_mps);
    right_mps_ = rng_.uniform(r.wheel_speed_min_mps, r.wheel_speed_max_mps);
    hold_left_ = hold_steps(r.hold_min_s, r.hold_max_s);
  }
  --hold_left_;
  return {0.5 * (left_mps_ + right_mps_), (right_mps_ - left_mps_) / wheel_base_m_};
}

DriveCommand KheperaController::next_avoid(const Proximity& p, bool bumped) {
  const AvoidMotion& a = motion_.avoid;
  // Side sums, weighted toward the front rays (the Khepera Braitenberg pattern).
  const double left = 0.5 * p[0] + 1.0 * p[1] + 1.5 * p[2];
  const double right = 0.5 * p[5] + 1.0 * p[4] + 1.5 * p[3];
  const double front = std::max({p[2], p[3], 0.7 * p[1], 0.7 * p[4]});
  const double rear = std::max(p[6], p[7]);
  if (std::abs(left - right) > 0.2) preferred_turn_ = right > left ? 1.0 : -1.0;

  if (hold_left_ == 0) {
    wander_rad_s_ = rng_.uniform(-a.wander_turn_rad_s, a.wander_turn_rad_s);
    hold_left_ = hold_steps(a.hold_min_s, a.hold_max_s);
  }
  --hold_left_;

  if (bumped && escape_left_ == 0) {
    // Conditional reflex on contact: back off while turning away, for a random while.
    if (std::abs(left - right) <= 0.2) preferred_turn_ = rng_.sign();
    escape_left_ = hold_steps(0.5, 1.5);
  }
  if (escape_left_ > 0) {
    --escape_left_;
    return {rear < 0.5 ? -0.25 * a.cruise_speed_mps : 0.0, preferred_turn_ * a.reflex_turn_rad_s};
  }

  double turn = a.reflex_turn_rad_s * (right - left) / 3.0 + wander_rad_s_ * (1.0 - front);
  if (front > 0.3 && std::abs(left - right) <= 0.2) turn += preferred_turn_ * a.reflex_turn_rad_s * front;
  turn = std::clamp(turn, -a.reflex_turn_rad_s, a.reflex_turn_rad_s);
  double forward = a.cruise_speed_mps * (1.0 - 1.2 * front);
  forward = std::clamp(forward, rear > 0.5 ? 0.0 : -0.3 * a.cruise_speed_mps, a.cruise_speed_mps);
  return {forward, turn};
}

// --- KheperaFleet ---------------------------------------------------------------------

KheperaFleet::KheperaFleet(const Scenario& scenario, const World& world, std::uint64_t seed)
    : world_(&world),
      dt_s_(static_cast<double>(scenario.step_us) * 1e-6),
      radius_m_(scenario.khepera.radius_m),
      proximity_range_m_(scenario.motion.avoid.proximity_range_m),
      pair_(scenario.pair),
      robot_count_(scenario.robot == RobotType::khepera_pair ? 2 : 1),
      leader_control_(scenario.motion, scenario.khepera, dt_s_, derive_seed(seed, 1)),
      follower_control_(scenario.motion, scenario.khepera, dt_s_, derive_seed(seed, 2)) {
  const Pose2 start{scenario.motion.start_m.x(), scenario.motion.start_m.y(),
                    scenario.motion.start_heading_rad};
  robots_[0] = start;
  leader_.pose = start;
  leader_.discs[0] = {Vec2::Zero(), 0};
  if (robot_count_ == 2) {
    const Vec2 k2 = start.to_world({-pair_.joint_distance_m, 0.0});
    robots_[1] = {k2.x(), k2.y(), start.heading_rad};
    follower_.pose = robots_[1];
    follower_.discs[0] = {Vec2::Zero(), 1};
    coupling_ = Coupling::free;  // so that set_coupling(rigid) below builds the pair
    set_coupling(pair_.phases.front().coupling);
    next_phase_ = 1;
  }
}

void KheperaFleet::set_coupling(Coupling coupling) {
  if (coupling == coupling_) return;
  if (coupling == Coupling::rigid) {
    // One vehicle about the midpoint of K1 (front) and K2 (behind).
    const double half = 0.5 * pair_.joint_distance_m;
    const Vec2 mid = robots_[0].to_world({-half, 0.0});
    leader_.pose = {mid.x(), mid.y(), robots_[0].heading_rad};
    leader_.discs = {Disc{{half, 0.0}, 0}, Disc{{-half, 0.0}, 1}};
    leader_.disc_count = 2;
  } else if (coupling_ == Coupling::rigid) {
    // Release: each robot becomes its own vehicle where it stands.
    leader_.pose = robots_[0];
    leader_.discs[0] = {Vec2::Zero(), 0};
    leader_.disc_count = 1;
    follower_.pose = robots_[1];
    follower_.bumped = false;
  }
  coupling_ = coupling;
}

void KheperaFleet::sync_robots(const Vehicle& vehicle) {
  for (std::size_t d = 0; d < vehicle.disc_count; ++d) {
    const Disc& disc = vehicle.discs[d];
    const Vec2 c = vehicle.pose.to_world(disc.offset_m);
    robots_[disc.robot] = {c.x(), c.y(), vehicle.pose.heading_rad};
  }
}

bool KheperaFleet::fits(const Vehicle& vehicle, const Pose2& pose) const {
  for (std::size_t d = 0; d < vehicle.disc_count; ++d) {
    const Disc& disc = vehicle.discs[d];
    const Vec2 c = pose.to_world(disc.offset_m);
    if (!world_->disc_clear(c, radius_m_)) return false;
    // The other robot, when it is not part of this vehicle.
    if (robot_count_ == 2 && vehicle.disc_count == 1) {
      const Pose2& other = robots_[1 - disc.robot];
      if ((c - other.position()).norm() < 2.0 * radius_m_) return false;
    }
  }
  return true;
}

Proximity KheperaFleet::sense(const Vehicle& vehicle) const {
  Proximity proximity{};
  const double reach = radius_m_ + proximity_range_m_;
  for (std::size_t d = 0; d < vehicle.disc_count; ++d) {
    const Disc& disc = vehicle.discs[d];
    const Vec2 c = vehicle.pose.to_world(disc.offset_m);
    for (std::size_t i = 0; i < kProximityRays; ++i) {
      const double a = vehicle.pose.heading_rad + deg_to_rad(kProximityAngles_deg[i]);
      const Vec2 dir{std::cos(a), std::sin(a)};
      double distance = world_->ray_distance(c, dir, reach);
      if (robot_count_ == 2 && vehicle.disc_count == 1) {
        const Pose2& other = robots_[1 - disc.robot];
        distance = std::min(distance, ray_distance_to_disc(other.position(), radius_m_, c, dir, reach));
      }
      if (distance <= reach) {
        const double surface = std::max(0.0, distance - radius_m_);
        proximity[i] = std::max(proximity[i], std::clamp(1.0 - surface / proximity_range_m_, 0.0, 1.0));
      }
    }
  }
  return proximity;
}

void KheperaFleet::move(Vehicle& vehicle, const DriveCommand& command) {
  const Pose2 full = integrate(vehicle.pose, command, dt_s_);
  vehicle.bumped = false;
  if (fits(vehicle, full)) {
    vehicle.pose = full;
  } else {
    vehicle.bumped = true;
    const Pose2 translated{full.x_m, full.y_m, vehicle.pose.heading_rad};
    const Pose2 rotated{vehicle.pose.x_m, vehicle.pose.y_m, full.heading_rad};
    if (command.forward_mps != 0.0 && fits(vehicle, translated)) {
      vehicle.pose = translated;
    } else if (fits(vehicle, rotated)) {
      vehicle.pose = rotated;
    }
  }
  sync_robots(vehicle);
}

DriveCommand KheperaFleet::follow_spring() const {
  const Pose2& k1 = robots_[0];
  const Pose2& k2 = robots_[1];
  const Vec2 rest_point = k1.to_world({-pair_.spring_rest_m, 0.0});
  const Vec2 stretch = rest_point - k2.position();
  const double length = stretch.norm();
  DriveCommand command;
  if (length < 0.002) {
    // At rest: line up with K1.
    command.turn_rad_s = std::clamp(2.0 * wrap_angle(k1.heading_rad - k2.heading_rad),
                                    -pair_.follower_max_turn_rad_s, pair_.follower_max_turn_rad_s);
    return command;
  }
  // A towed cart: turn to face the pull and drive forward only, so K2 trails K1 facing
  // the way it goes (backing up would leave it running tail first).
  const double bearing = wrap_angle(std::atan2(stretch.y(), stretch.x()) - k2.heading_rad);
  command.forward_mps = std::clamp(pair_.spring_gain_per_s * length * std::cos(bearing), 0.0,
                                   pair_.follower_max_speed_mps);
  command.turn_rad_s = std::clamp(4.0 * bearing, -pair_.follower_max_turn_rad_s,
                                  pair_.follower_max_turn_rad_s);
  return command;
}

void KheperaFleet::advance(std::uint64_t step) {
  if (robot_count_ == 2 && next_phase_ < pair_.phases.size() &&
      pair_.phases[next_phase_].start_step <= step) {
    // A phase starting at step s governs every move from step s to s + 1 onward.
    set_coupling(pair_.phases[next_phase_].coupling);
    ++next_phase_;
  }
  move(leader_, leader_control_.next(sense(leader_), leader_.bumped));
  if (robot_count_ == 2 && coupling_ != Coupling::rigid) {
    const DriveCommand command = coupling_ == Coupling::free
                                     ? follower_control_.next(sense(follower_), follower_.bumped)
                                     : follow_spring();
    move(follower_, command);
  }
}

}  // namespace bodyschema::host_sim
