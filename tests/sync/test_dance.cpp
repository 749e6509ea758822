#include <catch2/catch.hpp>

#include <cmath>

#include "core/error.h"
#include "motion/bvh.h"
#include "motion/motion_beats.h"
#include "motion/rotation.h"
#include "sync/alignment.h"
#include "sync/dance.h"
#include "synthetic.h"
#include "test_support.h"

using namespace cadence;
using namespace cadence::sync;

namespace {

std::vector<ClipInput> synthetic_inputs() {
  const motion::Skeleton skeleton = test::stick_skeleton("ZXY");
  std::vector<ClipInput> inputs;
  auto add = [&](const std::string& name, const motion::Skeleton& s, double period, double duration, double phase,
                 double amplitude) {
    ClipInput in;
    in.name = name;
    in.motion = test::swing_motion(s, period, duration, 60.0, phase, amplitude);
    in.beat_times_s = test::swing_beats(period, duration, phase);
    inputs.push_back(std::move(in));
  };
  add("a.bvh", skeleton, 0.50, 10.0, 0.1, 1.0);
  add("b.bvh", skeleton, 0.56, 8.0, 0.25, 0.6);
  add("c.bvh", skeleton, 0.46, 8.0, 0.0, 1.4);
  motion::Skeleton other = skeleton;
  other.names[4] = "Skull";
  add("other_rig.bvh", other, 0.5, 6.0, 0.0, 1.0);
  return inputs;
}

MusicBeats synthetic_music(double period_s, int beats, double first_s = 0.4) {
  MusicBeats music;
  for (int i = 0; i < beats; ++i) {
    // A slight accelerando: the tempo rises by 6 % over the song.
    const double t = first_s + period_s * i * (1.0 - 0.03 * i / beats);
    music.beat_times_s.push_back(t);
    music.strength.push_back(i % 4 == 0 ? 1.0 : i % 2 == 0 ? 0.6 : 0.3);
  }
  music.duration_s = music.beat_times_s.back() + 0.5;
  return music;
}

}  // namespace

TEST_CASE("clips on another skeleton are skipped with a warning naming them", "[sync][dance]") {
  const ClipDatabase db = select_usable_clips(synthetic_inputs());
  REQUIRE(db.clips.size() == 3);
  REQUIRE(db.warnings.size() == 1);
  REQUIRE_THAT(db.warnings.front(), Catch::Contains("other_rig.bvh") && Catch::Contains("joint names"));
  REQUIRE(db.up == motion::Axis::Y);
  REQUIRE(db.body_height > 0.0);
  for (const BeatClip& clip : db.clips) REQUIRE(clip.energy_per_beat.size() + 1 == clip.beat_times_s.size());
  REQUIRE_THROWS_WITH(select_usable_clips({}), Catch::Contains("no usable clips"));
}

TEST_CASE("synthesized dance covers the music and puts every planned beat on its music beat", "[sync][dance]") {
  const MusicBeats music = synthetic_music(0.52, 36);
  DanceOptions options;
  const DanceResult result = synthesize_dance(select_usable_clips(synthetic_inputs()), music, options);
  const double dt = result.motion.frame_time_s;
  REQUIRE(dt == Approx(1.0 / 60.0));
  REQUIRE(result.motion.frame_count() == static_cast<int>(std::ceil(music.duration_s / dt - 1e-9)) + 1);
  REQUIRE(result.motion.duration_s() >= music.duration_s - 1e-9);
  REQUIRE(result.plan.segments.front().music_beats.front() == 0);
  REQUIRE(result.plan.segments.back().music_beats.back() == static_cast<int>(music.beat_times_s.size()) - 1);
  const double half_window = 0.5 * result.blend_window_s;
  int checked_poses = 0;
  for (std::size_t i = 0; i < result.plan.segments.size(); ++i) {
    const PlanSegment& seg = result.plan.segments[i];
    const RenderedSegment& r = result.segments[i];
    const BeatClip& clip = result.database.clips[static_cast<std::size_t>(seg.clip)];
    for (std::size_t k = 0; k < seg.music_beats.size(); ++k) {
      const double music_t = music.beat_times_s[static_cast<std::size_t>(seg.music_beats[k])];
      const double source_t = clip.beat_times_s[static_cast<std::size_t>(seg.source_beats[k])];
      // The source beat, mapped through the warp, lands within half an output frame of its music beat.
      REQUIRE(std::abs(invert_time(r.map, source_t) - music_t) <= 0.5 * dt);
      // Away from junctions the written pose at the beat's frame is the source pose at the warped time.
      const int f = static_cast<int>(std::lround(music_t / dt));
      bool near_junction = false;
      for (double j : result.junction_times_s) near_junction = near_junction || std::abs(f * dt - j) < half_window + dt;
      if (near_junction) continue;
      const PoseTrack source = sample_poses(clip.motion, {map_time(r.map, f * dt)});
      const PoseTrack written = sample_poses(result.motion, {f * dt});
      for (int joint = 1; joint < clip.motion.skeleton.joint_count(); ++joint)
        REQUIRE(track_rotation(source, 0, joint).angularDistance(track_rotation(written, 0, joint)) < 1e-6);
      ++checked_poses;
    }
    for (double ratio : seg.speed_ratios) {
      REQUIRE(ratio >= 0.8 - 1e-12);
      REQUIRE(ratio <= 1.25 + 1e-12);
    }
  }
  REQUIRE(checked_poses > 10);
}

