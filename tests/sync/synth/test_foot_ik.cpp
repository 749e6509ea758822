// The renderer's leg-IK stage (sync/synth/foot_ik.h, DanceOptions::foot_ik): a foot planted in every
// clip stays planted through the dance's blends and time warps, a foot that cannot reach moves the root,
// and the knee bends smoothly on its own side.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "motion/annotation.h"
#include "motion/bvh.h"
#include "motion/fk.h"
#include "motion/synthetic_legs.h"
#include "sync/io/clip_database.h"
#include "sync/io/plan_file.h"
#include "sync/synth/dance.h"
#include "sync/synth/foot_ik.h"
#include "sync/synth/render.h"
#include "sync/synthetic.h"
#include "test_support.h"

using namespace cadence;
using namespace cadence::sync;

namespace {

constexpr int kRoot = 0, kLeftHip = 1, kLeftKnee = 2, kLeftAnkle = 3, kRightHip = 5;
constexpr double kFps = 60.0;

Eigen::Matrix3d about(double angle_rad, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(angle_rad, axis).toRotationMatrix();
}

// The biped (tests/motion/synthetic_legs.h) standing on its slightly bent left leg, whose foot never
// moves and stays flat, while the right leg swings forward and back once per two beats (beats at
// phase + k * period). `stance_rad` abducts the left hip, so the planted foot stands at another place
// under the body in each clip: aligning the clips' roots at a junction and mixing their poses then
// slides it unless something holds it. `root_raise` lifts the whole body (the planted foot with it).
ClipInput stance_clip(const std::string& name, double period, double duration, double phase, double stance_rad,
                      double root_raise = 0.0) {
  constexpr double kBend = 0.12;  // thigh forward, shin back: the knee points forward (+Z)
  ClipInput in;
  in.name = name;
  in.motion = test::still_clip(test::biped(), static_cast<int>(std::lround(duration * kFps)) + 1, 1.0 / kFps);
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), z = Eigen::Vector3d::UnitZ();
  for (int f = 0; f < in.motion.frame_count(); ++f) {
    const double t = f / kFps;
    in.motion.channels(f, 1) = root_raise;  // root Yposition
    test::set_rotation(in.motion, f, kLeftHip, about(stance_rad, z) * about(-kBend, x));
    test::set_rotation(in.motion, f, kLeftKnee, about(2.0 * kBend, x));
    test::set_rotation(in.motion, f, kLeftAnkle, about(-kBend, x) * about(-stance_rad, z));
    const double swing = 0.5 * std::cos(std::numbers::pi * (t - phase) / period);
    test::set_rotation(in.motion, f, kRightHip, about(swing, x));
  }
  in.beat_times_s = test::swing_beats(period, duration, phase);
  return in;
}

// Three 8 s stance clips whose planted left foot stands at three places under the body.
std::vector<ClipInput> three_stances() {
  return {stance_clip("a.bvh", 0.50, 8.0, 0.1, 0.0), stance_clip("b.bvh", 0.52, 8.0, 0.2, 0.12),
          stance_clip("c.bvh", 0.48, 8.0, 0.0, -0.12)};
}

MusicBeats steady_music(double period_s, int beats) {
  MusicBeats music;
  for (int i = 0; i < beats; ++i) {
    music.beat_times_s.push_back(0.4 + period_s * i);
    music.strength.push_back(i % 4 == 0 ? 1.0 : 0.5);
  }
  music.duration_s = music.beat_times_s.back() + 0.5;
  return music;
}

// The largest distance the left ankle travels from where it is in the first frame, m.
double left_ankle_travel(const motion::Motion& m) {
  const motion::PointMatrix p = motion::forward_kinematics(m);
  double worst = 0.0;
  for (int f = 0; f < m.frame_count(); ++f)
    worst = std::max(worst, (test::point_of(p, f, kLeftAnkle) - test::point_of(p, 0, kLeftAnkle)).norm());
  return worst;
}

