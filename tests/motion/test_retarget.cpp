// Retargeting (motion/retarget.h) and joint roles (motion/joint_names.h): synthetic rigs of two naming
// families whose rest poses, up axes and units differ (answers known by construction), then the shared
// clips of every rig in ../shared (skipped when it is absent).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include <Eigen/SVD>

#include "core/error.h"
#include "motion/bvh.h"
#include "motion/joint_names.h"
#include "motion/motion_beats.h"
#include "motion/retarget.h"
#include "motion/rotation.h"
#include "retarget_support.h"
#include "test_support.h"

using namespace cadence;
using namespace cadence::motion;
using cadence::test::animate;
using cadence::test::bone_angles;
using cadence::test::round_trip_error;
using Catch::Contains;

namespace {

const Eigen::Matrix3d kIdentity = Eigen::Matrix3d::Identity();
const Eigen::Matrix3d kYToZ = Eigen::AngleAxisd(std::numbers::pi / 2.0, Eigen::Vector3d::UnitX()).toRotationMatrix();

// A one-frame rest-pose clip: what `--to RIG.bvh` holds when the rig file has no animation.
Motion rest_clip(const Skeleton& s) {
  Motion m;
  m.skeleton = s;
  m.frame_time_s = 1.0 / 30.0;
  m.channels = FrameMatrix::Zero(1, s.channel_count());
  return m;
}

Skeleton named(const std::vector<std::string>& names, const std::vector<int>& parents) {
  Skeleton s;
  s.names = names;
  s.parents = parents;
  for (std::size_t j = 0; j < names.size(); ++j) {
    s.offsets.push_back(j == 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(0.0, 1.0, 0.0));
    s.channels.push_back({ChannelType::Zrotation, ChannelType::Xrotation, ChannelType::Yrotation});
  }
  index_channels(s);
  return s;
}

}  // namespace

TEST_CASE("joint roles: names of each family, any case and prefix", "[motion][retarget][joint_names]") {
  const Skeleton a = test::cgspeed_rig();
  const JointRoles ra = find_joint_roles(a);
  CHECK(ra.family == "cgspeed/mixamo/motionbuilder");
  CHECK(a.names[static_cast<std::size_t>(ra[JointRole::pelvis])] == "Hips");
  CHECK(a.names[static_cast<std::size_t>(ra[JointRole::spine])] == "LowerBack");
  CHECK(a.names[static_cast<std::size_t>(ra[JointRole::chest])] == "Spine1");  // where the arms branch
  CHECK(a.names[static_cast<std::size_t>(ra[JointRole::neck])] == "Neck");
  CHECK(a.names[static_cast<std::size_t>(ra[JointRole::left_thigh])] == "LeftUpLeg");
  CHECK(a.names[static_cast<std::size_t>(ra[JointRole::right_toe])] == "RightToeBase");
  CHECK(a.names[static_cast<std::size_t>(ra[JointRole::left_shoulder])] == "LeftShoulder");
  CHECK(missing_joint_roles(ra).empty());

  const Skeleton b = test::daz_rig();
  const JointRoles rb = find_joint_roles(b);
  CHECK(rb.family == "daz");
  CHECK(b.names[static_cast<std::size_t>(rb[JointRole::pelvis])] == "hip");
  CHECK(b.names[static_cast<std::size_t>(rb[JointRole::spine])] == "abdomen");
  CHECK(b.names[static_cast<std::size_t>(rb[JointRole::left_upper_arm])] == "lShldr");
  CHECK(rb[JointRole::left_toe] == -1);
  CHECK(missing_joint_roles(rb).empty());

  // Namespaces (mixamorig:), a common prefix (Character1_) and upper case find the same joints.
  for (const std::string prefix : {"mixamorig:", "Beta:", "Character1_"}) {
    Skeleton p = a;
    for (std::string& n : p.names) n = prefix + n;
    const JointRoles rp = find_joint_roles(p);
    CHECK(rp.joints == ra.joints);
  }
  Skeleton upper = a;
  for (std::string& n : upper.names) std::transform(n.begin(), n.end(), n.begin(), ::toupper);
  CHECK(find_joint_roles(upper).joints == ra.joints);

  // The same name means different joints in different families: LeftShoulder is the clavicle in
  // cgspeed, the shoulder joint in the 3ds Max conversion (LeftCollar, LeftShoulder, LeftElbow).
  Skeleton max = a;
  const std::map<std::string, std::string> to_max = {
      {"LeftShoulder", "LeftCollar"}, {"LeftArm", "LeftShoulder"}, {"LeftForeArm", "LeftElbow"},
      {"LeftHand", "LeftWrist"},      {"RightShoulder", "RightCollar"}, {"RightArm", "RightShoulder"},
      {"RightForeArm", "RightElbow"}, {"RightHand", "RightWrist"}, {"LeftUpLeg", "LeftHip"},
      {"LeftLeg", "LeftKnee"},        {"LeftFoot", "LeftAnkle"},   {"LeftToeBase", "LeftToe"},
      {"RightUpLeg", "RightHip"},     {"RightLeg", "RightKnee"},   {"RightFoot", "RightAnkle"},
      {"RightToeBase", "RightToe"}};
  for (std::string& n : max.names)
    if (to_max.count(n)) n = to_max.at(n);
  const JointRoles rm = find_joint_roles(max);
  CHECK(rm.family == "cgspeed-3dsmax");
  CHECK(rm.joints == ra.joints);

  CHECK(normalize_joint_name("Left_Up-Leg.1 x") == "leftupleg1x");
  JointRole role{};
  CHECK(parse_joint_role("left_upper_arm", role));
  CHECK(role == JointRole::left_upper_arm);
  CHECK(mirror_role(JointRole::left_toe) == JointRole::right_toe);
  CHECK(mirror_role(JointRole::right_shoulder) == JointRole::left_shoulder);
  CHECK(mirror_role(JointRole::chest) == JointRole::chest);
}

