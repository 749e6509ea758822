#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <limits>
#include <map>

#include "core/error.h"
#include "sync/synth/plan.h"

using namespace cadence;
using namespace cadence::sync;

namespace {

// A graph built by hand: clips of evenly spaced beats, explicit jump edges.
BeatGraph tiny_graph(const std::vector<std::vector<double>>& clip_beats, const std::vector<std::vector<double>>& energy,
                     const std::vector<std::tuple<int, int, double>>& jumps) {
  BeatGraph g;
  std::vector<double> all_energy;
  for (std::size_t c = 0; c < clip_beats.size(); ++c) {
    g.first_state.push_back(g.state_count());
    g.clip_duration_s.push_back(clip_beats[c].back() + 0.5);
    for (std::size_t b = 0; b < clip_beats[c].size(); ++b) {
      g.clip.push_back(static_cast<int>(c));
      g.beat.push_back(static_cast<int>(b));
      g.time_s.push_back(clip_beats[c][b]);
      g.energy_quantile.push_back(energy[c][b]);
    }
  }
  g.first_state.push_back(g.state_count());
  g.jumps.resize(static_cast<std::size_t>(g.state_count()));
  for (const auto& [from, to, cost] : jumps) g.jumps[static_cast<std::size_t>(from)].push_back({to, cost});
  return g;
}

PlanOptions exact_options() {
  PlanOptions o;
  o.reuse_penalty = 0.0;
  o.min_segment_beats = 1;
  o.seed_jitter = 0.0;
  return o;
}

// Every plan the graph allows (moves 1:1, 2:1, 1:2; a jump at any knot but the last, not twice in a
// row), scored with plan_cost; returns the minimum.
double brute_force_minimum(const BeatGraph& g, const MusicBeats& music, const PlanOptions& options) {
  const int beats = static_cast<int>(music.beat_times_s.size());
  double best = std::numeric_limits<double>::infinity();
  DancePlan plan;
  std::function<void(int, int, bool)> visit = [&](int j, int s, bool just_jumped) {
    if (j == beats - 1) {
      best = std::min(best, plan_cost(g, music, plan, options));
      return;
    }
    const int clip = g.clip[static_cast<std::size_t>(s)];
    const int end = g.first_state[static_cast<std::size_t>(clip) + 1];
    const int moves[3][2] = {{1, 1}, {2, 1}, {1, 2}};
    for (const auto& m : moves) {
      if (s + m[0] >= end || j + m[1] >= beats) continue;
      plan.segments.back().music_beats.push_back(j + m[1]);
      plan.segments.back().source_beats.push_back(g.beat[static_cast<std::size_t>(s + m[0])]);
      visit(j + m[1], s + m[0], false);
      // The recursion may have grown plan.segments (and moved it): take the segment again.
      plan.segments.back().music_beats.pop_back();
      plan.segments.back().source_beats.pop_back();
    }
    if (just_jumped || plan.segments.back().music_beats.size() < 2) return;
    for (const BeatGraph::Jump& jump : g.jumps[static_cast<std::size_t>(s)]) {
      plan.transitions.push_back({j, static_cast<int>(plan.segments.size()) - 1, jump.cost, 0.0});
      plan.segments.push_back({g.clip[static_cast<std::size_t>(jump.target)], {j}, {g.beat[static_cast<std::size_t>(jump.target)]}, {}});
      visit(j, jump.target, true);
      plan.segments.pop_back();
      plan.transitions.pop_back();
    }
  };
  for (int s = 0; s < g.state_count(); ++s) {
    plan.segments = {{g.clip[static_cast<std::size_t>(s)], {0}, {g.beat[static_cast<std::size_t>(s)]}, {}}};
    plan.transitions.clear();
    visit(0, s, true);
  }
  return best;
}

}  // namespace