std::set<int> clips_played(const DanceResult& r) {
  std::set<int> out;
  for (const PlanSegment& s : r.plan.segments) out.insert(s.clip);
  return out;
}

bool same_plan(const DanceResult& a, const DanceResult& b) {
  if (a.plan.segments.size() != b.plan.segments.size()) return false;
  for (std::size_t i = 0; i < a.plan.segments.size(); ++i) {
    const PlanSegment &x = a.plan.segments[i], &y = b.plan.segments[i];
    if (x.clip != y.clip || x.music_beats != y.music_beats || x.source_beats != y.source_beats) return false;
  }
  return true;
}

// The dance of `inputs` to `music` without and with the foot IK (options otherwise as given).
std::pair<DanceResult, DanceResult> dance_without_and_with_ik(const std::vector<ClipInput>& inputs, const MusicBeats& music,
                                                              DanceOptions options) {
  options.foot_ik = false;
  DanceResult without = synthesize_dance(select_usable_clips(inputs), music, options);
  options.foot_ik = true;
  return {std::move(without), synthesize_dance(select_usable_clips(inputs), music, options)};
}

// The left knee over a motion: its straightest interior angle, its largest change per frame (rad) and
// the smallest offset of the knee from the hip-ankle line along the character's forward (+Z: no clip
// turns), m.
struct KneeTrack {
  double straightest = 0.0, largest_step = 0.0, least_forward = 1.0;
};
KneeTrack left_knee_track(const motion::Motion& m) {
  const motion::PointMatrix p = motion::forward_kinematics(m);
  KneeTrack out;
  double previous = 0.0;
  for (int f = 0; f < m.frame_count(); ++f) {
    const Eigen::Vector3d hip = test::point_of(p, f, kLeftHip), knee = test::point_of(p, f, kLeftKnee),
                          ankle = test::point_of(p, f, kLeftAnkle);
    const double angle = std::acos(std::clamp((hip - knee).normalized().dot((ankle - knee).normalized()), -1.0, 1.0));
    const Eigen::Vector3d line = (ankle - hip).normalized();
    out.least_forward = std::min(out.least_forward, ((knee - hip) - (knee - hip).dot(line) * line).z());
    out.straightest = std::max(out.straightest, angle);
    if (f > 0) out.largest_step = std::max(out.largest_step, std::abs(angle - previous));
    previous = angle;
  }
  return out;
}

}  // namespace

TEST_CASE("with foot IK a foot planted in every clip stays within 1 cm through the blends", "[sync][dance][foot_ik]") {
  const std::vector<ClipInput> inputs = three_stances();
  const MusicBeats music = steady_music(0.5, 40);
  DanceOptions options;
  options.plan.seed = 1;
  options.pin_feet = false;  // the junctions' root shift off: what the IK does by itself
  options.foot_ik = false;
  const DanceResult without = synthesize_dance(select_usable_clips(inputs), music, options);
  options.foot_ik = true;
  const DanceResult with = synthesize_dance(select_usable_clips(inputs), music, options);
  options.pin_feet = true;
  const DanceResult both = synthesize_dance(select_usable_clips(inputs), music, options);
  REQUIRE(clips_played(with).size() > 1);
  REQUIRE(same_plan(with, without));
  const double slide = left_ankle_travel(without.motion), held = left_ankle_travel(with.motion);
  INFO("left ankle travel without IK " << slide << " m, with IK " << held << " m, with IK and the root shift "
                                       << left_ankle_travel(both.motion) << " m");
  CHECK(slide > 0.02);  // the blends do slide it
  CHECK(held < 0.01);
  CHECK(left_ankle_travel(both.motion) < 0.01);

  SECTION("the knee bends continuously, forward, never past straight") {
    const KneeTrack knee = left_knee_track(with.motion);
    const double straightest = knee.straightest, largest_step = knee.largest_step, least_forward = knee.least_forward;
    INFO("straightest knee " << straightest << " rad, largest change per frame " << largest_step
                             << " rad, smallest forward offset " << least_forward << " m");
    CHECK(straightest < std::numbers::pi - 0.02);
    CHECK(largest_step < 0.02);  // 1.2 rad/s at 60 fps: no flip
    CHECK(least_forward > 0.0);
  }
  SECTION("a negative ease is refused") {
    options.foot_ik_ease_s = -1.0;
    CHECK_THROWS_WITH(synthesize_dance(select_usable_clips(inputs), music, options), Catch::Contains("foot_ik_ease_s"));
  }
}

