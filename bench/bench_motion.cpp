// Throughput of the motion library on real clips (not a test): BVH parse and read (MB/s), BVH format
// and write (MB/s), forward kinematics (frames/s). Each figure is the median of repeated runs, in
// CPU time of the benchmark's single thread.
//
//   bench_motion [--repeats N] [FILE.bvh ...]
// Without files: every clip in ../shared/data/bvh beside the repository, else examples/db.
#include <algorithm>
#include <ctime>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "motion/bvh.h"
#include "motion/fk.h"
#include "bench_timing.h"

namespace {

using cadence::bench::median_seconds;
using cadence::bench::slurp;

namespace fs = std::filesystem;

// Keeps the optimizer from discarding a result.
volatile double g_sink = 0.0;

}  // namespace

int main(int argc, char** argv) {
  int repeats = 15;
  std::vector<fs::path> files;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--repeats" && i + 1 < argc) {
      repeats = std::max(1, std::stoi(argv[++i]));
    } else {
      files.emplace_back(arg);
    }
  }
  if (files.empty()) {
    const fs::path root = fs::path(CADENCE_SOURCE_DIR);
    fs::path dir = root / ".." / "shared" / "data" / "bvh";
    if (!fs::is_directory(dir)) dir = root / "examples" / "db";
    for (const auto& entry : fs::directory_iterator(dir))
      if (entry.path().extension() == ".bvh") files.push_back(entry.path());
    std::sort(files.begin(), files.end());
  }
  const fs::path scratch = fs::temp_directory_path() / "cadence-bench-motion.bvh";

  std::printf("%-28s %6s %6s %8s | %10s %10s %10s %10s | %12s\n", "clip", "joints", "frames", "KB",
              "parse MB/s", "read MB/s", "format MB/s", "write MB/s", "FK frames/s");
  double total_bytes = 0, parse_s = 0, read_s = 0, format_s = 0, write_s = 0, fk_frames = 0, fk_s = 0;
  double fk31_frames = 0, fk31_s = 0;
  for (const fs::path& file : files) {
    const std::string text = slurp(file);
    const double mb = static_cast<double>(text.size()) / 1e6;
    const cadence::motion::Motion motion = cadence::motion::parse_bvh(text, file.string());
    const double t_parse = median_seconds(repeats, [&] {
      g_sink = g_sink + static_cast<double>(cadence::motion::parse_bvh(text, file.string()).frame_count());
    });
    const double t_read = median_seconds(repeats, [&] {
      g_sink = g_sink + static_cast<double>(cadence::motion::read_bvh(file).frame_count());
    });
    const std::string formatted = cadence::motion::format_bvh(motion);
    const double out_mb = static_cast<double>(formatted.size()) / 1e6;
    const double t_format = median_seconds(repeats, [&] {
      g_sink = g_sink + static_cast<double>(cadence::motion::format_bvh(motion).size());
    });
    const double t_write = median_seconds(repeats, [&] { cadence::motion::write_bvh(motion, scratch); });
    const double t_fk = median_seconds(repeats, [&] {
      g_sink = g_sink + cadence::motion::forward_kinematics(motion)(0, 0);
    });
    const double frames = motion.frame_count();
    std::printf("%-28s %6d %6d %8.0f | %10.1f %10.1f %10.1f %10.1f | %12.0f\n", file.filename().c_str(),
                motion.skeleton.joint_count(), motion.frame_count(), mb * 1e3, mb / t_parse, mb / t_read,
                out_mb / t_format, out_mb / t_write, frames / t_fk);
    total_bytes += mb;
    parse_s += t_parse;
    read_s += t_read;
    format_s += t_format * mb / out_mb;  // scale to input-size MB so the totals compare
    write_s += t_write * mb / out_mb;
    fk_frames += frames;
    fk_s += t_fk;
    if (motion.skeleton.joint_count() == 31) {
      fk31_frames += frames;
      fk31_s += t_fk;
    }
  }
  std::error_code ec;
  fs::remove(scratch, ec);
  std::printf("\nall clips (%d, %.1f MB, medians of %d runs each): parse %.0f MB/s, read %.0f MB/s, "
              "format %.0f MB/s, write %.0f MB/s, FK %.0f frames/s",
              static_cast<int>(files.size()), total_bytes, repeats, total_bytes / parse_s, total_bytes / read_s,
              total_bytes / format_s, total_bytes / write_s, fk_frames / fk_s);
  if (fk31_s > 0) std::printf(", FK on the 31-joint clips %.0f frames/s", fk31_frames / fk31_s);
  std::printf("\n");
  return 0;
}
