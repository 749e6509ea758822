// The motion database index: annotate a directory of synthetic BVH clips, JSON round trip, re-use.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "motion/annotation.h"
#include "motion/bvh.h"
#include "synthetic_legs.h"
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
  CHECK(walk.beats.curve.size() == 0);  // the per-frame arrays are not kept (nor written to the index)
  CHECK(walk.beats.frame_windows_s.size() == 0);
  CHECK(walk.beats.window_s > 0.0);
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
  AnnotateOptions by_roles = again;
  by_roles.beats.points = BeatPoints::roles;
  const AnnotateResult fourth = annotate_directory(dir.path, by_roles);
  CHECK(fourth.annotated == 2);
  CHECK(fourth.index.points == BeatPoints::roles);
  CHECK(index_from_json(index_to_json(fourth.index), "i.json").points == BeatPoints::roles);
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

namespace {

// "prefix" + number + suffix (built by appending: `"x" + std::to_string(i)` trips GCC 12's false
// -Wrestrict positive).
std::string numbered(const char* prefix, int number, const char* suffix = "") {
  std::string out(prefix);
  out.append(std::to_string(number)).append(suffix);
  return out;
}

// A directory of 12 small clips (one broken), with varying strides and frame rates.
void write_shard_database(const fs::path& dir) {
  for (int i = 0; i < 11; ++i)
    write_text(dir / numbered("d", i % 3) / numbered("clip", i, ".bvh"),
               swing_bvh(i % 2 ? 30.0 : 60.0, 3.0 + 0.25 * i, 0.8 + 0.05 * i));
  write_text(dir / "broken.bvh", "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n");
}

MotionIndex annotate_shard(const fs::path& dir, int index, int count, double window_s = 0.0) {
  AnnotateOptions o;
  o.jobs = 2;
  o.shard_index = index;
  o.shard_count = count;
  o.beats.window_s = window_s;
  return annotate_directory(dir, o).index;
}

}  // namespace

TEST_CASE("shards 1..4 merged give the single run's index, bit for bit", "[motion][annotation][shard]") {
  test::TempDir dir;
  write_shard_database(dir.path);
  const std::string single = index_to_json(annotate_directory(dir.path).index);
  for (int count = 1; count <= 4; ++count) {
    std::vector<MotionIndex> parts;
    std::vector<std::string> names;
    std::size_t clips = 0;
    for (int i = count - 1; i >= 0; --i) {  // any order of the parts
      parts.push_back(annotate_shard(dir.path, i, count));
      names.push_back(numbered("part-", i, ".json"));
      CHECK(parts.back().shard.count == count);
      for (const ClipAnnotation& c : parts.back().clips) CHECK(shard_of(c.path, count) == i);
      clips += parts.back().clips.size();
      // Through the part's JSON, as the CLI reads it.
      parts.back() = index_from_json(index_to_json(parts.back()), names.back());
    }
    INFO("shards " << count);
    CHECK(clips == 12);
    CHECK(index_to_json(merge_index_parts(parts, names)) == single);
  }
}

TEST_CASE("a file's shard depends on its path alone", "[motion][annotation][shard]") {
  CHECK(shard_of("a/b.bvh", 1) == 0);
  int spread[4] = {0, 0, 0, 0};
  for (int i = 0; i < 400; ++i) {
    const std::string path = numbered("d/", i, ".bvh");
    const int s = shard_of(path, 4);
    REQUIRE(s >= 0);
    REQUIRE(s < 4);
    CHECK(shard_of(path, 4) == s);  // deterministic
    ++spread[s];
  }
  for (int n : spread) CHECK(n > 60);  // roughly even: 100 expected
  // Adding files moves none of the others: the shard of a path is computed from that path only.
  test::TempDir dir;
  write_shard_database(dir.path);
  const MotionIndex before = annotate_shard(dir.path, 1, 3);
  write_text(dir / "d9/new.bvh", swing_bvh(30, 3.0, 1.0));
  const MotionIndex after = annotate_shard(dir.path, 1, 3);
  for (const ClipAnnotation& c : before.clips) CHECK(after.find(c.path) != nullptr);
  CHECK(after.clips.size() - before.clips.size() == (shard_of("d9/new.bvh", 3) == 1 ? 1u : 0u));
}

