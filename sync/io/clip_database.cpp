#include "sync/io/clip_database.h"

#include <algorithm>
#include <optional>
#include <sstream>
#include <string>

#include "motion/bvh.h"
#include "sync/synth/rig.h"

namespace cadence::sync {

ClipDatabase load_clip_database(const std::filesystem::path& directory, const motion::MotionIndex& index,
                                const motion::Skeleton* skeleton) {
  // Decide usability from the index (names) before reading any file.
  std::vector<std::vector<double>> beats(index.clips.size());
  for (std::size_t i = 0; i < index.clips.size(); ++i)
    if (index.clips[i].error.empty()) beats[i] = motion::planning_beats(index.clips[i].beats, index.clips[i].frame_time_s);
  std::string reference_key;
  std::string reference = "the --skeleton file";
  std::string choice;
  std::size_t reference_clip = index.clips.size();
  if (skeleton != nullptr) {
    reference_key = rig_key(skeleton->names);
  } else {
    // The rig whose usable clips hold the most motion beats (rig_with_most_beats); its first clip in
    // index order gives the output skeleton.
    std::vector<std::string> keys;
    std::vector<std::size_t> beat_counts;
    for (std::size_t i = 0; i < index.clips.size(); ++i) {
      keys.push_back(rig_key(index.clips[i].joint_names));
      beat_counts.push_back(beats[i].size());
    }
    const RigChoice rig = rig_with_most_beats(keys, beat_counts);
    if (rig.clip < index.clips.size()) {
      reference_clip = rig.clip;
      const motion::ClipAnnotation& clip = index.clips[reference_clip];
      reference_key = keys[reference_clip];
      reference = clip.path;
      std::ostringstream msg;
      msg << "output skeleton: the rig of " << clip.path << " (" << clip.joint_names.size() << " joints), whose usable clips hold "
          << rig.beats << " motion beats, the most of " << rig.rigs << (rig.rigs == 1 ? " rig" : " rigs")
          << " (--skeleton picks another)";
      choice = msg.str();
    }
  }
  std::vector<std::string> warnings;
  std::vector<ClipInput> inputs;
  std::optional<motion::Skeleton> reference_skeleton;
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
    if (rig_key(clip.joint_names) != reference_key) {
      warnings.push_back(other_rig_warning(clip.path, reference));
      continue;
    }
    ClipInput in;
    in.name = clip.path;
    in.motion = motion::read_bvh(directory / clip.path);
    in.beat_times_s = beat_times;
    if (beat_times == clip.beats.beat_times_s) in.energy_per_beat = clip.beats.energy_per_beat;
    in.beat_confidence = std::clamp(clip.beats.confidence, 0.0, 1.0);
    if (i == reference_clip) reference_skeleton = in.motion.skeleton;
    inputs.push_back(std::move(in));
  }
  if (skeleton == nullptr && reference_skeleton) skeleton = &*reference_skeleton;
  ClipDatabase db = select_usable_clips(std::move(inputs), skeleton);
  warnings.insert(warnings.end(), db.warnings.begin(), db.warnings.end());
  db.warnings = std::move(warnings);
  db.skeleton_choice = choice;
  return db;
}

}  // namespace cadence::sync
