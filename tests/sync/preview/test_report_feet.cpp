// The report's feet figures (sync/preview/report.h): Lodge's skating ratio and EDGE's PFC of a motion and
// of a dance's sources weighted by output time, and the character's mean facing for the front view.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <tuple>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "motion/synthetic_legs.h"
#include "sync/preview/report.h"
#include "sync/synthetic.h"

using namespace cadence;
using namespace cadence::sync;

namespace {

// The biped standing still (feet flat on the ground), its whole body sliding along +X at speed_m_s.
motion::Motion sliding_biped(double speed_m_s, double duration_s = 3.0) {
  constexpr double kFps = 30.0;
  motion::Motion m = test::still_clip(test::biped(), static_cast<int>(std::lround(duration_s * kFps)) + 1, 1.0 / kFps);
  for (int f = 0; f < m.frame_count(); ++f) m.channels(f, 0) = speed_m_s * f / kFps;
  return m;
}

}  // namespace

TEST_CASE("skating figures: a standing biped does not skate, a sliding one does", "[sync][report][feet]") {
  const SkatingFigures still = measure_skating_figures(sliding_biped(0.0), motion::Axis::Y);
  CHECK(still.ratio == 0.0);
  CHECK(still.contact_frames > 100.0);  // both feet, every frame with a full baseline
  CHECK(still.pfc == 0.0);
  const SkatingFigures sliding = measure_skating_figures(sliding_biped(0.5), motion::Axis::Y);
  CHECK(sliding.ratio == Approx(1.0));  // toes at 0.5 m/s > 0.3 m/s in every contact frame
  // A rig without legs has no figures.
  const motion::Motion stick = test::swing_motion(test::stick_skeleton(), 0.5, 2.0, 30.0);
  CHECK(std::isnan(measure_skating_figures(stick, motion::Axis::Y).ratio));
}

TEST_CASE("source skating is weighted by the output time each clip fills", "[sync][report][feet]") {
  DanceResult dance;
  dance.database.skeleton = test::biped();
  dance.database.clips.push_back({"still.bvh", sliding_biped(0.0), {0.0, 1.0}, {}, 1.0});
  dance.database.clips.push_back({"sliding.bvh", sliding_biped(0.5), {0.0, 1.0}, {}, 1.0});
  for (const auto& [clip, start, end] : {std::tuple{0, 0.0, 2.0}, std::tuple{1, 2.0, 3.0}, std::tuple{0, 3.0, 4.0}}) {
    PlanSegment seg;
    seg.clip = clip;
    dance.plan.segments.push_back(seg);
    RenderedSegment r;
    r.start_s = start;
    r.end_s = end;
    dance.segments.push_back(r);
  }
  const SkatingFigures sources = source_skating_figures(dance);
  CHECK(sources.ratio == Approx(0.25));  // 1 s of 4 from the sliding clip
  const std::string line = skating_summary(measure_skating_figures(sliding_biped(0.0), motion::Axis::Y), sources);
  CHECK_THAT(line, Catch::Contains("ratio 0.000 (sources 0.250)"));
  CHECK_THAT(line, Catch::Contains("PFC"));
}

TEST_CASE("the preview's front view faces the character's mean heading", "[sync][report][feet]") {
  // The biped faces +Z at rest; turned by 0.7 rad about up it faces (sin 0.7, 0, cos 0.7).
  motion::Motion m = sliding_biped(0.0, 1.0);
  for (int f = 0; f < m.frame_count(); ++f)
    test::set_rotation(m, f, 0, Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitY()).toRotationMatrix());
  const Eigen::Vector3d facing = mean_facing(m, motion::Axis::Y);
  CHECK(facing.x() == Approx(std::sin(0.7)).margin(1e-9));
  CHECK(facing.y() == Approx(0.0).margin(1e-9));
  CHECK(facing.z() == Approx(std::cos(0.7)).margin(1e-9));
  const motion::MotionBeats beats;
  const ReportInput input = make_report_input(m, beats, nullptr, nullptr);
  CHECK((input.facing - facing).norm() < 1e-12);
  const std::string page = render_report_html(input, compute_report_metrics(input));
  CHECK_THAT(page, Catch::Contains("\"facing\":["));
  CHECK_THAT(page, Catch::Contains("front (facing the character)"));
  const motion::Motion stick = test::swing_motion(test::stick_skeleton(), 0.5, 2.0, 30.0);
  CHECK(mean_facing(stick, motion::Axis::Y).isZero());
}

TEST_CASE("the report's timeline holds each foot's contacts", "[sync][report][feet]") {
  const motion::Motion m = sliding_biped(0.0, 2.0);  // both feet down all along
  const motion::MotionBeats beats;
  const ReportInput input = make_report_input(m, beats, nullptr, nullptr);
  REQUIRE(input.contacts.size() == 2);
  for (const ReportFootContacts& foot : input.contacts) {
    REQUIRE(foot.intervals_s.size() == 1);
    CHECK(foot.intervals_s.front().first == Approx(0.0));
    CHECK(foot.intervals_s.front().second == Approx(2.0));
  }
  CHECK(input.contacts[0].foot != input.contacts[1].foot);
  const std::string page = render_report_html(input, compute_report_metrics(input));
  CHECK_THAT(page, Catch::Contains("\"contacts\":[{\"foot\":\"" + input.contacts[0].foot + "\""));
  const motion::Motion stick = test::swing_motion(test::stick_skeleton(), 0.5, 2.0, 30.0);
  CHECK(make_report_input(stick, beats, nullptr, nullptr).contacts.empty());
}

TEST_CASE("the summary counts how the feet held across junctions were carried over", "[sync][report][feet]") {
  CHECK(foot_moves_summary({}).empty());
  std::vector<JunctionFootMove> moves(4);
  moves[0].move = "slide";
  moves[0].speed_m_s = 0.04;
  moves[1].move = "slide";
  moves[1].speed_m_s = 0.12;
  moves[2].move = "release";
  moves[3].move = "none";
  CHECK(foot_moves_summary(moves) == "feet held across junctions: 2 slid (up to 0.12 m/s), 1 released, 1 in place\n");
  moves[3].move = "held to the end";
  CHECK_THAT(foot_moves_summary(moves), Catch::Contains("0 in place, 1 held to the end"));
}
