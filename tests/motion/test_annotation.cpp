// The motion database index: annotate a directory of synthetic BVH clips, JSON round trip, re-use.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>

#include <catch2/catch.hpp>

#include "core/error.h"
#include "motion/annotation.h"
#include "motion/bvh.h"
#include "test_support.h"

using namespace cadence;
using namespace cadence::motion;
namespace fs = std::filesystem;

namespace {

// Hips + two legs + two arms swinging in antiphase with a full cycle of `stride_s` (two beats).
std::string swing_bvh(double fps, double duration_s, double stride_s) {
  std::ostringstream s;
  s << "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n";
  for (const char* side : {"Left", "Right"}) {
    const double x = side[0] == 'L' ? 10 : -10;
    s << "  JOINT " << side << "UpLeg\n  {\n    OFFSET " << x << " -5 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
      << "    JOINT " << side << "Leg\n    {\n      OFFSET 0 -40 0\n      CHANNELS 3 Zrotation Xrotation Yrotation\n"
      << "      End Site\n      {\n        OFFSET 0 -40 0\n      }\n    }\n  }\n";
    s << "  JOINT " << side << "Arm\n  {\n    OFFSET " << 1.5 * x << " 50 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
      << "    End Site\n    {\n      OFFSET 0 -50 0\n    }\n  }\n";
  }
  s << "}\nMOTION\n";
  const int frames = static_cast<int>(std::lround(duration_s * fps)) + 1;
  s << "Frames: " << frames << "\nFrame Time: " << 1.0 / fps << "\n";
  for (int f = 0; f < frames; ++f) {
    const double t = f / fps;
    const double a = 25.0 * std::sin(2.0 * std::numbers::pi * t / stride_s);
    const double knee = 10.0 + 10.0 * std::cos(2.0 * std::numbers::pi * t / stride_s);
    s << 0 << " " << 90 << " " << 50.0 * t << " 0 0 0";  // walking forward along Z
    s << " 0 " << a << " 0 0 " << knee << " 0 0 " << -a << " 0";    // left leg, left knee, left arm
    s << " 0 " << -a << " 0 0 " << 20.0 - knee << " 0 0 " << a << " 0\n";  // right
  }
  return s.str();
}

void write_text(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary);
  out << text;
}

}  // namespace

TEST_CASE("a synthetic BVH walk: beats through BVH and FK at the known step rate", "[motion][annotation]") {
  for (double fps : {30.0, 120.0}) {
    const Motion m = parse_bvh(swing_bvh(fps, 10.0, 1.2), "walk.bvh");
    const MotionBeats b = detect_motion_beats(m);
    INFO("fps " << fps);
    CHECK(b.tempo_bpm == Approx(100.0).epsilon(0.02));
    CHECK(b.beat_frames.size() >= 14);
  }
}

TEST_CASE("annotate a directory: clips, a failure, JSON round trip, parallel equals serial",
          "[motion][annotation]") {
  test::TempDir dir;
  write_text(dir / "walk.bvh", swing_bvh(60, 8.0, 1.2));
  write_text(dir / "sub/run.BVH", swing_bvh(30, 8.0, 0.75));
  write_text(dir / "sub/broken.bvh", "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n");
  write_text(dir / "notes.txt", "not a clip");

  AnnotateOptions serial;
  serial.jobs = 1;
  const AnnotateResult one = annotate_directory(dir.path, serial);
  REQUIRE(one.index.clips.size() == 3);
  CHECK(one.failed == 1);
  CHECK(one.annotated == 2);
  CHECK(one.reused == 0);
  CHECK(one.index.failure_count() == 1);
  CHECK(one.index.clips[0].path == "sub/broken.bvh");  // sorted, relative, '/' separated
  CHECK(one.index.clips[1].path == "sub/run.BVH");
  CHECK(one.index.clips[2].path == "walk.bvh");
  CHECK_THAT(one.index.clips[0].error, Catch::Contains("broken.bvh"));
  const ClipAnnotation& walk = one.index.clips[2];
  CHECK(walk.error.empty());
  CHECK(walk.frames == 481);
  CHECK(walk.fps == Approx(60.0));
  CHECK(walk.duration_s == Approx(8.0));
  CHECK(walk.joint_names.size() == 7);
  CHECK(walk.size_bytes == fs::file_size(dir / "walk.bvh"));
  CHECK(walk.beats.tempo_bpm == Approx(100.0).epsilon(0.02));
  CHECK(one.index.clips[1].beats.tempo_bpm == Approx(160.0).epsilon(0.02));
  CHECK(walk.beats.curve.size() == 0);
  CHECK(walk.skeleton_signature == one.index.clips[1].skeleton_signature);  // same rig
  CHECK(walk.content_hash != one.index.clips[1].content_hash);

  AnnotateOptions parallel;
  parallel.jobs = 3;
  int calls = 0;
  parallel.progress = [&](int done, int total) {
    ++calls;
    CHECK(done <= total);
  };
  const AnnotateResult many = annotate_directory(dir.path, parallel);
  CHECK(calls == 3);
  CHECK(index_to_json(many.index) == index_to_json(one.index));

  const fs::path index_path = dir / "index.json";
  save_index(one.index, index_path);
  const MotionIndex loaded = load_index(index_path);
  CHECK(index_to_json(loaded) == index_to_json(one.index));
  REQUIRE(loaded.find("walk.bvh") != nullptr);
  CHECK(loaded.find("walk.bvh")->beats.beat_frames == walk.beats.beat_frames);
  CHECK(loaded.find("missing.bvh") == nullptr);
}

