#include "sync/dance.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <iomanip>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/beat_metrics.h"
#include "core/error.h"
#include "core/units.h"
#include "motion/bvh.h"
#include "motion/fk.h"
#include "motion/skeleton.h"
#include "sync/alignment.h"
#include "sync/blend.h"
#include "sync/metrics.h"

namespace cadence::sync {
namespace {

// A rig, for the synthesizer, is a set of joint names (same_joint_names): its key is the sorted names,
// one per line.
std::string name_set_key(std::vector<std::string> names) {
  std::sort(names.begin(), names.end());
  std::string key;
  for (const std::string& n : names) key += n + '\n';
  return key;
}

// The default output rig: of the clips with at least 2 beats (beat_counts[i] >= 2), the first clip of the
// rig (keys[i]) whose clips hold the most beats, ties going to the rig met first; keys.size() when no
// clip qualifies. `rigs` counts the rigs among them.
struct RigChoice {
  std::size_t clip = 0;
  std::size_t beats = 0;
  int rigs = 0;
};
RigChoice rig_with_most_beats(const std::vector<std::string>& keys, const std::vector<std::size_t>& beat_counts) {
  std::map<std::string, std::size_t> beats_per_rig;
  for (std::size_t i = 0; i < keys.size(); ++i)
    if (beat_counts[i] >= 2) beats_per_rig[keys[i]] += beat_counts[i];
  RigChoice choice{keys.size(), 0, static_cast<int>(beats_per_rig.size())};
  std::set<std::string> seen;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (beat_counts[i] < 2 || !seen.insert(keys[i]).second) continue;
    if (beats_per_rig[keys[i]] > choice.beats) choice = {i, beats_per_rig[keys[i]], choice.rigs};
  }
  return choice;
}

}  // namespace

ClipDatabase select_usable_clips(std::vector<ClipInput> inputs, const motion::Skeleton* skeleton) {
  ClipDatabase db;
  std::string reference_name;
  if (skeleton != nullptr) {
    db.skeleton = *skeleton;
    reference_name = "the --skeleton file";
  } else {
    std::vector<std::string> keys;
    std::vector<std::size_t> beat_counts;
    for (const ClipInput& in : inputs) {
      keys.push_back(name_set_key(in.motion.skeleton.names));
      beat_counts.push_back(in.beat_times_s.size());
    }
    const RigChoice choice = rig_with_most_beats(keys, beat_counts);
    if (choice.clip < inputs.size()) {
      db.skeleton = inputs[choice.clip].motion.skeleton;
      reference_name = inputs[choice.clip].name;
    }
  }
  for (ClipInput& in : inputs) {
    if (in.beat_times_s.size() < 2) {
      db.warnings.push_back(in.name + ": skipped, only " + std::to_string(in.beat_times_s.size()) + " motion beats");
      continue;
    }
    if (reference_name.empty()) continue;
    std::optional<motion::Motion> retargeted = retarget_by_name(in.motion, db.skeleton);
    if (!retargeted) {
      db.warnings.push_back(in.name + ": skipped, its joint names differ from the output skeleton's (" +
                            reference_name + ")");
      continue;
    }
    BeatClip clip{std::move(in.name), repair_rotation_glitches(*retargeted), std::move(in.beat_times_s),
                  std::move(in.energy_per_beat)};
    clip.beat_confidence = in.beat_confidence;
    if (clip.energy_per_beat.size() + 1 != clip.beat_times_s.size()) clip.energy_per_beat = compute_beat_energy(clip);
    db.clips.push_back(std::move(clip));
  }
  if (db.clips.empty())
    throw Error("no usable clips: the database has no clip with at least 2 motion beats" +
                std::string(skeleton != nullptr ? " whose joint names match the --skeleton file" : ""));
  // The up axis of the animation, by vote over the usable clips (ties: the first clip's): many rigs stand
  // Y-up at rest and are turned Z-up by their root channels (the shared 22-joint refits), so the rest
  // pose's axis would turn segments about a horizontal axis and make the character climb. The body
  // height is the rest pose's extent along the rest pose's own up axis.
  std::array<int, 3> votes{};
  motion::Axis first_up = motion::Axis::Y;
  for (std::size_t c = 0; c < db.clips.size(); ++c) {
    const motion::Axis up = motion::guess_world_up_axis(db.clips[c].motion);
    if (c == 0) first_up = up;
    ++votes[static_cast<std::size_t>(up)];
  }
  db.up = first_up;
  for (int a = 0; a < 3; ++a)
    if (votes[static_cast<std::size_t>(a)] > votes[static_cast<std::size_t>(db.up)]) db.up = static_cast<motion::Axis>(a);
  db.body_height = motion::rest_height(db.skeleton, motion::guess_up_axis(db.skeleton));
  if (!(db.body_height > 0.0)) db.body_height = 1.0;
  return db;
}

