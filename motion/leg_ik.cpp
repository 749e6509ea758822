#include "motion/leg_ik.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include <Eigen/Geometry>

#include "core/error.h"
#include "core/units.h"
#include "motion/fk.h"
#include "motion/rotation.h"

namespace cadence::motion {

namespace {

struct WorldFrame {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
};

Eigen::Vector3d joint_angles(const Skeleton& skeleton, const double* row, int joint) {
  const auto columns = rotation_columns(skeleton, joint);
  Eigen::Vector3d angles = Eigen::Vector3d::Zero();
  for (int a = 0; a < 3; ++a)
    if (columns[static_cast<std::size_t>(a)] >= 0) angles[a] = row[columns[static_cast<std::size_t>(a)]];
  return angles;
}

// The joint's frame in its parent's: translation (OFFSET, or its position channels) and rotation.
WorldFrame local_frame(const Skeleton& skeleton, const double* row, int joint) {
  WorldFrame local;
  local.position = skeleton.offsets[static_cast<std::size_t>(joint)];
  const auto positions = position_columns(skeleton, joint);
  for (int a = 0; a < 3; ++a)
    if (positions[static_cast<std::size_t>(a)] >= 0) local.position[a] = row[positions[static_cast<std::size_t>(a)]];
  local.rotation = euler_to_matrix(joint_euler_order(skeleton, joint), joint_angles(skeleton, row, joint));
  return local;
}

WorldFrame compose(const WorldFrame& parent, const WorldFrame& local) {
  return {parent.rotation * local.rotation, parent.rotation * local.position + parent.position};
}

// World frame of `joint` in one frame: the chain from the root down (a leg is a handful of joints).
WorldFrame world_frame(const Skeleton& skeleton, const double* row, int joint) {
  std::array<int, 64> path{};
  std::size_t depth = 0;
  for (int j = joint; j >= 0 && depth < path.size(); j = skeleton.parents[static_cast<std::size_t>(j)]) path[depth++] = j;
  WorldFrame world;
  while (depth > 0) world = compose(world, local_frame(skeleton, row, path[--depth]));
  return world;
}

void write_rotation(const Skeleton& skeleton, int joint, const Eigen::Matrix3d& local_rotation, double* row) {
  const EulerOrder order = joint_euler_order(skeleton, joint);
  const Eigen::Vector3d angles = nearest_euler(order, local_rotation, joint_angles(skeleton, row, joint));
  const auto columns = rotation_columns(skeleton, joint);
  for (int a = 0; a < 3; ++a) row[columns[static_cast<std::size_t>(a)]] = angles[a];
}

// The unit vector of v without its component along unit u, or zero when v is (nearly) along u.
Eigen::Vector3d perpendicular(const Eigen::Vector3d& v, const Eigen::Vector3d& u, double scale) {
  const Eigen::Vector3d p = v - v.dot(u) * u;
  return p.norm() > 1e-9 * scale ? Eigen::Vector3d(p.normalized()) : Eigen::Vector3d::Zero();
}

// Law of cosines: the angle opposite side c in a triangle of sides a, b, c.
double opposite_angle(double a, double b, double c) {
  return std::acos(std::clamp((a * a + b * b - c * c) / (2.0 * a * b), -1.0, 1.0));
}

// Per frame the value of largest magnitude within +-half frames, sign by sign (a need for lowering and
// one for raising are widened apart, then added), then the mean over +-half frames: a smooth curve that
// meets every frame's need.
std::vector<double> widen_and_average(const std::vector<double>& values, int half) {
  const int n = static_cast<int>(values.size());
  const auto window = [&](int f, auto&& reduce, double start) {
    double acc = start;
    for (int g = std::max(0, f - half); g <= std::min(n - 1, f + half); ++g) acc = reduce(acc, values[static_cast<std::size_t>(g)]);
    return acc;
  };
  std::vector<double> widened(values.size());
  for (int f = 0; f < n; ++f)
    widened[static_cast<std::size_t>(f)] =
        window(f, [](double a, double v) { return std::min(a, v); }, 0.0) +
        window(f, [](double a, double v) { return std::max(a, v); }, 0.0);
  std::vector<double> out(values.size());
  for (int f = 0; f < n; ++f) {
    double sum = 0.0;
    const int a = std::max(0, f - half), b = std::min(n - 1, f + half);
    for (int g = a; g <= b; ++g) sum += widened[static_cast<std::size_t>(g)];
    out[static_cast<std::size_t>(f)] = sum / (b - a + 1);
  }
  return out;
}

}  // namespace

void validate(const LegIkOptions& options) {
  if (!(options.soft_start > 0.0 && options.soft_start < options.max_reach))
    throw ParameterError("leg IK: soft_start=" + std::to_string(options.soft_start) + " must be in (0, max_reach)");
  if (!(options.max_reach < 1.0))
    throw ParameterError("leg IK: max_reach=" + std::to_string(options.max_reach) + " must be < 1");
  if (!(options.min_knee_angle_rad >= 0.0 && options.min_knee_angle_rad < std::numbers::pi))
    throw ParameterError("leg IK: min_knee_angle_rad=" + std::to_string(options.min_knee_angle_rad) +
                         " must be in [0, pi)");
}

LegReach leg_reach(double thigh, double shin, double animated_distance, const LegIkOptions& options) {
  const double length = thigh + shin;
  LegReach out;
  out.limit = std::max(options.max_reach * length, std::min(animated_distance, length));
  out.start = std::min(std::max(options.soft_start * length, animated_distance), out.limit);
  return out;
}

double soft_reach(double distance, const LegReach& reach) {
  if (distance <= reach.start) return distance;
  const double soft = reach.limit - reach.start;
  if (!(soft > 0.0)) return reach.start;
  return reach.start + soft * (1.0 - std::exp(-(distance - reach.start) / soft));
}

TwoBoneSolution solve_two_bone(const Eigen::Vector3d& hip, const Eigen::Vector3d& knee, const Eigen::Vector3d& ankle,
                               const Eigen::Vector3d& target, const Eigen::Vector3d& straight_pole,
                               const LegIkOptions& options) {
  const double thigh = (knee - hip).norm(), shin = (ankle - knee).norm();
  assert(thigh > 0.0 && shin > 0.0);
  const double length = thigh + shin;
  const Eigen::Vector3d to_target = target - hip;
  const double distance = to_target.norm();
  const Eigen::Vector3d u = distance > 1e-9 * length ? Eigen::Vector3d(to_target / distance)
                                                     : Eigen::Vector3d((ankle - hip).normalized());
  const double folded = std::sqrt(std::max(
      0.0, thigh * thigh + shin * shin - 2.0 * thigh * shin * std::cos(options.min_knee_angle_rad)));
  const LegReach limits = leg_reach(thigh, shin, (ankle - hip).norm(), options);
  const double reach = std::max(soft_reach(distance, limits), folded);

  Eigen::Vector3d pole = perpendicular(knee - hip, u, length);
  if (pole.isZero()) pole = perpendicular(straight_pole, u, length);
  if (pole.isZero()) pole = u.unitOrthogonal();
  const double hip_angle = opposite_angle(thigh, reach, shin);

  TwoBoneSolution out;
  out.knee = hip + thigh * (std::cos(hip_angle) * u + std::sin(hip_angle) * pole);
  out.ankle = hip + reach * u;
  out.shortfall = (target - out.ankle).norm();
  out.knee_angle_rad = opposite_angle(thigh, shin, reach);
  return out;
}

void check_leg(const Skeleton& skeleton, const LegChain& leg) {
  const int joints = skeleton.joint_count();
  const auto valid = [&](int j) { return j >= 0 && j < joints; };
  if (!valid(leg.hip) || !valid(leg.knee) || !valid(leg.ankle))
    throw ParameterError("leg IK: leg " + leg.name + " names a joint outside the skeleton");
  if (skeleton.parents[static_cast<std::size_t>(leg.knee)] != leg.hip ||
      skeleton.parents[static_cast<std::size_t>(leg.ankle)] != leg.knee)
    throw ParameterError("leg IK: leg " + leg.name + " is not a chain hip -> knee -> ankle");
  for (int j : {leg.hip, leg.knee, leg.ankle}) {
    const auto columns = rotation_columns(skeleton, j);
    if (std::any_of(columns.begin(), columns.end(), [](int c) { return c < 0; }))
      throw ParameterError("leg IK: joint " + skeleton.names[static_cast<std::size_t>(j)] +
                           " needs three rotation channels");
  }
}

LegIkResult apply_leg_ik(const Skeleton& skeleton, const LegChain& leg, const Eigen::Vector3d& target, double weight,
                         const LegIkOptions& options, double* out_frame_row) {
  const int parent = skeleton.parents[static_cast<std::size_t>(leg.hip)];
  const WorldFrame above = parent >= 0 ? world_frame(skeleton, out_frame_row, parent) : WorldFrame{};
  const WorldFrame hip = compose(above, local_frame(skeleton, out_frame_row, leg.hip));
  const WorldFrame knee = compose(hip, local_frame(skeleton, out_frame_row, leg.knee));
  const WorldFrame ankle = compose(knee, local_frame(skeleton, out_frame_row, leg.ankle));
  LegIkResult out;
  out.knee_angle_rad = opposite_angle((knee.position - hip.position).norm(), (ankle.position - knee.position).norm(),
                                      (ankle.position - hip.position).norm());
  if (!(weight > 0.0)) return out;

  const int joints = skeleton.joint_count();
  const Eigen::Vector3d toe =
      leg.toe_point < joints
          ? compose(ankle, local_frame(skeleton, out_frame_row, leg.toe_point)).position
          : Eigen::Vector3d(ankle.position +
                            ankle.rotation * skeleton.end_sites[static_cast<std::size_t>(leg.toe_point - joints)].offset);
  const Eigen::Vector3d goal = ankle.position + std::min(weight, 1.0) * (target - ankle.position);
  const TwoBoneSolution solved =
      solve_two_bone(hip.position, knee.position, ankle.position, goal, toe - ankle.position, options);

  // The thigh turns onto the new knee, then the shin onto the new ankle, each by the smallest rotation.
  const Eigen::Matrix3d thigh_turn =
      Eigen::Quaterniond::FromTwoVectors(knee.position - hip.position, solved.knee - hip.position).toRotationMatrix();
  const Eigen::Matrix3d hip_world = thigh_turn * hip.rotation;
  const Eigen::Matrix3d knee_turned = thigh_turn * knee.rotation;
  const Eigen::Matrix3d shin_turn =
      Eigen::Quaterniond::FromTwoVectors(thigh_turn * (ankle.position - knee.position), solved.ankle - solved.knee)
          .toRotationMatrix();
  const Eigen::Matrix3d knee_world = shin_turn * knee_turned;
  write_rotation(skeleton, leg.hip, above.rotation.transpose() * hip_world, out_frame_row);
  write_rotation(skeleton, leg.knee, hip_world.transpose() * knee_world, out_frame_row);
  write_rotation(skeleton, leg.ankle, knee_world.transpose() * ankle.rotation, out_frame_row);
  out.shortfall = (goal - solved.ankle).norm();
  out.knee_angle_rad = solved.knee_angle_rad;
  return out;
}

double root_lift_for_reach(const std::vector<Eigen::Vector3d>& hips, const std::vector<Eigen::Vector3d>& targets,
                           const std::vector<double>& reach, Axis up) {
  if (hips.size() != targets.size() || hips.size() != reach.size())
    throw ParameterError("root lift: " + std::to_string(hips.size()) + " hips, " + std::to_string(targets.size()) +
                         " targets and " + std::to_string(reach.size()) + " reaches differ in number");
  if (hips.empty()) return 0.0;
  const int axis = static_cast<int>(up);
  std::vector<double> vertical(hips.size()), across(hips.size());
  double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
  double widest = 0.0;
  for (std::size_t i = 0; i < hips.size(); ++i) {
    if (!(reach[i] > 0.0)) throw ParameterError("root lift: reach " + std::to_string(reach[i]) + " must be > 0");
    Eigen::Vector3d d = targets[i] - hips[i];
    vertical[i] = d[axis];
    d[axis] = 0.0;
    across[i] = d.norm();
    widest = std::max(widest, reach[i]);
    // |(across, vertical - lift)| <= reach  <=>  |vertical - lift| <= sqrt(reach^2 - across^2)
    const double slack = reach[i] * reach[i] - across[i] * across[i];
    if (slack < 0.0) {
      lo = std::numeric_limits<double>::infinity();
      continue;
    }
    lo = std::max(lo, vertical[i] - std::sqrt(slack));
    hi = std::min(hi, vertical[i] + std::sqrt(slack));
  }
  if (lo <= hi) return std::clamp(0.0, lo, hi);
  // No lift serves every leg: minimize the largest excess, a maximum of convex functions of the lift.
  const auto excess = [&](double lift) {
    double worst = -std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < hips.size(); ++i)
      worst = std::max(worst, std::hypot(across[i], vertical[i] - lift) - reach[i]);
    return worst;
  };
  double a = *std::min_element(vertical.begin(), vertical.end()) - widest;
  double b = *std::max_element(vertical.begin(), vertical.end()) + widest;
  for (int iteration = 0; iteration < 200; ++iteration) {
    const double m1 = a + (b - a) / 3.0, m2 = b - (b - a) / 3.0;
    if (excess(m1) <= excess(m2))
      b = m2;
    else
      a = m1;
  }
  return 0.5 * (a + b);
}

