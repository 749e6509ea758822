#include "motion/fk.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "motion/rotation.h"

namespace cadence::motion {

namespace {

// One joint of the FK loop, flattened from the Skeleton so the per-frame kernel touches no std::vector
// of channels: parent, OFFSET, which frame columns replace the offset, and the rotation axes in order.
struct JointStep {
  int parent = -1;
  double offset[3] = {0.0, 0.0, 0.0};
  int position_column[3] = {-1, -1, -1};  // X, Y, Z; -1 keeps the OFFSET component
  int rotation_count = 0;
  int rotation_axis[3] = {0, 0, 0};
  int rotation_slot[3] = {0, 0, 0};       // index into the frame's batched sin/cos arrays
};

struct FkPlan {
  std::vector<JointStep> joints;
  std::vector<int> rotation_columns;      // all rotation columns of a frame row, in joint order
  std::vector<double> sines, cosines;     // scratch: one per rotation column
  std::vector<double> world_rotation;     // scratch: 9 per joint, column-major 3x3
};

void build_plan(const Skeleton& skeleton, FkPlan& plan) {
  const int joints = skeleton.joint_count();
  plan.joints.resize(static_cast<std::size_t>(joints));
  plan.rotation_columns.clear();
  for (int j = 0; j < joints; ++j) {
    const auto uj = static_cast<std::size_t>(j);
    JointStep step;
    step.parent = skeleton.parents[uj];
    for (int a = 0; a < 3; ++a) step.offset[a] = skeleton.offsets[uj][a];
    const auto& channels = skeleton.channels[uj];
    const int first = skeleton.first_channel[uj];
    for (std::size_t c = 0; c < channels.size(); ++c) {
      const int column = first + static_cast<int>(c);
      const int axis = channel_axis(channels[c]);
      if (!is_rotation(channels[c])) {
        step.position_column[axis] = column;
      } else if (step.rotation_count < 3) {
        step.rotation_axis[step.rotation_count] = axis;
        step.rotation_slot[step.rotation_count] = static_cast<int>(plan.rotation_columns.size());
        plan.rotation_columns.push_back(column);
        ++step.rotation_count;
      }
    }
    plan.joints[uj] = step;
  }
  plan.sines.resize(plan.rotation_columns.size());
  plan.cosines.resize(plan.rotation_columns.size());
  plan.world_rotation.resize(9 * static_cast<std::size_t>(joints));
}

// W <- W * R_axis(angle), W column-major: for the two axes p, q after `axis` (cyclically),
// column p becomes c*Wp + s*Wq and column q becomes -s*Wp + c*Wq.
inline void rotate_columns(double* w, int axis, double s, double c) {
  double* wp = w + 3 * ((axis + 1) % 3);
  double* wq = w + 3 * ((axis + 2) % 3);
  for (int r = 0; r < 3; ++r) {
    const double p = wp[r], q = wq[r];
    wp[r] = c * p + s * q;
    wq[r] = c * q - s * p;
  }
}

void run_plan(const Skeleton& skeleton, FkPlan& plan, const double* frame_row, const FkOptions& options,
              double* out_xyz) {
  const std::size_t rotations = plan.rotation_columns.size();
  const int* columns = plan.rotation_columns.data();
  double* sines = plan.sines.data();
  double* cosines = plan.cosines.data();
  // All sin/cos of the frame in one loop (the dominant cost), apart from the dependent matrix chain.
  for (std::size_t r = 0; r < rotations; ++r) {
    const double angle = frame_row[columns[r]];
    sines[r] = std::sin(angle);
    cosines[r] = std::cos(angle);
  }
  const int joints = static_cast<int>(plan.joints.size());
  double* world = plan.world_rotation.data();
  for (int j = 0; j < joints; ++j) {
    const JointStep& step = plan.joints[static_cast<std::size_t>(j)];
    double t[3];
    for (int a = 0; a < 3; ++a)
      t[a] = step.position_column[a] >= 0 ? frame_row[step.position_column[a]] : step.offset[a];
    double* w = world + 9 * j;
    double* p = out_xyz + 3 * j;
    if (step.parent < 0) {
      for (int k = 0; k < 9; ++k) w[k] = (k % 4 == 0) ? 1.0 : 0.0;
      p[0] = t[0];
      p[1] = t[1];
      p[2] = t[2];
    } else {
      const double* wp = world + 9 * step.parent;
      const double* pp = out_xyz + 3 * step.parent;
      for (int r = 0; r < 3; ++r) p[r] = pp[r] + wp[r] * t[0] + wp[3 + r] * t[1] + wp[6 + r] * t[2];
      for (int k = 0; k < 9; ++k) w[k] = wp[k];
    }
    for (int r = 0; r < step.rotation_count; ++r)
      rotate_columns(w, step.rotation_axis[r], sines[step.rotation_slot[r]], cosines[step.rotation_slot[r]]);
  }
  int points = joints;
  if (options.include_end_sites) {
    for (const EndSite& site : skeleton.end_sites) {
      const double* w = world + 9 * site.parent;
      const double* pp = out_xyz + 3 * site.parent;
      double* p = out_xyz + 3 * points;
      for (int r = 0; r < 3; ++r)
        p[r] = pp[r] + w[r] * site.offset[0] + w[3 + r] * site.offset[1] + w[6 + r] * site.offset[2];
      ++points;
    }
  }
  if (options.relative_to_root && joints > 0) {
    const double root[3] = {out_xyz[0], out_xyz[1], out_xyz[2]};
    for (int q = 0; q < points; ++q)
      for (int r = 0; r < 3; ++r) out_xyz[3 * q + r] -= root[r];
  }
}

}  // namespace

int fk_point_count(const Skeleton& skeleton, const FkOptions& options) {
  return skeleton.joint_count() + (options.include_end_sites ? static_cast<int>(skeleton.end_sites.size()) : 0);
}

PointMatrix forward_kinematics(const Motion& motion, const FkOptions& options) {
  const int frames = motion.frame_count();
  const int points = fk_point_count(motion.skeleton, options);
  PointMatrix out(frames, 3 * points);
  if (frames == 0 || motion.skeleton.joint_count() == 0) return out;
  FkPlan plan;
  build_plan(motion.skeleton, plan);
  for (int f = 0; f < frames; ++f) run_plan(motion.skeleton, plan, motion.channels.row(f).data(), options, out.row(f).data());
  return out;
}

void pose_points(const Skeleton& skeleton, const double* frame_row, const FkOptions& options, double* out_xyz) {
  if (skeleton.joint_count() == 0) return;
  // Scratch reused across calls on this thread: no allocation once it has grown to the skeleton's size.
  thread_local FkPlan plan;
  build_plan(skeleton, plan);
  run_plan(skeleton, plan, frame_row, options, out_xyz);
}

Axis guess_world_up_axis(const Motion& motion) {
  const Skeleton& skeleton = motion.skeleton;
  const int frames = motion.frame_count();
  const int joints = skeleton.joint_count();
  if (frames == 0 || joints == 0) return guess_up_axis(skeleton);
  constexpr int kMaxSamples = 64;
  const int samples = std::min(frames, kMaxSamples);
  const std::vector<int> part = torso_and_legs(skeleton);
  FkOptions options;
  options.include_end_sites = false;
  std::vector<double> xyz(3 * static_cast<std::size_t>(joints));
  Eigen::Vector3d direction_sum = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> extents;
  bool split = false;
  for (int s = 0; s < samples; ++s) {
    const int f = samples == 1 ? 0 : static_cast<int>(static_cast<long>(s) * (frames - 1) / (samples - 1));
    pose_points(skeleton, motion.channels.row(f).data(), options, xyz.data());
    Eigen::Vector3d torso = Eigen::Vector3d::Zero(), legs = Eigen::Vector3d::Zero();
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    int torso_n = 0, legs_n = 0;
    for (int j = 0; j < joints; ++j) {
      const Eigen::Vector3d p(xyz[3 * static_cast<std::size_t>(j)], xyz[3 * static_cast<std::size_t>(j) + 1],
                              xyz[3 * static_cast<std::size_t>(j) + 2]);
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
      if (part[static_cast<std::size_t>(j)] > 0) {
        torso += p;
        ++torso_n;
      } else if (part[static_cast<std::size_t>(j)] < 0) {
        legs += p;
        ++legs_n;
      }
    }
    extents.push_back(hi - lo);
    if (torso_n > 0 && legs_n > 0) {
      const Eigen::Vector3d d = torso / torso_n - legs / legs_n;
      if (d.norm() > 0.0) {
        direction_sum += d.normalized();
        split = true;
      }
    }
  }
  if (split && direction_sum.norm() > 0.0) return static_cast<Axis>(dominant_axis(direction_sum));
  Eigen::Vector3d median_extent;
  for (int a = 0; a < 3; ++a) {
    std::vector<double> values;
    for (const auto& e : extents) values.push_back(e[a]);
    std::nth_element(values.begin(), values.begin() + static_cast<long>(values.size() / 2), values.end());
    median_extent[a] = values[values.size() / 2];
  }
  return static_cast<Axis>(dominant_axis(median_extent));
}

}  // namespace cadence::motion
