#pragma once
// The run report: what a person opens after a positioning run. Written to a
// folder: index.html (plots of the thesis's Fig. 5.16 panels — velocities,
// pose error per DoF, intensity and gradient error per pixel, trajectory —
// rendered to SVG by gnuplot from the CSV), iterations.csv (raw data),
// config.yaml (the run's configuration), and PNGs of the initial and desired
// images and of |I − I*| at a few iterations (Fig. 5.15).
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "semvs/common/pose.h"
#include "semvs/common/status.h"
#include "semvs/supervisor/iteration_record.h"

namespace semvs::supervisor {

struct ThesisFigures {          // the thesis's result for the same experiment, if any
  std::string source;           // e.g. "thesis §5.3.3, first experiment (real SEM)"
  Pose6 final_error;
  bool present = false;
};

struct RunReport {
  std::string title;
  std::string scenario;
  bool converged = false;
  std::string outcome;
  double wall_s = 0;
  std::vector<IterationRecord> history;
  cv::Mat initial, desired;
  std::vector<std::pair<int, cv::Mat>> error_images;
  std::string config_yaml;
  ThesisFigures thesis;
  // Where each prior the run relied on came from (name, source and quality),
  // e.g. {"height map", "measured at teach: ..."}; a note (e.g. that one is
  // the simulator's truth) shown with them.
  std::vector<std::pair<std::string, std::string>> priors;
  std::string priors_note;
};

// Writes the report into `dir` (created); returns the path of index.html.
// Plots need gnuplot; without it the page says so and keeps the tables.
Result<std::string> WriteReport(const RunReport& report, const std::string& dir);

// Thesis figures for known scenarios (thesis-sem-1000x, thesis-sem-noisy, thesis-optical-60x).
ThesisFigures ThesisFiguresFor(const std::string& scenario);

}  // namespace semvs::supervisor
