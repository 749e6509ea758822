// A ready Blender scene of a dance (`cadence scene`, `cadence dance --blend`): runs Blender headless
// with Cadence's scene script (share/blender/cadence_scene.py), which imports the dance with Blender's
// own BVH importer, adds the music as a sound strip at frame 1, one timeline marker per music beat
// (cli/markers.h), a renderable stick character, a ground plane and a camera framing the dance, and
// saves a .blend. Choices and the lookup of Blender and the script: docs/blender-scene.md.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "audio/analyze.h"
#include "cli/markers.h"
#include "motion/motion.h"

namespace cadence::cli {

struct BlendSceneOptions {
  std::string blender;               // --blender PATH; empty: `blender` on PATH
  double metres_per_file_unit = 0.0; // --scale; 0: guessed from the character's height (guess_metres_per_unit)
  std::string command = "scene";     // prefixes the error messages ("scene: ...", "dance: ...")
};

// Metres per BVH unit: the first of metres, centimetres, millimetres and inches in which the rest
// pose's height (motion/skeleton.h rest_height) is a person's, 1.2-2.3 m; otherwise the scale that
// makes the character 1.75 m tall. A character without height gives 1.
double guess_metres_per_unit(const motion::Skeleton& skeleton);

// The scene's markers: one per beat of the music (beat_markers), each segment start (a plan segment's
// output start time and clip name) on its nearest beat (with_starts, kind segment).
std::vector<BeatMarker> scene_markers(const audio::MusicAnalysis& music, const std::vector<NamedStart>& segment_starts);

// The checks write_blend_scene makes before it runs Blender, for callers that want them before long work
// (analysis, planning): the output is a .blend, --scale is valid, Blender and the script are found.
// Throws as write_blend_scene.
void check_blend_scene_setup(const std::filesystem::path& output, const BlendSceneOptions& options);

// Builds the scene and writes it to `output` (.blend) atomically: Blender saves a temporary file beside
// it, renamed over `output` only when Blender reported success. `motion` is the dance as read from
// `motion_path` (the file Blender imports); markers are in music time, one per beat.
// Throws ParameterError for a bad --scale or an output that is not a .blend or names an input; IoError
// naming --blender when no Blender is found, or Blender is too old or fails (with its message).
// Returns the script's summary ("31 bones, frames 1-1597 at 59.9988 fps, 40 markers").
std::string write_blend_scene(const std::filesystem::path& output, const motion::Motion& motion,
                       const std::filesystem::path& motion_path, const std::filesystem::path& music_path,
                       const std::vector<BeatMarker>& markers, const BlendSceneOptions& options);

// The scene script: beside the installed binary (BINDIR/<relative path to DATADIR>/cadence/blender/,
// i.e. PREFIX/share/cadence/blender/cadence_scene.py), else in the source tree the binary was built
// from (share/blender/cadence_scene.py). Throws IoError listing both when neither exists.
std::filesystem::path find_scene_script();

// The Blender executable: `option_value` when not empty (it must be an executable file), else the
// first `blender` on PATH. Throws IoError naming --blender otherwise.
std::filesystem::path find_blender(const std::string& option_value, const std::string& command);

}  // namespace cadence::cli
