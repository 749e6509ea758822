// The motion database index (motion/annotation.h): JSON with nlohmann-json, parallel annotation.
#include "motion/annotation.h"

#include <algorithm>
#include <atomic>
#include <cassert>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>
#include <system_error>
#include <thread>

#include <fcntl.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <sys/stat.h>
#include <unistd.h>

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

json contacts_to_json(const ClipContacts& c) {
  json feet = json::array();
  for (const FootContacts& foot : c.feet) {
    json intervals = json::array();
    for (const ContactInterval& i : foot.contacts) intervals.push_back({i.first_frame, i.last_frame});
    const LegChain& leg = foot.leg;
    feet.push_back({{"ankle", leg.name}, {"points", {leg.hip, leg.knee, leg.ankle, leg.toe_point}}, {"intervals", std::move(intervals)}});
  }
  return {{"up", axis_name(c.up)}, {"metres_per_unit", c.metres_per_unit}, {"ground_height", c.ground_height},
          {"feet", std::move(feet)}};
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
  if (c.contacts) j["contacts"] = contacts_to_json(*c.contacts);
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

ClipContacts contacts_from_json(const json& j, const Reader& r, const std::string& where, const ClipAnnotation& clip) {
  ClipContacts c;
  const std::string up = r.string(j, "up", where);
  if (up != "X" && up != "Y" && up != "Z") r.fail(where + ".up", "expected \"X\", \"Y\" or \"Z\"");
  c.up = static_cast<Axis>(up[0] - 'X');
  c.metres_per_unit = r.number(j, "metres_per_unit", where);
  c.ground_height = r.number(j, "ground_height", where);
  c.frame_count = clip.frames;
  const json& feet = r.field(j, "feet", where);
  if (!feet.is_array()) r.fail(where + ".feet", "expected an array");
  for (std::size_t k = 0; k < feet.size(); ++k) {
    const std::string at = where + ".feet[" + std::to_string(k) + "]";
    FootContacts foot;
    foot.leg.name = r.string(feet[k], "ankle", at);
    const std::vector<int> points = r.array<int>(feet[k], "points", at);
    if (points.size() != 4) r.fail(at + ".points", "expected [hip, knee, ankle, toe_point]");
    for (std::size_t p = 0; p < 3; ++p)
      if (points[p] < 0 || points[p] >= static_cast<int>(clip.joint_names.size()))
        r.fail(at + ".points", "joint " + std::to_string(points[p]) + " outside the skeleton");
    if (points[3] < 0) r.fail(at + ".points", "toe point " + std::to_string(points[3]) + " is negative");
    foot.leg.hip = points[0];
    foot.leg.knee = points[1];
    foot.leg.ankle = points[2];
    foot.leg.toe_point = points[3];
    const json& intervals = r.field(feet[k], "intervals", at);
    if (!intervals.is_array()) r.fail(at + ".intervals", "expected an array");
    for (std::size_t i = 0; i < intervals.size(); ++i) {
      const json& v = intervals[i];
      const std::string vi = at + ".intervals[" + std::to_string(i) + "]";
      if (!v.is_array() || v.size() != 2 || !v[0].is_number_integer() || !v[1].is_number_integer())
        r.fail(vi, "expected [first_frame, last_frame]");
      const ContactInterval interval{v[0].get<int>(), v[1].get<int>()};
      const int previous_last = foot.contacts.empty() ? -1 : foot.contacts.back().last_frame;
      if (interval.first_frame <= previous_last || interval.last_frame < interval.first_frame || interval.last_frame >= clip.frames)
        r.fail(vi, "expected increasing, disjoint frames within the clip's " + std::to_string(clip.frames));
      foot.contacts.push_back(interval);
    }
    c.feet.push_back(std::move(foot));
  }
  return c;
}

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
  if (const auto it = j.find("contacts"); it != j.end()) c.contacts = contacts_from_json(*it, r, where + ".contacts", c);
  return c;
}

std::int64_t mtime_ns_of(const std::filesystem::path& path) {
  std::error_code ec;
  const auto time = std::filesystem::last_write_time(path, ec);
  if (ec) throw IoError(path.string() + ": cannot read the modification time: " + ec.message());
  return std::chrono::duration_cast<std::chrono::nanoseconds>(time.time_since_epoch()).count();
}

