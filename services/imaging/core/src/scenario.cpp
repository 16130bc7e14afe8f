// Scenario files: deploy/scenarios/NAME.yaml. Layout (every key optional
// except `sample`):
//   name, description, seed
//   sample:       {kind: membrane | chessboard_rig | mems | gold_on_carbon | image | uniform, ...}
//   column:       {magnification, working_distance_mm, dwell_time_us, probe_current_pa,
//                  frame_averaging, width, height, projection: parallel | perspective}
//   physics:      {any PhysicsOptions field}
//   goal_pose:    {x_um, y_um, z_um, rx_deg, ry_deg, rz_deg}
//   start_offset: {same keys}
//   camera_T_stage_error: {same keys}  truth cM_F = Default(W0) * error
//   pivot_um:     [x, y, z]  in the plate frame
#include <algorithm>
#include <filesystem>

#include "semvs/common/check.h"
#include "semvs/common/yaml_options.h"
#include "semvs/imaging/samples.h"
#include "semvs/imaging/sim.h"

namespace semvs::sim {
namespace {

std::string ScenarioDir() { return SourceRoot() + "/deploy/scenarios"; }

Pose6 ReadPose(const YAML::Node& node, const std::string& where) {
  Pose6 p;
  if (!node) return p;
  SEMVS_THROW_UNLESS(node.IsMap(), where << " must be a map of x_um, y_um, z_um, rx_deg, ry_deg, rz_deg");
  RejectUnknownKeys(node, {"x_um", "y_um", "z_um", "rx_deg", "ry_deg", "rz_deg"}, where);
  double rx = 0, ry = 0, rz = 0;
  ReadOpt(node, "x_um", &p.x_um);
  ReadOpt(node, "y_um", &p.y_um);
  ReadOpt(node, "z_um", &p.z_um);
  ReadOpt(node, "rx_deg", &rx);
  ReadOpt(node, "ry_deg", &ry);
  ReadOpt(node, "rz_deg", &rz);
  p.rx_rad = rx * kDegToRad;
  p.ry_rad = ry * kDegToRad;
  p.rz_rad = rz * kDegToRad;
  SEMVS_THROW_UNLESS(p.AllFinite(), where << " is not finite");
  return p;
}

ColumnState ReadColumn(const YAML::Node& node) {
  ColumnState c;
  if (!node) return c;
  RejectUnknownKeys(node, {"magnification", "working_distance_mm", "dwell_time_us", "probe_current_pa",
                           "frame_averaging", "width", "height", "projection"},
                    "column");
  ReadOpt(node, "magnification", &c.magnification);
  ReadOpt(node, "working_distance_mm", &c.working_distance_mm);
  ReadOpt(node, "dwell_time_us", &c.dwell_time_us);
  ReadOpt(node, "probe_current_pa", &c.probe_current_pa);
  ReadOpt(node, "frame_averaging", &c.frame_averaging);
  ReadOpt(node, "width", &c.width);
  ReadOpt(node, "height", &c.height);
  std::string projection = "parallel";
  ReadOpt(node, "projection", &projection);
  SEMVS_THROW_UNLESS(projection == "parallel" || projection == "perspective",
                     "column.projection must be 'parallel' or 'perspective', not '" << projection << "'");
  c.projection = projection == "parallel" ? Projection::kParallel : Projection::kPerspective;
  std::string why;
  SEMVS_THROW_UNLESS(c.IsValid(&why), "column: " << why);
  return c;
}

PhysicsOptions ReadPhysics(const YAML::Node& node) {
  PhysicsOptions p;
  if (!node) return p;
  RejectUnknownKeys(node,
                    {"k_px_per_um_per_x_at_1024", "aperture_radius_um", "probe_size_um", "nominal_wd_mm",
                     "electrons_per_pa_us", "detector_noise", "line_correlation", "brightness", "contrast",
                     "brightness_wander", "brightness_steps", "drift", "wd_rotation_scale",
                     "edge_tilt_contrast", "lens_hysteresis_um", "edge_gain", "max_tilt_factor",
                     "drift_rate_x_um_per_s", "drift_rate_y_um_per_s", "drift_walk_um", "wander_gain",
                     "wander_offset", "wander_period_s", "step_interval_s", "step_size",
                     "wd_rotation_rad_per_mm", "wd_scale_per_mm", "blur_margin_grid", "blur_margin_sigmas",
                     "max_blur_margin_px"},
                    "physics");
  ReadOpt(node, "k_px_per_um_per_x_at_1024", &p.k_px_per_um_per_x_at_1024);
  ReadOpt(node, "aperture_radius_um", &p.aperture_radius_um);
  ReadOpt(node, "probe_size_um", &p.probe_size_um);
  ReadOpt(node, "nominal_wd_mm", &p.nominal_wd_mm);
  ReadOpt(node, "electrons_per_pa_us", &p.electrons_per_pa_us);
  ReadOpt(node, "detector_noise", &p.detector_noise);
  ReadOpt(node, "line_correlation", &p.line_correlation);
  ReadOpt(node, "brightness", &p.brightness);
  ReadOpt(node, "contrast", &p.contrast);
  ReadOpt(node, "brightness_wander", &p.brightness_wander);
  ReadOpt(node, "brightness_steps", &p.brightness_steps);
  ReadOpt(node, "drift", &p.drift);
  ReadOpt(node, "wd_rotation_scale", &p.wd_rotation_scale);
  ReadOpt(node, "edge_tilt_contrast", &p.edge_tilt_contrast);
  ReadOpt(node, "lens_hysteresis_um", &p.lens_hysteresis_um);
  ReadOpt(node, "edge_gain", &p.edge_gain);
  ReadOpt(node, "max_tilt_factor", &p.max_tilt_factor);
  ReadOpt(node, "drift_rate_x_um_per_s", &p.drift_rate_x_um_per_s);
  ReadOpt(node, "drift_rate_y_um_per_s", &p.drift_rate_y_um_per_s);
  ReadOpt(node, "drift_walk_um", &p.drift_walk_um);
  ReadOpt(node, "wander_gain", &p.wander_gain);
  ReadOpt(node, "wander_offset", &p.wander_offset);
  ReadOpt(node, "wander_period_s", &p.wander_period_s);
  ReadOpt(node, "step_interval_s", &p.step_interval_s);
  ReadOpt(node, "step_size", &p.step_size);
  ReadOpt(node, "wd_rotation_rad_per_mm", &p.wd_rotation_rad_per_mm);
  ReadOpt(node, "wd_scale_per_mm", &p.wd_scale_per_mm);
  ReadOpt(node, "blur_margin_grid", &p.blur_margin_grid);
  ReadOpt(node, "blur_margin_sigmas", &p.blur_margin_sigmas);
  ReadOpt(node, "max_blur_margin_px", &p.max_blur_margin_px);
  std::string why;
  SEMVS_THROW_UNLESS(p.IsValid(&why), "physics: " << why);
  return p;
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

Scenario LoadScenario(const std::string& name_or_path) {
  SEMVS_THROW_UNLESS(!name_or_path.empty(), "empty scenario name");
  std::string path = name_or_path;
  if (!EndsWith(path, ".yaml")) {
    SEMVS_THROW_UNLESS(name_or_path.find('/') == std::string::npos,
                       "scenario '" << name_or_path << "': give a name or a path ending in .yaml");
    path = ScenarioDir() + "/" + name_or_path + ".yaml";
    if (!std::filesystem::exists(path)) {
      std::string known;
      for (const std::string& n : ListScenarios()) known += (known.empty() ? "" : ", ") + n;
      SEMVS_THROW_UNLESS(false, "unknown scenario '" << name_or_path << "' (known: " << known << ")");
    }
  }
  const YAML::Node root = LoadYamlFile(path);
  SEMVS_THROW_UNLESS(root.IsMap(), "scenario " << path << " must be a YAML map");
  RejectUnknownKeys(root, {"name", "description", "seed", "sample", "column", "physics", "goal_pose",
                           "start_offset", "camera_T_stage_error", "pivot_um"},
                    "scenario " + path);
  Scenario sc;
  sc.name = std::filesystem::path(path).stem().string();
  ReadOpt(root, "name", &sc.name);
  ReadOpt(root, "description", &sc.description);
  ReadOpt(root, "seed", &sc.seed);
  sc.column = ReadColumn(root["column"]);
  sc.physics = ReadPhysics(root["physics"]);
  sc.goal_pose = ReadPose(root["goal_pose"], "goal_pose");
  sc.start_offset = ReadPose(root["start_offset"], "start_offset");
  const Pose6 error = ReadPose(root["camera_T_stage_error"], "camera_T_stage_error");
  sc.camera_T_stage = DefaultCameraTStage(sc.physics.nominal_wd_mm) * error.ToIsometry();
  if (root["pivot_um"]) {
    std::vector<double> pivot;
    ReadOpt(root, "pivot_um", &pivot);
    SEMVS_THROW_UNLESS(pivot.size() == 3, "pivot_um must be [x, y, z]");
    sc.pivot_um = Eigen::Vector3d(pivot[0], pivot[1], pivot[2]);
  }
  SEMVS_THROW_UNLESS(root["sample"], "scenario " << path << " has no 'sample'");
  sc.sample = MakeSampleFromYaml(root["sample"]);
  return sc;
}

std::vector<std::string> ListScenarios() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(ScenarioDir(), ec)) {
    if (entry.path().extension() == ".yaml") names.push_back(entry.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace semvs::sim
