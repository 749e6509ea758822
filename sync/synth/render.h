// Rendering a plan into one Motion: the stages synthesize_dance runs after planning (see dance.h for
// what they do). Private to cadence_synth and its tests; not installed.
#pragma once

#include <vector>

#include "motion/motion.h"
#include "sync/synth/dance.h"
#include "sync/synth/plan.h"

namespace cadence::sync {

// Renders a plan (see above). Throws ParameterError for bad options.
std::vector<RenderedSegment> render_segments(const std::vector<BeatClip>& clips, const DancePlan& plan,
                                             const MusicBeats& music, const PlanOptions& options);
motion::Motion render_dance(const ClipDatabase& database, const DancePlan& plan, const MusicBeats& music,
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

// Output frame time and frame count covering [0, music end]: ceil(duration / dt) + 1 frames.
double output_frame_time_s(const ClipDatabase& database, const DanceOptions& options);
int output_frame_count(const MusicBeats& music, double frame_time_s);

}  // namespace cadence::sync
