#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <numbers>
#include <cmath>
#include <set>

#include "core/error.h"
#include "motion/annotation.h"
#include "motion/bvh.h"
#include "motion/motion_beats.h"
#include "motion/rotation.h"
#include "sync/eval/alignment.h"
#include "sync/io/clip_database.h"
#include "sync/io/plan_file.h"
#include "sync/synth/dance.h"
#include "sync/synth/render.h"
#include "motion/retarget_support.h"
#include "sync/synthetic.h"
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
    in.beat_times_s = motion::planning_beats(motion::detect_motion_beats(in.motion), in.motion.frame_time_s);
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

TEST_CASE("without a given skeleton the rig holding the most motion beats is the output's", "[sync][dance]") {
  // other_rig.bvh comes first but holds fewer beats than the three clips of the stick rig.
  std::vector<ClipInput> inputs = synthetic_inputs();
  std::rotate(inputs.begin(), inputs.end() - 1, inputs.end());
  REQUIRE(inputs.front().name == "other_rig.bvh");
  const ClipDatabase db = select_usable_clips(inputs);
  REQUIRE(db.clips.size() == 3);
  REQUIRE(db.skeleton.names == inputs[1].motion.skeleton.names);
  REQUIRE(db.warnings.size() == 1);
  REQUIRE_THAT(db.warnings.front(), Catch::Contains("other_rig.bvh"));
  // Ties go to the rig met first: one clip of each rig with the same number of beats.
  std::vector<ClipInput> tie;
  tie.push_back(inputs[0]);
  tie.push_back(inputs[1]);
  tie[1].beat_times_s.resize(tie[0].beat_times_s.size());
  tie[1].energy_per_beat.clear();
  const ClipDatabase first = select_usable_clips(tie);
  REQUIRE(first.clips.size() == 1);
  REQUIRE(first.clips.front().name == "other_rig.bvh");
}

TEST_CASE("an annotated directory dances on the rig whose clips hold the most beats, and says so", "[sync][dance]") {
  test::TempDir dir;
  const motion::Skeleton stick = test::stick_skeleton("ZXY");
  motion::Skeleton other = stick;
  other.names[4] = "Skull";
  // a_other.bvh is first in index order; the two stick clips hold more beats between them.
  motion::write_bvh(test::swing_motion(other, 0.5, 6.0, 60.0, 0.0, 1.0), dir / "a_other.bvh");
  motion::write_bvh(test::swing_motion(stick, 0.5, 6.0, 60.0, 0.1, 1.0), dir / "b_stick.bvh");
  motion::write_bvh(test::swing_motion(stick, 0.56, 6.0, 60.0, 0.2, 0.7), dir / "c_stick.bvh");
  const motion::AnnotateResult annotated = motion::annotate_directory(dir.path);
  REQUIRE(annotated.failed == 0);
  const ClipDatabase db = load_clip_database(dir.path, annotated.index);
  REQUIRE(db.clips.size() == 2);
  REQUIRE(db.skeleton.names == stick.names);
  REQUIRE_THAT(db.skeleton_choice, Catch::Contains("b_stick.bvh") && Catch::Contains("of 2 rigs"));
  REQUIRE(db.warnings.size() == 1);
  REQUIRE_THAT(db.warnings.front(), Catch::Contains("a_other.bvh") && Catch::Contains("b_stick.bvh"));
  // --skeleton still decides when given, and then no choice is reported.
  const motion::Motion other_rig = test::swing_motion(other, 0.5, 1.0, 60.0, 0.0, 1.0);
  const ClipDatabase given = load_clip_database(dir.path, annotated.index, &other_rig);
  REQUIRE(given.clips.size() == 1);
  REQUIRE(given.clips.front().name == "a_other.bvh");
  REQUIRE(given.skeleton_choice.empty());
}

