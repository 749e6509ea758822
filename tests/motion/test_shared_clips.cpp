// Integration test over every clip in ../shared/data/bvh (skipped with a message when it is absent):
// parse, round trip within 1e-6, and bone-length invariance under FK within 1e-6 relative error.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "motion/bvh.h"
#include "motion/fk.h"
#include "test_support.h"

using namespace cadence::motion;

namespace {

std::vector<std::filesystem::path> shared_clips(const std::filesystem::path& shared) {
  std::vector<std::filesystem::path> clips;
  for (const auto& entry : std::filesystem::directory_iterator(shared / "data" / "bvh"))
    if (entry.path().extension() == ".bvh") clips.push_back(entry.path());
  std::sort(clips.begin(), clips.end());
  return clips;
}

// Largest relative change of any bone length (joint to parent, End Site to joint) over all frames.
double worst_bone_length_error(const Motion& m) {
  const Skeleton& s = m.skeleton;
  const PointMatrix p = forward_kinematics(m);
  auto at = [&](int frame, int index) {
    return Eigen::Vector3d(p(frame, 3 * index), p(frame, 3 * index + 1), p(frame, 3 * index + 2));
  };
  double worst = 0.0;
  for (int f = 0; f < m.frame_count(); ++f) {
    for (int j = 1; j < s.joint_count(); ++j) {
      // A joint with position channels has no fixed bone to its parent.
      bool has_position = false;
      for (ChannelType t : s.channels[static_cast<std::size_t>(j)]) has_position |= !is_rotation(t);
      const double rest = s.offsets[static_cast<std::size_t>(j)].norm();
      if (has_position || rest == 0.0) continue;
      const double now = (at(f, j) - at(f, s.parents[static_cast<std::size_t>(j)])).norm();
      worst = std::max(worst, std::abs(now - rest) / rest);
    }
    for (std::size_t e = 0; e < s.end_sites.size(); ++e) {
      const double rest = s.end_sites[e].offset.norm();
      if (rest == 0.0) continue;
      const double now = (at(f, s.joint_count() + static_cast<int>(e)) - at(f, s.end_sites[e].parent)).norm();
      worst = std::max(worst, std::abs(now - rest) / rest);
    }
  }
  return worst;
}

}  // namespace

TEST_CASE("every shared clip parses with the frame count and joints of its manifest", "[motion][shared]") {
  CADENCE_REQUIRE_SHARED(shared);
  const auto clips = shared_clips(shared);
  REQUIRE(clips.size() >= 4);
  std::ifstream manifest(shared / "data" / "bvh" / "MANIFEST.tsv");
  std::string line;
  std::getline(manifest, line);  // header
  int checked = 0;
  while (std::getline(manifest, line)) {
    std::vector<std::string> fields;
    std::size_t start = 0;
    for (std::size_t tab; (tab = line.find('\t', start)) != std::string::npos; start = tab + 1)
      fields.push_back(line.substr(start, tab - start));
    fields.push_back(line.substr(start));
    if (fields.size() < 7) continue;
    const auto path = shared / "data" / "bvh" / fields[0];
    if (!std::filesystem::exists(path)) continue;
    INFO(fields[0]);
    const Motion m = read_bvh(path);
    CHECK(m.frame_count() == std::stoi(fields[5]));
    CHECK(m.skeleton.joint_count() == std::stoi(fields[6]));
    CHECK(std::abs(m.fps() - std::stod(fields[4])) < 0.05 * std::stod(fields[4]));
    ++checked;
  }
  CHECK(checked == static_cast<int>(clips.size()));
}

TEST_CASE("every shared clip round-trips through write_bvh within 1e-6", "[motion][shared]") {
  CADENCE_REQUIRE_SHARED(shared);
  const cadence::test::TempDir dir;
  for (const auto& clip : shared_clips(shared)) {
    INFO(clip.filename().string());
    const Motion m = read_bvh(clip);
    const auto out = dir / clip.filename().string();
    write_bvh(m, out, clip);
    const Motion back = read_bvh(out);
    CHECK(back.skeleton.names == m.skeleton.names);
    CHECK(back.skeleton.parents == m.skeleton.parents);
    CHECK(back.skeleton.channels == m.skeleton.channels);
    CHECK(back.skeleton.end_sites.size() == m.skeleton.end_sites.size());
    CHECK(back.frame_time_s == m.frame_time_s);
    REQUIRE(back.channels.rows() == m.channels.rows());
    REQUIRE(back.channels.cols() == m.channels.cols());
    CHECK((back.channels - m.channels).cwiseAbs().maxCoeff() < 1e-6);
    double offsets = 0.0;
    for (int j = 0; j < m.skeleton.joint_count(); ++j)
      offsets = std::max(offsets, (back.skeleton.offsets[static_cast<std::size_t>(j)] -
                                   m.skeleton.offsets[static_cast<std::size_t>(j)]).cwiseAbs().maxCoeff());
    CHECK(offsets < 1e-6);
  }
}

TEST_CASE("every shared clip keeps its bone lengths in every frame", "[motion][shared][fk]") {
  CADENCE_REQUIRE_SHARED(shared);
  for (const auto& clip : shared_clips(shared)) {
    INFO(clip.filename().string());
    const Motion m = read_bvh(clip);
    CHECK(worst_bone_length_error(m) <= 1e-6);
  }
}

TEST_CASE("shared clips: the up axis guess matches the README (refits Z-up, the others Y-up)", "[motion][shared]") {
  CADENCE_REQUIRE_SHARED(shared);
  for (const auto& clip : shared_clips(shared)) {
    const std::string name = clip.filename().string();
    INFO(name);
    const bool z_up = name.find("_poses") != std::string::npos || name.rfind("Easy_01", 0) == 0;
    CHECK(guess_world_up_axis(read_bvh(clip)) == (z_up ? Axis::Z : Axis::Y));
  }
}
