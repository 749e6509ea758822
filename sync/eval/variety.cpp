#include "sync/eval/variety.h"

#include <algorithm>
#include <map>
#include <string>

#include "core/error.h"

namespace cadence::sync {

VarietyMetrics measure_variety(const std::vector<PlayedFrame>& frames, double frame_time_s, double tolerance_s) {
  if (!(frame_time_s > 0.0)) throw ParameterError("variety: frame_time_s=" + std::to_string(frame_time_s) + " must be > 0");
  if (!(tolerance_s >= 0.0)) throw ParameterError("variety: tolerance_s=" + std::to_string(tolerance_s) + " must be >= 0");
  VarietyMetrics out;
  if (frames.empty()) return out;

  // Source span of every segment: the time map is monotone, so a segment plays one interval of its clip.
  struct Span {
    int segment = 0;
    int clip = 0;
    double lo = 0.0, hi = 0.0;
  };
  std::vector<Span> spans;
  std::map<int, long> frames_per_clip;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const PlayedFrame& p = frames[f];
    if (f > 0 && p.segment < frames[f - 1].segment)
      throw ParameterError("variety: segment indices decrease at output frame " + std::to_string(f));
    if (spans.empty() || spans.back().segment != p.segment) spans.push_back({p.segment, p.clip, p.source_time_s, p.source_time_s});
    spans.back().lo = std::min(spans.back().lo, p.source_time_s);
    spans.back().hi = std::max(spans.back().hi, p.source_time_s);
    ++frames_per_clip[p.clip];
  }
  out.distinct_clips = static_cast<int>(frames_per_clip.size());
  for (const auto& [clip, count] : frames_per_clip)
    if (static_cast<double>(count) / static_cast<double>(frames.size()) > out.top_clip_share) {
      out.top_clip = clip;
      out.top_clip_share = static_cast<double>(count) / static_cast<double>(frames.size());
    }

  long repeated = 0, run = 0, longest = 0;
  std::size_t span = 0;
  for (const PlayedFrame& p : frames) {
    while (spans[span].segment != p.segment) ++span;
    bool again = false;
    for (std::size_t k = 0; k < span && !again; ++k)
      again = spans[k].clip == p.clip && p.source_time_s >= spans[k].lo - tolerance_s && p.source_time_s <= spans[k].hi + tolerance_s;
    repeated += again ? 1 : 0;
    run = again ? run + 1 : 0;
    longest = std::max(longest, run);
  }
  out.repeated_source_share = static_cast<double>(repeated) / static_cast<double>(frames.size());
  out.longest_repeat_s = static_cast<double>(longest) * frame_time_s;
  return out;
}

}  // namespace cadence::sync