TEST_CASE("joint roles: the two CMU ASF conventions are told apart by the rest pose", "[motion][retarget][joint_names]") {
  // Joints at bone ends (as examples/db/cmu_60_01.bvh): lhipjoint sits at the hip, lfemur at the knee.
  // Joints at bone starts: lfemur at the hip. Same names, different roles.
  auto asf = [](bool at_ends) {
    std::vector<test::JointSpec> specs = {{"root", "", {0, 0.5, 0}}, {"lowerback", "root", {0, 0.56, 0}},
                                          {"thorax", "lowerback", {0, 0.72, 0}}, {"head", "thorax", {0, 0.9, 0}}};
    // Depth-first: both arms (below the thorax), then both legs (below the root).
    for (int side = 0; side < 2; ++side) {
      const std::string s = side == 0 ? "l" : "r";
      const double x = side == 0 ? 1.0 : -1.0;
      std::string parent = "thorax";
      for (const auto& [name, p] : std::vector<std::pair<std::string, Eigen::Vector3d>>{
               {"clavicle", {0.16 * x, 0.8, 0}}, {"humerus", {0.32 * x, 0.8, 0}}, {"radius", {0.46 * x, 0.8, 0}}}) {
        specs.push_back({s + name, parent, p});
        parent = s + name;
      }
    }
    for (int side = 0; side < 2; ++side) {
      const std::string s = side == 0 ? "l" : "r";
      const double x = side == 0 ? 1.0 : -1.0;
      const std::vector<std::pair<std::string, Eigen::Vector3d>> leg = {
          {"hipjoint", {0.08 * x, 0.48, 0}}, {"femur", {0.09 * x, 0.27, 0}}, {"tibia", {0.09 * x, 0.05, 0}},
          {"foot", {0.09 * x, 0.0, 0.07}}};
      std::string parent = "root";
      if (!at_ends) specs.push_back({s + "hipjoint", parent, {0, 0.5, 0}}), parent = s + "hipjoint";
      for (std::size_t k = at_ends ? 0 : 1; k < leg.size(); ++k) {
        specs.push_back({s + leg[k].first, parent, leg[k - (at_ends ? 0 : 1)].second});
        parent = s + leg[k].first;
      }
    }
    return test::build_skeleton(specs, "XYZ", kIdentity, 1.0);
  };
  const Skeleton ends = asf(true);
  const JointRoles re = find_joint_roles(ends);
  CHECK(re.family == "cmu-asf-bone-ends");
  CHECK(ends.names[static_cast<std::size_t>(re[JointRole::left_thigh])] == "lhipjoint");
  CHECK(ends.names[static_cast<std::size_t>(re[JointRole::left_shin])] == "lfemur");
  const Skeleton starts = asf(false);
  const JointRoles rs = find_joint_roles(starts);
  CHECK(rs.family == "cmu-asf");
  CHECK(starts.names[static_cast<std::size_t>(rs[JointRole::left_thigh])] == "lfemur");
  CHECK(starts.names[static_cast<std::size_t>(rs[JointRole::left_shin])] == "ltibia");
}

TEST_CASE("retarget: bone directions match in world space across rest poses, up axes and units", "[motion][retarget]") {
  const Skeleton a = test::cgspeed_rig();
  const Skeleton b = test::daz_rig();
  const Motion clip = animate(a, 120, kIdentity, 34.0);
  const JointMapping ab = map_joints(a, b);
  REQUIRE(ab.maps());
  const RetargetResult r = retarget(clip, rest_clip(b), ab);
  CHECK(r.motion.frame_count() == clip.frame_count());
  CHECK(r.motion.frame_time_s == clip.frame_time_s);
  CHECK(r.motion.skeleton.names == b.names);
  CHECK(r.source_up == Axis::Y);
  CHECK(r.output_up == Axis::Z);
  CHECK(guess_world_up_axis(r.motion) == Axis::Z);  // the output stands in its rig's world

  const test::BoneAngles angles = bone_angles(clip, r, ab);
  CHECK(angles.chain_bones >= 14);
  CHECK(angles.chain_max_deg < 0.01);  // exact by construction (limbs, spine, neck)

  // A plain Euler copy is not a retarget: with the arms-down rest of rig B the arms point elsewhere.
  Motion copy = r.motion;
  copy.channels.setZero();
  const JointRoles ra = find_joint_roles(a), rb = find_joint_roles(b);
  for (JointRole role : {JointRole::left_upper_arm, JointRole::right_upper_arm}) {
    const auto from = rotation_columns(a, ra[role]);
    const auto to = rotation_columns(b, rb[role]);
    for (int f = 0; f < copy.frame_count(); ++f)
      for (int k = 0; k < 3; ++k) copy.channels(f, to[static_cast<std::size_t>(k)]) = clip.channels(f, from[static_cast<std::size_t>(k)]);
  }
  RetargetResult copied = r;
  copied.motion = copy;
  CHECK(bone_angles(clip, copied, ab).chain_max_deg > 20.0);
}