TEST_CASE("junction blend windows span the local motion-beat period, without overlapping", "[sync][dance]") {
  MusicBeats music;
  for (int i = 0; i < 9; ++i) music.beat_times_s.push_back(0.5 * i);
  music.duration_s = 4.0;
  // Segment 0: 1:1 over beats 0-2; segment 1: 1:2 over beats 2-6 (one motion beat per two music
  // beats: a 1 s motion-beat period); segment 2: 1:1 over beats 6-7; segment 3: 1:1 over beats 7-8.
  DancePlan plan;
  plan.segments = {{0, {0, 1, 2}, {0, 1, 2}, {}}, {0, {2, 4, 6}, {4, 5, 6}, {}},
                   {0, {6, 7}, {0, 1}, {}}, {0, {7, 8}, {3, 4}, {}}};
  std::vector<RenderedSegment> segments(4);
  const double bounds[5] = {0.0, 1.0, 3.0, 3.5, 4.0};
  for (int i = 0; i < 4; ++i) {
    segments[static_cast<std::size_t>(i)].start_s = bounds[i];
    segments[static_cast<std::size_t>(i)].end_s = bounds[i + 1];
  }
  DanceOptions options;
  options.blend_window_s = 0.3;
  options.blend_window_beats = 0.75;
  const std::vector<double> w = junction_blend_windows_s(plan, segments, music, options);
  REQUIRE(w.size() == 3);
  REQUIRE(w[0] == Approx(0.75 * 0.5 * (0.5 + 1.0)));  // mean of the 0.5 s and 1 s periods
  REQUIRE(w[1] == Approx(0.45));                       // 0.75 * 0.75 s, capped at 0.9 * the 0.5 s segment
  REQUIRE(w[2] == Approx(0.375));                      // 0.75 * 0.5 s
  for (std::size_t k = 0; k + 1 < w.size(); ++k)
    REQUIRE(0.5 * (w[k] + w[k + 1]) <= segments[k + 1].end_s - segments[k + 1].start_s);
  options.blend_window_beats = 0.0;
  for (double window : junction_blend_windows_s(plan, segments, music, options)) REQUIRE(window == Approx(0.3));
  options.blend_window_s = 0.0;
  REQUIRE_THROWS_WITH(junction_blend_windows_s(plan, segments, music, options), Catch::Contains("blend_window_s"));
}

