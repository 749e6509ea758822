// bench_dance: `cadence dance` end to end once the database index exists - music analysis, database
// loading (read the usable clips), planning, warping and blending, writing the BVH - for a 3-minute song
// against a 40-clip database, plus how the time grows with song length and database size. One thread.
// The song is the bundled 26.6 s hip-hop excerpt repeated; the database replicates ../shared's 22-joint
// clips (or, without ../shared, the bundled example clips). Prints medians of repeated runs.
//
//   bench_dance [runs=5]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "audio/analyze.h"
#include "audio/audio_file.h"
#include "motion/annotation.h"
#include "motion/bvh.h"
#include "sync/io/clip_database.h"
#include "sync/io/plan_file.h"
#include "sync/synth/dance.h"
#include "sync/synth/render.h"
#include "bench_timing.h"

using namespace cadence;
namespace fs = std::filesystem;

namespace {

using cadence::bench::median;
const auto now_s = cadence::bench::wall_seconds;

struct Timing {
  double analyze_s, load_s, synthesize_s, write_s, total_s;
  int segments, beats, frames;
};

Timing run_once(const fs::path& song, const fs::path& db, const motion::MotionIndex& index, const fs::path& out) {
  Timing t{};
  const double t0 = now_s();
  const audio::MusicAnalysis analysis = audio::analyze_music(song);
  const double t1 = now_s();
  sync::ClipDatabase database = sync::load_clip_database(db, index);
  const double t2 = now_s();
  const sync::MusicBeats music = sync::music_beats_of(analysis);
  const sync::DanceResult result = sync::synthesize_dance(std::move(database), music);
  const double t3 = now_s();
  motion::write_bvh(result.motion, out);
  const double t4 = now_s();
  t = {t1 - t0, t2 - t1, t3 - t2, t4 - t3, t4 - t0, static_cast<int>(result.plan.segments.size()),
       static_cast<int>(music.beat_times_s.size()), result.motion.frame_count()};
  return t;
}

Timing median_timing(int runs, const fs::path& song, const fs::path& db, const motion::MotionIndex& index,
                     const fs::path& out) {
  std::vector<double> a, l, s, w, total;
  Timing last{};
  for (int r = 0; r < runs; ++r) {
    last = run_once(song, db, index, out);
    a.push_back(last.analyze_s);
    l.push_back(last.load_s);
    s.push_back(last.synthesize_s);
    w.push_back(last.write_s);
    total.push_back(last.total_s);
  }
  return {median(a), median(l), median(s), median(w), median(total), last.segments, last.beats, last.frames};
}

// A directory of `count` clips copied round-robin from `sources`, annotated once.
motion::MotionIndex make_database(const std::vector<fs::path>& sources, int count, const fs::path& dir) {
  fs::create_directories(dir);
  for (int i = 0; i < count; ++i) {
    const fs::path& from = sources[static_cast<std::size_t>(i) % sources.size()];
    fs::copy_file(from, dir / (std::to_string(i) + "_" + from.filename().string()), fs::copy_options::overwrite_existing);
  }
  motion::AnnotateOptions options;
  options.jobs = 1;
  return motion::annotate_directory(dir, options).index;
}

}  // namespace

int main(int argc, char** argv) {
  const int runs = argc > 1 ? std::max(1, std::atoi(argv[1])) : 5;
  const fs::path root = CADENCE_SOURCE_DIR;
  const fs::path scratch = fs::temp_directory_path() / "cadence-bench-dance";
  fs::remove_all(scratch);
  fs::create_directories(scratch);

  std::vector<fs::path> clips;
  const fs::path shared = root / ".." / "shared" / "data" / "bvh";
  if (fs::is_directory(shared)) {
    for (const auto& e : fs::directory_iterator(shared))
      if (e.path().filename().string().find("_poses.bvh") != std::string::npos) clips.push_back(e.path());
  }
  const bool from_shared = !clips.empty();
  if (!from_shared) clips = {root / "examples" / "db" / "02_01.bvh", root / "examples" / "db" / "05_06.bvh"};
  std::sort(clips.begin(), clips.end());

  const audio::MonoAudio excerpt = audio::read_audio_mono(root / "examples" / "music" / "dev_hiphop_90.wav");
  auto song_of = [&](double seconds) {
    std::vector<float> samples;
    const std::size_t n = static_cast<std::size_t>(seconds * excerpt.sample_rate_hz);
    while (samples.size() < n)
      samples.insert(samples.end(), excerpt.samples.begin(),
                     excerpt.samples.begin() + static_cast<std::ptrdiff_t>(std::min(excerpt.samples.size(), n - samples.size())));
    const fs::path path = scratch / ("song_" + std::to_string(static_cast<int>(seconds)) + ".wav");
    audio::write_wav_pcm16(path, samples, excerpt.sample_rate_hz);
    return path;
  };

  std::printf("bench_dance: database replicates %zu %s clips; medians of %d runs, one thread\n", clips.size(),
              from_shared ? "../shared 22-joint" : "bundled example", runs);
  std::printf("%8s %6s %6s %8s %9s %8s %9s %8s %8s %9s\n", "song_s", "clips", "beats", "frames", "analyze_s",
              "load_s", "synth_s", "write_s", "total_s", "segments");
  struct Case {
    double song_s;
    int clips;
  };
  for (const Case c : {Case{180, 40}, Case{45, 40}, Case{90, 40}, Case{180, 10}, Case{180, 20}}) {
    const fs::path db = scratch / ("db" + std::to_string(c.clips));
    const motion::MotionIndex index = make_database(clips, c.clips, db);
    const fs::path song = song_of(c.song_s);
    const Timing t = median_timing(runs, song, db, index, scratch / "dance.bvh");
    std::printf("%8.0f %6d %6d %8d %9.3f %8.3f %9.3f %8.3f %8.3f %9d\n", c.song_s, c.clips, t.beats, t.frames,
                t.analyze_s, t.load_s, t.synthesize_s, t.write_s, t.total_s, t.segments);
  }
  fs::remove_all(scratch);
  return 0;
}
