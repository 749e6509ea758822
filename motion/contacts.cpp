#include "motion/contacts.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <numeric>
#include <string>

#include "core/numerics.h"
#include "core/error.h"
#include "core/units.h"

namespace cadence::motion {

namespace {

// The leg above End Site `site`, or a chain with hip == -1 when the bones above it are not a leg.
LegChain leg_above(const Skeleton& skeleton, int site, double long_bone) {
  LegChain leg;
  const EndSite& end = skeleton.end_sites[static_cast<std::size_t>(site)];
  int below = -1;  // the chain joint under `joint`, towards the End Site
  for (int joint = end.parent; joint > 0; below = joint, joint = skeleton.parents[static_cast<std::size_t>(joint)]) {
    if (skeleton.offsets[static_cast<std::size_t>(joint)].norm() < long_bone) continue;
    const int knee = skeleton.parents[static_cast<std::size_t>(joint)];
    if (knee <= 0 || skeleton.offsets[static_cast<std::size_t>(knee)].norm() < long_bone) return leg;
    leg.ankle = joint;
    leg.knee = knee;
    leg.hip = skeleton.parents[static_cast<std::size_t>(knee)];
    leg.toe_point = below >= 0 ? below : skeleton.joint_count() + site;
    leg.name = skeleton.names[static_cast<std::size_t>(joint)];
    return leg;
  }
  return leg;
}

void check_option(bool ok, const char* name, double value, const char* rule) {
  if (!ok) throw ParameterError(std::string("contacts: ") + name + "=" + std::to_string(value) + " must be " + rule);
}

// Per frame: whether the point is near its planted height and slow, for the enter and exit thresholds.
struct PointState {
  std::vector<char> enter, stay;
};

PointState point_state(const PointMatrix& points, int point, int up, const std::vector<double>& planted, double frame_time_s,
                       int half_baseline, double metres_per_unit, const ContactOptions& options) {
  const int frames = static_cast<int>(points.rows());
  PointState out;
  out.enter.assign(static_cast<std::size_t>(frames), 0);
  out.stay.assign(static_cast<std::size_t>(frames), 0);
  for (int f = 0; f < frames; ++f) {
    const int a = std::max(0, f - half_baseline), b = std::min(frames - 1, f + half_baseline);
    if (a == b) continue;
    const Eigen::Vector3d d = points.block<1, 3>(b, 3 * point).transpose() - points.block<1, 3>(a, 3 * point).transpose();
    // [units] * [m/unit] / ([frames] * [s/frame]) = [m/s]
    const double speed_m_s = d.norm() * metres_per_unit / frames_to_seconds(b - a, frame_time_s);
    const double height_m = (points(f, 3 * point + up) - planted[static_cast<std::size_t>(f)]) * metres_per_unit;
    const auto s = static_cast<std::size_t>(f);
    out.enter[s] = height_m < options.enter_height_m && speed_m_s < options.enter_speed_m_s;
    out.stay[s] = height_m < options.exit_height_m && speed_m_s < options.exit_speed_m_s;
  }
  return out;
}

// Per frame the lowest of values within +-half frames, capped at `cap`. A sliding-window minimum (the
// window's candidates in a deque, increasing): linear in the frames whatever the window.
std::vector<double> local_floor(const std::vector<double>& values, int half, double cap) {
  const int n = static_cast<int>(values.size());
  std::vector<double> out(values.size());
  std::deque<int> candidates;  // frames in the window, values increasing from the front
  int added = 0;               // frames [0, added) have been pushed
  for (int f = 0; f < n; ++f) {
    for (; added < std::min(n, f + half + 1); ++added) {
      while (!candidates.empty() && values[static_cast<std::size_t>(candidates.back())] >= values[static_cast<std::size_t>(added)])
        candidates.pop_back();
      candidates.push_back(added);
    }
    while (candidates.front() < f - half) candidates.pop_front();
    out[static_cast<std::size_t>(f)] = std::min(values[static_cast<std::size_t>(candidates.front())], cap);
  }
  return out;
}

// Closes gaps of at most max_gap frames, then drops contacts shorter than min_frames.
std::vector<ContactInterval> clean_intervals(const std::vector<ContactInterval>& raw, int max_gap, int min_frames) {
  std::vector<ContactInterval> merged;
  for (const ContactInterval& c : raw) {
    if (!merged.empty() && c.first_frame - merged.back().last_frame - 1 <= max_gap)
      merged.back().last_frame = c.last_frame;
    else
      merged.push_back(c);
  }
  std::vector<ContactInterval> out;
  std::copy_if(merged.begin(), merged.end(), std::back_inserter(out),
               [&](const ContactInterval& c) { return c.frame_count() >= min_frames; });
  return out;
}

}  // namespace

std::vector<LegChain> find_legs(const Skeleton& skeleton) {
  const int joints = skeleton.joint_count();
  if (joints == 0 || skeleton.end_sites.empty()) return {};
  const int up = static_cast<int>(guess_up_axis(skeleton));
  const std::vector<Eigen::Vector3d> rest = rest_points(skeleton);
  double lo = rest.front()[up], hi = lo;
  for (const Eigen::Vector3d& p : rest) {
    lo = std::min(lo, p[up]);
    hi = std::max(hi, p[up]);
  }
  const double long_bone = kMinLegBoneFraction * (hi - lo);
  const double limit = lo + 0.25 * (hi - lo);
  std::vector<int> sites(skeleton.end_sites.size());
  std::iota(sites.begin(), sites.end(), 0);
  const auto height = [&](int site) { return rest[static_cast<std::size_t>(joints + site)][up]; };
  std::stable_sort(sites.begin(), sites.end(), [&](int a, int b) { return height(a) < height(b); });
  std::vector<LegChain> legs;
  for (int site : sites) {
    if (legs.size() == 2 || height(site) > limit) break;
    LegChain leg = leg_above(skeleton, site, long_bone);
    if (leg.hip < 0) continue;
    const bool known = std::any_of(legs.begin(), legs.end(), [&](const LegChain& l) { return l.ankle == leg.ankle; });
    if (!known) legs.push_back(std::move(leg));
  }
  return legs;
}

double leg_length(const Skeleton& skeleton, const LegChain& leg) {
  return skeleton.offsets[static_cast<std::size_t>(leg.knee)].norm() +
         skeleton.offsets[static_cast<std::size_t>(leg.ankle)].norm();
}

double metres_per_unit(const Skeleton& skeleton, const std::vector<LegChain>& legs) {
  if (legs.empty()) throw ParameterError("contacts: the rig has no legs to take its scale from");
  double sum = 0.0;
  for (const LegChain& leg : legs) {
    const double length = leg_length(skeleton, leg);
    if (!(length > 0.0)) throw ParameterError("contacts: leg " + leg.name + " has zero length");
    sum += length;
  }
  return kReferenceLegLength_m / (sum / static_cast<double>(legs.size()));
}

void validate(const ContactOptions& o) {
  check_option(o.enter_height_m > 0.0, "enter_height_m", o.enter_height_m, "> 0");
  check_option(o.exit_height_m >= o.enter_height_m, "exit_height_m", o.exit_height_m, ">= enter_height_m");
  check_option(o.enter_speed_m_s > 0.0, "enter_speed_m_s", o.enter_speed_m_s, "> 0");
  check_option(o.exit_speed_m_s >= o.enter_speed_m_s, "exit_speed_m_s", o.exit_speed_m_s, ">= enter_speed_m_s");
  check_option(o.speed_baseline_s >= 0.0, "speed_baseline_s", o.speed_baseline_s, ">= 0");
  check_option(o.floor_percentile >= 0.0 && o.floor_percentile <= 100.0, "floor_percentile", o.floor_percentile,
               "in [0, 100]");
  check_option(o.max_planted_height_m > 0.0, "max_planted_height_m", o.max_planted_height_m, "> 0");
  check_option(o.floor_window_s >= 0.0, "floor_window_s", o.floor_window_s, ">= 0");
  check_option(o.max_floor_drift_m >= 0.0, "max_floor_drift_m", o.max_floor_drift_m, ">= 0");
  check_option(o.min_contact_s >= 0.0, "min_contact_s", o.min_contact_s, ">= 0");
  check_option(o.max_gap_s >= 0.0, "max_gap_s", o.max_gap_s, ">= 0");
}

double clip_ground_height(const PointMatrix& points, const std::vector<LegChain>& legs, Axis up,
                          double floor_percentile) {
  if (legs.empty() || points.rows() == 0) return std::numeric_limits<double>::quiet_NaN();
  const int axis = static_cast<int>(up);
  std::vector<double> lowest(static_cast<std::size_t>(points.rows()), std::numeric_limits<double>::infinity());
  for (const LegChain& leg : legs)
    for (int p : {leg.ankle, leg.toe_point})
      for (Eigen::Index f = 0; f < points.rows(); ++f)
        lowest[static_cast<std::size_t>(f)] = std::min(lowest[static_cast<std::size_t>(f)], points(f, 3 * p + axis));
  return percentile(lowest, floor_percentile);
}

ClipContacts detect_contacts(const Motion& motion, const ContactOptions& options) {
  validate(options);
  const std::vector<LegChain> legs = find_legs(motion.skeleton);
  ClipContacts out;
  out.up = guess_world_up_axis(motion);
  out.frame_count = motion.frame_count();
  if (legs.empty()) return out;
  const LegChainPoints chains = leg_chain_points(motion, legs);
  out = detect_contacts(chains.points, motion.frame_time_s, chains.legs, out.up, metres_per_unit(motion.skeleton, legs),
                        options);
  for (std::size_t i = 0; i < legs.size(); ++i) out.feet[i].leg = legs[i];
  return out;
}

LegChainPoints leg_chain_points(const Motion& motion, const std::vector<LegChain>& legs) {
  const Skeleton& skeleton = motion.skeleton;
  const int joints = skeleton.joint_count();
  // The joints on the way from the root to each leg's toe point (its parent when the toe is an End Site).
  std::vector<int> kept_index(static_cast<std::size_t>(joints), -1);
  for (const LegChain& leg : legs) {
    const int lowest = leg.toe_point < joints ? leg.toe_point
                                              : skeleton.end_sites.at(static_cast<std::size_t>(leg.toe_point - joints)).parent;
    for (int j = lowest; j >= 0; j = skeleton.parents[static_cast<std::size_t>(j)]) kept_index[static_cast<std::size_t>(j)] = 0;
  }
  Skeleton chain;
  std::vector<int> columns;  // the source column of each of chain's channels
  for (int j = 0; j < joints; ++j) {
    const auto i = static_cast<std::size_t>(j);
    if (kept_index[i] < 0) continue;
    kept_index[i] = chain.joint_count();
    chain.names.push_back(skeleton.names[i]);
    const int parent = skeleton.parents[i];
    chain.parents.push_back(parent < 0 ? -1 : kept_index[static_cast<std::size_t>(parent)]);
    chain.offsets.push_back(skeleton.offsets[i]);
    chain.channels.push_back(skeleton.channels[i]);
    for (std::size_t c = 0; c < skeleton.channels[i].size(); ++c) columns.push_back(skeleton.first_channel[i] + static_cast<int>(c));
  }
  LegChainPoints out;
  for (const LegChain& leg : legs) {
    LegChain mapped = leg;
    mapped.hip = kept_index[static_cast<std::size_t>(leg.hip)];
    mapped.knee = kept_index[static_cast<std::size_t>(leg.knee)];
    mapped.ankle = kept_index[static_cast<std::size_t>(leg.ankle)];
    if (leg.toe_point < joints) {
      mapped.toe_point = kept_index[static_cast<std::size_t>(leg.toe_point)];
    } else {
      const EndSite& site = skeleton.end_sites[static_cast<std::size_t>(leg.toe_point - joints)];
      chain.end_sites.push_back({kept_index[static_cast<std::size_t>(site.parent)], site.offset});
      mapped.toe_point = -static_cast<int>(chain.end_sites.size());  // End Site k - 1, set once joints are known
    }
    out.legs.push_back(std::move(mapped));
  }
  for (LegChain& leg : out.legs)
    if (leg.toe_point < 0) leg.toe_point = chain.joint_count() - leg.toe_point - 1;
  index_channels(chain);
  Motion sub;
  sub.skeleton = std::move(chain);
  sub.frame_time_s = motion.frame_time_s;
  sub.channels.resize(motion.frame_count(), static_cast<Eigen::Index>(columns.size()));
  for (std::size_t c = 0; c < columns.size(); ++c) sub.channels.col(static_cast<Eigen::Index>(c)) = motion.channels.col(columns[c]);
  out.points = forward_kinematics(sub);
  return out;
}

ClipContacts detect_contacts(const PointMatrix& points, double frame_time_s, const std::vector<LegChain>& legs,
                             Axis up, double metres_per_unit, const ContactOptions& options) {
  validate(options);
  check_option(frame_time_s > 0.0, "frame_time_s", frame_time_s, "> 0");
  check_option(metres_per_unit > 0.0, "metres_per_unit", metres_per_unit, "> 0");
  const int point_count = static_cast<int>(points.cols() / 3);
  for (const LegChain& leg : legs)
    for (int p : {leg.ankle, leg.toe_point})
      if (p < 0 || p >= point_count)
        throw ParameterError("contacts: point " + std::to_string(p) + " of leg " + leg.name + " is outside the " +
                             std::to_string(point_count) + " points");
  ClipContacts out;
  out.up = up;
  out.metres_per_unit = metres_per_unit;
  out.frame_count = static_cast<int>(points.rows());
  if (legs.empty() || out.frame_count == 0) {
    for (const LegChain& leg : legs) out.feet.push_back({leg, {}});
    return out;
  }
  const int axis = static_cast<int>(up);
  const auto frames = static_cast<std::size_t>(out.frame_count);
  out.ground_height = clip_ground_height(points, legs, up, options.floor_percentile);
  const double cap = out.ground_height + options.max_planted_height_m / metres_per_unit;
  // [s] / [s/frame] = [frames]
  const int half_baseline = std::max(1, static_cast<int>(std::lround(seconds_to_frames(0.5 * options.speed_baseline_s, frame_time_s))));
  // Frame times as written ("0.033333") are not exact: durations within 1 % of a whole frame count round to it.
  const int max_gap = static_cast<int>(std::floor(seconds_to_frames(options.max_gap_s, frame_time_s) + 0.01));
  const int min_frames = static_cast<int>(std::ceil(seconds_to_frames(options.min_contact_s, frame_time_s) - 0.01));
  const int floor_half = static_cast<int>(std::lround(seconds_to_frames(options.floor_window_s, frame_time_s)));

  for (const LegChain& leg : legs) {
    std::vector<PointState> states;
    for (int p : {leg.ankle, leg.toe_point}) {
      std::vector<double> heights(frames);
      for (std::size_t f = 0; f < frames; ++f) heights[f] = points(static_cast<Eigen::Index>(f), 3 * p + axis);
      const double floor = std::min(percentile(heights, options.floor_percentile), cap);
      const std::vector<double> planted = local_floor(heights, floor_half, floor + options.max_floor_drift_m / metres_per_unit);
      states.push_back(point_state(points, p, axis, planted, frame_time_s, half_baseline, metres_per_unit, options));
    }
    std::vector<char> mask(frames, 0);
    bool down = false;
    for (std::size_t f = 0; f < frames; ++f) {
      const bool enter = states[0].enter[f] || states[1].enter[f];
      const bool stay = states[0].stay[f] || states[1].stay[f];
      down = down ? stay : enter;
      mask[f] = down;
    }
    out.feet.push_back({leg, clean_intervals(contact_intervals(mask), max_gap, std::max(1, min_frames))});
  }
  return out;
}

std::vector<char> contact_mask(const FootContacts& foot, int frame_count) {
  std::vector<char> mask(static_cast<std::size_t>(std::max(0, frame_count)), 0);
  for (const ContactInterval& c : foot.contacts)
    for (int f = std::max(0, c.first_frame); f <= c.last_frame && f < frame_count; ++f) mask[static_cast<std::size_t>(f)] = 1;
  return mask;
}

std::vector<ContactInterval> contact_intervals(const std::vector<char>& mask) {
  std::vector<ContactInterval> out;
  const int n = static_cast<int>(mask.size());
  for (int f = 0; f < n;) {
    if (!mask[static_cast<std::size_t>(f)]) {
      ++f;
      continue;
    }
    int last = f;
    while (last + 1 < n && mask[static_cast<std::size_t>(last + 1)]) ++last;
    out.push_back({f, last});
    f = last + 1;
  }
  return out;
}

}  // namespace cadence::motion
