// Shared by the retargeting tests: synthetic humanoid rigs of two naming families with different rest
// poses, up axes and units, an animated clip on them, and the measures the tests assert (bone directions
// in world space, round-trip joint positions).
#pragma once

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "motion/fk.h"
#include "motion/motion.h"
#include "motion/retarget.h"
#include "motion/rotation.h"

namespace cadence::test {

struct JointSpec {
  std::string name;
  std::string parent;           // "" for the root
  Eigen::Vector3d position;     // rest position, canonical frame: +x the character's left, +y up, +z forward
};

// A skeleton from rest positions: OFFSETs = position - parent's, turned by `rest_rotation` and scaled;
// 6 channels on the root, 3 rotations (order `order`, e.g. "ZYX") elsewhere; an End Site on every leaf
// along its last bone.
inline motion::Skeleton build_skeleton(const std::vector<JointSpec>& specs, const std::string& order,
                                       const Eigen::Matrix3d& rest_rotation, double scale) {
  using motion::ChannelType;
  motion::Skeleton s;
  std::vector<ChannelType> rotations;
  for (char axis : order) rotations.push_back(static_cast<ChannelType>(3 + (axis - 'X')));
  for (const JointSpec& j : specs) {
    const int parent = j.parent.empty() ? -1 : s.find_joint(j.parent);
    const Eigen::Vector3d base = parent < 0 ? Eigen::Vector3d::Zero() : specs[static_cast<std::size_t>(parent)].position;
    s.names.push_back(j.name);
    s.parents.push_back(parent);
    s.offsets.push_back(parent < 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(scale * (rest_rotation * (j.position - base))));
    std::vector<ChannelType> channels;
    if (parent < 0) channels = {ChannelType::Xposition, ChannelType::Yposition, ChannelType::Zposition};
    channels.insert(channels.end(), rotations.begin(), rotations.end());
    s.channels.push_back(channels);
  }
  for (int j = 0; j < s.joint_count(); ++j) {
    bool leaf = true;
    for (int k = j + 1; k < s.joint_count(); ++k) leaf = leaf && s.parents[static_cast<std::size_t>(k)] != j;
    if (leaf && j > 0) s.end_sites.push_back({j, 0.5 * s.offsets[static_cast<std::size_t>(j)]});
  }
  motion::index_channels(s);
  return s;
}

inline Eigen::Vector3d mirror(const Eigen::Vector3d& v) { return {-v.x(), v.y(), v.z()}; }

// cgspeed-named rig (Hips, LHipJoint, LeftUpLeg ...), T-pose, Y-up, about 17 units tall, ZYX.
// `zero_length_bones`: as in the cgspeed files, LowerBack and the LHipJoint / RHipJoint sit at the Hips'
// place, Neck and the shoulders (clavicle roots) at Spine1's, and the hip joints point down and forward.
inline motion::Skeleton cgspeed_rig(bool zero_length_bones = false) {
  const bool z = zero_length_bones;
  std::vector<JointSpec> specs = {
      {"Hips", "", {0, 0.50, 0}},          {"LowerBack", "Hips", {0, z ? 0.50 : 0.55, 0}},
      {"Spine", "LowerBack", {0, 0.62, 0.01}}, {"Spine1", "Spine", {0, 0.70, 0}},
      {"Neck", "Spine1", {0, z ? 0.70 : 0.83, 0}},    {"Head", "Neck", {0, 0.90, 0.01}},
  };
  for (int side = 0; side < 2; ++side) {
    const std::string s = side == 0 ? "Left" : "Right";
    auto p = [&](double x, double y, double zz) { return side == 0 ? Eigen::Vector3d(x, y, zz) : mirror({x, y, zz}); };
    specs.push_back({s + "Shoulder", "Spine1", z ? p(0, 0.70, 0) : p(0.02, 0.80, 0)});
    specs.push_back({s + "Arm", s + "Shoulder", p(0.16, 0.81, 0)});
    specs.push_back({s + "ForeArm", s + "Arm", p(0.32, 0.81, 0)});
    specs.push_back({s + "Hand", s + "ForeArm", p(0.46, 0.81, 0)});
  }
  for (int side = 0; side < 2; ++side) {
    const std::string s = side == 0 ? "Left" : "Right";
    auto p = [&](double x, double y, double z) { return side == 0 ? Eigen::Vector3d(x, y, z) : mirror({x, y, z}); };
    specs.push_back({std::string(side == 0 ? "L" : "R") + "HipJoint", "Hips", z ? p(0, 0.50, 0) : p(0.02, 0.48, 0)});
    specs.push_back({s + "UpLeg", std::string(side == 0 ? "L" : "R") + "HipJoint", z ? p(0.04, 0.447, 0.025) : p(0.08, 0.47, 0)});
    specs.push_back({s + "Leg", s + "UpLeg", p(0.09, 0.26, 0.0)});
    specs.push_back({s + "Foot", s + "Leg", p(0.09, 0.04, -0.01)});
    specs.push_back({s + "ToeBase", s + "Foot", p(0.09, 0.0, 0.08)});
  }
  return build_skeleton(specs, "ZYX", Eigen::Matrix3d::Identity(), 34.0);
}

// Daz-named rig (hip, abdomen, lThigh ...): arms 45 degrees down, longer legs, no toes, an unmapped
// finger, Z-up rest, metres (about 1.7 tall), ZXY. `buttocks`: as in the Daz files, the thighs hang from
// lButtock / rButtock joints (unmapped) above and behind the hip, so the hip's bones to the thighs point
// sideways, up and back - against a cgspeed rig's, which point down and forward.
inline motion::Skeleton daz_rig(bool buttocks = false) {
  std::vector<JointSpec> specs = {
      {"hip", "", {0, 0.53, 0}},        {"abdomen", "hip", {0, 0.60, 0}}, {"chest", "abdomen", {0, 0.72, 0}},
      {"neck", "chest", {0, 0.85, 0}},  {"head", "neck", {0, 0.91, 0.01}},
  };
  const double d = std::sqrt(0.5);
  for (int side = 0; side < 2; ++side) {
    const std::string s = side == 0 ? "l" : "r";
    auto p = [&](double x, double y, double z) { return side == 0 ? Eigen::Vector3d(x, y, z) : mirror({x, y, z}); };
    specs.push_back({s + "Collar", "chest", p(0.03, 0.82, 0)});
    specs.push_back({s + "Shldr", s + "Collar", p(0.15, 0.81, 0)});
    specs.push_back({s + "ForeArm", s + "Shldr", p(0.15 + 0.15 * d, 0.81 - 0.15 * d, 0)});
    specs.push_back({s + "Hand", s + "ForeArm", p(0.15 + 0.28 * d, 0.81 - 0.28 * d, 0)});
    specs.push_back({s + "Index1", s + "Hand", p(0.15 + 0.33 * d, 0.81 - 0.33 * d, 0.01)});
  }
  for (int side = 0; side < 2; ++side) {
    const std::string s = side == 0 ? "l" : "r";
    auto p = [&](double x, double y, double z) { return side == 0 ? Eigen::Vector3d(x, y, z) : mirror({x, y, z}); };
    if (buttocks) {
      specs.push_back({s + "Buttock", "hip", p(0.07, 0.565, -0.01)});
      specs.push_back({s + "Thigh", s + "Buttock", p(0.07, 0.55, -0.015)});
    } else {
      specs.push_back({s + "Thigh", "hip", p(0.09, 0.52, 0)});
    }
    specs.push_back({s + "Shin", s + "Thigh", p(0.09, 0.28, 0.01)});
    specs.push_back({s + "Foot", s + "Shin", p(0.09, 0.04, 0)});
  }
  const Eigen::Matrix3d y_to_z = Eigen::AngleAxisd(std::numbers::pi / 2.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return build_skeleton(specs, "ZXY", y_to_z, 1.7);
}

// A clip on `skeleton`: every rotation channel a sinusoid (its own frequency and phase, amplitude up to
// 35 degrees), the root walking forward along +z of the canonical frame (turned by rest_rotation) with
// a bob, 60 fps. Frame 0 is not the rest pose.
inline motion::Motion animate(const motion::Skeleton& skeleton, int frames, const Eigen::Matrix3d& rest_rotation,
                              double scale) {
  motion::Motion m;
  m.skeleton = skeleton;
  m.frame_time_s = 1.0 / 60.0;
  m.channels = motion::FrameMatrix::Zero(frames, skeleton.channel_count());
  for (int f = 0; f < frames; ++f) {
    const double t = f * m.frame_time_s;
    int column = 0;
    for (int j = 0; j < skeleton.joint_count(); ++j) {
      for (motion::ChannelType c : skeleton.channels[static_cast<std::size_t>(j)]) {
        const double phase = 0.7 * column + 0.3 * j;
        if (motion::is_rotation(c)) {
          const double amplitude = (j == 0 ? 20.0 : 35.0) * std::numbers::pi / 180.0;
          m.channels(f, column) = amplitude * std::sin(2.0 * std::numbers::pi * (0.6 + 0.05 * (column % 7)) * t + phase);
        }
        ++column;
      }
    }
    const Eigen::Vector3d root = scale * (rest_rotation * Eigen::Vector3d(0.05 * std::sin(t), 0.5 + 0.02 * std::sin(6 * t), 0.4 * t));
    for (int a = 0; a < 3; ++a) m.channels(f, a) = root[a];
  }
  return m;
}

inline Eigen::Vector3d point_of(const motion::PointMatrix& p, int frame, int joint) {
  return {p(frame, 3 * joint), p(frame, 3 * joint + 1), p(frame, 3 * joint + 2)};
}

struct BoneAngles {
  double chain_max_deg = 0.0;    // bones along limbs and the spine (one mapped child, or the primary)
  double lateral_max_deg = 0.0;  // bones from a central joint to a left/right joint (pelvis -> thigh)
  int chain_bones = 0;
  int zero_length_source_bones = 0;  // measured against the next bone down the source chain
  std::string worst_chain_bone;      // "output parent -> output child" of chain_max_deg
};

// The source joint whose direction from `from` is the direction of the source bone from -> `to`: `to`
// itself, or, when that bone has no length at rest, the first joint below `to` that lies elsewhere,
// following the child whose subtree holds a paired source joint (else an only child); -1 if none.
inline int source_direction_tip(const motion::Skeleton& s, const std::vector<bool>& paired,
                                const std::vector<Eigen::Vector3d>& rest, int from, int to, double min_length) {
  auto holds_paired = [&](int k) {
    for (int j = k; j < s.joint_count(); ++j) {
      bool inside = false;
      for (int a = j; a >= 0 && !inside; a = s.parents[static_cast<std::size_t>(a)]) inside = a == k;
      if (inside && paired[static_cast<std::size_t>(j)]) return true;
    }
    return false;
  };
  int tip = to;
  while (tip >= 0 && (rest[static_cast<std::size_t>(tip)] - rest[static_cast<std::size_t>(from)]).norm() < min_length) {
    int next = -1, children = 0, only = -1;
    for (int k = tip + 1; k < s.joint_count(); ++k) {
      if (s.parents[static_cast<std::size_t>(k)] != tip) continue;
      ++children;
      only = k;
      if (next < 0 && holds_paired(k)) next = k;
    }
    tip = next >= 0 ? next : (children == 1 ? only : -1);
  }
  return tip;
}

// Angle between each mapped output bone (mapped joint -> nearest mapped descendant) and the source bone
// between the paired joints, in the output's world frame, largest over frames. A source bone of no
// length is measured as the bone to source_direction_tip with the joints between at rest (their
// rotations zeroed): the direction the retarget carries for it (motion/retarget.cpp, Bone).
inline BoneAngles bone_angles(const motion::Motion& source, const motion::RetargetResult& result,
                              const motion::JointMapping& mapping) {
  using motion::JointRole;
  motion::FkOptions o;
  o.include_end_sites = false;
  const motion::PointMatrix ps = motion::forward_kinematics(source, o);
  const motion::PointMatrix po = motion::forward_kinematics(result.motion, o);
  const Eigen::Matrix3d up = motion::up_axis_rotation(result.source_up, result.output_up);
  const motion::Skeleton& out = result.motion.skeleton;
  std::vector<int> pair_of(static_cast<std::size_t>(out.joint_count()), -1);
  for (std::size_t i = 0; i < mapping.pairs.size(); ++i) pair_of[static_cast<std::size_t>(mapping.pairs[i].output)] = static_cast<int>(i);
  auto central = [](const std::optional<JointRole>& r) { return r && motion::mirror_role(*r) == *r; };
  const motion::Skeleton& src = source.skeleton;
  std::vector<bool> source_paired(static_cast<std::size_t>(src.joint_count()), false);
  for (const motion::JointPair& p : mapping.pairs) source_paired[static_cast<std::size_t>(p.source)] = true;
  const std::vector<Eigen::Vector3d> src_rest = motion::rest_points(src);
  const double src_height = motion::rest_height(src, motion::guess_up_axis(src));
  BoneAngles angles;
  for (const motion::JointPair& child : mapping.pairs) {
    int a = out.parents[static_cast<std::size_t>(child.output)];
    while (a >= 0 && pair_of[static_cast<std::size_t>(a)] < 0) a = out.parents[static_cast<std::size_t>(a)];
    if (a < 0) continue;
    const motion::JointPair& parent = mapping.pairs[static_cast<std::size_t>(pair_of[static_cast<std::size_t>(a)])];
    const bool lateral = central(parent.role) && child.role && !central(child.role);
    const int tip = source_direction_tip(src, source_paired, src_rest, parent.source, child.source, 1e-4 * src_height);
    if (tip < 0) continue;
    motion::PointMatrix carried;
    if (tip != child.source) {
      ++angles.zero_length_source_bones;
      motion::Motion still = source;
      for (int k = src.parents[static_cast<std::size_t>(tip)]; k != parent.source; k = src.parents[static_cast<std::size_t>(k)])
        for (int c : motion::rotation_columns(src, k))
          if (c >= 0) still.channels.col(c).setZero();
      carried = motion::forward_kinematics(still, o);
    }
    const motion::PointMatrix& pts = tip != child.source ? carried : ps;
    double worst = 0.0;
    for (int f = 0; f < result.motion.frame_count(); ++f) {
      const int fs = f + result.first_source_frame;
      const Eigen::Vector3d ds = up * (point_of(pts, fs, tip) - point_of(pts, fs, parent.source));
      const Eigen::Vector3d d_out = point_of(po, f, child.output) - point_of(po, f, parent.output);
      if (ds.norm() < 1e-9 || d_out.norm() < 1e-9) continue;
      const double c = std::clamp(ds.normalized().dot(d_out.normalized()), -1.0, 1.0);
      worst = std::max(worst, std::acos(c) * 180.0 / std::numbers::pi);
    }
    if (lateral) {
      angles.lateral_max_deg = std::max(angles.lateral_max_deg, worst);
    } else {
      if (worst > angles.chain_max_deg || angles.worst_chain_bone.empty())
        angles.worst_chain_bone = out.names[static_cast<std::size_t>(parent.output)] + " -> " + out.names[static_cast<std::size_t>(child.output)];
      angles.chain_max_deg = std::max(angles.chain_max_deg, worst);
      ++angles.chain_bones;
    }
  }
  return angles;
}

// The joints of the source rig of `there` whose motion another rig can hold: paired there (source side)
// and not below a source joint that has a role but no partner (a clavicle the other rig lacks: the
// shoulder, elbow and wrist below it move with it). `all`: every joint paired there.
inline std::vector<int> representable_joints(const motion::Skeleton& source, const motion::JointMapping& there,
                                             bool all = false) {
  std::vector<bool> paired(static_cast<std::size_t>(source.joint_count()), false), lost(paired);
  for (const motion::JointPair& p : there.pairs) paired[static_cast<std::size_t>(p.source)] = true;
  for (int j : there.source_roles.joints)
    if (j >= 0 && !paired[static_cast<std::size_t>(j)]) lost[static_cast<std::size_t>(j)] = true;
  std::vector<int> joints;
  for (int j = 0; j < source.joint_count(); ++j) {
    const int parent = source.parents[static_cast<std::size_t>(j)];
    if (parent >= 0 && lost[static_cast<std::size_t>(parent)]) lost[static_cast<std::size_t>(j)] = true;
    if (paired[static_cast<std::size_t>(j)] && (all || !lost[static_cast<std::size_t>(j)])) joints.push_back(j);
  }
  return joints;
}

// Largest distance, over frames and `joints` (of the original's rig, paired back by `home`), between the
// root-relative positions of `original` and of `back` (the clip retargeted there and back), divided by
// the rest height.
inline double round_trip_error(const motion::Motion& original, const motion::RetargetResult& back,
                               const motion::JointMapping& home, const std::vector<int>& joints, int first_frame) {
  motion::FkOptions o;
  o.include_end_sites = false;
  o.relative_to_root = true;
  const motion::PointMatrix pa = motion::forward_kinematics(original, o);
  const motion::PointMatrix pb = motion::forward_kinematics(back.motion, o);
  const double height = motion::rest_height(original.skeleton, motion::guess_up_axis(original.skeleton));
  double worst = 0.0;
  for (int j : joints) {
    const bool home_paired = std::any_of(home.pairs.begin(), home.pairs.end(), [&](const motion::JointPair& p) { return p.output == j; });
    if (!home_paired) continue;
    for (int f = 0; f < back.motion.frame_count(); ++f)
      worst = std::max(worst, (point_of(pa, f + first_frame, j) - point_of(pb, f, j)).norm() / height);
  }
  return worst;
}

}  // namespace cadence::test
