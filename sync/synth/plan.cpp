#include "sync/synth/plan.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "core/error.h"

namespace cadence::sync {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Ranks of values scaled to [0, 1] (ties share the lowest rank); a single value gets 0.5.
std::vector<double> quantiles(const std::vector<double>& values) {
  std::vector<double> q(values.size(), 0.5);
  if (values.size() < 2) return q;
  std::vector<std::size_t> order(values.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return values[a] < values[b]; });
  const double scale = 1.0 / static_cast<double>(values.size() - 1);
  for (std::size_t r = 0; r < order.size(); ++r) {
    std::size_t first = r;
    while (first > 0 && values[order[first - 1]] == values[order[r]]) --first;
    q[order[r]] = static_cast<double>(first) * scale;
  }
  return q;
}

// Per section, the mean of the beats' strength quantiles (the section's loudness); beats outside the music
// are left out.
std::vector<double> section_strengths(const MusicBeats& music, const std::vector<double>& strength_q) {
  std::vector<double> out;
  for (const MusicSection& sec : music.sections) {
    double sum = 0.0;
    for (int b = sec.first_beat; b < sec.first_beat + sec.beat_count && b < static_cast<int>(strength_q.size()); ++b)
      sum += strength_q[static_cast<std::size_t>(b)];
    out.push_back(sum / std::max(1, sec.beat_count));
  }
  return out;
}

// The section intensity term's energy target per section: the section's rank of loudness among the
// song's sections in [0, 1], tied sections sharing their mean rank. Empty (the term is off) with fewer
// than 2 sections or when every section is as loud as the others.
std::vector<double> section_targets(const std::vector<double>& loudness) {
  if (loudness.size() < 2) return {};
  const auto [lo, hi] = std::minmax_element(loudness.begin(), loudness.end());
  if (!(*hi > *lo)) return {};
  std::vector<double> t;
  for (double l : loudness) {
    int below = 0, equal = 0;
    for (double m : loudness) {
      below += m < l ? 1 : 0;
      equal += m == l ? 1 : 0;
    }
    t.push_back((below + 0.5 * (equal - 1)) / static_cast<double>(loudness.size() - 1));
  }
  return t;
}

void validate(const PlanOptions& o) {
  auto fail = [](const std::string& what) { throw ParameterError("plan: " + what); };
  if (!(o.max_speed_change > 0.0 && o.max_speed_change <= 1.0))
    fail("max_speed_change=" + std::to_string(o.max_speed_change) + " must be in (0, 1]");
  if (o.jump_candidates < 1) fail("jump_candidates=" + std::to_string(o.jump_candidates) + " must be >= 1");
  if (o.min_segment_beats < 1) fail("min_segment_beats=" + std::to_string(o.min_segment_beats) + " must be >= 1");
  if (o.history_segments < 0) fail("history_segments must be >= 0");
  if (!(o.seed_jitter >= 0.0 && o.seed_jitter < 1.0)) fail("seed_jitter must be in [0, 1)");
  for (double w : {o.transition_weight, o.jump_penalty, o.speed_weight, o.intensity_weight, o.reuse_penalty, o.hold_weight,
                   o.skipped_beat_penalty, o.extra_beat_penalty, o.unclear_beat_penalty, o.variety, o.junction_weight,
                   o.section_intensity_weight})
    if (!(w >= 0.0) || !std::isfinite(w)) fail("cost weights must be finite and >= 0");
  if (!(o.variety_decay >= 0.0 && o.variety_decay <= 1.0))
    fail("variety_decay=" + std::to_string(o.variety_decay) + " must be in [0, 1]");
  if (!(o.clip_budget_share > 0.0 && o.clip_budget_share <= 1.0))
    fail("clip_budget_share=" + std::to_string(o.clip_budget_share) + " must be in (0, 1]");
}

// Overlap, in beats, of the source beat ranges [a0, a1] and [b0, b1] (beat intervals, not beats).
int beat_overlap(int a0, int a1, int b0, int b1) { return std::max(0, std::min(a1, b1) - std::max(a0, b0)); }

// One earlier segment of a path, as the variety term sees it.
struct PlayedSpan {
  int clip, first_beat, last_beat;
};

// The variety cost of a step of `seconds` output time over source beats [beat, beat + q] of `clip`,
// given the earlier segments of the path, newest first, and the seconds the clip played before it.
double variety_step_cost(const PlanOptions& o, int clip, int beat, int q, double seconds, double clip_seconds_before,
                         double budget_s, const std::vector<PlayedSpan>& earlier_newest_first) {
  double reuse = 0.0, weight = 1.0;
  for (std::size_t i = 0; i < earlier_newest_first.size() && static_cast<int>(i) < o.history_segments; ++i) {
    const PlayedSpan& p = earlier_newest_first[i];
    if (p.clip == clip) reuse += weight * beat_overlap(beat, beat + q, p.first_beat, p.last_beat) / static_cast<double>(q);
    weight *= o.variety_decay;
  }
  const double over = std::clamp(clip_seconds_before + seconds - budget_s, 0.0, seconds);
  return o.variety * (seconds * reuse + over);
}

// The Markov part of the costs, shared by the planner and plan_cost.
struct CostModel {
  const BeatGraph& graph;
  const MusicBeats& music;
  const PlanOptions& options;
  double lo, hi;
  std::vector<double> music_quantile;  // empty: no intensity term

  std::vector<double> junction_extra;  // per music beat: the structure term of a jump there; empty: none
  std::vector<double> energy_target;   // per music beat: its section's energy target (NaN outside every
                                       // section); empty: no section intensity term

