// Foot contacts of a clip: the legs of a rig, its scale in metres, and per foot the frame intervals
// in which the foot stands on the ground.
//
// Legs are found geometrically (find_legs): the two lowest End Sites of the rest pose, each walked up
// to its ankle, knee and hip. Every threshold is in metres; a rig's file units are converted with the
// scale its leg length gives (metres_per_unit), so Y-up and Z-up rigs in inches, centimetres or
// metres are treated alike, and a small character is measured as a standard-sized one.
//
// Detection (after the height-and-speed contact detectors of the character-animation literature, e.g.
// Le Callennec & Boulic 2006, "Robust kinematic constraint detection for motion data", SCA; and the
// height/velocity foot labels of Holden, Saito & Komura 2016, "A deep learning framework for
// character motion synthesis and editing", SIGGRAPH, section 4): a foot point (ankle, toe) is down
// when it is near its planted height and slow. The planted height of a point is local, as mocap floors
// drift by centimetres over a take: its lowest height within +-floor_window_s, but never more than
// max_floor_drift_m above its floor, the point's floor_percentile-th percentile height over the clip,
// itself capped at max_planted_height_m above the clip's ground (the same percentile of the lowest foot
// point per frame); so a leg held up, however long, stays in the air. A foot enters contact when one of its points is below enter_height_m above its planted height
// and slower than enter_speed_m_s, and stays in contact while one point is below exit_height_m and
// slower than exit_speed_m_s (hysteresis: no flicker at the thresholds). Gaps of at most max_gap_s
// inside a contact are closed, then contacts shorter than min_contact_s are dropped. Speeds are 3-D,
// by central difference over speed_baseline_s (at least one frame each side). Parameters and
// figures: docs/feet.md.
#pragma once

#include <string>
#include <vector>

#include "motion/fk.h"
#include "motion/motion.h"
#include "motion/skeleton.h"