TEST_CASE("merge refuses parts that do not make one whole run", "[motion][annotation][shard]") {
  test::TempDir dir, other;
  write_shard_database(dir.path);
  write_shard_database(other.path);
  const MotionIndex p0 = annotate_shard(dir.path, 0, 2), p1 = annotate_shard(dir.path, 1, 2);
  auto merge = [](std::vector<MotionIndex> parts) {
    std::vector<std::string> names;
    for (std::size_t i = 0; i < parts.size(); ++i) names.push_back(numbered("p", static_cast<int>(i), ".json"));
    return merge_index_parts(parts, names);
  };
  CHECK(merge({p0, p1}).clips.size() == 12);
  CHECK_THROWS_WITH(merge({}), Catch::Contains("no parts"));
  CHECK_THROWS_WITH(merge({p0}), Catch::Contains("missing shard(s) 1/2"));
  CHECK_THROWS_WITH(merge({p0, p0, p1}), Catch::Contains("p1.json: shard 0/2 overlaps p0.json"));
  CHECK_THROWS_WITH(merge({p0, annotate_shard(dir.path, 1, 2, 0.5)}),
                    Catch::Contains("p1.json: options (method stpca, window_s 0.5, points joints) differs"));
  CHECK_THROWS_WITH(merge({p0, annotate_shard(other.path, 1, 2)}), Catch::Contains("p1.json: directory"));
  CHECK_THROWS_WITH(merge({p0, annotate_shard(dir.path, 1, 3)}), Catch::Contains("p1.json: shard count 3"));
  CHECK_THROWS_WITH(merge({p0, annotate_directory(dir.path).index}), Catch::Contains("p1.json: not a shard part"));
  MotionIndex moved = p1;  // a clip in the wrong part (an edited or mislabelled part)
  moved.clips.push_back(p0.clips.at(0));
  CHECK_THROWS_WITH(merge({p0, moved}), Catch::Contains("belongs to shard 0/2, not 1/2"));
  MotionIndex twice = p0;
  twice.clips.push_back(p0.clips.at(0));
  CHECK_THROWS_WITH(merge({twice, p1}), Catch::Contains("is also in p0.json"));

  // The shard is part of the JSON; a bad one is refused on reading.
  std::string text = index_to_json(p1);
  REQUIRE(text.find("\"index\": 1") != std::string::npos);
  text.replace(text.find("\"index\": 1"), 10, "\"index\": 5");
  CHECK_THROWS_WITH(index_from_json(text, "p.json"), Catch::Contains("p.json") && Catch::Contains("index.shard"));
}

TEST_CASE("annotate rejects a shard outside 0 <= I < N", "[motion][annotation][shard]") {
  test::TempDir dir;
  AnnotateOptions o;
  o.shard_index = 2;
  o.shard_count = 2;
  CHECK_THROWS_AS(annotate_directory(dir.path, o), ParameterError);
  o.shard_index = -1;
  CHECK_THROWS_AS(annotate_directory(dir.path, o), ParameterError);
}

TEST_CASE("the streamed index is the whole document's dump, an empty index too", "[motion][annotation]") {
  test::TempDir dir;
  write_shard_database(dir.path);
  for (const MotionIndex& index : {annotate_directory(dir.path).index, MotionIndex{}, annotate_shard(dir.path, 0, 3)}) {
    std::ostringstream out;
    write_index(index, out);
    CHECK(out.str() == nlohmann::json::parse(out.str()).dump(1) + "\n");  // one document, nlohmann's layout
    CHECK(index_to_json(index_from_json(out.str(), "i.json")) == out.str());
  }
}

TEST_CASE("streamed annotation hands clips over in path order through a bounded window", "[motion][annotation]") {
  test::TempDir dir;
  for (int i = 0; i < 150; ++i)  // more files than the window holds, of varying sizes
    write_text(dir / numbered("c", i % 7) / numbered("", i, ".bvh"), swing_bvh(30, 1.0 + 0.1 * (i % 5), 0.9));
  write_text(dir / "c3/broken.bvh", "HIERARCHY\n");
  const AnnotateResult whole = annotate_directory(dir.path);
  AnnotateOptions o;
  o.jobs = 3;
  std::ostringstream out;
  IndexWriter writer{out};
  std::vector<std::string> paths;
  o.on_clip = [&](const ClipAnnotation& clip) {
    paths.push_back(clip.path);
    writer.add(clip);
  };
  const AnnotateResult streamed = annotate_directory(dir.path, o);
  writer.finish(streamed.index);
  CHECK(streamed.index.clips.empty());
  CHECK(streamed.annotated == 150);
  CHECK(streamed.failed == 1);
  REQUIRE(paths.size() == 151);
  CHECK(std::is_sorted(paths.begin(), paths.end()));
  CHECK(out.str() == index_to_json(whole.index));
}

namespace {

// The synthetic biped (synthetic_legs.h) at 60 fps, its left leg still (that foot planted all clip long)
// and its right hip and knee flexing for the first half of every second (that foot planted in the
// second half: frames 30-60, 90-120, ...).
Motion stepping_biped(int frames) {
  Motion m = test::still_clip(test::biped(), frames, 1.0 / 60.0);
  for (int f = 0; f < frames; ++f) {
    const double lift = std::max(0.0, std::sin(2.0 * std::numbers::pi * f / 60.0));
    test::set_rotation(m, f, 5, Eigen::AngleAxisd(-0.6 * lift, Eigen::Vector3d::UnitX()).toRotationMatrix());  // right hip
    test::set_rotation(m, f, 6, Eigen::AngleAxisd(0.9 * lift, Eigen::Vector3d::UnitX()).toRotationMatrix());   // right knee
  }
  return m;
}

void require_same_contacts(const ClipContacts& a, const ClipContacts& b) {
  CHECK(a.up == b.up);
  CHECK(a.metres_per_unit == Approx(b.metres_per_unit).epsilon(1e-12));
  REQUIRE(a.feet.size() == b.feet.size());
  for (std::size_t k = 0; k < a.feet.size(); ++k) {
    CHECK(a.feet[k].leg.name == b.feet[k].leg.name);
    CHECK(a.feet[k].leg.ankle == b.feet[k].leg.ankle);
    CHECK(a.feet[k].leg.toe_point == b.feet[k].leg.toe_point);
    REQUIRE(a.feet[k].contacts.size() == b.feet[k].contacts.size());
    for (std::size_t c = 0; c < a.feet[k].contacts.size(); ++c) {
      CHECK(a.feet[k].contacts[c].first_frame == b.feet[k].contacts[c].first_frame);
      CHECK(a.feet[k].contacts[c].last_frame == b.feet[k].contacts[c].last_frame);
    }
  }
}

}  // namespace