  CostModel(const BeatGraph& g, const MusicBeats& m, const PlanOptions& o)
      : graph(g), music(m), options(o), lo(min_speed_ratio(o)), hi(max_speed_ratio(o)) {
    if (!m.strength.empty()) music_quantile = quantiles(m.strength);
    if (o.section_intensity_weight > 0.0 && !music_quantile.empty()) {
      const std::vector<double> targets = section_targets(section_strengths(m, music_quantile));
      if (!targets.empty()) {
        energy_target.assign(m.beat_times_s.size(), std::numeric_limits<double>::quiet_NaN());
        for (std::size_t i = 0; i < m.sections.size(); ++i)
          for (int b = m.sections[i].first_beat;
               b < m.sections[i].first_beat + m.sections[i].beat_count && b < static_cast<int>(energy_target.size()); ++b)
            energy_target[static_cast<std::size_t>(b)] = targets[i];
      }
    }
    if (o.junction_weight > 0.0 && (!m.bar_start_beats.empty() || !m.sections.empty())) {
      junction_extra.assign(m.beat_times_s.size(), o.junction_weight);
      for (int b : m.bar_start_beats)
        if (b >= 0 && static_cast<std::size_t>(b) < junction_extra.size())
          junction_extra[static_cast<std::size_t>(b)] = 0.5 * o.junction_weight;
      for (const MusicSection& sec : m.sections)
        if (sec.first_beat >= 0 && static_cast<std::size_t>(sec.first_beat) < junction_extra.size())
          junction_extra[static_cast<std::size_t>(sec.first_beat)] = 0.0;
    }
  }

  // The structure term of a jump at music beat j.
  double junction(int j) const { return junction_extra.empty() ? 0.0 : junction_extra[static_cast<std::size_t>(j)]; }

  // Continuing from state s at music beat j to state s + q at beat j + span; kInf if not allowed.
  double step(int s, int j, int q, int span) const {
    const int t = s + q;
    const int j2 = j + span;
    if (j2 >= static_cast<int>(music.beat_times_s.size())) return kInf;
    if (t >= graph.first_state[static_cast<std::size_t>(graph.clip[static_cast<std::size_t>(s)]) + 1]) return kInf;
    const double source = graph.time_s[static_cast<std::size_t>(t)] - graph.time_s[static_cast<std::size_t>(s)];
    const double target = music.beat_times_s[static_cast<std::size_t>(j2)] - music.beat_times_s[static_cast<std::size_t>(j)];
    const double r = source / target;
    if (!(r >= lo * (1.0 - 1e-12) && r <= hi * (1.0 + 1e-12))) return kInf;
    double cost = options.speed_weight * std::abs(std::log(r)) * span +
                  options.skipped_beat_penalty * (span - 1) + options.extra_beat_penalty * (q - 1);
    // Expected cost of a beat the output will not show: the source's beats are re-detected about as
    // reliably as the detector was confident in them.
    const std::size_t c = static_cast<std::size_t>(graph.clip[static_cast<std::size_t>(s)]);
    const double confidence = c < graph.clip_confidence.size() ? graph.clip_confidence[c] : 1.0;
    cost += options.unclear_beat_penalty * (1.0 - confidence) * span;
    if (!music_quantile.empty()) {
      double energy = 0.0;
      for (int i = 0; i < q; ++i) energy += graph.energy_quantile[static_cast<std::size_t>(s + i)];
      energy /= q;
      cost += options.intensity_weight * std::abs(music_quantile[static_cast<std::size_t>(j2)] - energy) * span;
      if (!energy_target.empty() && std::isfinite(energy_target[static_cast<std::size_t>(j)]))
        cost += options.section_intensity_weight * std::abs(energy_target[static_cast<std::size_t>(j)] - energy) * span;
    }
    return cost;
  }

  double ratio(int s, int j, int q, int span) const {
    return (graph.time_s[static_cast<std::size_t>(s + q)] - graph.time_s[static_cast<std::size_t>(s)]) /
           (music.beat_times_s[static_cast<std::size_t>(j + span)] - music.beat_times_s[static_cast<std::size_t>(j)]);
  }

  // Consecutive speeds a and b admit a common knot slope within [d - r, d + r], r = min(hi - d, d - lo),
  // for both (see time_warp.h); a is NaN at a segment start.
  bool compatible(double a, double b) const {
    if (!std::isfinite(a)) return true;
    const double ra = std::max(0.0, std::min(hi - a, a - lo)), rb = std::max(0.0, std::min(hi - b, b - lo));
    return std::max(a - ra, b - rb) <= std::min(a + ra, b + rb) + 1e-12;
  }

  double start(int s) const {
    const double needed = music.beat_times_s.front() * lo;
    return options.hold_weight * std::max(0.0, needed - graph.time_s[static_cast<std::size_t>(s)]);
  }

  double end(int s) const {
    const double needed = std::max(0.0, music.duration_s - music.beat_times_s.back()) * lo;
    const double available = graph.clip_duration_s[static_cast<std::size_t>(graph.clip[static_cast<std::size_t>(s)])] -
                             graph.time_s[static_cast<std::size_t>(s)];
    return options.hold_weight * std::max(0.0, needed - available);
  }
};

// A segment of a surviving path: played from first_beat of its clip, started at music beat first_music.
struct Node {
  int clip = 0;
  int first_beat = 0;
  int first_music = 0;
  int parent = -1;
  int parent_last_beat = -1;  // where the parent segment ended (its last motion beat)
  double clip_seconds_before = 0.0;  // music time the path played this clip before this segment (variety)
};

}  // namespace

double min_speed_ratio(const PlanOptions& options) { return 1.0 / (1.0 + options.max_speed_change); }
double max_speed_ratio(const PlanOptions& options) { return 1.0 + options.max_speed_change; }