namespace cadence::motion {

// One leg of a rig: the joints an IK moves and the two points that touch the ground.
struct LegChain {
  int hip = -1;         // joint whose rotation swings the thigh (at the hip joint centre)
  int knee = -1;        // the hip's child on the leg
  int ankle = -1;       // the knee's child on the leg; also its point index (joints come first)
  int toe_point = -1;   // forward_kinematics point index: the ankle's child joint towards the tip (ball
                        // of the foot), or the End Site below the ankle when the rig has no toe joint
  std::string name;     // the ankle joint's name, for messages and reports
};

// The legs of a skeleton: for the lowest End Sites of the rest pose (only those in its lowest quarter,
// lowest first), the chain above each, whose ankle is the first joint on the way up reached by a long
// bone (at least kMinLegBoneFraction of the rest height: the shin), the knee the ankle's parent (reached
// by a long bone too: the thigh) and the hip the knee's parent. End Sites on an already found leg are
// skipped; at most two legs. Empty when the rig has no such chain.
std::vector<LegChain> find_legs(const Skeleton& skeleton);
constexpr double kMinLegBoneFraction = 0.16;

// Leg length: thigh + shin in the rest pose (|OFFSET| of knee and ankle), file units.
double leg_length(const Skeleton& skeleton, const LegChain& leg);

// Adult hip-to-ankle length (thigh 0.245 + shank 0.246 of a 1.70 m stature; Winter 2009,
// "Biomechanics and Motor Control of Human Movement", 4th ed., fig. 4.1), metres.
constexpr double kReferenceLegLength_m = 0.83;

// kReferenceLegLength_m / the mean leg_length of `legs`: metres per file unit. Throws ParameterError
// when legs is empty or a leg has zero length.
double metres_per_unit(const Skeleton& skeleton, const std::vector<LegChain>& legs);

struct ContactOptions {
  double enter_height_m = 0.03;      // enter contact below planted height + this, > 0
  double exit_height_m = 0.05;       // stay in contact below planted height + this, >= enter_height_m
  double enter_speed_m_s = 0.30;     // ... and slower than this, > 0
  double exit_speed_m_s = 0.50;      // stay while slower than this, >= enter_speed_m_s
  double speed_baseline_s = 1.0 / 30.0;  // central-difference baseline of the speed, s, >= 0
  double floor_percentile = 5.0;     // percentile of a point's heights taken as its floor, [0, 100]
  double max_planted_height_m = 0.15;  // a point's floor is capped at the ground + this, > 0
  double floor_window_s = 1.0;       // the planted height is the lowest within +- this, s, >= 0
  double max_floor_drift_m = 0.10;   // ... but at most the point's floor + this, >= 0
  double min_contact_s = 0.10;       // shorter contacts are dropped, >= 0
  double max_gap_s = 0.05;           // shorter breaks inside a contact are closed, >= 0
};

// Frames first_frame..last_frame (inclusive) of a clip.
struct ContactInterval {
  int first_frame = 0;
  int last_frame = 0;
  int frame_count() const { return last_frame - first_frame + 1; }
};

struct FootContacts {
  LegChain leg;
  std::vector<ContactInterval> contacts;  // increasing, disjoint, within the clip
};

struct ClipContacts {
  Axis up = Axis::Y;              // world up axis the heights were measured along
  double metres_per_unit = 0.0;   // the scale used
  double ground_height = 0.0;     // the clip's ground along `up`, file units
  int frame_count = 0;
  std::vector<FootContacts> feet; // one per leg, in find_legs order
};

// Throws ParameterError naming the first option out of range.
void validate(const ContactOptions& options);

// A clip's ground along `up` (file units): the floor_percentile-th percentile over its frames of the
// lowest of the legs' ankle and toe points (as in ClipContacts::ground_height). points as
// detect_contacts takes them; NaN without legs or frames.
double clip_ground_height(const PointMatrix& points, const std::vector<LegChain>& legs, Axis up,
                          double floor_percentile = ContactOptions{}.floor_percentile);

// Contacts of a clip: its legs (find_legs), up axis (guess_world_up_axis), scale (metres_per_unit) and
// world positions. A rig without legs gives no feet. The positions are those of the legs' chains alone
// (leg_chain_points), the same values as a full forward_kinematics gives them. Throws ParameterError for
// bad options.
ClipContacts detect_contacts(const Motion& motion, const ContactOptions& options = {});

// World positions of the joints from the root down to each leg's ankle and toe point (the toe End Site
// included when it is one) and nothing else: the motion on the skeleton of those joints (their order,
// offsets and channels kept; the toe End Sites only) through forward_kinematics, and the legs re-indexed
// onto its points. Per point the same arithmetic as forward_kinematics of the whole motion, so the same
// values, at the cost of the chains' joints only. Legs must index joints / End Sites of motion.skeleton.
struct LegChainPoints {
  PointMatrix points;              // frames x 3 * (chain joints + toe End Sites), file units
  std::vector<LegChain> legs;      // the legs with hip, knee, ankle and toe_point indexing `points`
};
LegChainPoints leg_chain_points(const Motion& motion, const std::vector<LegChain>& legs);

// The same from precomputed positions: points as forward_kinematics returns them with End Sites
// (frames x 3 * points, file units), frame_time_s > 0, metres_per_unit > 0, every leg's points inside
// the matrix. Throws ParameterError otherwise.
ClipContacts detect_contacts(const PointMatrix& points, double frame_time_s, const std::vector<LegChain>& legs,
                             Axis up, double metres_per_unit, const ContactOptions& options = {});

// Per frame 1 where the foot is in contact, 0 elsewhere (frame_count entries).
std::vector<char> contact_mask(const FootContacts& foot, int frame_count);

// The runs of non-zero entries of a per-frame mask, as intervals (the inverse of contact_mask).
std::vector<ContactInterval> contact_intervals(const std::vector<char>& mask);

}  // namespace cadence::motion
