// BVH reading and writing (Biovision Hierarchy, as written by CMU conversions, MotionBuilder, Mixamo,
// Blender). Accepts any hierarchy depth, any rotation order per joint (mixed within a file), position
// channels on any joint, 3- or 6-channel roots, End Sites, tabs, CRLF, runs of spaces, scientific
// notation, a missing final newline and a tab after "Frames:".
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "motion/motion.h"

namespace cadence::motion {

// Reads a BVH file. Throws IoError if it cannot be read, ParseError "path:line: expected X, found Y"
// for bad content (truncated file, wrong count of numbers on a frame line, fewer frame lines than
// "Frames:" declares, non-numbers, NaN/Inf, Frame Time <= 0, unbalanced braces, unknown channel names,
// duplicate joint names). Never allocates more frames than the file's bytes can hold.
Motion read_bvh(const std::filesystem::path& path);

// Parses BVH text already in memory; `name` is used in error messages in place of a path.
Motion parse_bvh(std::string_view text, const std::string& name);

// Writes a BVH with the same hierarchy, names, channel orders and End Sites; rotations are converted
// back to degrees; Frame Time gets >= 7 significant digits. Written atomically (temporary file, then
// rename). Throws IoError on failure, or if `path` is the file `motion` was read from (`source`);
// ParameterError if the motion is inconsistent (channels not matching the skeleton, NaN/Inf values,
// frame_time_s <= 0, parents not in depth-first order).
void write_bvh(const Motion& motion, const std::filesystem::path& path,
               const std::filesystem::path& source = {});

// The BVH text write_bvh writes (LF line ends, values with 6 decimals, rotations in degrees). Throws
// ParameterError if channels does not match the skeleton or holds NaN/Inf, or frame_time_s <= 0.
std::string format_bvh(const Motion& motion);

}  // namespace cadence::motion
