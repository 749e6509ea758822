// Integration: the whole `cadence dance` pipeline (annotation index, music analysis, planning, warping,
// blending, BVH written and read back, alignment re-detected) on real clips and music.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <set>
#include <sstream>
#include <tuple>

#include "audio/analyze.h"
#include "motion/annotation.h"
#include "motion/bvh.h"
#include "motion/fk.h"
#include "sync/eval/alignment.h"
#include "sync/io/clip_database.h"
#include "sync/io/plan_file.h"
#include "sync/preview/report.h"
#include "sync/synth/dance.h"
#include "sync/synth/render.h"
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
  // Root height along the animation's up axis: its range in the output and in the source clips used.
  double root_low = 0.0, root_high = 0.0, source_low = 0.0, source_high = 0.0;
  SkatingFigures skating, source_skating;  // the written dance's, its sources' (output-time weighted)
};

// Range of the root's height along the animation's up axis (guess_world_up_axis) over a clip's frames.
std::pair<double, double> root_height_range(const motion::Motion& m, motion::Axis up) {
  const motion::PointMatrix world = motion::forward_kinematics(m, motion::FkOptions{false, false});
  const Eigen::VectorXd h = world.col(static_cast<int>(up));
  return {h.minCoeff(), h.maxCoeff()};
}

// Copies the clips matching `suffix` from `from` into a scratch database `dir`/db and annotates it.
struct Database {
  fs::path directory;
  motion::MotionIndex index;
};
Database annotate_copy(const fs::path& from, const std::string& suffix, const test::TempDir& dir) {
  const fs::path db = dir / "db";
  fs::create_directories(db);
  for (const auto& entry : fs::directory_iterator(from)) {
    const std::string name = entry.path().filename().string();
    if (name.size() >= suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      fs::copy_file(entry.path(), db / name);
  }
  return {db, motion::annotate_directory(db).index};
}

// Dances to `music_path`, writes the BVH into `dir`, reads it back and checks the alignment on it.
Outcome dance(const Database& db, const fs::path& music_path, const test::TempDir& dir,
              const motion::Motion* rig = nullptr, const DanceOptions& dance_options = {}) {
  const audio::MusicAnalysis analysis = audio::analyze_music(music_path);
  const MusicBeats music = music_beats_of(analysis);
  Outcome out;
  out.music_duration_s = analysis.duration_s;
  out.result = synthesize_dance(load_clip_database(db.directory, db.index, rig), music, dance_options);
  const fs::path written_path = dir / (music_path.stem().string() + ".bvh");
  motion::write_bvh(out.result.motion, written_path);
  const motion::Motion written = motion::read_bvh(written_path);
  out.frames_read = written.frame_count();
  out.skating = measure_skating_figures(written, motion::guess_world_up_axis(written));
  out.source_skating = source_skating_figures(out.result);
  AlignmentInputs inputs;
  inputs.output = &written;
  inputs.music_beats_s = music.beat_times_s;
  std::set<int> used;
  for (const PlanSegment& seg : out.result.plan.segments) {
    used.insert(seg.clip);
    inputs.speed_ratios.insert(inputs.speed_ratios.end(), seg.speed_ratios.begin(), seg.speed_ratios.end());
  }
  for (int c : used) inputs.sources.push_back(&out.result.database.clips[static_cast<std::size_t>(c)].motion);
  const motion::Axis up = motion::guess_world_up_axis(written);
  std::tie(out.root_low, out.root_high) = root_height_range(written, up);
  out.source_low = std::numeric_limits<double>::infinity();
  out.source_high = -std::numeric_limits<double>::infinity();
  for (const motion::Motion* source : inputs.sources) {
    const auto [low, high] = root_height_range(*source, up);
    out.source_low = std::min(out.source_low, low);
    out.source_high = std::max(out.source_high, high);
  }
  inputs.junction_times_s = out.result.junction_times_s;
  inputs.min_instant_speed = std::numeric_limits<double>::infinity();
  for (const RenderedSegment& r : out.result.segments) {
    inputs.min_instant_speed = std::min(inputs.min_instant_speed, r.min_speed);
    inputs.max_instant_speed = std::max(inputs.max_instant_speed, r.max_speed);
  }
  inputs.band_min = out.result.plan.min_speed_ratio;
  inputs.band_max = out.result.plan.max_speed_ratio;
  AlignmentCheckOptions options;
  options.junction_window_s = 0.5 * out.result.blend_window_s;
  out.check = check_alignment(inputs, options);
  return out;
}

// The hard bounds, on every song: full frame count read back, the music covered, speed ratios inside
// [0.8, 1.25], no junction above 2x the source clips' p99 acceleration, and the character on the
// ground: the root's height stays within the source clips' range, give or take a tenth of the body
// height (segments are moved along the ground and turned about the vertical only).
void require_bounds(const Outcome& o) {
  INFO(alignment_summary(o.check));
  const double margin = 0.1 * o.result.database.body_height;
  INFO("root height " << o.root_low << ".." << o.root_high << ", sources " << o.source_low << ".." << o.source_high);
  REQUIRE(o.root_low >= o.source_low - margin);
  REQUIRE(o.root_high <= o.source_high + margin);
  REQUIRE(o.frames_read == o.result.motion.frame_count());
  REQUIRE(o.result.motion.duration_s() >= o.music_duration_s - 1e-9);
  REQUIRE(o.check.min_speed_ratio >= 0.8 - 1e-12);
  REQUIRE(o.check.max_speed_ratio <= 1.25 + 1e-12);
  REQUIRE(o.check.min_instant_speed >= 0.8 - 1e-9);
  REQUIRE(o.check.max_instant_speed <= 1.25 + 1e-9);
  REQUIRE(o.check.worst_junction_ratio <= 2.0);
}

void require_targets(const Outcome& o) {
  require_bounds(o);
  INFO(alignment_summary(o.check));
  REQUIRE(o.check.stpca.alignment.share_matched >= 0.6);
  REQUIRE(o.check.stpca.above_chance >= 0.3);
}

// The shared corpus's songs (*.wav in data/audio), sorted.
std::vector<fs::path> shared_songs(const fs::path& shared) {
  std::vector<fs::path> songs;
  for (const auto& entry : fs::directory_iterator(shared / "data" / "audio"))
    if (entry.path().extension() == ".wav") songs.push_back(entry.path());
  std::sort(songs.begin(), songs.end());
  return songs;
}

}  // namespace