TEST_CASE("with foot IK a planted foot that the leg cannot reach lowers the root", "[sync][dance][foot_ik]") {
  // Clip a stands 6 cm higher than clip b (on a 6 cm higher floor). The left foot is in contact all
  // through the dance, so it is held where the first segment, from clip b, has it: 6 cm below where
  // a's nearly straight leg (knee at 166 degrees) reaches.
  std::vector<ClipInput> inputs;
  inputs.push_back(stance_clip("a.bvh", 0.50, 8.0, 0.1, 0.0, 0.06));
  inputs.push_back(stance_clip("b.bvh", 0.52, 8.0, 0.2, 0.0));
  const MusicBeats music = steady_music(0.5, 40);
  DanceOptions options;
  options.plan.seed = 1;
  options.plan.transition_weight = 0.0;  // junctions between the two stances, however different
  options.plan.variety = 1.0;
  const auto [without, with] = dance_without_and_with_ik(inputs, music, options);
  REQUIRE(clips_played(with).size() == 2);
  REQUIRE(same_plan(with, without));
  REQUIRE(with.database.clips[static_cast<std::size_t>(with.plan.segments.front().clip)].name == "b.bvh");
  double lowered = 0.0, raised = 0.0;
  for (int f = 0; f < with.motion.frame_count(); ++f) {
    lowered = std::max(lowered, without.motion.channels(f, 1) - with.motion.channels(f, 1));
    raised = std::max(raised, with.motion.channels(f, 1) - without.motion.channels(f, 1));
  }
  INFO("root lowered by up to " << lowered << " m, raised by up to " << raised << " m; left ankle travel "
                                << left_ankle_travel(with.motion) << " m, without IK " << left_ankle_travel(without.motion) << " m");
  CHECK(left_ankle_travel(without.motion) > 0.05);
  CHECK(lowered > 0.05);
  CHECK(lowered < 0.07);
  CHECK(raised < 1e-9);
  CHECK(left_ankle_travel(with.motion) < 0.01);
}

namespace {

// stance_clip whose left foot also lifts (hip and knee flexed, up to about 10 cm) for lift_s of every
// cycle_s, from phase_s on: between lifts it stands where the clip's stance puts it.
ClipInput stepping_clip(const std::string& name, double period, double duration, double phase, double stance_rad,
                        double cycle_s, double lift_s, double phase_s) {
  ClipInput in = stance_clip(name, period, duration, phase, stance_rad);
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), z = Eigen::Vector3d::UnitZ();
  constexpr double kBend = 0.12;
  for (int f = 0; f < in.motion.frame_count(); ++f) {
    const double u = std::fmod(f / kFps - phase_s + 100.0 * cycle_s, cycle_s) / lift_s;
    if (u >= 1.0) continue;
    const double lift = 0.5 * std::sin(std::numbers::pi * u);
    test::set_rotation(in.motion, f, kLeftHip, about(stance_rad, z) * about(-kBend - lift, x));
    test::set_rotation(in.motion, f, kLeftKnee, about(2.0 * (kBend + lift), x));
    test::set_rotation(in.motion, f, kLeftAnkle, about(-kBend - lift, x) * about(-stance_rad, z));
  }
  return in;
}

