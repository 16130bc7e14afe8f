#include "semvs/dds/convert.h"

#include <chrono>
#include <cmath>
#include <cstring>

namespace semvs::dds {

msg::Pose6 ToMsg(const Pose6& p) {
  msg::Pose6 m;
  m.x_um(p.x_um);
  m.y_um(p.y_um);
  m.z_um(p.z_um);
  m.rx_rad(p.rx_rad);
  m.ry_rad(p.ry_rad);
  m.rz_rad(p.rz_rad);
  return m;
}

Pose6 FromMsg(const msg::Pose6& m) { return {m.x_um(), m.y_um(), m.z_um(), m.rx_rad(), m.ry_rad(), m.rz_rad()}; }

msg::Twist6 ToMsgTwist(const Twist6& t) {
  msg::Twist6 m;
  m.vx_um_s(t[0]);
  m.vy_um_s(t[1]);
  m.vz_um_s(t[2]);
  m.wx_rad_s(t[3]);
  m.wy_rad_s(t[4]);
  m.wz_rad_s(t[5]);
  return m;
}

Twist6 FromMsg(const msg::Twist6& m) {
  Twist6 t;
  t << m.vx_um_s(), m.vy_um_s(), m.vz_um_s(), m.wx_rad_s(), m.wy_rad_s(), m.wz_rad_s();
  return t;
}

msg::Time FromSeconds(double s) {
  msg::Time t;
  const double sec = std::floor(s);
  t.sec(static_cast<int32_t>(sec));
  t.nanosec(static_cast<uint32_t>(std::llround((s - sec) * 1e9) % 1000000000LL));
  return t;
}

msg::Time NowTime() {
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                      std::chrono::system_clock::now().time_since_epoch()).count();
  msg::Time t;
  t.sec(static_cast<int32_t>(ns / 1000000000LL));
  t.nanosec(static_cast<uint32_t>(ns % 1000000000LL));
  return t;
}

double ToSeconds(const msg::Time& t) { return t.sec() + t.nanosec() * 1e-9; }

msg::Frame ToMsg(const Frame& f, const std::string& frame_id) {
  SEMVS_DEMAND(f.image.type() == CV_8UC1 || f.image.type() == CV_16UC1,
               "frames are mono8 or mono16, got OpenCV type " << f.image.type());
  msg::Frame m;
  m.header().stamp(FromSeconds(f.stamp_s));
  m.header().frame_id(frame_id);
  m.header().seq(f.seq);
  m.width(static_cast<uint32_t>(f.image.cols));
  m.height(static_cast<uint32_t>(f.image.rows));
  const bool mono16 = f.image.type() == CV_16UC1;
  m.encoding(mono16 ? "mono16" : "mono8");
  const size_t row_bytes = static_cast<size_t>(f.image.cols) * (mono16 ? 2 : 1);
  m.step(static_cast<uint32_t>(row_bytes));
  m.pixel_size_um(f.pixel_size_um);
  m.magnification(f.magnification);
  m.working_distance_mm(f.working_distance_mm);
  m.dwell_time_us(f.dwell_time_us);
  m.stage_pose_known(f.stage_pose.has_value());
  if (f.stage_pose) m.stage_pose(ToMsg(*f.stage_pose));
  auto& px = m.pixels();
  px.resize(row_bytes * static_cast<size_t>(f.image.rows));
  for (int r = 0; r < f.image.rows; ++r) std::memcpy(px.data() + r * row_bytes, f.image.ptr(r), row_bytes);
  return m;
}

Result<Frame> FromMsg(const msg::Frame& m) {
  const bool mono8 = m.encoding() == "mono8";
  const bool mono16 = m.encoding() == "mono16";
  if (!mono8 && !mono16) return InvalidInput("frame encoding '" + m.encoding() + "' is not mono8 or mono16");
  if (m.width() == 0 || m.height() == 0) return InvalidInput("frame has zero width or height");
  if (m.width() > 16384 || m.height() > 16384)
    return InvalidInput("frame of " + std::to_string(m.width()) + "x" + std::to_string(m.height()) +
                        " exceeds 16384x16384");
  const uint64_t row_bytes = static_cast<uint64_t>(m.width()) * (mono16 ? 2 : 1);
  if (m.step() < row_bytes)
    return InvalidInput("frame step " + std::to_string(m.step()) + " is shorter than a row (" +
                        std::to_string(row_bytes) + " bytes)");
  const uint64_t expected = static_cast<uint64_t>(m.step()) * m.height();
  if (m.pixels().size() != expected)
    return InvalidInput("frame pixel buffer has " + std::to_string(m.pixels().size()) + " bytes, expected step x height = " +
                        std::to_string(expected));
  if (!std::isfinite(m.pixel_size_um()) || m.pixel_size_um() < 0)
    return InvalidInput("frame pixel size must be finite and non-negative");
  Frame f;
  f.image.create(static_cast<int>(m.height()), static_cast<int>(m.width()), mono16 ? CV_16UC1 : CV_8UC1);
  for (uint32_t r = 0; r < m.height(); ++r)
    std::memcpy(f.image.ptr(static_cast<int>(r)), m.pixels().data() + r * m.step(), row_bytes);
  f.seq = m.header().seq();
  f.stamp_s = ToSeconds(m.header().stamp());
  f.pixel_size_um = m.pixel_size_um();
  f.magnification = m.magnification();
  f.working_distance_mm = m.working_distance_mm();
  f.dwell_time_us = m.dwell_time_us();
  if (m.stage_pose_known()) f.stage_pose = FromMsg(m.stage_pose());
  return f;
}

sensor_msgs::msg::Image ToRosImage(const msg::Frame& m) {
  sensor_msgs::msg::Image img;
  builtin_interfaces::msg::Time t;
  t.sec(m.header().stamp().sec());
  t.nanosec(m.header().stamp().nanosec());
  img.header().stamp(t);
  img.header().frame_id(m.header().frame_id());
  img.height(m.height());
  img.width(m.width());
  img.encoding(m.encoding());
  img.is_bigendian(0);
  img.step(m.step());
  img.data(m.pixels());
  return img;
}

msg::ReplyCode ToReplyCode(const Status& s) {
  switch (s.code()) {
    case StatusCode::kOk: return msg::REPLY_OK;
    case StatusCode::kInvalidInput:
    case StatusCode::kRefused: return msg::REPLY_REFUSED;
    case StatusCode::kCancelled: return msg::REPLY_CANCELLED;
    case StatusCode::kTimeout: return msg::REPLY_TIMEOUT;
    default: return msg::REPLY_ERROR;
  }
}

}  // namespace semvs::dds
