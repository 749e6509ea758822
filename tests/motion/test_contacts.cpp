#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "core/error.h"
#include "motion/contacts.h"
#include "motion/fk.h"
#include "synthetic_legs.h"

using namespace cadence::motion;
using cadence::test::biped;
using cadence::test::BipedSizes;

namespace {

// A synthetic walk on the biped's foot points (Y-up, metres times `units_per_m`): gait period 1 s, each
// foot planted for the first 60 % of its cycle (the right foot half a cycle later) and swinging for
// the rest, 1 m forward with a 12 cm arc. Returns the points; known_contacts gets each foot's planted
// frames.
PointMatrix walk_points(const Skeleton& skeleton, const std::vector<LegChain>& legs, double frame_time_s,
                        double duration_s, double units_per_m, std::vector<std::vector<ContactInterval>>& known) {
  const int frames = static_cast<int>(std::lround(duration_s / frame_time_s)) + 1;
  PointMatrix points = PointMatrix::Zero(frames, 3 * fk_point_count(skeleton));
  constexpr double kPeriod = 1.0, kStance = 0.6, kStride = 1.0, kArc = 0.12;
  known.assign(legs.size(), {});
  for (std::size_t i = 0; i < legs.size(); ++i) {
    const double phase0 = 0.5 * static_cast<double>(i);
    int start = -1;
    for (int f = 0; f < frames; ++f) {
      const double cycles = f * frame_time_s / kPeriod + phase0;
      const double cycle = std::floor(cycles), s = cycles - cycle;
      double forward = cycle * kStride, lift = 0.0;
      const bool planted = s < kStance;
      if (!planted) {
        const double u = (s - kStance) / (1.0 - kStance);
        forward += kStride * 0.5 * (1.0 - std::cos(std::numbers::pi * u));
        lift = kArc * std::sin(std::numbers::pi * u);
      }
      if (planted && start < 0) start = f;
      if (!planted && start >= 0) {
        known[i].push_back({start, f - 1});
        start = -1;
      }
      const double side = i == 0 ? 0.1 : -0.1;
      const Eigen::Vector3d ankle(side, 0.08 + lift, forward), toe = ankle + Eigen::Vector3d(0.0, -0.06, 0.12);
      points.block<1, 3>(f, 3 * legs[i].ankle) = units_per_m * ankle.transpose();
      points.block<1, 3>(f, 3 * legs[i].toe_point) = units_per_m * toe.transpose();
    }
    if (start >= 0) known[i].push_back({start, frames - 1});
  }
  return points;
}

// Every known contact is matched by one detected contact whose ends lie within tolerance_frames; no
// detected contact is left over. Contacts cut by the clip's ends are matched at the inner end only.
void require_matches(const std::vector<ContactInterval>& detected, const std::vector<ContactInterval>& known,
                     int tolerance_frames, int frames) {
  std::ostringstream listing;
  for (const ContactInterval& c : known) listing << " " << c.first_frame << "-" << c.last_frame;
  listing << " | detected";
  for (const ContactInterval& c : detected) listing << " " << c.first_frame << "-" << c.last_frame;
  INFO("known" << listing.str());
  REQUIRE(detected.size() == known.size());
  for (std::size_t c = 0; c < known.size(); ++c) {
    INFO("contact " << c << ": known " << known[c].first_frame << "-" << known[c].last_frame << ", detected "
                    << detected[c].first_frame << "-" << detected[c].last_frame);
    if (known[c].first_frame > 0) CHECK(std::abs(detected[c].first_frame - known[c].first_frame) <= tolerance_frames);
    if (known[c].last_frame < frames - 1) CHECK(std::abs(detected[c].last_frame - known[c].last_frame) <= tolerance_frames);
  }
}

}  // namespace

