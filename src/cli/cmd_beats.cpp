#include "cli/cmd_beats.h"

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <vector>

#include <CLI/CLI.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/units.h"
#include "motion/annotation.h"
#include "motion/bvh.h"

namespace cadence::cli {

motion::MotionBeatOptions beat_options(const std::string& method, double window_s, int component) {
  motion::MotionBeatOptions o;
  if (!motion::parse_beat_method(method, o.method))
    throw ParameterError("beats: --method " + method + " must be stpca, global-pca or velocity");
  o.window_s = window_s;
  o.component = component;
  motion::check_motion_beat_options(o);
  return o;
}

void setup_beats(CLI::App& sub, BeatsOptions& options) {
  sub.add_option("file", options.file, "BVH clip")->required();
  sub.add_option("--json", options.json_path, "write the beats as JSON (index keys) to this file, - for stdout");
  sub.add_option("--curve", options.curve_path, "write the connected PC curve and the beats as CSV");
  sub.add_option("--window-s", options.window_s,
                 "Short-Term PCA window, seconds, centred on each frame; 0: automatic, the motion's local mean period")
      ->capture_default_str();
  sub.add_option("--method", options.method, "stpca, global-pca (baseline) or velocity (AIST++ baseline)")
      ->capture_default_str();
  sub.add_option("--component", options.component, "force principal component K (1-6); 0 chooses PC1-PC3")
      ->capture_default_str();
}

int run_beats(const BeatsOptions& options) {
  namespace fs = std::filesystem;
  const motion::MotionBeatOptions o = beat_options(options.method, options.window_s, options.component);
  for (const std::string& out : {options.json_path, options.curve_path})
    if (!out.empty() && out != "-") refuse_same_file(out, options.file);
  const motion::Motion m = motion::read_bvh(options.file);
  const motion::MotionBeats beats = motion::detect_motion_beats(m, o);

  if (!options.json_path.empty()) {
    motion::ClipAnnotation clip = motion::describe_clip(m, beats);
    clip.path = options.file;
    std::error_code ec;
    clip.size_bytes = fs::file_size(options.file, ec);
    std::ifstream in(options.file, std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    clip.content_hash = motion::content_hash(bytes.str());
    const std::string text = motion::clip_to_json_text(clip);
    if (options.json_path == "-")
      std::cout << text;
    else
      write_file_atomically(options.json_path, [&](std::ostream& out) { out << text; });
  }
  if (!options.curve_path.empty()) {
    std::vector<char> is_beat(static_cast<std::size_t>(m.frame_count()), 0), is_coarse(is_beat);
    for (int f : beats.beat_frames) is_beat[static_cast<std::size_t>(f)] = 1;
    for (int f : beats.coarse_beat_frames) is_coarse[static_cast<std::size_t>(f)] = 1;
    write_file_atomically(options.curve_path, [&](std::ostream& out) {
      out << "frame,time_s,curve,beat,coarse_beat,window_s\n" << std::setprecision(9);
      for (int f = 0; f < m.frame_count(); ++f)
        out << f << "," << frames_to_seconds(f, m.frame_time_s) << "," << beats.curve[f] << ","
            << int(is_beat[static_cast<std::size_t>(f)]) << "," << int(is_coarse[static_cast<std::size_t>(f)]) << ","
            << (beats.frame_windows_s.size() == m.frame_count() ? beats.frame_windows_s[f] : 0.0) << "\n";
    });
  }
  if (options.json_path != "-") {
    std::ostringstream s;
    s << std::fixed << std::setprecision(2);
    s << options.file << ": " << m.frame_count() << " frames, " << m.duration_s() << " s\n";
    s << "method:     " << motion::beat_method_name(beats.method);
    if (beats.component > 0) s << " (PC" << beats.component << ")";
    if (beats.window_s > 0.0)
      s << ", window " << beats.window_s << " s" << (o.window_s > 0.0 ? "" : " (automatic, median over frames)");
    s << "\n";
    s << "tempo:      " << beats.tempo_bpm << " BPM, confidence " << beats.confidence << "\n";
    s << "beats:      " << beats.beat_frames.size() << " of " << beats.coarse_beat_frames.size()
      << " coarse beats follow the tempo\n";
    for (const motion::TempoSection& sec : beats.sections)
      s << "section:    " << sec.start_s << "-" << sec.end_s << " s  " << sec.tempo_bpm << " BPM  confidence "
        << sec.confidence << "\n";
    s << std::setprecision(3) << "beat times:";
    for (double t : beats.beat_times_s) s << " " << t;
    s << "\n";
    std::cout << s.str();
  }
  return kExitOk;
}

Command add_beats(CLI::App& app) {
  auto options = std::make_shared<BeatsOptions>();
  CLI::App* sub = app.add_subcommand(
      "beats", "Motion beats of a BVH clip by Short-Term PCA: tempo, beat frames and times, confidence");
  setup_beats(*sub, *options);
  return make_command(sub, options, [](const auto& o) { return run_beats(o); });
}

}  // namespace cadence::cli
