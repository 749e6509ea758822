#include "sync/eval/alignment.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/beat_metrics.h"
#include "core/error.h"
#include "motion/fk.h"

namespace cadence::sync {

double chance_share(const std::vector<double>& music_beats_s, const std::vector<double>& motion_beats_s,
                    const std::vector<double>& shifts, double tolerance_s) {
  const std::vector<double> music = sorted_copy(music_beats_s);
  if (music.size() < 2 || shifts.empty()) return 0.0;
  double sum = 0.0;
  for (double shift : shifts) {
    std::vector<double> moved;
    moved.reserve(music.size());
    for (std::size_t i = 0; i < music.size(); ++i) {
      const double interval = i + 1 < music.size() ? music[i + 1] - music[i] : music[i] - music[i - 1];
      moved.push_back(music[i] + shift * interval);
    }
    sum += share_matched(moved, motion_beats_s, tolerance_s);
  }
  return sum / static_cast<double>(shifts.size());
}

std::vector<double> alignment_beats_s(const motion::MotionBeats& beats, double frame_time_s) {
  if (beats.method != motion::BeatMethod::velocity) return motion::planning_beats(beats, frame_time_s);
  std::vector<double> out;
  out.reserve(beats.coarse_beat_frames.size());
  for (int f : beats.coarse_beat_frames) out.push_back(frames_to_seconds(f, frame_time_s));
  return out;
}

namespace {

DetectorCheck detect_and_compare(const motion::Motion& output, const std::vector<double>& music,
                                 motion::MotionBeatOptions beat_options, motion::BeatMethod method,
                                 const AlignmentCheckOptions& options) {
  beat_options.method = method;
  const motion::MotionBeats beats = motion::detect_motion_beats(output, beat_options);
  DetectorCheck check;
  check.method = motion::beat_method_name(method);
  check.motion_beats_s = alignment_beats_s(beats, output.frame_time_s);
  if (method != motion::BeatMethod::velocity) {
    check.grid_share = share_matched(music, beats.beat_times_s, options.tolerance_s);
    check.tempo_bpm = beats.tempo_bpm;
  }
  check.alignment = measure_beat_alignment(music, check.motion_beats_s, {options.tolerance_s, options.sigma_s});
  check.chance_share = chance_share(music, check.motion_beats_s, options.chance_shifts, options.tolerance_s);
  check.above_chance = check.alignment.share_matched - check.chance_share;
  return check;
}

}  // namespace

std::vector<double> source_accelerations(const motion::Motion& clip) {
  std::vector<double> values;
  if (clip.frame_count() < 3) return values;
  const Eigen::MatrixXd a = point_accelerations(motion::forward_kinematics(clip), clip.frame_time_s);
  values.reserve(static_cast<std::size_t>((a.rows() - 2) * a.cols()));
  for (Eigen::Index f = 1; f + 1 < a.rows(); ++f)
    for (Eigen::Index p = 0; p < a.cols(); ++p) values.push_back(a(f, p));
  return values;
}

AlignmentCheck check_alignment(const AlignmentInputs& inputs, const AlignmentCheckOptions& options) {
  if (inputs.output == nullptr) throw ParameterError("alignment check: no output motion");
  if (!(options.tolerance_s > 0.0) || !(options.sigma_s > 0.0) || !(options.junction_window_s > 0.0))
    throw ParameterError("alignment check: tolerance_s, sigma_s and junction_window_s must be > 0");
  const motion::Motion& out = *inputs.output;
  AlignmentCheck check;
  check.tolerance_s = options.tolerance_s;
  check.sigma_s = options.sigma_s;
  check.stpca = detect_and_compare(out, inputs.music_beats_s, options.stpca, motion::BeatMethod::stpca, options);
  check.velocity = detect_and_compare(out, inputs.music_beats_s, options.velocity, motion::BeatMethod::velocity, options);
  if (!inputs.speed_ratios.empty()) {
    check.min_speed_ratio = *std::min_element(inputs.speed_ratios.begin(), inputs.speed_ratios.end());
    check.max_speed_ratio = *std::max_element(inputs.speed_ratios.begin(), inputs.speed_ratios.end());
  }
  check.min_instant_speed = inputs.min_instant_speed;
  check.max_instant_speed = inputs.max_instant_speed;
  check.band_min = inputs.band_min;
  check.band_max = inputs.band_max;

  // Accelerations of the sources (all points, all interior frames) and at the output's junctions.
  std::vector<double> source_values;
  for (const motion::Motion* source : inputs.sources) {
    if (source == nullptr) continue;
    const std::vector<double> values = source_accelerations(*source);
    source_values.insert(source_values.end(), values.begin(), values.end());
  }
  check.source_p99_acceleration = junction_reference_p99(std::move(source_values));
  check.junction_times_s = inputs.junction_times_s;
  if (!inputs.junction_times_s.empty() && out.frame_count() >= 3) {
    const JunctionAcceleration j =
        measure_junction_acceleration(motion::forward_kinematics(out), out.frame_time_s, inputs.junction_times_s,
                                      options.junction_window_s, check.source_p99_acceleration);
    check.junction_peak_acceleration = j.peak_per_junction;
    check.junction_ratio = j.ratio_per_junction;
    check.worst_junction_ratio = j.worst_ratio;
  }
  return check;
}

namespace {

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json numbers(const std::vector<double>& values) {
  nlohmann::json a = nlohmann::json::array();
  for (double v : values) a.push_back(number_or_null(v));
  return a;
}

nlohmann::json detector_json(const DetectorCheck& d) {
  const BeatAlignment& a = d.alignment;
  return {{"method", d.method},
          {"motion_beat_count", a.motion_beat_count},
          {"music_beat_count", a.music_beat_count},
          {"share_within_tolerance", a.share_matched},
          {"chance_share", d.chance_share},
          {"above_chance", d.above_chance},
          {"f_measure", a.f_measure},
          {"beat_alignment_score_over_music_beats", a.score_over_music},
          {"beat_alignment_score_over_motion_beats", a.score_over_motion},
          {"offset_mean_s", number_or_null(a.offsets.mean_s)},
          {"offset_median_abs_s", number_or_null(a.offsets.median_abs_s)},
          {"offset_p95_abs_s", number_or_null(a.offsets.p95_abs_s)},
          {"offsets_s", numbers(a.offsets_s)},
          {"detected_tempo_bpm", d.tempo_bpm},
          {"grid_beats_share_within_tolerance", d.grid_share},
          {"motion_beat_times_s", numbers(d.motion_beats_s)}};
}

}  // namespace

std::string alignment_to_json(const AlignmentCheck& c) {
  nlohmann::json j = {
      {"measured_on", "the written BVH, read back"},
      {"tolerance_s", c.tolerance_s},
      {"sigma_s", c.sigma_s},
      {"chance", "same motion beats vs music beats moved by +-20, 25, 30 % of a beat (mean share)"},
      {"stpca", detector_json(c.stpca)},
      {"velocity", detector_json(c.velocity)},
      {"speed_ratio_min", c.min_speed_ratio},
      {"speed_ratio_max", c.max_speed_ratio},
      {"instant_speed_min", c.min_instant_speed},
      {"instant_speed_max", c.max_instant_speed},
      {"speed_band", {c.band_min, c.band_max}},
      {"source_p99_acceleration", c.source_p99_acceleration},
      {"junction_times_s", numbers(c.junction_times_s)},
      {"junction_peak_acceleration", numbers(c.junction_peak_acceleration)},
      {"junction_acceleration_ratio", numbers(c.junction_ratio)},
      {"worst_junction_ratio", c.worst_junction_ratio}};
  return j.dump();
}

std::string alignment_summary(const AlignmentCheck& c) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(2);
  for (const DetectorCheck* d : {&c.stpca, &c.velocity}) {
    const BeatAlignment& a = d->alignment;
    s << "alignment (" << d->method << ", re-detected on the written BVH): " << a.share_matched
      << " of music beats within ±" << std::setprecision(0) << c.tolerance_s * 1000 << " ms" << std::setprecision(2)
      << " (chance " << d->chance_share << ", +" << d->above_chance << "), beat alignment score (σ "
      << std::setprecision(0) << c.sigma_s * 1000 << " ms" << std::setprecision(2) << ") " << a.score_over_music
      << " over music beats, " << a.score_over_motion << " over motion beats";
    if (std::isfinite(a.offsets.median_abs_s))
      s << ", median |offset| " << std::setprecision(0) << a.offsets.median_abs_s * 1000 << " ms" << std::setprecision(2);
    s << "\n";
  }
  s << "speed ratio " << c.min_speed_ratio << "-" << c.max_speed_ratio << " per beat (instantaneous "
    << c.min_instant_speed << "-" << c.max_instant_speed << "; band " << c.band_min << "-" << c.band_max << ")\n";
  s << "junctions: " << c.junction_times_s.size() << ", worst junction acceleration ratio " << c.worst_junction_ratio
    << " (peak joint acceleration / the source clips' p99; re-measured on the written BVH)\n";
  return s.str();
}

}  // namespace cadence::sync
