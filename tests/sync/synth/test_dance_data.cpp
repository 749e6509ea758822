// Integration: the whole `cadence dance` pipeline (annotation index, music analysis, planning, warping,
// blending, BVH written and read back, alignment re-detected) on real clips and music.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

#include "audio/analyze.h"
#include "core/units.h"
#include "motion/annotation.h"
#include "motion/bvh.h"
#include "motion/contacts.h"
#include "motion/fk.h"
#include "motion/foot_skating.h"
#include "sync/eval/alignment.h"
#include "sync/io/clip_database.h"
#include "sync/io/plan_file.h"
#include "sync/preview/report.h"
#include "sync/synth/dance.h"
#include "sync/synth/foot_ik.h"
#include "sync/synth/render.h"
#include "sync/synth/time_warp.h"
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
// ASF, salsa Daz) retargeted onto cmu_60_01's skeleton, with the default variety term.
TEST_CASE("dance on the bundled example database and music meets the alignment targets", "[sync][dance][example]") {
  test::TempDir dir;
  const Database db = annotate_copy(test::source_dir() / "examples" / "db", ".bvh", dir);
  const motion::Motion rig = motion::read_bvh(test::source_dir() / "examples" / "db" / "cmu_60_01.bvh");
  const Outcome o = dance(db, test::source_dir() / "examples" / "music" / "dev_hiphop_90.wav", dir, &rig, DanceOptions{});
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
    rigs.insert(database.clips[static_cast<std::size_t>(seg.clip)].source_rig);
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
    {
      // How many usable clips the dance reads the contacts of from the index (foot_ik.h).
      const ClipDatabase clips = load_clip_database(db.directory, db.index);
      const std::vector<motion::LegChain> legs = motion::find_legs(clips.skeleton);
      int from_index = 0;
      for (const BeatClip& clip : clips.clips)
        from_index += stored_contacts_apply(clip, clips.up, legs, motion::metres_per_unit(clips.skeleton, legs)) ? 1 : 0;
      table << folder << ": contacts from the index on " << from_index << " of " << clips.clips.size() << " usable clips\n";
      CHECK(from_index > 0);
    }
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

namespace {

// Where a dance's excess skating frames come from (docs/feet.md, "Why the gap remains"): per output frame
// and foot, Lodge's state in the dance against the state of the source frame it plays (the segment with
// the larger weight). Grounds: Lodge's first-frame toe height of each motion (on_floor false, as
// source_skating_figures measures the sources) or each motion's floor (motion::clip_ground_height). An
// excess frame skates in the dance but not in the played source frame; it is counted by where it lies
// (region) and by what the played source frame is (source).
struct SkatingCauses {
  static constexpr int kRegions = 5;  // blend with the foot in contact in one clip only, blend held, held,
                                      // ease-out after a held run, free (not in contact in the material)
  static constexpr int kSources = 3;  // source in Lodge contact and its toe sped past 0.3 m/s by the warp,
                                      // in contact and slow even warped, not in Lodge contact
  double excess[kRegions][kSources] = {};  // excess frames / the dance's contact frames, mean over the feet
                                           // (the share of the dance's ratio they make)
  double deficit = 0.0;                    // the same for played skating frames the dance does not skate
  double target = 0.0;                     // the sources' ratios weighted by the output time they fill
  double played = 0.0;                     // the ratio of the played source frames, each on its clip's ground
  double played_on_dance_ground = 0.0;     // ... each judged against the dance's ground instead
  double dance = 0.0;
  double dance_from_states = 0.0;          // the dance's ratio again, from the per-frame states counted here
  double ground_offset_cm = 0.0;           // output-time-weighted |clip's ground - the dance's|
  // The excess of blends with the foot in contact in one clip only (region 0), by the clip that stands
  // (the outgoing or the incoming one), and the junctions it lies in.
  double one_clip_outgoing = 0.0, one_clip_incoming = 0.0;
  int junctions = 0, junctions_with_one_clip_excess = 0;
  double worst_junction_one_clip = 0.0;    // the largest share of region 0's excess one junction makes
};

motion::SkatingRatio lodge_on(const motion::Motion& m, const std::vector<motion::LegChain>& legs, motion::Axis up,
                              double scale, bool on_floor, double ground = std::numeric_limits<double>::quiet_NaN()) {
  const motion::PointMatrix points = motion::forward_kinematics(m);
  motion::SkatingOptions o;
  o.ground_height = std::isfinite(ground) ? ground : on_floor ? motion::clip_ground_height(points, legs, up) : ground;
  return motion::measure_skating_ratio(points, m.frame_time_s, legs, up, scale, o);
}

SkatingCauses skating_causes(const DanceResult& r, bool on_floor) {
  SkatingCauses out;
  const ClipDatabase& db = r.database;
  const std::vector<motion::LegChain> legs = motion::find_legs(db.skeleton);
  REQUIRE(legs.size() == 2);
  const double scale = motion::metres_per_unit(db.skeleton, legs);
  const motion::Motion& dance = r.motion;
  const double dt = dance.frame_time_s;
  const motion::SkatingRatio lodge = lodge_on(dance, legs, motion::guess_world_up_axis(dance), scale, on_floor);
  struct Source {
    motion::SkatingRatio lodge, on_dance_ground;
    std::vector<std::vector<char>> held;             // per leg, per frame: detect_contacts
    std::vector<std::vector<double>> toe_speed_m_s;  // per leg, per frame: Lodge's forward difference
  };
  std::map<int, Source> sources;
  std::map<int, double> output_s;  // per clip: the output time its segments fill
  for (std::size_t i = 0; i < r.segments.size(); ++i) output_s[r.plan.segments[i].clip] += r.segments[i].end_s - r.segments[i].start_s;
  for (const auto& [clip, span] : output_s) {
    const motion::Motion& m = db.clips[static_cast<std::size_t>(clip)].motion;
    const motion::PointMatrix points = motion::forward_kinematics(m);
    Source s;
    s.lodge = lodge_on(m, legs, db.up, scale, on_floor);
    s.on_dance_ground = lodge_on(m, legs, db.up, scale, on_floor, lodge.ground_height);
    const motion::ClipContacts contacts = motion::detect_contacts(points, m.frame_time_s, legs, db.up, scale);
    const int k = std::max(1, static_cast<int>(std::lround(seconds_to_frames(1.0 / 30.0, m.frame_time_s))));
    for (std::size_t i = 0; i < legs.size(); ++i) {
      s.held.push_back(motion::contact_mask(contacts.feet[i], m.frame_count()));
      std::vector<double> speed(static_cast<std::size_t>(m.frame_count()), 0.0);
      for (int f = 0; f + k < m.frame_count(); ++f) {
        Eigen::Vector3d d = (points.block<1, 3>(f + k, 3 * legs[i].toe_point) - points.block<1, 3>(f, 3 * legs[i].toe_point)).transpose();
        d[static_cast<int>(db.up)] = 0.0;
        speed[static_cast<std::size_t>(f)] = d.norm() * scale / frames_to_seconds(k, m.frame_time_s);
      }
      s.toe_speed_m_s.push_back(std::move(speed));
    }
    out.target += span * s.lodge.ratio;
    out.ground_offset_cm += span * 100.0 * scale * std::abs(s.lodge.ground_height - lodge.ground_height);
    sources.emplace(clip, std::move(s));
  }
  double total_s = 0.0;
  for (const auto& entry : output_s) total_s += entry.second;
  out.target /= total_s;
  out.ground_offset_cm /= total_s;
  RenderGrid grid;
  grid.dt = dt;
  grid.frames = dance.frame_count();
  grid.ground = ground_frame(db.up);
  grid.window.assign(r.segments.size() + 1, 0.0);
  for (std::size_t k = 1; k < r.segments.size(); ++k) grid.window[k] = r.blend_windows_s[k - 1];
  const std::vector<FrameMix> mixes = frame_mixes(r.segments, grid);
  const int ease = static_cast<int>(std::lround(seconds_to_frames(DanceOptions{}.foot_ik_ease_s, dt)));
  double excess[SkatingCauses::kRegions][SkatingCauses::kSources][2] = {};
  double deficit[2] = {}, dance_skating[2] = {}, dance_contact[2] = {};
  double played_contact[2] = {}, played_skating[2] = {}, moved_contact[2] = {}, moved_skating[2] = {};
  double one_clip_outgoing[2] = {}, one_clip_incoming[2] = {};
  std::map<std::size_t, std::array<double, 2>> by_junction;  // region 0's excess frames by incoming segment
  for (std::size_t i = 0; i < legs.size(); ++i) {
    int last_held = -1000000;
    for (int f = 0; f < grid.frames; ++f) {
      const FrameMix& m = mixes[static_cast<std::size_t>(f)];
      const double t = frames_to_seconds(f, dt);
      const bool blend = m.a != m.b && m.w > 0.0 && m.w < 1.0;
      bool held = true, outgoing_stands = false;
      for (const auto& [s, w] : {std::pair{m.a, m.a == m.b ? 1.0 : 1.0 - m.w}, std::pair{m.b, m.a == m.b ? 0.0 : m.w}}) {
        if (!(w > 0.0)) continue;
        const motion::Motion& clip = db.clips[static_cast<std::size_t>(r.plan.segments[s].clip)].motion;
        const bool stands = sources.at(r.plan.segments[s].clip).held[i][static_cast<std::size_t>(source_frame_at(r.segments[s], clip, t))];
        if (s == m.a) outgoing_stands = stands;
        held = held && stands;
      }
      if (held) last_held = f;
      const std::size_t s = m.a != m.b && m.w >= 0.5 ? m.b : m.a;
      const int clip_index = r.plan.segments[s].clip;
      const motion::Motion& clip = db.clips[static_cast<std::size_t>(clip_index)].motion;
      const Source& src = sources.at(clip_index);
      const std::size_t sf = static_cast<std::size_t>(source_frame_at(r.segments[s], clip, t));
      const char ss = src.lodge.frame_state[i][sf], ds = lodge.frame_state[i][static_cast<std::size_t>(f)];
      const char sd = src.on_dance_ground.frame_state[i][sf];
      moved_contact[i] += sd >= 1 ? 1 : 0;
      moved_skating[i] += sd == 2 ? 1 : 0;
      dance_contact[i] += ds >= 1 ? 1 : 0;
      dance_skating[i] += ds == 2 ? 1 : 0;
      played_contact[i] += ss >= 1 ? 1 : 0;
      played_skating[i] += ss == 2 ? 1 : 0;
      if (ss == 2 && ds != 2) deficit[i] += 1;
      if (!(ds == 2 && ss != 2)) continue;
      const double h = 0.5 * dt;
      const double rate = (map_time(r.segments[s].map, t + h) - map_time(r.segments[s].map, t - h)) / (2.0 * h);
      const int region = blend ? (held ? 1 : 0) : held ? 2 : f - last_held <= ease ? 3 : 4;
      const int source = ss == 0 ? 2 : src.toe_speed_m_s[i][sf] * rate > 0.3 ? 0 : 1;
      excess[region][source][i] += 1;
      if (region == 0) {
        (outgoing_stands ? one_clip_outgoing : one_clip_incoming)[i] += 1;
        by_junction[m.b][i] += 1;
      }
    }
  }
  const auto share = [&](const double* counts, const double* contacts) {
    double sum = 0.0;
    for (int i = 0; i < 2; ++i) sum += contacts[i] > 0 ? counts[i] / contacts[i] : 0.0;
    return sum / 2.0;
  };
  for (int a = 0; a < SkatingCauses::kRegions; ++a)
    for (int b = 0; b < SkatingCauses::kSources; ++b) out.excess[a][b] = share(excess[a][b], dance_contact);
  out.one_clip_outgoing = share(one_clip_outgoing, dance_contact);
  out.one_clip_incoming = share(one_clip_incoming, dance_contact);
  out.junctions = static_cast<int>(r.segments.size()) - 1;
  out.junctions_with_one_clip_excess = static_cast<int>(by_junction.size());
  const double one_clip = out.one_clip_outgoing + out.one_clip_incoming;
  for (const auto& entry : by_junction)
    if (one_clip > 0.0) out.worst_junction_one_clip = std::max(out.worst_junction_one_clip, share(entry.second.data(), dance_contact) / one_clip);
  out.deficit = share(deficit, dance_contact);
  out.dance_from_states = share(dance_skating, dance_contact);
  out.played = share(played_skating, played_contact);
  out.played_on_dance_ground = share(moved_skating, moved_contact);
  out.dance = lodge.ratio;
  return out;
}

}  // namespace

// The causes of the skating gap (docs/feet.md, "Why the gap remains"), on Lodge's first-frame grounds and
// on the motions' floors: printed per dance and as means.
TEST_CASE("where the dances' excess skating frames come from", "[sync][dance][shared][foot_ik][skating_causes]") {
  CADENCE_REQUIRE_SHARED(shared);
  const std::vector<fs::path> songs = shared_songs(shared);
  REQUIRE(songs.size() >= 8);
  const char* regions[] = {"blend, one clip in contact", "blend, held", "held", "ease-out", "free"};
  const char* kinds[] = {"warp-sped", "slow", "no source contact"};
  std::ostringstream table;
  table << std::fixed << std::setprecision(3);
  std::vector<std::pair<std::string, DanceResult>> dances;
  for (const auto& [folder, suffix] : {std::pair{"bvh", "_poses.bvh"}, std::pair{"bvh-salsa", ".bvh"}}) {
    test::TempDir dir;
    const Database db = annotate_copy(shared / "data" / folder, suffix, dir);
    for (const fs::path& song : songs) {
      const audio::MusicAnalysis analysis = audio::analyze_music(song);
      const MusicBeats music = music_beats_of(analysis);
      dances.emplace_back(std::string(folder) + " | " + song.stem().string(),
                          synthesize_dance(load_clip_database(db.directory, db.index), music));
    }
  }
  for (const bool on_floor : {false, true}) {
    SkatingCauses total;
    int met = 0;
    table << (on_floor ? "\nGrounds: each motion's floor\n" : "Grounds: Lodge's first frame\n")
          << "| clips | song | target | played | played on the dance's ground | dance | excess | deficit | largest | "
             "ground offset cm | one clip: outgoing / incoming stands | junctions with it (of all) | its worst junction | met |\n";
    for (const auto& [name, r] : dances) {
      const SkatingCauses c = skating_causes(r, on_floor);
      CHECK(c.dance_from_states == Approx(c.dance).margin(1e-12));
      double excess = 0.0, largest = -1.0;
      int la = 0, lb = 0;
      for (int a = 0; a < SkatingCauses::kRegions; ++a)
        for (int b = 0; b < SkatingCauses::kSources; ++b) {
          excess += c.excess[a][b];
          total.excess[a][b] += c.excess[a][b];
          if (c.excess[a][b] > largest) std::tie(largest, la, lb) = std::tuple{c.excess[a][b], a, b};
        }
      const bool ok = c.dance <= 1.1 * c.target + 0.01;
      met += ok ? 1 : 0;
      total.deficit += c.deficit;
      total.target += c.target;
      total.played += c.played;
      total.played_on_dance_ground += c.played_on_dance_ground;
      total.dance += c.dance;
      total.ground_offset_cm += c.ground_offset_cm;
      table << "| " << name << " | " << c.target << " | " << c.played << " | " << c.played_on_dance_ground << " | "
            << c.dance << " | " << excess << " | " << c.deficit << " | " << regions[la] << ", " << kinds[lb] << " ("
            << largest << ") | " << std::setprecision(1) << c.ground_offset_cm << std::setprecision(3) << " | "
            << c.one_clip_outgoing << " / " << c.one_clip_incoming << " | " << c.junctions_with_one_clip_excess << " ("
            << c.junctions << ") | " << c.worst_junction_one_clip << " | " << (ok ? "yes" : "no") << " |\n";
      total.one_clip_outgoing += c.one_clip_outgoing;
      total.one_clip_incoming += c.one_clip_incoming;
    }
    const double n = static_cast<double>(dances.size());
    table << "means over " << dances.size() << " dances: target " << total.target / n << ", played " << total.played / n
          << ", played on the dance's ground " << total.played_on_dance_ground / n << ", dance " << total.dance / n
          << ", deficit " << total.deficit / n << ", ground offset " << total.ground_offset_cm / n
          << " cm; one clip in contact: outgoing stands " << total.one_clip_outgoing / n << ", incoming "
          << total.one_clip_incoming / n << "; criterion met " << met << "\n| region | warp-sped | slow | no source contact |\n";
    for (int a = 0; a < SkatingCauses::kRegions; ++a) {
      table << "| " << regions[a];
      for (int b = 0; b < SkatingCauses::kSources; ++b) table << " | " << total.excess[a][b] / n;
      table << " |\n";
    }
  }
  WARN(table.str());
}

// Issue 17, item 3's alternative to sliding or releasing a foot that a junction's two clips put at
// different places: moving the junction to where both feet agree. Measured, not built: for every
// released or slid foot of the 16 benchmark dances, would moving its junction one music beat earlier or
// later (the outgoing segment playing on along its own time map, or the incoming one starting along its
// own, each clip's contacts as the foot IK detects them, a clip's pose held past its ends as the renderer
// holds it) leave no frame of the blend window in which the foot stands in both clips (so no held run
// crosses the junction and no move is needed)? Printed per dance (docs/feet.md).
TEST_CASE("how often a one-beat shift of a junction would avoid a foot move", "[sync][dance][shared][foot_ik][junction_shift]") {
  CADENCE_REQUIRE_SHARED(shared);
  const std::vector<fs::path> songs = shared_songs(shared);
  REQUIRE(songs.size() >= 8);
  std::ostringstream table;
  table << "| clips | song | moves (released / slid) | both stand in the unshifted window | avoided 1 beat earlier | "
           "later | either | a clip held past its end in both shifts |\n";
  int all_moves = 0, all_avoided = 0, all_unshifted_both = 0;
  for (const auto& [folder, suffix] : {std::pair{"bvh", "_poses.bvh"}, std::pair{"bvh-salsa", ".bvh"}}) {
    test::TempDir dir;
    const Database db = annotate_copy(shared / "data" / folder, suffix, dir);
    for (const fs::path& song : songs) {
      const MusicBeats music = music_beats_of(audio::analyze_music(song));
      const DanceResult r = synthesize_dance(load_clip_database(db.directory, db.index), music);
      const ClipDatabase& cdb = r.database;
      const std::vector<motion::LegChain> legs = motion::find_legs(cdb.skeleton);
      REQUIRE(legs.size() == 2);
      const double scale = motion::metres_per_unit(cdb.skeleton, legs);
      std::map<int, std::vector<std::vector<char>>> masks;  // per used clip, per leg, per source frame
      for (const PlanSegment& s : r.plan.segments) {
        if (masks.count(s.clip) != 0) continue;
        const motion::Motion& m = cdb.clips[static_cast<std::size_t>(s.clip)].motion;
        const motion::ClipContacts c = motion::detect_contacts(motion::forward_kinematics(m), m.frame_time_s, legs, cdb.up, scale);
        for (const motion::FootContacts& foot : c.feet) masks[s.clip].push_back(motion::contact_mask(foot, m.frame_count()));
      }
      // Whether the foot stands in both clips somewhere in the window, and whether a clip is held there.
      struct Window {
        bool both = false, held = false;
      };
      const auto both_stand = [&](std::size_t j, std::size_t leg, double from_s, double to_s) {
        Window out;
        for (double t = from_s; t <= to_s + 1e-9; t += r.motion.frame_time_s) {
          bool both = true;
          for (const std::size_t s : {j, j + 1}) {
            const motion::Motion& m = cdb.clips[static_cast<std::size_t>(r.plan.segments[s].clip)].motion;
            const double source_s = map_time(r.segments[s].map, t);
            out.held = out.held || source_s < 0.0 || source_s > m.duration_s();
            const int frame = source_frame_at(r.segments[s], m, t);
            both = both && masks.at(r.plan.segments[s].clip)[leg][static_cast<std::size_t>(frame)] != 0;
          }
          out.both = out.both || both;
        }
        return out;
      };
      int moves = 0, released = 0, unshifted_both = 0, earlier = 0, later = 0, either = 0, held = 0;
      for (const JunctionFootMove& move : r.foot_moves) {
        if (move.move != "release" && move.move != "slide") continue;
        ++moves;
        released += move.move == "release" ? 1 : 0;
        const std::size_t j = static_cast<std::size_t>(move.transition);
        REQUIRE(j + 1 < r.segments.size());
        std::size_t leg = 0;
        while (leg < legs.size() && legs[leg].name != move.foot) ++leg;
        REQUIRE(leg < legs.size());
        const double start_s = r.segments[j + 1].start_s, window_s = r.blend_windows_s[j];
        // The music beat period at the junction: to the next beat (the previous one at the last beat).
        const std::vector<double>& beats = music.beat_times_s;
        std::size_t b = static_cast<std::size_t>(std::lower_bound(beats.begin(), beats.end(), start_s - 1e-6) - beats.begin());
        b = std::min(b, beats.size() - 2);
        const double beat_s = beats[b + 1] - beats[b];
        unshifted_both += both_stand(j, leg, start_s, start_s + window_s).both ? 1 : 0;
        const Window e = both_stand(j, leg, start_s - beat_s, start_s - beat_s + window_s);
        const Window l = both_stand(j, leg, start_s + beat_s, start_s + beat_s + window_s);
        earlier += e.both ? 0 : 1;
        later += l.both ? 0 : 1;
        either += e.both && l.both ? 0 : 1;
        held += e.held && l.held ? 1 : 0;
      }
      table << "| " << folder << " | " << song.stem().string() << " | " << moves << " (" << released << " / "
            << moves - released << ") | " << unshifted_both << " | " << earlier << " | " << later << " | " << either
            << " | " << held << " |\n";
      CHECK(either <= moves);
      all_moves += moves;
      all_avoided += either;
      all_unshifted_both += unshifted_both;
    }
  }
  table << "over the 16 dances: " << all_moves << " moves, the foot standing in both clips in the unshifted blend window in "
        << all_unshifted_both << ", avoided by a one-beat shift either way in " << all_avoided << "\n";
  WARN(table.str());
  // The moves exist because a held run crosses the blend: the foot stands in both clips there.
  CHECK(all_moves > 0);
  CHECK(all_unshifted_both * 10 >= all_moves * 9);
}
