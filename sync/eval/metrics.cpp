#include "sync/eval/metrics.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "core/beat_metrics.h"
#include "core/error.h"
#include "core/units.h"

namespace cadence::sync {

OffsetSummary summarize_offsets(const std::vector<double>& offsets_s) {
  std::vector<double> finite, magnitudes;
  for (double d : offsets_s) {
    if (!std::isfinite(d)) continue;
    finite.push_back(d);
    magnitudes.push_back(std::abs(d));
  }
  OffsetSummary out;
  out.count = finite.size();
  if (finite.empty()) return out;
  out.mean_s = std::accumulate(finite.begin(), finite.end(), 0.0) / static_cast<double>(finite.size());
  out.median_abs_s = percentile(magnitudes, 50.0);
  out.p95_abs_s = percentile(magnitudes, 95.0);
  out.max_abs_s = *std::max_element(magnitudes.begin(), magnitudes.end());
  return out;
}

BeatAlignment measure_beat_alignment(const std::vector<double>& music_beats_s,
                                     const std::vector<double>& motion_beats_s,
                                     const AlignmentOptions& options) {
  if (!(options.tolerance_s > 0.0))
    throw ParameterError("alignment: tolerance_s=" + std::to_string(options.tolerance_s) + " must be > 0");
  if (!(options.sigma_s > 0.0))
    throw ParameterError("alignment: sigma_s=" + std::to_string(options.sigma_s) + " must be > 0");
  BeatAlignment out;
  out.music_beat_count = music_beats_s.size();
  out.motion_beat_count = motion_beats_s.size();
  out.offsets_s = nearest_offsets_s(music_beats_s, motion_beats_s);
  out.offsets = summarize_offsets(out.offsets_s);
  out.share_matched = share_matched(music_beats_s, motion_beats_s, options.tolerance_s);
  out.f_measure = beat_f_measure(music_beats_s, motion_beats_s, options.tolerance_s);
  out.score_over_music = beat_alignment_score(music_beats_s, motion_beats_s, options.sigma_s);
  out.score_over_motion = beat_alignment_score(motion_beats_s, music_beats_s, options.sigma_s);
  return out;
}

SpeedRange measure_speed_range(const std::vector<double>& ratios, double band_min, double band_max) {
  SpeedRange out;
  std::size_t outside = 0;
  constexpr double kSlack = 1e-9;  // ratios computed exactly at the band edge are inside
  for (double r : ratios) {
    if (!std::isfinite(r)) continue;
    ++out.count;
    out.min_ratio = out.count == 1 ? r : std::min(out.min_ratio, r);
    out.max_ratio = out.count == 1 ? r : std::max(out.max_ratio, r);
    if (r < band_min - kSlack || r > band_max + kSlack) ++outside;
  }
  if (out.count > 0) out.share_outside = static_cast<double>(outside) / static_cast<double>(out.count);
  return out;
}

Eigen::MatrixXd point_accelerations(const motion::PointMatrix& points, double frame_time_s) {
  if (!(frame_time_s > 0.0))
    throw ParameterError("acceleration: frame_time_s=" + std::to_string(frame_time_s) + " must be > 0");
  const Eigen::Index frames = points.rows();
  const Eigen::Index count = points.cols() / 3;
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(frames, count);
  // [units / frame²] / [s² / frame²] = [units / s²]
  const double inv_dt2 = 1.0 / (frame_time_s * frame_time_s);
  for (Eigen::Index f = 1; f + 1 < frames; ++f) {
    for (Eigen::Index p = 0; p < count; ++p) {
      double sq = 0.0;
      for (Eigen::Index k = 0; k < 3; ++k) {
        const Eigen::Index c = 3 * p + k;
        const double a = points(f + 1, c) - 2.0 * points(f, c) + points(f - 1, c);
        sq += a * a;
      }
      out(f, p) = std::sqrt(sq) * inv_dt2;
    }
  }
  return out;
}

JunctionAcceleration measure_junction_acceleration(const motion::PointMatrix& points, double frame_time_s,
                                                   const std::vector<double>& junction_times_s, double window_s,
                                                   double source_p99) {
  if (!(window_s > 0.0))
    throw ParameterError("junction acceleration: window_s=" + std::to_string(window_s) + " must be > 0");
  const Eigen::MatrixXd accel = point_accelerations(points, frame_time_s);
  const Eigen::Index frames = accel.rows();
  JunctionAcceleration out;
  out.junction_times_s = junction_times_s;
  out.window_s = window_s;
  out.source_p99 = source_p99;
  for (double t : junction_times_s) {
    // Interior frames only: the end rows hold no second difference.
    const auto lo = static_cast<Eigen::Index>(std::ceil(seconds_to_frames(t - window_s, frame_time_s)));
    const auto hi = static_cast<Eigen::Index>(std::floor(seconds_to_frames(t + window_s, frame_time_s)));
    const Eigen::Index first = std::max<Eigen::Index>(lo, 1);
    const Eigen::Index last = std::min<Eigen::Index>(hi, frames - 2);
    double peak = kNaN;
    if (std::isfinite(t) && first <= last && accel.cols() > 0) {
      peak = 0.0;
      for (Eigen::Index f = first; f <= last; ++f) peak = std::max(peak, accel.row(f).maxCoeff());
    }
    const double ratio = source_p99 > 0.0 ? peak / source_p99 : 0.0;
    out.peak_per_junction.push_back(peak);
    out.ratio_per_junction.push_back(ratio);
    if (std::isfinite(ratio) && (ratio > out.worst_ratio || !std::isfinite(out.worst_time_s))) {
      out.worst_ratio = std::max(out.worst_ratio, ratio);
      out.worst_peak = peak;
      out.worst_time_s = t;
    }
  }
  return out;
}

double junction_reference_p99(std::vector<double> source_accelerations) {
  return source_accelerations.empty() ? 0.0 : percentile(std::move(source_accelerations), 99.0);
}

namespace {

// Lowest value of `values` within ±half frames of every frame (monotone deque, O(n)).
std::vector<double> sliding_minimum(const std::vector<double>& values, std::size_t half) {
  const std::size_t n = values.size();
  std::vector<double> out(n);
  std::vector<std::size_t> deque(n);  // indices with increasing values; [head, tail)
  std::size_t head = 0, tail = 0, next = 0;
  for (std::size_t f = 0; f < n; ++f) {
    const std::size_t last = std::min(n - 1, f + half);
    for (; next <= last; ++next) {
      while (tail > head && values[deque[tail - 1]] >= values[next]) --tail;
      deque[tail++] = next;
    }
    while (deque[head] + half < f) ++head;
    out[f] = values[deque[head]];
  }
  return out;
}

void check_positive(double value, const char* name) {
  if (!(value > 0.0)) throw ParameterError(std::string("foot skate: ") + name + "=" + std::to_string(value) + " must be > 0");
}

}  // namespace

FootSkate measure_foot_skate(const motion::PointMatrix& points, double frame_time_s,
                             const std::vector<int>& foot_points, motion::Axis up, double body_height,
                             const FootSkateOptions& options) {
  check_positive(frame_time_s, "frame_time_s");
  check_positive(body_height, "body_height");
  check_positive(options.contact_height_fraction, "contact_height_fraction");
  check_positive(options.floor_window_s, "floor_window_s");
  check_positive(options.max_floor_drift_fraction, "max_floor_drift_fraction");
  check_positive(options.slide_speed_fraction, "slide_speed_fraction");
  if (!(options.floor_percentile >= 0.0 && options.floor_percentile <= 100.0))
    throw ParameterError("foot skate: floor_percentile=" + std::to_string(options.floor_percentile) +
                         " must be in [0, 100]");
  if (!(options.speed_baseline_s >= 0.0))
    throw ParameterError("foot skate: speed_baseline_s=" + std::to_string(options.speed_baseline_s) +
                         " must be >= 0");
  const Eigen::Index point_count = points.cols() / 3;
  for (int p : foot_points)
    if (p < 0 || p >= point_count)
      throw ParameterError("foot skate: foot point " + std::to_string(p) + " is outside the " +
                           std::to_string(point_count) + " points");

  FootSkate out;
  out.foot_points = foot_points;
  out.body_height = body_height;
  const int up_axis = static_cast<int>(up);
  const int h1 = (up_axis + 1) % 3, h2 = (up_axis + 2) % 3;  // the ground-plane axes
  const double contact_height = options.contact_height_fraction * body_height;
  const double slide_speed = options.slide_speed_fraction * body_height;
  const auto frames = static_cast<std::size_t>(points.rows());
  // [s] / [s/frame] = [frames]
  const auto half_window = static_cast<std::size_t>(std::lround(seconds_to_frames(options.floor_window_s, frame_time_s)));
  const auto k = static_cast<std::size_t>(
      std::max(1L, std::lround(seconds_to_frames(0.5 * options.speed_baseline_s, frame_time_s))));
  std::vector<double> speeds;
  for (int p : foot_points) {
    if (frames < 2 * k + 1) break;
    std::vector<double> heights(frames);
    for (std::size_t f = 0; f < frames; ++f) heights[f] = points(static_cast<Eigen::Index>(f), 3 * p + up_axis);
    const double cap = percentile(heights, options.floor_percentile) + options.max_floor_drift_fraction * body_height;
    const std::vector<double> local = sliding_minimum(heights, half_window);
    std::vector<char> contact(frames);
    for (std::size_t f = 0; f < frames; ++f) contact[f] = heights[f] - std::min(local[f], cap) < contact_height;
    for (std::size_t f = k; f + k < frames; ++f) {
      ++out.frames;
      bool down = true;
      for (std::size_t g = f - k; g <= f + k && down; ++g) down = contact[g] != 0;
      if (!down) continue;
      ++out.contact_frames;
      const auto a = static_cast<Eigen::Index>(f - k), b = static_cast<Eigen::Index>(f + k);
      const double d1 = points(b, 3 * p + h1) - points(a, 3 * p + h1);
      const double d2 = points(b, 3 * p + h2) - points(a, 3 * p + h2);
      // [units] / ([frames] * [s/frame]) = [units/s]
      speeds.push_back(std::hypot(d1, d2) / (static_cast<double>(2 * k) * frame_time_s));
    }
  }
  if (out.frames > 0) out.contact_share = static_cast<double>(out.contact_frames) / static_cast<double>(out.frames);
  if (!speeds.empty()) {
    out.mean_speed = std::accumulate(speeds.begin(), speeds.end(), 0.0) / static_cast<double>(speeds.size());
    out.p95_speed = percentile(speeds, 95.0);
    const auto fast = std::count_if(speeds.begin(), speeds.end(), [&](double v) { return v > slide_speed; });
    out.sliding_share = static_cast<double>(fast) / static_cast<double>(speeds.size());
    out.mean_speed_heights = out.mean_speed / body_height;
  }
  return out;
}

std::vector<int> find_foot_points(const motion::Skeleton& skeleton, motion::Axis up) {
  const std::vector<Eigen::Vector3d> rest = motion::rest_points(skeleton);
  const int joints = skeleton.joint_count();
  const int axis = static_cast<int>(up);
  if (rest.empty()) return {};
  double lo = rest.front()[axis], hi = lo;
  for (const auto& p : rest) {
    lo = std::min(lo, p[axis]);
    hi = std::max(hi, p[axis]);
  }
  const double limit = lo + 0.25 * (hi - lo);
  std::vector<int> sites(skeleton.end_sites.size());
  std::iota(sites.begin(), sites.end(), 0);
  std::stable_sort(sites.begin(), sites.end(), [&](int a, int b) {
    return rest[static_cast<std::size_t>(joints + a)][axis] < rest[static_cast<std::size_t>(joints + b)][axis];
  });
  std::vector<int> out;
  for (std::size_t k = 0; k < sites.size() && k < 2; ++k) {
    const motion::EndSite& site = skeleton.end_sites[static_cast<std::size_t>(sites[k])];
    if (rest[static_cast<std::size_t>(joints + sites[k])][axis] > limit) break;
    if (site.offset.norm() > 1e-3 * (hi - lo)) out.push_back(joints + sites[k]);
    out.push_back(site.parent);
    const int ankle = skeleton.parents[static_cast<std::size_t>(site.parent)];
    if (ankle >= 0) out.push_back(ankle);
  }
  return out;
}

}  // namespace cadence::sync
