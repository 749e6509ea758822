#include "cli/cmd_retarget.h"

#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include <CLI/CLI.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "motion/bvh.h"

namespace cadence::cli {

namespace {

// 1-based line of the ROOT statement of a BVH file (0 if it cannot be found).
std::size_t root_line(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  for (std::size_t n = 1; std::getline(in, line); ++n) {
    const auto first = line.find_first_not_of(" \t");
    if (first != std::string::npos && line.compare(first, 4, "ROOT") == 0) return n;
  }
  return 0;
}

std::string roles_text(const std::vector<motion::JointRole>& roles) {
  std::string out;
  for (motion::JointRole r : roles) out += (out.empty() ? "" : ", ") + std::string(motion::joint_role_name(r));
  return out;
}

}  // namespace

void throw_unmappable(const motion::JointMapping& mapping, const std::string& input, const std::string& rig) {
  const bool source_side = !mapping.missing_in_source.empty();
  const std::string& file = source_side ? input : rig;
  const auto& missing = source_side ? mapping.missing_in_source : mapping.missing_in_output;
  std::string message = "cannot retarget: no joint found for " + roles_text(missing);
  message += source_side ? " (source rig" : " (output rig";
  const auto& roles = source_side ? mapping.source_roles : mapping.output_roles;
  message += roles.family.empty() ? ", joint names of no known family)" : ", names of family " + roles.family + ")";
  message += "; map them with --joint-map";
  throw ParseError(file, root_line(file), message);
}

void setup_retarget(CLI::App& sub, RetargetOptions& options) {
  sub.add_option("input", options.input, "source BVH clip")->required();
  sub.add_option("--to", options.rig, "BVH file whose skeleton the output uses")->required();
  sub.add_option("-o,--output", options.output, "output BVH file")->required();
  sub.add_option("--joint-map", options.joint_map,
                 "joint map: one 'SOURCE_JOINT OUTPUT_JOINT' pair per line (# comments); adds to and overrides "
                 "the built-in name tables");
}

int run_retarget(const RetargetOptions& options) {
  refuse_same_file(options.output, options.input);
  refuse_same_file(options.output, options.rig);
  if (!options.joint_map.empty()) refuse_same_file(options.output, options.joint_map);
  const motion::Motion source = motion::read_bvh(options.input);
  const motion::Motion rig = motion::read_bvh(options.rig);
  const motion::JointMap map = options.joint_map.empty() ? motion::JointMap{} : motion::read_joint_map(options.joint_map);
  const motion::JointMapping mapping = motion::map_joints(source.skeleton, rig.skeleton, map);
  if (!mapping.maps()) throw_unmappable(mapping, options.input, options.rig);
  const motion::RetargetResult result = motion::retarget(source, rig, mapping);
  motion::write_bvh(result.motion, options.output, options.input);

  std::ostringstream s;
  s << options.input << " -> " << options.output << ": " << result.motion.frame_count() << " frames on the "
    << rig.skeleton.joint_count() << "-joint rig of " << options.rig << "\n";
  s << "families:   " << (mapping.source_roles.family.empty() ? "-" : mapping.source_roles.family) << " -> "
    << (mapping.output_roles.family.empty() ? "-" : mapping.output_roles.family) << "\n";
  s << "up axes:    " << motion::axis_name(result.source_up) << " -> " << motion::axis_name(result.output_up)
    << ", root path scaled by " << result.root_scale << " (hip heights)\n";
  if (result.first_source_frame > 0) s << "frame 0:    an added T-pose, left out\n";
  s << "pairs (" << mapping.pairs.size() << "):";
  for (const motion::JointPair& p : mapping.pairs)
    s << " " << source.skeleton.names[static_cast<std::size_t>(p.source)] << "->"
      << rig.skeleton.names[static_cast<std::size_t>(p.output)];
  s << "\n";
  std::vector<bool> paired(static_cast<std::size_t>(rig.skeleton.joint_count()), false);
  for (const motion::JointPair& p : mapping.pairs) paired[static_cast<std::size_t>(p.output)] = true;
  int rest = 0;
  for (bool p : paired) rest += p ? 0 : 1;
  s << "at rest:    " << rest << " output joints keep their rest pose\n";
  std::cout << s.str();
  return kExitOk;
}

Command add_retarget(CLI::App& app) {
  auto options = std::make_shared<RetargetOptions>();
  CLI::App* sub = app.add_subcommand(
      "retarget", "Put the motion of a BVH clip on another skeleton (bone directions matched in world space)");
  setup_retarget(*sub, *options);
  return make_command(sub, options, [](const auto& o) { return run_retarget(o); });
}

}  // namespace cadence::cli
