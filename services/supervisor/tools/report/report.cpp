#include "report.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace semvs::supervisor {

namespace fs = std::filesystem;

ThesisFigures ThesisFiguresFor(const std::string& scenario) {
  ThesisFigures t;
  if (scenario == "thesis-sem-1000x" || scenario == "thesis-sem-1000x-planar") {
    t.present = true;
    t.source = "thesis §5.3.3, first experiment (real SEM, 1000x)";
    t.final_error = {0.56, 0.02, 3.3, 0.002 * kDegToRad, 0.01 * kDegToRad, 0.01 * kDegToRad};
  } else if (scenario == "thesis-sem-noisy") {
    t.present = true;
    t.source = "thesis §5.3.3, second experiment (real SEM, noisy)";
    t.final_error = {0.34, 0.33, 6.8, 0.08 * kDegToRad, 0.11 * kDegToRad, 0.04 * kDegToRad};
  } else if (scenario == "thesis-optical-60x") {
    t.present = true;
    t.source = "thesis §5.2 (optical microscope, 60x; bounds: x,y < 0.6 um, angles < 0.01 deg, z < 1 um)";
    t.final_error = {0.6, 0.6, 1.0, 0.01 * kDegToRad, 0.01 * kDegToRad, 0.01 * kDegToRad};
  }
  return t;
}

namespace {

bool HaveGnuplot() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

void WriteCsv(const RunReport& r, const std::string& path) {
  std::ofstream out(path);
  out << "iteration,stage,err_x_um,err_y_um,err_z_um,err_rx_deg,err_ry_deg,err_rz_deg,"
         "step_x_um,step_y_um,step_z_um,step_rx_rad,step_ry_rad,step_rz_rad,"
         "intensity_error_per_px,g,g_desired,g_error_per_px,condition_number,acquire_ms,servo_ms,dfd_ms,supervisor_ms\n";
  for (const auto& h : r.history) {
    out << h.iteration << ",\"" << h.stage << "\"," << h.error.x_um << "," << h.error.y_um << "," << h.error.z_um
        << "," << h.error.rx_rad * kRadToDeg << "," << h.error.ry_rad * kRadToDeg << "," << h.error.rz_rad * kRadToDeg;
    for (int i = 0; i < 6; ++i) out << "," << h.step[i];
    out << "," << h.error_mean_abs << "," << h.g << "," << h.g_desired << "," << std::abs(h.g - h.g_desired) << ","
        << h.condition_number << "," << h.acquire_ms << "," << h.servo_ms << "," << h.dfd_ms << ","
        << h.supervisor_ms << "\n";
  }
}

// One gnuplot script for all panels (SVG), reading iterations.csv.
void WritePlots(const std::string& dir) {
  const std::string script = dir + "/plots.gp";
  std::ofstream g(script);
  g << "set datafile separator ','\nset terminal svg size 640,360 dynamic font 'sans,11'\nset key outside right\n"
       "set grid\nset xlabel 'iteration'\n";
  g << "set output 'velocity_translation.svg'\nset title 'commanded translation per iteration (um)'\n"
       "plot 'iterations.csv' u 1:9 w l t 'x', '' u 1:10 w l t 'y', '' u 1:11 w l t 'z'\n";
  g << "set output 'velocity_rotation.svg'\nset title 'commanded rotation per iteration (rad)'\n"
       "plot 'iterations.csv' u 1:12 w l t 'rx', '' u 1:13 w l t 'ry', '' u 1:14 w l t 'rz'\n";
  g << "set output 'pose_error_translation.svg'\nset title 'pose error (um)'\n"
       "plot 'iterations.csv' u 1:3 w l t 'x', '' u 1:4 w l t 'y', '' u 1:5 w l t 'z'\n";
  g << "set output 'pose_error_rotation.svg'\nset title 'pose error (deg)'\n"
       "plot 'iterations.csv' u 1:6 w l t 'rx', '' u 1:7 w l t 'ry', '' u 1:8 w l t 'rz'\n";
  g << "set output 'image_errors.svg'\nset title 'intensity and gradient error per pixel'\nset logscale y\n"
       "plot 'iterations.csv' u 1:15 w l t '|I - I*| per px', '' u 1:18 w l t '|G - G*| per px'\nunset logscale y\n";
  g << "set output 'trajectory.svg'\nset title 'trajectory of the sample relative to the goal (um)'\n"
       "set xlabel 'x (um)'\nset ylabel 'y (um)'\nset zlabel 'z (um)'\nset view 60,30\n"
       "splot 'iterations.csv' u 3:4:5 w lp pt 7 ps 0.3 t 'sample'\n";
  g << "set output 'timing.svg'\nset title 'time per iteration (ms)'\nset xlabel 'iteration'\nset ylabel ''\n"
       "plot 'iterations.csv' u 1:20 w l t 'acquire', '' u 1:21 w l t 'servo', '' u 1:22 w l t 'dfd', '' u 1:23 w l t 'supervisor'\n";
  g.close();
  const std::string cmd = "cd '" + dir + "' && gnuplot plots.gp >/dev/null 2>gnuplot.log";
  (void)std::system(cmd.c_str());
}

std::string Fmt(double v, int prec = 4) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}

}  // namespace