// Ground-plane (XZ) positions of the left ankle, per frame.
std::vector<Eigen::Vector3d> left_ankle_on_ground(const motion::Motion& m) {
  const motion::PointMatrix p = motion::forward_kinematics(m);
  std::vector<Eigen::Vector3d> out;
  for (int f = 0; f < m.frame_count(); ++f) {
    Eigen::Vector3d a = test::point_of(p, f, kLeftAnkle);
    a.y() = 0.0;
    out.push_back(a);
  }
  return out;
}

// Largest speed of a path over frames [first, last] (each against the frame before it), m/s.
double largest_speed(const std::vector<Eigen::Vector3d>& path, int first, int last) {
  double worst = 0.0;
  for (int f = std::max(first, 1); f <= std::min<int>(last, static_cast<int>(path.size()) - 1); ++f)
    worst = std::max(worst, (path[static_cast<std::size_t>(f)] - path[static_cast<std::size_t>(f - 1)]).norm() * kFps);
  return worst;
}

std::vector<Eigen::Vector3d> difference(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  std::vector<Eigen::Vector3d> out;
  for (std::size_t i = 0; i < a.size(); ++i) out.push_back(a[i] - b[i]);
  return out;
}

}  // namespace

TEST_CASE("a foot the two clips of a junction put at different places slides over its contact or is released",
          "[sync][dance][foot_ik][foot_moves]") {
  // The left foot stands at three places 10 cm apart in the three clips and lifts for 0.3 s every 2 s,
  // so a junction inside a stance asks it to move by up to about 10 cm within a contact of up to 1.7 s.
  std::vector<ClipInput> inputs;
  inputs.push_back(stepping_clip("a.bvh", 0.50, 8.0, 0.1, 0.0, 2.0, 0.3, 0.3));
  inputs.push_back(stepping_clip("b.bvh", 0.52, 8.0, 0.2, 0.12, 2.0, 0.3, 0.9));
  inputs.push_back(stepping_clip("c.bvh", 0.48, 8.0, 0.0, -0.12, 2.0, 0.3, 0.5));
  const MusicBeats music = steady_music(0.5, 40);
  DanceOptions options;
  options.plan.seed = 1;
  options.plan.variety = 1.0;
  options.max_junction_acceleration_ratio = 0.0;  // one plan for every setting below
  options.pin_feet = false;  // the junctions' root shift would carry the stance over by itself
  options.foot_slide_max_m_s = 0.3;
  const DanceResult slid = synthesize_dance(select_usable_clips(inputs), music, options);
  options.foot_slide_max_m_s = 0.0;
  const DanceResult released = synthesize_dance(select_usable_clips(inputs), music, options);
  options.foot_ik = false;
  const DanceResult free = synthesize_dance(select_usable_clips(inputs), music, options);
  options.foot_ik = true;
  REQUIRE(clips_played(slid).size() > 1);
  REQUIRE(same_plan(slid, released));
  REQUIRE(same_plan(slid, free));
  REQUIRE(slid.foot_moves.size() == released.foot_moves.size());
  REQUIRE(free.foot_moves.empty());
  // Where the IK puts the ankle against where the incoming clip has it.
  const std::vector<Eigen::Vector3d> material = left_ankle_on_ground(free.motion), slid_path = left_ankle_on_ground(slid.motion);
  const std::vector<Eigen::Vector3d> slid_gap = difference(slid_path, material),
                                     released_gap = difference(left_ankle_on_ground(released.motion), material);
  int slides = 0;
  for (std::size_t i = 0; i < slid.foot_moves.size(); ++i) {
    const JunctionFootMove& s = slid.foot_moves[i];
    const JunctionFootMove& r = released.foot_moves[i];
    INFO("transition " << s.transition << " " << s.foot << ": " << s.move << " " << s.distance_m << " m over "
                       << s.over_s << " s at " << s.speed_m_s << " m/s");
    CHECK(s.transition >= 0);
    CHECK(s.transition < static_cast<int>(slid.plan.transitions.size()));
    CHECK(r.transition == s.transition);
    CHECK(r.move != "slide");
    if (s.move == "none") CHECK(s.distance_m < 0.01);
    if (s.move != "slide") continue;
    ++slides;
    CHECK(r.move == "release");
    CHECK(s.distance_m >= 0.01);
    CHECK(s.speed_m_s <= 0.3);
    CHECK(s.speed_m_s == Approx(s.distance_m / s.over_s));
    // In contact the foot moves at about the slide's constant speed (the material's own foot is still) and
    // ends the contact where the incoming clip has it; released instead, it ends the contact the whole
    // distance away and is set down within the ease after it.
    const int first = static_cast<int>(std::lround(s.start_s * kFps));
    const int last = first + static_cast<int>(std::lround(s.over_s * kFps));
    const int ease = static_cast<int>(std::lround(options.foot_ik_ease_s * kFps));
    const double in_contact = largest_speed(slid_path, first + 1, last);
    const double slid_end = slid_gap[static_cast<std::size_t>(last)].norm();
    const double released_end = released_gap[static_cast<std::size_t>(last)].norm();
    const double slid_after = largest_speed(slid_gap, last + 1, last + ease + 1);
    const double released_after = largest_speed(released_gap, last + 1, last + ease + 1);
    INFO("ankle ground speed in contact " << in_contact << " m/s; off the incoming clip's place at the contact's end: slid "
                                          << slid_end << " m, released " << released_end << " m; set down at up to "
                                          << slid_after << " / " << released_after << " m/s");
    CHECK(in_contact <= 1.5 * s.speed_m_s + 0.02);
    CHECK(slid_end < 0.002);
    CHECK(released_end > 0.5 * s.distance_m);
    CHECK(slid_after < 0.01);
    CHECK(released_after > 0.5 * s.distance_m / options.foot_ik_ease_s);
  }
  CHECK(slides >= 1);

  SECTION("the plan JSON names the move of each foot held across a junction") {
    const nlohmann::json plan = nlohmann::json::parse(dance_plan_json(slid, music, PlanJsonContext{}));
    std::size_t listed = 0;
    for (const nlohmann::json& t : plan.at("transitions")) {
      for (const nlohmann::json& m : t.at("foot_moves")) {
        CHECK(m.at("foot").get<std::string>() == "lankle");
        CHECK(std::set<std::string>{"none", "slide", "release", "held to the end"}.count(m.at("move").get<std::string>()) == 1);
        ++listed;
      }
    }
    CHECK(listed == slid.foot_moves.size());
  }
  SECTION("a negative slide speed is refused") {
    options.foot_slide_max_m_s = -0.1;
    CHECK_THROWS_WITH(synthesize_dance(select_usable_clips(inputs), music, options), Catch::Contains("foot_slide_max_m_s"));
  }
}

