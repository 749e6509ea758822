#include "motion/retarget.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "core/error.h"
#include "motion/fk.h"
#include "motion/rotation.h"

namespace cadence::motion {

namespace {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

// ---- joint map file -------------------------------------------------------------------------------

std::string trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r");
  return std::string(s.substr(first, last - first + 1));
}

std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> fields;
  if (line.find('\t') != std::string::npos) {
    std::size_t start = 0;
    while (start <= line.size()) {
      const auto tab = line.find('\t', start);
      std::string field = trim(std::string_view(line).substr(start, tab == std::string::npos ? std::string::npos : tab - start));
      if (!field.empty()) fields.push_back(std::move(field));
      if (tab == std::string::npos) break;
      start = tab + 1;
    }
  } else {
    std::istringstream in(line);
    std::string field;
    while (in >> field) fields.push_back(field);
  }
  return fields;
}

// GCC 12 reports a false -Wrestrict inside std::string's operator+ as inlined into ParseError's message
// formatting here (GCC bug 105329); the one place that builds a ParseError in this file silences it.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wrestrict"
[[noreturn]] void fail_map(const std::string& path, std::size_t line, const std::string& message) {
  throw ParseError(path, line, message);
}
#pragma GCC diagnostic pop

// The output joint a map line names; throws ParseError "map:line: ..." when the output rig lacks it.
int map_output_joint(const JointMap& joint_map, const JointMapEntry& e, const Skeleton& output) {
  const int o = output.find_joint(e.output);
  if (o < 0) fail_map(joint_map.path, static_cast<std::size_t>(e.line), "output joint '" + e.output + "' is not a joint of the output rig");
  return o;
}

// ---- world pose of a frame ------------------------------------------------------------------------

struct JointChannels {
  EulerOrder order{};
  std::array<int, 3> rotation{};  // frame-row columns of the three rotation channels, -1 if absent
  std::array<int, 3> position{};  // X, Y, Z position columns, -1 if absent
};

std::vector<JointChannels> channel_table(const Skeleton& s) {
  std::vector<JointChannels> table(static_cast<std::size_t>(s.joint_count()));
  for (int j = 0; j < s.joint_count(); ++j) {
    table[static_cast<std::size_t>(j)] = {joint_euler_order(s, j), rotation_columns(s, j), position_columns(s, j)};
  }
  return table;
}

Mat3 local_rotation(const JointChannels& c, const double* row) {
  Vec3 angles = Vec3::Zero();
  for (int a = 0; a < 3; ++a)
    if (c.rotation[static_cast<std::size_t>(a)] >= 0) angles[a] = row[c.rotation[static_cast<std::size_t>(a)]];
  return euler_to_matrix(c.order, angles);
}

Vec3 local_translation(const Skeleton& s, const JointChannels& c, int joint, const double* row) {
  Vec3 t = s.offsets[static_cast<std::size_t>(joint)];
  for (int a = 0; a < 3; ++a)
    if (c.position[static_cast<std::size_t>(a)] >= 0) t[a] = row[c.position[static_cast<std::size_t>(a)]];
  return t;
}

// World rotation and position of every joint of one frame (motion/conventions.h).
void world_pose(const Skeleton& s, const std::vector<JointChannels>& table, const double* row,
                std::vector<Mat3>& out_rotation, std::vector<Vec3>& out_position) {
  const auto joints = static_cast<std::size_t>(s.joint_count());
  out_rotation.resize(joints);
  out_position.resize(joints);
  for (std::size_t j = 0; j < joints; ++j) {
    const Mat3 r = local_rotation(table[j], row);
    const Vec3 t = local_translation(s, table[j], static_cast<int>(j), row);
    const int p = s.parents[j];
    if (p < 0) {
      out_rotation[j] = r;
      out_position[j] = t;
    } else {
      const auto up = static_cast<std::size_t>(p);
      out_rotation[j] = out_rotation[up] * r;
      out_position[j] = out_position[up] + out_rotation[up] * t;
    }
  }
}

std::vector<Vec3> rest_joint_points(const Skeleton& s) {
  std::vector<Vec3> points = rest_points(s);
  points.resize(static_cast<std::size_t>(s.joint_count()));
  return points;
}

// ---- rotations from directions --------------------------------------------------------------------

// The smallest rotation turning unit vector a onto unit vector b.
Mat3 swing(const Vec3& a, const Vec3& b) {
  return Eigen::Quaterniond::FromTwoVectors(a, b).toRotationMatrix();
}

// Orthonormal frame whose first axis is `primary` and whose second lies in the plane of primary and
// `lateral` (columns x, y, z). Both vectors non-zero and not parallel.
Mat3 frame_of(const Vec3& primary, const Vec3& lateral) {
  const Vec3 x = primary.normalized();
  Vec3 z = x.cross(lateral);
  if (z.norm() < 1e-12) z = x.unitOrthogonal();
  z.normalize();
  Mat3 f;
  f.col(0) = x;
  f.col(1) = z.cross(x);
  f.col(2) = z;
  return f;
}

