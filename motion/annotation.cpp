// The motion database index (motion/annotation.h): JSON with nlohmann-json, parallel annotation.
#include "motion/annotation.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <sstream>
#include <system_error>
#include <thread>

#include <nlohmann/json.hpp>
// Header-only use (everything inline): nothing to link, for us or for consumers of the installed library.
#define XXH_INLINE_ALL
#include <xxhash.h>

#include "core/atomic_file.h"
#include "core/error.h"
#include "motion/bvh.h"

namespace cadence::motion {
namespace {

using nlohmann::json;

constexpr const char* kSchemaName = "cadence-motion-index";

// FNV-1a, 64 bit: a fast non-cryptographic content fingerprint (change detection, not security).
std::uint64_t fnv1a64(const char* data, std::size_t size, std::uint64_t hash = 1469598103934665603ull) {
  for (std::size_t i = 0; i < size; ++i) {
    hash ^= static_cast<unsigned char>(data[i]);
    hash *= 1099511628211ull;
  }
  return hash;
}

std::string hash_string(const char* algorithm, std::uint64_t hash) {
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, "%s:%016llx", algorithm, static_cast<unsigned long long>(hash));
  return buffer;
}

std::string skeleton_signature(const Skeleton& skeleton) {
  std::uint64_t hash = 1469598103934665603ull;
  for (int j = 0; j < skeleton.joint_count(); ++j) {
    const std::string& name = skeleton.names[static_cast<std::size_t>(j)];
    hash = fnv1a64(name.data(), name.size() + 1 /* the terminating NUL separates names */, hash);
    const std::string parent = std::to_string(skeleton.parents[static_cast<std::size_t>(j)]);
    hash = fnv1a64(parent.data(), parent.size() + 1, hash);
  }
  return hash_string("fnv1a64", hash);
}

json clip_to_json(const ClipAnnotation& c) {
  json j;
  j["path"] = c.path;
  j["size_bytes"] = c.size_bytes;
  j["mtime_ns"] = c.mtime_ns;
  j["content_hash"] = c.content_hash;
  if (!c.error.empty()) {
    j["error"] = c.error;
    return j;
  }
  j["error"] = nullptr;
  j["joint_names"] = c.joint_names;
  j["skeleton_signature"] = c.skeleton_signature;
  j["fps"] = c.fps;
  j["frame_time_s"] = c.frame_time_s;
  j["frames"] = c.frames;
  j["duration_s"] = c.duration_s;
  const MotionBeats& b = c.beats;
  j["method"] = beat_method_name(b.method);
  j["tempo_bpm"] = b.tempo_bpm;
  j["beat_period_s"] = b.beat_period_s;
  j["confidence"] = b.confidence;
  j["component"] = b.component;
  j["window_s"] = b.window_s;
  j["beat_frames"] = b.beat_frames;
  j["beat_times_s"] = b.beat_times_s;
  j["coarse_beat_frames"] = b.coarse_beat_frames;
  json sections = json::array();
  for (const TempoSection& s : b.sections)
    sections.push_back({{"start_s", s.start_s}, {"end_s", s.end_s}, {"tempo_bpm", s.tempo_bpm},
                        {"confidence", s.confidence}});
  j["sections"] = std::move(sections);
  j["energy_per_beat"] = b.energy_per_beat;
  return j;
}

// Field access that names the place of a bad value.
struct Reader {
  const std::string& name;
  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw ParseError(name, 0, where + ": " + what);
  }
  const json& field(const json& object, const char* key, const std::string& where) const {
    if (!object.is_object()) fail(where, "expected an object");
    const auto it = object.find(key);
    if (it == object.end()) fail(where + "." + key, "missing");
    return *it;
  }
  double number(const json& object, const char* key, const std::string& where) const {
    const json& v = field(object, key, where);
    if (!v.is_number()) fail(where + "." + key, "expected a number");
    return v.get<double>();
  }
  std::int64_t integer(const json& object, const char* key, const std::string& where) const {
    const json& v = field(object, key, where);
    if (!v.is_number_integer()) fail(where + "." + key, "expected an integer");
    return v.get<std::int64_t>();
  }
  std::string string(const json& object, const char* key, const std::string& where) const {
    const json& v = field(object, key, where);
    if (!v.is_string()) fail(where + "." + key, "expected a string");
    return v.get<std::string>();
  }
  template <class T>
  std::vector<T> array(const json& object, const char* key, const std::string& where) const {
    const json& v = field(object, key, where);
    if (!v.is_array()) fail(where + "." + key, "expected an array");
    std::vector<T> out;
    out.reserve(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      const json& e = v[i];
      const std::string at = where + "." + key + "[" + std::to_string(i) + "]";
      if constexpr (std::is_same_v<T, std::string>) {
        if (!e.is_string()) fail(at, "expected a string");
      } else if constexpr (std::is_integral_v<T>) {
        if (!e.is_number_integer()) fail(at, "expected an integer");
      } else {
        if (!e.is_number()) fail(at, "expected a number");
      }
      out.push_back(e.get<T>());
    }
    return out;
  }
};

