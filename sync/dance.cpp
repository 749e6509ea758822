#include "sync/dance.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "core/beat_metrics.h"
#include "core/error.h"
#include "core/units.h"
#include "motion/fk.h"
#include "motion/skeleton.h"
#include "sync/blend.h"

namespace cadence::sync {

ClipDatabase select_usable_clips(std::vector<ClipInput> inputs, const motion::Skeleton* skeleton) {
  ClipDatabase db;
  std::string reference_name;
  if (skeleton != nullptr) {
    db.skeleton = *skeleton;
    reference_name = "the --skeleton file";
  } else {
    for (const ClipInput& in : inputs)
      if (in.beat_times_s.size() >= 2) {
        db.skeleton = in.motion.skeleton;
        reference_name = in.name;
        break;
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
    BeatClip clip{std::move(in.name), std::move(*retargeted), std::move(in.beat_times_s), std::move(in.energy_per_beat)};
    if (clip.energy_per_beat.size() + 1 != clip.beat_times_s.size()) clip.energy_per_beat = compute_beat_energy(clip);
    db.clips.push_back(std::move(clip));
  }
  if (db.clips.empty())
    throw Error("no usable clips: the database has no clip with at least 2 motion beats" +
                std::string(skeleton != nullptr ? " whose joint names match the --skeleton file" : ""));
  db.up = motion::guess_up_axis(db.skeleton);
  db.body_height = motion::rest_height(db.skeleton, db.up);
  if (!(db.body_height > 0.0)) db.body_height = 1.0;
  return db;
}

double effective_blend_window_s(const MusicBeats& music, const DanceOptions& options) {
  if (!(options.blend_window_s > 0.0))
    throw ParameterError("dance: blend_window_s=" + std::to_string(options.blend_window_s) + " must be > 0");
  double shortest = std::numeric_limits<double>::infinity();
  for (std::size_t j = 1; j < music.beat_times_s.size(); ++j)
    shortest = std::min(shortest, music.beat_times_s[j] - music.beat_times_s[j - 1]);
  return std::min(options.blend_window_s, 0.9 * shortest);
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

Eigen::Vector3d root_position_of(const motion::Skeleton& skeleton, const PoseTrack& track) {
  return track_root_position(skeleton, track, 0);
}

}  // namespace

motion::Motion render_dance(const ClipDatabase& database, const DancePlan& plan, const MusicBeats& music,
                            const std::vector<RenderedSegment>& segments, const DanceOptions& options) {
  const double dt = output_frame_time_s(database, options);
  const int frames = output_frame_count(music, dt);
  const double half = 0.5 * effective_blend_window_s(music, options);
  const GroundFrame ground = ground_frame(database.up);
  const motion::Skeleton& skeleton = database.skeleton;
  const std::size_t count = segments.size();

  // Each segment sampled over its span plus half a window on both sides, then aligned on the ground.
  std::vector<PoseTrack> tracks(count);
  std::vector<int> first_frame(count);
  std::vector<GroundTransform> transforms(count);
  for (std::size_t i = 0; i < count; ++i) {
    const RenderedSegment& seg = segments[i];
    const motion::Motion& clip = database.clips[static_cast<std::size_t>(plan.segments[i].clip)].motion;
    const int fa = std::clamp(static_cast<int>(std::ceil(seconds_to_frames(seg.start_s - half, dt) - 1e-9)), 0, frames - 1);
    const int fb = std::clamp(static_cast<int>(std::floor(seconds_to_frames(seg.end_s + half, dt) + 1e-9)), fa, frames - 1);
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
  std::size_t i = 0;
  for (int f = 0; f < frames; ++f) {
    const double t = frames_to_seconds(f, dt);
    while (i + 1 < count && t >= segments[i].end_s) ++i;
    // Blend partner: the previous segment just after a junction, the next one just before.
    std::size_t a = i, b = i;
    double w = 0.0;
    if (i > 0 && t < segments[i].start_s + half) {
      a = i - 1;
      w = blend_weight((t - (segments[i].start_s - half)) / (2.0 * half));
    } else if (i + 1 < count && t >= segments[i].end_s - half) {
      b = i + 1;
      w = blend_weight((t - (segments[i].end_s - half)) / (2.0 * half));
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
    for (int j = 0; j < joints; ++j)
      set_track_rotation(out, f, j, track_rotation(tracks[a], fa, j).slerp(w, track_rotation(tracks[b], fb, j)).normalized());
  }
  motion::Motion result = poses_to_motion(skeleton, out, dt);

  if (options.pin_feet && count > 1) {
    const std::vector<int> feet = lowest_end_sites(skeleton, database.up);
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
      const int fa = std::max(0, static_cast<int>(std::ceil(seconds_to_frames(junction - half, dt))));
      const int fb = std::min(frames - 1, static_cast<int>(std::floor(seconds_to_frames(junction + half, dt))));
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
  DanceResult result;
  const GroundFrame ground = ground_frame(database.up);
  std::vector<BeatFeatures> features;
  features.reserve(database.clips.size());
  for (const BeatClip& clip : database.clips)
    features.push_back(compute_beat_features(clip, ground, database.body_height, options.features));
  result.graph = build_beat_graph(database.clips, features, options.plan);
  result.plan = plan_dance(result.graph, music, options.plan);
  result.segments = render_segments(database.clips, result.plan, music, options.plan);
  result.blend_window_s = effective_blend_window_s(music, options);
  for (std::size_t i = 1; i < result.segments.size(); ++i) result.junction_times_s.push_back(result.segments[i].start_s);
  result.motion = render_dance(database, result.plan, music, result.segments, options);
  result.database = std::move(database);
  return result;
}

}  // namespace cadence::sync
