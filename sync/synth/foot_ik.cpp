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

// Two scales within this relative difference are one (the same leg lengths, written and read back).
constexpr double kSameScale = 1e-9;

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

// A foot's held runs and their goals. A run is a stretch of frames in which the foot is in contact in
// every segment mixed there (down) or, in a blend, in the segment the frame plays (the larger weight)
// but not in the other (carried[f] >= 0, that segment; carried_weight[f] its mix weight); it is split
// where the carried segment changes from one to the other directly (two stances of two clips). Over each
// run and the ease_frames after it the goal starts where the output has the ankle at the run's anchor
// (its first frame of the largest strength: 1 when down, the carried segment's weight when carried) and
// moves as natural_path's ankle moves; the weight is the run's contact_weights ramp. So a foot standing
// in the outgoing clip stays where that clip has it while that clip dominates the mix and is given back
// in the ease after, and a foot landing in the incoming clip is set down where that clip stands (the
// anchor is the run's first frame played by the standing clip alone or with both clips standing). Where
// runs overlap the later run's goal holds, with the larger weight.
struct HeldRuns {
  motion::FootGoals goals;
  std::vector<motion::ContactInterval> runs;
};
HeldRuns held_runs(const std::vector<char>& down, const std::vector<int>& carried, const std::vector<double>& carried_weight,
                   const motion::PointMatrix& natural_path, const motion::PointMatrix& output_path,
                   const motion::LegChain& leg, int ease_frames) {
  const int frames = static_cast<int>(down.size());
  const int p = 3 * leg.ankle;
  const auto strength = [&](int f) {
    const std::size_t i = static_cast<std::size_t>(f);
    return down[i] != 0 ? 1.0 : carried[i] >= 0 ? carried_weight[i] : 0.0;
  };
  HeldRuns out;
  out.goals.leg = leg;
  out.goals.weight.assign(static_cast<std::size_t>(frames), 0.0);
  out.goals.ankle.assign(static_cast<std::size_t>(frames), Eigen::Vector3d::Zero());
  for (int first = 0; first < frames;) {
    if (!(strength(first) > 0.0)) {
      ++first;
      continue;
    }
    int last = first;
    const auto switches = [&](int f) {
      const int a = carried[static_cast<std::size_t>(f)], b = carried[static_cast<std::size_t>(f + 1)];
      return a >= 0 && b >= 0 && a != b;
    };
    while (last + 1 < frames && strength(last + 1) > 0.0 && !switches(last)) ++last;
    int anchor = first;
    for (int f = first; f <= last; ++f)
      if (strength(f) > strength(anchor)) anchor = f;
    const motion::ContactInterval run{first, last};
    const std::vector<double> ramp = motion::contact_weights({run}, frames, ease_frames);
    const Eigen::Vector3d offset =
        (output_path.block<1, 3>(anchor, p) - natural_path.block<1, 3>(anchor, p)).transpose();
    for (int f = first; f <= std::min(last + ease_frames, frames - 1); ++f) {
      const std::size_t i = static_cast<std::size_t>(f);
      out.goals.ankle[i] = offset + natural_path.block<1, 3>(f, p).transpose();
      out.goals.weight[i] = std::max(out.goals.weight[i], ramp[i]);
    }
    out.runs.push_back(run);
    first = last + 1;
  }
  return out;
}

}  // namespace

bool stored_contacts_apply(const BeatClip& clip, motion::Axis up, const std::vector<motion::LegChain>& legs,
                           double metres_per_unit) {
  if (!clip.contacts) return false;
  const motion::ClipContacts& c = *clip.contacts;
  if (clip.retargeted || c.up != up || c.frame_count != clip.motion.frame_count() || c.feet.size() != legs.size() ||
      std::abs(c.metres_per_unit - metres_per_unit) > kSameScale * metres_per_unit)
    return false;
  for (std::size_t k = 0; k < legs.size(); ++k)
    if (c.feet[k].leg.name != legs[k].name) return false;
  return true;
}