ClipAnnotation clip_from_json(const json& j, const Reader& r, const std::string& where) {
  ClipAnnotation c;
  c.path = r.string(j, "path", where);
  c.size_bytes = static_cast<std::uintmax_t>(r.integer(j, "size_bytes", where));
  c.mtime_ns = r.integer(j, "mtime_ns", where);
  c.content_hash = r.string(j, "content_hash", where);
  const json& error = r.field(j, "error", where);
  if (!error.is_null()) {
    if (!error.is_string()) r.fail(where + ".error", "expected null or a string");
    c.error = error.get<std::string>();
    return c;
  }
  c.joint_names = r.array<std::string>(j, "joint_names", where);
  c.skeleton_signature = r.string(j, "skeleton_signature", where);
  c.fps = r.number(j, "fps", where);
  c.frame_time_s = r.number(j, "frame_time_s", where);
  c.frames = static_cast<int>(r.integer(j, "frames", where));
  c.duration_s = r.number(j, "duration_s", where);
  MotionBeats& b = c.beats;
  const std::string method = r.string(j, "method", where);
  if (!parse_beat_method(method, b.method)) r.fail(where + ".method", "unknown method \"" + method + "\"");
  b.tempo_bpm = r.number(j, "tempo_bpm", where);
  b.beat_period_s = r.number(j, "beat_period_s", where);
  b.confidence = r.number(j, "confidence", where);
  b.component = static_cast<int>(r.integer(j, "component", where));
  b.window_s = r.number(j, "window_s", where);
  b.beat_frames = r.array<int>(j, "beat_frames", where);
  b.beat_times_s = r.array<double>(j, "beat_times_s", where);
  b.coarse_beat_frames = r.array<int>(j, "coarse_beat_frames", where);
  if (b.beat_times_s.size() != b.beat_frames.size())
    r.fail(where + ".beat_times_s", "expected as many values as beat_frames");
  for (int f : b.beat_frames)
    if (f < 0 || f >= c.frames) r.fail(where + ".beat_frames", "frame " + std::to_string(f) + " outside the clip");
  const json& sections = r.field(j, "sections", where);
  if (!sections.is_array()) r.fail(where + ".sections", "expected an array");
  for (std::size_t i = 0; i < sections.size(); ++i) {
    const std::string at = where + ".sections[" + std::to_string(i) + "]";
    b.sections.push_back({r.number(sections[i], "start_s", at), r.number(sections[i], "end_s", at),
                          r.number(sections[i], "tempo_bpm", at), r.number(sections[i], "confidence", at)});
  }
  b.energy_per_beat = r.array<double>(j, "energy_per_beat", where);
  return c;
}

std::int64_t mtime_ns_of(const std::filesystem::path& path) {
  std::error_code ec;
  const auto time = std::filesystem::last_write_time(path, ec);
  if (ec) throw IoError(path.string() + ": cannot read the modification time: " + ec.message());
  return std::chrono::duration_cast<std::chrono::nanoseconds>(time.time_since_epoch()).count();
}