BeatGraph build_beat_graph(const std::vector<BeatClip>& clips, const std::vector<BeatFeatures>& features,
                           const PlanOptions& options) {
  validate(options);
  if (clips.size() != features.size())
    throw ParameterError("plan: " + std::to_string(clips.size()) + " clips but " + std::to_string(features.size()) +
                         " feature sets");
  BeatGraph g;
  std::vector<double> energy;
  for (std::size_t c = 0; c < clips.size(); ++c) {
    const BeatClip& clip = clips[c];
    if (features[c].values.rows() != static_cast<Eigen::Index>(clip.beat_times_s.size()))
      throw ParameterError("plan: " + clip.name + ": features for " + std::to_string(features[c].values.rows()) +
                           " beats but the clip has " + std::to_string(clip.beat_times_s.size()));
    g.first_state.push_back(g.state_count());
    g.clip_duration_s.push_back(clip.motion.duration_s());
    g.clip_confidence.push_back(clip.beat_confidence);
    const std::size_t n = clip.beat_times_s.size();
    for (std::size_t b = 0; b < n; ++b) {
      g.clip.push_back(static_cast<int>(c));
      g.beat.push_back(static_cast<int>(b));
      g.time_s.push_back(clip.beat_times_s[b]);
      double e = 0.0;
      if (!clip.energy_per_beat.empty()) e = clip.energy_per_beat[std::min(b, clip.energy_per_beat.size() - 1)];
      energy.push_back(e);
    }
  }
  g.first_state.push_back(g.state_count());
  g.energy_quantile = quantiles(energy);

  // Stack all features so the pairwise distances are one matrix product: |a - b|^2 = |a|^2 + |b|^2 - 2 a.b
  const int states = g.state_count();
  g.jumps.resize(static_cast<std::size_t>(states));
  if (states == 0) return g;
  const Eigen::Index dims = features.front().values.cols();
  Eigen::MatrixXd all(states, dims);
  int points = features.front().points;
  for (std::size_t c = 0; c < clips.size(); ++c) {
    if (features[c].values.rows() == 0) continue;
    if (features[c].values.cols() != dims)
      throw ParameterError("plan: " + clips[c].name + ": features have another skeleton's size");
    all.middleRows(g.first_state[c], features[c].values.rows()) = features[c].values;
  }
  const Eigen::VectorXd norms = all.rowwise().squaredNorm();
  const std::size_t k = static_cast<std::size_t>(options.jump_candidates);
  constexpr Eigen::Index kBlock = 256;
  std::vector<BeatGraph::Jump> candidates;
  for (Eigen::Index start = 0; start < states; start += kBlock) {
    const Eigen::Index rows = std::min(kBlock, states - start);
    const Eigen::MatrixXd dots = all.middleRows(start, rows) * all.transpose();
    for (Eigen::Index r = 0; r < rows; ++r) {
      const int s = static_cast<int>(start + r);
      candidates.clear();
      for (int t = 0; t < states; ++t) {
        if (g.clip[static_cast<std::size_t>(t)] == g.clip[static_cast<std::size_t>(s)] &&
            std::abs(g.beat[static_cast<std::size_t>(t)] - g.beat[static_cast<std::size_t>(s)]) < 2)
          continue;
        const double d2 = std::max(0.0, norms[s] + norms[t] - 2.0 * dots(r, t));
        candidates.push_back({t, std::sqrt(d2 / points)});
      }
      const std::size_t keep = std::min(k, candidates.size());
      std::partial_sort(candidates.begin(), candidates.begin() + static_cast<std::ptrdiff_t>(keep), candidates.end(),
                        [](const BeatGraph::Jump& a, const BeatGraph::Jump& b) {
                          return a.cost < b.cost || (a.cost == b.cost && a.target < b.target);
                        });
      g.jumps[static_cast<std::size_t>(s)].assign(candidates.begin(), candidates.begin() + static_cast<std::ptrdiff_t>(keep));
    }
  }
  return g;
}

