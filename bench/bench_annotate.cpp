// Throughput of motion-beat annotation on a database (not a test). Three parts:
//  1. stages: every clip through each stage of `annotate` on one thread, CPU time per stage summed over
//     the clips (read, content hash, BVH parse, FK + heading removal, ST-PCA beats, the index's JSON);
//  2. floor: reading and parsing every file alone (no analysis), 1 and 2 threads: the least annotate
//     can cost;
//  3. annotate_directory end to end as `cadence annotate` runs it (from the files, no re-use, the index
//     streamed to a temporary file), 1 and 2 threads: wall, CPU, frames/s, and the 1 -> 2 thread ratio.
// Wall figures depend on what else the machine runs; CPU time per stage does not (much).
//
//   bench_annotate [--repeats N] [--skip-stages] [--annotate-only [--in-memory]] [DIR]
// DIR: the database (bench/make_bench_db writes one; default ../shared/data/bvh beside the repository,
// else examples/db). --annotate-only runs part 3 with 2 threads once, so the peak RSS printed is that of
// annotate alone (the figure docs/annotate-performance.md quotes for 200 and 2000 files); with
// --in-memory, of annotate_directory returning every clip instead of streaming them.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <unistd.h>

#include "motion/annotation.h"
#include "motion/bvh.h"
#include "motion/motion_beats.h"
#include "bench_timing.h"

namespace {

using cadence::bench::median;
using cadence::bench::peak_rss_mb;
using cadence::bench::process_cpu_seconds;
using cadence::bench::thread_cpu_seconds;
using cadence::bench::wall_seconds;
namespace fs = std::filesystem;
namespace cm = cadence::motion;

volatile double g_sink = 0.0;

std::vector<fs::path> list_bvh(const fs::path& dir) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::recursive_directory_iterator(dir))
    if (entry.is_regular_file() && entry.path().extension() == ".bvh") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  return files;
}

struct Stages {
  double read = 0, hash = 0, parse = 0, fk = 0, stpca = 0, json = 0;
  double total() const { return read + hash + parse + fk + stpca + json; }
};

// One pass of every stage over every file, one thread; frames and bytes counted on the way.
Stages run_stages(const std::vector<fs::path>& files, double& out_frames, double& out_bytes) {
  Stages s;
  std::string buffer;
  cm::MotionIndex index;
  out_frames = out_bytes = 0;
  for (const fs::path& file : files) {
    double t0 = thread_cpu_seconds();
    const std::string_view bytes = cm::read_file_bytes(file, buffer);
    double t1 = thread_cpu_seconds();
    const std::string hash = cm::content_hash(bytes);
    double t2 = thread_cpu_seconds();
    const cm::Motion motion = cm::parse_bvh(bytes, file.string());
    double t3 = thread_cpu_seconds();
    const cm::PointMatrix points = cm::motion_beat_points(motion);
    double t4 = thread_cpu_seconds();
    const cm::MotionBeats beats = cm::detect_motion_beats_from_points(points, motion.frame_time_s);
    double t5 = thread_cpu_seconds();
    cm::ClipAnnotation clip = cm::describe_clip(motion, beats);
    clip.content_hash = hash;
    clip.path = file.string();
    index.clips.push_back(std::move(clip));
    s.read += t1 - t0;
    s.hash += t2 - t1;
    s.parse += t3 - t2;
    s.fk += t4 - t3;
    s.stpca += t5 - t4;
    out_frames += motion.frame_count();
    out_bytes += static_cast<double>(bytes.size());
  }
  const double t0 = thread_cpu_seconds();
  const std::string json = cm::index_to_json(index);
  s.json = thread_cpu_seconds() - t0;
  g_sink = g_sink + static_cast<double>(json.size());
  return s;
}

struct Run {
  double wall = 0, cpu = 0;  // seconds; cpu: of the whole process (all threads)
};

// Reads and parses every file with `jobs` threads (largest first).
Run read_and_parse(const std::vector<fs::path>& files, int jobs) {
  std::vector<std::size_t> order(files.size());
  std::vector<std::uintmax_t> sizes(files.size());
  for (std::size_t i = 0; i < files.size(); ++i) {
    order[i] = i;
    sizes[i] = fs::file_size(files[i]);
  }
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return sizes[a] > sizes[b]; });
  std::atomic<std::size_t> next{0};
  std::atomic<long> frames{0};
  auto work = [&] {
    std::string buffer;
    for (std::size_t k = next++; k < order.size(); k = next++) {
      const std::string_view bytes = cm::read_file_bytes(files[order[k]], buffer);
      frames += cm::parse_bvh(bytes, files[order[k]].string()).frame_count();
    }
  };
  const double t0 = wall_seconds(), c0 = process_cpu_seconds();
  std::vector<std::thread> threads;
  for (int t = 1; t < jobs; ++t) threads.emplace_back(work);
  work();
  for (std::thread& t : threads) t.join();
  g_sink = g_sink + static_cast<double>(frames.load());
  return {wall_seconds() - t0, process_cpu_seconds() - c0};
}

