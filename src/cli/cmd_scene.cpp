#include "cli/cmd_scene.h"

#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "audio/analyze.h"
#include "cli/blend_scene.h"
#include "motion/bvh.h"
#include "sync/io/plan_file.h"
#include "sync/preview/report.h"

namespace cadence::cli {

void setup_scene(CLI::App& sub, SceneCmdOptions& o) {
  sub.add_option("--motion", o.motion, "the dance BVH (written by `cadence dance`, or any BVH clip)")
      ->required()
      ->check(CLI::ExistingFile);
  sub.add_option("--music", o.music, "the music file it dances to (a sound strip at frame 1)")
      ->required()
      ->check(CLI::ExistingFile);
  sub.add_option("--plan", o.plan, "plan JSON written by `cadence dance`: segment starts become named markers")
      ->check(CLI::ExistingFile);
  sub.add_option("-o,--output", o.output, "the Blender scene to write (.blend)")->required();
  sub.add_option("--blender", o.blender, "Blender executable (3.0 or newer; default: `blender` on PATH)");
  sub.add_option("--scale", o.metres_per_file_unit,
                 "metres per BVH unit (0: the unit in which the character is a person's height, else 1.75 m tall)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

int run_scene(const SceneCmdOptions& o) {
  BlendSceneOptions options;
  options.blender = o.blender;
  options.metres_per_file_unit = o.metres_per_file_unit;
  check_blend_scene_setup(o.output, options);
  const motion::Motion dance = motion::read_bvh(o.motion);
  const audio::MusicAnalysis music = audio::analyze_music(o.music);
  for (const std::string& w : music.warnings) std::cerr << "warning: " << w << "\n";
  std::vector<NamedStart> starts;
  if (!o.plan.empty())
    for (const sync::ReportSegment& s : sync::read_report_plan(o.plan).segments) starts.push_back({s.start_s, s.clip});
  const std::string summary = write_blend_scene(o.output, dance, o.motion, o.music, scene_markers(music, starts), options);
  std::cout << "wrote " << o.output << ": " << summary << "\n";
  return kExitOk;
}

Command add_scene(CLI::App& app) {
  auto options = std::make_shared<SceneCmdOptions>();
  CLI::App* sub = app.add_subcommand(
      "scene", "Write a ready Blender scene of a dance: the BVH, the music as a sound strip, a marker per beat");
  setup_scene(*sub, *options);
  return make_command(sub, options, [](const auto& o) { return run_scene(o); });
}

}  // namespace cadence::cli