namespace {

constexpr int kFree = -1;  // Knots: any state (or none)
constexpr int kNone = -2;  // Knots: no state (a beat a 1:2 step passes over)

// Per music beat, the state a path arrives on (before a jump) and the state it leaves from (after it).
struct Knots {
  std::vector<int> arrive, leave;
};

void validate_structure(const MusicBeats& music) {
  const int beats = static_cast<int>(music.beat_times_s.size());
  int next = 0;
  for (std::size_t i = 0; i < music.sections.size(); ++i) {
    const MusicSection& sec = music.sections[i];
    if (sec.first_beat < next || sec.beat_count < 1 || sec.first_beat + sec.beat_count > beats ||
        sec.repeat_of < -1 || sec.repeat_of >= static_cast<int>(i))
      throw ParameterError("plan: section " + std::to_string(i) + " (first beat " + std::to_string(sec.first_beat) +
                           ", " + std::to_string(sec.beat_count) + " beats, repeat of " + std::to_string(sec.repeat_of) +
                           ") is not an ordered, disjoint span of the " + std::to_string(beats) +
                           " beats repeating an earlier section");
    next = sec.first_beat + sec.beat_count;
  }
}

DancePlan plan_path(const BeatGraph& graph, const MusicBeats& music, const PlanOptions& options, const Knots* forced);

// The knots a plan dances, per music beat (kNone where no knot lies).
Knots knots_of(const BeatGraph& graph, const DancePlan& plan, int beats) {
  Knots k{std::vector<int>(static_cast<std::size_t>(beats), kNone), std::vector<int>(static_cast<std::size_t>(beats), kNone)};
  for (std::size_t i = 0; i < plan.segments.size(); ++i) {
    const PlanSegment& seg = plan.segments[i];
    const int first = graph.first_state[static_cast<std::size_t>(seg.clip)];
    for (std::size_t n = 0; n < seg.music_beats.size(); ++n) {
      const std::size_t b = static_cast<std::size_t>(seg.music_beats[n]);
      if (n > 0 || i == 0) k.arrive[b] = first + seg.source_beats[n];
      if (n + 1 < seg.music_beats.size()) k.leave[b] = first + seg.source_beats[n];
    }
  }
  k.leave.back() = k.arrive.back();
  return k;
}

// Forces the knots `played` dances over beat intervals slack .. n of every first occurrence onto the
// same offsets of each of its repeats (n: the shorter of the two sections, within the music). A slack
// of at least 1 beat keeps the forced spans of neighbouring sections apart (a span's last arrival and
// the next span's first departure would otherwise need a jump between two given states).
Knots repeat_knots(const Knots& played, const CostModel& model, int slack, std::vector<PlanRepeat>& out_repeats) {
  const MusicBeats& music = model.music;
  const int beats = static_cast<int>(music.beat_times_s.size());
  Knots forced{std::vector<int>(static_cast<std::size_t>(beats), kFree), std::vector<int>(static_cast<std::size_t>(beats), kFree)};
  out_repeats.clear();
  for (std::size_t i = 0; i < music.sections.size(); ++i) {
    const MusicSection& repeat = music.sections[i];
    if (repeat.repeat_of < 0) continue;
    const MusicSection& first = music.sections[static_cast<std::size_t>(repeat.repeat_of)];
    int n = std::min({first.beat_count, repeat.beat_count, beats - 1 - first.first_beat, beats - 1 - repeat.first_beat});
    int k0 = slack;
    if (k0 < n && played.leave[static_cast<std::size_t>(first.first_beat + k0)] == kNone) ++k0;
    if (n > 0 && played.arrive[static_cast<std::size_t>(first.first_beat + n)] == kNone) --n;
    // On the repeat's own beats every copied step must stay inside the speed band (and admit a common
    // slope with the step before it): the copy ends before the first one that does not.
    constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
    double previous = kNaN;
    for (int k = k0; k < n;) {
      const std::size_t fb = static_cast<std::size_t>(first.first_beat + k);
      const int span = played.arrive[fb + 1] == kNone ? 2 : 1;
      const int from = played.leave[fb], to = played.arrive[fb + static_cast<std::size_t>(span)];
      if (played.arrive[fb] != from) previous = kNaN;  // a junction: a new segment starts here
      const int rb = repeat.first_beat + k;
      if (k + span > n || to < 0 || !std::isfinite(model.step(from, rb, to - from, span)) ||
          !model.compatible(previous, model.ratio(from, rb, to - from, span))) {
        n = k;
        break;
      }
      previous = model.ratio(from, rb, to - from, span);
      k += span;
    }
    if (n - k0 < 1) continue;
    for (int k = k0; k <= n; ++k) {
      const std::size_t fb = static_cast<std::size_t>(first.first_beat + k), rb = static_cast<std::size_t>(repeat.first_beat + k);
      if (k > k0) forced.arrive[fb] = forced.arrive[rb] = played.arrive[fb];
      if (k < n) forced.leave[fb] = forced.leave[rb] = played.leave[fb];
    }
    out_repeats.push_back({static_cast<int>(i), repeat.first_beat + k0, first.first_beat + k0, n - k0});
  }
  return forced;
}

// The options the search runs with: the variety weight and the clip budget from the band material.
PlanOptions scaled_variety(const PlanOptions& options, const BandMaterial& band) {
  PlanOptions o = options;
  o.variety = options.variety * band.variety_scale;
  o.clip_budget_share = band.clip_budget_share;
  return o;
}

DancePlan plan_scaled(const BeatGraph& graph, const MusicBeats& music, const PlanOptions& options) {
  DancePlan free_plan = plan_path(graph, music, options, nullptr);
  if (!options.repeat_sections) return free_plan;
  const int beats = static_cast<int>(music.beat_times_s.size());
  const Knots played = knots_of(graph, free_plan, beats);
  const CostModel model(graph, music, options);
  // The smallest slack whose constraints leave a path (an entry into each repeat's first forced knot).
  for (int slack : {1, 2, 4, 8}) {
    std::vector<PlanRepeat> repeats;
    const Knots forced = repeat_knots(played, model, slack, repeats);
    if (repeats.empty()) break;
    try {
      DancePlan plan = plan_path(graph, music, options, &forced);
      plan.repeated_sections = std::move(repeats);
      return plan;
    } catch (const Error&) {
      // no path enters some repeat's first forced knot: try a longer free lead-in
    }
  }
  return free_plan;
}

}  // namespace

BandMaterial band_material(const BeatGraph& graph, const MusicBeats& music, const PlanOptions& options) {
  validate(options);
  BandMaterial band;
  band.music_s = music.duration_s;
  band.clip_budget_share = options.clip_budget_share;
  const std::vector<double>& bt = music.beat_times_s;
  if (bt.size() >= 2) {
    std::vector<double> intervals(bt.size() - 1);
    for (std::size_t i = 0; i + 1 < bt.size(); ++i) intervals[i] = bt[i + 1] - bt[i];
    const auto mid = intervals.begin() + static_cast<std::ptrdiff_t>(intervals.size() / 2);
    std::nth_element(intervals.begin(), mid, intervals.end());
    const double period = *mid;
    const double lo = min_speed_ratio(options), hi = max_speed_ratio(options);
    auto fits = [&](double source_s, double music_s) {
      const double r = source_s / music_s;
      return r >= lo * (1.0 - 1e-12) && r <= hi * (1.0 + 1e-12);
    };
    for (std::size_t c = 0; c + 1 < graph.first_state.size(); ++c) {
      const int first = graph.first_state[c], end = graph.first_state[c + 1];
      int fitting = 0;
      auto interval = [&](int s) { return graph.time_s[static_cast<std::size_t>(s + 1)] - graph.time_s[static_cast<std::size_t>(s)]; };
      for (int s = first; s + 1 < end; ++s) {
        const double d = interval(s);
        const bool fit = fits(d, period) || (s > first && fits(interval(s - 1) + d, period)) ||
                         (s + 2 < end && fits(d + interval(s + 1), period));
        if (!fit) continue;
        ++fitting;
        band.source_s_in_band += d;
      }
      if (fitting >= 2) ++band.clips_in_band;
    }
  }
  if (band.music_s > 0.0) band.variety_scale = std::min(1.0, band.source_s_in_band / band.music_s);
  if (band.clips_in_band > 0)
    band.clip_budget_share = std::max(options.clip_budget_share, 1.0 / static_cast<double>(band.clips_in_band));
  return band;
}

