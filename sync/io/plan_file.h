// The plan file of a synthesized dance (schema "cadence-dance-plan", version 1): the one unit that
// writes it (`cadence dance`) and reads it back (`cadence report --plan`), so its keys live in one place.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "sync/preview/report.h"
#include "sync/synth/dance.h"

namespace cadence::sync {

// The planner's music input from an analysis: beats, strengths, duration, the beats that start a bar
// (the downbeats' indices among the beats) and the sections by beat (sections without beats left out).
MusicBeats music_beats_of(const audio::MusicAnalysis& analysis);

// The plan JSON: music (with its sections and, per section, whether it dances its first occurrence's
// knots), the junctions on bar and section starts, output, speed band, each segment (source clip, source frames and beats, music
// beat span and times, speed ratios), each transition (junction beat and time, clips, cost), the
// skipped clips' warnings, the output skeleton's choice, the junction blend windows, the junction bound
// (acceleration ratio per junction, worst, re-plans), and `alignment_json` (alignment_to_json) when not empty.
struct PlanJsonContext {
  std::string music_path;
  double music_tempo_bpm = 0.0;
  std::string output_path;
  std::uint64_t seed = 0;
  std::string alignment_json;
};
std::string dance_plan_json(const DanceResult& result, const MusicBeats& music, const PlanJsonContext& context);

// The same from a plan JSON written by `cadence dance` (schema "cadence-dance-plan", version 1).
// Throws IoError when the file cannot be read, ParseError "plan.json: segments[2].output_start_s: ..."
// naming the field for malformed content.
ReportPlan read_report_plan(const std::filesystem::path& path);

}  // namespace cadence::sync
