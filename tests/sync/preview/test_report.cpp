#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "motion/bvh.h"
#include "sync/eval/alignment.h"
#include "sync/preview/report.h"
#include "sync/synthetic.h"
#include "test_support.h"

using namespace cadence;
using namespace cadence::sync;
using Catch::Matchers::Contains;
using nlohmann::json;

namespace {

// A 3-point "figure" (root, knee, toe) bobbing at 2 Hz for `seconds` at `fps`, music beats every 0.5 s
// from 0.25 s, motion beats 20 ms late, two plan segments meeting at 4 s.
ReportInput synthetic_input(double seconds = 8.0, double fps = 120.0) {
  ReportInput in;
  in.title = "synthetic";
  in.motion_label = "synthetic.bvh";
  in.music_label = "click.wav";
  in.audio_src = "click.wav";
  in.frame_time_s = 1.0 / fps;
  const int frames = static_cast<int>(std::lround(seconds * fps)) + 1;
  in.points = motion::PointMatrix::Zero(frames, 9);
  for (int f = 0; f < frames; ++f) {
    const double t = f * in.frame_time_s;
    const double bob = std::sin(2.0 * std::numbers::pi * 2.0 * t);
    in.points(f, 0) = 0.1 * t;  // root walks along X
    in.points(f, 1) = 90.0 + 5.0 * bob;
    in.points(f, 3) = 0.1 * t;
    in.points(f, 4) = 45.0 + 2.0 * bob;
    in.points(f, 6) = 0.1 * t;
    in.points(f, 7) = 0.0;  // toe on the floor, sliding 0.1 units/s
  }
  in.point_parents = {-1, 0, 1};
  in.up = motion::Axis::Y;
  in.body_height = 100.0;
  in.foot_points = {2};
  in.has_music = true;
  in.music_duration_s = seconds;
  in.music_tempo_bpm = 120.0;
  for (double t = 0.25; t < seconds; t += 0.5) {
    in.music_beats_s.push_back(t);
    in.motion_beats_s.push_back(t + 0.020);
  }
  for (std::size_t i = 0; i < in.music_beats_s.size(); i += 4) in.music_downbeats_s.push_back(in.music_beats_s[i]);
  in.motion_tempo_bpm = 120.0;
  in.motion_beat_method = "stpca PC1";
  in.motion_curve.step_s = in.frame_time_s;
  for (int f = 0; f < frames; ++f) in.motion_curve.values.push_back(in.points(f, 1));
  in.waveform_peak.step_s = 0.01;
  in.waveform_peak.start_s = 0.005;
  in.onset_envelope.step_s = 0.01;
  for (double t = 0.0; t < seconds; t += 0.01) {
    in.waveform_peak.values.push_back(0.5 + 0.4 * std::cos(2.0 * std::numbers::pi * 2.0 * t));
    in.onset_envelope.values.push_back(std::fmod(t - 0.25 + 10.0, 0.5) < 0.02 ? 3.0 : 0.1);
  }
  in.plan_label = "plan.json";
  in.plan.segments = {{"walk.bvh", 10, 490, 0.0, 4.0, 0, 7, kNaN}, {"dance </script> <!--.bvh", 0, 480, 4.0, seconds, 8, 15, 0.12}};
  in.plan.speed = {{0.0, 4.0, 0.95}, {4.0, seconds, 1.1}};
  in.plan.junctions = {{4.0}, 0.15, 1.0};
  return in;
}

// The JSON payload the page embeds, parsed back.
json page_data(const std::string& html) {
  const std::string open = "<script type=\"application/json\" id=\"cadence-data\">";
  const std::size_t a = html.find(open);
  REQUIRE(a != std::string::npos);
  const std::size_t b = html.find("</script>", a);
  REQUIRE(b != std::string::npos);
  return json::parse(html.substr(a + open.size(), b - a - open.size()));
}

std::size_t count_of(const std::string& text, const std::string& needle) {
  std::size_t n = 0;
  for (std::size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) ++n;
  return n;
}

}  // namespace

