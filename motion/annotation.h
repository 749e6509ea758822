// The motion database index: every *.bvh below a directory annotated with its motion beats
// (motion/motion_beats.h), stored as JSON. Written by `cadence annotate`, read by the synthesizer.
//
// JSON schema (schema_version 4), units in key names:
//   { "schema": "cadence-motion-index", "schema_version": 4,
//     "options": { "method": "stpca", "window_s": 0,        0: the automatic window (motion_beats.h)
//                  "points": "joints" },                    or "roles" (MotionBeatOptions::points)
//     "clips": [ { "path": "salsa/60_01.bvh",            relative to the indexed directory, '/' separators
//                  "size_bytes": 123, "mtime_ns": 1700000000000000000, "content_hash": "xxh3-64:<16 hex>",
//                  "error": null,                          or the message when the file failed (then only
//                                                          path, size_bytes, mtime_ns, content_hash are set)
//                  "joint_names": ["Hips", ...], "skeleton_signature": "fnv1a64:<16 hex>" (names + parents),
//                  "fps": 120.0, "frame_time_s": 0.008333, "frames": 343, "duration_s": 2.85,
//                  "method": "stpca", "tempo_bpm": 108.4, "beat_period_s": 0.553, "confidence": 0.98,
//                  "component": 1, "window_s": 1.02,        the ST-PCA window used (median over frames)
//                  "beat_frames": [...], "beat_times_s": [...], "coarse_beat_frames": [...],
//                  "sections": [ { "start_s", "end_s", "tempo_bpm", "confidence" } ],
//                  "energy_per_beat": [...],
//                  "contacts": {                           foot contacts (motion/contacts.h detect_contacts);
//                    "up": "Y", "metres_per_unit": 1.02,    absent when the rig's legs gave none (zero-length leg)
//                    "ground_height": 0.01,                 file units, along up
//                    "feet": [ { "ankle": "LeftFoot",       one per leg (find_legs order)
//                                "points": [hip, knee, ankle, toe_point],   forward_kinematics point indices
//                                "intervals": [[first_frame, last_frame], ...] } ] } } ],   inclusive frames
//                                                          clips sorted by path
//     "shard": { "index": 0, "count": 4, "directory": "/data/mocap" } }   only in a shard's part (ShardInfo)
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "motion/contacts.h"
#include "motion/motion_beats.h"

namespace cadence::motion {

// The index's schema version (its history: CHANGELOG.md). An index of another version is not read (the
// CLI then annotates every clip again), except version 3, the same without "contacts": it is read (its
// clips' contacts unknown) and its clips are annotated again rather than re-used.
constexpr int kIndexSchemaVersion = 4;
constexpr int kOldestReadIndexSchemaVersion = 3;

struct ClipAnnotation {
  std::string path;                      // relative to the indexed directory, '/' separators
  std::uintmax_t size_bytes = 0;
  std::int64_t mtime_ns = 0;             // last write time, ns since the filesystem clock's epoch
  std::string content_hash;              // "xxh3-64:" + 16 hex digits of the file's bytes (XXH3)
  std::string error;                     // empty on success; else the failure message (fields below unset)
  std::vector<std::string> joint_names;  // the skeleton, depth-first
  std::string skeleton_signature;        // "fnv1a64:..." of the joint names and parents
  double fps = 0.0;
  double frame_time_s = 0.0;
  int frames = 0;
  double duration_s = 0.0;
  MotionBeats beats;                     // everything but the per-frame `curve` and `frame_windows_s`
                                         // (left empty, as in the index)
  std::optional<ClipContacts> contacts;  // detect_contacts of the clip; unknown in a version 3 index or
                                         // when its legs gave none
};

// A part of an index made by one shard of a job array: the clips whose path falls in shard `index` of
// `count` (shard_of). count == 0: a whole index.
struct ShardInfo {
  int index = 0;           // 0 <= index < count
  int count = 0;
  std::string directory;   // the indexed directory, absolute, '/' separators
};

struct MotionIndex {
  int schema_version = kIndexSchemaVersion;
  BeatMethod method = BeatMethod::stpca;  // options the clips were annotated with
  double window_s = MotionBeatOptions{}.window_s;
  BeatPoints points = MotionBeatOptions{}.points;
  std::vector<ClipAnnotation> clips;      // sorted by path
  ShardInfo shard;                        // count > 0 only in a shard's part

