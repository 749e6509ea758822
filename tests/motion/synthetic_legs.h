// Test helper shared by the contact, leg IK and foot-skating tests: a small biped whose legs, sizes
// and poses are known by construction.
#pragma once

#include <string>

#include <Eigen/Core>

#include "motion/fk.h"
#include "motion/motion.h"
#include "motion/rotation.h"
#include "motion/skeleton.h"

namespace cadence::test {

struct BipedSizes {
  double thigh = 0.45;   // hip to knee
  double shin = 0.42;    // knee to ankle
  double ankle_height = 0.08;  // ankle above the sole, also the toe joint's drop
  double toe_forward = 0.12;   // ankle to toe joint along forward (+Z)
  double tip_forward = 0.05;   // toe joint to the toe tip End Site
  double hip_width = 0.10;     // each hip joint beside the root
  double torso = 0.55;         // root to chest, chest to head End Site
  bool toe_joints = true;      // false: the ankle carries the End Site (no toe joint)
};

// Joint indices of biped(): root 0; left leg hip 1, knee 2, ankle 3 (toe 4); right leg after it; the
// chest last. Y-up, metres, facing +Z, the left leg at +X. Every joint has ZXY rotation channels, the
// root also XYZ position channels; all channels zero (rest pose: standing straight, soles at
// y = -(thigh + shin + ankle_height)).
inline motion::Skeleton biped(const BipedSizes& sizes = {}) {
  using motion::ChannelType;
  motion::Skeleton s;
  auto add = [&](const std::string& name, int parent, const Eigen::Vector3d& offset) {
    s.names.push_back(name);
    s.parents.push_back(parent);
    s.offsets.push_back(offset);
    s.channels.push_back({ChannelType::Zrotation, ChannelType::Xrotation, ChannelType::Yrotation});
    return static_cast<int>(s.names.size()) - 1;
  };
  add("root", -1, Eigen::Vector3d::Zero());
  s.channels[0].insert(s.channels[0].begin(), {ChannelType::Xposition, ChannelType::Yposition, ChannelType::Zposition});
  for (const char* side : {"l", "r"}) {
    const double x = side[0] == 'l' ? sizes.hip_width : -sizes.hip_width;
    const int hip = add(std::string(side) + "hip", 0, Eigen::Vector3d(x, 0.0, 0.0));
    const int knee = add(std::string(side) + "knee", hip, Eigen::Vector3d(0.0, -sizes.thigh, 0.0));
    const int ankle = add(std::string(side) + "ankle", knee, Eigen::Vector3d(0.0, -sizes.shin, 0.0));
    int last = ankle;
    if (sizes.toe_joints)
      last = add(std::string(side) + "toe", ankle, Eigen::Vector3d(0.0, -sizes.ankle_height, sizes.toe_forward));
    const Eigen::Vector3d tip = sizes.toe_joints ? Eigen::Vector3d(0.0, 0.0, sizes.tip_forward)
                                                 : Eigen::Vector3d(0.0, -sizes.ankle_height, sizes.toe_forward);
    s.end_sites.push_back({last, tip});
  }
  const int chest = add("chest", 0, Eigen::Vector3d(0.0, sizes.torso, 0.0));
  s.end_sites.push_back({chest, Eigen::Vector3d(0.0, sizes.torso, 0.0)});
  motion::index_channels(s);
  return s;
}

// A clip of `frames` rest-pose frames of `skeleton` at frame_time_s.
inline motion::Motion still_clip(const motion::Skeleton& skeleton, int frames, double frame_time_s) {
  motion::Motion m;
  m.skeleton = skeleton;
  m.frame_time_s = frame_time_s;
  m.channels = motion::FrameMatrix::Zero(frames, skeleton.channel_count());
  return m;
}

// Sets joint j's rotation channels in frame f to the Euler angles (file order, radians) of `rotation`.
inline void set_rotation(motion::Motion& m, int frame, int joint, const Eigen::Matrix3d& rotation) {
  const auto columns = motion::rotation_columns(m.skeleton, joint);
  const Eigen::Vector3d angles = motion::matrix_to_euler(motion::joint_euler_order(m.skeleton, joint), rotation);
  for (int a = 0; a < 3; ++a) m.channels(frame, columns[static_cast<std::size_t>(a)]) = angles[a];
}

inline Eigen::Vector3d point_of(const motion::PointMatrix& p, int frame, int index) {
  return p.block<1, 3>(frame, 3 * index).transpose();
}

}  // namespace cadence::test