TEST_CASE("junctions above the acceleration bound are planned away", "[sync][dance]") {
  const MusicBeats music = synthetic_music(0.52, 36);
  // With and without the variety term: variety makes the plan enter every clip, and these periodic clips
  // offer the same junction at nearly every beat pair, so the re-plan must take out all of them at once.
  for (double variety : {0.0, 1.0, 2.0, 4.0}) {
    DanceOptions free;
    free.plan.variety = variety;
    free.max_junction_acceleration_ratio = 0.0;  // unchecked
    const DanceResult unchecked = synthesize_dance(select_usable_clips(synthetic_inputs()), music, free);
    DanceOptions bounded = free;
    bounded.max_junction_acceleration_ratio = 0.99 * unchecked.worst_junction_ratio;
    const DanceResult result = synthesize_dance(select_usable_clips(synthetic_inputs()), music, bounded);
    INFO("variety " << variety << ": unchecked worst " << unchecked.worst_junction_ratio << ", " << result.replans
                    << " re-plans, worst " << result.worst_junction_ratio);
    CHECK(result.replans >= 1);
    CHECK(result.replans <= 3);
    CHECK(result.warnings.empty());
    CHECK(result.worst_junction_ratio <= bounded.max_junction_acceleration_ratio);
  }
  DanceOptions free;
  free.max_junction_acceleration_ratio = 0.0;  // unchecked
  const DanceResult unchecked = synthesize_dance(select_usable_clips(synthetic_inputs()), music, free);
  REQUIRE(unchecked.replans == 0);
  REQUIRE(unchecked.junction_acceleration_ratio.size() == unchecked.plan.transitions.size());
  REQUIRE(unchecked.worst_junction_ratio > 0.0);
  // A bound just below what the unchecked plan reaches forces at least one re-plan (its junctions are
  // all near 1x here, so the bound is only just below).
  DanceOptions bounded;
  bounded.max_junction_acceleration_ratio = 0.99 * unchecked.worst_junction_ratio;
  const DanceResult result = synthesize_dance(select_usable_clips(synthetic_inputs()), music, bounded);
  REQUIRE(result.replans >= 1);
  REQUIRE(result.warnings.empty());
  REQUIRE(result.worst_junction_ratio <= bounded.max_junction_acceleration_ratio);
  // A bound no plan can meet: the best plan found is kept, with a warning (alignment only: one search).
  DanceOptions impossible;
  impossible.max_junction_acceleration_ratio = 1e-6;
  impossible.max_replans = 3;
  impossible.plan.variety = 0.0;
  const DanceResult kept = synthesize_dance(select_usable_clips(synthetic_inputs()), music, impossible);
  REQUIRE(kept.replans == 3);
  REQUIRE(kept.warnings.size() == 1);
  REQUIRE_THAT(kept.warnings.front(), Catch::Contains("junction bound not met after 3 re-plans"));
  REQUIRE(kept.motion.frame_count() == unchecked.motion.frame_count());
  // With the variety term the alignment-only search is tried as well, and the dance with the lower worst
  // junction of the two is kept: never worse than the alignment-only dance above.
  DanceOptions impossible_varied = impossible;
  impossible_varied.plan.variety = 1.0;
  const DanceResult varied = synthesize_dance(select_usable_clips(synthetic_inputs()), music, impossible_varied);
  REQUIRE(varied.worst_junction_ratio <= kept.worst_junction_ratio);
  REQUIRE(std::any_of(varied.warnings.begin(), varied.warnings.end(), [](const std::string& w) {
    return w.find("junction bound not met after 3 re-plans") != std::string::npos;
  }));
  REQUIRE(varied.motion.frame_count() == unchecked.motion.frame_count());
  // Removing jumps until no path is left: the best plan found is kept too.
  impossible.max_replans = 100000;
  impossible.plan.jump_candidates = 2;
  const DanceResult exhausted = synthesize_dance(select_usable_clips(synthetic_inputs()), music, impossible);
  REQUIRE(exhausted.warnings.size() == 1);
  REQUIRE_THAT(exhausted.warnings.front(), Catch::Contains("no plan remains"));
  REQUIRE(exhausted.motion.frame_count() == unchecked.motion.frame_count());
  // The jump that broke the bound is gone from the graph.
  std::size_t worst = 0;
  for (std::size_t k = 0; k < unchecked.junction_acceleration_ratio.size(); ++k)
    if (unchecked.junction_acceleration_ratio[k] > unchecked.junction_acceleration_ratio[worst]) worst = k;
  const PlanSegment& from = unchecked.plan.segments[worst];
  const PlanSegment& to = unchecked.plan.segments[worst + 1];
  const int s = result.graph.first_state[static_cast<std::size_t>(from.clip)] + from.source_beats.back();
  const int t = result.graph.first_state[static_cast<std::size_t>(to.clip)] + to.source_beats.front();
  for (const BeatGraph::Jump& jump : result.graph.jumps[static_cast<std::size_t>(s)]) REQUIRE(jump.target != t);
  // So are the jumps between the same two clips with the same transition cost (within 1 %).
  double broken_cost = 0.0;
  for (const BeatGraph::Jump& jump : unchecked.graph.jumps[static_cast<std::size_t>(s)])
    if (jump.target == t) broken_cost = jump.cost;
  REQUIRE(broken_cost > 0.0);
  for (int u = result.graph.first_state[static_cast<std::size_t>(from.clip)];
       u < result.graph.first_state[static_cast<std::size_t>(from.clip) + 1]; ++u)
    for (const BeatGraph::Jump& jump : result.graph.jumps[static_cast<std::size_t>(u)])
      REQUIRE(!(result.graph.clip[static_cast<std::size_t>(jump.target)] == to.clip &&
                std::abs(jump.cost - broken_cost) <= 0.01 * broken_cost));
  // What the synthesizer measured is what the alignment check measures on the motion.
  AlignmentInputs inputs;
  inputs.output = &result.motion;
  inputs.music_beats_s = music.beat_times_s;
  std::set<int> used;
  for (const PlanSegment& seg : result.plan.segments) used.insert(seg.clip);
  for (int c : used) inputs.sources.push_back(&result.database.clips[static_cast<std::size_t>(c)].motion);
  inputs.junction_times_s = result.junction_times_s;
  AlignmentCheckOptions check_options;
  check_options.junction_window_s = 0.5 * result.blend_window_s;
  const AlignmentCheck check = check_alignment(inputs, check_options);
  REQUIRE(check.worst_junction_ratio == Approx(result.worst_junction_ratio).epsilon(1e-9));
}

