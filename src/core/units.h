// Unit conversions used everywhere; no open-coded "* fps" in algorithm code.
// A clip of N frames at frame time dt lasts (N - 1) * dt: frame i sits at time i * dt.
#pragma once

#include <cmath>
#include <numbers>

namespace cadence {

constexpr double kSecondsPerMinute = 60.0;

constexpr double frames_to_seconds(double frames, double frame_time_s) { return frames * frame_time_s; }
constexpr double seconds_to_frames(double seconds, double frame_time_s) { return seconds / frame_time_s; }
constexpr double samples_to_seconds(double samples, double sample_rate_hz) { return samples / sample_rate_hz; }
constexpr double seconds_to_samples(double seconds, double sample_rate_hz) { return seconds * sample_rate_hz; }

// [s/min] / [s/beat] = [beats/min]
constexpr double period_s_to_bpm(double period_s) { return kSecondsPerMinute / period_s; }
constexpr double bpm_to_period_s(double tempo_bpm) { return kSecondsPerMinute / tempo_bpm; }

constexpr double degrees_to_radians(double degrees) { return degrees * (std::numbers::pi / 180.0); }
constexpr double radians_to_degrees(double radians) { return radians * (180.0 / std::numbers::pi); }

// Duration of a clip of frame_count frames: (N - 1) * dt, 0 for an empty clip.
constexpr double clip_duration_s(long frame_count, double frame_time_s) {
  return frame_count > 0 ? static_cast<double>(frame_count - 1) * frame_time_s : 0.0;
}

}  // namespace cadence
