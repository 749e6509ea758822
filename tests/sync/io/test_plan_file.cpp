#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <string>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "sync/io/plan_file.h"
#include "sync/preview/report.h"
#include "sync/synth/dance.h"
#include "sync/synthetic.h"
#include "test_support.h"

using namespace cadence;
using namespace cadence::sync;
using Catch::Matchers::Contains;
using nlohmann::json;

TEST_CASE("the plan file reads back what dance_plan_json wrote", "[sync][plan_file]") {
  const motion::Skeleton skeleton = test::stick_skeleton("ZXY");
  std::vector<ClipInput> inputs;
  for (const auto& [name, period, phase] : {std::tuple{"a.bvh", 0.50, 0.1}, std::tuple{"b.bvh", 0.56, 0.25}}) {
    ClipInput in;
    in.name = name;
    in.motion = test::swing_motion(skeleton, period, 10.0, 60.0, phase, 1.0);
    in.beat_times_s = test::swing_beats(period, 10.0, phase);
    inputs.push_back(std::move(in));
  }
  MusicBeats music;
  for (int i = 0; i < 30; ++i) music.beat_times_s.push_back(0.4 + 0.52 * i), music.strength.push_back(1.0);
  music.duration_s = music.beat_times_s.back() + 0.5;
  const DanceResult dance = synthesize_dance(select_usable_clips(inputs), music);
  REQUIRE(dance.plan.segments.size() >= 2);

  test::TempDir dir;
  const auto path = dir / "plan.json";
  { std::ofstream(path) << dance_plan_json(dance, music, {}); }
  const ReportPlan read = read_report_plan(path);
  const ReportPlan direct = report_plan_from_dance(dance, music);
  REQUIRE(read.segments.size() == direct.segments.size());
  for (std::size_t i = 0; i < read.segments.size(); ++i) {
    CHECK(read.segments[i].clip == direct.segments[i].clip);
    CHECK(read.segments[i].source_first_frame == direct.segments[i].source_first_frame);
    CHECK(read.segments[i].source_last_frame == direct.segments[i].source_last_frame);
    CHECK(read.segments[i].start_s == direct.segments[i].start_s);
    CHECK(read.segments[i].last_music_beat == direct.segments[i].last_music_beat);
  }
  REQUIRE(read.speed.size() == direct.speed.size());
  CHECK(read.band_min == direct.band_min);
  CHECK(read.junctions.junction_times_s == dance.junction_times_s);
  CHECK(read.junctions.window_s == dance.junction_window_s);
  CHECK(read.junctions.window_s == 0.5 * dance.blend_window_s);
  CHECK(read.junctions.source_p99_acceleration == dance.source_p99_acceleration);
  CHECK(dance.source_p99_acceleration > 0.0);
}

TEST_CASE("read_report_plan reads the plan JSON of cadence dance", "[sync][plan_file]") {
  cadence::test::TempDir dir;
  const json plan = {
      {"schema", "cadence-dance-plan"},
      {"schema_version", 1},
      {"speed_band", {0.8, 1.25}},
      {"segments",
       {{{"clip", "a.bvh"}, {"source_first_frame", 0}, {"source_last_frame", 240}, {"music_beat_first", 0},
         {"music_beat_last", 2}, {"output_start_s", 0.0}, {"output_end_s", 1.25},
         {"music_beat_times_s", {0.25, 0.75, 1.25}}, {"speed_ratios", {0.9, 1.2}}},
        {{"clip", "b.bvh"}, {"source_first_frame", 30}, {"source_last_frame", 200}, {"music_beat_first", 2},
         {"music_beat_last", 3}, {"output_start_s", 1.25}, {"output_end_s", 2.0},
         {"music_beat_times_s", {1.25, 1.75}}, {"speed_ratios", {1.0}}}}},
      {"transitions", {{{"music_beat", 2}, {"cost", 0.3}}}}};
  const auto path = dir / "plan.json";
  { std::ofstream(path) << plan.dump(2); }
  const ReportPlan p = read_report_plan(path);
  REQUIRE(p.segments.size() == 2);
  CHECK(p.segments[1].clip == "b.bvh");
  CHECK(p.segments[1].source_first_frame == 30);
  CHECK(p.segments[1].first_music_beat == 2);
  CHECK(std::isnan(p.segments[0].transition_cost));
  CHECK(p.segments[1].transition_cost == Approx(0.3));
  REQUIRE(p.speed.size() == 3);
  CHECK(p.speed[1].start_s == Approx(0.75));
  CHECK(p.speed[1].end_s == Approx(1.25));
  CHECK(p.speed[1].ratio == Approx(1.2));
  CHECK(p.band_max == Approx(1.25));

  json bad = plan;
  bad["segments"][1]["output_start_s"] = "soon";
  { std::ofstream(path) << bad.dump(); }
  REQUIRE_THROWS_AS(read_report_plan(path), ParseError);
  REQUIRE_THROWS_WITH(read_report_plan(path), Contains("plan.json: segments[1].output_start_s: expected a number"));
  bad = plan;
  bad["segments"][0]["speed_ratios"] = {0.9};
  { std::ofstream(path) << bad.dump(); }
  REQUIRE_THROWS_WITH(read_report_plan(path), Contains("segments[0].speed_ratios: 1 ratios for 3 knots"));
  { std::ofstream(path) << "{\n  \"schema\": \"cadence-dance-plan\",\n  oops\n}\n"; }
  REQUIRE_THROWS_WITH(read_report_plan(path), Contains("plan.json:3: not valid JSON"));
  REQUIRE_THROWS_AS(read_report_plan(dir / "missing.json"), IoError);
}

