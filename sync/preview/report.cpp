#include "sync/preview/report.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/beat_metrics.h"
#include "core/error.h"
#include "core/units.h"
#include "motion/contacts.h"
#include "motion/foot_skating.h"
#include "sync/eval/alignment.h"
#include "sync/synth/time_warp.h"

namespace cadence::sync {

namespace detail {
extern const char kReportTemplate[];  // sync/preview/report_template.html, embedded at build time
}  // namespace detail

namespace {

using nlohmann::json;

constexpr std::string_view kDataPlaceholder = "/*CADENCE_DATA*/";

// Rounded for the page: 0.1 ms is far below anything drawn or heard.
double round_to(double x, double step) { return std::isfinite(x) ? std::round(x / step) * step : x; }
double round_time(double t_s) { return round_to(t_s, 1e-4); }

json number_or_null(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

std::string fixed(double x, int digits) {
  if (!std::isfinite(x)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, x);
  return buf;
}
std::string percent(double share) { return std::isfinite(share) ? fixed(100.0 * share, 0) + " %" : "n/a"; }
std::string milliseconds(double s) { return std::isfinite(s) ? fixed(1000.0 * s, 0) + " ms" : "n/a"; }
std::string signed_milliseconds(double s) {
  if (!std::isfinite(s)) return "n/a";
  const long ms = std::lround(1000.0 * s);
  return (ms > 0 ? "+" : "") + std::to_string(ms) + " ms";
}

void validate(const ReportInput& input, const ReportOptions& options) {
  if (!(input.frame_time_s > 0.0))
    throw ParameterError("report: frame_time_s=" + std::to_string(input.frame_time_s) + " must be > 0");
  if (input.points.cols() % 3 != 0)
    throw ParameterError("report: points has " + std::to_string(input.points.cols()) +
                         " columns, expected 3 per point");
  const auto point_count = static_cast<std::size_t>(input.points.cols() / 3);
  if (input.point_parents.size() != point_count)
    throw ParameterError("report: point_parents has " + std::to_string(input.point_parents.size()) +
                         " entries for " + std::to_string(point_count) + " points");
  for (std::size_t p = 0; p < point_count; ++p)
    if (input.point_parents[p] >= static_cast<int>(p) || input.point_parents[p] < -1)
      throw ParameterError("report: point_parents[" + std::to_string(p) + "]=" +
                           std::to_string(input.point_parents[p]) + " must be -1 or a smaller index");
  if (!(input.body_height > 0.0))
    throw ParameterError("report: body_height=" + std::to_string(input.body_height) + " must be > 0");
  if (options.max_curve_points < 100)
    throw ParameterError("report: max_curve_points=" + std::to_string(options.max_curve_points) +
                         " must be >= 100");
  if (!(options.skeleton_fps >= 1.0 && options.skeleton_fps <= 240.0))
    throw ParameterError("report: skeleton_fps=" + std::to_string(options.skeleton_fps) +
                         " must be in [1, 240]");
  if (!(options.position_step_fraction > 0.0 && options.position_step_fraction <= 0.05))
    throw ParameterError("report: position_step_fraction=" + std::to_string(options.position_step_fraction) +
                         " must be in (0, 0.05]");
  for (const SampledCurve* c : {&input.waveform_peak, &input.onset_envelope, &input.motion_curve})
    if (!c->values.empty() && !(c->step_s > 0.0))
      throw ParameterError("report: a curve with " + std::to_string(c->values.size()) +
                           " values has step_s=" + std::to_string(c->step_s) + ", must be > 0");
}

// Linear interpolation of a sampled curve at time t (clamped to its ends); NaN when empty.
double sample_at(const SampledCurve& curve, double t_s) {
  if (curve.values.empty()) return kNaN;
  const double x = std::clamp((t_s - curve.start_s) / curve.step_s, 0.0,
                              static_cast<double>(curve.values.size() - 1));
  const auto i = static_cast<std::size_t>(std::floor(x));
  const std::size_t j = std::min(i + 1, curve.values.size() - 1);
  const double a = x - static_cast<double>(i);
  return curve.values[i] * (1.0 - a) + curve.values[j] * a;
}

// A curve for drawing: values quantized to 0..1000 between lo and hi; longer curves become
// max_points / 2 buckets, each keeping its minimum and maximum in the order they occur, so peaks (the
// beats of the ST-PCA curve) survive decimation.
json decimated_curve(const SampledCurve& curve, int max_points) {
  if (curve.values.empty()) return nullptr;
  double lo = curve.values.front(), hi = lo;
  for (double v : curve.values) {
    if (!std::isfinite(v)) continue;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  const double span = hi > lo ? hi - lo : 1.0;
  auto quantize = [&](double v) { return std::isfinite(v) ? std::lround((v - lo) / span * 1000.0) : 0L; };
  json out = {{"t0", round_time(curve.start_s)}, {"lo", lo}, {"hi", hi}};
  std::vector<long> v;
  const std::size_t n = curve.values.size();
  const std::size_t max_n = static_cast<std::size_t>(max_points);
  if (n <= max_n) {
    out["pairs"] = false;
    out["dt"] = curve.step_s;
    for (double x : curve.values) v.push_back(quantize(x));
  } else {
    const std::size_t buckets = max_n / 2;
    out["pairs"] = true;
    out["dt"] = curve.step_s * static_cast<double>(n) / static_cast<double>(buckets);
    for (std::size_t b = 0; b < buckets; ++b) {
      const std::size_t first = b * n / buckets, last = std::max(first + 1, (b + 1) * n / buckets);
      std::size_t imin = first, imax = first;
      for (std::size_t i = first; i < last; ++i) {
        if (curve.values[i] < curve.values[imin]) imin = i;
        if (curve.values[i] > curve.values[imax]) imax = i;
      }
      v.push_back(quantize(curve.values[std::min(imin, imax)]));
      v.push_back(quantize(curve.values[std::max(imin, imax)]));
    }
    // The bucket's time origin is its start; the page draws the pair at 1/4 and 3/4 of it.
  }
  out["v"] = std::move(v);
  return out;
}

json rounded_times(const std::vector<double>& times_s) {
  json out = json::array();
  for (double t : sorted_copy(times_s)) out.push_back(round_time(t));
  return out;
}

json alignment_json(const BeatAlignment& a, const AlignmentOptions& o) {
  json offsets = json::array();
  for (double d : a.offsets_s) offsets.push_back(number_or_null(d));
  return {{"tolerance_s", o.tolerance_s},
          {"sigma_s", o.sigma_s},
          {"music_beat_count", a.music_beat_count},
          {"motion_beat_count", a.motion_beat_count},
          {"share_matched", a.share_matched},
          {"f_measure", a.f_measure},
          {"offset_mean_s", number_or_null(a.offsets.mean_s)},
          {"offset_median_abs_s", number_or_null(a.offsets.median_abs_s)},
          {"offset_p95_abs_s", number_or_null(a.offsets.p95_abs_s)},
          {"offset_max_abs_s", number_or_null(a.offsets.max_abs_s)},
          {"beat_alignment_score_over_music_beats", a.score_over_music},
          {"beat_alignment_score_over_motion_beats", a.score_over_motion},
          {"offsets_s", std::move(offsets)}};
}

json metrics_object(const ReportMetrics& m) {
  json out;
  out["duration_s"] = m.duration_s;
  out["frame_time_s"] = m.frame_time_s;
  out["has_music"] = m.has_music;
  out["has_plan"] = m.has_plan;
  out["motion"] = {{"tempo_bpm", m.motion_tempo_bpm},
                   {"beat_count", m.alignment.motion_beat_count},
                   {"beat_method", m.motion_beat_method}};
  if (m.has_music) {
    out["music"] = {{"tempo_bpm", m.music_tempo_bpm}, {"beat_count", m.alignment.music_beat_count}};
    out["alignment"] = alignment_json(m.alignment, m.options.alignment);
    out["alignment_velocity_beats"] =
        m.has_velocity_beats ? alignment_json(m.velocity_alignment, m.options.alignment) : json(nullptr);
  } else {
    out["music"] = nullptr;
    out["alignment"] = nullptr;
    out["alignment_velocity_beats"] = nullptr;
  }
  if (m.has_plan) {
    out["plan"] = {{"segment_count", m.segment_count},
                   {"speed_ratio_min", number_or_null(m.speed.min_ratio)},
                   {"speed_ratio_max", number_or_null(m.speed.max_ratio)},
                   {"speed_band", {m.speed_band_min, m.speed_band_max}},
                   {"speed_share_outside_band", m.speed.share_outside},
                   {"variety", {{"distinct_clips", m.variety.distinct_clips},
                                {"top_clip_share", m.variety.top_clip_share},
                                {"repeated_source_share", m.variety.repeated_source_share},
                                {"longest_repeat_s", m.variety.longest_repeat_s}}}};
    json peaks = json::array();
    for (double p : m.junctions.peak_per_junction) peaks.push_back(number_or_null(p));
    json ratios = json::array();
    for (double r : m.junctions.ratio_per_junction) ratios.push_back(number_or_null(r));
    out["junctions"] = {{"measured", "junction acceleration ratio: peak joint acceleration within +-window_s of "
                                     "each junction / 99th percentile of the used source clips' joint accelerations"},
                        {"window_s", m.junctions.window_s},
                        {"times_s", m.junctions.junction_times_s},
                        {"peak_acceleration_units_per_s2", std::move(peaks)},
                        {"acceleration_ratio", std::move(ratios)},
                        {"source_p99_units_per_s2", number_or_null(m.junctions.source_p99)},
                        {"worst_ratio", m.junctions.worst_ratio},
                        {"worst_acceleration_units_per_s2", number_or_null(m.junctions.worst_peak)},
                        {"worst_time_s", number_or_null(m.junctions.worst_time_s)}};
  } else {
    out["plan"] = nullptr;
    out["junctions"] = nullptr;
  }
  const FootSkate& f = m.foot_skate;
  out["foot_skate"] = {{"foot_points", f.foot_points},
                       {"body_height_units", f.body_height},
                       {"contact_height_fraction", m.options.foot_skate.contact_height_fraction},
                       {"floor_window_s", m.options.foot_skate.floor_window_s},
                       {"max_floor_drift_fraction", m.options.foot_skate.max_floor_drift_fraction},
                       {"floor_percentile", m.options.foot_skate.floor_percentile},
                       {"speed_baseline_s", m.options.foot_skate.speed_baseline_s},
                       {"slide_speed_fraction", m.options.foot_skate.slide_speed_fraction},
                       {"contact_share", f.contact_share},
                       {"mean_speed_units_per_s", number_or_null(f.mean_speed)},
                       {"p95_speed_units_per_s", number_or_null(f.p95_speed)},
                       {"mean_speed_body_heights_per_s", number_or_null(f.mean_speed_heights)},
                       {"sliding_share", number_or_null(f.sliding_share)}};
  const auto skating_json = [](const SkatingFigures& k) {
    return json{{"skating_ratio", number_or_null(k.ratio)},
                {"skating_contact_frames", k.contact_frames},
                {"pfc", number_or_null(k.pfc)}};
  };
  out["skating"] = skating_json(m.skating);
  out["source_skating"] = m.has_plan ? skating_json(m.source_skating) : json(nullptr);
  return out;
}

struct Row {
  std::string group;  // non-empty: a group heading row
  std::string name, value, definition;
};

std::vector<Row> metric_rows(const ReportMetrics& m) {
  std::vector<Row> rows;
  const AlignmentOptions& ao = m.options.alignment;
  const std::string tol = fixed(1000.0 * ao.tolerance_s, 0) + " ms";
  const std::string sigma = fixed(1000.0 * ao.sigma_s, 0) + " ms";
  rows.push_back({"Tempo and beats", "", "", ""});
  if (m.has_music)
    rows.push_back({"", "Music", fixed(m.music_tempo_bpm, 1) + " BPM, " +
                    std::to_string(m.alignment.music_beat_count) + " beats", "beat tracker of `cadence analyze`"});
  rows.push_back({"", "Motion", fixed(m.motion_tempo_bpm, 1) + " BPM, " +
                  std::to_string(m.alignment.motion_beat_count) + " beats",
                  "motion beats re-detected on this motion: " + m.motion_beat_method});
  if (m.has_music) {
    const BeatAlignment& a = m.alignment;
    rows.push_back({"Beat alignment (motion beats vs music beats)", "", "", ""});
    rows.push_back({"", "Music beats matched", percent(a.share_matched),
                    "share of the " + std::to_string(a.music_beat_count) +
                    " music beats with a motion beat within ±" + tol});
    rows.push_back({"", "F-measure", fixed(a.f_measure, 2),
                    "one-to-one matches within ±" + tol + ": F = 2PR/(P+R), precision over motion beats, "
                    "recall over music beats (mir_eval)"});
    rows.push_back({"", "Median |offset|", milliseconds(a.offsets.median_abs_s),
                    "offset = nearest motion beat − music beat, one per music beat"});
    rows.push_back({"", "95th percentile |offset|", milliseconds(a.offsets.p95_abs_s),
                    "same offsets, 95th percentile of the magnitude (linear interpolation)"});
    rows.push_back({"", "Mean offset", signed_milliseconds(a.offsets.mean_s),
                    "signed mean; > 0: the motion is late"});
    rows.push_back({"", "Beat alignment score, over music beats", fixed(a.score_over_music, 3),
                    "mean over music beats of exp(−d²/2σ²), d = distance to the nearest motion beat, σ = " +
                    sigma + " (direction of Siyao et al. 2022, Bailando)"});
    rows.push_back({"", "Beat alignment score, over motion beats", fixed(a.score_over_motion, 3),
                    "mean over motion beats of exp(−d²/2σ²), d = distance to the nearest music beat, σ = " +
                    sigma + " (direction of Li et al. 2021, AIST++)"});
    if (m.has_velocity_beats) {
      const BeatAlignment& v = m.velocity_alignment;
      rows.push_back({"", "Same with kinetic-velocity beats",
                      "matched " + percent(v.share_matched) + ", score " + fixed(v.score_over_music, 3) + " / " +
                          fixed(v.score_over_motion, 3),
                      std::to_string(v.motion_beat_count) + " AIST++ motion beats (minima of mean joint speed); "
                      "scores over music / over motion beats, σ = " + sigma});
    }
  }
  if (m.has_plan) {
    rows.push_back({"Plan", "", "", ""});
    rows.push_back({"", "Segments", std::to_string(m.segment_count), "runs of whole motion beats from one clip"});
    const VarietyMetrics& v = m.variety;
    rows.push_back({"", "Variety",
                    std::to_string(v.distinct_clips) + " clips, top clip " + percent(v.top_clip_share) + ", repeated " +
                        percent(v.repeated_source_share) + ", longest repeat " + fixed(v.longest_repeat_s, 1) + " s",
                    "distinct clips played; the largest share of output frames from one clip; the share of output "
                    "frames whose source frame an earlier segment already played; the longest run of such frames"});
    rows.push_back({"", "Speed-ratio range", fixed(m.speed.min_ratio, 3) + " – " + fixed(m.speed.max_ratio, 3),
                    "source seconds per output second over the plan's spans; allowed band " +
                        fixed(m.speed_band_min, 2) + " – " + fixed(m.speed_band_max, 2) + ", " +
                        percent(m.speed.share_outside) + " of spans outside"});
    const JunctionAcceleration& j = m.junctions;
    rows.push_back({"", "Worst junction acceleration ratio",
                    std::isfinite(j.worst_time_s) ? fixed(j.worst_ratio, 2) + "× at " + fixed(j.worst_time_s, 2) +
                                                        " s (" + fixed(j.worst_peak, 0) + " u/s²)"
                                                  : "n/a",
                    "peak |a| of any joint within ±" + fixed(j.window_s, 2) +
                        " s of a junction's blend middle (a: second difference of world positions / dt², file units "
                        "u per s²), over the 99th percentile p99 = " + fixed(j.source_p99, 0) +
                        " u/s² of the used source clips' joint accelerations (the synthesizer's junction bound)"});
  }
  const FootSkate& f = m.foot_skate;
  const FootSkateOptions& fo = m.options.foot_skate;
  rows.push_back({"Feet", "", "", ""});
  rows.push_back({"", "Foot skate during contact",
                  std::isfinite(f.mean_speed) ? fixed(f.mean_speed, 2) + " u/s (" +
                                                    fixed(100.0 * f.mean_speed_heights, 1) + " % height/s)"
                                              : "no contact",
                  "mean horizontal speed (over " + fixed(1000.0 * fo.speed_baseline_s, 0) + " ms) of the " +
                      std::to_string(f.foot_points.size()) +
                      " foot points (toe tips, toes, ankles) while in contact: less than " +
                      fixed(100.0 * fo.contact_height_fraction, 1) + " % of the body height (" +
                      fixed(f.body_height, 1) + " u) above the point's floor, its lowest height within ±" +
                      fixed(fo.floor_window_s, 1) + " s"});
  rows.push_back({"", "Sliding contacts", percent(f.sliding_share),
                  "share of contact frames sliding faster than " + fixed(100.0 * fo.slide_speed_fraction, 0) +
                      " % of the body height per second; 95th percentile speed " + fixed(f.p95_speed, 2) + " u/s"});
  rows.push_back({"", "Contact share", percent(f.contact_share), "share of frames with the foot point in contact"});
  const auto with_sources = [&](double value, double source, int digits) {
    std::string text = std::isfinite(value) ? fixed(value, digits) : std::string("n/a");
    if (m.has_plan) text += " (sources " + (std::isfinite(source) ? fixed(source, digits) : std::string("n/a")) + ")";
    return text;
  };
  const std::string sources_note = m.has_plan ? "; sources: the used clips' own figures, weighted by the output time "
                                                "each fills"
                                              : "";
  rows.push_back({"", "Skating ratio (Lodge)", with_sources(m.skating.ratio, m.source_skating.ratio, 3),
                  "share of contact frames (ankle within 8 cm, toe within 5 cm of the first frame's toe height; " +
                      fixed(m.skating.contact_frames, 0) +
                      " frames) whose toe moves faster than 0.3 m/s along the ground, mean of the two feet (Li et al. "
                      "2024); lengths in metres from the rig's leg length" + sources_note});
  rows.push_back({"", "PFC (EDGE)", with_sources(m.skating.pfc, m.source_skating.pfc, 3),
                  "physical foot contact score (Tseng et al. 2023): root acceleration times both feet's ground "
                  "speeds, mean x 10^4; low is better" + sources_note});
  return rows;
}

// Skeleton frames for the page: resampled to fps (linear interpolation between source frames),
// quantized to `step` units and delta-coded frame to frame (small integers: compact JSON).
json skeleton_json(const ReportInput& input, const ReportOptions& options) {
  const Eigen::Index frames = input.points.rows();
  const Eigen::Index cols = input.points.cols();
  const double source_fps = 1.0 / input.frame_time_s;
  const double fps = std::min(options.skeleton_fps, source_fps);
  const double duration_s = clip_duration_s(static_cast<long>(frames), input.frame_time_s);
  const long out_frames = frames == 0 ? 0 : static_cast<long>(std::floor(duration_s * fps + 1e-9)) + 1;
  const double step = options.position_step_fraction * input.body_height;
  std::vector<long long> data;
  data.reserve(static_cast<std::size_t>(out_frames * cols));
  std::vector<long long> previous(static_cast<std::size_t>(cols), 0);
  for (long k = 0; k < out_frames; ++k) {
    const double x = std::min(seconds_to_frames(static_cast<double>(k) / fps, input.frame_time_s),
                              static_cast<double>(frames - 1));
    const auto f0 = static_cast<Eigen::Index>(std::floor(x));
    const Eigen::Index f1 = std::min<Eigen::Index>(f0 + 1, frames - 1);
    const double a = x - static_cast<double>(f0);
    for (Eigen::Index c = 0; c < cols; ++c) {
      const double v = input.points(f0, c) * (1.0 - a) + input.points(f1, c) * a;
      const long long q = std::llround(v / step);
      data.push_back(q - previous[static_cast<std::size_t>(c)]);
      previous[static_cast<std::size_t>(c)] = q;
    }
  }
  return {{"points", cols / 3},
          {"frames", out_frames},
          {"fps", fps},
          {"step", step},
          {"up", static_cast<int>(input.up)},
          {"body_height", input.body_height},
          {"parents", input.point_parents},
          {"foot_points", input.foot_points},
          {"facing", input.facing.squaredNorm() > 0.0 ? json{input.facing.x(), input.facing.y(), input.facing.z()}
                                                      : json(nullptr)},
          {"data", std::move(data)}};
}

}  // namespace

namespace {

// Variety of a plan from its segments alone: output frame f plays the segment whose span holds it, at a
// source frame interpolated linearly between the segment's first and last (in source frames).
VarietyMetrics plan_variety(const ReportPlan& plan, double frame_time_s, double duration_s) {
  std::vector<PlayedFrame> frames;
  std::map<std::string, int> clip_ids;
  std::size_t k = 0;
  for (long f = 0; !plan.segments.empty() && frames_to_seconds(static_cast<double>(f), frame_time_s) <= duration_s + 1e-9; ++f) {
    const double t = frames_to_seconds(static_cast<double>(f), frame_time_s);
    while (k + 1 < plan.segments.size() && t >= plan.segments[k + 1].start_s) ++k;
    const ReportSegment& seg = plan.segments[k];
    const double span = seg.end_s - seg.start_s;
    const double u = span > 0.0 ? std::clamp((t - seg.start_s) / span, 0.0, 1.0) : 0.0;
    const int clip = clip_ids.emplace(seg.clip, static_cast<int>(clip_ids.size())).first->second;
    frames.push_back({static_cast<int>(k), clip, seg.source_first_frame + u * (seg.source_last_frame - seg.source_first_frame)});
  }
  return measure_variety(frames, frame_time_s, 0.5);
}

}  // namespace

ReportMetrics compute_report_metrics(const ReportInput& input, const ReportOptions& options) {
  validate(input, options);
  ReportMetrics m;
  m.options = options;
  m.has_music = input.has_music;
  m.has_plan = !input.plan.segments.empty();
  m.frame_time_s = input.frame_time_s;
  m.duration_s = clip_duration_s(static_cast<long>(input.points.rows()), input.frame_time_s);
  m.music_tempo_bpm = input.music_tempo_bpm;
  m.motion_tempo_bpm = input.motion_tempo_bpm;
  m.motion_beat_method = input.motion_beat_method;
  m.alignment = measure_beat_alignment(input.music_beats_s, input.motion_beats_s, options.alignment);
  m.has_velocity_beats = input.has_music && !input.velocity_beats_s.empty();
  if (m.has_velocity_beats)
    m.velocity_alignment = measure_beat_alignment(input.music_beats_s, input.velocity_beats_s, options.alignment);
  std::vector<double> ratios;
  for (const SpeedSpan& s : input.plan.speed) ratios.push_back(s.ratio);
  m.speed = measure_speed_range(ratios, input.plan.band_min, input.plan.band_max);
  m.speed_band_min = input.plan.band_min;
  m.speed_band_max = input.plan.band_max;
  m.segment_count = input.plan.segments.size();
  m.variety = plan_variety(input.plan, input.frame_time_s, clip_duration_s(static_cast<long>(input.points.rows()), input.frame_time_s));
  const ReportJunctions& junctions = input.plan.junctions;
  if (!junctions.junction_times_s.empty() && junctions.window_s > 0.0)
    m.junctions = measure_junction_acceleration(input.points, input.frame_time_s, junctions.junction_times_s,
                                                junctions.window_s, junctions.source_p99_acceleration);
  m.foot_skate = measure_foot_skate(input.points, input.frame_time_s, input.foot_points, input.up,
                                    input.body_height, options.foot_skate);
  m.skating = input.skating;
  m.source_skating = input.plan.source_skating;
  return m;
}

std::string report_metrics_json(const ReportMetrics& metrics) { return metrics_object(metrics).dump(2) + "\n"; }

std::string report_summary(const ReportMetrics& m) {
  std::ostringstream out;
  out << "motion: " << fixed(m.duration_s, 2) << " s, " << m.alignment.motion_beat_count << " motion beats, "
      << fixed(m.motion_tempo_bpm, 1) << " BPM (" << m.motion_beat_method << ")\n";
  if (m.has_music) {
    const BeatAlignment& a = m.alignment;
    const std::string tol = fixed(1000.0 * m.options.alignment.tolerance_s, 0);
    out << "music: " << a.music_beat_count << " beats, " << fixed(m.music_tempo_bpm, 1) << " BPM\n"
        << "alignment: " << percent(a.share_matched) << " of music beats matched within ±" << tol
        << " ms, F-measure " << fixed(a.f_measure, 2) << ", |offset| median " << milliseconds(a.offsets.median_abs_s)
        << " p95 " << milliseconds(a.offsets.p95_abs_s) << "\n"
        << "beat alignment score (sigma " << fixed(1000.0 * m.options.alignment.sigma_s, 0)
        << " ms): over music beats " << fixed(a.score_over_music, 3) << ", over motion beats "
        << fixed(a.score_over_motion, 3) << "\n";
  }
  if (m.has_plan) {
    out << "plan: " << m.segment_count << " segments, speed ratio " << fixed(m.speed.min_ratio, 3) << " - "
        << fixed(m.speed.max_ratio, 3) << " (band " << fixed(m.speed_band_min, 2) << " - "
        << fixed(m.speed_band_max, 2) << ")";
    if (std::isfinite(m.junctions.worst_time_s))
      out << ", worst junction acceleration ratio " << fixed(m.junctions.worst_ratio, 2) << " at "
          << fixed(m.junctions.worst_time_s, 2) << " s (peak joint acceleration / the source clips' p99)";
    out << "\nvariety: " << m.variety.distinct_clips << " clips, top clip " << percent(m.variety.top_clip_share)
        << ", repeated source " << percent(m.variety.repeated_source_share) << ", longest repeat "
        << fixed(m.variety.longest_repeat_s, 1) << " s\n";
  }
  const FootSkate& f = m.foot_skate;
  out << "foot skate: " << (std::isfinite(f.mean_speed) ? fixed(f.mean_speed, 2) + " u/s mean during contact, " +
                                                              percent(f.sliding_share) + " of contacts sliding"
                                                        : std::string("no foot contact found"))
      << " (contact in " << percent(f.contact_share) << " of foot frames)\n"
      << skating_summary(m.skating, m.source_skating);
  return out.str();
}

std::string render_report_html(const ReportInput& input, const ReportMetrics& metrics,
                               const ReportOptions& options) {
  validate(input, options);
  json data;
  data["title"] = input.title;
  data["motion_label"] = input.motion_label;
  data["music_label"] = input.music_label;
  data["plan_label"] = input.plan_label;
  data["audio_src"] = input.audio_src;
  data["frame_time_s"] = input.frame_time_s;
  data["duration_s"] = metrics.duration_s;
  data["tolerance_ms"] = 1000.0 * options.alignment.tolerance_s;
  if (input.has_music) {
    const std::vector<double> beats = sorted_copy(input.music_beats_s);
    double period = 0.0;
    if (beats.size() >= 2) {
      std::vector<double> gaps;
      for (std::size_t i = 1; i < beats.size(); ++i) gaps.push_back(beats[i] - beats[i - 1]);
      period = percentile(gaps, 50.0);
    }
    data["music"] = {{"duration_s", input.music_duration_s},
                     {"tempo_bpm", input.music_tempo_bpm},
                     {"beat_period_s", period},
                     {"beats_s", rounded_times(beats)},
                     {"downbeats_s", rounded_times(input.music_downbeats_s)},
                     {"wave", decimated_curve(input.waveform_peak, options.max_curve_points)},
                     {"onset", decimated_curve(input.onset_envelope, options.max_curve_points)}};
    json sections = json::array();
    const std::vector<std::string> names = audio::section_names(input.music_sections);
    for (std::size_t i = 0; i < input.music_sections.size(); ++i) {
      const audio::Section& sec = input.music_sections[i];
      sections.push_back({{"name", names[i]},
                          {"label", sec.label},
                          {"repeat_of", sec.repeat_of},
                          {"start_s", round_time(sec.start_s)},
                          {"end_s", round_time(sec.end_s)}});
    }
    data["music"]["sections"] = std::move(sections);
    json offsets_ms = json::array();
    for (double d : metrics.alignment.offsets_s) offsets_ms.push_back(number_or_null(round_to(1000.0 * d, 0.1)));
    data["offsets_ms"] = std::move(offsets_ms);
  } else {
    data["music"] = nullptr;
    data["offsets_ms"] = json::array();
  }
  json beat_values = json::array();
  for (double t : sorted_copy(input.motion_beats_s)) beat_values.push_back(number_or_null(sample_at(input.motion_curve, t)));
  data["motion"] = {{"curve", decimated_curve(input.motion_curve, options.max_curve_points)},
                    {"beats_s", rounded_times(input.motion_beats_s)},
                    {"beat_values", std::move(beat_values)},
                    {"tempo_bpm", input.motion_tempo_bpm},
                    {"method", input.motion_beat_method},
                    {"velocity_beats_s", rounded_times(input.velocity_beats_s)}};
  json segments = json::array();
  for (const ReportSegment& s : input.plan.segments)
    segments.push_back({{"clip", s.clip},
                        {"frames", {s.source_first_frame, s.source_last_frame}},
                        {"start_s", round_time(s.start_s)},
                        {"end_s", round_time(s.end_s)},
                        {"beats", {s.first_music_beat, s.last_music_beat}},
                        {"cost", number_or_null(s.transition_cost)}});
  data["segments"] = std::move(segments);
  json contacts = json::array();
  for (const ReportFootContacts& foot : input.contacts) {
    json intervals = json::array();
    for (const auto& [first_s, last_s] : foot.intervals_s) intervals.push_back({first_s, last_s});
    contacts.push_back({{"foot", foot.foot}, {"intervals_s", std::move(intervals)}});
  }
  data["contacts"] = std::move(contacts);
  if (!input.plan.speed.empty()) {
    json spans = json::array();
    for (const SpeedSpan& s : input.plan.speed) spans.push_back({round_time(s.start_s), round_time(s.end_s), s.ratio});
    data["speed"] = {{"spans", std::move(spans)}, {"band", {input.plan.band_min, input.plan.band_max}}};
  } else {
    data["speed"] = nullptr;
  }
  json table = json::array();
  for (const Row& r : metric_rows(metrics)) {
    if (!r.group.empty())
      table.push_back({{"group", r.group}});
    else
      table.push_back({{"name", r.name}, {"value", r.value}, {"definition", r.definition}});
  }
  data["metrics_table"] = std::move(table);
  data["metrics"] = metrics_object(metrics);
  data["skeleton"] = skeleton_json(input, options);

  // Inside <script>, "</script" or "<!--" in a string would end or confuse the element: JSON allows
  // writing every '<' as \u003c, and '<' occurs only inside strings.
  std::string payload = data.dump(-1, ' ', false, json::error_handler_t::replace);
  std::string escaped;
  escaped.reserve(payload.size());
  for (char c : payload) {
    if (c == '<')
      escaped += "\\u003c";
    else
      escaped += c;
  }
  const std::string_view page = detail::kReportTemplate;
  const std::size_t at = page.find(kDataPlaceholder);
  if (at == std::string_view::npos) throw Error("report: the embedded HTML template lacks its data placeholder");
  std::string html;
  html.reserve(page.size() + escaped.size());
  html.append(page.substr(0, at));
  html.append(escaped);
  html.append(page.substr(at + kDataPlaceholder.size()));
  return html;
}

namespace {

// measure_skating_figures and mean_facing on points already computed (forward_kinematics with its
// default options) and the rig's legs (motion::find_legs).
SkatingFigures skating_figures_of_points(const motion::Motion& motion, const motion::PointMatrix& points,
                                         const std::vector<motion::LegChain>& legs, motion::Axis up) {
  SkatingFigures out;
  if (legs.size() != 2 || motion.frame_count() == 0) return out;
  const double scale = motion::metres_per_unit(motion.skeleton, legs);
  // On the motion's floor, not Lodge's first-frame toe height: a dance and its sources are then judged on
  // grounds of the same kind (docs/feet.md, "Why the gap remains").
  motion::SkatingOptions options;
  options.ground_height = motion::clip_ground_height(points, legs, up);
  const motion::SkatingRatio ratio = motion::measure_skating_ratio(points, motion.frame_time_s, legs, up, scale, options);
  out.ratio = ratio.ratio;
  out.contact_frames = 0.0;
  for (std::size_t n : ratio.contact_frames) out.contact_frames += static_cast<double>(n);
  out.pfc = motion::measure_pfc(points, motion.frame_time_s, 0, legs, up, scale);
  return out;
}

Eigen::Vector3d facing_of_points(const motion::Motion& motion, const motion::PointMatrix& points,
                                 const std::vector<motion::LegChain>& legs, motion::Axis up) {
  if (legs.size() != 2 || motion.frame_count() == 0) return Eigen::Vector3d::Zero();
  const int u = static_cast<int>(up);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (Eigen::Index f = 0; f < points.rows(); ++f)
    for (const motion::LegChain& leg : legs) {
      Eigen::Vector3d d = (points.block<1, 3>(f, 3 * leg.toe_point) - points.block<1, 3>(f, 3 * leg.ankle)).transpose();
      d[u] = 0.0;
      const double length = d.norm();
      if (length > 0.0) sum += d / length;
    }
  // Below a thousandth of the samples: the feet point every way (or straight down), no heading.
  if (!(sum.norm() > 1e-3 * static_cast<double>(2 * points.rows()))) return Eigen::Vector3d::Zero();
  return sum.normalized();
}

}  // namespace

ReportInput make_report_input(const motion::Motion& motion, const motion::MotionBeats& beats,
                              const motion::MotionBeats* velocity_beats, const audio::MusicAnalysis* music) {
  ReportInput in;
  const motion::Skeleton& sk = motion.skeleton;
  in.frame_time_s = motion.frame_time_s;
  in.points = motion::forward_kinematics(motion, motion::FkOptions{.include_end_sites = true, .relative_to_root = false});
  in.point_parents = sk.parents;
  for (const motion::EndSite& e : sk.end_sites) in.point_parents.push_back(e.parent);
  // Height and feet come from the rest pose; the ground from the animation (refits often stand Y-up at
  // rest but are turned Z-up by the root channels).
  const motion::Axis rest_up = motion::guess_up_axis(sk);
  in.up = motion::guess_world_up_axis(motion);
  in.body_height = motion::rest_height(sk, rest_up);
  if (!(in.body_height > 0.0)) in.body_height = 1.0;  // a degenerate rest pose: any positive scale will do
  in.foot_points = find_foot_points(sk, rest_up);
  const std::vector<motion::LegChain> legs = motion::find_legs(sk);
  in.skating = skating_figures_of_points(motion, in.points, legs, in.up);
  in.facing = facing_of_points(motion, in.points, legs, in.up);
  if (legs.size() == 2 && motion.frame_count() > 0) {
    const motion::ClipContacts contacts = motion::detect_contacts(in.points, motion.frame_time_s, legs, in.up,
                                                                  motion::metres_per_unit(sk, legs));
    for (const motion::FootContacts& foot : contacts.feet) {
      ReportFootContacts out{foot.leg.name, {}};
      for (const motion::ContactInterval& c : foot.contacts)
        out.intervals_s.emplace_back(frames_to_seconds(c.first_frame, motion.frame_time_s),
                                     frames_to_seconds(c.last_frame, motion.frame_time_s));
      in.contacts.push_back(std::move(out));
    }
  }
  in.motion_curve.start_s = 0.0;
  in.motion_curve.step_s = motion.frame_time_s;
  in.motion_curve.values.assign(beats.curve.data(), beats.curve.data() + beats.curve.size());
  in.motion_beats_s = alignment_beats_s(beats, motion.frame_time_s);
  in.motion_tempo_bpm = beats.tempo_bpm;
  in.motion_beat_method = std::string(motion::beat_method_name(beats.method)) +
                          (beats.component > 0 ? " PC" + std::to_string(beats.component) : std::string());
  if (velocity_beats) in.velocity_beats_s = alignment_beats_s(*velocity_beats, motion.frame_time_s);
  if (music) {
    in.has_music = true;
    in.music_duration_s = music->duration_s;
    in.music_tempo_bpm = music->tempo_bpm;
    in.music_beats_s = music->beat_times_s;
    in.music_downbeats_s = music->downbeat_times_s;
    in.music_sections = music->sections;
    if (music->waveform.points_per_s > 0.0) {
      // Bucket i covers [i, i + 1) / points_per_s: drawn at its centre.
      in.waveform_peak.step_s = 1.0 / music->waveform.points_per_s;
      in.waveform_peak.start_s = 0.5 * in.waveform_peak.step_s;
      in.waveform_peak.values.assign(music->waveform.peak.begin(), music->waveform.peak.end());
    }
    if (music->envelope.frames_per_s > 0.0) {
      in.onset_envelope.step_s = 1.0 / music->envelope.frames_per_s;
      in.onset_envelope.values = music->envelope.values;
    }
  }
  return in;
}

ReportPlan report_plan_from_dance(const DanceResult& dance, const MusicBeats& music) {
  ReportPlan out;
  out.band_min = dance.plan.min_speed_ratio;
  out.band_max = dance.plan.max_speed_ratio;
  const std::size_t n = std::min(dance.plan.segments.size(), dance.segments.size());
  const auto beat_time = [&](int b) { return music.beat_times_s.at(static_cast<std::size_t>(b)); };
  for (std::size_t i = 0; i < n; ++i) {
    const PlanSegment& planned = dance.plan.segments[i];
    const RenderedSegment& rendered = dance.segments[i];
    const BeatClip& clip = dance.database.clips.at(static_cast<std::size_t>(planned.clip));
    ReportSegment seg;
    seg.clip = clip.name;
    seg.start_s = rendered.start_s;
    seg.end_s = rendered.end_s;
    seg.source_first_frame = source_frame_at(rendered, clip.motion, rendered.start_s);
    seg.source_last_frame = source_frame_at(rendered, clip.motion, rendered.end_s);
    if (!planned.music_beats.empty()) {
      seg.first_music_beat = planned.music_beats.front();
      seg.last_music_beat = planned.music_beats.back();
    }
    for (const PlanTransition& t : dance.plan.transitions)
      if (t.from_segment + 1 == static_cast<int>(i)) seg.transition_cost = t.cost;
    out.segments.push_back(seg);
    for (std::size_t k = 0; k < planned.speed_ratios.size() && k + 1 < planned.music_beats.size(); ++k)
      out.speed.push_back({beat_time(planned.music_beats[k]), beat_time(planned.music_beats[k + 1]), planned.speed_ratios[k]});
  }
  out.junctions.junction_times_s = dance.junction_times_s;
  out.junctions.window_s = dance.junction_window_s;
  out.junctions.source_p99_acceleration = dance.source_p99_acceleration;
  out.source_skating = source_skating_figures(dance);
  return out;
}

SkatingFigures measure_skating_figures(const motion::Motion& motion, motion::Axis up) {
  const std::vector<motion::LegChain> legs = motion::find_legs(motion.skeleton);
  if (legs.size() != 2 || motion.frame_count() == 0) return {};
  return skating_figures_of_points(motion, motion::forward_kinematics(motion), legs, up);
}

Eigen::Vector3d mean_facing(const motion::Motion& motion, motion::Axis up) {
  const std::vector<motion::LegChain> legs = motion::find_legs(motion.skeleton);
  if (legs.size() != 2 || motion.frame_count() == 0) return Eigen::Vector3d::Zero();
  return facing_of_points(motion, motion::forward_kinematics(motion), legs, up);
}

SkatingFigures source_skating_figures(const DanceResult& dance) {
  std::map<int, double> output_s;  // per used clip: output time its segments fill
  const std::size_t n = std::min(dance.plan.segments.size(), dance.segments.size());
  for (std::size_t i = 0; i < n; ++i)
    output_s[dance.plan.segments[i].clip] += std::max(0.0, dance.segments[i].end_s - dance.segments[i].start_s);
  double ratio = 0.0, contacts = 0.0, pfc = 0.0, ratio_weight = 0.0, pfc_weight = 0.0;
  for (const auto& [clip, weight] : output_s) {
    if (!(weight > 0.0)) continue;
    const SkatingFigures f = measure_skating_figures(dance.database.clips.at(static_cast<std::size_t>(clip)).motion,
                                                     dance.database.up);
    if (std::isfinite(f.ratio)) {
      ratio += weight * f.ratio;
      contacts += weight * f.contact_frames;
      ratio_weight += weight;
    }
    if (std::isfinite(f.pfc)) {
      pfc += weight * f.pfc;
      pfc_weight += weight;
    }
  }
  SkatingFigures out;
  if (ratio_weight > 0.0) {
    out.ratio = ratio / ratio_weight;
    out.contact_frames = contacts / ratio_weight;
  }
  if (pfc_weight > 0.0) out.pfc = pfc / pfc_weight;
  return out;
}

std::string foot_moves_summary(const std::vector<JunctionFootMove>& moves) {
  if (moves.empty()) return {};
  std::map<std::string, int> count;
  double fastest = 0.0;
  for (const JunctionFootMove& m : moves) {
    ++count[m.move];
    if (m.move == "slide") fastest = std::max(fastest, m.speed_m_s);
  }
  std::ostringstream out;
  out << "feet held across junctions: " << count["slide"] << " slid";
  if (count["slide"] > 0) out << " (up to " << fixed(fastest, 2) << " m/s)";
  out << ", " << count["release"] << " released, " << count["none"] << " in place";
  if (count["held to the end"] > 0) out << ", " << count["held to the end"] << " held to the end";
  out << "\n";
  return out.str();
}

std::string skating_summary(const SkatingFigures& motion, const SkatingFigures& sources) {
  const auto number = [](double x) { return std::isfinite(x) ? fixed(x, 3) : std::string("n/a"); };
  const bool has_sources = std::isfinite(sources.ratio) || std::isfinite(sources.pfc);
  std::ostringstream out;
  out << "foot skating (Lodge ratio, EDGE PFC): ratio " << number(motion.ratio);
  if (has_sources) out << " (sources " << number(sources.ratio) << ")";
  out << ", PFC " << number(motion.pfc);
  if (has_sources) out << " (sources " << number(sources.pfc) << ")";
  out << ", " << fixed(motion.contact_frames, 0) << " contact frames\n";
  return out.str();
}

ReportMetrics write_dance_report(const std::filesystem::path& report_path, const motion::Motion& written,
                                 const DanceResult& dance, const MusicBeats& music_beats,
                                 const audio::MusicAnalysis& music, const std::filesystem::path& music_path, const std::string& motion_label,
                                 const std::string& plan_label, const ReportOptions& options) {
  ReportInput input = prepare_report_input(written, &music);
  input.plan = report_plan_from_dance(dance, music_beats);
  input.title = "Cadence report: " + (motion_label.empty() ? std::string("dance") : std::filesystem::path(motion_label).filename().string());
  input.motion_label = motion_label;
  input.music_label = music_path.string();
  input.plan_label = plan_label;
  input.audio_src = relative_url(music_path, report_path.has_parent_path() ? report_path.parent_path() : ".");
  const ReportMetrics metrics = compute_report_metrics(input, options);
  write_report_html(report_path, input, metrics, options);
  return metrics;
}

ReportInput prepare_report_input(const motion::Motion& motion, const audio::MusicAnalysis* music,
                                 const motion::MotionBeatOptions& beat_options) {
  motion::MotionBeatOptions stpca = beat_options;
  stpca.method = motion::BeatMethod::stpca;
  motion::MotionBeatOptions velocity = beat_options;
  velocity.method = motion::BeatMethod::velocity;
  const motion::MotionBeats beats = motion::detect_motion_beats(motion, stpca);
  const motion::MotionBeats velocity_beats = motion::detect_motion_beats(motion, velocity);
  ReportInput in = make_report_input(motion, beats, &velocity_beats, music);
  char window[32];
  std::snprintf(window, sizeof window, "%.2f", beats.window_s);
  in.motion_beat_method = "ST-PCA PC" + std::to_string(beats.component) + ", window " + window + " s" +
                          (stpca.window_s > 0.0 ? "" : " (automatic, median)");
  return in;
}

std::string relative_url(const std::filesystem::path& target, const std::filesystem::path& from_dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path base = fs::weakly_canonical(from_dir.empty() ? fs::path(".") : from_dir, ec);
  const fs::path full = fs::weakly_canonical(target, ec);
  fs::path rel = full.lexically_relative(base);
  if (rel.empty()) rel = full;
  std::string out;
  static const char* kHex = "0123456789ABCDEF";
  for (unsigned char c : rel.generic_string()) {
    // RFC 3986 unreserved characters and the path separator pass; everything else is %XX (UTF-8 bytes).
    if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~' || c == '/') {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

void write_report_html(const std::filesystem::path& path, const ReportInput& input, const ReportMetrics& metrics,
                       const ReportOptions& options) {
  const std::string html = render_report_html(input, metrics, options);
  write_file_atomically(path, [&](std::ostream& out) { out.write(html.data(), static_cast<std::streamsize>(html.size())); });
}

}  // namespace cadence::sync
