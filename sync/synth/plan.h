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
//   section intensity  section_intensity_weight * |t - q_motion| per music beat interval, t the target
//               of the section the interval starts in: the rank of the section's loudness (the mean
//               strength quantile of its beats) among the song's sections, scaled to [0, 1] (ties share
//               their mean rank), so the loudest section asks for the most energetic material and the
//               quietest for the calmest. The per-beat intensity term follows beats inside a section; this
//               one the sections' order, which the per-beat term leaves to chance when the sections differ
//               little in mean strength against the spread of strengths inside each. Off (no cost) with
//               fewer than 2 sections, no strengths, or sections of equal loudness. Depends on the music
//               beat and the step only, so the Viterbi stays exact;
//   repetition  jumping back into the segment being played (or to its own next beats) is forbidden (no
//               segment twice in a row), segments shorter than min_segment_beats are not ended, and
//               jumping into a beat range used by one of the last `history_segments` segments of the path
//               costs reuse_penalty. These depend on the path, so they are evaluated on the surviving
//               path of each state (Viterbi with path-dependent penalties: exact when they are off).
//   ends        the first segment must be played back from its first knot to the music start, the last
//               one on to the music end: missing source time costs hold_weight per second.
//   variety     per second of output (music) time of a step that plays source beats an earlier segment
//               of the path played: variety * seconds * the sum, over the earlier segments of the same
//               clip among the last history_segments, of the overlap share of the step's source beats
//               with that segment's, times variety_decay^(segments in between) - material played often
//               and recently costs most; plus variety * the seconds a clip plays beyond its budget,
//               clip_budget_share of the music's duration. Both scale with the material the database has
//               for the song (band_material): the weight is variety * min(1, source seconds in the speed
//               band / the music's duration), so a database that must replay material is not pushed onto
//               worse-aligned beats to avoid it, and the budget is at least 1 / (clips in band) of the
//               music, so two clips that fit may share the song. Path-dependent, evaluated on the
//               surviving path of each state as the repetition terms are (plan_variety_cost replays it).
//   structure   junction_weight per jump at a music beat that starts no bar, half of it at a bar start
//               inside a section, nothing at a section start (MusicBeats::bar_start_beats, sections):
//               junctions fall on bars and phrases, and a change of section is where the material changes
//               most cheaply. Depends on the music beat only, so the Viterbi stays exact.
// Repeated sections (repeat_sections): the song is planned once freely; then again with every section
// that repeats an earlier one (MusicSection::repeat_of) and that first occurrence both forced to the
// free plan's knots over the first occurrence's beat intervals from `slack` to its end (the same states,
// the same steps, so the same source frames, time-warped onto the repeat's own beats). The first `slack`
// beats of each are free, so the path can enter the copied knots and neighbouring copies never touch;
// slack is the smallest of 1, 2, 4, 8 beats that leaves a path. The copy ends before the first copied
// step whose speed ratio on the repeat's own beats leaves the band (or admits no common slope with the
// step before it), and a jump it copies is allowed even where the no-segment-twice rule would refuse
// it. The second search is exact (under the Markov costs) among the paths that dance those knots. When
// no slack leaves a path the free plan is kept (DancePlan::repeated_sections stays empty).
// `seed` adds a deterministic relative jitter of up to `seed_jitter` to every transition cost, so other
// seeds give other, equally plausible dances; the same seed gives the same plan.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "sync/synth/segments.h"

