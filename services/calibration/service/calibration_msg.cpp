#include "calibration_msg.h"

#include "semvs/dds/convert.h"

namespace semvs::calibration {

CalibrationJobRequest FromMsg(const msg::CalibrationRequest& m) {
  CalibrationJobRequest r;
  r.hand_eye = m.hand_eye();
  r.images_dir = m.images_dir();
  r.pattern = m.pattern();
  r.model = m.model();
  r.distortion = m.distortion();
  r.views = static_cast<int>(m.views());
  return r;
}

msg::CalibrationResult ToMsg(const CalibrationResult& r, double magnification) {
  msg::CalibrationResult m;
  m.header().stamp(dds::NowTime());
  m.header().frame_id("sem_camera");
  m.valid(true);
  m.model(ToString(r.model));
  m.magnification(magnification);
  m.px(r.intrinsics.px);
  m.py(r.intrinsics.py);
  m.u0(r.intrinsics.u0);
  m.v0(r.intrinsics.v0);
  m.k1(r.intrinsics.k1);
  m.skew(r.intrinsics.skew);
  m.s1(r.intrinsics.s1);
  m.s2(r.intrinsics.s2);
  m.rms_px(r.rms_px);
  std::vector<double> view_rms;
  for (const auto& v : r.views) view_rms.push_back(v.rms_px);
  m.view_rms_px(view_rms);
  m.covariance(std::vector<double>(r.covariance.data(), r.covariance.data() + r.covariance.size()));
  return m;
}

msg::HandEyeResult ToMsg(const HandEyeResult& r, double magnification, const Eigen::Matrix3d& nominal) {
  msg::HandEyeResult m;
  m.header().stamp(dds::NowTime());
  m.header().frame_id("sem_camera");
  m.valid(true);
  m.magnification(magnification);
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) m.camera_R_stage()[3 * i + k] = r.camera_R_stage(i, k);
  m.px_per_um_x(r.px_per_um.x());
  m.px_per_um_y(r.px_per_um.y());
  const Pose6 e = RotationErrorVsNominal(nominal, r.camera_R_stage);
  m.error_rx_rad(e.rx_rad);
  m.error_ry_rad(e.ry_rad);
  m.error_rz_rad(e.rz_rad);
  const Eigen::Vector3d sr = r.RotationSigmaDeg() * kDegToRad;
  const Eigen::Vector2d sp = r.PxPerUmSigma();
  for (int i = 0; i < 3; ++i) m.rotation_sigma_rad()[i] = sr(i);
  for (int i = 0; i < 2; ++i) m.px_per_um_sigma()[i] = sp(i);
  for (int i = 0; i < 5; ++i)
    for (int k = 0; k < 5; ++k) m.covariance()[5 * i + k] = r.covariance(i, k);
  m.rms_px(r.rms_px);
  m.moves_used(static_cast<uint32_t>(r.moves_used));
  return m;
}

}  // namespace semvs::calibration