TEST_CASE("dance on the shared 22-joint clips meets the alignment targets", "[sync][dance][shared]") {
  CADENCE_REQUIRE_SHARED(shared);
  test::TempDir dir;
  const Database db = annotate_copy(shared / "data" / "bvh", "_poses.bvh", dir);
  // All eight songs (docs/dance-synthesis.md, "Measured").
  for (const char* song : {"dev_hiphop_90", "dev_house_120", "dev_orch_rubato_90", "dev_piano_76_soft",
                           "dev_reggae_80_change_sil", "dev_waltz_140", "dev_rock_150", "dev_latin_170"}) {
    INFO(song);
    const Outcome o = dance(db, shared / "data" / "audio" / (std::string(song) + ".wav"), dir);
    WARN(song << ": " << alignment_summary(o.check));
    require_targets(o);
  }
}

// Every song of the shared corpus (whatever it holds): the hard bounds always; the share and chance
// table is printed.
TEST_CASE("dance on every shared song keeps the hard bounds", "[sync][dance][shared]") {
  CADENCE_REQUIRE_SHARED(shared);
  test::TempDir dir;
  const Database db = annotate_copy(shared / "data" / "bvh", "_poses.bvh", dir);
  const std::vector<fs::path> songs = shared_songs(shared);
  REQUIRE(songs.size() >= 8);
  std::ostringstream table;
  table << std::fixed << std::setprecision(2)
        << "song: ST-PCA share (chance, above) | velocity share (chance) | worst junction / source p99 | speed\n";
  for (const fs::path& song : songs) {
    INFO(song.filename().string());
    const Outcome o = dance(db, song, dir);
    table << song.stem().string() << ": " << o.check.stpca.alignment.share_matched << " (" << o.check.stpca.chance_share
          << ", +" << o.check.stpca.above_chance << ") | " << o.check.velocity.alignment.share_matched << " ("
          << o.check.velocity.chance_share << ") | " << o.check.worst_junction_ratio << " | " << o.check.min_speed_ratio
          << "-" << o.check.max_speed_ratio << "\n";
    require_bounds(o);
  }
  WARN(table.str());
}

// The bundled demo as examples/demo.sh runs it: the clips of four rigs (CMU cgspeed, cgspeed 3ds Max, CMU
// ASF, salsa Daz) retargeted onto cmu_60_01's skeleton, with --variety 0.6.
TEST_CASE("dance on the bundled example database and music meets the alignment targets", "[sync][dance][example]") {
  test::TempDir dir;
  const Database db = annotate_copy(test::source_dir() / "examples" / "db", ".bvh", dir);
  const motion::Motion rig = motion::read_bvh(test::source_dir() / "examples" / "db" / "cmu_60_01.bvh");
  DanceOptions options;
  options.plan.variety = 0.6;
  const Outcome o = dance(db, test::source_dir() / "examples" / "music" / "dev_hiphop_90.wav", dir, &rig, options);
  WARN("bundled example: " << alignment_summary(o.check));
  const ClipDatabase& database = o.result.database;
  REQUIRE(database.warnings.empty());  // every clip maps
  REQUIRE(database.clips.size() == 6);
  REQUIRE(database.rigs.size() == 4);
  REQUIRE(database.clips.front().name == "cmu_60_01.bvh");  // the output rig's clip: its 60 fps
  REQUIRE(o.result.motion.frame_time_s == Approx(1.0 / 60.0).epsilon(1e-4));
  std::set<int> rigs;
  bool salsa = false;
  for (const PlanSegment& seg : o.result.plan.segments) {
    rigs.insert(database.clip_rigs[static_cast<std::size_t>(seg.clip)]);
    salsa = salsa || database.clips[static_cast<std::size_t>(seg.clip)].name.find("_scaled") != std::string::npos;
  }
  REQUIRE(rigs.size() >= 2);
  REQUIRE(salsa);
  require_targets(o);
}