std::string read_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw IoError(path.string() + ": cannot open for reading");
  const std::streamoff size = in.tellg();
  if (size < 0) throw IoError(path.string() + ": cannot read its size");
  std::string bytes(static_cast<std::size_t>(size), '\0');
  in.seekg(0);
  if (!in.read(bytes.data(), size)) throw IoError(path.string() + ": read failed");
  return bytes;
}

bool is_bvh(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
  return ext == ".bvh";
}

}  // namespace

int MotionIndex::failure_count() const {
  return static_cast<int>(std::count_if(clips.begin(), clips.end(), [](const ClipAnnotation& c) { return !c.error.empty(); }));
}

const ClipAnnotation* MotionIndex::find(const std::string& relative_path) const {
  const auto it = std::lower_bound(clips.begin(), clips.end(), relative_path,
                                   [](const ClipAnnotation& c, const std::string& p) { return c.path < p; });
  if (it != clips.end() && it->path == relative_path) return &*it;
  for (const ClipAnnotation& c : clips)  // an index edited by hand may be unsorted
    if (c.path == relative_path) return &c;
  return nullptr;
}

ClipAnnotation describe_clip(const Motion& motion, const MotionBeats& beats) {
  ClipAnnotation clip;
  clip.joint_names = motion.skeleton.names;
  clip.skeleton_signature = skeleton_signature(motion.skeleton);
  clip.fps = motion.fps();
  clip.frame_time_s = motion.frame_time_s;
  clip.frames = motion.frame_count();
  clip.duration_s = motion.duration_s();
  clip.beats = beats;
  clip.beats.curve.resize(0);
  return clip;
}

std::string clip_to_json_text(const ClipAnnotation& clip) { return clip_to_json(clip).dump(1) + "\n"; }

// XXH3 (64 bit) from the xxHash library: ~10x the speed of a byte-wise FNV-1a loop, which took about a
// quarter of annotate_directory's CPU time on a database of new clips.
std::string content_hash(const std::string& bytes) { return hash_string("xxh3-64", XXH3_64bits(bytes.data(), bytes.size())); }

std::string index_to_json(const MotionIndex& index) {
  json j;
  j["schema"] = kSchemaName;
  j["schema_version"] = index.schema_version;
  j["options"] = {{"method", beat_method_name(index.method)}, {"window_s", index.window_s}};
  json clips = json::array();
  for (const ClipAnnotation& c : index.clips) clips.push_back(clip_to_json(c));
  j["clips"] = std::move(clips);
  return j.dump(1) + "\n";
}

MotionIndex index_from_json(const std::string& text, const std::string& name) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw ParseError(name, 0, std::string("not valid JSON: ") + e.what());
  }
  const Reader r{name};
  MotionIndex index;
  if (r.string(j, "schema", "index") != kSchemaName)
    r.fail("index.schema", std::string("expected \"") + kSchemaName + "\"");
  index.schema_version = static_cast<int>(r.integer(j, "schema_version", "index"));
  if (index.schema_version != kIndexSchemaVersion)
    r.fail("index.schema_version", "unsupported version " + std::to_string(index.schema_version) +
                                       " (this build reads " + std::to_string(kIndexSchemaVersion) + ")");
  const json& options = r.field(j, "options", "index");
  const std::string method = r.string(options, "method", "index.options");
  if (!parse_beat_method(method, index.method)) r.fail("index.options.method", "unknown method \"" + method + "\"");
  index.window_s = r.number(options, "window_s", "index.options");
  const json& clips = r.field(j, "clips", "index");
  if (!clips.is_array()) r.fail("index.clips", "expected an array");
  for (std::size_t i = 0; i < clips.size(); ++i)
    index.clips.push_back(clip_from_json(clips[i], r, "clips[" + std::to_string(i) + "]"));
  return index;
}

MotionIndex load_index(const std::filesystem::path& path) {
  return index_from_json(read_bytes(path), path.string());
}

void save_index(const MotionIndex& index, const std::filesystem::path& path) {
  const std::string text = index_to_json(index);
  write_file_atomically(path, [&](std::ostream& out) { out << text; });
}