TEST_CASE("retarget: a source bone of no length takes the next bone's direction (no folded torso)", "[motion][retarget]") {
  // cgspeed's LowerBack sits at the Hips' place: the pelvis's bone up the torso has no length in the
  // source. Onto a Daz-like rig whose hip bones to the thighs point up and back (the source's point down
  // and forward), matching the thigh bones alone turns the output's pelvis over and folds the torso.
  const Skeleton a = test::cgspeed_rig(true);
  const Skeleton b = test::daz_rig(true);
  const Motion clip = animate(a, 120, kIdentity, 34.0);
  const JointMapping ab = map_joints(a, b);
  REQUIRE(ab.maps());
  REQUIRE(a.names[static_cast<std::size_t>(ab.source_roles[JointRole::spine])] == "LowerBack");
  const RetargetResult r = retarget(clip, rest_clip(b), ab);
  const test::BoneAngles angles = bone_angles(clip, r, ab);
  CHECK(angles.zero_length_source_bones == 4);  // hip -> abdomen, chest -> neck, chest -> both collars
  CHECK(angles.chain_bones >= 14);
  INFO("worst chain bone " << angles.worst_chain_bone);
  CHECK(angles.chain_max_deg < 5.0);
  // The torso stands: the chest above the hip, as the source's Spine1 above its Hips, on every frame.
  FkOptions o;
  o.include_end_sites = false;
  const PointMatrix po = forward_kinematics(r.motion, o);
  const PointMatrix ps = forward_kinematics(clip, o);
  const int hip = b.find_joint("hip"), chest = b.find_joint("chest");
  const int hips = a.find_joint("Hips"), spine1 = a.find_joint("Spine1");
  double lowest_out = 1.0, lowest_src = 1.0;
  for (int f = 0; f < clip.frame_count(); ++f) {
    const Eigen::Vector3d torso_out = test::point_of(po, f, chest) - test::point_of(po, f, hip);
    const Eigen::Vector3d torso_src = test::point_of(ps, f, spine1) - test::point_of(ps, f, hips);
    lowest_out = std::min(lowest_out, torso_out.normalized().z());  // rig B's world is Z-up
    lowest_src = std::min(lowest_src, torso_src.normalized().y());
  }
  CHECK(lowest_out > lowest_src - 0.1);
  CHECK(lowest_out > 0.5);

  // And back onto the zero-length rig: its degenerate bones are left out, the others exact.
  const JointMapping ba = map_joints(b, a);
  REQUIRE(ba.maps());
  const RetargetResult back = retarget(r.motion, clip, ba);
  CHECK(bone_angles(r.motion, back, ba).chain_max_deg < 5.0);
}

TEST_CASE("retarget: there and back matches the original joint positions", "[motion][retarget]") {
  const Skeleton a = test::cgspeed_rig();
  const Skeleton b = test::daz_rig();
  Motion clip = animate(a, 120, kIdentity, 34.0);
  const JointMapping ab = map_joints(a, b);
  const JointMapping ba = map_joints(b, a);
  // Motion of joints rig B has no counterpart for (LHipJoint, Spine, toes) cannot come back; with those
  // joints still, the trip is exact by construction.
  for (int j = 0; j < a.joint_count(); ++j) {
    const bool paired = std::any_of(ab.pairs.begin(), ab.pairs.end(), [&](const JointPair& p) { return p.source == j; });
    if (paired || j == 0) continue;
    for (int c : rotation_columns(a, j)) clip.channels.col(c).setZero();
  }
  RetargetOptions unpinned;  // the scaled root path, without the planted-foot steps
  unpinned.pin_feet = false;
  const RetargetResult there = retarget(clip, rest_clip(b), ab, unpinned);
  const RetargetResult back = retarget(there.motion, clip, ba, unpinned);
  CHECK(back.motion.frame_count() == clip.frame_count());
  CHECK(round_trip_error(clip, back, ba, test::representable_joints(a, ab, true), 0) < 1e-9);
  CHECK((back.motion.channels.col(0) - clip.channels.col(0)).cwiseAbs().maxCoeff() < 1e-9);  // root path
}