TEST_CASE("report metrics of a synthetic dance", "[sync][report]") {
  const ReportInput in = synthetic_input();
  const ReportMetrics m = compute_report_metrics(in);
  CHECK(m.has_music);
  CHECK(m.has_plan);
  CHECK(m.duration_s == Approx(8.0));
  CHECK(m.alignment.music_beat_count == 16);
  CHECK(m.alignment.share_matched == Approx(1.0));
  CHECK(m.alignment.offsets.median_abs_s == Approx(0.020));
  CHECK(m.speed.min_ratio == Approx(0.95));
  CHECK(m.speed.max_ratio == Approx(1.1));
  REQUIRE(m.junctions.junction_times_s.size() == 1);
  CHECK(m.junctions.junction_times_s[0] == Approx(4.0));
  // The ratio's reference is the plan's (the source clips' p99), not the previewed motion's.
  REQUIRE(m.junctions.ratio_per_junction.size() == 1);
  CHECK(m.junctions.source_p99 == 1.0);
  CHECK(m.junctions.worst_ratio == Approx(m.junctions.peak_per_junction[0]));
  CHECK(m.foot_skate.mean_speed == Approx(0.1).epsilon(1e-6));
  CHECK(m.foot_skate.contact_share == Approx(1.0));

  const json j = json::parse(report_metrics_json(m));
  CHECK(j["alignment"]["share_matched"].get<double>() == Approx(1.0));
  CHECK(j["alignment"]["tolerance_s"].get<double>() == Approx(0.070));
  CHECK(j["alignment"]["offsets_s"].size() == 16);
  CHECK(j["music"]["beat_count"].get<int>() == 16);
  CHECK(j["plan"]["speed_ratio_max"].get<double>() == Approx(1.1));
  CHECK(j["junctions"]["window_s"].get<double>() == Approx(0.15));
  CHECK(j["junctions"]["worst_ratio"].get<double>() == Approx(m.junctions.worst_ratio));
  CHECK(j["foot_skate"]["mean_speed_units_per_s"].get<double>() == Approx(0.1).epsilon(1e-6));

  const std::string summary = report_summary(m);
  CHECK_THAT(summary, Contains("100 % of music beats matched within ±70 ms"));
  CHECK_THAT(summary, Contains("2 segments"));
}

TEST_CASE("the page is self-contained and embeds every beat", "[sync][report]") {
  const ReportInput in = synthetic_input();
  const ReportMetrics m = compute_report_metrics(in);
  const std::string html = render_report_html(in, m);
  CHECK_THAT(html, Contains("<!DOCTYPE html>"));
  CHECK(html.find("/*CADENCE_DATA*/") == std::string::npos);
  // No network: nothing is loaded from http(s); the only URL is the SVG namespace.
  CHECK(html.find("src=\"http") == std::string::npos);
  CHECK(html.find("href=\"http") == std::string::npos);
  CHECK(html.find("@import") == std::string::npos);
  CHECK(count_of(html, "http://") == count_of(html, "http://www.w3.org/2000/svg"));
  CHECK(html.find("https://") == std::string::npos);
  // A clip name holding "</script>" and "<!--" is escaped inside the JSON, so the data still parses.
  const json d = page_data(html);
  CHECK(d["segments"][1]["clip"].get<std::string>() == "dance </script> <!--.bvh");
  CHECK(d["music"]["beats_s"].size() == in.music_beats_s.size());
  CHECK(d["music"]["downbeats_s"].size() == 4);
  CHECK(d["offsets_ms"].size() == in.music_beats_s.size());
  CHECK(d["offsets_ms"][0].get<double>() == Approx(20.0));
  CHECK(d["motion"]["beats_s"].size() == in.motion_beats_s.size());
  CHECK(d["audio_src"].get<std::string>() == "click.wav");
  CHECK(d["metrics_table"].size() > 10);
}

