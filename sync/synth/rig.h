// Rigs: for the synthesizer a rig is a set of joint names (same_joint_names). The default output rig
// and the warnings for skipped clips, shared by select_usable_clips (clips in memory) and
// load_clip_database (clips chosen from an index before they are read). Clips of another rig are
// retargeted onto the output skeleton when their joints map (motion/retarget.h), else skipped.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "motion/retarget.h"

namespace cadence::sync {

// The rig's key: the sorted joint names, one per line.
std::string rig_key(std::vector<std::string> joint_names);

// The default output rig: of the clips with at least 2 beats (beat_counts[i] >= 2), the first clip of the
// rig (keys[i]) whose clips hold the most beats, ties going to the rig met first; clip == keys.size()
// when no clip qualifies. `rigs` counts the rigs among them.
struct RigChoice {
  std::size_t clip = 0;
  std::size_t beats = 0;
  int rigs = 0;
};
RigChoice rig_with_most_beats(const std::vector<std::string>& keys, const std::vector<std::size_t>& beat_counts);

// A clip needs at least this many motion beats to be used.
constexpr std::size_t kMinClipBeats = 2;

// The warning for a clip skipped for too few beats, or for joint names other than those of the
// output skeleton (`reference`: where that skeleton came from).
std::string too_few_beats_warning(const std::string& clip, std::size_t beat_count);
std::string other_rig_warning(const std::string& clip, const std::string& reference);
// The warning for a clip whose rig does not map onto the output skeleton: the required joint roles
// (motion::required_joint_roles) missing in the clip's rig or in the output's.
std::string unmappable_rig_warning(const std::string& clip, const std::string& reference,
                                   const motion::JointMapping& mapping);

// A joint map (--joint-map) is written for one source rig: it applies to a clip whose rig holds every
// source joint it names (and is then passed to motion::map_joints); other clips map without it.
bool joint_map_applies(const motion::JointMap& joint_map, const motion::Skeleton& source);
// The output side of a map is checked once for the output skeleton, by motion's check (the one
// map_joints makes): ParseError "map:line: ..." for a line naming an output joint the skeleton lacks.
using motion::check_joint_map_outputs;

}  // namespace cadence::sync