TEST_CASE("retarget: hip joints at the pelvis's place move the thighs through a rigid pelvis and back", "[motion][retarget]") {
  // cgspeed's LHipJoint / RHipJoint sit at the Hips' place, have no role and no partner on most rigs,
  // and rotate on their own (up to about 12 degrees in the shared 05_06): they move the thighs, which a
  // rig whose thighs hang rigidly from its pelvis can follow only with the pelvis. Keeping the pelvis's
  // bone up the torso exact (the frame rule) leaves the thighs' tilt out and the trip there and back
  // misses the thigh positions by more than 2 % of the height; the pelvis fitted to all its bones holds
  // them as well as a rigid pelvis can.
  const Skeleton a = test::cgspeed_rig(true);
  const Skeleton b = test::daz_rig(true);
  Motion clip = animate(a, 240, kIdentity, 34.0);
  const JointMapping ab = map_joints(a, b);
  const JointMapping ba = map_joints(b, a);
  REQUIRE(ab.maps());
  const int hips = a.find_joint("Hips");
  const std::vector<int> hip_joints = {a.find_joint("LHipJoint"), a.find_joint("RHipJoint")};
  for (int j = 1; j < a.joint_count(); ++j) {
    const bool paired = std::any_of(ab.pairs.begin(), ab.pairs.end(), [&](const JointPair& p) { return p.source == j; });
    const bool hip_joint = std::find(hip_joints.begin(), hip_joints.end(), j) != hip_joints.end();
    for (int c : rotation_columns(a, j)) {
      if (hip_joint) clip.channels.col(c) *= 12.0 / 35.0;  // as in 05_06; the other joints move up to 35 degrees
      else if (!paired) clip.channels.col(c).setZero();   // motion rig B cannot hold (Spine, toes)
    }
  }
  RetargetOptions unpinned;
  unpinned.pin_feet = false;
  const RetargetResult there = retarget(clip, rest_clip(b), ab, unpinned);
  const RetargetResult back = retarget(there.motion, clip, ba, unpinned);
  const double trip = round_trip_error(clip, back, ba, test::representable_joints(a, ab), 0);
  // The best any rigid pelvis can do: per frame, the rotation nearest (least squares) to carrying the rest
  // vectors Hips -> thighs onto the clip's; its worst thigh miss is a lower bound of the trip.
  FkOptions o;
  o.include_end_sites = false;
  o.relative_to_root = true;
  const PointMatrix ps = forward_kinematics(clip, o);
  const std::vector<Eigen::Vector3d> rest = rest_points(a);
  const double height = rest_height(a, guess_up_axis(a));
  const int thighs[2] = {a.find_joint("LeftUpLeg"), a.find_joint("RightUpLeg")};
  double bound = 0.0;
  for (int f = 0; f < clip.frame_count(); ++f) {
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    for (int t : thighs) h += (test::point_of(ps, f, t) - test::point_of(ps, f, hips)) * (rest[static_cast<std::size_t>(t)] - rest[static_cast<std::size_t>(hips)]).transpose();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
    const Eigen::Matrix3d best = svd.matrixU() * d * svd.matrixV().transpose();
    for (int t : thighs)
      bound = std::max(bound, (best * (rest[static_cast<std::size_t>(t)] - rest[static_cast<std::size_t>(hips)]) -
                               (test::point_of(ps, f, t) - test::point_of(ps, f, hips))).norm() / height);
  }
  INFO("trip " << 100.0 * trip << " % of height, best rigid pelvis " << 100.0 * bound << " %");
  CHECK(bound > 0.003);  // the hip joints do move the thighs off any rigid pelvis
  CHECK(trip < 0.02);
  // The pelvis also keeps its bone up the torso near the source's, so it misses the thighs by more than
  // the bound; kept on that bone exactly (no tilt at all), by over 5 times the bound.
  CHECK(trip < 5.0 * bound);
  const test::BoneAngles angles = bone_angles(clip, there, ab);
  INFO("worst chain bone " << angles.worst_chain_bone);
  CHECK(angles.chain_max_deg < 5.0);
}