TEST_CASE("annotate re-uses unchanged clips and re-reads changed ones", "[motion][annotation]") {
  test::TempDir dir;
  write_text(dir / "a.bvh", swing_bvh(30, 6.0, 1.2));
  write_text(dir / "b.bvh", swing_bvh(30, 6.0, 1.0));
  const AnnotateResult first = annotate_directory(dir.path);
  REQUIRE(first.annotated == 2);

  AnnotateOptions again;
  again.previous = &first.index;
  const AnnotateResult second = annotate_directory(dir.path, again);
  CHECK(second.reused == 2);
  CHECK(second.annotated == 0);

  // Same bytes, new mtime: re-used through the content hash. New bytes: annotated again.
  fs::last_write_time(dir / "a.bvh", fs::last_write_time(dir / "a.bvh") + std::chrono::seconds(5));
  write_text(dir / "b.bvh", swing_bvh(30, 6.0, 0.8));
  fs::last_write_time(dir / "b.bvh", fs::last_write_time(dir / "b.bvh") + std::chrono::seconds(5));
  again.previous = &second.index;
  const AnnotateResult third = annotate_directory(dir.path, again);
  CHECK(third.reused == 1);
  CHECK(third.annotated == 1);
  CHECK(third.index.find("a.bvh")->mtime_ns != second.index.find("a.bvh")->mtime_ns);
  CHECK(third.index.find("b.bvh")->beats.tempo_bpm == Approx(150.0).epsilon(0.02));

  // Other options: nothing is re-used.
  again.beats.window_s = 1.0;
  CHECK(annotate_directory(dir.path, again).annotated == 2);
}

TEST_CASE("index validation names the file and the field", "[motion][annotation]") {
  test::TempDir dir;
  REQUIRE_THROWS_AS(load_index(dir / "absent.json"), IoError);
  write_text(dir / "bad.json", "{ not json");
  REQUIRE_THROWS_WITH(load_index(dir / "bad.json"), Catch::Contains("bad.json") && Catch::Contains("JSON"));
  write_text(dir / "v9.json", R"({"schema":"cadence-motion-index","schema_version":9,"options":{},"clips":[]})");
  REQUIRE_THROWS_WITH(load_index(dir / "v9.json"), Catch::Contains("schema_version"));

  MotionIndex index;
  ClipAnnotation clip = annotate_text(swing_bvh(30, 4.0, 1.2), "c.bvh", {});
  clip.path = "c.bvh";
  index.clips.push_back(clip);
  std::string text = index_to_json(index);
  const std::string key = "\"beat_period_s\": ";
  const auto at = text.find(key);
  REQUIRE(at != std::string::npos);
  text.insert(at + key.size(), "\"fast\", \"was\": ");
  REQUIRE_THROWS_WITH(index_from_json(text, "idx.json"),
                      Catch::Contains("idx.json") && Catch::Contains("clips[0].beat_period_s"));
  REQUIRE_THROWS_AS(annotate_directory(dir / "absent"), IoError);
}
