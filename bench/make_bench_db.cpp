// Builds the annotate benchmark database (not a test, not shipped data): many small BVH clips made
// deterministically from the 22-joint `*_poses.bvh` clips of a source directory, as a motion library
// with thousands of short takes looks. Each output clip is a slice of its source played back and forth
// (a ping-pong loop, so short sources give long slices without a jump), optionally mirrored left/right
// and optionally perturbed (small angle noise and a root offset). The same arguments always write the
// same bytes; the files are research-only data derived from the shared clips: write them outside the
// repository (e.g. /tmp) and never commit them.
//
//   make_bench_db OUT_DIR [--files N] [--min-frames A] [--max-frames B] [--seed S] [SOURCE_DIR]
// SOURCE_DIR defaults to ../shared/data/bvh beside the repository; N = 2000, A = 300, B = 1000 (lengths
// log-uniform in [A, B]), S = 1. Clips go to OUT_DIR/dNN/ in folders of 100.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/units.h"
#include "motion/bvh.h"

namespace {

namespace fs = std::filesystem;
using cadence::motion::ChannelType;
using cadence::motion::Motion;

constexpr int kJoints = 22;

// SplitMix64 (Steele, Lea, Flood 2014): a tiny generator whose output is fixed by its definition, so
// the database is the same with any standard library (std::*_distribution is not).
struct SplitMix64 {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
};

// The joint whose name swaps the first letter 'l' <-> 'r' (lhip <-> rhip), else the joint itself.
std::vector<int> mirror_partners(const cadence::motion::Skeleton& skeleton) {
  std::vector<int> partner(skeleton.names.size());
  for (std::size_t j = 0; j < skeleton.names.size(); ++j) {
    std::string other = skeleton.names[j];
    if (!other.empty() && (other[0] == 'l' || other[0] == 'r')) other[0] = other[0] == 'l' ? 'r' : 'l';
    const int k = skeleton.find_joint(other);
    partner[j] = k >= 0 && skeleton.channels[static_cast<std::size_t>(k)] == skeleton.channels[j] ? k : static_cast<int>(j);
  }
  return partner;
}

// Mirror about the x = 0 plane: left and right joints swap channels; with M = diag(-1, 1, 1),
// M Rx(a) M = Rx(a), M Ry(a) M = Ry(-a), M Rz(a) M = Rz(-a), and x positions change sign.
Motion mirrored(const Motion& m) {
  Motion out = m;
  const std::vector<int> partner = mirror_partners(m.skeleton);
  for (std::size_t j = 0; j < partner.size(); ++j) {
    const auto& channels = m.skeleton.channels[j];
    const int from = m.skeleton.first_channel[static_cast<std::size_t>(partner[j])];
    const int to = m.skeleton.first_channel[j];
    for (std::size_t c = 0; c < channels.size(); ++c) {
      const double sign = channels[c] == ChannelType::Xrotation || channels[c] == ChannelType::Yposition ||
                                  channels[c] == ChannelType::Zposition
                              ? 1.0
                              : -1.0;
      out.channels.col(to + static_cast<int>(c)) = sign * m.channels.col(from + static_cast<int>(c));
    }
  }
  return out;
}

void perturb(Motion& m, SplitMix64& rng) {
  const double offset_x = 0.5 * (rng.uniform() - 0.5), offset_z = 0.5 * (rng.uniform() - 0.5);
  const double noise_rad = cadence::degrees_to_radians(0.5);
  for (std::size_t j = 0; j < m.skeleton.channels.size(); ++j)
    for (std::size_t c = 0; c < m.skeleton.channels[j].size(); ++c) {
      const int col = m.skeleton.first_channel[j] + static_cast<int>(c);
      const ChannelType type = m.skeleton.channels[j][c];
      for (int f = 0; f < m.frame_count(); ++f) {
        double& v = m.channels(f, col);
        if (cadence::motion::is_rotation(type)) v += noise_rad * (2.0 * rng.uniform() - 1.0);
        else if (type == ChannelType::Xposition) v += offset_x;
        else if (type == ChannelType::Zposition) v += offset_z;
      }
    }
}

// `frames` frames of the source played forward and backward from `start`.
Motion ping_pong_slice(const Motion& source, int start, int frames) {
  Motion out;
  out.skeleton = source.skeleton;
  out.frame_time_s = source.frame_time_s;
  out.channels.resize(frames, source.channels.cols());
  const int n = source.frame_count();
  const int period = 2 * (n - 1);
  for (int f = 0; f < frames; ++f) {
    int p = (start + f) % period;
    if (p >= n) p = period - p;
    out.channels.row(f) = source.channels.row(p);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  int files = 2000, min_frames = 300, max_frames = 1000;
  std::uint64_t seed = 1;
  fs::path out_dir, source_dir;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--files" && i + 1 < argc) files = std::atoi(argv[++i]);
    else if (arg == "--min-frames" && i + 1 < argc) min_frames = std::atoi(argv[++i]);
    else if (arg == "--max-frames" && i + 1 < argc) max_frames = std::atoi(argv[++i]);
    else if (arg == "--seed" && i + 1 < argc) seed = std::strtoull(argv[++i], nullptr, 10);
    else if (out_dir.empty()) out_dir = arg;
    else source_dir = arg;
  }
  if (out_dir.empty() || files < 1 || min_frames < 2 || max_frames < min_frames) {
    std::fprintf(stderr, "usage: make_bench_db OUT_DIR [--files N] [--min-frames A] [--max-frames B] [--seed S] "
                         "[SOURCE_DIR]\n");
    return 2;
  }
  if (source_dir.empty()) source_dir = fs::path(CADENCE_SOURCE_DIR) / ".." / "shared" / "data" / "bvh";
  try {
    std::vector<fs::path> paths;
    for (const auto& entry : fs::directory_iterator(source_dir)) {
      const std::string name = entry.path().filename().string();
      if (name.size() > 10 && name.compare(name.size() - 10, 10, "_poses.bvh") == 0) paths.push_back(entry.path());
    }
    std::sort(paths.begin(), paths.end());
    std::vector<Motion> sources;
    for (const fs::path& p : paths) {
      Motion m = cadence::motion::read_bvh(p);
      if (m.skeleton.joint_count() == kJoints && m.frame_count() >= 2) sources.push_back(std::move(m));
    }
    if (sources.empty()) {
      std::fprintf(stderr, "make_bench_db: no 22-joint *_poses.bvh clips in %s\n", source_dir.string().c_str());
      return 1;
    }
    if (fs::exists(out_dir) && !fs::is_empty(out_dir)) {
      std::fprintf(stderr, "make_bench_db: %s is not empty (refusing to mix databases)\n", out_dir.string().c_str());
      return 1;
    }
    static const char* const kKinds[] = {"slice", "mirror", "perturb", "mirror-perturb"};
    long long total_frames = 0;
    std::uintmax_t total_bytes = 0;
    for (int i = 0; i < files; ++i) {
      SplitMix64 rng{seed * 0x100000001B3ull + static_cast<std::uint64_t>(i)};
      const std::size_t s = rng.next() % sources.size();
      const Motion& source = sources[s];
      const int frames = static_cast<int>(
          std::lround(min_frames * std::pow(static_cast<double>(max_frames) / min_frames, rng.uniform())));
      const int start = static_cast<int>(rng.next() % static_cast<std::uint64_t>(2 * (source.frame_count() - 1)));
      const int kind = static_cast<int>(rng.next() % 4);
      Motion clip = ping_pong_slice(source, start, frames);
      if (kind & 1) clip = mirrored(clip);
      if (kind & 2) perturb(clip, rng);
      char name[96];
      std::snprintf(name, sizeof name, "d%02d/%05d_%s_%s.bvh", i / 100, i, paths[s].stem().string().c_str(), kKinds[kind]);
      const fs::path path = out_dir / name;
      fs::create_directories(path.parent_path());
      cadence::motion::write_bvh(clip, path);
      total_frames += frames;
      total_bytes += fs::file_size(path);
    }
    std::printf("make_bench_db: %d clips, %lld frames, %.1f MB from %zu sources -> %s\n", files, total_frames,
                static_cast<double>(total_bytes) / 1e6, sources.size(), out_dir.string().c_str());
  } catch (const cadence::Error& e) {
    std::fprintf(stderr, "make_bench_db: %s\n", e.what());
    return 1;
  } catch (const std::filesystem::filesystem_error& e) {
    std::fprintf(stderr, "make_bench_db: %s\n", e.what());
    return 1;
  }
  return 0;
}