// As `cadence annotate` does it: the index streamed to its file as the clips finish; or, in_memory,
// as `cadence dance` does: annotate_directory returns every clip.
Run annotate_once(const fs::path& dir, int jobs, bool in_memory = false) {
  cm::AnnotateOptions o;
  o.jobs = jobs;
  const fs::path out = fs::temp_directory_path() / ("cadence-bench-annotate-" + std::to_string(::getpid()) + ".json");
  const double t0 = wall_seconds(), c0 = process_cpu_seconds();
  std::ofstream file(out, std::ios::binary);
  cm::IndexWriter writer{file};
  if (!in_memory) o.on_clip = [&](const cm::ClipAnnotation& clip) { writer.add(clip); };
  const cm::AnnotateResult result = cm::annotate_directory(dir, o);
  writer.finish(result.index);
  file.close();
  const Run run{wall_seconds() - t0, process_cpu_seconds() - c0};
  std::error_code ec;
  fs::remove(out, ec);
  g_sink = g_sink + result.annotated;
  return run;
}

}  // namespace

int main(int argc, char** argv) {
  int repeats = 3;
  bool skip_stages = false, annotate_only = false, in_memory = false;
  fs::path dir;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--repeats" && i + 1 < argc) repeats = std::max(1, std::atoi(argv[++i]));
    else if (arg == "--skip-stages") skip_stages = true;
    else if (arg == "--annotate-only") annotate_only = true;
    else if (arg == "--in-memory") in_memory = true;
    else dir = arg;
  }
  cm::retain_freed_memory();  // as `cadence annotate` does, for every part below
  if (dir.empty()) {
    const fs::path shared = fs::path(CADENCE_SOURCE_DIR) / ".." / "shared" / "data" / "bvh";
    dir = fs::is_directory(shared) ? shared : fs::path(CADENCE_SOURCE_DIR) / "examples" / "db";
  }
  const std::vector<fs::path> files = list_bvh(dir);
  if (files.empty()) {
    std::fprintf(stderr, "bench_annotate: no .bvh files in %s\n", dir.string().c_str());
    return 1;
  }
  if (annotate_only) {
    const Run r = annotate_once(dir, 2, in_memory);
    std::printf("annotate_directory%s, 2 jobs, %zu files: %.2f s wall, %.2f s CPU, peak RSS %.1f MB\n",
                in_memory ? " (in memory)" : "", files.size(), r.wall, r.cpu, peak_rss_mb());
    return 0;
  }

  double frames = 0, bytes = 0;
  if (!skip_stages) {
    std::vector<Stages> runs;
    for (int r = 0; r < repeats; ++r) runs.push_back(run_stages(files, frames, bytes));
    auto med = [&](double Stages::*field) {
      std::vector<double> v;
      for (const Stages& s : runs) v.push_back(s.*field);
      return median(v);
    };
    const Stages m{med(&Stages::read), med(&Stages::hash), med(&Stages::parse),
                   med(&Stages::fk),   med(&Stages::stpca), med(&Stages::json)};
    std::printf("%zu files, %.0f frames, %.1f MB; stages on one thread, CPU s (median of %d passes):\n",
                files.size(), frames, bytes / 1e6, repeats);
    const struct {
      const char* name;
      double s;
    } rows[] = {{"read", m.read}, {"hash", m.hash}, {"parse", m.parse}, {"fk", m.fk}, {"stpca", m.stpca}, {"json", m.json}};
    for (const auto& row : rows)
      std::printf("  %-6s %7.3f s %5.1f %%  %10.0f frames/s  %7.1f MB/s\n", row.name, row.s, 100 * row.s / m.total(),
                  frames / row.s, bytes / 1e6 / row.s);
    std::printf("  total  %7.3f s         %10.0f frames/s per core\n", m.total(), frames / m.total());
  } else {
    for (const fs::path& f : files) {
      std::string buffer;
      const std::string_view b = cm::read_file_bytes(f, buffer);
      bytes += static_cast<double>(b.size());
      frames += cm::parse_bvh(b, f.string()).frame_count();
    }
  }

  // Median wall and median CPU time of `repeats` runs of run().
  auto median_run = [&](auto&& run) {
    std::vector<double> walls, cpus;
    for (int r = 0; r < repeats; ++r) {
      const Run one = run();
      walls.push_back(one.wall);
      cpus.push_back(one.cpu);
    }
    return Run{median(walls), median(cpus)};
  };
  Run floor_runs[2], annotate_runs[2];
  for (int jobs : {1, 2}) {
    const Run m = floor_runs[jobs - 1] = median_run([&] { return read_and_parse(files, jobs); });
    std::printf("read + parse only, %d thread(s): %.3f s wall (%.0f frames/s), %.3f s CPU\n", jobs, m.wall,
                frames / m.wall, m.cpu);
  }
  for (int jobs : {1, 2}) {
    const Run m = annotate_runs[jobs - 1] = median_run([&] { return annotate_once(dir, jobs); });
    std::printf("annotate_directory streaming the index, %d thread(s): %.3f s wall (%.0f frames/s), %.3f s CPU (%.0f "
                "frames/s per core)\n",
                jobs, m.wall, frames / m.wall, m.cpu, frames / m.cpu);
  }
  std::printf("1 -> 2 threads: %.2fx wall; annotate / (read + parse) on 2 threads: %.2fx wall, %.2fx CPU; peak "
              "RSS %.1f MB (whole bench)\n",
              annotate_runs[0].wall / annotate_runs[1].wall, annotate_runs[1].wall / floor_runs[1].wall,
              annotate_runs[1].cpu / floor_runs[1].cpu,
              peak_rss_mb());
  return 0;
}
