// The renderer's last stage: feet in contact in the played material held in world space with leg IK
// through every blend and time warp. Private to cadence_synth and its tests; not installed.
//
// A foot is in contact at an output frame when it is in contact (the clip's contacts from the index, or
// motion::detect_contacts on it: clip_contact_masks; the frame the segment plays rounded to the clip's
// nearest frame) in every segment the frame
// mixes with a weight > 0. During each such run of frames the ankle's goal starts where the output has
// it at the run's first frame and then moves as the played material moves it: by the mix's weighted
// per-frame displacement of the contributing segments' own (aligned, time-warped) ankles. So a foot
// standing still in the material stands still in the dance, the material's own in-contact motion (a
// heel roll, a pivot) is kept, and only the slide the mix and the junction alignment add is removed.
// In a blend where the foot stands in one of the two clips only, it is carried by that clip while the
// frame plays it (its weight is the larger): the goal moves by that segment's displacement alone,
// continuing the run of contact it belongs to (anchored at the run's first frame in contact in every
// mixed segment, else where the standing clip weighs most). A foot standing in the outgoing clip so
// stays put until the incoming clip dominates and is given back over the ease after; one landing in
// the incoming clip is carried from foot_ik_ease_s before that clip dominates (while it stands there),
// so it is set down where that clip stands by then.
// The goals are met by motion::pin_feet: two-bone IK of hip, knee and ankle (knee direction from the
// animation, no hyper-extension, the ankle's world orientation kept), the weight eased in over the
// run's first foot_ik_ease_s and out over the same time after it (motion::contact_weights), and the
// root moved along up where a goal lies beyond the leg's reach. Rigs without two legs that pass
// motion::check_leg are returned unchanged. Figures: docs/feet.md.
//
// A foot held across a junction whose two clips put it at different places: at the
// end of the held run the goal lies off where the incoming clip has the foot. When that ground-plane
// distance is at least 1 cm and the run does not last to the dance's end, the goal slides there at
// constant speed over the whole run (the longest contact time, so the slowest speed) when that speed is
// at most foot_slide_max_m_s; else the foot stays held and the difference is given back after the run,
// while the foot lifts ("release"). Each such foot and junction is recorded (JunctionFootMove).
#pragma once

#include <functional>
#include <vector>

#include "motion/leg_ik.h"
#include "motion/motion.h"
#include "sync/synth/dance.h"
#include "sync/synth/plan.h"
#include "sync/synth/render.h"
#include "sync/synth/time_warp.h"

namespace cadence::sync {

// Whether a clip's stored contacts (BeatClip::contacts, from the index) are those the dance would detect
// on it: not retargeted, measured along `up`, over its frames, with the same legs (ankle names, in
// order) and scale (metres_per_unit of the output rig within 1e-9). Then they are the source clip's own:
// a clip copied onto the output rig by name is played on the output rig's bone lengths, equal in scale;
// the glitch repair of its rotations (select_usable_clips) is not seen by them.
bool stored_contacts_apply(const BeatClip& clip, motion::Axis up, const std::vector<motion::LegChain>& legs,
                           double metres_per_unit);

// Per leg (legs' order), per frame of the clip: in contact. The stored contacts when they apply (from_index),
// else motion::detect_contacts on the clip's frames along `up` with `legs` and `metres_per_unit`.
struct ClipContactMasks {
  std::vector<std::vector<char>> masks;
  bool from_index = false;
};
ClipContactMasks clip_contact_masks(const BeatClip& clip, motion::Axis up, const std::vector<motion::LegChain>& legs,
                                    double metres_per_unit);

// The contact goals of the dance's feet (one FootGoals per leg, frames of `dance`), as above. tracks[i]
// are segment i's aligned poses from output frame first_frame[i] on. Empty when the rig has no two
// usable legs. Throws ParameterError for foot_ik_ease_s < 0 or foot_slide_max_m_s < 0.
struct DanceFootGoals {
  std::vector<motion::FootGoals> goals;
  std::vector<JunctionFootMove> moves;  // by transition, then leg
};
DanceFootGoals dance_foot_goals(const motion::Motion& dance, const ClipDatabase& database, const DancePlan& plan,
                                const std::vector<RenderedSegment>& segments, const RenderGrid& grid,
                                const std::vector<PoseTrack>& tracks, const std::vector<int>& first_frame,
                                const DanceOptions& options);

// `dance` with its feet held (pin_feet on dance_foot_goals) when options.foot_ik; else `dance` itself.
struct HeldFeet {
  motion::Motion motion;
  std::vector<JunctionFootMove> moves;
  std::vector<motion::FootGoals> goals;  // the goals pin_feet met (empty when the stage did nothing)
};
HeldFeet hold_feet_in_contact(motion::Motion dance, const ClipDatabase& database, const DancePlan& plan,
                              const std::vector<RenderedSegment>& segments, const RenderGrid& grid,
                              const std::vector<PoseTrack>& tracks, const std::vector<int>& first_frame,
                              const DanceOptions& options);

// The junction bound with the foot IK (DanceOptions::max_junction_acceleration_ratio): the planner's
// re-plans judge the junctions on the motion without the IK (RenderedDance::without_feet), so the IK does
// not take jumps out of the plan; then the IK's correction is bounded where it alone puts a junction over
// the bound. At each junction whose ratio (`ratios_of` the held motion, one per junction time) is above
// `bound`, the goals' weights are scaled by a factor around it (1 outside junction time +- (window_s +
// ramp_s); the factor within +- window_s; a smoothstep between) and the feet pinned again on
// without_feet: the factor halves while the junction stays above the bound (1/2, 1/4), then 0 (the motion
// there without the IK). `held` is pin_feet of without_feet on `goals`.
struct BoundedFeet {
  motion::Motion motion;
  std::vector<double> ratios;         // ratios_of(motion)
  std::vector<double> ik_factor;      // per junction: the factor its IK weights were scaled by (1: kept)
};
BoundedFeet bound_foot_correction(const motion::Motion& without_feet, motion::Motion held,
                                  const std::vector<motion::FootGoals>& goals, motion::Axis up,
                                  const std::vector<double>& junction_times_s, double window_s, double ramp_s, double bound,
                                  const std::function<std::vector<double>(const motion::Motion&)>& ratios_of);

}  // namespace cadence::sync
