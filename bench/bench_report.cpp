// Cost of the alignment report on a big input (not a test): a synthetic 5-minute dance at 120 fps with
// a 38-point skeleton (31 joints + 7 End Sites, as the CMU rigs), 600 music and motion beats, a
// 100 Hz waveform and onset envelope, 150 plan segments. Prints the medians of repeated runs (CPU time
// of this thread) of compute_report_metrics and render_report_html, and the page size.
//
//   bench_report [--repeats N] [--minutes M] [--write PAGE.html]
// --write keeps one page for the browser measurement (bench/report_load.sh).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "sync/preview/report.h"
#include "bench_timing.h"

namespace {

using cadence::bench::median_seconds;

volatile std::size_t g_sink = 0;

cadence::sync::ReportInput big_input(double minutes) {
  using namespace cadence::sync;
  constexpr double kPi = std::numbers::pi;
  constexpr int kPoints = 38;
  const double fps = 120.0, seconds = 60.0 * minutes, beat_s = 0.5;
  const int frames = static_cast<int>(seconds * fps) + 1;
  ReportInput in;
  in.title = "bench";
  in.motion_label = "bench.bvh";
  in.music_label = "bench.wav";
  in.audio_src = "bench.wav";
  in.frame_time_s = 1.0 / fps;
  in.up = cadence::motion::Axis::Y;
  in.body_height = 170.0;
  // A tree of 5 chains from the root (legs, spine, arms), each point 10-20 units from its parent.
  in.point_parents.assign(kPoints, 0);
  in.point_parents[0] = -1;
  for (int p = 1; p < kPoints; ++p) in.point_parents[static_cast<std::size_t>(p)] = (p - 1) % 5 == 0 ? 0 : p - 1;
  in.foot_points = {5, 4};
  in.points.resize(frames, 3 * kPoints);
  for (int f = 0; f < frames; ++f) {
    const double t = f / fps;
    const double root_x = 100.0 * std::sin(2.0 * kPi * t / 20.0), root_z = 100.0 * std::cos(2.0 * kPi * t / 20.0);
    for (int p = 0; p < kPoints; ++p) {
      const int chain = (p - 1) % 5, link = (p - 1) / 5 + 1;
      const double swing = 6.0 * std::sin(2.0 * kPi * t / (2.0 * beat_s) + 0.3 * p);
      in.points(f, 3 * p) = root_x + (p == 0 ? 0.0 : (chain - 2) * 8.0 + swing);
      in.points(f, 3 * p + 1) = p == 0 ? 90.0 : 90.0 + (chain < 2 ? -12.0 : 10.0) * link + 0.5 * swing;
      in.points(f, 3 * p + 2) = root_z + (p == 0 ? 0.0 : 0.3 * swing);
    }
  }
  in.motion_curve.step_s = in.frame_time_s;
  for (int f = 0; f < frames; ++f) in.motion_curve.values.push_back(in.points(f, 3 * 10));
  in.has_music = true;
  in.music_duration_s = seconds;
  in.music_tempo_bpm = 120.0;
  for (double t = 0.25; t < seconds; t += beat_s) {
    in.music_beats_s.push_back(t);
    in.motion_beats_s.push_back(t + 0.02 * std::sin(t));
    in.velocity_beats_s.push_back(t + 0.03 * std::cos(t));
  }
  for (std::size_t i = 0; i < in.music_beats_s.size(); i += 4) in.music_downbeats_s.push_back(in.music_beats_s[i]);
  in.motion_tempo_bpm = 120.0;
  in.motion_beat_method = "ST-PCA PC1, window 0.75 s";
  in.waveform_peak.step_s = in.onset_envelope.step_s = 0.01;
  in.waveform_peak.start_s = 0.005;
  for (double t = 0.0; t < seconds; t += 0.01) {
    in.waveform_peak.values.push_back(0.5 + 0.4 * std::cos(2.0 * kPi * t / beat_s));
    in.onset_envelope.values.push_back(std::fmod(t + 10.0 * beat_s - 0.25, beat_s) < 0.02 ? 3.0 : 0.2);
  }
  const std::size_t beats_per_segment = 4;
  for (std::size_t b = 0; b + beats_per_segment < in.music_beats_s.size(); b += beats_per_segment) {
    ReportSegment s;
    s.clip = "clip_" + std::to_string(b % 40) + ".bvh";
    s.source_first_frame = static_cast<int>(b);
    s.source_last_frame = static_cast<int>(b + 240);
    s.start_s = in.music_beats_s[b];
    s.end_s = in.music_beats_s[b + beats_per_segment];
    s.first_music_beat = static_cast<int>(b);
    s.last_music_beat = static_cast<int>(b + beats_per_segment);
    s.transition_cost = b == 0 ? cadence::sync::kNaN : 0.05;
    in.plan.segments.push_back(s);
    for (std::size_t k = b; k < b + beats_per_segment; ++k)
      in.plan.speed.push_back({in.music_beats_s[k], in.music_beats_s[k + 1], 0.9 + 0.002 * static_cast<double>(k % 50)});
  }
  return in;
}

}  // namespace

int main(int argc, char** argv) {
  int repeats = 5;
  double minutes = 5.0;
  std::string write_path;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--repeats" && i + 1 < argc) {
      repeats = std::max(1, std::atoi(argv[++i]));
    } else if (arg == "--minutes" && i + 1 < argc) {
      minutes = std::max(0.1, std::atof(argv[++i]));
    } else if (arg == "--write" && i + 1 < argc) {
      write_path = argv[++i];
    } else {
      std::fprintf(stderr, "usage: bench_report [--repeats N] [--minutes M] [--write PAGE.html]\n");
      return 2;
    }
  }
  const cadence::sync::ReportInput input = big_input(minutes);
  cadence::sync::ReportMetrics metrics;
  const double metrics_s = median_seconds(repeats, [&] { metrics = cadence::sync::compute_report_metrics(input); });
  std::string html;
  const double render_s = median_seconds(repeats, [&] {
    html = cadence::sync::render_report_html(input, metrics);
    g_sink = g_sink + html.size();
  });
  std::printf("input: %.1f min at 120 fps, %ld frames x %ld points, %zu music beats, %zu segments\n", minutes,
              static_cast<long>(input.points.rows()), static_cast<long>(input.points.cols() / 3),
              input.music_beats_s.size(), input.plan.segments.size());
  std::printf("compute_report_metrics: %.3f s (median of %d)\n", metrics_s, repeats);
  std::printf("render_report_html:     %.3f s (median of %d)\n", render_s, repeats);
  std::printf("page size:              %.2f MB\n", static_cast<double>(html.size()) / 1e6);
  if (!write_path.empty()) {
    std::ofstream(write_path, std::ios::binary) << html;
    std::printf("wrote %s\n", write_path.c_str());
  }
  return 0;
}