// The rotation nearest (Frobenius) to H = sum b a^T: maximizes sum b . (G a) (Kabsch / orthogonal
// Procrustes), with det = +1.
Mat3 nearest_rotation(const Mat3& h) {
  Eigen::JacobiSVD<Mat3> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 d = Mat3::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

// Weight of the carried rotation in the least-squares fit of a branch joint: small, so the bones decide
// wherever they determine the rotation, and the source joint's own rotation only fills in the rest.
constexpr double kPriorWeight = 0.05;

// Bones shorter than this fraction of the rig's rest height have no direction of their own.
constexpr double kMinBoneLength = 1e-4;

// Frame-rule joints fitted to their bones (fit_branch_rotation) keep the primary bone within this angle
// of the source's: the fit may tilt it only a little, well inside the 5 degrees the bones are held to.
constexpr double kPrimarySlackRad = 3.0 * std::numbers::pi / 180.0;

// ---- retargeting plan -----------------------------------------------------------------------------

enum class Rule { carried, single, frame, kabsch };

// A bone of (nearly) no rest length (cgspeed's LowerBack, Neck and LeftShoulder sit at their parent's
// place) has no direction of its own. Its direction is that of the bone to the next joint down the chain
// that lies elsewhere (bone_tip), with the joints between at rest: on the output side the rest direction
// in j's frame, on the source side the tip's rest offset turned by the source joint's world rotation
// (`source_carried`). Both rigs so treat a zero-length joint as part of its parent, which keeps the torso
// standing (the pelvis gets its bone up the torso) and a trip there and back exact.
struct Bone {
  int output_end = -1;              // the mapped output joint the bone runs to (its role names the bone)
  int source_end = -1;              // its source partner
  int output_tip = -1;              // the joints whose rest positions give the bones' directions:
  int source_tip = -1;              //   the ends, or the tips of zero-length bones (bone_tip)
  bool source_carried = false;      // the source bone has no length: its direction is carried (above)
  Vec3 rest_output = Vec3::Zero();  // output rest direction (unit); = the bone in j's local frame
  Vec3 rest_source = Vec3::Zero();  // source rest direction (unit)
  Vec3 source_offset = Vec3::Zero();  // source_carried: the tip's rest offset from the source joint
  bool source_rigid = true;         // no source joint lies between the source joint and the end
  bool own_body = true;             // those between are role-less and at the source joint's place
};

struct JointPlan {
  int output = -1;
  int source = -1;
  Rule rule = Rule::carried;
  std::vector<Bone> bones;
  int primary = -1, left = -1, right = -1;  // bones of the frame rule
  Mat3 align = Mat3::Identity();            // A_j: output rest frame -> source rest frame
  Mat3 output_frame = Mat3::Identity();     // frame rule: frame_of(output primary, output lateral)^T
  bool fitted = false;                      // frame rule: the source rotation fitted to all its bones
};

struct Plan {
  std::vector<JointPlan> joints;   // mapped output joints, increasing
  std::vector<int> plan_of;        // per output joint: index into joints, -1 unmapped
  Mat3 up = Mat3::Identity();      // M: source world -> output world
  double root_scale = 1.0;
  int output_pelvis = 0;
  int source_pelvis = 0;
};

std::optional<int> pair_with_role(const JointMapping& m, JointRole role) {
  for (std::size_t i = 0; i < m.pairs.size(); ++i)
    if (m.pairs[i].role && *m.pairs[i].role == role) return static_cast<int>(i);
  return std::nullopt;
}

// Whole-body alignment of the rest poses: output rest frame -> source rest frame, from the pelvis, the
// first of chest / neck / head / spine above it, and the two thighs; without them the rest up axes.
Mat3 body_alignment(const Skeleton& source, const Skeleton& output, const JointMapping& m,
                    const std::vector<Vec3>& src_rest, const std::vector<Vec3>& out_rest) {
  const auto pelvis = pair_with_role(m, JointRole::pelvis);
  std::optional<int> top;
  for (JointRole r : {JointRole::chest, JointRole::neck, JointRole::head, JointRole::spine})
    if (!top) top = pair_with_role(m, r);
  const auto left = pair_with_role(m, JointRole::left_thigh);
  const auto right = pair_with_role(m, JointRole::right_thigh);
  if (pelvis && top && left && right) {
    auto frame = [&](const std::vector<Vec3>& rest, bool is_source) {
      auto at = [&](int pair) {
        const JointPair& p = m.pairs[static_cast<std::size_t>(pair)];
        return rest[static_cast<std::size_t>(is_source ? p.source : p.output)];
      };
      return frame_of(at(*top) - at(*pelvis), at(*left) - at(*right));
    };
    return frame(src_rest, true) * frame(out_rest, false).transpose();
  }
  return swing(rest_up_direction(output), rest_up_direction(source));
}

// The nearest mapped descendants of output joint j (searching through unmapped joints).
std::vector<int> mapped_descendants(const Skeleton& output, const std::vector<int>& plan_of, int j) {
  std::vector<int> found;
  const int joints = output.joint_count();
  // Depth-first order: the subtree of j is the contiguous run after it of joints deeper than j.
  std::vector<int> depth(static_cast<std::size_t>(joints), 0);
  for (int k = 1; k < joints; ++k) depth[static_cast<std::size_t>(k)] = depth[static_cast<std::size_t>(output.parents[static_cast<std::size_t>(k)])] + 1;
  int k = j + 1;
  while (k < joints && depth[static_cast<std::size_t>(k)] > depth[static_cast<std::size_t>(j)]) {
    if (plan_of[static_cast<std::size_t>(k)] >= 0) {
      found.push_back(k);
      const int d = depth[static_cast<std::size_t>(k)];  // skip k's subtree
      ++k;
      while (k < joints && depth[static_cast<std::size_t>(k)] > d) ++k;
    } else {
      ++k;
    }
  }
  return found;
}


// The joint of `skeleton` whose rest position, seen from `start`, gives the direction of the bone
// start -> `end`: `end`, or for a bone shorter than `min_length` the first joint down the chain from
// `end` that lies farther - towards `toward` (a joint below `end`, e.g. the partner of the next mapped
// joint) when given, else through `end`'s only child. -1 when the chain ends or branches first.
int bone_tip(const Skeleton& skeleton, const std::vector<Vec3>& rest, int start, int end, int toward,
             double min_length) {
  auto below = [&](int joint, int ancestor) {
    for (int a = joint; a >= 0; a = skeleton.parents[static_cast<std::size_t>(a)])
      if (a == ancestor) return true;
    return false;
  };
  const bool guided = toward >= 0 && toward != end && below(toward, end);
  int tip = end;
  while ((rest[static_cast<std::size_t>(tip)] - rest[static_cast<std::size_t>(start)]).norm() < min_length) {
    int next = -1;
    if (guided) {
      if (tip == toward) return -1;
      next = toward;  // the child of tip on the path to `toward`
      while (skeleton.parents[static_cast<std::size_t>(next)] != tip) next = skeleton.parents[static_cast<std::size_t>(next)];
    } else {
      for (int k = tip + 1; k < skeleton.joint_count(); ++k)
        if (skeleton.parents[static_cast<std::size_t>(k)] == tip) {
          if (next >= 0) return -1;  // a branch: no single chain to follow
          next = k;
        }
      if (next < 0) return -1;
    }
    tip = next;
  }
  return tip;
}

Plan build_plan(const Motion& source, const Skeleton& output, Axis output_up, const JointMapping& m) {
  const Skeleton& src = source.skeleton;
  const std::vector<Vec3> src_rest = rest_joint_points(src);
  const std::vector<Vec3> out_rest = rest_joint_points(output);
  const double src_height = std::max(rest_height(src, guess_up_axis(src)), 1e-12);
  const double out_height = std::max(rest_height(output, guess_up_axis(output)), 1e-12);
  Plan plan;
  plan.plan_of.assign(static_cast<std::size_t>(output.joint_count()), -1);
  std::vector<int> source_of(static_cast<std::size_t>(output.joint_count()), -1);
  std::vector<std::optional<JointRole>> role_of(static_cast<std::size_t>(output.joint_count()));
  for (const JointPair& p : m.pairs) {
    plan.plan_of[static_cast<std::size_t>(p.output)] = static_cast<int>(plan.joints.size());
    source_of[static_cast<std::size_t>(p.output)] = p.source;
    role_of[static_cast<std::size_t>(p.output)] = p.role;
    JointPlan jp;
    jp.output = p.output;
    jp.source = p.source;
    plan.joints.push_back(jp);
  }
  plan.up = up_axis_rotation(guess_world_up_axis(source), output_up);
  const Mat3 body = body_alignment(src, output, m, src_rest, out_rest);

  for (JointPlan& jp : plan.joints) {
    for (int c : mapped_descendants(output, plan.plan_of, jp.output)) {
      Bone b;
      b.output_end = c;
      b.source_end = source_of[static_cast<std::size_t>(c)];
      // Zero-length bones take the direction of the next bone down the chain (see Bone).
      const std::vector<int> below = mapped_descendants(output, plan.plan_of, c);
      b.output_tip = bone_tip(output, out_rest, jp.output, c, below.empty() ? -1 : below.front(),
                              kMinBoneLength * out_height);
      b.source_tip = bone_tip(src, src_rest, jp.source, b.source_end,
                              below.empty() ? -1 : source_of[static_cast<std::size_t>(below.front())],
                              kMinBoneLength * src_height);
      if (b.output_tip < 0 || b.source_tip < 0) continue;  // no direction to match
      b.source_carried = b.source_tip != b.source_end;
      for (int k = src.parents[static_cast<std::size_t>(b.source_end)]; k >= 0 && k != jp.source; k = src.parents[static_cast<std::size_t>(k)]) {
        b.source_rigid = false;
        const bool has_role = std::find(m.source_roles.joints.begin(), m.source_roles.joints.end(), k) != m.source_roles.joints.end();
        const bool at_joint = (src_rest[static_cast<std::size_t>(k)] - src_rest[static_cast<std::size_t>(jp.source)]).norm() < kMinBoneLength * src_height;
        if (has_role || !at_joint) b.own_body = false;
      }
      const Vec3 to = out_rest[static_cast<std::size_t>(b.output_tip)] - out_rest[static_cast<std::size_t>(jp.output)];
      const Vec3 ts = src_rest[static_cast<std::size_t>(b.source_tip)] - src_rest[static_cast<std::size_t>(jp.source)];
      b.rest_output = to.normalized();
      b.rest_source = ts.normalized();
      b.source_offset = ts;
      jp.bones.push_back(b);
    }
    if (jp.bones.size() == 1) {
      jp.rule = Rule::single;
      const Bone& b = jp.bones.front();
      jp.align = swing(body * b.rest_output, b.rest_source) * body;
    } else if (jp.bones.size() >= 2) {
      // A left/right pair among the bones, and another bone: the frame rule.
      for (std::size_t a = 0; a < jp.bones.size() && jp.left < 0; ++a) {
        const auto ra = role_of[static_cast<std::size_t>(jp.bones[a].output_end)];
        if (!ra || mirror_role(*ra) == *ra) continue;
        for (std::size_t b = 0; b < jp.bones.size(); ++b) {
          const auto rb = role_of[static_cast<std::size_t>(jp.bones[b].output_end)];
          if (rb && *rb == mirror_role(*ra)) {
            const bool a_left = joint_role_name(*ra)[0] == 'l';
            jp.left = static_cast<int>(a_left ? a : b);
            jp.right = static_cast<int>(a_left ? b : a);
            break;
          }
        }
      }
      if (jp.left >= 0)
        for (std::size_t a = 0; a < jp.bones.size(); ++a)
          if (static_cast<int>(a) != jp.left && static_cast<int>(a) != jp.right) {
            jp.primary = static_cast<int>(a);
            break;
          }
      if (jp.primary >= 0) {
        jp.rule = Rule::frame;
        const Bone& p = jp.bones[static_cast<std::size_t>(jp.primary)];
        const Bone& l = jp.bones[static_cast<std::size_t>(jp.left)];
        const Bone& r = jp.bones[static_cast<std::size_t>(jp.right)];
        auto lateral = [&](const std::vector<Vec3>& rest, bool is_source) {
          return is_source ? Vec3(rest[static_cast<std::size_t>(l.source_tip)] - rest[static_cast<std::size_t>(r.source_tip)])
                           : Vec3(rest[static_cast<std::size_t>(l.output_tip)] - rest[static_cast<std::size_t>(r.output_tip)]);
        };
        jp.output_frame = frame_of(p.rest_output, lateral(out_rest, false)).transpose();
        jp.fitted = std::all_of(jp.bones.begin(), jp.bones.end(), [](const Bone& bone) { return bone.own_body; }) &&
                    !std::all_of(jp.bones.begin(), jp.bones.end(), [](const Bone& bone) { return bone.source_rigid; });
        jp.align = frame_of(p.rest_source, lateral(src_rest, true)) * jp.output_frame;
      } else {
        jp.rule = Rule::kabsch;
        Mat3 h = kPriorWeight * body;
        for (const Bone& b : jp.bones) h += b.rest_source * b.rest_output.transpose();
        jp.align = nearest_rotation(h);
      }
    }
  }
  // Joints without bones carry the alignment of their nearest mapped ancestor (else the body's).
  for (JointPlan& jp : plan.joints) {
    if (jp.rule != Rule::carried) continue;
    jp.align = body;
    for (int a = output.parents[static_cast<std::size_t>(jp.output)]; a >= 0; a = output.parents[static_cast<std::size_t>(a)])
      if (plan.plan_of[static_cast<std::size_t>(a)] >= 0) {
        jp.align = plan.joints[static_cast<std::size_t>(plan.plan_of[static_cast<std::size_t>(a)])].align;
        break;
      }
  }
  // The pelvis: the pair playing it, else the first mapped output joint.
  const auto pelvis = pair_with_role(m, JointRole::pelvis);
  const JointPair& pp = m.pairs[static_cast<std::size_t>(pelvis ? *pelvis : 0)];
  plan.output_pelvis = pp.output;
  plan.source_pelvis = pp.source;
  const double src_hip = rest_hip_height(src, m.source_roles);
  const double out_hip = rest_hip_height(output, m.output_roles);
  plan.root_scale = src_hip > 0.0 && out_hip > 0.0 ? out_hip / src_hip : out_height / src_height;
  return plan;
}

// The frame rule's source rotation where the source joint's body is not rigid: joints without a role at
// the source joint's place belong to it (as zero-length joints do, see Bone), and cgspeed's LHipJoint /
// RHipJoint, at the Hips' place, turn the thighs on their own, which a rig whose thighs hang from its
// pelvis can follow only with the pelvis. The least-squares rotation (Kabsch) of the source's rest bone
// directions onto their current ones (source rest world -> output world), turned back towards the
// primary bone's source direction where it leaves it by more than kPrimarySlackRad. Used only when every
// joint between the source joint and its bones' ends is such a joint (JointPlan::fitted): a joint with a
// role or elsewhere (a clavicle, a hip bone with a length) is a segment of its own, whose motion the
// frame rule leaves out of the joint's rotation.
template <typename SourceDir>
Mat3 fit_branch_rotation(const JointPlan& jp, const Vec3& primary, const SourceDir& source_dir) {
  Mat3 h = Mat3::Zero();
  for (const Bone& b : jp.bones) {
    const Vec3 d = source_dir(b);
    if (d.norm() > 1e-12) h += d.normalized() * b.rest_source.transpose();
  }
  Mat3 fit = nearest_rotation(h);
  const Vec3 fitted = fit * jp.bones[static_cast<std::size_t>(jp.primary)].rest_source;
  const Vec3 target = primary.normalized();
  const double off = std::acos(std::clamp(fitted.dot(target), -1.0, 1.0));
  const Vec3 axis = fitted.cross(target);
  if (off > kPrimarySlackRad && axis.norm() > 1e-12)
    fit = Eigen::AngleAxisd(off - kPrimarySlackRad, axis.normalized()).toRotationMatrix() * fit;
  return fit;
}

// World rotation of a mapped output joint at one frame (see the header's step 3).
Mat3 mapped_rotation(const JointPlan& jp, const Mat3& up, const std::vector<Mat3>& src_rotation,
                     const std::vector<Vec3>& src_position) {
  const Mat3 carried = up * src_rotation[static_cast<std::size_t>(jp.source)] * jp.align;
  const std::size_t js = static_cast<std::size_t>(jp.source);
  auto source_dir = [&](const Bone& b) {
    if (b.source_carried) return Vec3(up * (src_rotation[js] * b.source_offset));
    return Vec3(up * (src_position[static_cast<std::size_t>(b.source_tip)] - src_position[js]));
  };
  switch (jp.rule) {
    case Rule::carried:
      return carried;
    case Rule::single: {
      const Bone& b = jp.bones.front();
      const Vec3 d = source_dir(b);
      if (d.norm() < 1e-12) return carried;
      return swing(carried * b.rest_output, d.normalized()) * carried;
    }
    case Rule::frame: {
      const Bone& l = jp.bones[static_cast<std::size_t>(jp.left)];
      const Bone& r = jp.bones[static_cast<std::size_t>(jp.right)];
      const Vec3 primary = source_dir(jp.bones[static_cast<std::size_t>(jp.primary)]);
      const Vec3 lateral = source_dir(l) - source_dir(r);
      if (primary.norm() < 1e-12 || primary.cross(lateral).norm() < 1e-12) return carried;
      if (jp.fitted) return fit_branch_rotation(jp, primary, source_dir) * jp.align;
      return frame_of(primary, lateral) * jp.output_frame;
    }
    case Rule::kabsch: {
      Mat3 h = kPriorWeight * carried;
      for (const Bone& b : jp.bones) {
        const Vec3 d = source_dir(b);
        if (d.norm() > 1e-12) h += d.normalized() * b.rest_output.transpose();
      }
      return nearest_rotation(h);
    }
  }
  return carried;
}

// The angle equal to `angle` modulo 2 pi nearest to `previous`.
double unwrap(double angle, double previous) {
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  return angle + kTwoPi * std::round((previous - angle) / kTwoPi);
}

// A foot point of both rigs (ankle or toe pair) and, per output frame, how surely the source point is on
// the ground: 1 at its floor (its 2nd-percentile height over the clip), fading to 0 at
// kContactHeightFraction of the source's rest height above it.
struct FootContact {
  int source = -1;
  int output = -1;
  std::vector<double> weight;
};

constexpr double kContactHeightFraction = 0.03;
constexpr double kFloorPercentile = 0.02;

std::vector<FootContact> foot_contacts(const Motion& source, const std::vector<JointChannels>& table,
                                       const JointMapping& mapping, int first_frame, int frames) {
  std::vector<FootContact> contacts;
  for (const JointPair& p : mapping.pairs)
    if (p.role && (*p.role == JointRole::left_foot || *p.role == JointRole::right_foot ||
                   *p.role == JointRole::left_toe || *p.role == JointRole::right_toe))
      contacts.push_back({p.source, p.output, {}});
  if (contacts.empty() || frames == 0) return contacts;
  const int up = static_cast<int>(guess_world_up_axis(source));
  const double height = rest_height(source.skeleton, guess_up_axis(source.skeleton));
  std::vector<std::vector<double>> heights(contacts.size(), std::vector<double>(static_cast<std::size_t>(frames)));
  std::vector<Mat3> rotation;
  std::vector<Vec3> position;
  for (int f = 0; f < frames; ++f) {
    world_pose(source.skeleton, table, source.channels.row(f + first_frame).data(), rotation, position);
    for (std::size_t k = 0; k < contacts.size(); ++k)
      heights[k][static_cast<std::size_t>(f)] = position[static_cast<std::size_t>(contacts[k].source)][up];
  }
  for (std::size_t k = 0; k < contacts.size(); ++k) {
    std::vector<double> sorted = heights[k];
    const auto nth = static_cast<std::ptrdiff_t>(kFloorPercentile * static_cast<double>(sorted.size() - 1));
    std::nth_element(sorted.begin(), sorted.begin() + nth, sorted.end());
    const double floor = sorted[static_cast<std::size_t>(nth)];
    contacts[k].weight.resize(static_cast<std::size_t>(frames));
    for (int f = 0; f < frames; ++f) {
      const double above = (heights[k][static_cast<std::size_t>(f)] - floor) / (kContactHeightFraction * height);
      contacts[k].weight[static_cast<std::size_t>(f)] = height > 0.0 ? std::clamp(1.0 - above, 0.0, 1.0) : 0.0;
    }
  }
  return contacts;
}

std::string role_list(const std::vector<JointRole>& roles) {
  std::string out;
  for (JointRole r : roles) out += (out.empty() ? "" : ", ") + std::string(joint_role_name(r));
  return out;
}

// Joints without a role on either side that have the same normalized name in both rigs (Neck1, fingers,
// every joint of the same rig) are paired too, when their parents are paired with each other; so a clip
// retargeted onto its own rig comes back unchanged.
void add_same_name_pairs(const Skeleton& source, const Skeleton& output, JointMapping& m) {
  std::vector<int> source_of(static_cast<std::size_t>(output.joint_count()), -1);
  std::vector<bool> source_used(static_cast<std::size_t>(source.joint_count()), false);
  for (const JointPair& p : m.pairs) {
    source_of[static_cast<std::size_t>(p.output)] = p.source;
    source_used[static_cast<std::size_t>(p.source)] = true;
  }
  auto has_role = [](const JointRoles& roles, int joint) {
    return std::find(roles.joints.begin(), roles.joints.end(), joint) != roles.joints.end();
  };
  std::vector<std::string> source_names(static_cast<std::size_t>(source.joint_count()));
  for (int s = 0; s < source.joint_count(); ++s) source_names[static_cast<std::size_t>(s)] = normalize_joint_name(source.names[static_cast<std::size_t>(s)]);
  for (int o = 0; o < output.joint_count(); ++o) {
    if (source_of[static_cast<std::size_t>(o)] >= 0 || has_role(m.output_roles, o) || rotation_columns(output, o)[0] < 0) continue;
    const std::string name = normalize_joint_name(output.names[static_cast<std::size_t>(o)]);
    int s = 0;
    while (s < source.joint_count() && source_names[static_cast<std::size_t>(s)] != name) ++s;
    if (s == source.joint_count() || source_used[static_cast<std::size_t>(s)] || has_role(m.source_roles, s)) continue;
    const int parent = output.parents[static_cast<std::size_t>(o)];
    if (parent < 0 || source_of[static_cast<std::size_t>(parent)] != source.parents[static_cast<std::size_t>(s)]) continue;
    source_of[static_cast<std::size_t>(o)] = s;
    source_used[static_cast<std::size_t>(s)] = true;
    m.pairs.push_back({s, o, std::nullopt});
  }
  std::sort(m.pairs.begin(), m.pairs.end(), [](const JointPair& x, const JointPair& y) { return x.output < y.output; });
}

}  // namespace