TEST_CASE("find_legs walks from the lowest End Sites to ankle, knee and hip", "[motion][contacts]") {
  const Skeleton s = biped();
  const std::vector<LegChain> legs = find_legs(s);
  REQUIRE(legs.size() == 2);
  for (const LegChain& leg : legs) {
    const std::string side(1, s.names[static_cast<std::size_t>(leg.ankle)][0]);
    CHECK(s.names[static_cast<std::size_t>(leg.hip)] == side + "hip");
    CHECK(s.names[static_cast<std::size_t>(leg.knee)] == side + "knee");
    CHECK(leg.name == side + "ankle");
    CHECK(s.names[static_cast<std::size_t>(leg.toe_point)] == side + "toe");
  }
  CHECK(legs[0].ankle != legs[1].ankle);
  CHECK(leg_length(s, legs[0]) == Approx(0.87));

  SECTION("without toe joints the toe point is the End Site below the ankle") {
    BipedSizes sizes;
    sizes.toe_joints = false;
    const Skeleton t = biped(sizes);
    const std::vector<LegChain> bare = find_legs(t);
    REQUIRE(bare.size() == 2);
    for (const LegChain& leg : bare) {
      REQUIRE(leg.toe_point >= t.joint_count());
      CHECK(t.end_sites[static_cast<std::size_t>(leg.toe_point - t.joint_count())].parent == leg.ankle);
    }
  }
  SECTION("a chain of short bones has no legs") {
    Skeleton chain;
    chain.names = {"a", "b"};
    chain.parents = {-1, 0};
    chain.offsets = {Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 1, 0)};
    chain.channels = {{ChannelType::Zrotation}, {ChannelType::Zrotation}};
    chain.end_sites = {{1, Eigen::Vector3d(0, 1, 0)}};
    index_channels(chain);
    CHECK(find_legs(chain).empty());
    CHECK_THROWS_AS(metres_per_unit(chain, {}), cadence::ParameterError);
  }
}

TEST_CASE("the scale comes from the leg length, whatever the unit", "[motion][contacts]") {
  const Skeleton metres = biped();
  BipedSizes inch_sizes;
  constexpr double kInchesPerMetre = 1.0 / 0.0254;
  for (double* v : {&inch_sizes.thigh, &inch_sizes.shin, &inch_sizes.ankle_height, &inch_sizes.toe_forward,
                    &inch_sizes.tip_forward, &inch_sizes.hip_width, &inch_sizes.torso})
    *v *= kInchesPerMetre;
  const Skeleton inches = biped(inch_sizes);
  const double m = metres_per_unit(metres, find_legs(metres)), in = metres_per_unit(inches, find_legs(inches));
  CHECK(m == Approx(kReferenceLegLength_m / 0.87));
  CHECK(m / in == Approx(kInchesPerMetre));
}

TEST_CASE("contacts of a synthetic walk are its planted frames", "[motion][contacts]") {
  const Skeleton s = biped();
  const std::vector<LegChain> legs = find_legs(s);
  for (double fps : {30.0, 120.0})
    for (double units_per_m : {1.0, 100.0}) {
      CAPTURE(fps, units_per_m);
      std::vector<std::vector<ContactInterval>> known;
      const double dt = 1.0 / fps;
      const PointMatrix points = walk_points(s, legs, dt, 4.3, units_per_m, known);
      const ClipContacts c = detect_contacts(points, dt, legs, Axis::Y, 1.0 / units_per_m);
      REQUIRE(c.feet.size() == 2);
      CHECK(c.frame_count == points.rows());
      CHECK(c.ground_height == Approx(0.02 * units_per_m).margin(1e-9));  // the toes, planted
      // Boundaries within 70 ms: the speed baseline and the ends of the swing's arc.
      const int tolerance = static_cast<int>(std::ceil(0.07 * fps));
      for (std::size_t i = 0; i < 2; ++i) require_matches(c.feet[i].contacts, known[i], tolerance, c.frame_count);
    }
}

