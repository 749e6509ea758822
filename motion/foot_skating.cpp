#include "motion/foot_skating.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"
#include "core/units.h"

namespace cadence::motion {

namespace {

// EDGE and Lodge evaluate at 30 fps: displacements per frame there are per 1/30 s.
constexpr double kPublishedFrameTime_s = 1.0 / 30.0;

void check_inputs(const PointMatrix& points, double frame_time_s, const std::vector<LegChain>& legs,
                  double metres_per_unit, const char* what) {
  const auto fail = [&](const std::string& message) { throw ParameterError(std::string(what) + ": " + message); };
  if (!(frame_time_s > 0.0)) fail("frame_time_s=" + std::to_string(frame_time_s) + " must be > 0");
  if (!(metres_per_unit > 0.0)) fail("metres_per_unit=" + std::to_string(metres_per_unit) + " must be > 0");
  const Eigen::Index point_count = points.cols() / 3;
  for (const LegChain& leg : legs)
    for (int p : {leg.ankle, leg.toe_point})
      if (p < 0 || p >= point_count)
        fail("point " + std::to_string(p) + " of leg " + leg.name + " is outside the " + std::to_string(point_count) +
             " points");
}

// Frames in a baseline of baseline_s (the nearest whole number, at least one).
int baseline_frames(double baseline_s, double frame_time_s) {
  return std::max(1, static_cast<int>(std::lround(seconds_to_frames(baseline_s, frame_time_s))));
}

Eigen::Vector3d point_at(const PointMatrix& points, Eigen::Index frame, int point) {
  return points.block<1, 3>(frame, 3 * point).transpose();
}

// Ground-plane distance between two positions.
double ground_distance(const Eigen::Vector3d& a, const Eigen::Vector3d& b, int up) {
  Eigen::Vector3d d = b - a;
  d[up] = 0.0;
  return d.norm();
}

}  // namespace

SkatingRatio measure_skating_ratio(const PointMatrix& points, double frame_time_s, const std::vector<LegChain>& legs,
                                   Axis up, double metres_per_unit, const SkatingOptions& options) {
  check_inputs(points, frame_time_s, legs, metres_per_unit, "skating ratio");
  const auto check = [](bool ok, const char* name, double value, const char* rule) {
    if (!ok) throw ParameterError(std::string("skating ratio: ") + name + "=" + std::to_string(value) + " must be " + rule);
  };
  check(options.ankle_contact_m > 0.0, "ankle_contact_m", options.ankle_contact_m, "> 0");
  check(options.toe_contact_m > 0.0, "toe_contact_m", options.toe_contact_m, "> 0");
  check(options.toe_speed_m_s > 0.0, "toe_speed_m_s", options.toe_speed_m_s, "> 0");
  check(options.ground_tolerance_m >= 0.0, "ground_tolerance_m", options.ground_tolerance_m, ">= 0");
  check(options.speed_baseline_s >= 0.0, "speed_baseline_s", options.speed_baseline_s, ">= 0");

  SkatingRatio out;
  out.contact_frames.assign(legs.size(), 0);
  out.skating_frames.assign(legs.size(), 0);
  const Eigen::Index frames = points.rows();
  out.frame_state.assign(legs.size(), std::vector<char>(static_cast<std::size_t>(frames), 0));
  if (legs.empty() || frames == 0) return out;
  const int axis = static_cast<int>(up);
  double lowest = points(0, 3 * legs.front().toe_point + axis), highest = lowest;
  for (const LegChain& leg : legs) {
    lowest = std::min(lowest, points(0, 3 * leg.toe_point + axis));
    highest = std::max(highest, points(0, 3 * leg.toe_point + axis));
  }
  out.ground_height = std::isfinite(options.ground_height) ? options.ground_height
                      : (highest - lowest) * metres_per_unit < options.ground_tolerance_m && legs.size() == 2
                          ? 0.5 * (lowest + highest)
                          : lowest;
  const int k = baseline_frames(options.speed_baseline_s, frame_time_s);
  if (frames <= k) return out;
  const double ankle_limit = options.ankle_contact_m / metres_per_unit, toe_limit = options.toe_contact_m / metres_per_unit;
  // [m/s] * [s] / [m/unit] = [units] over the baseline
  const double slide_limit = options.toe_speed_m_s * frames_to_seconds(k, frame_time_s) / metres_per_unit;
  double sum = 0.0;
  for (std::size_t i = 0; i < legs.size(); ++i) {
    const LegChain& leg = legs[i];
    for (Eigen::Index f = 0; f + k < frames; ++f) {
      const bool contact = points(f, 3 * leg.ankle + axis) - out.ground_height <= ankle_limit &&
                           points(f, 3 * leg.toe_point + axis) - out.ground_height <= toe_limit;
      if (!contact) continue;
      ++out.contact_frames[i];
      char& state = out.frame_state[i][static_cast<std::size_t>(f)];
      state = 1;
      if (ground_distance(point_at(points, f, leg.toe_point), point_at(points, f + k, leg.toe_point), axis) > slide_limit) {
        ++out.skating_frames[i];
        state = 2;
      }
    }
    if (out.contact_frames[i] > 0)
      sum += static_cast<double>(out.skating_frames[i]) / static_cast<double>(out.contact_frames[i]);
  }
  out.ratio = sum / static_cast<double>(legs.size());
  return out;
}

double measure_pfc(const PointMatrix& points, double frame_time_s, int root_point, const std::vector<LegChain>& legs,
                   Axis up, double metres_per_unit) {
  check_inputs(points, frame_time_s, legs, metres_per_unit, "PFC");
  if (legs.size() != 2) throw ParameterError("PFC: needs two legs, got " + std::to_string(legs.size()));
  if (root_point < 0 || root_point >= points.cols() / 3)
    throw ParameterError("PFC: root point " + std::to_string(root_point) + " is outside the matrix");
  const int axis = static_cast<int>(up);
  const int k = baseline_frames(kPublishedFrameTime_s, frame_time_s);
  const Eigen::Index frames = points.rows();
  if (frames < 2 * k + 1) return std::numeric_limits<double>::quiet_NaN();
  const double step_s = frames_to_seconds(k, frame_time_s);
  // [m per baseline] * [published frame / baseline]: displacement per 1/30 s, as EDGE measures it at 30 fps
  const double per_published_frame = metres_per_unit * kPublishedFrameTime_s / step_s;
  std::vector<double> root_acceleration, feet_product;
  for (Eigen::Index c = k; c + k < frames; ++c) {
    Eigen::Vector3d a = (point_at(points, c + k, root_point) - 2.0 * point_at(points, c, root_point) +
                         point_at(points, c - k, root_point)) / (step_s * step_s);
    a[axis] = std::max(a[axis], 0.0);
    root_acceleration.push_back(a.norm());
    double product = 1.0;
    for (const LegChain& leg : legs) {
      const double ankle = ground_distance(point_at(points, c, leg.ankle), point_at(points, c + k, leg.ankle), axis);
      const double toe = ground_distance(point_at(points, c, leg.toe_point), point_at(points, c + k, leg.toe_point), axis);
      product *= std::min(ankle, toe) * per_published_frame;
    }
    feet_product.push_back(product);
  }
  const double peak = *std::max_element(root_acceleration.begin(), root_acceleration.end());
  if (!(peak > 0.0)) return 0.0;
  double sum = 0.0;
  for (std::size_t i = 0; i < feet_product.size(); ++i) sum += feet_product[i] * root_acceleration[i] / peak;
  constexpr double kEdgeScale = 1e4;
  return kEdgeScale * sum / static_cast<double>(feet_product.size());
}

}  // namespace cadence::motion