std::string read_bytes(const std::filesystem::path& path) {
  std::string bytes;
  bytes.resize(read_file_bytes(path, bytes).size());
  return bytes;
}

bool is_bvh(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
  return ext == ".bvh";
}

}  // namespace

std::string_view read_file_bytes(const std::filesystem::path& path, std::string& buffer) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw IoError(path.string() + ": cannot open for reading: " + std::strerror(errno));
  struct stat info {};
  if (::fstat(fd, &info) != 0 || info.st_size < 0) {
    const int error = errno;
    ::close(fd);
    throw IoError(path.string() + ": cannot read its size: " + std::strerror(error));
  }
  // The buffer only grows (std::string zero-fills what it grows by), so a loop over files fills it
  // once, not once per file. Read until the end: the file may have grown since fstat.
  const auto expected = static_cast<std::size_t>(info.st_size);
  if (buffer.size() < expected + 1) buffer.resize(expected + 1);
  std::size_t done = 0;
  while (true) {
    if (done == buffer.size()) buffer.resize(2 * buffer.size());
    const ssize_t got = ::read(fd, buffer.data() + done, buffer.size() - done);
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) {
      const int error = errno;
      ::close(fd);
      throw IoError(path.string() + ": read failed: " + std::strerror(error));
    }
    if (got == 0) break;
    done += static_cast<std::size_t>(got);
  }
  ::close(fd);
  return std::string_view(buffer.data(), done);
}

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

ClipAnnotation describe_clip(const Motion& motion, MotionBeats beats) {
  ClipAnnotation clip;
  clip.joint_names = motion.skeleton.names;
  clip.skeleton_signature = skeleton_signature(motion.skeleton);
  clip.fps = motion.fps();
  clip.frame_time_s = motion.frame_time_s;
  clip.frames = motion.frame_count();
  clip.duration_s = motion.duration_s();
  clip.beats = std::move(beats);
  // Per-frame arrays the index does not store: an in-memory index then holds per clip what its JSON
  // holds, not a value per frame.
  clip.beats.curve.resize(0);
  clip.beats.frame_windows_s.resize(0);
  return clip;
}

std::string clip_to_json_text(const ClipAnnotation& clip) { return clip_to_json(clip).dump(1) + "\n"; }

// XXH3 (64 bit) from the xxHash library: ~10x the speed of a byte-wise FNV-1a loop, which took about a
// quarter of annotate_directory's CPU time on a database of new clips.
std::string content_hash(std::string_view bytes) { return hash_string("xxh3-64", XXH3_64bits(bytes.data(), bytes.size())); }

namespace {

// Every key of the index but "clips", which sorts first (nlohmann's objects keep their keys sorted).
json index_header(const MotionIndex& index) {
  json j;
  j["schema"] = kSchemaName;
  j["schema_version"] = index.schema_version;
  j["options"] = {{"method", beat_method_name(index.method)}, {"window_s", index.window_s}, {"points", beat_points_name(index.points)}};
  if (index.shard.count > 0)
    j["shard"] = {{"index", index.shard.index}, {"count", index.shard.count}, {"directory", index.shard.directory}};
  return j;
}

}  // namespace

// The text of json::dump(1) of the whole document, written a clip at a time: each clip's own dump(1),
// indented two more spaces (strings hold no raw newline, so every '\n' starts a line).
void IndexWriter::add(const ClipAnnotation& clip) {
  const std::string text = clip_to_json(clip).dump(1);
  out << (clips_written == 0 ? "{\n \"clips\": [\n  " : ",\n  ");
  std::size_t start = 0;
  for (std::size_t nl = text.find('\n'); nl != std::string::npos; nl = text.find('\n', start)) {
    out.write(text.data() + start, static_cast<std::streamsize>(nl + 1 - start));
    out << "  ";
    start = nl + 1;
  }
  out.write(text.data() + start, static_cast<std::streamsize>(text.size() - start));
  ++clips_written;
}

void IndexWriter::finish(const MotionIndex& header) {
  out << (clips_written == 0 ? "{\n \"clips\": []" : "\n ]");
  const std::string rest = index_header(header).dump(1);  // "{\n \"options\": ...}"
  out << ",\n" << std::string_view(rest).substr(2) << "\n";
}

void write_index(const MotionIndex& index, std::ostream& out) {
  IndexWriter writer{out};
  for (const ClipAnnotation& clip : index.clips) writer.add(clip);
  writer.finish(index);
}

