// Choosing what to dance: dynamic programming (Viterbi) over the music's beats on a beat-level motion
// graph (Kim, Park & Shin, "Rhythmic-motion synthesis based on motion-beat analysis", ACM TOG 22(3),
// 2003, section 4; the intensity term after Shiratori, Nakazawa & Ikeuchi, "Dancing-to-music character
// animation", Computer Graphics Forum 25(3), 2006).
//
// States are (clip, motion beat). At music beat j the path sits on one state, meaning "this motion beat
// is played exactly at music beat j". From one knot to the next the path either continues in its clip
// (next motion beat: 1:1; the one after: 2:1, two motion beats per music beat; or the next motion beat
// two music beats later: 1:2), or first jumps, at the current music beat, to another state whose pose
// and velocity match (transition cost of segments.h, i.e. after aligning the root on the ground plane)
// and continues from there. Only the `jump_candidates` cheapest jump targets of each motion beat are
// kept, so the cost grows linearly with the music beats and with the states (O(beats * states * K)).
//
// Costs, summed along the path and minimized:
//   transition  transition_weight * cost of every jump (+ jump_penalty, which favours longer segments);
//   speed       speed_weight * |log r| per music beat interval, r = source interval / music interval (the
//               playback speed); r must lie in [1 / (1 + max_speed_change), 1 + max_speed_change], never
//               outside (default [0.8, 1.25]); consecutive steps of a segment must also admit a
//               common slope of the time map that keeps both pieces in the band, so the warp's
//               instantaneous speed stays inside it too (time_warp.h);
//   rhythm      skipped_beat_penalty per music beat a 1:2 step leaves without a motion beat, and
//               extra_beat_penalty per motion beat a 2:1 step puts between music beats. A skipped beat
//               is a certain miss (no motion beat is re-detected there), whereas the beat at a jump
//               usually keeps its accent, so by default a skipped beat costs as much as a jump into
//               recently used material with a transition cost of 0.1 body heights: the planner leaves
//               a beat empty only when no such jump keeps it;
//   clarity     unclear_beat_penalty * (1 - c) per music beat interval, c the detector's confidence in
//               the source clip's beats (BeatGraph::clip_confidence): an unsure beat is, in expectation,
//               that share of a certain miss (so unclear_beat_penalty = skipped_beat_penalty). Clips with
//               clear, regular beats are preferred; a low-confidence clip still plays where nothing else
//               fits the band;
//   intensity   intensity_weight * |q_music - q_motion| per music beat interval: quantiles (ranks in
//               [0, 1]) of the music's onset strength at the beat and of the motion energy of the source
//               interval, so loud beats get energetic motion whatever the units;
//   repetition  jumping back into the segment being played (or to its own next beats) is forbidden (no
//               segment twice in a row), segments shorter than min_segment_beats are not ended, and
//               jumping into a beat range used by one of the last `history_segments` segments of the path
//               costs reuse_penalty. These depend on the path, so they are evaluated on the surviving
//               path of each state (Viterbi with path-dependent penalties: exact when they are off).
//   ends        the first segment must be played back from its first knot to the music start, the last
//               one on to the music end: missing source time costs hold_weight per second.
// `seed` adds a deterministic relative jitter of up to `seed_jitter` to every transition cost, so other
// seeds give other, equally plausible dances; the same seed gives the same plan.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "sync/synth/segments.h"

