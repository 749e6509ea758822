#include "sync/synth/render.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "core/error.h"
#include "core/numerics.h"
#include "core/units.h"
#include "motion/fk.h"
#include "motion/skeleton.h"
#include "sync/synth/blend.h"
#include "sync/synth/foot_ik.h"

namespace cadence::sync {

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

}  // namespace

std::vector<FrameMix> frame_mixes(const std::vector<RenderedSegment>& segments, const RenderGrid& grid) {
  const std::size_t count = segments.size();
  std::vector<FrameMix> out(static_cast<std::size_t>(grid.frames));
  std::size_t i = 0;
  for (int f = 0; f < grid.frames; ++f) {
    const double t = frames_to_seconds(f, grid.dt);
    while (i + 1 < count && t >= segments[i].end_s) ++i;
    FrameMix m{i, i, 0.0};
    // Blend partner: the previous segment, during the window after the junction.
    if (i > 0 && t < segments[i].start_s + grid.window[i]) m = {i - 1, i, blend_weight((t - segments[i].start_s) / grid.window[i])};
    out[static_cast<std::size_t>(f)] = m;
  }
  return out;
}

namespace {

// Each segment sampled over its span, the outgoing one on through the next junction's window, then
// aligned on the ground onto the segment before at their junction. tracks[i] starts at first_frame[i].
void sample_segments(const ClipDatabase& database, const DancePlan& plan, const std::vector<RenderedSegment>& segments,
                     const RenderGrid& grid, std::vector<PoseTrack>& tracks, std::vector<int>& first_frame) {
  const double dt = grid.dt;
  const int frames = grid.frames;
  const GroundFrame& ground = grid.ground;
  const std::vector<double>& window = grid.window;
  const motion::Skeleton& skeleton = database.skeleton;
  const std::size_t count = segments.size();
  tracks.assign(count, PoseTrack{});
  first_frame.assign(count, 0);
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
}

// The output poses: each frame from its segment, mixed with the previous segment during the window
// after their junction (slerp per joint, quaternion signs tracked through the window).
PoseTrack mix_segments(const motion::Skeleton& skeleton, const std::vector<RenderedSegment>& segments,
                       const RenderGrid& grid, const std::vector<PoseTrack>& tracks, const std::vector<int>& first_frame) {
  const int frames = grid.frames;
  const std::size_t count = segments.size();
  PoseTrack out;
  out.positions.resize(frames, skeleton.channel_count());
  out.rotations.resize(frames, 4 * skeleton.joint_count());
  const int joints = skeleton.joint_count();
  std::vector<Eigen::Quaterniond> previous_a(static_cast<std::size_t>(joints)), previous_b(static_cast<std::size_t>(joints));
  std::pair<std::size_t, std::size_t> window_pair = {count, count};
  const std::vector<FrameMix> mixes = frame_mixes(segments, grid);
  for (int f = 0; f < frames; ++f) {
    const auto [a, b, w] = mixes[static_cast<std::size_t>(f)];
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
  return out;
}

// Planted feet pinned during each junction's mix: a foot planted in both clips at the frames they play.
motion::Motion pin_feet_at_junctions(motion::Motion result, const ClipDatabase& database, const DancePlan& plan,
                                     const std::vector<RenderedSegment>& segments, const RenderGrid& grid,
                                     const DanceOptions& options) {
  if (!options.pin_feet || segments.size() < 2) return result;
  const std::size_t count = segments.size();
  const std::vector<int> feet = lowest_end_sites(database.skeleton, motion::guess_up_axis(database.skeleton));  // rest pose: its own up
  std::map<int, std::vector<std::vector<bool>>> contacts;  // per clip used at a junction
  auto contacts_of = [&](int clip) -> const std::vector<std::vector<bool>>& {
    auto it = contacts.find(clip);
    if (it == contacts.end())
      it = contacts.emplace(clip, foot_contacts(database.clips[static_cast<std::size_t>(clip)].motion, feet, grid.ground,
                                                database.body_height, options)).first;
    return it->second;
  };
  for (std::size_t k = 1; k < count; ++k) {
    const double junction = segments[k].start_s;
    const int fa = std::max(0, static_cast<int>(std::ceil(seconds_to_frames(junction, grid.dt))));
    const int fb = std::min(grid.frames - 1, static_cast<int>(std::floor(seconds_to_frames(junction + grid.window[k], grid.dt))));
    if (fb < fa) continue;
    const int clip_a = plan.segments[k - 1].clip, clip_b = plan.segments[k].clip;
    const auto& ca = contacts_of(clip_a);
    const auto& cb = contacts_of(clip_b);
    const motion::Motion& ma = database.clips[static_cast<std::size_t>(clip_a)].motion;
    const motion::Motion& mb = database.clips[static_cast<std::size_t>(clip_b)].motion;
    std::vector<std::vector<bool>> planted;
    for (int f = fa; f <= fb; ++f) {
      const double t = frames_to_seconds(f, grid.dt);
      const int sa = std::clamp(static_cast<int>(std::lround(seconds_to_frames(map_time(segments[k - 1].map, t), ma.frame_time_s))), 0, ma.frame_count() - 1);
      const int sb = std::clamp(static_cast<int>(std::lround(seconds_to_frames(map_time(segments[k].map, t), mb.frame_time_s))), 0, mb.frame_count() - 1);
      std::vector<bool> row(feet.size());
      for (std::size_t p = 0; p < feet.size(); ++p)
        row[p] = ca[static_cast<std::size_t>(sa)][p] && cb[static_cast<std::size_t>(sb)][p];
      planted.push_back(std::move(row));
    }
    result = pin_planted_feet(result, grid.ground, feet, fa, fb, planted);
  }
  return result;
}

}  // namespace

RenderedDance render_dance(const ClipDatabase& database, const DancePlan& plan, const MusicBeats& music,
                           const std::vector<RenderedSegment>& segments, const std::vector<double>& blend_windows_s,
                           const DanceOptions& options) {
  RenderGrid grid;
  grid.dt = output_frame_time_s(database, options);
  grid.frames = output_frame_count(music, grid.dt);
  grid.ground = ground_frame(database.up);
  const std::size_t count = segments.size();
  if (blend_windows_s.size() + 1 != std::max<std::size_t>(count, 1))
    throw ParameterError("dance: " + std::to_string(blend_windows_s.size()) + " blend windows for " +
                         std::to_string(count) + " segments");
  // The blend begins at the junction beat and runs over the window after it: the beat itself, and the
  // approach to it, are the outgoing segment's own, so its accent is kept (a window centred on the beat
  // mixes two movements there; docs/dance-synthesis.md).
  grid.window.assign(count + 1, 0.0);
  for (std::size_t k = 1; k < count; ++k) grid.window[k] = blend_windows_s[k - 1];
  std::vector<PoseTrack> tracks;
  std::vector<int> first_frame;
  sample_segments(database, plan, segments, grid, tracks, first_frame);
  const PoseTrack out = mix_segments(database.skeleton, segments, grid, tracks, first_frame);
  motion::Motion result =
      pin_feet_at_junctions(poses_to_motion(database.skeleton, out, grid.dt), database, plan, segments, grid, options);
  if (!options.foot_ik) return {std::move(result), {}, {}, {}};
  HeldFeet held = hold_feet_in_contact(result, database, plan, segments, grid, tracks, first_frame, options);
  return {std::move(held.motion), std::move(held.moves), std::move(result), std::move(held.goals)};
}

}  // namespace cadence::sync
