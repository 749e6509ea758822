// Music analysis benchmark: generates synthetic music (drum kit, bass, chords) as 44.1 kHz stereo 16-bit
// WAV files of 1.25, 2.5, 5 and 10 minutes, then reports for each the median wall time of analyze_music
// over repeated runs (single thread), the peak resident memory of one analysis in a fresh process, and,
// when `aubiotrack` (Debian aubio-tools) is on the PATH, its median time on the same file.
// Targets: 5 minutes in <= 0.3 s with peak memory <= 50 MB; cost linear in duration.
//
//   bench_audio [--runs N] [--keep DIR]       (internal: bench_audio --measure-memory FILE)
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "audio/analyze.h"
#include "audio/audio_file.h"
#include "bench_timing.h"

namespace fs = std::filesystem;

namespace {

using cadence::bench::median;
const auto cpu_seconds = cadence::bench::process_cpu_seconds;

constexpr double kRate = 44100.0;
constexpr double kTempoBpm = 123.0;

std::vector<float> synth_music(double duration_s) {
  const auto n = static_cast<std::size_t>(duration_s * kRate);
  std::vector<float> x(n, 0.0f);
  std::mt19937 rng(42);
  std::normal_distribution<float> noise(0.0f, 1.0f);
  const double beat_s = 60.0 / kTempoBpm;
  auto add = [&](double t0, double len_s, auto&& f) {
    const auto s0 = static_cast<std::size_t>(t0 * kRate);
    const auto len = static_cast<std::size_t>(len_s * kRate);
    for (std::size_t i = 0; i < len && s0 + i < n; ++i) x[s0 + i] += static_cast<float>(f(static_cast<double>(i) / kRate));
  };
  const double bass_hz[] = {55.0, 55.0, 65.4, 49.0};
  for (int b = 0; b * beat_s < duration_s; ++b) {
    const double t = b * beat_s;
    if (b % 2 == 0) add(t, 0.25, [](double s) { return 0.5 * std::exp(-s / 0.07) * std::sin(2 * std::numbers::pi * (45 + 60 * std::exp(-s / 0.03)) * s); });
    else add(t, 0.15, [&](double s) { return 0.25 * std::exp(-s / 0.04) * noise(rng); });
    for (double h : {t, t + 0.5 * beat_s}) add(h, 0.03, [&](double s) { return 0.06 * std::exp(-s / 0.01) * noise(rng); });
    const double f = bass_hz[(b / 4) % 4];
    add(t + 0.5 * beat_s, 0.4 * beat_s, [f](double s) { return 0.2 * std::sin(2 * std::numbers::pi * f * s) * std::exp(-s / 0.2); });
  }
  for (std::size_t i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) / kRate;
    x[i] += static_cast<float>(0.03 * (std::sin(2 * std::numbers::pi * 261.6 * s) + std::sin(2 * std::numbers::pi * 329.6 * s) +
                                       std::sin(2 * std::numbers::pi * 392.0 * s)));
  }
  return x;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Peak RSS (MB) of `self --measure-memory file`, run as a fresh process.
double child_peak_mb(const std::string& self, const fs::path& file) {
  const std::string cmd = "'" + self + "' --measure-memory '" + file.string() + "'";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return -1.0;
  double mb = -1.0;
  if (std::fscanf(p, "%lf", &mb) != 1) mb = -1.0;
  pclose(p);
  return mb;
}

bool have_aubio() { return std::system("command -v aubiotrack >/dev/null 2>&1") == 0; }

}  // namespace

int main(int argc, char** argv) {
  if (argc == 3 && std::string(argv[1]) == "--measure-memory") {
    const auto a = cadence::audio::analyze_music(argv[2]);
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    std::printf("%.2f %zu\n", static_cast<double>(usage.ru_maxrss) / 1024.0, a.beat_times_s.size());
    return 0;
  }
  int runs = 7;
  fs::path keep;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::string(argv[i]) == "--runs") runs = std::max(1, std::atoi(argv[i + 1]));
    if (std::string(argv[i]) == "--keep") keep = argv[i + 1];
  }
  const fs::path dir = keep.empty() ? fs::temp_directory_path() / ("cadence-bench-audio-" + std::to_string(getpid())) : keep;
  fs::create_directories(dir);
  const bool aubio = have_aubio();
  std::printf("music analysis benchmark: 44.1 kHz stereo 16-bit WAV, synthetic music at %.0f BPM, median of %d runs\n",
              kTempoBpm, runs);
  std::printf("%8s %10s %10s %14s %9s %8s %7s %14s %12s\n", "minutes", "wall_s", "cpu_s", "cpu_s_per_min", "peak_MB",
              "tempo", "beats", aubio ? "aubio_wall_s" : "(no aubio)", "aubio_cpu_s");
  for (double minutes : {1.25, 2.5, 5.0, 10.0}) {
    const fs::path file = dir / ("music_" + std::to_string(static_cast<int>(minutes * 100)) + ".wav");
    if (!fs::exists(file)) {
      const auto x = synth_music(minutes * 60.0);
      cadence::audio::write_wav_pcm16(file, x, kRate, 2);
    }
    std::vector<double> times, cpu_times;
    cadence::audio::MusicAnalysis a;
    for (int r = 0; r < runs; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = cpu_seconds();
      a = cadence::audio::analyze_music(file);
      cpu_times.push_back(cpu_seconds() - c0);
      times.push_back(seconds_since(t0));
    }
    const double t = median(times);
    const double c = median(cpu_times);
    const double mb = child_peak_mb(argv[0], file);
    double aubio_s = 0.0, aubio_cpu_s = 0.0;
    if (aubio) {
      std::vector<double> at, ac;
      const std::string cmd = "aubiotrack -i '" + file.string() + "' > /dev/null 2>&1";
      for (int r = 0; r < std::min(runs, 3); ++r) {
        rusage before{}, after{};
        getrusage(RUSAGE_CHILDREN, &before);
        const auto t0 = std::chrono::steady_clock::now();
        if (std::system(cmd.c_str()) != 0) break;
        at.push_back(seconds_since(t0));
        getrusage(RUSAGE_CHILDREN, &after);
        ac.push_back(static_cast<double>(after.ru_utime.tv_sec - before.ru_utime.tv_sec) +
                     1e-6 * static_cast<double>(after.ru_utime.tv_usec - before.ru_utime.tv_usec) +
                     static_cast<double>(after.ru_stime.tv_sec - before.ru_stime.tv_sec) +
                     1e-6 * static_cast<double>(after.ru_stime.tv_usec - before.ru_stime.tv_usec));
      }
      aubio_s = median(at);
      aubio_cpu_s = median(ac);
    }
    std::printf("%8.2f %10.3f %10.3f %14.4f %9.1f %8.2f %7zu %14.3f %12.3f\n", minutes, t, c, c / minutes, mb, a.tempo_bpm,
                a.beat_times_s.size(), aubio_s, aubio_cpu_s);
  }
  if (keep.empty()) fs::remove_all(dir);
  return 0;
}