Result<std::string> WriteReport(const RunReport& r, const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return Failed("cannot create report folder " + dir + ": " + ec.message());
  WriteCsv(r, dir + "/iterations.csv");
  { std::ofstream(dir + "/config.yaml") << r.config_yaml; }
  std::vector<std::string> images;
  auto save = [&](const std::string& name, const cv::Mat& m) {
    if (m.empty()) return;
    cv::Mat out = m;
    if (m.type() != CV_8UC1) m.convertTo(out, CV_8UC1);
    cv::imwrite(dir + "/" + name, out);
    images.push_back(name);
  };
  save("initial.png", r.initial);
  save("desired.png", r.desired);
  for (const auto& [it, img] : r.error_images) {
    cv::Mat stretched;
    cv::normalize(img, stretched, 0, 255, cv::NORM_MINMAX, CV_8UC1);
    save("error_" + std::to_string(it) + ".png", stretched);
  }
  const bool plots = HaveGnuplot();
  if (plots) WritePlots(dir);

  const Pose6 fin = r.history.empty() ? Pose6{} : r.history.back().error;
  std::ostringstream h;
  h << "<!doctype html><html><head><meta charset='utf-8'><title>" << r.title
    << "</title><style>body{font-family:sans-serif;max-width:1400px;margin:auto;padding:1em}"
       "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:4px 8px;text-align:right}"
       "img{margin:4px;border:1px solid #ccc}.ok{color:#070}.bad{color:#a00}</style></head><body>";
  h << "<h1>" << r.title << "</h1><p>scenario <b>" << r.scenario << "</b> — <span class='"
    << (r.converged ? "ok" : "bad") << "'>" << r.outcome << "</span> after " << r.history.size()
    << " iterations, " << Fmt(r.wall_s, 1) << " s.</p>";
  h << "<h2>Final pose error</h2><table><tr><th></th><th>x (um)</th><th>y (um)</th><th>z (um)</th>"
       "<th>rx (deg)</th><th>ry (deg)</th><th>rz (deg)</th></tr>";
  auto row = [&](const std::string& name, const Pose6& p) {
    h << "<tr><th>" << name << "</th><td>" << Fmt(p.x_um) << "</td><td>" << Fmt(p.y_um) << "</td><td>"
      << Fmt(p.z_um) << "</td><td>" << Fmt(p.rx_rad * kRadToDeg, 5) << "</td><td>" << Fmt(p.ry_rad * kRadToDeg, 5)
      << "</td><td>" << Fmt(p.rz_rad * kRadToDeg, 5) << "</td></tr>";
  };
  if (!r.history.empty()) row("start", r.history.front().error);
  // The thesis's rows are real-SEM experiments; this run is the simulator's (a scenario).
  row(r.thesis.present ? "this run (simulated SEM, scenario " + r.scenario + ")" : "this run", fin);
  if (r.thesis.present) row(r.thesis.source, r.thesis.final_error);
  h << "</table>";
  if (r.thesis.present)
    h << "<p>This run is a <b>simulation</b> of the experiment (the embedded SEM simulator); the thesis row "
         "is its measurement in a real SEM.</p>";
  if (!r.priors.empty()) {
    h << "<h2>Priors</h2><table>";
    for (const auto& [name, source] : r.priors) h << "<tr><th>" << name << "</th><td style='text-align:left'>"
                                                   << source << "</td></tr>";
    h << "</table>";
    if (!r.priors_note.empty()) h << "<p class='bad'>" << r.priors_note << "</p>";
  }
  h << "<p>rx, ry of a flat-looking sample are nearly unobservable with the parallel model "
       "(docs/servo.md): their error is reported as it is.</p>";
  if (plots) {
    h << "<h2>Evolution (Fig. 5.16)</h2>";
    for (const char* svg : {"velocity_translation.svg", "velocity_rotation.svg", "pose_error_translation.svg",
                            "pose_error_rotation.svg", "image_errors.svg", "trajectory.svg", "timing.svg"})
      h << "<img src='" << svg << "' width='640'>";
  } else {
    h << "<p class='bad'>gnuplot is not installed: plots were not drawn (the data is in iterations.csv).</p>";
  }
  h << "<h2>Images (Fig. 5.15)</h2>";
  for (const auto& name : images) h << "<figure style='display:inline-block'><img src='" << name
                                    << "' width='300'><figcaption>" << name << "</figcaption></figure>";
  h << "<h2>Data</h2><p><a href='iterations.csv'>iterations.csv</a> · <a href='config.yaml'>config.yaml</a></p>";
  h << "</body></html>\n";
  const std::string index = dir + "/index.html";
  std::ofstream(index) << h.str();
  return index;
}

}  // namespace semvs::supervisor
