// `cadence dance MUSIC --db DIR -o OUT.bvh [--plan PLAN.json] [--fps N] [--seed S]
//                [--max-speed-change 0.25] [--variety X] [--junction-weight X] [--section-intensity X] [--repeat-sections] [--skeleton FILE.bvh] [--joint-map FILE] [--blend-window-s 0.3] [--blend-window-beats 0.75]
//                [--index FILE] [--report REPORT.html] [--blend OUT.blend [--blender PATH]]`:
// analyzes the music, annotates DIR (or refreshes its index, DIR/index.json or --index, when missing or
// stale), loads its clips onto one output skeleton (--skeleton's, or the rig holding the most motion
// beats; clips of other rigs retargeted, unmappable ones skipped: sync/io/clip_database.h), plans, warps
// and blends clips so motion beats land on the music's beats (sync/synth/dance.h), writes the BVH and the plan
// JSON (default OUT with extension .plan.json) atomically, re-detects motion beats on the written BVH
// (sync/eval/alignment.h) and prints a summary; --blend also writes the ready Blender scene of the
// written BVH, as `cadence scene` (cli/blend_scene.h). Deterministic for a given seed.
#pragma once

#include <cstdint>
#include <string>

#include "cli/command.h"
#include "sync/synth/plan.h"

namespace cadence::cli {

struct DanceCliOptions {
  std::string music;
  std::string database;
  std::string index;             // empty: DIR/index.json
  std::string output;
  std::string plan;              // empty: OUT with extension .plan.json
  double fps = 0.0;              // 0: the database's
  std::uint64_t seed = 0;
  double max_speed_change = 0.25;
  double variety = sync::kDefaultVariety;  // planner cost per second of re-used source material (sync/synth/plan.h)
  double junction_weight = sync::PlanOptions{}.junction_weight;  // structure term (sync/synth/plan.h)
  double section_intensity = sync::kDefaultSectionIntensity;  // section intensity term (sync/synth/plan.h)
  bool repeat_sections = false;  // a repeated section dances its first occurrence's source frames
  std::string skeleton;          // output rig; empty: the rig whose usable clips hold the most motion beats
  std::string joint_map;         // --joint-map FILE (motion::read_joint_map); empty: none
  double blend_window_s = 0.3;
  double blend_window_beats = 0.75;  // the window spans at least this many local motion-beat periods
  bool no_foot_ik = false;       // leave feet in contact as the blends put them (sync/synth/foot_ik.h)
  double foot_slide_max_m_s = 0.0;  // DanceOptions::foot_slide_max_m_s
  std::string report;            // optional HTML alignment report (sync/preview/report.h), as `cadence report`
  std::string blend;             // optional Blender scene (cli/blend_scene.h), as `cadence scene`
  std::string blender;           // --blender PATH for --blend; empty: `blender` on PATH
};

void setup_dance(CLI::App& sub, DanceCliOptions& options);
int run_dance(const DanceCliOptions& options);
Command add_dance(CLI::App& app);

}  // namespace cadence::cli