std::vector<double> junction_blend_windows_s(const DancePlan& plan, const std::vector<RenderedSegment>& segments,
                                             const MusicBeats& music, const DanceOptions& options) {
  if (!(options.blend_window_s > 0.0) || !std::isfinite(options.blend_window_s))
    throw ParameterError("dance: blend_window_s=" + std::to_string(options.blend_window_s) + " must be > 0");
  if (!(options.blend_window_beats >= 0.0) || !std::isfinite(options.blend_window_beats))
    throw ParameterError("dance: blend_window_beats=" + std::to_string(options.blend_window_beats) + " must be >= 0");
  // [s of music] / [motion beats] = output time per motion beat of a step
  auto period = [&](const PlanSegment& seg, std::size_t k) {
    const double music_s = music.beat_times_s[static_cast<std::size_t>(seg.music_beats[k + 1])] -
                           music.beat_times_s[static_cast<std::size_t>(seg.music_beats[k])];
    return music_s / static_cast<double>(seg.source_beats[k + 1] - seg.source_beats[k]);
  };
  std::vector<double> windows;
  for (std::size_t k = 1; k < plan.segments.size() && k < segments.size(); ++k) {
    const PlanSegment& before = plan.segments[k - 1];
    const PlanSegment& after = plan.segments[k];
    const double local = 0.5 * (period(before, before.music_beats.size() - 2) + period(after, 0));
    const double span = std::min(segments[k - 1].end_s - segments[k - 1].start_s, segments[k].end_s - segments[k].start_s);
    windows.push_back(std::min(std::max(options.blend_window_s, options.blend_window_beats * local), 0.9 * span));
  }
  return windows;
}

double output_frame_time_s(const ClipDatabase& database, const DanceOptions& options) {
  if (options.frame_time_s < 0.0 || !std::isfinite(options.frame_time_s))
    throw ParameterError("dance: frame_time_s=" + std::to_string(options.frame_time_s) + " must be > 0");
  if (options.frame_time_s > 0.0) return options.frame_time_s;
  return database.clips.front().motion.frame_time_s;
}

int output_frame_count(const MusicBeats& music, double frame_time_s) {
  const double end_s = std::max(music.duration_s, music.beat_times_s.empty() ? 0.0 : music.beat_times_s.back());
  return static_cast<int>(std::ceil(seconds_to_frames(end_s, frame_time_s) - 1e-9)) + 1;
}

std::vector<RenderedSegment> render_segments(const std::vector<BeatClip>& clips, const DancePlan& plan,
                                             const MusicBeats& music, const PlanOptions& options) {
  const double end_s = std::max(music.duration_s, music.beat_times_s.back());
  std::vector<RenderedSegment> out;
  for (std::size_t i = 0; i < plan.segments.size(); ++i) {
    const PlanSegment& seg = plan.segments[i];
    const BeatClip& clip = clips[static_cast<std::size_t>(seg.clip)];
    std::vector<double> target, source;
    for (std::size_t k = 0; k < seg.music_beats.size(); ++k) {
      target.push_back(music.beat_times_s[static_cast<std::size_t>(seg.music_beats[k])]);
      source.push_back(clip.beat_times_s[static_cast<std::size_t>(seg.source_beats[k])]);
    }
    RenderedSegment r;
    r.map = fit_time_map(target, source, min_speed_ratio(options), max_speed_ratio(options));
    r.start_s = i == 0 ? 0.0 : target.front();
    r.end_s = i + 1 == plan.segments.size() ? end_s : target.back();
    const Eigen::Vector2d range = speed_range(r.map);
    r.min_speed = range[0];
    r.max_speed = range[1];
    const double duration = clip.motion.duration_s();
    if (map_time(r.map, r.start_s) < 0.0) r.held_s += std::max(0.0, invert_time(r.map, 0.0) - r.start_s);
    if (map_time(r.map, r.end_s) > duration) r.held_s += std::max(0.0, r.end_s - invert_time(r.map, duration));
    out.push_back(std::move(r));
  }
  return out;
}

