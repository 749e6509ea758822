#include "sync/synth/dance.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <iomanip>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/units.h"
#include "motion/fk.h"
#include "motion/skeleton.h"
#include "sync/eval/alignment.h"
#include "sync/eval/metrics.h"
#include "sync/synth/blend.h"
#include "sync/synth/foot_ik.h"
#include "sync/synth/render.h"

namespace cadence::sync {

namespace {

// Beat times of a clip retargeted with its first `dropped_frames` frames left out: moved earlier by
// them, those before the new frame 0 dropped (half a frame of tolerance).
std::vector<double> beats_after_dropped_frames(std::vector<double> beat_times_s, int dropped_frames, double frame_time_s) {
  if (dropped_frames == 0) return beat_times_s;
  const double shift_s = frames_to_seconds(dropped_frames, frame_time_s);
  std::vector<double> out;
  for (double t : beat_times_s)
    if (t - shift_s > -0.5 * frame_time_s) out.push_back(std::max(0.0, t - shift_s));
  return out;
}

}  // namespace

ClipDatabase select_usable_clips(std::vector<ClipInput> inputs, const motion::Motion* rig,
                                 const motion::JointMap& joint_map) {
  ClipDatabase db;
  const bool rig_given = rig != nullptr;
  std::string reference_name;
  // Clips in the order they are taken: the clip giving the output skeleton first.
  std::vector<std::size_t> order;
  if (rig != nullptr) {
    db.skeleton = rig->skeleton;
    reference_name = "the --skeleton file";
  } else {
    std::vector<std::string> keys;
    std::vector<std::size_t> beat_counts;
    for (const ClipInput& in : inputs) {
      keys.push_back(rig_key(in.motion.skeleton.names));
      beat_counts.push_back(in.beat_times_s.size());
    }
    const RigChoice choice = rig_with_most_beats(keys, beat_counts);
    if (choice.clip < inputs.size()) {
      rig = &inputs[choice.clip].motion;  // inputs' motions are not moved from below
      db.skeleton = rig->skeleton;
      reference_name = inputs[choice.clip].name;
      std::ostringstream msg;
      msg << "output skeleton: the rig of " << reference_name << " (" << db.skeleton.joint_count()
          << " joints), whose usable clips hold " << choice.beats << " motion beats, the most of " << choice.rigs
          << (choice.rigs == 1 ? " rig" : " rigs") << " (--skeleton picks another)";
      db.skeleton_choice = msg.str();
    }
  }
  // The first clip on the output rig with enough beats leads (for the chosen rig: the choice's clip).
  const std::string output_key = rig_key(db.skeleton.names);
  for (std::size_t i = 0; i < inputs.size() && order.empty() && !reference_name.empty(); ++i)
    if (inputs[i].beat_times_s.size() >= kMinClipBeats && rig_key(inputs[i].motion.skeleton.names) == output_key)
      order.push_back(i);
  for (std::size_t i = 0; i < inputs.size(); ++i)
    if (order.empty() || i != order.front()) order.push_back(i);
  if (!reference_name.empty()) check_joint_map_outputs(joint_map, db.skeleton);
  bool joint_map_used = false;
  std::vector<std::string> rig_keys;
  for (std::size_t i : order) {
    ClipInput& in = inputs[i];
    if (in.beat_times_s.size() < kMinClipBeats) {
      db.warnings.push_back(too_few_beats_warning(in.name, in.beat_times_s.size()));
      continue;
    }
    if (reference_name.empty()) continue;
    std::optional<motion::Motion> on_output = retarget_by_name(in.motion, db.skeleton);
    const bool retargeted = !on_output;
    if (retargeted) {
      const bool use_map = joint_map_applies(joint_map, in.motion.skeleton);
      joint_map_used = joint_map_used || use_map;
      const motion::JointMapping mapping =
          motion::map_joints(in.motion.skeleton, db.skeleton, use_map ? joint_map : motion::JointMap{});
      if (!mapping.maps()) {
        db.warnings.push_back(unmappable_rig_warning(in.name, reference_name, mapping));
        continue;
      }
      motion::RetargetResult result = motion::retarget(in.motion, *rig, mapping);
      in.beat_times_s = beats_after_dropped_frames(std::move(in.beat_times_s), result.first_source_frame,
                                                   in.motion.frame_time_s);
      if (in.beat_times_s.size() < kMinClipBeats) {
        db.warnings.push_back(too_few_beats_warning(in.name, in.beat_times_s.size()));
        continue;
      }
      // The index's energies are in the source rig's units; the planner compares clips on the output's.
      in.energy_per_beat.clear();
      on_output = std::move(result.motion);
    }
    const std::string key = rig_key(in.motion.skeleton.names);
    auto rig_it = std::find(rig_keys.begin(), rig_keys.end(), key);
    if (rig_it == rig_keys.end()) {
      rig_keys.push_back(key);
      const std::string family = motion::find_joint_roles(in.motion.skeleton).family;
      db.rigs.push_back(std::to_string(in.motion.skeleton.joint_count()) + "-joint " + (family.empty() ? "" : family + " ") +
                        "rig of " + in.name);
      rig_it = rig_keys.end() - 1;
    }
    BeatClip clip{std::move(in.name), repair_rotation_glitches(*on_output), std::move(in.beat_times_s),
                  std::move(in.energy_per_beat)};
    clip.beat_confidence = in.beat_confidence;
    clip.source_rig = static_cast<int>(rig_it - rig_keys.begin());
    clip.retargeted = retargeted;
    if (!retargeted) clip.contacts = std::move(in.contacts);
    if (clip.energy_per_beat.size() + 1 != clip.beat_times_s.size()) clip.energy_per_beat = compute_beat_energy(clip);
    db.clips.push_back(std::move(clip));
  }
  if (!joint_map.entries.empty() && !joint_map_used)
    db.warnings.push_back(joint_map.path + ": the joint map applies to no clip of another rig (none holds all of its source joints)");
  if (db.clips.empty()) {
    // Name why (the first few skipped clips): the caller gets no database to print the warnings of.
    std::string reasons;
    const std::size_t shown = std::min<std::size_t>(db.warnings.size(), 3);
    for (std::size_t k = 0; k < shown; ++k) reasons += "; " + db.warnings[k];
    if (db.warnings.size() > shown) reasons += "; and " + std::to_string(db.warnings.size() - shown) + " more";
    throw Error("no usable clips: the database has no clip with at least 2 motion beats" +
                std::string(rig_given ? " that maps onto the --skeleton file" : "") + reasons);
  }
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

std::string rig_usage_summary(const ClipDatabase& database, const std::vector<int>* used) {
  std::set<int> rigs;
  int retargeted = 0;
  for (std::size_t c = 0; c < database.clips.size(); ++c) {
    if (used != nullptr && std::find(used->begin(), used->end(), static_cast<int>(c)) == used->end()) continue;
    rigs.insert(database.clips[c].source_rig);
    if (database.clips[c].retargeted) ++retargeted;
  }
  std::ostringstream s;
  s << rigs.size() << (rigs.size() == 1 ? " rig" : " rigs") << ", " << retargeted << " retargeted onto the output skeleton";
  return s.str();
}

namespace {

std::vector<int> used_clips(const DancePlan& plan) {
  std::vector<int> clips;
  for (const PlanSegment& seg : plan.segments) clips.push_back(seg.clip);
  return clips;
}

}  // namespace

int source_frame_at(const RenderedSegment& segment, const motion::Motion& clip, double output_s) {
  const double source_s = std::clamp(map_time(segment.map, output_s), 0.0, clip.duration_s());
  return static_cast<int>(std::lround(seconds_to_frames(source_s, clip.frame_time_s)));
}

// Relative difference of transition costs below which two jumps between the same clips count as one.
constexpr double kSameJumpTolerance = 0.01;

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
    return junction_reference_p99(std::move(values));
  };

