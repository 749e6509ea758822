// Canonical joint roles of a humanoid rig, found from the joint names of the common BVH naming families
// and from the skeleton's structure. Used by retargeting (motion/retarget.h) to pair the joints of two
// rigs, and by anything that needs "the left foot" of an arbitrary rig.
//
// A role names the joint at the START of a body segment, where the segment rotates: `left_thigh` is the
// hip joint (the thigh hangs from it), `left_shin` the knee, `left_foot` the ankle, `left_toe` the ball
// of the foot; `left_shoulder` the clavicle's root, `left_upper_arm` the shoulder joint, `left_forearm`
// the elbow, `left_hand` the wrist. So the joint called `lfemur` in CMU's ASF conversion that places
// joints at bone ends (examples/db/cmu_60_01.bvh: `lfemur` sits at the knee) is `left_shin` there.
//
// How roles are found (find_joint_roles):
//  1. Names. Each name is normalized (normalize_joint_name: lower case, without `_`, `-`, `.` and
//     spaces) and looked up, in that order, as written, without its namespace (up to the last `:`,
//     `mixamorig:`, `Beta:`), and without the rig's common prefix (text up to the first `_` or space
//     that at least half of the joints share, `Character1_`). The limbs, the head and the pelvis are
//     looked up in one table per naming family (kJointNameFamilies in joint_names.cpp: cgspeed /
//     MotionBuilder / Mixamo `LeftUpLeg`, cgspeed 3ds Max `LeftHip`, CMU ASF with joints at bone starts
//     or at bone ends `lfemur`, Daz `lThigh`, AMASS refits `lhip`, SMPL `left_hip` / `L_Hip`); the family
//     that finds the most roles wins (ties: the one whose legs are plausible in the rest pose, hip above
//     knee above ankle, then table order). Families disagree about names (`LeftShoulder` is the clavicle
//     in cgspeed, the shoulder joint in 3ds Max and SMPL), which is why one family is chosen per rig
//     rather than one merged table.
//  2. Structure, for the torso, whose joint counts differ between rigs (Spine..Spine3): `pelvis` is the
//     lowest common ancestor of the two thighs, `chest` that of the two upper arms, `spine` the child of
//     the pelvis on the way to the chest (unless that is the chest), `neck` the child of the chest on
//     the way to the head (unless that is the head). Without both thighs the pelvis is the table's name.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "motion/skeleton.h"

namespace cadence::motion {

enum class JointRole : std::uint8_t {
  pelvis, spine, chest, neck, head,
  left_shoulder, left_upper_arm, left_forearm, left_hand,
  right_shoulder, right_upper_arm, right_forearm, right_hand,
  left_thigh, left_shin, left_foot, left_toe,
  right_thigh, right_shin, right_foot, right_toe,
};
constexpr int kJointRoleCount = 21;

// "pelvis", "left_upper_arm", ...; parse_joint_role returns false for an unknown name.
const char* joint_role_name(JointRole role);
bool parse_joint_role(const std::string& name, JointRole& out_role);
// The same role on the other side (left_hand <-> right_hand); central roles map to themselves.
JointRole mirror_role(JointRole role);

// Lower case, with `_`, `-`, `.` and spaces removed: "Left_Up-Leg" -> "leftupleg".
std::string normalize_joint_name(std::string_view name);

struct JointRoles {
  std::array<int, kJointRoleCount> joints;  // joint index per role (JointRole order), -1 when not found
  std::string family;                       // naming family of the names found ("" when none matched)

  JointRoles() { joints.fill(-1); }
  int operator[](JointRole role) const { return joints[static_cast<std::size_t>(role)]; }
};

// The rest pose's up direction: the unit axis of guess_up_axis (motion/skeleton.h), signed so that the
// torso lies above the legs.
Eigen::Vector3d rest_up_direction(const Skeleton& skeleton);

// Finds the roles of `skeleton` (see the header comment). Each joint has at most one role. Never throws;
// a rig with unknown names gives roles -1 and family "".
JointRoles find_joint_roles(const Skeleton& skeleton);

// The roles a rig needs for retargeting (and for `cadence dance` to use its clips): the pelvis, both
// legs (thigh, shin, foot), both arms (upper arm, forearm, hand) and the spine - `spine` here is
// satisfied by either the spine or the chest joint.
const std::vector<JointRole>& required_joint_roles();
// The required roles `roles` lacks, in required_joint_roles() order (empty: the rig maps).
std::vector<JointRole> missing_joint_roles(const JointRoles& roles);

}  // namespace cadence::motion
