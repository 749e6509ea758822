// The motion database index: every *.bvh below a directory annotated with its motion beats
// (motion/motion_beats.h), stored as JSON. Written by `cadence annotate`, read by the synthesizer.
//
// JSON schema (schema_version 2), units in key names:
//   { "schema": "cadence-motion-index", "schema_version": 2,
//     "options": { "method": "stpca", "window_s": 0 },      0: the automatic window (motion_beats.h)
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
//                  "energy_per_beat": [...] } ] }             clips sorted by path
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "motion/motion_beats.h"

namespace cadence::motion {

// The index's schema version (its history: CHANGELOG.md). An index of another version is not read (the CLI then annotates every clip again).
constexpr int kIndexSchemaVersion = 2;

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
  MotionBeats beats;                     // everything but `curve` (left empty in the index)
};

struct MotionIndex {
  int schema_version = kIndexSchemaVersion;
  BeatMethod method = BeatMethod::stpca;  // options the clips were annotated with
  double window_s = MotionBeatOptions{}.window_s;
  std::vector<ClipAnnotation> clips;      // sorted by path

  int failure_count() const;
  const ClipAnnotation* find(const std::string& relative_path) const;  // nullptr if absent
};

// JSON text of an index (schema above), and back. index_from_json throws ParseError naming `name` and
// the field ("index.json: clips[3].tempo_bpm: expected a number") for malformed or unsupported input.
std::string index_to_json(const MotionIndex& index);
MotionIndex index_from_json(const std::string& text, const std::string& name);

// Reads / writes an index file. load_index throws IoError if it cannot be read, ParseError as above;
// save_index writes atomically (temporary file + rename) and throws IoError.
MotionIndex load_index(const std::filesystem::path& path);
void save_index(const MotionIndex& index, const std::filesystem::path& path);

// Annotates one clip already in memory (`text`, the file's bytes); read errors are the caller's.
// Parse and beat errors are caught into ClipAnnotation::error; path/size/mtime are left to the caller.
// Throws ParameterError only for bad options.
ClipAnnotation annotate_text(const std::string& text, const std::string& name, const MotionBeatOptions& options);

// The annotation of a clip already read and analysed (skeleton, frames, beats without the curve);
// path, size, mtime and content hash are left to the caller.
ClipAnnotation describe_clip(const Motion& motion, const MotionBeats& beats);

// One clip as a JSON object, with the keys of the index (e.g. for `cadence beats --json`).
std::string clip_to_json_text(const ClipAnnotation& clip);

// The content hash used by the index: "xxh3-64:" + 16 lower-case hex digits (XXH3, 64 bit, xxHash).
// An index entry with another hash simply re-annotates its clip once.
std::string content_hash(const std::string& bytes);

struct AnnotateOptions {
  MotionBeatOptions beats;
  int jobs = 0;                      // worker threads; 0 = std::thread::hardware_concurrency()
  const MotionIndex* previous = nullptr;  // an earlier index of the same directory, for re-use
  // Called after each clip (done of total), from worker threads but never concurrently.
  std::function<void(int done, int total)> progress;
};

struct AnnotateResult {
  MotionIndex index;
  int reused = 0;     // clips taken from `previous`
  int annotated = 0;  // clips read and analysed
  int failed = 0;     // clips whose annotation holds an error
};

// Annotates every *.bvh (case-insensitive extension) below `directory`, in parallel. A clip in
// `previous` with the same path, size and mtime (and the same method and window) is re-used without
// reading the file; one whose bytes hash the same is re-used after reading. A file that fails keeps its
// error in the index; the others are still annotated. Memory is bounded by `jobs` clips at a time.
// Throws IoError if `directory` is not a readable directory, ParameterError for bad options.
AnnotateResult annotate_directory(const std::filesystem::path& directory, const AnnotateOptions& options = {});

}  // namespace cadence::motion
