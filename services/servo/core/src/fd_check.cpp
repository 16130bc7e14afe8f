#include "semvs/servo/fd_check.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "semvs/servo/closed_loop.h"

namespace semvs::servo {

bool FdCheckOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (size_px < 64 || size_px > 1024) return fail("fd check: size_px must be in [64, 1024]");
  if (supersample < 1 || supersample > 8) return fail("fd check: supersample must be in [1, 8]");
  if (!(antialias_px >= 0 && antialias_px <= 3)) return fail("fd check: antialias_px must be in [0, 3]");
  for (double d : delta)
    if (!(d >= 0) || !std::isfinite(d)) return fail("fd check: steps must be >= 0 (0: default)");
  return true;
}

namespace {

class FdRenderer {
 public:
  FdRenderer(const sim::Scenario& sc, const FdCheckOptions& o) : o_(o), scenario_(Resized(sc, o)), mic_(scenario_) {
    goal_ = scenario_.goal_pose;
    column_ = LoopColumn(mic_, goal_);
    feature_ = FeatureOptionsFor(mic_, goal_);
    feature_.focal_px /= o_.supersample;
  }
  Result<DesiredImage> Desired() const {
    const sim::SimImage img = mic_.RenderNoiseFree(goal_, column_);
    return DesiredImage::Make(SignalFrame(img), feature_, o_.use_depth ? Down(img.depth_um, false) : cv::Mat());
  }
  Result<cv::Mat> Filtered(const Pose6& q) const {
    auto d = DesiredImage::Make(SignalFrame(mic_.RenderNoiseFree(q, column_)), feature_);
    if (!d.ok()) return d.status();
    return d->FilteredImage();
  }
  const Pose6& goal() const { return goal_; }
  int border() const { return feature_.border_px; }
  double DepthOfFieldUm() const { return mic_.DepthOfFieldUm(column_); }

 private:
  static sim::Scenario Resized(sim::Scenario sc, const FdCheckOptions& o) {
    // Same magnification and field: k scales with the width.
    sc.column.width = o.size_px * o.supersample;
    sc.column.height = o.size_px * o.supersample;
    return sc;
  }
  cv::Mat Down(const cv::Mat& m, bool antialias) const {
    const int s = o_.supersample;
    if (s == 1) return m;
    cv::Mat src = m, out;
    if (antialias && o_.antialias_px > 0) cv::GaussianBlur(m, src, cv::Size(0, 0), o_.antialias_px * s);
    cv::resize(src, out, cv::Size(m.cols / s, m.rows / s), 0, 0, cv::INTER_AREA);
    return out;
  }
  Frame SignalFrame(const sim::SimImage& img) const {
    Frame f = img.frame;
    f.image = Down(img.signal, true);  // noise-free, unquantised
    f.pixel_size_um *= o_.supersample;
    return f;
  }

  FdCheckOptions o_;
  sim::Scenario scenario_;
  sim::Microscope mic_;
  Pose6 goal_;
  sim::ColumnState column_;
  FeatureOptions feature_;
};

double DefaultDelta(int dof, const DesiredImage& d, double dof_um) {
  const double px_um = 1.0 / d.pixels_per_um();
  switch (dof) {
    case 0:
    case 1: return 0.7 * px_um;
    case 2: return 0.75 * dof_um;
    case 3:
    case 4: return 2.0 * kDegToRad;
    default: return 0.7 * px_um / d.characteristic_length_um();
  }
}

}  // namespace

Result<std::vector<FdColumn>> CheckInteractionMatrix(const sim::Scenario& scenario, const std::vector<int>& dofs,
                                                     const FdCheckOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput(why);
  for (int dof : dofs)
    if (dof < 0 || dof > 5) return InvalidInput("fd check: a DoF is 0..5");
  const FdRenderer r(scenario, options);
  auto desired = r.Desired();
  if (!desired.ok()) return desired.status();
  const Eigen::MatrixXd J = desired->InteractionMatrix();
  std::vector<FdColumn> out;
  for (int dof : dofs) {
    FdColumn c;
    c.dof = dof;
    c.delta = options.delta[dof] > 0 ? options.delta[dof] : DefaultDelta(dof, *desired, r.DepthOfFieldUm());
    Vector6d dq = Vector6d::Zero();
    dq[dof] = c.delta;
    auto fp = r.Filtered(Pose6::FromVector(r.goal().AsVector() + dq));
    auto fm = r.Filtered(Pose6::FromVector(r.goal().AsVector() - dq));
    if (!fp.ok()) return fp.status();
    if (!fm.ok()) return fm.status();
    const int b = r.border();
    Eigen::VectorXd fd(J.rows());
    int i = 0;
    for (int y = b; y < fp->rows - b; ++y)
      for (int x = b; x < fp->cols - b; ++x, ++i) fd[i] = (fp->at<float>(y, x) - fm->at<float>(y, x)) / (2 * c.delta);
    c.fd_norm = fd.norm();
    c.model_norm = J.col(dof).norm();
    c.relative_error = (fd - J.col(dof)).norm() / std::max(c.fd_norm, 1e-300);
    c.agreement = 1 - c.relative_error;
    out.push_back(c);
  }
  return out;
}

}  // namespace semvs::servo