ClipContactMasks clip_contact_masks(const BeatClip& clip, motion::Axis up, const std::vector<motion::LegChain>& legs,
                                    double metres_per_unit) {
  const motion::Motion& m = clip.motion;
  ClipContactMasks out;
  out.from_index = stored_contacts_apply(clip, up, legs, metres_per_unit);
  motion::ClipContacts detected;
  if (!out.from_index) {
    const motion::LegChainPoints chains = motion::leg_chain_points(m, legs);
    detected = motion::detect_contacts(chains.points, m.frame_time_s, chains.legs, up, metres_per_unit);
  }
  for (const motion::FootContacts& foot : (out.from_index ? *clip.contacts : detected).feet)
    out.masks.push_back(motion::contact_mask(foot, m.frame_count()));
  out.masks.resize(legs.size(), std::vector<char>(static_cast<std::size_t>(m.frame_count()), 0));
  return out;
}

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
    if (it == masks.end())
      it = masks.emplace(clip, clip_contact_masks(database.clips[static_cast<std::size_t>(clip)], database.up, legs, scale).masks).first;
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
    // Per frame the mixed segments' own ankle displacements (zero where a segment has no previous frame:
    // have_step false) and whether the foot stands in each.
    struct Mixed {
      double weight[2] = {1.0, 0.0};
      bool stands[2] = {false, false};
      Eigen::Vector3d step[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
      bool have_step = false;
    };
    std::vector<Mixed> mixed(static_cast<std::size_t>(frames));
    for (int f = 0; f < frames; ++f) {
      const FrameMix& m = mixes[static_cast<std::size_t>(f)];
      const std::size_t parts[2] = {m.a, m.b};
      Mixed& x = mixed[static_cast<std::size_t>(f)];
      x.weight[0] = m.a == m.b ? 1.0 : 1.0 - m.w;
      x.weight[1] = m.a == m.b ? 0.0 : m.w;
      x.have_step = f > 0;
      bool contact = true;
      for (int q = 0; q < 2; ++q) {
        if (!(x.weight[q] > 0.0)) continue;
        const std::size_t s = parts[q];
        x.stands[q] = in_contact(s, k, f);
        contact = contact && x.stands[q];
        const int local = f - first_frame[s];
        if (local < 1 || local >= segment_points[s].rows()) {
          x.have_step = false;
          continue;
        }
        x.step[q] = (segment_points[s].block<1, 3>(local, p) - segment_points[s].block<1, 3>(local - 1, p)).transpose();
      }
      down[static_cast<std::size_t>(f)] = contact ? 1 : 0;
    }
    // Blend frames where the foot stands in one of the two segments only and that segment is the one the
    // frame plays (the larger weight; b from 0.5): carried by that segment (index, mix weight). A foot
    // landing in the incoming segment is carried from ease frames earlier as long as it stands there, so
    // its ramp in is over when that segment starts to dominate (as a foot standing in the outgoing one
    // is given back over the ease after it stops dominating).
    std::vector<int> carried(static_cast<std::size_t>(frames), -1);
    std::vector<double> carried_weight(static_cast<std::size_t>(frames), 0.0);
    const auto one_stands = [&](const Mixed& x) {
      return x.weight[0] > 0.0 && x.weight[1] > 0.0 && x.stands[0] != x.stands[1];
    };
    for (int f = 0; f < frames; ++f) {
      const Mixed& x = mixed[static_cast<std::size_t>(f)];
      const int q = x.stands[0] ? 0 : 1;
      if (!one_stands(x) || (q == 1) != (x.weight[1] >= 0.5)) continue;
      const FrameMix& m = mixes[static_cast<std::size_t>(f)];
      const int segment = static_cast<int>(q == 0 ? m.a : m.b);
      carried[static_cast<std::size_t>(f)] = segment;
      carried_weight[static_cast<std::size_t>(f)] = x.weight[q];
      if (q != 1 || (f > 0 && carried[static_cast<std::size_t>(f - 1)] == segment)) continue;
      for (int g = f - 1; g >= std::max(0, f - ease); --g) {
        const Mixed& y = mixed[static_cast<std::size_t>(g)];
        const FrameMix& n = mixes[static_cast<std::size_t>(g)];
        if (!one_stands(y) || !y.stands[1] || static_cast<int>(n.b) != segment || carried[static_cast<std::size_t>(g)] >= 0) break;
        carried[static_cast<std::size_t>(g)] = segment;
        carried_weight[static_cast<std::size_t>(g)] = y.weight[1];
      }
    }
    // The played material's ankle path: the output's at frame 0, then the mix's weighted displacement of
    // the contributing segments' ankles (in a carried frame the carried segment's alone; the output's own
    // where a segment has no previous frame).
    motion::PointMatrix natural = output_points;
    for (int f = 1; f < frames; ++f) {
      const Mixed& x = mixed[static_cast<std::size_t>(f)];
      Eigen::Vector3d step = x.weight[0] * x.step[0] + x.weight[1] * x.step[1];
      if (carried[static_cast<std::size_t>(f)] >= 0) step = x.step[x.stands[0] ? 0 : 1];
      if (!x.have_step) step = (output_points.block<1, 3>(f, p) - output_points.block<1, 3>(f - 1, p)).transpose();
      natural.block<1, 3>(f, p) = natural.block<1, 3>(f - 1, p) + step.transpose();
    }
    const motion::FootContacts foot{legs[k], motion::contact_intervals(down)};
    HeldRuns held = held_runs(down, carried, carried_weight, natural, output_points, legs[k], ease);
    motion::FootGoals& goals = held.goals;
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
        // Constant speed over the run; then, through the carried frames after it (the held run's rest) and
        // the ease, the goal stays on the output's ground path (only what differs along up is given back).
        int held_last = c.last_frame;
        for (const motion::ContactInterval& r : held.runs)
          if (r.first_frame <= c.last_frame && c.last_frame <= r.last_frame) held_last = r.last_frame;
        for (int f = c.first_frame; f <= c.last_frame; ++f)
          goals.ankle[static_cast<std::size_t>(f)] -=
              (static_cast<double>(f - c.first_frame) / (c.last_frame - c.first_frame)) * offset;
        for (int f = c.last_frame + 1; f <= std::min(held_last + ease, frames - 1); ++f)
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
  if (!options.foot_ik) return {std::move(dance), {}, {}};
  DanceFootGoals goals = dance_foot_goals(dance, database, plan, segments, grid, tracks, first_frame, options);
  if (goals.goals.empty()) return {std::move(dance), {}, {}};
  motion::Motion held = motion::pin_feet(dance, goals.goals, database.up).motion;
  return {std::move(held), std::move(goals.moves), std::move(goals.goals)};
}