TEST_CASE("role points: one motion on two rigs gives one body", "[motion][retarget][beats]") {
  // Rig A (cgspeed names, Y-up, T-pose) and rig B (Daz names, Z-up rest, arms down, other proportions,
  // fingers): the retargeted clip's role points equal the source's, so its beats are the source's.
  const Skeleton a = test::cgspeed_rig();
  const Skeleton b = test::daz_rig();
  const Motion clip = animate(a, 600, kIdentity, 34.0);
  const RetargetResult r = retarget(clip, rest_clip(b), map_joints(a, b));
  const PointMatrix pa = motion_beat_points(clip, BeatPoints::roles);
  const PointMatrix pb = motion_beat_points(r.motion, BeatPoints::roles);
  REQUIRE(pa.cols() == 3 * kRoleBeatPointCount);
  REQUIRE(pb.cols() == pa.cols());
  // Up to a fixed rotation (each rig's world up axis and heading frame): compare distances between
  // points, within 1 % of the height (the shoulder line follows each rig's own clavicles).
  double worst = 0.0;
  for (int f = 0; f < clip.frame_count(); ++f)
    for (int p = 0; p < kRoleBeatPointCount; ++p)
      for (int q = p + 1; q < kRoleBeatPointCount; ++q)
        worst = std::max(worst, std::abs((pa.row(f).segment<3>(3 * p) - pa.row(f).segment<3>(3 * q)).norm() -
                                         (pb.row(f).segment<3>(3 * p) - pb.row(f).segment<3>(3 * q)).norm()));
  CHECK(worst < 0.01);
  // Body heights: the thigh is 0.245 of the height on any rig, in any unit.
  CHECK((pa.row(0).segment<3>(3 * 3) - pa.row(0).segment<3>(3 * 2)).norm() == Approx(0.245));
  MotionBeatOptions by_roles;
  by_roles.points = BeatPoints::roles;
  const MotionBeats beats_a = detect_motion_beats(clip, by_roles);
  const MotionBeats beats_b = detect_motion_beats(r.motion, by_roles);
  REQUIRE(beats_a.beat_frames.size() >= 4);
  std::size_t near = 0;
  for (int fa : beats_a.beat_frames)
    near += std::any_of(beats_b.beat_frames.begin(), beats_b.beat_frames.end(), [&](int fb) { return std::abs(fa - fb) <= 1; });
  CHECK(static_cast<double>(near) >= 0.9 * static_cast<double>(beats_a.beat_frames.size()));
  CHECK(beats_a.energy_per_beat.size() + 1 == beats_a.beat_frames.size());
  // A rig without the roles (names no table knows) falls back to its joints.
  Motion unknown = clip;
  for (std::size_t j = 0; j < unknown.skeleton.names.size(); ++j) unknown.skeleton.names[j] = std::to_string(j).append("_unknown");
  CHECK(motion_beat_points(unknown, BeatPoints::roles) == joint_beat_points(unknown));
}

TEST_CASE("retarget: the root path is scaled by the ratio of hip heights", "[motion][retarget]") {
  const Skeleton a = test::cgspeed_rig();
  const Skeleton b = test::daz_rig();
  const Motion clip = animate(a, 60, kIdentity, 34.0);
  const JointMapping ab = map_joints(a, b);
  RetargetOptions unpinned;
  unpinned.pin_feet = false;
  const RetargetResult r = retarget(clip, rest_clip(b), ab, unpinned);
  // Hip heights by construction: the lowest rest points are the End Sites below the toes (rig A: half the
  // toe's offset, at -0.02) and below the feet (rig B: half the foot's offset, at -0.08).
  CHECK(rest_hip_height(a, ab.source_roles) == Approx(34.0 * (0.50 + 0.02)).epsilon(1e-9));
  CHECK(rest_hip_height(b, ab.output_roles) == Approx(1.7 * (0.53 + 0.08)).epsilon(1e-9));
  CHECK(r.root_scale == Approx(1.7 * 0.61 / (34.0 * 0.52)).epsilon(1e-9));
  FkOptions o;
  o.include_end_sites = false;
  const PointMatrix ps = forward_kinematics(clip, o);
  const PointMatrix po = forward_kinematics(r.motion, o);
  const Eigen::Matrix3d up = up_axis_rotation(Axis::Y, Axis::Z);
  for (int f : {0, 30, 59}) {
    const Eigen::Vector3d expected = r.root_scale * (up * test::point_of(ps, f, 0));
    CHECK((test::point_of(po, f, 0) - expected).norm() < 1e-9);
  }
}

TEST_CASE("retarget: unmapped output joints keep their rest pose", "[motion][retarget]") {
  const Skeleton a = test::cgspeed_rig();
  const Skeleton b = test::daz_rig();
  const RetargetResult r = retarget(animate(a, 30, kIdentity, 34.0), rest_clip(b), map_joints(a, b));
  for (const std::string name : {"lIndex1", "rIndex1"}) {
    const auto columns = rotation_columns(b, b.find_joint(name));
    for (int c : columns) CHECK(r.motion.channels.col(c).cwiseAbs().maxCoeff() == 0.0);
  }
  // And the mapped ones do move.
  const auto hand = rotation_columns(b, b.find_joint("lForeArm"));
  CHECK(r.motion.channels.col(hand[0]).cwiseAbs().maxCoeff() > 0.01);
}