DancePlan plan_dance(const BeatGraph& graph, const MusicBeats& music, const PlanOptions& options) {
  validate(options);
  validate_structure(music);
  const BandMaterial band = band_material(graph, music, options);
  DancePlan plan = plan_scaled(graph, music, scaled_variety(options, band));
  plan.band = band;
  plan.variety_weight = options.variety * band.variety_scale;
  return plan;
}

namespace {

DancePlan plan_path(const BeatGraph& graph, const MusicBeats& music, const PlanOptions& options, const Knots* forced) {
  const int beats = static_cast<int>(music.beat_times_s.size());
  if (beats < 2) throw ParameterError("plan: the music has " + std::to_string(beats) + " beats; at least 2 are needed");
  if (!music.strength.empty() && music.strength.size() != music.beat_times_s.size())
    throw ParameterError("plan: " + std::to_string(music.strength.size()) + " beat strengths for " +
                         std::to_string(beats) + " beats");
  for (int j = 1; j < beats; ++j)
    if (!(music.beat_times_s[static_cast<std::size_t>(j)] > music.beat_times_s[static_cast<std::size_t>(j - 1)]))
      throw ParameterError("plan: music beat " + std::to_string(j) + " is not after the previous one");
  const int states = graph.state_count();
  if (states < 2) throw Error("too few usable motion beats: the database has " + std::to_string(states));

  const CostModel model(graph, music, options);
  const std::size_t S = static_cast<std::size_t>(states);
  // Rolling arrival costs for beats j, j + 1, j + 2 (the 1:2 step reaches two beats ahead).
  std::vector<std::vector<double>> D(3, std::vector<double>(S, kInf));
  std::vector<std::vector<int>> D_node(3, std::vector<int>(S, -1));
  // Speed of the step that reached each state (NaN at a segment start): consecutive steps of a segment
  // must leave the time map a slope that keeps both pieces inside the band (time_warp.h), so the
  // warp's instantaneous speed never leaves it either.
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::vector<double>> D_ratio(3, std::vector<double>(S, kNaN));
  std::vector<double> E_ratio(S);
  std::vector<double> E(S);
  std::vector<int> E_node(S), E_parent(S);
  std::vector<int> d_pred(static_cast<std::size_t>(beats) * S, -1);   // (state << 2) | step code
  std::vector<int> e_from(static_cast<std::size_t>(beats) * S, -1);   // jumped-from state
  std::vector<float> e_paid(static_cast<std::size_t>(beats) * S, 0.0f);
  std::vector<Node> nodes;
  nodes.reserve(S * 4);

  for (int s = 0; s < states; ++s) {
    D[0][static_cast<std::size_t>(s)] = model.start(s);
    D_node[0][static_cast<std::size_t>(s)] = static_cast<int>(nodes.size());
    nodes.push_back({graph.clip[static_cast<std::size_t>(s)], graph.beat[static_cast<std::size_t>(s)], 0, -1, -1});
  }

  int last_reached = 0;
  const std::vector<double>& beat_times = music.beat_times_s;
  const double budget_s = options.clip_budget_share * music.duration_s;
  std::vector<PlayedSpan> earlier;
  const double jitter_scale = options.seed_jitter / static_cast<double>(std::uint64_t{1} << 53);
  for (int j = 0; j < beats; ++j) {
    std::vector<double>& Dj = D[static_cast<std::size_t>(j % 3)];
    std::vector<int>& Nj = D_node[static_cast<std::size_t>(j % 3)];
    if (forced != nullptr && forced->arrive[static_cast<std::size_t>(j)] != kFree)
      for (int s = 0; s < states; ++s)
        if (s != forced->arrive[static_cast<std::size_t>(j)]) Dj[static_cast<std::size_t>(s)] = kInf;
    bool any = false;
    for (std::size_t s = 0; s < S; ++s) any = any || std::isfinite(Dj[s]);
    if (any) last_reached = j;
    // A 1:2 step skips a beat, so only two empty beats in a row end every path.
    if (!any && j > last_reached + 1) break;
    E = Dj;
    E_node = Nj;
    E_ratio = D_ratio[static_cast<std::size_t>(j % 3)];
    std::fill(E_parent.begin(), E_parent.end(), -1);
    // Jumps at beat j (not at the last beat: a segment needs two knots).
    if (j + 1 < beats) {
      for (int s = 0; s < states; ++s) {
        const double base = Dj[static_cast<std::size_t>(s)];
        if (!std::isfinite(base)) continue;
        const Node& node = nodes[static_cast<std::size_t>(Nj[static_cast<std::size_t>(s)])];
        if (j - node.first_music < options.min_segment_beats) continue;
        const int clip = graph.clip[static_cast<std::size_t>(s)];
        const int beat = graph.beat[static_cast<std::size_t>(s)];
        for (const BeatGraph::Jump& jump : graph.jumps[static_cast<std::size_t>(s)]) {
          const int t = jump.target;
          const int t_clip = graph.clip[static_cast<std::size_t>(t)];
          const int t_beat = graph.beat[static_cast<std::size_t>(t)];
          // No segment twice in a row: not back into (or just past) the segment being played. A jump a
          // repeat copies from its first occurrence is kept: there the segment may have begun later.
          const bool copied = forced != nullptr && forced->arrive[static_cast<std::size_t>(j)] == s &&
                              forced->leave[static_cast<std::size_t>(j)] == t;
          if (!copied && t_clip == clip && t_beat >= node.first_beat - 1 && t_beat <= beat + 1) continue;
          double jitter = 0.0;
          if (options.seed_jitter > 0.0)
            jitter = static_cast<double>(splitmix64(options.seed ^ splitmix64(static_cast<std::uint64_t>(s) * 0x100000001ull +
                                                                              static_cast<std::uint64_t>(t))) >> 11) *
                     jitter_scale;
          double paid = options.transition_weight * jump.cost * (1.0 + jitter) + options.jump_penalty + model.junction(j);
          if (base + paid >= E[static_cast<std::size_t>(t)]) continue;
          if (options.reuse_penalty > 0.0) {
            // Walk the surviving path's recent segments: [first_beat, last_beat] of each.
            int last_beat = beat;
            int id = Nj[static_cast<std::size_t>(s)];
            for (int h = 0; h < options.history_segments && id >= 0; ++h) {
              const Node& n = nodes[static_cast<std::size_t>(id)];
              if (n.clip == t_clip && t_beat >= n.first_beat && t_beat <= last_beat) {
                paid += options.reuse_penalty;
                break;
              }
              last_beat = n.parent_last_beat;
              id = n.parent;
            }
            if (base + paid >= E[static_cast<std::size_t>(t)]) continue;
          }
          E[static_cast<std::size_t>(t)] = base + paid;
          E_parent[static_cast<std::size_t>(t)] = s;
          e_paid[static_cast<std::size_t>(j) * S + static_cast<std::size_t>(t)] = static_cast<float>(paid);
        }
      }
      for (int t = 0; t < states; ++t) {
        const int s = E_parent[static_cast<std::size_t>(t)];
        if (s < 0) continue;
        e_from[static_cast<std::size_t>(j) * S + static_cast<std::size_t>(t)] = s;
        E_node[static_cast<std::size_t>(t)] = static_cast<int>(nodes.size());
        E_ratio[static_cast<std::size_t>(t)] = kNaN;
        const int t_clip = graph.clip[static_cast<std::size_t>(t)];
        double before = 0.0;
        if (options.variety > 0.0)
          for (int id = Nj[static_cast<std::size_t>(s)], end_music = j; id >= 0;) {
            const Node& n = nodes[static_cast<std::size_t>(id)];
            if (n.clip == t_clip) before += beat_times[static_cast<std::size_t>(end_music)] - beat_times[static_cast<std::size_t>(n.first_music)];
            end_music = n.first_music;
            id = n.parent;
          }
        nodes.push_back({t_clip, graph.beat[static_cast<std::size_t>(t)], j, Nj[static_cast<std::size_t>(s)],
                         graph.beat[static_cast<std::size_t>(s)], before});
      }
    }
    if (forced != nullptr && forced->leave[static_cast<std::size_t>(j)] != kFree)
      for (int t = 0; t < states; ++t)
        if (t != forced->leave[static_cast<std::size_t>(j)]) E[static_cast<std::size_t>(t)] = kInf;
    if (j + 1 == beats) break;
    // Clear the row that beat j + 2 will use (it last held beat j - 1).
    std::fill(D[static_cast<std::size_t>((j + 2) % 3)].begin(), D[static_cast<std::size_t>((j + 2) % 3)].end(), kInf);
    std::fill(D_ratio[static_cast<std::size_t>((j + 2) % 3)].begin(), D_ratio[static_cast<std::size_t>((j + 2) % 3)].end(), kNaN);
    struct Move {
      int q, span, code;
    };
    Move moves[3] = {{1, 1, 1}, {2, 1, 2}, {1, 2, 3}};
    for (int s = 0; s < states; ++s) {
      const double base = E[static_cast<std::size_t>(s)];
      if (!std::isfinite(base)) continue;
      double clip_seconds = 0.0;
      if (options.variety > 0.0) {
        // The surviving path's earlier segments, newest first, for the variety term.
        const Node& node = nodes[static_cast<std::size_t>(E_node[static_cast<std::size_t>(s)])];
        clip_seconds = node.clip_seconds_before + beat_times[static_cast<std::size_t>(j)] -
                       beat_times[static_cast<std::size_t>(node.first_music)];
        earlier.clear();
        for (int id = node.parent, last = node.parent_last_beat;
             id >= 0 && static_cast<int>(earlier.size()) < options.history_segments;) {
          const Node& n = nodes[static_cast<std::size_t>(id)];
          earlier.push_back({n.clip, n.first_beat, last});
          last = n.parent_last_beat;
          id = n.parent;
        }
      }
      for (const Move& m : moves) {
        if (m.code == 2 && !options.allow_double) continue;
        if (m.code == 3 && !options.allow_half) continue;
        double c = model.step(s, j, m.q, m.span);
        if (!std::isfinite(c)) continue;
        if (options.variety > 0.0)
          c += variety_step_cost(options, graph.clip[static_cast<std::size_t>(s)], graph.beat[static_cast<std::size_t>(s)], m.q,
                                 beat_times[static_cast<std::size_t>(j + m.span)] - beat_times[static_cast<std::size_t>(j)],
                                 clip_seconds, budget_s, earlier);
        const double r = model.ratio(s, j, m.q, m.span);
        if (!model.compatible(E_ratio[static_cast<std::size_t>(s)], r)) continue;
        const std::size_t row = static_cast<std::size_t>((j + m.span) % 3);
        const std::size_t t = static_cast<std::size_t>(s + m.q);
        if (base + c < D[row][t]) {
          D[row][t] = base + c;
          D_ratio[row][t] = r;
          D_node[row][t] = E_node[static_cast<std::size_t>(s)];
          d_pred[static_cast<std::size_t>(j + m.span) * S + t] = (s << 2) | m.code;
        }
      }
    }
  }

  // Best final state, then backtrack knots. Not core/numerics.h backtrack(): the chain alternates two
  // kinds of predecessor (d_pred, a step within a segment, coded with its move; e_from, a jump into a
  // segment), and the knots record which.
  const std::vector<double>& last = D[static_cast<std::size_t>((beats - 1) % 3)];
  int best = -1;
  double best_cost = kInf;
  for (int s = 0; s < states; ++s) {
    const double c = last[static_cast<std::size_t>(s)] + model.end(s);
    if (c < best_cost) {
      best_cost = c;
      best = s;
    }
  }
  if (best < 0) {
    std::ostringstream msg;
    msg << "too few usable motion beats for the music: no sequence of motion beats gets past music beat "
        << last_reached << " (" << music.beat_times_s[static_cast<std::size_t>(last_reached)]
        << " s) of " << beats << " with playback speed within [" << model.lo << ", " << model.hi << "] ("
        << states << " motion beats in " << graph.clip_duration_s.size() << " usable clips)";
    throw Error(msg.str());
  }

  struct Knot {
    int music_beat, state;
    bool starts_segment;
    double paid;
  };
  std::vector<Knot> knots;
  int j = beats - 1, s = best;
  while (true) {
    const std::size_t at = static_cast<std::size_t>(j) * S + static_cast<std::size_t>(s);
    const int pred = d_pred[at];
    if (pred < 0) {
      knots.push_back({j, s, true, 0.0});
      break;
    }
    const int u = pred >> 2;
    const int code = pred & 3;
    const int jp = j - (code == 3 ? 2 : 1);
    knots.push_back({j, s, false, 0.0});
    const std::size_t at_u = static_cast<std::size_t>(jp) * S + static_cast<std::size_t>(u);
    const int from = e_from[at_u];
    if (from >= 0) {
      knots.push_back({jp, u, true, e_paid[at_u]});
      s = from;
    } else {
      s = u;
    }
    j = jp;
  }
  std::reverse(knots.begin(), knots.end());

  DancePlan plan;
  plan.total_cost = best_cost;
  plan.min_speed_ratio = model.lo;
  plan.max_speed_ratio = model.hi;
  for (std::size_t i = 0; i < knots.size(); ++i) {
    const Knot& k = knots[i];
    if (k.starts_segment) {
      if (!plan.segments.empty()) {
        PlanTransition tr;
        tr.music_beat = k.music_beat;
        tr.from_segment = static_cast<int>(plan.segments.size()) - 1;
        const int from_state = plan.segments.back().source_beats.back() +
                               graph.first_state[static_cast<std::size_t>(plan.segments.back().clip)];
        tr.cost = kInf;
        for (const BeatGraph::Jump& jump : graph.jumps[static_cast<std::size_t>(from_state)])
          if (jump.target == k.state) tr.cost = jump.cost;
        tr.weighted_cost = k.paid;
        plan.transitions.push_back(tr);
      }
      plan.segments.push_back({graph.clip[static_cast<std::size_t>(k.state)], {}, {}, {}});
    }
    PlanSegment& seg = plan.segments.back();
    seg.music_beats.push_back(k.music_beat);
    seg.source_beats.push_back(graph.beat[static_cast<std::size_t>(k.state)]);
  }
  for (PlanSegment& seg : plan.segments) {
    const int first = graph.first_state[static_cast<std::size_t>(seg.clip)];
    for (std::size_t i = 0; i + 1 < seg.music_beats.size(); ++i) {
      const double source = graph.time_s[static_cast<std::size_t>(first + seg.source_beats[i + 1])] -
                            graph.time_s[static_cast<std::size_t>(first + seg.source_beats[i])];
      const double target = music.beat_times_s[static_cast<std::size_t>(seg.music_beats[i + 1])] -
                            music.beat_times_s[static_cast<std::size_t>(seg.music_beats[i])];
      seg.speed_ratios.push_back(source / target);
    }
  }
  return plan;
}

}  // namespace

