// Foot-skating measures of the music-to-dance literature, as functions of world joint positions, so
// a written dance and its source clips are scored alike.
//
// Skating ratio (Li et al. 2024, "Lodge: A Coarse to Fine Diffusion Network for Long Dance Generation
// Guided by the Characteristic Dance Primitives", CVPR; its evaluation script
// calc_foot_skating_ratio): the ground is the first frame's toe height (the mean of the two toes when
// they differ by less than ground_tolerance_m, else the lower one); a foot is in contact in a frame
// when its ankle is within ankle_contact_m and its toe within toe_contact_m of that ground; a contact
// frame skates when the toe moves faster than toe_speed_m_s along the ground. The ratio of a foot is
// its skating frames over its contact frames (0 without contact frames); the clip's ratio is the mean
// over its feet. Departures from the script, on purpose: the ground-plane speed is the norm of the
// horizontal velocity (the script takes |mean of its two components|, which depends on the direction
// of travel), and only the toe's speed counts (the script also flags a fast ankle), as the definition
// the project is measured with states. Speeds are forward differences over speed_baseline_s (one
// frame at the script's 30 fps; at other rates the nearest whole number of frames, at least one), and
// only frames with a full baseline after them are counted.
//
// PFC, the physical foot contact score (Tseng, Castellon & Liu 2023, "EDGE: Editable Dance Generation
// From Music", CVPR; github.com/Stanford-TML/EDGE eval/eval_pfc.py at eed1ddf): per
// frame, the root's acceleration (its upward component clamped at >= 0, then the norm, divided by the
// clip's maximum) times, for each of the two feet, the smaller of the ankle's and the toe's
// ground-plane displacement per 1/30 s in metres, multiplied together; the mean over the frames, times
// 10^4. Low is better: a foot must be still whenever the body accelerates. Velocities and
// accelerations are differences over the nearest whole number of frames to 1/30 s, so every frame
// counts at 60 or 120 fps.
//
// Units: positions are in file units, converted to metres with metres_per_unit (motion/contacts.h).
// Parameters and figures: docs/feet.md.
#pragma once

#include <cstddef>
#include <limits>
#include <vector>

#include "motion/contacts.h"
#include "motion/fk.h"
#include "motion/skeleton.h"

namespace cadence::motion {

struct SkatingOptions {
  double ankle_contact_m = 0.08;     // contact: ankle height above the ground below this, > 0
  double toe_contact_m = 0.05;       // ... and toe height below this, > 0
  double toe_speed_m_s = 0.30;       // skating: toe ground-plane speed above this, > 0
  double ground_tolerance_m = 0.02;  // the two first-frame toes closer than this give their mean, >= 0
  double speed_baseline_s = 1.0 / 30.0;  // forward-difference baseline, s, >= 0 (at least one frame)
  double ground_height = std::numeric_limits<double>::quiet_NaN();  // the ground along up, file units;
                                                                    // NaN: the first frame's, as above
};

struct SkatingRatio {
  std::vector<std::size_t> contact_frames;  // per leg, in the order given
  std::vector<std::size_t> skating_frames;  // per leg
  double ratio = std::numeric_limits<double>::quiet_NaN();  // mean over legs; NaN without legs or frames
  double ground_height = std::numeric_limits<double>::quiet_NaN();  // along up, file units
  std::vector<std::vector<char>> frame_state;  // per leg, per frame: 0 no contact (or no full baseline
                                               // after it), 1 contact, 2 skating contact
};

// points: frames x (3 * points) world positions (forward_kinematics with End Sites), file units; legs'
// ankle and toe_point index into them. Throws ParameterError for frame_time_s <= 0, metres_per_unit
// <= 0, a point outside the matrix or options out of range.
SkatingRatio measure_skating_ratio(const PointMatrix& points, double frame_time_s, const std::vector<LegChain>& legs,
                                   Axis up, double metres_per_unit, const SkatingOptions& options = {});

// EDGE's PFC (see above) for a clip with exactly two legs; root_point indexes the root (usually 0).
// NaN when the clip is shorter than three baselines; 0 when the root never accelerates. Throws
// ParameterError for frame_time_s <= 0, metres_per_unit <= 0, legs.size() != 2 or a point outside the
// matrix.
double measure_pfc(const PointMatrix& points, double frame_time_s, int root_point, const std::vector<LegChain>& legs,
                   Axis up, double metres_per_unit);

}  // namespace cadence::motion