TEST_CASE("retarget: an added T-pose first frame is detected, not assumed", "[motion][retarget]") {
  const Skeleton a = test::cgspeed_rig();
  const Motion clip = animate(a, 90, kIdentity, 34.0);
  CHECK_FALSE(detect_added_tpose(clip));
  // The same clip with the rest pose (the rig's T-pose) put in front, at the origin.
  Motion with_tpose = clip;
  with_tpose.channels = FrameMatrix::Zero(clip.frame_count() + 1, clip.channels.cols());
  with_tpose.channels.bottomRows(clip.frame_count()) = clip.channels;
  CHECK(detect_added_tpose(with_tpose));
  const RetargetResult r = retarget(with_tpose, rest_clip(test::daz_rig()), map_joints(a, test::daz_rig()));
  CHECK(r.first_source_frame == 1);
  CHECK(r.motion.frame_count() == clip.frame_count());
  RetargetOptions keep;
  keep.drop_added_tpose = false;
  CHECK(retarget(with_tpose, rest_clip(test::daz_rig()), map_joints(a, test::daz_rig()), keep).motion.frame_count() ==
        with_tpose.frame_count());
  // A clip that starts at rest and moves away smoothly has no added T-pose.
  Motion smooth = clip;
  for (int f = 0; f < smooth.frame_count(); ++f)
    for (int c = 3; c < smooth.channels.cols(); ++c) smooth.channels(f, c) *= std::min(1.0, f / 30.0);
  CHECK_FALSE(detect_added_tpose(smooth));
}

TEST_CASE("retarget: a joint map pairs rigs whose names no table knows", "[motion][retarget][joint_map]") {
  const Skeleton a = test::cgspeed_rig();
  const Skeleton b = test::daz_rig();
  Skeleton anon = b;
  std::ostringstream map_text;
  map_text << "# source\toutput\n\n";
  const JointMapping reference = map_joints(a, b);
  for (int j = 0; j < anon.joint_count(); ++j) anon.names[static_cast<std::size_t>(j)] = "bone" + std::to_string(j);
  for (const JointPair& p : reference.pairs)
    map_text << a.names[static_cast<std::size_t>(p.source)] << "   bone" << p.output << "  # " << b.names[static_cast<std::size_t>(p.output)] << "\n";
  const JointMapping without = map_joints(a, anon);
  CHECK_FALSE(without.maps());
  CHECK(without.missing_in_output.size() == required_joint_roles().size());
  CHECK(without.missing_in_source.empty());
  const JointMap map = parse_joint_map(map_text.str(), "map.txt");
  CHECK(map.entries.size() == reference.pairs.size());
  CHECK(map.entries.front().line == 3);
  const JointMapping with = map_joints(a, anon, map);
  REQUIRE(with.pairs.size() == reference.pairs.size());
  for (std::size_t i = 0; i < with.pairs.size(); ++i) {
    CHECK(with.pairs[i].source == reference.pairs[i].source);
    CHECK(with.pairs[i].output == reference.pairs[i].output);
  }
  CHECK(with.maps());  // roles come from the source side
  const Motion clip = animate(a, 40, kIdentity, 34.0);
  const RetargetResult r1 = retarget(clip, rest_clip(b), reference);
  const RetargetResult r2 = retarget(clip, rest_clip(anon), with);
  CHECK((r1.motion.channels - r2.motion.channels).cwiseAbs().maxCoeff() < 1e-9);
}

TEST_CASE("retarget: bad joint maps name the file and line", "[motion][retarget][joint_map]") {
  const Skeleton a = test::cgspeed_rig();
  const Skeleton b = test::daz_rig();
  REQUIRE_THROWS_WITH(parse_joint_map("Hips hip\nLeftUpLeg lThigh extra\n", "m.txt"),
                      Contains("m.txt:2: expected SOURCE_JOINT OUTPUT_JOINT (two names), found 3 fields"));
  REQUIRE_THROWS_WITH(map_joints(a, b, parse_joint_map("Hips hip\n# c\nNoSuch lThigh\n", "m.txt")),
                      Contains("m.txt:3: source joint 'NoSuch' is not a joint of the source rig"));
  REQUIRE_THROWS_WITH(map_joints(a, b, parse_joint_map("Hips hips\n", "m.txt")),
                      Contains("m.txt:1: output joint 'hips' is not a joint of the output rig"));
  REQUIRE_THROWS_WITH(map_joints(a, b, parse_joint_map("LeftUpLeg\tlThigh\n\nLHipJoint\tlThigh\n", "m.txt")),
                      Contains("m.txt:3: output joint 'lThigh' is already mapped on line 1"));
  // The map overrides the tables: LHipJoint drives the thigh instead of LeftUpLeg.
  const JointMapping m = map_joints(a, b, parse_joint_map("LHipJoint lThigh\n", "m.txt"));
  const auto it = std::find_if(m.pairs.begin(), m.pairs.end(), [&](const JointPair& p) { return p.output == b.find_joint("lThigh"); });
  REQUIRE(it != m.pairs.end());
  CHECK(it->source == a.find_joint("LHipJoint"));
  CHECK(std::none_of(m.pairs.begin(), m.pairs.end(), [&](const JointPair& p) { return p.source == a.find_joint("LeftUpLeg"); }));
}