ClipAnnotation annotate_text(const std::string& text, const std::string& name, const MotionBeatOptions& options) {
  check_motion_beat_options(options);  // bad options are the caller's error, not the clip's
  ClipAnnotation clip;
  clip.content_hash = content_hash(text);
  try {
    const Motion motion = parse_bvh(text, name);
    clip = describe_clip(motion, detect_motion_beats(motion, options));
    clip.content_hash = content_hash(text);
  } catch (const Error& e) {  // also ParameterError from the clip's data (e.g. FK overflowing to Inf)
    clip = ClipAnnotation{};
    clip.content_hash = content_hash(text);
    clip.error = e.what();
  }
  return clip;
}

AnnotateResult annotate_directory(const std::filesystem::path& directory, const AnnotateOptions& options) {
  namespace fs = std::filesystem;
  check_motion_beat_options(options.beats);  // once, before any thread starts
  std::error_code ec;
  if (!fs::is_directory(directory, ec)) throw IoError(directory.string() + ": not a directory");

  std::vector<fs::path> files;
  fs::recursive_directory_iterator it(directory, ec), end;
  if (ec) throw IoError(directory.string() + ": cannot list: " + ec.message());
  for (; it != end; it.increment(ec)) {
    if (ec) throw IoError(directory.string() + ": cannot list: " + ec.message());
    if (it->is_regular_file(ec) && is_bvh(it->path())) files.push_back(it->path());
  }
  std::vector<std::string> relative(files.size());
  for (std::size_t i = 0; i < files.size(); ++i) relative[i] = files[i].lexically_relative(directory).generic_string();
  std::vector<std::size_t> order(files.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return relative[a] < relative[b]; });

  const MotionIndex* previous = options.previous;
  const bool same_options = previous && previous->method == options.beats.method &&
                            previous->window_s == options.beats.window_s;
  const int total = static_cast<int>(files.size());
  std::vector<ClipAnnotation> clips(files.size());
  std::vector<char> reused(files.size(), 0);
  std::atomic<std::size_t> next{0};
  std::mutex progress_mutex;
  int done = 0;

  auto work = [&]() {
    for (std::size_t k = next++; k < order.size(); k = next++) {
      const std::size_t i = order[k];
      ClipAnnotation clip;
      const ClipAnnotation* old = same_options ? previous->find(relative[i]) : nullptr;
      if (old && !old->error.empty()) old = nullptr;  // a failed file is always retried
      try {
        const std::uintmax_t size = fs::file_size(files[i]);
        const std::int64_t mtime = mtime_ns_of(files[i]);
        if (old && old->size_bytes == size && old->mtime_ns == mtime) {
          clip = *old;
          reused[k] = 1;
        } else {
          const std::string bytes = read_bytes(files[i]);
          if (old && old->size_bytes == bytes.size() && old->content_hash == content_hash(bytes)) {
            clip = *old;
            reused[k] = 1;
          } else {
            clip = annotate_text(bytes, files[i].string(), options.beats);
          }
          clip.size_bytes = bytes.size();
        }
        clip.mtime_ns = mtime;
      } catch (const fs::filesystem_error& e) {
        clip.error = e.what();
      } catch (const std::exception& e) {  // IoError, or out of memory on a huge clip
        clip.error = e.what();
      }
      clip.path = relative[i];
      clips[k] = std::move(clip);
      if (options.progress) {
        const std::lock_guard<std::mutex> lock(progress_mutex);
        options.progress(++done, total);
      }
    }
  };
  int jobs = options.jobs > 0 ? options.jobs : static_cast<int>(std::thread::hardware_concurrency());
  jobs = std::clamp(jobs, 1, std::max(1, total));
  std::vector<std::thread> threads;
  for (int t = 1; t < jobs; ++t) threads.emplace_back(work);
  work();
  for (std::thread& t : threads) t.join();

  AnnotateResult result;
  result.index.method = options.beats.method;
  result.index.window_s = options.beats.window_s;
  result.index.clips = std::move(clips);
  for (std::size_t k = 0; k < result.index.clips.size(); ++k) {
    if (!result.index.clips[k].error.empty()) ++result.failed;
    else if (reused[k]) ++result.reused;
    else ++result.annotated;
  }
  return result;
}

}  // namespace cadence::motion
