// Throughput of motion-beat annotation (not a test): the per-stage breakdown on each clip (BVH parse,
// FK + heading removal, ST-PCA beats) in CPU time of one thread, and `annotate_directory` end to end
// (read + hash + parse + FK + ST-PCA + index) on a database of copies of the clips, on one core and on
// all cores (wall time), with the peak resident memory. Figures are medians of repeated runs.
//
//   bench_annotate [--repeats N] [--mb SIZE] [DIR]
// DIR defaults to ../shared/data/bvh beside the repository, else examples/db. --mb: database size to
// build by copying DIR's clips into a temporary directory (default 300; 0 skips the end-to-end part).
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "motion/annotation.h"
#include "motion/bvh.h"
#include "motion/motion_beats.h"
#include "bench_timing.h"

namespace {

using cadence::bench::median;
using cadence::bench::peak_rss_mb;
using cadence::bench::process_cpu_seconds;
using cadence::bench::slurp;
using cadence::bench::thread_cpu_seconds;
using cadence::bench::wall_seconds;

namespace fs = std::filesystem;

volatile double g_sink = 0.0;

}  // namespace

int main(int argc, char** argv) {
  int repeats = 7;
  double database_mb = 300.0;
  fs::path dir;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--repeats" && i + 1 < argc) {
      repeats = std::max(1, std::atoi(argv[++i]));
    } else if (arg == "--mb" && i + 1 < argc) {
      database_mb = std::atof(argv[++i]);
    } else {
      dir = arg;
    }
  }
  if (dir.empty()) {
    const fs::path shared = fs::path(CADENCE_SOURCE_DIR) / ".." / "shared" / "data" / "bvh";
    dir = fs::is_directory(shared) ? shared : fs::path(CADENCE_SOURCE_DIR) / "examples" / "db";
  }
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.path().extension() == ".bvh") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  if (files.empty()) {
    std::fprintf(stderr, "bench_annotate: no .bvh files in %s\n", dir.string().c_str());
    return 1;
  }

  std::printf("per clip, one thread, CPU time, median of %d runs (frames/s)\n", repeats);
  std::printf("%-28s %6s %7s %10s %10s %10s %10s\n", "clip", "joints", "frames", "parse", "fk", "stpca", "total");
  double total_frames = 0, total_bytes = 0, parse_s = 0, fk_s = 0, pca_s = 0;
  for (const fs::path& file : files) {
    const std::string text = slurp(file);
    const cadence::motion::Motion m = cadence::motion::parse_bvh(text, file.string());
    std::vector<double> tp, tf, tb;
    for (int r = 0; r < repeats; ++r) {
      double t0 = thread_cpu_seconds();
      const cadence::motion::Motion parsed = cadence::motion::parse_bvh(text, file.string());
      double t1 = thread_cpu_seconds();
      const cadence::motion::PointMatrix points = cadence::motion::motion_beat_points(parsed);
      double t2 = thread_cpu_seconds();
      const cadence::motion::MotionBeats beats =
          cadence::motion::detect_motion_beats_from_points(points, parsed.frame_time_s);
      double t3 = thread_cpu_seconds();
      g_sink = g_sink + beats.tempo_bpm;
      tp.push_back(t1 - t0);
      tf.push_back(t2 - t1);
      tb.push_back(t3 - t2);
    }
    const double n = m.frame_count();
    const double p = median(tp), f = median(tf), b = median(tb);
    std::printf("%-28s %6d %7d %10.0f %10.0f %10.0f %10.0f\n", file.filename().string().c_str(),
                m.skeleton.joint_count(), m.frame_count(), n / p, n / f, n / b, n / (p + f + b));
    total_frames += n;
    total_bytes += static_cast<double>(text.size());
    parse_s += p;
    fk_s += f;
    pca_s += b;
  }
  const double all_s = parse_s + fk_s + pca_s;
  std::printf("all clips: %.0f frames, %.1f MB: parse %.0f frames/s (%.1f MB/s), fk %.0f frames/s, stpca %.0f "
              "frames/s; total %.0f frames/s, %.1f MB/s per core (parse %.0f %%, fk %.0f %%, stpca %.0f %%)\n",
              total_frames, total_bytes / 1e6, total_frames / parse_s, total_bytes / 1e6 / parse_s,
              total_frames / fk_s, total_frames / pca_s, total_frames / all_s, total_bytes / 1e6 / all_s,
              100 * parse_s / all_s, 100 * fk_s / all_s, 100 * pca_s / all_s);

  if (database_mb <= 0) return 0;
  // A database of copies, annotated end to end from the files (hash included), no re-use.
  std::random_device rd;
  const fs::path db = fs::temp_directory_path() / ("cadence-bench-annotate-" + std::to_string(rd()));
  fs::create_directories(db);
  double db_bytes = 0, db_frames = 0;
  std::vector<double> clip_frames(files.size());
  for (std::size_t i = 0; i < files.size(); ++i)
    clip_frames[i] = cadence::motion::parse_bvh(slurp(files[i]), files[i].string()).frame_count();
  for (int copy = 0; db_bytes < database_mb * 1e6; ++copy) {
    const fs::path sub = db / ("copy" + std::to_string(copy));
    fs::create_directories(sub);
    for (std::size_t i = 0; i < files.size(); ++i) {
      fs::copy_file(files[i], sub / files[i].filename());
      db_bytes += static_cast<double>(fs::file_size(files[i]));
      db_frames += clip_frames[i];
    }
  }
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::printf("database: %.0f MB, %.0f frames, %zu clips per copy\n", db_bytes / 1e6, db_frames, files.size());
  for (int jobs : {1, cores}) {
    std::vector<double> times, cpu_times;
    for (int r = 0; r < std::max(1, repeats / 3); ++r) {
      cadence::motion::AnnotateOptions o;
      o.jobs = jobs;
      const double t0 = wall_seconds(), c0 = process_cpu_seconds();
      const cadence::motion::AnnotateResult result = cadence::motion::annotate_directory(db, o);
      times.push_back(wall_seconds() - t0);
      cpu_times.push_back(process_cpu_seconds() - c0);
      g_sink = g_sink + result.annotated;
    }
    const double t = median(times), c = median(cpu_times);
    // Wall time depends on what else runs on the machine; CPU time per frame is the per-core figure.
    std::printf("annotate_directory, %d job(s): %.2f s wall (%.0f frames/s, %.1f MB/s), %.2f s CPU "
                "(%.0f frames/s, %.1f MB/s per core)\n",
                jobs, t, db_frames / t, db_bytes / 1e6 / t, c, db_frames / c, db_bytes / 1e6 / c);
  }
  std::printf("peak resident memory: %.0f MB (largest clip %.1f MB)\n", peak_rss_mb(),
              [&] {
                double largest = 0;
                for (const fs::path& f : files) largest = std::max(largest, static_cast<double>(fs::file_size(f)));
                return largest / 1e6;
              }());
  std::error_code ec;
  fs::remove_all(db, ec);
  return 0;
}
