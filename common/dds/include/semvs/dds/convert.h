#pragma once
// The one place where core types and IDL types meet.
#include "semvs/common/frame.h"
#include "semvs/common/pose.h"
#include "semvs/common/status.h"
#include "semvs/dds/types.h"

namespace semvs::dds {

msg::Pose6 ToMsg(const Pose6& p);
Pose6 FromMsg(const msg::Pose6& p);
msg::Twist6 ToMsgTwist(const Twist6& t);
Twist6 FromMsg(const msg::Twist6& t);

msg::Time NowTime();
double ToSeconds(const msg::Time& t);
msg::Time FromSeconds(double s);

// Frame → IDL (mono8 / mono16). `frame_id` names the camera frame.
msg::Frame ToMsg(const Frame& f, const std::string& frame_id = "sem_camera");
// IDL → Frame, validating the header against the pixels: a buffer that
// disagrees with width × height × step, an unknown encoding or a zero size is
// refused with a reason (never a crash, never a silent crop).
Result<Frame> FromMsg(const msg::Frame& m);
// Same layout as ROS 2 sensor_msgs/Image (for the image_raw mirror).
sensor_msgs::msg::Image ToRosImage(const msg::Frame& m);

// Status ↔ reply codes.
msg::ReplyCode ToReplyCode(const Status& s);

}  // namespace semvs::dds
