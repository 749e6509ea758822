// Foot contacts, leg IK and the skating measures on the clips of ../shared/data/bvh and
// ../shared/data/bvh-salsa (skipped with a message when they are absent). The contact parameters were
// set before looking at these clips and checked on the walks and runs (alternating contacts); the
// dances are reported on. Figures: docs/feet.md.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "motion/bvh.h"
#include "motion/contacts.h"
#include "motion/foot_skating.h"
#include "motion/fk.h"
#include "motion/leg_ik.h"
#include "motion/rotation.h"
#include "test_support.h"

using namespace cadence::motion;

namespace {

std::vector<std::filesystem::path> clips_in(const std::filesystem::path& directory) {
  std::vector<std::filesystem::path> out;
  for (const auto& entry : std::filesystem::directory_iterator(directory))
    if (entry.path().extension() == ".bvh") out.push_back(entry.path());
  std::sort(out.begin(), out.end());
  return out;
}

// From ../shared/data/bvh/README.md: the walks and runs.
const std::set<std::string> kLocomotion = {"02_01.bvh",       "02_01_poses.bvh", "07_01_poses.bvh",
                                           "08_01_poses.bvh", "09_01_poses.bvh", "16_35_poses.bvh",
                                           "35_01_poses.bvh", "35_17_poses.bvh", "131_01.bvh"};

}  // namespace

TEST_CASE("feet: every shared rig has two legs and a human scale", "[motion][contacts][shared]") {
  CADENCE_REQUIRE_SHARED(shared);
  std::ostringstream table;
  for (const char* folder : {"bvh", "bvh-salsa"})
    for (const auto& path : clips_in(shared / "data" / folder)) {
      const Motion m = read_bvh(path);
      const std::vector<LegChain> legs = find_legs(m.skeleton);
      const std::string name = path.filename().string();
      CAPTURE(name);
      REQUIRE(legs.size() == 2);
      for (const LegChain& leg : legs) check_leg(m.skeleton, leg);
      // Character height in metres once scaled by the leg length: an adult's.
      const double height_m = metres_per_unit(m.skeleton, legs) * rest_height(m.skeleton, guess_up_axis(m.skeleton));
      CHECK(height_m > 1.3);
      CHECK(height_m < 2.1);
      table << "\n  " << name << ": " << legs[0].name << ", " << legs[1].name << ", "
            << metres_per_unit(m.skeleton, legs) << " m/unit, rest height " << height_m << " m";
    }
  WARN("legs and scale:" << table.str());
}

TEST_CASE("feet: the walks' and runs' contacts alternate between the feet", "[motion][contacts][shared]") {
  CADENCE_REQUIRE_SHARED(shared);
  std::ostringstream table;
  int alternations = 0, successions = 0;
  for (const auto& path : clips_in(shared / "data" / "bvh")) {
    const std::string name = path.filename().string();
    if (!kLocomotion.count(name)) continue;
    const Motion m = read_bvh(path);
    const ClipContacts c = detect_contacts(m);
    REQUIRE(c.feet.size() == 2);
    CAPTURE(name);
    // Between two consecutive contacts of one foot the other foot starts a contact.
    const int alternations_before = alternations, successions_before = successions;
    for (std::size_t i = 0; i < 2; ++i) {
      const auto& mine = c.feet[i].contacts;
      const auto& other = c.feet[1 - i].contacts;
      CHECK(!mine.empty());
      for (std::size_t k = 1; k < mine.size(); ++k) {
        ++successions;
        alternations += std::any_of(other.begin(), other.end(), [&](const ContactInterval& o) {
          return o.first_frame > mine[k - 1].first_frame && o.first_frame < mine[k].first_frame;
        });
      }
    }
    table << "\n  " << name << ":";
    for (const FootContacts& foot : c.feet) {
      int frames = 0;
      for (const ContactInterval& k : foot.contacts) frames += k.frame_count();
      const double share = static_cast<double>(frames) / m.frame_count();
      table << " " << foot.leg.name << " " << foot.contacts.size() << " contacts, share " << share << ";";
      CHECK(share > 0.1);
      CHECK(share < 0.8);
    }
    table << " alternating " << alternations - alternations_before << " of " << successions - successions_before;
  }
  WARN("walks and runs:" << table.str() << "\n  alternating " << alternations << " of " << successions);
  // Not all: 131_01 starts and stops standing, where a foot may shift twice in a row.
  CHECK(alternations >= 0.85 * successions);
}