namespace cadence::sync {

struct MusicBeats {
  std::vector<double> beat_times_s;  // strictly increasing, s
  std::vector<double> strength;      // onset strength per beat (any non-negative scale), same length, or
                                     // empty (no intensity term)
  double duration_s = 0.0;           // music length, >= last beat
};

struct PlanOptions {
  double max_speed_change = 0.25;   // speed ratio within [1 / (1 + x), 1 + x], x in (0, 1]
  bool allow_double = true;         // 2:1 (two motion beats per music beat)
  bool allow_half = true;           // 1:2 (one motion beat per two music beats)
  int jump_candidates = 12;         // K jump targets kept per motion beat, >= 1
  double transition_weight = 6.0;   // per unit of transition cost (body heights RMS)
  double jump_penalty = 0.15;       // per jump
  double speed_weight = 1.0;        // per unit of |log r| per beat interval
  double skipped_beat_penalty = 1.35;  // per music beat left without a motion beat (a 1:2 step): what
                                       // a jump into recent material with a 0.1 transition costs
                                       // (jump_penalty + reuse_penalty + transition_weight * 0.1)
  double extra_beat_penalty = 0.1;    // per motion beat played between music beats (a 2:1 step)
  double unclear_beat_penalty = 1.35;  // per music beat, times (1 - the source clip's beat confidence):
                                       // a beat the detector was unsure of is re-detected in the output
                                       // about as rarely, so it costs that share of a certain miss
                                       // (= skipped_beat_penalty)
  double intensity_weight = 0.3;    // per unit of quantile difference per beat interval
  double reuse_penalty = 0.6;       // per jump into recently used material
  int history_segments = 16;        // how far back reuse is checked, segments
  int min_segment_beats = 1;        // shortest segment, music beat intervals, >= 1
  double hold_weight = 2.0;         // per second of missing source time at the music's ends
  std::uint64_t seed = 0;
  double seed_jitter = 0.05;        // relative jitter of transition costs, [0, 1)
};

double min_speed_ratio(const PlanOptions& options);
double max_speed_ratio(const PlanOptions& options);

// The state graph: every (clip, motion beat) and its K best jump targets.
struct BeatGraph {
  struct Jump {
    int target = 0;     // state index
    double cost = 0.0;  // transition cost, body heights RMS
  };
  std::vector<int> clip;                   // per state
  std::vector<int> beat;                   // per state: motion beat index in its clip
  std::vector<double> time_s;              // per state: beat time in its clip, s
  std::vector<double> energy_quantile;     // per state: quantile of the energy of beat -> beat + 1 (the
                                           // last beat of a clip repeats the previous value)
  std::vector<double> clip_duration_s;     // per clip
  std::vector<double> clip_confidence;     // per clip: the detector's confidence in its beats, [0, 1]
                                           // (empty: 1 for every clip)
  std::vector<int> first_state;            // per clip, plus one past the end
  std::vector<std::vector<Jump>> jumps;    // per state, cheapest first
  int state_count() const { return static_cast<int>(clip.size()); }
};

// Builds the graph from the clips and their features (features[i] belongs to clips[i]). Jumps within a
// clip to beats closer than 2 beats are left out (they would not be jumps). Throws ParameterError for
// bad options or mismatched inputs.
BeatGraph build_beat_graph(const std::vector<BeatClip>& clips, const std::vector<BeatFeatures>& features,
                           const PlanOptions& options = {});

struct PlanSegment {
  int clip = 0;
  std::vector<int> music_beats;    // knots: music beat indices, increasing (first..last of the span)
  std::vector<int> source_beats;   // knots: motion beat indices in the clip, increasing, same length
  std::vector<double> speed_ratios;  // per knot interval: source interval / music interval
};

struct PlanTransition {
  int music_beat = 0;       // the junction beat
  int from_segment = 0;     // index into segments; the next one is to_segment = from_segment + 1
  double cost = 0.0;        // transition cost (body heights RMS)
  double weighted_cost = 0.0;  // what the planner paid: weight * cost + penalties
};

struct DancePlan {
  std::vector<PlanSegment> segments;
  std::vector<PlanTransition> transitions;
  double total_cost = 0.0;
  double min_speed_ratio = 0.0;  // the allowed band
  double max_speed_ratio = 0.0;
};

// Plans the dance. Throws Error ("too few usable motion beats ...") when no path satisfies the speed
// bound over all music beats, and ParameterError for bad options or fewer than 2 music beats.
DancePlan plan_dance(const BeatGraph& graph, const MusicBeats& music, const PlanOptions& options = {});

// The path cost of a plan under the Markov part of the costs (transition, speed, intensity, ends; no
// path-dependent penalties, no jitter): what plan_dance minimizes exactly when reuse_penalty == 0,
// min_segment_beats == 1 and seed_jitter == 0. For tests and reports.
double plan_cost(const BeatGraph& graph, const MusicBeats& music, const DancePlan& plan, const PlanOptions& options);

}  // namespace cadence::sync