namespace {

// The two End Sites lowest in the rest pose (toe tips), as forward_kinematics point indices.
std::vector<int> lowest_end_sites(const motion::Skeleton& skeleton, motion::Axis up) {
  const std::vector<Eigen::Vector3d> rest = motion::rest_points(skeleton);
  std::vector<int> ends;
  for (std::size_t e = 0; e < skeleton.end_sites.size(); ++e) ends.push_back(skeleton.joint_count() + static_cast<int>(e));
  const int u = static_cast<int>(up);
  std::sort(ends.begin(), ends.end(), [&](int a, int b) {
    return rest[static_cast<std::size_t>(a)][u] < rest[static_cast<std::size_t>(b)][u];
  });
  if (ends.size() > 2) ends.resize(2);
  return ends;
}

// Per frame of a clip, per foot point: planted (near its floor and slow along the ground).
std::vector<std::vector<bool>> foot_contacts(const motion::Motion& m, const std::vector<int>& feet,
                                             const GroundFrame& ground, double body_height,
                                             const DanceOptions& options) {
  const motion::PointMatrix points = motion::forward_kinematics(m);
  const int frames = m.frame_count();
  std::vector<std::vector<bool>> contact(static_cast<std::size_t>(frames), std::vector<bool>(feet.size(), false));
  const int u = static_cast<int>(ground.up);
  for (std::size_t k = 0; k < feet.size(); ++k) {
    const int p = 3 * feet[k];
    std::vector<double> heights(static_cast<std::size_t>(frames));
    for (int f = 0; f < frames; ++f) heights[static_cast<std::size_t>(f)] = points(f, p + u);
    const double floor = percentile(heights, 2.0);
    for (int f = 0; f < frames; ++f) {
      const int g = std::min(f + 1, frames - 1), h = std::max(f - 1, 0);
      const double span = g > h ? frames_to_seconds(g - h, m.frame_time_s) : 1.0;
      const double speed = std::hypot(points(g, p + ground.a) - points(h, p + ground.a),
                                      points(g, p + ground.b) - points(h, p + ground.b)) / span;
      contact[static_cast<std::size_t>(f)][k] = heights[static_cast<std::size_t>(f)] - floor <
                                                    options.contact_height_fraction * body_height &&
                                                speed < options.contact_speed_fraction * body_height;
    }
  }
  return contact;
}

// Slerp from a to b along the arc the signs given imply (no hemisphere flip), normalized.
Eigen::Quaterniond slerp_along(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b, double w) {
  const double d = std::clamp(a.dot(b), -1.0, 1.0);
  Eigen::Quaterniond q;
  if (std::abs(d) > 0.9995) {
    q.coeffs() = (1.0 - w) * a.coeffs() + w * b.coeffs();
  } else {
    const double theta = std::acos(d);
    const double s = std::sin(theta);
    q.coeffs() = (std::sin((1.0 - w) * theta) / s) * a.coeffs() + (std::sin(w * theta) / s) * b.coeffs();
  }
  return q.normalized();
}

Eigen::Vector3d root_position_of(const motion::Skeleton& skeleton, const PoseTrack& track) {
  return track_root_position(skeleton, track, 0);
}

std::vector<int> used_clips(const DancePlan& plan) {
  std::vector<int> clips;
  for (const PlanSegment& seg : plan.segments) clips.push_back(seg.clip);
  return clips;
}

}  // namespace