TEST_CASE("retarget: a rig without the required joints does not map", "[motion][retarget]") {
  const Skeleton chain = named({"Hips", "Chest"}, {-1, 0});
  const Skeleton a = test::cgspeed_rig();
  const JointMapping m = map_joints(a, chain);
  CHECK_FALSE(m.maps());
  CHECK(m.missing_in_source.empty());
  CHECK(std::find(m.missing_in_output.begin(), m.missing_in_output.end(), JointRole::left_thigh) != m.missing_in_output.end());
  REQUIRE_THROWS_WITH(retarget(animate(a, 10, kIdentity, 34.0), rest_clip(chain), m),
                      Contains("cannot retarget: the output rig lacks") && Contains("left_thigh"));
  // One-armed: everything but the right arm is there.
  Skeleton one_arm = test::daz_rig();
  for (std::string& n : one_arm.names)
    if (n[0] == 'r' && n != "rThigh" && n != "rShin" && n != "rFoot") n = "x" + n;
  const JointMapping m2 = map_joints(one_arm, a);
  CHECK(m2.missing_in_source == std::vector<JointRole>{JointRole::right_upper_arm, JointRole::right_forearm, JointRole::right_hand});
}

// ---- shared clips -------------------------------------------------------------------------------

namespace {

struct SharedClip {
  std::string name;
  std::string rig;  // one name per rig (joint count + family)
  Motion motion;
};

std::vector<SharedClip> load_shared(const std::filesystem::path& shared) {
  std::vector<SharedClip> clips;
  for (const char* dir : {"bvh", "bvh-salsa"})
    for (const auto& e : std::filesystem::directory_iterator(shared / "data" / dir))
      if (e.path().extension() == ".bvh") {
        Motion m = read_bvh(e.path());
        const JointRoles roles = find_joint_roles(m.skeleton);
        clips.push_back({e.path().stem().string(), std::to_string(m.skeleton.joint_count()) + " " + roles.family, std::move(m)});
      }
  std::sort(clips.begin(), clips.end(), [](const SharedClip& x, const SharedClip& y) { return x.name < y.name; });
  return clips;
}

// The first clip of each rig stands for the rig (its skeleton, its world up axis).
std::map<std::string, const SharedClip*> rigs_of(const std::vector<SharedClip>& clips) {
  std::map<std::string, const SharedClip*> rigs;
  for (const SharedClip& c : clips)
    if (!rigs.count(c.rig)) rigs[c.rig] = &c;
  return rigs;
}

}  // namespace

TEST_CASE("retarget on the shared clips: every rig maps, no T-pose is invented", "[motion][retarget][shared]") {
  CADENCE_REQUIRE_SHARED(shared);
  const std::vector<SharedClip> clips = load_shared(shared);
  REQUIRE(clips.size() >= 30);
  const auto rigs = rigs_of(clips);
  CHECK(rigs.size() == 8);
  for (const auto& [rig, clip] : rigs) {
    INFO(rig << " (" << clip->name << ")");
    const JointRoles roles = find_joint_roles(clip->motion.skeleton);
    CHECK_FALSE(roles.family.empty());
    CHECK(missing_joint_roles(roles).empty());
    for (JointRole r : {JointRole::left_foot, JointRole::right_foot, JointRole::head, JointRole::chest})
      CHECK(roles[r] >= 0);
  }
  for (const SharedClip& c : clips) {
    INFO(c.name);
    CHECK_FALSE(detect_added_tpose(c.motion));
  }
}

TEST_CASE("retarget on the shared clips: bone directions and round trips for every pair of rigs", "[motion][retarget][shared]") {
  CADENCE_REQUIRE_SHARED(shared);
  const std::vector<SharedClip> clips = load_shared(shared);
  const auto rigs = rigs_of(clips);
  double worst_chain = 0.0, worst_lateral = 0.0, worst_trip = 0.0, worst_all = 0.0;
  std::string worst_chain_at, worst_trip_at, worst_all_at;
  int retargets = 0, trips_over = 0;
  for (const SharedClip& c : clips) {
    for (const auto& [rig, target] : rigs) {
      if (rig == c.rig) continue;
      INFO(c.name << " -> " << rig);
      const JointMapping there = map_joints(c.motion.skeleton, target->motion.skeleton);
      REQUIRE(there.maps());
      const RetargetResult r = retarget(c.motion, target->motion, there);
      const test::BoneAngles angles = bone_angles(c.motion, r, there);
      CHECK(angles.chain_max_deg < 5.0);
      const JointMapping home = map_joints(r.motion.skeleton, c.motion.skeleton);
      const RetargetResult back = retarget(r.motion, c.motion, home);
      // Asserted on the joints the other rig can hold; the figure over every paired joint is printed.
      const double trip = round_trip_error(c.motion, back, home, test::representable_joints(c.motion.skeleton, there),
                                           r.first_source_frame);
      const double trip_all = round_trip_error(c.motion, back, home,
                                               test::representable_joints(c.motion.skeleton, there, true),
                                               r.first_source_frame);
      CHECK(trip < 0.02);
      trips_over += trip >= 0.02 ? 1 : 0;
      ++retargets;
      if (angles.chain_max_deg > worst_chain) worst_chain = angles.chain_max_deg, worst_chain_at = c.name + " -> " + rig;
      worst_lateral = std::max(worst_lateral, angles.lateral_max_deg);
      if (trip > worst_trip) worst_trip = trip, worst_trip_at = c.name + " -> " + rig + " -> back";
      if (trip_all > worst_all) worst_all = trip_all, worst_all_at = c.name + " -> " + rig + " -> back";
    }
  }
  WARN(retargets << " retargets: worst chain bone " << worst_chain << " deg (" << worst_chain_at
                 << "), worst branch-to-side bone " << worst_lateral << " deg; worst round trip "
                 << 100.0 * worst_trip << " % of height (" << worst_trip_at << "; " << trips_over
                 << " trips >= 2 %), over every paired joint "
                 << 100.0 * worst_all << " % (" << worst_all_at << ")");
}

