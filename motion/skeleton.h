// A BVH skeleton: joints in depth-first (file) order with parents[i] < i, so forward kinematics is one
// forward loop over joints. End Sites are kept separately (they carry no channels).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace cadence::motion {

enum class ChannelType : std::uint8_t { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

// "Xposition" ... "Zrotation"; parse_channel_type returns false for an unknown name.
const char* channel_name(ChannelType type);
bool parse_channel_type(const std::string& name, ChannelType& out_type);
inline bool is_rotation(ChannelType t) { return t >= ChannelType::Xrotation; }
inline int channel_axis(ChannelType t) { return static_cast<int>(t) % 3; }  // 0 = X, 1 = Y, 2 = Z

struct EndSite {
  int parent = -1;                             // joint index the End Site hangs from
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // in the parent's frame, file units
};

struct Skeleton {
  std::vector<std::string> names;              // joint names, depth-first, unique
  std::vector<int> parents;                    // parents[i] < i; the root (index 0) has -1
  std::vector<Eigen::Vector3d> offsets;        // OFFSET of each joint in its parent's frame, file units
  std::vector<std::vector<ChannelType>> channels;  // each joint's channels, in file order
  std::vector<int> first_channel;              // column of each joint's first channel in a frame row
  std::vector<EndSite> end_sites;              // in file order

  int joint_count() const { return static_cast<int>(names.size()); }
  int channel_count() const;                   // total columns of a frame row
  int find_joint(const std::string& name) const;  // index or -1
};

// Recomputes first_channel from channels (call after building a Skeleton by hand).
void index_channels(Skeleton& skeleton);

enum class Axis : std::uint8_t { X = 0, Y = 1, Z = 2 };

// The up axis of the rest pose (all channels zero, offsets only): the axis along which the torso's
// centroid lies furthest from the legs' centroid (see torso_and_legs); the tallest extent for skeletons
// without that split. Ties and flat skeletons give Y (the BVH default). guess_world_up_axis in
// motion/fk.h reads the up axis off the animated frames instead (refits often stand Y-up at rest but
// are rotated Z-up by the root channels).
Axis guess_up_axis(const Skeleton& skeleton);
const char* axis_name(Axis axis);

// Rest-pose positions (all channels zero, offsets only) of the joints (skeleton order) followed by the
// End Sites (file order), file units; the root sits at the origin.
std::vector<Eigen::Vector3d> rest_points(const Skeleton& skeleton);
// Size of the rest pose's axis-aligned bounding box along X, Y, Z (file units).
Eigen::Vector3d rest_extent(const Skeleton& skeleton);
// Character height: the rest pose's extent along `up` (file units).
double rest_height(const Skeleton& skeleton, Axis up);

// Per joint: +1 in the torso (the largest child subtree of the first joint with several children,
// i.e. the hips), -1 in the other subtrees of that joint (the legs), 0 above it. All 0 for a chain.
std::vector<int> torso_and_legs(const Skeleton& skeleton);
// 0, 1 or 2 for the largest |component| of v; Y on ties.
int dominant_axis(const Eigen::Vector3d& v);

}  // namespace cadence::motion