TEST_CASE("skeleton frames are resampled, quantized and delta-coded losslessly up to the step",
          "[sync][report]") {
  const ReportInput in = synthetic_input(8.0, 120.0);
  ReportOptions options;
  options.skeleton_fps = 30.0;
  const json d = page_data(render_report_html(in, compute_report_metrics(in, options), options));
  const json& sk = d["skeleton"];
  const int frames = sk["frames"].get<int>(), points = sk["points"].get<int>();
  const double step = sk["step"].get<double>();
  CHECK(points == 3);
  CHECK(frames == 8 * 30 + 1);
  CHECK(step == Approx(0.1));  // 0.001 * body height
  const std::vector<long long> data = sk["data"].get<std::vector<long long>>();
  REQUIRE(data.size() == static_cast<std::size_t>(frames * points * 3));
  // Decode as the page does: running sums times the step. Output frame k is source frame 4k.
  std::vector<long long> acc(static_cast<std::size_t>(points * 3), 0);
  double worst = 0.0;
  for (int k = 0; k < frames; ++k) {
    for (int c = 0; c < points * 3; ++c) {
      acc[static_cast<std::size_t>(c)] += data[static_cast<std::size_t>(k * points * 3 + c)];
      worst = std::max(worst, std::abs(acc[static_cast<std::size_t>(c)] * step - in.points(4 * k, c)));
    }
  }
  CHECK(worst <= 0.5 * step + 1e-9);
}

TEST_CASE("long curves are decimated to min/max pairs that keep the extremes", "[sync][report]") {
  ReportInput in = synthetic_input(60.0, 120.0);  // 7201 curve samples
  ReportOptions options;
  options.max_curve_points = 1000;
  const json d = page_data(render_report_html(in, compute_report_metrics(in, options), options));
  const json& c = d["motion"]["curve"];
  CHECK(c["pairs"].get<bool>());
  CHECK(c["v"].size() == 1000);
  CHECK(c["hi"].get<double>() == Approx(95.0).epsilon(1e-6));
  CHECK(c["lo"].get<double>() == Approx(85.0).epsilon(1e-6));
  const std::vector<int> v = c["v"].get<std::vector<int>>();
  // Every 2 Hz swing spans 0.5 s and each bucket ~0.06 s: the extremes reach the ends of the range.
  CHECK(*std::max_element(v.begin(), v.end()) == 1000);
  CHECK(*std::min_element(v.begin(), v.end()) <= 1);
  const json& short_curve = d["music"]["onset"];  // 6000 samples -> also decimated to 1000 values
  CHECK(short_curve["v"].size() == 1000);
  options.max_curve_points = 20000;
  const json full = page_data(render_report_html(in, compute_report_metrics(in, options), options));
  CHECK_FALSE(full["motion"]["curve"]["pairs"].get<bool>());
  CHECK(full["motion"]["curve"]["v"].size() == in.motion_curve.values.size());
}

TEST_CASE("a motion-only preview has no music fields", "[sync][report]") {
  ReportInput in = synthetic_input();
  in.has_music = false;
  in.music_beats_s.clear();
  in.music_downbeats_s.clear();
  in.waveform_peak = {};
  in.onset_envelope = {};
  in.audio_src.clear();
  in.music_label.clear();
  in.plan.segments.clear();
  in.plan.speed.clear();
  const ReportMetrics m = compute_report_metrics(in);
  CHECK_FALSE(m.has_music);
  CHECK_FALSE(m.has_plan);
  const json j = json::parse(report_metrics_json(m));
  CHECK(j["music"].is_null());
  CHECK(j["alignment"].is_null());
  CHECK(j["motion"]["beat_count"].get<int>() == 16);
  const json d = page_data(render_report_html(in, m));
  CHECK(d["music"].is_null());
  CHECK(d["speed"].is_null());
  CHECK_THAT(report_summary(m), !Contains("alignment"));
}

