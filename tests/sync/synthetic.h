// Hand-built skeletons and motions with a known rhythm for the sync tests.
#pragma once

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "motion/motion.h"
#include "motion/skeleton.h"

namespace cadence::test {

// A Y-up stick figure: Hips (6 channels, ZXY) -> LeftLeg, RightLeg (toes as End Sites at y = -8),
// Spine -> Head, LeftArm, RightArm. Rotation order per joint given by `order` (e.g. "ZXY").
inline motion::Skeleton stick_skeleton(const std::string& order = "ZXY") {
  using motion::ChannelType;
  auto rot = [&](char axis) {
    return axis == 'X' ? ChannelType::Xrotation : axis == 'Y' ? ChannelType::Yrotation : ChannelType::Zrotation;
  };
  const std::vector<ChannelType> rotations = {rot(order[0]), rot(order[1]), rot(order[2])};
  motion::Skeleton s;
  auto add = [&](const std::string& name, int parent, Eigen::Vector3d offset, bool root = false) {
    s.names.push_back(name);
    s.parents.push_back(parent);
    s.offsets.push_back(offset);
    std::vector<ChannelType> channels;
    if (root) channels = {ChannelType::Xposition, ChannelType::Yposition, ChannelType::Zposition};
    channels.insert(channels.end(), rotations.begin(), rotations.end());
    s.channels.push_back(channels);
  };
  add("Hips", -1, {0, 0, 0}, true);
  add("LeftLeg", 0, {1, -1, 0});
  s.end_sites.push_back({1, {0, -7, 0}});
  add("RightLeg", 0, {-1, -1, 0});
  s.end_sites.push_back({2, {0, -7, 0}});
  add("Spine", 0, {0, 2, 0});
  add("Head", 3, {0, 3, 0});
  s.end_sites.push_back({4, {0, 1, 0}});
  add("LeftArm", 3, {1.5, 2.5, 0});
  s.end_sites.push_back({5, {3, 0, 0}});
  add("RightArm", 3, {-1.5, 2.5, 0});
  s.end_sites.push_back({6, {-3, 0, 0}});
  motion::index_channels(s);
  return s;
}

// Walking-like motion: legs swing in antiphase with period 2 * beat_period_s (one beat per leg
// extreme, beats at t = phase_s + k * beat_period_s), arms counter-swing, the root walks forward along
// +Z at `speed` units/s while turning at `turn_rad_per_s` about Y, and bobs once per beat.
// amplitude_scale changes how energetic it is.
inline motion::Motion swing_motion(const motion::Skeleton& skeleton, double beat_period_s, double duration_s,
                                   double fps, double phase_s = 0.0, double amplitude_scale = 1.0,
                                   double speed = 4.0, double turn_rad_per_s = 0.2) {
  motion::Motion m;
  m.skeleton = skeleton;
  m.frame_time_s = 1.0 / fps;
  const int frames = static_cast<int>(std::lround(duration_s * fps)) + 1;
  m.channels = motion::FrameMatrix::Zero(frames, skeleton.channel_count());
  const double w = std::numbers::pi / beat_period_s;  // leg period = 2 beats
  auto set_rotation = [&](int f, int joint, char axis, double value) {
    const int first = skeleton.first_channel[static_cast<std::size_t>(joint)];
    for (std::size_t c = 0; c < skeleton.channels[static_cast<std::size_t>(joint)].size(); ++c) {
      const auto t = skeleton.channels[static_cast<std::size_t>(joint)][c];
      if (motion::is_rotation(t) && "XYZ"[motion::channel_axis(t)] == axis) m.channels(f, first + static_cast<int>(c)) = value;
    }
  };
  for (int f = 0; f < frames; ++f) {
    const double t = f / fps;
    // Extremes of sin(w (t - phase) + pi/2) = cos(w (t - phase)) sit at t = phase + k * beat_period_s.
    const double swing = 0.5 * amplitude_scale * std::cos(w * (t - phase_s));
    const double yaw = turn_rad_per_s * t;
    // Root path: integrate the heading (closed form of a circle of radius speed / turn).
    if (turn_rad_per_s != 0.0) {
      const double r = speed / turn_rad_per_s;
      m.channels(f, 0) = r * (1.0 - std::cos(yaw));
      m.channels(f, 2) = r * std::sin(yaw);
    } else {
      m.channels(f, 0) = 0.0;
      m.channels(f, 2) = speed * t;
    }
    m.channels(f, 1) = 8.0 + 0.2 * amplitude_scale * std::cos(2.0 * w * (t - phase_s));
    set_rotation(f, 0, 'Y', yaw);
    set_rotation(f, 1, 'X', swing);
    set_rotation(f, 2, 'X', -swing);
    set_rotation(f, 5, 'X', -0.8 * swing);
    set_rotation(f, 6, 'X', 0.8 * swing);
    set_rotation(f, 3, 'Z', 0.05 * amplitude_scale * std::sin(w * (t - phase_s)));
  }
  return m;
}

// Beat times of swing_motion within [0, duration_s].
inline std::vector<double> swing_beats(double beat_period_s, double duration_s, double phase_s = 0.0) {
  std::vector<double> beats;
  double t = phase_s;
  while (t < 0) t += beat_period_s;
  for (; t <= duration_s + 1e-12; t += beat_period_s) beats.push_back(t);
  return beats;
}

}  // namespace cadence::test
