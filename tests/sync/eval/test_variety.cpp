// Variety metrics (sync/eval/variety.h) on played frames whose repeats are known by construction.
#include <catch2/catch.hpp>

#include <vector>

#include "core/error.h"
#include "sync/eval/variety.h"

namespace {

using cadence::sync::PlayedFrame;

// n frames of segment `segment`, clip `clip`, source times start_s + i * step_s.
void play(std::vector<PlayedFrame>& out, int segment, int clip, double start_s, int n, double step_s = 0.1) {
  for (int i = 0; i < n; ++i) out.push_back({segment, clip, start_s + i * step_s});
}

}  // namespace

TEST_CASE("variety: repeats are frames an earlier segment played", "[sync][variety]") {
  std::vector<PlayedFrame> frames;
  play(frames, 0, 0, 0.0, 10);   // clip 0, 0.0-0.9 s
  play(frames, 1, 1, 0.0, 10);   // clip 1, new
  play(frames, 2, 0, 0.5, 10);   // clip 0, 0.5-1.4 s: 0.5-0.9 (5 frames) repeat segment 0
  play(frames, 3, 1, 2.0, 5);    // clip 1, new material
  const auto m = cadence::sync::measure_variety(frames, 0.1, 0.01);
  CHECK(m.distinct_clips == 2);
  CHECK(m.top_clip == 0);
  CHECK(m.top_clip_share == Approx(20.0 / 35.0));
  CHECK(m.repeated_source_share == Approx(5.0 / 35.0));
  CHECK(m.longest_repeat_s == Approx(0.5));
}

TEST_CASE("variety: a loop of one clip is all repeats after its first pass", "[sync][variety]") {
  std::vector<PlayedFrame> frames;
  for (int k = 0; k < 4; ++k) play(frames, k, 0, 0.0, 10);
  const auto m = cadence::sync::measure_variety(frames, 1.0 / 30.0, 0.01);
  CHECK(m.distinct_clips == 1);
  CHECK(m.top_clip_share == 1.0);
  CHECK(m.repeated_source_share == Approx(0.75));
  CHECK(m.longest_repeat_s == Approx(30.0 / 30.0));
}

TEST_CASE("variety: a slowed segment showing one source frame twice does not repeat itself", "[sync][variety]") {
  std::vector<PlayedFrame> frames;
  play(frames, 0, 0, 0.0, 10, 0.05);
  frames.push_back(frames.back());
  frames.back().segment = 0;
  play(frames, 1, 0, 5.0, 10);
  const auto m = cadence::sync::measure_variety(frames, 0.1, 0.0);
  CHECK(m.repeated_source_share == 0.0);
  CHECK(m.longest_repeat_s == 0.0);
}

TEST_CASE("variety: bad inputs are named", "[sync][variety]") {
  std::vector<PlayedFrame> frames;
  play(frames, 1, 0, 0.0, 2);
  play(frames, 0, 0, 0.0, 2);
  REQUIRE_THROWS_WITH(cadence::sync::measure_variety(frames, 0.1, 0.0), Catch::Contains("decrease at output frame 2"));
  REQUIRE_THROWS_WITH(cadence::sync::measure_variety(frames, 0.0, 0.0), Catch::Contains("frame_time_s=0"));
  REQUIRE_THROWS_WITH(cadence::sync::measure_variety(frames, 0.1, -1.0), Catch::Contains("tolerance_s=-1"));
  const auto empty = cadence::sync::measure_variety({}, 0.1, 0.0);
  CHECK(empty.distinct_clips == 0);
  CHECK(empty.top_clip == -1);
}