std::vector<double> contact_weights(const std::vector<ContactInterval>& contacts, int frame_count, int ease_frames) {
  if (ease_frames < 0) throw ParameterError("contact weights: ease_frames=" + std::to_string(ease_frames) + " must be >= 0");
  std::vector<double> out(static_cast<std::size_t>(std::max(0, frame_count)), 0.0);
  const auto smoothstep = [](double t) { return t * t * (3.0 - 2.0 * t); };
  const auto raise = [&](int f, double w) {
    if (f >= 0 && f < frame_count) out[static_cast<std::size_t>(f)] = std::max(out[static_cast<std::size_t>(f)], w);
  };
  for (const ContactInterval& c : contacts) {
    const int ramp_in = std::min(ease_frames, c.frame_count() / 2);
    // Frame k of a ramp of n frames (k = 1 nearest the outside) weighs smoothstep(k / (n + 1)).
    for (int f = c.first_frame; f <= c.last_frame; ++f)
      raise(f, smoothstep(std::min(1.0, static_cast<double>(f - c.first_frame + 1) / (ramp_in + 1))));
    for (int k = 1; k <= ease_frames; ++k)
      raise(c.last_frame + k, smoothstep(static_cast<double>(ease_frames + 1 - k) / (ease_frames + 1)));
  }
  return out;
}

