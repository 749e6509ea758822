// Rendering a plan into one Motion: the stages synthesize_dance runs after planning (see dance.h for
// what they do). Private to cadence_synth and its tests; not installed.
#pragma once

#include <vector>

#include "motion/leg_ik.h"
#include "motion/motion.h"
#include "sync/synth/blend.h"
#include "sync/synth/dance.h"
#include "sync/synth/plan.h"

namespace cadence::sync {

// Renders a plan (see above). Throws ParameterError for bad options.
std::vector<RenderedSegment> render_segments(const std::vector<BeatClip>& clips, const DancePlan& plan,
                                             const MusicBeats& music, const PlanOptions& options);
struct RenderedDance {
  motion::Motion motion;
  std::vector<JunctionFootMove> foot_moves;  // foot_ik.h
  motion::Motion without_feet;               // with the foot IK: the motion before it (else empty)
  std::vector<motion::FootGoals> foot_goals; // with the foot IK: its goals on without_feet (else empty)
};
RenderedDance render_dance(const ClipDatabase& database, const DancePlan& plan, const MusicBeats& music,
                           const std::vector<RenderedSegment>& segments, const std::vector<double>& blend_windows_s,
                           const DanceOptions& options);

// The blend window of each junction (one per transition), s: the longer of blend_window_s and
// blend_window_beats local motion-beat periods (the output time one source beat takes at the junction:
// the mean over the last step of the segment before and the first step of the one after; a 1:2 step's
// period is two music beats, a 2:1 step's half of one), but at most 0.9 of the shorter of the two
// segments' spans, so neighbouring windows never overlap. A window short against the motion's beat
// period bends the pose difference of the junction into the interval after the junction beat (the mix
// adds the pose difference times the weight's slope), which moves or erases the next accent; scaling it
// with the period keeps that bend as gentle, relative to the beat, at every tempo.
// Throws ParameterError for bad options.
std::vector<double> junction_blend_windows_s(const DancePlan& plan, const std::vector<RenderedSegment>& segments,
                                             const MusicBeats& music, const DanceOptions& options);

// What the stages of render_dance share: the output's frame grid and ground frame, and per segment the
// blend window of the junction at its start (0 for the first segment and past the last).
struct RenderGrid {
  double dt = 0.0;
  int frames = 0;
  GroundFrame ground;
  std::vector<double> window;  // segments + 1 values
};

// What output frame f mixes: segment b, with weight w, over segment a (a == b, w == 0: b alone). During
// the window after the junction at segment i's start, a = i - 1 and b = i; elsewhere both are the
// segment whose span holds the frame.
struct FrameMix {
  std::size_t a = 0;
  std::size_t b = 0;
  double w = 0.0;
};
std::vector<FrameMix> frame_mixes(const std::vector<RenderedSegment>& segments, const RenderGrid& grid);

// Output frame time and frame count covering [0, music end]: ceil(duration / dt) + 1 frames.
double output_frame_time_s(const ClipDatabase& database, const DanceOptions& options);
int output_frame_count(const MusicBeats& music, double frame_time_s);

}  // namespace cadence::sync