namespace {

double beat_share(const MotionBeats& source, const MotionBeats& out, int first_source_frame) {
  if (source.beat_frames.empty()) return 1.0;
  std::size_t near = 0;
  for (int b : source.beat_frames) {
    const int shifted = b - first_source_frame;
    near += std::any_of(out.beat_frames.begin(), out.beat_frames.end(), [&](int o) { return std::abs(o - shifted) <= 1; });
  }
  return static_cast<double>(near) / static_cast<double>(source.beat_frames.size());
}

}  // namespace

TEST_CASE("retarget on the shared clips: motion beats stay within a frame", "[motion][retarget][shared]") {
  // Asserted: onto its own rig every clip keeps >= 90 % of its beats within +-1 frame, with the role
  // points (BeatPoints::roles, the same body whatever the rig) and with the joint points (the default,
  // every joint of the rig). Onto the other rigs the role points keep them on at least three times as
  // many retargets as the joint points, on the median retarget and on at least 90 % of the retargets;
  // the target (every retarget) is checked without failing, and the figures are printed
  // (docs/retargeting.md).
  CADENCE_REQUIRE_SHARED(shared);
  const std::vector<SharedClip> clips = load_shared(shared);
  const auto rigs = rigs_of(clips);
  MotionBeatOptions by_roles;
  by_roles.points = BeatPoints::roles;
  double worst_self = 1.0;
  std::size_t cross_ok = 0, cross_total = 0, joints_ok = 0;
  std::vector<double> cross_shares, joint_shares;
  std::string worst_at;
  std::ostringstream per_clip;  // the clips that miss on some rig: beats, misses, worst share and rig
  for (const SharedClip& c : clips) {
    const MotionBeats source = detect_motion_beats(c.motion, by_roles);
    int misses = 0;
    double clip_worst = 1.0;
    std::string clip_worst_rig, missed_on;
    const MotionBeats source_joints = detect_motion_beats(c.motion);
    for (const auto& [rig, target] : rigs) {
      INFO(c.name << " -> " << rig);
      const JointMapping there = map_joints(c.motion.skeleton, target->motion.skeleton);
      const RetargetResult r = retarget(c.motion, target->motion, there);
      const double share = beat_share(source, detect_motion_beats(r.motion, by_roles), r.first_source_frame);
      const double joint_share = beat_share(source_joints, detect_motion_beats(r.motion), r.first_source_frame);
      if (rig == c.rig) {
        CHECK(share >= 0.9);
        CHECK(joint_share >= 0.9);
        worst_self = std::min({worst_self, share, joint_share});
        continue;
      }
      CHECK_NOFAIL(share >= 0.9);
      cross_ok += share >= 0.9 ? 1 : 0;
      misses += share < 0.9 ? 1 : 0;
      if (share < 0.9) missed_on += (missed_on.empty() ? "" : ", ") + rig + " " + std::to_string(share).substr(0, 4);
      if (share < clip_worst) clip_worst = share, clip_worst_rig = rig;
      joints_ok += joint_share >= 0.9 ? 1 : 0;
      ++cross_total;
      if (cross_shares.empty() || share < *std::min_element(cross_shares.begin(), cross_shares.end()))
        worst_at = c.name + " -> " + rig;
      cross_shares.push_back(share);
      joint_shares.push_back(joint_share);
    }
    if (misses > 0)
      per_clip << "\n  " << c.name << " (" << c.rig << "): " << source.beat_frames.size() << " beats, " << misses
               << " of 7 rigs < 0.9, worst " << clip_worst << " (" << clip_worst_rig << "); " << missed_on;
  }
  REQUIRE(cross_total == 210);
  std::sort(cross_shares.begin(), cross_shares.end());
  std::sort(joint_shares.begin(), joint_shares.end());
  // The role points keep the source's beats on at least three times as many retargets, and on most.
  CHECK(cross_ok >= 3 * joints_ok);
  CHECK(cross_shares[cross_shares.size() / 2] >= 0.9);
  CHECK(static_cast<double>(cross_ok) >= 0.9 * static_cast<double>(cross_total));
  WARN("beats within +-1 frame: own rig worst " << worst_self << "; other rigs, role points: " << cross_ok << " of "
       << cross_total << " retargets >= 0.9, median share " << cross_shares[cross_shares.size() / 2] << ", worst "
       << cross_shares.front() << " (" << worst_at << "); joint points: " << joints_ok << " of " << cross_total
       << ", median " << joint_shares[joint_shares.size() / 2] << "; role points, per source clip:" << per_clip.str());
}