namespace {

// stance_clip whose left leg swings sideways (hip abduction 0.3 +- 0.3 rad, period_s) all clip long:
// never slow enough for a contact (only at the turns, for far less than a contact's minimum).
ClipInput swinging_leg_clip(const std::string& name, double period, double duration, double phase, double period_s) {
  ClipInput in = stance_clip(name, period, duration, phase, 0.0);
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), z = Eigen::Vector3d::UnitZ();
  constexpr double kBend = 0.12;
  for (int f = 0; f < in.motion.frame_count(); ++f) {
    const double abduct = 0.3 - 0.3 * std::cos(2.0 * std::numbers::pi * f / kFps / period_s);
    test::set_rotation(in.motion, f, kLeftHip, about(abduct, z) * about(-kBend, x));
    test::set_rotation(in.motion, f, kLeftAnkle, about(-kBend, x) * about(-abduct, z));
  }
  return in;
}

}  // namespace

TEST_CASE("with foot IK a foot standing in one clip of a blend only is held while that clip dominates",
          "[sync][dance][foot_ik][carried]") {
  // The left foot stands in a.bvh and swings sideways along the ground in b.bvh: in a blend between them
  // the mix slides it; the IK holds it where the standing clip has it while that clip weighs more.
  std::vector<ClipInput> inputs;
  inputs.push_back(stance_clip("a.bvh", 0.50, 8.0, 0.1, 0.0));
  inputs.push_back(swinging_leg_clip("b.bvh", 0.52, 8.0, 0.2, 0.6));
  const MusicBeats music = steady_music(0.5, 40);
  DanceOptions options;
  options.plan.seed = 1;
  options.plan.transition_weight = 0.0;  // junctions between the two, however different
  options.plan.variety = 1.0;
  options.max_junction_acceleration_ratio = 0.0;  // one plan with and without the IK
  options.pin_feet = false;
  const auto [without, with] = dance_without_and_with_ik(inputs, music, options);
  REQUIRE(clips_played(with).size() == 2);
  REQUIRE(same_plan(with, without));
  const std::vector<Eigen::Vector3d> free_path = left_ankle_on_ground(without.motion), held_path = left_ankle_on_ground(with.motion);
  RenderGrid grid;
  grid.dt = 1.0 / kFps;
  grid.frames = with.motion.frame_count();
  grid.ground = ground_frame(with.database.up);
  grid.window.assign(with.segments.size() + 1, 0.0);
  for (std::size_t k = 1; k < with.segments.size(); ++k) grid.window[k] = with.blend_windows_s[k - 1];
  const std::vector<FrameMix> mixes = frame_mixes(with.segments, grid);
  // Per junction between the two clips: the ankle's largest ground speed over the blend frames in which
  // the standing clip weighs at least 3/4, without and with the IK.
  std::map<std::size_t, std::pair<double, double>> speeds;
  for (int f = 1; f < grid.frames; ++f) {
    const FrameMix& m = mixes[static_cast<std::size_t>(f)];
    const int outgoing = with.plan.segments[m.a].clip, incoming = with.plan.segments[m.b].clip;
    if (m.a == m.b || outgoing == incoming || !(m.w > 0.0 && m.w < 1.0)) continue;
    const bool outgoing_stands = with.database.clips[static_cast<std::size_t>(outgoing)].name == "a.bvh";
    if ((outgoing_stands ? 1.0 - m.w : m.w) < 0.75) continue;
    const std::size_t i = static_cast<std::size_t>(f);
    std::pair<double, double>& s = speeds[m.b];
    s.first = std::max(s.first, (free_path[i] - free_path[i - 1]).norm() * kFps);
    s.second = std::max(s.second, (held_path[i] - held_path[i - 1]).norm() * kFps);
  }
  for (const auto& [junction, s] : speeds) {
    INFO("junction " << junction << ": the ankle's ground speed up to " << s.first << " m/s without IK, " << s.second
                     << " m/s with it");
    CHECK(s.first > 0.05);
    CHECK(s.second < 0.1 * s.first);
  }
  // Once each blend is over (and the ease after it), the foot is where the clip played there has it.
  for (std::size_t k = 1; k < with.segments.size(); ++k) {
    const int after = static_cast<int>(std::ceil((with.segments[k].start_s + with.blend_windows_s[k - 1] +
                                                  options.foot_ik_ease_s) * kFps)) + 1;
    if (after >= grid.frames) continue;
    const std::size_t i = static_cast<std::size_t>(after);
    const bool incoming_stands = with.database.clips[static_cast<std::size_t>(with.plan.segments[k].clip)].name == "a.bvh";
    INFO("junction " << k << ": the foot " << (held_path[i] - free_path[i]).norm() << " m from the mix after the blend");
    if (!incoming_stands) CHECK((held_path[i] - free_path[i]).norm() < 0.002);
  }
  const std::size_t blends = speeds.size();
  CHECK(blends >= 2);
  // The knee stays on its side (forward, +Z), never straightens, and bends at most 0.2 rad per frame (12
  // rad/s) where the IK gives the foot back over the ease (without IK this knee does not bend at all).
  const KneeTrack knee = left_knee_track(with.motion);
  const double straightest = knee.straightest, largest_step = knee.largest_step, least_forward = knee.least_forward;
  INFO("straightest knee " << straightest << " rad, largest change per frame " << largest_step
                           << " rad, smallest forward offset " << least_forward << " m");
  CHECK(straightest < std::numbers::pi - 0.02);
  CHECK(largest_step < 0.2);
  CHECK(least_forward > 0.0);
}

