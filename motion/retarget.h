// Retargeting a clip onto another rig (the output skeleton) so that, frame by frame, every mapped bone
// points the same way in world space as in the source clip. Method and figures: docs/retargeting.md.
//
// 1. Pairing (map_joints): the joints of both rigs get canonical roles (motion/joint_names.h) and joints
//    of the same role are paired; a joint map file (read_joint_map) adds or overrides pairs for rigs the
//    name tables do not know; other joints of the same name in both rigs are paired too.
// 2. Bones: for each mapped output joint j, its bones run to its nearest mapped descendants c (through
//    unmapped joints, which keep their rest pose, so each bone is rigid in j's frame). The source bone
//    runs between the paired source joints, through whatever source joints lie between (animated). A
//    bone of (nearly) no rest length (cgspeed's LowerBack at the Hips' place, Neck and the shoulders at
//    Spine1's) takes the direction of the bone to the next joint down the chain that lies elsewhere,
//    with the joints between at rest: on the source side it is carried by the source joint's rotation.
// 3. World rotation G_j of each mapped output joint, per frame, from the source's world joint positions
//    and rotations (W_s), all in the output's world frame (the up axes of both rigs' animations, read by
//    guess_world_up_axis, are matched by the rotation M that turns one onto the other):
//    - one bone: G_j = S * M W_s(src j) A_j, where A_j (fixed) turns j's rest bone direction onto the
//      source's rest bone direction (the smallest such rotation after a whole-body alignment of the
//      two rest poses: up = pelvis to chest, lateral = right to left thigh), and S (per frame) is the
//      smallest rotation that makes the bone point exactly along the source's bone. The direction
//      matches exactly; the twist about the bone follows the source joint. Not an Euler copy: the rest
//      poses of the two rigs may differ (T-pose, A-pose, arms down, Z-up rest).
//    - a branch joint with a left/right pair of bones (pelvis: thighs; chest: shoulders or upper arms)
//      and another bone (the spine, the neck): the frame of the other bone (exact) and the left-right
//      line (perpendicular part) - the angles between a pelvis's bones differ between rigs, so no
//      rotation can match them all; this keeps the torso's direction and the hip line. Where role-less
//      source joints at the source joint's own place sit between it and its bones' ends (cgspeed's
//      LHipJoint / RHipJoint at the Hips), they are part of its body, which is then not rigid: the
//      source rotation is instead the least-squares fit of its own rest bones onto their current
//      directions, the other bone kept within 3 degrees of the source's (the thighs follow the hip
//      joints as far as a rigid pelvis can).
//    - other branch joints: the least-squares rotation of the bones onto the source's (Kabsch), pulled
//      lightly towards M W_s(src j) A_j where the bones do not determine it.
//    - no bone (hand, head, feet without toes): M W_s(src j) A_p with the alignment A_p of its nearest
//      mapped ancestor, i.e. the source joint's rotation relative to that ancestor.
//    Unmapped output joints keep their rest pose (identity local rotation). Local rotations are
//    G_parent^-1 G_j, written in each output joint's own Euler order, unwrapped to stay continuous.
// 4. Root: the output pelvis follows the source pelvis's world path scaled about the origin by the
//    ratio of the rigs' hip heights (rest pelvis height above the lowest rest point), so the stride
//    fits the legs and any unit (cm, m, inches) is converted by the same ratio. Along the ground
//    (`pin_feet`), while a source foot point (ankle, toe) is down - within 3 % of the source's height
//    above its floor, weighted linearly - the pelvis takes, instead, the step that makes the output's
//    foot point move exactly as the scaled source foot does (which barely moves when planted): legs of
//    other proportions would otherwise slide. Off the ground the scaled path's steps are kept, so the
//    path can drift from the scaled source path by the accumulated stance corrections.
// 5. An added T-pose first frame (detect_added_tpose) is dropped from the output.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "motion/joint_names.h"
#include "motion/motion.h"