TEST_CASE("contacts are found alike on Y-up metres and Z-up inches", "[motion][contacts]") {
  // Standing still; the left leg swings forward and up between frames 30 and 60 (hip flexion 50 deg,
  // knee 60 deg), so the left foot is off the ground there and the right foot never.
  constexpr int kFrames = 90;
  const auto clip = [&](bool z_up_inches) {
    BipedSizes sizes;
    const double k = z_up_inches ? 1.0 / 0.0254 : 1.0;
    for (double* v : {&sizes.thigh, &sizes.shin, &sizes.ankle_height, &sizes.toe_forward, &sizes.tip_forward,
                      &sizes.hip_width, &sizes.torso})
      *v *= k;
    Motion m = cadence::test::still_clip(biped(sizes), kFrames, 1.0 / 30.0);
    for (int f = 0; f < kFrames; ++f) {
      if (z_up_inches) cadence::test::set_rotation(m, f, 0, Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitX()).toRotationMatrix());
      const double t = std::clamp((f - 30) / 30.0, 0.0, 1.0), w = std::sin(std::numbers::pi * t);
      cadence::test::set_rotation(m, f, 1, Eigen::AngleAxisd(-0.87 * w, Eigen::Vector3d::UnitX()).toRotationMatrix());
      cadence::test::set_rotation(m, f, 2, Eigen::AngleAxisd(1.05 * w, Eigen::Vector3d::UnitX()).toRotationMatrix());
    }
    return m;
  };
  const ClipContacts y = detect_contacts(clip(false)), z = detect_contacts(clip(true));
  CHECK(y.up == Axis::Y);
  CHECK(z.up == Axis::Z);
  REQUIRE(y.feet.size() == 2);
  REQUIRE(z.feet.size() == 2);
  for (std::size_t i = 0; i < 2; ++i) {
    REQUIRE(y.feet[i].contacts.size() == z.feet[i].contacts.size());
    for (std::size_t c = 0; c < y.feet[i].contacts.size(); ++c) {
      CHECK(y.feet[i].contacts[c].first_frame == z.feet[i].contacts[c].first_frame);
      CHECK(y.feet[i].contacts[c].last_frame == z.feet[i].contacts[c].last_frame);
    }
    const bool left = y.feet[i].leg.name == "lankle";
    if (left) {
      REQUIRE(y.feet[i].contacts.size() == 2);
      CHECK(y.feet[i].contacts[0].first_frame == 0);
      CHECK(y.feet[i].contacts[0].last_frame >= 28);
      CHECK(y.feet[i].contacts[0].last_frame <= 33);
      CHECK(y.feet[i].contacts[1].first_frame >= 57);
      CHECK(y.feet[i].contacts[1].first_frame <= 62);
      CHECK(y.feet[i].contacts[1].last_frame == kFrames - 1);
    } else {
      REQUIRE(y.feet[i].contacts.size() == 1);
      CHECK(y.feet[i].contacts[0].first_frame == 0);
      CHECK(y.feet[i].contacts[0].last_frame == kFrames - 1);
    }
  }
}