TEST_CASE("inconsistent report inputs are rejected with the field named", "[sync][report]") {
  ReportInput in = synthetic_input(1.0);
  in.point_parents = {-1, 0};
  REQUIRE_THROWS_WITH(compute_report_metrics(in), Contains("point_parents"));
  in = synthetic_input(1.0);
  in.point_parents = {-1, 2, 1};
  REQUIRE_THROWS_WITH(compute_report_metrics(in), Contains("point_parents[1]=2"));
  in = synthetic_input(1.0);
  in.frame_time_s = 0.0;
  REQUIRE_THROWS_WITH(compute_report_metrics(in), Contains("frame_time_s"));
  in = synthetic_input(1.0);
  in.body_height = -1.0;
  REQUIRE_THROWS_WITH(compute_report_metrics(in), Contains("body_height"));
  in = synthetic_input(1.0);
  ReportOptions options;
  options.skeleton_fps = 0.0;
  REQUIRE_THROWS_WITH(render_report_html(in, compute_report_metrics(in), options), Contains("skeleton_fps"));
}

TEST_CASE("make_report_input takes points, parents, feet and curves from the libraries' results",
          "[sync][report]") {
  // root -> leg -> foot -> End Site (toe), root -> head End Site; 4 frames at 100 fps, Y up.
  const std::string text =
      "HIERARCHY\nROOT root\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      " JOINT leg\n {\n  OFFSET 0 -5 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "  JOINT foot\n  {\n   OFFSET 0 -4 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "   End Site\n   {\n    OFFSET 0 -1 1\n   }\n  }\n }\n"
      " JOINT neck\n {\n  OFFSET 0 5 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "  End Site\n  {\n   OFFSET 0 2 0\n  }\n }\n}\n"
      "MOTION\nFrames: 4\nFrame Time: 0.01\n"
      "0 10 0 0 0 0 0 0 0 0 0 0 0 0 0\n1 10 0 0 0 0 0 0 0 0 0 0 0 0 0\n"
      "2 10 0 0 0 0 0 0 0 0 0 0 0 0 0\n3 10 0 0 0 0 0 0 0 0 0 0 0 0 0\n";
  const motion::Motion mo = motion::parse_bvh(text, "tiny.bvh");
  motion::MotionBeats beats;
  beats.curve = Eigen::VectorXd::LinSpaced(4, 0.0, 3.0);
  beats.beat_times_s = {0.01};
  beats.tempo_bpm = 100.0;
  beats.component = 1;
  audio::MusicAnalysis music;
  music.beat_times_s = {0.0, 0.02};
  music.duration_s = 0.04;
  music.waveform.points_per_s = 100.0;
  music.waveform.peak = {0.1f, 0.2f, 0.3f, 0.4f};
  music.envelope.frames_per_s = 100.0;
  music.envelope.values = {0.0, 1.0, 0.0, 1.0};

  const ReportInput in = make_report_input(mo, beats, nullptr, &music);
  CHECK(in.points.rows() == 4);
  CHECK(in.points.cols() == 3 * 6);  // 4 joints + 2 End Sites
  CHECK(in.point_parents == std::vector<int>{-1, 0, 1, 0, 2, 3});
  CHECK(in.up == motion::Axis::Y);
  CHECK(in.body_height == Approx(17.0));  // toe at -10, head at +7
  CHECK(in.foot_points == std::vector<int>{4, 2, 1});  // the toe End Site, the foot and the leg joint
  CHECK(in.points(3, 0) == Approx(3.0));  // root X channel
  CHECK(in.points(0, 3 * 4 + 1) == Approx(0.0));  // toe: 10 - 5 - 4 - 1
  CHECK(in.motion_curve.values.size() == 4);
  CHECK(in.motion_curve.step_s == Approx(0.01));
  CHECK(in.motion_beat_method == "stpca PC1");
  CHECK(in.has_music);
  CHECK(in.waveform_peak.start_s == Approx(0.005));  // bucket centres
  CHECK(in.onset_envelope.values.size() == 4);
  const ReportInput alone = make_report_input(mo, beats, nullptr, nullptr);
  CHECK_FALSE(alone.has_music);
  CHECK(compute_report_metrics(alone).foot_skate.foot_points.size() == 3);
}