std::string index_to_json(const MotionIndex& index) {
  std::ostringstream out;
  write_index(index, out);
  return std::move(out).str();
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
  if (index.schema_version < kOldestReadIndexSchemaVersion || index.schema_version > kIndexSchemaVersion)
    r.fail("index.schema_version", "unsupported version " + std::to_string(index.schema_version) + " (this build reads " +
                                       std::to_string(kOldestReadIndexSchemaVersion) + "-" + std::to_string(kIndexSchemaVersion) + ")");
  const json& options = r.field(j, "options", "index");
  const std::string method = r.string(options, "method", "index.options");
  if (!parse_beat_method(method, index.method)) r.fail("index.options.method", "unknown method \"" + method + "\"");
  index.window_s = r.number(options, "window_s", "index.options");
  const std::string points = r.string(options, "points", "index.options");
  if (!parse_beat_points(points, index.points)) r.fail("index.options.points", "unknown points \"" + points + "\"");
  if (const auto it = j.find("shard"); it != j.end()) {
    index.shard.index = static_cast<int>(r.integer(*it, "index", "index.shard"));
    index.shard.count = static_cast<int>(r.integer(*it, "count", "index.shard"));
    index.shard.directory = r.string(*it, "directory", "index.shard");
    if (index.shard.count < 1 || index.shard.index < 0 || index.shard.index >= index.shard.count)
      r.fail("index.shard", "expected 0 <= index < count, found " + std::to_string(index.shard.index) + "/" +
                                std::to_string(index.shard.count));
  }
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
  write_file_atomically(path, [&](std::ostream& out) { write_index(index, out); });
}

ClipAnnotation annotate_text(std::string_view text, const std::string& name, const MotionBeatOptions& options) {
  check_motion_beat_options(options);  // bad options are the caller's error, not the clip's
  std::string hash = content_hash(text);
  ClipAnnotation clip;
  try {
    const Motion motion = parse_bvh(text, name);
    clip = describe_clip(motion, detect_motion_beats(motion, options));
    try {
      clip.contacts = detect_contacts(motion);
    } catch (const ParameterError&) {  // a leg of zero length: no scale, contacts unknown
    }
  } catch (const Error& e) {  // also ParameterError from the clip's data (e.g. FK overflowing to Inf)
    clip = ClipAnnotation{};
    clip.error = e.what();
  }
  clip.content_hash = std::move(hash);
  return clip;
}

void retain_freed_memory() {
#if defined(__GLIBC__)
  // glibc's largest mmap threshold on 64-bit (DEFAULT_MMAP_THRESHOLD_MAX); setting it also stops the
  // dynamic threshold, and the trim threshold bounds what the heap keeps unused.
  mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 256 * 1024 * 1024);
#endif
}

int shard_of(const std::string& relative_path, int shard_count) {
  assert(shard_count > 0);
  return static_cast<int>(XXH3_64bits(relative_path.data(), relative_path.size()) %
                          static_cast<std::uint64_t>(shard_count));
}