motion::Motion render_dance(const ClipDatabase& database, const DancePlan& plan, const MusicBeats& music,
                            const std::vector<RenderedSegment>& segments, const std::vector<double>& blend_windows_s,
                            const DanceOptions& options) {
  const double dt = output_frame_time_s(database, options);
  const int frames = output_frame_count(music, dt);
  const GroundFrame ground = ground_frame(database.up);
  const motion::Skeleton& skeleton = database.skeleton;
  const std::size_t count = segments.size();
  if (blend_windows_s.size() + 1 != std::max<std::size_t>(count, 1))
    throw ParameterError("dance: " + std::to_string(blend_windows_s.size()) + " blend windows for " +
                         std::to_string(count) + " segments");
  // Blend window of the junction at the start of segment i (0 for the first segment and past the last).
  // The blend begins at the junction beat and runs over the window after it: the beat itself, and the
  // approach to it, are the outgoing segment's own, so its accent is kept (a window centred on the beat
  // mixes two movements there; docs/dance-synthesis.md).
  std::vector<double> window(count + 1, 0.0);
  for (std::size_t k = 1; k < count; ++k) window[k] = blend_windows_s[k - 1];

  // Each segment sampled over its span, the outgoing one on through the next junction's window, then
  // aligned on the ground.
  std::vector<PoseTrack> tracks(count);
  std::vector<int> first_frame(count);
  std::vector<GroundTransform> transforms(count);
  for (std::size_t i = 0; i < count; ++i) {
    const RenderedSegment& seg = segments[i];
    const motion::Motion& clip = database.clips[static_cast<std::size_t>(plan.segments[i].clip)].motion;
    const int fa = std::clamp(static_cast<int>(std::ceil(seconds_to_frames(seg.start_s, dt) - 1e-9)), 0, frames - 1);
    // The last segment runs to the last frame, which may lie up to a frame past the music's end.
    const int fb = i + 1 == count ? frames - 1
                                  : std::clamp(static_cast<int>(std::floor(seconds_to_frames(seg.end_s + window[i + 1], dt) + 1e-9)),
                                               fa, frames - 1);
    std::vector<double> times;
    for (int f = fa; f <= fb; ++f) times.push_back(map_time(seg.map, frames_to_seconds(f, dt)));
    first_frame[i] = fa;
    if (i > 0) {
      const double junction = seg.start_s;
      const motion::Motion& previous = database.clips[static_cast<std::size_t>(plan.segments[i - 1].clip)].motion;
      const PoseTrack a = sample_poses(previous, {map_time(segments[i - 1].map, junction)});
      const PoseTrack b = sample_poses(clip, {map_time(seg.map, junction)});
      const Eigen::Vector3d a_position = apply_ground(ground, transforms[i - 1], root_position_of(skeleton, a));
      const Eigen::Quaterniond a_rotation = apply_ground(ground, transforms[i - 1], track_rotation(a, 0, 0));
      transforms[i] = align_on_ground(ground, root_position_of(skeleton, b), track_rotation(b, 0, 0), a_position, a_rotation);
    }
    tracks[i] = transform_track(skeleton, sample_poses(clip, times), ground, transforms[i]);
  }

  PoseTrack out;
  out.positions.resize(frames, skeleton.channel_count());
  out.rotations.resize(frames, 4 * skeleton.joint_count());
  const int joints = skeleton.joint_count();
  std::vector<Eigen::Quaterniond> previous_a(static_cast<std::size_t>(joints)), previous_b(static_cast<std::size_t>(joints));
  std::pair<std::size_t, std::size_t> window_pair = {count, count};
  std::size_t i = 0;
  for (int f = 0; f < frames; ++f) {
    const double t = frames_to_seconds(f, dt);
    while (i + 1 < count && t >= segments[i].end_s) ++i;
    // Blend partner: the previous segment, during the window after the junction.
    std::size_t a = i, b = i;
    double w = 0.0;
    if (i > 0 && t < segments[i].start_s + window[i]) {
      a = i - 1;
      w = blend_weight((t - segments[i].start_s) / window[i]);
    }
    const int fa = f - first_frame[a], fb = f - first_frame[b];
    if (a == b || w <= 0.0 || w >= 1.0) {
      const std::size_t s = w >= 1.0 ? b : a;
      const int fs = f - first_frame[s];
      out.positions.row(f) = tracks[s].positions.row(fs);
      out.rotations.row(f) = tracks[s].rotations.row(fs);
      continue;
    }
    out.positions.row(f) = (1.0 - w) * tracks[a].positions.row(fa) + w * tracks[b].positions.row(fb);
    // Quaternion signs are tracked through the window (shortest path chosen at its first frame, then
    // kept): a per-frame shortest-path slerp flips hemisphere when the two rotations pass 90 degrees of
    // quaternion angle apart (180 degrees of rotation; noisy toe joints do), which jumps a whole limb.
    const bool new_window = window_pair.first != a || window_pair.second != b;
    window_pair = {a, b};
    for (int j = 0; j < joints; ++j) {
      Eigen::Quaterniond qa = track_rotation(tracks[a], fa, j), qb = track_rotation(tracks[b], fb, j);
      const std::size_t js = static_cast<std::size_t>(j);
      if (new_window) {
        if (qa.dot(qb) < 0.0) qb.coeffs() = -qb.coeffs();
      } else {
        if (qa.dot(previous_a[js]) < 0.0) qa.coeffs() = -qa.coeffs();
        if (qb.dot(previous_b[js]) < 0.0) qb.coeffs() = -qb.coeffs();
      }
      previous_a[js] = qa;
      previous_b[js] = qb;
      set_track_rotation(out, f, j, slerp_along(qa, qb, w));
    }
  }
  motion::Motion result = poses_to_motion(skeleton, out, dt);

  if (options.pin_feet && count > 1) {
    const std::vector<int> feet = lowest_end_sites(skeleton, motion::guess_up_axis(skeleton));  // rest pose: its own up
    std::map<int, std::vector<std::vector<bool>>> contacts;  // per clip used at a junction
    auto contacts_of = [&](int clip) -> const std::vector<std::vector<bool>>& {
      auto it = contacts.find(clip);
      if (it == contacts.end())
        it = contacts.emplace(clip, foot_contacts(database.clips[static_cast<std::size_t>(clip)].motion, feet, ground,
                                                  database.body_height, options)).first;
      return it->second;
    };
    for (std::size_t k = 1; k < count; ++k) {
      const double junction = segments[k].start_s;
      const int fa = std::max(0, static_cast<int>(std::ceil(seconds_to_frames(junction, dt))));
      const int fb = std::min(frames - 1, static_cast<int>(std::floor(seconds_to_frames(junction + window[k], dt))));
      if (fb < fa) continue;
      const int clip_a = plan.segments[k - 1].clip, clip_b = plan.segments[k].clip;
      const auto& ca = contacts_of(clip_a);
      const auto& cb = contacts_of(clip_b);
      const motion::Motion& ma = database.clips[static_cast<std::size_t>(clip_a)].motion;
      const motion::Motion& mb = database.clips[static_cast<std::size_t>(clip_b)].motion;
      std::vector<std::vector<bool>> planted;
      for (int f = fa; f <= fb; ++f) {
        const double t = frames_to_seconds(f, dt);
        const int sa = std::clamp(static_cast<int>(std::lround(seconds_to_frames(map_time(segments[k - 1].map, t), ma.frame_time_s))), 0, ma.frame_count() - 1);
        const int sb = std::clamp(static_cast<int>(std::lround(seconds_to_frames(map_time(segments[k].map, t), mb.frame_time_s))), 0, mb.frame_count() - 1);
        std::vector<bool> row(feet.size());
        for (std::size_t p = 0; p < feet.size(); ++p)
          row[p] = ca[static_cast<std::size_t>(sa)][p] && cb[static_cast<std::size_t>(sb)][p];
        planted.push_back(std::move(row));
      }
      result = pin_planted_feet(result, ground, feet, fa, fb, planted);
    }
  }
  return result;
}

