// A motion clip: a skeleton, the frame time exactly as read, and one row of channel values per frame.
#pragma once

#include <Eigen/Core>

#include "core/units.h"
#include "motion/skeleton.h"

namespace cadence::motion {

// Row-major so that one frame's channels are contiguous (FK reads a frame at a time).
using FrameMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct Motion {
  Skeleton skeleton;
  double frame_time_s = 0.0;  // exactly as read from "Frame Time:", > 0
  FrameMatrix channels;       // frames x skeleton.channel_count(); rotations in RADIANS, positions in
                              // file units, columns in BVH order (skeleton.first_channel per joint)

  int frame_count() const { return static_cast<int>(channels.rows()); }
  double fps() const { return 1.0 / frame_time_s; }
  double duration_s() const { return clip_duration_s(frame_count(), frame_time_s); }
};

}  // namespace cadence::motion