JunctionPlacement junction_placement(const DancePlan& plan, const MusicBeats& music) {
  JunctionPlacement out;
  for (const PlanTransition& t : plan.transitions) {
    out.on_bar_starts += std::binary_search(music.bar_start_beats.begin(), music.bar_start_beats.end(), t.music_beat) ? 1 : 0;
    for (const MusicSection& sec : music.sections) out.on_section_starts += sec.first_beat == t.music_beat ? 1 : 0;
  }
  return out;
}

double plan_cost(const BeatGraph& graph, const MusicBeats& music, const DancePlan& plan, const PlanOptions& options) {
  const CostModel model(graph, music, options);
  double total = 0.0;
  for (std::size_t i = 0; i < plan.segments.size(); ++i) {
    const PlanSegment& seg = plan.segments[i];
    const int first = graph.first_state[static_cast<std::size_t>(seg.clip)];
    if (i == 0) total += model.start(first + seg.source_beats.front());
    if (i + 1 == plan.segments.size()) total += model.end(first + seg.source_beats.back());
    for (std::size_t k = 0; k + 1 < seg.music_beats.size(); ++k)
      total += model.step(first + seg.source_beats[k], seg.music_beats[k], seg.source_beats[k + 1] - seg.source_beats[k],
                          seg.music_beats[k + 1] - seg.music_beats[k]);
  }
  for (const PlanTransition& t : plan.transitions)
    total += options.transition_weight * t.cost + options.jump_penalty + model.junction(t.music_beat);
  return total;
}