DanceResult synthesize_dance(ClipDatabase database, const MusicBeats& music, const DanceOptions& options) {
  if (!(options.max_junction_acceleration_ratio >= 0.0) || options.max_replans < 0)
    throw ParameterError("dance: max_junction_acceleration_ratio must be >= 0 and max_replans >= 0");
  const GroundFrame ground = ground_frame(database.up);
  std::vector<BeatFeatures> features;
  features.reserve(database.clips.size());
  for (const BeatClip& clip : database.clips)
    features.push_back(compute_beat_features(clip, ground, database.body_height, options.features));
  BeatGraph graph = build_beat_graph(database.clips, features, options.plan);

  // The source side of the junction bound: every point acceleration of each clip a plan uses (cached).
  std::map<int, std::vector<double>> accelerations;
  auto source_p99 = [&](const DancePlan& plan) {
    std::vector<double> values;
    const std::vector<int> used = used_clips(plan);
    for (int c : std::set<int>(used.begin(), used.end())) {
      auto it = accelerations.find(c);
      if (it == accelerations.end())
        it = accelerations.emplace(c, source_accelerations(database.clips[static_cast<std::size_t>(c)].motion)).first;
      values.insert(values.end(), it->second.begin(), it->second.end());
    }
    return values.empty() ? 0.0 : percentile(std::move(values), 99.0);
  };

  DanceResult best;
  bool have_best = false;
  auto finish = [&](DanceResult result) {
    result.graph = std::move(graph);
    result.database = std::move(database);
    return result;
  };
  for (int attempt = 0;; ++attempt) {
    DanceResult result;
    try {
      result.plan = plan_dance(graph, music, options.plan);
    } catch (const ParameterError&) {
      throw;
    } catch (const Error& e) {
      if (!have_best) throw;
      // The removed jumps were the last way through: keep the best plan found.
      best.warnings.push_back("junction bound not met: no plan remains without the offending jumps of " +
                              std::to_string(attempt) + " plans (" + e.what() + "); kept the best plan");
      return finish(std::move(best));
    }
    result.segments = render_segments(database.clips, result.plan, music, options.plan);
    result.blend_windows_s = junction_blend_windows_s(result.plan, result.segments, music, options);
    result.blend_window_s = result.blend_windows_s.empty() ? options.blend_window_s : 0.0;
    for (double w : result.blend_windows_s) result.blend_window_s = std::max(result.blend_window_s, w);
    for (std::size_t i = 1; i < result.segments.size(); ++i)
      result.junction_times_s.push_back(result.segments[i].start_s + 0.5 * result.blend_windows_s[i - 1]);
    result.motion = render_dance(database, result.plan, music, result.segments, result.blend_windows_s, options);
    result.replans = attempt;

    // Measured as the alignment check measures the written BVH: peaks within half the widest window.
    std::vector<std::size_t> offending;
    if (!result.junction_times_s.empty() && result.motion.frame_count() >= 3) {
      const double p99 = source_p99(result.plan);
      const JunctionAcceleration j =
          measure_junction_acceleration(motion::forward_kinematics(result.motion), result.motion.frame_time_s,
                                        result.junction_times_s, 0.5 * result.blend_window_s);
      for (std::size_t k = 0; k < j.peak_per_junction.size(); ++k) {
        const double ratio = p99 > 0.0 ? j.peak_per_junction[k] / p99 : 0.0;
        result.junction_acceleration_ratio.push_back(ratio);
        if (std::isfinite(ratio)) result.worst_junction_ratio = std::max(result.worst_junction_ratio, ratio);
        if (options.max_junction_acceleration_ratio > 0.0 && ratio > options.max_junction_acceleration_ratio)
          offending.push_back(k);
      }
    }
    const bool better = !have_best || result.worst_junction_ratio < best.worst_junction_ratio;
    if (offending.empty() || attempt >= options.max_replans) {
      if (!offending.empty()) {
        if (!better) {
          best.replans = attempt;
          result = std::move(best);
        }
        std::ostringstream msg;
        msg << std::fixed << std::setprecision(2) << "junction bound not met after " << attempt
            << " re-plans: worst junction " << result.worst_junction_ratio << "x the source p99 acceleration (bound "
            << options.max_junction_acceleration_ratio << "x)";
        result.warnings.push_back(msg.str());
      }
      return finish(std::move(result));
    }
    // Take the offending jumps out of the graph and plan again.
    for (std::size_t k : offending) {
      const PlanSegment& from = result.plan.segments[k];
      const PlanSegment& to = result.plan.segments[k + 1];
      const int s = graph.first_state[static_cast<std::size_t>(from.clip)] + from.source_beats.back();
      const int t = graph.first_state[static_cast<std::size_t>(to.clip)] + to.source_beats.front();
      std::vector<BeatGraph::Jump>& jumps = graph.jumps[static_cast<std::size_t>(s)];
      jumps.erase(std::remove_if(jumps.begin(), jumps.end(), [t](const BeatGraph::Jump& x) { return x.target == t; }),
                  jumps.end());
    }
    if (better) {
      best = std::move(result);
      have_best = true;
    }
  }
}

}  // namespace cadence::sync

