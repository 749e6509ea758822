#include "cli/blend_scene.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "motion/fk.h"

extern char** environ;

namespace cadence::cli {

namespace fs = std::filesystem;

namespace {

constexpr const char* kOkPrefix = "cadence-scene: ok ";
constexpr const char* kFailedPrefix = "cadence-scene: FAILED: ";

struct ProcessResult {
  int exit_code = -1;   // the exit status, or -1 when the program did not exit normally
  std::string output;   // standard output and standard error, interleaved
};

// Runs argv[0] (searched on PATH when it has no '/') with argv, capturing its output. Throws IoError
// when it cannot be started.
ProcessResult run_process(const std::vector<std::string>& argv) {
  int fds[2];
  if (::pipe(fds) != 0) throw IoError(argv[0] + ": cannot create a pipe: " + std::strerror(errno));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addclose(&actions, fds[0]);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDERR_FILENO);
  posix_spawn_file_actions_addclose(&actions, fds[1]);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int spawned = ::posix_spawnp(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[1]);
  if (spawned != 0) {
    ::close(fds[0]);
    throw IoError(argv[0] + ": cannot run: " + std::strerror(spawned));
  }
  ProcessResult result;
  std::array<char, 4096> buffer;
  for (;;) {
    const ssize_t n = ::read(fds[0], buffer.data(), buffer.size());
    if (n > 0) {
      result.output.append(buffer.data(), static_cast<std::size_t>(n));
    } else if (n == 0 || errno != EINTR) {
      break;
    }
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

bool is_executable_file(const fs::path& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec) && ::access(path.c_str(), X_OK) == 0;
}

// The lines of text that start with prefix, without it.
std::vector<std::string> lines_starting(const std::string& text, const std::string& prefix) {
  std::vector<std::string> found;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (line.rfind(prefix, 0) == 0) found.push_back(line.substr(prefix.size()));
  return found;
}

std::string last_lines(const std::string& text, std::size_t count) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) lines.push_back(line);
  std::string out;
  for (std::size_t i = lines.size() > count ? lines.size() - count : 0; i < lines.size(); ++i)
    out.append("\n  ").append(lines[i]);
  return out;
}

// Removes the files it holds when it goes out of scope (the temporary .blend and description).
struct TemporaryFiles {
  std::vector<fs::path> paths;
  ~TemporaryFiles() {
    for (const fs::path& p : paths) {
      std::error_code ec;
      fs::remove(p, ec);
    }
  }
};

// The importer's axis options for the BVH's up axis: forward is the BVH default -Z unless Z is up.
std::pair<const char*, const char*> importer_axes(motion::Axis up) {
  switch (up) {
    case motion::Axis::X: return {"X", "-Z"};
    case motion::Axis::Y: return {"Y", "-Z"};
    case motion::Axis::Z: return {"Z", "Y"};
  }
  return {"Y", "-Z"};
}

nlohmann::json scene_description(const fs::path& blend_tmp, const motion::Motion& motion, const fs::path& motion_path,
                                 const fs::path& music_path, const std::vector<BeatMarker>& markers,
                                 double metres_per_unit) {
  // Bounding box of every joint and End Site over all frames, BVH units and axes.
  const motion::PointMatrix points = motion::forward_kinematics(motion);
  std::array<double, 3> lo{0.0, 0.0, 0.0}, hi{0.0, 0.0, 0.0};
  for (int axis = 0; axis < 3; ++axis) {
    double a = INFINITY, b = -INFINITY;
    for (Eigen::Index c = axis; c < points.cols(); c += 3) {
      a = std::min(a, points.col(c).minCoeff());
      b = std::max(b, points.col(c).maxCoeff());
    }
    if (points.size() > 0) lo[static_cast<std::size_t>(axis)] = a, hi[static_cast<std::size_t>(axis)] = b;
  }
  const motion::Axis up = motion::guess_world_up_axis(motion);
  const auto [axis_up, axis_forward] = importer_axes(up);
  nlohmann::json marker_list = nlohmann::json::array();
  for (const BeatMarker& m : markers)
    marker_list.push_back({{"frame", 1 + nearest_frame(m.time_s, motion.fps())},  // Blender frame 1 = time 0
                           {"name", m.label},
                           {"kind", marker_kind_name(m.kind)}});
  return {{"schema", "cadence-blender-scene"},
          {"schema_version", 1},
          {"motion_path", fs::absolute(motion_path).string()},
          {"music_path", fs::absolute(music_path).string()},
          {"output_path", fs::absolute(blend_tmp).string()},
          {"frame_count", motion.frame_count()},
          {"frame_time_s", motion.frame_time_s},
          {"metres_per_file_unit", metres_per_unit},
          {"character_height_m", motion::rest_height(motion.skeleton, motion::guess_up_axis(motion.skeleton)) *
                                     metres_per_unit},
          {"axis_up", axis_up},
          {"axis_forward", axis_forward},
          {"bounds_min_file_units", lo},
          {"bounds_max_file_units", hi},
          {"markers", marker_list}};
}

std::string temporary_name(const fs::path& output, const std::string& extension) {
  std::random_device rd;
  std::string name(".");
  name.append(output.stem().string()).append(".tmp").append(std::to_string(rd())).append(extension);
  return name;
}

}  // namespace