namespace {

// Spearman's rank correlation of two equally long series (ranks with ties shared as in quantiles()).
double rank_correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const std::vector<double> ra = quantiles(a), rb = quantiles(b);
  const double n = static_cast<double>(ra.size());
  double ma = 0.0, mb = 0.0;
  for (std::size_t i = 0; i < ra.size(); ++i) {
    ma += ra[i] / n;
    mb += rb[i] / n;
  }
  double sab = 0.0, saa = 0.0, sbb = 0.0;
  for (std::size_t i = 0; i < ra.size(); ++i) {
    sab += (ra[i] - ma) * (rb[i] - mb);
    saa += (ra[i] - ma) * (ra[i] - ma);
    sbb += (rb[i] - mb) * (rb[i] - mb);
  }
  if (!(saa > 0.0 && sbb > 0.0)) return std::numeric_limits<double>::quiet_NaN();
  return sab / std::sqrt(saa * sbb);
}

}  // namespace

IntensityFollowing intensity_following(const BeatGraph& graph, const MusicBeats& music, const DancePlan& plan) {
  IntensityFollowing out;
  if (music.strength.empty() || music.strength.size() != music.beat_times_s.size()) return out;
  const std::vector<double> strength_q = quantiles(music.strength);
  const std::size_t sections = music.sections.size();
  std::vector<int> section_of(music.beat_times_s.size(), -1);
  out.section_strength = section_strengths(music, strength_q);
  out.section_target = section_targets(out.section_strength);
  for (std::size_t i = 0; i < sections; ++i) {
    const MusicSection& sec = music.sections[i];
    for (int b = sec.first_beat; b < sec.first_beat + sec.beat_count && b < static_cast<int>(section_of.size()); ++b)
      section_of[static_cast<std::size_t>(b)] = static_cast<int>(i);
  }
  std::vector<double> energy_sum(sections, 0.0), beats_sum(sections, 0.0), step_music, step_energy;
  for (const PlanSegment& seg : plan.segments) {
    const int first = graph.first_state[static_cast<std::size_t>(seg.clip)];
    for (std::size_t k = 0; k + 1 < seg.music_beats.size(); ++k) {
      const int q = seg.source_beats[k + 1] - seg.source_beats[k], span = seg.music_beats[k + 1] - seg.music_beats[k];
      double energy = 0.0;
      for (int i = 0; i < q; ++i) energy += graph.energy_quantile[static_cast<std::size_t>(first + seg.source_beats[k] + i)] / q;
      step_music.push_back(strength_q[static_cast<std::size_t>(seg.music_beats[k + 1])]);
      step_energy.push_back(energy);
      const int sec = section_of[static_cast<std::size_t>(seg.music_beats[k])];
      if (sec < 0) continue;
      energy_sum[static_cast<std::size_t>(sec)] += energy * span;
      beats_sum[static_cast<std::size_t>(sec)] += span;
    }
  }
  if (step_music.size() >= 3) out.step_rank_correlation = rank_correlation(step_music, step_energy);
  for (std::size_t i = 0; i < sections; ++i)
    out.section_energy.push_back(beats_sum[i] > 0.0 ? energy_sum[i] / beats_sum[i] : std::numeric_limits<double>::quiet_NaN());
  for (std::size_t a = 0; a < sections; ++a)
    for (std::size_t b = a + 1; b < sections; ++b) {
      const double ds = out.section_strength[b] - out.section_strength[a], de = out.section_energy[b] - out.section_energy[a];
      if (ds == 0.0 || !std::isfinite(de)) continue;
      ++out.section_pairs;
      out.section_pairs_ordered += (ds > 0.0) == (de > 0.0) && de != 0.0 ? 1 : 0;
    }
  return out;
}