TEST_CASE("the written dance passes the alignment check and has smooth junctions", "[sync][dance]") {
  // As the real pipeline does: plan with the beats the detector finds in each clip, then re-detect on
  // the written BVH.
  std::vector<ClipInput> clips = synthetic_inputs();
  for (ClipInput& in : clips) {
    in.beat_times_s = planning_beats(motion::detect_motion_beats(in.motion), in.motion.frame_time_s);
    REQUIRE(in.beat_times_s.size() >= 10);
  }
  const MusicBeats music = synthetic_music(0.52, 36);
  const DanceResult result = synthesize_dance(select_usable_clips(clips), music);
  test::TempDir dir;
  motion::write_bvh(result.motion, dir / "dance.bvh");
  const motion::Motion written = motion::read_bvh(dir / "dance.bvh");
  REQUIRE(written.frame_count() == result.motion.frame_count());
  AlignmentInputs inputs;
  inputs.output = &written;
  inputs.music_beats_s = music.beat_times_s;
  for (const BeatClip& clip : result.database.clips) inputs.sources.push_back(&clip.motion);
  inputs.junction_times_s = result.junction_times_s;
  for (const PlanSegment& seg : result.plan.segments)
    inputs.speed_ratios.insert(inputs.speed_ratios.end(), seg.speed_ratios.begin(), seg.speed_ratios.end());
  const AlignmentCheck check = check_alignment(inputs);
  INFO(alignment_summary(check));
  REQUIRE(check.stpca.alignment.share_matched >= 0.6);
  REQUIRE(check.stpca.above_chance >= 0.3);
  REQUIRE(check.max_speed_ratio <= 1.25 + 1e-12);
  REQUIRE(check.min_speed_ratio >= 0.8 - 1e-12);
  REQUIRE(check.worst_junction_ratio <= 2.0);
}

TEST_CASE("the dance is deterministic for a seed", "[sync][dance]") {
  const MusicBeats music = synthetic_music(0.5, 30);
  DanceOptions options;
  options.plan.seed = 11;
  const DanceResult a = synthesize_dance(select_usable_clips(synthetic_inputs()), music, options);
  const DanceResult b = synthesize_dance(select_usable_clips(synthetic_inputs()), music, options);
  REQUIRE(a.motion.channels == b.motion.channels);
  REQUIRE(a.plan.transitions.size() == b.plan.transitions.size());
}

TEST_CASE("music no clip can follow within the speed bound is a clear error", "[sync][dance]") {
  std::vector<ClipInput> inputs = synthetic_inputs();
  inputs.erase(inputs.begin() + 2);  // c.bvh (0.46 s beats) would fit 0.36 s music at 1.25
  // 0.36 s music beats: 0.50 / 0.56 s motion beats give 1.39-1.56 (1:1), 2.8+ (2:1), 0.69-0.78 (1:2).
  REQUIRE_THROWS_WITH(synthesize_dance(select_usable_clips(inputs), synthetic_music(0.36, 20)),
                      Catch::Contains("too few usable motion beats"));
}