FootGoals contact_goals(const FootContacts& foot, const PointMatrix& natural_path, const PointMatrix& output_path,
                        int ease_frames) {
  const int frames = static_cast<int>(output_path.rows());
  if (natural_path.rows() != output_path.rows() || natural_path.cols() != output_path.cols())
    throw ParameterError("contact goals: the natural path (" + std::to_string(natural_path.rows()) + " x " +
                         std::to_string(natural_path.cols()) + ") and the output path (" + std::to_string(frames) +
                         " x " + std::to_string(output_path.cols()) + ") differ in size");
  const int p = foot.leg.ankle;
  if (p < 0 || 3 * p + 2 >= output_path.cols())
    throw ParameterError("contact goals: ankle point " + std::to_string(p) + " of leg " + foot.leg.name +
                         " is outside the path matrices");
  FootGoals out;
  out.leg = foot.leg;
  out.weight = contact_weights(foot.contacts, frames, ease_frames);
  out.ankle.assign(static_cast<std::size_t>(frames), Eigen::Vector3d::Zero());
  for (const ContactInterval& c : foot.contacts) {
    const int first = std::max(0, c.first_frame), last = std::min(c.last_frame + ease_frames, frames - 1);
    if (first > last) continue;
    const Eigen::Vector3d anchor = output_path.block<1, 3>(first, 3 * p).transpose();
    const Eigen::Vector3d origin = natural_path.block<1, 3>(first, 3 * p).transpose();
    for (int f = first; f <= last; ++f)
      out.ankle[static_cast<std::size_t>(f)] = anchor + (natural_path.block<1, 3>(f, 3 * p).transpose() - origin);
  }
  return out;
}