  // A junction is offending when its ratio is above the bound (a bound of 0 is not checked).
  auto offends = [&](double ratio) {
    return options.max_junction_acceleration_ratio > 0.0 && ratio > options.max_junction_acceleration_ratio;
  };
  auto meets_bound = [&](const DanceResult& dance) {
    return std::none_of(dance.junction_acceleration_ratio.begin(), dance.junction_acceleration_ratio.end(), offends);
  };

  // One search: plan on `graph`, render, measure the junctions, and plan again without the offending
  // jumps until the bound holds, max_replans is reached or no plan remains.
  auto search = [&](BeatGraph graph, const PlanOptions& plan_options) {
    DanceResult best;
    bool have_best = false;
    auto finish = [&](DanceResult result) {
      result.graph = std::move(graph);
      return result;
    };
    for (int attempt = 0;; ++attempt) {
      DanceResult result;
      try {
        result.plan = plan_dance(graph, music, plan_options);
      } catch (const ParameterError&) {
        throw;
      } catch (const Error& e) {
        if (!have_best) throw;
        // The removed jumps were the last way through: keep the best plan found.
        best.warnings.push_back("junction bound not met: no plan remains without the offending jumps of " +
                                std::to_string(attempt) + " plans (" + e.what() + "); kept the best plan");
        return finish(std::move(best));
      }
      result.segments = render_segments(database.clips, result.plan, music, plan_options);
      result.blend_windows_s = junction_blend_windows_s(result.plan, result.segments, music, options);
      result.blend_window_s = result.blend_windows_s.empty() ? options.blend_window_s : 0.0;
      for (double w : result.blend_windows_s) result.blend_window_s = std::max(result.blend_window_s, w);
      for (std::size_t i = 1; i < result.segments.size(); ++i)
        result.junction_times_s.push_back(result.segments[i].start_s + 0.5 * result.blend_windows_s[i - 1]);
      RenderedDance rendered = render_dance(database, result.plan, music, result.segments, result.blend_windows_s, options);
      result.motion = std::move(rendered.motion);
      result.foot_moves = std::move(rendered.foot_moves);
      result.replans = attempt;

      // The junction acceleration ratio (sync/eval/metrics.h), as the alignment check measures it on the
      // written BVH. The re-plans judge the junctions without the foot IK, whose correction is then bounded
      // where it alone crosses the bound (foot_ik.h bound_foot_correction).
      std::vector<std::size_t> offending;
      result.junction_window_s = 0.5 * result.blend_window_s;
      result.source_p99_acceleration = source_p99(result.plan);
      if (!result.junction_times_s.empty() && result.motion.frame_count() >= 3) {
        const auto ratios_of = [&](const motion::Motion& m) {
          return measure_junction_acceleration(motion::forward_kinematics(m), m.frame_time_s, result.junction_times_s,
                                               result.junction_window_s, result.source_p99_acceleration)
              .ratio_per_junction;
        };
        const bool held = !rendered.foot_goals.empty();
        const std::vector<double> judged = ratios_of(held ? rendered.without_feet : result.motion);
        for (std::size_t k = 0; k < judged.size(); ++k)
          if (offends(judged[k])) offending.push_back(k);
        result.junction_acceleration_ratio = judged;
        if (held) {
          BoundedFeet bounded = bound_foot_correction(
              rendered.without_feet, std::move(result.motion), rendered.foot_goals, database.up, result.junction_times_s,
              result.junction_window_s, options.foot_ik_ease_s, options.max_junction_acceleration_ratio, ratios_of);
          result.motion = std::move(bounded.motion);
          result.junction_acceleration_ratio = std::move(bounded.ratios);
        }
        result.worst_junction_ratio = 0.0;
        for (double r : result.junction_acceleration_ratio)
          if (std::isfinite(r)) result.worst_junction_ratio = std::max(result.worst_junction_ratio, r);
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
      // Take the offending jumps out of the graph and plan again, with every jump between the same two
      // clips whose transition cost is the offending one's (within kSameJumpTolerance): the same pose and
      // velocity mismatch makes the same junction, and regular (periodic) clips hold such a jump at nearly
      // every beat pair, more than max_replans re-plans would take out one by one.
      for (std::size_t k : offending) {
        const PlanSegment& from = result.plan.segments[k];
        const PlanSegment& to = result.plan.segments[k + 1];
        const int s = graph.first_state[static_cast<std::size_t>(from.clip)] + from.source_beats.back();
        const int t = graph.first_state[static_cast<std::size_t>(to.clip)] + to.source_beats.front();
        double cost = std::numeric_limits<double>::infinity();
        for (const BeatGraph::Jump& x : graph.jumps[static_cast<std::size_t>(s)])
          if (x.target == t) cost = x.cost;
        for (int u = graph.first_state[static_cast<std::size_t>(from.clip)]; u < graph.first_state[static_cast<std::size_t>(from.clip) + 1]; ++u) {
          std::vector<BeatGraph::Jump>& jumps = graph.jumps[static_cast<std::size_t>(u)];
          jumps.erase(std::remove_if(jumps.begin(), jumps.end(),
                                     [&](const BeatGraph::Jump& x) {
                                       return (u == s && x.target == t) ||
                                              (graph.clip[static_cast<std::size_t>(x.target)] == to.clip &&
                                               std::abs(x.cost - cost) <= kSameJumpTolerance * cost);
                                     }),
                      jumps.end());
        }
      }
      if (better) {
        best = std::move(result);
        have_best = true;
      }
    }
  };

  // The junction bound is a hard limit and variety a preference: when no plan with the variety term
  // meets the bound, the alignment-only search (variety 0, on the full graph again) is tried, and the
  // dance that meets the bound, else the one with the lower worst junction, is kept.
  DanceResult result = search(graph, options.plan);
  if (!meets_bound(result) && options.plan.variety > 0.0) {
    PlanOptions alignment_only = options.plan;
    alignment_only.variety = 0.0;
    try {
      DanceResult alternative = search(std::move(graph), alignment_only);
      if (meets_bound(alternative) || alternative.worst_junction_ratio < result.worst_junction_ratio) {
        alternative.warnings.insert(alternative.warnings.begin(),
                                    "no plan with variety met the junction bound: planned for alignment only (variety 0)");
        result = std::move(alternative);
      }
    } catch (const ParameterError&) {
      throw;
    } catch (const Error&) {
      // No alignment-only plan either: the varied dance stands.
    }
  }
  result.database = std::move(database);
  return result;
}

std::vector<PlayedFrame> played_frames(const DanceResult& result) {
  std::vector<PlayedFrame> out;
  const auto& segments = result.segments;
  if (segments.empty()) return out;
  const double dt = result.motion.frame_time_s;
  std::size_t k = 0;
  for (int f = 0; f < result.motion.frame_count(); ++f) {
    const double t = frames_to_seconds(f, dt);
    while (k + 1 < segments.size() && t >= segments[k + 1].start_s) ++k;
    const int clip = result.plan.segments[k].clip;
    const double duration = result.graph.clip_duration_s[static_cast<std::size_t>(clip)];
    out.push_back({static_cast<int>(k), clip, std::clamp(map_time(segments[k].map, t), 0.0, duration)});
  }
  return out;
}

VarietyMetrics dance_variety(const DanceResult& result) {
  return measure_variety(played_frames(result), result.motion.frame_time_s, 0.5 * result.motion.frame_time_s);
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
  const std::vector<int> used_list(used.begin(), used.end());
  s << "dance: " << result.plan.segments.size() << " segments from " << used.size() << " of "
    << result.database.clips.size() << " usable clips (" << rig_usage_summary(result.database, &used_list) << "), " << covered << " of "
    << (music.beat_times_s.size() - 1) << " music beat intervals covered, "
    << result.motion.frame_count() << " frames at " << std::setprecision(1) << result.motion.fps() << " fps ("
    << std::setprecision(2) << result.motion.duration_s() << " s)\n";
  s << "speed ratio " << lo << "-" << hi << " (band " << result.plan.min_speed_ratio << "-" << result.plan.max_speed_ratio
    << "), " << result.plan.transitions.size() << " transitions";
  if (worst_beat >= 0)
    s << ", worst transition cost " << std::setprecision(3) << worst << " body heights at beat " << worst_beat << " ("
      << std::setprecision(2) << music.beat_times_s[static_cast<std::size_t>(worst_beat)] << " s)";
  s << "\n";
  const VarietyMetrics v = dance_variety(result);
  s << "variety: " << v.distinct_clips << " distinct clips, top clip " << v.top_clip_share << " of the output";
  if (v.top_clip >= 0) s << " (" << result.database.clips[static_cast<std::size_t>(v.top_clip)].name << ")";
  s << ", " << v.repeated_source_share << " of frames re-play source frames, longest repeat " << std::setprecision(1)
    << v.longest_repeat_s << " s; " << result.plan.band.clips_in_band << " clips with " << result.plan.band.source_s_in_band
    << " s of source in the speed band for " << result.plan.band.music_s << " s of music, variety weight "
    << std::setprecision(2) << result.plan.variety_weight << "\n";
  if (!music.sections.empty()) {
    const JunctionPlacement placement = junction_placement(result.plan, music);
    int repeats = 0;
    for (const MusicSection& sec : music.sections) repeats += sec.repeat_of >= 0 ? 1 : 0;
    s << "structure: " << music.sections.size() << " sections (" << repeats << " repeats, "
      << result.plan.repeated_sections.size() << " danced as their first occurrence), " << placement.on_bar_starts
      << " of " << result.plan.transitions.size() << " junctions on bar starts, " << placement.on_section_starts
      << " on section starts\n";
  }
  if (!result.plan.transitions.empty())
    s << "worst junction acceleration ratio " << result.worst_junction_ratio << " (peak joint acceleration / the source clips' p99) after " << result.replans
      << (result.replans == 1 ? " re-plan" : " re-plans") << "; blend windows " << std::setprecision(2)
      << *std::min_element(result.blend_windows_s.begin(), result.blend_windows_s.end()) << "-" << result.blend_window_s
      << " s\n";
  return s.str();
}

}  // namespace cadence::sync
