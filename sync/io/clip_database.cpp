#include "sync/io/clip_database.h"

#include <algorithm>
#include <string>

#include "motion/bvh.h"
#include "sync/synth/rig.h"

namespace cadence::sync {

ClipDatabase load_clip_database(const std::filesystem::path& directory, const motion::MotionIndex& index,
                                const motion::Motion* rig, const motion::JointMap& joint_map) {
  // Usability is decided from the index before any file is read; the output rig is chosen by
  // select_usable_clips among the clips read (the same choice: skipped clips hold fewer than 2 beats).
  std::vector<std::string> warnings;
  std::vector<ClipInput> inputs;
  for (const motion::ClipAnnotation& clip : index.clips) {
    if (!clip.error.empty()) {
      warnings.push_back(clip.path + ": skipped, annotation failed: " + clip.error);
      continue;
    }
    std::vector<double> beat_times = motion::planning_beats(clip.beats, clip.frame_time_s);
    if (beat_times.size() < kMinClipBeats) {
      warnings.push_back(too_few_beats_warning(clip.path, beat_times.size()));
      continue;
    }
    ClipInput in;
    in.name = clip.path;
    in.motion = motion::read_bvh(directory / clip.path);
    if (beat_times == clip.beats.beat_times_s) in.energy_per_beat = clip.beats.energy_per_beat;
    in.beat_times_s = std::move(beat_times);
    in.beat_confidence = std::clamp(clip.beats.confidence, 0.0, 1.0);
    in.contacts = clip.contacts;
    inputs.push_back(std::move(in));
  }
  ClipDatabase db = select_usable_clips(std::move(inputs), rig, joint_map);
  warnings.insert(warnings.end(), db.warnings.begin(), db.warnings.end());
  db.warnings = std::move(warnings);
  return db;
}

}  // namespace cadence::sync
