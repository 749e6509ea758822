#include "sync/synth/foot_ik.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>

#include "core/error.h"
#include "core/units.h"
#include "motion/contacts.h"
#include "motion/fk.h"

namespace cadence::sync {

namespace {

// Two places of one foot closer than this on the ground are the same place, m.
constexpr double kFeetAgree_m = 0.01;

// The two legs of the output rig, or none when it does not have two that the IK can move.
std::vector<motion::LegChain> usable_legs(const motion::Skeleton& skeleton) {
  std::vector<motion::LegChain> legs = motion::find_legs(skeleton);
  if (legs.size() != 2) return {};
  try {
    for (const motion::LegChain& leg : legs) motion::check_leg(skeleton, leg);
  } catch (const ParameterError&) {
    return {};
  }
  return legs;
}

}  // namespace

DanceFootGoals dance_foot_goals(const motion::Motion& dance, const ClipDatabase& database, const DancePlan& plan,
                                const std::vector<RenderedSegment>& segments, const RenderGrid& grid,
                                const std::vector<PoseTrack>& tracks, const std::vector<int>& first_frame,
                                const DanceOptions& options) {
  if (!(options.foot_ik_ease_s >= 0.0) || !std::isfinite(options.foot_ik_ease_s))
    throw ParameterError("dance: foot_ik_ease_s=" + std::to_string(options.foot_ik_ease_s) + " must be >= 0");
  if (!(options.foot_slide_max_m_s >= 0.0) || !std::isfinite(options.foot_slide_max_m_s))
    throw ParameterError("dance: foot_slide_max_m_s=" + std::to_string(options.foot_slide_max_m_s) + " must be >= 0");
  const motion::Skeleton& skeleton = database.skeleton;
  const std::vector<motion::LegChain> legs = usable_legs(skeleton);
  if (legs.empty() || segments.empty()) return {};

  const double scale = motion::metres_per_unit(skeleton, legs);
  // Per used clip, per leg, per source frame: in contact. On the database's up axis (the clips' vote),
  // not each clip's own guess, which one clip's pose can mislead.
  std::map<int, std::vector<std::vector<char>>> masks;
  const auto masks_of = [&](int clip) -> const std::vector<std::vector<char>>& {
    auto it = masks.find(clip);
    if (it == masks.end()) {
      const motion::Motion& m = database.clips[static_cast<std::size_t>(clip)].motion;
      const motion::ClipContacts contacts =
          motion::detect_contacts(motion::forward_kinematics(m), m.frame_time_s, legs, database.up, scale);
      std::vector<std::vector<char>> per_leg;
      for (const motion::FootContacts& foot : contacts.feet) per_leg.push_back(motion::contact_mask(foot, m.frame_count()));
      per_leg.resize(legs.size(), std::vector<char>(static_cast<std::size_t>(m.frame_count()), 0));
      it = masks.emplace(clip, std::move(per_leg)).first;
    }
    return it->second;
  };
  const auto in_contact = [&](std::size_t s, std::size_t leg, int f) {
    const int clip = plan.segments[s].clip;
    const motion::Motion& m = database.clips[static_cast<std::size_t>(clip)].motion;
    const int source = source_frame_at(segments[s], m, frames_to_seconds(f, grid.dt));
    return masks_of(clip)[leg][static_cast<std::size_t>(source)] != 0;
  };

  const std::size_t count = segments.size();
  std::vector<motion::PointMatrix> segment_points(count);
  for (std::size_t s = 0; s < count; ++s)
    segment_points[s] = motion::forward_kinematics(poses_to_motion(skeleton, tracks[s], grid.dt));
  const motion::PointMatrix output_points = motion::forward_kinematics(dance);
  const int frames = static_cast<int>(output_points.rows());
  const std::vector<FrameMix> mixes = frame_mixes(segments, grid);
  const int ease = static_cast<int>(std::lround(seconds_to_frames(options.foot_ik_ease_s, grid.dt)));
  const int up = static_cast<int>(database.up);
  // Per transition (segment s + 1's junction): the output frames of its blend window.
  std::vector<std::pair<int, int>> blend_frames;
  for (std::size_t s = 1; s < count; ++s)
    blend_frames.emplace_back(static_cast<int>(std::ceil(seconds_to_frames(segments[s].start_s, grid.dt) - 1e-9)),
                              static_cast<int>(std::floor(seconds_to_frames(segments[s].start_s + grid.window[s], grid.dt) + 1e-9)));

  DanceFootGoals out;
  for (std::size_t k = 0; k < legs.size(); ++k) {
    const int p = 3 * legs[k].ankle;
    std::vector<char> down(static_cast<std::size_t>(frames), 0);
    // The played material's ankle path: the output's at frame 0, then the mix's weighted displacement of
    // the contributing segments' ankles (the output's own where a segment has no previous frame).
    motion::PointMatrix natural = output_points;
    for (int f = 0; f < frames; ++f) {
      const FrameMix& m = mixes[static_cast<std::size_t>(f)];
      const std::size_t parts[2] = {m.a, m.b};
      const double weights[2] = {m.a == m.b ? 1.0 : 1.0 - m.w, m.a == m.b ? 0.0 : m.w};
      bool contact = true, have_step = f > 0;
      Eigen::Vector3d step = Eigen::Vector3d::Zero();
      for (int q = 0; q < 2; ++q) {
        if (!(weights[q] > 0.0)) continue;
        const std::size_t s = parts[q];
        contact = contact && in_contact(s, k, f);
        const int local = f - first_frame[s];
        if (local < 1 || local >= segment_points[s].rows()) {
          have_step = false;
          continue;
        }
        step += weights[q] * (segment_points[s].block<1, 3>(local, p) - segment_points[s].block<1, 3>(local - 1, p)).transpose();
      }
      down[static_cast<std::size_t>(f)] = contact ? 1 : 0;
      if (f == 0) continue;
      if (!have_step) step = (output_points.block<1, 3>(f, p) - output_points.block<1, 3>(f - 1, p)).transpose();
      natural.block<1, 3>(f, p) = natural.block<1, 3>(f - 1, p) + step.transpose();
    }
    const motion::FootContacts foot{legs[k], motion::contact_intervals(down)};
    motion::FootGoals goals = motion::contact_goals(foot, natural, output_points, ease);
    for (const motion::ContactInterval& c : foot.contacts) {
      std::vector<int> crossed;  // the transitions whose blend the run overlaps
      for (std::size_t j = 0; j < blend_frames.size(); ++j)
        if (blend_frames[j].first <= c.last_frame && blend_frames[j].second >= c.first_frame) crossed.push_back(static_cast<int>(j));
      if (crossed.empty()) continue;
      // Where the goal ends the run against where the output (the incoming clip) has the ankle.
      const std::size_t end = static_cast<std::size_t>(c.last_frame);
      Eigen::Vector3d offset = goals.ankle[end] - output_points.block<1, 3>(c.last_frame, p).transpose();
      offset[up] = 0.0;
      JunctionFootMove move;
      move.foot = legs[k].name;
      move.distance_m = offset.norm() * scale;
      move.start_s = frames_to_seconds(c.first_frame, grid.dt);
      move.over_s = frames_to_seconds(c.last_frame - c.first_frame, grid.dt);
      move.speed_m_s = move.over_s > 0.0 ? move.distance_m / move.over_s : std::numeric_limits<double>::infinity();
      if (c.last_frame >= frames - 1) {
        move.move = "held to the end";
      } else if (move.distance_m < kFeetAgree_m) {
        move.move = "none";
      } else if (move.speed_m_s <= options.foot_slide_max_m_s) {
        move.move = "slide";
        // Constant speed over the run; then, through the ease, the goal stays on the output's ground path
        // (only what differs along up is given back).
        for (int f = c.first_frame; f <= c.last_frame; ++f)
          goals.ankle[static_cast<std::size_t>(f)] -=
              (static_cast<double>(f - c.first_frame) / (c.last_frame - c.first_frame)) * offset;
        for (int f = c.last_frame + 1; f <= std::min(c.last_frame + ease, frames - 1); ++f)
          for (int axis = 0; axis < 3; ++axis)
            if (axis != up) goals.ankle[static_cast<std::size_t>(f)][axis] = output_points(f, p + axis);
      } else {
        move.move = "release";
      }
      for (int j : crossed) {
        move.transition = j;
        out.moves.push_back(move);
      }
    }
    out.goals.push_back(std::move(goals));
  }
  std::stable_sort(out.moves.begin(), out.moves.end(),
                   [](const JunctionFootMove& a, const JunctionFootMove& b) { return a.transition < b.transition; });
  return out;
}

HeldFeet hold_feet_in_contact(motion::Motion dance, const ClipDatabase& database, const DancePlan& plan,
                              const std::vector<RenderedSegment>& segments, const RenderGrid& grid,
                              const std::vector<PoseTrack>& tracks, const std::vector<int>& first_frame,
                              const DanceOptions& options) {
  if (!options.foot_ik) return {std::move(dance), {}};
  DanceFootGoals goals = dance_foot_goals(dance, database, plan, segments, grid, tracks, first_frame, options);
  if (goals.goals.empty()) return {std::move(dance), {}};
  return {motion::pin_feet(dance, goals.goals, database.up).motion, std::move(goals.moves)};
}

}  // namespace cadence::sync