AnnotateResult annotate_directory(const std::filesystem::path& directory, const AnnotateOptions& options) {
  namespace fs = std::filesystem;
  check_motion_beat_options(options.beats);  // once, before any thread starts
  const bool sharded = options.shard_count > 0;
  if (options.shard_count < 0 || (sharded && (options.shard_index < 0 || options.shard_index >= options.shard_count)))
    throw ParameterError("annotate: shard " + std::to_string(options.shard_index) + "/" +
                         std::to_string(options.shard_count) + " must satisfy 0 <= I < N");
  std::error_code ec;
  if (!fs::is_directory(directory, ec)) throw IoError(directory.string() + ": not a directory");

  struct File {
    fs::path path;
    std::string relative;
    std::uintmax_t size_bytes = 0;  // at listing time: only orders the work
  };
  std::vector<File> files;
  fs::recursive_directory_iterator it(directory, ec), end;
  if (ec) throw IoError(directory.string() + ": cannot list: " + ec.message());
  for (; it != end; it.increment(ec)) {
    if (ec) throw IoError(directory.string() + ": cannot list: " + ec.message());
    if (!it->is_regular_file(ec) || !is_bvh(it->path())) continue;
    std::string relative = it->path().lexically_relative(directory).generic_string();
    if (sharded && shard_of(relative, options.shard_count) != options.shard_index) continue;
    const std::uintmax_t size = it->file_size(ec);
    files.push_back({it->path(), std::move(relative), ec ? 0 : size});
  }
  std::sort(files.begin(), files.end(), [](const File& a, const File& b) { return a.relative < b.relative; });
  const bool streaming = static_cast<bool>(options.on_clip);
  // Largest first: the last files handed out are the small ones, so no thread is left with a big one.
  // Streaming hands clips over in path order, so it takes them in path order.
  std::vector<std::size_t> queue(files.size());
  for (std::size_t k = 0; k < queue.size(); ++k) queue[k] = k;
  if (!streaming)
    std::stable_sort(queue.begin(), queue.end(),
                     [&](std::size_t a, std::size_t b) { return files[a].size_bytes > files[b].size_bytes; });

  const MotionIndex* previous = options.previous;
  const bool same_options = previous && previous->schema_version == kIndexSchemaVersion && previous->method == options.beats.method &&
                            previous->window_s == options.beats.window_s && previous->points == options.beats.points;
  // Streaming: a clip taken may run at most kWindow clips ahead of the next one to hand over, so at most
  // kWindow finished clips wait in memory whatever the number of files.
  constexpr std::size_t kWindow = 64;
  const int total = static_cast<int>(files.size());
  AnnotateResult result;
  std::vector<ClipAnnotation> clips(streaming ? kWindow : files.size());
  std::vector<char> ready(streaming ? kWindow : 0, 0);
  std::size_t handed_over = 0;
  std::atomic<std::size_t> next{0};
  std::mutex mutex;  // guards everything below `next`, result's counts, progress and on_clip
  std::condition_variable window_moved;
  int done = 0;

  auto finish = [&](std::size_t k, ClipAnnotation&& clip, bool was_reused) {
    const std::lock_guard<std::mutex> lock(mutex);
    if (!clip.error.empty()) ++result.failed;
    else if (was_reused) ++result.reused;
    else ++result.annotated;
    if (!streaming) {
      clips[k] = std::move(clip);
    } else {
      clips[k % kWindow] = std::move(clip);
      ready[k % kWindow] = 1;
      for (std::size_t slot = handed_over % kWindow; ready[slot]; slot = handed_over % kWindow) {
        options.on_clip(clips[slot]);
        clips[slot] = ClipAnnotation{};
        ready[slot] = 0;
        ++handed_over;
      }
      window_moved.notify_all();
    }
    if (options.progress) options.progress(++done, total);
  };

  auto work = [&]() {
    std::string buffer;  // one per thread, grown to the largest file
    for (std::size_t q = next++; q < queue.size(); q = next++) {
      const std::size_t k = queue[q];
      if (streaming) {
        std::unique_lock<std::mutex> lock(mutex);
        window_moved.wait(lock, [&] { return k < handed_over + kWindow; });
      }
      const File& file = files[k];
      ClipAnnotation clip;
      bool was_reused = false;
      const ClipAnnotation* old = same_options ? previous->find(file.relative) : nullptr;
      if (old && !old->error.empty()) old = nullptr;  // a failed file is always retried
      try {
        const std::uintmax_t size = fs::file_size(file.path);
        const std::int64_t mtime = mtime_ns_of(file.path);
        if (old && old->size_bytes == size && old->mtime_ns == mtime) {
          clip = *old;
          was_reused = true;
        } else {
          const std::string_view bytes = read_file_bytes(file.path, buffer);
          if (old && old->size_bytes == bytes.size() && old->content_hash == content_hash(bytes)) {
            clip = *old;
            was_reused = true;
          } else {
            clip = annotate_text(bytes, file.path.string(), options.beats);
          }
          clip.size_bytes = bytes.size();
        }
        clip.mtime_ns = mtime;
      } catch (const fs::filesystem_error& e) {
        clip.error = e.what();
      } catch (const std::exception& e) {  // IoError, or out of memory on a huge clip
        clip.error = e.what();
      }
      clip.path = file.relative;
      finish(k, std::move(clip), was_reused);
    }
  };
  int jobs = options.jobs > 0 ? options.jobs : static_cast<int>(std::thread::hardware_concurrency());
  jobs = std::clamp(jobs, 1, std::max(1, total));
  std::vector<std::thread> threads;
  for (int t = 1; t < jobs; ++t) threads.emplace_back(work);
  work();
  for (std::thread& t : threads) t.join();

  result.index.method = options.beats.method;
  result.index.window_s = options.beats.window_s;
  result.index.points = options.beats.points;
  if (sharded) {
    result.index.shard.index = options.shard_index;
    result.index.shard.count = options.shard_count;
    result.index.shard.directory = fs::weakly_canonical(fs::absolute(directory)).generic_string();
  }
  if (!streaming) result.index.clips = std::move(clips);
  return result;
}

