// Integration: the whole `cadence dance` pipeline (annotation index, music analysis, planning, warping,
// blending, BVH written and read back, alignment re-detected) on real clips and music.
#include <catch2/catch.hpp>

#include <filesystem>
#include <set>

#include "audio/analyze.h"
#include "motion/annotation.h"
#include "motion/bvh.h"
#include "sync/alignment.h"
#include "sync/dance.h"
#include "test_support.h"

using namespace cadence;
using namespace cadence::sync;
namespace fs = std::filesystem;

namespace {

struct Outcome {
  DanceResult result;
  AlignmentCheck check;
  int frames_read = 0;
  double music_duration_s = 0.0;
};

// Copies the clips matching `suffix` from `from` into a scratch database, annotates it, dances.
Outcome dance(const fs::path& from, const std::string& suffix, const fs::path& music_path, const test::TempDir& dir,
              const motion::Skeleton* skeleton = nullptr) {
  const fs::path db = dir / "db";
  fs::create_directories(db);
  for (const auto& entry : fs::directory_iterator(from)) {
    const std::string name = entry.path().filename().string();
    if (name.size() >= suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      fs::copy_file(entry.path(), db / name);
  }
  const motion::AnnotateResult annotated = motion::annotate_directory(db);
  const audio::MusicAnalysis analysis = audio::analyze_music(music_path);
  const MusicBeats music{analysis.beat_times_s, analysis.beat_strength, analysis.duration_s};
  Outcome out;
  out.music_duration_s = analysis.duration_s;
  out.result = synthesize_dance(load_clip_database(db, annotated.index, skeleton), music);
  motion::write_bvh(out.result.motion, dir / "dance.bvh");
  const motion::Motion written = motion::read_bvh(dir / "dance.bvh");
  out.frames_read = written.frame_count();
  AlignmentInputs inputs;
  inputs.output = &written;
  inputs.music_beats_s = music.beat_times_s;
  std::set<int> used;
  for (const PlanSegment& seg : out.result.plan.segments) {
    used.insert(seg.clip);
    inputs.speed_ratios.insert(inputs.speed_ratios.end(), seg.speed_ratios.begin(), seg.speed_ratios.end());
  }
  for (int c : used) inputs.sources.push_back(&out.result.database.clips[static_cast<std::size_t>(c)].motion);
  inputs.junction_times_s = out.result.junction_times_s;
  AlignmentCheckOptions options;
  options.junction_window_s = 0.5 * out.result.blend_window_s;
  out.check = check_alignment(inputs, options);
  return out;
}

void require_targets(const Outcome& o) {
  INFO(alignment_summary(o.check));
  REQUIRE(o.frames_read == o.result.motion.frame_count());
  REQUIRE(o.result.motion.duration_s() >= o.music_duration_s - 1e-9);
  REQUIRE(o.check.min_speed_ratio >= 0.8 - 1e-12);
  REQUIRE(o.check.max_speed_ratio <= 1.25 + 1e-12);
  REQUIRE(o.check.worst_junction_ratio <= 2.0);
  REQUIRE(o.check.stpca.alignment.share_matched >= 0.6);
  REQUIRE(o.check.stpca.above_chance >= 0.3);
}

}  // namespace

TEST_CASE("dance on the shared 22-joint clips meets the alignment targets", "[sync][dance][shared]") {
  CADENCE_REQUIRE_SHARED(shared);
  for (const char* song : {"dev_hiphop_90", "dev_house_120"}) {
    INFO(song);
    test::TempDir dir;
    const Outcome o = dance(shared / "data" / "bvh", "_poses.bvh", shared / "data" / "audio" / (std::string(song) + ".wav"), dir);
    WARN(song << ": " << alignment_summary(o.check));
    require_targets(o);
  }
}

// The bundled demo as examples/demo.sh runs it: the salsa clip's rig (cmu_60_01, --skeleton), so the
// other three clips (another rig) are skipped with warnings.
TEST_CASE("dance on the bundled example database and music meets the alignment targets", "[sync][dance][example]") {
  test::TempDir dir;
  const fs::path db = test::source_dir() / "examples" / "db";
  const motion::Motion salsa = motion::read_bvh(db / "cmu_60_01.bvh");
  const Outcome o = dance(db, ".bvh", test::source_dir() / "examples" / "music" / "dev_hiphop_90.wav", dir,
                          &salsa.skeleton);
  WARN("bundled example: " << alignment_summary(o.check));
  REQUIRE(o.result.database.warnings.size() == 3);  // 02_01, 05_06, 131_01: other rigs
  require_targets(o);
}