BoundedFeet bound_foot_correction(const motion::Motion& without_feet, motion::Motion held,
                                  const std::vector<motion::FootGoals>& goals, motion::Axis up,
                                  const std::vector<double>& junction_times_s, double window_s, double ramp_s, double bound,
                                  const std::function<std::vector<double>(const motion::Motion&)>& ratios_of) {
  BoundedFeet out;
  out.ratios = ratios_of(held);
  out.motion = std::move(held);
  out.ik_factor.assign(junction_times_s.size(), 1.0);
  if (goals.empty() || !(bound > 0.0)) return out;
  constexpr double kFactors[] = {0.5, 0.25, 0.0};  // tried in turn at a junction that stays above the bound
  for (double next : kFactors) {
    bool changed = false;
    for (std::size_t k = 0; k < junction_times_s.size() && k < out.ratios.size(); ++k)
      if (out.ratios[k] > bound && out.ik_factor[k] > next) {
        out.ik_factor[k] = next;
        changed = true;
      }
    if (!changed) break;
    // Per frame the smallest factor of the junctions around it, eased over ramp_s outside their windows.
    const int frames = without_feet.frame_count();
    std::vector<double> scale(static_cast<std::size_t>(frames), 1.0);
    for (std::size_t k = 0; k < junction_times_s.size(); ++k) {
      if (out.ik_factor[k] >= 1.0) continue;
      for (int f = 0; f < frames; ++f) {
        const double off = std::abs(frames_to_seconds(f, without_feet.frame_time_s) - junction_times_s[k]) - window_s;
        const double u = ramp_s > 0.0 ? std::clamp(off / ramp_s, 0.0, 1.0) : (off > 0.0 ? 1.0 : 0.0);
        const double eased = out.ik_factor[k] + (1.0 - out.ik_factor[k]) * u * u * (3.0 - 2.0 * u);
        scale[static_cast<std::size_t>(f)] = std::min(scale[static_cast<std::size_t>(f)], eased);
      }
    }
    std::vector<motion::FootGoals> scaled = goals;
    for (motion::FootGoals& foot : scaled)
      for (std::size_t f = 0; f < foot.weight.size() && f < scale.size(); ++f) foot.weight[f] *= scale[f];
    out.motion = motion::pin_feet(without_feet, scaled, up).motion;
    out.ratios = ratios_of(out.motion);
  }
  return out;
}

}  // namespace cadence::sync