TEST_CASE("Viterbi finds the cheapest plan of a tiny hand-made graph", "[sync][plan]") {
  // Clip 0 at the music's tempo, clip 1 a little slow, clip 2 at double tempo.
  const BeatGraph g = tiny_graph(
      {{0.0, 0.5, 1.0, 1.5}, {0.2, 0.78, 1.36, 1.94}, {0.0, 0.25, 0.5, 0.75, 1.0, 1.25}},
      {{0.1, 0.2, 0.9, 0.9}, {0.8, 0.9, 0.1, 0.0}, {0.5, 0.5, 0.6, 0.7, 0.4, 0.3}},
      {{1, 5, 0.10}, {2, 7, 0.05}, {5, 1, 0.2}, {6, 3, 0.02}, {7, 2, 0.3}, {9, 2, 0.01}, {11, 6, 0.04},
       {3, 10, 0.5}, {4, 12, 0.02}, {10, 0, 0.3}});
  MusicBeats music;
  music.beat_times_s = {0.0, 0.52, 1.0, 1.55, 2.05, 2.5, 3.0};
  music.strength = {0.2, 1.0, 0.1, 0.8, 0.3, 0.9, 0.5};
  music.duration_s = 3.2;
  for (double intensity : {0.0, 0.3, 2.0}) {
    PlanOptions options = exact_options();
    options.intensity_weight = intensity;
    const DancePlan plan = plan_dance(g, music, options);
    const double optimum = brute_force_minimum(g, music, options);
    INFO("intensity weight " << intensity);
    REQUIRE(std::isfinite(optimum));
    REQUIRE(plan_cost(g, music, plan, options) == Approx(optimum).margin(1e-9));
    REQUIRE(plan.total_cost == Approx(optimum).margin(1e-9));
    REQUIRE(plan.segments.front().music_beats.front() == 0);
    REQUIRE(plan.segments.back().music_beats.back() == 6);
  }
}

TEST_CASE("a clip at double the music's tempo is played 2:1, one at half tempo 1:2", "[sync][plan]") {
  std::vector<double> fast, slow;
  for (int i = 0; i < 40; ++i) fast.push_back(0.25 * i);
  for (int i = 0; i < 10; ++i) slow.push_back(1.0 * i);
  MusicBeats music;
  for (int i = 0; i < 13; ++i) music.beat_times_s.push_back(0.5 * i);  // 12 intervals: even for 1:2
  music.duration_s = 6.1;
  for (const auto& beats : {fast, slow}) {
    const BeatGraph g = tiny_graph({beats}, {std::vector<double>(beats.size(), 0.5)}, {});
    const DancePlan plan = plan_dance(g, music, exact_options());
    REQUIRE(plan.segments.size() == 1);
    const PlanSegment& seg = plan.segments.front();
    for (std::size_t k = 0; k + 1 < seg.music_beats.size(); ++k) {
      REQUIRE(seg.speed_ratios[k] == Approx(1.0));
      if (&beats == &fast) REQUIRE(seg.source_beats[k + 1] - seg.source_beats[k] == 2);
    }
  }
}

TEST_CASE("speed ratios never leave the band", "[sync][plan]") {
  std::vector<std::vector<double>> clips(3);
  std::vector<std::vector<double>> energy(3);
  const double periods[3] = {0.53, 0.56, 0.6};
  for (int c = 0; c < 3; ++c)
    for (int i = 0; i < 30; ++i) {
      clips[static_cast<std::size_t>(c)].push_back(periods[c] * i + 0.004 * ((i * 7) % 5));
      energy[static_cast<std::size_t>(c)].push_back(((i * 13 + c) % 10) / 10.0);
    }
  std::vector<std::tuple<int, int, double>> jumps;
  for (int s = 0; s < 90; ++s)
    for (int t : {(s + 31) % 90, (s + 62) % 90, (s + 17) % 90}) jumps.emplace_back(s, t, 0.01 * ((s + t) % 7));
  const BeatGraph g = tiny_graph(clips, energy, jumps);
  MusicBeats music;
  for (int i = 0; i < 40; ++i) music.beat_times_s.push_back(0.56 * i + 0.004 * ((i * 3) % 4));
  music.duration_s = music.beat_times_s.back() + 0.3;
  for (double change : {0.1, 0.25}) {
    PlanOptions options;
    options.max_speed_change = change;
    const DancePlan plan = plan_dance(g, music, options);
    for (const PlanSegment& seg : plan.segments)
      for (double r : seg.speed_ratios) {
        REQUIRE(r >= 1.0 / (1.0 + change) - 1e-12);
        REQUIRE(r <= 1.0 + change + 1e-12);
      }
  }
}