  int failure_count() const;
  const ClipAnnotation* find(const std::string& relative_path) const;  // nullptr if absent
};

// JSON text of an index (schema above), and back. write_index streams the same text clip by clip
// (no document of the whole index in memory). index_from_json throws ParseError naming `name` and
// the field ("index.json: clips[3].tempo_bpm: expected a number") for malformed or unsupported input.
std::string index_to_json(const MotionIndex& index);
void write_index(const MotionIndex& index, std::ostream& out);

// write_index a clip at a time: add() the clips in path order, then finish() once with the index's
// options and shard (header.clips is not read).
struct IndexWriter {
  std::ostream& out;
  std::size_t clips_written = 0;
  void add(const ClipAnnotation& clip);
  void finish(const MotionIndex& header);
};

MotionIndex index_from_json(const std::string& text, const std::string& name);

// Reads / writes an index file. load_index throws IoError if it cannot be read, ParseError as above;
// save_index writes atomically (temporary file + rename) and throws IoError.
MotionIndex load_index(const std::filesystem::path& path);
void save_index(const MotionIndex& index, const std::filesystem::path& path);

// Annotates one clip already in memory (`text`, the file's bytes): beats and foot contacts; read errors
// are the caller's. Parse and beat errors are caught into ClipAnnotation::error (a ParameterError of the
// contacts leaves them unknown); path/size/mtime are left to the caller.
// Throws ParameterError only for bad options.
ClipAnnotation annotate_text(std::string_view text, const std::string& name, const MotionBeatOptions& options);

// The annotation of a clip already read and analysed (skeleton, frames, beats without the per-frame
// arrays; pass a temporary to move it in); path, size, mtime and content hash are left to the caller.
ClipAnnotation describe_clip(const Motion& motion, MotionBeats beats);

// One clip as a JSON object, with the keys of the index (e.g. for `cadence beats --json`).
std::string clip_to_json_text(const ClipAnnotation& clip);

// The content hash used by the index: "xxh3-64:" + 16 lower-case hex digits (XXH3, 64 bit, xxHash).
// An index entry with another hash simply re-annotates its clip once.
std::string content_hash(std::string_view bytes);

// Reads the whole file into `buffer` (grown when too small, never shrunk, so a loop over files
// allocates once per thread, not per clip) and returns a view of its bytes there, valid until the
// buffer's next use. Throws IoError naming the file.
std::string_view read_file_bytes(const std::filesystem::path& path, std::string& buffer);

struct AnnotateOptions {
  MotionBeatOptions beats;
  int jobs = 0;                      // worker threads; 0 = std::thread::hardware_concurrency()
  const MotionIndex* previous = nullptr;  // an earlier index of the same directory, for re-use
  int shard_index = 0;               // annotate only the files of shard shard_index of shard_count
  int shard_count = 0;               // (shard_of); 0: every file, a whole index
  // Called after each clip (done of total), from worker threads but never concurrently.
  std::function<void(int done, int total)> progress;
  // When set, each clip is handed here in path order as soon as it and every clip before it are done
  // (from worker threads, never concurrently; must not throw), and the result's index.clips stays
  // empty: memory then holds a bounded window of clips, not the whole index (IndexWriter::add fits).
  std::function<void(const ClipAnnotation& clip)> on_clip;
};

struct AnnotateResult {
  MotionIndex index;
  int reused = 0;     // clips taken from `previous`
  int annotated = 0;  // clips read and analysed
  int failed = 0;     // clips whose annotation holds an error
};

// Annotates every *.bvh (case-insensitive extension) below `directory`, in parallel. A clip in
// `previous` (of this schema version) with the same path, size and mtime (and the same method, window and points) is re-used without
// reading the file; one whose bytes hash the same is re-used after reading. A file that fails keeps its
// error in the index; the others are still annotated. Files are handed to the threads largest first,
// so the threads finish together (in path order with on_clip). With shard_count > 0 only the shard's
// files are annotated and the index records the shard (a part for merge_index_parts). Throws IoError if `directory` is not a readable directory, ParameterError for bad options (including
// a shard outside 0 <= shard_index < shard_count).
AnnotateResult annotate_directory(const std::filesystem::path& directory, const AnnotateOptions& options = {});

// Process-wide allocator setting for a program that annotates many files: the C library keeps freed
// memory for re-use (up to 32 MB blocks through its heap, no trimming below 256 MB) instead of handing
// each clip's working arrays (0.1-1 MB per array) back to the kernel and faulting them in again,
// zero-filled, for the next clip. The heap then stays at the largest clip's working set per thread
// (independent of the number of files). glibc only (mallopt); a no-op elsewhere. Call once before
// starting threads; `cadence annotate` and bench_annotate do.
void retain_freed_memory();

// The shard (0 .. shard_count - 1) a clip belongs to: XXH3-64 of its relative path ('/' separators)
// modulo shard_count. It depends on the path alone, so adding or removing files moves no other file
// to another shard.
int shard_of(const std::string& relative_path, int shard_count);

// Joins the parts of a job array (every shard 0 .. N - 1 of one directory, annotated with the same
// options, each loaded from names[i]) into the whole index, equal to the one a single run writes.
// Throws Error naming the part when a part is not a shard part, or its schema version, options,
// directory or shard count differ from the first part's, when two parts are the same shard or a shard
// is missing, or when a clip is in a part of another shard or in two parts; Error "merge: no parts
// given" for none. Requires names.size() == parts.size().
MotionIndex merge_index_parts(const std::vector<MotionIndex>& parts, const std::vector<std::string>& names);

}  // namespace cadence::motion
