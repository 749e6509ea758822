#include "cli/cmd_analyze.h"

#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli/markers.h"
#include "core/atomic_file.h"

namespace cadence::cli {

nlohmann::json analysis_json(const audio::MusicAnalysis& a, const std::string& file, bool with_envelope) {
  nlohmann::json j = {{"file", file},
                      {"tempo_bpm", a.tempo_bpm},
                      {"beat_count", a.beat_times_s.size()},
                      {"beat_times_s", a.beat_times_s},
                      {"downbeat_times_s", a.downbeat_times_s},
                      {"beats_per_bar", a.beats_per_bar},
                      {"beat_strength", a.beat_strength},
                      {"confidence", a.confidence},
                      {"beat_confidence", a.beat_confidence},
                      {"tempo_curve", {{"times_s", a.tempo_curve_times_s}, {"tempo_bpm", a.tempo_curve_bpm}}},
                      {"duration_s", a.duration_s},
                      {"sample_rate_hz", a.sample_rate_hz},
                      {"channels", a.channels},
                      {"format", a.format},
                      {"warnings", a.warnings}};
  nlohmann::json sections = nlohmann::json::array();
  const std::vector<std::string> names = audio::section_names(a.sections);
  std::vector<double> boundaries_s;
  for (std::size_t i = 0; i < a.sections.size(); ++i) {
    const audio::Section& s = a.sections[i];
    sections.push_back({{"name", names[i]},
                        {"label", s.label},
                        {"repeat_of", s.repeat_of},
                        {"start_s", s.start_s},
                        {"end_s", s.end_s},
                        {"first_beat", s.first_beat},
                        {"beat_count", s.beat_count}});
    if (i > 0) boundaries_s.push_back(s.start_s);
  }
  j["sections"] = std::move(sections);
  j["section_boundaries_s"] = boundaries_s;
  if (with_envelope) {
    j["envelope"] = {{"frames_per_s", a.envelope.frames_per_s}, {"values", a.envelope.values}};
    j["waveform"] = {{"points_per_s", a.waveform.points_per_s}, {"peak", a.waveform.peak}};
  }
  return j;
}

std::string sections_summary(const audio::MusicAnalysis& a) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(2) << "sections: " << a.sections.size();
  const std::vector<std::string> names = audio::section_names(a.sections);
  for (std::size_t i = 0; i < names.size(); ++i)
    out << (i == 0 ? " (" : ", ") << names[i] << " at " << a.sections[i].start_s << " s" << (i + 1 == names.size() ? ")" : "");
  return out.str();
}

void setup_analyze(CLI::App& sub, AnalyzeCmdOptions& o) {
  sub.add_option("music", o.music, "music file (WAV, FLAC, Ogg Vorbis/Opus, MP3; any rate 8-192 kHz)")
      ->required()
      ->check(CLI::ExistingFile);
  sub.add_option("--json", o.json_path, "write the analysis as JSON to this file ('-' = stdout)");
  sub.add_option("--beats", o.beats_path, "write the beat times (s), one per line, to this file");
  sub.add_option("--markers", o.markers_paths,
                 "write beat markers: OUT.txt = Audacity label track, OUT.csv = time_s,frame,bar,beat,kind "
                 "(repeatable)");
  sub.add_option("--fps", o.markers_fps, "frame rate of the CSV markers' frame column")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub.add_flag("--envelope", o.envelope, "include the onset envelope and the waveform summary in the JSON");
  sub.add_option("--min-bpm", o.min_bpm, "lowest tempo considered (BPM)")->capture_default_str();
  sub.add_option("--max-bpm", o.max_bpm, "highest tempo considered (BPM)")->capture_default_str();
  sub.add_option("--tempo-hint", o.tempo_hint_bpm, "expected tempo (BPM): centres the tempo prior here (0 = none)")
      ->capture_default_str();
}

int run_analyze(const AnalyzeCmdOptions& o) {
  audio::AnalyzeOptions options;
  options.beats.tempo.min_bpm = o.min_bpm;
  options.beats.tempo.max_bpm = o.max_bpm;
  options.beats.tempo.tempo_hint_bpm = o.tempo_hint_bpm;
  options.sections = true;
  if (!o.json_path.empty() && o.json_path != "-") refuse_same_file(o.json_path, o.music);
  if (!o.beats_path.empty()) refuse_same_file(o.beats_path, o.music);
  for (const std::string& path : o.markers_paths) {
    marker_format(path, "--markers");
    refuse_same_file(path, o.music);
  }
  const audio::MusicAnalysis a = audio::analyze_music(o.music, options);
  for (const std::string& w : a.warnings) std::cerr << "warning: " << w << "\n";

  if (!o.beats_path.empty()) {
    write_file_atomically(o.beats_path, [&](std::ostream& out) {
      out << std::fixed << std::setprecision(6);
      for (double t : a.beat_times_s) out << t << "\n";
    });
  }
  const std::vector<BeatMarker> markers = beat_markers(a.beat_times_s, a.downbeat_times_s, a.beats_per_bar);
  for (const std::string& path : o.markers_paths) write_markers_file(path, "--markers", markers, o.markers_fps);
  if (!o.json_path.empty()) {
    const std::string text = analysis_json(a, o.music, o.envelope).dump(2) + "\n";
    if (o.json_path == "-") {
      std::cout << text;
      return kExitOk;
    }
    write_file_atomically(o.json_path, [&](std::ostream& out) { out << text; });
  }
  std::cout << std::fixed << std::setprecision(2) << o.music << ": tempo " << a.tempo_bpm << " BPM, "
            << a.beat_times_s.size() << " beats";
  if (a.beats_per_bar > 0) std::cout << ", " << a.beats_per_bar << " beats per bar";
  std::cout << ", confidence " << a.confidence;
  if (a.confidence < audio::kNoSteadyBeatConfidence) std::cout << " (no steady beat)";
  std::cout << ", " << std::setprecision(3) << a.duration_s << " s\n";
  std::cout << sections_summary(a) << "\n";
  return kExitOk;
}

Command add_analyze(CLI::App& app) {
  auto options = std::make_shared<AnalyzeCmdOptions>();
  CLI::App* sub = app.add_subcommand(
      "analyze", "Analyze a music file: tempo, beats, downbeats, onset envelope (JSON with --json)");
  setup_analyze(*sub, *options);
  return make_command(sub, options, [](const auto& o) { return run_analyze(o); });
}

}  // namespace cadence::cli