TEST_CASE("hysteresis, gap closing and the minimum duration shape the contacts", "[motion][contacts]") {
  const Skeleton s = biped();
  std::vector<LegChain> legs = find_legs(s);
  legs.resize(1);
  constexpr double kDt = 1.0 / 30.0;
  SECTION("a foot hovering between the enter and exit heights stays in one contact") {
    ContactOptions o;
    o.enter_speed_m_s = o.exit_speed_m_s = 1e6;
    const int frames = 60;
    PointMatrix p = PointMatrix::Zero(frames, 3 * fk_point_count(s));
    for (int f = 0; f < frames; ++f) {
      // Air, then down (1 cm), then flickering between 1 cm and 4.5 cm, then air.
      double lift = 0.5;
      if (f >= 10 && f < 50) lift = f < 14 ? 0.01 : (f % 2 ? 0.045 : 0.01);
      p(f, 3 * legs[0].ankle + 1) = 0.08 + lift;
      p(f, 3 * legs[0].toe_point + 1) = 0.02 + lift;
    }
    // The planted heights are the lowest (the 1 cm frames), so the flicker reaches 3.5 cm above them:
    // not below enter_height_m (3 cm) but below exit_height_m (5 cm).
    o.floor_percentile = 0.0;
    const std::vector<ContactInterval> c = detect_contacts(p, kDt, legs, Axis::Y, 1.0, o).feet[0].contacts;
    REQUIRE(c.size() == 1);
    CHECK(c[0].first_frame == 10);
    CHECK(c[0].last_frame == 49);
  }
  SECTION("short breaks are closed and short touches dropped") {
    ContactOptions o;
    o.enter_speed_m_s = o.exit_speed_m_s = 1e6;
    o.floor_percentile = 0.0;
    const int frames = 80;
    PointMatrix p = PointMatrix::Zero(frames, 3 * fk_point_count(s));
    for (int f = 0; f < frames; ++f) {
      // Down 10-29 with a one-frame break at 20 (closed: 33 ms <= max_gap 50 ms), a two-frame touch at
      // 50-51 (67 ms < min_contact 100 ms: dropped), air elsewhere.
      const bool down = (f >= 10 && f < 30 && f != 20) || f == 50 || f == 51;
      const double lift = down ? 0.0 : 0.3;
      p(f, 3 * legs[0].ankle + 1) = 0.08 + lift;
      p(f, 3 * legs[0].toe_point + 1) = 0.02 + lift;
    }
    const std::vector<ContactInterval> c = detect_contacts(p, kDt, legs, Axis::Y, 1.0, o).feet[0].contacts;
    REQUIRE(c.size() == 1);
    CHECK(c[0].first_frame == 10);
    CHECK(c[0].last_frame == 29);
    const std::vector<char> mask = contact_mask(FootContacts{legs[0], c}, frames);
    CHECK(mask[20] == 1);
    CHECK(mask[50] == 0);
    const std::vector<ContactInterval> back = contact_intervals(mask);  // the inverse of contact_mask
    REQUIRE(back.size() == 1);
    CHECK(back[0].first_frame == 10);
    CHECK(back[0].last_frame == 29);
    CHECK(contact_intervals({1, 1, 0, 1}).size() == 2);
    CHECK(contact_intervals({0, 0}).empty());
  }
  SECTION("a fast foot near the ground is not in contact") {
    const int frames = 60;
    PointMatrix p = PointMatrix::Zero(frames, 3 * fk_point_count(s));
    for (int f = 0; f < frames; ++f) {
      const double x = f < 30 ? 0.0 : (f - 30) * 2.0 * kDt;  // still, then 2 m/s along the floor
      p(f, 3 * legs[0].ankle) = x;
      p(f, 3 * legs[0].toe_point) = x;
      p(f, 3 * legs[0].ankle + 1) = 0.08;
      p(f, 3 * legs[0].toe_point + 1) = 0.02;
    }
    const std::vector<ContactInterval> c = detect_contacts(p, kDt, legs, Axis::Y, 1.0).feet[0].contacts;
    REQUIRE(c.size() == 1);
    CHECK(c[0].first_frame == 0);
    CHECK(c[0].last_frame >= 28);
    CHECK(c[0].last_frame <= 30);
  }
}

TEST_CASE("contact options and inputs are validated with the field named", "[motion][contacts]") {
  const Skeleton s = biped();
  const std::vector<LegChain> legs = find_legs(s);
  const PointMatrix p = PointMatrix::Zero(10, 3 * fk_point_count(s));
  ContactOptions o;
  o.exit_height_m = 0.01;
  CHECK_THROWS_WITH(detect_contacts(p, 0.1, legs, Axis::Y, 1.0, o), Catch::Contains("exit_height_m"));
  o = {};
  o.min_contact_s = -1.0;
  CHECK_THROWS_WITH(validate(o), Catch::Contains("min_contact_s"));
  CHECK_THROWS_WITH(detect_contacts(p, 0.0, legs, Axis::Y, 1.0), Catch::Contains("frame_time_s"));
  CHECK_THROWS_WITH(detect_contacts(p, 0.1, legs, Axis::Y, -1.0), Catch::Contains("metres_per_unit"));
  const PointMatrix small = PointMatrix::Zero(10, 6);
  CHECK_THROWS_WITH(detect_contacts(small, 0.1, legs, Axis::Y, 1.0), Catch::Contains("outside"));
}