JointMap parse_joint_map(std::string_view text, const std::string& name) {
  JointMap map;
  map.path = name;
  int line_number = 0;
  std::size_t start = 0;
  while (start < text.size()) {
    const auto end = text.find('\n', start);
    std::string line(text.substr(start, end == std::string_view::npos ? std::string_view::npos : end - start));
    start = end == std::string_view::npos ? text.size() : end + 1;
    ++line_number;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    const std::vector<std::string> fields = split_fields(line);
    if (fields.empty()) continue;
    if (fields.size() != 2)
      fail_map(name, static_cast<std::size_t>(line_number),
               "expected SOURCE_JOINT OUTPUT_JOINT (two names), found " + std::to_string(fields.size()) +
                           " fields");
    map.entries.push_back({fields[0], fields[1], line_number});
  }
  return map;
}

JointMap read_joint_map(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path.string() + ": cannot open the joint map");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw IoError(path.string() + ": cannot read the joint map");
  return parse_joint_map(text.str(), path.string());
}

void check_joint_map_outputs(const JointMap& joint_map, const Skeleton& output) {
  for (const JointMapEntry& e : joint_map.entries) map_output_joint(joint_map, e, output);
}

JointMapping map_joints(const Skeleton& source, const Skeleton& output, const JointMap& joint_map) {
  JointMapping m;
  m.source_roles = find_joint_roles(source);
  m.output_roles = find_joint_roles(output);
  auto rotates = [&](int joint) { return rotation_columns(output, joint)[0] >= 0; };
  auto output_role = [&](int joint) -> std::optional<JointRole> {
    for (int r = 0; r < kJointRoleCount; ++r)
      if (m.output_roles.joints[static_cast<std::size_t>(r)] == joint) return static_cast<JointRole>(r);
    return std::nullopt;
  };
  auto source_role = [&](int joint) -> std::optional<JointRole> {
    for (int r = 0; r < kJointRoleCount; ++r)
      if (m.source_roles.joints[static_cast<std::size_t>(r)] == joint) return static_cast<JointRole>(r);
    return std::nullopt;
  };
  std::vector<JointPair> pairs;
  for (int r = 0; r < kJointRoleCount; ++r) {
    const int s = m.source_roles.joints[static_cast<std::size_t>(r)];
    const int o = m.output_roles.joints[static_cast<std::size_t>(r)];
    if (s >= 0 && o >= 0 && rotates(o)) pairs.push_back({s, o, static_cast<JointRole>(r)});
  }
  // The map's pairs, checked, then replacing the automatic pairs they share a joint with.
  std::vector<JointPair> mapped;
  std::vector<int> line_of_output(static_cast<std::size_t>(output.joint_count()), 0);
  for (const JointMapEntry& e : joint_map.entries) {
    const int s = source.find_joint(e.source);
    if (s < 0) fail_map(joint_map.path, static_cast<std::size_t>(e.line), "source joint '" + e.source + "' is not a joint of the source rig");
    const int o = map_output_joint(joint_map, e, output);
    int& seen = line_of_output[static_cast<std::size_t>(o)];
    if (seen > 0)
      fail_map(joint_map.path, static_cast<std::size_t>(e.line),
               "output joint '" + e.output + "' is already mapped on line " + std::to_string(seen) +
                           ": two source joints cannot drive one output joint");
    seen = e.line;
    if (!rotates(o)) fail_map(joint_map.path, static_cast<std::size_t>(e.line), "output joint '" + e.output + "' has no rotation channels");
    auto role = output_role(o);
    if (!role) role = source_role(s);
    mapped.push_back({s, o, role});
  }
  for (const JointPair& p : pairs) {
    const bool shares = std::any_of(mapped.begin(), mapped.end(), [&](const JointPair& q) {
      return q.source == p.source || q.output == p.output;
    });
    if (!shares) mapped.push_back(p);
  }
  std::sort(mapped.begin(), mapped.end(), [](const JointPair& a, const JointPair& b) { return a.output < b.output; });
  m.pairs = std::move(mapped);
  add_same_name_pairs(source, output, m);

  auto covered = [&](JointRole role) {
    return std::any_of(m.pairs.begin(), m.pairs.end(), [&](const JointPair& p) {
      return p.role && (*p.role == role || (role == JointRole::spine && *p.role == JointRole::chest));
    });
  };
  // An uncovered role is missing in each rig that lacks it; when both rigs have it (the output joint
  // cannot rotate, or the map took one of the joints), the output is the one that cannot play it.
  for (JointRole role : required_joint_roles()) {
    if (covered(role)) continue;
    const bool in_source = role == JointRole::spine
                               ? (m.source_roles[JointRole::spine] >= 0 || m.source_roles[JointRole::chest] >= 0)
                               : m.source_roles[role] >= 0;
    if (!in_source) m.missing_in_source.push_back(role);
    const bool in_output = role == JointRole::spine
                               ? (m.output_roles[JointRole::spine] >= 0 || m.output_roles[JointRole::chest] >= 0)
                               : m.output_roles[role] >= 0;
    if (!in_output || in_source) m.missing_in_output.push_back(role);
  }
  return m;
}

