// `cadence analyze MUSIC [--json OUT] [--beats OUT.txt] [--envelope] [--min-bpm B] [--max-bpm B]
// [--tempo-hint B]`: music analysis (audio/analyze.h). Prints the tempo and the beat count; --json writes
// tempo_bpm, beat_times_s, downbeat_times_s, beats_per_bar, beat_strength, tempo curve, duration_s,
// sample_rate_hz, channels, sections (name, label, repeat_of, start_s, end_s, first_beat, beat_count;
// audio/structure.h) and section_boundaries_s (and, with --envelope, the onset envelope and the waveform summary);
// --beats writes one beat time in seconds per line; --markers OUT.txt|OUT.csv the beat markers
// (cli/markers.h: an Audacity label track, or CSV with frames at --fps). Outputs are written
// atomically, never over MUSIC.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "audio/analyze.h"
#include "cli/command.h"

namespace cadence::cli {

struct AnalyzeCmdOptions {
  std::string music;           // the music file
  std::string json_path;       // --json OUT ("-" = stdout); empty = none
  std::string beats_path;      // --beats OUT.txt; empty = none
  std::vector<std::string> markers_paths;  // --markers OUT.txt|OUT.csv (repeatable)
  double markers_fps = 30.0;   // --fps: frame rate of the CSV markers' frame column
  bool envelope = false;       // --envelope: include the onset envelope and waveform in the JSON
  double min_bpm = 40.0;       // --min-bpm
  double max_bpm = 240.0;      // --max-bpm
  double tempo_hint_bpm = 0.0; // --tempo-hint (0 = none)
};

void setup_analyze(CLI::App& sub, AnalyzeCmdOptions& options);
// Runs the analysis and writes the outputs; returns the exit code. Throws IoError/ParameterError.
int run_analyze(const AnalyzeCmdOptions& options);
Command add_analyze(CLI::App& app);

// The JSON document (keys carry units). with_envelope adds "envelope" and "waveform".
nlohmann::json analysis_json(const audio::MusicAnalysis& analysis, const std::string& file, bool with_envelope);

// "sections: 3 (A at 0.00 s, B at 10.58 s, A' at 17.65 s)": the summary's sections line.
std::string sections_summary(const audio::MusicAnalysis& analysis);

}  // namespace cadence::cli
