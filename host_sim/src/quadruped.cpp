#include "quadruped.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace bodyschema::host_sim {

namespace {

// Moves `value` toward `target` by at most `max_step`.
double slew(double value, double target, double max_step) {
  return value + std::clamp(target - value, -max_step, max_step);
}

}  // namespace

Quadruped::Quadruped(const Scenario& scenario, const World& world, std::uint64_t seed)
    : body_(scenario.quadruped),
      walk_(scenario.motion.walk),
      world_(&world),
      dt_s_(static_cast<double>(scenario.step_us) * 1e-6),
      rng_(seed),
      pose_{scenario.motion.start_m.x(), scenario.motion.start_m.y(),
            scenario.motion.start_heading_rad} {}

std::uint64_t Quadruped::hold_steps(double min_s, double max_s) {
  const double steps = std::round(rng_.uniform(min_s, max_s) / dt_s_);
  return std::max<std::uint64_t>(1, static_cast<std::uint64_t>(steps));
}

double Quadruped::body_yaw() const {
  return pose_.heading_rad + walk_.gait_yaw_amplitude_rad * std::sin(gait_phase_rad_);
}

UprightBox Quadruped::torso() const {
  const double z = body_.torso_centre_height_m + walk_.bob_amplitude_m * std::sin(2.0 * gait_phase_rad_);
  const double half_height = 0.5 * body_.torso_size_m.z();
  return UprightBox::make(pose_.position(), body_.torso_size_m.head<2>(), body_yaw(), z - half_height,
                          z + half_height);
}

Quadruped::Frame Quadruped::head_frame() const {
  // Trot: the body rolls once per stride (the diagonal leg pairs alternate), pitches and
  // bobs twice per stride, and sways in yaw once per stride; the head rides on it.
  const double bob = walk_.bob_amplitude_m * std::sin(2.0 * gait_phase_rad_);
  const double body_pitch = walk_.gait_pitch_amplitude_rad * std::cos(2.0 * gait_phase_rad_);
  const double body_roll = walk_.gait_roll_amplitude_rad * std::sin(gait_phase_rad_);
  const Eigen::Matrix3d body_rotation = (Eigen::AngleAxisd(body_yaw(), Vec3::UnitZ()) *
                                         Eigen::AngleAxisd(body_pitch, Vec3::UnitY()) *
                                         Eigen::AngleAxisd(body_roll, Vec3::UnitX()))
                                            .toRotationMatrix();
  const Eigen::Matrix3d head_rotation = (Eigen::AngleAxisd(head_yaw_rad_, Vec3::UnitZ()) *
                                         Eigen::AngleAxisd(head_pitch_rad_, Vec3::UnitY()))
                                            .toRotationMatrix();
  const Vec3 torso_centre{pose_.x_m, pose_.y_m, body_.torso_centre_height_m + bob};
  const Vec3 head_in_body = body_.neck_pivot_m + head_rotation * body_.head_offset_m;
  return {body_rotation * head_rotation, torso_centre + body_rotation * head_in_body};
}

Ball Quadruped::head() const { return {head_frame().origin_m, body_.head_radius_m}; }

void Quadruped::sensors(std::span<Vec3> positions_m, std::span<Vec3> normals) const {
  const Frame frame = head_frame();
  for (std::size_t k = 0; k < body_.sensor_directions.size(); ++k) {
    normals[k] = frame.rotation * body_.sensor_directions[k];
    positions_m[k] = frame.origin_m + body_.head_radius_m * normals[k];
  }
}

