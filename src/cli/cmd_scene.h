// `cadence scene --motion DANCE.bvh --music MUSIC [--plan PLAN.json] -o OUT.blend [--blender PATH]
// [--scale M]`: a ready Blender scene of a dance (cli/blend_scene.h): the dance imported with Blender's
// BVH importer, the music as a sound strip at frame 1, a timeline marker per music beat named bar.beat
// (with the plan's segment starts named by clip), fps and frame range from the dance, a camera and a
// ground plane. Runs Blender headless; writes OUT.blend atomically.
#pragma once

#include <string>

#include "cli/command.h"

namespace cadence::cli {

struct SceneCmdOptions {
  std::string motion;            // the dance BVH (any BVH clip)
  std::string music;             // the music it dances to
  std::string plan;              // optional plan JSON written by `cadence dance`: segment starts
  std::string output;            // OUT.blend
  std::string blender;           // --blender PATH; empty: `blender` on PATH
  double metres_per_file_unit = 0.0;  // --scale; 0: guessed from the character's height
};

void setup_scene(CLI::App& sub, SceneCmdOptions& options);
// Reads the inputs, analyzes the music, builds and writes the scene; returns the exit code.
int run_scene(const SceneCmdOptions& options);
Command add_scene(CLI::App& app);

}  // namespace cadence::cli
