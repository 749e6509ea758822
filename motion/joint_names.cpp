#include "motion/joint_names.h"

#include <algorithm>
#include <cctype>
#include <map>
#include <utility>

namespace cadence::motion {

namespace {

constexpr std::array<const char*, kJointRoleCount> kRoleNames = {
    "pelvis",         "spine",          "chest",           "neck",          "head",
    "left_shoulder",  "left_upper_arm", "left_forearm",    "left_hand",     "right_shoulder",
    "right_upper_arm", "right_forearm", "right_hand",      "left_thigh",    "left_shin",
    "left_foot",      "left_toe",       "right_thigh",     "right_shin",    "right_foot",
    "right_toe"};

using R = JointRole;

struct NameEntry {
  std::string name;  // normalized (normalize_joint_name)
  JointRole role;
};

struct NameFamily {
  const char* family;
  std::vector<NameEntry> entries;
};

// A left-side entry; the right side's name replaces the left marker (`left` or `l`) with the right one.
struct SidedEntry {
  const char* left_marker;
  const char* right_marker;
  const char* stem;
  JointRole left_role;
};

// Only limbs, head and pelvis are named: the torso's inner joints are found from the structure.
NameFamily make_family(const char* family, std::vector<NameEntry> central, const std::vector<SidedEntry>& sided) {
  NameFamily f{family, std::move(central)};
  for (const SidedEntry& s : sided) {
    f.entries.push_back({std::string(s.left_marker) + s.stem, s.left_role});
    f.entries.push_back({std::string(s.right_marker) + s.stem, mirror_role(s.left_role)});
  }
  return f;
}

const std::vector<NameFamily>& name_families() {
  static const std::vector<NameFamily> families = [] {
    std::vector<NameFamily> f;
    f.reserve(7);
    // cgspeed "MotionBuilder-friendly" CMU conversion (Hips, LHipJoint, LeftUpLeg ...), Mixamo
    // (mixamorig:LeftUpLeg), MotionBuilder HumanIK (Character1_LeftUpLeg).
    f.push_back(make_family("cgspeed/mixamo/motionbuilder", {{"hips", R::pelvis}, {"head", R::head}},
                            {{"left", "right", "shoulder", R::left_shoulder},
                             {"left", "right", "arm", R::left_upper_arm},
                             {"left", "right", "forearm", R::left_forearm},
                             {"left", "right", "hand", R::left_hand},
                             {"left", "right", "upleg", R::left_thigh},
                             {"left", "right", "leg", R::left_shin},
                             {"left", "right", "foot", R::left_foot},
                             {"left", "right", "toebase", R::left_toe}}));
    // cgspeed "3ds Max-friendly" conversion (LeftHip, LeftKnee, LeftCollar, LeftShoulder = shoulder joint).
    f.push_back(make_family("cgspeed-3dsmax", {{"hips", R::pelvis}, {"head", R::head}},
                            {{"left", "right", "collar", R::left_shoulder},
                             {"left", "right", "shoulder", R::left_upper_arm},
                             {"left", "right", "elbow", R::left_forearm},
                             {"left", "right", "wrist", R::left_hand},
                             {"left", "right", "hip", R::left_thigh},
                             {"left", "right", "knee", R::left_shin},
                             {"left", "right", "ankle", R::left_foot},
                             {"left", "right", "toe", R::left_toe}}));
    // CMU ASF bone names, each joint at the start of its bone (lfemur at the hip).
    f.push_back(make_family("cmu-asf", {{"root", R::pelvis}, {"head", R::head}},
                            {{"l", "r", "clavicle", R::left_shoulder},
                             {"l", "r", "humerus", R::left_upper_arm},
                             {"l", "r", "radius", R::left_forearm},
                             {"l", "r", "wrist", R::left_hand},
                             {"l", "r", "femur", R::left_thigh},
                             {"l", "r", "tibia", R::left_shin},
                             {"l", "r", "foot", R::left_foot},
                             {"l", "r", "toes", R::left_toe}}));
    // CMU ASF bone names, each joint at the END of its bone (lhipjoint at the hip, lfemur at the knee),
    // as in the direct ASF/AMC conversion examples/db/cmu_60_01.bvh.
    f.push_back(make_family("cmu-asf-bone-ends", {{"root", R::pelvis}, {"upperneck", R::head}},
                            {{"l", "r", "clavicle", R::left_upper_arm},
                             {"l", "r", "humerus", R::left_forearm},
                             {"l", "r", "radius", R::left_hand},
                             {"l", "r", "hipjoint", R::left_thigh},
                             {"l", "r", "femur", R::left_shin},
                             {"l", "r", "tibia", R::left_foot},
                             {"l", "r", "foot", R::left_toe}}));
    // Daz (cgspeed "Daz-friendly": hip, abdomen, lThigh; Genesis: pelvis, lShldrBend, lThighBend).
    f.push_back(make_family("daz", {{"hip", R::pelvis}, {"pelvis", R::pelvis}, {"head", R::head}},
                            {{"l", "r", "collar", R::left_shoulder},
                             {"l", "r", "shldr", R::left_upper_arm},
                             {"l", "r", "shldrbend", R::left_upper_arm},
                             {"l", "r", "forearm", R::left_forearm},
                             {"l", "r", "forearmbend", R::left_forearm},
                             {"l", "r", "hand", R::left_hand},
                             {"l", "r", "thigh", R::left_thigh},
                             {"l", "r", "thighbend", R::left_thigh},
                             {"l", "r", "shin", R::left_shin},
                             {"l", "r", "foot", R::left_foot},
                             {"l", "r", "toe", R::left_toe}}));
    // AMASS/SMPL refits with short names (root, lhip ... upperneck; SMPL-H L_Hip, L_Collar, L_Foot = toe).
    f.push_back(make_family("amass/smpl-short",
                            {{"root", R::pelvis}, {"pelvis", R::pelvis}, {"upperneck", R::head}, {"head", R::head}},
                            {{"l", "r", "clavicle", R::left_shoulder},
                             {"l", "r", "collar", R::left_shoulder},
                             {"l", "r", "shoulder", R::left_upper_arm},
                             {"l", "r", "elbow", R::left_forearm},
                             {"l", "r", "wrist", R::left_hand},
                             {"l", "r", "hip", R::left_thigh},
                             {"l", "r", "knee", R::left_shin},
                             {"l", "r", "ankle", R::left_foot},
                             {"l", "r", "toe", R::left_toe},
                             {"l", "r", "foot", R::left_toe}}));
    // SMPL 22-joint names (pelvis, left_hip, left_knee, left_ankle, left_foot = toe, left_collar).
    f.push_back(make_family("smpl", {{"pelvis", R::pelvis}, {"head", R::head}},
                            {{"left", "right", "collar", R::left_shoulder},
                             {"left", "right", "shoulder", R::left_upper_arm},
                             {"left", "right", "elbow", R::left_forearm},
                             {"left", "right", "wrist", R::left_hand},
                             {"left", "right", "hip", R::left_thigh},
                             {"left", "right", "knee", R::left_shin},
                             {"left", "right", "ankle", R::left_foot},
                             {"left", "right", "foot", R::left_toe}}));
    return f;
  }();
  return families;
}

// The prefix (up to and including the first `_` or space) that at least half of the joints share.
std::string common_prefix(const Skeleton& skeleton) {
  std::map<std::string, int> counts;
  for (const std::string& name : skeleton.names) {
    const auto cut = name.find_first_of("_ ");
    if (cut != std::string::npos && cut > 0) ++counts[name.substr(0, cut + 1)];
  }
  std::string best;
  int best_count = 0;
  for (const auto& [prefix, count] : counts)
    if (count > best_count) {
      best = prefix;
      best_count = count;
    }
  return best_count >= 2 && 2 * best_count >= skeleton.joint_count() ? best : std::string();
}

// Normalized lookup keys of a joint name, best first: as written, without its namespace, without the
// rig's common prefix.
std::vector<std::string> name_keys(const std::string& name, const std::string& prefix) {
  std::vector<std::string> keys{normalize_joint_name(name)};
  const auto colon = name.rfind(':');
  if (colon != std::string::npos) keys.push_back(normalize_joint_name(std::string_view(name).substr(colon + 1)));
  if (!prefix.empty() && name.size() > prefix.size() && name.compare(0, prefix.size(), prefix) == 0)
    keys.push_back(normalize_joint_name(std::string_view(name).substr(prefix.size())));
  return keys;
}

struct FamilyMatch {
  JointRoles roles;
  int found = 0;
  bool plausible_legs = false;
};

int lowest_common_ancestor(const Skeleton& s, int a, int b) {
  while (a != b) {
    if (a > b)
      a = s.parents[static_cast<std::size_t>(a)];
    else
      b = s.parents[static_cast<std::size_t>(b)];
    if (a < 0 || b < 0) return -1;
  }
  return a;
}

// The child of `ancestor` on the path down to `joint` (-1 if joint is not below ancestor).
int child_towards(const Skeleton& s, int ancestor, int joint) {
  while (joint >= 0 && s.parents[static_cast<std::size_t>(joint)] != ancestor) joint = s.parents[static_cast<std::size_t>(joint)];
  return joint;
}

}  // namespace

Eigen::Vector3d rest_up_direction(const Skeleton& skeleton) {
  const int axis = static_cast<int>(guess_up_axis(skeleton));
  const std::vector<int> part = torso_and_legs(skeleton);
  const std::vector<Eigen::Vector3d> points = rest_points(skeleton);
  double torso = 0.0, legs = 0.0;
  int torso_n = 0, legs_n = 0;
  for (std::size_t j = 0; j < part.size(); ++j) {
    if (part[j] > 0) {
      torso += points[j][axis];
      ++torso_n;
    } else if (part[j] < 0) {
      legs += points[j][axis];
      ++legs_n;
    }
  }
  const double sign = (torso_n > 0 && legs_n > 0 && torso / torso_n < legs / legs_n) ? -1.0 : 1.0;
  return sign * Eigen::Vector3d::Unit(axis);
}

namespace {

// Hip above knee above ankle along the rest up axis, the knee not within a quarter of the leg's height
// of either end, on every side whose three leg roles were found (and at least one side).
bool legs_plausible(const Skeleton& skeleton, const JointRoles& roles) {
  const std::vector<Eigen::Vector3d> points = rest_points(skeleton);
  const Eigen::Vector3d up = rest_up_direction(skeleton);
  int tested = 0;
  for (const auto& leg : {std::array<R, 3>{R::left_thigh, R::left_shin, R::left_foot},
                          std::array<R, 3>{R::right_thigh, R::right_shin, R::right_foot}}) {
    if (roles[leg[0]] < 0 || roles[leg[1]] < 0 || roles[leg[2]] < 0) continue;
    const double hip = points[static_cast<std::size_t>(roles[leg[0]])].dot(up);
    const double knee = points[static_cast<std::size_t>(roles[leg[1]])].dot(up);
    const double ankle = points[static_cast<std::size_t>(roles[leg[2]])].dot(up);
    const double length = hip - ankle;
    if (!(length > 0.0) || hip - knee < 0.25 * length || knee - ankle < 0.25 * length) return false;
    ++tested;
  }
  return tested > 0;
}

FamilyMatch match_family(const Skeleton& skeleton, const NameFamily& family, const std::string& prefix) {
  FamilyMatch match;
  match.roles.family = family.family;
  std::array<std::size_t, kJointRoleCount> rank;
  rank.fill(~std::size_t{0});
  for (int j = 0; j < skeleton.joint_count(); ++j) {
    const std::vector<std::string> keys = name_keys(skeleton.names[static_cast<std::size_t>(j)], prefix);
    for (std::size_t k = 0; k < keys.size(); ++k) {
      const auto it = std::find_if(family.entries.begin(), family.entries.end(),
                                   [&](const NameEntry& e) { return keys[k] == e.name; });
      if (it == family.entries.end()) continue;
      const auto r = static_cast<std::size_t>(it->role);
      if (k < rank[r]) {  // a better key; at equal keys the first joint in depth-first order stays
        match.roles.joints[r] = j;
        rank[r] = k;
      }
      break;
    }
  }
  for (int j : match.roles.joints)
    if (j >= 0) ++match.found;
  match.plausible_legs = legs_plausible(skeleton, match.roles);
  return match;
}

void add_structural_roles(const Skeleton& skeleton, JointRoles& roles) {
  auto role_of = [&](int joint) {
    return std::find(roles.joints.begin(), roles.joints.end(), joint) != roles.joints.end();
  };
  auto set = [&](R role, int joint) { roles.joints[static_cast<std::size_t>(role)] = joint; };
  if (roles[R::left_thigh] >= 0 && roles[R::right_thigh] >= 0) {
    const int pelvis = lowest_common_ancestor(skeleton, roles[R::left_thigh], roles[R::right_thigh]);
    if (pelvis >= 0) set(R::pelvis, pelvis);
  }
  // The chest: where the arms branch; with one arm only, the joint its clavicle (or upper arm) hangs from.
  const int left_arm = roles[R::left_upper_arm], right_arm = roles[R::right_upper_arm];
  int chest = -1;
  if (left_arm >= 0 && right_arm >= 0) {
    chest = lowest_common_ancestor(skeleton, left_arm, right_arm);
  } else if (left_arm >= 0 || right_arm >= 0) {
    const int shoulder = left_arm >= 0 ? roles[R::left_shoulder] : roles[R::right_shoulder];
    chest = skeleton.parents[static_cast<std::size_t>(shoulder >= 0 ? shoulder : std::max(left_arm, right_arm))];
  }
  if (chest >= 0 && chest != roles[R::pelvis] && !role_of(chest)) set(R::chest, chest);
  if (roles[R::pelvis] >= 0 && roles[R::chest] >= 0) {
    const int spine = child_towards(skeleton, roles[R::pelvis], roles[R::chest]);
    if (spine >= 0 && spine != roles[R::chest] && !role_of(spine)) set(R::spine, spine);
  }
  if (roles[R::chest] >= 0 && roles[R::head] >= 0) {
    const int neck = child_towards(skeleton, roles[R::chest], roles[R::head]);
    if (neck >= 0 && neck != roles[R::head] && !role_of(neck)) set(R::neck, neck);
  }
}

}  // namespace

const char* joint_role_name(JointRole role) { return kRoleNames[static_cast<std::size_t>(role)]; }

bool parse_joint_role(const std::string& name, JointRole& out_role) {
  for (std::size_t i = 0; i < kRoleNames.size(); ++i)
    if (name == kRoleNames[i]) {
      out_role = static_cast<JointRole>(i);
      return true;
    }
  return false;
}

JointRole mirror_role(JointRole role) {
  const int r = static_cast<int>(role);
  const int left_arm = static_cast<int>(R::left_shoulder), right_arm = static_cast<int>(R::right_shoulder);
  const int left_leg = static_cast<int>(R::left_thigh), right_leg = static_cast<int>(R::right_thigh);
  if (r >= left_arm && r < right_arm) return static_cast<JointRole>(r + 4);
  if (r >= right_arm && r < left_leg) return static_cast<JointRole>(r - 4);
  if (r >= left_leg && r < right_leg) return static_cast<JointRole>(r + 4);
  if (r >= right_leg) return static_cast<JointRole>(r - 4);
  return role;
}

std::string normalize_joint_name(std::string_view name) {
  std::string out;
  out.reserve(name.size());
  for (char c : name) {
    if (c == '_' || c == '-' || c == '.' || std::isspace(static_cast<unsigned char>(c))) continue;
    out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  }
  return out;
}

JointRoles find_joint_roles(const Skeleton& skeleton) {
  const std::string prefix = common_prefix(skeleton);
  // A failed leg-plausibility check costs as much as four roles: it tells the two CMU ASF conventions
  // apart, which find nearly the same names.
  constexpr int kPlausibleBonus = 4;
  FamilyMatch best;
  int best_score = 0;
  for (const NameFamily& family : name_families()) {
    FamilyMatch match = match_family(skeleton, family, prefix);
    const int score = match.found + (match.plausible_legs ? kPlausibleBonus : 0);
    if (match.found > 0 && score > best_score) {
      best = std::move(match);
      best_score = score;
    }
  }
  JointRoles roles = best.roles;
  if (best.found == 0) roles = JointRoles{};
  add_structural_roles(skeleton, roles);
  return roles;
}

const std::vector<JointRole>& required_joint_roles() {
  static const std::vector<JointRole> required = {
      R::pelvis,         R::spine,         R::left_thigh,    R::left_shin,      R::left_foot,
      R::right_thigh,    R::right_shin,    R::right_foot,    R::left_upper_arm, R::left_forearm,
      R::left_hand,      R::right_upper_arm, R::right_forearm, R::right_hand};
  return required;
}

std::vector<JointRole> missing_joint_roles(const JointRoles& roles) {
  std::vector<JointRole> missing;
  for (JointRole role : required_joint_roles()) {
    const bool found = role == R::spine ? (roles[R::spine] >= 0 || roles[R::chest] >= 0) : roles[role] >= 0;
    if (!found) missing.push_back(role);
  }
  return missing;
}

}  // namespace cadence::motion
