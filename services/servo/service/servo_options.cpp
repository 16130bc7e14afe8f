#include "servo_options.h"

#include <cfloat>
#include <cmath>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "semvs/common/image_file.h"

namespace semvs {
namespace servo {
namespace {

using O = ServiceOptions;

// The value of a key's node as V; InputError naming the key on a wrong type.
template <typename V>
V As(const YAML::Node& n, const char* key) {
  try {
    return n.as<V>();
  } catch (const YAML::Exception& e) {
    SEMVS_THROW_UNLESS(false, "option '" << key << "': " << e.what());
  }
  return V{};
}

// height_map_source with "auto" resolved.
std::string DepthSource(const O& o) {
  if (o.height_map_source != "auto") return o.height_map_source;
  return o.height_map_path.empty() ? "none" : "file";
}

// A name read into an enum of the core through its Parse(); InputError naming the choices.
template <typename E>
std::function<void(const YAML::Node&, O*)> ReadEnum(const char* key, E& (*ref)(O&), const char* choices) {
  return [key, ref, choices](const YAML::Node& n, O* o) {
    const std::string name = As<std::string>(n, key);
    SEMVS_THROW_UNLESS(Parse(name, &ref(*o)), key << " must be " << choices << ", not '" << name << "'");
  };
}

ControlLaw& LawOf(O& o) { return o.servo.law; }
JacobianAt& JacobianOf(O& o) { return o.servo.jacobian; }
ProjectionModel& ProjectionOf(O& o) { return o.feature.projection; }

// A flag of a nested struct.
std::function<void(const YAML::Node&, O*)> ReadFlag(const char* key, bool& (*ref)(O&)) {
  return [key, ref](const YAML::Node& n, O* o) { ref(*o) = As<bool>(n, key); };
}
std::string Flag(bool v) { return v ? "true" : "false"; }

OptionTable<O> LawOptions(OptionTable<O>&& t) {
  return std::move(t)
      .AddCustom("law", "gn | lm", "control law: Gauss-Newton (eq. 5.8) or Levenberg-Marquardt (eq. 5.10)",
                 ReadEnum("law", &LawOf, "gn or lm"), [](const O& o) { return std::string(ToString(o.servo.law)); })
      .AddCustom("jacobian", "desired | current | mean", "where the interaction matrix is taken",
                 ReadEnum("jacobian", &JacobianOf, "desired, current or mean"),
                 [](const O& o) { return std::string(ToString(o.servo.jacobian)); })
      .AddVia<double>("gain", [](O& o) -> double& { return o.servo.gain; }, Above(0), "lambda (1/s)")
      .AddVia<double>("mu", [](O& o) -> double& { return o.servo.mu; }, AtLeast(0),
                      "LM coefficient of eq. 5.10 (thesis: 1e-3 .. 1e-4)")
      .AddCustom("dof_mask", "0 .. 63", "controlled DoFs, bit i = vx vy vz wx wy wz; 0: the model's default (5 DoF parallel, 6 perspective)",
                 [](const YAML::Node& n, O* o) {
                   const int mask = As<int>(n, "dof_mask");
                   SEMVS_THROW_UNLESS(mask >= 0 && mask <= 63, "dof_mask must be in [0, 63], not " << mask);
                   o->servo.dof_mask = static_cast<uint8_t>(mask);
                 },
                 [](const O& o) { return std::to_string(o.servo.dof_mask); })
      .AddVia<double>("period_s", [](O& o) -> double& { return o.servo.period_s; }, Above(0),
                      "loop period: a coarse displacement becomes a velocity over it (s)")
      .AddVia<double>("tikhonov_relative", [](O& o) -> double& { return o.servo.tikhonov_relative; },
                      ClosedOpen(0, 1), "Tikhonov floor on the scaled Hessian, relative to its largest eigenvalue (parallel model)")
      .AddVia<double>("weak_dof_ratio", [](O& o) -> double& { return o.servo.weak_dof_ratio; }, ClosedOpen(0, 1),
                      "a DoF is weakly observable when an eigenvector it dominates has sqrt(lambda / lambda_max) below this")
      .AddVia<double>("hold_dof_ratio", [](O& o) -> double& { return o.servo.hold_dof_ratio; }, ClosedOpen(0, 1),
                      "DoFs dominating an eigenvector below this ratio are held (zero velocity; parallel model); <= weak_dof_ratio")
      .AddVia<double>("perspective_tikhonov_relative",
                      [](O& o) -> double& { return o.servo.perspective_tikhonov_relative; }, ClosedOpen(0, 1),
                      "the Tikhonov floor under the perspective model (tilt is first-order observable there)")
      .AddVia<double>("perspective_hold_dof_ratio", [](O& o) -> double& { return o.servo.perspective_hold_dof_ratio; },
                      ClosedOpen(0, 1), "the hold ratio under the perspective model; <= weak_dof_ratio")
      .AddVia<double>("weak_dof_share", [](O& o) -> double& { return o.servo.weak_dof_share; }, Above(0),
                      "a weak eigenvector's DoFs: squared component above this share; in (0, 1)")
      .AddCustom("staged_weak_dofs", "true | false",
                 "hold weakly observable DoFs until the others' step and the error have fallen (below)",
                 ReadFlag("staged_weak_dofs", [](O& o) -> bool& { return o.servo.staged_weak_dofs; }),
                 [](const O& o) { return Flag(o.servo.staged_weak_dofs); })
      .AddVia<double>("release_step_px", [](O& o) -> double& { return o.servo.release_step_px; }, AtLeast(0),
                      "staged: weak DoFs released once the others' commanded motion is below this per period (px)")
      .AddVia<double>("release_error_fraction", [](O& o) -> double& { return o.servo.release_error_fraction; },
                      InRange(0, 1), "staged: ... and the error per pixel below this fraction of the first fine step's")
      .AddCustom("normalize_intensity", "true | false",
                 "map the current image onto the desired one's mean and std before the error (§5.2.4)",
                 ReadFlag("normalize_intensity", [](O& o) -> bool& { return o.servo.normalize_intensity; }),
                 [](const O& o) { return Flag(o.servo.normalize_intensity); });
}

OptionTable<O> CoarseOptionRows(OptionTable<O>&& t) {
  constexpr double kDeg = M_PI / 180;
  return std::move(t)
      .AddCustom("coarse", "true | false", "coarse global alignment (phase correlation) before the fine servo",
                 ReadFlag("coarse", [](O& o) -> bool& { return o.servo.coarse.enabled; }),
                 [](const O& o) { return Flag(o.servo.coarse.enabled); })
      .AddCustom("coarse_estimate_rotation", "true | false", "coarse: estimate theta_z (polar spectrum)",
                 ReadFlag("coarse_estimate_rotation", [](O& o) -> bool& { return o.servo.coarse.estimate_rotation; }),
                 [](const O& o) { return Flag(o.servo.coarse.estimate_rotation); })
      .AddVia<double>("coarse_max_rotation_deg", [](O& o) -> double& { return o.servo.coarse.max_rotation_rad; },
                      InRange(0, 90), "coarse: theta_z search range (deg)", kDeg)
      .AddVia<double>("coarse_rotation_step_deg", [](O& o) -> double& { return o.servo.coarse.rotation_step_rad; },
                      OpenClosed(1e-4 / kDeg, 0.2 / kDeg), "coarse: theta_z search step (deg)", kDeg)
      .AddVia<double>("coarse_min_response", [](O& o) -> double& { return o.servo.coarse.min_response; },
                      ClosedOpen(0, 1), "coarse: refused below this phase-correlation peak")
      .AddVia<double>("coarse_min_confidence", [](O& o) -> double& { return o.servo.coarse.min_confidence; },
                      InRange(-1, 1), "coarse: refused below this ZNCC of the aligned overlap; in (-1, 1)")
      .AddVia<double>("coarse_min_overlap", [](O& o) -> double& { return o.servo.coarse.min_overlap; },
                      InRange(0, 1), "coarse: refused below this overlap (fraction of the frame); in (0, 1)")
      .AddVia<double>("coarse_trigger_shift_px", [](O& o) -> double& { return o.servo.coarse.trigger_shift_px; },
                      AtLeast(0), "coarse: a step is taken only while the shift exceeds this (px) ...")
      .AddVia<double>("coarse_trigger_rotation_deg",
                      [](O& o) -> double& { return o.servo.coarse.trigger_rotation_rad; }, AtLeast(0),
                      "coarse: ... or the rotation exceeds this (deg)", kDeg)
      .AddVia<int>("coarse_max_steps", [](O& o) -> int& { return o.servo.coarse.max_steps; }, InRange(0, 20),
                   "coarse: at most this many coarse steps")
      .AddVia<int>("coarse_max_size_px", [](O& o) -> int& { return o.servo.coarse.max_size_px; }, AtLeast(32),
                   "coarse: images downsampled to at most this (px)");
}

OptionTable<O> FeatureRows(OptionTable<O>&& t) {
  return std::move(t)
      .AddCustom("projection", "parallel | perspective", "projection model of the interaction matrix",
                 ReadEnum("projection", &ProjectionOf, "parallel or perspective"),
                 [](const O& o) { return std::string(ToString(o.feature.projection)); })
      .AddVia<int>("border_px", [](O& o) -> int& { return o.feature.border_px; }, AtLeast(3),
                   "pixels ignored at each image edge (5-tap derivative)")
      .AddVia<double>("blur_sigma_px", [](O& o) -> double& { return o.feature.blur_sigma_px; }, InRange(0, 20),
                      "Gaussian pre-filter of both images (px); 0: none")
      .AddVia<double>("focal_px", [](O& o) -> double& { return o.feature.focal_px; }, AtLeast(0),
                      "perspective: focal length (px); 0: from the frame's pixel size at the reference depth")
      .AddCustom("reference_point_stage_um", "[x, y, z]", "P_ref in stage coordinates at the desired pose (um)",
                 [](const YAML::Node& n, O* o) {
                   std::vector<double> ref;
                   SEMVS_THROW_UNLESS(n.IsSequence(), "reference_point_stage_um is [x, y, z]");
                   for (const auto& v : n) ref.push_back(As<double>(v, "reference_point_stage_um"));
                   SEMVS_THROW_UNLESS(ref.size() == 3, "reference_point_stage_um is [x, y, z]");
                   o->feature.reference_point_stage_um = Eigen::Vector3d(ref[0], ref[1], ref[2]);
                 },
                 [](const O& o) {
                   const auto& p = o.feature.reference_point_stage_um;
                   return "[" + BoundText(p.x()) + ", " + BoundText(p.y()) + ", " + BoundText(p.z()) + "]";
                 })
      .Add("nominal_wd_mm", &O::nominal_wd_mm, Above(0), "depth of the nominal cM_F (mm)")
      .AddCustom("camera_T_stage", "calibrated | nominal",
                 "`calibrated`: the desired image uses rt/semvs/calibration/hand_eye's c_R_F once published",
                 [](const YAML::Node& n, O* o) {
                   const std::string v = As<std::string>(n, "camera_T_stage");
                   SEMVS_THROW_UNLESS(v == "calibrated" || v == "nominal",
                                      "camera_T_stage must be calibrated or nominal, not '" << v << "'");
                   o->calibrated_camera_T_stage = v == "calibrated";
                 },
                 [](const O& o) { return std::string(o.calibrated_camera_T_stage ? "calibrated" : "nominal"); })
      .Add("height_map", &O::height_map_path, "a 32-bit float TIFF path or empty", {},
           "the sample's height map at the goal: Z_c per pixel of the desired view (um)")
      .Add("height_map_source", &O::height_map_source, OneOf{{"auto", "file", "topic", "none"}},
           "the desired view's depth: `file` (height_map), `topic` (rt/semvs/dfd/depth_map), `none` (planar); "
           "`auto`: file when height_map is given");
}

}  // namespace

const OptionTable<ServiceOptions>& ServiceOptionTable() {
  static const OptionTable<O> table =
      FeatureRows(CoarseOptionRows(LawOptions(OptionTable<O>("servo config"))))
          .Rule([](const O& o) -> std::string {
            const std::string source = DepthSource(o);
            if ((source == "file") == !o.height_map_path.empty()) return "";
            return "height_map_source " + source + (o.height_map_path.empty() ? " needs" : " conflicts with") +
                   " height_map";
          })
          .Rule([](const O& o) {
            std::string why;
            return o.feature.IsValid(&why) ? std::string() : "feature: " + why;
          })
          .Rule([](const O& o) {
            std::string why;
            return o.servo.IsValid(&why) ? std::string() : "servo: " + why;
          });
  return table;
}

ServiceOptions LoadServiceOptions(const YAML::Node& config) {
  ServiceOptions o = ServiceOptionTable().Parse(config);
  o.height_map_source = DepthSource(o);
  o.feature.camera_T_stage = DefaultCameraTStage(o.nominal_wd_mm);
  if (o.height_map_path.empty()) return o;
  Result<cv::Mat> map = ReadImageFile(o.height_map_path, cv::IMREAD_UNCHANGED);
  SEMVS_THROW_UNLESS(map.ok(), "height_map: cannot read it: " << map.status().message());
  o.height_map_um = std::move(*map);
  SEMVS_THROW_UNLESS(o.height_map_um.type() == CV_32FC1,
                     "height_map: '" << o.height_map_path << "' must be a one-channel 32-bit float image (um)");
  // minMaxLoc skips NaN: a NaN pixel is found by checkRange (fuzz target image_readers).
  cv::Point bad;
  SEMVS_THROW_UNLESS(cv::checkRange(o.height_map_um, true, &bad, -FLT_MAX, FLT_MAX),
                     "height_map: depths must be finite, pixel (" << bad.x << ", " << bad.y << ") is not");
  double lo = 0, hi = 0;
  cv::minMaxLoc(o.height_map_um, &lo, &hi);
  SEMVS_THROW_UNLESS(std::isfinite(lo) && std::isfinite(hi) && lo > 0,
                     "height_map: depths must be finite and > 0 um (Z_c of each pixel), got [" << lo << ", " << hi
                                                                                               << "]");
  return o;
}

}  // namespace servo

OptionDoc OptionDocOf_servo() { return {"servo", "docs/servo.md", servo::ServiceOptionTable().Markdown()}; }

}  // namespace semvs
