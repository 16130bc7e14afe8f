#pragma once
// Topic names, in one place. ROS 2 prefix "rt/" so ROS 2 tools see them as
// /semvs/... Request/reply pairs are a base name + "_request" / "_reply".
// QoS class of each topic: docs/topics.md (and the profile names below).
namespace semvs::dds::topics {

inline constexpr char kHealth[] = "rt/semvs/health";                        // Health, qos "health"

inline constexpr char kImagingFrame[] = "rt/semvs/imaging/frame";           // Frame, "image_reliable"
// Zero-copy frames on one host (FrameS/M/L by size class, "image_zero_copy",
// in a shared-memory-only participant): common/dds frame_transport.h.
inline constexpr char kImagingFrameZeroCopyS[] = "rt/semvs/imaging/frame_zc_s";
inline constexpr char kImagingFrameZeroCopyM[] = "rt/semvs/imaging/frame_zc_m";
inline constexpr char kImagingFrameZeroCopyL[] = "rt/semvs/imaging/frame_zc_l";
inline constexpr char kImagingImageRaw[] = "rt/semvs/imaging/image_raw";    // sensor_msgs/Image, "image_stream"
inline constexpr char kImagingState[] = "rt/semvs/imaging/state";           // ColumnState, "state"
inline constexpr char kImagingGrab[] = "rt/semvs/imaging/grab";             // GrabRequest / ColumnReply
inline constexpr char kImagingCommand[] = "rt/semvs/imaging/command";       // ColumnCommand / ColumnReply

inline constexpr char kStageState[] = "rt/semvs/stage/state";               // StageState, "state"
inline constexpr char kStageCommand[] = "rt/semvs/stage/command";           // StageCommand / StageReply
inline constexpr char kStageStop[] = "rt/semvs/stage/stop";                 // StageStop, "command"

inline constexpr char kDfdEstimate[] = "rt/semvs/dfd/estimate";             // SharpnessEstimate, "image_reliable"
inline constexpr char kDfdModel[] = "rt/semvs/dfd/model";                   // DfdModel, "state"
inline constexpr char kDfdRequest[] = "rt/semvs/dfd/request";               // DfdRequest / DfdReply
inline constexpr char kDfdDepthMap[] = "rt/semvs/dfd/depth_map";            // DepthMap, "state"

inline constexpr char kServoOutput[] = "rt/semvs/servo/output";             // ServoOutput, "image_reliable"
inline constexpr char kServoDesired[] = "rt/semvs/servo/desired";           // ServoDesired, "state"
inline constexpr char kServoRequest[] = "rt/semvs/servo/request";           // ServoRequest / ServoReply

inline constexpr char kAutofocusRequest[] = "rt/semvs/autofocus/request";   // AutofocusRequest / AutofocusReply
inline constexpr char kAutofocusProgress[] = "rt/semvs/autofocus/progress"; // AutofocusProgress, "command"

inline constexpr char kCalibrationRequest[] = "rt/semvs/calibration/request";  // CalibrationRequest / CalibrationReply
inline constexpr char kCalibrationResult[] = "rt/semvs/calibration/result";    // CalibrationResult, "state"
inline constexpr char kCalibrationHandEye[] = "rt/semvs/calibration/hand_eye"; // HandEyeResult, "state"

inline constexpr char kTrackerRequest[] = "rt/semvs/tracker/request";       // TrackerRequest / TrackerReply
inline constexpr char kTrackerState[] = "rt/semvs/tracker/state";           // TrackerState, "image_reliable"

inline constexpr char kSupervisorRequest[] = "rt/semvs/supervisor/request"; // SupervisorRequest / SupervisorReply
inline constexpr char kSupervisorStatus[] = "rt/semvs/supervisor/status";   // SupervisorStatus, "command"

}  // namespace semvs::dds::topics

namespace semvs::dds::qos {
inline constexpr char kImageStream[] = "image_stream";
inline constexpr char kImageReliable[] = "image_reliable";
inline constexpr char kImageZeroCopy[] = "image_zero_copy";
inline constexpr char kCommand[] = "command";
inline constexpr char kReply[] = "reply";
inline constexpr char kState[] = "state";
inline constexpr char kHealth[] = "health";
}  // namespace semvs::dds::qos