std::vector<BeatMarker> scene_markers(const audio::MusicAnalysis& music, const std::vector<NamedStart>& segment_starts) {
  return with_starts(beat_markers(music.beat_times_s, music.downbeat_times_s, music.beats_per_bar), segment_starts,
                     MarkerKind::segment);
}

double guess_metres_per_unit(const motion::Skeleton& skeleton) {
  const double height = motion::rest_height(skeleton, motion::guess_up_axis(skeleton));
  if (!(height > 0.0) || !std::isfinite(height)) return 1.0;
  constexpr double kMinHumanM = 1.2, kMaxHumanM = 2.3, kDefaultHeightM = 1.75;
  for (double unit_m : {1.0, 0.01, 0.001, 0.0254})
    if (height * unit_m >= kMinHumanM && height * unit_m <= kMaxHumanM) return unit_m;
  return kDefaultHeightM / height;
}

fs::path find_scene_script() {
  std::vector<fs::path> candidates;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.push_back(exe.parent_path() / CADENCE_SCRIPT_DIR_FROM_BINDIR / "cadence_scene.py");
  candidates.push_back(fs::path(CADENCE_SOURCE_SCRIPT_DIR) / "cadence_scene.py");
  for (const fs::path& p : candidates)
    if (fs::is_regular_file(p, ec)) return p.lexically_normal();
  std::string looked;
  for (const fs::path& p : candidates) looked.append(1, ' ').append(p.lexically_normal().string());
  throw IoError("the Blender scene script cadence_scene.py is missing (looked at" + looked + ")");
}

fs::path find_blender(const std::string& option_value, const std::string& command) {
  if (!option_value.empty()) {
    if (!is_executable_file(option_value))
      throw IoError(command + ": --blender " + option_value + ": not an executable file");
    return option_value;
  }
  if (const char* path = std::getenv("PATH")) {
    std::istringstream dirs(path);
    for (std::string dir; std::getline(dirs, dir, ':');) {
      const fs::path candidate = fs::path(dir.empty() ? "." : dir) / "blender";
      if (is_executable_file(candidate)) return candidate;
    }
  }
  throw IoError(command + ": no `blender` on PATH: install Blender 3.0 or newer (Debian: apt-get install blender) "
                "or name it with --blender PATH");
}

void check_blend_scene_setup(const fs::path& output, const BlendSceneOptions& options) {
  const std::string& cmd = options.command;
  std::string ext = output.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext != ".blend") throw ParameterError(cmd + ": " + output.string() + ": the scene's file name must end in .blend");
  if (options.metres_per_file_unit < 0.0 || !std::isfinite(options.metres_per_file_unit))
    throw ParameterError(cmd + ": --scale=" + std::to_string(options.metres_per_file_unit) + " must be > 0 (0 = guess)");
  find_blender(options.blender, cmd);
  find_scene_script();
}

std::string write_blend_scene(const fs::path& output, const motion::Motion& motion, const fs::path& motion_path,
                       const fs::path& music_path, const std::vector<BeatMarker>& markers,
                       const BlendSceneOptions& options) {
  const std::string& cmd = options.command;
  check_blend_scene_setup(output, options);
  refuse_same_file(output, motion_path);
  refuse_same_file(output, music_path);
  const fs::path blender = find_blender(options.blender, cmd);
  const fs::path script = find_scene_script();
  const double scale =
      options.metres_per_file_unit > 0.0 ? options.metres_per_file_unit : guess_metres_per_unit(motion.skeleton);

  const fs::path dir = output.has_parent_path() ? output.parent_path() : fs::path(".");
  TemporaryFiles temporary;
  const fs::path blend_tmp = dir / temporary_name(output, ".blend");
  const fs::path description = dir / temporary_name(output, ".scene.json");
  temporary.paths = {blend_tmp, description, fs::path(blend_tmp.string() + "@")};
  const std::string text =
      scene_description(blend_tmp, motion, motion_path, music_path, markers, scale).dump(1) + "\n";
  write_file_atomically(description, [&](std::ostream& out) { out << text; });

  const ProcessResult run = run_process({blender.string(), "-b", "--factory-startup", "--python-exit-code", "3",
                                         "--python", script.string(), "--", description.string()});
  const std::vector<std::string> failures = lines_starting(run.output, kFailedPrefix);
  const std::string who = "Blender (" + blender.string() + ", --blender)";
  if (!failures.empty()) throw IoError(cmd + ": " + who + " could not build the scene: " + failures.back());
  if (run.exit_code != 0)
    throw IoError(cmd + ": " + who + " failed with exit code " + std::to_string(run.exit_code) + ":" +
                  last_lines(run.output, 12));
  const std::vector<std::string> ok = lines_starting(run.output, kOkPrefix);
  if (ok.empty() || !fs::is_regular_file(blend_tmp))
    throw IoError(cmd + ": " + who + " did not build the scene (is it Blender 3.0 or newer?):" +
                  last_lines(run.output, 12));
  std::error_code ec;
  fs::rename(blend_tmp, output, ec);
  if (ec) throw IoError(output.string() + ": cannot rename the temporary scene into place: " + ec.message());
  return ok.back();
}

}  // namespace cadence::cli
