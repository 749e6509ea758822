// Loading a motion database from disk for the synthesizer: the clips of an annotated directory,
// chosen from the index before they are read.
#pragma once

#include <filesystem>

#include "motion/annotation.h"
#include "motion/skeleton.h"
#include "sync/synth/dance.h"

namespace cadence::sync {

// The usable clips of an annotated directory (select_usable_clips). The output skeleton is `rig`'s, or when
// null that of the rig (its set of joint names, as clips are matched) whose clips - index entries without
// error, with at least 2 planning beats - hold the most planning beats (ties: the rig met first in index
// order), taken from its first clip in index order; the choice is described in skeleton_choice. Clips
// whose entry failed or with fewer than 2 beats are skipped with a warning without being read; the others
// are read (motion::read_bvh) with their planning_beats (the index's energy per beat where the beats are
// all kept) and, on another rig, retargeted onto the output skeleton or skipped when they do not map.
// Throws IoError / ParseError from reading, Error when no clip is usable.
// `joint_map`: as select_usable_clips'.
ClipDatabase load_clip_database(const std::filesystem::path& directory, const motion::MotionIndex& index,
                                const motion::Motion* rig = nullptr, const motion::JointMap& joint_map = {});

}  // namespace cadence::sync
