// libFuzzer target for the BVH reader: any input either parses or throws cadence::Error (never
// crashes, hangs or trips a sanitizer). An input that parses must also survive forward kinematics,
// and write -> read must give back the same hierarchy, channels, frame count and frame time.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstdio>
#include <string>
#include <string_view>

#include "core/error.h"
#include "motion/bvh.h"
#include "motion/fk.h"

namespace {

[[noreturn]] void finding(const char* what) {
  std::fprintf(stderr, "fuzz_bvh finding: %s\n", what);
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cadence::motion;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  Motion motion;
  try {
    motion = parse_bvh(text, "fuzz.bvh");
  } catch (const cadence::Error&) {
    return 0;  // rejected with a message: the expected outcome for most inputs
  }
  if (motion.channels.cols() != motion.skeleton.channel_count()) finding("channel columns differ from the skeleton");
  if (!motion.channels.allFinite() || !(motion.frame_time_s > 0.0)) finding("non-finite values accepted");

  const double work = static_cast<double>(motion.frame_count()) * fk_point_count(motion.skeleton);
  if (motion.skeleton.joint_count() > 0 && work < 1e6) {
    const PointMatrix points = forward_kinematics(motion);
    if (points.cols() != 3 * fk_point_count(motion.skeleton)) finding("FK point count");
  }

  // Round trip. Values beyond 1e12 may overflow when converted to degrees and back; skip those.
  // (maxCoeff of an empty matrix is undefined: a clip with no frames or channels has nothing to overflow.)
  if (motion.skeleton.joint_count() == 0 ||
      (motion.channels.size() > 0 && motion.channels.cwiseAbs().maxCoeff() > 1e12))
    return 0;
  std::string written;
  try {
    written = format_bvh(motion);
  } catch (const cadence::Error&) {
    finding("format_bvh rejected a motion parse_bvh accepted");
  }
  Motion back;
  try {
    back = parse_bvh(written, "fuzz-rewritten.bvh");
  } catch (const cadence::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    finding("parse_bvh rejected what format_bvh wrote");
  }
  if (back.skeleton.names != motion.skeleton.names || back.skeleton.parents != motion.skeleton.parents ||
      back.skeleton.channels != motion.skeleton.channels ||
      back.skeleton.end_sites.size() != motion.skeleton.end_sites.size() ||
      back.frame_count() != motion.frame_count() || back.frame_time_s != motion.frame_time_s)
    finding("write -> read changed the clip's structure");
  return 0;
}
