#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <random>
#include <tuple>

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
  o.variety = 0.0;
  o.min_segment_beats = 1;
  o.seed_jitter = 0.0;
  return o;
}

// Every plan the graph allows (moves 1:1, 2:1, 1:2; a jump at any knot but the last, not twice in a
// row), scored with plan_cost (plus plan_variety_cost when with_variety); returns the minimum.
double brute_force_minimum(const BeatGraph& g, const MusicBeats& music, const PlanOptions& options,
                           bool with_variety = false) {
  const int beats = static_cast<int>(music.beat_times_s.size());
  double best = std::numeric_limits<double>::infinity();
  DancePlan plan;
  std::function<void(int, int, bool)> visit = [&](int j, int s, bool just_jumped) {
    if (j == beats - 1) {
      double cost = plan_cost(g, music, plan, options);
      if (with_variety && std::isfinite(cost)) cost += plan_variety_cost(g, music, plan, options);
      best = std::min(best, cost);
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

// The planner's plan costs the brute-force minimum, and plan_cost agrees with what the planner paid.
void require_exact_optimum(const BeatGraph& g, const MusicBeats& music, const PlanOptions& options) {
  const DancePlan plan = plan_dance(g, music, options);
  REQUIRE(plan.total_cost == Approx(brute_force_minimum(g, music, options)).margin(1e-9));
  REQUIRE(plan_cost(g, music, plan, options) == Approx(plan.total_cost).margin(1e-9));
}

// Clip 0 at the music's tempo, clip 1 a little slow, clip 2 at double tempo; 7 music beats.
BeatGraph hand_made_graph() {
  return tiny_graph(
      {{0.0, 0.5, 1.0, 1.5}, {0.2, 0.78, 1.36, 1.94}, {0.0, 0.25, 0.5, 0.75, 1.0, 1.25}},
      {{0.1, 0.2, 0.9, 0.9}, {0.8, 0.9, 0.1, 0.0}, {0.5, 0.5, 0.6, 0.7, 0.4, 0.3}},
      {{1, 5, 0.10}, {2, 7, 0.05}, {5, 1, 0.2}, {6, 3, 0.02}, {7, 2, 0.3}, {9, 2, 0.01}, {11, 6, 0.04},
       {3, 10, 0.5}, {4, 12, 0.02}, {10, 0, 0.3}});
}

MusicBeats hand_made_music() {
  MusicBeats music;
  music.beat_times_s = {0.0, 0.52, 1.0, 1.55, 2.05, 2.5, 3.0};
  music.strength = {0.2, 1.0, 0.1, 0.8, 0.3, 0.9, 0.5};
  music.duration_s = 3.2;
  return music;
}

}  // namespace

TEST_CASE("Viterbi finds the cheapest plan of a tiny hand-made graph", "[sync][plan]") {
  const BeatGraph g = hand_made_graph();
  MusicBeats music = hand_made_music();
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
  // Alignment-only planning (no variety term), so the reuse penalty is the only thing against re-use.
  PlanOptions no_penalty;
  no_penalty.reuse_penalty = 0.0;
  no_penalty.variety = 0.0;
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

namespace {

// Music seconds each clip fills in a plan.
std::map<int, double> clip_seconds(const DancePlan& plan, const MusicBeats& music) {
  std::map<int, double> out;
  for (const PlanSegment& seg : plan.segments)
    out[seg.clip] += music.beat_times_s[static_cast<std::size_t>(seg.music_beats.back())] -
                     music.beat_times_s[static_cast<std::size_t>(seg.music_beats.front())];
  return out;
}

}  // namespace

TEST_CASE("variety: the planner pays what plan_variety_cost replays, and comes close to brute force", "[sync][plan][variety]") {
  // Small random graphs: 3 clips of 5 beats near the music's tempo, 10 random jumps; the music 8 beats.
  std::uint64_t rng = 12345;
  auto next = [&]() {
    rng = rng * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(rng >> 11) / static_cast<double>(1ULL << 53);
  };
  MusicBeats music;
  for (int i = 0; i < 8; ++i) music.beat_times_s.push_back(0.5 * i);
  music.strength = {0.2, 1.0, 0.1, 0.8, 0.3, 0.9, 0.5, 0.4};
  music.duration_s = 3.6;
  int optimal = 0, graphs = 0;
  double worst_excess = 0.0;
  for (int trial = 0; trial < 12; ++trial) {
    std::vector<std::vector<double>> clips(3), energy(3);
    for (int c = 0; c < 3; ++c)
      for (double t = 0.0; clips[static_cast<std::size_t>(c)].size() < 5; t += 0.45 + 0.1 * next()) {
        clips[static_cast<std::size_t>(c)].push_back(t);
        energy[static_cast<std::size_t>(c)].push_back(next());
      }
    // Jumps between clips only: the planner never jumps back into the segment it plays, brute force would.
    std::vector<std::tuple<int, int, double>> jumps;
    while (jumps.size() < 10) {
      const int from = static_cast<int>(next() * 15), to = static_cast<int>(next() * 15);
      if (from / 5 != to / 5) jumps.emplace_back(from, to, 0.3 * next());
    }
    const BeatGraph g = tiny_graph(clips, energy, jumps);
    for (double variety : {0.5, 3.0}) {
      PlanOptions options = exact_options();
      options.variety = variety;
      options.clip_budget_share = 0.4;
      DancePlan plan;
      try {
        plan = plan_dance(g, music, options);
      } catch (const Error&) {
        continue;  // no plan within the speed band on this graph
      }
      const double paid = plan_cost(g, music, plan, options) + plan_variety_cost(g, music, plan, options);
      REQUIRE(plan.total_cost == Approx(paid).margin(1e-9));
      const double optimum = brute_force_minimum(g, music, options, true);
      REQUIRE(paid >= optimum - 1e-9);
      ++graphs;
      if (paid <= optimum + 1e-9) ++optimal;
      worst_excess = std::max(worst_excess, (paid - optimum) / optimum);
    }
  }
  INFO(optimal << " of " << graphs << " optimal, worst excess " << worst_excess);
  REQUIRE(graphs >= 12);
  CHECK(optimal >= graphs / 2);
  CHECK(worst_excess <= 0.25);
}

TEST_CASE("variety: a dearer re-use spreads the dance over more clips", "[sync][plan][variety]") {
  // Clip 0 at the music's tempo, clips 1 and 2 a little off it: alignment alone loops clip 0.
  std::vector<std::vector<double>> clips(3), energy(3);
  const double periods[3] = {0.5, 0.53, 0.47};
  for (int c = 0; c < 3; ++c)
    for (int b = 0; b < 9; ++b) {
      clips[static_cast<std::size_t>(c)].push_back(periods[c] * b);
      energy[static_cast<std::size_t>(c)].push_back(0.5);
    }
  std::vector<std::tuple<int, int, double>> jumps;
  for (int from = 0; from < 27; ++from)
    for (int to : {0, 9, 18})
      if (from / 9 != to / 9 || from % 9 >= 3) jumps.emplace_back(from, to, 0.05);
  const BeatGraph g = tiny_graph(clips, energy, jumps);
  MusicBeats music;
  for (int i = 0; i < 33; ++i) music.beat_times_s.push_back(0.5 * i);
  music.duration_s = 16.2;
  PlanOptions options = exact_options();
  const auto alone = clip_seconds(plan_dance(g, music, options), music);
  options.variety = 2.0;
  const DancePlan varied = plan_dance(g, music, options);
  const auto spread = clip_seconds(varied, music);
  double top_alone = 0.0, top_spread = 0.0;
  for (const auto& [clip, s] : alone) top_alone = std::max(top_alone, s);
  for (const auto& [clip, s] : spread) top_spread = std::max(top_spread, s);
  INFO("top clip " << top_alone << " s alone, " << top_spread << " s with variety");
  CHECK(top_alone >= 0.7 * 16.0);
  CHECK(spread.size() == 3);
  CHECK(top_spread <= 0.5 * 16.0);
  CHECK(plan_variety_cost(g, music, varied, options) < plan_variety_cost(g, music, plan_dance(g, music, exact_options()), options));
}

TEST_CASE("variety options are validated", "[sync][plan][variety]") {
  const BeatGraph g = tiny_graph({{0.0, 0.5, 1.0}}, {{0.5, 0.5, 0.5}}, {});
  MusicBeats music;
  music.beat_times_s = {0.0, 0.5, 1.0};
  music.duration_s = 1.0;
  PlanOptions o;
  o.variety = -1.0;
  REQUIRE_THROWS_WITH(plan_dance(g, music, o), Catch::Contains("cost weights"));
  o = {};
  o.variety_decay = 1.5;
  REQUIRE_THROWS_WITH(plan_dance(g, music, o), Catch::Contains("variety_decay=1.5"));
  o = {};
  o.clip_budget_share = 0.0;
  REQUIRE_THROWS_WITH(plan_dance(g, music, o), Catch::Contains("clip_budget_share=0"));
}

namespace {

// Per music beat, the (clip, source beat) the plan leaves it from (its knots; the later segment's at a
// junction).
std::map<int, std::pair<int, int>> knots_by_beat(const DancePlan& plan) {
  std::map<int, std::pair<int, int>> out;
  for (const PlanSegment& seg : plan.segments)
    for (std::size_t k = 0; k < seg.music_beats.size(); ++k) out[seg.music_beats[k]] = {seg.clip, seg.source_beats[k]};
  return out;
}

// `clips` clips of `beats` beats at periods near 0.5 s, each state with `jumps` random jump targets.
BeatGraph random_graph(int clips, int beats, int jumps, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<std::vector<double>> times(static_cast<std::size_t>(clips)), energy(static_cast<std::size_t>(clips));
  for (int c = 0; c < clips; ++c) {
    const double period = 0.46 + 0.08 * u(rng);
    for (int b = 0; b < beats; ++b) {
      times[static_cast<std::size_t>(c)].push_back(period * b);
      energy[static_cast<std::size_t>(c)].push_back(u(rng));
    }
  }
  std::vector<std::tuple<int, int, double>> edges;
  const int states = clips * beats;
  for (int s = 0; s < states; ++s)
    for (int k = 0; k < jumps; ++k) {
      const int t = static_cast<int>(u(rng) * states) % states;
      if (t / beats == s / beats && std::abs(t - s) < 2) continue;
      edges.emplace_back(s, t, 0.05 + 0.3 * u(rng));
    }
  BeatGraph g = tiny_graph(times, energy, edges);
  for (auto& list : g.jumps)
    std::sort(list.begin(), list.end(), [](const BeatGraph::Jump& a, const BeatGraph::Jump& b) { return a.cost < b.cost; });
  return g;
}

MusicBeats steady_music(int beats, double period_s) {
  MusicBeats music;
  for (int j = 0; j < beats; ++j) {
    music.beat_times_s.push_back(period_s * j);
    music.strength.push_back(0.5 + 0.5 * std::sin(0.7 * j));
  }
  music.duration_s = music.beat_times_s.back() + 0.2;
  return music;
}

}  // namespace

TEST_CASE("structure term: still the exact optimum, and junctions move onto bar and section starts",
          "[sync][plan][structure]") {
  const BeatGraph g = hand_made_graph();
  MusicBeats music = hand_made_music();
  music.bar_start_beats = {0, 2, 4, 6};
  music.sections = {{0, 4, -1}, {4, 3, -1}};
  for (double weight : {0.2, 1.0}) {
    PlanOptions options = exact_options();
    options.junction_weight = weight;
    INFO("junction weight " << weight);
    require_exact_optimum(g, music, options);
  }
  // On a larger graph a heavy weight leaves no junction off a bar start that a light one had.
  const BeatGraph big = random_graph(5, 24, 5, 11);
  MusicBeats song = steady_music(48, 0.5);
  for (int b = 0; b < 48; b += 4) song.bar_start_beats.push_back(b);
  song.sections = {{0, 16, -1}, {16, 16, -1}, {32, 16, -1}};
  auto off_bar = [&](double weight) {
    PlanOptions options = exact_options();
    options.junction_weight = weight;
    int count = 0;
    for (const PlanTransition& t : plan_dance(big, song, options).transitions) count += t.music_beat % 4 != 0 ? 1 : 0;
    return count;
  };
  const int free_count = off_bar(0.0);
  REQUIRE(free_count > 0);
  CHECK(off_bar(50.0) == 0);
}

TEST_CASE("repeat_sections: a repeated section dances its first occurrence's knots on its own beats",
          "[sync][plan][structure]") {
  for (unsigned seed : {1u, 2u, 3u}) {
    INFO("seed " << seed);
    const BeatGraph g = random_graph(4, 20, 4, seed);
    MusicBeats music = steady_music(33, 0.5);
    music.sections = {{0, 8, -1}, {8, 8, -1}, {16, 8, 0}, {24, 9, 1}};
    PlanOptions options = exact_options();
    const DancePlan free_plan = plan_dance(g, music, options);
    options.repeat_sections = true;
    const DancePlan plan = plan_dance(g, music, options);
    REQUIRE(plan.repeated_sections.size() == 2);
    const auto knots = knots_by_beat(plan);
    for (const PlanRepeat& r : plan.repeated_sections) {
      INFO("section " << r.section);
      const MusicSection& sec = music.sections[static_cast<std::size_t>(r.section)];
      const MusicSection& first = music.sections[static_cast<std::size_t>(sec.repeat_of)];
      // The copy starts a few beats in (the lead-in) and runs to the section's end, at the same offset.
      CHECK(r.first_beat - sec.first_beat == r.source_first_beat - first.first_beat);
      CHECK(r.first_beat - sec.first_beat <= 2);
      CHECK(r.first_beat + r.beats == sec.first_beat + 8);
      // Same knots (clip, source beat) at the same offsets, so the same source frames.
      for (int k = 0; k <= r.beats; ++k) {
        INFO("offset " << k);
        const auto a = knots.find(r.source_first_beat + k), b = knots.find(r.first_beat + k);
        REQUIRE((a == knots.end()) == (b == knots.end()));
        if (a != knots.end() && k < r.beats) CHECK(a->second == b->second);
      }
    }
    // Alignment holds: every knot on a music beat, every speed ratio within the band.
    for (const PlanSegment& seg : plan.segments)
      for (double r : seg.speed_ratios) {
        CHECK(r >= plan.min_speed_ratio * (1 - 1e-9));
        CHECK(r <= plan.max_speed_ratio * (1 + 1e-9));
      }
    CHECK(plan.segments.back().music_beats.back() == 32);
    // The constraint costs at most what it gains nothing from: never cheaper than the free optimum.
    CHECK(plan.total_cost >= free_plan.total_cost - 1e-9);
    CHECK(free_plan.repeated_sections.empty());
  }
}

TEST_CASE("sections must be ordered, disjoint spans repeating earlier ones", "[sync][plan][structure]") {
  const BeatGraph g = random_graph(2, 10, 3, 5);
  MusicBeats music = steady_music(8, 0.5);
  music.sections = {{0, 4, -1}, {2, 4, 0}};
  REQUIRE_THROWS_WITH(plan_dance(g, music, exact_options()), Catch::Contains("section 1 (first beat 2"));
  music.sections = {{0, 4, 1}, {4, 4, -1}};
  REQUIRE_THROWS_WITH(plan_dance(g, music, exact_options()), Catch::Contains("section 0"));
}

TEST_CASE("band material: source seconds that fit the speed band scale the variety weight", "[sync][plan][variety]") {
  // Music at 0.5 s per beat for 20 s. Clip 0 at the music's tempo (4 s of intervals), clip 1 at half its
  // period (2:1 fits: 2 s), clip 2 at double its period (only 1:2 fits: not counted), clip 3 one
  // fitting interval only (not a clip in band, its 0.5 s counted).
  auto grid = [](double period, int beats) {
    std::vector<double> t;
    for (int i = 0; i < beats; ++i) t.push_back(period * i);
    return t;
  };
  const std::vector<std::vector<double>> clips = {grid(0.5, 9), grid(0.25, 9), grid(1.0, 6), {0.0, 0.5, 1.6}};
  std::vector<std::vector<double>> energy;
  for (const auto& c : clips) energy.emplace_back(c.size(), 0.5);
  const BeatGraph g = tiny_graph(clips, energy, {});
  MusicBeats music;
  for (int i = 0; i <= 40; ++i) music.beat_times_s.push_back(0.5 * i);
  music.duration_s = 20.0;
  PlanOptions options = exact_options();
  options.variety = 2.0;
  const BandMaterial band = band_material(g, music, options);
  CHECK(band.clips_in_band == 2);
  CHECK(band.source_s_in_band == Approx(4.0 + 2.0 + 0.5));
  CHECK(band.variety_scale == Approx(6.5 / 20.0));
  CHECK(band.clip_budget_share == Approx(0.5));  // two clips in band may share the song
  // Plenty of material: the full weight.
  MusicBeats short_music = music;
  short_music.beat_times_s.resize(9);
  short_music.duration_s = 4.0;
  CHECK(band_material(g, short_music, options).variety_scale == Approx(1.0));
  CHECK(band_material(g, short_music, options).clip_budget_share == Approx(0.5));
  // The plan records the weight it planned with, and plan_variety_cost replays the same scaling.
  // Two clips at the tempo, 8 s of material for 20 s of music: they must be replayed, at 0.4 of the weight.
  std::vector<std::tuple<int, int, double>> jumps;
  for (int k = 2; k < 9; ++k) {
    jumps.emplace_back(k, 9 + k - 2, 0.05);
    jumps.emplace_back(9 + k, k - 2, 0.05);
  }
  const BeatGraph two = tiny_graph({grid(0.5, 9), grid(0.5, 9)}, {std::vector<double>(9, 0.5), std::vector<double>(9, 0.5)}, jumps);
  const DancePlan plan = plan_dance(two, music, options);
  CHECK(plan.variety_weight == Approx(2.0 * 8.0 / 20.0));
  CHECK(plan.band.clips_in_band == 2);
  CHECK(plan.total_cost == Approx(plan_cost(two, music, plan, options) + plan_variety_cost(two, music, plan, options)));
}

TEST_CASE("intensity following: per step and per section, from the plan's played material", "[sync][plan]") {
  // Clip 0 calm (energy quantile 0.1), clip 1 energetic (0.9); the music quiet for 4 beats, loud for 4.
  std::vector<double> beats;
  for (int i = 0; i < 6; ++i) beats.push_back(0.5 * i);
  const BeatGraph g = tiny_graph({beats, beats}, {std::vector<double>(6, 0.1), std::vector<double>(6, 0.9)}, {{4, 6, 0.1}});
  MusicBeats music;
  for (int i = 0; i < 9; ++i) {
    music.beat_times_s.push_back(0.5 * i);
    music.strength.push_back(i <= 4 ? 0.1 + 0.01 * i : 1.0 + 0.01 * i);
  }
  music.duration_s = 4.2;
  music.sections = {{0, 4, -1}, {4, 5, -1}};
  DancePlan follows;
  follows.segments = {{0, {0, 1, 2, 3, 4}, {0, 1, 2, 3, 4}, {}}, {1, {4, 5, 6, 7, 8}, {0, 1, 2, 3, 4}, {}}};
  const IntensityFollowing f = intensity_following(g, music, follows);
  REQUIRE(f.section_strength.size() == 2);
  CHECK(f.section_strength[0] < f.section_strength[1]);
  CHECK(f.section_energy[0] == Approx(0.1));
  CHECK(f.section_energy[1] == Approx(0.9));
  CHECK(f.step_rank_correlation > 0.8);
  // The other way round: calm material on the loud beats.
  DancePlan against = follows;
  against.segments[0].clip = 1;
  against.segments[1].clip = 0;
  const IntensityFollowing a = intensity_following(g, music, against);
  CHECK(a.section_energy[0] == Approx(0.9));
  CHECK(a.step_rank_correlation < -0.8);
  // Without strengths there is nothing to follow.
  music.strength.clear();
  CHECK(std::isnan(intensity_following(g, music, follows).step_rank_correlation));
}

namespace {

// A calm clip (energy quantile 0.1, beat confidence 1) and an energetic one (0.9, confidence 0.9), beats
// every 0.5 s, with cheap jumps between them at every beat; a song of 8 quiet and 8 loud beats whose
// strengths alternate inside each section, so the per-beat quantiles of the two sections overlap.
BeatGraph calm_and_energetic_clips() {
  std::vector<double> beats;
  for (int i = 0; i < 18; ++i) beats.push_back(0.5 * i);
  std::vector<std::tuple<int, int, double>> jumps;
  for (int b = 0; b < 18; ++b) {
    jumps.emplace_back(b, 18 + b, 0.05);
    jumps.emplace_back(18 + b, b, 0.05);
  }
  BeatGraph g = tiny_graph({beats, beats}, {std::vector<double>(18, 0.1), std::vector<double>(18, 0.9)}, jumps);
  g.clip_confidence = {1.0, 0.9};
  return g;
}

MusicBeats quiet_then_loud_song() {
  MusicBeats music;
  for (int j = 0; j < 17; ++j) {
    music.beat_times_s.push_back(0.5 * j);
    const double accent = j % 2 == 0 ? 0.4 : 0.0;
    music.strength.push_back(j < 8 ? 0.3 + accent : 0.35 + accent);
  }
  music.duration_s = 8.2;
  music.sections = {{0, 8, -1}, {8, 9, -1}};
  return music;
}

// Share of the music beat intervals of [first, last) played from `clip`.
double clip_share(const DancePlan& plan, int clip, int first, int last) {
  int beats = 0;
  for (const PlanSegment& seg : plan.segments)
    for (std::size_t k = 0; k + 1 < seg.music_beats.size(); ++k)
      if (seg.clip == clip && seg.music_beats[k] >= first && seg.music_beats[k] < last)
        beats += seg.music_beats[k + 1] - seg.music_beats[k];
  return static_cast<double>(beats) / (last - first);
}

}  // namespace

TEST_CASE("section intensity: the loud section dances the energetic clip, the quiet one the calm clip",
          "[sync][plan][intensity]") {
  const BeatGraph g = calm_and_energetic_clips();
  const MusicBeats music = quiet_then_loud_song();
  for (const bool exact : {true, false}) {
    INFO((exact ? "exact options" : "default options (variety on)"));
    PlanOptions off = exact ? exact_options() : PlanOptions{};
    off.section_intensity_weight = 0.0;
    // Without the term the per-beat intensity term cannot tell the sections apart and the clearer calm
    // clip plays throughout: the loud section is not the more energetic one. (With variety on, the calm
    // clip's budget of half the song makes the plan change clip somewhere either way.)
    const DancePlan flat = plan_dance(g, music, off);
    const IntensityFollowing f = intensity_following(g, music, flat);
    REQUIRE(f.section_pairs == 1);
    if (exact) {
      CHECK(f.section_pairs_ordered == 0);
      CHECK(clip_share(flat, 1, 8, 16) < 0.5);
    }
    PlanOptions on = off;
    on.section_intensity_weight = 1.0;
    const DancePlan plan = plan_dance(g, music, on);
    const IntensityFollowing i = intensity_following(g, music, plan);
    REQUIRE(i.section_target.size() == 2);
    CHECK(i.section_target[0] == 0.0);
    CHECK(i.section_target[1] == 1.0);
    CHECK(i.section_pairs_ordered == 1);
    CHECK(clip_share(plan, 0, 0, 8) >= 0.75);
    CHECK(clip_share(plan, 1, 8, 16) >= 0.75);
  }
}

TEST_CASE("section intensity: still the exact optimum; off with one section or sections equally loud",
          "[sync][plan][intensity]") {
  const BeatGraph g = hand_made_graph();
  MusicBeats music = hand_made_music();
  music.sections = {{0, 4, -1}, {4, 3, -1}};
  for (double weight : {0.5, 2.0}) {
    PlanOptions options = exact_options();
    options.section_intensity_weight = weight;
    INFO("section intensity weight " << weight);
    require_exact_optimum(g, music, options);
  }
  // Targets by rank of loudness: three sections, the middle one loudest, the first quietest.
  MusicBeats three = quiet_then_loud_song();
  three.strength = {0.1, 0.1, 0.2, 0.2, 0.9, 0.9, 1.0, 1.0, 0.5, 0.5, 0.6, 0.6, 0.5, 0.5, 0.6, 0.6, 0.5};
  three.sections = {{0, 4, -1}, {4, 4, -1}, {8, 9, -1}};
  DancePlan any;
  any.segments = {{0, {0, 16}, {0, 16}, {}}};
  const IntensityFollowing t = intensity_following(calm_and_energetic_clips(), three, any);
  REQUIRE(t.section_target.size() == 3);
  CHECK(t.section_target[0] == 0.0);
  CHECK(t.section_target[1] == 1.0);
  CHECK(t.section_target[2] == 0.5);
  // One section, or sections of equal loudness: no target, the same plan as without the term.
  const BeatGraph two = calm_and_energetic_clips();
  MusicBeats one = quiet_then_loud_song();
  one.sections = {{0, 17, -1}};
  MusicBeats equal = quiet_then_loud_song();
  for (std::size_t j = 0; j < equal.strength.size(); ++j) equal.strength[j] = j % 2 == 0 ? 0.7 : 0.3;
  equal.sections = {{0, 8, -1}, {8, 8, -1}};
  for (const MusicBeats* m : {&one, &equal}) {
    CHECK(intensity_following(two, *m, any).section_target.empty());
    PlanOptions off = exact_options(), on = exact_options();
    off.section_intensity_weight = 0.0;
    on.section_intensity_weight = 5.0;
    const DancePlan a = plan_dance(two, *m, off), b = plan_dance(two, *m, on);
    CHECK(a.total_cost == b.total_cost);
    REQUIRE(a.segments.size() == b.segments.size());
    for (std::size_t k = 0; k < a.segments.size(); ++k) {
      CHECK(a.segments[k].clip == b.segments[k].clip);
      CHECK(a.segments[k].source_beats == b.segments[k].source_beats);
    }
  }
}