namespace {

std::string options_text(const MotionIndex& index) {
  std::ostringstream out;
  out << "method " << beat_method_name(index.method) << ", window_s " << index.window_s << ", points "
      << beat_points_name(index.points);
  return out.str();
}

std::string shard_text(int index, int count) { return std::to_string(index) + "/" + std::to_string(count); }

}  // namespace

MotionIndex merge_index_parts(const std::vector<MotionIndex>& parts, const std::vector<std::string>& names) {
  if (parts.empty()) throw Error("merge: no parts given");
  assert(names.size() == parts.size());
  for (std::size_t p = 0; p < parts.size(); ++p)
    if (parts[p].shard.count < 1)
      throw Error(names[p] + ": not a shard part (no \"shard\" field; made by annotate --shard I/N)");
  const MotionIndex& first = parts[0];
  const int count = first.shard.count;
  std::vector<int> part_of_shard(static_cast<std::size_t>(count), -1);
  for (std::size_t p = 0; p < parts.size(); ++p) {
    const MotionIndex& part = parts[p];
    const std::string against = " differs from " + names[0] + "'s ";
    if (part.schema_version != first.schema_version)
      throw Error(names[p] + ": schema_version " + std::to_string(part.schema_version) + against +
                  std::to_string(first.schema_version));
    if (part.method != first.method || part.window_s != first.window_s || part.points != first.points)
      throw Error(names[p] + ": options (" + options_text(part) + ")" + against + "(" + options_text(first) + ")");
    if (part.shard.directory != first.shard.directory)
      throw Error(names[p] + ": directory " + part.shard.directory + against + first.shard.directory);
    if (part.shard.count != count)
      throw Error(names[p] + ": shard count " + std::to_string(part.shard.count) + against + std::to_string(count));
    int& owner = part_of_shard[static_cast<std::size_t>(part.shard.index)];
    if (owner >= 0)
      throw Error(names[p] + ": shard " + shard_text(part.shard.index, count) + " overlaps " +
                  names[static_cast<std::size_t>(owner)] + " (the same shard twice)");
    owner = static_cast<int>(p);
  }
  std::string missing;
  for (int s = 0; s < count; ++s)
    if (part_of_shard[static_cast<std::size_t>(s)] < 0) missing += (missing.empty() ? "" : ", ") + shard_text(s, count);
  if (!missing.empty()) throw Error("merge: missing shard(s) " + missing + " of " + first.shard.directory);

  MotionIndex merged;
  merged.schema_version = first.schema_version;
  merged.method = first.method;
  merged.window_s = first.window_s;
  merged.points = first.points;
  std::size_t total = 0;
  for (const MotionIndex& part : parts) total += part.clips.size();
  merged.clips.reserve(total);
  std::vector<std::size_t> source;  // part of each merged clip, for the duplicate message
  source.reserve(total);
  for (std::size_t p = 0; p < parts.size(); ++p)
    for (const ClipAnnotation& clip : parts[p].clips) {
      const int shard = shard_of(clip.path, count);
      if (shard != parts[p].shard.index)
        throw Error(names[p] + ": clip " + clip.path + " belongs to shard " + shard_text(shard, count) + ", not " +
                    shard_text(parts[p].shard.index, count));
      merged.clips.push_back(clip);
      source.push_back(p);
    }
  std::vector<std::size_t> order(merged.clips.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return merged.clips[a].path < merged.clips[b].path; });
  std::vector<ClipAnnotation> sorted;
  sorted.reserve(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    if (i > 0 && merged.clips[order[i]].path == sorted.back().path)  // order[i - 1] is moved from
      throw Error(names[source[order[i]]] + ": clip " + merged.clips[order[i]].path + " is also in " +
                  names[source[order[i - 1]]]);
    sorted.push_back(std::move(merged.clips[order[i]]));
  }
  merged.clips = std::move(sorted);
  return merged;
}

}  // namespace cadence::motion