double Quadruped::avoid_sign(const Vec2& point_m) const {
  // A box near the look-ahead point: turn away from it (its centre on the left of the
  // heading means turn right). The arena edge: turn toward the centre.
  const Vec2 f = pose_.forward();
  const double clearance = 0.5 * body_.torso_size_m.head<2>().norm();
  for (const UprightBox& box : world_->boxes) {
    if (disc_overlaps(box, point_m, clearance)) {
      const Vec2 to_box = box.centre_m - pose_.position();
      return f.x() * to_box.y() - f.y() * to_box.x() > 0.0 ? -1.0 : 1.0;
    }
  }
  const double limit = world_->half_size_m;
  if (std::abs(point_m.x()) > limit || std::abs(point_m.y()) > limit) {
    const Vec2 to_centre = -pose_.position();
    const double cross = f.x() * to_centre.y() - f.y() * to_centre.x();
    if (std::abs(cross) > 1e-3) return cross > 0.0 ? 1.0 : -1.0;
    return turn_sign_;
  }
  return 0.0;
}

void Quadruped::advance() {
  // Path: random held turns, overridden by turning toward the centre near an edge.
  if (turn_hold_left_ == 0) {
    turn_rad_s_ = rng_.sign() * rng_.uniform(walk_.turn_rate_min_rad_s, walk_.turn_rate_max_rad_s);
    turn_hold_left_ = hold_steps(walk_.turn_hold_min_s, walk_.turn_hold_max_s);
  }
  --turn_hold_left_;
  const Vec2 ahead = pose_.position() + (walk_.wall_margin_m + 0.5 * body_.torso_size_m.x()) * pose_.forward();
  double turn = turn_rad_s_;
  const double sign = avoid_sign(ahead);
  if (sign != 0.0) {
    // Keep the sense of an avoidance turn already under way: a box and a wall, or two
    // boxes, asking for opposite senses would otherwise trap the walker between them.
    if (!avoiding_) turn_sign_ = sign;
    avoiding_ = true;
    turn = turn_sign_ * walk_.turn_rate_max_rad_s;
    // Keep turning this way once clear: a held turn the other way would chatter on
    // the edge of the margin.
    turn_rad_s_ = turn_sign_ * std::abs(turn_rad_s_);
  } else {
    avoiding_ = false;
  }
  const double mid_heading = pose_.heading_rad + 0.5 * turn * dt_s_;
  const Vec2 next = pose_.position() + walk_.walk_speed_mps * dt_s_ * Vec2{std::cos(mid_heading), std::sin(mid_heading)};
  const double half_length = 0.5 * body_.torso_size_m.x();
  if (world_->disc_clear(next, half_length) || !world_->disc_clear(pose_.position(), half_length)) {
    pose_.x_m = next.x();
    pose_.y_m = next.y();
  }
  pose_.heading_rad = wrap_angle(pose_.heading_rad + turn * dt_s_);

  gait_phase_rad_ = std::fmod(gait_phase_rad_ + 2.0 * kPi * walk_.gait_hz * dt_s_, 2.0 * kPi);

  // Head: slew toward a random target, a new one every hold.
  if (head_hold_left_ == 0) {
    // Sweeps, not jitter: each new target lies across the middle of the range from
    // the current one, at least halfway to the far end, so every move turns the head
    // through a large angle in one direction.
    const double yaw_side = target_yaw_rad_ > 0.0 ? -1.0 : 1.0;
    target_yaw_rad_ = yaw_side * rng_.uniform(0.5, 1.0) * walk_.head_yaw_range_rad;
    const double pitch_mid = 0.5 * (walk_.head_pitch_min_rad + walk_.head_pitch_max_rad);
    const double pitch_half = 0.5 * (walk_.head_pitch_max_rad - walk_.head_pitch_min_rad);
    const double pitch_side = target_pitch_rad_ > pitch_mid ? -1.0 : 1.0;
    target_pitch_rad_ = pitch_mid + pitch_side * rng_.uniform(0.5, 1.0) * pitch_half;
    head_hold_left_ = hold_steps(walk_.head_hold_min_s, walk_.head_hold_max_s);
  }
  --head_hold_left_;
  const double max_step = walk_.head_slew_rad_s * dt_s_;
  head_yaw_rad_ = slew(head_yaw_rad_, target_yaw_rad_, max_step);
  head_pitch_rad_ = slew(head_pitch_rad_, target_pitch_rad_, max_step);
}

}  // namespace bodyschema::host_sim
