#include "sync/io/clip_database.h"

#include <algorithm>
#include <sstream>
#include <string>

#include "motion/bvh.h"
#include "sync/synth/rig.h"

namespace cadence::sync {

ClipDatabase load_clip_database(const std::filesystem::path& directory, const motion::MotionIndex& index,
                                const motion::Motion* rig) {
  // Decide usability from the index before reading any file.
  std::vector<std::vector<double>> beats(index.clips.size());
  for (std::size_t i = 0; i < index.clips.size(); ++i)
    if (index.clips[i].error.empty()) beats[i] = motion::planning_beats(index.clips[i].beats, index.clips[i].frame_time_s);
  std::string choice;
  if (rig == nullptr) {
    // The rig whose usable clips hold the most motion beats (rig_with_most_beats); select_usable_clips
    // makes the same choice on the clips read below (the same clips, in the same order).
    std::vector<std::string> keys;
    std::vector<std::size_t> beat_counts;
    for (std::size_t i = 0; i < index.clips.size(); ++i) {
      keys.push_back(rig_key(index.clips[i].joint_names));
      beat_counts.push_back(beats[i].size());
    }
    const RigChoice chosen = rig_with_most_beats(keys, beat_counts);
    if (chosen.clip < index.clips.size()) {
      const motion::ClipAnnotation& clip = index.clips[chosen.clip];
      std::ostringstream msg;
      msg << "output skeleton: the rig of " << clip.path << " (" << clip.joint_names.size() << " joints), whose usable clips hold "
          << chosen.beats << " motion beats, the most of " << chosen.rigs << (chosen.rigs == 1 ? " rig" : " rigs")
          << " (--skeleton picks another)";
      choice = msg.str();
    }
  }
  std::vector<std::string> warnings;
  std::vector<ClipInput> inputs;
  for (std::size_t i = 0; i < index.clips.size(); ++i) {
    const motion::ClipAnnotation& clip = index.clips[i];
    if (!clip.error.empty()) {
      warnings.push_back(clip.path + ": skipped, annotation failed: " + clip.error);
      continue;
    }
    const std::vector<double>& beat_times = beats[i];
    if (beat_times.size() < kMinClipBeats) {
      warnings.push_back(too_few_beats_warning(clip.path, beat_times.size()));
      continue;
    }
    ClipInput in;
    in.name = clip.path;
    in.motion = motion::read_bvh(directory / clip.path);
    in.beat_times_s = beat_times;
    if (beat_times == clip.beats.beat_times_s) in.energy_per_beat = clip.beats.energy_per_beat;
    in.beat_confidence = std::clamp(clip.beats.confidence, 0.0, 1.0);
    inputs.push_back(std::move(in));
  }
  ClipDatabase db = select_usable_clips(std::move(inputs), rig);
  warnings.insert(warnings.end(), db.warnings.begin(), db.warnings.end());
  db.warnings = std::move(warnings);
  db.skeleton_choice = choice;
  return db;
}

}  // namespace cadence::sync