TEST_CASE("a rig standing Y-up at rest but Z-up in its animation dances on the ground", "[sync][dance]") {
  // The shared 22-joint refits are like this: the root's rotation turns a Y-up rest pose Z-up. The
  // synthesizer must move segments along the animation's ground plane and turn them about its vertical;
  // with the rest pose's axis it turned them about a horizontal axis and the character climbed.
  std::vector<ClipInput> inputs = synthetic_inputs();
  inputs.pop_back();  // the other rig
  const Eigen::Matrix3d to_z_up = Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  double source_low = 1e300, source_high = -1e300;
  for (ClipInput& in : inputs) {
    motion::Motion& m = in.motion;
    const motion::EulerOrder order = motion::joint_euler_order(m.skeleton, 0);
    const std::array<int, 3> columns = motion::rotation_columns(m.skeleton, 0);
    for (int f = 0; f < m.frame_count(); ++f) {
      Eigen::Vector3d angles;
      for (int a = 0; a < 3; ++a) angles[a] = m.channels(f, columns[static_cast<std::size_t>(a)]);
      const Eigen::Vector3d turned = motion::matrix_to_euler(order, to_z_up * motion::euler_to_matrix(order, angles));
      for (int a = 0; a < 3; ++a) m.channels(f, columns[static_cast<std::size_t>(a)]) = turned[a];
      const Eigen::Vector3d p = to_z_up * Eigen::Vector3d(m.channels(f, 0), m.channels(f, 1), m.channels(f, 2));
      for (int a = 0; a < 3; ++a) m.channels(f, a) = p[a];
      source_low = std::min(source_low, p.z());
      source_high = std::max(source_high, p.z());
    }
    REQUIRE(motion::guess_world_up_axis(m) == motion::Axis::Z);
  }
  const ClipDatabase db = select_usable_clips(std::move(inputs));
  REQUIRE(motion::guess_up_axis(db.skeleton) == motion::Axis::Y);  // the rest pose
  REQUIRE(db.up == motion::Axis::Z);                               // the animation
  // 80 beats (about 40 s) of music against clips of 8-10 s: several segments, so several junctions.
  const DanceResult result = synthesize_dance(db, synthetic_music(0.52, 80));
  REQUIRE(result.plan.segments.size() >= 4);
  for (int f = 0; f < result.motion.frame_count(); ++f) {
    const double height = result.motion.channels(f, 2);
    INFO("frame " << f << " root height " << height << ", sources " << source_low << ".." << source_high);
    REQUIRE(height >= source_low - 0.1 * db.body_height);
    REQUIRE(height <= source_high + 0.1 * db.body_height);
  }
}

namespace {

// `m` without its first `frames` frames (another stretch of the same sinusoids).
motion::Motion without_first_frames(motion::Motion m, int frames) {
  m.channels = motion::FrameMatrix(m.channels.bottomRows(m.frame_count() - frames));
  return m;
}

// A clip with regular beats every period_s from 0.25 s to its end.
ClipInput beat_input(const std::string& name, motion::Motion m, double period_s) {
  ClipInput in;
  in.name = name;
  for (double t = 0.25; t < m.duration_s() - 0.1; t += period_s) in.beat_times_s.push_back(t);
  in.motion = std::move(m);
  return in;
}

}  // namespace

