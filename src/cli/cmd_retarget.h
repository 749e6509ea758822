// `cadence retarget IN.bvh --to RIG.bvh -o OUT.bvh [--joint-map FILE]`: puts the motion of one clip on
// another skeleton (motion/retarget.h): joints paired by role (built-in name tables, or the map file),
// world-space bone directions matched per frame, the root path scaled by the hip heights. Prints the
// pairs used and the output joints left at rest; writes OUT atomically.
#pragma once

#include <string>

#include "cli/command.h"
#include "motion/retarget.h"

namespace cadence::cli {

struct RetargetOptions {
  std::string input;      // the source clip
  std::string rig;        // a BVH whose skeleton is the output's (its frames give its up axis)
  std::string output;     // the BVH to write
  std::string joint_map;  // empty: the built-in name tables only
};

void setup_retarget(CLI::App& sub, RetargetOptions& options);
// Throws ParseError "FILE:LINE: ..." for an unreadable clip or map, a map naming unknown joints or two
// source joints for one output joint, and a rig whose required joints cannot be found (the line of its
// ROOT); IoError when OUT is one of the inputs or cannot be written. Nothing is written on error.
int run_retarget(const RetargetOptions& options);
Command add_retarget(CLI::App& app);

// Throws the ParseError for a mapping that does not map: the file of the rig lacking joints (`input` or
// `rig`, at the line of its ROOT) and the missing roles.
[[noreturn]] void throw_unmappable(const motion::JointMapping& mapping, const std::string& input,
                                   const std::string& rig);

}  // namespace cadence::cli
