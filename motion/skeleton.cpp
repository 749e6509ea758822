#include "motion/skeleton.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

namespace cadence::motion {

namespace {
constexpr std::array<const char*, 6> kChannelNames = {"Xposition", "Yposition", "Zposition",
                                                      "Xrotation", "Yrotation", "Zrotation"};
}  // namespace

const char* channel_name(ChannelType type) { return kChannelNames[static_cast<std::size_t>(type)]; }

bool parse_channel_type(const std::string& name, ChannelType& out_type) {
  for (std::size_t i = 0; i < kChannelNames.size(); ++i) {
    if (name == kChannelNames[i]) {
      out_type = static_cast<ChannelType>(i);
      return true;
    }
  }
  return false;
}

int Skeleton::channel_count() const {
  std::size_t total = 0;
  for (const auto& c : channels) total += c.size();
  return static_cast<int>(total);
}

int Skeleton::find_joint(const std::string& name) const {
  const auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

void index_channels(Skeleton& skeleton) {
  skeleton.first_channel.resize(skeleton.channels.size());
  int next = 0;
  for (std::size_t j = 0; j < skeleton.channels.size(); ++j) {
    skeleton.first_channel[j] = next;
    next += static_cast<int>(skeleton.channels[j].size());
  }
}

std::vector<Eigen::Vector3d> rest_points(const Skeleton& skeleton) {
  const int joints = skeleton.joint_count();
  std::vector<Eigen::Vector3d> points(static_cast<std::size_t>(joints) + skeleton.end_sites.size());
  for (int j = 0; j < joints; ++j) {
    const int p = skeleton.parents[static_cast<std::size_t>(j)];
    const Eigen::Vector3d base = p < 0 ? Eigen::Vector3d::Zero() : points[static_cast<std::size_t>(p)];
    points[static_cast<std::size_t>(j)] = base + skeleton.offsets[static_cast<std::size_t>(j)];
  }
  for (std::size_t e = 0; e < skeleton.end_sites.size(); ++e) {
    const EndSite& site = skeleton.end_sites[e];
    points[static_cast<std::size_t>(joints) + e] = points[static_cast<std::size_t>(site.parent)] + site.offset;
  }
  return points;
}

Eigen::Vector3d rest_extent(const Skeleton& skeleton) {
  const std::vector<Eigen::Vector3d> points = rest_points(skeleton);
  if (points.empty()) return Eigen::Vector3d::Zero();
  Eigen::Vector3d lo = points.front(), hi = points.front();
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return hi - lo;
}

std::vector<int> torso_and_legs(const Skeleton& skeleton) {
  // At the first joint with several children (the hips), the largest child subtree is the torso
  // (spine, arms, head) and the other child subtrees are the legs.
  const int joints = skeleton.joint_count();
  std::vector<int> part(static_cast<std::size_t>(joints), 0);
  if (joints < 2) return part;
  std::vector<int> subtree(static_cast<std::size_t>(joints), 1);
  for (int j = joints - 1; j > 0; --j)
    subtree[static_cast<std::size_t>(skeleton.parents[static_cast<std::size_t>(j)])] += subtree[static_cast<std::size_t>(j)];
  std::vector<int> child_count(static_cast<std::size_t>(joints), 0), last_child(static_cast<std::size_t>(joints), -1);
  for (int j = 1; j < joints; ++j) {
    const auto p = static_cast<std::size_t>(skeleton.parents[static_cast<std::size_t>(j)]);
    ++child_count[p];
    last_child[p] = j;
  }
  int branch = 0;
  while (child_count[static_cast<std::size_t>(branch)] == 1) branch = last_child[static_cast<std::size_t>(branch)];
  int torso = -1;
  for (int j = branch + 1; j < joints; ++j)
    if (skeleton.parents[static_cast<std::size_t>(j)] == branch &&
        (torso < 0 || subtree[static_cast<std::size_t>(j)] > subtree[static_cast<std::size_t>(torso)]))
      torso = j;
  if (torso < 0) return part;
  // Subtrees are contiguous in depth-first order: child c covers [c, c + subtree[c]).
  for (int c = branch + 1; c < joints; c += subtree[static_cast<std::size_t>(c)]) {
    if (skeleton.parents[static_cast<std::size_t>(c)] != branch) break;
    for (int j = c; j < c + subtree[static_cast<std::size_t>(c)]; ++j) part[static_cast<std::size_t>(j)] = (c == torso) ? 1 : -1;
  }
  return part;
}

int dominant_axis(const Eigen::Vector3d& v) {
  const Eigen::Vector3d a = v.cwiseAbs();
  int best = 1;  // Y wins ties
  for (int axis : {0, 2})
    if (a[axis] > a[best] * (1.0 + 1e-9)) best = axis;
  return best;
}

Axis guess_up_axis(const Skeleton& skeleton) {
  // A T-pose is about as wide (arm span) as it is tall, so the bounding box alone cannot tell the up
  // axis from the lateral one; the torso's centroid lies above the legs' centroid along the up axis.
  const std::vector<int> part = torso_and_legs(skeleton);
  const std::vector<Eigen::Vector3d> points = rest_points(skeleton);
  Eigen::Vector3d torso = Eigen::Vector3d::Zero(), legs = Eigen::Vector3d::Zero();
  int torso_n = 0, legs_n = 0;
  for (std::size_t j = 0; j < part.size(); ++j) {
    if (part[j] > 0) {
      torso += points[j];
      ++torso_n;
    } else if (part[j] < 0) {
      legs += points[j];
      ++legs_n;
    }
  }
  if (torso_n > 0 && legs_n > 0) {
    const Eigen::Vector3d d = torso / torso_n - legs / legs_n;
    if (d.norm() > 0.0) return static_cast<Axis>(dominant_axis(d));
  }
  // No torso/legs split (a chain, or one branch): the tallest extent, Y on ties.
  return static_cast<Axis>(dominant_axis(rest_extent(skeleton)));
}

double rest_height(const Skeleton& skeleton, Axis up) {
  return rest_extent(skeleton)[static_cast<int>(up)];
}

const char* axis_name(Axis axis) {
  switch (axis) {
    case Axis::X: return "X";
    case Axis::Y: return "Y";
    case Axis::Z: return "Z";
  }
  return "?";
}

}  // namespace cadence::motion