TEST_CASE("a database of two rigs dances with clips of both on the output rig; an unmappable clip is skipped",
          "[sync][dance][retarget]") {
  const motion::Skeleton cgspeed = test::cgspeed_rig();
  const motion::Skeleton daz = test::daz_rig();
  const Eigen::Matrix3d y_to_z = Eigen::AngleAxisd(std::numbers::pi / 2.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  std::vector<ClipInput> inputs;
  // The Daz clips come first in input order, at 50 fps; the three cgspeed clips (60 fps) hold more beats.
  motion::Motion daz_a = test::animate(daz, 400, y_to_z, 1.7);
  daz_a.frame_time_s = 1.0 / 50.0;
  motion::Motion daz_b = without_first_frames(test::animate(daz, 520, y_to_z, 1.7), 120);
  daz_b.frame_time_s = 1.0 / 50.0;
  // daz_b.bvh starts with an added T-pose frame (the rest pose at the origin): dropped, its beats move.
  motion::Motion with_tpose = daz_b;
  with_tpose.channels = motion::FrameMatrix::Zero(daz_b.frame_count() + 1, daz_b.channels.cols());
  with_tpose.channels.bottomRows(daz_b.frame_count()) = daz_b.channels;
  REQUIRE(motion::detect_added_tpose(with_tpose));
  inputs.push_back(beat_input("daz_a.bvh", daz_a, 0.55));
  inputs.push_back(beat_input("daz_b.bvh", with_tpose, 0.5));
  for (int k = 0; k < 3; ++k)
    inputs.push_back(beat_input("cgspeed_" + std::to_string(k) + ".bvh",
                                without_first_frames(test::animate(cgspeed, 360 + 90 * k, Eigen::Matrix3d::Identity(), 34.0), 90 * k),
                                0.5 + 0.03 * k));
  // A rig without legs below the hip or hands: it maps onto nothing.
  inputs.push_back(beat_input("stick.bvh", test::swing_motion(test::stick_skeleton("ZXY"), 0.5, 6.0, 60.0, 0.0, 1.0), 0.5));

  const ClipDatabase db = select_usable_clips(inputs);
  REQUIRE(db.skeleton.names == cgspeed.names);
  REQUIRE(db.clips.size() == 5);
  REQUIRE(db.clips.front().name == "cgspeed_0.bvh");  // the clip giving the output skeleton comes first
  REQUIRE_THAT(db.skeleton_choice, Catch::Contains("the rig of cgspeed_0.bvh") && Catch::Contains("of 3 rigs"));
  REQUIRE(db.rigs.size() == 2);
  REQUIRE(rig_usage_summary(db) == "2 rigs, 2 retargeted onto the output skeleton");
  REQUIRE(db.warnings.size() == 1);
  REQUIRE_THAT(db.warnings.front(), Catch::Contains("stick.bvh") && Catch::Contains("no joint for left_thigh") &&
                                        Catch::Contains("in the clip's rig"));
  for (std::size_t c = 0; c < db.clips.size(); ++c) {
    const BeatClip& clip = db.clips[c];
    INFO(clip.name);
    REQUIRE(clip.motion.skeleton.names == cgspeed.names);
    REQUIRE(clip.energy_per_beat.size() + 1 == clip.beat_times_s.size());
    const bool from_daz = clip.name.rfind("daz", 0) == 0;
    REQUIRE(clip.retargeted == from_daz);
    // Retargeted clips keep the source's frame time.
    REQUIRE(clip.motion.frame_time_s == Approx(from_daz ? 1.0 / 50.0 : 1.0 / 60.0));
    if (clip.name == "daz_b.bvh") {
      // One frame (the T-pose) fewer, and every beat one frame earlier.
      REQUIRE(clip.motion.frame_count() == daz_b.frame_count());
      const std::vector<double>& source = inputs[1].beat_times_s;
      REQUIRE(clip.beat_times_s.size() == source.size());
      for (std::size_t b = 0; b < source.size(); ++b) REQUIRE(clip.beat_times_s[b] == Approx(source[b] - 1.0 / 50.0));
    }
  }

  // 70 beats (about 35 s) against clips of 5-8 s, with a cost on re-played material: the plan uses both rigs.
  const MusicBeats music = synthetic_music(0.52, 70);
  DanceOptions options;
  options.plan.variety = 1.0;
  const DanceResult result = synthesize_dance(db, music, options);
  REQUIRE(result.motion.skeleton.names == cgspeed.names);
  REQUIRE(result.motion.frame_time_s == Approx(1.0 / 60.0));  // the output rig's clip's
  std::set<int> rigs_used;
  for (const PlanSegment& seg : result.plan.segments) rigs_used.insert(result.database.clips[static_cast<std::size_t>(seg.clip)].source_rig);
  REQUIRE(rigs_used.size() == 2);
  REQUIRE_THAT(dance_summary(result, music), Catch::Contains("2 rigs"));
  // Every planned beat, of either rig and frame rate, lands within half an output frame of its music beat.
  for (std::size_t i = 0; i < result.plan.segments.size(); ++i) {
    const PlanSegment& seg = result.plan.segments[i];
    const BeatClip& clip = result.database.clips[static_cast<std::size_t>(seg.clip)];
    for (std::size_t k = 0; k < seg.music_beats.size(); ++k) {
      const double music_t = music.beat_times_s[static_cast<std::size_t>(seg.music_beats[k])];
      const double source_t = clip.beat_times_s[static_cast<std::size_t>(seg.source_beats[k])];
      REQUIRE(std::abs(invert_time(result.segments[i].map, source_t) - music_t) <= 0.5 * result.motion.frame_time_s);
    }
  }
  REQUIRE(result.worst_junction_ratio <= options.max_junction_acceleration_ratio);
  // The plan JSON names each usable clip's source rig.
  const nlohmann::json plan = nlohmann::json::parse(dance_plan_json(result, music, PlanJsonContext{}));
  REQUIRE(plan["usable_clip_rigs"].size() == 5);
  REQUIRE(plan["usable_clip_rigs"][0]["retargeted"] == false);
  REQUIRE_THAT(plan["usable_clip_rigs"][1]["rig"].get<std::string>(), Catch::Contains("21-joint daz rig of daz_a.bvh"));
  REQUIRE(plan["usable_clip_rigs"][1]["retargeted"] == true);

  // The same clips with the Daz rig given as the output: the cgspeed clips are retargeted onto it.
  const ClipDatabase on_daz = select_usable_clips(inputs, &inputs[0].motion);
  REQUIRE(on_daz.skeleton.names == daz.names);
  REQUIRE(on_daz.clips.size() == 5);
  REQUIRE(rig_usage_summary(on_daz) == "2 rigs, 3 retargeted onto the output skeleton");
  // A given rig's first clip of the same joint names leads too, whatever the input order.
  const ClipDatabase given_cgspeed = select_usable_clips(inputs, &inputs[3].motion);
  REQUIRE(given_cgspeed.clips.front().name == "cgspeed_0.bvh");
  REQUIRE(given_cgspeed.skeleton_choice.empty());
  // An output rig nothing maps onto: the clips of other rigs are skipped, naming what the output lacks.
  const motion::Motion stick = inputs.back().motion;
  std::vector<ClipInput> no_stick(inputs.begin(), inputs.end() - 1);
  REQUIRE_THROWS_WITH(select_usable_clips(no_stick, &stick), Catch::Contains("no usable clips") &&
                                                               Catch::Contains("maps onto the --skeleton file"));
  std::vector<ClipInput> one_stick = inputs;
  const ClipDatabase on_stick = select_usable_clips(one_stick, &stick);
  REQUIRE(on_stick.clips.size() == 1);
  REQUIRE(on_stick.warnings.size() == 5);
  REQUIRE_THAT(on_stick.warnings.front(), Catch::Contains("daz_a.bvh") && Catch::Contains("in the output rig"));
}

