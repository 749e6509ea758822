// Beat markers for editors: one marker per music beat, named bar.beat, for Audacity (a label track),
// any spreadsheet or editor (CSV) and the Blender scene (timeline markers, cli/blend_scene.h).
//
// Numbering: bar 1 starts at the first downbeat and each later downbeat starts the next bar; beat 1 is
// the downbeat and the count runs on to the next downbeat (an irregular bar keeps counting: 5, 6, ...).
// Beats before the first downbeat (a pick-up) count back in whole bars of beats_per_bar: the beat just
// before it is bar 0, beat beats_per_bar. Music without a meter (no downbeats, beats_per_bar 0) gives
// bar 0 and beat = the 1-based beat number; the label is then that number alone.
//
// Kinds, least to most significant: beat, downbeat, segment (a plan segment starts at this beat; the
// label adds the clip's name). A marker carries the most significant kind of its beat; a new kind
// (e.g. music sections) takes its place in MarkerKind by significance and adds its name to the label
// the way segments do (with_starts).
#pragma once

#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

namespace cadence::cli {

enum class MarkerKind { beat, downbeat, segment };

// "beat", "downbeat", "segment" (the CSV's kind column).
const char* marker_kind_name(MarkerKind kind);

struct BeatMarker {
  double time_s = 0.0;         // the music beat's time
  int bar = 0;                 // see the numbering above
  int beat = 0;                // 1-based within the bar
  MarkerKind kind = MarkerKind::beat;
  std::string label;           // "bar.beat", then " NAME" for each start at this beat; no tab or newline
};

// One marker per beat of beat_times_s (ascending, s). downbeat_times_s are bar starts, a subset of the
// beats (each is given to its nearest beat); beats_per_bar (3, 4, ... or 0 without a meter) numbers the
// pick-up beats.
std::vector<BeatMarker> beat_markers(const std::vector<double>& beat_times_s,
                                     const std::vector<double>& downbeat_times_s, int beats_per_bar);

// A named event to show on the beat nearest to it (a plan segment's start and its clip).
struct NamedStart {
  double time_s = 0.0;
  std::string name;
};

// The markers with each start given to the beat nearest its time: the label gains " name" (tabs and
// line breaks in the name become spaces) and the kind becomes `kind` where that is more significant.
// No markers: unchanged.
std::vector<BeatMarker> with_starts(std::vector<BeatMarker> markers, const std::vector<NamedStart>& starts,
                                    MarkerKind kind);

enum class MarkerFormat { audacity_labels, csv };

// The format a --markers path asks for: .txt = Audacity label track, .csv = CSV (case-insensitive).
// Throws ParameterError "OPTION PATH: ..." for any other extension (option names the flag, e.g. "--markers").
MarkerFormat marker_format(const std::filesystem::path& path, const std::string& option);

// Audacity's label track text (its manual, "Importing and Exporting Labels"): per marker one line
// "start<TAB>end<TAB>label", times in seconds with 6 decimals, start == end (a point label).
void write_audacity_labels(std::ostream& out, const std::vector<BeatMarker>& markers);

// CSV with the header "time_s,frame,bar,beat,kind" and one row per marker; frame = the nearest frame at
// fps, frame 0 at time 0 (add 1 for editors whose timeline starts at frame 1, such as Blender).
// Throws ParameterError unless fps > 0.
void write_marker_csv(std::ostream& out, const std::vector<BeatMarker>& markers, double fps);

// Writes markers atomically to path in marker_format(path, option). Throws ParameterError / IoError.
void write_markers_file(const std::filesystem::path& path, const std::string& option,
                        const std::vector<BeatMarker>& markers, double fps);

// The nearest frame to time_s at fps, frame 0 at time 0.
long nearest_frame(double time_s, double fps);

}  // namespace cadence::cli