PinResult pin_feet(const Motion& motion, const std::vector<FootGoals>& feet, Axis up, const PinOptions& options) {
  validate(options.ik);
  if (!(options.lift_smoothing_s >= 0.0))
    throw ParameterError("pin feet: lift_smoothing_s=" + std::to_string(options.lift_smoothing_s) + " must be >= 0");
  const Skeleton& skeleton = motion.skeleton;
  const int frames = motion.frame_count();
  for (const FootGoals& foot : feet) {
    check_leg(skeleton, foot.leg);
    if (static_cast<int>(foot.weight.size()) != frames || static_cast<int>(foot.ankle.size()) != frames)
      throw ParameterError("pin feet: goals of leg " + foot.leg.name + " cover " + std::to_string(foot.weight.size()) +
                           " frames, the motion has " + std::to_string(frames));
  }
  const int axis = static_cast<int>(up);
  PinResult out;
  out.motion = motion;
  out.root_lift.assign(static_cast<std::size_t>(frames), 0.0);
  if (frames == 0 || feet.empty()) return out;

  const PointMatrix points = forward_kinematics(motion);
  const auto point = [&](int f, int p) { return Eigen::Vector3d(points.block<1, 3>(f, 3 * p).transpose()); };
  const int lift_column = position_columns(skeleton, 0)[static_cast<std::size_t>(axis)];
  if (lift_column >= 0) {
    std::vector<double> need(static_cast<std::size_t>(frames), 0.0);
    for (int f = 0; f < frames; ++f) {
      std::vector<Eigen::Vector3d> hips, targets;
      std::vector<double> reach;
      for (const FootGoals& foot : feet) {
        const double w = std::min(foot.weight[static_cast<std::size_t>(f)], 1.0);
        if (!(w > 0.0)) continue;
        const LegChain& leg = foot.leg;
        const Eigen::Vector3d hip = point(f, leg.hip), knee = point(f, leg.knee), ankle = point(f, leg.ankle);
        hips.push_back(hip);
        targets.push_back(ankle + w * (foot.ankle[static_cast<std::size_t>(f)] - ankle));
        reach.push_back(leg_reach((knee - hip).norm(), (ankle - knee).norm(), (ankle - hip).norm(), options.ik).start);
      }
      need[static_cast<std::size_t>(f)] = root_lift_for_reach(hips, targets, reach, up);
    }
    // [s] / [s/frame] = [frames]
    const int half = static_cast<int>(std::lround(seconds_to_frames(options.lift_smoothing_s, motion.frame_time_s)));
    out.root_lift = widen_and_average(need, half);
    for (int f = 0; f < frames; ++f) out.motion.channels(f, lift_column) += out.root_lift[static_cast<std::size_t>(f)];
  }

  for (int f = 0; f < frames; ++f)
    for (const FootGoals& foot : feet) {
      const double w = foot.weight[static_cast<std::size_t>(f)];
      if (!(w > 0.0)) continue;
      const LegIkResult r = apply_leg_ik(skeleton, foot.leg, foot.ankle[static_cast<std::size_t>(f)], w, options.ik,
                                         out.motion.channels.row(f).data());
      out.max_shortfall = std::max(out.max_shortfall, r.shortfall);
      out.max_knee_angle_rad = std::max(out.max_knee_angle_rad, r.knee_angle_rad);
    }
  return out;
}

}  // namespace cadence::motion