bool detect_added_tpose(const Motion& motion) {
  const Skeleton& s = motion.skeleton;
  const int frames = motion.frame_count();
  if (frames < 3 || s.joint_count() < 2) return false;
  const double height = rest_height(s, guess_up_axis(s));
  if (!(height > 0.0)) return false;
  const std::vector<JointChannels> table = channel_table(s);
  std::vector<Mat3> rotation;
  std::vector<Vec3> position;
  // Frame 0 without the root's channels, against the rest pose.
  std::vector<double> row(motion.channels.row(0).data(), motion.channels.row(0).data() + motion.channels.cols());
  for (int c : table[0].rotation)
    if (c >= 0) row[static_cast<std::size_t>(c)] = 0.0;
  for (int a = 0; a < 3; ++a)
    if (table[0].position[static_cast<std::size_t>(a)] >= 0)
      row[static_cast<std::size_t>(table[0].position[static_cast<std::size_t>(a)])] = s.offsets[0][a];
  world_pose(s, table, row.data(), rotation, position);
  const std::vector<Vec3> rest = rest_joint_points(s);
  for (std::size_t j = 0; j < rest.size(); ++j)
    if ((position[j] - rest[j]).norm() > 0.03 * height) return false;
  // Root-relative jumps between consecutive frames.
  constexpr int kFollowing = 30;
  const int last = std::min(frames - 1, kFollowing + 1);
  std::vector<Vec3> previous;
  double first_jump = 0.0, later_jump = 0.0;
  for (int f = 0; f <= last; ++f) {
    world_pose(s, table, motion.channels.row(f).data(), rotation, position);
    for (std::size_t j = position.size(); j-- > 0;) position[j] -= position[0];
    if (f > 0) {
      double jump = 0.0;
      for (std::size_t j = 0; j < position.size(); ++j) jump = std::max(jump, (position[j] - previous[j]).norm());
      (f == 1 ? first_jump : later_jump) = std::max(f == 1 ? first_jump : later_jump, jump);
    }
    previous = position;
  }
  return first_jump > 0.05 * height && first_jump > 5.0 * later_jump;
}