TEST_CASE("too few usable motion beats for the music is a clear error", "[sync][plan]") {
  // 0.7 s beats against 0.5 s music beats: ratio 1.4 (1:1), 2.8 (2:1) or 0.7 (1:2) - none fits.
  const BeatGraph g = tiny_graph({{0.0, 0.7, 1.4, 2.1}}, {{0.5, 0.5, 0.5, 0.5}}, {});
  MusicBeats music;
  music.beat_times_s = {0.0, 0.5, 1.0, 1.5};
  music.duration_s = 2.0;
  REQUIRE_THROWS_WITH(plan_dance(g, music), Catch::Contains("too few usable motion beats"));
  MusicBeats one;
  one.beat_times_s = {0.0};
  REQUIRE_THROWS_WITH(plan_dance(g, one), Catch::Contains("at least 2"));
  PlanOptions bad;
  bad.max_speed_change = 0.0;
  REQUIRE_THROWS_WITH(plan_dance(g, music, bad), Catch::Contains("max_speed_change"));
}

TEST_CASE("the reuse penalty makes the planner prefer fresh material", "[sync][plan]") {
  // Three 8-beat clips at the music's tempo; 20 music beats force two jumps. Jumping back to the start
  // of clip 0 is free, into clip 2 dearer: without the penalty clip 0 is played twice.
  std::vector<double> beats;
  for (int i = 0; i < 8; ++i) beats.push_back(0.5 * i);
  std::vector<std::tuple<int, int, double>> jumps;
  for (int k = 2; k < 8; ++k) {
    jumps.emplace_back(k, 8, 0.01);       // clip 0 -> clip 1
    jumps.emplace_back(k, 16, 0.03);      // clip 0 -> clip 2
    jumps.emplace_back(8 + k, 0, 0.0);    // clip 1 -> clip 0
    jumps.emplace_back(8 + k, 16, 0.03);  // clip 1 -> clip 2
    jumps.emplace_back(16 + k, 0, 0.0);   // clip 2 -> clip 0
  }
  const std::vector<double> energy(8, 0.5);
  const BeatGraph g = tiny_graph({beats, beats, beats}, {energy, energy, energy}, jumps);
  MusicBeats music;
  for (int i = 0; i < 20; ++i) music.beat_times_s.push_back(0.5 * i);
  music.duration_s = 9.5;
  auto reused_beats = [&](const DancePlan& plan) {
    std::map<std::pair<int, int>, int> uses;
    int reused = 0;
    for (const PlanSegment& seg : plan.segments)
      for (std::size_t k = 0; k + 1 < seg.source_beats.size(); ++k)
        if (uses[{seg.clip, seg.source_beats[k]}]++ > 0) ++reused;
    return reused;
  };
  PlanOptions no_penalty;
  no_penalty.reuse_penalty = 0.0;
  no_penalty.seed_jitter = 0.0;
  PlanOptions penalty = no_penalty;
  penalty.reuse_penalty = 1.0;
  REQUIRE(reused_beats(plan_dance(g, music, no_penalty)) > 0);
  REQUIRE(reused_beats(plan_dance(g, music, penalty)) == 0);
}

TEST_CASE("of two clips alike but for the detector's confidence, the clear one is played", "[sync][plan]") {
  std::vector<double> beats;
  for (int i = 0; i < 20; ++i) beats.push_back(0.5 * i);
  MusicBeats music;
  for (int i = 0; i < 15; ++i) music.beat_times_s.push_back(0.5 * i);
  music.duration_s = 7.1;
  for (int clear : {0, 1}) {
    BeatGraph g = tiny_graph({beats, beats}, {std::vector<double>(20, 0.5), std::vector<double>(20, 0.5)}, {});
    g.clip_confidence = {clear == 0 ? 0.9 : 0.3, clear == 1 ? 0.9 : 0.3};
    const PlanOptions options = exact_options();
    const DancePlan plan = plan_dance(g, music, options);
    INFO("the clear clip is clip " << clear);
    REQUIRE(plan.segments.size() == 1);
    REQUIRE(plan.segments.front().clip == clear);
    // The term is part of the plan's cost: 14 intervals at (1 - 0.9).
    PlanOptions without = options;
    without.unclear_beat_penalty = 0.0;
    REQUIRE(plan_cost(g, music, plan, options) - plan_cost(g, music, plan, without) ==
            Approx(14 * options.unclear_beat_penalty * 0.1));
  }
  // Without confidences (a hand-made graph) every clip counts as clear.
  const BeatGraph g = tiny_graph({beats}, {std::vector<double>(20, 0.5)}, {});
  PlanOptions without = exact_options();
  without.unclear_beat_penalty = 0.0;
  const DancePlan plan = plan_dance(g, music, exact_options());
  REQUIRE(plan_cost(g, music, plan, exact_options()) == Approx(plan_cost(g, music, plan, without)));
}