double plan_variety_cost(const BeatGraph& graph, const MusicBeats& music, const DancePlan& plan, const PlanOptions& unscaled) {
  validate(unscaled);
  if (unscaled.variety <= 0.0) return 0.0;
  const PlanOptions options = scaled_variety(unscaled, band_material(graph, music, unscaled));
  const std::vector<double>& bt = music.beat_times_s;
  const double budget_s = options.clip_budget_share * music.duration_s;
  std::vector<PlayedSpan> earlier;  // newest first
  std::vector<double> clip_seconds(graph.clip_duration_s.size(), 0.0);
  double cost = 0.0;
  for (const PlanSegment& seg : plan.segments) {
    const double before = clip_seconds[static_cast<std::size_t>(seg.clip)];
    const double start = bt[static_cast<std::size_t>(seg.music_beats.front())];
    for (std::size_t i = 0; i + 1 < seg.music_beats.size(); ++i) {
      const double a = bt[static_cast<std::size_t>(seg.music_beats[i])];
      cost += variety_step_cost(options, seg.clip, seg.source_beats[i], seg.source_beats[i + 1] - seg.source_beats[i],
                                bt[static_cast<std::size_t>(seg.music_beats[i + 1])] - a, before + a - start, budget_s, earlier);
    }
    clip_seconds[static_cast<std::size_t>(seg.clip)] += bt[static_cast<std::size_t>(seg.music_beats.back())] - start;
    earlier.insert(earlier.begin(), {seg.clip, seg.source_beats.front(), seg.source_beats.back()});
  }
  return cost;
}

}  // namespace cadence::sync
