#include "sync/synth/rig.h"

#include <algorithm>
#include <map>
#include <set>

namespace cadence::sync {

std::string rig_key(std::vector<std::string> names) {
  std::sort(names.begin(), names.end());
  std::string key;
  for (const std::string& n : names) key += n + '\n';
  return key;
}

RigChoice rig_with_most_beats(const std::vector<std::string>& keys, const std::vector<std::size_t>& beat_counts) {
  std::map<std::string, std::size_t> beats_per_rig;
  for (std::size_t i = 0; i < keys.size(); ++i)
    if (beat_counts[i] >= kMinClipBeats) beats_per_rig[keys[i]] += beat_counts[i];
  RigChoice choice{keys.size(), 0, static_cast<int>(beats_per_rig.size())};
  std::set<std::string> seen;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (beat_counts[i] < kMinClipBeats || !seen.insert(keys[i]).second) continue;
    if (beats_per_rig[keys[i]] > choice.beats) choice = {i, beats_per_rig[keys[i]], choice.rigs};
  }
  return choice;
}

std::string too_few_beats_warning(const std::string& clip, std::size_t beat_count) {
  return clip + ": skipped, only " + std::to_string(beat_count) + " motion beats";
}

std::string other_rig_warning(const std::string& clip, const std::string& reference) {
  return clip + ": skipped, its joint names differ from the output skeleton's (" + reference + ")";
}

std::string unmappable_rig_warning(const std::string& clip, const std::string& reference,
                                   const motion::JointMapping& mapping) {
  const bool source_side = !mapping.missing_in_source.empty();
  std::string roles;
  for (motion::JointRole r : source_side ? mapping.missing_in_source : mapping.missing_in_output)
    roles += (roles.empty() ? "" : ", ") + std::string(motion::joint_role_name(r));
  return other_rig_warning(clip, reference) + " and do not map onto it: no joint for " + roles +
         (source_side ? " in the clip's rig" : " in the output rig");
}

bool joint_map_applies(const motion::JointMap& joint_map, const motion::Skeleton& source) {
  return !joint_map.entries.empty() &&
         std::all_of(joint_map.entries.begin(), joint_map.entries.end(),
                     [&](const motion::JointMapEntry& e) { return source.find_joint(e.source) >= 0; });
}

}  // namespace cadence::sync