TEST_CASE("the dance reads the clips' contacts from the index, the same as it detects them", "[sync][foot_ik][contacts]") {
  test::TempDir dir;
  const std::vector<ClipInput> inputs = {stance_clip("a.bvh", 0.5, 6.0, 0.1, 0.0), stance_clip("b.bvh", 0.55, 6.0, 0.2, 0.12)};
  for (const ClipInput& in : inputs) motion::write_bvh(in.motion, dir / in.name);
  const motion::AnnotateResult annotated = motion::annotate_directory(dir.path);
  REQUIRE(annotated.index.clips.size() == 2);
  const ClipDatabase db = load_clip_database(dir.path, annotated.index);
  REQUIRE(db.clips.size() == 2);
  const std::vector<motion::LegChain> legs = motion::find_legs(db.skeleton);
  REQUIRE(legs.size() == 2);
  const double scale = motion::metres_per_unit(db.skeleton, legs);
  for (const BeatClip& clip : db.clips) {
    CAPTURE(clip.name);
    REQUIRE(clip.contacts.has_value());
    // The index measures along the clip's own up axis guess: b's abducted stance misleads it (X), and the
    // dance then detects the contacts itself along the database's axis.
    const bool same_up = clip.contacts->up == db.up;
    CHECK(same_up == (clip.name == "a.bvh"));
    CHECK(stored_contacts_apply(clip, db.up, legs, scale) == same_up);
    const ClipContactMasks stored = clip_contact_masks(clip, db.up, legs, scale);
    CHECK(stored.from_index == same_up);
    BeatClip unknown = clip;
    unknown.contacts.reset();
    const ClipContactMasks detected = clip_contact_masks(unknown, db.up, legs, scale);
    CHECK_FALSE(detected.from_index);
    REQUIRE(stored.masks.size() == 2);
    CHECK(stored.masks == detected.masks);
    // The left foot stands all clip long; the right one swings through the stance twice a period.
    CHECK(std::count(stored.masks[0].begin(), stored.masks[0].end(), 1) == clip.motion.frame_count());
    CHECK(std::count(stored.masks[1].begin(), stored.masks[1].end(), 1) < clip.motion.frame_count());
    // Stored contacts measured otherwise are not used.
    CHECK_FALSE(stored_contacts_apply(clip, motion::Axis::Z, legs, scale));
    CHECK_FALSE(stored_contacts_apply(clip, clip.contacts->up, legs, 2.0 * scale));
    CHECK(stored_contacts_apply(clip, clip.contacts->up, legs, scale));
    BeatClip retargeted = clip;
    retargeted.retargeted = true;
    CHECK_FALSE(clip_contact_masks(retargeted, db.up, legs, scale).from_index);
  }
  // The dance is the same whichever way the contacts come.
  ClipDatabase without = db;
  for (BeatClip& clip : without.clips) clip.contacts.reset();
  const MusicBeats music = steady_music(0.5, 20);
  const DanceResult from_index = synthesize_dance(db, music, {});
  const DanceResult detected = synthesize_dance(without, music, {});
  CHECK(same_plan(from_index, detected));
  CHECK(from_index.motion.channels == detected.motion.channels);
}

