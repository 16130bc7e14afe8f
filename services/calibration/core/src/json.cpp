#include "semvs/calibration/json.h"

#include <cstdint>
#include <limits>
#include <stdexcept>

namespace semvs::calibration {

namespace {
nlohmann::json IntrinsicsJson(const CalibrationResult& r, const Intrinsics& xi) {
  nlohmann::json j;
  const auto a = xi.AsArray();
  j["px"] = xi.px;
  j["py"] = xi.py;
  if (r.model == ProjectionModel::kPerspective) {
    j["u0"] = xi.u0;
    j["v0"] = xi.v0;
  }
  for (int k : r.estimated)
    if (k >= kK1) j[IntrinsicName(k)] = a[k];
  return j;
}
}  // namespace

nlohmann::json ToJson(const CalibrationResult& r) {
  nlohmann::json j = IntrinsicsJson(r, r.intrinsics);
  j["model"] = ToString(r.model);
  j["distortion"] = r.distortion.ToString();
  if (r.model == ProjectionModel::kParallel) {
    j["u0_fixed"] = r.intrinsics.u0;
    j["v0_fixed"] = r.intrinsics.v0;
  }
  j["rms_px"] = r.rms_px;
  j["initial_rms_px"] = r.initial_rms_px;
  j["points"] = r.points;
  j["solve_ms"] = r.solve_ms;
  j["iterations"] = r.iterations;
  j["termination"] = r.termination;
  j["depth_observable"] = r.depth_observable;
  j["notes"] = r.notes;
  j["image"] = {{"width", r.width}, {"height", r.height}};
  j["initial"] = IntrinsicsJson(r, r.initial);
  j["distortion_max_px"] = MaxDistortionPx(r.model, r.intrinsics, r.width, r.height);
  nlohmann::json views = nlohmann::json::array();
  for (const auto& v : r.views) {
    nlohmann::json pose = {{"x_um", v.camera_T_pattern.x_um},
                           {"y_um", v.camera_T_pattern.y_um},
                           {"rx_deg", v.camera_T_pattern.rx_rad * kRadToDeg},
                           {"ry_deg", v.camera_T_pattern.ry_rad * kRadToDeg},
                           {"rz_deg", v.camera_T_pattern.rz_rad * kRadToDeg}};
    pose["z_um"] = v.depth_estimated ? nlohmann::json(v.camera_T_pattern.z_um) : nlohmann::json(nullptr);
    views.push_back({{"name", v.name}, {"points", v.points}, {"rms_px", v.rms_px}, {"max_px", v.max_px},
                     {"camera_T_pattern", pose}});
  }
  j["views"] = views;
  nlohmann::json cov;
  cov["ok"] = r.covariance_ok;
  cov["note"] = r.covariance_note;
  nlohmann::json params = nlohmann::json::array();
  for (int k : r.estimated) params.push_back(IntrinsicName(k));
  cov["params"] = params;
  if (r.covariance_ok) {
    nlohmann::json m = nlohmann::json::array();
    for (int a = 0; a < r.covariance.rows(); ++a)
      for (int b = 0; b < r.covariance.cols(); ++b) m.push_back(r.covariance(a, b));
    cov["matrix"] = m;  // row-major, params x params
    nlohmann::json sd;
    const auto s = r.stddev.AsArray();
    for (int k : r.estimated) sd[IntrinsicName(k)] = s[k];
    j["stddev"] = sd;
  }
  j["covariance"] = cov;
  return j;
}

nlohmann::json ToJson(const SweepFit& f) {
  return {{"kx", f.kx},
          {"ky", f.ky},
          {"kx_spread_rel", f.kx_spread_rel},
          {"ky_spread_rel", f.ky_spread_rel},
          {"kx_max_dev_rel", f.kx_max_dev_rel},
          {"ky_max_dev_rel", f.ky_max_dev_rel},
          {"kx_ls", f.kx_ls},
          {"ky_ls", f.ky_ls}};
}

namespace {
// An integer field (absent: `fallback`). A float, or an integer outside int,
// is refused (a float such as 4e30 converted to int is undefined behaviour:
// found by the fuzz target tests/fuzz/fuzz_calibration_json.cpp).
int IntField(const nlohmann::json& j, const char* key, int fallback) {
  if (!j.is_object() || !j.contains(key)) return fallback;
  const nlohmann::json& v = j.at(key);
  if (!v.is_number_integer()) throw std::invalid_argument(std::string("'") + key + "' must be an integer");
  const int64_t x = v.get<int64_t>();
  if (x < std::numeric_limits<int>::min() || x > std::numeric_limits<int>::max())
    throw std::invalid_argument(std::string("'") + key + "' is out of range");
  return static_cast<int>(x);
}
}  // namespace

Result<CalibrationResult> CalibrationResultFromJson(const nlohmann::json& j) {
  try {
    CalibrationResult r;
    auto model = ParseProjectionModel(j.at("model").get<std::string>());
    if (!model.ok()) return model.status();
    r.model = model.value();
    auto dist = DistortionTerms::Parse(j.value("distortion", std::string("none")));
    if (!dist.ok()) return dist.status();
    r.distortion = dist.value();
    r.intrinsics.px = j.at("px").get<double>();
    r.intrinsics.py = j.at("py").get<double>();
    const bool persp = r.model == ProjectionModel::kPerspective;
    r.intrinsics.u0 = j.value(persp ? "u0" : "u0_fixed", 0.0);
    r.intrinsics.v0 = j.value(persp ? "v0" : "v0_fixed", 0.0);
    r.intrinsics.k1 = j.value("k1", 0.0);
    r.intrinsics.skew = j.value("skew", 0.0);
    r.intrinsics.s1 = j.value("s1", 0.0);
    r.intrinsics.s2 = j.value("s2", 0.0);
    r.rms_px = j.at("rms_px").get<double>();
    r.solve_ms = j.value("solve_ms", 0.0);
    r.points = IntField(j, "points", 0);
    r.notes = j.value("notes", std::string());
    r.depth_observable = persp;
    if (j.contains("image")) {
      r.width = IntField(j["image"], "width", 0);
      r.height = IntField(j["image"], "height", 0);
    }
    for (const auto& v : j.at("views")) {
      ViewResult vr;
      vr.name = v.value("name", std::string());
      vr.points = IntField(v, "points", 0);
      vr.rms_px = v.at("rms_px").get<double>();
      vr.max_px = v.value("max_px", 0.0);
      r.views.push_back(vr);
    }
    if (j.contains("covariance") && j["covariance"].value("ok", false)) {
      const auto& c = j["covariance"];
      for (const auto& name : c.at("params")) {
        for (int k = 0; k < kNumIntrinsics; ++k)
          if (name.get<std::string>() == IntrinsicName(k)) r.estimated.push_back(k);
      }
      const int m = static_cast<int>(r.estimated.size());
      const auto& mat = c.at("matrix");
      if (static_cast<int>(mat.size()) != m * m) return InvalidInput("stored covariance has the wrong size");
      r.covariance.resize(m, m);
      for (int a = 0; a < m; ++a)
        for (int b = 0; b < m; ++b) r.covariance(a, b) = mat[a * m + b].get<double>();
      r.covariance_ok = true;
    }
    if (!r.intrinsics.AllFinite() || !(r.intrinsics.px > 0) || !(r.intrinsics.py > 0))
      return InvalidInput("stored calibration has invalid intrinsics");
    return r;
  } catch (const nlohmann::json::exception& e) {
    return InvalidInput(std::string("calibration JSON: ") + e.what());
  } catch (const std::invalid_argument& e) {
    return InvalidInput(std::string("calibration JSON: ") + e.what());
  }
}

}  // namespace semvs::calibration
