#include "semvs/tracker/session.h"

#include <chrono>
#include <cmath>
#include <limits>

#include "semvs/dfd/gradient.h"

namespace semvs::tracker {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

const char* ToString(DepthSource s) {
  switch (s) {
    case DepthSource::kNone: return "none";
    case DepthSource::kSigma: return "sigma";
    case DepthSource::kGradient: return "gradient";
    case DepthSource::kParticleFilter: return "particle_filter";
  }
  return "?";
}

Eigen::Isometry3d SessionOptions::DefaultCameraTStage(double nominal_wd_um) {
  // X_c = x_F, Y_c = -y_F, Z_c = W0 - z_F (sim.h).
  Eigen::Isometry3d C = Eigen::Isometry3d::Identity();
  C.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  C.translation() = Eigen::Vector3d(0, 0, nominal_wd_um);
  return C;
}

bool SessionOptions::IsValid(std::string* why) const {
  if (!tracker.IsValid(why) || !pose.IsValid(why) || !intrinsics.IsValid(why)) return false;
  if (!(reference_depth_um > 0)) {
    if (why) *why = "reference_depth_um must be > 0";
    return false;
  }
  if (!(tilt_prior_std_rad > 0)) {
    if (why) *why = "tilt_prior_std_rad must be > 0";
    return false;
  }
  if (depth_source == DepthSource::kParticleFilter && !particle_filter.IsValid(why)) return false;
  return true;
}

Result<TrackingSession> TrackingSession::Create(const Frame& reference, const cv::Rect& roi,
                                                const SessionOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("tracking session: " + why);
  auto tmpl = BuildTemplate(reference.image, roi, options.tracker);
  if (!tmpl.ok()) return tmpl.status();
  TrackingSession s;
  s.options_ = options;
  s.tmpl_ = std::make_shared<const Template>(std::move(tmpl).value());
  s.tracker_ = std::make_shared<Tracker>(s.tmpl_);
  s.state_ = s.tmpl_->InitialState();
  s.stage_ref_ = reference.stage_pose.value_or(Pose6{});
  s.last_pose_ = s.stage_ref_;
  s.object_ref_ =
      ReferenceObjectPose(s.state_.warp.translation(), options.intrinsics, options.reference_depth_um);
  s.grid_ = TemplateGrid(roi.width, roi.height);
  s.object_points_ = ObjectPoints(s.grid_, options.intrinsics, options.reference_depth_um);
  return s;
}

Status TrackingSession::SetDepthModel(const dfd::DepthModel& model) {
  if (options_.depth_source == DepthSource::kSigma && !model.sigma_model)
    return Refused("depth from sigma needs a trained sigma model");
  depth_model_ = model;
  if (options_.depth_source == DepthSource::kParticleFilter) {
    dfd::ParticleFilterOptions pf = options_.particle_filter;
    auto init = dfd::InitParticleFilter(pf);
    if (!init.ok()) return init.status();
    pf_ = std::move(init).value();
  }
  return Status::Ok();
}

double TrackingSession::GradientOfZone(const cv::Mat& image, const Warp& warp) {
  // G on the tracked zone of the raw image (no resampling: bilinear
  // interpolation would blur the zone and bias G, hence Z, at sub-pixel
  // positions): the template-sized rectangle at the tracked centre.
  const cv::Rect r = tmpl_->roi();
  const Eigen::Vector2d c = warp.translation();
  const cv::Rect zone(static_cast<int>(std::lround(c.x() - tmpl_->centre_px().x())),
                      static_cast<int>(std::lround(c.y() - tmpl_->centre_px().y())), r.width, r.height);
  const cv::Rect clipped = zone & cv::Rect(0, 0, image.cols, image.rows);
  if (clipped.area() < 64) return 0.0;
  dfd::GradientOptions go;
  go.refuse_textureless = false;
  auto g = dfd::ComputeGradientFeature(image, clipped, go, gradient_ws_.get());
  return g.ok() ? g->g_per_pixel : 0.0;
}

Result<dfd::TrainingSample> TrackingSession::MeasureForTraining(const Frame& frame, double z_um) {
  const TrackResult r = tracker_->Step(frame.image, tmpl_->InitialState());
  if (r.state.status != TrackStatus::kOk)
    return Refused("training frame at z = " + std::to_string(z_um) + " um not tracked: " + r.why_lost);
  dfd::TrainingSample s;
  s.z_um = z_um;
  s.g = GradientOfZone(frame.image, r.state.warp);
  s.sigma_px = r.sigma_px;
  s.sigma_valid = options_.tracker.method == Method::kDefocus;
  return s;
}

FrameEstimate TrackingSession::Step(const Frame& frame,
                                    const std::optional<std::pair<double, double>>& external_depth) {
  const auto t0 = std::chrono::steady_clock::now();
  FrameEstimate out;
  out.frame_seq = frame.seq;
  out.track = tracker_->Step(frame.image, state_);
  state_ = out.track.state;
  out.track_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  double dt = 0.1;
  if (have_stamp_ && frame.stamp_s > last_stamp_s_) dt = frame.stamp_s - last_stamp_s_;
  last_stamp_s_ = frame.stamp_s;
  have_stamp_ = true;
  if (state_.status != TrackStatus::kOk) {
    out.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return out;
  }
  out.g_per_pixel = GradientOfZone(frame.image, state_.warp);

  // Depth (§7.4.2-7.4.3).
  double z_prior = kInf, z_std = kInf;
  if (depth_model_) {
    const dfd::DepthModel& m = *depth_model_;
    if (m.sigma_model && options_.tracker.method == Method::kDefocus) {
      auto z = dfd::DepthFromSigma(m, out.track.sigma_px);
      if (z.ok()) out.z_sigma_um = z->z_um;
    }
    auto zg = dfd::DepthFromGradient(m, out.g_per_pixel);
    if (zg.ok()) out.z_gradient_um = zg->z_um;
    if (pf_) {
      auto next = dfd::ParticleFilterStep(
          *pf_, out.g_per_pixel, dt, [&m](double z) { return m.PredictG(z); },
          options_.particle_filter);
      if (next.ok()) {
        pf_ = std::move(next).value();
        const dfd::DepthStateEstimate e = dfd::EstimateState(*pf_);
        out.z_particle_filter_um = e.z_um;
        out.z_particle_filter_std_um = e.z_std_um;
      }
    }
    switch (options_.depth_source) {
      case DepthSource::kSigma:
        if (out.z_sigma_um && m.sigma_model) {
          z_prior = *out.z_sigma_um;
          const double d = std::abs(m.sigma_model->Derivative(z_prior));
          z_std = d > 1e-12 ? std::max(m.sigma_residual_std / d, 0.1) : kInf;
        }
        break;
      case DepthSource::kGradient:
        if (out.z_gradient_um) {
          z_prior = *out.z_gradient_um;
          const double d = std::abs(m.g_model.Derivative(z_prior));
          z_std = d > 1e-12 ? std::max(m.g_residual_std / d, 0.1) : kInf;
        }
        break;
      case DepthSource::kParticleFilter:
        if (out.z_particle_filter_um) {
          z_prior = *out.z_particle_filter_um;
          z_std = std::max(out.z_particle_filter_std_um, 0.1);
        }
        break;
      case DepthSource::kNone: break;
    }
  }

  if (external_depth && std::isfinite(external_depth->first) && external_depth->second > 0) {
    z_prior = external_depth->first;
    z_std = external_depth->second;
  }
  // Pose by registration (§7.4.1) with the depth as the z prior (fusion).
  std::vector<Eigen::Vector2d> image_points;
  image_points.reserve(grid_.size());
  for (const auto& g : grid_) image_points.push_back(state_.warp.Apply(g));
  Pose6 q_prior = last_pose_;
  q_prior.rx_rad = stage_ref_.rx_rad;
  q_prior.ry_rad = stage_ref_.ry_rad;
  if (std::isfinite(z_prior)) q_prior.z_um = z_prior;
  const Eigen::Isometry3d& C = options_.camera_T_stage;
  PosePrior prior;
  prior.mean = Pose6::FromIsometry(
      ObjectPoseFromStagePose(object_ref_, C, options_.pivot_um, stage_ref_, q_prior));
  prior.std << kInf, kInf, z_std, options_.tilt_prior_std_rad, options_.tilt_prior_std_rad, kInf;
  if (options_.intrinsics.model == ProjectionModel::kPerspective && !std::isfinite(z_std))
    prior.std(2) = kInf;
  auto pose = EstimatePose(object_points_, image_points, options_.intrinsics, prior, options_.pose);
  if (pose.ok()) {
    out.pose_valid = true;
    out.stage_pose = StagePoseFromObjectMotion(object_ref_, pose->camera_T_object.ToIsometry(), C,
                                               options_.pivot_um, stage_ref_);
    // Standard deviations mapped through the fixed camera <- stage rotation.
    const Eigen::Matrix3d Rc = C.linear().cwiseAbs().transpose();
    out.stage_std.head<3>() = Rc * pose->std.head<3>();
    out.stage_std.tail<3>() = Rc * pose->std.tail<3>();
    if (!std::isfinite(z_prior) && options_.intrinsics.model == ProjectionModel::kParallel)
      out.stage_std(2) = kInf;  // the image says nothing about z
    last_pose_ = out.stage_pose;
  }
  out.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace semvs::tracker