TEST_CASE("the IK's correction is eased at a junction it alone puts over the bound", "[sync][dance][foot_ik][bound]") {
  const std::vector<ClipInput> inputs = three_stances();
  const MusicBeats music = steady_music(0.5, 40);
  DanceOptions options;
  options.plan.seed = 1;
  options.pin_feet = false;  // the IK alone moves the left foot against the mix
  const DanceResult dance = synthesize_dance(select_usable_clips(inputs), music, options);
  REQUIRE(dance.junction_times_s.size() >= 2);
  const RenderedDance rendered =
      render_dance(dance.database, dance.plan, music, dance.segments, dance.blend_windows_s, options);
  REQUIRE_FALSE(rendered.foot_goals.empty());
  const motion::Motion& plain = rendered.without_feet;
  const double dt = plain.frame_time_s, window_s = 0.1, ramp_s = 0.1;
  // A stand-in for the acceleration ratio: per junction the largest distance the IK moves the left ankle
  // within +-window_s of it, in cm (so the IK's own correction is what crosses the bound).
  const motion::PointMatrix plain_points = motion::forward_kinematics(plain);
  const auto moved_cm = [&](const motion::Motion& m) {
    const motion::PointMatrix p = motion::forward_kinematics(m);
    std::vector<double> out;
    for (double t : dance.junction_times_s) {
      double worst = 0.0;
      for (int f = 0; f < m.frame_count(); ++f)
        if (std::abs(f * dt - t) <= window_s)
          worst = std::max(worst, 100.0 * (test::point_of(p, f, kLeftAnkle) - test::point_of(plain_points, f, kLeftAnkle)).norm());
      out.push_back(worst);
    }
    return out;
  };
  const std::vector<double> full = moved_cm(rendered.motion);
  const std::size_t k = static_cast<std::size_t>(std::max_element(full.begin(), full.end()) - full.begin());
  INFO("the IK moves the left ankle by up to " << full[k] << " cm at junction " << k);
  REQUIRE(full[k] > 1.0);
  const double bound = 0.6 * full[k];
  const BoundedFeet bounded = bound_foot_correction(plain, rendered.motion, rendered.foot_goals, dance.database.up,
                                                    dance.junction_times_s, window_s, ramp_s, bound, moved_cm);
  REQUIRE(bounded.ratios.size() == full.size());
  for (std::size_t j = 0; j < full.size(); ++j) {
    CAPTURE(j, full[j], bounded.ratios[j], bounded.ik_factor[j]);
    CHECK(bounded.ratios[j] <= bound + 1e-9);                         // every junction within the bound
    CHECK((bounded.ik_factor[j] < 1.0) == (full[j] > bound));          // eased only where the IK crossed it
    if (full[j] > bound) CHECK(bounded.ik_factor[j] > 0.0);           // a factor of 1/2 or 1/4 suffices here
  }
  // Away from the eased junctions (beyond their window and ramp, and the root lift's smoothing) the IK
  // is as it was: the held foot stays held.
  const motion::PointMatrix before = motion::forward_kinematics(rendered.motion), after = motion::forward_kinematics(bounded.motion);
  int far_frames = 0;
  for (int f = 0; f < plain.frame_count(); ++f) {
    bool far = true;
    for (std::size_t j = 0; j < full.size(); ++j)
      if (bounded.ik_factor[j] < 1.0 && std::abs(f * dt - dance.junction_times_s[j]) < window_s + ramp_s + 0.25) far = false;
    if (!far) continue;
    ++far_frames;
    CHECK((test::point_of(after, f, kLeftAnkle) - test::point_of(before, f, kLeftAnkle)).norm() < 1e-6);
  }
  CHECK(far_frames > plain.frame_count() / 2);
  // No bound: nothing changes.
  const BoundedFeet unbounded = bound_foot_correction(plain, rendered.motion, rendered.foot_goals, dance.database.up,
                                                      dance.junction_times_s, window_s, ramp_s, 0.0, moved_cm);
  CHECK(unbounded.motion.channels == rendered.motion.channels);
}
