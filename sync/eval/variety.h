// How varied a dance is: which source material it plays and how much of it it plays again.
// Definitions (docs/dance-synthesis.md, "Variety"); sync/synth/dance.h measures a rendered dance:
//   distinct_clips         clips that play at least one output frame;
//   top_clip_share         the largest share of the output frames played from one clip, [0, 1];
//   repeated_source_share  the share of output frames whose source frame was already played by an earlier
//                          segment of the same dance (same clip, source time inside the source span of
//                          an earlier segment, within tolerance_s), [0, 1]; a slowed-down segment that
//                          shows one source frame on two output frames does not repeat itself;
//   longest_repeat_s       the longest run of consecutive repeated output frames, times the frame time, s.
#pragma once

#include <vector>

namespace cadence::sync {

// What one output frame plays.
struct PlayedFrame {
  int segment = 0;          // plan segment index, non-decreasing along the output
  int clip = 0;             // source clip index, >= 0
  double source_time_s = 0.0;  // time in the clip, s
};

struct VarietyMetrics {
  int distinct_clips = 0;
  int top_clip = -1;                   // the clip with the largest share (-1 without frames)
  double top_clip_share = 0.0;
  double repeated_source_share = 0.0;
  double longest_repeat_s = 0.0;
};

// frames in output order; frame_time_s > 0; tolerance_s >= 0 (e.g. half the source frame time).
// Throws ParameterError for a bad frame time or tolerance, or segments that decrease.
VarietyMetrics measure_variety(const std::vector<PlayedFrame>& frames, double frame_time_s, double tolerance_s);

}  // namespace cadence::sync
