#include "cli/cmd_dance.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <set>

#include <CLI/CLI.hpp>

#include "audio/analyze.h"
#include "cli/blend_scene.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "motion/annotation.h"
#include "motion/bvh.h"
#include "motion/fk.h"
#include "sync/eval/alignment.h"
#include "sync/io/clip_database.h"
#include "sync/io/plan_file.h"
#include "sync/synth/dance.h"
#include "sync/preview/report.h"

namespace cadence::cli {

namespace fs = std::filesystem;

void setup_dance(CLI::App& sub, DanceCliOptions& options) {
  sub.add_option("music", options.music, "music file (WAV, FLAC, Ogg, ...)")->required();
  sub.add_option("--db", options.database, "motion database directory (*.bvh, annotated into DIR/index.json)")->required();
  sub.add_option("-o,--output", options.output, "output BVH")->required();
  sub.add_option("--index", options.index, "annotation index of DIR (default DIR/index.json), refreshed when stale");
  sub.add_option("--plan", options.plan, "plan JSON (default: OUT with extension .plan.json)");
  sub.add_option("--fps", options.fps, "output frame rate (default: the first usable clip's)")->check(CLI::PositiveNumber);
  sub.add_option("--seed", options.seed, "seed for the planner's tie-breaking jitter")->capture_default_str();
  sub.add_option("--max-speed-change", options.max_speed_change,
                 "playback speed stays within [1/(1+x), 1+x]")->capture_default_str()->check(CLI::Range(0.01, 1.0));
  sub.add_option("--variety", options.variety,
                 "cost per second of source material the dance already played (0: alignment only)")
      ->capture_default_str()->check(CLI::Range(0.0, 100.0));
  sub.add_option("--junction-weight", options.junction_weight,
                 "cost of a junction off a bar start (half of it on a bar start inside a section, none at a section start)")
      ->capture_default_str()->check(CLI::Range(0.0, 100.0));
  sub.add_option("--section-intensity", options.section_intensity,
                 "cost per beat of playing material whose motion energy departs from its section's target (the "
                 "loudest section the most energetic material, the quietest the calmest; 0: off)")
      ->capture_default_str()->check(CLI::Range(0.0, 100.0));
  sub.add_flag("--repeat-sections", options.repeat_sections,
               "a section that repeats an earlier one (a chorus) dances the same source frames as its first occurrence");
  sub.add_option("--blend-window-s", options.blend_window_s,
                 "shortest junction blend window, s: the blend begins at the junction beat and runs over this window after it (at least --blend-window-beats local motion-beat periods)")
      ->capture_default_str()->check(CLI::Range(0.02, 2.0));
  sub.add_option("--blend-window-beats", options.blend_window_beats,
                 "the blend window spans at least this many local motion-beat periods (0: --blend-window-s only)")
      ->capture_default_str()->check(CLI::Range(0.0, 4.0));
  sub.add_flag("--no-foot-ik", options.no_foot_ik,
               "do not hold feet in contact with leg IK through the blends and time warps");
  sub.add_option("--foot-slide-max", options.foot_slide_max_m_s,
                 "a held foot that a junction's two clips put at different places slides there over its contact "
                 "when no faster than this, m/s (0: set down after the contact)")
      ->capture_default_str()->check(CLI::Range(0.0, 10.0));
  sub.add_option("--skeleton", options.skeleton, "BVH whose skeleton the output uses; clips of other rigs are retargeted onto it (default: the rig whose usable clips hold the most motion beats)");
  sub.add_option("--joint-map", options.joint_map,
                 "joint map for a rig the name tables do not know: lines SOURCE_JOINT OUTPUT_JOINT, used for the clips whose rig has every source joint it names (as `cadence retarget`)");
  sub.add_option("--report", options.report, "also write the HTML alignment report (as `cadence report`)");
  sub.add_option("--blend", options.blend, "also write a ready Blender scene of the dance (as `cadence scene`)");
  sub.add_option("--blender", options.blender, "Blender executable for --blend (default: `blender` on PATH)");
}

namespace {

// Refuses, before the long work, an output that would replace a clip of the database: an existing
// *.bvh file below the database directory is a clip (annotate reads every one of them).
void refuse_database_clip(const fs::path& output, const fs::path& database) {
  std::error_code ec;
  if (!fs::is_regular_file(output, ec)) return;
  std::string ext = output.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
  if (ext != ".bvh") return;
  const fs::path relative = fs::weakly_canonical(output, ec).lexically_relative(fs::weakly_canonical(database, ec));
  if (!ec && !relative.empty() && *relative.begin() != "..")
    throw IoError(output.string() + ": refusing to overwrite a clip of the database " + database.string());
}

// DIR/index.json, annotated again where clips are new or changed (motion/annotation.h re-uses the rest).
motion::MotionIndex refresh_index(const fs::path& directory, const fs::path& index_path) {
  motion::MotionIndex previous;
  motion::AnnotateOptions options;
  std::error_code ec;
  if (fs::exists(index_path, ec)) {
    try {
      previous = motion::load_index(index_path);
      options.previous = &previous;
    } catch (const Error& e) {
      std::cerr << "warning: " << e.what() << "; annotating every clip again\n";
    }
  }
  motion::AnnotateResult result = motion::annotate_directory(directory, options);
  if (result.annotated > 0 || options.previous == nullptr || previous.clips.size() != result.index.clips.size()) {
    try {
      motion::save_index(result.index, index_path);
      std::cerr << "annotated " << result.annotated << " clips into " << index_path.string() << "\n";
    } catch (const IoError& e) {
      std::cerr << "warning: cannot save the index (" << e.what() << "); using it from memory\n";
    }
  }
  return std::move(result.index);
}

}  // namespace

int run_dance(const DanceCliOptions& options) {
  const fs::path music_path = options.music;
  const fs::path database = options.database;
  const fs::path output = options.output;
  fs::path plan_path = options.plan;
  if (plan_path.empty()) plan_path = fs::path(output).replace_extension(".plan.json");
  refuse_same_file(output, music_path);
  refuse_same_file(plan_path, music_path);
  if (!options.report.empty()) refuse_same_file(options.report, music_path);
  if (fs::path(output).lexically_normal() == plan_path.lexically_normal())
    throw ParameterError("dance: --plan and -o name the same file " + output.string());
  if (!fs::is_directory(database)) throw IoError(database.string() + ": not a directory");
  for (const fs::path& written :
       {output, plan_path, fs::path(options.report), fs::path(options.blend), fs::path(options.index)})
    if (!written.empty()) refuse_database_clip(written, database);
  BlendSceneOptions scene;
  scene.blender = options.blender;
  scene.command = "dance";
  if (!options.blend.empty()) {
    refuse_same_file(options.blend, music_path);
    check_blend_scene_setup(options.blend, scene);  // before the long work: Blender and the script exist
  }

  audio::AnalyzeOptions analyze;
  analyze.sections = true;  // for the planner's structure terms and the report's section bands
  const audio::MusicAnalysis analysis = audio::analyze_music(music_path, analyze);
  for (const std::string& w : analysis.warnings) std::cerr << "warning: " << w << "\n";
  if (analysis.beat_times_s.size() < 2)
    throw Error(music_path.string() + ": " + std::to_string(analysis.beat_times_s.size()) +
                " beats detected; a dance needs at least 2");
  const sync::MusicBeats music = sync::music_beats_of(analysis);

  const fs::path index_path = options.index.empty() ? database / "index.json" : fs::path(options.index);
  refuse_same_file(index_path, music_path);
  const motion::MotionIndex index = refresh_index(database, index_path);
  std::optional<motion::Motion> skeleton_source;
  if (!options.skeleton.empty()) skeleton_source = motion::read_bvh(options.skeleton);
  const motion::JointMap joint_map = options.joint_map.empty() ? motion::JointMap{} : motion::read_joint_map(options.joint_map);
  sync::ClipDatabase db =
      sync::load_clip_database(database, index, skeleton_source ? &*skeleton_source : nullptr, joint_map);
  for (const std::string& w : db.warnings) std::cerr << "warning: " << w << "\n";
  if (!db.skeleton_choice.empty()) std::cout << db.skeleton_choice << "\n";
  std::cout << "database: " << db.clips.size() << " usable clips of " << index.clips.size() << " ("
            << sync::rig_usage_summary(db) << "; " << db.warnings.size() << " skipped):";
  for (std::size_t r = 0; r < db.rigs.size(); ++r) std::cout << (r == 0 ? " " : ", ") << db.rigs[r];
  std::cout << "\n";

  sync::DanceOptions dance;
  dance.plan.max_speed_change = options.max_speed_change;
  dance.plan.seed = options.seed;
  dance.plan.variety = options.variety;
  dance.plan.junction_weight = options.junction_weight;
  dance.plan.section_intensity_weight = options.section_intensity;
  dance.plan.repeat_sections = options.repeat_sections;
  if (options.fps > 0.0) dance.frame_time_s = 1.0 / options.fps;
  dance.blend_window_s = options.blend_window_s;
  dance.blend_window_beats = options.blend_window_beats;
  dance.foot_ik = !options.no_foot_ik;
  dance.foot_slide_max_m_s = options.foot_slide_max_m_s;
  const sync::DanceResult result = sync::synthesize_dance(std::move(db), music, dance);
  for (const std::string& w : result.warnings) std::cerr << "warning: " << w << "\n";

  motion::write_bvh(result.motion, output);
  const motion::Motion written = motion::read_bvh(output);

  sync::AlignmentInputs inputs;
  inputs.output = &written;
  inputs.music_beats_s = music.beat_times_s;
  std::set<int> used;
  for (const sync::PlanSegment& seg : result.plan.segments) {
    used.insert(seg.clip);
    inputs.speed_ratios.insert(inputs.speed_ratios.end(), seg.speed_ratios.begin(), seg.speed_ratios.end());
  }
  for (int c : used) inputs.sources.push_back(&result.database.clips[static_cast<std::size_t>(c)].motion);
  inputs.junction_times_s = result.junction_times_s;
  inputs.min_instant_speed = std::numeric_limits<double>::infinity();
  inputs.max_instant_speed = 0.0;
  for (const sync::RenderedSegment& r : result.segments) {
    inputs.min_instant_speed = std::min(inputs.min_instant_speed, r.min_speed);
    inputs.max_instant_speed = std::max(inputs.max_instant_speed, r.max_speed);
  }
  inputs.band_min = result.plan.min_speed_ratio;
  inputs.band_max = result.plan.max_speed_ratio;
  sync::AlignmentCheckOptions check_options;
  check_options.junction_window_s = result.junction_window_s;
  const sync::AlignmentCheck check = sync::check_alignment(inputs, check_options);

  sync::PlanJsonContext context;
  context.music_path = music_path.string();
  context.music_tempo_bpm = analysis.tempo_bpm;
  context.output_path = output.string();
  context.seed = options.seed;
  context.alignment_json = sync::alignment_to_json(check);
  const std::string plan_json = sync::dance_plan_json(result, music, context);
  write_file_atomically(plan_path, [&](std::ostream& out) { out << plan_json; });
  // The skating figures of the summary line: the report's own when it is written (it has run forward
  // kinematics on the dance and its sources already), measured here otherwise.
  sync::SkatingFigures skating, source_skating;
  if (!options.report.empty()) {
    const sync::ReportMetrics metrics = sync::write_dance_report(options.report, written, result, music, analysis,
                                                                 music_path, output.string(), plan_path.string());
    skating = metrics.skating;
    source_skating = metrics.source_skating;
  } else {
    skating = sync::measure_skating_figures(written, motion::guess_world_up_axis(written));
    source_skating = sync::source_skating_figures(result);
  }

  std::string scene_summary;
  if (!options.blend.empty()) {
    std::vector<NamedStart> starts;
    for (std::size_t i = 0; i < result.plan.segments.size() && i < result.segments.size(); ++i)
      starts.push_back({result.segments[i].start_s,
                        result.database.clips[static_cast<std::size_t>(result.plan.segments[i].clip)].name});
    scene_summary = write_blend_scene(options.blend, written, output, music_path, scene_markers(analysis, starts), scene);
  }

  std::cout << "music: " << music_path.string() << ", " << analysis.tempo_bpm << " BPM, " << music.beat_times_s.size()
            << " beats, " << analysis.duration_s << " s\n";
  std::cout << sync::dance_summary(result, music) << sync::alignment_summary(check)
            << sync::skating_summary(skating, source_skating)
            << sync::foot_moves_summary(result.foot_moves);
  std::cout << "wrote " << output.string() << " and " << plan_path.string()
            << (options.report.empty() ? std::string() : " and " + options.report) << "\n";
  if (!options.blend.empty()) std::cout << "wrote " << options.blend << ": " << scene_summary << "\n";
  return kExitOk;
}

Command add_dance(CLI::App& app) {
  auto options = std::make_shared<DanceCliOptions>();
  CLI::App* sub = app.add_subcommand("dance", "Synthesize a BVH dance whose motion beats land on the music's beats");
  setup_dance(*sub, *options);
  return make_command(sub, options, [](const auto& o) { return run_dance(o); });
}

}  // namespace cadence::cli