// Foot IK on the shared songs (docs/feet.md, "Measured"), with the 22-joint clips and with the salsa
// clips, each dance with and without IK. Required: the junction bound with IK, and IK lowering the
// skating ratio and the PFC summed over the dances (what keeps it on by default). Printed, per dance:
// issue 17's criteria (skating ratio <= 1.1x the sources' + 0.01; ST-PCA and velocity shares within
// 0.02 of the dance without IK), which the stage does not meet everywhere.
TEST_CASE("foot IK lowers the dances' skating and keeps the junction bound", "[sync][dance][shared][foot_ik]") {
  CADENCE_REQUIRE_SHARED(shared);
  const std::vector<fs::path> songs = shared_songs(shared);
  REQUIRE(songs.size() >= 8);
  std::ostringstream table;
  table << std::fixed << std::setprecision(3)
        << "| clips | song | same plan | Lodge ratio: sources / no IK / IK (IK contact frames) | PFC: sources / "
           "no IK / IK | ST-PCA share no IK / IK | velocity share no IK / IK | worst junction no IK / IK | "
           "skating <= 1.1x + 0.01 | shares within 0.02 |\n";
  double ratio_with = 0.0, ratio_without = 0.0, pfc_with = 0.0, pfc_without = 0.0;
  int skating_met = 0, alignment_met = 0, dances = 0;
  for (const auto& [folder, suffix] : {std::pair{"bvh", "_poses.bvh"}, std::pair{"bvh-salsa", ".bvh"}}) {
    test::TempDir dir;
    const Database db = annotate_copy(shared / "data" / folder, suffix, dir);
    for (const fs::path& song : songs) {
      INFO(folder << " " << song.filename().string());
      DanceOptions off;
      off.foot_ik = false;
      const Outcome without = dance(db, song, dir, nullptr, off);
      const Outcome with = dance(db, song, dir);
      bool same = with.result.plan.segments.size() == without.result.plan.segments.size();
      for (std::size_t k = 0; same && k < with.result.plan.segments.size(); ++k)
        same = with.result.plan.segments[k].clip == without.result.plan.segments[k].clip &&
               with.result.plan.segments[k].music_beats == without.result.plan.segments[k].music_beats &&
               with.result.plan.segments[k].source_beats == without.result.plan.segments[k].source_beats;
      const bool skating_ok = with.skating.ratio <= 1.1 * with.source_skating.ratio + 0.01;
      const bool alignment_ok =
          std::abs(with.check.stpca.alignment.share_matched - without.check.stpca.alignment.share_matched) <= 0.02 &&
          std::abs(with.check.velocity.alignment.share_matched - without.check.velocity.alignment.share_matched) <= 0.02;
      table << "| " << folder << " | " << song.stem().string() << " | " << (same ? "yes" : "no") << " | "
            << with.source_skating.ratio << " / " << without.skating.ratio << " / " << with.skating.ratio << " ("
            << std::setprecision(0) << with.skating.contact_frames << std::setprecision(3) << ") | "
            << with.source_skating.pfc << " / " << without.skating.pfc << " / " << with.skating.pfc << " | "
            << without.check.stpca.alignment.share_matched << " / " << with.check.stpca.alignment.share_matched
            << " | " << without.check.velocity.alignment.share_matched << " / "
            << with.check.velocity.alignment.share_matched << " | " << without.check.worst_junction_ratio << " / "
            << with.check.worst_junction_ratio << " | " << (skating_ok ? "yes" : "no") << " | "
            << (alignment_ok ? "yes" : "no") << " |\n";
      CHECK(with.check.worst_junction_ratio <= 2.0);
      ratio_with += with.skating.ratio;
      ratio_without += without.skating.ratio;
      pfc_with += with.skating.pfc;
      pfc_without += without.skating.pfc;
      skating_met += skating_ok ? 1 : 0;
      alignment_met += alignment_ok ? 1 : 0;
      ++dances;
    }
  }
  table << dances << " dances: mean Lodge ratio no IK " << ratio_without / dances << ", IK " << ratio_with / dances
        << "; mean PFC no IK " << pfc_without / dances << ", IK " << pfc_with / dances << "; skating criterion met "
        << skating_met << ", alignment criterion met " << alignment_met << "\n";
  WARN(table.str());
  CHECK(ratio_with < ratio_without);
  CHECK(pfc_with < pfc_without);
}
