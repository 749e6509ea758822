#include "cli/cmd_inspect.h"

#include <algorithm>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "motion/bvh.h"
#include "motion/fk.h"
#include "motion/rotation.h"

namespace cadence::cli {

namespace {

// Deep hierarchies would make the indented tree quadratic in size; deeper levels print their depth.
constexpr int kMaxTreeIndent = 32;

std::string order_name(const motion::Skeleton& skeleton, int joint) {
  std::string name;
  for (motion::ChannelType t : skeleton.channels[static_cast<std::size_t>(joint)])
    if (motion::is_rotation(t)) name += "XYZ"[motion::channel_axis(t)];
  return name;
}

std::string position_name(const motion::Skeleton& skeleton, int joint) {
  std::string name;
  for (motion::ChannelType t : skeleton.channels[static_cast<std::size_t>(joint)])
    if (!motion::is_rotation(t)) name += "XYZ"[motion::channel_axis(t)];
  return name;
}

std::vector<int> depths(const motion::Skeleton& skeleton) {
  std::vector<int> depth(static_cast<std::size_t>(skeleton.joint_count()), 0);
  for (int j = 1; j < skeleton.joint_count(); ++j)
    depth[static_cast<std::size_t>(j)] = depth[static_cast<std::size_t>(skeleton.parents[static_cast<std::size_t>(j)])] + 1;
  return depth;
}

// "ZYX 30, ZXY 1" in order of first appearance; joints without rotation channels are counted as "none".
std::vector<std::pair<std::string, int>> rotation_orders(const motion::Skeleton& skeleton) {
  std::vector<std::pair<std::string, int>> orders;
  for (int j = 0; j < skeleton.joint_count(); ++j) {
    std::string name = order_name(skeleton, j);
    if (name.empty()) name = "none";
    auto it = std::find_if(orders.begin(), orders.end(), [&](const auto& o) { return o.first == name; });
    if (it == orders.end())
      orders.emplace_back(name, 1);
    else
      ++it->second;
  }
  return orders;
}

struct Summary {
  motion::Axis rest_up = motion::Axis::Y;
  motion::Axis world_up = motion::Axis::Y;
  double height = 0.0;
};

Summary summarize(const motion::Motion& m) {
  Summary s;
  s.rest_up = motion::guess_up_axis(m.skeleton);
  s.world_up = motion::guess_world_up_axis(m);
  s.height = motion::rest_height(m.skeleton, s.rest_up);
  return s;
}

}  // namespace

nlohmann::json inspect_json(const motion::Motion& m, const std::string& file) {
  const motion::Skeleton& sk = m.skeleton;
  const Summary summary = summarize(m);
  const std::vector<int> depth = depths(sk);
  nlohmann::json joints = nlohmann::json::array();
  for (int j = 0; j < sk.joint_count(); ++j) {
    const auto uj = static_cast<std::size_t>(j);
    nlohmann::json channels = nlohmann::json::array();
    for (motion::ChannelType t : sk.channels[uj]) channels.push_back(motion::channel_name(t));
    const int parent = sk.parents[uj];
    int end_sites = 0;
    for (const auto& site : sk.end_sites) end_sites += (site.parent == j);
    joints.push_back({{"name", sk.names[uj]},
                      {"parent", parent < 0 ? nlohmann::json(nullptr) : nlohmann::json(sk.names[static_cast<std::size_t>(parent)])},
                      {"parent_index", parent},
                      {"depth", depth[uj]},
                      {"offset", {sk.offsets[uj].x(), sk.offsets[uj].y(), sk.offsets[uj].z()}},
                      {"channels", channels},
                      {"rotation_order", order_name(sk, j)},
                      {"first_channel", sk.first_channel[uj]},
                      {"end_sites", end_sites}});
  }
  nlohmann::json orders = nlohmann::json::object();
  for (const auto& [name, count] : rotation_orders(sk)) orders[name] = count;
  return {{"file", file},
          {"joint_count", sk.joint_count()},
          {"end_site_count", sk.end_sites.size()},
          {"channel_count", sk.channel_count()},
          {"rotation_orders", orders},
          {"joints", joints},
          {"frame_count", m.frame_count()},
          {"frame_time_s", m.frame_time_s},
          {"fps", m.fps()},
          {"duration_s", m.duration_s()},
          {"character_height_file_units", summary.height},
          {"rest_up_axis", motion::axis_name(summary.rest_up)},
          {"up_axis", motion::axis_name(summary.world_up)}};
}

std::string inspect_text(const motion::Motion& m, const std::string& file) {
  const motion::Skeleton& sk = m.skeleton;
  const Summary summary = summarize(m);
  const std::vector<int> depth = depths(sk);
  std::ostringstream out;
  out.precision(10);
  out << "file:        " << file << "\n";
  out << "joints:      " << sk.joint_count() << " (+ " << sk.end_sites.size() << " End Sites)\n";
  out << "channels:    " << sk.channel_count() << " per frame; rotation orders:";
  bool first = true;
  for (const auto& [name, count] : rotation_orders(sk)) {
    out << (first ? " " : ", ") << name << " x" << count;
    first = false;
  }
  out << "\n";
  out << "frames:      " << m.frame_count() << "\n";
  out << "frame time:  " << m.frame_time_s << " s\n";
  out << "fps:         " << m.fps() << "\n";
  out << "duration:    " << m.duration_s() << " s\n";
  out << "height:      " << summary.height << " (file units, rest pose along " << motion::axis_name(summary.rest_up)
      << ")\n";
  out << "up axis:     " << motion::axis_name(summary.world_up) << " (guess from the animation; rest pose "
      << motion::axis_name(summary.rest_up) << ")\n";
  out << "tree:\n";
  for (int j = 0; j < sk.joint_count(); ++j) {
    const auto uj = static_cast<std::size_t>(j);
    const int d = depth[uj];
    out << "  " << std::string(2 * static_cast<std::size_t>(std::min(d, kMaxTreeIndent)), ' ');
    if (d > kMaxTreeIndent) out << "[depth " << d << "] ";
    out << sk.names[uj];
    const std::string rotation = order_name(sk, j), position = position_name(sk, j);
    out << "  (" << sk.channels[uj].size() << " channels";
    if (!position.empty()) out << ", position " << position;
    if (!rotation.empty()) out << ", rotation " << rotation;
    out << ")\n";
  }
  return out.str();
}

void setup_inspect(CLI::App& sub, InspectOptions& options) {
  sub.add_option("file", options.file, "BVH clip to inspect")->required();
  sub.add_flag("--json", options.json, "print the summary as JSON (keys carry units)");
}

int run_inspect(const InspectOptions& options) {
  const motion::Motion m = motion::read_bvh(options.file);
  if (options.json)
    std::cout << inspect_json(m, options.file).dump(2) << "\n";
  else
    std::cout << inspect_text(m, options.file);
  return kExitOk;
}

Command add_inspect(CLI::App& app) {
  auto options = std::make_shared<InspectOptions>();
  CLI::App* sub = app.add_subcommand(
      "inspect", "Summarize a BVH clip: joint tree, channels and rotation orders, frames, frame time, fps, "
                 "duration, character height, up axis");
  setup_inspect(*sub, *options);
  return make_command(sub, options, [](const auto& o) { return run_inspect(o); });
}

}  // namespace cadence::cli
