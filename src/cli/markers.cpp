#include "cli/markers.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <iterator>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/units.h"

namespace cadence::cli {

namespace {

// Index of the beat nearest time_s in ascending beat_times_s (not empty).
std::size_t nearest_beat(const std::vector<double>& beat_times_s, double time_s) {
  const auto after = std::lower_bound(beat_times_s.begin(), beat_times_s.end(), time_s);
  if (after == beat_times_s.begin()) return 0;
  if (after == beat_times_s.end()) return beat_times_s.size() - 1;
  const auto before = std::prev(after);
  return static_cast<std::size_t>(time_s - *before <= *after - time_s ? before - beat_times_s.begin()
                                                                      : after - beat_times_s.begin());
}

// Floor division (rounds towards minus infinity), for counting pick-up beats back in bars.
int floor_div(int a, int b) { return a / b - ((a % b != 0) && ((a < 0) != (b < 0)) ? 1 : 0); }

std::string bar_beat_label(int bar, int beat) { return std::to_string(bar) + "." + std::to_string(beat); }

std::string one_line(std::string text) {
  for (char& c : text)
    if (c == '\t' || c == '\n' || c == '\r') c = ' ';
  return text;
}

std::string format_seconds(double time_s) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.6f", time_s);
  return buffer;
}

}  // namespace

const char* marker_kind_name(MarkerKind kind) {
  switch (kind) {
    case MarkerKind::beat: return "beat";
    case MarkerKind::downbeat: return "downbeat";
    case MarkerKind::segment: return "segment";
  }
  return "beat";
}

std::vector<BeatMarker> beat_markers(const std::vector<double>& beat_times_s,
                                     const std::vector<double>& downbeat_times_s, int beats_per_bar) {
  std::vector<BeatMarker> markers(beat_times_s.size());
  std::vector<bool> is_downbeat(beat_times_s.size(), false);
  if (!beat_times_s.empty())
    for (double t : downbeat_times_s) is_downbeat[nearest_beat(beat_times_s, t)] = true;
  const auto first = std::find(is_downbeat.begin(), is_downbeat.end(), true);
  const bool metered = first != is_downbeat.end() && beats_per_bar > 0;
  const int pickups = static_cast<int>(first - is_downbeat.begin());

  int bar = 0, beat = 0;
  for (std::size_t i = 0; i < markers.size(); ++i) {
    BeatMarker& m = markers[i];
    m.time_s = beat_times_s[i];
    if (!metered) {
      m.bar = 0;
      m.beat = static_cast<int>(i) + 1;
      m.label = std::to_string(m.beat);
      continue;
    }
    if (static_cast<int>(i) < pickups) {
      // Offset -1 is the beat before the first downbeat: bar 0, beat beats_per_bar.
      const int offset = static_cast<int>(i) - pickups;
      m.bar = floor_div(offset, beats_per_bar) + 1;
      m.beat = offset - floor_div(offset, beats_per_bar) * beats_per_bar + 1;
    } else {
      if (is_downbeat[i]) {
        ++bar;
        beat = 0;
      }
      m.bar = bar;
      m.beat = ++beat;
      if (is_downbeat[i]) m.kind = MarkerKind::downbeat;
    }
    m.label = bar_beat_label(m.bar, m.beat);
  }
  return markers;
}

std::vector<BeatMarker> with_starts(std::vector<BeatMarker> markers, const std::vector<NamedStart>& starts,
                                    MarkerKind kind) {
  if (markers.empty()) return markers;
  std::vector<double> times(markers.size());
  std::transform(markers.begin(), markers.end(), times.begin(), [](const BeatMarker& m) { return m.time_s; });
  for (const NamedStart& start : starts) {
    BeatMarker& m = markers[nearest_beat(times, start.time_s)];
    m.label.append(1, ' ').append(one_line(start.name));
    m.kind = std::max(m.kind, kind);
  }
  return markers;
}

MarkerFormat marker_format(const std::filesystem::path& path, const std::string& option) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == ".txt") return MarkerFormat::audacity_labels;
  if (ext == ".csv") return MarkerFormat::csv;
  throw ParameterError(option + " " + path.string() +
                       ": unknown marker format (use .txt for an Audacity label track or .csv)");
}

long nearest_frame(double time_s, double fps) { return std::lround(seconds_to_frames(time_s, 1.0 / fps)); }

void write_audacity_labels(std::ostream& out, const std::vector<BeatMarker>& markers) {
  for (const BeatMarker& m : markers) {
    const std::string t = format_seconds(m.time_s);
    out << t << '\t' << t << '\t' << one_line(m.label) << '\n';
  }
}

void write_marker_csv(std::ostream& out, const std::vector<BeatMarker>& markers, double fps) {
  if (!(fps > 0.0) || !std::isfinite(fps))
    throw ParameterError("markers: --fps=" + std::to_string(fps) + " must be > 0");
  out << "time_s,frame,bar,beat,kind\n";
  for (const BeatMarker& m : markers)
    out << format_seconds(m.time_s) << ',' << nearest_frame(m.time_s, fps) << ',' << m.bar << ',' << m.beat << ','
        << marker_kind_name(m.kind) << '\n';
}

void write_markers_file(const std::filesystem::path& path, const std::string& option,
                        const std::vector<BeatMarker>& markers, double fps) {
  const MarkerFormat format = marker_format(path, option);
  if (format == MarkerFormat::csv && !(fps > 0.0 && std::isfinite(fps)))
    throw ParameterError(option + " " + path.string() + ": --fps=" + std::to_string(fps) + " must be > 0");
  write_file_atomically(path, [&](std::ostream& out) {
    if (format == MarkerFormat::audacity_labels)
      write_audacity_labels(out, markers);
    else
      write_marker_csv(out, markers, fps);
  });
}

}  // namespace cadence::cli