namespace cadence::motion {

// A joint map file: one pair per line, SOURCE_JOINT then OUTPUT_JOINT (exact joint names), separated by
// a tab or by spaces (a name containing spaces needs the tab); `#` starts a comment; blank lines are
// ignored. Example:
//     # source (IN.bvh)   output (RIG.bvh)
//     Bip01_Pelvis        Hips
//     Bip01_L_Thigh       LeftUpLeg
struct JointMapEntry {
  std::string source;
  std::string output;
  int line = 0;  // 1-based line in the file
};
struct JointMap {
  std::string path;                    // for error messages
  std::vector<JointMapEntry> entries;  // in file order
};

// Throws IoError if the file cannot be read, ParseError "path:line: ..." for a line without exactly two
// names.
JointMap read_joint_map(const std::filesystem::path& path);
JointMap parse_joint_map(std::string_view text, const std::string& name);

struct JointPair {
  int source = -1;                      // joint index in the source skeleton
  int output = -1;                      // joint index in the output skeleton
  std::optional<JointRole> role;        // the role the pair plays (output's, else source's), if any
};

struct JointMapping {
  std::vector<JointPair> pairs;         // sorted by output joint
  JointRoles source_roles;              // as find_joint_roles found them
  JointRoles output_roles;
  std::vector<JointRole> missing_in_source;  // required roles the source rig lacks (and no map pair covers)
  std::vector<JointRole> missing_in_output;  // required roles the output rig lacks
  bool maps() const { return missing_in_source.empty() && missing_in_output.empty(); }
};

// Pairs joints of the same role; then the map's pairs replace every automatic pair that shares a joint
// with them; then joints without a role that carry the same name in both rigs (Neck1, fingers; every
// joint when both rigs are the same) are paired where their parents are paired with each other. Output
// joints without rotation channels are never paired. A required role counts as covered when a pair
// plays it. Throws ParseError "map:line: ..." when a map line names a joint the rig lacks or
// maps a second source joint onto an output joint already mapped on another line.
JointMapping map_joints(const Skeleton& source, const Skeleton& output, const JointMap& joint_map = {});

// Throws ParseError "map:line: output joint 'X' is not a joint of the output rig" for the first map line
// naming an output joint `output` lacks (the check map_joints makes on each line).
void check_joint_map_outputs(const JointMap& joint_map, const Skeleton& output);

// True when frame 0 of `motion` is an added T-pose: its pose (root rotation and translation ignored) is
// the rest pose within 3 % of the rest height at every joint, and the jump to frame 1 (largest joint
// displacement, root-relative) is over 5 % of the rest height and over 5 times the largest jump among
// the next 30 frames. A clip that simply starts at rest and moves smoothly is not one.
bool detect_added_tpose(const Motion& motion);

struct RetargetOptions {
  bool drop_added_tpose = true;  // leave out frame 0 when detect_added_tpose says it is an added T-pose
  bool pin_feet = true;          // root steps along the ground follow the source's planted feet (step 4)
};

struct RetargetResult {
  Motion motion;                  // on the output skeleton (its names, offsets, channels, End Sites);
                                  // frame time of the source
  int first_source_frame = 0;     // output frame i is source frame i + first_source_frame
  double root_scale = 1.0;        // output hip height / source hip height
  Axis source_up = Axis::Y;       // world up axes used (guess_world_up_axis)
  Axis output_up = Axis::Y;
};

// Retargets `source` onto the skeleton of `rig` (its frames only serve to read its world up axis).
// Throws Error listing the missing roles when !mapping.maps().
RetargetResult retarget(const Motion& source, const Motion& rig, const JointMapping& mapping,
                        const RetargetOptions& options = {});

// The rotation turning world up axis `from` onto `to`: identity when they are equal, else a quarter turn
// about their cross product (the M of step 3).
Eigen::Matrix3d up_axis_rotation(Axis from, Axis to);

// Rest hip height of a rig: the pelvis's (or, without one, the root's) height above the lowest rest
// point (joints and End Sites) along the rest up direction, file units.
double rest_hip_height(const Skeleton& skeleton, const JointRoles& roles);

}  // namespace cadence::motion
