// Beat-time comparison metrics shared by the music evaluation (audio) and the alignment checks (sync).
// All times in seconds; inputs need not be sorted (they are sorted internally); empty inputs are valid.
//
//   trim_beats(beats, min_time_s)            drop beats before min_time_s (mir_eval: ignore the first 5 s)
//   nearest_offsets_s(reference, estimated)  per reference beat: nearest estimated beat - reference beat
//                                            (s, signed; NaN for every beat when estimated is empty)
//   share_matched(reference, estimated, tol) share of reference beats with an estimated beat within ±tol
//   beat_f_measure(reference, estimated, tol) mir_eval's F-measure: one-to-one matches within ±tol,
//                                            F = 2 P R / (P + R); 0 when either list is empty
//   beat_alignment_score(over, to, sigma)    mean over the beats of `over` of exp(-d² / (2 σ²)), d the
//                                            distance to the nearest beat of `to` (Li et al. 2021, AIST++
//                                            "BeatAlign"; σ in seconds). 0 when either list is empty.
// percentile (used by several of these callers) is in core/numerics.h.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "core/numerics.h"

namespace cadence {

inline std::vector<double> sorted_copy(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values;
}

inline std::vector<double> trim_beats(const std::vector<double>& beats_s, double min_time_s = 5.0) {
  std::vector<double> out;
  for (double t : beats_s)
    if (t >= min_time_s) out.push_back(t);
  return out;
}

// Distance-signed offset from t to the nearest value of the sorted list `sorted_s` (nearest - t).
inline double nearest_offset_s(const std::vector<double>& sorted_s, double t) {
  if (sorted_s.empty()) return std::numeric_limits<double>::quiet_NaN();
  auto it = std::lower_bound(sorted_s.begin(), sorted_s.end(), t);
  double best = std::numeric_limits<double>::infinity();
  if (it != sorted_s.end()) best = *it - t;
  if (it != sorted_s.begin() && std::abs(*std::prev(it) - t) <= std::abs(best)) best = *std::prev(it) - t;
  return best;
}

inline std::vector<double> nearest_offsets_s(const std::vector<double>& reference_s,
                                             const std::vector<double>& estimated_s) {
  const std::vector<double> est = sorted_copy(estimated_s);
  std::vector<double> out;
  out.reserve(reference_s.size());
  for (double r : sorted_copy(reference_s)) out.push_back(nearest_offset_s(est, r));
  return out;
}

inline double share_matched(const std::vector<double>& reference_s, const std::vector<double>& estimated_s,
                            double tolerance_s = 0.070) {
  if (reference_s.empty()) return 0.0;
  std::size_t hits = 0;
  for (double d : nearest_offsets_s(reference_s, estimated_s))
    if (std::abs(d) <= tolerance_s) ++hits;
  return static_cast<double>(hits) / static_cast<double>(reference_s.size());
}

// Size of a maximum one-to-one matching of beats within ±tol. For points on a line with a symmetric
// window, the greedy two-pointer sweep over both sorted lists is maximal.
inline std::size_t count_one_to_one_matches(const std::vector<double>& reference_s,
                                            const std::vector<double>& estimated_s, double tolerance_s) {
  const std::vector<double> ref = sorted_copy(reference_s);
  const std::vector<double> est = sorted_copy(estimated_s);
  std::size_t i = 0, j = 0, hits = 0;
  while (i < ref.size() && j < est.size()) {
    if (est[j] < ref[i] - tolerance_s) {
      ++j;
    } else if (est[j] > ref[i] + tolerance_s) {
      ++i;
    } else {
      ++hits;
      ++i;
      ++j;
    }
  }
  return hits;
}

inline double beat_f_measure(const std::vector<double>& reference_s, const std::vector<double>& estimated_s,
                             double tolerance_s = 0.070) {
  if (reference_s.empty() || estimated_s.empty()) return 0.0;
  const double hits = static_cast<double>(count_one_to_one_matches(reference_s, estimated_s, tolerance_s));
  if (hits == 0.0) return 0.0;
  const double precision = hits / static_cast<double>(estimated_s.size());
  const double recall = hits / static_cast<double>(reference_s.size());
  return 2.0 * precision * recall / (precision + recall);
}

inline double beat_alignment_score(const std::vector<double>& over_s, const std::vector<double>& to_s,
                                   double sigma_s = 0.050) {
  if (over_s.empty() || to_s.empty()) return 0.0;
  const std::vector<double> to = sorted_copy(to_s);
  double sum = 0.0;
  for (double t : over_s) {
    const double d = nearest_offset_s(to, t);
    sum += std::exp(-d * d / (2.0 * sigma_s * sigma_s));
  }
  return sum / static_cast<double>(over_s.size());
}

}  // namespace cadence
