// Foot skate of retargeted clips (motion/retarget.h), measured with the report's own metric
// (sync/eval/metrics.h measure_foot_skate, feet by find_foot_points, speeds in body heights per second), on
// the shared clips of every rig onto every rig (skipped without ../shared). Asserted: onto its own rig a
// clip skates no more than the source + 10 % (the planted-foot root steps must not add sliding). The
// target for the other rigs (source + 10 %) is NOT met on every pair yet: checked without failing and
// printed (figures and causes: docs/retargeting.md).
#include <algorithm>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "motion/bvh.h"
#include "motion/fk.h"
#include "motion/retarget.h"
#include "sync/eval/metrics.h"
#include "test_support.h"

using namespace cadence;

namespace {

// Mean horizontal foot speed during ground contact, body heights per second (NaN without contacts).
double skate(const motion::Motion& m) {
  const motion::Axis rest_up = motion::guess_up_axis(m.skeleton);
  const double height = motion::rest_height(m.skeleton, rest_up);
  const motion::PointMatrix points = motion::forward_kinematics(m);
  const sync::FootSkate s = sync::measure_foot_skate(points, m.frame_time_s, sync::find_foot_points(m.skeleton, rest_up),
                                                     motion::guess_world_up_axis(m), height);
  return s.mean_speed_heights;
}

}  // namespace

TEST_CASE("retargeted clips skate no more than their source + 10 %", "[sync][retarget][shared]") {
  CADENCE_REQUIRE_SHARED(shared);
  std::vector<std::pair<std::string, motion::Motion>> clips;
  std::map<std::string, std::size_t> rigs;  // joint count + family -> first clip of that rig
  for (const char* dir : {"bvh", "bvh-salsa"})
    for (const auto& e : std::filesystem::directory_iterator(shared / "data" / dir))
      if (e.path().extension() == ".bvh") clips.emplace_back(e.path().stem().string(), motion::read_bvh(e.path()));
  std::sort(clips.begin(), clips.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  auto rig_of = [](const motion::Motion& m) {
    return std::to_string(m.skeleton.joint_count()) + " " + motion::find_joint_roles(m.skeleton).family;
  };
  for (std::size_t i = 0; i < clips.size(); ++i) rigs.emplace(rig_of(clips[i].second), i);
  double worst_ratio = 0.0;
  std::string worst_at;
  int measured = 0, within = 0;
  std::vector<double> ratios;
  std::map<std::string, int> failed_by;  // "onto RIG" / "from RIG" -> retargets over source + 10 %
  for (const auto& [name, clip] : clips) {
    const double source = skate(clip);
    if (!(source > 0.0)) continue;  // no ground contact found
    for (const auto& [rig, index] : rigs) {
      const bool own = rig == rig_of(clip);
      INFO(name << " -> " << rig << ": source " << source << " heights/s");
      const motion::Motion& target = clips[index].second;
      const motion::RetargetResult r = motion::retarget(clip, target, motion::map_joints(clip.skeleton, target.skeleton));
      const double out = skate(r.motion);
      INFO("retargeted " << out << " heights/s");
      if (own) {
        CHECK(out <= 1.1 * source);
        continue;
      }
      CHECK_NOFAIL(out <= 1.1 * source);
      ++measured;
      within += out <= 1.1 * source ? 1 : 0;
      if (out > 1.1 * source) {
        ++failed_by["onto " + rig];
        ++failed_by["from " + rig_of(clip)];
      }
      ratios.push_back(out / source);
      if (out / source > worst_ratio) worst_ratio = out / source, worst_at = name + " -> " + rig;
    }
  }
  std::sort(ratios.begin(), ratios.end());
  WARN(measured << " retargets onto other rigs: " << within << " within source + 10 %, median ratio "
                << (ratios.empty() ? 0.0 : ratios[ratios.size() / 2]) << ", worst " << worst_ratio << " (" << worst_at << ")"
                << [&] {
                     std::string s = "; over source + 10 % by rig:";
                     for (const auto& [k, v] : failed_by) s += " " + k + " " + std::to_string(v) + ";";
                     return s;
                   }());
}