TEST_CASE("feet: pinned contacts undo a root slide on real clips without straightening a knee",
          "[motion][ik][shared]") {
  // Each clip's root is dragged along the ground by a smooth 3 cm sway (period 2 s), as a blend drags
  // the body; its detected contacts are then pinned: each from where the dragged clip has it at the
  // contact's start, moving as the unedited clip's ankle moves.
  CADENCE_REQUIRE_SHARED(shared);
  std::ostringstream table;
  std::vector<std::filesystem::path> paths = clips_in(shared / "data" / "bvh");
  const std::vector<std::filesystem::path> salsa = clips_in(shared / "data" / "bvh-salsa");
  paths.insert(paths.end(), salsa.begin(), salsa.end());
  for (const auto& path : paths) {
    const std::string name = path.filename().string();
    CAPTURE(name);
    const Motion m = read_bvh(path);
    const ClipContacts c = detect_contacts(m);
    REQUIRE(c.feet.size() == 2);
    const std::vector<LegChain> legs = {c.feet[0].leg, c.feet[1].leg};
    const int up = static_cast<int>(c.up), ground = (up + 1) % 3;
    Motion dragged = m;
    const int column = position_columns(m.skeleton, 0)[static_cast<std::size_t>(ground)];
    REQUIRE(column >= 0);
    for (int f = 0; f < m.frame_count(); ++f)
      dragged.channels(f, column) += 0.03 / c.metres_per_unit * std::sin(std::numbers::pi * f * m.frame_time_s);
    const PointMatrix original = forward_kinematics(m);
    const int ease = static_cast<int>(std::lround(0.1 / m.frame_time_s));
    std::vector<FootGoals> goals;
    const PointMatrix dragged_points = forward_kinematics(dragged);
    for (const FootContacts& foot : c.feet) goals.push_back(contact_goals(foot, original, dragged_points, ease));
    const PinResult pinned = pin_feet(dragged, goals, c.up);
    const PointMatrix after = forward_kinematics(pinned.motion);
    double worst_m = 0.0;
    for (const FootGoals& g : goals)
      for (int f = 0; f < m.frame_count(); ++f)
        if (g.weight[static_cast<std::size_t>(f)] == 1.0)
          worst_m = std::max(worst_m, (after.block<1, 3>(f, 3 * g.leg.ankle).transpose() - g.ankle[static_cast<std::size_t>(f)]).norm() *
                                          c.metres_per_unit);
    const auto skate = [&](const Motion& x) {
      return measure_skating_ratio(forward_kinematics(x), x.frame_time_s, legs, c.up, c.metres_per_unit);
    };
    const auto pfc = [&](const Motion& x) { return measure_pfc(forward_kinematics(x), x.frame_time_s, 0, legs, c.up, c.metres_per_unit); };
    const SkatingRatio r0 = skate(m), r1 = skate(dragged), r2 = skate(pinned.motion);
    const double s0 = r0.ratio, s1 = r1.ratio, s2 = r2.ratio;
    CHECK(worst_m < 0.01);
    CHECK(pinned.max_knee_angle_rad < std::numbers::pi);
    // Where Lodge's contact test finds enough frames (not on rigs whose ankle stands higher than its
    // 8 cm: see docs/feet.md), the pinned clip skates no more than the unedited one.
    const std::size_t contact_frames = r0.contact_frames[0] + r0.contact_frames[1];
    if (contact_frames >= 100) CHECK(s2 <= s0 + 0.02);
    const double lowest = *std::min_element(pinned.root_lift.begin(), pinned.root_lift.end());
    table << "\n  " << name << ": skating (" << contact_frames << " contact frames) " << s0 << " / dragged " << s1 << " / pinned " << s2 << ", PFC " << pfc(m)
          << " / " << pfc(dragged) << " / " << pfc(pinned.motion) << ", worst ankle error " << 100 * worst_m
          << " cm, deepest root lift " << 100 * lowest * c.metres_per_unit << " cm, straightest knee "
          << pinned.max_knee_angle_rad * 180.0 / std::numbers::pi << " deg";
  }
  WARN("root sway of 3 cm, contacts pinned:" << table.str());
}