TEST_CASE("contacts from the legs' chains alone equal those from the whole forward kinematics", "[motion][contacts]") {
  // The biped walking on the spot: each hip and knee flexes in turn (right half a cycle later), the root
  // sways; with and without toe joints (the toe point then an End Site), Y-up metres.
  for (bool toe_joints : {true, false}) {
    CAPTURE(toe_joints);
    BipedSizes sizes;
    sizes.toe_joints = toe_joints;
    Motion m = cadence::test::still_clip(biped(sizes), 181, 1.0 / 60.0);
    const std::vector<LegChain> legs = find_legs(m.skeleton);
    REQUIRE(legs.size() == 2);
    for (int f = 0; f < m.frame_count(); ++f) {
      const double t = f / 60.0;
      m.channels(f, 0) = 0.03 * std::sin(2.0 * std::numbers::pi * t);
      for (std::size_t k = 0; k < 2; ++k) {
        const double lift = std::max(0.0, std::sin(2.0 * std::numbers::pi * (t - 0.5 * static_cast<double>(k))));
        cadence::test::set_rotation(m, f, legs[k].hip, Eigen::AngleAxisd(-0.6 * lift, Eigen::Vector3d::UnitX()).toRotationMatrix());
        cadence::test::set_rotation(m, f, legs[k].knee, Eigen::AngleAxisd(0.9 * lift, Eigen::Vector3d::UnitX()).toRotationMatrix());
      }
    }
    const LegChainPoints chains = leg_chain_points(m, legs);
    const PointMatrix full = forward_kinematics(m);
    REQUIRE(chains.legs.size() == 2);
    for (std::size_t k = 0; k < 2; ++k) {
      CHECK(chains.legs[k].name == legs[k].name);
      for (auto [a, b] : {std::pair{chains.legs[k].ankle, legs[k].ankle}, std::pair{chains.legs[k].toe_point, legs[k].toe_point},
                          std::pair{chains.legs[k].knee, legs[k].knee}, std::pair{chains.legs[k].hip, legs[k].hip}})
        CHECK(chains.points.block(0, 3 * a, m.frame_count(), 3) == full.block(0, 3 * b, m.frame_count(), 3));
    }
    CHECK(chains.points.cols() < full.cols());  // the chest and its End Site are not computed
    const ClipContacts fast = detect_contacts(m);
    const ClipContacts direct = detect_contacts(full, m.frame_time_s, legs, Axis::Y, metres_per_unit(m.skeleton, legs));
    REQUIRE(fast.feet.size() == 2);
    CHECK(fast.up == Axis::Y);
    CHECK(fast.ground_height == direct.ground_height);
    for (std::size_t k = 0; k < 2; ++k) {
      CHECK(fast.feet[k].leg.ankle == legs[k].ankle);
      CHECK(fast.feet[k].leg.toe_point == legs[k].toe_point);
      REQUIRE(fast.feet[k].contacts.size() == direct.feet[k].contacts.size());
      CHECK(fast.feet[k].contacts.size() >= 3);  // one stance per second, each foot
      for (std::size_t c = 0; c < direct.feet[k].contacts.size(); ++c) {
        CHECK(fast.feet[k].contacts[c].first_frame == direct.feet[k].contacts[c].first_frame);
        CHECK(fast.feet[k].contacts[c].last_frame == direct.feet[k].contacts[c].last_frame);
      }
    }
  }
}