TEST_CASE("the report names the ST-PCA window the detector used", "[sync][report]") {
  const motion::Motion m = test::swing_motion(test::stick_skeleton(), 0.5, 8.0, 60.0);
  const ReportInput automatic = prepare_report_input(m, nullptr);
  // The automatic window: about one stride (two beats of 0.5 s), not the option's 0 ("window 0.00 s").
  CHECK_THAT(automatic.motion_beat_method, Catch::Contains("(automatic, median)"));
  CHECK_THAT(automatic.motion_beat_method, !Catch::Contains("window 0.00 s"));
  motion::MotionBeatOptions fixed;
  fixed.window_s = 0.5;
  CHECK_THAT(prepare_report_input(m, nullptr, fixed).motion_beat_method, Catch::Contains("window 0.50 s"));
}

TEST_CASE("the page draws the song's sections as labelled bands", "[sync][report][sections]") {
  ReportInput in = synthetic_input();
  const ReportMetrics plain = compute_report_metrics(in);
  CHECK(page_data(render_report_html(in, plain))["music"]["sections"].empty());
  in.music_sections.resize(3);
  const double bounds[] = {0.0, 2.25, 4.25, 8.0};
  const int labels[] = {0, 1, 0};
  for (std::size_t i = 0; i < 3; ++i) {
    in.music_sections[i].start_s = bounds[i];
    in.music_sections[i].end_s = bounds[i + 1];
    in.music_sections[i].label = labels[i];
  }
  in.music_sections[2].repeat_of = 0;
  const std::string html = render_report_html(in, compute_report_metrics(in));
  const json sections = page_data(html)["music"]["sections"];
  REQUIRE(sections.size() == 3);
  CHECK(sections[0]["name"] == "A");
  CHECK(sections[1]["name"] == "B");
  CHECK(sections[2]["name"] == "A'");
  CHECK(sections[2]["repeat_of"] == 0);
  CHECK(sections[1]["start_s"].get<double>() == Approx(2.25));
  CHECK(sections[2]["end_s"].get<double>() == Approx(8.0));
  // The timeline has a track that draws one band per section.
  CHECK_THAT(html, Contains("addTrack('sections', 'Sections'"));
  CHECK_THAT(html, Contains("section-band"));
}

TEST_CASE("the report measures the motion beats the dance's alignment check measures", "[sync][report]") {
  // A grid that settled on every other extremum: the check (and so the dance's summary) compares every
  // extremum with the music; the report must compare the same beats, or its share disagrees.
  const motion::Motion m = test::swing_motion(test::stick_skeleton(), 0.5, 3.0, 60.0);
  motion::MotionBeats beats;
  beats.method = motion::BeatMethod::stpca;
  beats.curve = Eigen::VectorXd::Zero(m.frame_count());
  beats.coarse_beat_frames = {30, 60, 90, 120, 150};
  beats.beat_times_s = {1.0, 2.0};
  beats.component = 1;
  motion::MotionBeats velocity;
  velocity.method = motion::BeatMethod::velocity;
  velocity.coarse_beat_frames = {15, 45, 75};
  velocity.beat_times_s = {0.25};
  const ReportInput in = make_report_input(m, beats, &velocity, nullptr);
  CHECK(in.motion_beats_s == alignment_beats_s(beats, m.frame_time_s));
  CHECK(in.motion_beats_s.size() == 5);
  CHECK(in.velocity_beats_s == std::vector<double>{0.25, 0.75, 1.25});
}