namespace cadence::sync {

// A section of the music over its beats (audio/structure.h's Section, by beat index).
struct MusicSection {
  int first_beat = 0;                // index of its first beat
  int beat_count = 0;                // beats inside it, >= 1
  int repeat_of = -1;                // index of the section it repeats (an earlier one), -1: none
};

struct MusicBeats {
  std::vector<double> beat_times_s;  // strictly increasing, s
  std::vector<double> strength;      // onset strength per beat (any non-negative scale), same length, or
                                     // empty (no intensity term)
  double duration_s = 0.0;           // music length, >= last beat
  std::vector<int> bar_start_beats;  // indices of the beats that start a bar, ascending; may be empty
  std::vector<MusicSection> sections;  // in order, disjoint; empty: no structure (no structure term)
};

// The default variety weight (see PlanOptions::variety), shared by the CLI's default.
inline constexpr double kDefaultVariety = 1.0;
// The default section intensity weight (PlanOptions::section_intensity_weight), shared by the CLI's default.
inline constexpr double kDefaultSectionIntensity = 1.2;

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
  double section_intensity_weight = kDefaultSectionIntensity;  // per unit of difference from the section's
                                    // energy target per beat interval (see "section intensity"), >= 0;
                                    // chosen on measurements: docs/dance-synthesis.md ("Intensity per section")
  double reuse_penalty = 0.6;       // per jump into recently used material
  int history_segments = 16;        // how far back reuse is checked, segments
  int min_segment_beats = 1;        // shortest segment, music beat intervals, >= 1
  double hold_weight = 2.0;         // per second of missing source time at the music's ends
  double variety = kDefaultVariety;  // per second of re-used material at full band material (0: alignment
                                    // only), >= 0; chosen on measurements: docs/dance-synthesis.md ("Variety")
  double variety_decay = 0.7;       // weight of a re-use per segment in between, [0, 1]
  double clip_budget_share = 0.4;   // share of the music one clip may fill before variety applies, (0, 1]
  double junction_weight = 0.0;     // per jump off a bar start (see "structure"), >= 0
  bool repeat_sections = false;     // a repeated section dances its first occurrence's knots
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

// Music beats first_beat .. first_beat + beats of a repeated section dance the knots of beats
// source_first_beat .. source_first_beat + beats (its first occurrence's).
struct PlanRepeat {
  int section = 0;            // index into MusicBeats::sections
  int first_beat = 0;
  int source_first_beat = 0;
  int beats = 0;              // beat intervals copied
  bool operator==(const PlanRepeat&) const = default;
};

// How much of the database fits the music's speed band, against the median music beat interval P: a
// motion-beat interval of d s fits when a 1:1 step (d / P) or a 2:1 step with either neighbour
// ((d + d') / P) over it has a speed ratio inside the band. Material only a 1:2 step fits does not count:
// a skipped beat costs what a jump into recently used material does, so it does not spare a replay at
// the alignment's price. A clip is in band when at least 2 of its intervals fit. The variety term's
// weight and budget follow from it (see "variety" above).
struct BandMaterial {
  int clips_in_band = 0;
  double source_s_in_band = 0.0;  // the fitting intervals' source seconds, summed over the clips
  double music_s = 0.0;           // the music's duration, s
  double variety_scale = 1.0;     // min(1, source_s_in_band / music_s); 1 for music of no duration
  double clip_budget_share = 0.0; // max(PlanOptions::clip_budget_share, 1 / clips_in_band), <= 1
};
BandMaterial band_material(const BeatGraph& graph, const MusicBeats& music, const PlanOptions& options);

struct DancePlan {
  std::vector<PlanSegment> segments;
  std::vector<PlanTransition> transitions;
  double total_cost = 0.0;
  double min_speed_ratio = 0.0;  // the allowed band
  double max_speed_ratio = 0.0;
  std::vector<PlanRepeat> repeated_sections;  // with repeat_sections: the repeats that dance their first
                                              // occurrence's knots
  BandMaterial band;                          // the material in band, and the variety weight it gave
  double variety_weight = 0.0;                // PlanOptions::variety * band.variety_scale, as planned
};

// Plans the dance. Throws Error ("too few usable motion beats ...") when no path satisfies the speed
// bound over all music beats, and ParameterError for bad options or fewer than 2 music beats.
DancePlan plan_dance(const BeatGraph& graph, const MusicBeats& music, const PlanOptions& options = {});

// The path cost of a plan under the Markov part of the costs (transition, speed, intensity, ends; no
// path-dependent penalties, no jitter; the structure term included): what plan_dance minimizes exactly when reuse_penalty == 0,
// variety == 0, min_segment_beats == 1 and seed_jitter == 0. For tests and reports.
double plan_cost(const BeatGraph& graph, const MusicBeats& music, const DancePlan& plan, const PlanOptions& options);

// How many of the plan's junctions (PlanTransition::music_beat) fall on a bar start and on a section start.
struct JunctionPlacement {
  int on_bar_starts = 0;
  int on_section_starts = 0;
};
JunctionPlacement junction_placement(const DancePlan& plan, const MusicBeats& music);

// Whether the played material follows the music's intensity. Quantiles as the intensity term uses them:
// the onset strength's over the music's beats, the motion energy's over the database's beat intervals.
struct IntensityFollowing {
  // Spearman rank correlation, over the plan's steps, of the music's strength quantile at the step's
  // end beat and the mean energy quantile of the source intervals it plays; NaN with fewer than 3 steps,
  // no strengths or no spread.
  double step_rank_correlation = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> section_strength;  // per MusicBeats section: mean strength quantile of its beats
  std::vector<double> section_energy;    // per section: mean energy quantile played over its beat intervals
                                         // (weighted by music beats; NaN where no step starts in it)
  std::vector<double> section_target;    // per section: the energy target of the section intensity term
                                         // (empty where the term is off: see "section intensity")
  // Pairs of sections of different mean strength, both with played material, and those of them whose
  // louder section played the more energetic material.
  int section_pairs = 0;
  int section_pairs_ordered = 0;
};
IntensityFollowing intensity_following(const BeatGraph& graph, const MusicBeats& music, const DancePlan& plan);

// The variety term of a plan (see above, with the band_material scaling), replayed segment by segment:
// what plan_dance adds to plan_cost when reuse_penalty == 0 and seed_jitter == 0. For tests and reports.
double plan_variety_cost(const BeatGraph& graph, const MusicBeats& music, const DancePlan& plan, const PlanOptions& options);

}  // namespace cadence::sync