namespace cadence::sync {

ClipDatabase load_clip_database(const std::filesystem::path& directory, const motion::MotionIndex& index,
                                const motion::Skeleton* skeleton) {
  // Decide usability from the index (names) before reading any file.
  std::vector<std::vector<double>> beats(index.clips.size());
  for (std::size_t i = 0; i < index.clips.size(); ++i)
    if (index.clips[i].error.empty()) beats[i] = motion::planning_beats(index.clips[i].beats, index.clips[i].frame_time_s);
  std::string reference_key;
  std::string reference = "the --skeleton file";
  std::string choice;
  std::size_t reference_clip = index.clips.size();
  if (skeleton != nullptr) {
    reference_key = name_set_key(skeleton->names);
  } else {
    // The rig whose usable clips hold the most motion beats (rig_with_most_beats); its first clip in
    // index order gives the output skeleton.
    std::vector<std::string> keys;
    std::vector<std::size_t> beat_counts;
    for (std::size_t i = 0; i < index.clips.size(); ++i) {
      keys.push_back(name_set_key(index.clips[i].joint_names));
      beat_counts.push_back(beats[i].size());
    }
    const RigChoice rig = rig_with_most_beats(keys, beat_counts);
    if (rig.clip < index.clips.size()) {
      reference_clip = rig.clip;
      const motion::ClipAnnotation& clip = index.clips[reference_clip];
      reference_key = keys[reference_clip];
      reference = clip.path;
      std::ostringstream msg;
      msg << "output skeleton: the rig of " << clip.path << " (" << clip.joint_names.size() << " joints), whose usable clips hold "
          << rig.beats << " motion beats, the most of " << rig.rigs << (rig.rigs == 1 ? " rig" : " rigs")
          << " (--skeleton picks another)";
      choice = msg.str();
    }
  }
  std::vector<std::string> warnings;
  std::vector<ClipInput> inputs;
  std::optional<motion::Skeleton> reference_skeleton;
  for (std::size_t i = 0; i < index.clips.size(); ++i) {
    const motion::ClipAnnotation& clip = index.clips[i];
    if (!clip.error.empty()) {
      warnings.push_back(clip.path + ": skipped, annotation failed: " + clip.error);
      continue;
    }
    const std::vector<double>& beat_times = beats[i];
    if (beat_times.size() < 2) {
      warnings.push_back(clip.path + ": skipped, only " + std::to_string(beat_times.size()) + " motion beats");
      continue;
    }
    if (name_set_key(clip.joint_names) != reference_key) {
      warnings.push_back(clip.path + ": skipped, its joint names differ from the output skeleton's (" + reference + ")");
      continue;
    }
    ClipInput in;
    in.name = clip.path;
    in.motion = motion::read_bvh(directory / clip.path);
    in.beat_times_s = beat_times;
    if (beat_times == clip.beats.beat_times_s) in.energy_per_beat = clip.beats.energy_per_beat;
    in.beat_confidence = std::clamp(clip.beats.confidence, 0.0, 1.0);
    if (i == reference_clip) reference_skeleton = in.motion.skeleton;
    inputs.push_back(std::move(in));
  }
  if (skeleton == nullptr && reference_skeleton) skeleton = &*reference_skeleton;
  ClipDatabase db = select_usable_clips(std::move(inputs), skeleton);
  warnings.insert(warnings.end(), db.warnings.begin(), db.warnings.end());
  db.warnings = std::move(warnings);
  db.skeleton_choice = choice;
  return db;
}

std::string dance_plan_json(const DanceResult& result, const MusicBeats& music, const PlanJsonContext& context) {
  using nlohmann::json;
  const auto& clips = result.database.clips;
  json segments = json::array();
  for (std::size_t i = 0; i < result.plan.segments.size(); ++i) {
    const PlanSegment& seg = result.plan.segments[i];
    const RenderedSegment& r = result.segments[i];
    const BeatClip& clip = clips[static_cast<std::size_t>(seg.clip)];
    const double dt = clip.motion.frame_time_s;
    json beat_times = json::array();
    for (int b : seg.source_beats) beat_times.push_back(clip.beat_times_s[static_cast<std::size_t>(b)]);
    json music_times = json::array();
    for (int b : seg.music_beats) music_times.push_back(music.beat_times_s[static_cast<std::size_t>(b)]);
    const double source_start = std::clamp(map_time(r.map, r.start_s), 0.0, clip.motion.duration_s());
    const double source_end = std::clamp(map_time(r.map, r.end_s), 0.0, clip.motion.duration_s());
    segments.push_back({{"clip", clip.name},
                        {"source_first_frame", static_cast<int>(std::lround(seconds_to_frames(source_start, dt)))},
                        {"source_last_frame", static_cast<int>(std::lround(seconds_to_frames(source_end, dt)))},
                        {"source_beats", seg.source_beats},
                        {"source_beat_times_s", beat_times},
                        {"music_beat_first", seg.music_beats.front()},
                        {"music_beat_last", seg.music_beats.back()},
                        {"music_beats", seg.music_beats},
                        {"music_beat_times_s", music_times},
                        {"output_start_s", r.start_s},
                        {"output_end_s", r.end_s},
                        {"speed_ratios", seg.speed_ratios},
                        {"instant_speed_min", r.min_speed},
                        {"instant_speed_max", r.max_speed},
                        {"held_s", r.held_s}});
  }
  json transitions = json::array();
  for (std::size_t i = 0; i < result.plan.transitions.size(); ++i) {
    const PlanTransition& t = result.plan.transitions[i];
    const PlanSegment& from = result.plan.segments[static_cast<std::size_t>(t.from_segment)];
    const PlanSegment& to = result.plan.segments[static_cast<std::size_t>(t.from_segment) + 1];
    transitions.push_back({{"music_beat", t.music_beat},
                           {"time_s", music.beat_times_s[static_cast<std::size_t>(t.music_beat)]},
                           {"from_clip", clips[static_cast<std::size_t>(from.clip)].name},
                           {"from_source_beat", from.source_beats.back()},
                           {"to_clip", clips[static_cast<std::size_t>(to.clip)].name},
                           {"to_source_beat", to.source_beats.front()},
                           {"cost", std::isfinite(t.cost) ? json(t.cost) : json(nullptr)},
                           {"weighted_cost", t.weighted_cost}});
  }
  json out = {{"schema", "cadence-dance-plan"},
              {"schema_version", 1},
              {"music", {{"path", context.music_path},
                         {"duration_s", music.duration_s},
                         {"tempo_bpm", context.music_tempo_bpm},
                         {"beat_count", music.beat_times_s.size()},
                         {"beat_times_s", music.beat_times_s}}},
              {"output", {{"path", context.output_path},
                          {"frame_time_s", result.motion.frame_time_s},
                          {"frames", result.motion.frame_count()},
                          {"duration_s", result.motion.duration_s()}}},
              {"seed", context.seed},
              {"speed_band", {result.plan.min_speed_ratio, result.plan.max_speed_ratio}},
              {"blend_window_s", result.blend_window_s},
              {"usable_clips", json::array()},
              {"skipped", result.database.warnings},
              {"skeleton_choice", result.database.skeleton_choice},
              {"junction_blend_windows_s", result.blend_windows_s},
              {"junction_bound", {{"measured", "peak joint acceleration within half the widest blend window / "
                                               "99th percentile of the used source clips' joint accelerations"},
                                  {"acceleration_ratio", result.junction_acceleration_ratio},
                                  {"worst_ratio", result.worst_junction_ratio},
                                  {"replans", result.replans}}},
              {"warnings", result.warnings},
              {"total_cost", result.plan.total_cost},
              {"segments", segments},
              {"transitions", transitions}};
  for (const BeatClip& clip : clips) out["usable_clips"].push_back(clip.name);
  if (!context.alignment_json.empty()) out["alignment"] = json::parse(context.alignment_json);
  return out.dump(2) + "\n";
}

std::string dance_summary(const DanceResult& result, const MusicBeats& music) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(2);
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  std::set<int> used;
  int covered = 0;
  for (const PlanSegment& seg : result.plan.segments) {
    used.insert(seg.clip);
    covered += seg.music_beats.back() - seg.music_beats.front();
    for (double r : seg.speed_ratios) {
      lo = std::min(lo, r);
      hi = std::max(hi, r);
    }
  }
  double worst = 0.0;
  int worst_beat = -1;
  for (const PlanTransition& t : result.plan.transitions)
    if (t.cost > worst) {
      worst = t.cost;
      worst_beat = t.music_beat;
    }
  s << "dance: " << result.plan.segments.size() << " segments from " << used.size() << " of "
    << result.database.clips.size() << " usable clips, " << covered << " of "
    << (music.beat_times_s.size() - 1) << " music beat intervals covered, "
    << result.motion.frame_count() << " frames at " << std::setprecision(1) << result.motion.fps() << " fps ("
    << std::setprecision(2) << result.motion.duration_s() << " s)\n";
  s << "speed ratio " << lo << "-" << hi << " (band " << result.plan.min_speed_ratio << "-" << result.plan.max_speed_ratio
    << "), " << result.plan.transitions.size() << " transitions";
  if (worst_beat >= 0)
    s << ", worst transition cost " << std::setprecision(3) << worst << " body heights at beat " << worst_beat << " ("
      << std::setprecision(2) << music.beat_times_s[static_cast<std::size_t>(worst_beat)] << " s)";
  s << "\n";
  if (!result.plan.transitions.empty())
    s << "junction acceleration at most " << result.worst_junction_ratio << "x the source p99 after " << result.replans
      << (result.replans == 1 ? " re-plan" : " re-plans") << "; blend windows " << std::setprecision(2)
      << *std::min_element(result.blend_windows_s.begin(), result.blend_windows_s.end()) << "-" << result.blend_window_s
      << " s\n";
  return s.str();
}

}  // namespace cadence::sync
