// `cadence report --motion OUT.bvh [--music MUSIC] [--plan PLAN.json] -o REPORT.html [--json METRICS.json]`:
// the alignment preview report (sync/preview/report.h). With music: the motion's re-detected beats against the
// music's; motion only: a preview of the clip's motion beats and tempo. Prints a short summary.
#pragma once

#include <string>

#include "cli/command.h"

namespace cadence::cli {

struct ReportCommandOptions {
  std::string motion;        // the BVH to preview (a dance written by `cadence dance`, or any clip)
  std::string music;         // optional music file; the page's <audio> points at it by relative path
  std::string plan;          // optional plan JSON written by `cadence dance`
  std::string output;        // the HTML page
  std::string json;          // optional metrics JSON
  double tolerance_ms = 70.0;  // beat match tolerance
  double sigma_ms = 50.0;      // σ of the beat alignment score
  double skeleton_fps = 30.0;  // stick-figure frames stored in the page
  bool quiet = false;          // no terminal summary
};

void setup_report(CLI::App& sub, ReportCommandOptions& options);
// Reads the inputs, computes the metrics, writes the page (and JSON) atomically, prints the summary.
int run_report(const ReportCommandOptions& options);
Command add_report(CLI::App& app);

}  // namespace cadence::cli