Eigen::Matrix3d up_axis_rotation(Axis from, Axis to) {
  if (from == to) return Mat3::Identity();
  const Vec3 a = Vec3::Unit(static_cast<int>(from)), b = Vec3::Unit(static_cast<int>(to));
  return Eigen::AngleAxisd(std::numbers::pi / 2.0, a.cross(b).normalized()).toRotationMatrix();
}

double rest_hip_height(const Skeleton& skeleton, const JointRoles& roles) {
  if (skeleton.joint_count() == 0) return 0.0;
  const Vec3 up = rest_up_direction(skeleton);
  const std::vector<Vec3> points = rest_points(skeleton);
  double lowest = points.front().dot(up);
  for (const Vec3& p : points) lowest = std::min(lowest, p.dot(up));
  const int pelvis = roles[JointRole::pelvis] >= 0 ? roles[JointRole::pelvis] : 0;
  return points[static_cast<std::size_t>(pelvis)].dot(up) - lowest;
}

RetargetResult retarget(const Motion& source, const Motion& rig, const JointMapping& mapping,
                        const RetargetOptions& options) {
  if (!mapping.maps() || mapping.pairs.empty()) {
    std::string message = "cannot retarget:";
    if (!mapping.missing_in_source.empty()) message += " the source rig lacks " + role_list(mapping.missing_in_source) + ";";
    if (!mapping.missing_in_output.empty()) message += " the output rig lacks " + role_list(mapping.missing_in_output) + ";";
    if (mapping.pairs.empty()) message += " no joint pairs;";
    message.pop_back();
    throw Error(message);
  }
  const Skeleton& out = rig.skeleton;
  RetargetResult result;
  result.source_up = guess_world_up_axis(source);
  result.output_up = guess_world_up_axis(rig);
  const Plan plan = build_plan(source, out, result.output_up, mapping);
  result.root_scale = plan.root_scale;
  result.first_source_frame = options.drop_added_tpose && detect_added_tpose(source) ? 1 : 0;

  const int frames = std::max(0, source.frame_count() - result.first_source_frame);
  Motion& m = result.motion;
  m.skeleton = out;
  m.frame_time_s = source.frame_time_s;
  m.channels = FrameMatrix::Zero(frames, out.channel_count());

  const std::vector<JointChannels> src_table = channel_table(source.skeleton);
  const std::vector<JointChannels> out_table = channel_table(out);
  const auto out_joints = static_cast<std::size_t>(out.joint_count());
  std::vector<Mat3> src_rotation, out_rotation(out_joints);
  std::vector<Vec3> src_position, out_position(out_joints);
  const std::vector<FootContact> contacts = foot_contacts(source, src_table, mapping, result.first_source_frame, frames);
  const Vec3 output_up = Vec3::Unit(static_cast<int>(result.output_up));
  std::vector<Vec3> previous_source_foot(contacts.size()), previous_relative(contacts.size());
  Vec3 previous_scaled_pelvis = Vec3::Zero(), previous_pelvis = Vec3::Zero();
  for (int f = 0; f < frames; ++f) {
    world_pose(source.skeleton, src_table, source.channels.row(f + result.first_source_frame).data(), src_rotation,
               src_position);
    double* row = m.channels.row(f).data();
    for (std::size_t j = 0; j < out_joints; ++j) {
      const int parent = out.parents[j];
      const Mat3 parent_rotation = parent < 0 ? Mat3::Identity() : out_rotation[static_cast<std::size_t>(parent)];
      const int pj = plan.plan_of[j];
      const JointChannels& c = out_table[j];
      if (pj < 0 || c.rotation[0] < 0) {
        out_rotation[j] = parent_rotation;  // rest pose: identity local rotation
      } else {
        const Mat3 world = mapped_rotation(plan.joints[static_cast<std::size_t>(pj)], plan.up, src_rotation, src_position);
        Vec3 angles = matrix_to_euler(c.order, parent_rotation.transpose() * world);
        for (int a = 0; a < 3; ++a) {
          const int column = c.rotation[static_cast<std::size_t>(a)];
          if (column < 0) {
            angles[a] = 0.0;  // an absent channel cannot hold its part of the rotation
            continue;
          }
          row[column] = f > 0 ? unwrap(angles[a], m.channels(f - 1, column)) : angles[a];
        }
        // Children are computed from the rotation the channels actually hold.
        out_rotation[j] = parent_rotation * euler_to_matrix(c.order, angles);
      }
      const Vec3& t = out.offsets[j];
      out_position[j] = parent < 0 ? t : Vec3(out_position[static_cast<std::size_t>(parent)] + parent_rotation * t);
      for (int a = 0; a < 3; ++a)
        if (c.position[static_cast<std::size_t>(a)] >= 0) row[c.position[static_cast<std::size_t>(a)]] = t[a];
    }
    // Root translation: the output pelvis on the scaled source pelvis path; along the ground, while a
    // source foot is down, the step that keeps that output foot moving as the scaled source foot.
    const Vec3 scaled_pelvis = plan.root_scale * (plan.up * src_position[static_cast<std::size_t>(plan.source_pelvis)]);
    Vec3 target = scaled_pelvis;
    if (f > 0 && options.pin_feet) {
      Vec3 step = scaled_pelvis - previous_scaled_pelvis;
      double weight_sum = 0.0;
      Vec3 weighted = Vec3::Zero();
      for (std::size_t k = 0; k < contacts.size(); ++k) {
        const double w = std::min(contacts[k].weight[static_cast<std::size_t>(f)], contacts[k].weight[static_cast<std::size_t>(f - 1)]);
        const Vec3 source_foot = plan.root_scale * (plan.up * src_position[static_cast<std::size_t>(contacts[k].source)]);
        const Vec3 relative = out_position[static_cast<std::size_t>(contacts[k].output)] - out_position[static_cast<std::size_t>(plan.output_pelvis)];
        if (w > 0.0) {
          weighted += w * ((source_foot - previous_source_foot[k]) - (relative - previous_relative[k]));
          weight_sum += w;
        }
        previous_source_foot[k] = source_foot;
        previous_relative[k] = relative;
      }
      if (weight_sum > 0.0) {
        const double alpha = std::min(1.0, weight_sum);
        step = alpha * (weighted / weight_sum) + (1.0 - alpha) * step;
      }
      const Vec3 ground = previous_pelvis + step;
      target = ground - ground.dot(output_up) * output_up + scaled_pelvis.dot(output_up) * output_up;
    } else {
      for (std::size_t k = 0; k < contacts.size(); ++k) {
        previous_source_foot[k] = plan.root_scale * (plan.up * src_position[static_cast<std::size_t>(contacts[k].source)]);
        previous_relative[k] = out_position[static_cast<std::size_t>(contacts[k].output)] - out_position[static_cast<std::size_t>(plan.output_pelvis)];
      }
    }
    previous_scaled_pelvis = scaled_pelvis;
    previous_pelvis = target;
    const Vec3 root = out.offsets[0] + (target - out_position[static_cast<std::size_t>(plan.output_pelvis)]);
    for (int a = 0; a < 3; ++a)
      if (out_table[0].position[static_cast<std::size_t>(a)] >= 0) row[out_table[0].position[static_cast<std::size_t>(a)]] = root[a];
  }
  return result;
}

}  // namespace cadence::motion