TEST_CASE("the index carries each clip's foot contacts; a version 3 index loads without them", "[motion][annotation][contacts]") {
  test::TempDir dir;
  constexpr int kFrames = 301;
  write_bvh(stepping_biped(kFrames), dir / "step.bvh");
  const AnnotateResult result = annotate_directory(dir.path);
  REQUIRE(result.index.clips.size() == 1);
  const ClipAnnotation& clip = result.index.clips[0];
  REQUIRE(clip.error.empty());
  REQUIRE(clip.contacts.has_value());
  const ClipContacts& c = *clip.contacts;
  CHECK(c.up == Axis::Y);
  CHECK(c.frame_count == kFrames);
  REQUIRE(c.feet.size() == 2);
  const FootContacts& left = c.feet[0].leg.name == "lankle" ? c.feet[0] : c.feet[1];
  const FootContacts& right = c.feet[0].leg.name == "lankle" ? c.feet[1] : c.feet[0];
  CHECK(right.leg.name == "rankle");
  // The planted left foot: one contact over the whole clip.
  REQUIRE(left.contacts.size() == 1);
  CHECK(left.contacts[0].first_frame == 0);
  CHECK(left.contacts[0].last_frame == kFrames - 1);
  // The stepping right foot: frames 30-60 of each second, ends within 70 ms (5 frames).
  REQUIRE(right.contacts.size() == 5);
  for (std::size_t k = 0; k < 5; ++k) {
    CAPTURE(k, right.contacts[k].first_frame, right.contacts[k].last_frame);
    CHECK(std::abs(right.contacts[k].first_frame - (30 + 60 * static_cast<int>(k))) <= 5);
    if (k < 4) CHECK(std::abs(right.contacts[k].last_frame - (60 + 60 * static_cast<int>(k))) <= 5);
  }
  // The detector's own answer on the clip as read, and the JSON round trip.
  require_same_contacts(c, detect_contacts(read_bvh(dir / "step.bvh")));
  const MotionIndex loaded = index_from_json(index_to_json(result.index), "i.json");
  CHECK(loaded.schema_version == kIndexSchemaVersion);
  REQUIRE(loaded.clips[0].contacts.has_value());
  require_same_contacts(*loaded.clips[0].contacts, c);
  CHECK(loaded.clips[0].contacts->ground_height == c.ground_height);
  CHECK(index_to_json(loaded) == index_to_json(result.index));

  // Version 3 (no "contacts"): read, contacts unknown; annotate does not re-use its clips.
  nlohmann::json v3 = nlohmann::json::parse(index_to_json(result.index));
  v3["schema_version"] = 3;
  v3["clips"][0].erase("contacts");
  const MotionIndex old = index_from_json(v3.dump(), "v3.json");
  CHECK(old.schema_version == 3);
  CHECK_FALSE(old.clips[0].contacts.has_value());
  AnnotateOptions again;
  again.previous = &old;
  const AnnotateResult refreshed = annotate_directory(dir.path, again);
  CHECK(refreshed.reused == 0);
  CHECK(refreshed.annotated == 1);
  CHECK(refreshed.index.schema_version == kIndexSchemaVersion);
  REQUIRE(refreshed.index.clips[0].contacts.has_value());
  again.previous = &result.index;
  CHECK(annotate_directory(dir.path, again).reused == 1);
  v3["schema_version"] = 2;
  REQUIRE_THROWS_WITH(index_from_json(v3.dump(), "v2.json"), Catch::Contains("v2.json") && Catch::Contains("schema_version"));

  // Malformed contacts name the field.
  nlohmann::json bad = nlohmann::json::parse(index_to_json(result.index));
  bad["clips"][0]["contacts"]["feet"][1]["intervals"].push_back({0, 1});
  REQUIRE_THROWS_WITH(index_from_json(bad.dump(), "bad.json"),
                      Catch::Contains("bad.json") && Catch::Contains("clips[0].contacts.feet[1].intervals[5]"));
  bad = nlohmann::json::parse(index_to_json(result.index));
  bad["clips"][0]["contacts"]["up"] = "W";
  REQUIRE_THROWS_WITH(index_from_json(bad.dump(), "bad.json"), Catch::Contains("clips[0].contacts.up"));
}
